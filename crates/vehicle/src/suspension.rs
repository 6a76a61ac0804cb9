//! Suspension (`[suspension.NAME]` in the parameter file): a strut at each wheel with a spring,
//! a preload, a damper, bump and rebound stops, and one anti-roll bar per axle. Engine-free:
//! the physics scene measures each wheel's travel and rate along its strut and applies the
//! force of [`WheelSuspension::force`] to the wheel and the body it hangs from.
//!
//! Travel `s` is the wheel's displacement from its design position (the URDF's, at zero joint
//! angles) along the strut axis, positive in compression (wheel up towards the body). Forces
//! are at the wheel (the spring's and the damper's own rates times the motion ratio squared),
//! positive when they push the wheel down and the body up.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{FieldError, check_non_negative, check_positive};

/// How a wheel hangs from the body.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SuspensionKind {
    /// A slider along `axis_cs` through the wheel centre (an ideal strut, or the straight-line
    /// motion of a double wishbone with parallel equal arms). It carries every force and moment
    /// but the one along its axis, so a lateral tyre force enters the body on its line of
    /// action: the roll centre lies on the line from the contact point at right angles to the
    /// axis, at the height y a_y/a_z over the centre line (0 for a vertical strut, see
    /// [`roll_centre_height_m`]).
    #[default]
    Strut,
}

/// `[suspension.NAME]`: one suspension design shared by a group of wheels (an axle).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuspensionParams {
    /// The wheels it holds, each by the name of its URDF spin joint (`wheels[i].joint`: evsim
    /// adds a strut between the wheel's carrier, the chassis or its knuckle, and the wheel) or of
    /// a URDF `prismatic` joint above it (that joint is the strut: its axis, and its `<limit>` as
    /// the travel limits unless given here).
    pub joints: Vec<String>,
    /// `"strut"` (the only kind so far).
    #[serde(default)]
    pub kind: SuspensionKind,
    /// Strut axis in the chassis frame, pointing up (default `[0, 0, 1]`; normalised). Its
    /// component along the wheel's axle is dropped (the strut is a free axis of the wheel's
    /// spin joint, at right angles to it): a lean forward or back only. It turns with a
    /// steered wheel.
    #[serde(default = "up")]
    pub axis_cs: [f64; 3],
    /// Spring rate at the spring, N/m (> 0); the wheel rate is this times `motion_ratio`².
    pub spring_rate_n_per_m: f64,
    /// Spring (and damper) travel per wheel travel, dimensionless (default 1: at the wheel).
    #[serde(default = "one")]
    pub motion_ratio: f64,
    /// Force at the wheel at its design position, N. Default: the sprung weight the wheel
    /// carries in statics, Z_i − m_u,i g, so that the vehicle sits at its design ride height
    /// at rest. A given value replaces it (and `evsim vehicle` says so).
    #[serde(default)]
    pub preload_n: Option<f64>,
    /// Damper rate at the damper, N s/m, in bump and rebound alike (or give both of
    /// `damping_bump_n_s_per_m` and `damping_rebound_n_s_per_m`).
    #[serde(default)]
    pub damping_n_s_per_m: Option<f64>,
    /// Damper rate in compression, N s/m.
    #[serde(default)]
    pub damping_bump_n_s_per_m: Option<f64>,
    /// Damper rate in extension, N s/m.
    #[serde(default)]
    pub damping_rebound_n_s_per_m: Option<f64>,
    /// Or the damper's force–velocity curve at the damper, `[[velocity_mps, force_n], ...]`
    /// (+ compression): velocities strictly increasing, forces never falling, through 0 at 0,
    /// linear between the points and beyond the last two at either end.
    #[serde(default)]
    pub damper_table: Option<Vec<[f64; 2]>>,
    /// Rebound limit, m of wheel travel (< 0: below the design position). Required for a
    /// strut evsim adds; for a URDF suspension joint, default its `<limit>`.
    #[serde(default)]
    pub travel_min_m: Option<f64>,
    /// Bump limit, m of wheel travel (> 0); as `travel_min_m`.
    #[serde(default)]
    pub travel_max_m: Option<f64>,
    /// Rate of the bump and rebound stops at the wheel where they start, N/m (default 10 times
    /// the wheel rate). Progressive: F = k δ (1 + δ / 10 mm) for δ past the limit.
    #[serde(default)]
    pub stop_rate_n_per_m: Option<f64>,
    /// Anti-roll bar, as the roll stiffness it adds to the axle, N m/rad of body roll (the
    /// group must be one wheel on each side). Or give `anti_roll_bar_n_per_m`.
    #[serde(default)]
    pub anti_roll_bar_n_m_per_rad: Option<f64>,
    /// Anti-roll bar as a rate of differential wheel travel, N/m: it pushes each wheel with
    /// k (s_this − s_other). `k t²` is its roll stiffness (t the track).
    #[serde(default)]
    pub anti_roll_bar_n_per_m: Option<f64>,
}

