//! The immutable vehicle model: URDF links and joints plus the parameter file, checked and
//! compiled once. Frames: the root link's frame is the chassis frame (`_cs`), ISO 8855 axes.

use std::path::{Path, PathBuf};

use evsim_tyre::TyreParams;
use nalgebra::{Isometry3, Matrix3, Unit, Vector3};

use crate::battery::BatteryParams;
use crate::brake::BrakeSystem;
use crate::error::{FieldError, VehicleError};
use crate::mass::MassProps;
use crate::motor::PmsmParams;
use crate::params::{AeroParams, ForwardAxis, VehicleParams};
use crate::suspension::{AntiRollBar, WheelSuspension, roll_centre_height_m};
use crate::urdf::{Geometry, Urdf, UrdfJoint, UrdfJointType, UrdfLink};

/// What a joint does in the simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// A wheel's spin joint (free rotation, driven by the motor torque).
    Spin,
    /// A steering joint, held at the commanded road-wheel angle within its limits (rad).
    Steer {
        /// Lower limit, rad.
        lower_rad: f64,
        /// Upper limit, rad.
        upper_rad: f64,
    },
    /// A rigid connection: a URDF `fixed` joint, or a movable one that is no wheel's spin,
    /// steering or suspension joint, locked at its zero.
    Fixed,
    /// A URDF `prismatic` joint a `[suspension.NAME]` names: a wheel's strut, free along its
    /// axis (its spring, damper and stops are the wheel's [`WheelSuspension`]).
    Suspension,
}

/// The joint that connects a link to its parent.
#[derive(Debug, Clone, PartialEq)]
pub struct JointModel {
    /// URDF joint name.
    pub name: String,
    /// Its role.
    pub kind: JointKind,
    /// Its type in the URDF.
    pub urdf_type: UrdfJointType,
    /// Pose of the child link frame in the parent link frame at zero joint angle.
    pub origin: Isometry3<f64>,
    /// Rotation axis in the child link frame (unit).
    pub axis: Unit<Vector3<f64>>,
}

/// One rigid link of the vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkModel {
    /// URDF link name.
    pub name: String,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the link frame, m.
    pub com_ls: Vector3<f64>,
    /// Inertia tensor about the centre of mass, link-frame axes, kg m².
    pub inertia_ls: Matrix3<f64>,
    /// Index of the parent link (None for the chassis, which is link 0).
    pub parent: Option<usize>,
    /// The joint to the parent (None for the chassis).
    pub joint: Option<JointModel>,
    /// Pose of the link frame in the chassis frame with all joints at zero.
    pub pose_cs: Isometry3<f64>,
}

impl LinkModel {
    /// Mass, centre of mass and inertia of the link, in its own frame.
    pub fn mass_props(&self) -> MassProps {
        MassProps {
            mass_kg: self.mass_kg,
            com_m: self.com_ls,
            inertia_kgm2: self.inertia_ls,
        }
    }
}

/// A driven or undriven wheel, numbered as in the paper (1-based, in parameter-file order).
#[derive(Debug, Clone, PartialEq)]
pub struct WheelModel {
    /// Paper number (1 front-left, 2 front-right, 3 rear for the Table A1 vehicle).
    pub number: usize,
    /// URDF spin joint name.
    pub joint: String,
    /// Index of the wheel link in [`VehicleModel::links`].
    pub link: usize,
    /// URDF steering joint name, if any.
    pub steer_joint: Option<String>,
    /// Wheel radius r, m (the parameter file's `radius_m`, else the wheel link's cylinder,
    /// sphere or mesh).
    pub radius_m: f64,
    /// Gear ratio G = ω_m/ω_w (eq. 1).
    pub gear_ratio: f64,
    /// Motor type name and parameters, if driven.
    pub motor: Option<(String, PmsmParams)>,
    /// Tyre type name and parameters.
    pub tyre_name: String,
    /// Tyre parameters.
    pub tyre: TyreParams,
    /// Wheel inertia about its axle from the URDF, J_w, kg m².
    pub wheel_inertia_kgm2: f64,
    /// Wheel centre in the chassis frame at zero joint angles, m.
    pub centre_cs: Vector3<f64>,
    /// Spin axis in the wheel link frame (points to the vehicle's left at zero steer).
    pub axle_ls: Unit<Vector3<f64>>,
}

impl WheelModel {
    /// The motor rotor's own inertia J_m (0 when undriven), kg m².
    pub fn rotor_inertia_kgm2(&self) -> f64 {
        self.motor.as_ref().map_or(0.0, |(_, m)| m.j_m_kgm2)
    }

    /// Rotor inertia seen at the wheel: G² J_m (0 when undriven), kg m².
    pub fn reflected_rotor_inertia_kgm2(&self) -> f64 {
        self.gear_ratio.powi(2) * self.rotor_inertia_kgm2()
    }

    /// Inertia the spinning wheel carries in the simulation: J_w + G² J_m, kg m².
    pub fn spin_inertia_kgm2(&self) -> f64 {
        self.wheel_inertia_kgm2 + self.reflected_rotor_inertia_kgm2()
    }

    /// Equivalent inertia at the motor shaft, J_eq = J_m + G⁻² J_w (eq. 5), kg m².
    pub fn equivalent_inertia_kgm2(&self) -> f64 {
        self.spin_inertia_kgm2() / self.gear_ratio.powi(2)
    }
}

/// Smallest vertical component of a unit steering axis in the chassis frame (60° from the
/// vertical: kingpin inclination and caster are far smaller).
pub(crate) const STEER_AXIS_MIN_UP: f64 = 0.5;

/// A wheel's steering joint as a road-wheel angle: positive to the left whichever way the
/// URDF axis points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteerJoint {
    /// Index of the knuckle link (the steering joint's child).
    pub link: usize,
    /// Joint angle per road-wheel angle: +1 when the axis points up in the chassis frame (a
    /// positive joint angle turns the wheel left), −1 when it points down.
    pub sign: f64,
    /// Road-wheel angle limits from the joint's, rad (lower <= 0 <= upper).
    pub lower_rad: f64,
    /// Upper limit, rad.
    pub upper_rad: f64,
}

/// Axle positions and tracks (see [`VehicleModel::axle_geometry`]), m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxleGeometry {
    /// Front axle to rear axle, L.
    pub wheelbase_m: f64,
    /// COG to the front axle, l_f.
    pub cog_to_front_axle_m: f64,
    /// COG to the rear axle, l_r.
    pub cog_to_rear_axle_m: f64,
    /// Lateral spread of the front wheels.
    pub front_track_m: f64,
    /// Lateral spread of the rear wheels.
    pub rear_track_m: f64,
}

/// One axle's suspension figures (wheels ahead of the COG, or behind it).
#[derive(Debug, Clone, PartialEq)]
pub struct AxleSuspension {
    /// Its wheels (paper order, 0-based).
    pub wheels: Vec<usize>,
    /// Mean wheel-centre x in the chassis frame, m.
    pub x_m: f64,
    /// Track (lateral spread of its wheels), m.
    pub track_m: f64,
    /// Roll stiffness of its springs and bar, Σ k_w,i (y_i − ȳ)² + k_bar Δy², N m/rad.
    pub roll_stiffness_n_m_per_rad: f64,
    /// Roll stiffness of its tyres' radial springs, Σ k_t,i (y_i − ȳ)², N m/rad.
    pub tyre_roll_stiffness_n_m_per_rad: f64,
    /// Roll-centre height above the ground, m (mean of its struts').
    pub roll_centre_height_m: f64,
    /// Mean bounce frequency of a corner, √(k_ride / m_s,i) / 2π with the wheel rate in series
    /// with the tyre and m_s,i the sprung mass the wheel carries in statics, Hz.
    pub ride_frequency_hz: f64,
    /// Its wheels' unsprung mass, kg.
    pub unsprung_mass_kg: f64,
    /// Height of the unsprung masses' centres (the wheel radius), m.
    pub unsprung_height_m: f64,
}

/// Suspension figures of a vehicle whose every wheel is sprung, from its parameters alone.
#[derive(Debug, Clone, PartialEq)]
pub struct SuspensionSummary {
    /// Total mass less the wheels' bodies, kg.
    pub sprung_mass_kg: f64,
    /// Its centre of gravity, chassis frame, m.
    pub sprung_cog_cs: Vector3<f64>,
    /// Its height above the ground at design ride height (undeflected tyres), m.
    pub sprung_cog_height_m: f64,
    /// The roll axis's height above the ground under the sprung COG, m (the line through the
    /// two axles' roll centres).
    pub roll_axis_height_at_cog_m: f64,
    /// Share of the sprung weight on the front axle, (x_s − x_r)/L.
    pub front_weight_share: f64,
    /// Front axle.
    pub front: AxleSuspension,
    /// Rear axle.
    pub rear: AxleSuspension,
    /// Gravity, m/s².
    pub gravity_mps2: f64,
}

