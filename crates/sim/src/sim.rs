//! One vehicle run: the immutable vehicle model, the physics scene, the controller, the driver
//! and the run state, stepped by a plain function once per control period.

use std::sync::Arc;

use evsim_control::braking::{Braking, WheelInputs, YawInputs};
use evsim_control::driver::{Driver, DriverGeometry, DriverObservation};
use evsim_control::steering::{SteerCommand, SteeredWheel, SteeringSystem};
use evsim_control::{Controller, MotorCommand, Observation};
use evsim_road::Path;
use evsim_vehicle::VehicleModel;
use evsim_vehicle::battery::{self, BatteryState};
use evsim_vehicle::derate::derate_factor;
use evsim_vehicle::motor::{
    LimitsHit, PmsmOperatingPoint, limited_operating_point, operating_point, scaled_currents,
};

use crate::error::SimError;
use crate::scenario::{FrictionMap, Reference, ResolvedScenario, RoadPoint};
use crate::world::{
    Actuation, ChassisMotion, StartPose, VehicleWorld, WheelContact, WheelState, WorldSetup,
};

/// Largest |Σ P_in − V_t I| of a step, relative to the terminal power (at least 1 W).
const BOOKS_TOLERANCE: f64 = 1e-6;
/// Slip statistics only count wheels moving at least this fast, m/s.
pub const SLIP_STATS_MIN_SPEED_MPS: f64 = 1.0;
/// A wheel counts as lifted once its load has been zero for this long, s.
pub const WHEEL_LIFT_MIN_S: f64 = 0.05;
/// Roll of the chassis relative to the road beyond which the vehicle has rolled over, rad (45°).
pub const ROLLOVER_ROLL_RAD: f64 = std::f64::consts::FRAC_PI_4;
/// A vehicle with every wheel of one side lifted for this long has rolled over, s.
pub const ROLLOVER_SIDE_LIFT_S: f64 = 0.5;
/// A wheel whose surface speed r ω exceeds this has run away, m/s (540 km/h).
pub const MAX_WHEEL_SURFACE_SPEED_MPS: f64 = 150.0;
/// Joints that separate by more than this have come apart, m.
pub const MAX_JOINT_ERROR_M: f64 = 0.01;
/// Joints misaligned by more than this have come apart, rad.
pub const MAX_JOINT_ERROR_RAD: f64 = 0.05;
/// Below this speed the side-slip angle β is reported as 0 (it is undefined at rest), m/s.
pub const BETA_MIN_SPEED_MPS: f64 = 0.1;

/// Everything measured about one wheel in the last step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WheelSample {
    /// Tyre contact of the step.
    pub contact: WheelContact,
    /// Spin measurement after the step.
    pub state: WheelState,
    /// Motor speed ω_m = G ω_w, rad/s.
    pub omega_m_radps: f64,
    /// The motor operating point applied during the step (zero when undriven): the command
    /// within the motor's limits, derated to the battery's.
    pub motor: PmsmOperatingPoint,
    /// The operating point the command needed, before any limit (zero when undriven).
    pub needed: PmsmOperatingPoint,
    /// The motor's own limits the command exceeded in the step.
    pub limits: LimitsHit,
    /// Command of the step.
    pub command: MotorCommand,
    /// Road-wheel angle measured from the body poses after the step, rad (0 if not steered).
    pub steer_rad: f64,
    /// How long the wheel has carried no load, s (0 while loaded).
    pub unloaded_s: f64,
    /// Friction-brake torque of the step, N m, positive against forward rolling (the torque on
    /// the wheel about its axle, negated; 0 without brakes).
    pub brake_torque_nm: f64,
    /// Power the friction brake dissipated in the step, −τ_b ω_w with ω_w the spin after the
    /// step while it slips, 0 while it holds the wheel, W (≥ 0: it never drives the wheel).
    pub brake_power_w: f64,
}

impl WheelSample {
    /// Whether the wheel has been off the ground for at least [`WHEEL_LIFT_MIN_S`].
    pub fn lifted(&self) -> bool {
        self.unloaded_s >= WHEEL_LIFT_MIN_S
    }
}

/// Running statistics of one wheel's motor for the summary (all zero for an undriven wheel).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MotorStats {
    /// Largest terminal-voltage magnitude √(U_d² + U_q²) the commands needed, V.
    pub voltage_needed_max_v: f64,
    /// Largest armature-current magnitude √(I_d² + I_q²) the commands needed, A.
    pub current_needed_max_a: f64,
    /// Largest terminal-voltage magnitude delivered, V.
    pub voltage_max_v: f64,
    /// Largest armature-current magnitude delivered, A.
    pub current_max_a: f64,
    /// Time the command exceeded the torque limit, s.
    pub torque_limited_s: f64,
    /// Time it exceeded the mechanical-power limit, s.
    pub power_limited_s: f64,
    /// Time it exceeded the current limit, s.
    pub current_limited_s: f64,
    /// Time it exceeded the voltage limit, s.
    pub voltage_limited_s: f64,
}

impl MotorStats {
    /// Takes in one step of length `dt` of the wheel's motor.
    fn record(&mut self, sample: &WheelSample, dt: f64) {
        let (needed, op) = (&sample.needed, &sample.motor);
        let (voltage_v, current_a) = (op.voltage_magnitude_v(), op.current_magnitude_a());
        self.voltage_max_v = self.voltage_max_v.max(voltage_v);
        self.current_max_a = self.current_max_a.max(current_a);
        let (voltage_needed_v, current_needed_a) = if needed == op {
            (voltage_v, current_a)
        } else {
            (needed.voltage_magnitude_v(), needed.current_magnitude_a())
        };
        self.voltage_needed_max_v = self.voltage_needed_max_v.max(voltage_needed_v);
        self.current_needed_max_a = self.current_needed_max_a.max(current_needed_a);
        let hit = sample.limits;
        for (time_s, on) in [
            (&mut self.torque_limited_s, hit.torque),
            (&mut self.power_limited_s, hit.power),
            (&mut self.current_limited_s, hit.current),
            (&mut self.voltage_limited_s, hit.voltage),
        ] {
            if on {
                *time_s += dt;
            }
        }
    }
}

