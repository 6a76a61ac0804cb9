//! `evsim sweep` on short real runs: shards merged equal the unsharded sweep, a rerun resumes,
//! a failing case is recorded while the others complete, bad specs give one line; and every
//! run records what it was (a resolved scenario that reruns to the same time series).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn evsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_evsim"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run evsim: {e}"))
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A fresh scratch folder, removed when the test ends.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("evsim-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    Scratch(dir)
}

/// A spec file in `dir` over the 25 s smoke scenario cut to 3 s; `body` adds its sections.
fn spec(dir: &Path, name: &str, body: &str) -> PathBuf {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/accelerate.toml");
    let path = dir.join(name);
    let text = format!(
        "scenario = {:?}\nset = [\"duration_s=3.0\"]\n{body}",
        base.display().to_string()
    );
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    path
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap_or_default()
}

/// The rows of a table without its wall-time column.
fn rows(table: &Path) -> Vec<Vec<String>> {
    let mut r =
        csv::Reader::from_path(table).unwrap_or_else(|e| panic!("{}: {e}", table.display()));
    let header = r.headers().cloned().unwrap_or_default();
    let wall = header.iter().position(|h| h == "wall_time_s");
    let mut out = vec![header.iter().map(String::from).collect::<Vec<_>>()];
    for row in r.records().flatten() {
        out.push(row.iter().map(String::from).collect());
    }
    for row in &mut out {
        if let Some(w) = wall {
            row.remove(w);
        }
    }
    out
}