fn up() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

fn one() -> f64 {
    1.0
}

/// Past a travel limit the stop's rate doubles over this overshoot, m.
pub const STOP_PROGRESSION_M: f64 = 0.01;

/// Default stop rate, as a multiple of the wheel rate.
const STOP_RATE_PER_WHEEL_RATE: f64 = 10.0;

impl SuspensionParams {
    /// Checks the values (`field` prefix `suspension.NAME`).
    pub fn validate(&self, name: &str) -> Result<(), FieldError> {
        let at = |f: &str| format!("suspension.{name}.{f}");
        if self.joints.is_empty() {
            return Err(FieldError::new(
                at("joints"),
                "[]",
                "name the spin joints of the wheels it holds",
            ));
        }
        let [x, y, z] = self.axis_cs;
        if !(x.is_finite() && y.is_finite() && z.is_finite() && z > 0.0) {
            return Err(FieldError::new(
                at("axis_cs"),
                format!("{:?}", self.axis_cs),
                "must be a finite vector pointing up (z > 0)",
            ));
        }
        check_positive(&at("spring_rate_n_per_m"), self.spring_rate_n_per_m)?;
        check_positive(&at("motion_ratio"), self.motion_ratio)?;
        if let Some(p) = self.preload_n
            && !p.is_finite()
        {
            return Err(FieldError::new(at("preload_n"), p, "must be finite"));
        }
        match (
            self.damping_n_s_per_m,
            self.damping_bump_n_s_per_m,
            self.damping_rebound_n_s_per_m,
            &self.damper_table,
        ) {
            (Some(c), None, None, None) => check_non_negative(&at("damping_n_s_per_m"), c)?,
            (None, Some(b), Some(r), None) => {
                check_non_negative(&at("damping_bump_n_s_per_m"), b)?;
                check_non_negative(&at("damping_rebound_n_s_per_m"), r)?;
            }
            (None, None, None, Some(table)) => check_damper_table(&at("damper_table"), table)?,
            _ => {
                return Err(FieldError::new(
                    at("damping_n_s_per_m"),
                    {
                        let show = |v: Option<f64>| v.map_or("none".to_string(), |v| v.to_string());
                        format!(
                            "{} (bump {}, rebound {}, table {})",
                            show(self.damping_n_s_per_m),
                            show(self.damping_bump_n_s_per_m),
                            show(self.damping_rebound_n_s_per_m),
                            if self.damper_table.is_some() {
                                "given"
                            } else {
                                "none"
                            }
                        )
                    },
                    "give damping_n_s_per_m, or both damping_bump_n_s_per_m and damping_rebound_n_s_per_m, or a damper_table",
                ));
            }
        }
        if let Some(v) = self.travel_min_m {
            check_travel_min(&at("travel_min_m"), v)?;
        }
        if let Some(v) = self.travel_max_m {
            check_travel_max(&at("travel_max_m"), v)?;
        }
        if let Some(k) = self.stop_rate_n_per_m {
            check_positive(&at("stop_rate_n_per_m"), k)?;
        }
        match (self.anti_roll_bar_n_m_per_rad, self.anti_roll_bar_n_per_m) {
            (Some(_), Some(_)) => Err(FieldError::new(
                at("anti_roll_bar_n_per_m"),
                "both given",
                "give the bar as anti_roll_bar_n_m_per_rad or anti_roll_bar_n_per_m, not both",
            )),
            (Some(k), None) => check_non_negative(&at("anti_roll_bar_n_m_per_rad"), k),
            (None, Some(k)) => check_non_negative(&at("anti_roll_bar_n_per_m"), k),
            (None, None) => Ok(()),
        }
    }

