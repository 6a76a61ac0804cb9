//! `evsim maneuver`: each manoeuvre run on the Table A1 vehicle (short versions through
//! `--set`), its metrics against simple independent expectations, one on the four-wheel EV,
//! and one clear error line for each kind of bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use evsim_vehicle::VehicleModel;
use serde_json::Value;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh scratch folder for one test, removed when the test ends.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("evsim-maneuver-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    Scratch(dir)
}

/// `evsim maneuver NAME --out DIR --json ARGS...` from the repository root.
fn maneuver_raw(name: &str, out: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_evsim"))
        .current_dir(repo())
        .args(["maneuver", name, "--json", "--out"])
        .arg(out)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run evsim: {e}"))
}

/// The metrics of a successful manoeuvre, checked against its `maneuver.json`.
fn maneuver(name: &str, out: &Scratch, args: &[&str]) -> Value {
    let o = maneuver_raw(name, &out.0, args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}"));
    let file = std::fs::read_to_string(out.0.join("maneuver.json")).unwrap_or_default();
    let written: Value = serde_json::from_str(&file).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(doc, written);
    let stem = name.replace('-', "_");
    for ext in ["png", "svg"] {
        let fig = out.0.join(format!("{stem}.{ext}"));
        assert!(fig.exists(), "{} missing", fig.display());
    }
    doc["metrics"].clone()
}

fn num(v: &Value, path: &str) -> f64 {
    path.split('.')
        .fold(v, |v, k| &v[k])
        .as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number in {v}"))
}

