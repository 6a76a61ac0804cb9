//! Relaxation-length (transient) tyre: forces generated from relaxed slips, with combined slip,
//! low-speed damping, and the rolling-resistance moment.
//!
//! Why: with the slip ratio of eq. (6) fed straight into eq. (7), the wheel-spin dynamics near
//! v = 0 have the time constant J eps / (r^2 D_s Z) (about 5e-5 s for the paper's vehicle), far
//! below the 1 ms control period. Relaxing the slip through the contact-patch deflection
//! (Pacejka 2006, single-contact-point transient model) replaces that stiff mode by a tyre
//! spring of stiffness mu Z f'(0) / sigma, which the simulator can integrate at 1 ms.

use std::f64::consts::PI;

use crate::{MagicFormula, TyreCurves, TyreParams, slip_angle, slip_ratio};

/// Speed scale of the smooth sign tanh(r ω / 0.1 m/s) applied to rolling resistance, so that it
/// vanishes at rest instead of switching discontinuously (76 % of f_r Z r at 0.1 m/s).
const ROLLING_RESISTANCE_SMOOTHING_MPS: f64 = 0.1;

/// The rolling-resistance moment on a wheel of radius `radius_m` under load `fz_n`, rolling at
/// surface speed r ω = `wheel_surface_speed_mps`: M = −f_r Z r tanh(r ω / 0.1 m/s), N m, in
/// the wheel's rolling sense (negative brakes a wheel rolling forward).
///
/// Why a moment and not a force at the contact: the resistance comes from the normal force
/// acting ahead of the wheel centre (by f_r r). As a moment it slows the wheel, and the tyre's
/// slip then passes the resistance on to the vehicle, dissipating f_r Z r ω ≈ f_r Z v. A
/// force at the contact point would act on the wheel's spin too and hand the energy back.
pub fn rolling_resistance_moment_nm(
    params: &TyreParams,
    fz_n: f64,
    radius_m: f64,
    wheel_surface_speed_mps: f64,
) -> f64 {
    if fz_n.is_nan() || fz_n <= 0.0 {
        return 0.0;
    }
    -params.rolling_resistance_coefficient
        * fz_n
        * radius_m
        * (wheel_surface_speed_mps / ROLLING_RESISTANCE_SMOOTHING_MPS).tanh()
}

/// Combined normalised slip below which the pure-slip curves are used (avoids 0/0 in the split).
const TINY_COMBINED_SLIP: f64 = 1e-12;

/// Relaxation-length slip state of one tyre: the contact-patch deflections, m.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TransientSlip {
    /// Longitudinal deflection u_x, m; its steady state is sigma_x times the eq. (6) slip.
    pub deflection_x_m: f64,
    /// Lateral deflection u_y, m; its steady state is sigma_y times tan(slip angle).
    pub deflection_y_m: f64,
}

/// Kinematic inputs at the contact point for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactKinematics {
    /// r omega_w, with the nominal radius r, m/s.
    pub wheel_surface_speed_mps: f64,
    /// Contact-point velocity along the wheel heading, in the road plane, m/s.
    pub vx_mps: f64,
    /// Contact-point velocity along the wheel lateral axis (left positive), in the road plane,
    /// m/s.
    pub vy_mps: f64,
}

/// Result of one tyre evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TyreForces {
    /// Force along the wheel heading, N.
    pub fx_n: f64,
    /// Force along the wheel lateral axis (ISO: left positive), N.
    pub fy_n: f64,
    /// Eq. (6) slip of the current kinematics (the paper's lambda; for logging and the EMS).
    pub slip_ratio: f64,
    /// Kinematic slip angle of the current kinematics, rad.
    pub slip_angle_rad: f64,
    /// Relaxed slip ratio u_x / sigma_x, clamped to [-1, 1], that generated `fx_n`.
    pub transient_slip_ratio: f64,
    /// Relaxed slip angle atan(u_y / sigma_y), rad, that generated `fy_n`.
    pub transient_slip_angle_rad: f64,
    /// Aligning moment about the contact normal (z up), N m: the magic-formula tyre's M_z;
    /// 0 for the normalised curves, which have none.
    pub mz_nm: f64,
}