/// Running statistics for the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct RunStats {
    /// Σ|λ_i| over steps and loaded wheels faster than [`SLIP_STATS_MIN_SPEED_MPS`].
    pub slip_abs_sum: f64,
    /// Number of terms in `slip_abs_sum`.
    pub slip_count: u64,
    /// max |λ_i|.
    pub slip_abs_max: f64,
    /// Σ (v_ref − v_x)² dt, m² s⁻¹.
    pub speed_error_sq_integral: f64,
    /// Worst joint anchor separation, m.
    pub joint_error_max_m: f64,
    /// Worst joint axis misalignment, rad.
    pub joint_error_max_rad: f64,
    /// Time the motors were derated to the battery's limits, s.
    pub battery_limited_s: f64,
    /// Smallest derating factor of any step (1 if never derated).
    pub derate_factor_min: f64,
    /// Per wheel (model order): its motor's statistics.
    pub motors: Vec<MotorStats>,
    /// Largest |lateral error| from the path, m.
    pub lateral_error_max_m: f64,
    /// Largest |roll| relative to the road, rad.
    pub roll_max_rad: f64,
}

/// An event of the run, with the time it first happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Time, s.
    pub t_s: f64,
    /// The wheel concerned (paper number), if any.
    pub wheel: Option<usize>,
}

/// The first occurrence of each event.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Events {
    /// The first wheel lift: a wheel unloaded for [`WHEEL_LIFT_MIN_S`] (the time it left the
    /// ground).
    pub wheel_lift: Option<Event>,
    /// Rollover: roll beyond [`ROLLOVER_ROLL_RAD`] relative to the road, pitch beyond it (a
    /// pitch-over), or every wheel of one side lifted for [`ROLLOVER_SIDE_LIFT_S`]. It ends the
    /// run.
    pub rollover: Option<Event>,
}

/// Where the vehicle is relative to its path.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PathState {
    /// Arc length of the COG's projection on the path, m.
    pub s_m: f64,
    /// Offset of the COG to the left of the path, m.
    pub lateral_error_m: f64,
    /// Heading minus the path's heading, wrapped to (−π, π], rad.
    pub heading_error_rad: f64,
    /// Path heading at s, rad.
    pub path_heading_rad: f64,
}

/// evsim's own state of one run (the engine's is in [`VehicleWorld`]): time, energy, the
/// latest measurements and the statistics.
#[derive(Debug, Clone)]
pub struct RunState {
    /// Simulated time, s.
    pub t_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Steps the run will take.
    pub steps_total: u64,
    /// Σ∫ p_in dt over all motors, J (regeneration negative): the paper's energy consumption.
    pub energy_in_j: f64,
    /// ∫ max(0, −Σ p_in) dt, J: the electrical energy the drives together fed back.
    pub regen_energy_j: f64,
    /// Σ∫ P_brake dt over the friction brakes, J: the energy they turned into heat.
    pub friction_brake_energy_j: f64,
    /// Battery state.
    pub battery: BatteryState,
    /// The factor s ∈ [0, 1] by which the last step scaled the currents of the drives that drew
    /// power (or fed it) to what the battery could deliver (or absorb); 1 when not derated.
    pub derate_factor: f64,
    /// The last step's Σ P_in less the power at the battery's terminals, W: 0 to rounding when
    /// the energy books close (derating makes them).
    pub books_gap_w: f64,
    /// Latest body speed along the heading, m/s.
    pub vx_mps: f64,
    /// Latest body acceleration: the rate of change of `vx_mps` over the step (the paper's; in
    /// a turn it lacks the −r v_y of the COG acceleration along the heading), m/s².
    pub ax_mps2: f64,
    /// Latest body lateral acceleration: the COG acceleration (finite difference of its world
    /// velocity over the step) along the road-plane lateral axis, as an accelerometer at the
    /// COG would read it without gravity, m/s².
    pub ay_mps2: f64,
    /// Latest vertical acceleration of the chassis body's centre of mass (finite difference of
    /// its vertical velocity over the step, gravity not included), m/s².
    pub az_body_mps2: f64,
    /// Latest chassis motion.
    pub chassis: ChassisMotion,
    /// Yaw, continuous (unwrapped: a vehicle two laps round a circle is at 4π), rad.
    pub yaw_rad: f64,
    /// Latest position relative to the path.
    pub path: PathState,
    /// Arc length at the start, m.
    pub s0_m: f64,
    /// COG x at the start, m.
    pub x0_m: f64,
    /// Road-wheel angle the driver and steering system commanded (centre, δ), rad.
    pub steer_command_rad: f64,
    /// Per-wheel samples of the last step.
    pub wheels: Vec<WheelSample>,
    /// Joint error of the last step: worst anchor separation (m) and axis misalignment (rad).
    pub joint_error: (f64, f64),
    /// Statistics.
    pub stats: RunStats,
    /// Events.
    pub events: Events,
    /// Why the run stopped early, if it did.
    pub diverged: Option<String>,
    /// Whether the run was interrupted (SIGINT) before its end.
    pub interrupted: bool,
}

/// The driver, its steering system and the wheels they steer.
struct Steering {
    driver: Driver,
    system: SteeringSystem,
    /// Wheel index of each of `system`'s steered wheels.
    wheels: Vec<usize>,
    angles_rad: Vec<f64>,
}