impl SuspensionSummary {
    /// h′: the sprung COG's height above the roll axis, m.
    pub fn roll_arm_m(&self) -> f64 {
        self.sprung_cog_height_m - self.roll_axis_height_at_cog_m
    }

    /// K_φf + K_φr, N m/rad.
    pub fn roll_stiffness_n_m_per_rad(&self) -> f64 {
        self.front.roll_stiffness_n_m_per_rad + self.rear.roll_stiffness_n_m_per_rad
    }

    /// Steady-state suspension roll per lateral acceleration by the standard formula
    /// m_s h′ / (K_φf + K_φr − m_s g h′) (rigid tyres), rad per m/s².
    pub fn roll_gradient_rad_per_mps2(&self) -> f64 {
        crate::suspension::roll_gradient_rad_per_mps2(
            self.sprung_mass_kg,
            self.roll_arm_m(),
            self.roll_stiffness_n_m_per_rad(),
            self.gravity_mps2,
        )
    }

    /// Each axle's lateral load-transfer moment per lateral acceleration (ΔZ t, N m per
    /// m/s²) by the standard two-axle formula with rigid tyres: the elastic part m_s h′ shared
    /// by roll stiffness (with the gravity term), the geometric part through each roll centre
    /// (m_s by its weight share times the roll-centre height) and the unsprung part
    /// (m_u at the wheel-centre height). (front, rear).
    pub fn load_transfer_moments_nm_per_mps2(&self) -> (f64, f64) {
        let (m_s, h) = (self.sprung_mass_kg, self.roll_arm_m());
        let net = self.roll_stiffness_n_m_per_rad() - m_s * self.gravity_mps2 * h;
        let axle = |a: &AxleSuspension, weight_share: f64| {
            m_s * (a.roll_stiffness_n_m_per_rad * h / net + weight_share * a.roll_centre_height_m)
                + a.unsprung_mass_kg * a.unsprung_height_m
        };
        (
            axle(&self.front, self.front_weight_share),
            axle(&self.rear, 1.0 - self.front_weight_share),
        )
    }

    /// The front axle's share of the lateral load-transfer moment (the lateral load-transfer
    /// distribution for equal tracks), by [`Self::load_transfer_moments_nm_per_mps2`].
    pub fn front_load_transfer_share(&self) -> f64 {
        let (f, r) = self.load_transfer_moments_nm_per_mps2();
        f / (f + r)
    }
}

/// The compiled vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleModel {
    /// URDF robot name.
    pub name: String,
    /// Where the URDF came from.
    pub urdf_path: PathBuf,
    /// Where the parameters came from.
    pub params_path: PathBuf,
    /// Links; index 0 is the chassis (the URDF root).
    pub links: Vec<LinkModel>,
    /// Wheels in paper order.
    pub wheels: Vec<WheelModel>,
    /// Aerodynamic drag.
    pub aero: AeroParams,
    /// Battery.
    pub battery: BatteryParams,
    /// Friction brakes, if the parameter file has them.
    pub brakes: Option<BrakeSystem>,
    /// Each wheel's suspension, paper order (None: the wheel is rigid on its carrier).
    pub suspension: Vec<Option<WheelSuspension>>,
    /// The anti-roll bars.
    pub anti_roll_bars: Vec<AntiRollBar>,
    /// Gravity, m/s².
    pub gravity_mps2: f64,
    /// Movable URDF joints that are no wheel's spin or steering joint, locked at their zero:
    /// `(name, URDF type)`.
    pub locked_joints: Vec<(String, UrdfJointType)>,
    /// What the URDF reader dropped, as urdfdom drops it ([`Urdf::warnings`]).
    pub urdf_warnings: Vec<String>,
    /// What the tyres' `.tir` readers ignored ([`VehicleParams::notes`]).
    pub tyre_notes: Vec<String>,
}

/// How to load a vehicle besides its two files.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoadOptions {
    /// `key=value` overrides of the parameter file.
    pub overrides: Vec<String>,
    /// Folders to search for `package://` meshes before `ROS_PACKAGE_PATH` and the URDF's
    /// own folders.
    pub package_paths: Vec<PathBuf>,
}

/// Reads and parses a URDF file.
pub fn read_urdf(urdf: &Path) -> Result<Urdf, VehicleError> {
    let text = std::fs::read_to_string(urdf).map_err(|source| VehicleError::Io {
        file: urdf.to_path_buf(),
        source,
    })?;
    Urdf::parse(&text).map_err(|e| VehicleError::Parse {
        file: urdf.to_path_buf(),
        message: e.0,
    })
}

/// The parameter file beside a URDF: same path, `.toml` extension.
pub fn default_params_path(urdf: &Path) -> PathBuf {
    urdf.with_extension("toml")
}

impl VehicleModel {
    /// Loads a URDF and its parameter file (default: beside the URDF, `.toml`).
    pub fn load(urdf: &Path, params: Option<&Path>) -> Result<Self, VehicleError> {
        Self::load_with(urdf, params, &LoadOptions::default())
    }

    /// [`VehicleModel::load`] with overrides and mesh search folders.
    pub fn load_with(
        urdf: &Path,
        params: Option<&Path>,
        options: &LoadOptions,
    ) -> Result<Self, VehicleError> {
        let params_path = params.map_or_else(|| default_params_path(urdf), Path::to_path_buf);
        let robot = read_urdf(urdf)?;
        // The URDF's own defects first: a missing parameter file must not hide them.
        compile_links(&robot, ForwardAxis::PlusX).map_err(|e| e.in_file(urdf))?;
        let params = VehicleParams::load(&params_path, &options.overrides)?;
        Self::compile(&robot, urdf, &params, &params_path, &options.package_paths)
    }

    /// Compiles a parsed URDF with validated parameters; `package_paths` as in
    /// [`LoadOptions`].
    pub fn compile(
        robot: &Urdf,
        urdf_path: &Path,
        params: &VehicleParams,
        params_path: &Path,
        package_paths: &[PathBuf],
    ) -> Result<Self, VehicleError> {
        let mut links =
            compile_links(robot, params.forward_axis).map_err(|e| e.in_file(urdf_path))?;
        let files = Files {
            urdf: urdf_path,
            params: params_path,
        };
        let mut wheels = Vec::with_capacity(params.wheels.len());
        for (i, wp) in params.wheels.iter().enumerate() {
            let at = format!("wheels[{}]", i + 1);
            let wheel = compile_wheel(robot, &links, i + 1, wp, params, &at, files, package_paths)?;
            wheels.push(wheel);
        }
        // Every other movable joint is locked at its zero, as a fixed one.
        let mut locked_joints = Vec::new();
        for link in &mut links {
            if let Some(j) = &mut link.joint {
                if params
                    .wheels
                    .iter()
                    .any(|w| w.steer_joint.as_deref() == Some(&j.name))
                    && let Some((lower_rad, upper_rad)) = robot
                        .joints
                        .iter()
                        .find(|u| u.name == j.name)
                        .and_then(steer_limits)
                {
                    j.kind = JointKind::Steer {
                        lower_rad,
                        upper_rad,
                    };
                }
                let suspension = j.urdf_type == UrdfJointType::Prismatic
                    && params
                        .suspension
                        .values()
                        .any(|s| s.joints.contains(&j.name));
                if suspension {
                    j.kind = JointKind::Suspension;
                }
                let used = suspension
                    || params
                        .wheels
                        .iter()
                        .any(|w| w.joint == j.name || w.steer_joint.as_deref() == Some(&j.name));
                if j.urdf_type != UrdfJointType::Fixed && !used {
                    j.kind = JointKind::Fixed;
                    locked_joints.push((j.name.clone(), j.urdf_type));
                }
            }
        }
        let chassis = fixed_subtree_props(&links, 0);
        if !(chassis.mass_kg > 0.0 && chassis.inertia_kgm2.symmetric_eigenvalues().min() > 0.0) {
            return Err(FieldError::new(
                format!("link[{}].inertial", links[0].name),
                format!("{} kg", chassis.mass_kg),
                "the chassis (the root link and the links fixed to it) needs a mass and an inertia",
            )
            .in_file(urdf_path));
        }
        let mut model = Self {
            name: robot.name.clone(),
            urdf_path: urdf_path.to_path_buf(),
            params_path: params_path.to_path_buf(),
            links,
            wheels,
            aero: params.aero,
            battery: params.battery.clone(),
            brakes: None,
            suspension: Vec::new(),
            anti_roll_bars: Vec::new(),
            gravity_mps2: params.gravity_mps2,
            locked_joints,
            urdf_warnings: robot.warnings.clone(),
            tyre_notes: params.notes.clone(),
        };
        model.brakes = params.brakes.map(|b| {
            let front = model.front_wheels();
            BrakeSystem {
                params: b,
                torque_per_bar_nm: params
                    .wheels
                    .iter()
                    .zip(front)
                    .map(|(w, front)| {
                        w.brake_torque_per_bar_nm.unwrap_or(if front {
                            b.front_torque_per_bar_nm
                        } else {
                            b.rear_torque_per_bar_nm
                        })
                    })
                    .collect(),
            }
        });
        if model.static_wheel_loads_n().iter().any(|z| *z < 0.0) {
            return Err(FieldError::new(
                "link[chassis].inertial.origin",
                format!("{:?}", model.cog_cs().as_slice()),
                "the centre of gravity lies outside the wheels' support polygon",
            )
            .in_file(urdf_path));
        }
        model
            .compile_suspension(params, robot)
            .map_err(|e| e.in_file(params_path))?;
        Ok(model)
    }