impl TransientSlip {
    /// Advances the deflections by `dt_s` with backward (implicit) Euler, then returns the forces
    /// for road friction `mu` and vertical load `fz_n`. `params` must pass
    /// [`TyreParams::validate`].
    ///
    /// - Deflections: du_x/dt = (r omega - v_x) - (max(|r omega|, |v_x|, eps) / sigma_x) u_x and
    ///   du_y/dt = v_y - (max(|v_x|, eps) / sigma_y) u_y. Their steady states are exactly the
    ///   eq. (6) slip (u_x / sigma_x) and the kinematic slip angle (atan(u_y / sigma_y)).
    ///   Backward Euler, u' = (u + dt s) / (1 + dt d / sigma), is unconditionally stable, and
    ///   dt = +inf gives the steady state. dt <= 0 or NaN leaves the state unchanged.
    /// - Forces from the relaxed slips: for the normalised curves, combined slip by the
    ///   similarity method (Pacejka 2006, simplified) on stiffness-normalised slips (detailed at
    ///   `combined_normalized_force`), which reduces exactly to pure slip when the other slip is
    ///   zero; for a magic-formula tyre, [`crate::MfCoefficients::forces`] at zero camber and
    ///   friction scale μ / μ_nominal, which also gives the aligning moment `mz_nm`.
    /// - Low-speed damping: F_x += c_low w (r omega - v_x), F_y -= c_low w v_y, with
    ///   w = (1 + cos(pi v / v_low)) / 2 for v = max(|v_x|, |r omega|) < v_low, else 0. Without
    ///   it a wheel at standstill is a lightly damped spring (Pacejka 2006 uses the same device).
    ///   It is not scaled by load. A caller integrating the wheel explicitly needs
    ///   dt < 2 J / (r^2 c_low).
    /// - The total is scaled back onto the friction ellipse with semi-axes mu Z peak_x and
    ///   mu Z peak_y when it lies outside, so |F_x| <= mu Z peak_x, |F_y| <= mu Z peak_y. The
    ///   combined slip force of the normalised curves always lies inside, so the cap acts only
    ///   when the damping terms push the total outside. For a magic-formula tyre the semi-axes
    ///   are its pure-slip peaks ([`crate::MfCoefficients::peak_forces_n`]); its combined-slip
    ///   force lies inside them except for small excursions of the shifts, which the cap clips.
    ///   The aligning moment is not capped.
    ///
    /// Rolling resistance is not a force here but a moment on the wheel
    /// ([`rolling_resistance_moment_nm`]).
    ///
    /// `fz_n <= 0` (or NaN) means the wheel is off the ground: zero forces, and the deflections
    /// reset to zero (the unloaded patch springs back). `mu <= 0` gives zero forces.
    pub fn step(
        &mut self,
        params: &TyreParams,
        mu: f64,
        fz_n: f64,
        kin: ContactKinematics,
        dt_s: f64,
    ) -> TyreForces {
        self.step_held(params, mu, fz_n, kin, dt_s, false)
    }

    /// As [`Self::step`], for a wheel whose friction brake holds it (`held`: it sticks to its
    /// carrier). The relaxation rates of a rolling tyre, max(|r ω|, |v_x|, ε)/σ, keep the floor ε
    /// so that the slip of a wheel rolling slowly stays defined; a patch under a wheel that does
    /// not turn is a plain spring (Pacejka 2006's standstill model), so for a held wheel the
    /// rates drop the floor: max(|r ω|, |v_x|)/σ_x and |v_x|/σ_y. Without that, the floor lets
    /// the deflection leak at rate ε/σ and a braked vehicle creeps down a grade. At speed the
    /// two are the same.
    pub fn step_held(
        &mut self,
        params: &TyreParams,
        mu: f64,
        fz_n: f64,
        kin: ContactKinematics,
        dt_s: f64,
        held: bool,
    ) -> TyreForces {
        let ContactKinematics {
            wheel_surface_speed_mps: rw,
            vx_mps: vx,
            vy_mps: vy,
        } = kin;
        let eps = params.epsilon_mps;
        let sigma_x = params.relaxation_length_x_m;
        let sigma_y = params.relaxation_length_y_m;
        let kinematic_slip_ratio = slip_ratio(rw, vx, eps);
        let kinematic_slip_angle = slip_angle(vx, vy, eps);

        if fz_n.is_nan() || fz_n <= 0.0 {
            *self = Self::default();
            return TyreForces {
                fx_n: 0.0,
                fy_n: 0.0,
                slip_ratio: kinematic_slip_ratio,
                slip_angle_rad: kinematic_slip_angle,
                transient_slip_ratio: 0.0,
                transient_slip_angle_rad: 0.0,
                mz_nm: 0.0,
            };
        }

        let dt = if dt_s > 0.0 { dt_s } else { 0.0 };
        let floor = if held && dt.is_finite() { 0.0 } else { eps };
        let rate_x = rw.abs().max(vx.abs()).max(floor) / sigma_x;
        let rate_y = vx.abs().max(floor) / sigma_y;
        self.deflection_x_m = backward_euler_relax(self.deflection_x_m, rw - vx, rate_x, dt);
        self.deflection_y_m = backward_euler_relax(self.deflection_y_m, vy, rate_y, dt);
        if held && rw.abs().max(vx.abs()) < eps {
            self.cap_to_static_friction(params, mu, fz_n);
        }
        let transient_slip_ratio = (self.deflection_x_m / sigma_x).clamp(-1.0, 1.0);
        let tan_transient_slip_angle = self.deflection_y_m / sigma_y;

        let damping_ns_per_m = params.low_speed_damping_ns_per_m
            * low_speed_weight(rw.abs().max(vx.abs()), params.low_speed_threshold_mps);
        // f64::max ignores NaN, so a NaN mu counts as no friction.
        let (fx_n, fy_n, mz_nm) = match &params.curves {
            TyreCurves::Normalised {
                longitudinal,
                lateral,
            } => {
                let mu_z = mu.max(0.0) * fz_n;
                if mu_z > 0.0 {
                    let (nx, ny) = combined_normalized_force(
                        longitudinal,
                        lateral,
                        transient_slip_ratio,
                        tan_transient_slip_angle,
                    );
                    let (fx, fy) = cap_to_friction_ellipse(
                        mu_z * nx + damping_ns_per_m * (rw - vx),
                        mu_z * ny - damping_ns_per_m * vy,
                        mu_z * longitudinal.peak_normalized_force(),
                        mu_z * lateral.peak_normalized_force(),
                    );
                    (fx, fy, 0.0)
                } else {
                    (0.0, 0.0, 0.0)
                }
            }
            TyreCurves::MagicFormula(mf) => {
                let mu_scale = mu.max(0.0) / mf.mu_nominal;
                if mu_scale > 0.0 {
                    let c = &mf.coefficients;
                    let travel_sign = vx / vx.abs().max(eps);
                    let f = c.forces(
                        transient_slip_ratio,
                        tan_transient_slip_angle.atan(),
                        0.0,
                        fz_n,
                        mu_scale,
                        travel_sign,
                    );
                    let (peak_x, peak_y) = c.peak_forces_n(fz_n, mu_scale);
                    let (fx, fy) = cap_to_friction_ellipse(
                        f.fx_n + damping_ns_per_m * (rw - vx),
                        f.fy_n - damping_ns_per_m * vy,
                        peak_x,
                        peak_y,
                    );
                    (fx, fy, f.mz_nm)
                } else {
                    (0.0, 0.0, 0.0)
                }
            }
        };

        TyreForces {
            fx_n,
            fy_n,
            slip_ratio: kinematic_slip_ratio,
            slip_angle_rad: kinematic_slip_angle,
            transient_slip_ratio,
            transient_slip_angle_rad: tan_transient_slip_angle.atan(),
            mz_nm,
        }
    }
}

