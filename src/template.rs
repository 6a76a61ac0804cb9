//! `evsim vehicle FILE --template`: a starter parameter file for a URDF nobody wrote one for.
//!
//! Every number that is not read from the URDF is a placeholder sized from the vehicle by a
//! stated rule, written as a comment above it. The tyre's shape coefficients and the battery's
//! OCV curve are the Table A1 preset's (`models/three_wheel_ev.toml`, read here, not copied).

use std::fmt::Write as _;
use std::path::Path;

use evsim_vehicle::detect::Discovery;
use evsim_vehicle::suspension::SizingWheel;
use evsim_vehicle::{BrakeParams, VehicleParams};

/// The preset whose tyre and OCV shape the template scales, and its URDF (for the wheel radius
/// and load the tyre's lengths and damping belong to).
const PRESET_TOML: &str = include_str!("../models/three_wheel_ev.toml");
const PRESET_URDF: &str = include_str!("../models/three_wheel_ev.urdf");

/// What the motors are sized for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Targets {
    /// Top speed, m/s.
    pub top_speed_mps: f64,
    /// Time from rest to half the top speed at full torque, s.
    pub accel_time_s: f64,
}

impl Targets {
    /// Defaults by mass: a road vehicle (≥ 200 kg) 120 km/h, a robot 10 km/h; 5 s to half of it.
    pub fn for_mass(mass_kg: f64) -> Self {
        let top_kmh = if mass_kg >= 200.0 { 120.0 } else { 10.0 };
        Self {
            top_speed_mps: top_kmh / 3.6,
            accel_time_s: 5.0,
        }
    }
}

/// Rolling-resistance coefficient of the placeholder tyre.
const ROLLING_RESISTANCE: f64 = 0.01;
/// Drag coefficient of the placeholder body.
const DRAG_COEFFICIENT: f64 = 0.4;
/// Share of the bounding box's width × height that faces the wind.
const FRONTAL_AREA_FILL: f64 = 0.85;
/// Motor speed at top speed the gear is chosen for, rad/s (about 9 500 rpm).
const MOTOR_TOP_SPEED_RADPS: f64 = 1000.0;
/// Static tyre deflection, as a share of the radius.
const TYRE_DEFLECTION_SHARE: f64 = 0.02;