/// Per-step work buffers of the driven wheels (no allocation in the step).
struct Buffers {
    driven: Vec<usize>,
    gear: Vec<f64>,
    omega_m: Vec<f64>,
    applied_torque: Vec<f64>,
    driven_load: Vec<f64>,
    driven_stiffness: Vec<f64>,
    commands: Vec<MotorCommand>,
    actuation: Actuation,
    mu: Vec<f64>,
    contacts: Vec<WheelContact>,
    /// What the braking layer reads of the wheels.
    wheels: WheelBuffers,
}

/// Per wheel, for the braking layer: loads, spins, centre speeds (measured each period), radii,
/// lateral offsets from the COG and front flags (fixed).
struct WheelBuffers {
    load: Vec<f64>,
    omega: Vec<f64>,
    centre_speed: Vec<f64>,
    radius: Vec<f64>,
    y_from_cog: Vec<f64>,
    front: Vec<bool>,
}

impl WheelBuffers {
    /// The latest measurements of `samples`.
    fn fill(&mut self, samples: &[WheelSample]) {
        for (i, w) in samples.iter().enumerate() {
            self.load[i] = w.contact.fz_n;
            self.omega[i] = w.state.omega_w_radps;
            self.centre_speed[i] = w.state.centre_vx_mps;
        }
    }

    fn inputs(&self) -> WheelInputs<'_> {
        WheelInputs {
            load_n: &self.load,
            radius_m: &self.radius,
            omega_radps: &self.omega,
            centre_speed_mps: &self.centre_speed,
            y_from_cog_m: &self.y_from_cog,
            front: &self.front,
        }
    }
}

/// A simulation in progress.
pub struct Simulation {
    model: Arc<VehicleModel>,
    world: VehicleWorld,
    controller: Controller,
    braking: Braking,
    steering: Option<Steering>,
    reference: Reference,
    friction: FrictionMap,
    path: Path,
    state: RunState,
    buf: Buffers,
}

impl Simulation {
    /// Loads the vehicle of a resolved scenario and places it at rest (or at its initial speed).
    pub fn new(scenario: &ResolvedScenario) -> Result<Self, SimError> {
        let options = evsim_vehicle::LoadOptions {
            overrides: scenario.scenario.vehicle_overrides.clone(),
            package_paths: scenario.package_paths.clone(),
        };
        let base = VehicleModel::load_with(&scenario.urdf, scenario.params.as_deref(), &options)?;
        let model = base
            .with_payload(scenario.scenario.payload_kg)
            .map_err(|e| e.in_file(&scenario.file))?;
        crate::world::check_stands(&model).map_err(|reason| {
            evsim_vehicle::FieldError::new("settled wheel loads", "at rest on a flat road", reason)
                .in_file(&model.urdf_path)
        })?;
        Self::with_model(scenario, Arc::new(model))
    }

    /// A simulation of `scenario` with a given vehicle model instead of the one it names (for
    /// studies that change the model in code).
    pub fn with_model(
        scenario: &ResolvedScenario,
        model: Arc<VehicleModel>,
    ) -> Result<Self, SimError> {
        let s = &scenario.scenario;
        let file = &scenario.file;
        let field = |e| SimError::field(file, e);
        let controller =
            Controller::new(&s.controller, &model, s.control_period_s).map_err(field)?;
        if let (None, Some(braking)) = (&model.brakes, &s.braking)
            && let Some((field, value)) = braking.friction_brake_setting()
        {
            return Err(SimError::invalid(
                &model.params_path,
                "brakes",
                "(absent)",
                format!(
                    "the scenario's `{field}` = {value} needs friction brakes: add a [brakes] table to the parameter file (`evsim vehicle --template` writes one)"
                ),
            ));
        }
        let braking = Braking::new(
            s.braking.as_ref(),
            (
                model.wheels.len(),
                model.wheels.iter().filter(|w| w.motor.is_some()).count(),
            ),
            model.axle_geometry().wheelbase_m,
            model.yaw_inertia_kgm2(),
            model.gravity_mps2,
        )
        .map_err(field)?;
        let steering = match &s.driver {
            None => None,
            Some(config) => {
                let (wheels, steered): (Vec<usize>, Vec<SteeredWheel>) =
                    steered_wheels(&model).into_iter().unzip();
                let cog_x = model.cog_cs().x;
                if let Some(&i) = wheels
                    .iter()
                    .find(|&&i| model.wheels[i].centre_cs.x <= cog_x)
                {
                    return Err(SimError::invalid(
                        file,
                        "driver",
                        format!("{config:?}"),
                        format!(
                            "wheel {} is steered but behind the COG: only front-wheel steering is modelled so far",
                            model.wheels[i].number
                        ),
                    ));
                }
                if s.physics.longitudinal_only {
                    return Err(SimError::invalid(
                        file,
                        "physics.longitudinal_only",
                        true,
                        "a driver steers, which the x-z lock forbids: drop one of them",
                    ));
                }
                if wheels.is_empty() {
                    return Err(SimError::invalid(
                        file,
                        "driver",
                        format!("{config:?}"),
                        format!(
                            "the vehicle {} has no wheel with a steer_joint",
                            model.urdf_path.display()
                        ),
                    ));
                }
                let geometry = driver_geometry(&model, &steered);
                let driver = Driver::new(
                    config,
                    geometry,
                    s.control_period_s,
                    scenario.steer_schedule.clone(),
                )
                .map_err(field)?;
                let system =
                    SteeringSystem::new(&s.steering, steered, s.control_period_s).map_err(field)?;
                let n = wheels.len();
                Some(Steering {
                    driver,
                    system,
                    wheels,
                    angles_rad: vec![0.0; n],
                })
            }
        };
        let steering_joints = s.physics.steering_joints(steering.is_some());
        if steering.is_some() && steering_joints == crate::world::SteeringJoints::Rigid {
            return Err(SimError::invalid(
                file,
                "physics.steering",
                "\"rigid\"",
                "a run with a driver needs steerable knuckles: \"kinematic\" or \"servo\"",
            ));
        }
        if steering_joints == crate::world::SteeringJoints::Servo {
            // Servo knuckles are bodies of their own: a massless one cannot be simulated.
            for sj in (0..model.wheels.len()).filter_map(|i| model.steer_joint(i)) {
                let props = model.rigid_group_props(sj.link);
                if !(props.mass_kg > 0.0 && props.inertia_kgm2.symmetric_eigenvalues().min() > 0.0)
                {
                    return Err(SimError::invalid(
                        &model.urdf_path,
                        format!("link[{}].inertial", model.links[sj.link].name),
                        format!("{} kg", props.mass_kg),
                        "with [physics] steering = \"servo\" a steering knuckle is a body of its own and needs a mass and an inertia (or use \"kinematic\")",
                    ));
                }
            }
        }
        let start = match (&scenario.path, &s.start) {
            (None, None) => None,
            (path, start) => {
                let path = path
                    .clone()
                    .unwrap_or_else(|| Path::straight(0.0, 0.0, 0.0));
                let st = start.unwrap_or_default();
                let p = path.at(st.s_m);
                let (sin, cos) = p.heading_rad.sin_cos();
                Some(StartPose {
                    x_m: p.x_m - sin * st.lateral_offset_m,
                    y_m: p.y_m + cos * st.lateral_offset_m,
                    yaw_rad: p.heading_rad + st.heading_offset_rad,
                })
            }
        };
        let mut world = VehicleWorld::build(
            &model,
            &WorldSetup {
                dt_s: s.control_period_s,
                settings: s.physics,
                steering: steering_joints,
                initial_speed_mps: s.initial_speed_mps,
                start,
                surface: s.surface,
            },
        );
        if let Some(road) = &scenario.road {
            world.set_road(road.clone());
        }
        let path = match (&scenario.path, &s.start) {
            (Some(p), _) => p.clone(),
            // A start without a path: on the world x axis, at s = x.
            (None, Some(_)) => Path::straight(0.0, 0.0, 0.0),
            (None, None) => {
                // The straight line through the COG along +x, where the chassis frame starts
                // at the origin as it always has (the paper's runs are unchanged).
                let c = world.chassis_motion(&model);
                Path::straight(c.cog_ws[0], c.cog_ws[1], 0.0)
            }
        };
        let steps_total = (scenario.duration_s / world.dt_s()).round() as u64;
        let (state, buf) = initial_state(&model, &world, &path, steps_total);
        let mut sim = Self {
            model,
            world,
            controller,
            braking,
            steering,
            reference: scenario.reference.clone(),
            friction: scenario.friction.clone(),
            path,
            state,
            buf,
        };
        sim.settle_measurements();
        Ok(sim)
    }

