//! Braking beyond the paper (`[braking]` in a scenario): the driver's brake pedal, the blending
//! of the controller's negative demand between regeneration and the friction brakes, ABS on the
//! friction brakes and ESC by differential braking. Engine-free: the simulator feeds it the
//! measurements of each control period and applies the torques it returns.
//!
//! Per control period, in order:
//! 1. [`Braking::shape_motor_commands`]: while the pedal is pressed the motors do not drive
//!    (a positive demand is cut to zero, as a driver's foot leaves the accelerator); a negative
//!    demand D = Σ G_i T_m,i of the controller is scaled onto the motors by the blending's share.
//! 2. The motors deliver what their limits and the battery allow.
//! 3. [`Braking::brake_torques`]: the friction brakes take what the blending leaves of D (the
//!    whole shortfall: with `series` that is every N m the motors, the battery or the low-speed
//!    fade could not regenerate), at least the pedal's pressure, split by the vehicle's
//!    distribution, plus ESC's differential torque; through the actuator lag, then capped per
//!    wheel by ABS.

use serde::{Deserialize, Serialize};

use evsim_vehicle::error::{check_non_negative, check_positive};
use evsim_vehicle::{BrakeSystem, FieldError};

use crate::observation::MotorCommand;
use crate::vectoring::yaw_rate_reference_radps;

/// Time constant of the low-pass filter on the wheel acceleration ABS reads, s: the
/// differentiated wheel speed carries the tyre's torsional mode (tens of Hz), which production
/// ABS filters out too.
pub const WHEEL_ACCEL_FILTER_S: f64 = 0.01;

/// Below this wheel-centre speed ABS's slip is taken over this speed instead, m/s: the slip
/// thresholds become thresholds on the speed difference r ω − v (production systems switch to
/// speed-difference thresholds at low speed too, where the ratio magnifies the tyre's torsional
/// oscillation).
pub const ABS_SLIP_SPEED_FLOOR_MPS: f64 = 5.0;

/// The slip ABS reads of wheel `i`: (r ω − v) / max(|v|, [`ABS_SLIP_SPEED_FLOOR_MPS`]).
fn abs_slip(wheels: &WheelInputs, i: usize) -> f64 {
    let v = wheels.centre_speed_mps[i];
    (wheels.radius_m[i] * wheels.omega_radps[i] - v) / v.abs().max(ABS_SLIP_SPEED_FLOOR_MPS)
}

/// How the controller's negative (braking) demand is shared between the motors and the
/// friction brakes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Blending {
    /// The motors take the whole demand, within their limits (the paper's and the default):
    /// the friction brakes act only on the pedal.
    #[default]
    RegenOnly,
    /// Regeneration first, within the motors' torque, power, current and voltage limits, the
    /// battery's charge limits and the low-speed fade; the friction brakes take the rest.
    Series,
    /// A fixed share (`parallel_regen_share`, faded at low speed) on the motors, the rest, and
    /// whatever the motors cannot deliver of their share, on the friction brakes.
    Parallel,
}

/// `[braking.abs]`: a rule-based wheel-slip controller on each friction brake, as production
/// systems work (Bosch's build/hold/release cycle), with the wheel's slip (r ω − v)/v against
/// the wheel centre's speed v (an ideal reference-speed estimate; below
/// [`ABS_SLIP_SPEED_FLOOR_MPS`] over that speed instead) and its circumferential acceleration
/// r ω̇ (low-passed over [`WHEEL_ACCEL_FILTER_S`]).
///
/// Phases per wheel, acting on a ceiling of the wheel's brake torque:
/// - build: the ceiling rises quickly back to `rebuild_share` of the torque at which the wheel
///   last began to lock, then at `build_rate_per_s` of it per second, and past it (the road
///   got grippier) at `build_rate_per_s` of the wheel's capacity per second, up to no ceiling
///   at all (the capacity);
/// - release, entered when the slip falls below −`release_slip`, or below −`hold_slip` while
///   the wheel decelerates faster than `wheel_decel_mps2`: the ceiling decays at
///   `release_rate_per_s`, times |slip| / `release_slip` where that is more than 1;
/// - hold, entered from release once the wheel re-accelerates (r ω̇ > `reaccel_mps2`) or its
///   slip recovers above −`hold_slip`: the ceiling is held; back to build once the slip is above
///   −`hold_slip` and the wheel no longer re-accelerates.
///
/// Below `min_speed_mps` of the wheel centre ABS lets go (the wheels may lock to stop).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AbsConfig {
    /// On (default false).
    #[serde(default)]
    pub enabled: bool,
    /// Braking slip beyond which the brake releases, − (default 0.2). The defaults suit tyres
    /// whose force peaks between about 10 and 25 % slip, as the presets' (Pacejka B = 10,
    /// C = 1.9, E = 0.97: peak at 18 %); set them for another tyre.
    #[serde(default = "defaults::release_slip")]
    pub release_slip: f64,
    /// Braking slip within which it may build again, − (default 0.12; below `release_slip`).
    #[serde(default = "defaults::hold_slip")]
    pub hold_slip: f64,
    /// Wheel deceleration that, with a slip beyond `hold_slip`, signals a wheel about to lock,
    /// m/s² (default 15, about 1.5 g: more than the road can decelerate the vehicle).
    #[serde(default = "defaults::wheel_decel")]
    pub wheel_decel_mps2: f64,
    /// Wheel re-acceleration that ends a release, m/s² (default 5).
    #[serde(default = "defaults::reaccel")]
    pub reaccel_mps2: f64,
    /// Rate the ceiling falls in release, per second (default 20): it decays exponentially with
    /// time constant 1/20 s, as the pressure through an outlet valve, and faster by the slip
    /// over `release_slip` when the slip is deeper (5 times at a locked wheel).
    #[serde(default = "defaults::release_rate")]
    pub release_rate_per_s: f64,
    /// Rate it rises in build, share of the torque that last locked the wheel per second
    /// (default 3), once it is back at `rebuild_share` of that torque (it rises at
    /// `release_rate_per_s` of it up to there); past that torque, share of the wheel's capacity
    /// per second.
    #[serde(default = "defaults::build_rate")]
    pub build_rate_per_s: f64,
    /// Share of the last locking torque the ceiling returns to quickly after a release, in
    /// (0, 1) (default 0.8).
    #[serde(default = "defaults::rebuild_share")]
    pub rebuild_share: f64,
    /// Wheel-centre speed below which ABS is off, m/s (default 1.5).
    #[serde(default = "defaults::abs_min_speed")]
    pub min_speed_mps: f64,
    /// Yaw-moment build-up delay on the front axle, s (default 0.7; 0: off). While ABS controls
    /// a front wheel, the other front wheel's torque may exceed that wheel's by at most its
    /// capacity times the time since ABS first acted on the axle over this delay, so that on
    /// μ-split the yaw moment builds over this time and a driver can counter-steer (production
    /// systems do the same; 0.7 s is a rule of thumb, not a published value). The rear axle is
    /// controlled select-low: while ABS controls a rear wheel, every rear wheel gets the lowest
    /// rear torque.
    #[serde(default = "defaults::yaw_buildup")]
    pub yaw_moment_buildup_s: f64,
}

