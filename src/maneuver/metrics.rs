//! The manoeuvres' metrics: plain functions of logged time series (times `t` in s, strictly
//! increasing, and one signal per slice), so each is tested on synthetic signals with a known
//! answer.

/// `y` at time `at` by linear interpolation; `None` outside `[t_0, t_end]`.
pub fn interp(t: &[f64], y: &[f64], at: f64) -> Option<f64> {
    let (first, last) = (*t.first()?, *t.last()?);
    if !(first..=last).contains(&at) {
        return None;
    }
    let i = t.partition_point(|&ti| ti <= at);
    if i == 0 || i >= t.len() {
        return Some(y[i.min(t.len()) - 1]);
    }
    let (t0, t1) = (t[i - 1], t[i]);
    Some(y[i - 1] + (y[i] - y[i - 1]) * (at - t0) / (t1 - t0))
}

/// Mean of the samples of `y` with `from <= t <= to`; `None` if there are none.
pub fn mean_over(t: &[f64], y: &[f64], from: f64, to: f64) -> Option<f64> {
    let (sum, n) = t
        .iter()
        .zip(y)
        .filter(|(ti, _)| (from..=to).contains(*ti))
        .fold((0.0, 0usize), |(s, n), (_, v)| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// The first time at or after `after` where `y` reaches `level` from below (linear
/// interpolation between samples); `None` if it never does.
pub fn first_reaching(t: &[f64], y: &[f64], level: f64, after: f64) -> Option<f64> {
    let start = t.partition_point(|&ti| ti < after);
    if y.get(start).is_some_and(|&v| v >= level) {
        return Some(t[start]);
    }
    (start.max(1)..t.len()).find_map(|i| {
        (y[i - 1] < level && y[i] >= level)
            .then(|| t[i - 1] + (level - y[i - 1]) / (y[i] - y[i - 1]) * (t[i] - t[i - 1]))
    })
}

/// Least-squares line `y = slope x + intercept` through the points; `None` with fewer than two
/// distinct x.
pub fn least_squares_line(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (points.len() >= 2 && sxx > 0.0).then(|| {
        let slope = sxy / sxx;
        (slope, my - slope * mx)
    })
}

/// The frequency and damping ratio of a free decay.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Decay {
    /// Damped frequency from the zero crossings, Hz.
    pub frequency_hz: f64,
    /// Damping ratio from the logarithmic decrement over a whole period.
    pub damping_ratio: f64,
}

/// A free decay `y(t)` about its final value (the mean of its last fifth): the damped
/// frequency from its first three zero crossings (a period and a half) and the damping ratio
/// from the decrement over a period between extremes of one sign, e_{k+2}/e_k =
/// exp(−2π ζ/√(1 − ζ²)), the mean of the first two (insensitive to an error in the final
/// value). `None` without four crossings.
pub fn free_decay(t: &[f64], y: &[f64]) -> Option<Decay> {
    let tail = (y.len() / 5).max(1);
    let rest = y[y.len().checked_sub(tail)?..].iter().sum::<f64>() / tail as f64;
    let d: Vec<f64> = y.iter().map(|v| v - rest).collect();
    let mut zeros = Vec::new();
    for k in 1..d.len() {
        if d[k - 1] != 0.0 && d[k - 1].signum() != d[k].signum() {
            let frac = d[k - 1] / (d[k - 1] - d[k]);
            zeros.push((k - 1, t[k - 1] + frac * (t[k] - t[k - 1])));
        }
    }
    if zeros.len() < 5 {
        return None;
    }
    let half_period = (zeros[3].1 - zeros[0].1) / 3.0;
    let extreme = |k: usize| {
        d[zeros[k].0..=zeros[k + 1].0]
            .iter()
            .fold(0.0_f64, |m, v| if v.abs() > m.abs() { *v } else { m })
    };
    let delta = ((extreme(0) / extreme(2)).ln() + (extreme(1) / extreme(3)).ln()) / 2.0;
    let two_pi = 2.0 * std::f64::consts::PI;
    Some(Decay {
        frequency_hz: 1.0 / (2.0 * half_period),
        damping_ratio: delta / (two_pi * two_pi + delta * delta).sqrt(),
    })
}

/// ISO 2631-1's frequency-weighted RMS a_w of a vertical acceleration record sampled every
/// `dt_s` (its mean removed), with the W_k weighting ([`evsim_road::spectrum::iso2631_wk`])
/// applied to its Fourier transform (zero-padded to a power of two), m/s². Parseval: a_w² =
/// Σ_k |W_k(f_k) X_k|² / (M N) for N samples padded to M.
pub fn iso2631_weighted_rms(a: &[f64], dt_s: f64) -> f64 {
    let n = a.len();
    if n == 0 {
        return 0.0;
    }
    let m = n.next_power_of_two();
    let mean = a.iter().sum::<f64>() / n as f64;
    let mut re: Vec<f64> = a
        .iter()
        .map(|v| v - mean)
        .chain(std::iter::repeat_n(0.0, m - n))
        .collect();
    let mut im = vec![0.0; m];
    evsim_road::spectrum::fft_in_place(&mut re, &mut im, false);
    let df = 1.0 / (m as f64 * dt_s);
    let energy: f64 = (0..m)
        .map(|k| {
            let f = k.min(m - k) as f64 * df;
            let w = if f > 0.0 {
                evsim_road::spectrum::iso2631_wk(f)
            } else {
                0.0
            };
            w * w * (re[k] * re[k] + im[k] * im[k])
        })
        .sum();
    (energy / (m as f64 * n as f64)).sqrt()
}

/// One steady point of the constant-radius test (ISO 4138).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SteadyTurn {
    /// Speed of the COG, m/s.
    pub speed_mps: f64,
    /// Lateral acceleration, m/s².
    pub ay_mps2: f64,
    /// Mean front road-wheel angle δ, rad.
    pub road_wheel_angle_rad: f64,
    /// Radius of the COG's path, v/ψ̇, m.
    pub radius_m: f64,
    /// δ − L/R, rad: the steer beyond the kinematic (Ackermann) angle.
    pub excess_steer_rad: f64,
}

