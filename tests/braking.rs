//! Friction brakes, blending, ABS and stability on the shipped in-wheel-motor car
//! (`models/four_wheel_iwm_ev`), against hand results written here: the sliding-friction limit
//! of locked wheels, the stopping distance of an ABS stop from its measured efficiency, the yaw
//! moment of μ-split braking, a hold on a 20 % grade, and series blending that burns nothing
//! on a stop the motors can take. Bad braking input gives one line naming the field.

use std::path::{Path, PathBuf};

use evsim_sim::{Scenario, Simulation};

const G: f64 = 9.81;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A simulation of scenario text (after a `vehicle = ...` line `vehicle`, if given) whose
/// paths resolve against `tests/`.
fn simulation(text: &str, vehicle: &str) -> Result<Simulation, String> {
    let file = repo().join("tests/inline.toml");
    let text = format!("{vehicle}{text}");
    let s = Scenario::from_str_at(&text, Path::new(&file), &[]).map_err(|e| e.to_string())?;
    Simulation::new(&s).map_err(|e| e.to_string())
}

/// The same on the in-wheel-motor car.
fn iwm(text: &str) -> Result<Simulation, String> {
    simulation(text, "vehicle = \"../models/four_wheel_iwm_ev.urdf\"\n")
}

/// The in-wheel-motor car at `v0` m/s on μ, coasting, with `braking` as the `[braking]` table.
fn braking_run(v0: f64, mu: f64, duration_s: f64, braking: &str) -> Simulation {
    let text = format!(
        "duration_s = {duration_s}\ninitial_speed_mps = {v0}\n\
         [reference]\npoints = [[0.0, {v0}]]\n[friction]\nmu = {mu}\n[controller]\nkind = \"coast\"\n\
         [braking]\n{braking}\n"
    );
    iwm(&text).unwrap_or_else(|e| panic!("{e}"))
}

/// The Pacejka curve of the preset's tyre, typed from `models/four_wheel_iwm_ev.toml`:
/// f(κ) = sin(C atan(Bκ − E(Bκ − atan Bκ))), B = 10, C = 1.9, E = 0.97.
fn preset_tyre(kappa: f64) -> f64 {
    let (b, c, e) = (10.0, 1.9, 0.97);
    let bk = b * kappa;
    (c * (bk - e * (bk - bk.atan())).atan()).sin()
}

/// The preset's mass and drag constant ½ ρ C_D A (typed from its files: 854 kg, 1.6 m²,
/// C_D 0.4, 1.225 kg/m³).
const MASS_KG: f64 = 854.0;
const DRAG_N_PER_MPS2: f64 = 0.5 * 1.225 * 0.4 * 1.6;

/// Speed and distance along the path at every step, after `onset_s`, until the vehicle has
/// stopped (below 0.1 m/s) or the run ends; with the smallest brake power of any wheel and step.
/// And how often a wheel's spin changed sign in a step while its brake slipped.
struct Stop {
    samples: Vec<(f64, f64)>,
    min_brake_power_w: f64,
    reversals: usize,
}

fn run_stop(sim: &mut Simulation, onset_s: f64) -> Stop {
    let mut samples = Vec::new();
    let mut min_brake_power_w = f64::INFINITY;
    let mut reversals = 0;
    let mut last: Vec<f64> = sim
        .state()
        .wheels
        .iter()
        .map(|w| w.state.omega_w_radps)
        .collect();
    while !sim.finished() {
        sim.step();
        let st = sim.state();
        for (w, last) in st.wheels.iter().zip(last.iter_mut()) {
            min_brake_power_w = min_brake_power_w.min(w.brake_power_w);
            let omega = w.state.omega_w_radps;
            if w.brake_torque_nm != 0.0 && !w.contact.brake_held && omega * *last < 0.0 {
                reversals += 1;
            }
            *last = omega;
        }
        if st.t_s >= onset_s {
            samples.push((st.vx_mps, sim.path_travelled_m()));
            if st.vx_mps < 0.1 {
                break;
            }
        }
    }
    assert!(sim.divergence().is_none(), "{:?}", sim.divergence());
    Stop {
        samples,
        min_brake_power_w,
        reversals,
    }
}

