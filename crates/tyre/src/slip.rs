//! Slip definitions: slip ratio (eq. (6)), slip angle and driving stiffness (eq. (8)).

use crate::MagicFormula;

/// Slip ratio of eq. (6), written for both signs of travel:
/// (r omega - v_x) / max(|r omega|, |v_x|, eps), clamped to [-1, 1].
///
/// In forward driving and braking (r omega, v_x >= 0) this is exactly eq. (6): the denominator is
/// r omega when driving and v_x when braking, and |lambda| <= 1 holds without the clamp. The
/// absolute values make reversing symmetric. Only when wheel and body move in opposite
/// directions can the raw ratio reach +-2; it is clamped to full slip +-1 there.
/// `epsilon_mps` (> 0) prevents the division by zero at standstill, where the result is 0.
pub fn slip_ratio(wheel_surface_speed_mps: f64, vx_mps: f64, epsilon_mps: f64) -> f64 {
    let denominator = wheel_surface_speed_mps
        .abs()
        .max(vx_mps.abs())
        .max(epsilon_mps);
    if denominator > 0.0 {
        ((wheel_surface_speed_mps - vx_mps) / denominator).clamp(-1.0, 1.0)
    } else {
        // Both speeds and eps are zero: no slip.
        0.0
    }
}

/// Slip angle alpha = atan(v_y / max(|v_x|, eps)) of the contact point, in rad.
///
/// alpha has the sign of the lateral slip velocity v_y (ISO 8855 axes, y to the left), and the
/// lateral force opposes it: F_y = -mu Z f_y(alpha), so a contact point moving left is pushed
/// right. (Pacejka's ISO slip angle is defined with the opposite sign and a positive cornering
/// stiffness; the resulting force is the same.) |v_x| makes reversing symmetric.
pub fn slip_angle(vx_mps: f64, vy_mps: f64, epsilon_mps: f64) -> f64 {
    let denominator = vx_mps.abs().max(epsilon_mps);
    if denominator > 0.0 {
        (vy_mps / denominator).atan()
    } else {
        0.0
    }
}

/// Driving stiffness D_s of eq. (8), in N per N of load per unit slip: near zero slip
/// F = mu Z f(lambda) ~ mu Z f'(0) lambda = D_s Z lambda, so D_s = mu * slope_at_zero.
pub fn driving_stiffness(formula: &MagicFormula, mu: f64) -> f64 {
    mu * formula.slope_at_zero()
}

#[cfg(test)]
mod tests {
    use super::*;

    const EPS: f64 = 0.1;

    #[test]
    fn slip_ratio_driving_braking_rest() {
        // Driving: r omega > v > 0, denominator r omega.
        assert!((slip_ratio(12.0, 10.0, EPS) - 2.0 / 12.0).abs() < 1e-15);
        // Braking: r omega < v, denominator v.
        assert!((slip_ratio(8.0, 10.0, EPS) - (-2.0 / 10.0)).abs() < 1e-15);
        // Locked wheel and pure spin.
        assert_eq!(slip_ratio(0.0, 10.0, EPS), -1.0);
        assert_eq!(slip_ratio(3.0, 0.0, EPS), 1.0);
        // Rest, and creeping below eps.
        assert_eq!(slip_ratio(0.0, 0.0, EPS), 0.0);
        assert!((slip_ratio(0.05, 0.02, EPS) - 0.03 / EPS).abs() < 1e-15);
        // Reversing mirrors forward driving.
        assert!((slip_ratio(-12.0, -10.0, EPS) + 2.0 / 12.0).abs() < 1e-15);
        // eps = 0 at rest is still well defined.
        assert_eq!(slip_ratio(0.0, 0.0, 0.0), 0.0);
    }

    #[test]
    fn slip_ratio_bounded() {
        let speeds = [-30.0, -5.0, -0.5, -0.05, 0.0, 0.05, 0.5, 5.0, 30.0];
        for a in speeds {
            for v in speeds {
                let s = slip_ratio(a, v, EPS);
                assert!((-1.0..=1.0).contains(&s), "{a} {v} {s}");
                // Same sign of travel: identical to the unclamped ratio.
                if a * v >= 0.0 {
                    let raw = (a - v) / a.abs().max(v.abs()).max(EPS);
                    assert!((s - raw).abs() < 1e-15);
                }
            }
        }
    }

    #[test]
    fn slip_angle_sign_and_value() {
        assert!((slip_angle(10.0, 1.0, EPS) - 0.1_f64.atan()).abs() < 1e-15);
        assert!((slip_angle(-10.0, 1.0, EPS) - 0.1_f64.atan()).abs() < 1e-15);
        assert!((slip_angle(10.0, -10.0, EPS) + std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        assert!((slip_angle(0.0, 0.1, EPS) - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        assert_eq!(slip_angle(0.0, 0.0, 0.0), 0.0);
    }

    #[test]
    fn driving_stiffness_is_linearisation_of_force() {
        let f = MagicFormula::Pacejka {
            b: 10.0,
            c: 1.9,
            e: 0.97,
        };
        let mu = 0.8;
        let lambda = 1e-5;
        // F/Z at a tiny slip divided by the slip.
        let secant = mu * f.normalized_force(lambda) / lambda;
        assert!((driving_stiffness(&f, mu) - secant).abs() < 1e-6 * secant);
        assert!((driving_stiffness(&f, mu) - 0.8 * 19.0).abs() < 1e-12);
    }
}