    /// The travel limits of a wheel of this group, (rebound, bump), m: as given, else `urdf`
    /// (a URDF joint's `<limit>` turned to travel), each checked; `field_prefix` names the
    /// group in an error.
    pub fn travel_limits_m(
        &self,
        field_prefix: &str,
        urdf: Option<(f64, f64)>,
    ) -> Result<(f64, f64), FieldError> {
        let pick = |given: Option<f64>, from_urdf: Option<f64>, name: &str| {
            given.or(from_urdf).ok_or_else(|| {
                FieldError::new(
                    format!("{field_prefix}.{name}"),
                    "none",
                    "give the wheel's travel limit (a strut evsim adds has no URDF <limit> to take it from)",
                )
            })
        };
        let lower = pick(self.travel_min_m, urdf.map(|u| u.0), "travel_min_m")?;
        let upper = pick(self.travel_max_m, urdf.map(|u| u.1), "travel_max_m")?;
        check_travel_min(&format!("{field_prefix}.travel_min_m"), lower)?;
        check_travel_max(&format!("{field_prefix}.travel_max_m"), upper)?;
        Ok((lower, upper))
    }

    /// Wheel rate, N/m: the spring rate times the motion ratio squared.
    pub fn wheel_rate_n_per_m(&self) -> f64 {
        self.spring_rate_n_per_m * self.motion_ratio.powi(2)
    }

    /// The strut of one wheel along `axis_cs` (chassis frame, up: the URDF joint's, or this
    /// group's less its component along the wheel's axle), `urdf_joint` the URDF joint that is
    /// the strut (None: one evsim adds), `sprung_load_n` the sprung weight the wheel carries in
    /// statics, `limits` its travel limits. The default preload is that weight's component
    /// along the strut, (Z − m_u g) a_z: the slider carries the rest.
    pub fn wheel(
        &self,
        group: &str,
        sprung_load_n: f64,
        (travel_min_m, travel_max_m): (f64, f64),
        (axis_cs, urdf_joint): (Vector3<f64>, Option<String>),
    ) -> WheelSuspension {
        let mr2 = self.motion_ratio.powi(2);
        // A table's rates are its slopes either side of 0 (for the figures of `evsim vehicle`);
        // its force is the table's.
        let table_slopes = self.damper_table.as_ref().map(|t| {
            let slope = |v: f64| {
                let (a, b) = segment_around(t, v);
                (b[1] - a[1]) / (b[0] - a[0])
            };
            (slope(1e-12), slope(-1e-12))
        });
        let (bump, rebound) = match (self.damping_n_s_per_m, table_slopes) {
            (Some(c), _) => (c, c),
            (None, Some(slopes)) => slopes,
            (None, None) => (
                self.damping_bump_n_s_per_m.unwrap_or(0.0),
                self.damping_rebound_n_s_per_m.unwrap_or(0.0),
            ),
        };
        let mr = self.motion_ratio;
        let wheel_rate = self.wheel_rate_n_per_m();
        let axis_cs = axis_cs / axis_cs.norm();
        let statics_preload_n = sprung_load_n * axis_cs.z;
        WheelSuspension {
            group: group.to_string(),
            kind: self.kind,
            urdf_joint,
            axis_cs,
            wheel_rate_n_per_m: wheel_rate,
            motion_ratio: self.motion_ratio,
            preload_n: self.preload_n.unwrap_or(statics_preload_n),
            preload_given: self.preload_n.is_some(),
            bump_damping_n_s_per_m: bump * mr2,
            rebound_damping_n_s_per_m: rebound * mr2,
            // At the wheel: the damper moves MR times the wheel, its force acts MR times on it.
            damper_table: self
                .damper_table
                .as_ref()
                .map(|t| t.iter().map(|[v, f]| [v / mr, f * mr]).collect()),
            travel_min_m,
            travel_max_m,
            stop_rate_n_per_m: self
                .stop_rate_n_per_m
                .unwrap_or(STOP_RATE_PER_WHEEL_RATE * wheel_rate),
        }
    }
}

/// One wheel as [`sized_for`] sees it (chassis frame, zero joint angles).
#[derive(Debug, Clone, PartialEq)]
pub struct SizingWheel {
    /// Its spin joint.
    pub joint: String,
    /// Its centre, m.
    pub centre_cs: Vector3<f64>,
    /// Its radius, m.
    pub radius_m: f64,
    /// Its body's mass (the unsprung mass), kg, centred on the axle.
    pub mass_kg: f64,
    /// Its load in statics, N.
    pub static_load_n: f64,
    /// Its tyre's radial stiffness, N/m.
    pub tyre_n_per_m: f64,
}

