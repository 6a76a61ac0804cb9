//! Drivers: who steers. A path follower (pure pursuit, Stanley, lane keeping) turns the
//! vehicle's pose relative to an [`evsim_road::Path`] into a road-wheel angle; open-loop
//! steering plays back a time series. Every driver ends in a pure transport delay of whole
//! control periods (a human's or a planner's latency). Longitudinal control stays with the
//! controller. Forward driving is assumed.

use std::collections::VecDeque;
use std::f64::consts::PI;

use evsim_road::{Path, Projection};
use evsim_vehicle::FieldError;
use evsim_vehicle::error::{check_non_negative, check_positive};
use serde::{Deserialize, Serialize};

use crate::steering::SteerCommand;

/// Longest accepted delay, s: far beyond any driver's latency, and it bounds the delay line.
const MAX_DELAY_S: f64 = 10.0;
/// On the first command the path is searched from its start (s = 0 ± the hint window) when
/// the point found there is within this distance, m, of the nearest point anywhere: a vehicle
/// placed at the start of a closed or self-crossing path then begins at s ≈ 0, not at the
/// end that coincides with it.
const START_PREFERENCE_M: f64 = 1.0;
/// Stanley cross-track gain of [`DriverConfig::LaneKeeping`], 1/s.
const LANE_KEEPING_GAIN: f64 = 0.5;
/// Stanley softening speed of [`DriverConfig::LaneKeeping`], m/s.
const LANE_KEEPING_SOFTENING_MPS: f64 = 1.0;
/// Stanley yaw-rate damping of [`DriverConfig::LaneKeeping`], s.
const LANE_KEEPING_YAW_RATE_GAIN_S: f64 = 0.15;

fn default_lookahead_min_m() -> f64 {
    4.0
}
fn default_lookahead_time_s() -> f64 {
    0.8
}
fn default_stanley_gain() -> f64 {
    1.5
}
fn default_softening_mps() -> f64 {
    1.0
}
fn default_yaw_rate_gain_s() -> f64 {
    0.1
}

/// `[driver]` in a scenario. A driver only steers; longitudinal control stays with the
/// controller. Every kind takes `delay_s`, a transport delay rounded to whole control periods
/// (default 0, at most 10 s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DriverConfig {
    /// Pure pursuit (Coulter 1992) about the rear axle: the goal is the path point
    /// L_d = max(lookahead_min_m, lookahead_time_s · v) of arc length ahead of the rear axle's
    /// projection, and δ = atan(2 L sin α / l), with α the goal's bearing from the heading and
    /// l its distance (the arc through the goal; exact on a circle the rear axle is on).
    PurePursuit {
        /// Shortest lookahead, m, > 0 (default 4, about 2.4 wheelbases: bounds the loop gain
        /// 2v/L_d² at low speed; the speed term takes over from 5 m/s).
        #[serde(default = "default_lookahead_min_m")]
        lookahead_min_m: f64,
        /// Lookahead per speed, s, >= 0 (default 0.8: the lateral error decays at about
        /// 1/lookahead_time_s = 1.25 /s, damping ratio 1/√2, independently of speed).
        #[serde(default = "default_lookahead_time_s")]
        lookahead_time_s: f64,
        /// Transport delay, s, >= 0 (default 0).
        #[serde(default)]
        delay_s: f64,
    },
    /// Stanley (Thrun et al. 2006; Hoffmann et al. 2007) about the front axle:
    /// δ = ψ_e − atan(k e / (k_soft + v)) + k_r (κ v − r), with ψ_e the path heading minus the
    /// yaw, e the front axle's lateral offset (left positive), κ the path curvature there and r
    /// the yaw rate. The heading term already carries the steady-state steer of a curve (the
    /// front wheel then rolls along the path), so there is no separate curvature feed-forward;
    /// the yaw-rate term damps the yaw mode of a vehicle with tyre slip at speed. The heading
    /// term makes the loop fast (≈ v/L rad/s), so Stanley tolerates little latency: on a
    /// 350 kg single-track with a 50 ms steering lag the defaults stand a further 0.05 s of
    /// delay at 30 m/s and 0.1 s at 10 m/s; pure pursuit stands twice that.
    Stanley {
        /// Cross-track gain k, 1/s, > 0 (default 1.5: an offset decays at about
        /// k v / (k_soft + v) ≈ 1.4 /s at 10 m/s).
        #[serde(default = "default_stanley_gain")]
        gain: f64,
        /// Softening speed k_soft, m/s, >= 0 (default 1): keeps the gain finite at standstill.
        #[serde(default = "default_softening_mps")]
        softening_mps: f64,
        /// Yaw-rate damping k_r, rad per rad/s = s, >= 0 (default 0.1; without it the same
        /// single-track keeps a small weave at 30 m/s).
        #[serde(default = "default_yaw_rate_gain_s")]
        yaw_rate_gain_s: f64,
        /// Transport delay, s, >= 0 (default 0).
        #[serde(default)]
        delay_s: f64,
    },
    /// Holds the path (by default a straight line through the start): Stanley with gain 0.5,
    /// softening 1 m/s and yaw-rate damping 0.15 s, a third of the cross-track gain of
    /// `stanley` for a gentle return to the lane (an offset decays at about 0.45 /s at
    /// 10 m/s) and more yaw damping against yaw disturbances.
    LaneKeeping {
        /// Transport delay, s, >= 0 (default 0).
        #[serde(default)]
        delay_s: f64,
    },
    /// Open-loop steering from a CSV time series `time_s,steer_rad` (linear interpolation,
    /// held outside), applied as a road-wheel or a steering-wheel angle.
    OpenLoop {
        /// The CSV file, relative to the scenario (read by the caller).
        file: std::path::PathBuf,
        /// What the angles are (default `road_wheel`).
        #[serde(default)]
        input: SteerInput,
        /// Transport delay, s, >= 0 (default 0).
        #[serde(default)]
        delay_s: f64,
    },
}