impl Stop {
    /// The mean fully developed deceleration between 0.8 and 0.1 of the first speed, m/s²,
    /// and those two speeds.
    fn mfdd(&self) -> (f64, f64, f64) {
        let v0 = self.samples[0].0;
        let at = |share: f64| {
            self.samples
                .iter()
                .find(|(v, _)| *v <= share * v0)
                .copied()
                .unwrap_or_else(|| panic!("never slowed to {share} v0"))
        };
        let ((vb, sb), (ve, se)) = (at(0.8), at(0.1));
        ((vb * vb - ve * ve) / (2.0 * (se - sb)), vb, ve)
    }

    /// Distance from the first sample to the stop, m.
    fn distance_m(&self) -> f64 {
        self.samples[self.samples.len() - 1].1 - self.samples[0].1
    }
}

#[test]
fn locked_wheels_decelerate_at_the_sliding_friction_limit() {
    // Full pedal from 0.5 s: the 3036 N m of brakes lock every wheel of the 854 kg car on
    // μ = 0.9 (locking them needs μ m g r = 2277 N m).
    let mu = 0.9;
    let mut sim = braking_run(
        25.0,
        mu,
        8.0,
        "pedal = [[0.0, 0.0], [0.5, 0.0], [0.6, 1.0]]",
    );
    let stop = run_stop(&mut sim, 0.5);
    let (mfdd, vb, ve) = stop.mfdd();
    // Hand: every tyre slides at f(−1) μ Z, so a = f(−1) μ g whatever the load transfer, plus
    // the drag averaged over the window (v² falls linearly in distance at a constant
    // deceleration, so its mean is (v_b² + v_e²)/2).
    let hand =
        preset_tyre(-1.0).abs() * mu * G + DRAG_N_PER_MPS2 * (vb * vb + ve * ve) / 2.0 / MASS_KG;
    eprintln!("locked: MFDD {mfdd:.4} m/s², hand {hand:.4} m/s²");
    assert!(
        (mfdd / hand - 1.0).abs() < 0.03,
        "MFDD {mfdd} vs hand {hand}"
    );
    assert!(
        stop.min_brake_power_w >= -1e-6,
        "{}",
        stop.min_brake_power_w
    );
    assert_eq!(stop.reversals, 0, "a slipping brake reversed a wheel");
}

#[test]
fn abs_stops_within_3_percent_of_the_hand_distance_at_its_measured_efficiency() {
    let mu = 0.9;
    let (rise_s, tau_s) = (0.1, 0.05);
    let mut sim = braking_run(
        27.78,
        mu,
        8.0,
        "pedal = [[0.0, 0.0], [0.5, 0.0], [0.6, 1.0]]\n[braking.abs]\nenabled = true",
    );
    let stop = run_stop(&mut sim, 0.5);
    let (mfdd, vb, ve) = stop.mfdd();
    let eta = mfdd / (mu * G);
    assert!(eta >= 0.85, "ABS efficiency {eta}");
    // Without the drag's share it cannot beat the tyre's peak (f = 1 at about 18 % slip).
    let drag = DRAG_N_PER_MPS2 * (vb * vb + ve * ve) / 2.0 / MASS_KG;
    assert!((mfdd - drag) / (mu * G) <= 1.0, "{mfdd} {drag}");
    // Hand: the pedal's linear rise passes through its mean after rise/2, the actuator's first
    // order lag adds its time constant; then v²/(2 η μ g).
    let v0 = stop.samples[0].0;
    let hand = v0 * (rise_s / 2.0 + tau_s) + v0 * v0 / (2.0 * eta * mu * G);
    let d = stop.distance_m();
    eprintln!("ABS: η {eta:.4}, {d:.3} m against {hand:.3} m");
    assert!(
        (d / hand - 1.0).abs() < 0.03,
        "{d} m vs hand {hand} m (η {eta})"
    );
    assert!(stop.min_brake_power_w >= -1e-6);
    assert_eq!(stop.reversals, 0, "a slipping brake reversed a wheel");
}