impl SteadyTurn {
    /// From the means over the steady window: speed, yaw rate, a_y and δ, with wheelbase L.
    pub fn new(
        speed_mps: f64,
        yaw_rate_radps: f64,
        ay_mps2: f64,
        delta_rad: f64,
        wheelbase_m: f64,
    ) -> Self {
        let radius_m = speed_mps / yaw_rate_radps;
        Self {
            speed_mps,
            ay_mps2,
            road_wheel_angle_rad: delta_rad,
            radius_m,
            excess_steer_rad: delta_rad - wheelbase_m / radius_m,
        }
    }
}

/// Relative margin of the understeer gradient's a_y window: a speed step aimed at an end of the
/// window lands within a few per mille of it, on either side (measured 0.2501 and 1.0037 for
/// 0.25 and 1 m/s²), and must count.
pub const GRADIENT_WINDOW_MARGIN: f64 = 0.05;

/// The a_y window `[ay_from, ay_to]` widened by [`GRADIENT_WINDOW_MARGIN`] on either side, m/s².
pub fn gradient_window(ay_from: f64, ay_to: f64) -> [f64; 2] {
    [
        ay_from * (1.0 - GRADIENT_WINDOW_MARGIN),
        ay_to * (1.0 + GRADIENT_WINDOW_MARGIN),
    ]
}

/// ISO 4138's understeer gradient, rad/(m/s²), and the number of turns it rests on: the
/// least-squares slope of δ − L/R over a_y for the turns with |a_y| in `[lo, hi]`; `None` with
/// fewer than two such turns.
pub fn understeer_gradient(turns: &[SteadyTurn], [lo, hi]: [f64; 2]) -> Option<(f64, usize)> {
    let points: Vec<(f64, f64)> = turns
        .iter()
        .filter(|p| (lo..=hi).contains(&p.ay_mps2.abs()))
        .map(|p| (p.ay_mps2.abs(), p.excess_steer_rad * p.ay_mps2.signum()))
        .collect();
    least_squares_line(&points).map(|(slope, _)| (slope, points.len()))
}