/// What an open-loop schedule's angles are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SteerInput {
    /// Road-wheel angles δ, clamped to the largest road-wheel angle.
    #[default]
    RoadWheel,
    /// Steering-wheel angles, passed on to the steering system (which applies its ratio).
    SteeringWheel,
}

/// Geometry a driver needs, from the vehicle model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverGeometry {
    /// Wheelbase L, m (> 0).
    pub wheelbase_m: f64,
    /// COG to front axle, m (> 0).
    pub cog_to_front_axle_m: f64,
    /// COG to rear axle, m (> 0).
    pub cog_to_rear_axle_m: f64,
    /// Largest road-wheel angle, rad, in (0, π/2).
    pub max_road_wheel_angle_rad: f64,
}

impl DriverGeometry {
    fn validate(&self) -> Result<(), FieldError> {
        check_positive("vehicle.wheelbase_m", self.wheelbase_m)?;
        check_positive("vehicle.cog_to_front_axle_m", self.cog_to_front_axle_m)?;
        check_positive("vehicle.cog_to_rear_axle_m", self.cog_to_rear_axle_m)?;
        let max = self.max_road_wheel_angle_rad;
        if !(max > 0.0 && max < 0.5 * PI) {
            return Err(FieldError::new(
                "vehicle.max_road_wheel_angle_rad",
                max,
                "must be in (0, pi/2)",
            ));
        }
        Ok(())
    }
}

/// What a driver sees each control period (COG position in the world, yaw, forward speed, yaw
/// rate).
#[derive(Debug, Clone, Copy)]
pub struct DriverObservation {
    /// Time, s.
    pub t_s: f64,
    /// COG x in the world, m.
    pub x_m: f64,
    /// COG y in the world, m.
    pub y_m: f64,
    /// Yaw ψ, rad, counter-clockwise from +x.
    pub yaw_rad: f64,
    /// Forward speed v_x in the body frame, m/s.
    pub vx_mps: f64,
    /// Yaw rate r, rad/s, positive counter-clockwise.
    pub yaw_rate_radps: f64,
}

/// A time series `time_s,steer_rad`: at least one row, times strictly increasing.
#[derive(Debug, Clone, PartialEq)]
pub struct SteerSchedule {
    time_s: Vec<f64>,
    steer_rad: Vec<f64>,
}

impl SteerSchedule {
    /// Parses a `time_s,steer_rad` CSV (see [`evsim_road::table::parse_pairs`]), times
    /// strictly increasing.
    pub fn parse_csv(text: &str) -> Result<Self, String> {
        let rows = evsim_road::table::parse_pairs(text, ["time_s", "steer_rad"])?;
        evsim_road::table::check_increasing(&rows, "time_s")?;
        Ok(Self {
            time_s: rows.iter().map(|r| r.1).collect(),
            steer_rad: rows.iter().map(|r| r.2).collect(),
        })
    }

    /// The angle at `t_s`, rad: linear between rows, the first row's before them, the last
    /// row's after them.
    pub fn angle_at(&self, t_s: f64) -> f64 {
        evsim_road::table::interp_held(&self.time_s, &self.steer_rad, t_s)
    }
}

/// The steering law of a running driver.
#[derive(Debug, Clone, PartialEq)]
enum Law {
    PurePursuit {
        lookahead_min_m: f64,
        lookahead_time_s: f64,
    },
    Stanley {
        gain: f64,
        softening_mps: f64,
        yaw_rate_gain_s: f64,
    },
    OpenLoop {
        schedule: SteerSchedule,
        input: SteerInput,
    },
}

/// A running driver: its law, its place along the path and its delay line.
#[derive(Debug, Clone, PartialEq)]
pub struct Driver {
    law: Law,
    geometry: DriverGeometry,
    /// Arc length of the last projection, the hint for the next one.
    s_hint_m: Option<f64>,
    /// The commands still on their way, oldest first; empty without delay.
    delay_line: VecDeque<f64>,
}

