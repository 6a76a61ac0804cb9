//! Ride manoeuvres of a sprung vehicle: `bump` (a half-sine bump at speed, and the free decay
//! after it) and `rough-road` (an ISO 8608 road of a class at speed: ISO 2631-1 weighted body
//! acceleration, dynamic wheel loads, wheel lift).

use serde_json::{Value, json};

use super::{Ctx, DRY_MU, Param, curve, figure, held_speed, metrics, missing, panel, param};
use crate::AppError;

pub(super) const BUMP: &[Param] = &[
    param("height_m", 0.05, "bump height"),
    param("length_m", 0.5, "bump length along the road"),
    param(
        "distance_m",
        10.0,
        "from the front axle at the start to the bump",
    ),
    param(
        "settle_s",
        4.0,
        "time simulated after the rear wheels leave the bump",
    ),
];

pub(super) const ROUGH_ROAD: &[Param] = &[
    param("class", 3.0, "ISO 8608 class as a number, A = 1 ... H = 8"),
    param("distance_m", 300.0, "length of the rough road"),
    param("seed", 1.0, "seed of the road's random phases"),
    param(
        "independent",
        1.0,
        "1: the two wheel tracks are independent profiles of the class (roll input); 0: one profile under both",
    ),
    param(
        "run_up_m",
        5.0,
        "from the front axle at the start to the road",
    ),
];

/// Logging interval of the ride runs, s: 500 Hz, for the body acceleration up to 80 Hz (the
/// W_k weighting's band) less the 50 Hz Nyquist limit of the default log.
const RIDE_LOG_EVERY_S: f64 = 0.002;

/// The time series a ride manoeuvre needs exist only for a sprung vehicle.
fn require_sprung(ctx: &Ctx) -> Result<(), AppError> {
    if ctx.model.is_sprung() {
        return Ok(());
    }
    Err(missing(
        ctx,
        &format!(
            "needs a sprung vehicle: {} has no [suspension] (the body acceleration of a rigid chassis on its tyres is not a ride result); try models/four_wheel_ev_sprung.toml",
            ctx.model.params_path.display()
        ),
    ))
}

/// The front axle's x in the chassis frame (the chassis frame starts at the origin), and the
/// wheelbase, m.
fn front_axle_and_wheelbase(ctx: &Ctx) -> (f64, f64) {
    let g = ctx.model.axle_geometry();
    (ctx.model.cog_cs().x + g.cog_to_front_axle_m, g.wheelbase_m)
}