/// The columns of a Parquet file as text (Float64 as Rust prints it, null empty), and its
/// number of rows, read back with the parquet crate.
fn parquet_columns(file: &Path) -> (Vec<(String, Vec<String>)>, usize) {
    use arrow_array::{Array, Float64Array, StringArray};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let f = std::fs::File::open(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let reader = ParquetRecordBatchReaderBuilder::try_new(f)
        .and_then(|b| b.build())
        .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let mut columns: Vec<(String, Vec<String>)> = Vec::new();
    let mut n = 0;
    for batch in reader {
        let batch = batch.unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        n += batch.num_rows();
        for (j, field) in batch.schema().fields().iter().enumerate() {
            if columns.len() <= j {
                columns.push((field.name().clone(), Vec::new()));
            }
            let col = batch.column(j);
            let cells: Vec<String> = if let Some(a) = col.as_any().downcast_ref::<Float64Array>() {
                (0..a.len())
                    .map(|i| {
                        if a.is_null(i) {
                            String::new()
                        } else {
                            a.value(i).to_string()
                        }
                    })
                    .collect()
            } else if let Some(a) = col.as_any().downcast_ref::<StringArray>() {
                (0..a.len()).map(|i| a.value(i).to_string()).collect()
            } else {
                panic!(
                    "{}: column {} is {:?}",
                    file.display(),
                    field.name(),
                    field.data_type()
                )
            };
            columns[j].1.extend(cells);
        }
    }
    (columns, n)
}

const GRID: &str = "[grid]\nfriction.mu = [0.2, 0.5, 0.807]\npayload_kg = [0.0, 50.0]\n";

#[test]
fn three_shards_merged_equal_the_unsharded_sweep() {
    let dir = scratch("shards");
    let grid = spec(&dir.0, "grid.toml", GRID);
    let (all, sharded) = (dir.0.join("all"), dir.0.join("sharded"));
    ok(&evsim(&["sweep", s(&grid), "--out", s(&all), "--quiet"]));
    for k in 0..3 {
        let shard = format!("{k}/3");
        let out = ok(&evsim(&[
            "sweep",
            s(&grid),
            "--out",
            s(&sharded),
            "--shard",
            &shard,
            "--jobs",
            "1",
            "--quiet",
        ]));
        assert!(out.contains("sweep: 2 runs, 2 run now"), "{out}");
    }
    let merged = dir.0.join("merged.csv");
    let out = ok(&evsim(&["sweep", "merge", s(&merged), s(&sharded)]));
    assert!(out.contains("merged 6 runs"), "{out}");
    let table = rows(&all.join("sweep.csv"));
    assert_eq!(table.len(), 7);
    assert_eq!(rows(&merged), table);
    // Every run completed, with its varied values in the table.
    assert_eq!(table[0][2..5], ["friction.mu", "payload_kg", "status"]);
    assert!(table[1..].iter().all(|r| r[4] == "complete"), "{table:?}");
    assert_eq!(table[6][1..4], ["0005", "0.807", "50.0"]);

    // The Parquet tables hold the same: typed columns, the same values.
    for file in [all.join("sweep.parquet"), dir.0.join("merged.parquet")] {
        let (columns, n) = parquet_columns(&file);
        assert_eq!(n, 6, "{}", file.display());
        let mu = columns.iter().find(|(name, _)| name == "friction.mu");
        let expected: Vec<String> = table[1..].iter().map(|r| r[2].clone()).collect();
        assert_eq!(
            mu.map(|(_, v)| v.clone()),
            Some(expected),
            "{}",
            file.display()
        );
        let run_ids = &columns[1].1;
        assert_eq!(run_ids[5], "0005");
    }

    // compare takes run folders and sweep tables.
    let cmp = dir.0.join("cmp");
    let out = ok(&evsim(&[
        "compare",
        s(&all.join("runs/0000")),
        s(&all.join("runs/0005")),
        s(&all),
        "--out",
        s(&cmp),
    ]));
    assert!(out.contains("friction.mu=0.807"), "{out}");
    let compared = rows(&cmp.join("compare.csv"));
    assert_eq!(compared.len(), 1 + 2 + 6);
    assert_eq!(
        compared[0][..5],
        ["run", "name", "status", "energy_wh", "wh_per_km"]
    );
    for row in &compared[1..] {
        let num = |j: usize| row[j].parse::<f64>().unwrap_or(f64::NAN);
        assert!(
            (num(4) - num(3) / (num(5) / 1000.0)).abs() < 1e-9,
            "{row:?}"
        );
    }
    // A run folder and its sweep row are the same run.
    assert_eq!(compared[2][3..], compared[8][3..]);
    for ext in ["png", "svg"] {
        assert!(cmp.join(format!("compare.{ext}")).is_file());
    }

    // A table of another sweep is refused, in one line.
    let other = spec(
        &dir.0,
        "other.toml",
        "[grid]\nfriction.mu = [0.3, 0.6]\npayload_kg = [0.0]\n",
    );
    let other_out = dir.0.join("other");
    ok(&evsim(&[
        "sweep",
        s(&other),
        "--out",
        s(&other_out),
        "--quiet",
    ]));
    let bad = evsim(&[
        "sweep",
        "merge",
        s(&dir.0.join("x.csv")),
        s(&all),
        s(&other_out),
    ]);
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success());
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("not the same sweep"), "{stderr}");
}

#[test]
fn a_rerun_skips_complete_runs_and_continues_an_interrupted_sweep() {
    let dir = scratch("resume");
    let spec = spec(&dir.0, "grid.toml", GRID);
    let out = dir.0.join("out");
    let args = ["sweep", s(&spec), "--out", s(&out), "--quiet"];
    assert!(ok(&evsim(&args)).contains("6 runs, 6 run now, 0 skipped"));
    let first = rows(&out.join("sweep.csv"));
    assert!(ok(&evsim(&args)).contains("6 runs, 0 run now, 6 skipped"));
    assert_eq!(rows(&out.join("sweep.csv")), first);
    // A run cut short (no complete summary) and a run whose inputs changed run again.
    std::fs::remove_file(out.join("runs/0002/summary.json")).unwrap_or_else(|e| panic!("{e}"));
    let resolved = out.join("runs/0004/scenario.resolved.toml");
    assert!(resolved.exists());
    let edited = std::fs::read_to_string(&spec)
        .unwrap_or_default()
        .replace("0.807", "0.8");
    std::fs::write(&spec, edited).unwrap_or_else(|e| panic!("{e}"));
    let again = ok(&evsim(&args));
    assert!(again.contains("6 runs, 3 run now, 3 skipped"), "{again}");
    // --force reruns everything.
    let mut forced = args.to_vec();
    forced.push("--force");
    assert!(ok(&evsim(&forced)).contains("6 runs, 6 run now"));
}