fn table_a1() -> VehicleModel {
    VehicleModel::load(&repo().join("models/three_wheel_ev.urdf"), None)
        .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn step_steer_gain_is_kinematic_at_low_speed_and_matches_the_steady_circle() {
    let l = table_a1().axle_geometry().wheelbase_m;
    // At 5 m/s and a_y ≈ 1.5 m/s² the tyres barely slip: r/δ → v/L.
    let out = scratch("step5");
    let m = maneuver("step-steer", &out, &["--speed-mps", "5"]);
    let gain = num(&m, "yaw_rate_gain_per_s");
    let v = num(&m, "steady_speed_mps");
    eprintln!("step steer at 5 m/s: {m}");
    assert!(
        (gain / (v / l) - 1.0).abs() < 0.02,
        "{gain} vs v/L = {}",
        v / l
    );
    // Steady circular motion: a_y = v r, whatever the tyre.
    let (ay, r) = (num(&m, "steady_ay_mps2"), num(&m, "steady_yaw_rate_radps"));
    assert!(
        (ay / (v * r) - 1.0).abs() < 0.03,
        "a_y {ay} vs v r {}",
        v * r
    );
    let t = num(&m, "response_time_s");
    assert!(t > 0.0 && t < 1.0, "{t}");
    assert!(num(&m, "overshoot") >= 0.0);

    // The constant-radius run's 1 m/s² turn, and a step steer to the same speed and angle,
    // must reach the same steady yaw gain: two manoeuvres, two post-processings, one vehicle.
    let circle = scratch("circle");
    let c = maneuver(
        "constant-radius",
        &circle,
        &["--set", "ay_step_mps2=0.25", "--set", "max_ay_mps2=1.0"],
    );
    eprintln!("constant radius: {c}");
    let table = c["table"].as_array().cloned().unwrap_or_default();
    assert_eq!(table.len(), 4, "{c}");
    let turn = &table[3];
    let (v_c, r_c, d_c) = (
        num(turn, "speed_mps"),
        num(turn, "speed_mps") / num(turn, "radius_m"),
        num(turn, "road_wheel_angle_rad"),
    );
    let out = scratch("step_c");
    let s = maneuver(
        "step-steer",
        &out,
        &[
            "--speed-mps",
            &format!("{v_c}"),
            "--set",
            &format!("amplitude_rad={d_c}"),
        ],
    );
    let gain = num(&s, "yaw_rate_gain_per_s");
    assert!(
        (gain / (r_c / d_c) - 1.0).abs() < 0.02,
        "step steer {gain} vs circle {}",
        r_c / d_c
    );
    // ISO 4138: the driver held the circle (R within 1 %), δ → L/R as a_y → 0, and the
    // gradient is the slope of the table's excess steer.
    for p in &table {
        assert!((num(p, "radius_m") / 40.0 - 1.0).abs() < 0.01, "{p}");
    }
    let first = &table[0];
    assert!(
        num(first, "excess_steer_rad").abs() < 0.01 * l / 40.0,
        "{first}"
    );
    // All four steps (0.25 … 1 m/s²) count, and K is their least-squares slope, computed here
    // from the table.
    let k = num(&c, "understeer_gradient_rad_per_mps2");
    assert_eq!(c["gradient_points"], 4, "{c}");
    let (x, y): (Vec<f64>, Vec<f64>) = table
        .iter()
        .map(|p| (num(p, "ay_mps2"), num(p, "excess_steer_rad")))
        .unzip();
    let (mx, my) = (x.iter().sum::<f64>() / 4.0, y.iter().sum::<f64>() / 4.0);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    assert!(
        (k - sxy / sxx).abs() < 1e-9 * (sxy / sxx).abs().max(1e-6),
        "{k} vs {}",
        sxy / sxx
    );
}

#[test]
fn constant_radius_finds_its_limit_below_the_rollover_threshold() {
    let out = scratch("limit");
    let c = maneuver(
        "constant-radius",
        &out,
        &["--set", "ay_step_mps2=1.0", "--set", "settle_s=3"],
    );
    let model = table_a1();
    let g = model.axle_geometry();
    let static_ay = 9.81 * g.front_track_m * g.cog_to_rear_axle_m
        / (g.wheelbase_m * 2.0 * model.cog_height_m());
    let held = num(&c, "max_steady_ay_mps2");
    eprintln!("limit: {}", c["limit"]);
    assert!(c["limit"]["reason"].is_string(), "{c}");
    assert!(held >= 2.0 && held < static_ay, "{held} vs {static_ay}");
}

#[test]
fn tip_over_lifts_the_inner_front_wheel_near_the_static_stability_limit_then_rolls() {
    let out = scratch("tip");
    let m = maneuver("tip-over", &out, &[]);
    eprintln!("tip-over: {m}");
    // A tadpole three-wheeler tips about the line from the outer front to the rear contact:
    // a_y = g (t_f l_r / L) / (2 h), for a rigid vehicle on rigid tyres. Tyre and suspension
    // compliance and the roll it allows can only lower it. This is a bound on the manoeuvre's
    // reporting; the threshold itself is validated to 1.5 % against the estimate corrected for
    // compliance in tests/lateral_validation.rs.
    let model = table_a1();
    let g = model.axle_geometry();
    let static_ay = 9.81 * g.front_track_m * g.cog_to_rear_axle_m
        / (g.wheelbase_m * 2.0 * model.cog_height_m());
    for key in ["ay_at_wheel_lift_mps2", "centripetal_ay_at_wheel_lift_mps2"] {
        let ay = num(&m, key);
        assert!(
            ay > 0.75 * static_ay && ay < 1.02 * static_ay,
            "{key} {ay} vs {static_ay}"
        );
    }
    assert_eq!(
        m["wheel_lift"]["wheel"], 1,
        "the inner front wheel of a left turn"
    );
    assert_eq!(m["rollover"], true);
    assert!(num(&m, "rollover_event.t_s") > num(&m, "wheel_lift.t_s"));
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(out.0.join("summary.json")).unwrap_or_default(),
    )
    .unwrap_or(Value::Null);
    assert_eq!(summary["status"], "diverged");
}

