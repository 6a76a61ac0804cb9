//! Steering, roads and drivers in real 3D runs: path followers converging onto a straight line
//! and a circle, the μ-split friction map under each wheel, the first-order step bias of a
//! steady turn, and the road grade against hand statics and dynamics.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use evsim_sim::world::{
    Actuation, PhysicsSettings, SteeringJoints, Surface, VehicleWorld, WheelContact, WorldSetup,
};
use evsim_sim::{Scenario, Simulation};
use evsim_vehicle::VehicleModel;

const G: f64 = 9.81;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn simulation(text: &str, overrides: &[&str]) -> Simulation {
    let file = repo().join("tests/inline.toml");
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let s =
        Scenario::from_str_at(text, Path::new(&file), &overrides).unwrap_or_else(|e| panic!("{e}"));
    Simulation::new(&s).unwrap_or_else(|e| panic!("{e}"))
}

fn scenario_file(name: &str, overrides: &[&str]) -> Simulation {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let s = Scenario::load(&repo().join("scenarios/lateral").join(name), &overrides)
        .unwrap_or_else(|e| panic!("{e}"));
    Simulation::new(&s).unwrap_or_else(|e| panic!("{e}"))
}

/// A 10 m/s run on a straight path, starting 1 m to its left, with the driver `driver`.
const OFFSET_START: &str = r#"
    vehicle = "../models/three_wheel_ev.urdf"
    duration_s = 15.0
    initial_speed_mps = 10.0
    [reference]
    points = [[0.0, 10.0]]
    [friction]
    mu = 0.807
    [controller]
    kind = "speed_pi"
    [start]
    lateral_offset_m = 1.0
    "#;

#[test]
fn path_followers_converge_onto_a_straight_path_from_a_1_m_offset() {
    for driver in ["pure_pursuit", "stanley", "lane_keeping"] {
        let mut sim = simulation(OFFSET_START, &[&format!("driver.kind = \"{driver}\"")]);
        let e0 = sim.state().path.lateral_error_m;
        assert!((e0 - 1.0).abs() < 1e-9, "{driver}: starts {e0} m off");
        let mut worst_late = 0.0_f64;
        while !sim.finished() {
            sim.step();
            if sim.state().t_s > 10.0 {
                worst_late = worst_late.max(sim.state().path.lateral_error_m.abs());
            }
        }
        eprintln!("{driver}: |e| after 10 s at most {worst_late} m");
        assert!(
            worst_late < 0.05,
            "{driver}: |e| = {worst_late} m after 10 s"
        );
        assert!(sim.state().path.heading_error_rad.abs() < 0.01);
        assert!((sim.state().vx_mps - 10.0).abs() < 0.1);
    }
}

#[test]
fn path_followers_hold_a_40_m_circle() {
    for driver in ["pure_pursuit", "stanley"] {
        let mut sim = scenario_file(
            "circle_40m.toml",
            &[&format!("driver.kind = \"{driver}\""), "duration_s = 25.0"],
        );
        let (mut worst, mut yaw_rate, mut n) = (0.0_f64, 0.0, 0.0);
        while !sim.finished() {
            sim.step();
            let st = sim.state();
            if st.t_s > 15.0 {
                worst = worst.max(st.path.lateral_error_m.abs());
                yaw_rate += st.chassis.yaw_rate_radps;
                n += 1.0;
            }
        }
        let r = yaw_rate / n;
        eprintln!("{driver}: |e| <= {worst} m, mean yaw rate {r} rad/s");
        assert!(worst < 0.2, "{driver}: |e| = {worst} m on the circle");
        // A steady turn at 8 m/s on R = 40 m: yaw rate v/R = 0.2 rad/s.
        assert!((r - 0.2).abs() < 0.005, "{driver}: yaw rate {r}");
    }
}

#[test]
fn mu_split_gives_each_wheel_the_friction_of_its_region() {
    let mut sim = scenario_file("mu_split_braking.toml", &["duration_s = 2.0"]);
    let (mut left, mut right) = (0, 0);
    while !sim.finished() {
        sim.step();
        for w in &sim.state().wheels {
            let y = w.contact.contact_y_ws_m;
            let expected = if y < 0.0 { 0.1 } else { 0.9 };
            if y.abs() > 1e-3 {
                assert_eq!(w.contact.mu, expected, "contact at y = {y}");
                if y > 0.0 { left += 1 } else { right += 1 }
            }
        }
    }
    // Both front wheels were on their sides throughout.
    assert!(left >= 2000 && right >= 2000, "{left} {right}");
}

/// The steady yaw rate and speed of a constant road-wheel angle at 10 m/s, at step `dt_s`.
fn steady_turn(dt_s: f64) -> (f64, f64) {
    let mut sim = simulation(
        r#"
        vehicle = "../models/three_wheel_ev.urdf"
        duration_s = 8.0
        initial_speed_mps = 10.0
        [reference]
        points = [[0.0, 10.0]]
        [friction]
        mu = 0.807
        [controller]
        kind = "speed_pi"
        [steering]
        time_constant_s = 0.0
        [driver]
        kind = "open_loop"
        file = "data/steer_0p02.csv"
        "#,
        &[&format!("control_period_s = {dt_s}")],
    );
    let (mut r, mut v, mut n) = (0.0, 0.0, 0.0);
    while !sim.finished() {
        sim.step();
        if sim.state().t_s > 5.0 {
            r += sim.state().chassis.yaw_rate_radps;
            v += sim.state().chassis.vx_mps.hypot(sim.state().chassis.vy_mps);
            n += 1.0;
        }
    }
    (r / n, v / n)
}