impl Driver {
    /// `schedule` is required for OpenLoop (the caller reads the file; other kinds ignore
    /// it); `dt_s` the control
    /// period (for the delay line: a delay of round(delay_s/dt_s) periods; the command before
    /// the first delayed one is 0). Field names in errors start with `driver.`.
    pub fn new(
        config: &DriverConfig,
        geometry: DriverGeometry,
        dt_s: f64,
        schedule: Option<SteerSchedule>,
    ) -> Result<Driver, FieldError> {
        check_positive("control_period_s", dt_s)?;
        geometry.validate()?;
        let (law, delay_s) = match config {
            DriverConfig::PurePursuit {
                lookahead_min_m,
                lookahead_time_s,
                delay_s,
            } => {
                check_positive("driver.lookahead_min_m", *lookahead_min_m)?;
                check_non_negative("driver.lookahead_time_s", *lookahead_time_s)?;
                let law = Law::PurePursuit {
                    lookahead_min_m: *lookahead_min_m,
                    lookahead_time_s: *lookahead_time_s,
                };
                (law, *delay_s)
            }
            DriverConfig::Stanley {
                gain,
                softening_mps,
                yaw_rate_gain_s,
                delay_s,
            } => {
                check_positive("driver.gain", *gain)?;
                check_non_negative("driver.softening_mps", *softening_mps)?;
                check_non_negative("driver.yaw_rate_gain_s", *yaw_rate_gain_s)?;
                let law = Law::Stanley {
                    gain: *gain,
                    softening_mps: *softening_mps,
                    yaw_rate_gain_s: *yaw_rate_gain_s,
                };
                (law, *delay_s)
            }
            DriverConfig::LaneKeeping { delay_s } => {
                let law = Law::Stanley {
                    gain: LANE_KEEPING_GAIN,
                    softening_mps: LANE_KEEPING_SOFTENING_MPS,
                    yaw_rate_gain_s: LANE_KEEPING_YAW_RATE_GAIN_S,
                };
                (law, *delay_s)
            }
            DriverConfig::OpenLoop {
                file,
                input,
                delay_s,
            } => {
                let Some(schedule) = schedule else {
                    return Err(FieldError::new(
                        "driver.file",
                        file.display(),
                        "the schedule of the file was not supplied",
                    ));
                };
                (
                    Law::OpenLoop {
                        schedule,
                        input: *input,
                    },
                    *delay_s,
                )
            }
        };
        check_non_negative("driver.delay_s", delay_s)?;
        if delay_s > MAX_DELAY_S {
            return Err(FieldError::new(
                "driver.delay_s",
                delay_s,
                format!("must be <= {MAX_DELAY_S} s"),
            ));
        }
        let periods = (delay_s / dt_s).round();
        // A delay line of at most a million commands (8 MB).
        if periods > 1e6 {
            return Err(FieldError::new(
                "driver.delay_s",
                delay_s,
                format!("is more than 1e6 control periods of {dt_s} s"),
            ));
        }
        Ok(Driver {
            law,
            geometry,
            s_hint_m: None,
            delay_line: std::iter::repeat_n(0.0, periods as usize).collect(),
        })
    }

    /// One control period: the steering command (clamped to ±max_road_wheel_angle_rad for
    /// road-wheel commands).
    pub fn command(&mut self, obs: &DriverObservation, path: &Path) -> SteerCommand {
        let g = self.geometry;
        let (cos, sin) = (obs.yaw_rad.cos(), obs.yaw_rad.sin());
        let clamp =
            |delta: f64| delta.clamp(-g.max_road_wheel_angle_rad, g.max_road_wheel_angle_rad);
        let (angle, input) = match &self.law {
            &Law::PurePursuit {
                lookahead_min_m,
                lookahead_time_s,
            } => {
                let rear_x = obs.x_m - g.cog_to_rear_axle_m * cos;
                let rear_y = obs.y_m - g.cog_to_rear_axle_m * sin;
                let rear = self.project(path, rear_x, rear_y);
                let lookahead_m = lookahead_min_m.max(lookahead_time_s * obs.vx_mps.abs());
                let goal = path.at(rear.point.s_m + lookahead_m);
                let (dx, dy) = (goal.x_m - rear_x, goal.y_m - rear_y);
                // 2 sin α / l = 2 y / l², y the goal's lateral position in the vehicle frame.
                let lateral = -sin * dx + cos * dy;
                let l2 = dx * dx + dy * dy;
                let curvature = if l2 > 0.0 { 2.0 * lateral / l2 } else { 0.0 };
                (
                    clamp((g.wheelbase_m * curvature).atan()),
                    SteerInput::RoadWheel,
                )
            }
            &Law::Stanley {
                gain,
                softening_mps,
                yaw_rate_gain_s,
            } => {
                let front_x = obs.x_m + g.cog_to_front_axle_m * cos;
                let front_y = obs.y_m + g.cog_to_front_axle_m * sin;
                let front = self.project(path, front_x, front_y);
                let heading_error = evsim_road::wrap_angle(front.point.heading_rad - obs.yaw_rad);
                let cross_track =
                    (gain * front.lateral_error_m).atan2(softening_mps + obs.vx_mps.abs());
                let yaw_damping = yaw_rate_gain_s
                    * (front.point.curvature_per_m * obs.vx_mps - obs.yaw_rate_radps);
                (
                    clamp(heading_error - cross_track + yaw_damping),
                    SteerInput::RoadWheel,
                )
            }
            Law::OpenLoop { schedule, input } => {
                let angle = schedule.angle_at(obs.t_s);
                match input {
                    SteerInput::RoadWheel => (clamp(angle), *input),
                    SteerInput::SteeringWheel => (angle, *input),
                }
            }
        };
        let angle = match self.delay_line.pop_front() {
            Some(oldest) => {
                self.delay_line.push_back(angle);
                oldest
            }
            None => angle,
        };
        match input {
            SteerInput::RoadWheel => SteerCommand::RoadWheel(angle),
            SteerInput::SteeringWheel => SteerCommand::SteeringWheel(angle),
        }
    }