#[test]
fn mu_split_braking_with_and_without_abs_on_the_table_a1_vehicle() {
    // ISO 14512 on the trike: full braking from 20 m/s, μ 0.9 left (and under the rear wheel),
    // 0.1 right. The yaw is checked against the tyres' moments at every step in
    // tests/braking.rs; here the manoeuvre's own numbers, against each other.
    let out = scratch("musplit");
    let m = maneuver("mu-split-braking", &out, &[]);
    eprintln!("mu-split: {m}");
    for run in [
        "abs_lane_keeping",
        "abs_no_driver",
        "no_abs_lane_keeping",
        "no_abs_no_driver",
    ] {
        assert_eq!(m[run]["status"], "complete", "{run}: {}", m[run]);
        // Towards the high-μ side (left, positive), and as the logged tyre moments say: the
        // two means are taken from 10 ms samples, so within 0.1 rad/s² (tests/braking.rs
        // checks the same at every step to 5 %).
        let measured = num(&m[run], "initial_yaw_acceleration_radps2");
        let moments = num(&m[run], "mz_tyres_over_iz_radps2");
        assert!(measured > 0.0, "{run}: {measured}");
        assert!(
            (measured - moments).abs() < 0.1,
            "{run}: {measured} vs {moments}"
        );
    }
    // Without ABS the front wheels lock; with it none does (the lane-keeping run drifts back onto
    // the ice under wheel 2), and its yaw-moment build-up delay halves the initial yaw
    // acceleration at least.
    assert!(
        !m["no_abs_no_driver"]["locked_wheels"]
            .as_array()
            .is_none_or(Vec::is_empty)
    );
    for run in ["abs_no_driver", "abs_lane_keeping"] {
        assert_eq!(m[run]["locked_wheels"], serde_json::json!([]), "{run}");
    }
    assert!(
        num(&m, "abs_no_driver.initial_yaw_acceleration_radps2")
            < 0.5 * num(&m, "no_abs_no_driver.initial_yaw_acceleration_radps2")
    );
    let (kept, free) = (
        num(&m, "abs_lane_keeping.max_lateral_deviation_m"),
        num(&m, "abs_no_driver.max_lateral_deviation_m"),
    );
    assert!(
        kept < 0.5 * free,
        "lane keeping {kept} m, no driver {free} m"
    );
}

#[test]
fn straight_braking_reports_abs_efficiency_and_locked_wheels() {
    let out = scratch("straight");
    let m = maneuver("straight-braking", &out, &["--speed-mps", "20"]);
    for surface in ["high_mu", "low_mu"] {
        let (abs, locked) = (
            &m[format!("{surface}_abs")],
            &m[format!("{surface}_no_abs")],
        );
        assert_eq!(abs["status"], "complete");
        assert_eq!(abs["locked_wheels"], serde_json::json!([]), "{abs}");
        assert!(!locked["locked_wheels"].as_array().is_none_or(Vec::is_empty));
        // η without the drag: within what the tyre can give (its peak, f = 1), and ABS at
        // least 0.85 of it; the distance within 10 % of v₀²/(2 MFDD) (the exact hand check,
        // with the pedal's build-up, is in tests/braking.rs).
        let eta = num(abs, "abs_efficiency_without_drag");
        assert!((0.85..=1.0).contains(&eta), "{surface}: η {eta}");
        let d = num(abs, "stopping_distance_m");
        let from_mfdd = 20.0 * 20.0 / (2.0 * num(abs, "mean_deceleration_mps2"));
        assert!(
            (d / from_mfdd - 1.0).abs() < 0.1,
            "{surface}: {d} vs {from_mfdd}"
        );
    }
    // A locked wheel slides at f(−1) = 0.915 of the peak: without ABS η is lower on the dry road.
    assert!(num(&m, "high_mu_no_abs.abs_efficiency") < num(&m, "high_mu_abs.abs_efficiency"));
    // The vehicle without a steer joint is fine here (nothing steers).
    let e = maneuver_raw("straight-braking", &out.0, &["--set", "pedal=1.5"]);
    assert!(!e.status.success());
    assert!(String::from_utf8_lossy(&e.stderr).contains("at most 1"));
}

#[test]
fn sine_with_dwell_with_esc_meets_fmvss_126_where_the_car_without_fails() {
    // The in-wheel-motor car oversteers in FMVSS 126's sine with dwell (yaw-rate ratios up to
    // 0.7 at 2.5–4.5 δ_ref); its ESC, braking the outer front wheel, damps the yaw after the
    // dwell. The series with ESC off is the same as without brakes.
    let out = scratch("swd_esc");
    let m = maneuver(
        "sine-with-dwell",
        &out,
        &[
            "--vehicle",
            "models/four_wheel_iwm_ev.urdf",
            "--set",
            "amplitude_factor=4.0",
        ],
    );
    assert_eq!(m["fmvss126_yaw_ratio_limits_met"], false, "{m}");
    let esc = &m["with_esc"];
    assert_eq!(esc["fmvss126_yaw_ratio_limits_met"], true, "{esc}");
    let off = m["series"].as_array().map_or(0, Vec::len);
    assert_eq!(esc["series"].as_array().map_or(0, Vec::len), off);
}