    /// Each wheel's strut from `[suspension.NAME]` (preload from the statics unless given) and
    /// each group's anti-roll bar.
    fn compile_suspension(
        &mut self,
        params: &VehicleParams,
        robot: &Urdf,
    ) -> Result<(), FieldError> {
        let statics = self.static_wheel_loads_n();
        self.suspension = vec![None; self.wheels.len()];
        for (name, sp) in &params.suspension {
            let mut members = Vec::new();
            for joint in &sp.joints {
                let at = format!("suspension.{name}");
                let (i, urdf) = self.strut_of(joint, robot).map_err(|reason| {
                    FieldError::new(format!("{at}.joints"), format!("\"{joint}\""), reason)
                })?;
                if self.suspension[i].is_some() {
                    return Err(FieldError::new(
                        format!("{at}.joints"),
                        format!("\"{joint}\""),
                        format!("wheel {} has a strut already", i + 1),
                    ));
                }
                let limits = sp.travel_limits_m(&at, urdf.as_ref().and_then(|u| u.2))?;
                let sprung_load_n = statics[i]
                    - self.unsprung_props(i, urdf.as_ref().map(|u| u.0)).mass_kg
                        * self.gravity_mps2;
                let axis = match &urdf {
                    Some((_, axis, _)) => (*axis, Some(joint.clone())),
                    None => {
                        // The given axis less its component along the axle.
                        let w = &self.wheels[i];
                        let axle = self.links[w.link].pose_cs.rotation * w.axle_ls.into_inner();
                        let a = Vector3::from(sp.axis_cs);
                        let a = a - axle * axle.dot(&a);
                        if !(a.z.is_finite() && a.z >= STEER_AXIS_MIN_UP * a.norm()) {
                            return Err(FieldError::new(
                                format!("{at}.axis_cs"),
                                format!("{:?}", sp.axis_cs),
                                "less its component along the axle, the strut axis must be within 60° of the vertical",
                            ));
                        }
                        (a, None)
                    }
                };
                self.suspension[i] = Some(sp.wheel(name, sprung_load_n, limits, axis));
                members.push(i);
            }
            let bar = match (sp.anti_roll_bar_n_m_per_rad, sp.anti_roll_bar_n_per_m) {
                (Some(k), _) => Some(("anti_roll_bar_n_m_per_rad", k, true)),
                (_, Some(k)) => Some(("anti_roll_bar_n_per_m", k, false)),
                _ => None,
            };
            let Some((field, k, per_rad)) = bar else {
                continue;
            };
            let y = |i: usize| self.wheels[i].centre_cs.y;
            let [a, b] = match members[..] {
                [a, b] if y(a) * y(b) < 0.0 => [a, b],
                _ => {
                    return Err(FieldError::new(
                        format!("suspension.{name}.{field}"),
                        k,
                        format!(
                            "an anti-roll bar joins one wheel on each side of the centre line; the group holds {} wheel(s) at y = {:?} m",
                            members.len(),
                            members.iter().map(|&i| y(i)).collect::<Vec<_>>()
                        ),
                    ));
                }
            };
            let rate_n_per_m = if per_rad {
                k / (y(a) - y(b)).powi(2)
            } else {
                k
            };
            self.anti_roll_bars.push(AntiRollBar {
                wheels: [a, b],
                rate_n_per_m,
            });
        }
        Ok(())
    }

    /// This vehicle's wheels as [`crate::suspension::sized_for`] takes them.
    pub fn sizing_wheels(&self) -> Vec<crate::suspension::SizingWheel> {
        let statics = self.static_wheel_loads_n();
        self.wheels
            .iter()
            .enumerate()
            .map(|(i, w)| crate::suspension::SizingWheel {
                joint: w.joint.clone(),
                centre_cs: w.centre_cs,
                radius_m: w.radius_m,
                mass_kg: self.unsprung_mass_kg(i),
                static_load_n: statics[i],
                tyre_n_per_m: w.tyre.radial_stiffness_n_per_m,
            })
            .collect()
    }

    /// The wheel a `[suspension]` joint name holds, and for a URDF prismatic joint the link it
    /// moves, its axis in the chassis frame pointing up and its `<limit>` as travel (rebound,
    /// bump); an error says why the name holds no wheel.
    #[allow(clippy::type_complexity)]
    fn strut_of(
        &self,
        joint: &str,
        robot: &Urdf,
    ) -> Result<(usize, Option<(usize, Vector3<f64>, Option<(f64, f64)>)>), String> {
        if let Some(i) = self.wheels.iter().position(|w| w.joint == joint) {
            return Ok((i, None));
        }
        let spin: Vec<&str> = self.wheels.iter().map(|w| w.joint.as_str()).collect();
        let Some(link) = self
            .links
            .iter()
            .position(|l| l.joint.as_ref().is_some_and(|j| j.name == joint))
        else {
            return Err(format!(
                "no such joint: name a wheel's spin joint ({}) or a URDF prismatic joint above one",
                spin.join(", ")
            ));
        };
        let Some(j) = self.links[link]
            .joint
            .as_ref()
            .filter(|j| j.kind == JointKind::Suspension)
        else {
            return Err(
                "not a prismatic joint: a suspension joint of the URDF slides (revolute swing arms are not supported yet)"
                    .into(),
            );
        };
        let below: Vec<usize> = (0..self.wheels.len())
            .filter(|&i| self.ancestors(self.wheels[i].link).contains(&link))
            .collect();
        let [i] = below[..] else {
            return Err(format!(
                "holds {} wheels: a suspension joint carries exactly one",
                below.len()
            ));
        };
        let axis = self.links[link].pose_cs.rotation * j.axis.into_inner();
        if axis.z.abs() < STEER_AXIS_MIN_UP {
            return Err(format!(
                "its axis {:?} (chassis frame) is more than 60° from the vertical",
                axis.as_slice()
            ));
        }
        let sign = axis.z.signum();
        let limit = robot
            .joints
            .iter()
            .find(|u| u.name == joint)
            .and_then(|u| u.limit)
            .map(|(lo, hi)| if sign > 0.0 { (lo, hi) } else { (-hi, -lo) });
        Ok((i, Some((link, axis * sign, limit))))
    }

    /// The links from `link` up to the chassis, `link` first.
    fn ancestors(&self, link: usize) -> Vec<usize> {
        let mut out = vec![link];
        while let Some(p) = self.links[out[out.len() - 1]].parent {
            out.push(p);
        }
        out
    }

    /// Mass properties, in the chassis frame, of what moves with wheel `i` on its suspension:
    /// the subtree under `strut_link` (a URDF suspension joint's child), or the wheel's body.
    fn unsprung_props(&self, i: usize, strut_link: Option<usize>) -> MassProps {
        let top = strut_link.unwrap_or(self.wheels[i].link);
        let parts: Vec<MassProps> = (0..self.links.len())
            .filter(|&l| {
                if strut_link.is_some() {
                    self.ancestors(l).contains(&top)
                } else {
                    fixed_subtree(&self.links, top).iter().any(|(k, _)| *k == l)
                }
            })
            .map(|l| {
                self.links[l]
                    .mass_props()
                    .transformed(&self.links[l].pose_cs)
            })
            .collect();
        MassProps::combined(&parts)
    }

    /// The link a wheel's URDF suspension joint moves, if its strut is one.
    fn strut_link(&self, i: usize) -> Option<usize> {
        let name = self.suspension.get(i)?.as_ref()?.urdf_joint.as_ref()?;
        self.links
            .iter()
            .position(|l| l.joint.as_ref().is_some_and(|j| &j.name == name))
    }

    /// Whether any wheel is sprung.
    pub fn is_sprung(&self) -> bool {
        self.suspension.iter().any(Option::is_some)
    }

    /// Mass of wheel `i`'s body (its link and the links fixed to it), kg: the unsprung mass of
    /// a sprung wheel. A knuckle held rigid by the steering stays with the chassis.
    pub fn unsprung_mass_kg(&self, i: usize) -> f64 {
        self.unsprung_props(i, self.strut_link(i)).mass_kg
    }

