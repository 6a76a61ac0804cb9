//! The `.tir` reader and the magic formula against a second implementation written here from
//! the MF-Tyre 5.2 / PAC2002 equations (Pacejka 2006, Sec. 4.3.2), on the public Project Chrono
//! file `models/tyres/chrono_mf_185_80R14.tir` (BSD-3-Clause, see `models/tyres/README.md`).
//! The coefficients are looked up here by a plain text scan, not by the crate's reader.

use std::f64::consts::FRAC_2_PI;

use evsim_tyre::MfCoefficients;

const TIR: &str = include_str!("../../../models/tyres/chrono_mf_185_80R14.tir");

/// The number after `KEY =` on the line that starts with `KEY` (first match in the file).
fn c(key: &str) -> f64 {
    for line in TIR.lines() {
        let mut parts = line.splitn(2, '=');
        if parts.next().map(str::trim) == Some(key) {
            let rest = parts.next().unwrap_or("");
            let number = rest.split('$').next().unwrap_or("").trim();
            return number
                .parse()
                .unwrap_or_else(|_| panic!("{key}: `{number}`"));
        }
    }
    panic!("{key} not in the file");
}

fn mf(b: f64, cc: f64, d: f64, e: f64, x: f64) -> f64 {
    d * (cc * (b * x - e * (b * x - (b * x).atan())).atan()).sin()
}

fn cos_mf(b: f64, cc: f64, e: f64, x: f64) -> f64 {
    (cc * (b * x - e * (b * x - (b * x).atan())).atan()).cos()
}

fn sgn(x: f64) -> f64 {
    if x < 0.0 { -1.0 } else { 1.0 }
}

/// (Fx, Fy, Mz) of the PAC2002 equations at zero camber, all scale factors 1 (as in the file),
/// road friction as in the file.
fn reference(kappa: f64, alpha: f64, fz: f64) -> (f64, f64, f64) {
    let fz0 = c("FNOMIN");
    let r0 = c("UNLOADED_RADIUS");
    let dfz = (fz - fz0) / fz0;
    // Longitudinal pure slip.
    let kx = fz * (c("PKX1") + c("PKX2") * dfz) * (c("PKX3") * dfz).exp();
    let shx = c("PHX1") + c("PHX2") * dfz;
    let dx = (c("PDX1") + c("PDX2") * dfz) * fz;
    let cx = c("PCX1");
    let k1 = kappa + shx;
    let ex = (c("PEX1") + c("PEX2") * dfz + c("PEX3") * dfz * dfz) * (1.0 - c("PEX4") * sgn(k1));
    let svx = fz * (c("PVX1") + c("PVX2") * dfz);
    let fx0 = mf(kx / (cx * dx), cx, dx, ex.min(1.0), k1) + svx;
    // Lateral pure slip.
    let ky = c("PKY1") * fz0 * (2.0 * (fz / (c("PKY2") * fz0)).atan()).sin();
    let shy = c("PHY1") + c("PHY2") * dfz;
    let muy = c("PDY1") + c("PDY2") * dfz;
    let dy = muy * fz;
    let cy = c("PCY1");
    let a1 = alpha + shy;
    let ey = (c("PEY1") + c("PEY2") * dfz) * (1.0 - c("PEY3") * sgn(a1));
    let svy = fz * (c("PVY1") + c("PVY2") * dfz);
    let by = ky / (cy * dy);
    let fy0 = mf(by, cy, dy, ey.min(1.0), a1) + svy;
    // Combined slip.
    let bxa = c("RBX1") * (c("RBX2") * kappa).atan().cos();
    let exa = c("REX1") + c("REX2") * dfz;
    let gxa =
        cos_mf(bxa, c("RCX1"), exa, alpha + c("RHX1")) / cos_mf(bxa, c("RCX1"), exa, c("RHX1"));
    let fx = gxa * fx0;
    let byk = c("RBY1") * (c("RBY2") * (alpha - c("RBY3"))).atan().cos();
    let eyk = c("REY1") + c("REY2") * dfz;
    let shyk = c("RHY1") + c("RHY2") * dfz;
    let gyk = cos_mf(byk, c("RCY1"), eyk, kappa + shyk) / cos_mf(byk, c("RCY1"), eyk, shyk);
    let dvyk = muy * fz * (c("RVY1") + c("RVY2") * dfz) * (c("RVY4") * alpha).atan().cos();
    let svyk = dvyk * (c("RVY5") * (c("RVY6") * kappa).atan()).sin();
    let fy = gyk * fy0 + svyk;
    // Aligning moment.
    let sht = c("QHZ1") + c("QHZ2") * dfz;
    let at = alpha + sht;
    let bt = c("QBZ1") + c("QBZ2") * dfz + c("QBZ3") * dfz * dfz;
    let ct = c("QCZ1");
    let dt = fz * (c("QDZ1") + c("QDZ2") * dfz) * r0 / fz0;
    let et = (c("QEZ1") + c("QEZ2") * dfz + c("QEZ3") * dfz * dfz)
        * (1.0 + c("QEZ4") * FRAC_2_PI * (bt * ct * at).atan());
    let ar = alpha + shy + svy / ky;
    let br = c("QBZ9") + c("QBZ10") * by * cy;
    let dr = fz * (c("QDZ6") + c("QDZ7") * dfz) * r0;
    let ratio = kx / ky;
    let at_eq = sgn(at) * (at * at + ratio * ratio * kappa * kappa).sqrt();
    let ar_eq = sgn(ar) * (ar * ar + ratio * ratio * kappa * kappa).sqrt();
    let t = dt * cos_mf(bt, ct, et.min(1.0), at_eq) * alpha.cos();
    let mzr = dr * (br * ar_eq).atan().cos() * alpha.cos();
    let s = r0 * (c("SSZ1") + c("SSZ2") * fy / fz0);
    (fx, fy, -t * (fy - svyk) + mzr + s * fx)
}