    /// The measurements of "step 0": the scene starts in static equilibrium, so the contacts
    /// are the static loads on the road's friction, and the first observation and log row are
    /// not empty.
    fn settle_measurements(&mut self) {
        self.measure_chassis(0.0);
        let statics = self.model.static_wheel_loads_n();
        for (i, z) in statics.iter().enumerate() {
            let [x, y] = self.world.wheel_contact_xy_m(&self.model, i);
            let contact = &mut self.state.wheels[i].contact;
            contact.fz_n = *z;
            contact.contact_x_ws_m = x;
            contact.contact_y_ws_m = y;
        }
        self.measure_wheels();
        for (w, mu) in self.state.wheels.iter_mut().zip(&self.buf.mu) {
            w.contact.mu = *mu;
        }
    }

    /// The vehicle model (immutable for the run).
    pub fn model(&self) -> &VehicleModel {
        &self.model
    }

    /// The physics scene.
    pub fn world(&self) -> &VehicleWorld {
        &self.world
    }

    /// The run state.
    pub fn state(&self) -> &RunState {
        &self.state
    }

    /// The path the run is measured against (and a driver follows).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// Whether the scenario's duration has been simulated, or the run stopped early.
    pub fn finished(&self) -> bool {
        self.state.steps >= self.state.steps_total
            || self.state.diverged.is_some()
            || self.state.interrupted
    }

    /// Stops the run where it is (an interrupt): it counts as finished, not as complete.
    pub fn interrupt(&mut self) {
        self.state.interrupted = true;
    }

    /// Why the run stopped early, if it did.
    pub fn divergence(&self) -> Option<SimError> {
        self.state.diverged.clone().map(|what| SimError::Diverged {
            // To the microsecond, so that n·dt prints as 6.116, not 6.1160000000000005.
            t_s: (self.state.t_s * 1e6).round() / 1e6,
            what,
        })
    }

    /// Total number of steps of the run.
    pub fn steps_total(&self) -> u64 {
        self.state.steps_total
    }

    /// Distance travelled along the path since the start, m.
    pub fn path_travelled_m(&self) -> f64 {
        self.state.path.s_m - self.state.s0_m
    }

    /// The speed reference now, m/s.
    pub fn v_ref_mps(&self) -> f64 {
        self.reference
            .speed_at(self.state.t_s, self.path_travelled_m())
    }

    /// Displacement of the COG along world x since the start, m (the distance of a run along
    /// the x axis).
    pub fn distance_m(&self) -> f64 {
        self.world.cog_ws(&self.model).x - self.state.x0_m
    }

