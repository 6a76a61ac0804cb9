//! PMSM drive with iron loss: Morimoto's equivalent circuit, eqs. (10a)–(11c).
//!
//! `omega_m_radps` is the mechanical shaft speed and `omega_e_radps = p_n ω_m` (10e). Positive
//! torque at positive speed is motoring; `p_m_w < 0` is regeneration. The d-q currents use the
//! scaling of the paper, in which `T_m = p_n Ψ_eq I_oq` (10c) with `Ψ_a = √3 Ψ_e`.

use crate::derate::largest_fitting_scale;
use crate::error::{FieldError, check_positive};

/// Smallest equivalent flux Ψ_eq allowed, as a fraction of Ψ_a (see [`operating_point`]).
const MIN_PSI_EQ_FRACTION: f64 = 0.05;
/// Newton/bisection steps of [`loss_minimising_flux_current`] at most (it takes ~5; 200
/// bisections alone would shrink any bracket below the tolerance).
const FLUX_NEWTON_MAX_STEPS: usize = 200;
/// Step of [`loss_minimising_flux_current`] below which it stops, relative to max(|I_od|, 1 A).
const FLUX_NEWTON_TOL: f64 = 1e-14;

/// PMSM parameters, named as in Table II / Table A1.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PmsmParams {
    /// Armature winding resistance R_a in Ω.
    pub r_a_ohm: f64,
    /// Iron-loss resistance R_c in Ω.
    pub r_c_ohm: f64,
    /// d-axis self-inductance L_d in H.
    pub l_d_h: f64,
    /// q-axis self-inductance L_q in H.
    pub l_q_h: f64,
    /// Magnet flux linkage Ψ_a = √3 Ψ_e in Wb.
    pub psi_a_wb: f64,
    /// Number of pole pairs p_n.
    pub pole_pairs: u32,
    /// Rotor inertia J_m in kg·m².
    pub j_m_kgm2: f64,
    /// Cap on |T_m| in N·m; `None` = unlimited (the paper gives none).
    #[serde(default)]
    pub torque_limit_nm: Option<f64>,
    /// Cap on the armature current magnitude √(I_d² + I_q²) in A; `None` = unlimited.
    #[serde(default)]
    pub current_limit_a: Option<f64>,
    /// Cap on the mechanical power |T_m ω_m| in W (|T_m| ≤ P/|ω_m|); `None` = unlimited.
    #[serde(default)]
    pub power_limit_w: Option<f64>,
    /// Cap on the terminal-voltage magnitude √(U_d² + U_q²) in V (what the inverter can apply
    /// from its DC link); `None` = unlimited (the paper gives none). No field weakening beyond
    /// the controller's I_od command is added to meet it.
    #[serde(default)]
    pub voltage_limit_v: Option<f64>,
}

impl PmsmParams {
    /// Checks R_a, R_c, L_d, L_q, Ψ_a, J_m > 0, p_n ≥ 1, and the limits > 0 when given.
    pub fn validate(&self) -> Result<(), FieldError> {
        check_positive("r_a_ohm", self.r_a_ohm)?;
        check_positive("r_c_ohm", self.r_c_ohm)?;
        check_positive("l_d_h", self.l_d_h)?;
        check_positive("l_q_h", self.l_q_h)?;
        check_positive("psi_a_wb", self.psi_a_wb)?;
        check_positive("j_m_kgm2", self.j_m_kgm2)?;
        if self.pole_pairs == 0 {
            return Err(FieldError::new(
                "pole_pairs",
                self.pole_pairs,
                "must be >= 1",
            ));
        }
        if let Some(t) = self.torque_limit_nm {
            check_positive("torque_limit_nm", t)?;
        }
        if let Some(i) = self.current_limit_a {
            check_positive("current_limit_a", i)?;
        }
        if let Some(pw) = self.power_limit_w {
            check_positive("power_limit_w", pw)?;
        }
        if let Some(u) = self.voltage_limit_v {
            check_positive("voltage_limit_v", u)?;
        }
        Ok(())
    }

    /// `torque_nm` clamped to `torque_limit_nm` and to `power_limit_w`/|ω_m| at shaft speed
    /// `omega_m_radps`: the torque the drive delivers before its current and voltage limits.
    pub fn clamp_torque_nm(&self, torque_nm: f64, omega_m_radps: f64) -> f64 {
        let t_max = self.torque_limit_nm.unwrap_or(f64::INFINITY).min(
            self.power_limit_w
                .map_or(f64::INFINITY, |pw| pw / omega_m_radps.abs()),
        );
        torque_nm.clamp(-t_max, t_max)
    }

    /// Saliency ρ = L_q / L_d (Table II).
    pub fn saliency(&self) -> f64 {
        self.l_q_h / self.l_d_h
    }

    /// p_n as a float.
    fn pn(&self) -> f64 {
        f64::from(self.pole_pairs)
    }

    /// (1 − ρ) L_d = L_d − L_q in H, the slope of Ψ_eq in I_od (10d).
    fn reluctance_h(&self) -> f64 {
        self.l_d_h - self.l_q_h
    }

    /// Equivalent flux Ψ_eq = Ψ_a + (1 − ρ) L_d I_od in Wb (10d).
    fn psi_eq_wb(&self, i_od_a: f64) -> f64 {
        self.psi_a_wb + self.reluctance_h() * i_od_a
    }

    /// Range of I_od in A for which Ψ_eq ≥ 0.05 Ψ_a (one side is unbounded).
    fn flux_current_range_a(&self) -> (f64, f64) {
        let k = self.reluctance_h();
        let edge = -(1.0 - MIN_PSI_EQ_FRACTION) * self.psi_a_wb / k;
        if k > 0.0 {
            (edge, f64::INFINITY)
        } else if k < 0.0 {
            (f64::NEG_INFINITY, edge)
        } else {
            (f64::NEG_INFINITY, f64::INFINITY)
        }
    }

    /// I_od clamped into [`Self::flux_current_range_a`].
    fn clamp_flux_current(&self, i_od_a: f64) -> f64 {
        let (lo, hi) = self.flux_current_range_a();
        i_od_a.max(lo).min(hi)
    }
}

