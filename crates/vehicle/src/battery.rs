//! Traction battery: open-circuit voltage (OCV) table, one internal resistance, and SOC by
//! coulomb counting. The paper gives no battery data; the values come from the parameter file.

use crate::error::{FieldError, check_positive};

/// Battery pack parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryParams {
    /// Rows `[soc, ocv_v]`: SOC (0..1, strictly increasing, first row 0, last row 1) and the pack
    /// open-circuit voltage in V (> 0, non-decreasing in SOC).
    pub ocv_table: Vec<[f64; 2]>,
    /// Pack internal resistance R in Ω (> 0).
    pub internal_resistance_ohm: f64,
    /// Capacity C in A·h (> 0).
    pub capacity_ah: f64,
    /// SOC at the start of a run, 0..1.
    pub initial_soc: f64,
}

impl BatteryParams {
    /// Checks the OCV table (≥ 2 rows, SOC strictly increasing from 0 to 1, voltages > 0 and
    /// non-decreasing), R > 0, C > 0 and the initial SOC in [0, 1].
    pub fn validate(&self) -> Result<(), FieldError> {
        let table = &self.ocv_table;
        if table.len() < 2 {
            return Err(FieldError::new(
                "ocv_table",
                format!("{} rows", table.len()),
                "needs at least 2 rows [soc, ocv_v]",
            ));
        }
        for (i, &[soc, ocv_v]) in table.iter().enumerate() {
            check_unit_interval(&format!("ocv_table[{i}][0]"), soc)?;
            check_positive(&format!("ocv_table[{i}][1]"), ocv_v)?;
        }
        for (i, w) in table.windows(2).enumerate() {
            if w[1][0] <= w[0][0] {
                let field = format!("ocv_table[{}][0]", i + 1);
                return Err(FieldError::new(
                    field,
                    w[1][0],
                    "SOC must be strictly increasing",
                ));
            }
            if w[1][1] < w[0][1] {
                let field = format!("ocv_table[{}][1]", i + 1);
                return Err(FieldError::new(
                    field,
                    w[1][1],
                    "OCV must not decrease with SOC",
                ));
            }
        }
        let last = table.len() - 1;
        if table[0][0] != 0.0 {
            return Err(FieldError::new(
                "ocv_table[0][0]",
                table[0][0],
                "first row must be at SOC 0",
            ));
        }
        if table[last][0] != 1.0 {
            let field = format!("ocv_table[{last}][0]");
            return Err(FieldError::new(
                field,
                table[last][0],
                "last row must be at SOC 1",
            ));
        }
        check_positive("internal_resistance_ohm", self.internal_resistance_ohm)?;
        check_positive("capacity_ah", self.capacity_ah)?;
        check_unit_interval("initial_soc", self.initial_soc)
    }

    /// Open-circuit voltage in V at `soc`: linear interpolation in the table, clamped at its ends.
    pub fn ocv_v(&self, soc: f64) -> f64 {
        let (Some(first), Some(last)) = (self.ocv_table.first(), self.ocv_table.last()) else {
            return f64::NAN;
        };
        if soc.is_nan() {
            return f64::NAN;
        }
        if soc <= first[0] {
            return first[1];
        }
        for w in self.ocv_table.windows(2) {
            let ([s0, v0], [s1, v1]) = (w[0], w[1]);
            if soc <= s1 {
                return v0 + (v1 - v0) * (soc - s0) / (s1 - s0);
            }
        }
        last[1]
    }
}

/// Requires `0 <= value <= 1`.
fn check_unit_interval(field: &str, value: f64) -> Result<(), FieldError> {
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(FieldError::new(field, value, "must be within [0, 1]"))
    }
}

/// Battery state, advanced by [`step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryState {
    /// State of charge (1 = full). Not clamped: a value below 0 shows an over-drawn pack.
    pub soc: f64,
    /// Pack current in A, positive = discharge.
    pub current_a: f64,
    /// Terminal voltage V_oc − R I in V.
    pub terminal_voltage_v: f64,
    /// ∫ V_oc I dt in J: chemical energy drawn, internal loss included; regeneration counts negative.
    pub energy_delivered_j: f64,
    /// True if the last demand exceeded the maximum power V_oc²/(4R) and was clamped to it.
    pub power_limited: bool,
}