#[test]
fn a_failing_case_is_recorded_and_the_others_complete() {
    let dir = scratch("failing");
    let spec = spec(
        &dir.0,
        "cases.toml",
        "[[case]]\nfriction.mu = 0.5\n[[case]]\nfriction.mu = -1.0\n[[case]]\nfriction.mu = 0.807\n",
    );
    let out = dir.0.join("out");
    // The sweep goes on and writes its table, but exits with 3 and one line naming the run,
    // so that a job array sees it.
    let run = evsim(&["sweep", s(&spec), "--out", s(&out), "--quiet"]);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr),
    );
    assert_eq!(run.status.code(), Some(3), "{stderr}");
    assert!(
        stdout
            .contains("3 runs, 3 run now, 0 skipped (complete, inputs unchanged), 1 not complete"),
        "{stdout}"
    );
    assert!(
        stderr.lines().count() == 1
            && stderr.starts_with("error: 1 of 3 runs are not complete")
            && stderr.contains("sweep.csv): 0001 (failed)"),
        "{stderr}"
    );
    let table = rows(&out.join("sweep.csv"));
    let status: Vec<&str> = table[1..].iter().map(|r| r[3].as_str()).collect();
    assert_eq!(status, ["complete", "failed", "complete"]);
    assert!(table[2][4].contains("friction.mu"), "{:?}", table[2]);
    let summary = std::fs::read_to_string(out.join("runs/0001/summary.json")).unwrap_or_default();
    assert!(summary.contains("\"provenance\""), "{summary}");
}

#[test]
fn bad_specs_and_arguments_give_one_line() {
    let dir = scratch("bad");
    let out = dir.0.join("out");
    let cases = [
        (
            spec(&dir.0, "unknown.toml", "grids = 1\n"),
            vec![],
            "unknown field",
        ),
        (
            spec(&dir.0, "scalar.toml", "[grid]\nfriction.mu = 0.3\n"),
            vec![],
            "grid.friction.mu",
        ),
        (
            spec(&dir.0, "badkey.toml", "[grid]\nnonsense.key = [1, 2]\n"),
            vec![],
            "nonsense.key",
        ),
        (
            // The smoke scenario has no friction windows to index.
            spec(
                &dir.0,
                "badindex.toml",
                "[grid]\n\"friction.windows[1].mu\" = [0.1, 0.2]\n",
            ),
            vec![],
            "`friction.windows` does not exist",
        ),
        (
            spec(&dir.0, "ok.toml", GRID),
            vec!["--shard", "3/3"],
            "0 <= K < N",
        ),
        (
            spec(&dir.0, "ok2.toml", GRID),
            vec!["--shard", "slurm"],
            "SLURM_ARRAY_TASK_ID",
        ),
        (dir.0.join("missing.toml"), vec![], "missing.toml"),
    ];
    for (file, extra, needle) in cases {
        let mut args = vec!["sweep", s(&file), "--out", s(&out), "--quiet"];
        args.extend(extra);
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_evsim"));
        let r = cmd.args(&args).env_remove("SLURM_ARRAY_TASK_ID").output();
        let r = r.unwrap_or_else(|e| panic!("{e}"));
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{file:?}");
        assert_eq!(stderr.lines().count(), 1, "{file:?}: {stderr}");
        assert!(stderr.contains(needle), "{file:?}: {stderr}");
    }
}

