//! The main job end to end: `evsim reproduce all` runs Test 1 and Test 2 (11 runs, about 100 s
//! on 2 cores in release mode), and the paper's claims that this model reproduces are asserted
//! from the produced numbers. The claims it does not reproduce are marked so in the report and in
//! the README's results, with the reasons; they are not asserted here.

use std::path::PathBuf;
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs `evsim reproduce ARGS --quiet --out TMP --scenarios scenarios` into a fresh temporary
/// folder named by `tag`; returns the folder and its report.json.
fn reproduce(args: &[&str], tag: &str) -> (PathBuf, serde_json::Value) {
    let out = std::env::temp_dir().join(format!("evsim-reproduce{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let status = Command::new(env!("CARGO_BIN_EXE_evsim"))
        .arg("reproduce")
        .args(args)
        .args(["--quiet", "--out"])
        .arg(&out)
        .arg("--scenarios")
        .arg(repo().join("scenarios"))
        .status()
        .unwrap_or_else(|e| panic!("cannot run evsim: {e}"));
    assert!(status.success());
    let report =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap_or_default())
            .unwrap_or_else(|e| panic!("report.json: {e}"));
    (out, report)
}

/// The README's results: the claim count its text states ("8 of the 13 hold") and the verdict
/// of each row of its claim table, in order.
fn readme_claims() -> ((usize, usize), Vec<bool>) {
    let readme = std::fs::read_to_string(repo().join("README.md"))
        .unwrap_or_else(|e| panic!("README.md: {e}"));
    let start = readme
        .find("**The paper's claims**")
        .unwrap_or_else(|| panic!("README.md has no claim table"));
    let section = &readme[start..];
    let count = section
        .split_once(" hold")
        .and_then(|(head, _)| {
            let words: Vec<&str> = head.split_whitespace().rev().take(4).collect();
            match words.as_slice() {
                [total, "the", "of", held] => Some((held.parse().ok()?, total.parse().ok()?)),
                _ => None,
            }
        })
        .unwrap_or_else(|| panic!("README.md states no `N of the M hold`"));
    let verdicts = section
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2)
        .map(|row| {
            let verdict = row.split('|').nth(2).unwrap_or("").trim();
            match verdict.trim_start_matches("**") {
                v if v.starts_with("yes") => true,
                v if v.starts_with("no") => false,
                _ => panic!("README claim row without yes/no: {row}"),
            }
        })
        .collect();
    (count, verdicts)
}