/// The ISO 7401 step-steer characteristics.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StepResponse {
    /// Steady road-wheel angle (mean over the steady window), rad.
    pub steady_steer_rad: f64,
    /// Steady yaw rate, rad/s.
    pub steady_yaw_rate_radps: f64,
    /// Steady yaw rate over steady road-wheel angle, 1/s.
    pub yaw_rate_gain_per_s: f64,
    /// From 50 % of the steady steer to 90 % of the steady yaw rate, s (ISO 7401's response
    /// time).
    pub response_time_s: f64,
    /// From 50 % of the steady steer to the yaw-rate peak, s (ISO 7401's peak response time).
    pub peak_response_time_s: f64,
    /// Peak yaw rate over steady − 1 (0 if it never exceeds the steady value).
    pub overshoot: f64,
}

/// The step response of `yaw_rate` to `steer` (both sampled at `t`), the steady values being
/// the means over `steady_from..=t_end`. Signs follow the steady steer. `None` if the steady
/// steer is zero or a level is never reached.
pub fn step_response(
    t: &[f64],
    steer: &[f64],
    yaw_rate: &[f64],
    steady_from: f64,
) -> Option<StepResponse> {
    let t_end = *t.last()?;
    let steer_ss = mean_over(t, steer, steady_from, t_end)?;
    let r_ss = mean_over(t, yaw_rate, steady_from, t_end)?;
    if steer_ss == 0.0 || r_ss == 0.0 {
        return None;
    }
    let sign_d = steer_ss.signum();
    let sign_r = r_ss.signum();
    let steer_n: Vec<f64> = steer.iter().map(|v| v * sign_d).collect();
    let r_n: Vec<f64> = yaw_rate.iter().map(|v| v * sign_r).collect();
    let t50 = first_reaching(t, &steer_n, 0.5 * steer_ss.abs(), t[0])?;
    let t90 = first_reaching(t, &r_n, 0.9 * r_ss.abs(), t50)?;
    let (i_peak, peak) = r_n.iter().enumerate().filter(|(i, _)| t[*i] >= t50).fold(
        (0, f64::NEG_INFINITY),
        |(bi, bv), (i, &v)| {
            if v > bv { (i, v) } else { (bi, bv) }
        },
    );
    Some(StepResponse {
        steady_steer_rad: steer_ss,
        steady_yaw_rate_radps: r_ss,
        yaw_rate_gain_per_s: r_ss / steer_ss,
        response_time_s: t90 - t50,
        peak_response_time_s: t[i_peak] - t50,
        overshoot: (peak / r_ss.abs() - 1.0).max(0.0),
    })
}

/// FMVSS 126's yaw-rate ratio ψ̇(t_at)/ψ̇_peak, with ψ̇_peak "the first local peak yaw rate
/// generated by the steering reversal": the first local maximum of |ψ̇| among the samples of
/// the sign `peak_sign` (the second half-wave's) after `peak_from` (the steer's zero crossing).
/// A vehicle that spins has its first peak before the yaw rate runs away, so its ratios exceed
/// the limits, as the standard intends. `None` if there is no such peak or `t_at` is outside
/// the record.
pub fn yaw_rate_ratio(
    t: &[f64],
    yaw_rate: &[f64],
    peak_from: f64,
    peak_sign: f64,
    t_at: f64,
) -> Option<(f64, f64)> {
    let of_sign = |i: usize| t[i] >= peak_from && yaw_rate[i].signum() == peak_sign.signum();
    let peak = (1..yaw_rate.len().saturating_sub(1))
        .find(|&i| {
            of_sign(i)
                && yaw_rate[i].abs() >= yaw_rate[i - 1].abs()
                && yaw_rate[i].abs() > yaw_rate[i + 1].abs()
        })
        .map(|i| yaw_rate[i])?;
    Some((interp(t, yaw_rate, t_at)? / peak, peak))
}

/// The road-wheel angle of FMVSS 126's sine with dwell at `t` after the beginning of steer:
/// `A sin(2π f t)` to the second peak (t = 3/(4f)), held at −A for `dwell_s`, then the last
/// quarter cycle back to zero; zero before and after. Returns 0 outside the manoeuvre.
pub fn sine_with_dwell_rad(t: f64, amplitude_rad: f64, frequency_hz: f64, dwell_s: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    let second_peak = 0.75 / frequency_hz;
    if t <= 0.0 || t >= sine_with_dwell_duration_s(frequency_hz, dwell_s) {
        0.0
    } else if t <= second_peak {
        amplitude_rad * (w * t).sin()
    } else if t <= second_peak + dwell_s {
        -amplitude_rad
    } else {
        amplitude_rad * (w * (t - dwell_s)).sin()
    }
}