/// A run's resolved scenario, run from another folder, gives the same time series; its
/// summary names its inputs with their hashes.
#[test]
fn a_run_records_what_it_was() {
    let dir = scratch("record");
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/accelerate.toml");
    let (first, second) = (dir.0.join("first"), dir.0.join("second"));
    let line = ok(&evsim(&[
        "run",
        s(&base),
        "--out",
        s(&first),
        "--quiet",
        "--set",
        "duration_s=2.0",
        "--set",
        "friction.mu=0.4",
    ]));
    assert!(
        line.starts_with("accelerate (duration_s=2.0, friction.mu=0.4):"),
        "{line}"
    );
    let copy = dir.0.join("copy.toml");
    std::fs::copy(first.join("scenario.resolved.toml"), &copy).unwrap_or_else(|e| panic!("{e}"));
    ok(&evsim(&["run", s(&copy), "--out", s(&second), "--quiet"]));
    let csv = |d: &Path| std::fs::read(d.join("timeseries.csv.gz")).unwrap_or_default();
    assert!(!csv(&first).is_empty());
    assert!(
        csv(&first) == csv(&second),
        "the resolved scenario ran differently"
    );
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(first.join("summary.json")).unwrap_or_default(),
    )
    .unwrap_or_default();
    let p = &summary["provenance"];
    assert_eq!(p["overrides"][1], "friction.mu=0.4");
    let roles: Vec<&str> = p["files"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|f| f["role"].as_str())
        .collect();
    assert_eq!(roles, ["scenario", "vehicle", "params"]);
    assert!(
        p["files"][1]["fnv1a64"]
            .as_str()
            .is_some_and(|h| h.len() == 16)
    );
    assert_eq!(p["evsim_version"], env!("CARGO_PKG_VERSION"));
    assert!(p["git_commit"].as_str().is_some_and(|c| !c.is_empty()));
}

/// A Sobol' sample over two ranges: its first four points fill each half and each quarter of
/// both ranges once, and the table has them in the order of the sequence.
#[test]
fn a_sobol_sample_fills_its_ranges() {
    let dir = scratch("sobol");
    let spec = spec(
        &dir.0,
        "sobol.toml",
        "[sample]\nmethod = \"sobol\"\ncount = 4\nseed = 0\nranges.friction.mu = [0.2, 1.0]\nranges.payload_kg = [0.0, 80.0]\n",
    );
    let out = dir.0.join("out");
    ok(&evsim(&["sweep", s(&spec), "--out", s(&out), "--quiet"]));
    let table = rows(&out.join("sweep.csv"));
    let column = |j: usize| -> Vec<f64> {
        table[1..]
            .iter()
            .map(|r| r[j].parse().unwrap_or(f64::NAN))
            .collect()
    };
    let near = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
    assert!(near(&column(2), &[0.2, 0.6, 0.8, 0.4]), "{table:?}");
    assert!(near(&column(3), &[0.0, 40.0, 20.0, 60.0]), "{table:?}");
    assert!(table[1..].iter().all(|r| r[4] == "complete"), "{table:?}");
}

#[test]
fn a_sampled_parameter_file_value_reaches_the_vehicle() {
    // `vehicle_overrides.KEY` samples one value of the parameter file: the resolved scenario
    // holds it as an override, and more drag costs more energy at the same speeds.
    let dir = scratch("param");
    let spec = spec(
        &dir.0,
        "param.toml",
        "[sample]\nmethod = \"sobol\"\ncount = 4\nseed = 0\nranges.\"vehicle_overrides.aero.drag_coefficient\" = [0.3, 0.9]\n",
    );
    let out = dir.0.join("out");
    ok(&evsim(&["sweep", s(&spec), "--out", s(&out), "--quiet"]));
    let table = rows(&out.join("sweep.csv"));
    let energy = table[0]
        .iter()
        .position(|h| h == "energy_wh")
        .unwrap_or(usize::MAX);
    let mut runs: Vec<(f64, f64)> = table[1..]
        .iter()
        .map(|r| {
            let resolved = std::fs::read_to_string(
                out.join("runs").join(&r[1]).join("scenario.resolved.toml"),
            )
            .unwrap_or_default();
            assert!(
                resolved.contains(&format!("\"aero.drag_coefficient = {}\"", r[2])),
                "{resolved}"
            );
            (
                r[2].parse().unwrap_or(f64::NAN),
                r[energy].parse().unwrap_or(f64::NAN),
            )
        })
        .collect();
    runs.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(runs.len(), 4);
    assert!(runs.windows(2).all(|w| w[1].1 > w[0].1), "{runs:?}");
}