/// `[braking.esc]`: stability control by differential braking (beyond the paper). The yaw-rate
/// reference is the torque vectoring's single-track one, r_ref = v δ / (L + K_us v²) within
/// μ g / v ([`yaw_rate_reference_radps`]). Beyond a dead band |r − r_ref| >
/// `deadband_radps`, ESC asks for the yaw moment M = −K (r − r_ref) (outside the dead band)
/// and brakes one wheel: on the side that makes M (a right wheel for M < 0), the front one when
/// the vehicle oversteers (|r| > |r_ref|), the rear one when it understeers. The wheel's torque
/// is |M| r_i / |y_i| within its capacity; while ESC brakes, the motors do not drive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EscConfig {
    /// On (default false).
    #[serde(default)]
    pub enabled: bool,
    /// Yaw-moment gain K, N m/(rad/s) (default: I_z / 0.1 s, the torque vectoring's K_p).
    #[serde(default)]
    pub gain_nm_per_radps: Option<f64>,
    /// Yaw-rate error tolerated without braking, rad/s (default 0.05).
    #[serde(default = "defaults::deadband")]
    pub deadband_radps: f64,
    /// Understeer gradient of the reference, rad/(m/s²) (default 0: neutral).
    #[serde(default)]
    pub understeer_gradient_rad_per_mps2: f64,
    /// Speed below which ESC is off, m/s (default 5).
    #[serde(default = "defaults::esc_min_speed")]
    pub min_speed_mps: f64,
}

mod defaults {
    pub fn release_slip() -> f64 {
        0.2
    }
    pub fn hold_slip() -> f64 {
        0.12
    }
    pub fn wheel_decel() -> f64 {
        15.0
    }
    pub fn reaccel() -> f64 {
        5.0
    }
    pub fn release_rate() -> f64 {
        20.0
    }
    pub fn build_rate() -> f64 {
        3.0
    }
    pub fn rebuild_share() -> f64 {
        0.8
    }
    pub fn abs_min_speed() -> f64 {
        1.5
    }
    pub fn yaw_buildup() -> f64 {
        0.7
    }
    pub fn regen_release() -> f64 {
        0.02
    }
    pub fn regen_recover() -> f64 {
        0.2
    }
    pub fn deadband() -> f64 {
        0.05
    }
    pub fn esc_min_speed() -> f64 {
        5.0
    }
    pub fn regen_share() -> f64 {
        0.5
    }
    pub fn fade_speed() -> f64 {
        2.0
    }
}

impl Default for AbsConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            release_slip: defaults::release_slip(),
            hold_slip: defaults::hold_slip(),
            wheel_decel_mps2: defaults::wheel_decel(),
            reaccel_mps2: defaults::reaccel(),
            release_rate_per_s: defaults::release_rate(),
            build_rate_per_s: defaults::build_rate(),
            rebuild_share: defaults::rebuild_share(),
            min_speed_mps: defaults::abs_min_speed(),
            yaw_moment_buildup_s: defaults::yaw_buildup(),
        }
    }
}

impl Default for EscConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            gain_nm_per_radps: None,
            deadband_radps: defaults::deadband(),
            understeer_gradient_rad_per_mps2: 0.0,
            min_speed_mps: defaults::esc_min_speed(),
        }
    }
}

/// `[braking.regen_slip]`: the EV's own anti-lock on regeneration (beyond the paper): each
/// motor's regenerative torque is scaled by a factor f ∈ [0, 1] that falls to 0 within
/// `release_time_s` while the wheel's braking slip (as ABS reads it) is beyond `slip_limit`
/// and recovers to 1 within `recover_time_s` otherwise. The motors act within a control
/// period, far faster than a hydraulic valve, so this runs every step; with `series` the
/// friction brakes take what it removes (so use it with ABS there).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegenSlipConfig {
    /// On (default false).
    #[serde(default)]
    pub enabled: bool,
    /// Braking slip beyond which regeneration is cut back, − (default 0.12).
    #[serde(default = "defaults::hold_slip")]
    pub slip_limit: f64,
    /// Time for the factor to fall from 1 to 0, s (default 0.02).
    #[serde(default = "defaults::regen_release")]
    pub release_time_s: f64,
    /// Time for it to recover from 0 to 1, s (default 0.2).
    #[serde(default = "defaults::regen_recover")]
    pub recover_time_s: f64,
}

impl Default for RegenSlipConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            slip_limit: defaults::hold_slip(),
            release_time_s: defaults::regen_release(),
            recover_time_s: defaults::regen_recover(),
        }
    }
}

