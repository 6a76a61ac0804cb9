"""Draws the paper's Test 2 claims over the unknowns sampled by
`scenarios/sweeps/paper_unknowns.toml`, against the unknowns that decide them.

    evsim sweep scenarios/sweeps/paper_unknowns.toml --out results/unknowns
    evsim sweep claims results/unknowns --by reference.follow   # the claims at every point
    python3 docs/paper_unknowns.py results/unknowns              # needs pandas, pyarrow, matplotlib

The claims are decided by `evsim sweep claims` (as `evsim reproduce` decides them; this script
reads its claims.parquet and decides nothing itself). It prints how S3's saving against S1-A
and S3's margin over the best other strategy vary, their rank correlation with each unknown,
and writes results/unknowns/paper_unknowns.png.
"""
import sys
from pathlib import Path

import matplotlib
import pandas as pd

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

FOLLOW = "reference.follow"
LEAST = "S3 (the practical algorithm) uses the least energy of all seven strategies (Fig. 11(a))"

out = Path(sys.argv[1] if len(sys.argv) > 1 else "results/unknowns")
t = pd.read_parquet(out / "sweep.parquet")
claims = pd.read_parquet(out / "claims.parquet")
t = t[t.status == "complete"]
unknowns = [c for c in t.columns if c.startswith(("vehicle_overrides.", "friction."))]
point = unknowns + [FOLLOW]
e = t.pivot_table(index=point, columns="controller.strategy", values="energy_wh").dropna()
saving = (e.s1a - e.s3) / e.s1a * 100
margin = e.s3 - e.drop(columns="s3").min(axis=1)  # negative: S3 uses the least
numbers = pd.DataFrame({"saving": saving, "margin": margin}).reset_index()

print("S3's saving against S1-A [%] and S3 - best other strategy [Wh]:")
print(numbers.groupby(FOLLOW)[["saving", "margin"]].describe().T.round(2).to_string())
print("\nSpearman rank correlation with each unknown:")
print(pd.concat({
    (follow, y): g[unknowns].corrwith(g[y], method="spearman")
    for follow, g in numbers.groupby(FOLLOW) for y in ["saving", "margin"]
}, axis=1).round(2).to_string())

PANELS = [
    ("vehicle_overrides.motors.rear.r_c_ohm", "rear motor R_c [Ω]", "saving",
     "S3's saving against S1-A [%]"),
    ("vehicle_overrides.aero.drag_coefficient", "C_D [-]", "saving",
     "S3's saving against S1-A [%]"),
    ("friction.windows[4].mu", "μ of the EUDC's low-friction window [-]", "margin",
     "S3 − best other strategy [Wh]"),
]
least = claims.set_index(point)[LEAST]
fig, axes = plt.subplots(1, len(PANELS), figsize=(15, 4.2))
for k, (ax, (x, xlabel, y, ylabel)) in enumerate(zip(axes, PANELS)):
    for follow, marker, colour in [("speed", "o", "#0072B2"), ("position", "s", "#D55E00")]:
        g = numbers[numbers[FOLLOW] == follow]
        ax.scatter(g[x], g[y], marker=marker, color=colour, label=f"following the {follow}",
                   zorder=3)
    if y == "saving":
        ax.axhspan(18.7 * 0.75, 18.7 * 1.25, color="0.88", label="paper 18.7 % ± 25 %", zorder=0)
        ax.axhline(18.7, color="0.4", lw=1, zorder=1)
    else:
        ax.axhline(0, color="0.4", lw=1, zorder=1)
        ax.text(0.02, 0.03, "below 0: S3 uses the least energy", transform=ax.transAxes,
                fontsize="small", color="0.3")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(f"({'abc'[k]})", loc="left")
    ax.grid(alpha=0.3)
axes[0].legend(loc="lower left", fontsize="small")
shares = ", ".join(f"{f}: {int(least.xs(f, level=FOLLOW).sum())} of "
                   f"{int(least.xs(f, level=FOLLOW).count())}" for f in ["speed", "position"])
fig.suptitle(f"Test 2 over the paper's unknowns, {len(e) // 2} sample points "
             f"(S3 least of all seven, following the {shares})")
fig.tight_layout()
fig.savefig(out / "paper_unknowns.png", dpi=120)
print("wrote", out / "paper_unknowns.png")