    /// Suspension figures of the vehicle when every wheel is sprung (see
    /// [`SuspensionSummary`]).
    pub fn suspension_summary(&self) -> Option<SuspensionSummary> {
        let struts: Vec<&WheelSuspension> = self.suspension.iter().flatten().collect();
        if struts.len() != self.wheels.len() || struts.is_empty() {
            return None;
        }
        let g = self.gravity_mps2;
        let statics = self.static_wheel_loads_n();
        let total = self.total_mass_kg();
        let mut unsprung_moment = Vector3::zeros();
        let mut unsprung = 0.0;
        for i in 0..self.wheels.len() {
            let props = self.unsprung_props(i, self.strut_link(i));
            unsprung += props.mass_kg;
            unsprung_moment += props.com_m * props.mass_kg;
        }
        let sprung_mass_kg = total - unsprung;
        let sprung_cog_cs = (self.cog_cs() * total - unsprung_moment) / sprung_mass_kg;
        let front = self.front_wheels();
        let axle = |is_front: bool| {
            let members: Vec<usize> = (0..self.wheels.len())
                .filter(|&i| front[i] == is_front)
                .collect();
            let n = members.len().max(1) as f64;
            let mean = |f: &dyn Fn(usize) -> f64| members.iter().map(|&i| f(i)).sum::<f64>() / n;
            let y_mid = mean(&|i| self.wheels[i].centre_cs.y);
            let spring = |i: usize| {
                self.suspension[i]
                    .as_ref()
                    .map(|s| s.vertical_rate_n_per_m())
            };
            let bars: f64 = self
                .anti_roll_bars
                .iter()
                .filter(|b| members.contains(&b.wheels[0]))
                .map(|b| {
                    let [a, c] = b.wheels;
                    // Along the two struts: vertically, k a_z,a a_z,c.
                    let tilt: f64 = [a, c]
                        .iter()
                        .map(|&i| self.suspension[i].as_ref().map_or(1.0, |s| s.axis_cs.z))
                        .product();
                    b.rate_n_per_m
                        * tilt
                        * (self.wheels[a].centre_cs.y - self.wheels[c].centre_cs.y).powi(2)
                })
                .sum();
            let arm2 = |i: usize| (self.wheels[i].centre_cs.y - y_mid).powi(2);
            AxleSuspension {
                wheels: members.clone(),
                x_m: mean(&|i| self.wheels[i].centre_cs.x),
                track_m: members
                    .iter()
                    .map(|&i| (self.wheels[i].centre_cs.y - y_mid).abs() * 2.0)
                    .fold(0.0, f64::max),
                roll_stiffness_n_m_per_rad: members
                    .iter()
                    .map(|&i| spring(i).unwrap_or(0.0) * arm2(i))
                    .sum::<f64>()
                    + bars,
                tyre_roll_stiffness_n_m_per_rad: members
                    .iter()
                    .map(|&i| self.wheels[i].tyre.radial_stiffness_n_per_m * arm2(i))
                    .sum(),
                roll_centre_height_m: mean(&|i| {
                    self.suspension[i].as_ref().map_or(0.0, |s| {
                        roll_centre_height_m(self.wheels[i].centre_cs.y - y_mid, &s.axis_cs)
                    })
                }),
                ride_frequency_hz: mean(&|i| {
                    let Some(s) = &self.suspension[i] else {
                        return 0.0;
                    };
                    let w = &self.wheels[i];
                    let corner_kg = statics[i] / g - self.unsprung_mass_kg(i);
                    (s.ride_rate_n_per_m(w.tyre.radial_stiffness_n_per_m) / corner_kg).sqrt()
                        / (2.0 * std::f64::consts::PI)
                }),
                unsprung_mass_kg: members.iter().map(|&i| self.unsprung_mass_kg(i)).sum(),
                unsprung_height_m: mean(&|i| self.wheels[i].radius_m),
            }
        };
        let (front, rear) = (axle(true), axle(false));
        let ride = self.ride_height_m();
        let sprung_cog_height_m = ride + sprung_cog_cs.z;
        let along = ((sprung_cog_cs.x - rear.x_m) / (front.x_m - rear.x_m)).clamp(0.0, 1.0);
        let roll_axis_height_at_cog_m = rear.roll_centre_height_m
            + along * (front.roll_centre_height_m - rear.roll_centre_height_m);
        Some(SuspensionSummary {
            sprung_mass_kg,
            sprung_cog_cs,
            sprung_cog_height_m,
            roll_axis_height_at_cog_m,
            front_weight_share: along,
            front,
            rear,
            gravity_mps2: g,
        })
    }

    /// Total mass, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.links.iter().map(|l| l.mass_kg).sum()
    }

    /// Combined centre of gravity in the chassis frame, m.
    pub fn cog_cs(&self) -> Vector3<f64> {
        cog_of(&self.links)
    }

    /// Height of the chassis frame above flat ground with undeflected tyres (the mean wheel
    /// radius plus the mean wheel-centre height in the chassis frame, negated), m.
    pub fn ride_height_m(&self) -> f64 {
        let n = self.wheels.len() as f64;
        self.wheels
            .iter()
            .map(|w| w.radius_m - w.centre_cs.z)
            .sum::<f64>()
            / n
    }

    /// COG height above flat ground with undeflected tyres, m (h_g of Table A1).
    pub fn cog_height_m(&self) -> f64 {
        self.ride_height_m() + self.cog_cs().z
    }

    /// Static wheel loads Z_i from statics, N: force and moment balance about x and y with the
    /// wheels' ground points under their centres. For three wheels this is exact; with more it is
    /// the minimum-norm solution (equal tyre stiffness).
    pub fn static_wheel_loads_n(&self) -> Vec<f64> {
        let weight = self.total_mass_kg() * self.gravity_mps2;
        let cog = self.cog_cs();
        self.support_loads_n(weight, weight * cog.x, weight * cog.y)
    }

    /// Change of each wheel load per unit forward acceleration, N/(m/s²): the load transfer
    /// m h_g a over the wheelbase. For the three-wheel EV this is exactly the a-terms of (a1)/(a2):
    /// −m h_g/(2(l_f + l_r)) on each front wheel, +m h_g/(l_f + l_r) on the rear.
    pub fn load_transfer_n_per_mps2(&self) -> Vec<f64> {
        self.support_loads_n(0.0, -self.total_mass_kg() * self.cog_height_m(), 0.0)
    }

    /// [`support_loads_n`] at this vehicle's wheel centres.
    fn support_loads_n(&self, force_n: f64, moment_x_nm: f64, moment_y_nm: f64) -> Vec<f64> {
        let centres: Vec<Vector3<f64>> = self.wheels.iter().map(|w| w.centre_cs).collect();
        support_loads_n(&centres, force_n, moment_x_nm, moment_y_nm)
    }

    /// Whether each wheel (paper order) is ahead of the COG: a front wheel of
    /// [`Self::axle_geometry`] and of the brakes' front gain.
    pub fn front_wheels(&self) -> Vec<bool> {
        let cog_x = self.cog_cs().x;
        self.wheels.iter().map(|w| w.centre_cs.x > cog_x).collect()
    }

    /// Axle geometry for lateral studies: the front axle is the mean x of the wheels ahead of
    /// the COG, the rear axle that of the wheels behind it (a wheel exactly at the COG counts as
    /// rear); each track is the lateral spread of its axle's wheels (0 for a single wheel).
    pub fn axle_geometry(&self) -> AxleGeometry {
        let cog_x = self.cog_cs().x;
        let axle = |front: bool| {
            let ws: Vec<&WheelModel> = self
                .wheels
                .iter()
                .filter(|w| (w.centre_cs.x > cog_x) == front)
                .collect();
            let n = ws.len().max(1) as f64;
            let x = ws.iter().map(|w| w.centre_cs.x).sum::<f64>() / n;
            let y_max = ws
                .iter()
                .map(|w| w.centre_cs.y)
                .fold(f64::NEG_INFINITY, f64::max);
            let y_min = ws
                .iter()
                .map(|w| w.centre_cs.y)
                .fold(f64::INFINITY, f64::min);
            let track = if ws.is_empty() { 0.0 } else { y_max - y_min };
            (x, track)
        };
        let (front_x, front_track_m) = axle(true);
        let (rear_x, rear_track_m) = axle(false);
        AxleGeometry {
            wheelbase_m: front_x - rear_x,
            cog_to_front_axle_m: front_x - cog_x,
            cog_to_rear_axle_m: cog_x - rear_x,
            front_track_m,
            rear_track_m,
        }
    }

    /// The steering joint of wheel `i`, if it has one.
    pub fn steer_joint(&self, i: usize) -> Option<SteerJoint> {
        let w = self.wheels.get(i)?;
        w.steer_joint.as_ref()?;
        let link = self.links[w.link].parent?;
        let joint = self.links[link].joint.as_ref()?;
        let JointKind::Steer {
            lower_rad,
            upper_rad,
        } = joint.kind
        else {
            return None;
        };
        let up = (self.links[link].pose_cs.rotation * joint.axis.into_inner()).z;
        let sign = if up < 0.0 { -1.0 } else { 1.0 };
        let (lower_rad, upper_rad) = if sign > 0.0 {
            (lower_rad, upper_rad)
        } else {
            (-upper_rad, -lower_rad)
        };
        Some(SteerJoint {
            link,
            sign,
            lower_rad,
            upper_rad,
        })
    }

    /// Mass properties of the whole vehicle (all links, joints at zero) in the chassis frame.
    pub fn mass_props_cs(&self) -> MassProps {
        let parts: Vec<MassProps> = self
            .links
            .iter()
            .map(|l| l.mass_props().transformed(&l.pose_cs))
            .collect();
        MassProps::combined(&parts)
    }

    /// Mass properties of link `index` with the links fixed (or locked) to it: the body it
    /// makes in the simulation when its own joint is solved, in its frame.
    pub fn rigid_group_props(&self, index: usize) -> MassProps {
        fixed_subtree_props(&self.links, index)
    }

    /// Yaw moment of inertia I_z about the vertical axis through the COG, kg m² (links only:
    /// the rotors spin about the axles and add nothing about z).
    pub fn yaw_inertia_kgm2(&self) -> f64 {
        self.mass_props_cs().inertia_kgm2[(2, 2)]
    }

    /// The driven wheels (those with a motor), in paper order.
    pub fn driven_wheels(&self) -> impl Iterator<Item = &WheelModel> {
        self.wheels.iter().filter(|w| w.motor.is_some())
    }

    /// The entries of a per-wheel vector that belong to driven wheels.
    pub fn driven_only(&self, per_wheel: &[f64]) -> Vec<f64> {
        self.wheels
            .iter()
            .zip(per_wheel)
            .filter(|(w, _)| w.motor.is_some())
            .map(|(_, x)| *x)
            .collect()
    }

    /// Mean radius of the driven wheels, m: the one r of the paper's formulas.
    pub fn mean_driven_radius_m(&self) -> f64 {
        let (sum, n) = self
            .driven_wheels()
            .fold((0.0, 0usize), |(s, n), w| (s + w.radius_m, n + 1));
        if n == 0 { 0.0 } else { sum / n as f64 }
    }

    /// A copy with a payload (driver, cargo) of `payload_kg` added as a point mass at the
    /// current centre of gravity, so the COG stays where Table A1 puts it.
    pub fn with_payload(&self, payload_kg: f64) -> Result<Self, FieldError> {
        crate::error::check_non_negative("payload_kg", payload_kg)?;
        let mut out = self.clone();
        let cog = self.cog_cs();
        let chassis = &mut out.links[0];
        // The chassis and a point mass at the COG, merged in the chassis frame, then back in
        // the link frame.
        let in_cs = chassis.mass_props().transformed(&chassis.pose_cs);
        let merged = MassProps::combined(&[in_cs, MassProps::point(payload_kg, cog)])
            .transformed(&chassis.pose_cs.inverse());
        chassis.com_ls = merged.com_m;
        chassis.inertia_ls = merged.inertia_kgm2;
        chassis.mass_kg = merged.mass_kg;
        Ok(out)
    }
}