/// The sizing rule's targets (those of a passenger car).
pub mod rule {
    /// Front ride frequency, Hz.
    pub const FRONT_RIDE_HZ: f64 = 1.3;
    /// Rear ride frequency, Hz (15 % above the front).
    pub const REAR_RIDE_HZ: f64 = 1.5;
    /// Damping ratio of a corner's body mode.
    pub const DAMPING_RATIO: f64 = 0.3;
    /// Roll gradient, degrees per g.
    pub const ROLL_GRADIENT_DEG_PER_G: f64 = 5.0;
    /// Front axle's share of the roll stiffness.
    pub const FRONT_ROLL_SHARE: f64 = 0.55;
    /// Bump travel, m.
    pub const TRAVEL_MAX_M: f64 = 0.08;
    /// Rebound travel, m (negative).
    pub const TRAVEL_MIN_M: f64 = -0.10;
}

/// A strut per wheel by the rule of `evsim vehicle --template` and of the shipped sprung
/// presets (the constants of [`rule`]), one `[suspension.front]` and one `[suspension.rear]`
/// (the wheels ahead of and behind the COG `cog_cs` of the whole vehicle of `total_mass_kg`),
/// each wheel at the motion ratio 1:
/// - the ride frequency for the axle's mean corner sprung mass m_s = Z_i / g − m_u,i, with the
///   wheel rate in series with the tyre: k_ride = (2π f)² m_s, k = k_ride k_t / (k_t − k_ride);
/// - the damping ratio of the corner's body mode, the damper seen through the tyre's share of
///   the travel: c = 2 ζ √(k_ride m_s) / (k_t / (k + k_t))²;
/// - the roll gradient by m_s h′ / (K_φ − m_s g h′) for the whole sprung mass (the vehicle less
///   the wheels) with its COG h′ above the roll axis (the ground: vertical struts), K_φ shared
///   [`rule::FRONT_ROLL_SHARE`] to the front; an axle's anti-roll bar gives what its springs
///   (k Σ (y_i − ȳ)²) do not (none when they give more, or for an axle of one wheel).
///
/// `None` when an axle has no wheel, or a tyre too soft for its ride frequency.
pub fn sized_for(
    total_mass_kg: f64,
    cog_cs: &Vector3<f64>,
    wheels: &[SizingWheel],
    gravity_mps2: f64,
) -> Option<Vec<(String, SuspensionParams)>> {
    let unsprung: f64 = wheels.iter().map(|w| w.mass_kg).sum();
    let sprung_mass_kg = total_mass_kg - unsprung;
    let moment: Vector3<f64> = wheels.iter().map(|w| w.centre_cs * w.mass_kg).sum();
    let sprung_cog = (cog_cs * total_mass_kg - moment) / sprung_mass_kg;
    let n = wheels.len().max(1) as f64;
    let ride_height_m = wheels
        .iter()
        .map(|w| w.radius_m - w.centre_cs.z)
        .sum::<f64>()
        / n;
    let arm_m = ride_height_m + sprung_cog.z;
    let two_pi = 2.0 * std::f64::consts::PI;
    let gradient = rule::ROLL_GRADIENT_DEG_PER_G.to_radians() / gravity_mps2;
    let total_roll = sprung_mass_kg * arm_m * (1.0 / gradient + gravity_mps2);
    let mut out = Vec::new();
    for (name, front, hz, share) in [
        ("front", true, rule::FRONT_RIDE_HZ, rule::FRONT_ROLL_SHARE),
        (
            "rear",
            false,
            rule::REAR_RIDE_HZ,
            1.0 - rule::FRONT_ROLL_SHARE,
        ),
    ] {
        let axle: Vec<&SizingWheel> = wheels
            .iter()
            .filter(|w| (w.centre_cs.x > cog_cs.x) == front)
            .collect();
        let n = axle.len() as f64;
        if axle.is_empty() || !(sprung_mass_kg.is_finite() && sprung_mass_kg > 0.0) {
            return None;
        }
        let m_s = axle
            .iter()
            .map(|w| w.static_load_n / gravity_mps2 - w.mass_kg)
            .sum::<f64>()
            / n;
        let k_t = axle.iter().map(|w| w.tyre_n_per_m).sum::<f64>() / n;
        let k_ride = (two_pi * hz).powi(2) * m_s;
        if !(k_ride < k_t && m_s > 0.0) {
            return None;
        }
        let k = k_ride * k_t / (k_t - k_ride);
        let c = 2.0 * rule::DAMPING_RATIO * (k_ride * m_s).sqrt() / (k_t / (k + k_t)).powi(2);
        let y_mid = axle.iter().map(|w| w.centre_cs.y).sum::<f64>() / n;
        let springs: f64 = axle
            .iter()
            .map(|w| k * (w.centre_cs.y - y_mid).powi(2))
            .sum();
        let bar = share * total_roll - springs;
        let round = |x: f64| (x * 10.0).round() / 10.0;
        out.push((
            name.to_string(),
            SuspensionParams {
                joints: axle.iter().map(|w| w.joint.clone()).collect(),
                kind: SuspensionKind::Strut,
                axis_cs: up(),
                spring_rate_n_per_m: round(k),
                motion_ratio: 1.0,
                preload_n: None,
                damping_n_s_per_m: Some(round(c)),
                damping_bump_n_s_per_m: None,
                damping_rebound_n_s_per_m: None,
                damper_table: None,
                travel_min_m: Some(rule::TRAVEL_MIN_M),
                travel_max_m: Some(rule::TRAVEL_MAX_M),
                stop_rate_n_per_m: None,
                anti_roll_bar_n_m_per_rad: (axle.len() == 2 && bar > 0.0).then(|| round(bar)),
                anti_roll_bar_n_per_m: None,
            },
        ));
    }
    Some(out)
}

