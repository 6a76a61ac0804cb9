//! The steering system between a driver and the steer joints.
//!
//! A command (road-wheel or handwheel angle) goes through the steering ratio, then an actuator
//! with a rate limit and a first-order lag, giving the centre road-wheel angle δ of the
//! single-track model; an Ackermann split then gives each steered wheel its own angle, clamped
//! to its joint limits.

use evsim_vehicle::FieldError;
use evsim_vehicle::error::{check_non_negative, check_positive};
use serde::{Deserialize, Serialize};

/// What a driver asks of the steering system in one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SteerCommand {
    /// A road-wheel angle at the centre of the steered axle (the single-track model's δ), rad,
    /// positive to the left (ISO 8855).
    RoadWheel(f64),
    /// A steering-wheel (handwheel) angle, rad, positive to the left; divided by the steering
    /// ratio to give the road-wheel angle.
    SteeringWheel(f64),
}

/// Lowest accepted Ackermann percentage: full anti-Ackermann (the outer wheel steers more).
const ACKERMANN_MIN_PERCENT: f64 = -100.0;
/// Highest accepted Ackermann percentage: beyond it the linear blend is far outside any linkage.
const ACKERMANN_MAX_PERCENT: f64 = 150.0;

/// `[steering]` in a scenario. Every field is optional; a missing one takes its default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SteeringConfig {
    /// Ackermann percentage p: 0 = parallel steer, 100 = full Ackermann (every wheel's turn
    /// centre on the rear-axle line), in [−100, 150]; negative is anti-Ackermann. Default 100:
    /// the wheels then roll without scrub about the single-track model's turn centre, so at low
    /// lateral acceleration δ = atan(L/R) holds for the whole vehicle.
    pub ackermann_percent: f64,
    /// Steering ratio: steering-wheel angle / road-wheel angle, > 0 (default 15; typical
    /// passenger cars 14–18).
    pub steering_ratio: f64,
    /// Actuator rate limit on the road-wheel angle, rad/s, > 0; `inf` = no rate limit.
    /// Default 1.0 rad/s (≈ 860 °/s at the handwheel with ratio 15): with the default lag a
    /// handwheel step of up to ≈ 130° still rises from 10 % to 90 % within the 0.15 s of an
    /// ISO 7401 step steer.
    pub rate_limit_radps: f64,
    /// Actuator first-order lag time constant τ, s, >= 0 (default 0.05, a 3.2 Hz corner, about
    /// an electric power-steering actuator's bandwidth; 0 = no lag).
    pub time_constant_s: f64,
}

impl Default for SteeringConfig {
    fn default() -> Self {
        Self {
            ackermann_percent: 100.0,
            steering_ratio: 15.0,
            rate_limit_radps: 1.0,
            time_constant_s: 0.05,
        }
    }
}

impl SteeringConfig {
    /// Checks every field's range; the error names the field as `steering.<field>`.
    pub fn validate(&self) -> Result<(), FieldError> {
        let p = self.ackermann_percent;
        if !(ACKERMANN_MIN_PERCENT..=ACKERMANN_MAX_PERCENT).contains(&p) {
            return Err(FieldError::new(
                "steering.ackermann_percent",
                p,
                "must be a number in [-100, 150]",
            ));
        }
        check_positive("steering.steering_ratio", self.steering_ratio)?;
        let rate = self.rate_limit_radps;
        if rate.is_nan() || rate <= 0.0 {
            return Err(FieldError::new(
                "steering.rate_limit_radps",
                rate,
                "must be a number > 0 (inf for no rate limit)",
            ));
        }
        check_non_negative("steering.time_constant_s", self.time_constant_s)
    }
}

/// One steered wheel's position relative to the rear axle centre, in the chassis frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteeredWheel {
    /// Distance ahead of the rear axle, m (negative behind it).
    pub x_from_rear_axle_m: f64,
    /// Lateral position, left positive, m.
    pub y_m: f64,
    /// Lower steer joint limit, rad.
    pub lower_rad: f64,
    /// Upper steer joint limit, rad.
    pub upper_rad: f64,
}