/// The parameter file text, or why none can be written (fewer than 3 wheels, no mass).
pub fn parameter_file(d: &Discovery, t: Targets) -> Result<String, String> {
    if d.wheels.len() < 3 {
        return Err(format!(
            "{}: {} wheel(s) found, a template needs at least 3 ({})",
            d.urdf_path.display(),
            d.wheels.len(),
            d.undecided.join("; ")
        ));
    }
    if !(d.total_mass_kg.is_finite() && d.total_mass_kg > 0.0) {
        return Err(format!(
            "{}: total mass {} kg: a template needs links with mass",
            d.urdf_path.display(),
            d.total_mass_kg
        ));
    }
    for w in &d.wheels {
        if !(w.radius_m.is_finite()
            && w.radius_m > 0.0
            && w.mass_kg > 0.0
            && w.spin_inertia_kgm2.is_finite()
            && w.spin_inertia_kgm2 > 0.0)
        {
            return Err(format!(
                "{}: wheel joint {}: radius {} m, mass {} kg, inertia about the axle {} kg m²: a wheel needs all three finite and > 0",
                d.urdf_path.display(),
                w.joint,
                w.radius_m,
                w.mass_kg,
                w.spin_inertia_kgm2
            ));
        }
    }
    let preset: VehicleParams =
        toml::from_str(PRESET_TOML).map_err(|e| format!("internal: preset: {e}"))?;
    let preset_model = evsim_vehicle::Urdf::parse(PRESET_URDF)
        .map_err(|e| format!("internal: preset URDF: {e}"))
        .and_then(|robot| {
            evsim_vehicle::VehicleModel::compile(
                &robot,
                Path::new("models/three_wheel_ev.urdf"),
                &preset,
                Path::new("models/three_wheel_ev.toml"),
                &[],
            )
            .map_err(|e| format!("internal: preset: {e}"))
        })?;
    let road = preset
        .tyres
        .get("road")
        .ok_or("internal: the preset has no `road` tyre")?;
    let g = 9.81;
    let m = d.total_mass_kg;
    let driven: Vec<_> = d.wheels.iter().filter(|w| w.driven()).collect();
    let n = driven.len().max(1) as f64;
    let r = driven.iter().map(|w| w.radius_m).sum::<f64>() / n;
    let (lo, hi) = d.bounds_cs.unwrap_or_default();
    let width = hi.y - lo.y;
    let height = hi.z - lo.z;
    let area = FRONTAL_AREA_FILL * width * height;
    let v = t.top_speed_mps;
    let rho = 1.225;
    // Wheel side, per driven wheel.
    let accel = 0.5 * v / t.accel_time_s;
    let wheel_torque_nm = (m * accel + m * g * ROLLING_RESISTANCE) * r / n;
    let top_force_n = m * g * ROLLING_RESISTANCE + 0.5 * rho * DRAG_COEFFICIENT * area * v * v;
    let top_power_w = top_force_n * v / n;
    let wheel_top_radps = v / r;
    let gear = if wheel_top_radps * 1.5 >= MOTOR_TOP_SPEED_RADPS {
        1.0
    } else {
        (MOTOR_TOP_SPEED_RADPS / wheel_top_radps * 100.0).round() / 100.0
    };
    let motor_top_radps = wheel_top_radps * gear;
    let pole_pairs: u32 = if gear == 1.0 { 12 } else { 4 };
    let t_m = wheel_torque_nm / gear;
    let peak_power_w = t_m * motor_top_radps * 0.5;
    let total_peak_elec_w = n * peak_power_w.max(top_power_w) / 0.9;
    let pack_v = if total_peak_elec_w <= 1_000.0 {
        24.0
    } else if total_peak_elec_w <= 10_000.0 {
        48.0
    } else if total_peak_elec_w <= 30_000.0 {
        96.0
    } else {
        360.0
    };
    let ocv_mid = preset.battery.ocv_v(0.5);
    let ocv_scale = pack_v / ocv_mid;
    let ocv_min = preset.battery.ocv_v(0.0) * ocv_scale;
    let psi = 0.9 * ocv_min / (f64::from(pole_pairs) * motor_top_radps);
    let i_q = t_m / (f64::from(pole_pairs) * psi);
    let r_a = 0.05 * peak_power_w / (i_q * i_q);
    let r_c = (f64::from(pole_pairs) * motor_top_radps * psi).powi(2) / (0.01 * top_power_w);
    let l_d = 0.009 * r_a;
    let j_m = (2e-4 * t_m).max(1e-9);
    let capacity_ah = (n * top_power_w / 0.9 / pack_v).max(1.0);
    let r_int = pack_v * pack_v / (12.0 * total_peak_elec_w);
    let z_mean = m * g / d.wheels.len() as f64;
    let k_tyre = z_mean / (TYRE_DEFLECTION_SHARE * r);

    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(
        w,
        "# Starter parameter file for {} ({}), written by `evsim vehicle --template`.",
        d.name,
        d.urdf_path.display()
    );
    let _ = writeln!(
        w,
        "# PLACEHOLDER marks every value not read from the URDF, with the rule that made it.\n\
         # Sized for a top speed of {:.1} km/h and {:.1} s from rest to {:.1} km/h (targets: \
         --top-speed-kmh, --accel-time-s),\n# for {m:.2} kg on {} wheels ({} driven, mean radius {r:.4} m).",
        v * 3.6,
        t.accel_time_s,
        v * 1.8,
        d.wheels.len(),
        driven.len()
    );
    let _ = writeln!(w, "\ngravity_mps2 = 9.81");
    if d.forward != evsim_vehicle::params::ForwardAxis::PlusX {
        let _ = writeln!(
            w,
            "# The root link's axis that points forward (given with --forward).\nforward_axis = \"{}\"",
            d.forward.name()
        );
    }
    let _ = writeln!(
        w,
        "\n# Wheels front to rear, left before right (wheel 1 first). Radii from the URDF."
    );
    for wheel in &d.wheels {
        let _ = writeln!(w, "\n[[wheels]]\njoint = \"{}\"", wheel.joint);
        let _ = writeln!(
            w,
            "# radius {:.4} m from the {}",
            wheel.radius_m, wheel.radius_source
        );
        if wheel.radius_source.contains(" mesh ") {
            // Written out, so that the file loads without the mesh search folders.
            let _ = writeln!(w, "radius_m = {}", wheel.radius_m);
        }
        if let Some(sj) = &wheel.steer_joint {
            let _ = writeln!(w, "steer_joint = \"{sj}\"");
        }
        if wheel.driven() {
            let _ = writeln!(
                w,
                "# PLACEHOLDER gear: {}\ngear_ratio = {gear}\nmotor = \"drive\"",
                if gear == 1.0 {
                    format!(
                        "direct drive (the wheel turns at {wheel_top_radps:.0} rad/s at top speed, at least 2/3 of {MOTOR_TOP_SPEED_RADPS} rad/s)"
                    )
                } else {
                    format!(
                        "motor speed {MOTOR_TOP_SPEED_RADPS} rad/s at top speed (wheel {wheel_top_radps:.1} rad/s)"
                    )
                }
            );
        } else if let Some(sw) = &wheel.caster_swivel {
            let _ = writeln!(w, "# caster (swivel {sw}, locked): undriven");
        }
        let _ = writeln!(w, "tyre = \"placeholder\"");
    }
    let _ = writeln!(
        w,
        "\n# PLACEHOLDER PMSM (eqs. 10-11), one type for every driven wheel:\n\
         # peak torque {t_m:.4e} N m at the motor = (m a + m g f_r) r / (n G) with a = {accel:.3} m/s^2, f_r = {ROLLING_RESISTANCE};\n\
         # Psi_a: back-EMF p_n w_m Psi_a at top speed = 90 % of the empty pack's {ocv_min:.1} V;\n\
         # R_a: copper loss at peak torque = 5 % of the peak power {peak_power_w:.3e} W (at half top speed);\n\
         # R_c: iron loss at top speed = 1 % of the cruise power {top_power_w:.3e} W per motor;\n\
         # L_d = 9 ms x R_a and L_q = 1.15 L_d (the time constant and saliency of Table A1's front motor);\n\
         # J_m = 2e-4 kg m^2 per N m of peak torque (at least 1e-9); p_n = 12 direct drive, 4 geared. No limits."
    );
    let _ = writeln!(
        w,
        "[motors.drive]\nr_a_ohm = {r_a:.6e}\nr_c_ohm = {r_c:.6e}\nl_d_h = {l_d:.6e}\nl_q_h = {:.6e}\npsi_a_wb = {psi:.6e}\npole_pairs = {pole_pairs}\nj_m_kgm2 = {j_m:.6e}",
        1.15 * l_d
    );
    let _ = writeln!(
        w,
        "\n# PLACEHOLDER tyre: the Table A1 preset's magic-formula shape; radial stiffness for a static\n\
         # deflection of {:.0} % of the radius at the mean load {z_mean:.1} N, radial damping scaled with it\n\
         # (the preset's c/k); relaxation lengths and the low-speed damping scaled from the preset by\n\
         # radius and load; f_r = {ROLLING_RESISTANCE}.",
        TYRE_DEFLECTION_SHARE * 100.0
    );
    let preset_r = preset_model.mean_driven_radius_m();
    let preset_load =
        preset_model.total_mass_kg() * preset_model.gravity_mps2 / preset_model.wheels.len() as f64;
    let mut tyre = road.clone();
    tyre.relaxation_length_x_m *= r / preset_r;
    tyre.relaxation_length_y_m *= r / preset_r;
    tyre.low_speed_damping_ns_per_m *= z_mean / preset_load;
    tyre.radial_damping_ns_per_m *= k_tyre / tyre.radial_stiffness_n_per_m;
    tyre.radial_stiffness_n_per_m = k_tyre;
    tyre.rolling_resistance_coefficient = ROLLING_RESISTANCE;
    let tyres = std::collections::BTreeMap::from([(
        "tyres",
        std::collections::BTreeMap::from([("placeholder", tyre)]),
    )]);
    let tyre_toml = toml::to_string(&tyres).map_err(|e| format!("internal: tyre: {e}"))?;
    let _ = writeln!(w, "{tyre_toml}");
    let _ = writeln!(
        w,
        "# PLACEHOLDER drag: A_F = {FRONTAL_AREA_FILL} x width {width:.3} m x height {height:.3} m of the URDF's boxes, cylinders,\n\
         # spheres and wheels (meshes count by their origin only; at least 0.001 m^2); C_D = {DRAG_COEFFICIENT}.\n\
         [aero]\nfrontal_area_m2 = {:.4}\ndrag_coefficient = {DRAG_COEFFICIENT}\nair_density_kgpm3 = {rho}",
        area.max(1e-3)
    );
    let table: Vec<String> = preset
        .battery
        .ocv_table
        .iter()
        .map(|[soc, ocv]| format!("[{soc}, {:.2}]", ocv * ocv_scale))
        .collect();
    let _ = writeln!(
        w,
        "\n# PLACEHOLDER battery: {pack_v} V nominal for {total_peak_elec_w:.3e} W of peak electrical demand (24/48/96/360 V\n\
         # up to 1/10/30 kW/above); the Table A1 preset's OCV curve scaled to it; capacity for one hour at\n\
         # top speed (at least 1 Ah); resistance so that the pack's maximum power V^2/(4R) is 3x the peak\n\
         # demand; starting at 90 % SOC.\n\
         [battery]\nocv_table = [{}]\ninternal_resistance_ohm = {r_int:.6e}\ncapacity_ah = {capacity_ah:.3}\ninitial_soc = 0.9",
        table.join(", ")
    );
    let wheels: Vec<_> = d.wheels.iter().map(|w| (w.centre_cs, w.radius_m)).collect();
    let _ = writeln!(w, "\n{}", brakes_section(m, g, &d.cog_cs, &wheels));
    let sizing: Vec<SizingWheel> = d
        .wheels
        .iter()
        .zip(&d.static_loads_n)
        .map(|(c, z)| SizingWheel {
            joint: c.joint.clone(),
            centre_cs: c.centre_cs,
            radius_m: c.radius_m,
            mass_kg: c.mass_kg,
            static_load_n: *z,
            tyre_n_per_m: k_tyre,
        })
        .collect();
    let section = suspension_section(m, g, &d.cog_cs, &sizing);
    let commented: Vec<String> = section
        .lines()
        .map(|l| {
            if l.starts_with('#') {
                l.to_string()
            } else {
                format!("# {l}")
            }
        })
        .collect();
    let _ = writeln!(
        w,
        "\n# Suspension, commented out: without it every wheel is rigid on the chassis (the paper's\n\
         # model). Uncomment it for a strut at each wheel (see README, Suspension).\n{}",
        commented.join("\n")
    );
    Ok(s)
}