/// The two points of a table (≥ 2 points, first column increasing) whose segment holds `x`,
/// or the first or last two beyond its ends.
fn segment_around(table: &[[f64; 2]], x: f64) -> ([f64; 2], [f64; 2]) {
    let k = table
        .partition_point(|p| p[0] <= x)
        .clamp(1, table.len() - 1);
    (table[k - 1], table[k])
}

/// A damper table: at least two points, velocities strictly increasing, forces never falling,
/// finite, and through (0, 0).
fn check_damper_table(field: &str, table: &[[f64; 2]]) -> Result<(), FieldError> {
    let bad = |row: usize, why: &str| {
        FieldError::new(
            format!("{field}[{row}]"),
            format!(
                "{:?}",
                table
                    .get(row.saturating_sub(1))
                    .copied()
                    .unwrap_or_default()
            ),
            why,
        )
    };
    if table.len() < 2 {
        return Err(FieldError::new(
            field,
            format!("{table:?}"),
            "needs at least two points",
        ));
    }
    for (i, p) in table.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(bad(i + 1, "must be finite"));
        }
        if i > 0 {
            if p[0] <= table[i - 1][0] {
                return Err(bad(i + 1, "the velocities must increase strictly"));
            }
            if p[1] < table[i - 1][1] {
                return Err(bad(
                    i + 1,
                    "the forces must not fall as the velocity rises (a damper that pushes back less when moved faster is not monotone)",
                ));
            }
        }
    }
    let (a, b) = segment_around(table, 0.0);
    let at_zero = a[1] + (b[1] - a[1]) * (0.0 - a[0]) / (b[0] - a[0]);
    if !(table[0][0] <= 0.0 && table[table.len() - 1][0] >= 0.0 && at_zero.abs() < 1e-9) {
        return Err(FieldError::new(
            field,
            format!("{table:?}"),
            format!("must pass through 0 N at 0 m/s (it gives {at_zero} N)"),
        ));
    }
    Ok(())
}

fn check_travel_min(field: &str, v: f64) -> Result<(), FieldError> {
    if v.is_finite() && v < 0.0 {
        return Ok(());
    }
    Err(FieldError::new(
        field,
        v,
        "the rebound limit must be below the design position (< 0 m)",
    ))
}

fn check_travel_max(field: &str, v: f64) -> Result<(), FieldError> {
    if v.is_finite() && v > 0.0 {
        return Ok(());
    }
    Err(FieldError::new(
        field,
        v,
        "the bump limit must be above the design position (> 0 m)",
    ))
}

