//! Validation of the sprung vehicle against independent results written here: the quarter car
//! (bounce frequency and damping of a corner), the steady-state roll of a sprung body on
//! springs, bars and tyres, and the two-axle lateral load-transfer formula.

use std::path::PathBuf;

use evsim_sim::world::{
    Actuation, PhysicsSettings, SteeringJoints, Surface, VehicleWorld, WheelContact, WorldSetup,
};
use evsim_vehicle::{LoadOptions, VehicleModel};
use nalgebra::{Matrix4, Vector3};

const DT_S: f64 = 0.001;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A vehicle from the repository with `key=value` overrides of its parameter file.
fn load(urdf: &str, params: &str, overrides: &[&str]) -> VehicleModel {
    let options = LoadOptions {
        overrides: overrides.iter().map(|s| s.to_string()).collect(),
        ..LoadOptions::default()
    };
    VehicleModel::load_with(&repo().join(urdf), Some(&repo().join(params)), &options)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn world(model: &VehicleModel, speed_mps: f64) -> VehicleWorld {
    VehicleWorld::build(
        model,
        &WorldSetup {
            dt_s: DT_S,
            settings: PhysicsSettings::default(),
            steering: SteeringJoints::Kinematic,
            initial_speed_mps: speed_mps,
            start: None,
            surface: Surface::default(),
        },
    )
}

/// Runs a vehicle at rest for `seconds`; returns each step's sprung-body height change at each
/// wheel, −(suspension travel + tyre deflection change), m.
fn free_response(model: &VehicleModel, seconds: f64) -> Vec<Vec<f64>> {
    let n = model.wheels.len();
    let mut w = world(model, 0.0);
    let (actuation, mu) = (Actuation::zero(n), vec![0.9; n]);
    let mut contacts = vec![WheelContact::default(); n];
    let statics: Vec<f64> = model
        .static_wheel_loads_n()
        .iter()
        .zip(&model.wheels)
        .map(|(z, w)| z / w.tyre.radial_stiffness_n_per_m)
        .collect();
    let steps = (seconds / DT_S).round() as usize;
    (0..steps)
        .map(|_| {
            w.step(model, &actuation, &mu, &mut contacts);
            (0..n)
                .map(|i| {
                    -(w.suspension_states()[i].travel_m + contacts[i].penetration_m - statics[i])
                })
                .collect()
        })
        .collect()
}

/// The quarter car's body mode: a sprung mass `m_s` on the wheel rate `k` and damper `c` over
/// an unsprung mass `m_u` on the tyre (`k_t`, `c_t`), from the eigenvalues of its state matrix: (damped
/// frequency Hz, natural frequency Hz, damping ratio).
fn quarter_car(m_s: f64, m_u: f64, (k, c): (f64, f64), (k_t, c_t): (f64, f64)) -> (f64, f64, f64) {
    // States z_s, z_u, ż_s, ż_u.
    #[rustfmt::skip]
    let a = Matrix4::new(
        0.0, 0.0, 1.0, 0.0,
        0.0, 0.0, 0.0, 1.0,
        -k / m_s, k / m_s, -c / m_s, c / m_s,
        k / m_u, -(k + k_t) / m_u, c / m_u, -(c + c_t) / m_u,
    );
    let body = a
        .complex_eigenvalues()
        .iter()
        .copied()
        .filter(|e| e.im > 0.0)
        .min_by(|x, y| x.norm().total_cmp(&y.norm()))
        .unwrap_or_else(|| panic!("no oscillating mode"));
    let wn = body.norm();
    let tau = 2.0 * std::f64::consts::PI;
    (body.im / tau, wn / tau, -body.re / wn)
}

/// The four-wheel EV with a pitch inertia that decouples its axles (dynamic index 1), its
/// front springs preloaded 300 N below the statics' value, so that the front of the body drops
/// from its design height and bounces while the rear stays.
fn dropped_front(damping: Option<f64>) -> VehicleModel {
    let probe = load(
        "tests/data/quarter_car_ev.urdf",
        "tests/data/quarter_car_ev.toml",
        &[],
    );
    let preload = probe.suspension[0].as_ref().map_or(0.0, |s| s.preload_n) - 300.0;
    let mut overrides = vec![format!("suspension.front.preload_n={preload}")];
    if let Some(c) = damping {
        overrides.push(format!("suspension.front.damping_n_s_per_m={c}"));
    }
    let refs: Vec<&str> = overrides.iter().map(String::as_str).collect();
    load(
        "tests/data/quarter_car_ev.urdf",
        "tests/data/quarter_car_ev.toml",
        &refs,
    )
}

#[test]
fn a_corner_bounces_at_the_quarter_car_frequency_and_damping() {
    let g = 9.81;
    for damping in [Some(40.0), None] {
        let model = dropped_front(damping);
        let s = model.suspension[0]
            .clone()
            .unwrap_or_else(|| panic!("sprung"));
        let w = &model.wheels[0];
        let m_u = model.unsprung_mass_kg(0);
        let m_s = model.static_wheel_loads_n()[0] / g - m_u;
        let k_t = w.tyre.radial_stiffness_n_per_m;
        // The spring in series with the tyre carrying the corner's sprung mass.
        let simple_hz = (s.ride_rate_n_per_m(k_t) / m_s).sqrt() / (2.0 * std::f64::consts::PI);
        let (damped_hz, natural_hz, zeta) = quarter_car(
            m_s,
            m_u,
            (s.wheel_rate_n_per_m, s.bump_damping_n_s_per_m),
            (k_t, w.tyre.radial_damping_ns_per_m),
        );
        let x = free_response(&model, 6.0);
        let front: Vec<f64> = x.iter().map(|r| r[0]).collect();
        // With a dynamic index of 1 the rear would stay; it moves by about a tenth of the front,
        // through the tyres' longitudinal forces on the pitching body at rest.
        let rear: Vec<f64> = x.iter().map(|r| r[2]).collect();
        let t: Vec<f64> = (1..=front.len()).map(|k| k as f64 * DT_S).collect();
        let d = evsim::maneuver::metrics::free_decay(&t, &front)
            .unwrap_or_else(|| panic!("no free decay"));
        let (hz, measured_zeta) = (d.frequency_hz, d.damping_ratio);
        let swing = |v: &[f64]| {
            v.iter().fold(f64::NEG_INFINITY, |a, b| a.max(*b))
                - v.iter().fold(f64::INFINITY, |a, b| a.min(*b))
        };
        eprintln!(
            "c {:.1} N s/m: front bounce {hz:.4} Hz, ζ {measured_zeta:.4}; quarter car {damped_hz:.4} Hz damped ({natural_hz:.4} natural, ζ {zeta:.4}); spring-in-series-with-tyre formula {simple_hz:.4} Hz; front swing {:.4} m, rear {:.5} m",
            s.bump_damping_n_s_per_m,
            swing(&front),
            swing(&rear)
        );
        if damping.is_some() {
            assert!((hz / damped_hz - 1.0).abs() < 0.02, "{hz} vs {damped_hz}");
            // Lightly damped, the natural frequency is the formula's to 2 % (the decay's ζ of
            // 0.03 is 9 % over the quarter car's: the tyres' longitudinal forces on the
            // pitching body and the solver dissipate a little too).
            assert!((hz / simple_hz - 1.0).abs() < 0.02, "{hz} vs {simple_hz}");
        } else {
            // At ζ = 0.27 the crossings of a decay that has died out after one and a half
            // periods fix its frequency to about 4 % only; its damping ratio to 5 %.
            assert!(
                (measured_zeta / zeta - 1.0).abs() < 0.05,
                "{measured_zeta} vs {zeta}"
            );
        }
    }
}

/// Means over the last second of a 5 s steady turn at `speed_mps` with the front road-wheel
/// angle `steer_rad`, the speed held by a PI on the rear wheels' torque.
#[derive(Debug, Default)]
struct Turn {
    ay_mps2: f64,
    yaw_rate_radps: f64,
    roll_rad: f64,
    fz_n: Vec<f64>,
    travel_m: Vec<f64>,
}

fn steady_turn(model: &VehicleModel, speed_mps: f64, steer_rad: f64) -> Turn {
    let n = model.wheels.len();
    let mut w = world(model, speed_mps);
    let mut actuation = Actuation::zero(n);
    let mu = vec![0.9; n];
    let mut contacts = vec![WheelContact::default(); n];
    let mut out = Turn {
        fz_n: vec![0.0; n],
        travel_m: vec![0.0; n],
        ..Turn::default()
    };
    let (steps, from) = (5000, 4000);
    let mut integral = 0.0;
    for k in 0..steps {
        let error = speed_mps - w.forward_speed_mps(model);
        integral += error * DT_S;
        let force = 2000.0 * error + 4000.0 * integral;
        for i in 0..n {
            if w.is_steerable(i) {
                actuation.steer_rad[i] = steer_rad;
            } else {
                actuation.wheel_torque_nm[i] = force * model.wheels[i].radius_m / 2.0;
            }
        }
        w.step(model, &actuation, &mu, &mut contacts);
        if k >= from {
            let c = w.chassis_motion(model);
            out.ay_mps2 += c.vx_mps.hypot(c.vy_mps) * c.yaw_rate_radps;
            out.yaw_rate_radps += c.yaw_rate_radps;
            out.roll_rad += c.roll_rad;
            for (i, contact) in contacts.iter().enumerate() {
                out.fz_n[i] += contact.fz_n;
                out.travel_m[i] += w.suspension_states()[i].travel_m;
            }
        }
    }
    let count = (steps - from) as f64;
    out.ay_mps2 /= count;
    out.yaw_rate_radps /= count;
    out.roll_rad /= count;
    out.fz_n.iter_mut().for_each(|v| *v /= count);
    out.travel_m.iter_mut().for_each(|v| *v /= count);
    out
}

/// Angular momentum of the spinning wheels and rotors per forward speed, Σ (J_w + G J_m) / r,
/// N m s² / m: turning at yaw rate r it rolls the body outward with r V Σ.
fn spin_momentum_per_speed(model: &VehicleModel) -> f64 {
    model
        .wheels
        .iter()
        .map(|w| (w.wheel_inertia_kgm2 + w.gear_ratio * w.rotor_inertia_kgm2()) / w.radius_m)
        .sum()
}

#[test]
fn steady_roll_and_lateral_load_transfer_match_the_formulas() {
    // The preset's 100 kN/m tyres, and tyres ten times stiffer, the standard formula's rigid
    // tyres.
    for tyre in [None, Some("tyres.road.radial_stiffness_n_per_m=1e6")] {
        let overrides: Vec<&str> = tyre.into_iter().collect();
        let model = load(
            "models/four_wheel_ev.urdf",
            "models/four_wheel_ev_sprung.toml",
            &overrides,
        );
        steady_roll_against_the_formulas(&model, tyre.is_some());
    }
}

/// A steady turn of `model` against the three-body roll model below and, with `rigid_tyres`,
/// the standard formula.
fn steady_roll_against_the_formulas(model: &VehicleModel, rigid_tyres: bool) {
    let sum = model
        .suspension_summary()
        .unwrap_or_else(|| panic!("every wheel is sprung"));
    let (v, g) = (12.0, model.gravity_mps2);
    let turn = steady_turn(model, v, 0.06);
    let a = turn.ay_mps2;
    // Wheels 1 and 3 are on the left (the inside of this left turn), 2 and 4 outside.
    let (f, r) = (&sum.front, &sum.rear);
    let susp_roll = |inner: usize, outer: usize, track: f64| {
        (turn.travel_m[outer] - turn.travel_m[inner]) / track
    };
    let measured_susp = [susp_roll(0, 1, f.track_m), susp_roll(2, 3, r.track_m)];
    let measured_transfer = [
        (turn.fz_n[1] - turn.fz_n[0]) / 2.0 * f.track_m,
        (turn.fz_n[3] - turn.fz_n[2]) / 2.0 * r.track_m,
    ];
    let gyro_nm = turn.yaw_rate_radps * v * spin_momentum_per_speed(model);
    // The body rolls φ, each axle φ_a on its tyres; the springs and bar of an axle carry
    // K_a (φ − φ_a), its tyres K_t,a φ_a. Each axle: its tyres hold its springs' moment, the
    // sprung share through its roll centre and its unsprung mass's inertia force; the body:
    // its springs hold its inertia force's moment about the roll axis, its weight's (m_s g h′ φ)
    // and the wheels' gyroscopic moment.
    let (m_s, h) = (sum.sprung_mass_kg, sum.roll_arm_m());
    let (kf, kr) = (f.roll_stiffness_n_m_per_rad, r.roll_stiffness_n_m_per_rad);
    let (tf, tr) = (
        f.tyre_roll_stiffness_n_m_per_rad,
        r.tyre_roll_stiffness_n_m_per_rad,
    );
    let wf = sum.front_weight_share;
    #[rustfmt::skip]
    let lhs = nalgebra::Matrix3::new(
        -kf, kf + tf, 0.0,
        -kr, 0.0, kr + tr,
        kf + kr - m_s * g * h, -kf, -kr,
    );
    let rhs = Vector3::new(
        m_s * wf * a * f.roll_centre_height_m + f.unsprung_mass_kg * a * f.unsprung_height_m,
        m_s * (1.0 - wf) * a * r.roll_centre_height_m
            + r.unsprung_mass_kg * a * r.unsprung_height_m,
        m_s * a * h + gyro_nm,
    );
    let x = lhs.lu().solve(&rhs).unwrap_or_else(|| panic!("singular"));
    let (roll, roll_f, roll_r) = (x[0], x[1], x[2]);
    let predicted_transfer = [tf * roll_f, tr * roll_r];
    let predicted_susp = [roll - roll_f, roll - roll_r];
    // The standard formula (rigid tyres), with the gyroscopic moment as a share of m_s a h′.
    let standard = sum.roll_gradient_rad_per_mps2() * a * (1.0 + gyro_nm / (m_s * a * h));
    let mean_susp = (measured_susp[0] + measured_susp[1]) / 2.0;
    let share = |t: [f64; 2]| t[0] / (t[0] + t[1]);
    eprintln!(
        "tyre {:.0} N/m, a_y {a:.4} m/s² (gyroscopic {gyro_nm:.2} N m, {:.2} % of m_s a h′): body roll {:.5} rad, model {roll:.5} rad; suspension roll front {:.5} rear {:.5} rad, model {:.5} {:.5}, standard formula {standard:.5}; transfer moment front {:.1} rear {:.1} N m, model {:.1} {:.1}; front share {:.4}, model {:.4}, standard (rigid tyres) {:.4}",
        model.wheels[0].tyre.radial_stiffness_n_per_m,
        100.0 * gyro_nm / (m_s * a * h),
        turn.roll_rad,
        measured_susp[0],
        measured_susp[1],
        predicted_susp[0],
        predicted_susp[1],
        measured_transfer[0],
        measured_transfer[1],
        predicted_transfer[0],
        predicted_transfer[1],
        share(measured_transfer),
        share(predicted_transfer),
        sum.front_load_transfer_share()
    );
    let close = |m: f64, p: f64| (m / p - 1.0).abs() < 0.05;
    assert!(close(turn.roll_rad, roll), "body roll");
    if rigid_tyres {
        assert!(
            close(mean_susp, standard),
            "suspension roll vs the standard formula"
        );
    }
    for k in 0..2 {
        assert!(close(measured_susp[k], predicted_susp[k]), "axle {k} roll");
        assert!(
            close(measured_transfer[k], predicted_transfer[k]),
            "axle {k} transfer"
        );
    }
}

/// The quarter car's body acceleration per road displacement at angular frequency `w`
/// (complex, as (re, im)): (−ω² M + iω C + K) z = (0, (k_t + iω c_t) z_r).
fn quarter_car_acceleration_gain(
    (m_s, m_u): (f64, f64),
    (k, c): (f64, f64),
    (k_t, c_t): (f64, f64),
    w: f64,
) -> nalgebra::Complex<f64> {
    use nalgebra::{Complex, Matrix2, Vector2};
    let i = Complex::new(0.0, 1.0);
    let re = |x: f64| Complex::new(x, 0.0);
    let a = Matrix2::new(
        re(-w * w * m_s + k) + i * (w * c),
        re(-k) - i * (w * c),
        re(-k) - i * (w * c),
        re(-w * w * m_u + k + k_t) + i * (w * (c + c_t)),
    );
    let f = Vector2::new(re(0.0), re(k_t) + i * (w * c_t));
    let z = a.lu().solve(&f).unwrap_or_else(|| panic!("singular"));
    -z[0] * (w * w)
}

/// Drives the decoupled four-wheel EV straight at `speed_mps` over an ISO 8608 road of `class`
/// (one profile under both tracks); returns the body's vertical acceleration over the front
/// axle and the road height under wheel 1, every step while every wheel is on the road away
/// from its tapers.
fn rough_road_record(class: &str, speed_mps: f64) -> (Vec<f64>, Vec<f64>, VehicleModel) {
    use evsim_road::profile::{Iso8608Config, RoadConfig, RoadProfile, Tracks};
    let model = load(
        "tests/data/quarter_car_ev.urdf",
        "tests/data/quarter_car_ev.toml",
        &[],
    );
    let config = RoadConfig {
        iso8608: Some(Iso8608Config {
            class: class.into(),
            seed: 3,
            start_x_m: 5.0,
            length_m: 1000.0,
            wavelength_min_m: 0.1,
            wavelength_max_m: 100.0,
            tracks: Tracks::Correlated,
            track_spacing_m: 1.1,
        }),
        ..RoadConfig::default()
    };
    let road = std::sync::Arc::new(
        RoadProfile::compile(&config, &repo()).unwrap_or_else(|e| panic!("{e:?}")),
    );
    let n = model.wheels.len();
    let mut w = world(&model, speed_mps);
    w.set_road(road.clone());
    let mut actuation = Actuation::zero(n);
    let mu = vec![0.9; n];
    let mut contacts = vec![WheelContact::default(); n];
    let wheelbase = model.axle_geometry().wheelbase_m;
    let (mut accel, mut height) = (Vec::new(), Vec::new());
    let mut integral = 0.0;
    let mut vz_before = None;
    loop {
        let error = speed_mps - w.forward_speed_mps(&model);
        integral += error * DT_S;
        let force = 2000.0 * error + 4000.0 * integral;
        for i in 2..n {
            actuation.wheel_torque_nm[i] = force * model.wheels[i].radius_m / 2.0;
        }
        w.step(&model, &actuation, &mu, &mut contacts);
        let front_x = contacts[0].contact_x_ws_m;
        let vz = w.body_point_velocity_ws([0.0, 0.0, 0.0])[2];
        if front_x - wheelbase > 10.0 && front_x < 1000.0 {
            if let Some(before) = vz_before {
                accel.push((vz - before) / DT_S);
                height.push(road.height_m(front_x, contacts[0].contact_y_ws_m));
            }
        } else if front_x >= 1000.0 {
            return (accel, height, model);
        }
        vz_before = Some(vz);
    }
}

#[test]
fn rough_road_body_acceleration_is_the_quarter_cars_response_and_doubles_per_class() {
    use evsim_road::spectrum::{fft_in_place, welch_psd};
    let v = 20.0;
    let (accel, height, model) = rough_road_record("B", v);
    let s = model.suspension[0]
        .clone()
        .unwrap_or_else(|| panic!("sprung"));
    let tyre = &model.wheels[0].tyre;
    let r = model.wheels[0].radius_m;
    let m_u = model.unsprung_mass_kg(0);
    let m_s = model.static_wheel_loads_n()[0] / model.gravity_mps2 - m_u;
    // The quarter car driven by the road under wheel 1 as the tyre sees it: the profile
    // averaged over the contact patch (its samples, r/32 apart), then the gain above, applied
    // to the record's Fourier transform (zero-padded; the response to the road before the
    // record is left out, a second of 50).
    let m = height.len().next_power_of_two() * 2;
    let mean = height.iter().sum::<f64>() / height.len() as f64;
    let mut re: Vec<f64> = height.iter().map(|h| h - mean).collect();
    re.resize(m, 0.0);
    let mut im = vec![0.0; m];
    fft_in_place(&mut re, &mut im, false);
    let df = 1.0 / (m as f64 * DT_S);
    for k in 1..m {
        let f = k.min(m - k) as f64 * df * if k > m / 2 { -1.0 } else { 1.0 };
        let n_spatial = f / v;
        let (per_r, half) = (
            evsim_sim::world::ENVELOPE_SAMPLES_PER_RADIUS as f64,
            evsim_sim::world::PATCH_SAMPLES as i32,
        );
        let patch: f64 = (-half..=half)
            .map(|j| (2.0 * std::f64::consts::PI * n_spatial * j as f64 * r / per_r).cos())
            .sum::<f64>()
            / (2 * half + 1) as f64;
        let g = quarter_car_acceleration_gain(
            (m_s, m_u),
            (s.wheel_rate_n_per_m, s.bump_damping_n_s_per_m),
            (tyre.radial_stiffness_n_per_m, tyre.radial_damping_ns_per_m),
            2.0 * std::f64::consts::PI * f.abs(),
        );
        let g = if f < 0.0 { g.conj() } else { g } * patch;
        let x = nalgebra::Complex::new(re[k], im[k]) * g;
        re[k] = x.re;
        im[k] = x.im;
    }
    re[0] = 0.0;
    im[0] = 0.0;
    fft_in_place(&mut re, &mut im, true);
    let predicted: Vec<f64> = re[..height.len()].iter().map(|x| x / m as f64).collect();
    let skip = 1000; // the first second: the response to the road before the record
    let (measured_psd, predicted_psd) = (
        welch_psd(&accel[skip..], DT_S, 4096),
        welch_psd(&predicted[skip..], DT_S, 4096),
    );
    let band = |psd: &[(f64, f64)], lo: f64, hi: f64| {
        psd.iter()
            .filter(|(f, _)| (lo..hi).contains(f))
            .map(|(_, p)| p)
            .sum::<f64>()
    };
    for (lo, hi) in [(0.5, 1.0), (1.0, 2.0), (2.0, 4.0), (4.0, 8.0), (8.0, 15.0)] {
        let (a, b) = (band(&measured_psd, lo, hi), band(&predicted_psd, lo, hi));
        eprintln!(
            "{lo}–{hi} Hz: body acceleration power {a:.5e}, quarter car {b:.5e}, ratio {:.4}",
            a / b
        );
        assert!((a / b - 1.0).abs() < 0.1, "{lo}–{hi} Hz: {a} vs {b}");
    }
    // Class A has a quarter of class B's PSD (the same phases): half its RMS.
    let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    let (a_class, _, _) = rough_road_record("A", v);
    let ratio = rms(&accel[skip..]) / rms(&a_class[skip..]);
    eprintln!("RMS body acceleration, class B over class A: {ratio:.4}");
    assert!((ratio - 2.0).abs() < 0.04, "{ratio}");
}

#[test]
fn the_sprung_presets_are_sized_by_the_templates_rule() {
    for (urdf, sprung) in [
        (
            "models/four_wheel_ev.urdf",
            "models/four_wheel_ev_sprung.toml",
        ),
        (
            "models/four_wheel_iwm_ev.urdf",
            "models/four_wheel_iwm_ev_sprung.toml",
        ),
    ] {
        let model = load(urdf, sprung, &[]);
        let sized = evsim_vehicle::suspension::sized_for(
            model.total_mass_kg(),
            &model.cog_cs(),
            &model.sizing_wheels(),
            model.gravity_mps2,
        )
        .unwrap_or_else(|| panic!("{urdf}: not sized"));
        let params = evsim_vehicle::VehicleParams::load(&repo().join(sprung), &[])
            .unwrap_or_else(|e| panic!("{e}"));
        for (name, rule) in sized {
            eprintln!("{sprung} [suspension.{name}] by the rule: {rule:?}");
            let preset = params
                .suspension
                .get(&name)
                .unwrap_or_else(|| panic!("{sprung}: no [suspension.{name}]"));
            assert_eq!(preset, &rule, "{sprung} [suspension.{name}]");
        }
        // The rule's targets, as the model computes them.
        let sum = model
            .suspension_summary()
            .unwrap_or_else(|| panic!("sprung"));
        let deg_per_g = sum.roll_gradient_rad_per_mps2().to_degrees() * model.gravity_mps2;
        assert!((deg_per_g - 5.0).abs() < 0.01, "{deg_per_g}");
        assert!((sum.front.ride_frequency_hz - 1.3).abs() < 1e-3);
        assert!((sum.rear.ride_frequency_hz - 1.5).abs() < 1e-3);
    }
}

#[test]
fn a_urdfs_prismatic_suspension_joints_are_its_struts() {
    let model = load(
        "tests/data/prismatic_ev.urdf",
        "tests/data/prismatic_ev.toml",
        &[],
    );
    // Every wheel hangs on its URDF joint; what moves with it is the upright, the knuckle of a
    // front wheel (held rigid by the steering: part of its upright's body) and the wheel.
    for (i, expected_kg) in [16.0, 16.0, 11.0, 11.0].into_iter().enumerate() {
        let s = model.suspension[i]
            .as_ref()
            .unwrap_or_else(|| panic!("wheel {i}"));
        assert!(
            s.urdf_joint
                .as_deref()
                .is_some_and(|j| j.starts_with("susp_"))
        );
        assert!((model.unsprung_mass_kg(i) - expected_kg).abs() < 1e-12);
    }
    evsim_sim::world::check_stands(&model).unwrap_or_else(|e| panic!("{e}"));
    // At rest it sits at its design height: the preloads hold the statics.
    let x = free_response(&model, 2.0);
    let last = &x[x.len() - 1];
    assert!(last.iter().all(|dz| dz.abs() < 2e-3), "{last:?}");
    steady_roll_against_the_formulas(&model, false);
}

#[test]
fn a_tilted_strut_is_preloaded_along_its_axis_and_sits_at_design_height() {
    // Struts leaning 20° back at the top (a lean across, along the axle, is dropped).
    let (sin, cos) = 0.35_f64.sin_cos();
    let axis = format!("[{}, 0.3, {cos}]", -sin);
    let overrides = [
        format!("suspension.front.axis_cs={axis}"),
        format!("suspension.rear.axis_cs={axis}"),
    ];
    let refs: Vec<&str> = overrides.iter().map(String::as_str).collect();
    let model = load(
        "models/four_wheel_ev.urdf",
        "models/four_wheel_ev_sprung.toml",
        &refs,
    );
    let g = model.gravity_mps2;
    for (i, s) in model.suspension.iter().enumerate() {
        let s = s.as_ref().unwrap_or_else(|| panic!("sprung"));
        assert!(s.axis_cs.y.abs() < 1e-12, "{:?}", s.axis_cs);
        let sprung_n = model.static_wheel_loads_n()[i] - model.unsprung_mass_kg(i) * g;
        assert!((s.preload_n - sprung_n * cos).abs() < 1e-9);
    }
    let mut w = world(&model, 0.0);
    let n = model.wheels.len();
    let (actuation, mu) = (Actuation::zero(n), vec![0.9; n]);
    let mut contacts = vec![WheelContact::default(); n];
    for _ in 0..3000 {
        w.step(&model, &actuation, &mu, &mut contacts);
    }
    for st in w.suspension_states() {
        assert!(st.travel_m.abs() < 1e-3, "{st:?}");
    }
    let sum = model
        .suspension_summary()
        .unwrap_or_else(|| panic!("sprung"));
    assert_eq!(sum.front.roll_centre_height_m, 0.0);
}