#[test]
fn double_lane_change_on_the_four_wheel_ev_and_cones_hit_by_a_corner_cutting_driver() {
    // The four-wheel EV: the track is sized from its width over the tyres, and the search finds
    // a passing speed whose run hits no cone while a faster one fails.
    let out = scratch("dlc4");
    let m = maneuver(
        "double-lane-change",
        &out,
        &[
            "--vehicle",
            "models/four_wheel_ev.urdf",
            "--set",
            "speed_tolerance_mps=1.0",
        ],
    );
    eprintln!("four-wheel EV: max passing {}", m["max_passing_speed_mps"]);
    let model = VehicleModel::load(&repo().join("models/four_wheel_ev.urdf"), None)
        .unwrap_or_else(|e| panic!("{e}"));
    let ys: Vec<f64> = model.wheels.iter().map(|w| w.centre_cs.y).collect();
    let spread = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - ys.iter().copied().fold(f64::INFINITY, f64::min);
    let width = num(&m, "vehicle_width_m");
    assert!(
        (width - spread - num(&m, "tyre_width_m")).abs() < 1e-9,
        "{width} vs {spread}"
    );
    let entry = &m["lanes"][0];
    assert!((num(entry, "y_left_m") - num(entry, "y_right_m") - (1.1 * width + 0.25)).abs() < 1e-9);
    let best = num(&m, "max_passing_speed_mps");
    let search = m["search"].as_array().cloned().unwrap_or_default();
    assert!(
        search
            .iter()
            .any(|a| num(a, "speed_mps") == best && a["passed"] == true)
    );
    assert!(
        search.iter().any(|a| a["passed"] == false
            && num(a, "speed_mps") > best
            && num(a, "speed_mps") <= best + 1.0 + 1e-9),
        "{search:?}"
    );

    // The Table A1 vehicle at a walking pace: Stanley on the centre line passes; pure pursuit
    // looking 3 s ahead cuts the corners into the cones.
    for (driver, hits) in [(None, false), (Some("pure_pursuit"), true)] {
        let out = scratch(&format!("dlc3-{hits}"));
        let mut args = vec![
            "--speed-mps",
            "6",
            "--set",
            "speed_min_mps=5",
            "--set",
            "speed_max_mps=6",
            "--set",
            "speed_tolerance_mps=2",
        ];
        let kind;
        if let Some(d) = driver {
            kind = format!("driver.kind=\"{d}\"");
            args.extend(["--set", &kind, "--set", "driver.lookahead_time_s=3.0"]);
        }
        let m = maneuver("double-lane-change", &out, &args);
        let n = num(&m, "cones_hit");
        assert_eq!(n > 0.0, hits, "{driver:?}: {n} cones hit");
    }
}

#[test]
fn sine_with_dwell_reports_ratios_and_ends_its_series_at_a_rollover() {
    // The Table A1 tadpole tips before it spins: FMVSS 126's first amplitude (1.5 times the
    // angle for 0.3 g) at 80 km/h already rolls it over, which ends the series and is
    // reported, not an error.
    let out = scratch("swd");
    let m = maneuver("sine-with-dwell", &out, &[]);
    eprintln!("sine with dwell: {m}");
    assert!((num(&m, "reference_ay_mps2") - 0.3 * 9.80665).abs() < 1e-9);
    let ended = m["series_ended_by"].as_str().unwrap_or("");
    let done = m["series"].as_array().map_or(0, Vec::len);
    assert!(ended.contains("rollover") && done <= 1, "{m}");
    // A small amplitude: a stable vehicle's yaw rate has died out 1.75 s after the steer, and
    // the first steer to the left moves it to the left.
    let out = scratch("swd-small");
    let m = maneuver(
        "sine-with-dwell",
        &out,
        &["--speed-mps", "15", "--set", "amplitude_rad=0.01"],
    );
    let run = &m["series"][0];
    eprintln!("small sine with dwell: {run}");
    assert!(num(run, "peak_yaw_rate_radps") < 0.0);
    assert!(num(run, "yaw_rate_ratio_1_75_s").abs() < 0.2, "{run}");
    assert!(num(run, "yaw_rate_ratio_1_0_s").abs() < 0.35, "{run}");
    assert!(num(run, "lateral_displacement_m") > 0.0, "{run}");
}