/// The suspension of one wheel, everything at the wheel.
#[derive(Debug, Clone, PartialEq)]
pub struct WheelSuspension {
    /// The `[suspension.NAME]` it came from.
    pub group: String,
    /// Its kind.
    pub kind: SuspensionKind,
    /// The URDF prismatic joint that is its strut (None: evsim adds one at the wheel's spin
    /// joint).
    pub urdf_joint: Option<String>,
    /// Strut axis in the chassis frame (unit, up).
    pub axis_cs: Vector3<f64>,
    /// Wheel rate k MR², N/m.
    pub wheel_rate_n_per_m: f64,
    /// Spring travel per wheel travel.
    pub motion_ratio: f64,
    /// Spring force at the design position, N.
    pub preload_n: f64,
    /// Whether the preload was given (else from the statics).
    pub preload_given: bool,
    /// Damping in compression at the wheel, N s/m.
    pub bump_damping_n_s_per_m: f64,
    /// Damping in extension at the wheel, N s/m.
    pub rebound_damping_n_s_per_m: f64,
    /// The damper's force–velocity curve at the wheel, if given (it then sets the force; the
    /// two rates are its slopes at 0).
    pub damper_table: Option<Vec<[f64; 2]>>,
    /// Rebound limit, m (< 0).
    pub travel_min_m: f64,
    /// Bump limit, m (> 0).
    pub travel_max_m: f64,
    /// Stop rate at the limit, N/m.
    pub stop_rate_n_per_m: f64,
}

/// The parts of a suspension force at the wheel, N (positive: wheel pushed down, body up).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SuspensionForce {
    /// Spring with its preload.
    pub spring_n: f64,
    /// Damper.
    pub damper_n: f64,
    /// Bump or rebound stop.
    pub stop_n: f64,
}

impl SuspensionForce {
    /// Their sum, N.
    pub fn total_n(&self) -> f64 {
        self.spring_n + self.damper_n + self.stop_n
    }
}

impl WheelSuspension {
    /// The force at travel `travel_m` (m, + compression) and rate `rate_mps` (m/s, + closing).
    pub fn force(&self, travel_m: f64, rate_mps: f64) -> SuspensionForce {
        let damping = if rate_mps > 0.0 {
            self.bump_damping_n_s_per_m
        } else {
            self.rebound_damping_n_s_per_m
        };
        let (over, sign) = self.overshoot_m(travel_m);
        let damper_n = match &self.damper_table {
            Some(t) => {
                let (a, b) = segment_around(t, rate_mps);
                a[1] + (b[1] - a[1]) * (rate_mps - a[0]) / (b[0] - a[0])
            }
            None => damping * rate_mps,
        };
        SuspensionForce {
            spring_n: self.preload_n + self.wheel_rate_n_per_m * travel_m,
            damper_n,
            stop_n: sign * self.stop_rate_n_per_m * over * (1.0 + over / STOP_PROGRESSION_M),
        }
    }

    /// How far the travel is past a limit (m, ≥ 0) and the sign of the stop's force.
    fn overshoot_m(&self, travel_m: f64) -> (f64, f64) {
        if travel_m > self.travel_max_m {
            (travel_m - self.travel_max_m, 1.0)
        } else if travel_m < self.travel_min_m {
            (self.travel_min_m - travel_m, -1.0)
        } else {
            (0.0, 0.0)
        }
    }

    /// Energy stored in the spring and the stops at `travel_m` relative to the design
    /// position, J (the preload's work included, so that its change is the work done).
    pub fn stored_energy_j(&self, travel_m: f64) -> f64 {
        let (over, _) = self.overshoot_m(travel_m);
        let k = self.stop_rate_n_per_m;
        self.preload_n * travel_m
            + 0.5 * self.wheel_rate_n_per_m * travel_m * travel_m
            + k * (0.5 * over * over + over.powi(3) / (3.0 * STOP_PROGRESSION_M))
    }

    /// The wheel rate seen vertically, k a_z² (a tilted strut is softer to a vertical load),
    /// N/m.
    pub fn vertical_rate_n_per_m(&self) -> f64 {
        self.wheel_rate_n_per_m * self.axis_cs.z.powi(2)
    }

    /// Ride rate: the vertical wheel rate in series with the tyre's radial stiffness, N/m.
    pub fn ride_rate_n_per_m(&self, tyre_n_per_m: f64) -> f64 {
        let k = self.vertical_rate_n_per_m();
        k * tyre_n_per_m / (k + tyre_n_per_m)
    }
}