/// The running steering system: ratio, actuator, Ackermann split.
///
/// The actuator is a position servo whose speed saturates: δ̇ = sat_r((u − δ)/τ), with u the
/// road-wheel command, r the rate limit and τ the time constant. One state does both the rate
/// limit and the lag, and a step response is a ramp at r until |u − δ| = rτ, then the lag's
/// exponential. Each period holds u constant and advances δ by the exact solution of that
/// ODE, so the samples equal the continuous response for any dt > 0: δ never overshoots u, a
/// constant command is held exactly, and a large dt (≫ τ) is as stable as a small one.
///
/// δ is the angle of a virtual wheel on the centreline at L = the steered wheels' mean
/// `x_from_rear_axle_m` (the wheelbase for one steered axle), so the rear-axle centre turns on
/// R = L / tan δ, as in the single-track model.
#[derive(Debug, Clone, PartialEq)]
pub struct SteeringSystem {
    ackermann_percent: f64,
    steering_ratio: f64,
    rate_limit_radps: f64,
    time_constant_s: f64,
    dt_s: f64,
    /// e^(−dt/τ), the lag's decay over one period (0 when τ = 0).
    decay: f64,
    wheels: Vec<SteeredWheel>,
    wheelbase_m: f64,
    road_wheel_rad: f64,
}

impl SteeringSystem {
    /// Validates the configuration, the wheels and the control period `dt_s` (s), and starts
    /// the actuator at zero steer. Wheel errors are named `steered_wheels[i].<field>` (1-based).
    pub fn new(
        config: &SteeringConfig,
        wheels: Vec<SteeredWheel>,
        dt_s: f64,
    ) -> Result<Self, FieldError> {
        config.validate()?;
        check_positive("control_period_s", dt_s)?;
        for (i, w) in wheels.iter().enumerate() {
            let field = |name: &str| format!("steered_wheels[{}].{name}", i + 1);
            if !w.x_from_rear_axle_m.is_finite() {
                return Err(FieldError::new(
                    field("x_from_rear_axle_m"),
                    w.x_from_rear_axle_m,
                    "must be a finite number",
                ));
            }
            if !w.y_m.is_finite() {
                return Err(FieldError::new(
                    field("y_m"),
                    w.y_m,
                    "must be a finite number",
                ));
            }
            if w.lower_rad.is_nan() {
                return Err(FieldError::new(
                    field("lower_rad"),
                    w.lower_rad,
                    "must be a number",
                ));
            }
            if w.upper_rad.is_nan() || w.upper_rad < w.lower_rad {
                return Err(FieldError::new(
                    field("upper_rad"),
                    w.upper_rad,
                    format!("must be a number >= lower_rad ({})", w.lower_rad),
                ));
            }
        }
        let wheelbase_m = if wheels.is_empty() {
            0.0
        } else {
            let mean =
                wheels.iter().map(|w| w.x_from_rear_axle_m).sum::<f64>() / wheels.len() as f64;
            if !mean.is_finite() || mean <= 0.0 {
                return Err(FieldError::new(
                    "steered_wheels.x_from_rear_axle_m",
                    mean,
                    "the steered wheels' mean distance ahead of the rear axle must be > 0",
                ));
            }
            mean
        };
        let tau = config.time_constant_s;
        Ok(Self {
            ackermann_percent: config.ackermann_percent,
            steering_ratio: config.steering_ratio,
            rate_limit_radps: config.rate_limit_radps,
            time_constant_s: tau,
            dt_s,
            decay: if tau > 0.0 { (-dt_s / tau).exp() } else { 0.0 },
            wheels,
            wheelbase_m,
            road_wheel_rad: 0.0,
        })
    }

    /// One control period: from the command to the actuated centre road-wheel angle δ (rad),
    /// then each steered wheel's angle into `wheel_angles_rad` (same order as the wheels), each
    /// clamped to its joint limits. The slice should have one entry per wheel; entries past
    /// the shorter of the two are left alone. A non-finite command makes δ non-finite.
    pub fn step(&mut self, command: SteerCommand, wheel_angles_rad: &mut [f64]) -> f64 {
        let target = match command {
            SteerCommand::RoadWheel(delta) => delta,
            SteerCommand::SteeringWheel(handwheel) => handwheel / self.steering_ratio,
        };
        self.actuate(target);
        let delta = self.road_wheel_rad;
        for (angle, wheel) in wheel_angles_rad.iter_mut().zip(&self.wheels) {
            let a = ackermann_angle_rad(delta, wheel, self.wheelbase_m, self.ackermann_percent);
            *angle = a.clamp(wheel.lower_rad, wheel.upper_rad);
        }
        delta
    }