    /// Projects (x, y) onto the path from the last projection (see [`START_PREFERENCE_M`] for
    /// the first).
    fn project(&mut self, path: &Path, x_m: f64, y_m: f64) -> Projection {
        let projection = match self.s_hint_m {
            Some(hint) => path.project(x_m, y_m, Some(hint)),
            None => {
                let global = path.project(x_m, y_m, None);
                let from_start = path.project(x_m, y_m, Some(0.0));
                if from_start.lateral_error_m.abs()
                    <= global.lateral_error_m.abs() + START_PREFERENCE_M
                {
                    from_start
                } else {
                    global
                }
            }
        };
        self.s_hint_m = Some(projection.point.s_m);
        projection
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use evsim_road::SegmentConfig;

    const GEOMETRY: DriverGeometry = DriverGeometry {
        wheelbase_m: 1.65,
        cog_to_front_axle_m: 0.85,
        cog_to_rear_axle_m: 0.8,
        max_road_wheel_angle_rad: 0.5,
    };
    /// Control period of the closed-loop tests, s; the vehicle is integrated at 1 ms.
    const CONTROL_PERIOD_S: f64 = 0.01;

    fn parse<T: serde::de::DeserializeOwned>(text: &str) -> T {
        match toml::from_str(text) {
            Ok(v) => v,
            Err(e) => panic!("{e}"),
        }
    }

    fn default_of(kind: &str) -> DriverConfig {
        parse(&format!("kind = \"{kind}\""))
    }

    fn driver(config: &DriverConfig, dt_s: f64, schedule: Option<SteerSchedule>) -> Driver {
        match Driver::new(config, GEOMETRY, dt_s, schedule) {
            Ok(d) => d,
            Err(e) => panic!("{e}"),
        }
    }

    fn road_wheel(c: SteerCommand) -> f64 {
        match c {
            SteerCommand::RoadWheel(a) => a,
            SteerCommand::SteeringWheel(_) => panic!("expected a road-wheel angle"),
        }
    }

    fn schedule(text: &str) -> SteerSchedule {
        match SteerSchedule::parse_csv(text) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        }
    }

    fn circle(radius_m: f64, laps: f64) -> Path {
        let arc = SegmentConfig::Arc {
            length_m: laps * 2.0 * PI * radius_m.abs(),
            radius_m,
        };
        match Path::from_segments(0.0, 0.0, 0.0, &[arc]) {
            Ok(p) => p,
            Err(e) => panic!("{e}"),
        }
    }

    fn observe(x_m: f64, y_m: f64, yaw_rad: f64, vx_mps: f64) -> DriverObservation {
        DriverObservation {
            t_s: 0.0,
            x_m,
            y_m,
            yaw_rad,
            vx_mps,
            yaw_rate_radps: 0.0,
        }
    }