    /// μ under each wheel at its last contact point, into `buf.mu`.
    fn update_road_friction(&mut self) {
        // Arc length of a contact point: the COG's, plus its offset along the path tangent.
        let (sin, cos) = self.state.path.path_heading_rad.sin_cos();
        let [x, y, _] = self.state.chassis.cog_ws;
        for (mu, w) in self.buf.mu.iter_mut().zip(&self.state.wheels) {
            let c = &w.contact;
            *mu = self.friction.mu_at(RoadPoint {
                t_s: self.state.t_s,
                x_m: c.contact_x_ws_m,
                y_m: c.contact_y_ws_m,
                s_m: self.state.path.s_m
                    + (c.contact_x_ws_m - x) * cos
                    + (c.contact_y_ws_m - y) * sin,
            });
        }
    }

    /// Chassis motion and the path projection after a step of length `dt` (0 at the start).
    fn measure_chassis(&mut self, dt: f64) {
        let prev = self.state.chassis;
        let now = self.world.chassis_motion(&self.model);
        if dt > 0.0 {
            let dv: f64 = (0..3)
                .map(|k| {
                    (now.cog_velocity_ws[k] - prev.cog_velocity_ws[k]) * now.lateral_axis_ws[k]
                })
                .sum();
            self.state.ay_mps2 = dv / dt;
            self.state.az_body_mps2 = (now.body_vz_mps - prev.body_vz_mps) / dt;
        }
        self.state.yaw_rad += evsim_road::wrap_angle(now.yaw_rad - prev.yaw_rad);
        self.state.chassis = now;
        let hint = (self.state.steps > 0).then_some(self.state.path.s_m);
        let p = self.path.project(now.cog_ws[0], now.cog_ws[1], hint);
        let heading_error = evsim_road::wrap_angle(now.yaw_rad - p.point.heading_rad);
        self.state.path = PathState {
            s_m: p.point.s_m,
            lateral_error_m: p.lateral_error_m,
            heading_error_rad: heading_error,
            path_heading_rad: p.point.heading_rad,
        };
    }

    fn measure_wheels(&mut self) {
        for (i, w) in self.model.wheels.iter().enumerate() {
            let state = self.world.wheel_state(&self.model, i);
            let sample = &mut self.state.wheels[i];
            sample.state = state;
            sample.omega_m_radps = state.omega_w_radps * w.gear_ratio;
            if self.world.is_steerable(i) {
                sample.steer_rad = self.world.steer_angle_rad(&self.model, i);
            }
        }
        // The road under each wheel now: used by the next step's tyres and, through D_s, by
        // its controller.
        self.update_road_friction();
        for (k, &i) in self.buf.driven.iter().enumerate() {
            let w = &self.state.wheels[i];
            self.buf.omega_m[k] = w.omega_m_radps;
            self.buf.applied_torque[k] = w.motor.torque_nm;
            self.buf.driven_load[k] = w.contact.fz_n;
            self.buf.driven_stiffness[k] = self.model.wheels[i]
                .tyre
                .driving_stiffness(w.contact.fz_n, self.buf.mu[i]);
        }
    }

    /// The driver's and the steering system's road-wheel angles for this period.
    fn steer(&mut self) {
        let Some(st) = &mut self.steering else {
            return;
        };
        let c = &self.state.chassis;
        let obs = DriverObservation {
            t_s: self.state.t_s,
            x_m: c.cog_ws[0],
            y_m: c.cog_ws[1],
            yaw_rad: c.yaw_rad,
            vx_mps: c.vx_mps,
            yaw_rate_radps: c.yaw_rate_radps,
        };
        let command: SteerCommand = st.driver.command(&obs, &self.path);
        self.state.steer_command_rad = st.system.step(command, &mut st.angles_rad);
        for (&i, &a) in st.wheels.iter().zip(&st.angles_rad) {
            self.buf.actuation.steer_rad[i] = a;
        }
    }