/// The tyres' yaw moment about the COG in the chassis axes, N m: Σ (x_i F_y,i − y_i F_x,i)
/// + Σ M_z,i, and its longitudinal part −Σ y_i F_x,i (the steering stays straight).
fn yaw_moments_nm(sim: &Simulation) -> (f64, f64) {
    let c = &sim.state().chassis;
    let (lat, head) = (
        c.lateral_axis_ws,
        [c.lateral_axis_ws[1], -c.lateral_axis_ws[0]],
    );
    sim.state()
        .wheels
        .iter()
        .fold((0.0, 0.0), |(all, long), w| {
            let (dx, dy) = (
                w.contact.contact_x_ws_m - c.cog_ws[0],
                w.contact.contact_y_ws_m - c.cog_ws[1],
            );
            let x = dx * head[0] + dy * head[1];
            let y = dx * lat[0] + dy * lat[1];
            let f = &w.contact.forces;
            (all + x * f.fy_n - y * f.fx_n + f.mz_nm, long - y * f.fx_n)
        })
}

#[test]
fn mu_split_yaw_acceleration_follows_the_braking_moment() {
    // μ 0.9 on the left, 0.1 on the right; full braking from 0.5 s without ABS (so without its
    // yaw-moment build-up delay and rear select-low: each wheel brakes to its own limit), no
    // driver.
    let text = "duration_s = 1.5\ninitial_speed_mps = 20.0\n\
        [reference]\npoints = [[0.0, 20.0]]\n[controller]\nkind = \"coast\"\n\
        [friction]\nmu = 0.9\n[[friction.windows]]\nregion = { half_plane = { point_m = [0.0, -0.1], normal = [0.0, -1.0] } }\nmu = 0.1\n\
        [braking]\npedal = [[0.0, 0.0], [0.5, 0.0], [0.6, 1.0]]\n";
    let mut sim = iwm(text).unwrap_or_else(|e| panic!("{e}"));
    let iz = sim.model().yaw_inertia_kgm2();
    let (onset, window) = (0.5, 0.2);
    let (mut r0, mut sum_moment, mut steps, mut peak_long) = (None, 0.0, 0, 0.0_f64);
    while sim.state().t_s < onset + window - 1e-9 {
        sim.step();
        let t = sim.state().t_s;
        if t > onset + 1e-9 {
            r0.get_or_insert(sim.state().chassis.yaw_rate_radps);
            let (all, long) = yaw_moments_nm(&sim);
            sum_moment += all;
            steps += 1;
            peak_long = peak_long.max(long);
        }
    }
    let r1 = sim.state().chassis.yaw_rate_radps;
    let dt = sim.world().dt_s();
    let measured = (r1 - r0.unwrap_or(0.0)) / (dt * (steps - 1) as f64);
    let from_moments = sum_moment / steps as f64 / iz;
    eprintln!(
        "μ-split: ṙ {measured:.4}, M_z/I_z {from_moments:.4} rad/s²; peak braking moment {peak_long:.1} N m"
    );
    assert!(
        (measured / from_moments - 1.0).abs() < 0.05,
        "ṙ {measured} vs M_z/I_z {from_moments}"
    );
    // Ideal peak braking: each side at its μ under its static load, (t/2)(μ_h − μ_l) Z_side
    // (the locked tyres slide at f(−1) = 0.915 of it).
    let track = sim.model().axle_geometry().front_track_m;
    let z_side = sim.model().total_mass_kg() * G / 2.0;
    let ideal = track / 2.0 * (0.9 - 0.1) * z_side;
    assert!(
        (peak_long / ideal - 1.0).abs() < 0.15,
        "peak braking moment {peak_long} vs ideal {ideal}"
    );
}