/// Duration of the sine with dwell from its beginning to its end of steer, s.
pub fn sine_with_dwell_duration_s(frequency_hz: f64, dwell_s: f64) -> f64 {
    1.0 / frequency_hz + dwell_s
}

/// Mean rate of change of `y` over `[from, from + window]`: (y(from + window) − y(from)) /
/// window.
pub fn mean_rate(t: &[f64], y: &[f64], from: f64, window: f64) -> Option<f64> {
    Some((interp(t, y, from + window)? - interp(t, y, from)?) / window)
}

/// Mean fully developed deceleration (UN ECE R13-H), m/s²: (v_b² − v_e²) / (2 (s_e − s_b))
/// between v_b = 0.8 v₀ and v_e = 0.1 v₀, v₀ the speed at `brake_from`; `s` the distance
/// travelled. `None` if the vehicle does not slow to 0.1 v₀.
pub fn mean_fully_developed_deceleration(
    t: &[f64],
    speed: &[f64],
    distance: &[f64],
    brake_from: f64,
) -> Option<f64> {
    let v0 = interp(t, speed, brake_from)?;
    let neg: Vec<f64> = speed.iter().map(|v| -v).collect();
    let tb = first_reaching(t, &neg, -0.8 * v0, brake_from)?;
    let te = first_reaching(t, &neg, -0.1 * v0, tb)?;
    let (sb, se) = (interp(t, distance, tb)?, interp(t, distance, te)?);
    let (vb, ve) = (0.8 * v0, 0.1 * v0);
    (se > sb).then(|| (vb * vb - ve * ve) / (2.0 * (se - sb)))
}

/// The first sample at which the vehicle has spun: its heading error beyond 90° (ISO 14512's
/// braking in a straight line turned into a spin).
pub fn first_spun(heading_error_rad: &[f64]) -> Option<usize> {
    heading_error_rad
        .iter()
        .position(|h| h.abs() > std::f64::consts::FRAC_PI_2)
}

/// The first sample at which `load` is at or below zero: (time, index).
pub fn first_unloaded(t: &[f64], load: &[f64]) -> Option<(f64, usize)> {
    load.iter().position(|&z| z <= 0.0).map(|i| (t[i], i))
}

/// A point in the road plane, m.
pub type Xy = [f64; 2];

/// The convex hull of `points` in counter-clockwise order (Andrew's monotone chain).
pub fn convex_hull(points: &[Xy]) -> Vec<Xy> {
    let mut p = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: Xy, a: Xy, b: Xy| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut hull: Vec<Xy> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Xy>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// Whether `q` lies inside or on the convex polygon `hull` (counter-clockwise).
pub fn inside_convex(hull: &[Xy], q: Xy) -> bool {
    hull.len() >= 3
        && (0..hull.len()).all(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]) >= 0.0
        })
}