/// Combined centre of gravity of `links` in the chassis frame, m.
pub(crate) fn cog_of(links: &[LinkModel]) -> Vector3<f64> {
    let moment: Vector3<f64> = links
        .iter()
        .map(|l| (l.pose_cs * nalgebra::Point3::from(l.com_ls)).coords * l.mass_kg)
        .sum();
    moment / links.iter().map(|l| l.mass_kg).sum::<f64>()
}

/// Wheel loads at `centres` that balance a vertical force `force_n` and moments
/// `moment_x_nm` = Σ Z_i x_i, `moment_y_nm` = Σ Z_i y_i: the minimum-norm z = Aᵀ(AAᵀ)⁻¹b (equal
/// tyre stiffness); with collinear wheels (a single-track layout) only the force and
/// pitch-moment rows are independent.
pub fn support_loads_n(
    centres: &[Vector3<f64>],
    force_n: f64,
    moment_x_nm: f64,
    moment_y_nm: f64,
) -> Vec<f64> {
    let a = nalgebra::DMatrix::from_fn(3, centres.len(), |r, c| match r {
        0 => 1.0,
        1 => centres[c].x,
        _ => centres[c].y,
    });
    let b = nalgebra::DVector::from_vec(vec![force_n, moment_x_nm, moment_y_nm]);
    for rows in [3, 2, 1] {
        let a = a.rows(0, rows);
        if let Some(inv) = (a * a.transpose()).try_inverse() {
            return (a.transpose() * inv * b.rows(0, rows))
                .iter()
                .copied()
                .collect();
        }
    }
    vec![force_n / centres.len().max(1) as f64; centres.len()]
}

/// The role a URDF joint type starts with: continuous joints may be wheels' spin joints,
/// revolute ones steering joints; everything that ends up neither is locked (see
/// [`VehicleModel::locked_joints`]).
fn initial_kind(joint: &UrdfJoint) -> JointKind {
    match (joint.joint_type, steer_limits(joint)) {
        (UrdfJointType::Continuous, _) => JointKind::Spin,
        (_, Some((lower_rad, upper_rad))) => JointKind::Steer {
            lower_rad,
            upper_rad,
        },
        _ => JointKind::Fixed,
    }
}

/// The limits of a joint that can steer: a revolute one, or a continuous one with limits
/// (urdfdom keeps them; some steering hinges are written so).
pub(crate) fn steer_limits(joint: &UrdfJoint) -> Option<(f64, f64)> {
    match joint.joint_type {
        UrdfJointType::Revolute | UrdfJointType::Continuous => joint.limit,
        _ => None,
    }
}

/// Name of the massless link evsim puts above the URDF's root when its forward axis is not +x:
/// its frame is the chassis frame.
pub const TURNED_ROOT_LINK: &str = "evsim_chassis_frame";

/// The links, breadth-first from the root (link 0, the chassis frame). With a forward axis
/// other than +x, link 0 is [`TURNED_ROOT_LINK`] and the URDF's root hangs from it on a fixed
/// joint turned by [`ForwardAxis::root_yaw_rad`].
pub(crate) fn compile_links(
    robot: &Urdf,
    forward: ForwardAxis,
) -> Result<Vec<LinkModel>, FieldError> {
    // Every joint's links must exist (before the root is looked for, which a missing child
    // would confuse).
    for joint in &robot.joints {
        for (end, name) in [("parent", &joint.parent), ("child", &joint.child)] {
            if robot.link(name).is_none() {
                return Err(FieldError::new(
                    format!("joint[{}].{end}", joint.name),
                    format!("\"{name}\" (line {})", joint.line),
                    "no such link in the URDF",
                ));
            }
        }
    }
    // The root is the one link that is no joint's child.
    let roots: Vec<&UrdfLink> = robot
        .links
        .iter()
        .filter(|l| !robot.joints.iter().any(|j| j.child == l.name))
        .collect();
    let root = match roots.as_slice() {
        [root] => *root,
        _ => {
            let names: Vec<&str> = roots.iter().map(|l| l.name.as_str()).collect();
            return Err(FieldError::new(
                "robot.link",
                format!("roots {names:?}"),
                "exactly one root link (the chassis) is required: every other link must be a joint's child",
            ));
        }
    };
    let mut links = if forward == ForwardAxis::PlusX {
        vec![link_model(root, None, None, Isometry3::identity())?]
    } else {
        let turn = Isometry3::rotation(Vector3::z() * forward.root_yaw_rad());
        let frame = LinkModel {
            name: TURNED_ROOT_LINK.into(),
            mass_kg: 0.0,
            com_ls: Vector3::zeros(),
            inertia_ls: Matrix3::zeros(),
            parent: None,
            joint: None,
            pose_cs: Isometry3::identity(),
        };
        let joint = JointModel {
            name: format!("{TURNED_ROOT_LINK}_to_{}", root.name),
            kind: JointKind::Fixed,
            urdf_type: UrdfJointType::Fixed,
            origin: turn,
            axis: Vector3::x_axis(),
        };
        vec![frame, link_model(root, Some(0), Some(joint), turn)?]
    };
    // Breadth-first over the joint tree.
    let mut next = links.len() - 1;
    while next < links.len() {
        let parent_name = links[next].name.clone();
        let parent_pose = links[next].pose_cs;
        for joint in robot.joints.iter().filter(|j| j.parent == parent_name) {
            let Some(child) = robot.link(&joint.child) else {
                continue; // checked above
            };
            if links.iter().any(|l| l.name == child.name) {
                return Err(FieldError::new(
                    format!("joint[{}].child", joint.name),
                    format!("\"{}\" (line {})", child.name, joint.line),
                    "link has two parents",
                ));
            }
            let jm = JointModel {
                name: joint.name.clone(),
                kind: initial_kind(joint),
                urdf_type: joint.joint_type,
                origin: joint.origin,
                axis: Unit::try_new(Vector3::from(joint.axis), 1e-9)
                    .unwrap_or_else(Vector3::x_axis),
            };
            let pose = parent_pose * jm.origin;
            links.push(link_model(child, Some(next), Some(jm), pose)?);
        }
        next += 1;
    }
    if links.len() != robot.links.len() + usize::from(forward != ForwardAxis::PlusX) {
        let orphan = robot
            .links
            .iter()
            .find(|l| !links.iter().any(|m| m.name == l.name))
            .map_or(String::new(), |l| l.name.clone());
        return Err(FieldError::new(
            format!("link[{orphan}]"),
            "unconnected",
            "is not reachable from the root link (a joint cycle or a second tree)",
        ));
    }
    Ok(links)
}