#[test]
fn the_brakes_hold_the_car_on_a_20_percent_grade_without_creep() {
    let text = "duration_s = 65.0\n\
        [surface]\ngrade_percent = 20.0\n[reference]\npoints = [[0.0, 0.0]]\n[friction]\nmu = 0.9\n\
        [controller]\nkind = \"coast\"\n[braking]\npedal = [[0.0, 1.0]]\n";
    let mut sim = iwm(text).unwrap_or_else(|e| panic!("{e}"));
    // The car settles on its tyres' pitch mode within seconds (4 mm down the slope while the
    // pedal's pressure builds); then 60 s of hold.
    let mut at_5s = None;
    let mut max_speed_after = 0.0_f64;
    while !sim.finished() {
        sim.step();
        let t = sim.state().t_s;
        if t >= 5.0 {
            at_5s.get_or_insert(sim.world().cog_ws(sim.model()));
            max_speed_after = max_speed_after.max(sim.state().vx_mps.abs());
            for w in &sim.state().wheels {
                assert!(w.brake_power_w >= -1e-9, "t {t}: {}", w.brake_power_w);
            }
        }
    }
    assert!(sim.divergence().is_none(), "{:?}", sim.divergence());
    let start = at_5s.unwrap_or_default();
    let creep = (sim.world().cog_ws(sim.model()) - start).length();
    eprintln!("hold: creep {creep:.3e} m, largest speed {max_speed_after:.3e} m/s");
    assert!(creep < 1e-3, "crept {creep} m in 60 s");
    assert!(max_speed_after < 1e-5, "jitter: {max_speed_after} m/s");
}

/// A gentle stop of the in-wheel-motor car from 12 m/s at 1 m/s², on the speed PI.
fn gentle_stop(braking: &str) -> Simulation {
    let text = format!(
        "duration_s = 15.0\ninitial_speed_mps = 12.0\n\
         [reference]\npoints = [[0.0, 12.0], [1.0, 12.0], [13.0, 0.0]]\n[friction]\nmu = 0.9\n\
         [controller]\nkind = \"speed_pi\"\n[braking]\n{braking}\n"
    );
    let mut sim = iwm(&text).unwrap_or_else(|e| panic!("{e}"));
    while !sim.finished() {
        sim.step();
    }
    assert!(
        sim.divergence().is_none(),
        "{braking}: {:?}",
        sim.divergence()
    );
    sim
}

#[test]
fn series_blending_burns_nothing_the_motors_can_take_and_the_books_close_for_every_blending() {
    let regen_only = gentle_stop("blending = \"regen_only\"");
    // No low-speed fade: the motors take the whole stop, and the run is regen_only's.
    let series = gentle_stop("blending = \"series\"\nregen_fade_speed_mps = 0.0");
    assert_eq!(series.state().friction_brake_energy_j, 0.0);
    assert_eq!(series.state().energy_in_j, regen_only.state().energy_in_j);
    assert!(series.state().regen_energy_j > 10.0 * 3600.0 / 1000.0);
    // The default fade below 2 m/s hands the friction brakes at most the kinetic energy left
    // there, ½ m v² at 2 m/s (plus the rotating parts, under 10 %).
    let faded = gentle_stop("blending = \"series\"");
    let e_f = faded.state().friction_brake_energy_j;
    eprintln!(
        "series: regen {:.1} J; faded: friction {e_f:.1} J",
        series.state().regen_energy_j
    );
    assert!(e_f > 0.0 && e_f < 1.1 * 0.5 * MASS_KG * 4.0, "{e_f} J");
    // Parallel: half the braking on the brakes; every run completed, so every step's books
    // closed (the simulator stops a run whose books do not).
    let parallel = gentle_stop("blending = \"parallel\"\nparallel_regen_share = 0.5");
    let (p_f, p_r) = (
        parallel.state().friction_brake_energy_j,
        parallel.state().regen_energy_j,
    );
    // Hand: the wheels' braking energy is ½ m_eff v₀² less the drag's ∫ c v³ dt = c v₀³ T/4
    // over the linear 12 s stop; the brakes take half of it above 2 m/s and 1 − v/4 of it
    // below (the fade halves the motors' half), ∫₀² m_eff v (1 − v/4) dv = 4/3 m_eff instead
    // of m_eff.
    let m_eff = MASS_KG
        + parallel
            .model()
            .wheels
            .iter()
            .map(|w| w.spin_inertia_kgm2() / w.radius_m.powi(2))
            .sum::<f64>();
    let (v0, stop_s) = (12.0_f64, 12.0);
    let braking_j = 0.5 * m_eff * v0 * v0 - DRAG_N_PER_MPS2 * v0.powi(3) * stop_s / 4.0;
    let hand = 0.5 * braking_j + m_eff / 3.0;
    eprintln!("parallel: friction {p_f:.1} J (hand {hand:.1} J), regen {p_r:.1} J");
    assert!(p_f > 0.3 * series.state().regen_energy_j, "{p_f} {p_r}");
    assert!((p_f / hand - 1.0).abs() < 0.05, "{p_f} J vs hand {hand} J");
    assert!(p_r < series.state().regen_energy_j);
}

