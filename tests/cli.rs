//! The command line: the vehicle report, a real run's files, and one clear line with a
//! non-zero exit for each kind of bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn evsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_evsim"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run evsim: {e}"))
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The JSON a successful command printed.
fn json_of(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}"))
}

/// A fresh scratch folder for one test, removed when the test ends.
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The CSV text of the time series in run folder `dir`, decompressed.
fn series_text(dir: &Path) -> String {
    evsim::series::file_in(dir)
        .and_then(|p| evsim::series::text_of(&p))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("evsim-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    Scratch(dir)
}

/// `evsim run SCENARIO --out OUT --quiet EXTRA...`.
fn run_into(scenario: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        scenario.to_str().unwrap_or_default(),
        "--out",
        out.to_str().unwrap_or_default(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    evsim(&args)
}

/// The `summary.json` in a run folder (null if it is missing or unreadable).
fn summary_in(out: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap_or_default();
    serde_json::from_str(&text).unwrap_or_default()
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

/// Asserts failure with exactly one line on stderr that contains every `needle`.
fn assert_one_line_error(out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "expected failure, got success; stderr: {stderr}"
    );
    assert_eq!(
        stderr.trim_end().lines().count(),
        1,
        "not one line: {stderr}"
    );
    assert!(stderr.starts_with("error: "), "{stderr}");
    for n in needles {
        assert!(stderr.contains(n), "`{n}` missing from: {stderr}");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// Copies the preset vehicle into `dir` with `edit` applied to the URDF and parameter text.
fn vehicle_copy(
    dir: &Path,
    edit_urdf: impl Fn(String) -> String,
    edit_params: impl Fn(String) -> String,
) -> PathBuf {
    let read =
        |p: &str| std::fs::read_to_string(repo().join(p)).unwrap_or_else(|e| panic!("{p}: {e}"));
    let urdf = dir.join("car.urdf");
    write(&urdf, &edit_urdf(read("models/three_wheel_ev.urdf")));
    write(
        &dir.join("car.toml"),
        &edit_params(read("models/three_wheel_ev.toml")),
    );
    urdf
}

#[test]
fn vehicle_report_has_mass_cog_wheels_and_both_static_loads() {
    let out = evsim(&[
        "vehicle",
        repo()
            .join("models/three_wheel_ev.urdf")
            .to_str()
            .unwrap_or_default(),
        "--json",
    ]);
    let v = json_of(&out);
    assert!((v["total_mass_kg"].as_f64().unwrap_or(0.0) - 350.0).abs() < 1e-9);
    assert!((v["cog_height_m"].as_f64().unwrap_or(0.0) - 0.65).abs() < 1e-5);
    let wheels = v["wheels"].as_array().cloned().unwrap_or_default();
    assert_eq!(wheels.len(), 3);
    assert_eq!(wheels[2]["joint"], "spin_rear");
    assert_eq!(wheels[2]["gear_ratio"], 5.033);
    for w in &wheels {
        let statics = w["static_load_statics_n"].as_f64().unwrap_or(0.0);
        let physics = w["static_load_physics_n"].as_f64().unwrap_or(0.0);
        assert!((physics / statics - 1.0).abs() < 0.01, "{w}");
    }
    // Lateral data by hand from the URDF: wheelbase l_f + l_r of Table A1, the front track,
    // and I_z about the COG (x = -0.678 m) by the parallel-axis theorem: chassis 162.2 +
    // 310·0.032097², knuckles 0.01 + 3(0.678² + 0.55²), front wheels 0.34235 + 12(0.678² +
    // 0.55²), rear wheel 0.5275 + 10·1.039².
    let num = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    assert!((num("wheelbase_m") - 1.717).abs() < 1e-9);
    assert!((num("front_track_m") - 1.1).abs() < 1e-9 && num("rear_track_m") == 0.0);
    let front = 0.678_f64.powi(2) + 0.55_f64.powi(2);
    let iz = 162.2
        + 310.0 * 0.032097_f64.powi(2)
        + 2.0 * (0.01 + 3.0 * front)
        + 2.0 * (0.34235 + 12.0 * front)
        + 0.5275
        + 10.0 * 1.039_f64.powi(2);
    assert!((num("yaw_inertia_kgm2") / iz - 1.0).abs() < 1e-5, "{iz}");
    // Cornering stiffness at the static load: μ Z B C with the preset's lateral B = 10, C = 1.3.
    for w in &wheels {
        let z = w["static_load_statics_n"].as_f64().unwrap_or(0.0);
        let c = w["cornering_stiffness_n_per_rad"].as_f64().unwrap_or(0.0);
        assert!((c / (0.8 * z * 13.0) - 1.0).abs() < 1e-9, "{w}");
    }
    // The EMS gains a scenario gets by default: the paper's, exactly, for Table A1.
    let ems = &v["ems"];
    assert_eq!(ems["gain_scale"], 1.0);
    assert_eq!(ems["default_gains"]["j_n_kgm2"], 34.0);
    assert_eq!(ems["default_gains"]["k_w"], 2500.0);
    assert_eq!(ems["certified"], true);
    assert!((ems["equivalent_inertia_kgm2"].as_f64().unwrap_or(0.0) - 30.491184544).abs() < 1e-9);
    assert!(
        (ems["nominal_loop"]["crossover_radps"]
            .as_f64()
            .unwrap_or(0.0)
            - 23.94)
            .abs()
            < 0.01
    );
    let text = evsim(&[
        "vehicle",
        repo()
            .join("models/three_wheel_ev.urdf")
            .to_str()
            .unwrap_or_default(),
    ]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(text.contains("350.000 kg"));
    assert!(
        text.contains("EMS default gains J_n 34.0000 kg m², K_f 0.8, τ_f 0.05 s, K_w 2500.00"),
        "{text}"
    );
    assert!(text.contains("Proposition 4: certified"), "{text}");
}

#[test]
fn run_writes_timeseries_and_summary_that_agree() {
    let dir = scratch("run");
    let out = run_into(
        &repo().join("scenarios/accelerate.toml"),
        &dir,
        &["--set", "duration_s=12"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("summary.json")).unwrap_or_default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let text = series_text(&dir);
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map(|h| h.iter().map(String::from).collect())
        .unwrap_or_default();
    for col in [
        "t_s",
        "v_ref_mps",
        "vx_mps",
        "ax_mps2",
        "x_m",
        "e_wh",
        "e_batt_wh",
        "soc",
        "i_batt_a",
        "v_batt_v",
        "derate_factor",
        "mu3",
        "omega_w3_radps",
        "omega_m3_radps",
        "lambda3",
        "fz3_n",
        "fx3_n",
        "torque_m3_nm",
        "k3",
        "iod3_a",
        "id3_a",
        "iq3_a",
        "p_in3_w",
        "p_cu3_w",
        "p_fe3_w",
        "u3_v",
    ] {
        assert!(header.iter().any(|h| h == col), "missing column {col}");
    }
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or(0);
    let rows: Vec<Vec<f64>> = reader
        .records()
        .map(|r| {
            r.map(|r| r.iter().map(|f| f.parse().unwrap_or(f64::NAN)).collect())
                .unwrap_or_default()
        })
        .collect();
    // 0.01 s logging over 12 s, plus the row at t = 0.
    assert_eq!(rows.len(), 1201);
    let last = &rows[rows.len() - 1];
    assert!((last[col("t_s")] - 12.0).abs() < 1e-9);
    // Equal at the 9 significant digits the file keeps.
    let e_summary = summary["energy_wh"].as_f64().unwrap_or(0.0);
    assert!((last[col("e_wh")] - e_summary).abs() <= 5e-9 * e_summary.abs());
    // The logged powers, integrated at the log rate, give the energy integrated every step.
    let p_cols: Vec<usize> = (1..=3).map(|i| col(&format!("p_in{i}_w"))).collect();
    let t = col("t_s");
    let mut integral_wh = 0.0;
    for w in rows.windows(2) {
        let p0: f64 = p_cols.iter().map(|c| w[0][*c]).sum();
        let p1: f64 = p_cols.iter().map(|c| w[1][*c]).sum();
        integral_wh += 0.5 * (p0 + p1) * (w[1][t] - w[0][t]) / 3600.0;
    }
    let e = last[col("e_wh")];
    assert!((integral_wh / e - 1.0).abs() < 0.01, "{integral_wh} vs {e}");
    assert!(summary["real_time_factor"].as_f64().unwrap_or(0.0) > 0.0);
}

#[test]
fn every_time_series_format_holds_the_same_run() {
    let dir = scratch("formats");
    let scenario = repo().join("scenarios/accelerate.toml");
    // 12 s at 0.01 s: 1201 rows, more than one Parquet row group of 1024.
    let run = |name: &str, extra: &[&str]| {
        let out_dir = dir.join(name);
        let mut args = vec!["--set", "duration_s=12"];
        args.extend_from_slice(extra);
        let out = run_into(&scenario, &out_dir, &args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        // The format is output, not part of what the run is: the name leaves it out.
        let line = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(line.starts_with("accelerate (duration_s=12):"), "{line}");
        let series: Vec<String> = std::fs::read_dir(&out_dir)
            .map(|d| d.filter_map(Result::ok))
            .into_iter()
            .flatten()
            .filter_map(|e| e.file_name().into_string().ok())
            .filter(|n| n.starts_with("timeseries"))
            .collect();
        (out_dir, series)
    };
    let (gz, files) = run("default", &[]);
    assert_eq!(files, ["timeseries.csv.gz"]);
    let (csv, files) = run("csv", &["--format", "csv"]);
    assert_eq!(files, ["timeseries.csv"]);
    let (parquet, files) = run("parquet", &["--set", "log_format=parquet"]);
    assert_eq!(files, ["timeseries.parquet"]);
    // The compressed file holds exactly the plain one.
    let text = std::fs::read_to_string(csv.join("timeseries.csv")).unwrap_or_default();
    assert!(text.len() > 100_000 && series_text(&gz) == text);
    // Parquet keeps the full values: the CSV's are they, rounded to 9 significant digits and
    // 9 decimals.
    let read = |d: &Path| {
        let path = evsim::series::file_in(d).unwrap_or_else(|e| panic!("{e}"));
        evsim::series::Series::read(&path).unwrap_or_else(|e| panic!("{e}"))
    };
    let (c, p) = (read(&csv), read(&parquet));
    let header = text.lines().next().unwrap_or_default();
    assert!(header.split(',').count() > 30);
    for name in header.split(',') {
        let (a, b) = (
            c.col(name).unwrap_or_else(|e| panic!("{e}")),
            p.col(name).unwrap_or_else(|e| panic!("{e}")),
        );
        assert_eq!(a.len(), 1201, "{name}");
        assert_eq!(a.len(), b.len(), "{name}");
        for (x, y) in a.iter().zip(b) {
            assert!(
                (x - y).abs() <= 5.000_001e-9 * y.abs() + 5.000_001e-10,
                "{name}: {x} vs {y}"
            );
        }
    }
    // A format that does not exist is named, with the ones that do.
    let out = run_into(&scenario, &dir.join("bad"), &["--set", "log_format=xml"]);
    assert_one_line_error(&out, &["log_format", "xml", "csv.gz", "parquet"]);
    let out = run_into(&scenario, &dir.join("bad2"), &["--format", "xml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("csv.gz, csv, parquet"));
}

#[test]
fn missing_urdf() {
    let out = evsim(&["vehicle", "/nonexistent/car.urdf"]);
    assert_one_line_error(&out, &["/nonexistent/car.urdf", "cannot read"]);
    // With --json the error is also JSON on stdout.
    let out = evsim(&["vehicle", "/nonexistent/car.urdf", "--json"]);
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    assert!(
        v["error"]
            .as_str()
            .unwrap_or("")
            .contains("/nonexistent/car.urdf"),
        "{v}"
    );
}

#[test]
fn malformed_urdf() {
    let dir = scratch("badxml");
    let urdf = vehicle_copy(&dir, |u| u.replace("</robot>", ""), |p| p);
    assert_one_line_error(
        &evsim(&["vehicle", urdf.to_str().unwrap_or_default()]),
        &["car.urdf"],
    );
}

#[test]
fn negative_mass() {
    let dir = scratch("mass");
    let urdf = vehicle_copy(
        &dir,
        |u| u.replace("<mass value=\"310.0\"/>", "<mass value=\"-310.0\"/>"),
        |p| p,
    );
    assert_one_line_error(
        &evsim(&["vehicle", urdf.to_str().unwrap_or_default()]),
        &["car.urdf", "link[chassis].inertial.mass", "-310"],
    );
}

#[test]
fn zero_wheel_radius() {
    let dir = scratch("radius");
    let urdf = vehicle_copy(
        &dir,
        |u| u.replacen("radius=\"0.27\"", "radius=\"0\"", 1),
        |p| p,
    );
    assert_one_line_error(
        &evsim(&["vehicle", urdf.to_str().unwrap_or_default()]),
        &[
            "car.urdf",
            "link[wheel_fl].collision.cylinder.radius",
            "= 0",
        ],
    );
}

#[test]
fn joint_that_does_not_exist() {
    let dir = scratch("joint");
    let urdf = vehicle_copy(
        &dir,
        |u| u,
        |p| p.replace("joint = \"spin_rear\"", "joint = \"spin_back\""),
    );
    assert_one_line_error(
        &evsim(&["vehicle", urdf.to_str().unwrap_or_default()]),
        &["car.toml", "wheels[3].joint", "spin_back", "no such joint"],
    );
}

#[test]
fn unknown_field_and_bad_value_in_params() {
    let dir = scratch("params");
    let urdf = vehicle_copy(
        &dir,
        |u| u,
        |p| {
            p.replace(
                "capacity_ah = 60.0",
                "capacity_ah = 60.0\ncapacity_wh = 1.0",
            )
        },
    );
    assert_one_line_error(
        &evsim(&["vehicle", urdf.to_str().unwrap_or_default()]),
        &["car.toml", "capacity_wh", "line"],
    );
    let urdf = vehicle_copy(
        &dir,
        |u| u,
        |p| p.replace("r_a_ohm = 0.082", "r_a_ohm = -0.082"),
    );
    assert_one_line_error(
        &evsim(&["vehicle", urdf.to_str().unwrap_or_default()]),
        &["car.toml", "motors.rear.r_a_ohm", "-0.082"],
    );
}

#[test]
fn scenario_errors() {
    let dir = scratch("scenario");
    let out_dir = dir.join("out");
    let vehicle = repo().join("models/three_wheel_ev.urdf");
    let run = |text: &str| {
        let file = dir.join("s.toml");
        write(
            &file,
            &text.replace("VEHICLE", vehicle.to_str().unwrap_or_default()),
        );
        run_into(&file, &out_dir, &["--force"])
    };
    let good = "vehicle = \"VEHICLE\"\nduration_s = 0.1\n[reference]\npoints = [[0.0, 0.0]]\n[friction]\nmu = 0.8\n[controller]\nkind = \"coast\"\n";
    assert!(run(good).status.success());
    assert_one_line_error(
        &run(&good.replace("mu = 0.8", "mu = 0.8\nmux = 1")),
        &["s.toml", "mux"],
    );
    assert_one_line_error(
        &run(&good.replace("duration_s = 0.1", "duration_s = -1")),
        &["s.toml", "duration_s", "-1"],
    );
    assert_one_line_error(
        &run(&good.replace("\"coast\"", "\"warp\"")),
        &["s.toml", "warp"],
    );
    assert_one_line_error(
        &run(&good.replace("points = [[0.0, 0.0]]", "cycle = \"nedx\"")),
        &["s.toml", "reference.cycle", "nedx", "nedc"],
    );
    // A cycle file with a bad row names the file and the line.
    write(&dir.join("bad.csv"), "time_s,speed_mps\n0,0\n1,abc\n");
    assert_one_line_error(
        &run(&good.replace("points = [[0.0, 0.0]]", "cycle = \"bad.csv\"")),
        &["bad.csv", "line 3", "speed_mps"],
    );
    let file = dir.join("s.toml");
    write(
        &file,
        &good.replace("VEHICLE", vehicle.to_str().unwrap_or_default()),
    );
    let out = run_into(&file, &out_dir, &["--force", "--set", "nokey"]);
    assert_one_line_error(&out, &["--set nokey", "key=value"]);
    // A bad value from an override is blamed on the override, not on the file.
    let set = |assignment: &str| run_into(&file, &out_dir, &["--force", "--set", assignment]);
    assert_one_line_error(&set("friction.mu=abc"), &["--set friction.mu=abc", "f64"]);
    assert_one_line_error(
        &set("friction.mu=-1"),
        &["--set friction.mu=-1", "field `friction.mu` = -1"],
    );
    assert_one_line_error(
        &set("vehicle_overrides=[\"motors.rear.r_a_ohm = -1\"]"),
        &["vehicle override `motors.rear.r_a_ohm = -1`", "> 0"],
    );

    // Suspicious but valid values: a warning on stderr, and the run goes on.
    let out = run(&good.replace("mu = 0.8", "mu = 2.0").replace(
        "duration_s = 0.1",
        "duration_s = 0.1\nlog_every_s = 0.0125\ncontrol_period_s = 0.001",
    ));
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("warning") && stderr.contains("friction.mu = 2"),
        "{stderr}"
    );
    assert!(
        stderr.contains("log_every_s = 0.0125 is not a multiple"),
        "{stderr}"
    );
    let out = run(&good.replace(
        "points = [[0.0, 0.0]]",
        "points = [[0.0, 0.0], [0.1, 90.0]]",
    ));
    assert!(String::from_utf8_lossy(&out.stderr).contains("km/h"));
    let out = run(&format!(
        "{good}[steering]\nsteering_ratio = 12.0\n[physics]\nsteering = \"servo\"\n"
    ));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("[steering] has no effect without a [driver]"),
        "{stderr}"
    );
    assert!(stderr.contains("solver_iterations = 4"), "{stderr}");
    assert_one_line_error(
        &run(&good.replace("duration_s = 0.1", "duration_s = 1e30")),
        &["s.toml", "duration_s", "never end"],
    );

    // A control period outside [1e-5, 0.005] s gives nonsense: refused with the range.
    assert_one_line_error(
        &run(&good.replace(
            "duration_s = 0.1",
            "duration_s = 10\ncontrol_period_s = 5\nlog_every_s = 5",
        )),
        &["s.toml", "control_period_s", "5", "0.005"],
    );

    // Steering, paths and roads.
    let with = |extra: &str| run(&format!("{good}{extra}"));
    assert!(with("[driver]\nkind = \"lane_keeping\"\n").status.success());
    assert_one_line_error(
        &with("[driver]\nkind = \"lane_keeping\"\n[physics]\nsteering = \"rigid\"\n"),
        &["s.toml", "physics.steering", "rigid", "kinematic"],
    );
    assert_one_line_error(
        &with("[driver]\nkind = \"stanley\"\ngain = -1.0\n"),
        &["s.toml", "driver.gain", "-1"],
    );
    assert_one_line_error(
        &with("[steering]\nsteering_ratio = 0.0\n"),
        &["s.toml", "steering.steering_ratio", "0"],
    );
    assert_one_line_error(
        &with("[path]\nsegments = [{ type = \"arc\", length_m = 10.0, radius_m = 0.0 }]\n"),
        &["s.toml", "path.segments[1].radius_m", "0"],
    );
    assert_one_line_error(
        &with("[surface]\ngrade_percent = 300.0\n"),
        &["s.toml", "surface.grade_percent", "300"],
    );
    assert_one_line_error(
        &run(&good.replace(
            "mu = 0.8\n",
            "mu = 0.8\n[[friction.windows]]\nregion = { rectangle = { min_m = [1.0, 0.0], max_m = [0.0, 1.0] } }\nmu = 0.1\n",
        )),
        &["s.toml", "friction.windows[1].region", "min"],
    );
    assert_one_line_error(
        &with("[driver]\nkind = \"open_loop\"\nfile = \"missing.csv\"\n"),
        &["missing.csv"],
    );
    write(&dir.join("steer.csv"), "time_s,steer_rad\n0,0\n1,x\n");
    assert_one_line_error(
        &with("[driver]\nkind = \"open_loop\"\nfile = \"steer.csv\"\n"),
        &["steer.csv", "line 3"],
    );
}

#[test]
fn a_rollover_stops_the_run_with_a_summary_and_a_non_zero_exit() {
    // A 0.35 rad steer at 20 m/s tips the three-wheeler over.
    let dir = scratch("rollover");
    write(
        &dir.join("steer.csv"),
        "time_s,steer_rad\n0,0\n0.5,0\n0.6,0.35\n",
    );
    let vehicle = repo().join("models/three_wheel_ev.urdf");
    let file = dir.join("roll.toml");
    write(
        &file,
        &format!(
            "vehicle = \"{}\"\nduration_s = 5.0\ninitial_speed_mps = 20.0\n[reference]\npoints = [[0.0, 20.0]]\n[friction]\nmu = 0.9\n[controller]\nkind = \"speed_pi\"\n[driver]\nkind = \"open_loop\"\nfile = \"steer.csv\"\n",
            vehicle.display()
        ),
    );
    let out_dir = dir.join("out");
    let out = run_into(&file, &out_dir, &[]);
    assert_one_line_error(&out, &["rollover", "roll"]);
    let summary = summary_in(&out_dir);
    assert_eq!(summary["status"], "diverged", "{summary}");
    let t_roll = summary["rollover"]["t_s"].as_f64().unwrap_or(f64::NAN);
    let t_lift = summary["wheel_lift"]["t_s"].as_f64().unwrap_or(f64::NAN);
    // The inner (left) front wheel lifts first, then the vehicle rolls over, well before 5 s.
    assert_eq!(summary["wheel_lift"]["wheel"], 1);
    assert!(t_lift > 0.5 && t_lift < t_roll && t_roll < 2.0, "{summary}");
    assert!((summary["duration_s"].as_f64().unwrap_or(0.0) - t_roll).abs() < 1e-9);
    // The time series ends at the step that stopped the run.
    let series = series_text(&out_dir);
    let last_t: f64 = series
        .lines()
        .last()
        .and_then(|l| l.split(',').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or(f64::NAN);
    assert!((last_t - t_roll).abs() < 1e-9, "{last_t} vs {t_roll}");
}

#[test]
fn a_runaway_wheel_stops_the_run() {
    // Test 1's Method 1 without its drive limits winds the rear wheel up on the ice, given a
    // pack that can deliver it (0.1 mΩ: V_oc²/(4R) = 33 MW; the preset's 40 kW would hold it).
    let dir = scratch("runaway");
    let out_dir = dir.join("out");
    let out = run_into(
        &repo().join("scenarios/test1.toml"),
        &out_dir,
        &[
            "--set",
            "controller.method=\"m1\"",
            "--set",
            "vehicle_overrides=[\"battery.internal_resistance_ohm = 0.0001\"]",
        ],
    );
    assert_one_line_error(&out, &["wheel 3 ran away", "150 m/s"]);
    let summary = summary_in(&out_dir);
    assert_eq!(summary["status"], "diverged", "{summary}");
    assert!(
        summary["stop_reason"]
            .as_str()
            .unwrap_or("")
            .contains("ran away")
    );
}

#[test]
fn an_empty_battery_stops_the_run() {
    let dir = scratch("battery");
    let out_dir = dir.join("out");
    let out = run_into(
        &repo().join("scenarios/accelerate.toml"),
        &out_dir,
        &[
            "--set",
            "vehicle_overrides=[\"battery.capacity_ah = 0.02\"]",
        ],
    );
    assert_one_line_error(&out, &["battery is empty"]);
    // From SOC 0.9 to 0 a 0.02 Ah pack delivers 0.02 Ah times the mean open-circuit voltage
    // of the preset's table over [0, 0.9] (piecewise linear: 93.47 V), 1.8694 Wh, of which the
    // motors get all but the I²R loss.
    let summary = summary_in(&out_dir);
    let delivered = summary["battery_energy_wh"].as_f64().unwrap_or(f64::NAN);
    assert!(
        (delivered / (0.02 * 93.47) - 1.0).abs() < 0.005,
        "{summary}"
    );
    assert!(summary["energy_wh"].as_f64().unwrap_or(f64::NAN) < delivered);
    // A pack whose open-circuit voltage is at its floor (114.8 V at SOC 0.9) could deliver
    // nothing: refused before the run.
    let floor_dir = dir.join("floor");
    let out = run_into(
        &repo().join("scenarios/accelerate.toml"),
        &floor_dir,
        &[
            "--set",
            "vehicle_overrides=[\"battery.min_terminal_voltage_v = 114.8\"]",
        ],
    );
    assert_one_line_error(
        &out,
        &["battery.min_terminal_voltage_v", "114.8", "initial_soc"],
    );
    assert_eq!(summary_in(&floor_dir)["status"], "failed");
}

#[test]
fn the_summary_reports_what_each_motor_needed_and_the_limits_it_hit() {
    // Table A1's rear motor behind the 118 V the pack has at most: its back-EMF
    // ω_e Ψ_a = 10 · 0.181 · 5.033 v/0.27 passes 118 V at 3.5 m/s (337 V at 10 m/s), so above
    // that it delivers no torque and is over its voltage limit even so. The front motors are
    // held to 40 A and the pack to a 30 A discharge, so the motors are derated to it too.
    let dir = scratch("limits");
    let out = run_into(
        &repo().join("scenarios/accelerate.toml"),
        &dir,
        &[
            "--set",
            "vehicle_overrides=[\"motors.rear.voltage_limit_v = 118.0\", \"motors.front.current_limit_a = 40.0\", \"battery.max_discharge_current_a = 30.0\"]",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning: accelerate: the motors were derated to the battery's limits for"),
        "{stderr}"
    );
    let summary = summary_in(&dir);
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    assert_eq!(summary["battery_limited"], serde_json::json!(true));
    assert!(num(&summary["battery_limited_s"]) > 1.0, "{summary}");
    assert!(num(&summary["min_derate_factor"]) < 1.0, "{summary}");
    let motors = summary["motors"].as_array().cloned().unwrap_or_default();
    let wheels: Vec<u64> = motors.iter().filter_map(|m| m["wheel"].as_u64()).collect();
    assert_eq!(wheels, [1, 2, 3]);
    for front in &motors[..2] {
        assert!(num(&front["current_limited_s"]) > 1.0, "{front}");
        assert!(num(&front["peak_current_a"]) <= 40.0 + 1e-9, "{front}");
        assert!(num(&front["peak_current_needed_a"]) > 40.0, "{front}");
        assert_eq!(num(&front["voltage_limited_s"]), 0.0);
    }
    let rear = &motors[2];
    assert!(num(&rear["voltage_limited_s"]) > 10.0, "{rear}");
    assert!(num(&rear["peak_voltage_v"]) > 300.0, "{rear}");
    assert!(num(&rear["peak_voltage_needed_v"]) >= num(&rear["peak_voltage_v"]));
    for m in &motors {
        assert_eq!(num(&m["torque_limited_s"]), 0.0);
        assert_eq!(num(&m["power_limited_s"]), 0.0);
    }
    // The time series shows the pack's current within its limit and the derating.
    let text = series_text(&dir);
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header = reader.headers().cloned().unwrap_or_default();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    let (i_batt, derate, u3) = (col("i_batt_a"), col("derate_factor"), col("u3_v"));
    let rows: Vec<csv::StringRecord> = reader.records().map_while(Result::ok).collect();
    let value = |r: &csv::StringRecord, c: usize| r[c].parse::<f64>().unwrap_or(f64::NAN);
    assert!(rows.iter().all(|r| value(r, i_batt) <= 30.0 + 1e-9));
    assert!(rows.iter().any(|r| value(r, derate) < 1.0));
    assert!(rows.iter().any(|r| value(r, u3) > 300.0));
}

#[test]
fn passivity_certificate_exit_codes() {
    let ok = evsim(&["passivity"]);
    assert_eq!(ok.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&ok.stdout).contains("CERTIFIED"));
    let json = evsim(&["passivity", "--json"]);
    let v = json_of(&json);
    assert_eq!(v["certified"], true);
    // K_f ≥ 1 makes F unstable; a C_w whose real part goes negative is not passive.
    assert_eq!(evsim(&["passivity", "--kf", "1.2"]).status.code(), Some(2));
    assert_eq!(
        evsim(&["passivity", "--cw-num", "1", "--cw-den", "1,1,1"])
            .status
            .code(),
        Some(2)
    );
    // The paper's C_w given as coefficients certifies like the gains.
    assert_eq!(
        evsim(&["passivity", "--cw-num", "125,500", "--cw-den", "0.15,1"])
            .status
            .code(),
        Some(0)
    );
    assert_one_line_error(
        &evsim(&["passivity", "--cw-num", "1,2,3", "--cw-den", "1,1"]),
        &["--cw-num", "improper"],
    );
    assert_one_line_error(
        &evsim(&["passivity", "--q-num", "1"]),
        &["--q-num", "--q-den"],
    );
}

#[test]
fn optimality_gap_is_small_and_never_negative() {
    let out = evsim(&[
        "optimality",
        "--json",
        "--vehicle",
        repo()
            .join("models/three_wheel_ev.urdf")
            .to_str()
            .unwrap_or_default(),
    ]);
    let v = json_of(&out);
    let rows = v["rows"].as_array().cloned().unwrap_or_default();
    assert_eq!(rows.len(), 49);
    for r in rows {
        let gap = r["gap_w"].as_f64().unwrap_or(f64::NAN);
        // The exact optimum is never worse than the practical algorithm (gap ≥ 0, true by
        // construction of the solver), and the approximation (29) costs below 0.2 % (README).
        assert!(gap >= 0.0, "{r}");
        assert!(r["gap_pct"].as_f64().unwrap_or(f64::NAN) < 0.2, "{r}");
    }
}

#[test]
fn bench_runs_and_reports_its_measures() {
    // Only that the benchmark works: timings are never asserted.
    let dir = scratch("bench");
    let out = evsim(&[
        "bench",
        "--scenario",
        repo()
            .join("scenarios/test2.toml")
            .to_str()
            .unwrap_or_default(),
        "--set",
        "duration_s=2",
        "--out",
        dir.to_str().unwrap_or_default(),
        "--json",
    ]);
    let v = json_of(&out);
    assert_eq!(v["steps"], 2000);
    for key in [
        "wall_s",
        "real_time_factor",
        "us_per_step",
        "bare_rapier_us_per_step",
        "overhead_ratio",
        "bare_rapier_forced_us_per_step",
        "overhead_vs_forced_ratio",
    ] {
        assert!(v[key].as_f64().is_some_and(|x| x > 0.0), "{key}: {v}");
    }
    // CPU time where Linux reports it.
    let cpu = &v["cpu_us_per_step"];
    assert!(
        cpu.is_null() || cpu.as_f64().is_some_and(|x| x > 0.0),
        "{v}"
    );
    // The preset's knuckles are rigid by default: chassis and three wheels on three spin joints.
    assert_eq!(
        (v["bodies"].as_u64(), v["joints"].as_u64()),
        (Some(4), Some(3))
    );
    assert!(dir.join("timeseries.csv.gz").exists());
}

#[test]
fn readme_documents_every_output_column_with_its_unit() {
    use evsim_sim::output::{COLUMNS, SUSPENSION_COLUMNS, VECTORING_COLUMNS, WHEEL_COLUMNS};
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap_or_default();
    // Rows of the column table: | `name`, `name` | unit | meaning |
    let rows: Vec<(String, String)> = readme
        .lines()
        .filter(|l| l.starts_with("| `"))
        .filter_map(|l| {
            let cells: Vec<&str> = l.split(" | ").collect();
            (cells.len() >= 3).then(|| (cells[0].to_string(), cells[1].replace('–', "-")))
        })
        .collect();
    let names = COLUMNS
        .iter()
        .map(|c| (c.name, c.unit))
        .chain(WHEEL_COLUMNS.iter().map(|c| (c.name, c.unit)))
        .chain(SUSPENSION_COLUMNS.iter().map(|c| (c.name, c.unit)))
        .chain(VECTORING_COLUMNS.iter().map(|c| (c.name, c.unit)));
    for (name, unit) in names {
        let quoted = format!("`{name}`");
        let row = rows.iter().find(|(names, _)| names.contains(&quoted));
        match row {
            Some((_, documented)) => assert_eq!(documented, unit, "unit of {name}"),
            None => panic!("README's column table lacks {name}"),
        }
    }
}

#[test]
fn sigint_stops_a_run_cleanly_with_exit_130() {
    let dir = scratch("sigint");
    let out_dir = dir.join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_evsim"))
        .args(["run", "--quiet", "--out"])
        .arg(&out_dir)
        .arg(repo().join("scenarios/test2.toml"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run evsim: {e}"));
    // Wait until it has logged something (its handler is installed before it starts to log),
    // then interrupt it mid-run.
    let partial = out_dir.join("timeseries.csv.gz.partial");
    let logged = (0..2400).any(|_| {
        std::thread::sleep(std::time::Duration::from_millis(25));
        std::fs::metadata(&partial).is_ok_and(|m| m.len() > 20_000)
    });
    assert!(logged, "the run logged nothing in 60 s");
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    assert!(killed.is_ok_and(|s| s.success()));
    let out = child.wait_with_output().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = summary_in(&out_dir);
    assert_eq!(summary["status"], "interrupted", "{summary}");
    let t_end = summary["duration_s"].as_f64().unwrap_or(f64::NAN);
    assert!(t_end > 0.0 && t_end < 1180.0, "{summary}");
    // The time series is whole (the gzip stream ends): every row complete, the last one at the
    // stop, no partial file.
    let series = series_text(&out_dir);
    let mut lines = series.lines();
    let width = lines.next().map_or(0, |h| h.split(',').count());
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() > 10 && rows.iter().all(|r| r.split(',').count() == width));
    let last_t: f64 = rows
        .last()
        .and_then(|r| r.split(',').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or(f64::NAN);
    assert!((last_t - t_end).abs() < 1e-9, "{last_t} vs {t_end}");
    let left: Vec<_> = std::fs::read_dir(&out_dir)
        .map(|d| d.filter_map(Result::ok).map(|e| e.file_name()).collect())
        .unwrap_or_default();
    // Summary, time series, resolved scenario, marker: no `.partial` left.
    assert_eq!(left.len(), 4, "{left:?}");
}

#[test]
fn a_non_empty_output_folder_is_refused_unless_forced() {
    let dir = scratch("force");
    let out_dir = dir.join("out");
    let scenario = repo().join("scenarios/accelerate.toml");
    let run = |force: bool| {
        let extra: &[&str] = if force {
            &["--set", "duration_s=0.5", "--force"]
        } else {
            &["--set", "duration_s=0.5"]
        };
        run_into(&scenario, &out_dir, extra)
    };
    // A first run makes the folder; stale files are then left in it.
    assert!(run(false).status.success());
    write(&out_dir.join("summary.json"), "{\"stale\": true}");
    write(&out_dir.join("timeseries.csv.partial"), "t_s\n0\n");
    assert_one_line_error(&run(false), &["not empty", "--force"]);
    assert!(run(true).status.success());
    assert!(!out_dir.join("timeseries.csv.partial").exists());
    let summary = std::fs::read_to_string(out_dir.join("summary.json")).unwrap_or_default();
    assert!(!summary.contains("stale") && out_dir.join("timeseries.csv.gz").exists());
    // A folder evsim did not make is never emptied, even with --force.
    let mine = dir.join("mine");
    std::fs::create_dir_all(&mine).unwrap_or_else(|e| panic!("{e}"));
    write(&mine.join("notes.txt"), "mine");
    let out = run_into(&scenario, &mine, &["--force"]);
    assert_one_line_error(&out, &["not an evsim output folder", ".evsim-output"]);
    assert!(mine.join("notes.txt").exists());
    // A run that cannot start still leaves a summary that says so.
    let bad = run_into(&scenario, &out_dir, &["--force", "--set", "friction.mu=-1"]);
    assert_eq!(bad.status.code(), Some(1));
    let summary = summary_in(&out_dir);
    assert_eq!(summary["status"], "failed", "{summary}");
    assert!(
        summary["error"]
            .as_str()
            .unwrap_or("")
            .contains("friction.mu")
    );
}

#[test]
fn built_in_defaults_do_not_depend_on_the_working_directory() {
    // reproduce, bench, optimality and maneuver read their default scenarios and vehicle from
    // the source tree, so they work from a folder that has no `scenarios/` or `models/`.
    let cwd = scratch("elsewhere");
    let here = |args: &[&str]| -> Output {
        Command::new(env!("CARGO_BIN_EXE_evsim"))
            .current_dir(&*cwd)
            .args(args)
            .output()
            .unwrap_or_else(|e| panic!("cannot run evsim: {e}"))
    };
    let v = json_of(&here(&["optimality", "--json"]));
    assert_eq!(v["rows"].as_array().map(Vec::len), Some(49));
    let v = json_of(&here(&[
        "bench",
        "--set",
        "duration_s=1",
        "--out",
        "bench",
        "--json",
    ]));
    assert_eq!(v["steps"], 1000);
    assert!(cwd.join("bench/timeseries.csv.gz").exists());
    let v = json_of(&here(&[
        "maneuver",
        "step-steer",
        "--out",
        "step",
        "--json",
    ]));
    assert!(v["metrics"].is_object(), "{v}");
    let out = here(&["reproduce", "test1", "--quiet", "--out", "results"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for m in 1..=4 {
        let f = cwd.join(format!("results/test1/m{m}/timeseries.csv.gz"));
        assert!(f.exists(), "{} missing", f.display());
    }
    assert!(cwd.join("results/report.md").exists());
}