fn link_model(
    link: &UrdfLink,
    parent: Option<usize>,
    joint: Option<JointModel>,
    pose_cs: Isometry3<f64>,
) -> Result<LinkModel, FieldError> {
    let at = format!("link[{}].inertial", link.name);
    let Some(inertial) = link.inertial.filter(|i| i.mass_kg != 0.0) else {
        // Massless (no <inertial>, or mass 0): a frame that carries nothing.
        return Ok(LinkModel {
            name: link.name.clone(),
            mass_kg: 0.0,
            com_ls: Vector3::zeros(),
            inertia_ls: Matrix3::zeros(),
            parent,
            joint,
            pose_cs,
        });
    };
    crate::error::check_positive(&format!("{at}.mass"), inertial.mass_kg)?;
    let [ixx, ixy, ixz, iyy, iyz, izz] = inertial.inertia_kgm2;
    let inertia_frame = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
    let rot = inertial.origin.rotation.to_rotation_matrix();
    let inertia_ls = rot * inertia_frame * rot.transpose();
    let eig = inertia_ls.symmetric_eigenvalues();
    // Positive semi-definite (a point mass is fine where it is merged into a body; a body's
    // own inertia is checked where it is built) and the triangle inequality.
    let sum: f64 = eig.iter().sum();
    let tol = 1e-9 * sum.abs().max(f64::MIN_POSITIVE);
    if !(eig.iter().all(|e| e.is_finite() && *e >= -tol)
        && eig.iter().all(|e| *e <= 0.5 * sum + tol))
    {
        return Err(FieldError::new(
            format!("{at}.inertia"),
            format!("principal moments {:.4?}", eig.as_slice()),
            "not a physical inertia (need >= 0 and each <= the sum of the other two)",
        ));
    }
    Ok(LinkModel {
        name: link.name.clone(),
        mass_kg: inertial.mass_kg,
        com_ls: inertial.origin.translation.vector,
        inertia_ls,
        parent,
        joint,
        pose_cs,
    })
}

/// The two source files, so each error names the one its field is in.
#[derive(Clone, Copy)]
struct Files<'a> {
    urdf: &'a Path,
    params: &'a Path,
}

/// Smallest lateral component of a wheel's spin axis in the chassis frame (8° of camber or toe).
pub(crate) const AXLE_MIN_LATERAL: f64 = 0.99;

/// The wheel's spin axis in the link frame, turned to point to the vehicle's left (+y) at zero
/// steer, or why it cannot be a wheel's.
pub(crate) fn left_axle_ls(
    link: &LinkModel,
    joint: &JointModel,
    raw_axis: [f64; 3],
) -> Result<Unit<Vector3<f64>>, FieldError> {
    if Vector3::from(raw_axis).norm() < 1e-9 {
        return Err(FieldError::new(
            format!("joint[{}].axis.xyz", joint.name),
            format!("{raw_axis:?}"),
            "zero axis: a spin joint needs the direction it turns about",
        ));
    }
    let axle_cs = link.pose_cs.rotation * joint.axis.into_inner();
    if axle_cs.y.abs() < AXLE_MIN_LATERAL {
        return Err(FieldError::new(
            format!("joint[{}].axis", joint.name),
            format!("{:.3?} (in the chassis frame)", axle_cs.as_slice()),
            "a wheel's spin axis must be lateral (±y of the chassis frame, whose +x is the parameter file's `forward_axis`: the root link's +x by default, REP 103)",
        ));
    }
    Ok(if axle_cs.y > 0.0 {
        joint.axis
    } else {
        -joint.axis
    })
}

/// A link and the links fixed to it (merged into one body): each index with its pose in the
/// link's frame, the link itself first.
fn fixed_subtree(links: &[LinkModel], index: usize) -> Vec<(usize, Isometry3<f64>)> {
    let mut out = vec![(index, Isometry3::identity())];
    let mut next = 0;
    while next < out.len() {
        let (at, pose) = out[next];
        for (i, l) in links.iter().enumerate() {
            if l.parent == Some(at)
                && let Some(j) = l.joint.as_ref().filter(|j| j.kind == JointKind::Fixed)
            {
                out.push((i, pose * j.origin));
            }
        }
        next += 1;
    }
    out
}

/// Mass properties of a link and the links fixed to it (merged into one body), in its frame.
pub(crate) fn fixed_subtree_props(links: &[LinkModel], index: usize) -> MassProps {
    let parts: Vec<MassProps> = fixed_subtree(links, index)
        .into_iter()
        .map(|(i, pose)| links[i].mass_props().transformed(&pose))
        .collect();
    MassProps::combined(&parts)
}

/// Why a wheel shape of radius `radius_m` centred at `centre_ls` (wheel link frame) cannot be
/// simulated, if it cannot: evsim puts the wheel's contact under the spin joint's origin, so the
/// shape must be centred on the axle (1 mm) and at most one radius along it. A joint at the
/// wheel's inner face (pybullet's racecar: 2.25 cm at r = 5 cm; Hello Robot's Stretch: 4 cm at
/// 5.08 cm) moves the contact that far across the tyre, and the track by twice that.
pub(crate) fn off_centre(
    centre_ls: &Vector3<f64>,
    axle_ls: &Unit<Vector3<f64>>,
    radius_m: f64,
) -> Option<String> {
    let along = axle_ls.dot(centre_ls);
    let across = (centre_ls - axle_ls.into_inner() * along).norm();
    (along.abs() > radius_m.abs() || across > WHEEL_CENTRE_TOLERANCE_M).then(|| {
        format!(
            "the wheel's round shape is centred {along:.4} m along and {across:.4} m across the axle from its spin joint; evsim puts the wheel's contact under the joint (at most one radius along the axle, 1 mm across)"
        )
    })
}

/// How far across the axle a wheel's round shape may sit from its spin joint, m.
const WHEEL_CENTRE_TOLERANCE_M: f64 = 1e-3;