/// An anti-roll bar between two wheels of an axle: it adds k (s_a − s_b) to wheel a's force and
/// k (s_b − s_a) to wheel b's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AntiRollBar {
    /// The two wheels (paper order, 0-based).
    pub wheels: [usize; 2],
    /// Rate of differential travel, N/m.
    pub rate_n_per_m: f64,
}

impl AntiRollBar {
    /// The bar's force on wheel a (and minus it on wheel b), N, at travels `s_a`, `s_b`.
    pub fn force_n(&self, s_a: f64, s_b: f64) -> f64 {
        self.rate_n_per_m * (s_a - s_b)
    }

    /// Energy stored, ½ k (s_a − s_b)², J.
    pub fn stored_energy_j(&self, s_a: f64, s_b: f64) -> f64 {
        0.5 * self.rate_n_per_m * (s_a - s_b).powi(2)
    }
}

/// Roll-centre height of a strut wheel whose contact point is `y_m` from the centre line (+
/// left), with its strut axis `axis_cs`: the height at which the line through the contact
/// point at right angles to the axis (in the y–z plane) crosses the centre line, y a_y / a_z, m.
pub fn roll_centre_height_m(y_m: f64, axis_cs: &Vector3<f64>) -> f64 {
    y_m * axis_cs.y / axis_cs.z
}