/// Every quantity of eqs. (10)–(11) at one operating point (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PmsmOperatingPoint {
    /// Motor torque T_m in N·m.
    pub torque_nm: f64,
    /// Mechanical speed ω_m in rad/s.
    pub omega_m_radps: f64,
    /// Electrical speed ω_e = p_n ω_m in rad/s (10e).
    pub omega_e_radps: f64,
    /// Flux (d-axis magnetising) current I_od in A.
    pub i_od_a: f64,
    /// Torque (q-axis magnetising) current I_oq in A (10c).
    pub i_oq_a: f64,
    /// d-axis iron-loss current I_cd in A (10a).
    pub i_cd_a: f64,
    /// q-axis iron-loss current I_cq in A (10a).
    pub i_cq_a: f64,
    /// d-axis armature current I_d = I_od + I_cd in A (10b).
    pub i_d_a: f64,
    /// q-axis armature current I_q = I_oq + I_cq in A (10b).
    pub i_q_a: f64,
    /// d-axis terminal voltage U_d = R_a I_d − ω_e L_q I_oq in V.
    pub u_d_v: f64,
    /// q-axis terminal voltage U_q = R_a I_q + ω_e (Ψ_a + L_d I_od) in V.
    pub u_q_v: f64,
    /// Mechanical output power P_m = ω_m T_m in W (11a).
    pub p_m_w: f64,
    /// Copper loss P_cu = R_a (I_d² + I_q²) in W (11b).
    pub p_cu_w: f64,
    /// Iron loss P_fe = R_c (I_cd² + I_cq²) in W (11c).
    pub p_fe_w: f64,
    /// Electrical input power P_in = P_m + P_cu + P_fe in W (= U_d I_d + U_q I_q).
    pub p_in_w: f64,
}

impl PmsmOperatingPoint {
    /// Armature current magnitude √(I_d² + I_q²) in A.
    pub fn current_magnitude_a(&self) -> f64 {
        self.i_d_a.hypot(self.i_q_a)
    }

    /// Terminal-voltage magnitude √(U_d² + U_q²) in V.
    pub fn voltage_magnitude_v(&self) -> f64 {
        self.u_d_v.hypot(self.u_q_v)
    }
}

/// Which optional limits of [`PmsmParams`] the command exceeded in [`limited_operating_point`]
/// (so the delivered point differs from the commanded one, or is over the limit if it could not
/// be met).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LimitsHit {
    /// |T_cmd| > `torque_limit_nm`.
    pub torque: bool,
    /// |T_cmd ω_m| > `power_limit_w`.
    pub power: bool,
    /// The current magnitude at the torque- and power-clamped command > `current_limit_a`.
    pub current: bool,
    /// The voltage magnitude at the torque- and power-clamped command > `voltage_limit_v`.
    pub voltage: bool,
}

/// Forward model with ideal current control: from the torque T_m, the flux current command I_od
/// and the shaft speed ω_m, solves (10c)/(10d) for I_oq, then (10a), (10b), (10e), (11a)–(11c).
///
/// This is also Step 4 of the practical algorithm (I_d*, I_q* from T and I_od*), with
/// T_m = k_i T_a / G_i and ω_m = G_i v_x / r.
///
/// The voltages follow Morimoto's equivalent circuit: the voltages across R_c are
/// v_od = −ω_e L_q I_oq and v_oq = ω_e (Ψ_a + L_d I_od), so U_d I_d + U_q I_q = P_m + P_cu + P_fe.
///
/// A flux command that would make Ψ_eq < 0.05 Ψ_a (absurd field weakening, or Ψ_eq ≤ 0) is
/// clamped to the I_od giving Ψ_eq = 0.05 Ψ_a; the returned `i_od_a` is the clamped value.
pub fn operating_point(
    p: &PmsmParams,
    torque_nm: f64,
    i_od_a: f64,
    omega_m_radps: f64,
) -> PmsmOperatingPoint {
    let i_od_a = p.clamp_flux_current(i_od_a);
    let omega_e_radps = p.pn() * omega_m_radps;
    let i_oq_a = torque_nm / (p.pn() * p.psi_eq_wb(i_od_a));
    let v_od_v = -omega_e_radps * p.l_q_h * i_oq_a;
    let v_oq_v = omega_e_radps * (p.psi_a_wb + p.l_d_h * i_od_a);
    let i_cd_a = v_od_v / p.r_c_ohm;
    let i_cq_a = v_oq_v / p.r_c_ohm;
    let i_d_a = i_od_a + i_cd_a;
    let i_q_a = i_oq_a + i_cq_a;
    let p_m_w = omega_m_radps * torque_nm;
    let p_cu_w = p.r_a_ohm * (i_d_a * i_d_a + i_q_a * i_q_a);
    let p_fe_w = p.r_c_ohm * (i_cd_a * i_cd_a + i_cq_a * i_cq_a);
    PmsmOperatingPoint {
        torque_nm,
        omega_m_radps,
        omega_e_radps,
        i_od_a,
        i_oq_a,
        i_cd_a,
        i_cq_a,
        i_d_a,
        i_q_a,
        u_d_v: p.r_a_ohm * i_d_a + v_od_v,
        u_q_v: p.r_a_ohm * i_q_a + v_oq_v,
        p_m_w,
        p_cu_w,
        p_fe_w,
        p_in_w: p_m_w + p_cu_w + p_fe_w,
    }
}