    #[test]
    fn pure_pursuit_steers_a_circle_at_its_kinematic_angle() {
        let pp = default_of("pure_pursuit");
        let b = GEOMETRY.cog_to_rear_axle_m;
        for r in [40.0, -25.0, 10.0] {
            let path = circle(r, 1.0);
            let expected = (GEOMETRY.wheelbase_m / r).atan();
            // Rear axle on the circle a quarter turn in, heading along it: the arc through the
            // goal is the circle itself, for any lookahead (4, 8 and 24 m here). (With the COG
            // there instead, the heading is off the rear axle's tangent by b/R and δ by a
            // fraction 2b/L_d.)
            let angle = 0.5 * PI * r.signum();
            let (rear_x, rear_y) = (r.abs() * angle.abs().sin(), r * (1.0 - angle.cos()));
            for v in [0.0, 10.0, 30.0] {
                let obs = observe(rear_x + b * angle.cos(), rear_y + b * angle.sin(), angle, v);
                let delta = road_wheel(driver(&pp, 0.01, None).command(&obs, &path));
                assert!(
                    (delta - expected).abs() < 1e-9,
                    "R {r} v {v}: {delta} vs {expected}"
                );
            }
        }
        // Left of a straight path steers right, and the angle is clamped.
        let line = Path::straight(0.0, 0.0, 0.0);
        let mut d = driver(&pp, 0.01, None);
        let delta = road_wheel(d.command(&observe(0.0, 0.5, 0.0, 10.0), &line));
        // Goal 8 m ahead of the rear axle's projection, 0.5 m to the right.
        let l = GEOMETRY.wheelbase_m;
        assert!(
            (delta - (2.0 * l * -0.5 / (64.0 + 0.25)).atan()).abs() < 1e-12,
            "{delta}"
        );
        // Across the path, facing left, at standstill (L_d = 4 m): the arc through the goal
        // would need atan(0.79) = 0.67 rad to the right.
        let mut d = driver(&pp, 0.01, None);
        let delta = road_wheel(d.command(&observe(0.0, 0.0, 0.5 * PI, 0.0), &line));
        assert_eq!(delta, -GEOMETRY.max_road_wheel_angle_rad);
    }

    #[test]
    fn stanley_is_zero_on_the_path_and_signed_off_it() {
        let (k, soft, kr) = (1.5, 1.0, 0.1);
        assert_eq!(
            default_of("stanley"),
            DriverConfig::Stanley {
                gain: k,
                softening_mps: soft,
                yaw_rate_gain_s: kr,
                delay_s: 0.0
            }
        );
        let stanley = default_of("stanley");
        let line = Path::straight(0.0, 0.0, 0.0);
        let steer =
            |obs: DriverObservation| road_wheel(driver(&stanley, 0.01, None).command(&obs, &line));
        let v = 10.0;
        assert_eq!(steer(observe(3.0, 0.0, 0.0, v)), 0.0);
        // Left of the path: steer right by atan(k e / (k_soft + v)).
        let left = steer(observe(0.0, 0.4, 0.0, v));
        assert!(
            (left - -(k * 0.4 / (soft + v)).atan()).abs() < 1e-12,
            "{left}"
        );
        assert!((steer(observe(0.0, -0.4, 0.0, v)) + left).abs() < 1e-12);
        // Yawed left of the path: steer back right by the heading error plus the front axle's
        // offset a sin ψ.
        let psi: f64 = 0.1;
        let yawed = steer(observe(0.0, 0.0, psi, v));
        let e = GEOMETRY.cog_to_front_axle_m * psi.sin();
        assert!(
            (yawed - (-psi - (k * e / (soft + v)).atan())).abs() < 1e-12,
            "{yawed}"
        );
        // Yawing left faster than the path: damped by k_r r.
        let spinning = steer(DriverObservation {
            yaw_rate_radps: 0.2,
            ..observe(0.0, 0.0, 0.0, v)
        });
        assert!((spinning - -kr * 0.2).abs() < 1e-12);
        // On a left circle with the front wheel rolling along it: ψ_e = 0 at the front axle
        // when the yaw equals the path heading there, and the yaw rate matches κ v.
        let r = 40.0;
        let path = circle(r, 1.0);
        let angle: f64 = 1.0;
        let (fx, fy) = (r * angle.sin(), r * (1.0 - angle.cos()));
        let a = GEOMETRY.cog_to_front_axle_m;
        let obs = DriverObservation {
            yaw_rate_radps: v / r,
            ..observe(fx - a * angle.cos(), fy - a * angle.sin(), angle, v)
        };
        assert!(road_wheel(driver(&stanley, 0.01, None).command(&obs, &path)).abs() < 1e-9);
    }

    #[test]
    fn delay_line_delays_by_whole_periods() {
        // A ramp of 1 rad/s, read as road-wheel angles: 0.034 s at 10 ms is 3 periods.
        let config = DriverConfig::OpenLoop {
            file: "ramp.csv".into(),
            input: SteerInput::RoadWheel,
            delay_s: 0.034,
        };
        let mut d = driver(
            &config,
            0.01,
            Some(schedule("time_s,steer_rad\n0,0\n1,1\n")),
        );
        let line = Path::straight(0.0, 0.0, 0.0);
        for k in 0..20 {
            let t = k as f64 * 0.01;
            let delta = road_wheel(d.command(
                &DriverObservation {
                    t_s: t,
                    ..observe(0.0, 0.0, 0.0, 0.0)
                },
                &line,
            ));
            let expected = if k < 3 { 0.0 } else { (k - 3) as f64 * 0.01 };
            assert!((delta - expected).abs() < 1e-12, "period {k}: {delta}");
        }
        // No delay: the angle of this period.
        let config = DriverConfig::OpenLoop {
            file: "ramp.csv".into(),
            input: SteerInput::RoadWheel,
            delay_s: 0.004,
        };
        let mut d = driver(
            &config,
            0.01,
            Some(schedule("time_s,steer_rad\n0,0\n1,1\n")),
        );
        let obs = DriverObservation {
            t_s: 0.25,
            ..observe(0.0, 0.0, 0.0, 0.0)
        };
        assert_eq!(d.command(&obs, &line), SteerCommand::RoadWheel(0.25));
    }