    /// One control period: measure, command (motors and steering), physics, battery,
    /// bookkeeping.
    pub fn step(&mut self) {
        let dt = self.world.dt_s();
        let v_ref = self.v_ref_mps();
        let obs = Observation {
            t_s: self.state.t_s,
            dt_s: dt,
            v_ref_mps: v_ref,
            vx_mps: self.state.vx_mps,
            ax_mps2: self.state.ax_mps2,
            omega_m_radps: &self.buf.omega_m,
            gear_ratio: &self.buf.gear,
            motor_torque_nm: &self.buf.applied_torque,
            wheel_load_n: &self.buf.driven_load,
            driving_stiffness: &self.buf.driven_stiffness,
            yaw_rate_radps: self.state.chassis.yaw_rate_radps,
            steer_rad: self.state.steer_command_rad,
            road_mu: self.buf.mu.iter().sum::<f64>() / self.buf.mu.len().max(1) as f64,
        };
        let road_mu = obs.road_mu;
        self.controller.command(&obs, &mut self.buf.commands);
        self.braking.shape_motor_commands(
            self.state.t_s,
            self.state.vx_mps,
            (&self.buf.driven, &self.buf.gear),
            &mut self.buf.commands,
        );
        if self.braking.regen_slip_enabled() {
            self.buf.wheels.fill(&self.state.wheels);
            self.braking.limit_regen_slip(
                &self.buf.driven,
                &self.buf.wheels.inputs(),
                dt,
                &mut self.buf.commands,
            );
        }
        self.steer();

        let mut p_in_w = 0.0;
        for (k, &i) in self.buf.driven.iter().enumerate() {
            let Some((_, motor)) = &self.model.wheels[i].motor else {
                continue;
            };
            let cmd = self.buf.commands[k];
            let omega_m = self.buf.omega_m[k];
            let (op, hit) = limited_operating_point(motor, cmd.torque_nm, cmd.i_od_a, omega_m);
            p_in_w += op.p_in_w;
            let sample = &mut self.state.wheels[i];
            // Within every limit the delivered point is the needed one.
            sample.needed = if hit == LimitsHit::default() {
                op
            } else {
                operating_point(motor, cmd.torque_nm, cmd.i_od_a, omega_m)
            };
            sample.limits = hit;
            sample.motor = op;
            sample.command = cmd;
        }
        let p_in_w = self.derate_to_battery(p_in_w);
        self.buf.actuation.wheel_torque_nm.fill(0.0);
        for &i in &self.buf.driven {
            self.buf.actuation.wheel_torque_nm[i] =
                self.model.wheels[i].gear_ratio * self.state.wheels[i].motor.torque_nm;
        }
        if self.braking.active() {
            self.command_brakes(dt, road_mu);
        }
        self.world.step(
            &self.model,
            &self.buf.actuation,
            &self.buf.mu,
            &mut self.buf.contacts,
        );

        let st = &mut self.state;
        st.energy_in_j += p_in_w * dt;
        if p_in_w < 0.0 {
            st.regen_energy_j -= p_in_w * dt;
        }
        battery::step(&self.model.battery, &mut st.battery, p_in_w, dt);
        st.books_gap_w = p_in_w - st.battery.terminal_voltage_v * st.battery.current_a;
        if st.derate_factor < 1.0 {
            st.stats.battery_limited_s += dt;
        }
        st.stats.derate_factor_min = st.stats.derate_factor_min.min(st.derate_factor);
        st.t_s = (st.steps + 1) as f64 * dt;
        st.steps += 1;

        let vx = self.world.forward_speed_mps(&self.model);
        if !vx.is_finite() || !st.energy_in_j.is_finite() {
            st.diverged = Some(format!(
                "diverged: body speed {vx} m/s, energy {} J",
                st.energy_in_j
            ));
        }
        st.ax_mps2 = (vx - st.vx_mps) / dt;
        st.vx_mps = vx;
        for (sample, contact) in st.wheels.iter_mut().zip(&self.buf.contacts) {
            sample.contact = *contact;
            sample.unloaded_s = if contact.fz_n > 0.0 {
                0.0
            } else {
                sample.unloaded_s + dt
            };
        }
        self.measure_chassis(dt);
        self.measure_wheels();
        if self.braking.active() {
            let st = &mut self.state;
            for (sample, contact) in st.wheels.iter_mut().zip(&self.buf.contacts) {
                sample.brake_torque_nm = -contact.brake_torque_nm;
                // A held wheel does not slide in its brake: no work (the spin left after the
                // step is the solver's residual).
                sample.brake_power_w = if contact.brake_held {
                    0.0
                } else {
                    -contact.brake_torque_nm * sample.state.omega_w_radps
                };
                st.friction_brake_energy_j += sample.brake_power_w * dt;
            }
        }
        self.update_stats(v_ref, vx, dt);
        self.detect_events(dt);
        self.detect_unphysical();
    }

    /// The friction brakes' capacities of this period into the actuation, from the braking
    /// layer, the latest wheel measurements and the mean road friction `road_mu`.
    fn command_brakes(&mut self, dt: f64, road_mu: f64) {
        // The layer is active only with brakes (checked when the simulation was made).
        let Some(brakes) = &self.model.brakes else {
            return;
        };
        self.buf.wheels.fill(&self.state.wheels);
        let delivered_nm: f64 = self.buf.actuation.wheel_torque_nm.iter().sum();
        let c = &self.state.chassis;
        let yaw = YawInputs {
            vx_mps: c.vx_mps,
            steer_rad: self.state.steer_command_rad,
            yaw_rate_radps: c.yaw_rate_radps,
            mu: road_mu,
        };
        self.braking.brake_torques(
            brakes,
            delivered_nm,
            &self.buf.wheels.inputs(),
            &yaw,
            dt,
            &mut self.buf.actuation.brake_capacity_nm,
        );
    }

    /// The braking layer (pedal, blending, ABS, ESC).
    pub fn braking(&self) -> &Braking {
        &self.braking
    }

    /// Derates the drives to what the battery can deliver or absorb at its present SOC
    /// ([`battery::limits`]) and returns the new Σ P_in, W (eqs. (11a)–(11c)).
    ///
    /// If Σ P_in of the limited operating points exceeds the deliverable power, the currents
    /// (I_od, I_oq) of every drive that draws power (P_in > 0: motoring, or braking so hard that
    /// its losses exceed the power it regenerates) are scaled by one factor s ∈ [0, 1]
    /// ([`scaled_currents`]: the torque follows) so that Σ P_in(s) meets it. If the power
    /// regenerated, −Σ P_in, exceeds what the pack can absorb, the currents of the drives that
    /// feed it (P_in ≤ 0) are scaled instead: less regenerative braking, since the model has no
    /// friction brakes to take the rest. [`derate_factor`]'s bisection always returns a fitting s
    /// (so the battery never sees more than its limit and the energy books close); it is the
    /// largest when the scaled drives' P_in(s) is convex, as it is for motoring Table A1 drives.
    /// At s = 0 only the scaled drives' iron loss remains; should that exceed the deliverable
    /// power the run stops, and the battery clamps that one step.
    fn derate_to_battery(&mut self, p_in_w: f64) -> f64 {
        let st = &mut self.state;
        st.derate_factor = 1.0;
        let lim = battery::limits(&self.model.battery, st.battery.soc);
        let (drawing, sign, limit_w) = if p_in_w > lim.discharge_power_w {
            (true, 1.0, lim.discharge_power_w)
        } else if -p_in_w > lim.charge_power_w {
            (false, -1.0, lim.charge_power_w)
        } else {
            return p_in_w;
        };
        let (model, driven) = (&*self.model, &self.buf.driven);
        let total_w = |s: f64| {
            driven
                .iter()
                .map(|&i| derated(model, i, st.wheels[i].motor, drawing, s).p_in_w)
                .sum::<f64>()
        };
        let factor = derate_factor(|s| sign * total_w(s), limit_w);
        if factor.is_none() {
            st.diverged = Some(format!(
                "the battery is empty: it cannot supply the motors' iron loss at zero current ({:.3e} W; it can deliver {:.3e} W at SOC {:.4})",
                total_w(0.0),
                limit_w,
                st.battery.soc
            ));
        }
        let s = factor.unwrap_or(0.0);
        let mut p_in_w = 0.0;
        for &i in driven {
            let op = derated(model, i, st.wheels[i].motor, drawing, s);
            p_in_w += op.p_in_w;
            st.wheels[i].motor = op;
        }
        st.derate_factor = s;
        p_in_w
    }