impl BatteryState {
    /// Pack at rest at the initial SOC.
    pub fn new(p: &BatteryParams) -> Self {
        Self {
            soc: p.initial_soc,
            current_a: 0.0,
            terminal_voltage_v: p.ocv_v(p.initial_soc),
            energy_delivered_j: 0.0,
            power_limited: false,
        }
    }
}

/// Draws electrical power `power_w` at the terminals (positive = discharge, negative = charge)
/// for `dt_s` seconds.
///
/// Solves P = (V_oc − R I) I for the physical root I = (V_oc − √(V_oc² − 4RP)) / (2R), evaluated
/// as 2P / (V_oc + √(V_oc² − 4RP)) to keep precision at small P. If the discriminant is negative
/// the demand exceeds V_oc²/(4R): I = V_oc/(2R) and `power_limited` is set. Then
/// SOC −= I dt / (3600 C) and energy += V_oc I dt, with V_oc taken at the SOC at the step start.
pub fn step(p: &BatteryParams, state: &mut BatteryState, power_w: f64, dt_s: f64) {
    let ocv_v = p.ocv_v(state.soc);
    let r_ohm = p.internal_resistance_ohm;
    let discriminant = ocv_v * ocv_v - 4.0 * r_ohm * power_w;
    let (current_a, power_limited) = if discriminant < 0.0 {
        (ocv_v / (2.0 * r_ohm), true)
    } else {
        (2.0 * power_w / (ocv_v + discriminant.sqrt()), false)
    };
    state.current_a = current_a;
    state.terminal_voltage_v = ocv_v - r_ohm * current_a;
    state.soc -= current_a * dt_s / (3600.0 * p.capacity_ah);
    state.energy_delivered_j += ocv_v * current_a * dt_s;
    state.power_limited = power_limited;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat() -> BatteryParams {
        BatteryParams {
            ocv_table: vec![[0.0, 100.0], [1.0, 100.0]],
            internal_resistance_ohm: 0.1,
            capacity_ah: 10.0,
            initial_soc: 0.9,
        }
    }

    fn sloped() -> BatteryParams {
        BatteryParams {
            ocv_table: vec![[0.0, 84.0], [0.5, 100.0], [1.0, 117.6]],
            ..flat()
        }
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * a.abs().max(b.abs())
    }

    #[test]
    fn ocv_interpolates_and_clamps() {
        let p = sloped();
        assert!(close(p.ocv_v(0.25), 84.0 + 16.0 * 0.5, 1e-15));
        assert!(close(p.ocv_v(0.75), 100.0 + 17.6 * 0.5, 1e-15));
        assert_eq!(p.ocv_v(0.5), 100.0);
        assert_eq!(p.ocv_v(-0.2), 84.0);
        assert_eq!(p.ocv_v(1.3), 117.6);
        assert!(p.ocv_v(f64::NAN).is_nan());
    }

    #[test]
    fn new_state_rests_at_initial_soc() {
        let s = BatteryState::new(&sloped());
        assert_eq!(s.soc, 0.9);
        assert!(close(s.terminal_voltage_v, 100.0 + 17.6 * 0.8, 1e-15));
        assert_eq!(
            (s.current_a, s.energy_delivered_j, s.power_limited),
            (0.0, 0.0, false)
        );
    }

    #[test]
    fn constant_power_discharge_matches_closed_form() {
        let p = flat();
        let (power, dt, n) = (1000.0, 1.0, 3600);
        let (v, r): (f64, f64) = (100.0, 0.1);
        let i = (v - (v * v - 4.0 * r * power).sqrt()) / (2.0 * r);
        let mut s = BatteryState::new(&p);
        for _ in 0..n {
            step(&p, &mut s, power, dt);
        }
        let t = dt * f64::from(n);
        assert!(close(s.current_a, i, 1e-12));
        assert!(close(s.terminal_voltage_v * s.current_a, power, 1e-12));
        assert!(close(0.9 - s.soc, i * t / (3600.0 * 10.0), 1e-9));
        assert!(close(
            s.energy_delivered_j,
            power * t + i * i * r * t,
            1e-12
        ));
        assert!(!s.power_limited);
    }

    #[test]
    fn negative_power_charges() {
        let p = sloped();
        let mut s = BatteryState::new(&p);
        let v = p.ocv_v(0.9);
        step(&p, &mut s, -2000.0, 10.0);
        assert!(s.current_a < 0.0 && s.soc > 0.9 && s.energy_delivered_j < 0.0);
        assert!(s.terminal_voltage_v > v);
        assert!(close(s.terminal_voltage_v * s.current_a, -2000.0, 1e-12));
        // V_oc at the step start is used.
        assert!(close(s.energy_delivered_j, v * s.current_a * 10.0, 1e-12));
    }

    #[test]
    fn demand_beyond_max_power_is_clamped_and_flagged() {
        let p = flat();
        let mut s = BatteryState::new(&p);
        // Max power V²/(4R) = 10000/0.4 = 25 kW.
        step(&p, &mut s, 30_000.0, 0.1);
        assert!(s.power_limited);
        assert!(close(s.current_a, 100.0 / 0.2, 1e-15));
        assert!(close(s.terminal_voltage_v, 50.0, 1e-15));
        step(&p, &mut s, 24_000.0, 0.1);
        assert!(!s.power_limited);
    }

    #[test]
    fn validate_names_the_bad_field() {
        let field = |p: BatteryParams| p.validate().map_err(|e| e.field);
        assert_eq!(field(sloped()), Ok(()));
        let bad = BatteryParams {
            ocv_table: vec![[0.0, 84.0], [0.6, 100.0], [0.5, 101.0], [1.0, 117.6]],
            ..flat()
        };
        assert_eq!(field(bad), Err("ocv_table[2][0]".to_string()));
        let bad = BatteryParams {
            ocv_table: vec![[0.0, 84.0], [0.5, 80.0], [1.0, 117.6]],
            ..flat()
        };
        assert_eq!(field(bad), Err("ocv_table[1][1]".to_string()));
        let bad = BatteryParams {
            ocv_table: vec![[0.1, 84.0], [1.0, 117.6]],
            ..flat()
        };
        assert_eq!(field(bad), Err("ocv_table[0][0]".to_string()));
        let bad = BatteryParams {
            ocv_table: vec![[0.0, 84.0], [0.9, 117.6]],
            ..flat()
        };
        assert_eq!(field(bad), Err("ocv_table[1][0]".to_string()));
        let bad = BatteryParams {
            ocv_table: vec![[0.0, 84.0], [1.2, 117.6]],
            ..flat()
        };
        assert_eq!(field(bad), Err("ocv_table[1][0]".to_string()));
        let bad = BatteryParams {
            ocv_table: vec![[0.0, 84.0]],
            ..flat()
        };
        assert_eq!(field(bad), Err("ocv_table".to_string()));
        let bad = BatteryParams {
            internal_resistance_ohm: -0.08,
            ..flat()
        };
        assert_eq!(field(bad), Err("internal_resistance_ohm".to_string()));
        let bad = BatteryParams {
            capacity_ah: 0.0,
            ..flat()
        };
        assert_eq!(field(bad), Err("capacity_ah".to_string()));
        let bad = BatteryParams {
            initial_soc: 1.2,
            ..flat()
        };
        assert_eq!(field(bad), Err("initial_soc".to_string()));
        let bad = BatteryParams {
            initial_soc: f64::NAN,
            ..flat()
        };
        assert_eq!(field(bad), Err("initial_soc".to_string()));
    }

    #[test]
    fn serde_reads_toml_and_rejects_unknown_fields() {
        let text = "ocv_table = [[0.0, 100.0], [1.0, 100.0]]\ninternal_resistance_ohm = 0.1\n\
                    capacity_ah = 10.0\ninitial_soc = 0.9\n";
        let p: BatteryParams = toml::from_str(text).unwrap();
        assert_eq!(p, flat());
        assert!(toml::from_str::<BatteryParams>(&format!("{text}nominal_v = 96.0\n")).is_err());
    }
}