/// `[braking]` of a scenario. Absent: `regen_only`, no pedal, no ABS, no ESC (the paper's runs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrakingConfig {
    /// `"regen_only"` (default), `"series"` or `"parallel"`.
    #[serde(default)]
    pub blending: Blending,
    /// The motors' share of a braking demand with `parallel`, in [0, 1] (default 0.5; 0: the
    /// friction brakes alone).
    #[serde(default = "defaults::regen_share")]
    pub parallel_regen_share: f64,
    /// With `series` and `parallel`, regeneration fades out linearly below this vehicle speed,
    /// to 0 at rest, m/s (default 2; the friction brakes take over, as production EVs do
    /// because a PMSM's regenerative torque vanishes near standstill).
    #[serde(default = "defaults::fade_speed")]
    pub regen_fade_speed_mps: f64,
    /// The driver's brake pedal over time, `[[t_s, pedal], ...]`, pedal in [0, 1], linear
    /// between points and held outside them (default none). Pedal p sets a pressure of p times
    /// the vehicle's `max_pressure_bar` (split by its distribution) and, while p > 0, the
    /// motors do not drive.
    #[serde(default)]
    pub pedal: Option<Vec<[f64; 2]>>,
    /// ABS on the friction brakes.
    #[serde(default)]
    pub abs: AbsConfig,
    /// ESC by differential braking.
    #[serde(default)]
    pub esc: EscConfig,
    /// The motors' anti-lock on regeneration.
    #[serde(default)]
    pub regen_slip: RegenSlipConfig,
}

impl Default for BrakingConfig {
    fn default() -> Self {
        Self {
            blending: Blending::RegenOnly,
            parallel_regen_share: defaults::regen_share(),
            regen_fade_speed_mps: defaults::fade_speed(),
            pedal: None,
            abs: AbsConfig::default(),
            esc: EscConfig::default(),
            regen_slip: RegenSlipConfig::default(),
        }
    }
}

impl BrakingConfig {
    /// The first setting that asks for friction brakes, as (field, value); None for the
    /// paper's motors-only braking.
    pub fn friction_brake_setting(&self) -> Option<(&'static str, &'static str)> {
        match self.blending {
            Blending::Series => Some(("braking.blending", "\"series\"")),
            Blending::Parallel => Some(("braking.blending", "\"parallel\"")),
            Blending::RegenOnly if self.pedal.is_some() => Some(("braking.pedal", "[...]")),
            Blending::RegenOnly if self.abs.enabled => Some(("braking.abs.enabled", "true")),
            Blending::RegenOnly if self.esc.enabled => Some(("braking.esc.enabled", "true")),
            Blending::RegenOnly => None,
        }
    }

    /// Whether the run uses the friction brakes at all.
    pub fn uses_friction_brakes(&self) -> bool {
        self.friction_brake_setting().is_some()
    }

    /// Checks the values (field names under `braking`).
    pub fn validate(&self) -> Result<(), FieldError> {
        let share = self.parallel_regen_share;
        if !(share.is_finite() && (0.0..=1.0).contains(&share)) {
            return Err(FieldError::new(
                "braking.parallel_regen_share",
                share,
                "must be in [0, 1]",
            ));
        }
        check_non_negative("braking.regen_fade_speed_mps", self.regen_fade_speed_mps)?;
        if let Some(points) = &self.pedal {
            if points.is_empty() {
                return Err(FieldError::new(
                    "braking.pedal",
                    "[]",
                    "give at least one [t_s, pedal] point",
                ));
            }
            for (i, [t, p]) in points.iter().enumerate() {
                let at = format!("braking.pedal[{}]", i + 1);
                if !(t.is_finite() && p.is_finite() && (0.0..=1.0).contains(p)) {
                    return Err(FieldError::new(
                        at,
                        format!("[{t}, {p}]"),
                        "needs a finite time and a pedal in [0, 1]",
                    ));
                }
                if i > 0 && *t <= points[i - 1][0] {
                    return Err(FieldError::new(
                        at,
                        format!("[{t}, {p}]"),
                        "times must increase strictly",
                    ));
                }
            }
        }
        let a = &self.abs;
        for (name, v) in [
            ("release_slip", a.release_slip),
            ("hold_slip", a.hold_slip),
            ("wheel_decel_mps2", a.wheel_decel_mps2),
            ("reaccel_mps2", a.reaccel_mps2),
            ("release_rate_per_s", a.release_rate_per_s),
            ("build_rate_per_s", a.build_rate_per_s),
        ] {
            check_positive(&format!("braking.abs.{name}"), v)?;
        }
        check_non_negative("braking.abs.min_speed_mps", a.min_speed_mps)?;
        check_non_negative("braking.abs.yaw_moment_buildup_s", a.yaw_moment_buildup_s)?;
        if !(a.rebuild_share > 0.0 && a.rebuild_share < 1.0) {
            return Err(FieldError::new(
                "braking.abs.rebuild_share",
                a.rebuild_share,
                "must be in (0, 1)",
            ));
        }
        if a.release_slip >= 1.0 {
            return Err(FieldError::new(
                "braking.abs.release_slip",
                a.release_slip,
                "must be below 1 (a slip of −1 is a locked wheel)",
            ));
        }
        if a.hold_slip >= a.release_slip {
            return Err(FieldError::new(
                "braking.abs.hold_slip",
                a.hold_slip,
                format!(
                    "the thresholds must be in order 0 < hold_slip < release_slip (= {}) < 1",
                    a.release_slip
                ),
            ));
        }
        let e = &self.esc;
        if let Some(k) = e.gain_nm_per_radps {
            check_non_negative("braking.esc.gain_nm_per_radps", k)?;
        }
        check_non_negative("braking.esc.deadband_radps", e.deadband_radps)?;
        check_non_negative(
            "braking.esc.understeer_gradient_rad_per_mps2",
            e.understeer_gradient_rad_per_mps2,
        )?;
        check_non_negative("braking.esc.min_speed_mps", e.min_speed_mps)?;
        let r = &self.regen_slip;
        check_positive("braking.regen_slip.slip_limit", r.slip_limit)?;
        check_positive("braking.regen_slip.release_time_s", r.release_time_s)?;
        check_positive("braking.regen_slip.recover_time_s", r.recover_time_s)
    }
}