    /// A run that leaves physics stops: a runaway wheel, joints that came apart, an empty
    /// battery, energy books that do not close. The first such finding is the stop reason.
    fn detect_unphysical(&mut self) {
        if self.state.diverged.is_some() {
            return;
        }
        let st = &self.state;
        let runaway = self.model.wheels.iter().zip(&st.wheels).find(|(w, s)| {
            (w.radius_m * s.state.omega_w_radps).abs() > MAX_WHEEL_SURFACE_SPEED_MPS
        });
        let (joint_m, joint_rad) = st.joint_error;
        let terminal_w = st.battery.terminal_voltage_v * st.battery.current_a;
        // Written so that a NaN gap does not close.
        let books_close = st.books_gap_w.abs() <= BOOKS_TOLERANCE * terminal_w.abs().max(1.0);
        let reason = if let Some((w, s)) = runaway {
            Some(format!(
                "wheel {} ran away: r ω = {:.1} m/s (bound {MAX_WHEEL_SURFACE_SPEED_MPS} m/s), motor speed {:.0} rad/s",
                w.number,
                w.radius_m * s.state.omega_w_radps,
                s.omega_m_radps
            ))
        } else if joint_m > MAX_JOINT_ERROR_M || joint_rad > MAX_JOINT_ERROR_RAD {
            Some(format!(
                "the joints came apart: {joint_m:.3e} m, {joint_rad:.3e} rad (bounds {MAX_JOINT_ERROR_M} m, {MAX_JOINT_ERROR_RAD} rad)"
            ))
        } else if st.battery.soc <= 0.0 {
            Some(format!(
                "the battery is empty (SOC <= 0) after delivering {:.2} Wh",
                st.battery.energy_delivered_j / 3600.0
            ))
        } else if !books_close {
            Some(format!(
                "the energy books do not close: the motors drew {:.6e} W, the battery's terminals gave {:.6e} W",
                st.books_gap_w + terminal_w,
                terminal_w
            ))
        } else {
            None
        };
        self.state.diverged = reason;
    }

    fn update_stats(&mut self, v_ref: f64, vx: f64, dt: f64) {
        let st = &mut self.state;
        for (sample, wheel) in st.wheels.iter().zip(&self.model.wheels) {
            let contact = &sample.contact;
            // Below 1 m/s the slip ratio of eq. (6) is dominated by ε: not counted.
            let speed = sample
                .state
                .centre_vx_mps
                .abs()
                .max((wheel.radius_m * sample.state.omega_w_radps).abs());
            if contact.fz_n > 0.0 && speed >= SLIP_STATS_MIN_SPEED_MPS {
                let slip = contact.forces.slip_ratio.abs();
                st.stats.slip_abs_sum += slip;
                st.stats.slip_count += 1;
                st.stats.slip_abs_max = st.stats.slip_abs_max.max(slip);
            }
        }
        for (motor, sample) in st.stats.motors.iter_mut().zip(&st.wheels) {
            motor.record(sample, dt);
        }
        st.stats.speed_error_sq_integral += (v_ref - vx).powi(2) * dt;
        let (err_m, err_rad) = self.world.joint_error();
        st.joint_error = (err_m, err_rad);
        st.stats.joint_error_max_m = st.stats.joint_error_max_m.max(err_m);
        st.stats.joint_error_max_rad = st.stats.joint_error_max_rad.max(err_rad);
        st.stats.lateral_error_max_m = st
            .stats
            .lateral_error_max_m
            .max(st.path.lateral_error_m.abs());
    }

    /// Wheel lift and rollover; a rollover ends the run.
    fn detect_events(&mut self, dt: f64) {
        let st = &mut self.state;
        if st.events.wheel_lift.is_none()
            && let Some(i) = st.wheels.iter().position(WheelSample::lifted)
        {
            st.events.wheel_lift = Some(Event {
                t_s: st.t_s - st.wheels[i].unloaded_s + dt,
                wheel: Some(self.model.wheels[i].number),
            });
        }
        let roll = self.world.roll_to_road_rad();
        st.stats.roll_max_rad = st.stats.roll_max_rad.max(roll.abs());
        let side_off = |left: bool| {
            let mut any = false;
            let all = self
                .model
                .wheels
                .iter()
                .zip(&st.wheels)
                .filter(|(w, _)| {
                    if left {
                        w.centre_cs.y > 0.0
                    } else {
                        w.centre_cs.y < 0.0
                    }
                })
                .all(|(_, s)| {
                    any = true;
                    s.unloaded_s >= ROLLOVER_SIDE_LIFT_S
                });
            any && all
        };
        let airborne = st
            .wheels
            .iter()
            .all(|s| s.unloaded_s >= ROLLOVER_SIDE_LIFT_S);
        let reason = if airborne {
            Some(format!(
                "airborne: every wheel off the ground for {ROLLOVER_SIDE_LIFT_S} s"
            ))
        } else if self.world.pitch_to_road_rad().abs() > ROLLOVER_ROLL_RAD {
            // Before the roll check: pitched past 90° the roll angle is undefined.
            let pitch = self.world.pitch_to_road_rad();
            Some(format!(
                "pitch-over: pitch {:.1}° relative to the road ({}; limit {:.0}°)",
                pitch.to_degrees(),
                if pitch > 0.0 { "nose down" } else { "nose up" },
                ROLLOVER_ROLL_RAD.to_degrees()
            ))
        } else if roll.abs() > ROLLOVER_ROLL_RAD {
            Some(format!(
                "rollover: roll {:.1}° relative to the road (limit {:.0}°)",
                roll.to_degrees(),
                ROLLOVER_ROLL_RAD.to_degrees()
            ))
        } else if side_off(true) || side_off(false) {
            Some(format!(
                "rollover: the {} wheels off the ground for {ROLLOVER_SIDE_LIFT_S} s (roll {:.1}°)",
                if side_off(true) { "left" } else { "right" },
                roll.to_degrees()
            ))
        } else {
            None
        };
        if st.events.rollover.is_none()
            && let Some(reason) = reason
        {
            st.events.rollover = Some(Event {
                t_s: st.t_s,
                wheel: None,
            });
            st.diverged = Some(reason);
        }
    }
}

