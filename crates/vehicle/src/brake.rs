//! Friction brakes (`[brakes]` in the parameter file): one disc or drum per wheel whose torque is
//! a pressure times a gain, a first-order actuator, and how a total braking demand is split
//! between the wheels. Engine-free; the physics scene applies the torque with a static
//! (stick–slip) friction model, see [`stick_slip_torque_nm`].

use serde::{Deserialize, Serialize};

use crate::error::{FieldError, check_positive};
use nalgebra::Vector3;

/// How a total friction-brake demand is shared between the wheels.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BrakeDistribution {
    /// One pressure at every wheel (a plain hydraulic circuit): wheel i's torque is its gain
    /// times that pressure, so the front/rear share is fixed by the gains.
    #[default]
    Fixed,
    /// Electronic brake-force distribution: each wheel's torque is proportional to its measured
    /// load times its radius (brake force proportional to load, so every wheel reaches its
    /// friction limit together), each within its own capacity.
    Ideal,
}

/// `[brakes]`: the friction brakes of every wheel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrakeParams {
    /// Brake pressure at full pedal (and the most any wheel gets), bar.
    pub max_pressure_bar: f64,
    /// Torque per pressure of each wheel ahead of the COG, N m/bar.
    pub front_torque_per_bar_nm: f64,
    /// Torque per pressure of each wheel behind the COG, N m/bar.
    pub rear_torque_per_bar_nm: f64,
    /// Time constant of the first-order actuator between the commanded and the applied torque,
    /// s (default 0.05; 0 for an ideal actuator).
    #[serde(default = "default_time_constant")]
    pub time_constant_s: f64,
    /// `"fixed"` (default: one pressure, shares by the gains) or `"ideal"` (by load).
    #[serde(default)]
    pub distribution: BrakeDistribution,
}

fn default_time_constant() -> f64 {
    0.05
}

impl BrakeParams {
    /// Checks the values (`field` prefix `brakes`).
    pub fn validate(&self) -> Result<(), FieldError> {
        check_positive("brakes.max_pressure_bar", self.max_pressure_bar)?;
        check_positive(
            "brakes.front_torque_per_bar_nm",
            self.front_torque_per_bar_nm,
        )?;
        check_positive("brakes.rear_torque_per_bar_nm", self.rear_torque_per_bar_nm)?;
        crate::error::check_non_negative("brakes.time_constant_s", self.time_constant_s)
    }

    /// Plausible brakes for a vehicle of `mass_kg` with its COG at `cog_cs` and its wheels'
    /// centres and radii `wheels` (chassis frame, at zero joint angles): the rule of
    /// `evsim vehicle --template` and of the shipped presets.
    /// - Full pedal gives a total torque of 1.2 m g r̄ (r̄ the mean radius), 20 % more than
    ///   locking every wheel on μ = 1.0 takes (the front axle's own margin is smaller, about
    ///   10 %: its share is the 0.8 g one).
    /// - The front share is the ideal one at the design deceleration of 0.8 g,
    ///   (l_r + 0.8 h) / L, clamped to [0.5, 0.9], so that below 0.8 g the front wheels lock
    ///   first and above it the rear ones (h the COG height over undeflected tyres, l_r and L
    ///   from the mean x of the wheels ahead of and behind the COG).
    /// - 100 bar at full pedal, a 0.05 s actuator, fixed distribution.
    pub fn sized_for(
        mass_kg: f64,
        gravity_mps2: f64,
        cog_cs: &Vector3<f64>,
        wheels: &[(Vector3<f64>, f64)],
    ) -> Self {
        let n = wheels.len().max(1) as f64;
        let radius_m = wheels.iter().map(|(_, r)| r).sum::<f64>() / n;
        let cog_height_m = wheels.iter().map(|(c, r)| r - c.z).sum::<f64>() / n + cog_cs.z;
        let mean_x = |front: bool| {
            let xs: Vec<f64> = wheels
                .iter()
                .filter(|(c, _)| (c.x > cog_cs.x) == front)
                .map(|(c, _)| c.x)
                .collect();
            (xs.iter().sum::<f64>() / xs.len().max(1) as f64, xs.len())
        };
        let ((front_x, front_wheels), (rear_x, rear_wheels)) = (mean_x(true), mean_x(false));
        let front_share =
            ((cog_cs.x - rear_x + 0.8 * cog_height_m) / (front_x - rear_x)).clamp(0.5, 0.9);
        let total_nm = 1.2 * mass_kg * gravity_mps2 * radius_m;
        let max_pressure_bar = 100.0;
        let per_wheel =
            |share: f64, n: usize| total_nm * share / n.max(1) as f64 / max_pressure_bar;
        Self {
            max_pressure_bar,
            front_torque_per_bar_nm: per_wheel(front_share, front_wheels),
            rear_torque_per_bar_nm: per_wheel(1.0 - front_share, rear_wheels),
            time_constant_s: default_time_constant(),
            distribution: BrakeDistribution::Fixed,
        }
    }
}