#[test]
fn the_paper_unknowns_study_plans_its_runs_and_its_first_one_completes() {
    // The shipped studies: every key reaches the scenario or the parameter file (a friction
    // window and a speed by their indices), and the first run of each completes: an NEDC with
    // S1-A following the speed, and Test 1 with Method 1.
    let dir = scratch("unknowns");
    let (table, resolved) = first_run_of(&dir.0, "paper_unknowns.toml", 224);
    assert!(
        table[0]
            .iter()
            .any(|h| h == "vehicle_overrides.motors.rear.r_c_ohm")
    );
    let sampled: f64 = table[1][col_of(&table, "friction.windows[4].end_s")]
        .parse()
        .unwrap_or(f64::NAN);
    assert!((1042.5..=1065.0).contains(&sampled), "{table:?}");
    let windows = resolved["friction"]["windows"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    assert_eq!(windows.len(), 4, "{resolved}");
    assert_eq!(windows[3]["end_s"].as_float(), Some(sampled));
    assert_eq!(windows[3]["start_s"].as_float(), Some(1035.0));
    // Test 1's: each plateau's two points at one sampled speed.
    let (_, resolved) = first_run_of(&dir.0, "paper_unknowns_test1.toml", 64);
    let points = resolved["reference"]["points"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let speed = |i: usize| points[i][1].as_float().unwrap_or(f64::NAN);
    assert!((10.0..20.0).contains(&speed(2)), "{points:?}");
    assert_eq!(speed(2), speed(3));
    assert!((18.0..28.0).contains(&speed(4)), "{points:?}");
    assert_eq!(speed(4), speed(5));
}

/// Runs the first of the `runs` runs of the shipped study `name` (its shard 0 of `runs`) into
/// `dir`: the shard's table, which says it completed, and the run's resolved scenario.
fn first_run_of(dir: &Path, name: &str, runs: usize) -> (Vec<Vec<String>>, toml::Table) {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/sweeps")
        .join(name);
    let out = dir.join(name);
    let shard = format!("0/{runs}");
    ok(&evsim(&[
        "sweep",
        s(&spec),
        "--out",
        s(&out),
        "--shard",
        &shard,
        "--quiet",
    ]));
    let table = rows(&out.join(format!("sweep.shard-0-of-{runs}.csv")));
    assert_eq!(table.len(), 2, "{table:?}");
    assert_eq!(table[1][col_of(&table, "status")], "complete", "{table:?}");
    let resolved = std::fs::read_to_string(out.join("runs/0000/scenario.resolved.toml"))
        .ok()
        .and_then(|t| toml::from_str(&t).ok())
        .unwrap_or_default();
    (table, resolved)
}

/// The index of column `name` in a table's header row.
fn col_of(table: &[Vec<String>], name: &str) -> usize {
    table[0]
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn sweep_claims_decide_each_point_as_reproduce_does() {
    // Test 1's four methods at the reproduction's own point (friction.mu = 0.807 is test1.toml's)
    // and at a point whose runs all fail: the first point's claims are reproduce's, verdict for
    // verdict; the second is not decided, and says why.
    let dir = scratch("claims");
    let test1 = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/test1.toml");
    let methods = dir.0.join("methods.toml");
    std::fs::write(
        &methods,
        format!(
            "scenario = {:?}\n[grid]\ncontroller.method = [\"m1\", \"m2\", \"m3\", \"m4\"]\nfriction.mu = [0.807, -1.0]\n",
            test1.display().to_string()
        ),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let out = dir.0.join("sweep");
    let run = evsim(&["sweep", s(&methods), "--out", s(&out), "--quiet"]);
    assert_eq!(
        run.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let printed = ok(&evsim(&["sweep", "claims", s(&out), "--by", "friction.mu"]));
    assert!(
        printed.contains("2 points, 1 with every method complete"),
        "{printed}"
    );
    // What the claims compare is no key to group by; a table file is not the sweep's folder.
    let by_method = evsim(&["sweep", "claims", s(&out), "--by", "controller.method"]);
    assert_eq!(by_method.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&by_method.stderr).contains("what the claims compare"));
    let file = evsim(&["sweep", "claims", s(&out.join("sweep.csv"))]);
    assert!(String::from_utf8_lossy(&file.stderr).contains("give the sweep's folder"));
    let reproduced = dir.0.join("reproduced");
    ok(&evsim(&[
        "reproduce",
        "test1",
        "--quiet",
        "--out",
        s(&reproduced),
    ]));
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(reproduced.join("report.json")).unwrap_or_default(),
    )
    .unwrap_or_default();
    let claims = report["claims"].as_array().cloned().unwrap_or_default();
    assert_eq!(claims.len(), 6, "{report}");
    let table = rows(&out.join("claims.csv"));
    assert_eq!(table.len(), 3, "{table:?}");
    let (header, first, second) = (&table[0], &table[1], &table[2]);
    assert_eq!(header[0], "friction.mu");
    assert_eq!(first[0], "0.807");
    for c in &claims {
        let text = c["claim"].as_str().unwrap_or_default();
        let k = header
            .iter()
            .position(|h| h == text)
            .unwrap_or_else(|| panic!("no column for `{text}` in {header:?}"));
        let verdict = if c["reproduced"] == true { "1" } else { "0" };
        assert_eq!(first[k], verdict, "{text}");
        assert_eq!(second[k], "", "{text}");
    }
    assert!(
        second
            .last()
            .is_some_and(|why| why.contains("(m1) is failed")),
        "{second:?}"
    );
    // A time series recompressed in two gzip members (bgzip, pigz) is read whole: the same
    // verdicts. One cut short is not the run its summary describes: its point is undecided.
    let series = out.join("runs/0000/timeseries.csv.gz");
    let text = evsim::series::text_of(&series).unwrap_or_else(|e| panic!("{e}"));
    let gzip = |part: &str| {
        use std::io::Write;
        let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        e.write_all(part.as_bytes())
            .and_then(|()| e.finish())
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let half = text.len() / 2;
    let cut = text[..half].rfind('\n').map_or(0, |i| i + 1);
    let mut members = gzip(&text[..cut]);
    members.extend(gzip(&text[cut..]));
    std::fs::write(&series, members).unwrap_or_else(|e| panic!("{e}"));
    ok(&evsim(&["sweep", "claims", s(&out)]));
    assert_eq!(rows(&out.join("claims.csv")), table);
    std::fs::write(&series, gzip(&text[..cut])).unwrap_or_else(|e| panic!("{e}"));
    let short = evsim(&["sweep", "claims", s(&out)]);
    assert_eq!(short.status.code(), Some(1));
    let reason = rows(&out.join("claims.csv"))[1]
        .last()
        .cloned()
        .unwrap_or_default();
    assert!(reason.contains("the time series is incomplete"), "{reason}");
    // A sweep that varies neither the method nor the strategy has no claims to decide.
    let plain = dir.0.join("plain");
    ok(&evsim(&[
        "sweep",
        s(&spec(&dir.0, "mu.toml", "[grid]\nfriction.mu = [0.5]\n")),
        "--out",
        s(&plain),
        "--quiet",
    ]));
    let bad = evsim(&["sweep", "claims", s(&plain)]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("controller.method"));
}
