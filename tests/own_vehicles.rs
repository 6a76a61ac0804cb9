//! Vehicles nobody on the project wrote, end to end as a new user would run them (README,
//! "Your own vehicle"): `evsim vehicle X.urdf --template`, then `evsim run` on a speed profile
//! suited to the vehicle, with the EMS and with the PI speed controller. The energy the motors
//! drew is checked against a quasi-static estimate from the logged speed.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn evsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_evsim"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run evsim: {e}"))
}

fn ok(out: Output, what: &str) -> String {
    assert!(
        out.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A scratch folder removed on drop.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Column `name` of a time series.
fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let Some(k) = header.iter().position(|h| *h == name) else {
        panic!("no column {name}");
    };
    lines
        .map(|l| {
            l.split(',')
                .nth(k)
                .and_then(|v| v.parse().ok())
                .unwrap_or(f64::NAN)
        })
        .collect()
}

/// Runs `urdf` through the template and a speed profile peaking at `top_mps`; returns the
/// motors' energy (Wh) and the quasi-static estimate's traction and net energies (Wh).
fn template_and_run(
    urdf: &Path,
    template_args: &[&str],
    top_mps: f64,
    controller: &str,
) -> (f64, f64, f64) {
    let dir = std::env::temp_dir().join(format!(
        "evsim-own-{}-{}-{}",
        std::process::id(),
        urdf.file_stem().and_then(|s| s.to_str()).unwrap_or("x"),
        controller.split_whitespace().next().unwrap_or("c")
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let scratch = Scratch(dir.clone());
    let params = scratch.0.join("params.toml");
    let urdf_s = urdf.to_str().unwrap_or_default();
    let mut args = vec!["vehicle", urdf_s, "--template"];
    args.extend_from_slice(template_args);
    let text = ok(evsim(&args), "template");
    std::fs::write(&params, &text).unwrap_or_else(|e| panic!("{e}"));
    let params_s = params.to_str().unwrap_or_default();
    // The vehicle as evsim reads it: mass, wheel radii and spin inertias.
    let report: serde_json::Value = serde_json::from_str(&ok(
        evsim(&["vehicle", urdf_s, "--params", params_s, "--json"]),
        "vehicle",
    ))
    .unwrap_or_default();
    let mass = report["total_mass_kg"].as_f64().unwrap_or(f64::NAN);
    let m_eff = mass
        + report["wheels"]
            .as_array()
            .map(|ws| {
                ws.iter()
                    .map(|w| {
                        let r = w["radius_m"].as_f64().unwrap_or(f64::NAN);
                        w["spin_inertia_kgm2"].as_f64().unwrap_or(f64::NAN) / (r * r)
                    })
                    .sum::<f64>()
            })
            .unwrap_or(f64::NAN);
    let params_toml: toml::Value = toml::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
    let aero = &params_toml["aero"];
    let drag = 0.5
        * aero["air_density_kgpm3"].as_float().unwrap_or(f64::NAN)
        * aero["drag_coefficient"].as_float().unwrap_or(f64::NAN)
        * aero["frontal_area_m2"].as_float().unwrap_or(f64::NAN);
    let f_r = params_toml["tyres"]["placeholder"]["rolling_resistance_coefficient"]
        .as_float()
        .unwrap_or(f64::NAN);
    let scenario = scratch.0.join("run.toml");
    let (half, top) = (0.5 * top_mps, top_mps);
    std::fs::write(
        &scenario,
        format!(
            "vehicle = \"{urdf_s}\"\nparams = \"{params_s}\"\n[reference]\npoints = [[0.0, 0.0], [1.0, 0.0], [6.0, {half}], [12.0, {top}], [20.0, {top}], [26.0, 0.0], [28.0, 0.0]]\n[friction]\nmu = 0.8\n[controller]\n{controller}\n"
        ),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let out = scratch.0.join("out");
    ok(
        evsim(&[
            "run",
            scenario.to_str().unwrap_or_default(),
            "--out",
            out.to_str().unwrap_or_default(),
            "--quiet",
        ]),
        "run",
    );
    let csv = evsim::series::file_in(&out)
        .and_then(|p| evsim::series::text_of(&p))
        .unwrap_or_else(|e| panic!("{e}"));
    let (t, v, e) = (
        column(&csv, "t_s"),
        column(&csv, "vx_mps"),
        column(&csv, "e_wh"),
    );
    // Quasi-static: F = m_eff dv/dt + m g f_r + ½ρC_D A v², power F v, between log rows.
    let (mut traction_j, mut net_j) = (0.0, 0.0);
    for k in 1..t.len() {
        let dt = t[k] - t[k - 1];
        let vm = 0.5 * (v[k] + v[k - 1]);
        let force = m_eff * (v[k] - v[k - 1]) / dt + mass * 9.81 * f_r + drag * vm * vm;
        net_j += force * vm * dt;
        traction_j += (force * vm).max(0.0) * dt;
    }
    // The run tracked its profile.
    let v_max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (v_max / top - 1.0).abs() < 0.1,
        "{}: top speed {v_max} m/s against {top}",
        urdf.display()
    );
    (
        e.last().copied().unwrap_or(f64::NAN),
        traction_j / 3600.0,
        net_j / 3600.0,
    )
}

/// The motors' energy lies between the quasi-static net energy (regeneration counted back, no
/// losses) and twice the traction energy (no regeneration, 50 % efficiency).
fn assert_plausible(name: &str, (motors_wh, traction_wh, net_wh): (f64, f64, f64)) {
    eprintln!(
        "{name}: motors {motors_wh:.5} Wh, quasi-static traction {traction_wh:.5} Wh, net {net_wh:.5} Wh"
    );
    assert!(
        motors_wh >= 0.95 * net_wh && motors_wh <= 2.0 * traction_wh,
        "{name}: motors {motors_wh} Wh against quasi-static traction {traction_wh} Wh, net {net_wh} Wh"
    );
}

#[test]
fn pybullet_racecar_runs_from_its_template() {
    let urdf = repo().join("tests/urdf_corpus/racecar/racecar.urdf");
    for controller in ["kind = \"ems\"\nmethod = \"m4\"", "kind = \"speed_pi\""] {
        let result = template_and_run(&urdf, &[], 2.8, controller);
        assert_plausible(&format!("racecar, {controller}"), result);
    }
}

#[test]
fn clearpath_husky_runs_from_its_template() {
    let urdf = repo().join("tests/urdf_corpus/husky/husky_expanded.urdf");
    for controller in ["kind = \"ems\"\nmethod = \"m4\"", "kind = \"speed_pi\""] {
        let result = template_and_run(&urdf, &["--top-speed-kmh", "3.6"], 1.0, controller);
        assert_plausible(&format!("husky, {controller}"), result);
    }
}