/// `[suspension.front]` and `[suspension.rear]` by [`evsim_vehicle::suspension::sized_for`],
/// with the rule in comments (the template's, and how the shipped sprung presets' were made);
/// a comment saying why when the rule cannot size them.
pub fn suspension_section(
    mass_kg: f64,
    gravity_mps2: f64,
    cog_cs: &nalgebra::Vector3<f64>,
    wheels: &[SizingWheel],
) -> String {
    use evsim_vehicle::suspension::rule;
    let Some(groups) = evsim_vehicle::suspension::sized_for(mass_kg, cog_cs, wheels, gravity_mps2)
    else {
        return "# (no suspension sized: an axle without wheels, or a tyre too soft for a 1.3-1.5 Hz ride)".into();
    };
    let mut out = format!(
        "# PLACEHOLDER suspension, by the rule of a passenger car: ride frequency {} Hz front, {} Hz rear\n\
         # for the mean sprung mass a wheel carries in statics, the wheel rate in series with the tyre;\n\
         # damping ratio {} of that corner's body mode; a roll gradient of {} deg/g (roll axis on the\n\
         # ground: vertical struts), {:.0} % of the roll stiffness on the front axle, the bars giving what\n\
         # the springs do not; {} m bump and {} m rebound travel; the preload from the statics.",
        rule::FRONT_RIDE_HZ,
        rule::REAR_RIDE_HZ,
        rule::DAMPING_RATIO,
        rule::ROLL_GRADIENT_DEG_PER_G,
        100.0 * rule::FRONT_ROLL_SHARE,
        rule::TRAVEL_MAX_M,
        -rule::TRAVEL_MIN_M
    );
    for (name, p) in groups {
        let joints: Vec<String> = p.joints.iter().map(|j| format!("\"{j}\"")).collect();
        let _ = write!(
            out,
            "\n[suspension.{name}]\njoints = [{}]\nspring_rate_n_per_m = {:.1}\ndamping_n_s_per_m = {:.1}\ntravel_min_m = {}\ntravel_max_m = {}",
            joints.join(", "),
            p.spring_rate_n_per_m,
            p.damping_n_s_per_m.unwrap_or(0.0),
            p.travel_min_m.unwrap_or(rule::TRAVEL_MIN_M),
            p.travel_max_m.unwrap_or(rule::TRAVEL_MAX_M)
        );
        if let Some(bar) = p.anti_roll_bar_n_m_per_rad {
            let _ = write!(out, "\nanti_roll_bar_n_m_per_rad = {bar:.1}");
        }
    }
    out
}