/// Which cones the footprint touches along a trajectory: `footprint` is a convex polygon in the
/// body frame (x forward, y left, about the COG), `pose` gives the COG's (x, y, yaw) at each
/// sample; a cone is hit when its base centre lies inside the footprint at a sample.
pub fn cones_hit(footprint: &[Xy], poses: &[(f64, f64, f64)], cones: &[Xy]) -> Vec<bool> {
    let reach = footprint
        .iter()
        .map(|p| p[0].hypot(p[1]))
        .fold(0.0, f64::max);
    let mut hit = vec![false; cones.len()];
    for &(x, y, yaw) in poses {
        let (s, c) = yaw.sin_cos();
        for (h, cone) in hit.iter_mut().zip(cones) {
            let (dx, dy) = (cone[0] - x, cone[1] - y);
            if *h || dx.hypot(dy) > reach {
                continue;
            }
            // The cone in the body frame.
            *h = inside_convex(footprint, [c * dx + s * dy, -s * dx + c * dy]);
        }
    }
    hit
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spin_is_the_first_heading_error_beyond_90_degrees() {
        assert_eq!(first_spun(&[0.0, 0.5, -1.6, 3.0]), Some(2));
        assert_eq!(first_spun(&[0.0, 1.5, -1.5]), None);
    }

    fn times(dt: f64, end: f64) -> Vec<f64> {
        (0..=((end / dt).round() as usize))
            .map(|i| i as f64 * dt)
            .collect()
    }

    #[test]
    fn interpolation_and_crossings() {
        let t = [0.0, 1.0, 2.0];
        let y = [0.0, 10.0, 0.0];
        assert_eq!(interp(&t, &y, 0.25), Some(2.5));
        assert_eq!(interp(&t, &y, 2.0), Some(0.0));
        assert_eq!(interp(&t, &y, 2.5), None);
        assert_eq!(first_reaching(&t, &y, 5.0, 0.0), Some(0.5));
        assert_eq!(first_reaching(&t, &y, 11.0, 0.0), None);
        assert_eq!(mean_over(&t, &y, 0.5, 2.0), Some(5.0));
        assert_eq!(mean_rate(&t, &y, 0.0, 0.5), Some(10.0));
    }

    #[test]
    fn a_damped_sine_decays_at_its_frequency_and_damping() {
        let (zeta, f) = (0.2_f64, 1.5);
        let wd = 2.0 * std::f64::consts::PI * f;
        let sigma = zeta * wd / (1.0 - zeta * zeta).sqrt();
        let t: Vec<f64> = (0..8000).map(|k| k as f64 * 0.001).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|t| 0.3 + (-sigma * t).exp() * (wd * t).cos())
            .collect();
        let d = free_decay(&t, &y).unwrap_or_else(|| panic!("no decay"));
        assert!((d.frequency_hz / f - 1.0).abs() < 2e-3, "{d:?}");
        assert!((d.damping_ratio / zeta - 1.0).abs() < 1e-2, "{d:?}");
        assert!(free_decay(&t, &vec![1.0; t.len()]).is_none());
    }

    #[test]
    fn the_weighted_rms_of_a_sine_is_its_rms_times_the_weighting() {
        // 4 Hz, amplitude 2: RMS √2, W_k(4 Hz) = 0.967 (ISO 2631-1 Table 3).
        let dt = 0.002;
        let a: Vec<f64> = (0..10_000)
            .map(|k| 2.0 * (2.0 * std::f64::consts::PI * 4.0 * k as f64 * dt).sin())
            .collect();
        let rms = iso2631_weighted_rms(&a, dt);
        let expected = 2f64.sqrt() * evsim_road::spectrum::iso2631_wk(4.0);
        assert!((rms / expected - 1.0).abs() < 0.01, "{rms} vs {expected}");
        assert!((evsim_road::spectrum::iso2631_wk(4.0) - 0.967).abs() < 0.03);
    }

    #[test]
    fn the_understeer_gradient_is_the_slope_of_a_known_line_in_the_window() {
        // δ = L/R + K a_y with K = 0.004 rad/(m/s²) up to 1 m/s², then a steeper branch
        // (the limit) that the 0.25–1 m/s² window must leave out.
        let (l, r, k) = (1.7, 40.0, 0.004);
        // The end steps land just outside the window, as measured ones do.
        let turns: Vec<SteadyTurn> = [0.2495, 0.5, 0.75, 1.004, 2.0, 4.0]
            .iter()
            .map(|&ay: &f64| {
                let v = (ay * r).sqrt();
                let excess = if ay <= 1.01 {
                    k * ay
                } else {
                    k + 0.05 * (ay - 1.0)
                };
                SteadyTurn::new(v, v / r, ay, l / r + excess, l)
            })
            .collect();
        let (grad, n) =
            understeer_gradient(&turns, gradient_window(0.25, 1.0)).unwrap_or((f64::NAN, 0));
        assert!((grad - k).abs() < 1e-12, "{grad}");
        assert_eq!(n, 4);
        assert!((turns[5].radius_m - r).abs() < 1e-12);
        assert!(understeer_gradient(&turns[..1], gradient_window(0.25, 1.0)).is_none());
        // A right turn (negative a_y, δ, yaw rate) gives the same gradient.
        let mirrored: Vec<SteadyTurn> = turns
            .iter()
            .map(|p| {
                SteadyTurn::new(
                    p.speed_mps,
                    -p.speed_mps / r,
                    -p.ay_mps2,
                    -p.road_wheel_angle_rad,
                    l,
                )
            })
            .collect();
        let (grad_right, _) =
            understeer_gradient(&mirrored, gradient_window(0.25, 1.0)).unwrap_or((f64::NAN, 0));
        assert!((grad_right - k).abs() < 1e-12, "{grad_right}");
    }

    /// A steer ramp to δ₀ over 0.1 s at t = 1 s, and a yaw rate of an underdamped second-order
    /// response (ω_n, ζ) to an ideal step at 1.05 s, the ramp's 50 % point.
    fn second_order_step(omega_n: f64, zeta: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let t = times(0.001, 6.0);
        let (d0, gain) = (0.02, 8.0);
        let steer: Vec<f64> = t
            .iter()
            .map(|&ti| d0 * ((ti - 1.0) / 0.1).clamp(0.0, 1.0))
            .collect();
        let wd = omega_n * (1.0 - zeta * zeta).sqrt();
        let phi = (1.0 - zeta * zeta).sqrt().atan2(zeta);
        let r: Vec<f64> = t
            .iter()
            .map(|&ti| {
                let s = ti - 1.05;
                if s <= 0.0 {
                    0.0
                } else {
                    gain * d0
                        * (1.0
                            - (-zeta * omega_n * s).exp() / (1.0 - zeta * zeta).sqrt()
                                * (wd * s + phi).sin())
                }
            })
            .collect();
        (t, steer, r)
    }

    #[test]
    fn step_response_of_a_second_order_yaw_rate() {
        let (omega_n, zeta) = (8.0, 0.5);
        let (t, steer, r) = second_order_step(omega_n, zeta);
        let m = step_response(&t, &steer, &r, 5.0).unwrap_or_else(|| panic!("no response"));
        assert!((m.yaw_rate_gain_per_s - 8.0).abs() < 1e-3, "{m:?}");
        // Overshoot exp(−ζπ/√(1−ζ²)), peak at π/ω_d after the step.
        let wd = omega_n * (1.0 - zeta * zeta).sqrt();
        let overshoot = (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
        assert!(
            (m.overshoot - overshoot).abs() < 1e-3,
            "{m:?} vs {overshoot}"
        );
        assert!(
            (m.peak_response_time_s - std::f64::consts::PI / wd).abs() < 2e-3,
            "{m:?}"
        );
        // The 90 % time by bisection on the analytic response.
        let f = |s: f64| {
            let phi = (1.0 - zeta * zeta).sqrt().atan2(zeta);
            1.0 - (-zeta * omega_n * s).exp() / (1.0 - zeta * zeta).sqrt() * (wd * s + phi).sin()
                - 0.9
        };
        let (mut lo, mut hi) = (0.0, std::f64::consts::PI / wd);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < 0.0 { lo = mid } else { hi = mid }
        }
        assert!((m.response_time_s - lo).abs() < 2e-3, "{m:?} vs {lo}");
    }

    #[test]
    fn a_first_order_response_has_no_overshoot_and_a_90_percent_time_of_tau_ln_10() {
        let tau = 0.2;
        let t = times(0.001, 5.0);
        let steer: Vec<f64> = t
            .iter()
            .map(|&ti| if ti >= 1.0 { -0.01 } else { 0.0 })
            .collect();
        let r: Vec<f64> = t
            .iter()
            .map(|&ti| {
                if ti >= 1.0 {
                    -0.1 * (1.0 - (-(ti - 1.0) / tau).exp())
                } else {
                    0.0
                }
            })
            .collect();
        let m = step_response(&t, &steer, &r, 4.0).unwrap_or_else(|| panic!("no response"));
        // The last sample exceeds the window mean by e^(−15)-ish: no real overshoot.
        assert!(m.overshoot < 1e-6, "{m:?}");
        assert!((m.yaw_rate_gain_per_s - 10.0).abs() < 1e-3);
        assert!((m.response_time_s - tau * 10f64.ln()).abs() < 2e-3, "{m:?}");
    }

    #[test]
    fn sine_with_dwell_shape() {
        let (a, f, dwell) = (0.1, 0.7, 0.5);
        let end = sine_with_dwell_duration_s(f, dwell);
        assert!((end - (1.0 / 0.7 + 0.5)).abs() < 1e-12);
        assert_eq!(sine_with_dwell_rad(-0.1, a, f, dwell), 0.0);
        assert!((sine_with_dwell_rad(0.25 / f, a, f, dwell) - a).abs() < 1e-12);
        for at in [0.75 / f, 0.75 / f + 0.25, 0.75 / f + dwell] {
            assert!(
                (sine_with_dwell_rad(at, a, f, dwell) + a).abs() < 1e-12,
                "{at}"
            );
        }
        assert!(sine_with_dwell_rad(end - 1e-3, a, f, dwell).abs() < 1e-3);
        assert_eq!(sine_with_dwell_rad(end + 0.1, a, f, dwell), 0.0);
    }

    #[test]
    fn yaw_rate_ratio_takes_the_second_half_waves_peak() {
        let t = times(0.01, 4.0);
        // A first positive lobe, a negative lobe with peak −0.5 at t = 2, decaying after.
        let r: Vec<f64> = t
            .iter()
            .map(|&ti| {
                if ti < 1.0 {
                    0.3 * (std::f64::consts::PI * ti).sin()
                } else {
                    -0.5 * (-(ti - 2.0).powi(2)).exp()
                }
            })
            .collect();
        let (ratio, peak) = yaw_rate_ratio(&t, &r, 1.0, -1.0, 3.0).unwrap_or((f64::NAN, 0.0));
        assert!((peak + 0.5).abs() < 1e-12);
        assert!((ratio - (-1f64).exp()).abs() < 1e-9, "{ratio}");
        // A spin: after the first peak the yaw rate runs away; the ratio is over that first
        // peak, so it exceeds 1.
        let spin: Vec<f64> = t
            .iter()
            .zip(&r)
            .map(|(&ti, &ri)| {
                if ti > 2.5 {
                    ri - (ti - 2.5).powi(2)
                } else {
                    ri
                }
            })
            .collect();
        let (ratio, peak) = yaw_rate_ratio(&t, &spin, 1.0, -1.0, 3.5).unwrap_or((f64::NAN, 0.0));
        assert!((peak + 0.5).abs() < 1e-12, "{peak}");
        assert!(ratio > 1.0, "{ratio}");
    }

    #[test]
    fn mfdd_of_a_constant_deceleration() {
        let t = times(0.01, 10.0);
        let (v0, a) = (20.0, 3.0);
        let v: Vec<f64> = t
            .iter()
            .map(|&ti| (v0 - a * (ti - 1.0).max(0.0)).max(0.0))
            .collect();
        let s: Vec<f64> = t
            .iter()
            .map(|&ti| {
                let tb = (ti - 1.0).clamp(0.0, v0 / a);
                v0 * ti.min(1.0) + v0 * tb - 0.5 * a * tb * tb
            })
            .collect();
        let d = mean_fully_developed_deceleration(&t, &v, &s, 1.0).unwrap_or(f64::NAN);
        assert!((d - a).abs() < 0.01, "{d}");
        assert_eq!(
            first_unloaded(&t, &v).map(|p| p.1),
            v.iter().position(|&x| x <= 0.0)
        );
    }

    #[test]
    fn cones_inside_the_footprint_along_a_path_are_hit() {
        // A 2 m × 1 m footprint driving along y = 0, then sidestepping to y = 1 from x = 10.
        let hull = convex_hull(&[
            [1.0, 0.5],
            [-1.0, 0.5],
            [1.0, -0.5],
            [-1.0, -0.5],
            [0.0, 0.0],
        ]);
        assert_eq!(hull.len(), 4);
        assert!(inside_convex(&hull, [0.9, -0.49]));
        assert!(!inside_convex(&hull, [1.01, 0.0]));
        let poses: Vec<(f64, f64, f64)> = (0..200)
            .map(|i| {
                let x = i as f64 * 0.1;
                (x, if x < 10.0 { 0.0 } else { 1.0 }, 0.0)
            })
            .collect();
        let cones = [
            [5.0, 0.6],
            [5.0, -0.45],
            [15.0, 0.6],
            [15.0, 1.6],
            [25.0, 1.0],
        ];
        assert_eq!(
            cones_hit(&hull, &poses, &cones),
            [false, true, true, false, false]
        );
        // Yawed by 90° the footprint is 1 m long along x and 2 m wide.
        let turned = [(0.0, 0.0, std::f64::consts::FRAC_PI_2)];
        assert_eq!(
            cones_hit(&hull, &turned, &[[0.0, 0.9], [0.6, 0.0]]),
            [true, false]
        );
    }
}