/// Steady-state roll gradient of a sprung mass `sprung_mass_kg` whose COG is `arm_m` (h′) above
/// the roll axis, on springs and bars of total roll stiffness `roll_stiffness_n_m_per_rad`,
/// rad per m/s²: m_s h′ / (K_φ − m_s g h′), the standard formula (rigid tyres). Infinite when
/// the springs cannot hold the body up against its own weight's roll moment.
pub fn roll_gradient_rad_per_mps2(
    sprung_mass_kg: f64,
    arm_m: f64,
    roll_stiffness_n_m_per_rad: f64,
    gravity_mps2: f64,
) -> f64 {
    let net = roll_stiffness_n_m_per_rad - sprung_mass_kg * gravity_mps2 * arm_m;
    if net <= 0.0 {
        return f64::INFINITY;
    }
    sprung_mass_kg * arm_m / net
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> SuspensionParams {
        SuspensionParams {
            joints: vec!["spin_fl".into()],
            kind: SuspensionKind::Strut,
            axis_cs: up(),
            spring_rate_n_per_m: 40_000.0,
            motion_ratio: 0.5,
            preload_n: None,
            damping_n_s_per_m: None,
            damping_bump_n_s_per_m: Some(2_000.0),
            damping_rebound_n_s_per_m: Some(6_000.0),
            damper_table: None,
            travel_min_m: Some(-0.08),
            travel_max_m: Some(0.06),
            stop_rate_n_per_m: None,
            anti_roll_bar_n_m_per_rad: None,
            anti_roll_bar_n_per_m: None,
        }
    }

    #[test]
    fn rates_are_referred_to_the_wheel_by_the_motion_ratio_squared() {
        let s = params().wheel("front", 3_000.0, (-0.08, 0.06), (Vector3::z(), None));
        assert_eq!(s.wheel_rate_n_per_m, 10_000.0);
        assert_eq!(s.bump_damping_n_s_per_m, 500.0);
        assert_eq!(s.rebound_damping_n_s_per_m, 1_500.0);
        assert_eq!(s.stop_rate_n_per_m, 100_000.0);
        assert!(!s.preload_given);
        let f = s.force(0.01, 0.2);
        assert_eq!(f.spring_n, 3_100.0);
        assert_eq!(f.damper_n, 100.0);
        assert_eq!(f.stop_n, 0.0);
        assert_eq!(s.force(0.0, -0.2).damper_n, -300.0);
    }

    #[test]
    fn stops_are_progressive_and_their_energy_is_the_integral_of_their_force() {
        let s = params().wheel("front", 3_000.0, (-0.08, 0.06), (Vector3::z(), None));
        // 5 mm into the bump stop: k δ (1 + δ/10 mm) = 1e5 · 0.005 · 1.5.
        assert!((s.force(0.065, 0.0).stop_n - 750.0).abs() < 1e-9);
        assert!((s.force(-0.085, 0.0).stop_n + 750.0).abs() < 1e-9);
        // dE/ds = spring + stop force, by central differences, in and out of the stops.
        for travel in [-0.1, -0.03, 0.0, 0.02, 0.07] {
            let h = 1e-7;
            let de = (s.stored_energy_j(travel + h) - s.stored_energy_j(travel - h)) / (2.0 * h);
            let f = s.force(travel, 0.0);
            assert!(
                (de - f.spring_n - f.stop_n).abs() < 1e-4,
                "{travel}: {de} vs {f:?}"
            );
        }
    }

    #[test]
    fn bad_values_are_refused_with_their_field() {
        type Edit = fn(&mut SuspensionParams);
        let cases: [(&str, Edit); 6] = [
            ("spring_rate_n_per_m", |p| p.spring_rate_n_per_m = 0.0),
            ("travel_min_m", |p| p.travel_min_m = Some(0.02)),
            ("travel_max_m", |p| p.travel_max_m = Some(-0.01)),
            ("damping_n_s_per_m", |p| p.damping_n_s_per_m = Some(1.0)),
            ("axis_cs", |p| p.axis_cs = [0.0, 0.0, -1.0]),
            ("anti_roll_bar_n_per_m", |p| {
                p.anti_roll_bar_n_per_m = Some(1.0);
                p.anti_roll_bar_n_m_per_rad = Some(1.0);
            }),
        ];
        for (field, edit) in cases {
            let mut p = params();
            edit(&mut p);
            match p.validate("front") {
                Err(e) => assert_eq!(e.field, format!("suspension.front.{field}"), "{e}"),
                Ok(()) => panic!("{field}: accepted"),
            }
        }
        assert!(params().validate("front").is_ok());
    }

    #[test]
    fn a_damper_table_sets_the_force_referred_to_the_wheel() {
        let mut p = params();
        p.damping_bump_n_s_per_m = None;
        p.damping_rebound_n_s_per_m = None;
        // Digressive: 4000 N s/m up to 0.1 m/s, 1000 beyond; rebound 8000 N s/m.
        p.damper_table = Some(vec![
            [-0.2, -1600.0],
            [0.0, 0.0],
            [0.1, 400.0],
            [0.3, 600.0],
        ]);
        assert!(p.validate("front").is_ok());
        let s = p.wheel("front", 3_000.0, (-0.08, 0.06), (Vector3::z(), None));
        // Motion ratio 0.5: a wheel rate of 0.1 m/s is 0.05 m/s at the damper, 200 N there,
        // 100 N at the wheel; 0.4 m/s is 0.2 m/s: 500 N, 250 at the wheel; beyond the table
        // (0.8 m/s: 0.4 at the damper) the last slope, 700 N, 350 at the wheel.
        for (rate, wheel_n) in [(0.1, 100.0), (0.4, 250.0), (0.8, 350.0), (-0.2, -400.0)] {
            let f = s.force(0.0, rate).damper_n;
            assert!((f - wheel_n).abs() < 1e-9, "{rate}: {f}");
        }
        assert!((s.bump_damping_n_s_per_m - 1000.0).abs() < 1e-9);
        assert!((s.rebound_damping_n_s_per_m - 2000.0).abs() < 1e-9);
        for (table, says) in [
            (vec![[0.0, 0.0], [0.1, 400.0], [0.2, 300.0]], "not monotone"),
            (vec![[0.0, 0.0], [0.0, 400.0]], "increase strictly"),
            (vec![[0.1, 10.0], [0.2, 400.0]], "through 0 N"),
            (vec![[0.0, 0.0]], "two points"),
        ] {
            p.damper_table = Some(table);
            match p.validate("front") {
                Err(e) => assert!(e.to_string().contains(says), "{e}"),
                Ok(()) => panic!("accepted"),
            }
        }
    }

    #[test]
    fn roll_centre_and_gradient_by_hand() {
        assert_eq!(roll_centre_height_m(0.7, &Vector3::z()), 0.0);
        // Top of a left strut leaning 0.1 rad outward: 0.7 tan(0.1) above the ground.
        let a = Vector3::new(0.0, 0.1_f64.sin(), 0.1_f64.cos());
        assert!((roll_centre_height_m(0.7, &a) - 0.7 * 0.1_f64.tan()).abs() < 1e-12);
        // 1000 kg, 0.5 m arm, 60 kN m/rad: 500 / (60000 − 4905).
        let g = roll_gradient_rad_per_mps2(1000.0, 0.5, 60_000.0, 9.81);
        assert!((g - 500.0 / 55_095.0).abs() < 1e-15);
        assert!(roll_gradient_rad_per_mps2(1000.0, 0.5, 4_000.0, 9.81).is_infinite());
    }
}