#[test]
fn bad_braking_input_names_its_field() {
    let base = |braking: &str, overrides: &str| {
        format!(
            "duration_s = 1.0\n{overrides}\
             [reference]\npoints = [[0.0, 0.0]]\n[friction]\nmu = 0.9\n[controller]\nkind = \"coast\"\n\
             [braking]\n{braking}\n"
        )
    };
    for (braking, overrides, expect) in [
        (
            "[braking.abs]\nenabled = true\nhold_slip = 0.3",
            "",
            "braking.abs.hold_slip",
        ),
        (
            "parallel_regen_share = 1.5",
            "",
            "braking.parallel_regen_share",
        ),
        (
            "[braking.esc]\nenabled = true\ngain_nm_per_radps = nan",
            "",
            "braking.esc.gain_nm_per_radps",
        ),
        ("pedal = [[0.0, 1.5]]", "", "braking.pedal[1]"),
        (
            "blending = \"series\"",
            "vehicle_overrides = [\"brakes.front_torque_per_bar_nm = -1.0\"]\n",
            "brakes.front_torque_per_bar_nm",
        ),
        ("blending = \"sequential\"", "", "unknown variant"),
    ] {
        let e = match iwm(&base(braking, overrides)) {
            Ok(_) => panic!("{braking} was accepted"),
            Err(e) => e,
        };
        assert!(e.contains(expect), "{braking}: {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    // The paper's trike without a [brakes] table: the scenario's braking is refused, naming it.
    let text = "vehicle = \"../models/three_wheel_ev.urdf\"\nduration_s = 1.0\n\
        vehicle_overrides = []\n[reference]\npoints = [[0.0, 0.0]]\n[friction]\nmu = 0.9\n\
        [controller]\nkind = \"coast\"\n[braking]\n[braking.abs]\nenabled = true\n";
    let model_without =
        std::env::temp_dir().join(format!("evsim-braking-{}-trike.toml", std::process::id()));
    let preset =
        std::fs::read_to_string(repo().join("models/three_wheel_ev.toml")).unwrap_or_default();
    let cut = preset.find("[brakes]").unwrap_or(preset.len());
    std::fs::write(&model_without, &preset[..cut]).unwrap_or_else(|e| panic!("{e}"));
    let text = text.replace(
        "duration_s = 1.0\n",
        &format!(
            "duration_s = 1.0\nparams = {:?}\n",
            model_without.display().to_string()
        ),
    );
    let e = simulation(&text, "").err().unwrap_or_default();
    let _ = std::fs::remove_file(&model_without);
    assert!(
        e.contains("brakes") && e.contains("braking.abs.enabled"),
        "{e}"
    );
}

/// A stop demanded at 3 m/s² from 15 m/s on μ = 0.15 (the road gives 1.4), by the motors alone.
fn icy_regen_stop(braking: &str) -> (f64, f64) {
    let text = format!(
        "duration_s = 8.0\ninitial_speed_mps = 15.0\n\
         [reference]\npoints = [[0.0, 15.0], [1.0, 15.0], [6.0, 0.0]]\n[friction]\nmu = 0.15\n\
         [controller]\nkind = \"speed_pi\"\n[braking]\n{braking}\n"
    );
    let mut sim = iwm(&text).unwrap_or_else(|e| panic!("{e}"));
    let mut peak_slip = 0.0_f64;
    while !sim.finished() {
        sim.step();
        let st = sim.state();
        if st.vx_mps > 2.0 && st.t_s > 1.5 {
            for w in &st.wheels {
                peak_slip = peak_slip.max(w.contact.forces.slip_ratio.abs());
            }
        }
    }
    assert!(sim.divergence().is_none(), "{:?}", sim.divergence());
    (peak_slip, sim.state().energy_in_j)
}

#[test]
fn the_motors_anti_lock_keeps_regenerating_wheels_rolling_on_ice() {
    // Without it the speed PI's regenerative torque locks every wheel, and the motors then hold
    // them locked against their copper loss, drawing energy; with it the wheels keep rolling
    // near the slip limit and the stop regenerates.
    let (locked_slip, locked_j) = icy_regen_stop("blending = \"regen_only\"");
    let (slip, energy_j) = icy_regen_stop("[braking.regen_slip]\nenabled = true");
    eprintln!(
        "icy regen: peak slip {locked_slip:.3} → {slip:.3}, energy {locked_j:.0} → {energy_j:.0} J"
    );
    assert!(
        locked_slip > 0.9 && locked_j > 0.0,
        "{locked_slip} {locked_j}"
    );
    assert!(slip < 0.25 && energy_j < 0.0, "{slip} {energy_j}");
}

#[test]
fn abs_keeps_the_wheels_rolling_when_the_road_turns_to_ice_under_them() {
    // Full braking with ABS from 25 m/s on μ = 0.9; from x = 20 m on, μ = 0.15. Without ABS
    // the wheels lock; with it no wheel stays locked (r ω below 5 % of v) for 0.1 s.
    let run = |abs: bool| {
        let text = format!(
            "duration_s = 12.0\ninitial_speed_mps = 25.0\n\
             [reference]\npoints = [[0.0, 25.0]]\n[controller]\nkind = \"coast\"\n\
             [friction]\nmu = 0.9\n[[friction.windows]]\nstart_m = 20.0\nend_m = 1000.0\nmu = 0.15\n\
             [braking]\npedal = [[0.0, 0.0], [0.5, 0.0], [0.6, 1.0]]\n[braking.abs]\nenabled = {abs}\n"
        );
        let mut sim = iwm(&text).unwrap_or_else(|e| panic!("{e}"));
        let mut locked_s = vec![0.0_f64; sim.model().wheels.len()];
        let mut longest = 0.0_f64;
        while !sim.finished() {
            sim.step();
            let st = sim.state();
            if st.vx_mps < 3.0 {
                break;
            }
            for (k, (w, m)) in st.wheels.iter().zip(&sim.model().wheels).enumerate() {
                let locked = (m.radius_m * w.state.omega_w_radps).abs() < 0.05 * st.vx_mps;
                locked_s[k] = if locked {
                    locked_s[k] + sim.world().dt_s()
                } else {
                    0.0
                };
                longest = longest.max(locked_s[k]);
            }
        }
        longest
    };
    let (with, without) = (run(true), run(false));
    eprintln!("μ drop: longest lock {with:.3} s with ABS, {without:.3} s without");
    assert!(with < 0.1, "locked for {with} s with ABS");
    assert!(without > 1.0, "{without}");
}

#[test]
fn the_brake_energy_is_the_wheels_spin_energy_and_the_tyre_work_it_absorbed() {
    // Each wheel's spin: J ω̇ = −r F_x + τ_b (coasting, no rolling resistance in the preset), so
    // the brakes' energy is −Δ(½ J ω²) + Σ∫ −r F_x ω dt, with J = J_w + G² J_m. An energy
    // audit of the brake power, independent of how it is computed (a sliding brake's −τ_b ω).
    let mut sim = braking_run(
        20.0,
        0.9,
        5.0,
        "pedal = [[0.0, 0.0], [0.5, 0.0], [0.6, 1.0]]\n[braking.abs]\nenabled = true",
    );
    let spin = |sim: &Simulation| -> f64 {
        sim.model()
            .wheels
            .iter()
            .zip(&sim.state().wheels)
            .map(|(m, w)| 0.5 * m.spin_inertia_kgm2() * w.state.omega_w_radps.powi(2))
            .sum()
    };
    let start = spin(&sim);
    let mut tyre_work_j = 0.0;
    while !sim.finished() {
        sim.step();
        let dt = sim.world().dt_s();
        for (m, w) in sim.model().wheels.iter().zip(&sim.state().wheels) {
            tyre_work_j -= m.radius_m * w.contact.forces.fx_n * w.state.omega_w_radps * dt;
        }
    }
    let brake_j = sim.state().friction_brake_energy_j;
    let audit = start - spin(&sim) + tyre_work_j;
    eprintln!("brake energy {brake_j:.1} J, audit {audit:.1} J");
    assert!((brake_j / audit - 1.0).abs() < 0.01, "{brake_j} vs {audit}");
}