/// ABS phase of one wheel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AbsPhase {
    /// Not limiting, or building the ceiling up again.
    #[default]
    Build,
    /// Holding the ceiling.
    Hold,
    /// Lowering the ceiling.
    Release,
}

/// One wheel's ABS state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AbsWheel {
    /// Phase.
    pub phase: AbsPhase,
    /// Ceiling on the brake torque, N m (None: not limiting).
    pub ceiling_nm: Option<f64>,
    /// The torque at which the wheel last began to lock, N m.
    pub lock_nm: f64,
}

impl AbsWheel {
    /// One control period of the rule of [`AbsConfig`]: the new ceiling for a wheel of
    /// `capacity_nm` that applies `applied_nm`, with braking slip `slip` (eq. (6), negative when
    /// braking), circumferential acceleration `wheel_accel_mps2` and centre speed `speed_mps`.
    pub fn step(
        &mut self,
        cfg: &AbsConfig,
        capacity_nm: f64,
        applied_nm: f64,
        (slip, wheel_accel_mps2, speed_mps): (f64, f64, f64),
        dt_s: f64,
    ) -> Option<f64> {
        if speed_mps < cfg.min_speed_mps {
            *self = Self::default();
            return None;
        }
        let locking = slip < -cfg.release_slip
            || (slip < -cfg.hold_slip && wheel_accel_mps2 < -cfg.wheel_decel_mps2);
        let before = self.phase;
        self.phase = match self.phase {
            AbsPhase::Build if locking => AbsPhase::Release,
            AbsPhase::Release if wheel_accel_mps2 > cfg.reaccel_mps2 || slip > -cfg.hold_slip => {
                AbsPhase::Hold
            }
            AbsPhase::Hold if slip < -cfg.release_slip => AbsPhase::Release,
            AbsPhase::Hold if slip > -cfg.hold_slip && wheel_accel_mps2 <= cfg.reaccel_mps2 => {
                AbsPhase::Build
            }
            p => p,
        };
        if self.phase == AbsPhase::Release && before != AbsPhase::Release {
            self.lock_nm = self.ceiling_nm.unwrap_or(applied_nm).min(applied_nm);
        }
        self.ceiling_nm = match (self.phase, self.ceiling_nm) {
            (AbsPhase::Release, c) => {
                // Faster the deeper the slip (a wheel that met ice locks at once).
                let rate = cfg.release_rate_per_s * (slip.abs() / cfg.release_slip).max(1.0);
                Some(c.unwrap_or(applied_nm) * (1.0 - rate * dt_s).max(0.0))
            }
            (AbsPhase::Hold, c) => Some(c.unwrap_or(applied_nm)),
            (AbsPhase::Build, Some(c)) => {
                // Fast back to `rebuild_share` of the torque that locked the wheel, then slowly;
                // past that torque without locking (the road got grippier) at the rate of the
                // wheel's capacity.
                let rate_nm = if c < cfg.rebuild_share * self.lock_nm {
                    cfg.release_rate_per_s * self.lock_nm
                } else if c < self.lock_nm {
                    cfg.build_rate_per_s * self.lock_nm
                } else {
                    cfg.build_rate_per_s * capacity_nm
                };
                let c = c + rate_nm * dt_s;
                (c < capacity_nm).then_some(c)
            }
            (AbsPhase::Build, None) => None,
        };
        self.ceiling_nm
    }
}

/// What the braking layer measures of each wheel (paper order) in a control period.
#[derive(Debug, Clone, Copy)]
pub struct WheelInputs<'a> {
    /// Vertical loads, N.
    pub load_n: &'a [f64],
    /// Radii, m.
    pub radius_m: &'a [f64],
    /// Spin relative to the carrier, rad/s.
    pub omega_radps: &'a [f64],
    /// Wheel-centre speed along the wheel heading, m/s.
    pub centre_speed_mps: &'a [f64],
    /// Lateral position of each wheel relative to the COG (chassis frame, + left), m.
    pub y_from_cog_m: &'a [f64],
    /// Whether each wheel is ahead of the COG.
    pub front: &'a [bool],
}

/// What ESC sees of the vehicle.
#[derive(Debug, Clone, Copy)]
pub struct YawInputs {
    /// Body speed v_x, m/s.
    pub vx_mps: f64,
    /// Road-wheel angle δ, rad.
    pub steer_rad: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate_radps: f64,
    /// Mean road friction.
    pub mu: f64,
}

/// ESC's output of the last period.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EscOutput {
    /// Yaw-rate reference, rad/s.
    pub r_ref_radps: f64,
    /// Yaw moment asked for, N m (0 inside the dead band).
    pub mz_req_nm: f64,
    /// The wheel braked (index), if any.
    pub wheel: Option<usize>,
}

/// The running braking layer of one simulation.
#[derive(Debug, Clone)]
pub struct Braking {
    config: BrakingConfig,
    /// Whether the scenario has a `[braking]` table (then the run logs the braking columns).
    logged: bool,
    /// Whether the run uses the friction brakes ([`BrakingConfig::uses_friction_brakes`]).
    active: bool,
    /// The pedal's table: times, s, and pedal values (empty: no pedal).
    pedal_table: (Vec<f64>, Vec<f64>),
    wheelbase_m: f64,
    gravity_mps2: f64,
    esc_gain_nm_per_radps: f64,
    /// The torque each actuator applies, N m (≥ 0).
    actuator_nm: Vec<f64>,
    abs: Vec<AbsWheel>,
    /// Time since ABS began to control a front wheel, s (0 while it controls none).
    abs_front_s: f64,
    /// The torque each brake was given in the last period, N m.
    applied_nm: Vec<f64>,
    /// Each wheel's spin in the last period (None before the first).
    last_omega_radps: Vec<Option<f64>>,
    /// Each wheel's circumferential acceleration r ω̇, low-passed over
    /// [`WHEEL_ACCEL_FILTER_S`], m/s².
    wheel_accel_mps2: Vec<f64>,
    /// Scratch: the demanded torque per wheel.
    demand_nm: Vec<f64>,
    /// Each wheel's regeneration factor of [`RegenSlipConfig`].
    regen_factor: Vec<f64>,
    /// The pedal of the current period.
    pedal: f64,
    /// The controller's braking demand of the current period (≤ 0), N m.
    demand_total_nm: f64,
    /// ESC's last output.
    pub esc: EscOutput,
}