    #[test]
    fn open_loop_interpolates_holds_and_clamps() {
        let s = schedule("\ntime_s,steer_rad\n1.0,0.1\n2.0,-0.3\n\n4.0,2.0\n");
        for (t, angle) in [
            (0.0, 0.1),
            (1.0, 0.1),
            (1.5, -0.1),
            (2.0, -0.3),
            (3.0, 0.85),
            (9.0, 2.0),
        ] {
            assert!(
                (s.angle_at(t) - angle).abs() < 1e-12,
                "t {t}: {}",
                s.angle_at(t)
            );
        }
        let line = Path::straight(0.0, 0.0, 0.0);
        let late = DriverObservation {
            t_s: 5.0,
            ..observe(0.0, 0.0, 0.0, 0.0)
        };
        // Road-wheel angles are clamped; handwheel angles go to the steering system as they are.
        let mut config: DriverConfig = parse("kind = \"open_loop\"\nfile = \"steer.csv\"\n");
        let mut d = driver(&config, 0.01, Some(s.clone()));
        assert_eq!(d.command(&late, &line), SteerCommand::RoadWheel(0.5));
        if let DriverConfig::OpenLoop { input, .. } = &mut config {
            *input = SteerInput::SteeringWheel;
        }
        assert_eq!(
            config,
            parse("kind = \"open_loop\"\nfile = \"steer.csv\"\ninput = \"steering_wheel\"\n")
        );
        let mut d = driver(&config, 0.01, Some(s));
        assert_eq!(d.command(&late, &line), SteerCommand::SteeringWheel(2.0));
    }

    #[test]
    fn schedule_csv_errors_locate_the_row() {
        // The reader itself is tested in evsim_road::table; here, what the schedule adds.
        for (text, message) in [
            (
                "time,steer\n0,0\n",
                "line 1: header must be `time_s,steer_rad`, found `time,steer`",
            ),
            (
                "time_s,steer_rad\n0,0\n\n0,1\n",
                "line 4: time_s must increase strictly (0 after 0)",
            ),
        ] {
            assert_eq!(
                SteerSchedule::parse_csv(text).err(),
                Some(message.to_string()),
                "{text:?}"
            );
        }
    }

    #[test]
    fn invalid_settings_name_their_field() {
        let field = |config: DriverConfig, geometry: DriverGeometry, dt_s: f64| match Driver::new(
            &config, geometry, dt_s, None,
        ) {
            Ok(_) => panic!("accepted {config:?}"),
            Err(e) => e.field,
        };
        let pp = |lookahead_min_m, lookahead_time_s, delay_s| DriverConfig::PurePursuit {
            lookahead_min_m,
            lookahead_time_s,
            delay_s,
        };
        assert_eq!(
            field(pp(0.0, 0.8, 0.0), GEOMETRY, 0.01),
            "driver.lookahead_min_m"
        );
        assert_eq!(
            field(pp(4.0, -1.0, 0.0), GEOMETRY, 0.01),
            "driver.lookahead_time_s"
        );
        assert_eq!(
            field(pp(4.0, 0.8, f64::NAN), GEOMETRY, 0.01),
            "driver.delay_s"
        );
        assert_eq!(field(pp(4.0, 0.8, 11.0), GEOMETRY, 0.01), "driver.delay_s");
        assert_eq!(field(pp(4.0, 0.8, 0.0), GEOMETRY, 0.0), "control_period_s");
        let stanley = |gain, softening_mps, yaw_rate_gain_s| DriverConfig::Stanley {
            gain,
            softening_mps,
            yaw_rate_gain_s,
            delay_s: 0.0,
        };
        assert_eq!(field(stanley(0.0, 1.0, 0.0), GEOMETRY, 0.01), "driver.gain");
        assert_eq!(
            field(stanley(1.0, f64::INFINITY, 0.0), GEOMETRY, 0.01),
            "driver.softening_mps"
        );
        assert_eq!(
            field(stanley(1.0, 1.0, -0.1), GEOMETRY, 0.01),
            "driver.yaw_rate_gain_s"
        );
        let lane = DriverConfig::LaneKeeping { delay_s: 0.0 };
        let bad = |g: DriverGeometry| field(lane.clone(), g, 0.01);
        assert_eq!(
            bad(DriverGeometry {
                wheelbase_m: 0.0,
                ..GEOMETRY
            }),
            "vehicle.wheelbase_m"
        );
        assert_eq!(
            bad(DriverGeometry {
                cog_to_rear_axle_m: -1.0,
                ..GEOMETRY
            }),
            "vehicle.cog_to_rear_axle_m"
        );
        assert_eq!(
            bad(DriverGeometry {
                max_road_wheel_angle_rad: 2.0,
                ..GEOMETRY
            }),
            "vehicle.max_road_wheel_angle_rad"
        );
        let open = parse("kind = \"open_loop\"\nfile = \"steer.csv\"\n");
        assert_eq!(field(open, GEOMETRY, 0.01), "driver.file");
        assert!(
            toml::from_str::<DriverConfig>("kind = \"stanley\"\nlookahead_min_m = 3\n").is_err()
        );
    }