/// The brakes of a compiled vehicle: each wheel's gain, in paper order.
#[derive(Debug, Clone, PartialEq)]
pub struct BrakeSystem {
    /// The parameters as given.
    pub params: BrakeParams,
    /// Torque per pressure of each wheel (paper order), N m/bar.
    pub torque_per_bar_nm: Vec<f64>,
}

impl BrakeSystem {
    /// Wheel i's largest torque (at the maximum pressure), N m.
    pub fn capacity_nm(&self, wheel: usize) -> f64 {
        self.torque_per_bar_nm[wheel] * self.params.max_pressure_bar
    }

    /// Sum of every wheel's capacity, N m.
    pub fn total_capacity_nm(&self) -> f64 {
        self.torque_per_bar_nm.iter().sum::<f64>() * self.params.max_pressure_bar
    }

    /// Splits a total torque demand `total_nm` (≥ 0, summed over the wheels) into `out` per
    /// wheel, each within its capacity. Fixed distribution: one pressure, total / Σ gains;
    /// ideal: in proportion to `load_n[i] · radius_m[i]`, an unloaded vehicle falling back on the
    /// fixed split.
    pub fn distribute(&self, total_nm: f64, load_n: &[f64], radius_m: &[f64], out: &mut [f64]) {
        let gains: f64 = self.torque_per_bar_nm.iter().sum();
        let weights: f64 = load_n
            .iter()
            .zip(radius_m)
            .map(|(z, r)| z.max(0.0) * r)
            .sum();
        let ideal = self.params.distribution == BrakeDistribution::Ideal && weights > 0.0;
        for (i, t) in out.iter_mut().enumerate() {
            let share = if ideal {
                load_n[i].max(0.0) * radius_m[i] / weights
            } else {
                self.torque_per_bar_nm[i] / gains
            };
            *t = (total_nm.max(0.0) * share).min(self.capacity_nm(i));
        }
    }

    /// The torque after one step of length `dt_s` of the first-order actuator from `applied_nm`
    /// towards `command_nm` (exact for a command held over the step).
    pub fn actuator_step(&self, applied_nm: f64, command_nm: f64, dt_s: f64) -> f64 {
        let tau = self.params.time_constant_s;
        if tau <= 0.0 {
            return command_nm;
        }
        applied_nm + (command_nm - applied_nm) * (1.0 - (-dt_s / tau).exp())
    }

    /// Share of the fixed-distribution torque on the wheels ahead of the COG (those flagged in
    /// `front`).
    pub fn front_share(&self, front: &[bool]) -> f64 {
        let gains: f64 = self.torque_per_bar_nm.iter().sum();
        let f: f64 = self
            .torque_per_bar_nm
            .iter()
            .zip(front)
            .filter(|(_, f)| **f)
            .map(|(g, _)| g)
            .sum();
        f / gains
    }
}