/// A half-sine bump across the road at speed, the speed held by the PI: body vertical
/// acceleration and wheel loads while crossing it, then the free decay of the body's heave
/// (the chassis body's centre of mass): its frequency from the zero crossings, its damping
/// ratio from the logarithmic decrement over a period, and the time until the body's vertical
/// acceleration stays within 0.1 m/s².
pub(super) fn bump(ctx: &mut Ctx) -> Result<Value, AppError> {
    require_sprung(ctx)?;
    let v = ctx.speed_mps;
    if !(v.is_finite() && v > 0.0) {
        return Err(missing(ctx, "--speed-mps must be > 0"));
    }
    let (h, len, dist, settle) = (
        ctx.p("height_m"),
        ctx.p("length_m"),
        ctx.p("distance_m"),
        ctx.p("settle_s"),
    );
    for (name, value) in [("distance_m", dist), ("settle_s", settle)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(missing(ctx, &format!("{name} = {value}: must be > 0")));
        }
    }
    let (front_x, wheelbase) = front_axle_and_wheelbase(ctx);
    let x0 = front_x + dist;
    // The rear wheels leave the bump when the front axle is a wheelbase and a length past it.
    let t_off = (dist + len + wheelbase) / v;
    let duration = t_off + settle;
    let body = format!(
        "log_every_s = {RIDE_LOG_EVERY_S}\n\n[friction]\nmu = {DRY_MU}\n{}\n[[road.obstacles]]\nkind = \"half_sine_bump\"\nx_m = {x0}\nlength_m = {len}\nheight_m = {h}\n",
        held_speed(v)
    );
    let scenario = ctx.scenario(duration, v, &body)?;
    let run = ctx.run(None, scenario, &[])?;
    ctx.physical(&run, "the bump")?;
    let t = run.col("t_s")?;
    let az = run.col("az_body_mps2")?;
    let z = run.col("z_body_m")?;
    let peak_az = az.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
    let mut loads = Vec::new();
    let (mut max_fz, mut min_fz) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut load_curves = Vec::new();
    for w in &ctx.model.wheels {
        let fz = run.col(&format!("fz{}_n", w.number))?;
        let hi = fz.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lo = fz.iter().copied().fold(f64::INFINITY, f64::min);
        max_fz = max_fz.max(hi);
        min_fz = min_fz.min(lo);
        loads.push(json!({"wheel": w.number, "max_fz_n": hi, "min_fz_n": lo}));
        load_curves.push(curve(&format!("wheel {}", w.number), t, fz));
    }
    let after = t.partition_point(|x| *x < t_off);
    // None when it never settles within the run.
    let settled_at = match az.iter().rposition(|a| a.abs() > 0.1) {
        Some(k) if k + 1 == az.len() => None,
        Some(k) => Some(t[k.max(after)] - t_off),
        None => Some(0.0),
    };
    let decay = metrics::free_decay(&t[after..], &z[after..]);
    figure(
        ctx,
        2,
        &format!("half-sine bump {h} m × {len} m at {v:.1} m/s"),
        vec![
            panel(
                "body heave (sprung COM height)",
                "time [s]",
                "z [m]",
                vec![curve("z_body", t, z)],
            ),
            panel(
                "body vertical acceleration",
                "time [s]",
                "a_z [m/s²]",
                vec![curve("az_body", t, az)],
            ),
            panel("wheel loads", "time [s]", "F_z [N]", load_curves),
        ],
    )?;
    Ok(json!({
        "bump": {"x_m": x0, "height_m": h, "length_m": len},
        "speed_mps": v,
        "peak_body_vertical_acceleration_mps2": peak_az,
        "max_wheel_load_n": max_fz,
        "min_wheel_load_n": min_fz,
        "wheels": loads,
        "time_to_settle_s": settled_at,
        "body_bounce_frequency_hz": decay.map(|d| d.frequency_hz),
        "damping_ratio": decay.map(|d| d.damping_ratio),
        "measured_at": "the chassis body's centre of mass (the sprung body; no seat)",
    }))
}