/// The wheel radius from the link's geometry: the first `<collision>` (then `<visual>`)
/// cylinder whose axis is the spin axis, sphere, or mesh (half its mean extent across the
/// axle, from the bounds of its vertices with `scale` and the shape's origin applied). Returns the radius and a description of the shape used.
pub(crate) fn geometry_radius_m(
    robot: &Urdf,
    links: &[LinkModel],
    index: usize,
    axle_ls: &Unit<Vector3<f64>>,
    urdf_path: &Path,
    package_paths: &[PathBuf],
) -> Result<(f64, String, Vector3<f64>), String> {
    // The wheel link's shapes and those of the links fixed to it (a tyre on a hub), each in
    // the wheel link's frame.
    let parts: Vec<(&UrdfLink, Isometry3<f64>)> = fixed_subtree(links, index)
        .into_iter()
        .filter_map(|(i, pose)| robot.link(&links[i].name).map(|l| (l, pose)))
        .collect();
    let mut refused = Vec::new();
    for kind in ["collision", "visual"] {
        let mut found: Vec<(f64, String, Vector3<f64>)> = Vec::new();
        let shapes = parts.iter().flat_map(|(link, pose)| {
            let list = if kind == "collision" {
                &link.collisions
            } else {
                &link.visuals
            };
            list.iter().map(move |shape| (*pose * shape.origin, shape))
        });
        for (origin, shape) in shapes {
            let at = format!("<{kind}> line {}", shape.line);
            match &shape.geometry {
                Geometry::Cylinder { radius_m, .. } => {
                    let axis_ls = origin.rotation * Vector3::z();
                    if axis_ls.dot(axle_ls).abs() >= AXLE_MIN_LATERAL {
                        found.push((
                            *radius_m,
                            format!("{kind} cylinder (line {})", shape.line),
                            origin.translation.vector,
                        ));
                        continue;
                    }
                    refused.push(format!("{at}: a cylinder whose axis is not the spin axis"));
                }
                Geometry::Sphere { radius_m } => {
                    found.push((
                        *radius_m,
                        format!("{kind} sphere (line {})", shape.line),
                        origin.translation.vector,
                    ));
                }
                Geometry::Mesh { filename, scale } => {
                    let mesh = crate::mesh::resolve(filename, urdf_path, package_paths)
                        .and_then(|p| crate::mesh::vertices(&p).map(|v| (p, v)));
                    match mesh {
                        Ok((path, vertices)) => {
                            // Half the mean extent across the axle, in two directions
                            // perpendicular to it.
                            let a = axle_ls.into_inner();
                            let u = a
                                .cross(&Vector3::x())
                                .try_normalize(1e-6)
                                .unwrap_or_else(|| a.cross(&Vector3::y()).normalize());
                            let dirs = [u, a.cross(&u)];
                            let mut lo = [f64::INFINITY; 2];
                            let mut hi = [f64::NEG_INFINITY; 2];
                            let mut box_lo = Vector3::repeat(f64::INFINITY);
                            let mut box_hi = Vector3::repeat(f64::NEG_INFINITY);
                            for v in &vertices {
                                let p = origin
                                    * nalgebra::Point3::new(
                                        v[0] * scale[0],
                                        v[1] * scale[1],
                                        v[2] * scale[2],
                                    );
                                box_lo = box_lo.inf(&p.coords);
                                box_hi = box_hi.sup(&p.coords);
                                for k in 0..2 {
                                    let x = dirs[k].dot(&p.coords);
                                    lo[k] = lo[k].min(x);
                                    hi[k] = hi[k].max(x);
                                }
                            }
                            let r = (hi[0] - lo[0] + hi[1] - lo[1]) / 4.0;
                            found.push((
                                r,
                                format!("{kind} mesh {} (line {})", path.display(), shape.line),
                                (box_lo + box_hi) / 2.0,
                            ));
                        }
                        Err(e) => refused.push(format!("{at}: mesh \"{filename}\": {e}")),
                    }
                }
                Geometry::Box { .. } => refused.push(format!("{at}: a box")),
            }
        }
        // The largest round shape: a hub or a rim listed before the tyre is not the wheel.
        if let Some(best) = found
            .into_iter()
            .reduce(|a, b| if b.0 > a.0 { b } else { a })
        {
            return Ok(best);
        }
    }
    Err(if refused.is_empty() {
        "no <collision> or <visual> geometry to take the radius from: give the wheel's `radius_m` in the parameter file".into()
    } else {
        format!(
            "no round geometry gives the radius ({}): give the wheel's `radius_m` in the parameter file",
            refused.join("; ")
        )
    })
}

#[allow(clippy::too_many_arguments)]
fn compile_wheel(
    robot: &Urdf,
    links: &[LinkModel],
    number: usize,
    wp: &crate::params::WheelParams,
    params: &VehicleParams,
    at: &str,
    files: Files,
    package_paths: &[PathBuf],
) -> Result<WheelModel, VehicleError> {
    let in_params = |e: FieldError| e.in_file(files.params);
    let in_urdf = |e: FieldError| e.in_file(files.urdf);
    let link_index = links
        .iter()
        .position(|l| l.joint.as_ref().is_some_and(|j| j.name == wp.joint))
        .ok_or_else(|| {
            FieldError::new(
                format!("{at}.joint"),
                format!("\"{}\"", wp.joint),
                format!("no such joint in the URDF; joints: {}", joint_names(robot)),
            )
        })
        .map_err(in_params)?;
    let link = &links[link_index];
    let Some(joint) = link.joint.as_ref() else {
        return Err(in_params(FieldError::new(
            format!("{at}.joint"),
            &wp.joint,
            "is the root link",
        )));
    };
    let urdf_joint = robot.joints.iter().find(|j| j.name == wp.joint);
    if joint.kind != JointKind::Spin {
        return Err(in_urdf(FieldError::new(
            format!("joint[{}].type", wp.joint),
            format!(
                "{} (line {})",
                joint.urdf_type.name(),
                urdf_joint.map_or(0, |j| j.line)
            ),
            "a wheel's spin joint must be `continuous`",
        )));
    }
    let raw_axis = urdf_joint.map_or([0.0; 3], |j| j.axis);
    let axle_ls = left_axle_ls(link, joint, raw_axis).map_err(in_urdf)?;
    if let Some(steer) = &wp.steer_joint {
        let parent_joint = link
            .parent
            .and_then(|p| links[p].joint.as_ref())
            .filter(|j| &j.name == steer);
        let limits = robot
            .joints
            .iter()
            .find(|u| &u.name == steer)
            .and_then(steer_limits);
        match (parent_joint, limits) {
            (Some(j), Some((lower_rad, upper_rad))) => {
                let knuckle = link.parent.unwrap_or(0);
                let axis_cs = links[knuckle].pose_cs.rotation * j.axis.into_inner();
                if axis_cs.z.abs() < STEER_AXIS_MIN_UP {
                    return Err(in_urdf(FieldError::new(
                        format!("joint[{steer}].axis"),
                        format!("{:?} (in the chassis frame)", axis_cs.as_slice()),
                        "a steering axis must be within 60° of the vertical",
                    )));
                }
                if !(lower_rad.is_finite()
                    && upper_rad.is_finite()
                    && lower_rad <= 0.0
                    && 0.0 <= upper_rad)
                {
                    return Err(in_urdf(FieldError::new(
                        format!("joint[{steer}].limit"),
                        format!("lower {lower_rad}, upper {upper_rad}"),
                        "a steering joint needs finite limits with lower <= 0 <= upper",
                    )));
                }
            }
            _ => {
                return Err(in_params(FieldError::new(
                    format!("{at}.steer_joint"),
                    format!("\"{steer}\""),
                    "must be the revolute joint (or continuous joint with limits) directly above the wheel's spin joint",
                )));
            }
        }
    }
    let radius_m = match wp.radius_m {
        Some(r) => r, // validated with the parameter file
        None => {
            let found = geometry_radius_m(
                robot,
                links,
                link_index,
                &axle_ls,
                files.urdf,
                package_paths,
            );
            let (r, source, centre) = found.map_err(|reason| {
                in_urdf(FieldError::new(
                    format!("link[{}].geometry", link.name),
                    "no wheel radius",
                    reason,
                ))
            })?;
            if let Some(reason) = off_centre(&centre, &axle_ls, r) {
                return Err(in_urdf(FieldError::new(
                    format!("link[{}].geometry", link.name),
                    source,
                    reason,
                )));
            }
            // `collision cylinder (line 57)` names the field link[..].collision.cylinder.radius.
            let mut words = source.split_whitespace();
            let (kind, shape) = (words.next().unwrap_or(""), words.next().unwrap_or(""));
            if !(r.is_finite() && r > 0.0) {
                return Err(in_urdf(FieldError::new(
                    format!("link[{}].{kind}.{shape}.radius", link.name),
                    format!("{r} ({source})"),
                    "a wheel radius must be a finite number > 0",
                )));
            }
            r
        }
    };
    let body = fixed_subtree_props(links, link_index);
    let wheel_inertia_kgm2 = axle_ls.dot(&(body.inertia_kgm2 * axle_ls.into_inner()));
    if !(body.mass_kg > 0.0 && wheel_inertia_kgm2 > 0.0) {
        return Err(in_urdf(FieldError::new(
            format!("link[{}].inertial", link.name),
            format!(
                "mass {} kg, inertia about the axle {wheel_inertia_kgm2} kg m²",
                body.mass_kg
            ),
            "a wheel needs a mass and an inertia about its axle (> 0)",
        )));
    }
    let off_axis = body.com_m - axle_ls.into_inner() * axle_ls.dot(&body.com_m);
    if off_axis.norm() > 1e-6 {
        return Err(in_urdf(FieldError::new(
            format!("link[{}].inertial.origin", link.name),
            format!("{:?}", body.com_m.as_slice()),
            "a wheel's centre of mass must lie on its spin axis",
        )));
    }
    let motor = wp
        .motor
        .as_ref()
        .map(|name| (name.clone(), params.motors[name].clone()));
    Ok(WheelModel {
        number,
        joint: wp.joint.clone(),
        link: link_index,
        steer_joint: wp.steer_joint.clone(),
        radius_m,
        gear_ratio: wp.gear_ratio,
        motor,
        tyre_name: wp.tyre.clone(),
        tyre: params.tyres[&wp.tyre].clone(),
        wheel_inertia_kgm2,
        centre_cs: link.pose_cs.translation.vector,
        axle_ls,
    })
}