/// Applies the optional limits and returns the operating point actually delivered, with the
/// limits the command exceeded.
///
/// |T| is clamped to `torque_limit_nm` and to `power_limit_w`/|ω_m|. Then, if the current
/// magnitude exceeds `current_limit_a` or the voltage magnitude exceeds `voltage_limit_v`, |T|
/// is reduced by bisection (I_od kept) to the largest value that fits both. If even T = 0 does
/// not fit: over the current limit, T = 0 and I_od is scaled toward 0 the same way (if the
/// iron-loss current alone, T = 0 and I_od = 0, exceeds the limit, that point is returned, over
/// the limit); over the voltage limit only, the T = 0 point is returned, over the limit: the
/// back-EMF ω_e (Ψ_a + L_d I_od) is then beyond the inverter, and no field weakening beyond the
/// commanded I_od is added. Both magnitudes are norms of currents and voltages affine in T at a
/// fixed I_od, and in I_od at T = 0 (eqs. (10a)–(10c)), hence convex, so the bisection finds the
/// boundary.
pub fn limited_operating_point(
    p: &PmsmParams,
    torque_cmd_nm: f64,
    i_od_cmd_a: f64,
    omega_m_radps: f64,
) -> (PmsmOperatingPoint, LimitsHit) {
    let torque_max_nm = p.torque_limit_nm.unwrap_or(f64::INFINITY);
    let power_max_nm = p
        .power_limit_w
        .map_or(f64::INFINITY, |pw| pw / omega_m_radps.abs());
    let torque_nm = p.clamp_torque_nm(torque_cmd_nm, omega_m_radps);
    let i_od_a = p.clamp_flux_current(i_od_cmd_a);
    let requested = operating_point(p, torque_nm, i_od_a, omega_m_radps);
    let fits_current = |op: &PmsmOperatingPoint| {
        p.current_limit_a
            .is_none_or(|i_max_a| op.current_magnitude_a() <= i_max_a)
    };
    let fits_voltage = |op: &PmsmOperatingPoint| {
        p.voltage_limit_v
            .is_none_or(|u_max_v| op.voltage_magnitude_v() <= u_max_v)
    };
    let hit = LimitsHit {
        torque: torque_cmd_nm.abs() > torque_max_nm,
        power: torque_cmd_nm.abs() > power_max_nm,
        current: !fits_current(&requested),
        voltage: !fits_voltage(&requested),
    };
    if !hit.current && !hit.voltage {
        return (requested, hit);
    }
    let fits = |op: &PmsmOperatingPoint| fits_current(op) && fits_voltage(op);
    let torque_scaled = |s: f64| operating_point(p, s * torque_nm, i_od_a, omega_m_radps);
    let no_torque = torque_scaled(0.0);
    let op = if fits(&no_torque) {
        torque_scaled(largest_fitting_scale(|s| fits(&torque_scaled(s))))
    } else if fits_current(&no_torque) {
        no_torque
    } else {
        let flux_scaled = |s: f64| operating_point(p, 0.0, s * i_od_a, omega_m_radps);
        let no_flux = flux_scaled(0.0);
        if fits_current(&no_flux) {
            flux_scaled(largest_fitting_scale(|s| fits_current(&flux_scaled(s))))
        } else {
            no_flux
        }
    };
    (op, hit)
}

/// The operating point `op` with its magnetising-current vector (I_od, I_oq) scaled by `s`, at
/// the same speed: I_od → s I_od and I_oq → s I_oq, so by (10c)–(10d) the torque becomes
/// p_n Ψ_eq(s I_od) s I_oq. This is how the drive is derated to the battery (a drive scaling its
/// current references): at s = 0 no current but the iron-loss current (10a) flows. Scaling the
/// torque alone would keep the controller's I_od, chosen for the full torque, and at small s
/// spend the pack's power on that flux current's copper loss.
///
/// Every current of (10a)–(10b) is affine in s, so P_cu and P_fe (11b)–(11c) are convex in s;
/// P_m = ω_m p_n I_oq s (Ψ_a + (L_d − L_q) s I_od) (11a) is convex in s too when motoring with
/// L_q ≥ L_d and I_od ≤ 0 (Table A1's motors, ρ > 1, under field weakening).
pub fn scaled_currents(p: &PmsmParams, op: &PmsmOperatingPoint, s: f64) -> PmsmOperatingPoint {
    let i_od_a = s * op.i_od_a;
    let torque_nm = p.pn() * p.psi_eq_wb(i_od_a) * s * op.i_oq_a;
    operating_point(p, torque_nm, i_od_a, op.omega_m_radps)
}