impl TransientSlip {
    /// A held wheel at rest (|r ω| and |v_x| below ε): the patch is a spring up to its static
    /// friction, so each deflection is capped where its linear spring, slip stiffness over σ,
    /// reaches the peak force: |u_x| ≤ σ_x F_x,peak / K_x, |u_y| ≤ σ_y F_y,peak / C_α. A wheel
    /// locked in a slide ends it with the slide's slip state u_x ≈ −σ_x, which would otherwise
    /// go on pushing the stopped vehicle at the sliding force.
    fn cap_to_static_friction(&mut self, params: &TyreParams, mu: f64, fz_n: f64) {
        let (peak_x, peak_y) = match &params.curves {
            TyreCurves::Normalised {
                longitudinal,
                lateral,
            } => {
                let mu_z = mu.max(0.0) * fz_n.max(0.0);
                (
                    mu_z * longitudinal.peak_normalized_force(),
                    mu_z * lateral.peak_normalized_force(),
                )
            }
            TyreCurves::MagicFormula(mf) => {
                let mu_scale = mu.max(0.0) / mf.mu_nominal;
                if mu_scale > 0.0 {
                    mf.coefficients.peak_forces_n(fz_n, mu_scale)
                } else {
                    (0.0, 0.0)
                }
            }
        };
        let cap = |u: f64, sigma: f64, peak: f64, stiffness: f64| {
            if stiffness > 0.0 {
                let limit = sigma * peak / stiffness;
                u.clamp(-limit, limit)
            } else {
                u
            }
        };
        self.deflection_x_m = cap(
            self.deflection_x_m,
            params.relaxation_length_x_m,
            peak_x,
            params.slip_stiffness_n(fz_n, mu),
        );
        self.deflection_y_m = cap(
            self.deflection_y_m,
            params.relaxation_length_y_m,
            peak_y,
            params.cornering_stiffness_n_per_rad(fz_n, mu),
        );
    }

    /// Energy stored in the deflected contact patch at road friction `mu` and load `fz_n`, J:
    /// Φ = μZ σ_x ∫₀^{u_x/σ_x} f_x(s) ds + μZ σ_y ∫₀^{u_y/σ_y} f_y(atan t) dt, the potential
    /// of the pure-slip forces over the deflections (Simpson's rule, 64 intervals). The storage
    /// function of Proposition 1 needs it, since a relaxation-length tyre stores energy.
    /// For a magic-formula tyre the same integrals of its pure-slip F_x0(κ) and −F_y0(α)
    /// (μZ f is the force itself there); with the file's offsets (S_Hx, S_Vx, S_Hy, S_Vy) the
    /// force is not zero at zero deflection, so Φ can be slightly negative near it.
    pub fn stored_energy_j(&self, params: &TyreParams, mu: f64, fz_n: f64) -> f64 {
        let sx = (self.deflection_x_m / params.relaxation_length_x_m).clamp(-1.0, 1.0);
        let ty = self.deflection_y_m / params.relaxation_length_y_m;
        let (sigma_x, sigma_y) = (params.relaxation_length_x_m, params.relaxation_length_y_m);
        match &params.curves {
            TyreCurves::Normalised {
                longitudinal,
                lateral,
            } => {
                let mu_z = mu.max(0.0) * fz_n.max(0.0);
                let fx = |s: f64| longitudinal.normalized_force(s);
                let fy = |t: f64| lateral.normalized_force(t.atan());
                mu_z * (sigma_x * simpson(fx, sx) + sigma_y * simpson(fy, ty))
            }
            TyreCurves::MagicFormula(mf) => {
                let mu_scale = mu.max(0.0) / mf.mu_nominal;
                if mu_scale <= 0.0 || fz_n.is_nan() || fz_n <= 0.0 {
                    return 0.0;
                }
                let c = &mf.coefficients;
                // The restoring force along u_y is −F_y (F_y opposes the slip).
                let fx = |s: f64| c.pure_fx_n(s, fz_n, mu_scale);
                let fy = |t: f64| -c.pure_fy_n(t.atan(), fz_n, mu_scale);
                sigma_x * simpson(fx, sx) + sigma_y * simpson(fy, ty)
            }
        }
    }
}