#[test]
fn bad_requests_are_one_clear_line() {
    // The Table A1 vehicle with its steering joints left out of the parameter file.
    let dir = scratch("nosteer");
    let _ = std::fs::create_dir_all(&dir.0);
    let text =
        std::fs::read_to_string(repo().join("models/three_wheel_ev.toml")).unwrap_or_default();
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with("steer_joint"))
        .collect();
    let no_steer = dir.0.join("no_steer.toml");
    std::fs::write(&no_steer, kept.join("\n")).unwrap_or_else(|e| panic!("{e}"));
    for (k, (name, args, says)) in [
        ("slalom", vec![], "unknown manoeuvre `slalom`"),
        (
            "step-steer",
            vec!["--set", "amplitde_rad=0.01"],
            "amplitde_rad",
        ),
        (
            "step-steer",
            vec!["--set", "amplitude_rad=big"],
            "must be a number",
        ),
        ("step-steer", vec!["--set", "amplitude_rad"], "KEY=VALUE"),
        ("step-steer", vec!["--set", "friction.mu=-1"], "friction.mu"),
        ("constant-radius", vec!["--speed-mps", "10"], "--speed-mps"),
        (
            "step-steer",
            vec!["--params", no_steer.to_str().unwrap_or_default()],
            "no wheel has a steer_joint",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let out = scratch(&format!("bad{k}"));
        let o = maneuver_raw(name, &out.0, &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name} {args:?}");
        let line = err.lines().find(|l| l.starts_with("error: ")).unwrap_or("");
        assert!(line.contains(says), "{name} {args:?}: {err}");
    }
}

/// The sprung four-wheel EV's files, as `maneuver` arguments.
const SPRUNG: [&str; 4] = [
    "--vehicle",
    "models/four_wheel_ev.urdf",
    "--params",
    "models/four_wheel_ev_sprung.toml",
];

#[test]
fn bump_decays_at_the_bodys_ride_frequencies_and_lifts_no_wheel_on_a_gentle_bump() {
    let model = VehicleModel::load(
        &repo().join("models/four_wheel_ev.urdf"),
        Some(&repo().join("models/four_wheel_ev_sprung.toml")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let sum = model
        .suspension_summary()
        .unwrap_or_else(|| panic!("sprung"));
    // A 1 cm bump, 1 m long, at 5 m/s: the body's free decay after it lies between the front
    // and rear corners' ride frequencies (the heave mode of the coupled body), its damping
    // near the rule's 0.3, and no wheel leaves the road.
    let out = scratch("bump");
    let mut args = SPRUNG.to_vec();
    args.extend([
        "--speed-mps",
        "5",
        "--set",
        "height_m=0.01",
        "--set",
        "length_m=1.0",
    ]);
    let m = maneuver("bump", &out, &args);
    let (f, zeta) = (
        num(&m, "body_bounce_frequency_hz"),
        num(&m, "damping_ratio"),
    );
    eprintln!(
        "bump: {f:.4} Hz (corners {:.3} and {:.3} Hz), ζ {zeta:.3}, min load {:.1} N",
        sum.front.ride_frequency_hz,
        sum.rear.ride_frequency_hz,
        num(&m, "min_wheel_load_n")
    );
    let (lo, hi) = (sum.front.ride_frequency_hz, sum.rear.ride_frequency_hz);
    assert!(f > 0.95 * lo && f < 1.05 * hi, "{f}");
    assert!((0.2..0.45).contains(&zeta), "{zeta}");
    assert!(num(&m, "min_wheel_load_n") > 0.0);
    assert!(num(&m, "peak_body_vertical_acceleration_mps2") > 0.0);
}

#[test]
fn rough_road_weighted_acceleration_doubles_from_class_a_to_b() {
    let run = |class: &str| {
        let out = scratch(&format!("rough_{class}"));
        let mut args = SPRUNG.to_vec();
        args.extend(["--set", class, "--set", "distance_m=200"]);
        maneuver("rough-road", &out, &args)
    };
    let (a, b) = (run("class=1"), run("class=2"));
    let (wa, wb) = (
        num(&a, "iso2631_weighted_rms_mps2"),
        num(&b, "iso2631_weighted_rms_mps2"),
    );
    eprintln!(
        "rough road at 20 m/s: a_w class A {wa:.4}, class B {wb:.4} m/s² (ratio {:.4})",
        wb / wa
    );
    // Four times the PSD, the same phases: twice the response while the car stays linear (on
    // its tyres, off its stops).
    assert!((wb / wa - 2.0).abs() < 0.1, "{wa} {wb}");
    assert_eq!(num(&b, "max_off_ground_share"), 0.0);
    for w in b["wheels"].as_array().into_iter().flatten() {
        let dlc = num(w, "dynamic_load_coefficient");
        assert!(dlc > 0.0 && dlc < 0.5, "{w}");
    }
}