/// The static (Coulomb) friction brake: the torque on a wheel spinning at `omega_radps` relative
/// to its carrier, with axial inertia `inertia_kgm2`, under the other axial torques
/// `other_torque_nm` of the step, for a brake that can give at most `capacity_nm`.
///
/// The torque that would stop the relative spin in one step of `dt_s` is
/// τ_stick = −(J ω / dt + τ_other). Within the capacity the brake gives exactly that (the wheel
/// sticks: held at rest, or locked while the tyre slides); beyond it, the capacity against the
/// rotation (it slips). With a semi-implicit step ω' = ω + dt (τ_other + τ) / J the wheel then
/// never reverses under the brake: ω' is 0 or keeps ω's sign. Returns (torque, stuck).
pub fn stick_slip_torque_nm(
    omega_radps: f64,
    inertia_kgm2: f64,
    other_torque_nm: f64,
    capacity_nm: f64,
    dt_s: f64,
) -> (f64, bool) {
    let stick = -(inertia_kgm2 * omega_radps / dt_s + other_torque_nm);
    if stick.abs() <= capacity_nm {
        (stick, true)
    } else {
        (capacity_nm.copysign(stick), false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn system(distribution: BrakeDistribution) -> BrakeSystem {
        BrakeSystem {
            params: BrakeParams {
                max_pressure_bar: 100.0,
                front_torque_per_bar_nm: 6.0,
                rear_torque_per_bar_nm: 3.0,
                time_constant_s: 0.05,
                distribution,
            },
            torque_per_bar_nm: vec![6.0, 6.0, 3.0],
        }
    }

    #[test]
    fn fixed_distribution_follows_the_gains_and_caps_at_capacity() {
        let b = system(BrakeDistribution::Fixed);
        let mut out = [0.0; 3];
        b.distribute(750.0, &[1.0; 3], &[0.3; 3], &mut out);
        assert_eq!(out, [300.0, 300.0, 150.0]);
        assert!((b.front_share(&[true, true, false]) - 0.8).abs() < 1e-12);
        b.distribute(1e6, &[1.0; 3], &[0.3; 3], &mut out);
        assert_eq!(out, [600.0, 600.0, 300.0]);
        assert_eq!(b.total_capacity_nm(), 1500.0);
    }

    #[test]
    fn ideal_distribution_is_by_load_and_falls_back_when_unloaded() {
        let b = system(BrakeDistribution::Ideal);
        let mut out = [0.0; 3];
        b.distribute(600.0, &[2000.0, 2000.0, 2000.0], &[0.3; 3], &mut out);
        assert!(out.iter().all(|t| (t - 200.0).abs() < 1e-9));
        b.distribute(600.0, &[0.0; 3], &[0.3; 3], &mut out);
        assert!((out[0] - 240.0).abs() < 1e-9 && (out[2] - 120.0).abs() < 1e-9);
    }

    #[test]
    fn actuator_is_first_order() {
        let b = system(BrakeDistribution::Fixed);
        // After one time constant in 1000 steps: 1 − e⁻¹ of the step.
        let mut t = 0.0;
        for _ in 0..1000 {
            t = b.actuator_step(t, 100.0, 0.05 / 1000.0);
        }
        assert!((t - 100.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-9);
    }

    #[test]
    fn sizing_rule_gives_the_stated_total_and_front_share() {
        // Axles 1.2 m ahead and 1.3 m behind the COG, which is 0.5 m above undeflected tyres.
        let c = |x: f64, y: f64| (Vector3::new(x, y, -0.2), 0.3);
        let wheels = [c(1.2, 0.7), c(1.2, -0.7), c(-1.3, 0.7), c(-1.3, -0.7)];
        let p = BrakeParams::sized_for(1000.0, 9.81, &Vector3::new(0.0, 0.0, 0.0), &wheels);
        let total = 2.0 * (p.front_torque_per_bar_nm + p.rear_torque_per_bar_nm) * 100.0;
        assert!((total - 1.2 * 1000.0 * 9.81 * 0.3).abs() < 1e-9);
        let front = 2.0 * p.front_torque_per_bar_nm * 100.0 / total;
        assert!((front - (1.3 + 0.8 * 0.5) / 2.5).abs() < 1e-12);
        assert_eq!(p.validate(), Ok(()));
    }

    #[test]
    fn stick_slip_holds_within_capacity_and_never_reverses_the_wheel() {
        // Held: the brake cancels the tyre's torque and the residual spin.
        let (t, stuck) = stick_slip_torque_nm(0.01, 1.0, 200.0, 500.0, 0.001);
        assert!(stuck && (t + 210.0).abs() < 1e-9);
        // Slipping: the capacity against the rotation, and the next spin keeps its sign.
        for (omega, other) in [(50.0, 300.0), (-50.0, -300.0), (0.4, -100.0), (-0.4, 100.0)] {
            let (j, dt, cap) = (1.2, 0.001, 400.0);
            let (t, stuck) = stick_slip_torque_nm(omega, j, other, cap, dt);
            let next = omega + dt * (other + t) / j;
            assert!(stuck || t.abs() == cap, "{omega} {other}");
            assert!(next * omega >= 0.0, "{omega} {other}: {next}");
        }
    }
}