#[test]
fn steady_turn_radius_has_no_first_order_step_bias() {
    let (r1, v1) = steady_turn(0.001);
    let (r4, v4) = steady_turn(0.00025);
    let (radius1, radius4) = (v1 / r1, v4 / r4);
    let rel = radius1 / radius4 - 1.0;
    eprintln!("R at 1 ms {radius1} m, at 0.25 ms {radius4} m: {rel:+e}");
    // The bias reported before this fix was 2 v dt / L = 1.2 % at 1 ms.
    assert!(
        rel.abs() < 1e-3,
        "turn radius differs by {rel} between 1 and 0.25 ms"
    );
}

fn preset() -> VehicleModel {
    let mut m = VehicleModel::load(&repo().join("models/three_wheel_ev.urdf"), None)
        .unwrap_or_else(|e| panic!("{e}"));
    m.aero.drag_coefficient = 0.0;
    m
}

fn on_grade(model: &VehicleModel, grade_percent: f64) -> VehicleWorld {
    VehicleWorld::build(
        model,
        &WorldSetup {
            dt_s: 0.001,
            settings: PhysicsSettings::default(),
            steering: SteeringJoints::Rigid,
            initial_speed_mps: 0.0,
            start: None,
            surface: Surface {
                grade_percent,
                cross_slope_percent: 0.0,
            },
        },
    )
}

#[test]
fn parked_on_a_5_percent_grade_needs_m_g_sin_theta_r() {
    let model = preset();
    let mut world = on_grade(&model, 5.0);
    let n = model.wheels.len();
    let mut actuation = Actuation::zero(n);
    let mu = vec![0.807; n];
    let mut contacts = vec![WheelContact::default(); n];
    // A position-holding PI in the test: total wheel torque against the forward speed and the
    // travelled distance, shared equally by the wheels (each is driven).
    let (kp, ki) = (3000.0, 3000.0);
    let (mut x, mut sum, mut count) = (0.0, 0.0, 0.0);
    for k in 0..10_000 {
        let v = world.forward_speed_mps(&model);
        x += v * 0.001;
        let total = -(kp * v + ki * x);
        actuation.wheel_torque_nm.fill(total / n as f64);
        world.step(&model, &actuation, &mu, &mut contacts);
        if k >= 8000 {
            sum += total;
            count += 1.0;
        }
    }
    let theta = (0.05_f64).atan();
    // Table A1: 350 kg, r = 0.27 m.
    let expected = 350.0 * G * theta.sin() * 0.27;
    let held = sum / count;
    eprintln!("holding torque {held} N m, m g sin(θ) r = {expected} N m");
    assert!((held / expected - 1.0).abs() < 0.01, "{held} vs {expected}");
    assert!(world.forward_speed_mps(&model).abs() < 1e-3);
}

#[test]
fn coasting_on_a_grade_accelerates_by_g_sin_theta_m_over_m_eff() {
    let model = preset();
    let mut world = on_grade(&model, -5.0);
    let n = model.wheels.len();
    let actuation = Actuation::zero(n);
    let mu = vec![0.807; n];
    let mut contacts = vec![WheelContact::default(); n];
    let mut speeds = Vec::new();
    for _ in 0..3000 {
        world.step(&model, &actuation, &mu, &mut contacts);
        speeds.push(world.forward_speed_mps(&model));
    }
    // Mean acceleration between 1 and 3 s (after the start transient of the tyres).
    let a = (speeds[2999] - speeds[999]) / 2.0;
    let theta = (0.05_f64).atan();
    let m_eff = 350.0
        + model
            .wheels
            .iter()
            .map(|w| w.spin_inertia_kgm2() / w.radius_m.powi(2))
            .sum::<f64>();
    let expected = G * theta.sin() * 350.0 / m_eff;
    eprintln!("coasting acceleration {a} m/s², g sin(θ) m/m_eff = {expected} m/s²");
    assert!((a / expected - 1.0).abs() < 0.01, "{a} vs {expected}");
    // Without the rotating inertia the prediction would be off by more than the tolerance.
    assert!((a / (G * theta.sin()) - 1.0).abs() > 0.02);
}

#[test]
fn straight_runs_start_on_their_default_path() {
    let model = Arc::new(preset());
    let s = Scenario::from_str_at(
        r#"
        vehicle = "../models/three_wheel_ev.urdf"
        duration_s = 1.0
        [reference]
        points = [[0.0, 0.0], [1.0, 1.0]]
        [friction]
        mu = 0.807
        [controller]
        kind = "coast"
        "#,
        &repo().join("tests/inline.toml"),
        &[],
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let sim = Simulation::with_model(&s, model).unwrap_or_else(|e| panic!("{e}"));
    let p = sim.state().path;
    assert!(p.lateral_error_m.abs() < 1e-12 && p.heading_error_rad.abs() < 1e-6);
    // The chassis frame is at the origin, as before steering existed: the COG is behind it.
    assert!((sim.state().chassis.cog_ws[0] - sim.model().cog_cs().x).abs() < 1e-3);
}