fn read() -> MfCoefficients {
    let (coefficients, notes) = MfCoefficients::from_tir(TIR).unwrap_or_else(|e| panic!("{e}"));
    // [SHAPE], [INCLINATION_ANGLE_RANGE], [OVERTURNING_COEFFICIENTS], [ROLLING_COEFFICIENTS].
    assert_eq!(notes.len(), 4, "{notes:?}");
    assert!(notes.iter().any(|n| n.contains("[SHAPE]")), "{notes:?}");
    assert_eq!(coefficients.validate("tyre"), Ok(()));
    coefficients
}

#[test]
fn a_negative_use_mode_is_read_as_given_with_a_note() {
    let mirrored = TIR.replace(
        "USE_MODE                 = 4 ",
        "USE_MODE                 = -4 ",
    );
    assert_ne!(mirrored, TIR);
    let (coefficients, notes) =
        MfCoefficients::from_tir(&mirrored).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        notes.iter().any(|n| n.contains("USE_MODE = -4")),
        "{notes:?}"
    );
    assert_eq!(coefficients, read());
}

#[test]
fn reader_takes_the_numbers_of_the_file() {
    let m = read();
    assert_eq!(m.fnomin_n, 3800.0);
    assert_eq!(m.unloaded_radius_m, 0.376);
    assert_eq!(m.lateral.pky1, -12.536);
    assert_eq!(m.longitudinal.pdx2, -0.079328);
    assert_eq!(m.aligning.qbz10, 0.0);
    assert_eq!(m.load_range_n.map(|r| r.max), Some(8550.0));
    assert_eq!(
        m.slip_ratio_range.map(|r| (r.min, r.max)),
        Some((-1.5, 1.5))
    );
    // The file writes ±π/2 rounded to 4 decimals.
    let alpha = m.slip_angle_range_rad.map_or(f64::NAN, |r| r.max);
    assert!(
        (alpha - std::f64::consts::FRAC_PI_2).abs() < 1e-4,
        "{alpha}"
    );
}

#[test]
fn forces_match_the_second_implementation() {
    let m = read();
    let mut worst: f64 = 0.0;
    for fz in [1500.0, 3800.0, 6000.0] {
        for kappa in [-0.4, -0.05, 0.0, 0.02, 0.1, 0.6] {
            for alpha in [-0.3, -0.04, 0.0, 0.01, 0.08, 0.5] {
                let f = m.forces(kappa, alpha, 0.0, fz, 1.0, 1.0);
                let (fx, fy, mz) = reference(kappa, alpha, fz);
                for (got, want, scale) in [
                    (f.fx_n, fx, fz),
                    (f.fy_n, fy, fz),
                    (f.mz_nm, mz, fz * 0.376),
                ] {
                    let error = (got - want).abs() / scale;
                    worst = worst.max(error);
                    assert!(
                        error < 1e-12,
                        "Fz {fz} κ {kappa} α {alpha}: {got} vs {want}"
                    );
                }
            }
        }
    }
    assert!(worst < 1e-12, "{worst}");
}

#[test]
fn hand_checked_operating_point() {
    // At the nominal load df_z = 0: K_y = PKY1 Fz0 sin(2 atan(1 / PKY2)), independently of
    // everything else; the side force for a tiny slip angle around the curve's centre is K_y α.
    let m = read();
    let ky = -12.536 * 3800.0 * (2.0 * (1.0 / 1.3856_f64).atan()).sin();
    assert!((m.cornering_stiffness_n_per_rad(3800.0) + ky).abs() < 1e-9 * ky.abs());
    // ≈ 45.2 kN/rad, 11.9 per rad of load.
    assert!((ky + 45_211.0).abs() < 1.0, "{ky}");
    // K_x at the nominal load is PKX1 Fz0.
    assert!((m.slip_stiffness_n(3800.0) - 19.733 * 3800.0).abs() < 1e-9);
}