impl Braking {
    /// The layer of `config` (None: the scenario has no `[braking]`, the paper's motors-only
    /// braking, not logged) for a vehicle with `wheels` wheels of which `driven` have a motor,
    /// wheelbase L, yaw inertia I_z. Whether the vehicle has the friction brakes the config
    /// asks for ([`BrakingConfig::friction_brake_setting`]) is the caller's to check, against
    /// the vehicle's file.
    pub fn new(
        config: Option<&BrakingConfig>,
        (wheels, driven): (usize, usize),
        wheelbase_m: f64,
        yaw_inertia_kgm2: f64,
        gravity_mps2: f64,
    ) -> Result<Self, FieldError> {
        let logged = config.is_some();
        let default = BrakingConfig::default();
        let config = config.unwrap_or(&default);
        config.validate()?;
        if driven == 0 && config.blending != Blending::RegenOnly {
            return Err(FieldError::new(
                "braking.blending",
                format!("{:?}", config.blending),
                "the vehicle has no motor to regenerate with: use \"regen_only\" (the friction brakes then act on the pedal alone)",
            ));
        }
        Ok(Self {
            config: config.clone(),
            logged,
            active: config.uses_friction_brakes(),
            pedal_table: config.pedal.iter().flatten().map(|[t, p]| (*t, *p)).unzip(),
            wheelbase_m,
            gravity_mps2,
            esc_gain_nm_per_radps: config
                .esc
                .gain_nm_per_radps
                .unwrap_or(yaw_inertia_kgm2 / crate::vectoring::DEFAULT_PROPORTIONAL_TIME_S),
            actuator_nm: vec![0.0; wheels],
            abs: vec![AbsWheel::default(); wheels],
            abs_front_s: 0.0,
            applied_nm: vec![0.0; wheels],
            last_omega_radps: vec![None; wheels],
            wheel_accel_mps2: vec![0.0; wheels],
            demand_nm: vec![0.0; wheels],
            regen_factor: vec![1.0; wheels],
            pedal: 0.0,
            demand_total_nm: 0.0,
            esc: EscOutput::default(),
        })
    }

    /// Whether the run uses the friction brakes.
    pub fn active(&self) -> bool {
        self.active
    }

    /// Whether the run logs its braking: the scenario has a `[braking]` table.
    pub fn logged(&self) -> bool {
        self.logged
    }

    /// The pedal of the current period.
    pub fn pedal(&self) -> f64 {
        self.pedal
    }

    /// ABS state of each wheel.
    pub fn abs_wheels(&self) -> &[AbsWheel] {
        &self.abs
    }

    /// Step 1: the pedal at `t_s` cuts the drive; a braking demand D = Σ G_i T_m,i < 0 is
    /// scaled onto the motors by the blending's share at vehicle speed `vx_mps` (with
    /// `series` or `parallel`, nothing on a wheel ABS controls). `commands[k]` is wheel
    /// `driven[k]`'s, with gear `gear[k]`. Nothing changes with `regen_only` and no pedal.
    pub fn shape_motor_commands(
        &mut self,
        t_s: f64,
        vx_mps: f64,
        (driven, gear): (&[usize], &[f64]),
        commands: &mut [MotorCommand],
    ) {
        self.pedal = evsim_road::table::interp_held(&self.pedal_table.0, &self.pedal_table.1, t_s);
        self.demand_total_nm = 0.0;
        if !self.active() {
            return;
        }
        let esc_cuts = self.esc.wheel.is_some();
        if self.pedal > 0.0 || esc_cuts {
            for c in commands.iter_mut() {
                c.torque_nm = c.torque_nm.min(0.0);
            }
        }
        let demand: f64 = commands
            .iter()
            .zip(gear)
            .map(|(c, g)| c.torque_nm * g)
            .sum();
        if demand >= 0.0 {
            return;
        }
        self.demand_total_nm = demand;
        let fade = if self.config.regen_fade_speed_mps > 0.0 {
            (vx_mps.abs() / self.config.regen_fade_speed_mps).min(1.0)
        } else {
            1.0
        };
        let share = match self.config.blending {
            Blending::RegenOnly => return,
            Blending::Series => fade,
            Blending::Parallel => self.config.parallel_regen_share * fade,
        };
        for (c, &i) in commands.iter_mut().zip(driven) {
            // While ABS controls a wheel its regeneration goes to the friction brake (which ABS
            // modulates), as production systems do.
            let abs_controls = self.abs[i].ceiling_nm.is_some();
            c.torque_nm *= if abs_controls { 0.0 } else { share };
        }
    }

    /// Whether the motors' anti-lock on regeneration is on.
    pub fn regen_slip_enabled(&self) -> bool {
        self.config.regen_slip.enabled
    }

    /// Step 1b, after [`Self::shape_motor_commands`]: the motors' anti-lock on regeneration
    /// ([`RegenSlipConfig`]) scales each negative command `commands[k]` of wheel `driven[k]`.
    pub fn limit_regen_slip(
        &mut self,
        driven: &[usize],
        wheels: &WheelInputs,
        dt_s: f64,
        commands: &mut [MotorCommand],
    ) {
        let cfg = self.config.regen_slip;
        for (c, &i) in commands.iter_mut().zip(driven) {
            let f = &mut self.regen_factor[i];
            *f = if abs_slip(wheels, i) < -cfg.slip_limit {
                (*f - dt_s / cfg.release_time_s).max(0.0)
            } else {
                (*f + dt_s / cfg.recover_time_s).min(1.0)
            };
            if c.torque_nm < 0.0 {
                c.torque_nm *= *f;
            }
        }
    }