/// An ISO 8608 random road of a class at speed, the speed held by the PI, the steering held
/// straight: over the road (its 5 m tapers left out), the ISO 2631-1 W_k-weighted RMS of the
/// body's vertical acceleration at its centre of mass (no seat), each wheel's dynamic load
/// coefficient σ(F_z)/mean(F_z), and the share of the time each wheel is off the ground.
pub(super) fn rough_road(ctx: &mut Ctx) -> Result<Value, AppError> {
    require_sprung(ctx)?;
    let v = ctx.speed_mps;
    if !(v.is_finite() && v > 0.0) {
        return Err(missing(ctx, "--speed-mps must be > 0"));
    }
    let class_index = ctx.p("class");
    let class = "ABCDEFGH"
        .chars()
        .nth((class_index as usize).wrapping_sub(1))
        .filter(|_| class_index.fract() == 0.0 && class_index >= 1.0)
        .ok_or_else(|| {
            missing(
                ctx,
                &format!("class = {class_index}: the ISO 8608 class as a number, A = 1 ... H = 8"),
            )
        })?;
    let (dist, run_up, seed) = (ctx.p("distance_m"), ctx.p("run_up_m"), ctx.p("seed"));
    if !(dist.is_finite() && dist > 20.0) {
        return Err(missing(
            ctx,
            "distance_m must exceed 20 m (two 5 m tapers and more)",
        ));
    }
    let tracks = if ctx.p("independent") != 0.0 {
        "independent"
    } else {
        "correlated"
    };
    let axles = ctx.model.axle_geometry();
    let track = axles.front_track_m.max(0.1);
    // Both tracks at the front wheels': rear wheels on another track see a blend of the two
    // profiles (less variance with independent tracks), which the result says.
    let rear_track_note = (tracks == "independent"
        && (axles.rear_track_m - axles.front_track_m).abs() > 0.01 * track)
        .then(|| {
            format!(
                "the road's tracks are {track:.3} m apart (the front track); the rear wheels, {:.3} m apart, run between them on a blend of the two profiles",
                axles.rear_track_m
            )
        });
    let (front_x, wheelbase) = front_axle_and_wheelbase(ctx);
    let start_x = front_x + run_up;
    let duration = (run_up + dist + wheelbase) / v;
    let body = format!(
        "log_every_s = {RIDE_LOG_EVERY_S}\n\n[friction]\nmu = {DRY_MU}\n{}\n[road.iso8608]\nclass = \"{class}\"\nseed = {}\nstart_x_m = {start_x}\nlength_m = {dist}\ntracks = \"{tracks}\"\ntrack_spacing_m = {track}\n",
        held_speed(v),
        seed.max(0.0) as u64
    );
    let scenario = ctx.scenario(duration, v, &body)?;
    let run = ctx.run(None, scenario, &[])?;
    ctx.physical(&run, "the rough road")?;
    let t = run.col("t_s")?;
    let x = run.col("x_m")?;
    let az = run.col("az_body_mps2")?;
    // On the road, away from its tapers: the rear axle past start + 5 m, the front one short
    // of the end − 5 m (`x_m` is the distance travelled, the front axle at front_x + x_m).
    let (from, to) = (
        start_x + 5.0 + wheelbase - front_x,
        start_x + dist - 5.0 - front_x,
    );
    let window: Vec<usize> = (0..t.len())
        .filter(|&k| (from..=to).contains(&x[k]))
        .collect();
    if window.len() < 1024 {
        return Err(missing(
            ctx,
            "too short a stretch of road at this speed: raise distance_m",
        ));
    }
    let (a, b) = (window[0], window[window.len() - 1]);
    let weighted = metrics::iso2631_weighted_rms(&az[a..=b], RIDE_LOG_EVERY_S);
    let unweighted = {
        let seg = &az[a..=b];
        let mean = seg.iter().sum::<f64>() / seg.len() as f64;
        (seg.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / seg.len() as f64).sqrt()
    };
    let mut wheels = Vec::new();
    for w in &ctx.model.wheels {
        let fz = &run.col(&format!("fz{}_n", w.number))?[a..=b];
        let mean = fz.iter().sum::<f64>() / fz.len() as f64;
        let sd = (fz.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / fz.len() as f64).sqrt();
        let off = fz.iter().filter(|f| **f <= 0.0).count() as f64 / fz.len() as f64;
        wheels.push(json!({
            "wheel": w.number,
            "dynamic_load_coefficient": sd / mean,
            "off_ground_share": off,
            "mean_fz_n": mean,
        }));
    }
    let psd = evsim_road::spectrum::welch_psd(&az[a..=b], RIDE_LOG_EVERY_S, 1024);
    let shown = b.min(a + (3.0 / RIDE_LOG_EVERY_S) as usize);
    let (f, p): (Vec<f64>, Vec<f64>) = psd.into_iter().filter(|(f, _)| *f <= 30.0).unzip();
    figure(
        ctx,
        2,
        &format!("ISO 8608 class {class} road at {v:.1} m/s ({tracks} tracks)"),
        vec![
            // The first 3 s on the road: at 500 Hz, a longer trace is a solid block.
            panel(
                "body vertical acceleration (the first 3 s on the road)",
                "time [s]",
                "a_z [m/s²]",
                vec![curve("az_body", &t[a..=shown], &az[a..=shown])],
            ),
            panel(
                "its power spectral density",
                "frequency [Hz]",
                "PSD [(m/s²)²/Hz]",
                vec![curve("az_body", &f, &p)],
            ),
        ],
    )?;
    Ok(json!({
        "class": class.to_string(),
        "speed_mps": v,
        "tracks": tracks,
        "road_m": [start_x, start_x + dist],
        "iso2631_weighted_rms_mps2": weighted,
        "unweighted_rms_mps2": unweighted,
        "measured_at": "the chassis body's centre of mass (the sprung body; no seat, no seat transmissibility)",
        "wheels": wheels,
        "note": rear_track_note,
        "max_off_ground_share": wheels.iter().filter_map(|w| w["off_ground_share"].as_f64()).fold(0.0, f64::max),
    }))
}