    /// The kinematic single-track (no tyre slip) about the rear axle, advanced exactly along
    /// the arc of the held steer angle.
    struct Kinematic {
        rear_x_m: f64,
        rear_y_m: f64,
        yaw_rad: f64,
        speed_mps: f64,
        delta_rad: f64,
    }

    impl Kinematic {
        /// Starts with the COG at (x, y).
        fn at_cog(x_m: f64, y_m: f64, yaw_rad: f64, speed_mps: f64) -> Self {
            let b = GEOMETRY.cog_to_rear_axle_m;
            Self {
                rear_x_m: x_m - b * yaw_rad.cos(),
                rear_y_m: y_m - b * yaw_rad.sin(),
                yaw_rad,
                speed_mps,
                delta_rad: 0.0,
            }
        }

        fn curvature_per_m(&self) -> f64 {
            self.delta_rad.tan() / GEOMETRY.wheelbase_m
        }

        fn cog(&self) -> (f64, f64) {
            let b = GEOMETRY.cog_to_rear_axle_m;
            (
                self.rear_x_m + b * self.yaw_rad.cos(),
                self.rear_y_m + b * self.yaw_rad.sin(),
            )
        }

        fn observe(&self, t_s: f64) -> DriverObservation {
            let (x_m, y_m) = self.cog();
            DriverObservation {
                t_s,
                x_m,
                y_m,
                yaw_rad: self.yaw_rad,
                vx_mps: self.speed_mps,
                yaw_rate_radps: self.speed_mps * self.curvature_per_m(),
            }
        }

        fn step(&mut self, dt_s: f64) {
            let ds = self.speed_mps * dt_s;
            let half_turn = 0.5 * self.curvature_per_m() * ds;
            let chord = if half_turn.abs() < 1e-9 {
                ds
            } else {
                ds * half_turn.sin() / half_turn
            };
            self.rear_x_m += chord * (self.yaw_rad + half_turn).cos();
            self.rear_y_m += chord * (self.yaw_rad + half_turn).sin();
            self.yaw_rad += 2.0 * half_turn;
        }
    }

    /// Drives for `duration_s` with the driver every control period; returns the COG's lateral
    /// error from the path at every 1 ms step after `settle_s`.
    fn drive(
        config: &DriverConfig,
        path: &Path,
        car: &mut Kinematic,
        duration_s: f64,
        settle_s: f64,
    ) -> Vec<f64> {
        let mut d = driver(config, CONTROL_PERIOD_S, None);
        let per_control = (CONTROL_PERIOD_S / 0.001).round() as usize;
        // The COG starts at the path's start (on a closed path, not at its end).
        let mut hint = Some(0.0);
        let mut errors = Vec::new();
        for i in 0..(duration_s / 0.001).round() as usize {
            let t = i as f64 * 0.001;
            if i % per_control == 0 {
                car.delta_rad = road_wheel(d.command(&car.observe(t), path));
            }
            car.step(0.001);
            let (x, y) = car.cog();
            let p = path.project(x, y, hint);
            hint = Some(p.point.s_m);
            if t + 0.001 >= settle_s {
                errors.push(p.lateral_error_m);
            }
        }
        errors
    }

    fn followers() -> [DriverConfig; 3] {
        [
            default_of("pure_pursuit"),
            default_of("stanley"),
            default_of("lane_keeping"),
        ]
    }

    #[test]
    fn followers_converge_onto_a_straight_path() {
        let line = Path::straight(0.0, 0.0, 0.0);
        for config in followers() {
            let mut car = Kinematic::at_cog(0.0, 1.0, 0.0, 10.0);
            let errors = drive(&config, &line, &mut car, 12.0, 10.0);
            let worst = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
            assert!(worst < 0.05, "{config:?}: |e| up to {worst} m after 10 s");
        }
    }

    #[test]
    fn followers_track_a_circle() {
        // Two laps of a 40 m circle at 10 m/s: the second lap runs through the first's end,
        // where only the driver's s hint tells the laps apart.
        let r = 40.0;
        let path = circle(r, 2.0);
        for config in followers() {
            let mut car = Kinematic::at_cog(0.0, 0.0, 0.0, 10.0);
            let errors = drive(&config, &path, &mut car, 40.0, 10.0);
            let worst = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
            assert!(worst < 0.2, "{config:?}: |e| up to {worst} m");
            // Still on the circle (not run off along a tangent at the end of lap one).
            let (x, y) = car.cog();
            assert!(
                (x.hypot(y - r) - r).abs() < 0.2,
                "{config:?}: ended at ({x}, {y})"
            );
        }
    }