    /// Step 3: each wheel's friction-brake capacity for this period into `out`, N m, given the
    /// wheel torque the motors delivered in total (`delivered_nm`, Σ G_i T_m,i).
    pub fn brake_torques(
        &mut self,
        brakes: &BrakeSystem,
        delivered_nm: f64,
        wheels: &WheelInputs,
        yaw: &YawInputs,
        dt_s: f64,
        out: &mut [f64],
    ) {
        out.fill(0.0);
        if !self.active() {
            return;
        }
        // What the blending leaves of the braking demand for the friction brakes.
        let blended = if self.config.blending == Blending::RegenOnly || self.demand_total_nm >= 0.0
        {
            0.0
        } else {
            (delivered_nm - self.demand_total_nm).max(0.0)
        };
        let total = blended.max(self.pedal * brakes.total_capacity_nm());
        brakes.distribute(total, wheels.load_n, wheels.radius_m, &mut self.demand_nm);
        self.esc_step(brakes, wheels, yaw);
        for (i, t) in out.iter_mut().enumerate() {
            let capacity = brakes.capacity_nm(i);
            let command = self.demand_nm[i].min(capacity);
            self.actuator_nm[i] = brakes.actuator_step(self.actuator_nm[i], command, dt_s);
            // The first period has no earlier spin to differentiate.
            let last = self.last_omega_radps[i].unwrap_or(wheels.omega_radps[i]);
            let raw = wheels.radius_m[i] * (wheels.omega_radps[i] - last) / dt_s;
            self.last_omega_radps[i] = Some(wheels.omega_radps[i]);
            let a = dt_s / (WHEEL_ACCEL_FILTER_S + dt_s);
            self.wheel_accel_mps2[i] += a * (raw - self.wheel_accel_mps2[i]);
            let accel = self.wheel_accel_mps2[i];
            let ceiling = if self.config.abs.enabled && self.actuator_nm[i] > 0.0 {
                // ABS releases from the torque the wheel had, after the axle rules.
                self.abs[i].step(
                    &self.config.abs,
                    capacity,
                    self.applied_nm[i].min(self.actuator_nm[i]),
                    (abs_slip(wheels, i), accel, wheels.centre_speed_mps[i]),
                    dt_s,
                )
            } else {
                self.abs[i] = AbsWheel::default();
                None
            };
            *t = ceiling.map_or(self.actuator_nm[i], |c| self.actuator_nm[i].min(c));
        }
        if self.config.abs.enabled {
            self.axle_rules(brakes, wheels, dt_s, out);
            // The wheel's pressure is what its valves let through: the actuator starts from it
            // when ABS lets go.
            for (a, t) in self.actuator_nm.iter_mut().zip(out.iter()) {
                *a = a.min(*t);
            }
        }
        self.applied_nm.copy_from_slice(out);
    }

    /// ABS's axle rules on the torques `out`: the front axle's yaw-moment build-up delay and
    /// the rear axle's select-low ([`AbsConfig::yaw_moment_buildup_s`]).
    fn axle_rules(
        &mut self,
        brakes: &BrakeSystem,
        wheels: &WheelInputs,
        dt_s: f64,
        out: &mut [f64],
    ) {
        let n = out.len();
        let on_axle = |front: bool| (0..n).filter(move |&i| wheels.front[i] == front);
        let controlled = |front: bool| on_axle(front).any(|i| self.abs[i].ceiling_nm.is_some());
        let lowest =
            |front: bool, out: &[f64]| on_axle(front).map(|i| out[i]).fold(f64::INFINITY, f64::min);
        if controlled(false) {
            let low = lowest(false, out);
            for i in on_axle(false) {
                out[i] = low;
            }
        }
        let buildup = self.config.abs.yaw_moment_buildup_s;
        if buildup <= 0.0 || on_axle(true).count() < 2 || !controlled(true) {
            self.abs_front_s = 0.0;
            return;
        }
        self.abs_front_s += dt_s;
        let low = lowest(true, out);
        for i in on_axle(true) {
            let allowance = brakes.capacity_nm(i) * (self.abs_front_s / buildup).min(1.0);
            out[i] = out[i].min(low + allowance);
        }
    }