/// Wheel `i`'s operating point `op` with its currents scaled by `s` ([`scaled_currents`]) if its
/// drive is in the derated set: those that draw power from the pack (P_in > 0) if `drawing`,
/// else those that feed it (P_in ≤ 0).
fn derated(
    model: &VehicleModel,
    i: usize,
    op: PmsmOperatingPoint,
    drawing: bool,
    s: f64,
) -> PmsmOperatingPoint {
    match &model.wheels[i].motor {
        Some((_, motor)) if (op.p_in_w > 0.0) == drawing => scaled_currents(motor, &op, s),
        _ => op,
    }
}

/// The run state and work buffers at the start of a run.
fn initial_state(
    model: &VehicleModel,
    world: &VehicleWorld,
    path: &Path,
    steps_total: u64,
) -> (RunState, Buffers) {
    let driven: Vec<usize> = (0..model.wheels.len())
        .filter(|i| model.wheels[*i].motor.is_some())
        .collect();
    let gear = driven.iter().map(|i| model.wheels[*i].gear_ratio).collect();
    let n = model.wheels.len();
    let m = driven.len();
    let chassis = world.chassis_motion(model);
    let projection = path.project(chassis.cog_ws[0], chassis.cog_ws[1], None);
    let state = RunState {
        t_s: 0.0,
        steps: 0,
        steps_total,
        energy_in_j: 0.0,
        regen_energy_j: 0.0,
        friction_brake_energy_j: 0.0,
        battery: BatteryState::new(&model.battery),
        derate_factor: 1.0,
        books_gap_w: 0.0,
        vx_mps: world.forward_speed_mps(model),
        ax_mps2: 0.0,
        ay_mps2: 0.0,
        az_body_mps2: 0.0,
        yaw_rad: chassis.yaw_rad,
        chassis,
        path: PathState::default(),
        s0_m: projection.point.s_m,
        x0_m: world.cog_ws(model).x,
        steer_command_rad: 0.0,
        wheels: vec![WheelSample::default(); n],
        joint_error: (0.0, 0.0),
        stats: RunStats {
            slip_abs_sum: 0.0,
            slip_count: 0,
            slip_abs_max: 0.0,
            speed_error_sq_integral: 0.0,
            joint_error_max_m: 0.0,
            joint_error_max_rad: 0.0,
            battery_limited_s: 0.0,
            derate_factor_min: 1.0,
            motors: vec![MotorStats::default(); n],
            lateral_error_max_m: 0.0,
            roll_max_rad: 0.0,
        },
        events: Events::default(),
        diverged: None,
        interrupted: false,
    };
    let buf = Buffers {
        omega_m: vec![0.0; m],
        applied_torque: vec![0.0; m],
        driven_load: vec![0.0; m],
        driven_stiffness: vec![0.0; m],
        commands: vec![MotorCommand::default(); m],
        driven,
        gear,
        actuation: Actuation::zero(n),
        mu: vec![0.0; n],
        contacts: vec![WheelContact::default(); n],
        wheels: WheelBuffers {
            load: vec![0.0; n],
            omega: vec![0.0; n],
            centre_speed: vec![0.0; n],
            radius: model.wheels.iter().map(|w| w.radius_m).collect(),
            y_from_cog: {
                let cog_y = model.cog_cs().y;
                model.wheels.iter().map(|w| w.centre_cs.y - cog_y).collect()
            },
            front: model.front_wheels(),
        },
    };
    (state, buf)
}

/// The wheels with a steer joint, with their position relative to the rear axle, for the
/// steering system.
fn steered_wheels(model: &VehicleModel) -> Vec<(usize, SteeredWheel)> {
    let geometry = model.axle_geometry();
    let rear_x = model.cog_cs().x - geometry.cog_to_rear_axle_m;
    model
        .wheels
        .iter()
        .enumerate()
        .filter_map(|(i, w)| {
            let sj = model.steer_joint(i)?;
            Some((
                i,
                SteeredWheel {
                    x_from_rear_axle_m: w.centre_cs.x - rear_x,
                    y_m: w.centre_cs.y,
                    lower_rad: sj.lower_rad,
                    upper_rad: sj.upper_rad,
                },
            ))
        })
        .collect()
}

/// What a driver needs of the vehicle.
fn driver_geometry(model: &VehicleModel, steered: &[SteeredWheel]) -> DriverGeometry {
    let g = model.axle_geometry();
    let max = steered
        .iter()
        .map(|w| w.upper_rad.min(-w.lower_rad))
        .fold(f64::INFINITY, f64::min);
    DriverGeometry {
        wheelbase_m: g.wheelbase_m,
        cog_to_front_axle_m: g.cog_to_front_axle_m,
        cog_to_rear_axle_m: g.cog_to_rear_axle_m,
        max_road_wheel_angle_rad: max,
    }
}