fn joint_names(robot: &Urdf) -> String {
    robot
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    // Table A1 and the appendix, typed from the paper (not read from the model files).
    const M: f64 = 350.0;
    const LF: f64 = 0.678;
    const LR: f64 = 1.039;
    const HG: f64 = 0.65;
    const G: f64 = 9.81;

    fn preset() -> VehicleModel {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        match VehicleModel::load(&dir.join("three_wheel_ev.urdf"), None) {
            Ok(m) => m,
            Err(e) => panic!("preset does not load: {e}"),
        }
    }

    #[test]
    fn preset_matches_table_a1() {
        let m = preset();
        assert!((m.total_mass_kg() - M).abs() < 1e-9);
        let cog = m.cog_cs();
        // l_f behind the front axle (the chassis frame's origin), on the centre line, h_g up.
        assert!((cog.x + LF).abs() < 1e-5, "cog x {}", cog.x);
        assert!(cog.y.abs() < 1e-12);
        assert!((m.cog_height_m() - HG).abs() < 1e-5);
        assert!((m.wheels[2].centre_cs.x.abs() - (LF + LR)).abs() < 1e-12);
        let r = [0.27; 3];
        let jw = [0.6847, 0.6847, 1.055];
        let jm = [0.060, 0.060, 0.096];
        let g = [1.0, 1.0, 5.033];
        for (i, w) in m.wheels.iter().enumerate() {
            assert_eq!(w.number, i + 1);
            assert!((w.radius_m - r[i]).abs() < 1e-12);
            assert!((w.wheel_inertia_kgm2 - jw[i]).abs() < 1e-12);
            assert!((w.spin_inertia_kgm2() - (jw[i] + g[i] * g[i] * jm[i])).abs() < 1e-12);
            // Eq. (5): J_eq = J_m + G⁻² J_w.
            assert!((w.equivalent_inertia_kgm2() - (jm[i] + jw[i] / (g[i] * g[i]))).abs() < 1e-12);
        }
        assert_eq!(m.wheels[0].joint, "spin_fl");
        assert!(m.wheels[0].centre_cs.y > 0.0 && m.wheels[1].centre_cs.y < 0.0);
    }

    #[test]
    fn static_loads_match_a1_a2_at_rest() {
        let z = preset().static_wheel_loads_n();
        let l = LF + LR;
        let front = M * LR * G / (2.0 * l);
        let rear = M * LF * G / l;
        // The URDF rounds the chassis COM to 1 µm, so agreement is to ~1e-6 relative.
        assert!(
            (z[0] / front - 1.0).abs() < 1e-5 && (z[1] / front - 1.0).abs() < 1e-5,
            "{z:?}"
        );
        assert!((z[2] / rear - 1.0).abs() < 1e-5, "{z:?}");
    }

    #[test]
    fn load_transfer_matches_the_a_terms_of_a1_a2() {
        let dz = preset().load_transfer_n_per_mps2();
        let l = LF + LR;
        assert!((dz[0] / (-M * HG / (2.0 * l)) - 1.0).abs() < 1e-5, "{dz:?}");
        assert!((dz[1] - dz[0]).abs() < 1e-9);
        assert!((dz[2] / (M * HG / l) - 1.0).abs() < 1e-5, "{dz:?}");
    }

    #[test]
    fn payload_keeps_the_cog() {
        let m = preset();
        let p = match m.with_payload(80.0) {
            Ok(p) => p,
            Err(e) => panic!("{e}"),
        };
        assert!((p.total_mass_kg() - (M + 80.0)).abs() < 1e-9);
        assert!((p.cog_cs() - m.cog_cs()).norm() < 1e-9);
        // The chassis inertia grows by the parallel-axis terms, so it stays physical.
        assert!(p.links[0].inertia_ls[(1, 1)] > m.links[0].inertia_ls[(1, 1)]);
        assert!(m.with_payload(-1.0).is_err());
    }

    /// A ROS-style cart: massless `base_footprint` root, a lidar on a continuous joint, a
    /// continuous steering hinge with limits, a right wheel whose axis points right, a sphere
    /// rear wheel; the root's +y forward.
    #[test]
    fn ros_style_urdf_compiles_with_locked_joints_and_turned_axes() {
        let inertial = |m: f64, i: f64| {
            format!(
                "<inertial><mass value=\"{m}\"/><inertia ixx=\"{i}\" ixy=\"0\" ixz=\"0\" iyy=\"{i}\" iyz=\"0\" izz=\"{i}\"/></inertial>"
            )
        };
        let cyl = "<collision><origin rpy=\"0 1.5708 0\"/><geometry><cylinder radius=\"0.3\" length=\"0.2\"/></geometry></collision>";
        // Root +y forward: the wheels spin about the root's x; the front is at +y.
        let urdf = format!(
            "<robot name=\"cart\"><link name=\"base_footprint\"/>\
             <link name=\"body\">{}</link>\
             <joint name=\"fp\" type=\"fixed\"><parent link=\"base_footprint\"/><child link=\"body\"/><origin xyz=\"0 0 0.3\"/></joint>\
             <link name=\"lidar\">{}</link>\
             <joint name=\"lidar_spin\" type=\"continuous\"><parent link=\"body\"/><child link=\"lidar\"/><origin xyz=\"0 0 0.5\"/><axis xyz=\"0 0 1\"/></joint>\
             <link name=\"hinge\">{}</link>\
             <joint name=\"steer\" type=\"continuous\"><parent link=\"body\"/><child link=\"hinge\"/><origin xyz=\"-0.4 0.8 0\"/><axis xyz=\"0 0 1\"/><limit lower=\"-0.5\" upper=\"0.5\" effort=\"1\" velocity=\"1\"/></joint>\
             <link name=\"w_left\">{}{cyl}</link>\
             <joint name=\"left\" type=\"continuous\"><parent link=\"hinge\"/><child link=\"w_left\"/><axis xyz=\"-1 0 0\"/></joint>\
             <link name=\"w_right\">{}{cyl}</link>\
             <joint name=\"right\" type=\"continuous\"><parent link=\"body\"/><child link=\"w_right\"/><origin xyz=\"0.4 0.8 0\"/><axis xyz=\"1 0 0\"/></joint>\
             <link name=\"w_rear\">{}<visual><geometry><sphere radius=\"0.3\"/></geometry></visual></link>\
             <joint name=\"rear\" type=\"continuous\"><parent link=\"body\"/><child link=\"w_rear\"/><origin xyz=\"0 -0.8 0\"/><axis xyz=\"1 0 0\"/></joint>\
             </robot>",
            inertial(100.0, 10.0),
            inertial(1.0, 0.01),
            inertial(1.0, 0.01),
            inertial(10.0, 0.4),
            inertial(10.0, 0.4),
            inertial(10.0, 0.4),
        );
        let robot = Urdf::parse(&urdf).unwrap_or_else(|e| panic!("{e}"));
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        let mut params = VehicleParams::load(&dir.join("three_wheel_ev.toml"), &[])
            .unwrap_or_else(|e| panic!("{e}"));
        params.forward_axis = ForwardAxis::PlusY;
        for (w, (joint, steer)) in
            params
                .wheels
                .iter_mut()
                .zip([("left", Some("steer")), ("right", None), ("rear", None)])
        {
            w.joint = joint.into();
            w.steer_joint = steer.map(String::from);
        }
        let m = VehicleModel::compile(&robot, Path::new("cart.urdf"), &params, &dir, &[])
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.links[0].name, TURNED_ROOT_LINK);
        assert_eq!(
            m.locked_joints,
            vec![("lidar_spin".to_string(), UrdfJointType::Continuous)]
        );
        // Front-left, front-right, rear in the chassis frame; every axle points left.
        let centres: Vec<[f64; 2]> = m
            .wheels
            .iter()
            .map(|w| {
                let c = w.centre_cs;
                [(c.x * 1e6).round() / 1e6, (c.y * 1e6).round() / 1e6]
            })
            .collect();
        assert_eq!(centres, [[0.8, 0.4], [0.8, -0.4], [-0.8, 0.0]]);
        for w in &m.wheels {
            let axle_cs = m.links[w.link].pose_cs.rotation * w.axle_ls.into_inner();
            assert!(axle_cs.y > 0.999, "wheel {} axle {axle_cs:?}", w.number);
            assert!((w.radius_m - 0.3).abs() < 1e-12);
        }
        assert!(matches!(
            m.steer_joint(0),
            Some(SteerJoint { lower_rad, upper_rad, .. }) if lower_rad == -0.5 && upper_rad == 0.5
        ));
        // The massless root stays massless with no payload, and statics carry the weight.
        let z = m
            .with_payload(0.0)
            .unwrap_or_else(|e| panic!("{e}"))
            .static_wheel_loads_n();
        assert!((z.iter().sum::<f64>() - 132.0 * G).abs() < 1e-9, "{z:?}");
    }
}
