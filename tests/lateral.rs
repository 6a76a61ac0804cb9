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

/// A cruise at 10 m/s held by the PI controller on a dry road, for `duration_s`, with the
/// scenario tables `more` added.
fn cruise_10_mps(duration_s: f64, more: &str) -> String {
    format!(
        r#"
        vehicle = "../models/three_wheel_ev.urdf"
        duration_s = {duration_s}
        initial_speed_mps = 10.0
        [reference]
        points = [[0.0, 10.0]]
        [friction]
        mu = 0.807
        [controller]
        kind = "speed_pi"
        {more}
        "#
    )
}

#[test]
fn path_followers_converge_onto_a_straight_path_from_a_1_m_offset() {
    for driver in ["pure_pursuit", "stanley", "lane_keeping"] {
        // Starting 1 m to the left of the straight path.
        let mut sim = simulation(
            &cruise_10_mps(15.0, "[start]\nlateral_offset_m = 1.0"),
            &[&format!("driver.kind = \"{driver}\"")],
        );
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
fn path_followers_converge_onto_a_40_m_circle() {
    for driver in ["pure_pursuit", "stanley"] {
        // Starting 1 m outside the circle.
        let mut sim = scenario_file(
            "circle_40m.toml",
            &[
                &format!("driver.kind = \"{driver}\""),
                "duration_s = 25.0",
                "start.lateral_offset_m = -1.0",
            ],
        );
        assert!((sim.state().path.lateral_error_m + 1.0).abs() < 1e-6);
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
fn friction_map_gives_each_wheel_the_friction_of_its_region() {
    // The μ-split (y <= -0.1 icy) with a 10 m patch of μ 0.3 across the road at x in [20, 30)
    // that every wheel crosses, the front wheels first.
    let mut sim = scenario_file(
        "mu_split_braking.toml",
        &[
            "duration_s = 3.0",
            "friction.windows = [{ region = { half_plane = { point_m = [0.0, -0.1], normal = [0.0, -1.0] } }, mu = 0.1 }, { region = { rectangle = { min_m = [20.0, -5.0], max_m = [30.0, 5.0] } }, mu = 0.3 }]",
        ],
    );
    let n = sim.model().wheels.len();
    let mut on_patch = vec![0; n];
    let mut entered_s = vec![f64::NAN; n];
    while !sim.finished() {
        sim.step();
        let t = sim.state().t_s;
        for (i, w) in sim.state().wheels.iter().enumerate() {
            let (x, y) = (w.contact.contact_x_ws_m, w.contact.contact_y_ws_m);
            let expected = if (20.0..30.0).contains(&x) {
                0.3
            } else if y <= -0.1 {
                0.1
            } else {
                0.9
            };
            // The μ of a step is the one under the contact point of the step before, a few
            // centimetres back: not compared within 5 cm of a boundary.
            if (x - 20.0).abs() > 0.05 && (x - 30.0).abs() > 0.05 && (y + 0.1).abs() > 0.05 {
                assert_eq!(w.contact.mu, expected, "wheel {} at ({x}, {y})", i + 1);
            }
            if expected == 0.3 {
                on_patch[i] += 1;
                if entered_s[i].is_nan() {
                    entered_s[i] = t;
                }
            }
        }
    }
    // Every wheel crossed the patch (0.5 s at 20 m/s), the rear one 1.717 m / 20 m/s later.
    assert!(on_patch.iter().all(|&k| k > 400), "{on_patch:?}");
    let lag = entered_s[2] - entered_s[0];
    assert!((lag - 1.717 / 20.0).abs() < 0.005, "{lag}");
}

/// The steady turn radius of a constant road-wheel angle of 0.02 rad at 10 m/s, with
/// `overrides` (step, joints).
fn steady_turn_radius_m(overrides: &[&str]) -> f64 {
    let mut sim = simulation(
        &cruise_10_mps(
            8.0,
            "[steering]\ntime_constant_s = 0.0\n[driver]\nkind = \"open_loop\"\nfile = \"data/steer_0p02.csv\"",
        ),
        overrides,
    );
    let (mut r, mut v) = (0.0, 0.0);
    while !sim.finished() {
        sim.step();
        if sim.state().t_s > 5.0 {
            r += sim.state().chassis.yaw_rate_radps;
            v += sim.state().chassis.vx_mps.hypot(sim.state().chassis.vy_mps);
        }
    }
    // The ratio of the sums is the ratio of the means.
    v / r
}

#[test]
fn steady_turn_radius_has_no_step_bias_and_agrees_across_joint_models() {
    let at_1ms = steady_turn_radius_m(&[]);
    let at_quarter = steady_turn_radius_m(&["control_period_s = 0.00025"]);
    let rel = at_1ms / at_quarter - 1.0;
    eprintln!("R at 1 ms {at_1ms} m, at 0.25 ms {at_quarter} m: {rel:+e}");
    // Before the gyroscopic term was taken from the joint kinematics: 4.3 % at 1 ms.
    assert!(
        rel.abs() < 1e-3,
        "turn radius differs by {rel} between 1 and 0.25 ms"
    );
    // The reduced-coordinate multibody (exact joints, its own gyroscopic terms) and servo-held
    // knuckles (a stiff but finite steering, 4 solver iterations) turn on the same circle.
    let multibody = steady_turn_radius_m(&["physics.joints = \"multibody\""]);
    let servo = steady_turn_radius_m(&[
        "physics.steering = \"servo\"",
        "physics.solver_iterations = 4",
    ]);
    eprintln!("R multibody {multibody} m, servo knuckles {servo} m");
    assert!(
        (at_1ms / multibody - 1.0).abs() < 1e-3,
        "{at_1ms} vs {multibody}"
    );
    assert!(
        (servo / multibody - 1.0).abs() < 2e-3,
        "{servo} vs {multibody}"
    );
    // Near neutral steer: close to L/δ = 1.717/0.02 = 85.85 m (1.5 % more at a_y = 1.15 m/s²).
    assert!((at_1ms / 85.85 - 1.0).abs() < 0.03, "{at_1ms}");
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
fn straight_runs_keep_their_results() {
    // Summaries of the paper's scenarios from the binary before steering existed (commit
    // 3015ea9): Test 1 with Method 4 for 12 s, Test 2 with S3 for 60 s. The step interface
    // moved nothing; the gyroscopic term moves these by about 1e-12.
    let cases = [
        (
            "scenarios/test1.toml",
            "duration_s = 12.0",
            [
                6.968313654298419,
                34.09721195376787,
                0.8989479172231734,
                7.245916208954875,
            ],
        ),
        (
            "scenarios/test2.toml",
            "duration_s = 60.0",
            [
                3.6637830440012955,
                92.19497239292583,
                0.8994610255439742,
                3.7122382180625286,
            ],
        ),
    ];
    for (file, duration, [energy, distance, soc, battery]) in cases {
        let s = Scenario::load(&repo().join(file), &[duration.to_string()])
            .unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Simulation::new(&s).unwrap_or_else(|e| panic!("{e}"));
        while !sim.finished() {
            sim.step();
        }
        let st = sim.state();
        for (what, now, before) in [
            ("energy", st.energy_in_j / 3600.0, energy),
            ("distance", sim.distance_m(), distance),
            ("soc", st.battery.soc, soc),
            (
                "battery energy",
                st.battery.energy_delivered_j / 3600.0,
                battery,
            ),
        ] {
            assert!(
                (now / before - 1.0).abs() < 1e-9,
                "{file}: {what} {now} against {before} before"
            );
        }
    }
}

#[test]
fn straight_runs_start_with_the_chassis_frame_at_the_origin() {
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
    // The chassis frame is at the origin, as before steering existed: the COG is 0.678 m
    // behind it (Table A1's l_f), and the default path runs along +x through it.
    let c = sim.state().chassis;
    assert!((c.cog_ws[0] + 0.678).abs() < 1e-3 && c.cog_ws[1].abs() < 1e-12);
    assert!(sim.state().path.s_m.abs() < 1e-12 && c.yaw_rad.abs() < 1e-12);
}
