//! One vehicle run: the physics scene, the controller, the motors, the battery and the
//! bookkeeping, stepped by a plain function once per control period.

use evsim_vehicle::VehicleModel;
use evsim_vehicle::battery::{self, BatteryState};
use evsim_vehicle::motor::{PmsmOperatingPoint, limited_operating_point};

use crate::controller::{Controller, MotorCommand, Observation};
use crate::error::SimError;
use crate::scenario::{FrictionSchedule, ResolvedScenario, SpeedReference};
use crate::world::{VehicleWorld, WheelContact, WheelState};

/// Slip statistics only count wheels moving at least this fast, m/s.
pub const SLIP_STATS_MIN_SPEED_MPS: f64 = 1.0;

/// Everything measured about one wheel in the last step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WheelSample {
    /// Tyre contact of the step.
    pub contact: WheelContact,
    /// Spin measurement after the step.
    pub state: WheelState,
    /// Motor speed ω_m = G ω_w, rad/s.
    pub omega_m_radps: f64,
    /// The motor operating point applied during the step (zero when undriven).
    pub motor: PmsmOperatingPoint,
    /// Command of the step.
    pub command: MotorCommand,
}

/// Running statistics for the summary.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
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
    /// Whether the battery hit its power limit in any step.
    pub battery_power_limited: bool,
}

/// A simulation in progress.
pub struct Simulation {
    /// The vehicle (with any payload).
    pub model: VehicleModel,
    /// The scene.
    pub world: VehicleWorld,
    controller: Controller,
    reference: SpeedReference,
    friction: FrictionSchedule,
    /// Battery state.
    pub battery: BatteryState,
    /// Simulated time, s.
    pub t_s: f64,
    /// Steps taken.
    pub steps: u64,
    steps_total: u64,
    /// Σ∫ p_in dt over all motors, J (regeneration negative): the paper's energy consumption.
    pub energy_in_j: f64,
    /// Latest body speed, m/s.
    pub vx_mps: f64,
    /// Latest body acceleration (finite difference over the step), m/s².
    pub ax_mps2: f64,
    /// COG x at the start, m.
    pub x0_m: f64,
    /// Per-wheel samples of the last step.
    pub wheels: Vec<WheelSample>,
    /// Statistics.
    pub stats: RunStats,
    diverged: Option<String>,
    driven: Vec<usize>,
    gear: Vec<f64>,
    omega_m: Vec<f64>,
    applied_torque: Vec<f64>,
    driven_load: Vec<f64>,
    driven_stiffness: Vec<f64>,
    commands: Vec<MotorCommand>,
    wheel_torque: Vec<f64>,
    mu: Vec<f64>,
    contacts: Vec<WheelContact>,
}

impl Simulation {
    /// Loads the vehicle of a resolved scenario and places it at rest (or at its initial speed).
    pub fn new(scenario: &ResolvedScenario) -> Result<Self, SimError> {
        let base = VehicleModel::load_with_overrides(
            &scenario.urdf,
            scenario.params.as_deref(),
            &scenario.scenario.vehicle_overrides,
        )?;
        let model = base
            .with_payload(scenario.scenario.payload_kg)
            .map_err(|e| e.in_file(&scenario.file))?;
        Self::with_model(scenario, model)
    }

    /// A simulation of `scenario` with a given vehicle model instead of the one it names (for
    /// studies that change the model in code).
    pub fn with_model(scenario: &ResolvedScenario, model: VehicleModel) -> Result<Self, SimError> {
        let s = &scenario.scenario;
        let world = VehicleWorld::new(&model, s.control_period_s, s.physics, s.initial_speed_mps);
        let controller =
            Controller::new(&s.controller, &model, s.control_period_s, &scenario.file)?;
        Ok(Self::from_parts(
            model,
            world,
            controller,
            scenario.reference.clone(),
            scenario.friction.clone(),
            scenario.duration_s,
        ))
    }