    /// A single-track with tyre slip for the speed range of the defaults: 350 kg, a = 0.85 m,
    /// b = 0.8 m, I_z = m a b, saturating tyres F_y = F_z tanh(13 α) (the lateral B·C of the
    /// three-wheel EV's tyres), and the steering actuator's 50 ms lag with a 1 rad/s rate limit.
    struct SingleTrack {
        x_m: f64,
        y_m: f64,
        yaw_rad: f64,
        vx_mps: f64,
        vy_mps: f64,
        yaw_rate_radps: f64,
        delta_rad: f64,
    }

    impl SingleTrack {
        fn step(&mut self, command_rad: f64, dt_s: f64) {
            let (m, a, b) = (
                350.0,
                GEOMETRY.cog_to_front_axle_m,
                GEOMETRY.cog_to_rear_axle_m,
            );
            let (iz, weight) = (m * a * b, m * 9.81);
            let (fz_front, fz_rear) = (weight * b / (a + b), weight * a / (a + b));
            self.delta_rad += ((command_rad - self.delta_rad) / 0.05).clamp(-1.0, 1.0) * dt_s;
            let alpha_front =
                self.delta_rad - (self.vy_mps + a * self.yaw_rate_radps) / self.vx_mps;
            let alpha_rear = -(self.vy_mps - b * self.yaw_rate_radps) / self.vx_mps;
            let front = fz_front * (13.0 * alpha_front).tanh() * self.delta_rad.cos();
            let rear = fz_rear * (13.0 * alpha_rear).tanh();
            self.vy_mps += ((front + rear) / m - self.vx_mps * self.yaw_rate_radps) * dt_s;
            self.yaw_rate_radps += (a * front - b * rear) / iz * dt_s;
            self.yaw_rad += self.yaw_rate_radps * dt_s;
            let (c, s) = (self.yaw_rad.cos(), self.yaw_rad.sin());
            self.x_m += (self.vx_mps * c - self.vy_mps * s) * dt_s;
            self.y_m += (self.vx_mps * s + self.vy_mps * c) * dt_s;
        }
    }

    #[test]
    fn defaults_settle_a_slipping_vehicle_from_5_to_30_mps() {
        // The delays each default is documented to stand at 30 m/s.
        let cases = [
            (default_of("pure_pursuit"), 0.1),
            (default_of("stanley"), 0.05),
            (default_of("lane_keeping"), 0.05),
        ];
        let line = Path::straight(0.0, 0.0, 0.0);
        for (config, delay_s) in cases {
            let delayed = match config.clone() {
                DriverConfig::PurePursuit {
                    lookahead_min_m,
                    lookahead_time_s,
                    ..
                } => DriverConfig::PurePursuit {
                    lookahead_min_m,
                    lookahead_time_s,
                    delay_s,
                },
                DriverConfig::Stanley {
                    gain,
                    softening_mps,
                    yaw_rate_gain_s,
                    ..
                } => DriverConfig::Stanley {
                    gain,
                    softening_mps,
                    yaw_rate_gain_s,
                    delay_s,
                },
                _ => DriverConfig::LaneKeeping { delay_s },
            };
            for config in [config, delayed] {
                for v in [5.0, 10.0, 20.0, 30.0] {
                    let mut d = driver(&config, CONTROL_PERIOD_S, None);
                    let mut car = SingleTrack {
                        x_m: 0.0,
                        y_m: 1.0,
                        yaw_rad: 0.0,
                        vx_mps: v,
                        vy_mps: 0.0,
                        yaw_rate_radps: 0.0,
                        delta_rad: 0.0,
                    };
                    let mut command = 0.0;
                    let (mut worst, mut late) = (0.0f64, 0.0f64);
                    for i in 0..20_000 {
                        if i % 10 == 0 {
                            let obs = DriverObservation {
                                t_s: i as f64 * 0.001,
                                x_m: car.x_m,
                                y_m: car.y_m,
                                yaw_rad: car.yaw_rad,
                                vx_mps: car.vx_mps,
                                yaw_rate_radps: car.yaw_rate_radps,
                            };
                            command = road_wheel(d.command(&obs, &line));
                        }
                        car.step(command, 0.001);
                        worst = worst.max(car.y_m.abs());
                        if i >= 15_000 {
                            late = late.max(car.y_m.abs());
                        }
                    }
                    assert!(
                        worst < 1.2 && late < 0.02,
                        "{config:?} at {v} m/s: |e| up to {worst} m, {late} m in the last 5 s"
                    );
                }
            }
        }
    }
}