/// Morimoto's loss-minimising flux current (ref. \[25\]): the I_od in A that minimises P_cu + P_fe
/// of (11b)–(11c) at fixed torque T_m and speed ω_m, over the range where Ψ_eq ≥ 0.05 Ψ_a.
///
/// Why this is the global minimum: with c = T_m/p_n, σ = ω_e/R_c, I_oq = c/Ψ_eq (10c) and the
/// currents of (10a)–(10b), the cross terms of P_cu sum to 2 R_a σ I_oq (Ψ_a + L_d I_od − L_q
/// I_od) = 2 R_a σ c, a constant, so
///
/// P_cu + P_fe = R_a I_od² + (R_a + R_c) σ² (Ψ_a + L_d I_od)² + K c²/Ψ_eq² + 2 R_a σ c,
/// K = R_a (1 + σ² L_q²) + R_c σ² L_q².
///
/// Ψ_eq is affine in I_od (10d) and positive on the range, so each term is convex there (1/u² is
/// convex for u > 0) and the first strictly: the loss is strictly convex in I_od, with exactly
/// one minimiser on the range and no other local minimum. Its derivative is then strictly
/// increasing, and the minimiser is where it changes sign, or the range's edge if it does not.
/// Bracket: since I_od = I_d − I_cd, the loss is at least R_a R_c/(R_a + R_c) I_od², so no
/// |I_od| > √(P_loss(0) (1/R_a + 1/R_c)) beats I_od = 0. Newton's method on the derivative, kept
/// inside the bracket by bisection, converges to the sign change (to ~1e-14 relative), which the
/// former 128-cell scan with golden-section refinement found only to the loss's rounding
/// (~1e-8 relative in I_od, the same loss to 1e-12). At T = 0 this equals the paper's Step-2
/// result −γ/(2β); at ω = 0 it is the MTPA flux current (zero only if T = 0 or L_d = L_q). At
/// high speed and torque it can lie beyond −Ψ_a/L_d.
pub fn loss_minimising_flux_current(p: &PmsmParams, torque_nm: f64, omega_m_radps: f64) -> f64 {
    let op0 = operating_point(p, torque_nm, 0.0, omega_m_radps);
    let bound_a = ((op0.p_cu_w + op0.p_fe_w) * (1.0 / p.r_a_ohm + 1.0 / p.r_c_ohm)).sqrt();
    let (lo_ok, hi_ok) = p.flux_current_range_a();
    let (mut lo, mut hi) = ((-bound_a).max(lo_ok), bound_a.min(hi_ok));
    let c = torque_nm / p.pn();
    let sigma = p.pn() * omega_m_radps / p.r_c_ohm;
    let b_h = p.reluctance_h();
    let k = p.r_a_ohm * (1.0 + (sigma * p.l_q_h).powi(2)) + p.r_c_ohm * (sigma * p.l_q_h).powi(2);
    let iron = (p.r_a_ohm + p.r_c_ohm) * sigma * sigma * p.l_d_h;
    // Half the loss's first and second derivatives in I_od.
    let slope = |x: f64| {
        let inv_psi = 1.0 / p.psi_eq_wb(x);
        let q2 = k * c * c * inv_psi * inv_psi * inv_psi;
        (
            p.r_a_ohm * x + iron * (p.psi_a_wb + p.l_d_h * x) - q2 * b_h,
            p.r_a_ohm + iron * p.l_d_h + 3.0 * q2 * b_h * b_h * inv_psi,
        )
    };
    if lo >= hi || slope(lo).0 >= 0.0 {
        return lo;
    }
    if slope(hi).0 <= 0.0 {
        return hi;
    }
    // lo ≤ 0 ≤ hi: Ψ_eq(0) = Ψ_a is in range and the bound is ≥ 0.
    let mut x = 0.0;
    for _ in 0..FLUX_NEWTON_MAX_STEPS {
        let (d, dd) = slope(x);
        if d == 0.0 {
            return x;
        }
        if d > 0.0 {
            hi = x;
        } else {
            lo = x;
        }
        let step = d / dd;
        if step.abs() <= FLUX_NEWTON_TOL * x.abs().max(1.0) {
            return x;
        }
        let newton = x - step;
        x = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if x == lo || x == hi {
            return x;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Front motor of Table A1 (i = 1, 2).
    fn front() -> PmsmParams {
        PmsmParams {
            r_a_ohm: 0.142,
            r_c_ohm: 300.15,
            l_d_h: 0.0013,
            l_q_h: 0.0015,
            psi_a_wb: 0.126,
            pole_pairs: 12,
            j_m_kgm2: 0.060,
            torque_limit_nm: None,
            current_limit_a: None,
            power_limit_w: None,
            voltage_limit_v: None,
        }
    }

    /// Rear motor of Table A1 (i = 3).
    fn rear() -> PmsmParams {
        PmsmParams {
            r_a_ohm: 0.082,
            r_c_ohm: 300.13,
            l_d_h: 0.00062,
            l_q_h: 0.00068,
            psi_a_wb: 0.181,
            pole_pairs: 10,
            j_m_kgm2: 0.096,
            torque_limit_nm: None,
            current_limit_a: None,
            power_limit_w: None,
            voltage_limit_v: None,
        }
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-12)
    }

    /// Grid of (T, I_od, ω_m) including regeneration and reverse speed.
    fn grid() -> Vec<(f64, f64, f64)> {
        let mut g = Vec::new();
        for t in [-60.0, -20.0, -1.0, 0.0, 5.0, 20.0, 80.0] {
            for i_od in [-40.0, -10.0, 0.0, 5.0] {
                for w in [-50.0, 0.0, 10.0, 100.0, 400.0] {
                    g.push((t, i_od, w));
                }
            }
        }
        g
    }

    #[test]
    fn operating_point_matches_hand_evaluation_of_eqs_10_11() {
        for p in [front(), rear()] {
            let (t, i_od, w_m) = (20.0, -10.0, 100.0);
            let pn = f64::from(p.pole_pairs);
            let rho = p.l_q_h / p.l_d_h;
            let w_e = pn * w_m; // (10e)
            let psi_eq = p.psi_a_wb + (1.0 - rho) * p.l_d_h * i_od; // (10d)
            let i_oq = t / (pn * psi_eq); // (10c)
            let i_cd = -w_e * rho * p.l_d_h * i_oq / p.r_c_ohm; // (10a)
            let i_cq = w_e * (p.psi_a_wb + p.l_d_h * i_od) / p.r_c_ohm; // (10a)
            let (i_d, i_q) = (i_od + i_cd, i_oq + i_cq); // (10b)
            let p_m = w_m * t; // (11a)
            let p_cu = p.r_a_ohm * (i_d * i_d + i_q * i_q); // (11b)
            let p_fe = p.r_c_ohm * (i_cd * i_cd + i_cq * i_cq); // (11c)

            let op = operating_point(&p, t, i_od, w_m);
            let pairs = [
                (op.omega_e_radps, w_e),
                (op.i_od_a, i_od),
                (op.i_oq_a, i_oq),
                (op.i_cd_a, i_cd),
                (op.i_cq_a, i_cq),
                (op.i_d_a, i_d),
                (op.i_q_a, i_q),
                (op.p_m_w, p_m),
                (op.p_cu_w, p_cu),
                (op.p_fe_w, p_fe),
                (op.p_in_w, p_m + p_cu + p_fe),
            ];
            for (got, want) in pairs {
                assert!(close(got, want, 1e-12), "{got} vs {want}");
            }
        }
    }

    #[test]
    fn step_4_expressions_in_paper_variables() {
        // Rear motor through the belt: T_m = k T_a / G, ω_m = G v_x / r (Table A1: G_3, r).
        let p = rear();
        let (g, r, v_x, k, t_a, i_od) = (5.033, 0.27, 12.0, 0.4, 150.0, -15.0);
        let (pn, rho) = (f64::from(p.pole_pairs), p.l_q_h / p.l_d_h);
        let psi_eq = p.psi_a_wb + (1.0 - rho) * p.l_d_h * i_od;
        let i_d = i_od - v_x * rho * p.l_d_h / (r * p.r_c_ohm) * k * t_a / psi_eq;
        let i_q = k * t_a / (pn * g * psi_eq)
            + pn * g * v_x * (p.psi_a_wb + p.l_d_h * i_od) / (r * p.r_c_ohm);
        let op = operating_point(&p, k * t_a / g, i_od, g * v_x / r);
        assert!(close(op.i_d_a, i_d, 1e-12), "{} vs {i_d}", op.i_d_a);
        assert!(close(op.i_q_a, i_q, 1e-12), "{} vs {i_q}", op.i_q_a);
    }

    #[test]
    fn torque_recomputed_from_currents_equals_command() {
        for p in [front(), rear()] {
            for (t, i_od, w) in grid() {
                let op = operating_point(&p, t, i_od, w);
                let psi_eq = p.psi_a_wb + (1.0 - p.saliency()) * p.l_d_h * op.i_od_a;
                let t_back = f64::from(p.pole_pairs) * psi_eq * (op.i_q_a - op.i_cq_a);
                assert!(
                    (t_back - t).abs() <= 1e-12 * t.abs().max(1.0),
                    "{t_back} vs {t}"
                );
            }
        }
    }

    #[test]
    fn terminal_power_equals_output_plus_losses() {
        for p in [front(), rear()] {
            for (t, i_od, w) in grid() {
                let op = operating_point(&p, t, i_od, w);
                let ui = op.u_d_v * op.i_d_a + op.u_q_v * op.i_q_a;
                let sum = op.p_m_w + op.p_cu_w + op.p_fe_w;
                let scale = op.p_m_w.abs() + op.p_cu_w + op.p_fe_w;
                assert!((ui - sum).abs() <= 1e-12 * scale.max(1e-9), "{ui} vs {sum}");
                assert_eq!(op.p_in_w, sum);
            }
        }
    }

    #[test]
    fn regeneration_returns_power() {
        let op = operating_point(&front(), -20.0, 0.0, 100.0);
        assert!(op.p_m_w < 0.0 && op.p_in_w < 0.0 && op.p_in_w > op.p_m_w);
    }

    #[test]
    fn paper_claims_on_table_a1_parameters() {
        // "2 R_a / R_c is less than 0.1%": 0.284/300.15 = 0.0946 %, 0.164/300.13 = 0.0546 %.
        assert!(2.0 * front().r_a_ohm / front().r_c_ohm < 1e-3);
        assert!(2.0 * rear().r_a_ohm / rear().r_c_ohm < 1e-3);
        // Ψ_eq deviation at I_od = −40 A is (L_q − L_d)·40/Ψ_a. Rear: 0.06e-3·40/0.181 = 1.33 %,
        // as the paper says. Front: 0.2e-3·40/0.126 = 6.35 %, not the paper's 0.64 % (that would
        // need L_q − L_d = 0.02 mH, e.g. L_q = 1.32 mH instead of 1.5 mH).
        let deviation = |p: &PmsmParams| p.psi_eq_wb(-40.0) / p.psi_a_wb - 1.0;
        assert!(close(deviation(&front()), 0.0002 * 40.0 / 0.126, 1e-9));
        assert!((deviation(&front()) - 0.0635).abs() < 5e-5);
        assert!((deviation(&rear()) - 0.0133).abs() < 5e-5);
    }

    #[test]
    fn absurd_flux_command_is_clamped_to_five_percent_flux() {
        // Front: Ψ_eq = 0.126 − 0.0002 I_od, so Ψ_eq = 0.05 Ψ_a at I_od = 0.95·0.126/0.0002.
        let p = front();
        let op = operating_point(&p, 10.0, 1000.0, 50.0);
        assert!(close(op.i_od_a, 0.95 * 0.126 / 0.0002, 1e-12));
        assert!(close(op.i_oq_a, 10.0 / (12.0 * 0.05 * 0.126), 1e-9));
        // A machine with L_d > L_q hits the floor on the negative side.
        let q = PmsmParams {
            l_d_h: 0.002,
            l_q_h: 0.001,
            ..front()
        };
        let op = operating_point(&q, 10.0, -1e6, 50.0);
        assert!(close(op.i_od_a, -0.95 * 0.126 / 0.001, 1e-12));
        assert!(op.p_in_w.is_finite());
    }

    #[test]
    fn power_limit_caps_the_mechanical_power() {
        let p = PmsmParams {
            power_limit_w: Some(4000.0),
            ..front()
        };
        // 4 kW at 100 rad/s allows 40 N m; at rest the cap does not bind.
        let (op, hit) = limited_operating_point(&p, 60.0, 0.0, 100.0);
        assert!((op.torque_nm - 40.0).abs() < 1e-12);
        assert!((op.p_m_w - 4000.0).abs() < 1e-9);
        let only_power = LimitsHit {
            power: true,
            ..LimitsHit::default()
        };
        assert_eq!(hit, only_power);
        assert_eq!(
            limited_operating_point(&p, 30.0, 0.0, 100.0).1,
            LimitsHit::default()
        );
        assert_eq!(
            limited_operating_point(&p, -60.0, 0.0, -100.0).0.torque_nm,
            -40.0
        );
        assert_eq!(
            limited_operating_point(&p, 60.0, 0.0, 0.0).0.torque_nm,
            60.0
        );
        assert_eq!(
            limited_operating_point(&p, 30.0, 0.0, 100.0).0.torque_nm,
            30.0
        );
    }

    #[test]
    fn torque_limit_clamps_both_signs() {
        let p = PmsmParams {
            torque_limit_nm: Some(30.0),
            ..front()
        };
        assert_eq!(
            limited_operating_point(&p, 50.0, -5.0, 80.0).0.torque_nm,
            30.0
        );
        assert_eq!(
            limited_operating_point(&p, -50.0, -5.0, 80.0).0.torque_nm,
            -30.0
        );
        assert_eq!(
            limited_operating_point(&p, 12.0, -5.0, 80.0).0.torque_nm,
            12.0
        );
        assert!(limited_operating_point(&p, -50.0, -5.0, 80.0).1.torque);
        assert!(!limited_operating_point(&p, 12.0, -5.0, 80.0).1.torque);
        assert_eq!(
            limited_operating_point(&front(), 500.0, 0.0, 80.0)
                .0
                .torque_nm,
            500.0
        );
    }

    #[test]
    fn current_limit_reduces_torque_then_flux() {
        let p = PmsmParams {
            current_limit_a: Some(100.0),
            ..front()
        };
        for t_cmd in [200.0, -200.0] {
            let (op, hit) = limited_operating_point(&p, t_cmd, -10.0, 150.0);
            assert!(hit.current && !hit.voltage && !hit.torque && !hit.power);
            assert!(op.current_magnitude_a() <= 100.0);
            assert!(op.current_magnitude_a() > 100.0 - 1e-6);
            assert_eq!(op.i_od_a, -10.0);
            assert!(op.torque_nm.signum() == t_cmd.signum() && op.torque_nm.abs() < 200.0);
        }
        let (within, hit) = limited_operating_point(&p, 50.0, -10.0, 150.0);
        assert_eq!(within, operating_point(&p, 50.0, -10.0, 150.0));
        assert_eq!(hit, LimitsHit::default());

        let tight = PmsmParams {
            current_limit_a: Some(5.0),
            ..front()
        };
        let (op, _) = limited_operating_point(&tight, 40.0, -20.0, 100.0);
        assert_eq!(op.torque_nm, 0.0);
        assert!(op.i_od_a < 0.0 && op.i_od_a > -20.0);
        assert!(op.current_magnitude_a() <= 5.0 && op.current_magnitude_a() > 5.0 - 1e-6);
    }

    #[test]
    fn voltage_limit_reduces_torque_and_adds_no_field_weakening() {
        // Rear motor at ω_m = 40 rad/s: back-EMF ω_e Ψ_a = 400 · 0.181 = 72.4 V. Motoring
        // 400 N m needs about 109 V (U_d ≈ −60 V, U_q ≈ 90 V), so a 100 V inverter cuts it.
        let p = PmsmParams {
            voltage_limit_v: Some(100.0),
            ..rear()
        };
        let needed = operating_point(&p, 400.0, 0.0, 40.0);
        assert!(needed.voltage_magnitude_v() > 105.0);
        let (op, hit) = limited_operating_point(&p, 400.0, 0.0, 40.0);
        assert!(hit.voltage && !hit.current);
        assert!(op.voltage_magnitude_v() <= 100.0);
        assert!(op.voltage_magnitude_v() > 100.0 - 1e-6);
        assert!(op.torque_nm > 300.0 && op.torque_nm < 400.0);
        assert_eq!(op.i_od_a, 0.0);
        // Regenerating the same torque lowers U_q (≈ 81 V): within the limit, untouched.
        let (regen, hit) = limited_operating_point(&p, -400.0, 0.0, 40.0);
        assert!(!hit.voltage);
        assert_eq!(regen, operating_point(&p, -400.0, 0.0, 40.0));
        // At 118 km/h (ω_m = G v / r = 5.033 · 32.78 / 0.27 = 611 rad/s) the back-EMF alone is
        // 611 · 10 · 0.181 ≈ 1106 V against an 84–118 V pack: even the commanded field
        // weakening (I_od = −200 A: Ψ_a + L_d I_od = 0.057 Wb, 348 V) leaves T = 0 over the limit,
        // and the commanded I_od is kept.
        let w = 5.033 * (118.0 / 3.6) / 0.27;
        assert!((operating_point(&rear(), 0.0, 0.0, w).voltage_magnitude_v() - 1106.0).abs() < 5.0);
        let p = PmsmParams {
            voltage_limit_v: Some(118.0),
            ..rear()
        };
        let (op, hit) = limited_operating_point(&p, 50.0, -200.0, w);
        assert!(hit.voltage);
        assert_eq!((op.torque_nm, op.i_od_a), (0.0, -200.0));
        assert!(op.voltage_magnitude_v() > 300.0);
    }

    #[test]
    fn current_and_voltage_limits_together_meet_both() {
        let p = PmsmParams {
            voltage_limit_v: Some(100.0),
            current_limit_a: Some(150.0),
            ..rear()
        };
        for (t, w) in [(400.0, 40.0), (400.0, 5.0), (-400.0, 40.0), (100.0, 45.0)] {
            let (op, hit) = limited_operating_point(&p, t, -10.0, w);
            assert!(op.current_magnitude_a() <= 150.0, "{t} {w}");
            assert!(op.voltage_magnitude_v() <= 100.0, "{t} {w}");
            let needed = operating_point(&p, t, -10.0, w);
            assert_eq!(hit.current, needed.current_magnitude_a() > 150.0);
            assert_eq!(hit.voltage, needed.voltage_magnitude_v() > 100.0);
            if hit.current || hit.voltage {
                // One of the two binds at the boundary.
                let margin =
                    (150.0 - op.current_magnitude_a()).min(100.0 - op.voltage_magnitude_v());
                assert!(margin < 1e-6, "{t} {w}: {margin}");
            }
        }
    }

    #[test]
    fn scaled_currents_scale_the_magnetising_currents() {
        for p in [front(), rear()] {
            for (t, i_od, w) in grid() {
                let op = operating_point(&p, t, i_od, w);
                let full = scaled_currents(&p, &op, 1.0);
                assert!(close(full.torque_nm, t, 1e-12) && full.i_od_a == i_od);
                assert!(
                    close(full.p_in_w, op.p_in_w, 1e-9),
                    "{} vs {}",
                    full.p_in_w,
                    op.p_in_w
                );
                let half = scaled_currents(&p, &op, 0.5);
                assert_eq!(half.i_od_a, 0.5 * i_od);
                assert!(close(half.i_oq_a, 0.5 * op.i_oq_a, 1e-12));
                let none = scaled_currents(&p, &op, 0.0);
                assert_eq!(none, operating_point(&p, 0.0, 0.0, w));
            }
        }
    }

    #[test]
    fn motoring_input_power_is_convex_in_the_current_scale() {
        // The derating's bisection needs the fitting scales to be [0, s*]: second differences
        // of P_in(s) on a fine grid are ≥ 0 for Table A1's motors, motoring under field
        // weakening, up to far beyond their ratings.
        for p in [front(), rear()] {
            for t in [5.0, 60.0, 400.0, 1500.0] {
                for i_od in [0.0, -20.0, -150.0, -400.0] {
                    for w in [0.0, 90.0, 450.0] {
                        let op = operating_point(&p, t, i_od, w);
                        let p_in = |s: f64| scaled_currents(&p, &op, s).p_in_w;
                        for k in 1..100 {
                            let s = f64::from(k) / 100.0;
                            let d2 = p_in(s + 0.01) - 2.0 * p_in(s) + p_in(s - 0.01);
                            assert!(d2 >= -1e-9 * op.p_in_w.abs().max(1.0), "{t} {i_od} {w} {s}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn loss_minimiser_is_never_worse_than_a_brute_force_grid() {
        let loss = |p: &PmsmParams, t: f64, i_od: f64, w: f64| {
            let op = operating_point(p, t, i_od, w);
            op.p_cu_w + op.p_fe_w
        };
        // Best (loss, I_od) on n + 1 points of [c − h, c + h].
        let scan = |p: &PmsmParams, t: f64, w: f64, c: f64, h: f64, n: u32| {
            (0..=n)
                .map(|k| c - h + 2.0 * h * f64::from(k) / f64::from(n))
                .map(|x| (loss(p, t, x, w), x))
                .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a })
        };
        for p in [front(), rear()] {
            // Independent of the minimiser's bracket: ±4 Ψ_a/L_d (Ψ_eq stays > 0.05 Ψ_a there),
            // then a fine grid over ±2 coarse cells around the coarse optimum.
            let span = 4.0 * p.psi_a_wb / p.l_d_h;
            for t in [-40.0, 0.0, 3.0, 25.0, 90.0, 300.0] {
                for w in [0.0, 30.0, 150.0, 600.0, 2000.0, 5000.0] {
                    let best = loss_minimising_flux_current(&p, t, w);
                    let l_best = loss(&p, t, best, w);
                    let n = 20_000;
                    let (_, x_coarse) = scan(&p, t, w, 0.0, span, n);
                    let (l_grid, _) = scan(&p, t, w, x_coarse, 4.0 * span / f64::from(n), n);
                    assert!(
                        l_best <= l_grid * (1.0 + 1e-12),
                        "T {t} ω {w}: {l_best} > {l_grid}"
                    );
                    assert!(l_grid - l_best <= 1e-6 * l_grid, "T {t} ω {w}");
                }
            }
        }
    }

    /// Front and rear motors of the four-wheel in-wheel-motor preset (read from its file),
    /// torque- and power-limited, with the inverter's 113.14 V (V_dc/√2) as a voltage limit:
    /// beyond ~55 rad/s their back-EMF exceeds it.
    fn iwm() -> [PmsmParams; 2] {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../models/four_wheel_iwm_ev.toml");
        let params = crate::params::VehicleParams::load(&file, &[])
            .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        ["front", "rear"].map(|k| PmsmParams {
            voltage_limit_v: Some(113.14),
            ..params.motors[k].clone()
        })
    }

    /// The former minimiser, kept as the reference: a 128-cell scan of the loss over the same
    /// bracket, then 60 golden-section steps in the best cell's two neighbours.
    fn scan_minimiser(p: &PmsmParams, torque_nm: f64, omega_m_radps: f64) -> f64 {
        let loss_w = |i_od_a: f64| {
            let op = operating_point(p, torque_nm, i_od_a, omega_m_radps);
            op.p_cu_w + op.p_fe_w
        };
        let bound_a = (loss_w(0.0) * (1.0 / p.r_a_ohm + 1.0 / p.r_c_ohm)).sqrt();
        let (lo_ok, hi_ok) = p.flux_current_range_a();
        let (lo, hi) = ((-bound_a).max(lo_ok), bound_a.min(hi_ok));
        let cells = 128;
        let grid = |k: usize| lo + (hi - lo) / cells as f64 * k as f64;
        let (best, best_loss_w) = (0..=cells)
            .map(|k| (k, loss_w(grid(k))))
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
        let (mut a, mut b) = (grid(best.saturating_sub(1)), grid((best + 1).min(cells)));
        let inv_phi = (5f64.sqrt() - 1.0) / 2.0;
        let (mut x1, mut x2) = (b - inv_phi * (b - a), a + inv_phi * (b - a));
        let (mut f1, mut f2) = (loss_w(x1), loss_w(x2));
        for _ in 0..60 {
            if f1 <= f2 {
                (b, x2, f2) = (x2, x1, f1);
                x1 = b - inv_phi * (b - a);
                f1 = loss_w(x1);
            } else {
                (a, x1, f1) = (x1, x2, f2);
                x2 = a + inv_phi * (b - a);
                f2 = loss_w(x2);
            }
        }
        let x = 0.5 * (a + b);
        if loss_w(x) <= best_loss_w {
            x
        } else {
            grid(best)
        }
    }

    /// A motor with L_d > L_q and L_q < 0.05 L_d: at zero torque its unconstrained optimum
    /// −γ/(2β) tends to −Ψ_a/L_d at high speed (−62.4 A at 3000 rad/s), beyond the
    /// Ψ_eq ≥ 0.05 Ψ_a floor (−61.4 A).
    fn floor_bound() -> PmsmParams {
        PmsmParams {
            l_d_h: 0.002,
            l_q_h: 0.00005,
            ..front()
        }
    }

    #[test]
    fn loss_minimiser_stops_at_the_flux_floor_when_the_optimum_lies_beyond() {
        let p = floor_bound();
        let (lo, _) = p.flux_current_range_a();
        let got = loss_minimising_flux_current(&p, 0.0, 3000.0);
        assert_eq!(got, lo);
        assert!(close(p.psi_eq_wb(got), 0.05 * p.psi_a_wb, 1e-12));
        // With torque the 1/Ψ_eq² term of the loss keeps it off the floor.
        let got = loss_minimising_flux_current(&p, 50.0, 3000.0);
        assert!(got > lo, "{got} at the floor {lo}");
    }

    #[test]
    fn loss_is_the_convex_form_of_the_minimisers_doc_comment() {
        let [iwm_front, _] = iwm();
        for p in [front(), rear(), iwm_front, floor_bound()] {
            let pn = f64::from(p.pole_pairs);
            for (t, i_od, w) in grid() {
                let (c, sigma) = (t / pn, pn * w / p.r_c_ohm);
                let k = p.r_a_ohm * (1.0 + (sigma * p.l_q_h).powi(2))
                    + p.r_c_ohm * (sigma * p.l_q_h).powi(2);
                let psi_eq = p.psi_a_wb + (p.l_d_h - p.l_q_h) * i_od;
                let want = p.r_a_ohm * i_od * i_od
                    + (p.r_a_ohm + p.r_c_ohm) * (sigma * (p.psi_a_wb + p.l_d_h * i_od)).powi(2)
                    + k * c * c / (psi_eq * psi_eq)
                    + 2.0 * p.r_a_ohm * sigma * c;
                let op = operating_point(&p, t, i_od, w);
                assert!(
                    close(op.p_cu_w + op.p_fe_w, want, 1e-12),
                    "T {t} I_od {i_od} ω {w}"
                );
            }
        }
    }

    #[test]
    fn loss_minimiser_finds_the_scans_minimum() {
        let loss = |p: &PmsmParams, t: f64, i_od: f64, w: f64| {
            let op = operating_point(p, t, i_od, w);
            op.p_cu_w + op.p_fe_w
        };
        let mut torques = vec![0.0, 1e-9, 1e-3, 0.1, 1.0];
        torques.extend((1..=60).map(|k| 10.0 * f64::from(k)));
        let mut speeds = vec![0.0, 1e-6, 1e-3, 0.1, 1.0];
        speeds.extend((1..=50).map(|k| 2.0 * f64::from(k * k)));
        let [iwm_front, iwm_rear] = iwm();
        let (mut worst_loss, mut worst_x) = (0.0_f64, 0.0_f64);
        let motors = [
            front(),
            rear(),
            iwm_front,
            iwm_rear,
            floor_bound(),
            PmsmParams {
                l_q_h: front().l_d_h,
                ..front()
            },
        ];
        for p in motors {
            for &t in &torques {
                for &w in &speeds {
                    for (t, w) in [(t, w), (-t, w), (t, -w), (-t, -w)] {
                        // As the controllers call it: for the torque the drive delivers.
                        let t = p.clamp_torque_nm(t, w);
                        let (got, want) = (
                            loss_minimising_flux_current(&p, t, w),
                            scan_minimiser(&p, t, w),
                        );
                        let (l_got, l_want) = (loss(&p, t, got, w), loss(&p, t, want, w));
                        let rel = (l_got - l_want) / l_want.max(1e-300);
                        assert!(
                            rel.abs() <= 1e-12,
                            "T {t} ω {w}: {l_got} W at {got} A > {l_want} W at {want} A"
                        );
                        // The scan resolves I_od only to where the loss's rounding hides it.
                        let dx = (got - want).abs() / got.abs().max(1.0);
                        assert!(
                            dx <= 1e-5,
                            "T {t} ω {w}: {got} A against the scan's {want} A"
                        );
                        worst_loss = worst_loss.max(rel.abs());
                        worst_x = worst_x.max(dx);
                    }
                }
            }
        }
        eprintln!(
            "largest relative differences from the scan: loss {worst_loss:e}, I_od {worst_x:e}"
        );
    }

    #[test]
    fn loss_minimiser_at_zero_torque_is_the_paper_step_2_optimum() {
        // P^J of (26e): β I_od² + γ I_od + …, optimum −γ/(2β) with (26f), (26g); rear motor.
        let p = rear();
        let (g, r, v_x) = (5.033, 0.27, 15.0);
        let a = f64::from(p.pole_pairs) * g * v_x / (r * p.r_c_ohm);
        let beta = p.r_a_ohm + (p.r_a_ohm + p.r_c_ohm) * a * a * p.l_d_h * p.l_d_h;
        let gamma = 2.0 * (p.r_a_ohm + p.r_c_ohm) * a * a * p.psi_a_wb * p.l_d_h;
        let got = loss_minimising_flux_current(&p, 0.0, g * v_x / r);
        assert!(close(got, -gamma / (2.0 * beta), 1e-6), "{got}");
        assert!(got < 0.0);
        assert!(loss_minimising_flux_current(&front(), 0.0, 0.0).abs() < 1e-6);
    }

    #[test]
    fn loss_minimiser_at_standstill_is_mtpa() {
        // At ω = 0 there are no iron-loss currents, so the optimum is MTPA: for a current
        // magnitude I, I_d = (Ψ_a − √(Ψ_a² + 8 (L_q − L_d)² I²)) / (4 (L_q − L_d)).
        for p in [front(), rear()] {
            let dl = p.l_q_h - p.l_d_h;
            for i in [20.0, 80.0, 200.0] {
                let i_d =
                    (p.psi_a_wb - (p.psi_a_wb.powi(2) + 8.0 * dl * dl * i * i).sqrt()) / (4.0 * dl);
                let i_q = (i * i - i_d * i_d).sqrt();
                let t = f64::from(p.pole_pairs) * (p.psi_a_wb - dl * i_d) * i_q;
                let got = loss_minimising_flux_current(&p, t, 0.0);
                assert!((got - i_d).abs() < 1e-6 * i, "{got} vs {i_d}");
                assert!(got < 0.0);
            }
        }
    }

    #[test]
    fn validate_names_the_bad_field() {
        assert_eq!(front().validate(), Ok(()));
        let bad = PmsmParams {
            r_a_ohm: -0.1,
            ..front()
        };
        assert_eq!(
            bad.validate().map_err(|e| e.field),
            Err("r_a_ohm".to_string())
        );
        let bad = PmsmParams {
            pole_pairs: 0,
            ..front()
        };
        assert_eq!(
            bad.validate().map_err(|e| e.field),
            Err("pole_pairs".to_string())
        );
        let bad = PmsmParams {
            current_limit_a: Some(0.0),
            ..front()
        };
        assert_eq!(
            bad.validate().map_err(|e| e.field),
            Err("current_limit_a".to_string())
        );
        let bad = PmsmParams {
            voltage_limit_v: Some(-96.0),
            ..front()
        };
        assert_eq!(
            bad.validate().map_err(|e| e.field),
            Err("voltage_limit_v".to_string())
        );
        let bad = PmsmParams {
            l_q_h: f64::NAN,
            ..front()
        };
        assert_eq!(
            bad.validate().map_err(|e| e.field),
            Err("l_q_h".to_string())
        );
    }

    #[test]
    fn serde_reads_toml_and_rejects_unknown_fields() {
        let text = "r_a_ohm = 0.142\nr_c_ohm = 300.15\nl_d_h = 0.0013\nl_q_h = 0.0015\n\
                    psi_a_wb = 0.126\npole_pairs = 12\nj_m_kgm2 = 0.060\n";
        let p: PmsmParams = toml::from_str(text).unwrap();
        assert_eq!(p, front());
        assert!(toml::from_str::<PmsmParams>(&format!("{text}r_s_ohm = 1.0\n")).is_err());
        let limited: PmsmParams =
            toml::from_str(&format!("{text}torque_limit_nm = 30.0\n")).unwrap();
        assert_eq!(limited.torque_limit_nm, Some(30.0));
    }

    proptest::proptest! {
        /// The drive's power balance P_in = T ω + P_cu + P_fe (eqs. (10)–(11)) holds at any
        /// torque, flux current and speed, driving or regenerating.
        #[test]
        fn input_power_is_mechanical_power_plus_losses(
            torque in -300.0..300.0_f64,
            i_od in -100.0..20.0_f64,
            omega in -600.0..600.0_f64,
            rear_motor in proptest::bool::ANY,
        ) {
            let p = if rear_motor { rear() } else { front() };
            let op = operating_point(&p, torque, i_od, omega);
            let balance = op.torque_nm * op.omega_m_radps + op.p_cu_w + op.p_fe_w;
            proptest::prop_assert!(
                (op.p_in_w - balance).abs() <= 1e-9 * (1.0 + op.p_in_w.abs()),
                "{} vs {balance}", op.p_in_w
            );
            proptest::prop_assert!(op.p_cu_w >= 0.0 && op.p_fe_w >= 0.0);
        }
    }
}