    /// Advances δ by one period of δ̇ = sat_r((u − δ)/τ) with u = `target` held constant.
    fn actuate(&mut self, target: f64) {
        let (r, tau, dt) = (self.rate_limit_radps, self.time_constant_s, self.dt_s);
        let error = target - self.road_wheel_rad;
        if tau == 0.0 {
            // Pure rate limiter (r may be infinite: then δ = u at once).
            let max_step = r * dt;
            self.road_wheel_rad += error.clamp(-max_step, max_step);
            return;
        }
        // Below |u − δ| = rτ the lag is linear (rτ = ∞ without a rate limit).
        let band = r * tau;
        if error.abs() <= band {
            self.road_wheel_rad = target - error * self.decay;
            return;
        }
        // Saturated: a ramp at r, which reaches the band after t_sat.
        let t_sat = (error.abs() - band) / r;
        if t_sat >= dt {
            self.road_wheel_rad += error.signum() * r * dt;
        } else {
            let remaining = error.signum() * band * (-(dt - t_sat) / tau).exp();
            self.road_wheel_rad = target - remaining;
        }
    }
}

/// Ackermann angle of one wheel for the centre angle δ (rad) and percentage p, with δ defined
/// at a virtual wheel on the centreline `wheelbase_m` (L > 0) ahead of the rear axle.
///
/// The full-Ackermann wheel rolls about the same turn centre as the virtual wheel, (0, R) with
/// R = L / tan δ, so it points perpendicular to the line from that centre: tan δ_full =
/// x / (R − y). Multiplied through by sin δ and cos δ this is δ_full = atan2(x sin δ,
/// L cos δ − y sin δ), which has no singularity at δ = 0 (it gives 0), equals δ for the virtual
/// wheel, is odd in δ for a mirrored pair of wheels, and steers the inner wheel of a turn more.
/// The percentage blends linearly: δ_i = δ + (p/100)(δ_full − δ).
pub fn ackermann_angle_rad(
    delta_rad: f64,
    wheel: &SteeredWheel,
    wheelbase_m: f64,
    percent: f64,
) -> f64 {
    let (sin, cos) = delta_rad.sin_cos();
    let full = (wheel.x_from_rear_axle_m * sin).atan2(wheelbase_m * cos - wheel.y_m * sin);
    delta_rad + percent / 100.0 * (full - delta_rad)
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: f64 = 2.7;
    const TRACK: f64 = 1.6;

    fn wheel(y_m: f64) -> SteeredWheel {
        SteeredWheel {
            x_from_rear_axle_m: L,
            y_m,
            lower_rad: -0.6,
            upper_rad: 0.6,
        }
    }

    fn front_axle() -> Vec<SteeredWheel> {
        vec![wheel(TRACK / 2.0), wheel(-TRACK / 2.0)]
    }

    fn config(percent: f64, rate: f64, tau: f64) -> SteeringConfig {
        SteeringConfig {
            ackermann_percent: percent,
            steering_ratio: 15.0,
            rate_limit_radps: rate,
            time_constant_s: tau,
        }
    }

    fn cot(a: f64) -> f64 {
        1.0 / a.tan()
    }

    #[test]
    fn full_ackermann_satisfies_cot_relation_and_steers_inner_wheel_more() {
        for delta in [0.01, 0.1, 0.3, -0.2] {
            let left = ackermann_angle_rad(delta, &wheel(TRACK / 2.0), L, 100.0);
            let right = ackermann_angle_rad(delta, &wheel(-TRACK / 2.0), L, 100.0);
            // The inner wheel is on the side of the turn; cot δ_o − cot δ_i = t/L.
            let (inner, outer) = if delta > 0.0 {
                (left, right)
            } else {
                (right, left)
            };
            assert!(inner.abs() > delta.abs() && outer.abs() < delta.abs());
            let rel = (cot(outer.abs()) - cot(inner.abs()) - TRACK / L).abs();
            assert!(rel < 1e-12, "delta {delta}: off by {rel}");
            // Each wheel rolls about (0, L / tan δ).
            let r = L / delta.tan();
            assert!((left - (L / (r - TRACK / 2.0)).atan()).abs() < 1e-12);
        }
    }

    #[test]
    fn parallel_and_half_ackermann() {
        let delta = 0.25;
        for y in [TRACK / 2.0, -TRACK / 2.0] {
            let w = wheel(y);
            assert_eq!(ackermann_angle_rad(delta, &w, L, 0.0), delta);
            let full = ackermann_angle_rad(delta, &w, L, 100.0);
            let half = ackermann_angle_rad(delta, &w, L, 50.0);
            assert!((half - 0.5 * (full + delta)).abs() < 1e-15);
            assert!((full - delta).abs() > 0.01);
        }
    }

    #[test]
    fn ackermann_is_odd_and_zero_at_zero() {
        for p in [0.0, 50.0, 100.0, -60.0] {
            for delta in [0.05, 0.4] {
                let left_pos = ackermann_angle_rad(delta, &wheel(0.8), L, p);
                let right_neg = ackermann_angle_rad(-delta, &wheel(-0.8), L, p);
                assert!((left_pos + right_neg).abs() < 1e-15);
            }
            assert_eq!(ackermann_angle_rad(0.0, &wheel(0.8), L, p), 0.0);
        }
        // The virtual centre wheel always gets δ itself.
        assert!((ackermann_angle_rad(0.3, &wheel(0.0), L, 100.0) - 0.3).abs() < 1e-15);
    }

    #[test]
    fn step_response_is_ramp_then_exponential_at_any_dt() {
        let (r, tau, u) = (1.0, 0.05, 0.2);
        // Closed form: ramp at r until u − δ = rτ at t1, then u − rτ e^(−(t − t1)/τ).
        let t1 = (u - r * tau) / r;
        let exact = |t: f64| {
            if t <= t1 {
                r * t
            } else {
                u - r * tau * (-(t - t1) / tau).exp()
            }
        };
        // 0.007 does not divide t1 = 0.15, so one period crosses from ramp to lag.
        for dt in [0.001, 0.007, 0.04] {
            let mut s = SteeringSystem::new(&config(100.0, r, tau), front_axle(), dt).unwrap();
            let mut angles = [0.0; 2];
            for k in 1..=(0.5 / dt) as usize {
                let delta = s.step(SteerCommand::RoadWheel(u), &mut angles);
                let t = k as f64 * dt;
                assert!((delta - exact(t)).abs() < 1e-12, "dt {dt}, t {t}");
            }
        }
    }

    #[test]
    fn small_step_is_pure_lag_and_pure_rate_limit_without_lag() {
        let dt = 0.01;
        let mut lag = SteeringSystem::new(&config(100.0, 1.0, 0.05), vec![], dt).unwrap();
        let mut ramp = SteeringSystem::new(&config(100.0, 1.0, 0.0), vec![], dt).unwrap();
        for k in 1..=30 {
            let t = k as f64 * dt;
            // 0.03 < rτ: the lag alone, u(1 − e^(−t/τ)).
            let d = lag.step(SteerCommand::RoadWheel(-0.03), &mut []);
            assert!((d + 0.03 * (1.0 - (-t / 0.05).exp())).abs() < 1e-15);
            // τ = 0: a ramp at r, then exactly u.
            let d = ramp.step(SteerCommand::RoadWheel(0.155), &mut []);
            assert!((d - (t * 1.0).min(0.155)).abs() < 1e-15, "t {t}");
        }
    }

    #[test]
    fn steady_state_is_exact_and_large_dt_is_stable() {
        // dt = 100 τ: one period lands on the command to rounding, never beyond it.
        let mut s = SteeringSystem::new(&config(100.0, 1.0, 0.05), front_axle(), 5.0).unwrap();
        let mut angles = [0.0; 2];
        for _ in 0..5 {
            let d = s.step(SteerCommand::RoadWheel(0.3), &mut angles);
            assert!(d <= 0.3 && d > 0.3 - 1e-15);
        }
        // Once reached, a constant command is held bit for bit.
        let ideal = config(100.0, f64::INFINITY, 0.0);
        let mut s = SteeringSystem::new(&ideal, front_axle(), 0.001).unwrap();
        for _ in 0..1000 {
            assert_eq!(s.step(SteerCommand::RoadWheel(0.123), &mut angles), 0.123);
        }
    }

    #[test]
    fn steering_wheel_command_is_divided_by_the_ratio() {
        let ideal = config(0.0, f64::INFINITY, 0.0);
        let mut s = SteeringSystem::new(&ideal, front_axle(), 0.001).unwrap();
        let mut angles = [0.0; 2];
        let d = s.step(SteerCommand::SteeringWheel(1.5), &mut angles);
        assert_eq!(d, 0.1);
        assert_eq!(angles, [0.1, 0.1]);
        // No rate limit, lag only: δ = u(1 − e^(−dt/τ)) after one period.
        let lag = config(0.0, f64::INFINITY, 0.05);
        let mut s = SteeringSystem::new(&lag, front_axle(), 0.01).unwrap();
        let d = s.step(SteerCommand::SteeringWheel(3.0), &mut angles);
        assert!((d - 0.2 * (1.0 - (-0.2f64).exp())).abs() < 1e-15);
    }

    #[test]
    fn wheel_angles_follow_ackermann_and_are_clamped() {
        let ideal = config(100.0, f64::INFINITY, 0.0);
        let mut s = SteeringSystem::new(&ideal, front_axle(), 0.001).unwrap();
        let mut angles = [0.0; 2];
        s.step(SteerCommand::RoadWheel(0.2), &mut angles);
        assert_eq!(angles[0], ackermann_angle_rad(0.2, &wheel(0.8), L, 100.0));
        assert_eq!(angles[1], ackermann_angle_rad(0.2, &wheel(-0.8), L, 100.0));
        // 0.55 rad: the inner wheel would exceed its 0.6 rad limit, the outer does not.
        s.step(SteerCommand::RoadWheel(0.55), &mut angles);
        assert_eq!(angles[0], 0.6);
        assert!(angles[1] < 0.55);
        s.step(SteerCommand::RoadWheel(-0.55), &mut angles);
        assert_eq!(angles[1], -0.6);
    }

    #[test]
    fn default_meets_iso_7401_rise_time_for_a_130_degree_handwheel_step() {
        let dt = 1e-4;
        let mut s = SteeringSystem::new(&SteeringConfig::default(), front_axle(), dt).unwrap();
        let handwheel = 130f64.to_radians();
        let u = handwheel / 15.0;
        let (mut t10, mut t90) = (None, None);
        for k in 1..=5000 {
            let d = s.step(SteerCommand::SteeringWheel(handwheel), &mut []);
            let t = k as f64 * dt;
            if d >= 0.1 * u && t10.is_none() {
                t10 = Some(t);
            }
            if d >= 0.9 * u && t90.is_none() {
                t90 = Some(t);
            }
        }
        let rise = t90.unwrap() - t10.unwrap();
        assert!(rise <= 0.15, "rise time {rise} s");
    }

    #[test]
    fn validation_names_the_field() {
        assert_eq!(SteeringConfig::default().validate(), Ok(()));
        let bad = |c: SteeringConfig| c.validate().unwrap_err().field;
        let d = SteeringConfig::default();
        for p in [-101.0, 151.0, f64::NAN] {
            let c = SteeringConfig {
                ackermann_percent: p,
                ..d
            };
            assert_eq!(bad(c), "steering.ackermann_percent");
        }
        for ratio in [0.0, -15.0, f64::INFINITY] {
            let c = SteeringConfig {
                steering_ratio: ratio,
                ..d
            };
            assert_eq!(bad(c), "steering.steering_ratio");
        }
        for rate in [0.0, -1.0, f64::NAN] {
            let c = SteeringConfig {
                rate_limit_radps: rate,
                ..d
            };
            assert_eq!(bad(c), "steering.rate_limit_radps");
        }
        let c = SteeringConfig {
            time_constant_s: -0.01,
            ..d
        };
        assert_eq!(bad(c), "steering.time_constant_s");
        let err = |w: Vec<SteeredWheel>, dt: f64| SteeringSystem::new(&d, w, dt).unwrap_err();
        assert_eq!(err(front_axle(), 0.0).field, "control_period_s");
        let mut w = front_axle();
        w[1].upper_rad = -0.7;
        assert_eq!(err(w, 0.001).field, "steered_wheels[2].upper_rad");
        let mut w = front_axle();
        w[0].y_m = f64::NAN;
        assert_eq!(err(w, 0.001).field, "steered_wheels[1].y_m");
        let mut w = front_axle();
        for wheel in &mut w {
            wheel.x_from_rear_axle_m = -L;
        }
        assert_eq!(err(w, 0.001).field, "steered_wheels.x_from_rear_axle_m");
    }

    #[test]
    fn toml_defaults_infinity_and_unknown_fields() {
        let c: SteeringConfig = toml::from_str("steering_ratio = 16.0").unwrap();
        assert_eq!(
            c,
            SteeringConfig {
                steering_ratio: 16.0,
                ..SteeringConfig::default()
            }
        );
        let c: SteeringConfig = toml::from_str("rate_limit_radps = inf").unwrap();
        assert_eq!(c.rate_limit_radps, f64::INFINITY);
        assert_eq!(c.validate(), Ok(()));
        assert!(toml::from_str::<SteeringConfig>("ratio = 15.0").is_err());
    }
}