/// ∫₀^x f by Simpson's rule with 64 intervals.
fn simpson(f: impl Fn(f64) -> f64, x: f64) -> f64 {
    const N: usize = 64;
    let h = x / N as f64;
    let inner: f64 = (1..N)
        .map(|i| f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    h / 3.0 * (f(0.0) + inner + f(x))
}

/// One backward-Euler step of du/dt = source - rate u: (u + dt source) / (1 + dt rate), and the
/// steady state source / rate for dt = +inf (rate > 0).
fn backward_euler_relax(u: f64, source: f64, rate: f64, dt: f64) -> f64 {
    if dt == f64::INFINITY {
        source / rate
    } else {
        (u + dt * source) / (1.0 + dt * rate)
    }
}

/// Fade-in weight of the low-speed damping: (1 + cos(pi v / v_low)) / 2 below v_low, else 0.
/// Equals 1 at rest and joins 0 with zero slope at v_low.
fn low_speed_weight(speed_mps: f64, threshold_mps: f64) -> f64 {
    if speed_mps < threshold_mps {
        0.5 * (1.0 + (PI * speed_mps / threshold_mps).cos())
    } else {
        0.0
    }
}

/// Combined-slip forces normalised by mu Z, (F_x, F_y) / (mu Z), from the slip ratio and the
/// tangent of the slip angle (similarity method, Pacejka 2006, simplified).
///
/// Each slip is normalised by its curve's slope/peak, s_x = lambda k_x / p_x and
/// s_y = tan(alpha) k_y / p_y, so that equal s means equal "fraction of the way to the peak" in
/// the linear range. With s = hypot(s_x, s_y), each pure curve is evaluated at the slip that
/// gives s on its own, and the result is split by direction:
/// F_x = f_x(s p_x / k_x) s_x / s, F_y = -f_y(atan(s p_y / k_y)) s_y / s.
/// With s_y = 0 this is exactly f_x(lambda) (f odd), with s_x = 0 exactly -f_y(alpha). Since
/// |f| <= p, the result lies in the ellipse (F_x / p_x)^2 + (F_y / p_y)^2 <= 1, hence its
/// magnitude never exceeds max(p_x, p_y).
fn combined_normalized_force(
    longitudinal: &MagicFormula,
    lateral: &MagicFormula,
    slip_ratio: f64,
    tan_slip_angle: f64,
) -> (f64, f64) {
    let (slope_x, peak_x) = (
        longitudinal.slope_at_zero(),
        longitudinal.peak_normalized_force(),
    );
    let (slope_y, peak_y) = (lateral.slope_at_zero(), lateral.peak_normalized_force());
    let s_x = slip_ratio * slope_x / peak_x;
    let s_y = tan_slip_angle * slope_y / peak_y;
    let s = s_x.hypot(s_y);
    if s < TINY_COMBINED_SLIP {
        return (
            longitudinal.normalized_force(slip_ratio),
            -lateral.normalized_force(tan_slip_angle.atan()),
        );
    }
    (
        longitudinal.normalized_force(s * peak_x / slope_x) * s_x / s,
        -lateral.normalized_force((s * peak_y / slope_y).atan()) * s_y / s,
    )
}

/// Scales (fx, fy) radially onto the ellipse with semi-axes (limit_x, limit_y) if it lies
/// outside; leaves it unchanged otherwise. Limits must be > 0.
fn cap_to_friction_ellipse(fx_n: f64, fy_n: f64, limit_x_n: f64, limit_y_n: f64) -> (f64, f64) {
    let q = (fx_n / limit_x_n).hypot(fy_n / limit_y_n);
    if q > 1.0 {
        (fx_n / q, fy_n / q)
    } else {
        (fx_n, fy_n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MU: f64 = 0.8;
    const FZ_N: f64 = 3000.0;
    const DT_S: f64 = 1e-3;

    fn pacejka(s: f64) -> f64 {
        // As printed: sin(C atan(B s - E (B s - atan(B s)))), B = 10, C = 1.9, E = 0.97.
        (1.9 * (10.0 * s - 0.97 * (10.0 * s - (10.0 * s).atan())).atan()).sin()
    }

    fn paper_eq7(s: f64) -> f64 {
        // As printed: B atan(C s - D (C s - atan(C s))), B = 0.6, C = 20, D = 0.5.
        0.6 * (20.0 * s - 0.5 * (20.0 * s - (20.0 * s).atan())).atan()
    }

    const LONG: MagicFormula = MagicFormula::Pacejka {
        b: 10.0,
        c: 1.9,
        e: 0.97,
    };
    const LAT: MagicFormula = MagicFormula::PaperEq7 {
        b: 0.6,
        c: 20.0,
        d: 0.5,
    };

    fn params() -> TyreParams {
        TyreParams::new(LONG, LAT)
    }

    fn kin(wheel_surface_speed_mps: f64, vx_mps: f64, vy_mps: f64) -> ContactKinematics {
        ContactKinematics {
            wheel_surface_speed_mps,
            vx_mps,
            vy_mps,
        }
    }

    fn settle(p: &TyreParams, k: ContactKinematics, steps: usize) -> TyreForces {
        let mut state = TransientSlip::default();
        let mut forces = state.step(p, MU, FZ_N, k, DT_S);
        for _ in 1..steps {
            forces = state.step(p, MU, FZ_N, k, DT_S);
        }
        forces
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + b.abs())
    }

    #[test]
    fn converges_to_eq6_slip_and_pure_force() {
        let p = params();
        // Driving: lambda = (10.5 - 10) / 10.5.
        let f = settle(&p, kin(10.5, 10.0, 0.0), 3000);
        let lambda = 0.5 / 10.5;
        assert!(close(f.slip_ratio, lambda, 1e-14));
        assert!(close(f.transient_slip_ratio, lambda, 1e-10));
        assert!(close(f.fx_n, MU * FZ_N * pacejka(lambda), 1e-9), "{f:?}");
        assert_eq!(f.fy_n, 0.0);
        // Braking: lambda = (8 - 10) / 10.
        let f = settle(&p, kin(8.0, 10.0, 0.0), 3000);
        assert!(close(f.transient_slip_ratio, -0.2, 1e-10));
        assert!(close(f.fx_n, MU * FZ_N * pacejka(-0.2), 1e-9), "{f:?}");
        // Cornering: alpha = atan(0.5 / 10), force opposes the lateral slip velocity.
        let f = settle(&p, kin(10.0, 10.0, 0.5), 3000);
        let alpha = 0.05_f64.atan();
        assert!(close(f.transient_slip_angle_rad, alpha, 1e-10));
        assert!(close(f.fy_n, -MU * FZ_N * paper_eq7(alpha), 1e-9), "{f:?}");
        assert!(f.fy_n < 0.0 && f.fx_n.abs() < 1e-9);
    }

    #[test]
    fn transient_builds_up_over_relaxation_length() {
        // At v = 10 m/s the relaxation time is sigma_x / v = 25 ms: after one 1 ms step the slip
        // is (backward Euler) dt s / (sigma (1 + dt v / sigma)) = 0.001*0.5/(0.25*1.04).
        let p = params();
        let mut state = TransientSlip::default();
        let f = state.step(&p, MU, FZ_N, kin(10.5, 10.0, 0.0), DT_S);
        let expected = 0.001 * 0.5 / (0.25 * (1.0 + 0.001 * 10.5 / 0.25));
        assert!(close(f.transient_slip_ratio, expected, 1e-12));
        assert!(f.fx_n > 0.0 && f.fx_n < MU * FZ_N * pacejka(0.5 / 10.5));
    }

    #[test]
    fn huge_step_equals_steady_state() {
        let p = params();
        let k = kin(9.0, 10.0, -0.7);
        let settled = settle(&p, k, 5000);
        for dt in [1e9, f64::INFINITY] {
            let mut state = TransientSlip {
                deflection_x_m: 0.3,
                deflection_y_m: -0.2,
            };
            let f = state.step(&p, MU, FZ_N, k, dt);
            assert!(close(f.fx_n, settled.fx_n, 1e-8), "{dt} {f:?} {settled:?}");
            assert!(close(f.fy_n, settled.fy_n, 1e-8), "{dt} {f:?} {settled:?}");
            assert!(close(state.deflection_x_m, 0.25 * (-1.0 / 10.0), 1e-8));
            assert!(close(state.deflection_y_m, 0.35 * (-0.7 / 10.0), 1e-8));
        }
    }

    #[test]
    fn combined_reduces_to_pure_slip() {
        for lambda in [-1.0, -0.3, -0.05, 1e-13, 0.02, 0.15, 0.6] {
            let (fx, fy) = combined_normalized_force(&LONG, &LAT, lambda, 0.0);
            assert!(close(fx, pacejka(lambda), 1e-12), "{lambda}");
            assert_eq!(fy, 0.0);
        }
        for alpha in [-1.2_f64, -0.1, 0.01, 0.3, 1.0] {
            let (fx, fy) = combined_normalized_force(&LONG, &LAT, 0.0, alpha.tan());
            assert_eq!(fx, 0.0);
            assert!(close(fy, -paper_eq7(alpha), 1e-12), "{alpha}");
        }
    }

    #[test]
    fn combined_stays_within_friction_limit() {
        let limit = LONG
            .peak_normalized_force()
            .max(LAT.peak_normalized_force());
        for i in -20..=20 {
            for j in -20..=20 {
                let lambda = f64::from(i) / 20.0;
                let alpha = f64::from(j) / 20.0 * 1.5;
                let (fx, fy) = combined_normalized_force(&LONG, &LAT, lambda, alpha.tan());
                assert!(fx.hypot(fy) <= limit * (1.0 + 1e-12), "{lambda} {alpha}");
                // Force opposes the slip direction componentwise.
                assert!(fx * lambda >= 0.0 && fy * alpha <= 0.0);
            }
        }
        // Adding lateral slip reduces the longitudinal force.
        let (pure, _) = combined_normalized_force(&LONG, &LAT, 0.1, 0.0);
        let (mixed, _) = combined_normalized_force(&LONG, &LAT, 0.1, 0.1);
        assert!(mixed < pure);
    }

    #[test]
    fn low_speed_damping_hand_values_and_cap() {
        let p = params();
        // dt = 0 keeps zero deflections, so only the damping acts.
        // r omega = 0.5, v_low = 1: w = (1 + cos(pi/2)) / 2 = 0.5, F_x = 800 * 0.5 * 0.5.
        let f = TransientSlip::default().step(&p, MU, FZ_N, kin(0.5, 0.0, 0.0), 0.0);
        assert!(close(f.fx_n, 200.0, 1e-12), "{f:?}");
        // At rest w = 1: F_y = -800 * 0.2.
        let f = TransientSlip::default().step(&p, MU, FZ_N, kin(0.0, 0.0, 0.2), 0.0);
        assert!(close(f.fy_n, -160.0, 1e-12), "{f:?}");
        // Above v_low: no damping.
        let f = TransientSlip::default().step(&p, MU, FZ_N, kin(1.2, 1.0, 0.2), 0.0);
        assert_eq!((f.fx_n, f.fy_n), (0.0, 0.0));
        // A huge damping is capped at the friction ellipse.
        let mut strong = params();
        strong.low_speed_damping_ns_per_m = 1e7;
        let f = TransientSlip::default().step(&strong, MU, FZ_N, kin(0.5, 0.0, 0.0), 0.0);
        assert!(close(f.fx_n, MU * FZ_N, 1e-12), "{f:?}");
        let f = TransientSlip::default().step(&strong, MU, FZ_N, kin(0.5, 0.0, 0.5), 0.0);
        let ex = f.fx_n / (MU * FZ_N);
        let ey = f.fy_n / (MU * FZ_N * LAT.peak_normalized_force());
        assert!(close(ex.hypot(ey), 1.0, 1e-12), "{f:?}");
    }

    #[test]
    fn rolling_resistance_is_a_moment_against_the_rolling() {
        let mut p = params();
        p.rolling_resistance_coefficient = 0.015;
        // 0.015 · 3000 N · 0.3 m against a wheel rolling forward at 10 m/s.
        let m = rolling_resistance_moment_nm(&p, FZ_N, 0.3, 10.0);
        assert!(close(m, -13.5 * 100.0_f64.tanh(), 1e-12), "{m}");
        assert!(rolling_resistance_moment_nm(&p, FZ_N, 0.3, -10.0) > 13.4);
        assert_eq!(rolling_resistance_moment_nm(&p, FZ_N, 0.3, 0.0), 0.0);
        assert_eq!(rolling_resistance_moment_nm(&p, 0.0, 0.3, 10.0), 0.0);
        // The tyre force itself has no rolling-resistance term: free rolling gives none.
        let f = TransientSlip::default().step(&p, MU, FZ_N, kin(10.0, 10.0, 0.0), f64::INFINITY);
        assert_eq!(f.fx_n, 0.0);
    }

    #[test]
    fn unloaded_or_frictionless_gives_no_force() {
        let p = params();
        let mut state = TransientSlip {
            deflection_x_m: 0.01,
            deflection_y_m: -0.02,
        };
        for fz in [0.0, -100.0, f64::NAN] {
            let f = state.step(&p, MU, fz, kin(12.0, 10.0, 1.0), DT_S);
            assert_eq!((f.fx_n, f.fy_n), (0.0, 0.0));
            assert_eq!(state, TransientSlip::default());
            assert!(close(f.slip_ratio, 2.0 / 12.0, 1e-14));
        }
        for mu in [0.0, -0.5, f64::NAN] {
            let f = state.step(&p, mu, FZ_N, kin(12.0, 10.0, 1.0), DT_S);
            assert_eq!((f.fx_n, f.fy_n), (0.0, 0.0));
        }
    }

    /// Wheel of the test vehicle spun up to r omega = 0.5 m/s with the body held at rest.
    fn spin_down(p: &TyreParams) -> (f64, f64) {
        let (inertia_kg_m2, radius_m, fz_n, mu) = (0.745, 0.27, 1200.0, 0.8);
        let mut omega_rad_s = 0.5 / radius_m;
        let mut state = TransientSlip::default();
        let mut max_surface_speed_mps: f64 = 0.0;
        for _ in 0..2000 {
            let f = state.step(p, mu, fz_n, kin(radius_m * omega_rad_s, 0.0, 0.0), DT_S);
            omega_rad_s += DT_S * (-radius_m * f.fx_n) / inertia_kg_m2;
            max_surface_speed_mps = max_surface_speed_mps.max((radius_m * omega_rad_s).abs());
        }
        ((radius_m * omega_rad_s).abs(), max_surface_speed_mps)
    }

    #[test]
    fn standstill_spin_decays_with_low_speed_damping() {
        let (final_mps, max_mps) = spin_down(&params());
        assert!(final_mps.is_finite() && final_mps < 1e-3, "{final_mps}");
        assert!(max_mps <= 0.5, "{max_mps}");
        // Without the damping the tyre spring barely decays in 2 s (rate eps / (2 sigma_x)).
        let mut undamped = params();
        undamped.low_speed_damping_ns_per_m = 0.0;
        let (_, max_mps) = spin_down(&undamped);
        assert!(max_mps > 0.1, "{max_mps}");
    }

    proptest::proptest! {
        /// Steady-state forces are odd in the kinematics (a mirrored contact gives mirrored
        /// forces) and never leave the friction ellipse, for any slip.
        #[test]
        fn steady_forces_are_odd_and_bounded_by_mu_z(
            rw in -40.0..40.0_f64,
            vx in -40.0..40.0_f64,
            vy in -10.0..10.0_f64,
            mu in 0.0..1.5_f64,
            fz in 1.0..5000.0_f64,
        ) {
            let p = params();
            let f = TransientSlip::default().step(&p, mu, fz, kin(rw, vx, vy), f64::INFINITY);
            let m = TransientSlip::default().step(&p, mu, fz, kin(-rw, -vx, -vy), f64::INFINITY);
            proptest::prop_assert!((f.fx_n + m.fx_n).abs() <= 1e-9 * (1.0 + f.fx_n.abs()));
            proptest::prop_assert!((f.fy_n + m.fy_n).abs() <= 1e-9 * (1.0 + f.fy_n.abs()));
            let (px, py) = (LONG.peak_normalized_force(), LAT.peak_normalized_force());
            let e = (f.fx_n / (mu * fz * px)).hypot(f.fy_n / (mu * fz * py));
            proptest::prop_assert!(mu == 0.0 || e <= 1.0 + 1e-12, "ellipse {e}");
            proptest::prop_assert!(f.fx_n.abs() <= mu * fz * px * (1.0 + 1e-12));
        }
    }
}

/// The normalised Pacejka tyre of the presets' `road` tyre (B 10, C 1.9 and 1.3, E 0.97), for
/// the tests.
#[cfg(test)]
fn pacejka_road_tyre() -> TyreParams {
    let curve = |c| MagicFormula::Pacejka {
        b: 10.0,
        c,
        e: 0.97,
    };
    TyreParams::new(curve(1.9), curve(1.3))
}

#[cfg(test)]
mod stored_energy_tests {
    use super::*;

    #[test]
    fn stored_energy_is_the_spring_energy_in_the_linear_range() {
        let p = pacejka_road_tyre();
        let (mu, z) = (0.8, 1000.0);
        let u = TransientSlip {
            deflection_x_m: 1e-4,
            deflection_y_m: 0.0,
        };
        // F ≈ μZ B C u/σ is a spring of stiffness μZ B C / σ: Φ = ½ k u².
        let k = mu * z * 19.0 / p.relaxation_length_x_m;
        let expected = 0.5 * k * 1e-8;
        assert!((u.stored_energy_j(&p, mu, z) / expected - 1.0).abs() < 1e-3);
        // Non-negative and even in the deflection.
        let v = TransientSlip {
            deflection_x_m: -0.1,
            deflection_y_m: 0.05,
        };
        let w = TransientSlip {
            deflection_x_m: 0.1,
            deflection_y_m: -0.05,
        };
        assert!(v.stored_energy_j(&p, mu, z) > 0.0);
        assert!((v.stored_energy_j(&p, mu, z) - w.stored_energy_j(&p, mu, z)).abs() < 1e-9);
    }
}

#[cfg(test)]
mod magic_formula_tests {
    use super::*;
    use crate::{MfCoefficients, MfTyre};

    fn mf_params(mu_nominal: f64) -> TyreParams {
        let text = include_str!("../../../models/tyres/chrono_mf_185_80R14.tir");
        let (coefficients, _) = MfCoefficients::from_tir(text).unwrap_or_else(|e| panic!("{e}"));
        TyreParams::with_curves(TyreCurves::MagicFormula(Box::new(MfTyre {
            source: None,
            coefficients,
            mu_nominal,
        })))
    }

    fn coefficients(p: &TyreParams) -> &MfCoefficients {
        match &p.curves {
            TyreCurves::MagicFormula(mf) => &mf.coefficients,
            TyreCurves::Normalised { .. } => panic!("not a magic-formula tyre"),
        }
    }

    #[test]
    fn steady_state_is_the_magic_formula_at_the_kinematic_slips() {
        let p = mf_params(1.0);
        let (mu, fz) = (0.8, 3000.0);
        let kin = ContactKinematics {
            wheel_surface_speed_mps: 10.5,
            vx_mps: 10.0,
            vy_mps: 0.3,
        };
        let f = TransientSlip::default().step(&p, mu, fz, kin, f64::INFINITY);
        let kappa = 0.5 / 10.5;
        let alpha = 0.03_f64.atan();
        let want = coefficients(&p).forces(kappa, alpha, 0.0, fz, mu, 1.0);
        assert!(
            (f.fx_n - want.fx_n).abs() < 1e-9 * want.fx_n.abs(),
            "{f:?} {want:?}"
        );
        assert!(
            (f.fy_n - want.fy_n).abs() < 1e-9 * want.fy_n.abs(),
            "{f:?} {want:?}"
        );
        assert!(
            (f.mz_nm - want.mz_nm).abs() < 1e-9 * want.mz_nm.abs(),
            "{f:?} {want:?}"
        );
        // Moving left, pushed right, turned left.
        assert!(f.fy_n < 0.0 && f.mz_nm > 0.0);
        // mu_nominal: a road of friction 0.8 against a file measured at 0.8 is the file itself.
        let q = mf_params(0.8);
        let g = TransientSlip::default().step(&q, 0.8, fz, kin, f64::INFINITY);
        let file = coefficients(&q).forces(kappa, alpha, 0.0, fz, 1.0, 1.0);
        assert!((g.fy_n - file.fy_n).abs() < 1e-9 * file.fy_n.abs());
    }

    #[test]
    fn stiffnesses_do_not_depend_on_road_friction() {
        let p = mf_params(1.0);
        let c = p.cornering_stiffness_n_per_rad(2000.0, 0.9);
        assert_eq!(c, p.cornering_stiffness_n_per_rad(2000.0, 0.2));
        assert_eq!(c, coefficients(&p).cornering_stiffness_n_per_rad(2000.0));
        let k = p.slip_stiffness_n(2000.0, 0.3);
        assert!((p.driving_stiffness(2000.0, 0.3) * 2000.0 - k).abs() < 1e-9 * k);
        // The normalised curves: μ Z B C.
        let n = pacejka_road_tyre();
        assert!((n.cornering_stiffness_n_per_rad(1000.0, 0.8) - 0.8 * 1000.0 * 13.0).abs() < 1e-9);
        assert!((n.slip_stiffness_n(1000.0, 0.8) - 0.8 * 1000.0 * 19.0).abs() < 1e-9);
        assert_eq!(n.driving_stiffness(1000.0, 0.8), 0.8 * 19.0);
    }

    #[test]
    fn stored_energy_is_the_spring_energy_in_the_linear_range() {
        let mut p = mf_params(1.0);
        if let TyreCurves::MagicFormula(mf) = &mut p.curves {
            mf.coefficients.symmetrise();
            // No longitudinal offsets either, so the force is zero at zero deflection.
            let l = &mut mf.coefficients.longitudinal;
            (l.phx1, l.phx2, l.pvx1, l.pvx2) = (0.0, 0.0, 0.0, 0.0);
        }
        let (mu, fz) = (1.0, 3000.0);
        let u = TransientSlip {
            deflection_x_m: 0.0,
            deflection_y_m: 1e-5,
        };
        // F_y ≈ −C u/σ_y: a spring of stiffness C/σ_y, Φ = ½ (C/σ_y) u².
        let k = p.cornering_stiffness_n_per_rad(fz, mu) / p.relaxation_length_y_m;
        let expected = 0.5 * k * 1e-10;
        assert!((u.stored_energy_j(&p, mu, fz) / expected - 1.0).abs() < 1e-3);
        let v = TransientSlip {
            deflection_x_m: 1e-5,
            deflection_y_m: 0.0,
        };
        let k = p.slip_stiffness_n(fz, mu) / p.relaxation_length_x_m;
        assert!((v.stored_energy_j(&p, mu, fz) / (0.5 * k * 1e-10) - 1.0).abs() < 1e-3);
        assert_eq!(v.stored_energy_j(&p, mu, 0.0), 0.0);
    }

    #[test]
    fn low_speed_and_unloaded_behave_as_the_normalised_tyre() {
        let p = mf_params(1.0);
        let kin = ContactKinematics {
            wheel_surface_speed_mps: 0.0,
            vx_mps: 0.0,
            vy_mps: 0.2,
        };
        // dt = 0: zero deflection, only the damping (800 N s/m at rest) and the file's offsets.
        let f = TransientSlip::default().step(&p, 0.8, 3000.0, kin, 0.0);
        let offset = coefficients(&p).forces(0.0, 0.0, 0.0, 3000.0, 0.8, 0.0);
        assert!((f.fy_n - (offset.fy_n - 160.0)).abs() < 1e-9, "{f:?}");
        let mut state = TransientSlip {
            deflection_x_m: 0.01,
            deflection_y_m: 0.01,
        };
        let f = state.step(&p, 0.8, 0.0, kin, 1e-3);
        assert_eq!((f.fx_n, f.fy_n, f.mz_nm), (0.0, 0.0, 0.0));
        assert_eq!(state, TransientSlip::default());
        let f = state.step(&p, 0.0, 3000.0, kin, 1e-3);
        assert_eq!((f.fx_n, f.fy_n, f.mz_nm), (0.0, 0.0, 0.0));
    }
}