    /// Assembles a simulation from its parts.
    pub fn from_parts(
        model: VehicleModel,
        world: VehicleWorld,
        controller: Controller,
        reference: SpeedReference,
        friction: FrictionSchedule,
        duration_s: f64,
    ) -> Self {
        let driven: Vec<usize> = (0..model.wheels.len())
            .filter(|i| model.wheels[*i].motor.is_some())
            .collect();
        let gear = driven.iter().map(|i| model.wheels[*i].gear_ratio).collect();
        let n = model.wheels.len();
        let battery = BatteryState::new(&model.battery);
        let x0_m = world.cog_ws(&model).x;
        let vx_mps = world.forward_speed_mps(&model);
        let steps_total = (duration_s / world.dt_s()).round() as u64;
        let mut sim = Self {
            controller,
            reference,
            friction,
            battery,
            t_s: 0.0,
            steps: 0,
            steps_total,
            energy_in_j: 0.0,
            vx_mps,
            ax_mps2: 0.0,
            x0_m,
            wheels: vec![WheelSample::default(); n],
            stats: RunStats::default(),
            diverged: None,
            omega_m: vec![0.0; driven.len()],
            applied_torque: vec![0.0; driven.len()],
            driven_load: vec![0.0; driven.len()],
            driven_stiffness: vec![0.0; driven.len()],
            commands: vec![MotorCommand::default(); driven.len()],
            driven,
            gear,
            wheel_torque: vec![0.0; n],
            mu: vec![0.0; n],
            contacts: vec![WheelContact::default(); n],
            model,
            world,
        };
        // The scene starts in static equilibrium: the contacts of "step 0" are the static loads
        // on the road's friction, so the first observation and log row are not empty.
        let statics = sim.model.static_wheel_loads_n();
        for (i, sample) in sim.wheels.iter_mut().enumerate() {
            let x = sim.world.wheel_contact_x_m(&sim.model, i);
            sample.contact.fz_n = statics[i];
            sample.contact.contact_x_ws_m = x;
            sample.contact.mu = sim.friction.mu_at(0.0, x);
        }
        sim.measure_wheels();
        sim
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// Whether the scenario's duration has been simulated, or the run diverged.
    pub fn finished(&self) -> bool {
        self.steps >= self.steps_total || self.diverged.is_some()
    }

    /// The divergence that stopped the run, if any.
    pub fn divergence(&self) -> Option<SimError> {
        self.diverged.clone().map(|what| SimError::Diverged {
            t_s: self.t_s,
            what,
        })
    }

    /// Total number of steps of the run.
    pub fn steps_total(&self) -> u64 {
        self.steps_total
    }

    /// The speed reference at the current time, m/s.
    pub fn v_ref_mps(&self) -> f64 {
        self.reference.speed_at(self.t_s)
    }

    /// Travelled distance of the COG, m.
    pub fn distance_m(&self) -> f64 {
        self.world.cog_ws(&self.model).x - self.x0_m
    }

    fn measure_wheels(&mut self) {
        for (i, w) in self.model.wheels.iter().enumerate() {
            let state = self.world.wheel_state(&self.model, i);
            self.wheels[i].state = state;
            self.wheels[i].omega_m_radps = state.omega_w_radps * w.gear_ratio;
        }
        // The road under each wheel now: used by the next step's tyres and, through D_s, by
        // its controller.
        for (mu, w) in self.mu.iter_mut().zip(&self.wheels) {
            *mu = self.friction.mu_at(self.t_s, w.contact.contact_x_ws_m);
        }
        for (k, &i) in self.driven.iter().enumerate() {
            let w = &self.wheels[i];
            self.omega_m[k] = w.omega_m_radps;
            self.applied_torque[k] = w.motor.torque_nm;
            self.driven_load[k] = w.contact.fz_n;
            self.driven_stiffness[k] =
                evsim_tyre::driving_stiffness(&self.model.wheels[i].tyre.longitudinal, self.mu[i]);
        }
    }

    /// One control period: measure, command, motors, physics, battery, bookkeeping.
    pub fn step(&mut self) {
        let dt = self.world.dt_s();
        let v_ref = self.v_ref_mps();
        let obs = Observation {
            t_s: self.t_s,
            dt_s: dt,
            v_ref_mps: v_ref,
            vx_mps: self.vx_mps,
            ax_mps2: self.ax_mps2,
            omega_m_radps: &self.omega_m,
            gear_ratio: &self.gear,
            motor_torque_nm: &self.applied_torque,
            wheel_load_n: &self.driven_load,
            driving_stiffness: &self.driven_stiffness,
        };
        self.controller.command(&obs, &mut self.commands);

        let mut p_in_w = 0.0;
        self.wheel_torque.fill(0.0);
        for (k, &i) in self.driven.iter().enumerate() {
            let w = &self.model.wheels[i];
            let Some((_, motor)) = &w.motor else { continue };
            let cmd = self.commands[k];
            let op = limited_operating_point(motor, cmd.torque_nm, cmd.i_od_a, self.omega_m[k]);
            self.wheel_torque[i] = w.gear_ratio * op.torque_nm;
            p_in_w += op.p_in_w;
            self.wheels[i].motor = op;
            self.wheels[i].command = cmd;
        }
        self.world.step(
            &self.model,
            &self.wheel_torque,
            &self.mu,
            &mut self.contacts,
        );

        self.energy_in_j += p_in_w * dt;
        battery::step(&self.model.battery, &mut self.battery, p_in_w, dt);
        self.stats.battery_power_limited |= self.battery.power_limited;
        self.t_s = (self.steps + 1) as f64 * dt;
        self.steps += 1;

        let vx = self.world.forward_speed_mps(&self.model);
        if !vx.is_finite() || !self.energy_in_j.is_finite() {
            self.diverged = Some(format!(
                "body speed {vx} m/s, energy {} J",
                self.energy_in_j
            ));
        }
        self.ax_mps2 = (vx - self.vx_mps) / dt;
        self.vx_mps = vx;
        for (sample, contact) in self.wheels.iter_mut().zip(&self.contacts) {
            sample.contact = *contact;
        }
        self.measure_wheels();
        for (sample, wheel) in self.wheels.iter().zip(&self.model.wheels) {
            let contact = &sample.contact;
            // Below 1 m/s the slip ratio of eq. (6) is dominated by ε: not counted.
            let speed = sample
                .state
                .centre_vx_mps
                .abs()
                .max((wheel.radius_m * sample.state.omega_w_radps).abs());
            if contact.fz_n > 0.0 && speed >= SLIP_STATS_MIN_SPEED_MPS {
                let slip = contact.forces.slip_ratio.abs();
                self.stats.slip_abs_sum += slip;
                self.stats.slip_count += 1;
                self.stats.slip_abs_max = self.stats.slip_abs_max.max(slip);
            }
        }
        self.stats.speed_error_sq_integral += (v_ref - vx).powi(2) * dt;
        let (err_m, err_rad) = self.world.joint_error();
        self.stats.joint_error_max_m = self.stats.joint_error_max_m.max(err_m);
        self.stats.joint_error_max_rad = self.stats.joint_error_max_rad.max(err_rad);
    }
}