    /// ESC: adds its differential brake torque to `demand_nm` and records its output.
    fn esc_step(&mut self, brakes: &BrakeSystem, wheels: &WheelInputs, yaw: &YawInputs) {
        self.esc = EscOutput::default();
        let cfg = &self.config.esc;
        if !cfg.enabled {
            return;
        }
        let r_ref = yaw_rate_reference_radps(
            yaw.vx_mps,
            yaw.steer_rad,
            self.wheelbase_m,
            cfg.understeer_gradient_rad_per_mps2,
            yaw.mu,
            self.gravity_mps2,
        );
        self.esc.r_ref_radps = r_ref;
        let error = yaw.yaw_rate_radps - r_ref;
        if yaw.vx_mps.abs() < cfg.min_speed_mps || error.abs() <= cfg.deadband_radps {
            return;
        }
        let mz = -self.esc_gain_nm_per_radps * (error - cfg.deadband_radps.copysign(error));
        let oversteer = yaw.yaw_rate_radps.abs() > r_ref.abs();
        // A left wheel's brake force turns the vehicle left (M_z = y F_b > 0).
        let wheel = (0..wheels.y_from_cog_m.len())
            .filter(|&i| wheels.front[i] == oversteer && wheels.y_from_cog_m[i] * mz > 0.0)
            .max_by(|&a, &b| {
                wheels.y_from_cog_m[a]
                    .abs()
                    .total_cmp(&wheels.y_from_cog_m[b].abs())
            });
        let Some(i) = wheel else {
            return;
        };
        let torque = (mz.abs() * wheels.radius_m[i] / wheels.y_from_cog_m[i].abs())
            .min(brakes.capacity_nm(i));
        self.demand_nm[i] += torque;
        self.esc = EscOutput {
            r_ref_radps: r_ref,
            mz_req_nm: mz,
            wheel: Some(i),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use evsim_vehicle::{BrakeDistribution, BrakeParams};

    fn brakes() -> BrakeSystem {
        BrakeSystem {
            params: BrakeParams {
                max_pressure_bar: 100.0,
                front_torque_per_bar_nm: 4.0,
                rear_torque_per_bar_nm: 2.0,
                time_constant_s: 0.0,
                distribution: BrakeDistribution::Fixed,
            },
            torque_per_bar_nm: vec![4.0, 4.0, 2.0, 2.0],
        }
    }

    fn inputs(omega: &[f64]) -> WheelInputs<'_> {
        WheelInputs {
            load_n: &[3000.0; 4],
            radius_m: &[0.3; 4],
            omega_radps: omega,
            centre_speed_mps: &[20.0; 4],
            y_from_cog_m: &[0.7, -0.7, 0.7, -0.7],
            front: &[true, true, false, false],
        }
    }

    const STRAIGHT: YawInputs = YawInputs {
        vx_mps: 20.0,
        steer_rad: 0.0,
        yaw_rate_radps: 0.0,
        mu: 0.9,
    };

    fn commands(torque_nm: f64) -> Vec<MotorCommand> {
        vec![
            MotorCommand {
                torque_nm,
                i_od_a: 0.0,
                k: 0.25,
            };
            4
        ]
    }

    /// The brake torques of one 1 ms period with every wheel rolling at 60 rad/s.
    fn brake(b: &mut Braking, delivered_nm: f64, yaw: &YawInputs) -> [f64; 4] {
        let mut out = [0.0; 4];
        b.brake_torques(
            &brakes(),
            delivered_nm,
            &inputs(&[60.0; 4]),
            yaw,
            0.001,
            &mut out,
        );
        out
    }

    fn layer(config: BrakingConfig) -> Braking {
        Braking::new(Some(&config), (4, 4), 2.5, 2000.0, 9.81).unwrap()
    }

    #[test]
    fn regen_only_without_pedal_changes_nothing() {
        let mut b = layer(BrakingConfig::default());
        let mut c = commands(-100.0);
        b.shape_motor_commands(1.0, 20.0, (&[0, 1, 2, 3], &[1.0; 4]), &mut c);
        assert_eq!(c, commands(-100.0));
        let out = brake(&mut b, -400.0, &STRAIGHT);
        assert_eq!(out, [0.0; 4]);
    }

    #[test]
    fn series_gives_the_friction_brakes_only_the_shortfall() {
        let config = BrakingConfig {
            blending: Blending::Series,
            ..BrakingConfig::default()
        };
        let mut b = layer(config);
        let mut c = commands(-100.0);
        b.shape_motor_commands(1.0, 20.0, (&[0, 1, 2, 3], &[1.0; 4]), &mut c);
        assert_eq!(c, commands(-100.0));
        // The motors delivered it all: no friction.
        let mut out = brake(&mut b, -400.0, &STRAIGHT);
        assert_eq!(out, [0.0; 4]);
        // A drive demand puts nothing on the brakes.
        let mut drive = commands(50.0);
        b.shape_motor_commands(1.0, 20.0, (&[0, 1, 2, 3], &[1.0; 4]), &mut drive);
        out = brake(&mut b, 200.0, &STRAIGHT);
        assert_eq!(out, [0.0; 4]);
        // They delivered 100 of 400 N m: 300 on the brakes, split 2:2:1:1.
        b.shape_motor_commands(1.0, 20.0, (&[0, 1, 2, 3], &[1.0; 4]), &mut c);
        out = brake(&mut b, -100.0, &STRAIGHT);
        assert!((out.iter().sum::<f64>() - 300.0).abs() < 1e-9);
        assert!((out[0] - 100.0).abs() < 1e-9 && (out[3] - 50.0).abs() < 1e-9);
        // At 1 m/s half the demand is faded onto the brakes.
        let mut c = commands(-100.0);
        b.shape_motor_commands(1.0, 1.0, (&[0, 1, 2, 3], &[1.0; 4]), &mut c);
        assert!((c[0].torque_nm + 50.0).abs() < 1e-12);
    }

    #[test]
    fn parallel_puts_its_share_on_the_motors_and_the_pedal_cuts_the_drive() {
        let config = BrakingConfig {
            blending: Blending::Parallel,
            parallel_regen_share: 0.25,
            pedal: Some(vec![[0.0, 0.0], [1.0, 0.0], [1.1, 0.5]]),
            ..BrakingConfig::default()
        };
        let mut b = layer(config);
        let mut c = commands(-100.0);
        b.shape_motor_commands(0.5, 20.0, (&[0, 1, 2, 3], &[1.0; 4]), &mut c);
        assert!((c[0].torque_nm + 25.0).abs() < 1e-12);
        let mut c = commands(80.0);
        b.shape_motor_commands(1.1, 20.0, (&[0, 1, 2, 3], &[1.0; 4]), &mut c);
        assert_eq!(c, commands(0.0));
        let out = brake(&mut b, 0.0, &STRAIGHT);
        // Half pedal: half of every capacity (fixed distribution).
        assert!((out[0] - 200.0).abs() < 1e-9 && (out[2] - 100.0).abs() < 1e-9);
    }

    #[test]
    fn abs_releases_a_locking_wheel_and_builds_again_after_it_recovers() {
        let cfg = AbsConfig {
            enabled: true,
            ..AbsConfig::default()
        };
        let mut w = AbsWheel::default();
        let dt = 0.001;
        // Within the slip band nothing happens.
        assert_eq!(w.step(&cfg, 1000.0, 800.0, (-0.03, -5.0, 20.0), dt), None);
        // Slip of 25 %, beyond 20 %: release from the locking 800 N m, decaying at 20 per
        // second times 0.25 / 0.2.
        let c = w.step(&cfg, 1000.0, 800.0, (-0.25, -30.0, 20.0), dt);
        assert_eq!(w.phase, AbsPhase::Release);
        assert!((c.unwrap() - 780.0).abs() < 1e-9);
        // Slip beyond 12 % while the wheel decelerates beyond 15 m/s²: still releasing, at 20.
        let c = w.step(&cfg, 1000.0, 780.0, (-0.15, -20.0, 20.0), dt);
        assert!((c.unwrap() - 780.0 * 0.98).abs() < 1e-9);
        let held = c.unwrap();
        // The wheel re-accelerates: hold.
        let c = w.step(&cfg, 1000.0, held, (-0.15, 20.0, 20.0), dt);
        assert_eq!((w.phase, c), (AbsPhase::Hold, Some(held)));
        // Slip recovered, no longer re-accelerating: build, slowly above 80 % of 800 N m
        // (3 × 800 N m per second).
        let c = w.step(&cfg, 1000.0, held, (-0.05, 0.0, 20.0), dt);
        assert_eq!(w.phase, AbsPhase::Build);
        assert!((c.unwrap() - (held + 2.4)).abs() < 1e-9);
        // Below the minimum speed ABS lets go.
        assert_eq!(w.step(&cfg, 1000.0, 800.0, (-0.9, -50.0, 1.0), dt), None);
    }

    #[test]
    fn regen_slip_control_cuts_a_locking_wheels_regeneration_and_recovers() {
        let config = BrakingConfig {
            regen_slip: RegenSlipConfig {
                enabled: true,
                ..RegenSlipConfig::default()
            },
            ..BrakingConfig::default()
        };
        let mut b = layer(config);
        // Wheel 1 spins at 40 % slip (r ω = 12 m/s at 20 m/s), the others roll.
        let omega = [40.0, 66.6, 66.6, 66.6];
        let mut c = commands(-100.0);
        b.limit_regen_slip(&[0, 1, 2, 3], &inputs(&omega), 0.001, &mut c);
        // 1 ms of the 20 ms release: 95 % of the command left on wheel 1, all of it elsewhere.
        assert!((c[0].torque_nm + 95.0).abs() < 1e-9 && c[1].torque_nm == -100.0);
        for _ in 0..30 {
            c = commands(-100.0);
            b.limit_regen_slip(&[0, 1, 2, 3], &inputs(&omega), 0.001, &mut c);
        }
        assert_eq!(c[0].torque_nm, 0.0);
        // A drive torque is never scaled, and the factor recovers over 200 ms.
        let mut drive = commands(50.0);
        b.limit_regen_slip(&[0, 1, 2, 3], &inputs(&[66.6; 4]), 0.001, &mut drive);
        assert_eq!(drive[0].torque_nm, 50.0);
        let mut c = commands(-100.0);
        b.limit_regen_slip(&[0, 1, 2, 3], &inputs(&[66.6; 4]), 0.001, &mut c);
        assert!((c[0].torque_nm + 100.0 * 0.01).abs() < 1e-9);
    }

    #[test]
    fn esc_brakes_the_outer_front_wheel_when_the_vehicle_oversteers() {
        let config = BrakingConfig {
            esc: EscConfig {
                enabled: true,
                ..EscConfig::default()
            },
            ..BrakingConfig::default()
        };
        let mut b = layer(config);
        // Left turn, δ = 0.02 rad at 20 m/s: r_ref = 0.16 rad/s; the vehicle yaws at 0.3.
        let yaw = YawInputs {
            vx_mps: 20.0,
            steer_rad: 0.02,
            yaw_rate_radps: 0.3,
            mu: 0.9,
        };
        let out = brake(&mut b, 0.0, &yaw);
        assert_eq!(b.esc.wheel, Some(1));
        let mz = -20000.0 * (0.3 - 0.16 - 0.05);
        assert!((b.esc.mz_req_nm - mz).abs() < 1e-6);
        // |M| r / |y| = 771 N m, within the wheel's 400 N m.
        assert!((out[1] - (mz.abs() * 0.3 / 0.7).min(400.0)).abs() < 1e-6);
        assert_eq!(out.iter().filter(|t| **t > 0.0).count(), 1);
        // Understeer in the same turn: the inner (left) rear wheel.
        let yaw = YawInputs {
            yaw_rate_radps: 0.05,
            ..yaw
        };
        let out = brake(&mut b, 0.0, &yaw);
        assert_eq!(b.esc.wheel, Some(2));
        assert!(out[2] > 0.0 && out.iter().filter(|t| **t > 0.0).count() == 1);
    }

    #[test]
    fn bad_values_name_their_field() {
        let mut c = BrakingConfig::default();
        c.abs.hold_slip = 0.3;
        assert_eq!(c.validate().unwrap_err().field, "braking.abs.hold_slip");
        let c = BrakingConfig {
            parallel_regen_share: 1.5,
            ..BrakingConfig::default()
        };
        assert_eq!(
            c.validate().unwrap_err().field,
            "braking.parallel_regen_share"
        );
        let mut c = BrakingConfig::default();
        c.esc.gain_nm_per_radps = Some(f64::NAN);
        assert_eq!(
            c.validate().unwrap_err().field,
            "braking.esc.gain_nm_per_radps"
        );
        let c = BrakingConfig {
            blending: Blending::Series,
            ..BrakingConfig::default()
        };
        // What asks for friction brakes (the caller refuses it on a vehicle without them).
        assert_eq!(
            c.friction_brake_setting(),
            Some(("braking.blending", "\"series\""))
        );
        assert_eq!(BrakingConfig::default().friction_brake_setting(), None);
        let e = Braking::new(Some(&c), (4, 0), 1.0, 100.0, 9.81).unwrap_err();
        assert!(e.reason.contains("no motor"), "{e}");
    }
}