/// The `[brakes]` table of [`BrakeParams::sized_for`] with its rule in comments (the template's,
/// and how the shipped presets' were made).
pub fn brakes_section(
    mass_kg: f64,
    gravity_mps2: f64,
    cog_cs: &nalgebra::Vector3<f64>,
    wheels: &[(nalgebra::Vector3<f64>, f64)],
) -> String {
    let b = BrakeParams::sized_for(mass_kg, gravity_mps2, cog_cs, wheels);
    let front = wheels.iter().filter(|(c, _)| c.x > cog_cs.x).count();
    let front_nm = front as f64 * b.front_torque_per_bar_nm * b.max_pressure_bar;
    let rear_nm = (wheels.len() - front) as f64 * b.rear_torque_per_bar_nm * b.max_pressure_bar;
    format!(
        "# PLACEHOLDER friction brakes: full pedal ({} bar) gives 1.2 m g r = {:.1} N m in all, 20 % more than\n\
         # locking every wheel on mu = 1.0 takes; front share {:.3} = (l_r + 0.8 h) / L, the ideal one at 0.8 g\n\
         # (clamped to [0.5, 0.9]; above 0.8 g the rear axle locks first), shared equally by the {front}\n\
         # wheel(s) ahead of the COG; a 0.05 s actuator; one pressure at every wheel (distribution = \"ideal\"\n\
         # shares by load).\n\
         [brakes]\nmax_pressure_bar = {:.1}\nfront_torque_per_bar_nm = {:.6e}\nrear_torque_per_bar_nm = {:.6e}\ntime_constant_s = {}\ndistribution = \"fixed\"",
        b.max_pressure_bar,
        front_nm + rear_nm,
        front_nm / (front_nm + rear_nm),
        b.max_pressure_bar,
        b.front_torque_per_bar_nm,
        b.rear_torque_per_bar_nm,
        b.time_constant_s
    )
}