#[test]
fn reproduce_all_writes_the_report_and_reproduces_the_orderings() {
    let (out, report) = reproduce(&["all"], "");
    let energy = |test: &str, key: &str| -> f64 {
        report[test]
            .as_array()
            .and_then(|runs| runs.iter().find(|r| r["key"] == key))
            .and_then(|r| r["energy_wh"].as_f64())
            .unwrap_or_else(|| panic!("{test}/{key} missing"))
    };
    let slip = |key: &str| -> f64 {
        report["test1"]
            .as_array()
            .and_then(|runs| runs.iter().find(|r| r["key"] == key))
            .and_then(|r| r["slip_index_mean"].as_f64())
            .unwrap_or_else(|| panic!("slip of {key} missing"))
    };
    // Test 1: Method 1 > 2 > 3 > 4 in energy (Fig. 9(a)).
    let e: Vec<f64> = ["m1", "m2", "m3", "m4"]
        .iter()
        .map(|k| energy("test1", k))
        .collect();
    assert!(
        e[0] > e[1] && e[1] > e[2] && e[2] > e[3],
        "Test 1 energies {e:?}"
    );
    // Methods 3 and 4 suppress the slip of the low-friction acceleration (Figs. 7, 8).
    let worst_suppressed = slip("m3").max(slip("m4"));
    assert!(
        slip("m1").min(slip("m2")) > 2.0 * worst_suppressed,
        "slip indices"
    );
    // Test 2: every B below its A (Fig. 11(a)).
    for (a, b) in [("s1a", "s1b"), ("s2a", "s2b"), ("s4a", "s4b")] {
        assert!(energy("test2", b) < energy("test2", a), "{b} vs {a}");
    }
    // S3 beats every strategy with I_d = 0 and the almost-front-drive S1-B.
    for k in ["s1a", "s2a", "s4a", "s1b"] {
        assert!(energy("test2", "s3") < energy("test2", k), "s3 vs {k}");
    }
    // Every claim is listed with its evidence; the files are there.
    let claims = report["claims"].as_array().cloned().unwrap_or_default();
    assert!(claims.len() >= 12);
    // The README's claim table is this report's: one row per claim, in its order, with its
    // verdict, under the count the CLI prints.
    let verdicts: Vec<bool> = claims
        .iter()
        .map(|c| c["reproduced"].as_bool().unwrap_or_else(|| panic!("{c}")))
        .collect();
    let (readme_count, readme_verdicts) = readme_claims();
    assert_eq!(
        readme_verdicts, verdicts,
        "README's claim table against report.json"
    );
    let held = verdicts.iter().filter(|v| **v).count();
    assert_eq!(readme_count, (held, verdicts.len()), "README's claim count");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap_or_default();
    for needle in [
        "| Method 4 |",
        "| S3 |",
        "285.60",
        "969.6",
        "reproduced",
        "Why our numbers differ",
    ] {
        assert!(md.contains(needle), "report.md lacks `{needle}`");
    }
    for fig in ["fig7", "fig8", "fig9", "fig10", "fig11", "fig12"] {
        for ext in ["png", "svg"] {
            let f = out.join("figures").join(format!("{fig}.{ext}"));
            let size = std::fs::metadata(&f).map(|m| m.len()).unwrap_or(0);
            assert!(size > 10_000, "{} is missing or empty", f.display());
        }
    }
    for run in ["test1/m1", "test1/m4", "test2/s3", "test2/s4b"] {
        assert!(
            out.join(run).join("timeseries.csv.gz").exists()
                && out.join(run).join("summary.json").exists()
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// `--full-3d` on Test 1: with the lock lifted and a lane-keeping driver, the symmetric vehicle
/// on a symmetric road stays on its line and uses the locked runs' energy (nothing drives it
/// sideways); with the μ-split windows the driver has work to do, and no method spins out.
#[test]
fn reproduce_full_3d_keeps_the_symmetric_runs_and_measures_the_split() {
    let (out, report) = reproduce(&["test1", "--full-3d"], "-3d");
    let variant = |name: &str| -> Vec<serde_json::Value> {
        report["full_3d"]
            .as_array()
            .and_then(|v| {
                v.iter()
                    .find(|r| r["variant"] == name && r["test"] == "test1")
            })
            .and_then(|r| r["runs"].as_array().cloned())
            .unwrap_or_else(|| panic!("variant {name} missing"))
    };
    let locked = report["test1"].as_array().cloned().unwrap_or_default();
    let (lane, split) = (variant("lane"), variant("lane_split"));
    assert_eq!((locked.len(), lane.len(), split.len()), (4, 4, 4));
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    for ((l, a), b) in locked.iter().zip(&lane).zip(&split) {
        let key = l["key"].as_str().unwrap_or("?");
        let (e_locked, e_3d) = (num(&l["energy_wh"]), num(&a["metrics"]["energy_wh"]));
        let (dev_3d, dev_split) = (
            num(&a["max_lateral_error_m"]),
            num(&b["max_lateral_error_m"]),
        );
        eprintln!(
            "{key}: {e_locked:.2} Wh locked, {e_3d:.2} Wh 3D, {:.2} Wh split; deviation {dev_3d:.2e} / {dev_split:.3} m",
            num(&b["metrics"]["energy_wh"])
        );
        // Symmetric: only round-off breaks the symmetry (measured 2e-5 m, identical energy).
        assert!(
            (e_3d / e_locked - 1.0).abs() < 1e-3,
            "{key}: {e_3d} vs {e_locked}"
        );
        assert!(dev_3d < 1e-3, "{key}: symmetric run deviates {dev_3d} m");
        // Split: the yaw moment of the unequal front forces moves the vehicle by centimetres
        // (measured 4-11 cm), which the driver corrects; nobody leaves the lane or spins out.
        assert!((0.01..0.5).contains(&dev_split), "{key}: {dev_split} m");
        assert_eq!(a["spun_out"], false);
        assert_eq!(b["spun_out"], false);
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap_or_default();
    assert!(
        md.contains("## The tests in full 3D") && md.contains("| claim | x–z lock | 3D | split |")
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// `--equal-distance` on Test 1: following the trace's position, every method covers the
/// trace's distance (the integral of its points, computed here from the scenario file), while
/// following its speed the methods that hold their slip back fall behind; the report decides
/// the claims both ways.
#[test]
fn reproduce_equal_distance_makes_every_run_cover_the_trace() {
    let (out, report) = reproduce(&["test1", "--equal-distance"], "-eq");
    let scenario: toml::Value = toml::from_str(
        &std::fs::read_to_string(repo().join("scenarios/test1.toml")).unwrap_or_default(),
    )
    .unwrap_or_else(|e| panic!("test1.toml: {e}"));
    let points: Vec<(f64, f64)> = scenario["reference"]["points"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|p| Some((p.get(0)?.as_float()?, p.get(1)?.as_float()?)))
                .collect()
        })
        .unwrap_or_default();
    assert!(points.len() > 5);
    let trace_m: f64 = points
        .windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum();
    let speed = report["test1"].as_array().cloned().unwrap_or_default();
    let position = report["catch_up"][0]["runs"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    assert_eq!((speed.len(), position.len()), (4, 4));
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    for (s, p) in speed.iter().zip(&position) {
        let key = s["key"].as_str().unwrap_or("?");
        let (behind_speed, behind_position) = (
            trace_m - num(&s["distance_m"]),
            trace_m - num(&p["metrics"]["distance_m"]),
        );
        eprintln!(
            "{key}: behind the {trace_m:.1} m trace by {behind_speed:.2} m following the speed, {behind_position:.2} m following the position"
        );
        // The catch-up closes the gap to the speed loop's lag (measured −0.8 to −0.3 m: ahead,
        // the last stop reached at the loop's overshoot).
        assert!(behind_position.abs() < 1.0, "{key}: {behind_position} m");
        assert!(behind_speed > behind_position, "{key}");
    }
    // Methods 3 and 4 hold their wheels back on the low friction and lose most (measured 9, 13 m).
    for s in &speed[2..] {
        assert!(trace_m - num(&s["distance_m"]) > 5.0, "{}", s["key"]);
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap_or_default();
    assert!(
        md.contains("## The tests at equal distance")
            && md.contains("| claim | following the speed | following the position |")
    );
    let _ = std::fs::remove_dir_all(&out);
}
