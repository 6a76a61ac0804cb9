//! The rapier3d-f64 scene of one vehicle: the URDF's link tree rooted at the chassis (impulse
//! joints, or one reduced-coordinate multibody that cannot drift) over a fixed ground collider.
//! Tyre forces, motor torques and drag are applied as external forces every step; wheels have no
//! rapier contacts.

use evsim_road::profile::RoadProfile;
use evsim_tyre::{
    ContactKinematics, TransientSlip, TyreForces, radial_force, rolling_resistance_moment_nm,
};
use evsim_vehicle::error::check_non_negative;
use evsim_vehicle::{FieldError, JointKind, MassProps, SteerJoint, VehicleModel, WheelModel};
use nalgebra::{Isometry3, Matrix3, Vector3};
use rapier3d_f64::parry::query::Ray;
use rapier3d_f64::prelude::*;
use std::sync::Arc;

/// Road heights per wheel radius along a wheel's heading, for its contact on a road profile.
pub const ENVELOPE_SAMPLES_PER_RADIUS: usize = 32;

/// Samples each side of the wheel centre within which the disc's envelope is found (r: an
/// obstacle as tall as the radius is touched where it first reaches the disc).
const ENVELOPE_REACH_SAMPLES: usize = 32;

/// Half the contact patch over which the road is averaged, in samples of r/32: 0.25 r (67 mm
/// for a 0.27 m wheel).
pub const PATCH_SAMPLES: usize = 8;

/// Half the width over which the road's lateral slope under a wheel is measured, m.
pub const LATERAL_SLOPE_HALF_WIDTH_M: f64 = 0.05;

/// Half-extent of the road box in x and y, m: 1000 km each way from the origin.
const ROAD_HALF_EXTENT_M: f64 = 1.0e6;

/// nalgebra → glam vector.
pub fn to_glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

fn pose_of(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        to_glam(&iso.translation.vector),
        Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

fn matrix_of(m: &Matrix3<f64>) -> Matrix {
    Matrix::from_cols(
        Vector::new(m[(0, 0)], m[(1, 0)], m[(2, 0)]),
        Vector::new(m[(0, 1)], m[(1, 1)], m[(2, 1)]),
        Vector::new(m[(0, 2)], m[(1, 2)], m[(2, 2)]),
    )
}

/// Rotation taking the x axis onto `axis` (rapier's revolute joints turn about their frame's x).
fn align_x(axis: Vector) -> Rotation {
    Rotation::from_rotation_arc(Vector::X, axis.normalize())
}

/// How the joints are solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointFormulation {
    /// rapier impulse joints: constraints between free bodies, solved iteratively. About 2x
    /// faster; the joints separate by about 10 micrometres (reported in every summary).
    #[default]
    Impulse,
    /// One rapier multibody in reduced coordinates: the joints cannot separate at all.
    Multibody,
}

/// How the URDF's steering joints are simulated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SteeringJoints {
    /// Each knuckle is rigid at zero steer: it is merged into its parent body (mass, centre of
    /// mass and inertia added), which takes its body and its joint out of rapier's solver. The
    /// default of a run that does not steer.
    Rigid,
    /// Each knuckle is merged as with `rigid`, and the wheel's spin joint frame on the carrier
    /// is turned about the steer axis to the commanded road-wheel angle every step: an ideal
    /// position-controlled steering (the actuator's rate limit and lag are in the steering
    /// system before it). Same bodies and joints as `rigid`; the knuckle's own yaw inertia
    /// (0.01 kg m² each in the preset) stays with the chassis. The default of a run that steers.
    Kinematic,
    /// Each knuckle is its own body on a revolute joint, held at the commanded angle by a
    /// position servo (`steer_stiffness_nm_per_rad`, `steer_damping_nms_per_rad`), so the
    /// steering torque is resisted by a finite stiffness. Use it with `solver_iterations = 4`:
    /// with one, these joints separate by up to 0.3 mm over an NEDC.
    Servo,
}

/// Physics settings that are not vehicle properties.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSettings {
    /// Joint formulation (default `impulse`).
    #[serde(default)]
    pub joints: JointFormulation,
    /// Keep the chassis in the x–z plane (no lateral motion, roll or yaw; pitch and heave stay
    /// free), as the paper's longitudinal model. Default false: full 3D. Without a driver that
    /// steers, a vehicle whose rear wheel spins on ice loses its lateral grip (combined slip) and
    /// spins out, which the paper's tests do not study.
    #[serde(default)]
    pub longitudinal_only: bool,
    /// Steering joints: `rigid`, `kinematic` or `servo` (default: `rigid` for a run that does
    /// not steer, `kinematic` for one that does).
    #[serde(default)]
    pub steering: Option<SteeringJoints>,
    /// rapier solver iterations (its internal substeps) per physics step, >= 1. Default: 1 with
    /// impulse joints (4 for a URDF with suspension joints, see
    /// [`PhysicsSettings::solver_iterations_for`]), 4 (rapier's own default) with the multibody. For the impulse joints of
    /// this jointed tree without contacts one is enough: in the eleven runs of `evsim reproduce
    /// all` the energy agrees with 4 iterations to 3·10⁻⁷ (1·10⁻⁴ for Methods 1 and 2, whose
    /// low-speed limit cycle amplifies any difference) and the joints separate by at most 13 µm
    /// (0.8 µm with 4), at half the cost. The multibody's energy moves by 6·10⁻⁴ between 1 and
    /// 4 iterations, so it keeps 4.
    #[serde(default)]
    pub solver_iterations: Option<usize>,
    /// Physics sub-steps per control period (default 1).
    #[serde(default = "one")]
    pub substeps: u32,
    /// Stiffness of the position servo that holds a steering joint at its command when
    /// `steering = "servo"`, N m/rad (default 2e4).
    #[serde(default = "steer_stiffness")]
    pub steer_stiffness_nm_per_rad: f64,
    /// Damping of that servo, N m s/rad (default 400).
    #[serde(default = "steer_damping")]
    pub steer_damping_nms_per_rad: f64,
}

fn one() -> u32 {
    1
}
fn steer_stiffness() -> f64 {
    2.0e4
}
fn steer_damping() -> f64 {
    400.0
}

impl PhysicsSettings {
    /// The solver iterations in effect: as set, else 1 for impulse joints and 4 for the
    /// multibody.
    pub fn solver_iterations(&self) -> usize {
        self.solver_iterations.unwrap_or(match self.joints {
            JointFormulation::Impulse => 1,
            JointFormulation::Multibody => 4,
        })
    }

    /// The solver iterations in effect for `model`: as [`Self::solver_iterations`], but 4 by
    /// default with impulse joints when the URDF's own suspension joints put a second joint
    /// between the chassis and a wheel (with one iteration such a chain gives way: a steady
    /// turn rolls 3 % more per lateral acceleration than with four).
    pub fn solver_iterations_for(&self, model: &VehicleModel) -> usize {
        let chains = model.links.iter().any(|l| {
            l.joint
                .as_ref()
                .is_some_and(|j| j.kind == JointKind::Suspension)
        });
        match (self.solver_iterations, self.joints) {
            (None, JointFormulation::Impulse) if chains => 4,
            _ => self.solver_iterations(),
        }
    }

    /// The steering joints in effect for a run that steers (`steers`) or not.
    pub fn steering_joints(&self, steers: bool) -> SteeringJoints {
        self.steering.unwrap_or(if steers {
            SteeringJoints::Kinematic
        } else {
            SteeringJoints::Rigid
        })
    }

    /// Checks the values (`field` prefix `physics`).
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.solver_iterations == Some(0) {
            return Err(FieldError::new(
                "physics.solver_iterations",
                0,
                "must be >= 1",
            ));
        }
        if self.substeps == 0 {
            return Err(FieldError::new("physics.substeps", 0, "must be >= 1"));
        }
        check_non_negative(
            "physics.steer_stiffness_nm_per_rad",
            self.steer_stiffness_nm_per_rad,
        )?;
        check_non_negative(
            "physics.steer_damping_nms_per_rad",
            self.steer_damping_nms_per_rad,
        )
    }
}

impl Default for PhysicsSettings {
    fn default() -> Self {
        Self {
            joints: JointFormulation::default(),
            longitudinal_only: false,
            steering: None,
            solver_iterations: None,
            substeps: one(),
            steer_stiffness_nm_per_rad: steer_stiffness(),
            steer_damping_nms_per_rad: steer_damping(),
        }
    }
}

/// What the tyre of one wheel sees and produces in a step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WheelContact {
    /// Penetration of the undeformed wheel circle into the ground, m (0 when airborne).
    pub penetration_m: f64,
    /// Vertical (radial) force Z_i, N.
    pub fz_n: f64,
    /// Longitudinal and lateral forces and slips.
    pub forces: TyreForces,
    /// Contact point x in the world, m.
    pub contact_x_ws_m: f64,
    /// Contact point y in the world, m.
    pub contact_y_ws_m: f64,
    /// Road friction used.
    pub mu: f64,
    /// Friction-brake torque on the wheel about its axle, N m (its reaction is on the
    /// carrier): opposes the wheel's spin relative to the carrier, or holds it (0 without brakes).
    pub brake_torque_nm: f64,
    /// Whether the brake held the wheel to its carrier in the step (static friction).
    pub brake_held: bool,
}

/// The one input of a world step besides the road: what the actuators apply in this control
/// period, per wheel in paper order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Actuation {
    /// Drive torque at the wheel, G_i T_m,i, N m (0 for an undriven wheel).
    pub wheel_torque_nm: Vec<f64>,
    /// Road-wheel angle of each wheel's steer joint, rad, positive to the left (ignored for a
    /// wheel without one, and while the steering joints are rigid).
    pub steer_rad: Vec<f64>,
    /// Friction-brake torque each wheel's brake can give in this period, N m (≥ 0; 0: released).
    /// Applied by the static friction model [`evsim_vehicle::brake::stick_slip_torque_nm`].
    pub brake_capacity_nm: Vec<f64>,
}

impl Actuation {
    /// Zero torque and zero steer for `wheels` wheels.
    pub fn zero(wheels: usize) -> Self {
        Self {
            wheel_torque_nm: vec![0.0; wheels],
            steer_rad: vec![0.0; wheels],
            brake_capacity_nm: vec![0.0; wheels],
        }
    }
}

/// The road surface: a plane through the origin with a grade along world x and a cross slope
/// along world y (`[surface]` in a scenario). Gravity stays vertical, so on a slope it has a
/// component along the road, and the tyres' normal is the plane's.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Surface {
    /// Rise per run along +x, % (5 = 5 m up per 100 m ahead; default 0).
    #[serde(default)]
    pub grade_percent: f64,
    /// Rise per run along +y (to the left), % (banking; default 0).
    #[serde(default)]
    pub cross_slope_percent: f64,
}

impl Surface {
    /// Checks the values (at most 100 %, 45°, each way).
    pub fn validate(&self) -> Result<(), FieldError> {
        for (field, v) in [
            ("surface.grade_percent", self.grade_percent),
            ("surface.cross_slope_percent", self.cross_slope_percent),
        ] {
            if !(v.is_finite() && v.abs() <= 100.0) {
                return Err(FieldError::new(
                    field,
                    v,
                    "must be a finite number in [-100, 100]",
                ));
            }
        }
        Ok(())
    }

    /// Unit normal of the plane z = x·grade + y·cross_slope (exactly +z when flat).
    pub fn normal(&self) -> Vector {
        if *self == Self::default() {
            return Vector::Z;
        }
        Vector::new(
            -self.grade_percent / 100.0,
            -self.cross_slope_percent / 100.0,
            1.0,
        )
        .normalize()
    }

    /// Height of the plane at (x, y), m.
    pub fn height_m(&self, x_m: f64, y_m: f64) -> f64 {
        (x_m * self.grade_percent + y_m * self.cross_slope_percent) / 100.0
    }

    /// The orientation of a frame lying in the plane (z along the normal) whose x axis is
    /// seen from above at heading `yaw_rad`.
    fn orientation(&self, yaw_rad: f64) -> nalgebra::UnitQuaternion<f64> {
        let n = self.normal();
        let n = Vector3::new(n.x, n.y, n.z);
        let (sin, cos) = yaw_rad.sin_cos();
        let x = Vector3::new(cos, sin, -(n.x * cos + n.y * sin) / n.z).normalize();
        let y = n.cross(&x);
        nalgebra::UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
            Matrix3::from_columns(&[x, y, n]),
        ))
    }
}

/// Where the vehicle starts: the COG's horizontal position and the chassis heading.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StartPose {
    /// COG x, m.
    pub x_m: f64,
    /// COG y, m.
    pub y_m: f64,
    /// Heading of the chassis x axis about the road normal, rad (0 = world +x).
    pub yaw_rad: f64,
}

/// Everything [`VehicleWorld::build`] needs besides the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldSetup {
    /// Control period (and physics step), s.
    pub dt_s: f64,
    /// Physics settings.
    pub settings: PhysicsSettings,
    /// Steering joints in effect (see [`PhysicsSettings::steering_joints`]).
    pub steering: SteeringJoints,
    /// Initial forward speed, wheels rolling, m/s.
    pub initial_speed_mps: f64,
    /// Start pose; `None` puts the chassis frame at the world origin heading +x.
    pub start: Option<StartPose>,
    /// The road plane.
    pub surface: Surface,
}

/// The chassis motion in the road's terms (ISO 8855 vehicle axes), from the body states.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChassisMotion {
    /// COG position in the world, m.
    pub cog_ws: [f64; 3],
    /// COG velocity in the world, m/s.
    pub cog_velocity_ws: [f64; 3],
    /// Yaw ψ, roll φ, pitch θ of the chassis (z-y-x Euler angles in the world; pitch positive
    /// nose down, roll positive left side up), rad.
    pub yaw_rad: f64,
    /// Roll φ, rad.
    pub roll_rad: f64,
    /// Pitch θ, rad.
    pub pitch_rad: f64,
    /// Yaw rate about the road normal, rad/s.
    pub yaw_rate_radps: f64,
    /// COG velocity along the heading (the chassis x axis in the road plane), m/s.
    pub vx_mps: f64,
    /// COG velocity along the road-plane lateral axis (left positive), m/s.
    pub vy_mps: f64,
    /// That lateral axis (road normal × heading), world frame.
    pub lateral_axis_ws: [f64; 3],
    /// Height of the chassis body's centre of mass (the sprung body of a sprung vehicle), m.
    pub body_z_ws_m: f64,
    /// Its vertical velocity, m/s.
    pub body_vz_mps: f64,
}

/// How a wheel's steering is actuated in the scene.
#[derive(Debug, Clone, Copy)]
enum SteerHandle {
    /// The spin joint's frame on the carrier, turned about the steer axis.
    Kinematic {
        joint: JointRef,
        /// Pose of the knuckle frame in the carrier body at zero steer.
        knuckle_in_body: Isometry3<f64>,
        /// The steer axis, knuckle frame.
        steer_axis: nalgebra::Unit<Vector3<f64>>,
        /// The spin joint's origin in the knuckle frame.
        spin_origin: Isometry3<f64>,
        /// Rotation taking x onto the spin axis in the wheel frame.
        align: Rotation,
        /// Index of the joint in the joint-error list, whose expected origin turns with it.
        solved: usize,
    },
    /// The steer joint's position servo.
    Servo { joint: JointRef },
}

/// A rapier joint of either formulation.
#[derive(Debug, Clone, Copy)]
enum JointRef {
    Impulse(ImpulseJointHandle),
    Multibody(MultibodyJointHandle),
}

/// Per-step measurement of one wheel.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WheelState {
    /// Spin rate relative to its carrier (knuckle or chassis), rad/s; positive rolls forward.
    pub omega_w_radps: f64,
    /// Wheel-centre speed along the wheel heading, m/s.
    pub centre_vx_mps: f64,
}

/// Mass properties of one body as the model gives them (rapier's cached world COM is only
/// refreshed inside a step, so forces and energies use these).
#[derive(Debug, Clone, Copy)]
struct BodyProps {
    mass_kg: f64,
    com_ls: Vector,
    inertia_ls: Matrix,
}

impl From<&MassProps> for BodyProps {
    fn from(p: &MassProps) -> Self {
        Self {
            mass_kg: p.mass_kg,
            com_ls: to_glam(&p.com_m),
            inertia_ls: matrix_of(&p.inertia_kgm2),
        }
    }
}

/// How the links map onto rapier bodies: a link on a fixed joint, or on a steering joint held
/// rigid, is merged into its parent's body; every other link is a body of its own.
struct BodyLayout {
    /// The body each link belongs to.
    link_body: Vec<usize>,
    /// Pose of each link's frame in its body's frame (identity for the link a body is made of).
    link_in_body: Vec<Isometry3<f64>>,
    /// The link each body is made from (its frame is the body frame).
    root_link: Vec<usize>,
    /// Mass properties of each body, its merged links included, in the body frame.
    props: Vec<MassProps>,
}

impl BodyLayout {
    fn of(model: &VehicleModel, steering: SteeringJoints) -> Self {
        let n = model.links.len();
        let mut link_body = vec![0; n];
        let mut link_in_body = vec![Isometry3::identity(); n];
        let mut root_link = Vec::new();
        // Links come parent first (breadth-first from the chassis).
        for (i, link) in model.links.iter().enumerate() {
            let merged = match (link.parent, &link.joint) {
                (Some(parent), Some(joint)) => match joint.kind {
                    JointKind::Fixed => Some(parent),
                    JointKind::Steer { .. } if steering != SteeringJoints::Servo => Some(parent),
                    _ => None,
                },
                _ => None,
            };
            if let (Some(parent), Some(joint)) = (merged, &link.joint) {
                link_body[i] = link_body[parent];
                link_in_body[i] = link_in_body[parent] * joint.origin;
            } else {
                link_body[i] = root_link.len();
                root_link.push(i);
            }
        }
        let props = (0..root_link.len())
            .map(|b| {
                let parts: Vec<MassProps> = (0..n)
                    .filter(|&i| link_body[i] == b)
                    .map(|i| {
                        let mut part = model.links[i].mass_props();
                        if let Some(w) = model.wheels.iter().find(|w| w.link == i) {
                            // The rotor spins with the wheel through the gear: J_w + G² J_m (eq. 5).
                            let a = w.axle_ls.into_inner();
                            part.inertia_kgm2 +=
                                a * a.transpose() * w.reflected_rotor_inertia_kgm2();
                        }
                        part.transformed(&link_in_body[i])
                    })
                    .collect();
                MassProps::combined(&parts)
            })
            .collect();
        Self {
            link_body,
            link_in_body,
            root_link,
            props,
        }
    }
}

/// A joint between two bodies, as the joint-error measurement needs it.
#[derive(Debug, Clone, Copy)]
struct SolvedJoint {
    parent_body: usize,
    child_body: usize,
    /// Pose of the child body's frame in the parent body's frame at zero joint angle.
    origin_in_parent: Pose,
    /// Rotation axis in the child body's frame.
    axis: Vector,
    /// The strut axis of a sprung wheel's joint, child body frame: travel along it is free.
    free_axis: Option<Vector>,
}

/// A sprung wheel's strut in the scene.
#[derive(Debug, Clone, Copy)]
struct Strut {
    /// Its joint in [`VehicleWorld::joints`]: carrier → wheel for a strut evsim adds, the
    /// URDF's suspension joint otherwise.
    joint: usize,
    /// Whether the travel is a free axis of the wheel's spin joint (a strut evsim adds).
    in_spin_joint: bool,
}

/// What a wheel's suspension measured and applied in the last step (zero for a rigid wheel).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SuspensionState {
    /// Travel from the design position, m (+ compression).
    pub travel_m: f64,
    /// Its rate, m/s (+ compressing).
    pub rate_mps: f64,
    /// Spring, damper and stop force at the wheel, N.
    pub force: evsim_vehicle::suspension::SuspensionForce,
    /// The anti-roll bar's force on the wheel, N.
    pub bar_n: f64,
}

impl SuspensionState {
    /// Everything the suspension pushes the wheel down with, N.
    pub fn total_n(&self) -> f64 {
        self.force.total_n() + self.bar_n
    }
}

/// The scene.
pub struct VehicleWorld {
    world: PhysicsWorld,
    /// One rapier body per link, except links merged into their parent (rigid joints).
    bodies: Vec<RigidBodyHandle>,
    /// Mass properties of each body (its merged links included), body frame.
    props: Vec<BodyProps>,
    /// The body each link belongs to.
    link_body: Vec<usize>,
    /// The joints rapier solves, for the joint-error measurement.
    joints: Vec<SolvedJoint>,
    ground: ColliderHandle,
    tyres: Vec<TransientSlip>,
    /// Control period, s.
    dt_s: f64,
    settings: PhysicsSettings,
    /// How each wheel is steered (None: not steerable in this scene).
    steer: Vec<Option<(SteerHandle, SteerJoint)>>,
    /// The road-wheel angle last set on each wheel's joint, rad.
    steer_applied_rad: Vec<f64>,
    /// Rate of that angle over the last step, rad/s (for the gyroscopic term of kinematic
    /// steering, where the knuckle has no body of its own).
    steer_rate_radps: Vec<f64>,
    /// Each wheel's spin axis in the chassis frame at zero steer (for the steer measurement).
    axle_at_zero_steer_cs: Vec<Vector>,
    /// Unit normal of the road plane.
    normal: Vector,
    /// Each wheel's strut (None: rigid).
    struts: Vec<Option<Strut>>,
    /// What each wheel's suspension did in the last step.
    suspension: Vec<SuspensionState>,
    /// Each strut's axis and point (the wheel centre) in the world in the last step, the line
    /// its force acts on.
    strut_lines: Vec<(Vector, Vector)>,
    /// Energy the dampers have dissipated, J.
    damper_energy_j: f64,
    /// What lies on the road plane (None: the plane alone, found by a ray cast).
    road: Option<Arc<RoadProfile>>,
}

/// Kinematic quantities shared by the force computation and the measurement.
struct WheelFrame {
    centre: Vector,
    axle: Vector,
    /// Spin relative to the carrier (the joint's rate: motor speed / G).
    omega_w: f64,
    /// Absolute spin about the axle (includes the chassis pitch rate): what the tyre sees.
    omega_abs: f64,
    centre_vel: Vector,
}

impl WheelFrame {
    /// Down in the wheel plane (perpendicular to the axle): the direction of the ground ray.
    fn down(&self, normal: Vector) -> Vector {
        (-normal + self.axle * self.axle.dot(normal)).normalize_or_zero()
    }
}

impl VehicleWorld {
    /// Builds the scene on a flat road with the chassis frame at the origin heading +x, at rest
    /// in its static equilibrium pose (tyre deflections from statics), moving forward at
    /// `initial_speed_mps` with rolling wheels and rigid steering.
    pub fn new(
        model: &VehicleModel,
        dt_s: f64,
        settings: PhysicsSettings,
        initial_speed_mps: f64,
    ) -> Self {
        Self::build(
            model,
            &WorldSetup {
                dt_s,
                settings,
                steering: settings.steering_joints(false),
                initial_speed_mps,
                start: None,
                surface: Surface::default(),
            },
        )
    }

    /// Builds the scene of `setup`: the chassis in its static equilibrium pose on the road
    /// plane at the start pose, moving forward at the initial speed with rolling wheels.
    pub fn build(model: &VehicleModel, setup: &WorldSetup) -> Self {
        let WorldSetup {
            dt_s,
            settings,
            steering,
            initial_speed_mps,
            start,
            surface,
        } = *setup;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -model.gravity_mps2);
        world.integration_parameters.dt = dt_s / f64::from(settings.substeps.max(1));
        world.integration_parameters.num_solver_iterations =
            settings.solver_iterations_for(model).max(1);
        // The vehicle's bodies have no colliders (the tyres find the road by ray casts), so
        // continuous collision detection has nothing to do; off, it stops costing a velocity
        // check per body and step (results bit-identical).
        world.integration_parameters.max_ccd_substeps = 0;

        // The road: the top face of a large fixed box lies in the road plane (z = 0 when flat).
        let ground_body = world.bodies.insert(RigidBodyBuilder::fixed());
        let flat = surface == Surface::default();
        let box_pose = if flat {
            Pose::from_translation(Vector::new(0.0, 0.0, -1.0))
        } else {
            let tilt = surface.orientation(0.0);
            pose_of(&Isometry3::from_parts(
                (tilt * Vector3::new(0.0, 0.0, -1.0)).into(),
                tilt,
            ))
        };
        let ground = world.colliders.insert_with_parent(
            ColliderBuilder::cuboid(ROAD_HALF_EXTENT_M, ROAD_HALF_EXTENT_M, 1.0)
                .position(box_pose)
                .build(),
            ground_body,
            &mut world.bodies,
        );

        let layout = BodyLayout::of(model, steering);
        let chassis_pose = start_pose(model, start, &surface);
        let mut bodies = Vec::with_capacity(layout.props.len());
        let wheel_bodies: Vec<usize> = model
            .wheels
            .iter()
            .map(|w| layout.link_body[w.link])
            .collect();
        let mut joints = Vec::new();
        let mut steer = vec![None; model.wheels.len()];
        let mut struts = vec![None; model.wheels.len()];
        let props: Vec<BodyProps> = layout.props.iter().map(BodyProps::from).collect();
        for (b, body_props) in props.iter().enumerate() {
            let mprops = MassProperties::with_inertia_matrix(
                body_props.com_ls,
                body_props.mass_kg,
                body_props.inertia_ls,
            );
            let root = &model.links[layout.root_link[b]];
            let mut builder = RigidBodyBuilder::dynamic()
                .pose(pose_of(&(chassis_pose * root.pose_cs)))
                .additional_mass_properties(mprops)
                .can_sleep(false)
                // With impulse joints a wheel's gyroscopic term is applied by
                // `apply_gyroscopic`, not by rapier's explicit per-substep pass, whose error on
                // a spinning wheel in a turn acts as a yaw moment of first order in the step
                // (4 % on the radius of a 10 m/s turn at 1 ms). The multibody's reduced
                // coordinates handle it themselves (`apply_gyroscopic` adds the rotor's share).
                .gyroscopic_forces_enabled(
                    settings.joints == JointFormulation::Multibody || !wheel_bodies.contains(&b),
                );
            if b == 0 && settings.longitudinal_only {
                builder = builder.locked_axes(
                    LockedAxes::TRANSLATION_LOCKED_Y
                        | LockedAxes::ROTATION_LOCKED_X
                        | LockedAxes::ROTATION_LOCKED_Z,
                );
            }
            bodies.push(world.bodies.insert(builder.build()));
        }
        for (i, link) in model.links.iter().enumerate() {
            let (Some(parent), Some(joint)) = (link.parent, &link.joint) else {
                continue;
            };
            if layout.link_body[i] == layout.link_body[parent] {
                continue; // merged: no joint
            }
            let axis = to_glam(&joint.axis.into_inner());
            // A sprung wheel's spin joint also lets it travel along its strut: the joint
            // frame's z axis is the strut's (less its component along the axle).
            // A URDF suspension joint is the strut of the wheel below it: free along its axis.
            let added = model.wheels.iter().position(|w| w.link == i).and_then(|w| {
                model.suspension[w]
                    .as_ref()
                    .filter(|s| s.urdf_joint.is_none())
                    .map(|s| (w, s))
            });
            let urdf = (joint.kind == JointKind::Suspension)
                .then(|| {
                    model.suspension.iter().enumerate().find_map(|(w, s)| {
                        s.as_ref()
                            .filter(|s| s.urdf_joint.as_deref() == Some(joint.name.as_str()))
                            .map(|s| (w, s))
                    })
                })
                .flatten();
            let strut_up = |s: &evsim_vehicle::WheelSuspension| {
                to_glam(&(link.pose_cs.rotation.inverse() * s.axis_cs))
            };
            let (align, free_axis) = match (added, urdf) {
                (Some((_, s)), _) => {
                    let strut = strut_up(s);
                    let x = axis.normalize();
                    let z = (strut - x * x.dot(strut)).normalize();
                    (
                        Rotation::from_mat3(&Matrix::from_cols(x, z.cross(x), z)),
                        Some(z),
                    )
                }
                (None, Some((_, s))) => (align_x(axis), Some(strut_up(s))),
                (None, None) => (align_x(axis), None),
            };
            let sprung = added.or(urdf);
            let origin_in_parent = pose_of(&(layout.link_in_body[parent] * joint.origin));
            let mut frame1 = origin_in_parent;
            frame1.rotation *= align;
            let frame2 = Pose::from_rotation(align);
            let mask = match (added, urdf) {
                (Some(_), _) => JointAxesMask::LOCKED_REVOLUTE_AXES & !JointAxesMask::LIN_Z,
                (None, Some(_)) => JointAxesMask::LOCKED_PRISMATIC_AXES,
                (None, None) => JointAxesMask::LOCKED_REVOLUTE_AXES,
            };
            let mut builder = GenericJointBuilder::new(mask)
                .local_frame1(frame1)
                .local_frame2(frame2);
            if let JointKind::Steer {
                lower_rad,
                upper_rad,
            } = joint.kind
            {
                builder = builder
                    .limits(JointAxis::AngX, [lower_rad, upper_rad])
                    .motor_model(JointAxis::AngX, MotorModel::ForceBased)
                    .motor_position(
                        JointAxis::AngX,
                        0.0,
                        settings.steer_stiffness_nm_per_rad,
                        settings.steer_damping_nms_per_rad,
                    );
            }
            let (parent_body, child_body) = (layout.link_body[parent], layout.link_body[i]);
            joints.push(SolvedJoint {
                parent_body,
                child_body,
                origin_in_parent,
                axis,
                free_axis,
            });
            if let Some((w, _)) = sprung {
                struts[w] = Some(Strut {
                    joint: joints.len() - 1,
                    in_spin_joint: added.is_some(),
                });
            }
            let (b1, b2) = (bodies[parent_body], bodies[child_body]);
            let handle =
                match settings.joints {
                    JointFormulation::Impulse => Some(JointRef::Impulse(
                        world.impulse_joints.insert(b1, b2, builder.build(), true),
                    )),
                    JointFormulation::Multibody => world
                        .multibody_joints
                        .insert(b1, b2, builder.build(), true)
                        .map(JointRef::Multibody),
                };
            let Some(joint_ref) = handle else { continue };
            // The wheel this joint steers, if any: its own steer joint (servo), or the spin
            // joint of a wheel whose knuckle is merged and turned kinematically.
            for (w, wheel) in model.wheels.iter().enumerate() {
                let Some(sj) = model.steer_joint(w) else {
                    continue;
                };
                let Some(steer_joint) = &model.links[sj.link].joint else {
                    continue;
                };
                let handle = match steering {
                    SteeringJoints::Servo if i == sj.link => {
                        SteerHandle::Servo { joint: joint_ref }
                    }
                    SteeringJoints::Kinematic if i == wheel.link => SteerHandle::Kinematic {
                        joint: joint_ref,
                        solved: joints.len() - 1,
                        knuckle_in_body: layout.link_in_body[sj.link],
                        steer_axis: steer_joint.axis,
                        spin_origin: joint.origin,
                        align,
                    },
                    _ => continue,
                };
                steer[w] = Some((handle, sj));
            }
        }

        // rapier gives every free angular DOF a default damping of 0.1 (generalized units): on a
        // wheel spinning at 100 rad/s that is a 10 N m brake. The physics here has no such term.
        if let Some(link) = world.multibody_joints.rigid_body_link(bodies[0]).copied()
            && let Some(mb) = world.multibody_joints.get_multibody_mut(link.multibody)
        {
            mb.damping_mut().fill(0.0);
        }

        let mut out = Self {
            world,
            bodies,
            props,
            link_body: layout.link_body,
            joints,
            ground,
            tyres: vec![TransientSlip::default(); model.wheels.len()],
            dt_s,
            settings,
            steer,
            steer_applied_rad: vec![0.0; model.wheels.len()],
            steer_rate_radps: vec![0.0; model.wheels.len()],
            axle_at_zero_steer_cs: model
                .wheels
                .iter()
                .map(|w| to_glam(&(model.links[w.link].pose_cs.rotation * w.axle_ls.into_inner())))
                .collect(),
            normal: surface.normal(),
            struts,
            suspension: vec![SuspensionState::default(); model.wheels.len()],
            strut_lines: vec![(Vector::ZERO, Vector::ZERO); model.wheels.len()],
            damper_energy_j: 0.0,
            road: None,
        };
        out.set_forward_speed(model, initial_speed_mps);
        out
    }

    /// One bare rapier step of the scene, with no tyre, motor or drag forces (the baseline of
    /// `evsim bench`: the engine's own cost for the same bodies, joints and parameters).
    ///
    /// With `touch_bodies`, every body's external force and torque is first reset through
    /// rapier's API, as any scene with external forces must do each step. rapier 0.36 marks a
    /// body it hands out mutably as modified, and a modified body with impulse joints makes it
    /// rebuild its joint assembly in that step: this variant measures that cost apart.
    pub fn step_bare(&mut self, touch_bodies: bool) {
        if touch_bodies {
            for b in &self.bodies {
                let rb = &mut self.world.bodies[*b];
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
        }
        self.world.step();
    }

    /// Number of rapier bodies and joints in the scene.
    pub fn body_and_joint_counts(&self) -> (usize, usize) {
        let joints = self.world.impulse_joints.len()
            + self
                .world
                .multibody_joints
                .multibodies()
                .map(|m| m.num_links().saturating_sub(1))
                .sum::<usize>();
        (self.bodies.len(), joints)
    }

    /// Control period, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Sets every body moving forward at `speed_mps` with the wheels rolling without slip.
    fn set_forward_speed(&mut self, model: &VehicleModel, speed_mps: f64) {
        // Along the road, not along the (slightly pitched) chassis axis.
        let v = self.heading() * speed_mps;
        for (b, h) in self.bodies.iter().enumerate() {
            let rb = &mut self.world.bodies[*h];
            rb.set_linvel(v, true);
            let spin = model
                .wheels
                .iter()
                .find(|w| self.link_body[w.link] == b)
                .map_or(Vector::ZERO, |w| {
                    rb.rotation() * to_glam(&w.axle_ls.into_inner()) * (speed_mps / w.radius_m)
                });
            rb.set_angvel(spin, true);
        }
        if let Some(link) = self
            .world
            .multibody_joints
            .rigid_body_link(self.bodies[0])
            .copied()
            && let Some(mb) = self
                .world
                .multibody_joints
                .get_multibody_mut(link.multibody)
        {
            let ids: Vec<(usize, usize)> = mb
                .links()
                .map(|l| {
                    (
                        l.assembly_id(),
                        self.bodies
                            .iter()
                            .position(|b| *b == l.rigid_body_handle())
                            .unwrap_or(0),
                    )
                })
                .collect();
            let mut gv = mb.generalized_velocity_mut();
            gv.fill(0.0);
            gv[0] = v.x;
            gv[1] = v.y;
            gv[2] = v.z;
            for (assembly_id, body) in ids {
                if let Some(i) =
                    (0..model.wheels.len()).find(|&i| self.link_body[model.wheels[i].link] == body)
                {
                    // A sprung wheel's joint has its travel before its spin.
                    let spin =
                        assembly_id + usize::from(self.struts[i].is_some_and(|s| s.in_spin_joint));
                    gv[spin] = speed_mps / model.wheels[i].radius_m;
                }
            }
        }
    }

    fn wheel_frame(&self, model: &VehicleModel, wheel: usize) -> WheelFrame {
        let w = &model.wheels[wheel];
        let rb = &self.world.bodies[self.bodies[self.link_body[w.link]]];
        let carrier = &self.world.bodies[self.bodies[self.carrier_body(model, wheel)]];
        let axle = rb.rotation() * to_glam(&w.axle_ls.into_inner());
        WheelFrame {
            centre: rb.translation(),
            axle,
            omega_w: (rb.angvel() - carrier.angvel()).dot(axle),
            omega_abs: rb.angvel().dot(axle),
            centre_vel: rb.linvel(),
        }
    }

    /// The body that carries a wheel's spin joint (the chassis, or a servo-held knuckle).
    fn carrier_body(&self, model: &VehicleModel, wheel: usize) -> usize {
        let link = model.wheels[wheel].link;
        self.link_body[model.links[link].parent.unwrap_or(0)]
    }

    /// World position (x, y) of a wheel's nominal contact point, m.
    pub fn wheel_contact_xy_m(&self, model: &VehicleModel, wheel: usize) -> [f64; 2] {
        let f = self.wheel_frame(model, wheel);
        let p = f.centre + f.down(self.normal) * model.wheels[wheel].radius_m;
        [p.x, p.y]
    }

    /// Measures a wheel.
    pub fn wheel_state(&self, model: &VehicleModel, wheel: usize) -> WheelState {
        let f = self.wheel_frame(model, wheel);
        let heading = f.axle.cross(self.normal).normalize_or_zero();
        WheelState {
            omega_w_radps: f.omega_w,
            centre_vx_mps: f.centre_vel.dot(heading),
        }
    }

    /// `v` without its component along the road normal.
    fn in_road_plane(&self, v: Vector) -> Vector {
        v - self.normal * v.dot(self.normal)
    }

    /// The heading: the chassis x axis in the road plane (unit).
    fn heading(&self) -> Vector {
        let x = self.world.bodies[self.bodies[0]].rotation() * Vector::X;
        self.in_road_plane(x).normalize_or_zero()
    }

    /// Chassis forward speed (COG velocity along the chassis x axis in the road plane), m/s.
    pub fn forward_speed_mps(&self, model: &VehicleModel) -> f64 {
        self.cog_velocity(model).dot(self.heading())
    }

    /// The chassis motion in the road's terms.
    pub fn chassis_motion(&self, model: &VehicleModel) -> ChassisMotion {
        let rb = &self.world.bodies[self.bodies[0]];
        let rot = rb.rotation();
        let (x, y, z) = (*rot * Vector::X, *rot * Vector::Y, *rot * Vector::Z);
        let heading = self.heading();
        let lateral = self.normal.cross(heading);
        let v = self.cog_velocity(model);
        let cog = self.cog_ws(model);
        ChassisMotion {
            cog_ws: [cog.x, cog.y, cog.z],
            cog_velocity_ws: [v.x, v.y, v.z],
            yaw_rad: x.y.atan2(x.x),
            roll_rad: y.z.atan2(z.z),
            pitch_rad: self.pitch_rad(),
            yaw_rate_radps: rb.angvel().dot(self.normal),
            vx_mps: v.dot(heading),
            vy_mps: v.dot(lateral),
            lateral_axis_ws: [lateral.x, lateral.y, lateral.z],
            body_z_ws_m: self.com_ws(0).z,
            body_vz_mps: rb.linvel().z,
        }
    }

    /// World velocity of the chassis body's point at `point_cs` (chassis frame), m/s.
    pub fn body_point_velocity_ws(&self, point_cs: [f64; 3]) -> [f64; 3] {
        let rb = &self.world.bodies[self.bodies[0]];
        let p = rb.position().transform_point(Vector::from(point_cs));
        let v = rb.linvel() + rb.angvel().cross(p - self.com_ws(0));
        [v.x, v.y, v.z]
    }

    /// Chassis roll relative to the road plane (about the heading), rad, positive left side up.
    pub fn roll_to_road_rad(&self) -> f64 {
        let rot = self.world.bodies[self.bodies[0]].rotation();
        let (y, z) = (*rot * Vector::Y, *rot * Vector::Z);
        y.dot(self.normal).atan2(z.dot(self.normal))
    }

    /// Chassis pitch relative to the road plane, rad, positive nose down.
    pub fn pitch_to_road_rad(&self) -> f64 {
        let x = self.world.bodies[self.bodies[0]].rotation() * Vector::X;
        let along = self.in_road_plane(x).length();
        (-x.dot(self.normal)).atan2(along)
    }

    /// Road-wheel angle of a wheel measured from the body poses: the rotation of its spin axis
    /// about the chassis z axis from its zero-steer direction, rad, positive to the left.
    pub fn steer_angle_rad(&self, model: &VehicleModel, wheel: usize) -> f64 {
        let chassis = self.world.bodies[self.bodies[0]].rotation();
        let f = self.wheel_frame(model, wheel);
        let now = chassis.inverse() * f.axle;
        let zero = self.axle_at_zero_steer_cs[wheel];
        zero.cross(now).z.atan2(zero.dot(now))
    }

    /// Whether a wheel can be steered in this scene.
    pub fn is_steerable(&self, wheel: usize) -> bool {
        self.steer.get(wheel).is_some_and(Option::is_some)
    }

    /// Sets each steerable wheel's joint to its commanded road-wheel angle (clamped to the
    /// steer joint's limits); a joint whose angle did not change is not touched.
    fn apply_steer(&mut self, steer_rad: &[f64]) {
        for (w, target) in steer_rad.iter().enumerate() {
            let Some(Some((handle, sj))) = self.steer.get(w).copied() else {
                continue;
            };
            let angle = target.clamp(sj.lower_rad, sj.upper_rad);
            self.steer_rate_radps[w] = 0.0;
            if angle == self.steer_applied_rad[w] || !angle.is_finite() {
                continue;
            }
            self.steer_rate_radps[w] = (angle - self.steer_applied_rad[w]) / self.dt_s;
            self.steer_applied_rad[w] = angle;
            // The joint's own angle: the road-wheel angle, or its negative for a downward axis.
            let joint_angle = sj.sign * angle;
            let (joint, frame1, servo) = match handle {
                SteerHandle::Kinematic {
                    joint,
                    solved,
                    knuckle_in_body,
                    steer_axis,
                    spin_origin,
                    align,
                } => {
                    let turned = knuckle_in_body
                        * nalgebra::UnitQuaternion::from_axis_angle(&steer_axis, joint_angle)
                        * spin_origin;
                    let origin = pose_of(&turned);
                    self.joints[solved].origin_in_parent = origin;
                    let mut frame = origin;
                    frame.rotation *= align;
                    (joint, Some(frame), false)
                }
                SteerHandle::Servo { joint } => (joint, None, true),
            };
            let (k, c) = (
                self.settings.steer_stiffness_nm_per_rad,
                self.settings.steer_damping_nms_per_rad,
            );
            let edit = |data: &mut GenericJoint| {
                if let Some(frame) = frame1 {
                    data.set_local_frame1(frame);
                }
                if servo {
                    data.set_motor_position(JointAxis::AngX, joint_angle, k, c);
                }
            };
            match joint {
                JointRef::Impulse(h) => {
                    if let Some(j) = self.world.impulse_joints.get_mut(h, true) {
                        edit(&mut j.data);
                    }
                }
                JointRef::Multibody(h) => {
                    if let Some((mb, id)) = self.world.multibody_joints.get_mut(h)
                        && let Some(link) = mb.link_mut(id)
                    {
                        edit(&mut link.joint.data);
                    }
                }
            }
        }
    }

    /// World position of body `i`'s centre of mass.
    fn com_ws(&self, i: usize) -> Vector {
        self.world.bodies[self.bodies[i]]
            .position()
            .transform_point(self.props[i].com_ls)
    }

    /// Combined COG position in the world, m.
    pub fn cog_ws(&self, model: &VehicleModel) -> Vector {
        let moment: Vector = (0..self.bodies.len())
            .map(|i| self.com_ws(i) * self.props[i].mass_kg)
            .sum();
        moment / model.total_mass_kg()
    }

    fn cog_velocity(&self, model: &VehicleModel) -> Vector {
        let momentum: Vector = self
            .bodies
            .iter()
            .zip(&self.props)
            .map(|(h, p)| self.world.bodies[*h].linvel() * p.mass_kg)
            .sum();
        momentum / model.total_mass_kg()
    }

    /// Adds `force` acting at `point` (world) to body `i`, as a force plus a moment about its COM.
    fn add_force_at(&mut self, i: usize, force: Vector, point: Vector) {
        let arm = point - self.com_ws(i);
        let rb = &mut self.world.bodies[self.bodies[i]];
        rb.add_force(force, false);
        rb.add_torque(arm.cross(force), false);
    }

    /// Chassis pitch angle, rad (positive nose down, rotation about +y).
    pub fn pitch_rad(&self) -> f64 {
        let x = self.world.bodies[self.bodies[0]].rotation() * Vector::X;
        (-x.z).atan2(x.with_z(0.0).length())
    }

    /// Advances one control period with `actuation`; `mu[i]` is the road friction under wheel
    /// i. Writes the contacts of the step.
    pub fn step(
        &mut self,
        model: &VehicleModel,
        actuation: &Actuation,
        mu: &[f64],
        contacts: &mut [WheelContact],
    ) {
        self.apply_steer(&actuation.steer_rad);
        let wheel_torque_nm = &actuation.wheel_torque_nm;
        let sub_dt = self.world.integration_parameters.dt;
        for _ in 0..self.settings.substeps.max(1) {
            for b in &self.bodies {
                let rb = &mut self.world.bodies[*b];
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
            self.apply_suspension(model, sub_dt);
            for i in 0..model.wheels.len() {
                let held = contacts[i].brake_held;
                contacts[i] = self.apply_wheel(
                    model,
                    i,
                    (wheel_torque_nm[i], actuation.brake_capacity_nm[i]),
                    (mu[i], held),
                    sub_dt,
                );
            }
            self.apply_drag(model);
            self.world.step();
        }
    }

    /// Travel and rate of wheel `i`'s strut now: the wheel body's origin against where its
    /// carrier holds it at the design position, along the strut as the carrier holds it, m and
    /// m/s (+ compression), with that axis (world) and point.
    fn strut_motion(&self, strut: Strut) -> (f64, f64, Vector, Vector) {
        let j = &self.joints[strut.joint];
        let (parent, child) = (
            &self.world.bodies[self.bodies[j.parent_body]],
            &self.world.bodies[self.bodies[j.child_body]],
        );
        let design = *parent.position() * j.origin_in_parent;
        let axis = design.rotation * j.free_axis.unwrap_or(Vector::Z);
        let point = child.translation();
        let travel = (point - design.translation).dot(axis);
        let velocity = |rb: &RigidBody, com: Vector| rb.linvel() + rb.angvel().cross(point - com);
        let rate = (velocity(child, self.com_ws(j.child_body))
            - velocity(parent, self.com_ws(j.parent_body)))
        .dot(axis);
        (travel, rate, axis, point)
    }

    /// The suspension forces of one step (springs, dampers, stops, anti-roll bars), each
    /// applied to the wheel (down its strut) and to its carrier (up), at the wheel centre.
    fn apply_suspension(&mut self, model: &VehicleModel, dt: f64) {
        if self.struts.iter().all(Option::is_none) {
            return;
        }
        for (i, strut) in self.struts.iter().enumerate() {
            let (Some(strut), Some(s)) = (strut, &model.suspension[i]) else {
                continue;
            };
            let (travel_m, rate_mps, axis, point) = self.strut_motion(*strut);
            self.suspension[i] = SuspensionState {
                travel_m,
                rate_mps,
                force: s.force(travel_m, rate_mps),
                bar_n: 0.0,
            };
            self.strut_lines[i] = (axis, point);
        }
        for bar in &model.anti_roll_bars {
            let [a, b] = bar.wheels;
            let f = bar.force_n(self.suspension[a].travel_m, self.suspension[b].travel_m);
            self.suspension[a].bar_n = f;
            self.suspension[b].bar_n = -f;
        }
        for i in 0..self.struts.len() {
            let Some(strut) = self.struts[i] else {
                continue;
            };
            let joint = self.joints[strut.joint];
            let ((axis, point), state) = (self.strut_lines[i], self.suspension[i]);
            let force = axis * state.total_n();
            self.add_force_at(joint.child_body, -force, point);
            self.add_force_at(joint.parent_body, force, point);
            self.damper_energy_j += state.force.damper_n * state.rate_mps * dt;
        }
    }

    /// What each wheel's suspension measured and applied in the last step (paper order; zero
    /// for a rigid wheel).
    pub fn suspension_states(&self) -> &[SuspensionState] {
        &self.suspension
    }

    /// Energy the dampers have turned into heat since the start, J.
    pub fn damper_energy_j(&self) -> f64 {
        self.damper_energy_j
    }

    /// Energy stored in the suspension springs, stops and bars now, relative to the design
    /// position, J.
    pub fn suspension_energy_j(&self, model: &VehicleModel) -> f64 {
        let travel: Vec<f64> = self
            .struts
            .iter()
            .map(|s| s.map_or(0.0, |s| self.strut_motion(s).0))
            .collect();
        let springs: f64 = model
            .suspension
            .iter()
            .zip(&travel)
            .filter_map(|(s, t)| s.as_ref().map(|s| s.stored_energy_j(*t)))
            .sum();
        let bars: f64 = model
            .anti_roll_bars
            .iter()
            .map(|b| b.stored_energy_j(travel[b.wheels[0]], travel[b.wheels[1]]))
            .sum();
        springs + bars
    }

    /// Tyre, rolling resistance, drive and brake torque of wheel `i` for one step: `torques` is
    /// (drive torque G T_m, brake capacity), N m; `road` is (μ, whether the brake held the
    /// wheel in the previous step).
    fn apply_wheel(
        &mut self,
        model: &VehicleModel,
        i: usize,
        torques: (f64, f64),
        road: (f64, bool),
        dt: f64,
    ) -> WheelContact {
        let ((wheel_torque_nm, brake_capacity_nm), (mu, held)) = (torques, road);
        let w = &model.wheels[i];
        let f = self.wheel_frame(model, i);
        let (hit, down) = self.contact(&f, w.radius_m);
        let mut contact = WheelContact {
            mu,
            contact_x_ws_m: f.centre.x,
            contact_y_ws_m: f.centre.y,
            ..WheelContact::default()
        };
        let body = self.link_body[w.link];
        let carrier = self.carrier_body(model, i);
        // Axial torques on the wheel other than the brake's (for its static friction model).
        let mut axial_nm = wheel_torque_nm;
        if let Some((normal, penetration)) = hit {
            let heading = f.axle.cross(normal).normalize_or_zero();
            let lateral = normal.cross(heading);
            let fz = radial_force(&w.tyre, penetration, -f.centre_vel.dot(normal));
            let kin = ContactKinematics {
                wheel_surface_speed_mps: w.radius_m * f.omega_abs,
                vx_mps: f.centre_vel.dot(heading),
                vy_mps: f.centre_vel.dot(lateral),
            };
            let forces = self.tyres[i].step_held(&w.tyre, mu, fz, kin, dt, held);
            // Applied at the nominal contact point r below the centre: the spin torque is r F_x
            // as in eq. (2), and the pitch and roll moments act from road level.
            let point = f.centre + down * w.radius_m;
            let force = heading * forces.fx_n + lateral * forces.fy_n + normal * fz;
            if brake_capacity_nm > 0.0 {
                axial_nm += (point - self.com_ws(body)).cross(force).dot(f.axle);
            }
            self.add_force_at(body, force, point);
            // Rolling resistance: a moment from the road on the wheel alone.
            let rolling =
                rolling_resistance_moment_nm(&w.tyre, fz, w.radius_m, w.radius_m * f.omega_abs);
            if rolling != 0.0 {
                self.world.bodies[self.bodies[body]].add_torque(f.axle * rolling, false);
                axial_nm += rolling;
            }
            // Aligning moment (magic-formula tyre): about the contact normal, on the wheel, whose
            // joint passes it to the knuckle (a servo-held steering feels it as steering torque).
            if forces.mz_nm != 0.0 {
                self.world.bodies[self.bodies[body]].add_torque(normal * forces.mz_nm, false);
            }
            contact.penetration_m = penetration;
            contact.fz_n = fz;
            contact.forces = forces;
            contact.contact_x_ws_m = point.x;
            contact.contact_y_ws_m = point.y;
        } else {
            // Airborne: the contact patch relaxes.
            self.tyres[i].step(
                &w.tyre,
                mu,
                0.0,
                ContactKinematics {
                    wheel_surface_speed_mps: w.radius_m * f.omega_abs,
                    vx_mps: 0.0,
                    vy_mps: 0.0,
                },
                dt,
            );
        }
        // Motor torque G T_m and the brake's on the wheel, their reaction on the carrier (so the
        // body pitches).
        let mut applied_nm = wheel_torque_nm;
        if brake_capacity_nm > 0.0 {
            let inertia = self.axial_inertia_kgm2(body, f.axle);
            let (brake_nm, stuck) = evsim_vehicle::brake::stick_slip_torque_nm(
                f.omega_w,
                inertia,
                axial_nm,
                brake_capacity_nm,
                dt,
            );
            contact.brake_torque_nm = brake_nm;
            contact.brake_held = stuck;
            applied_nm += brake_nm;
        }
        let torque = f.axle * applied_nm;
        self.world.bodies[self.bodies[body]].add_torque(torque, false);
        self.world.bodies[self.bodies[carrier]].add_torque(-torque, false);
        self.apply_gyroscopic(w, i, &f, body, carrier);
        contact
    }

    /// The road under a wheel of radius `radius_m`: the contact normal and the penetration of
    /// the wheel's circle (None when airborne), and the direction from the wheel centre to its
    /// contact point (the wheel plane's down).
    ///
    /// On the plane alone, a ray cast from the centre down the wheel plane against the road box.
    /// With a [`RoadProfile`], an effective road under the tyre, then the rigid disc's envelope
    /// of it, in the vertical plane through the wheel's horizontal heading:
    /// - the road height (plane plus profile) every r/32 along the heading, averaged over a
    ///   contact patch of ±[`PATCH_SAMPLES`] samples, 0.25 r (a moving average: the patch
    ///   filters out wavelengths shorter than about its length, as a tyre's footprint does;
    ///   a straight road is left as it is);
    /// - within ±r of the centre, those heights joined by straight segments, and the point
    ///   of that line nearest the centre: the wheel touches the road there, its normal is the
    ///   direction from there to the centre, tilted across by the road's lateral slope over
    ///   ±[`LATERAL_SLOPE_HALF_WIDTH_M`] (so the wheel bridges a crack narrower than its chord
    ///   and climbs a cleat's edge with a force along its radius). On a plane this is the
    ///   plane's contact exactly.
    ///
    /// The penetration is r less the centre's distance from that local plane; the wheel's
    /// camber is not in the envelope.
    fn contact(&self, f: &WheelFrame, radius_m: f64) -> (Option<(Vector, f64)>, Vector) {
        let Some(road) = &self.road else {
            let down = f.down(self.normal);
            let ground = &self.world.colliders[self.ground];
            let hit = ground.shape().cast_ray_and_get_normal(
                ground.position(),
                &Ray::new(f.centre, down),
                radius_m,
                true,
            );
            return (hit.map(|h| (h.normal, radius_m - h.time_of_impact)), down);
        };
        let e = f.axle.cross(Vector::Z).with_z(0.0).normalize_or_zero();
        let lateral = Vector::Z.cross(e);
        let n = self.normal;
        let (gx, gy) = (-n.x / n.z, -n.y / n.z);
        let height = |x: f64, y: f64| gx * x + gy * y + road.height_m(x, y);
        // Heights every r/32 over ±(r + patch), then their moving mean over the patch.
        let step = radius_m / ENVELOPE_SAMPLES_PER_RADIUS as f64;
        let (reach, patch) = (ENVELOPE_REACH_SAMPLES, PATCH_SAMPLES);
        let mut raw = [0.0; 2 * (ENVELOPE_REACH_SAMPLES + PATCH_SAMPLES) + 1];
        let first = f.centre - e * ((reach + patch) as f64 * step);
        let (dx, dy) = (e.x * step, e.y * step);
        for (k, z) in raw.iter_mut().enumerate() {
            *z = height(first.x + k as f64 * dx, first.y + k as f64 * dy);
        }
        let mut smooth = [0.0; 2 * ENVELOPE_REACH_SAMPLES + 1];
        let mut window: f64 = raw[..2 * patch + 1].iter().sum();
        let width = (2 * patch + 1) as f64;
        for (k, z) in smooth.iter_mut().enumerate() {
            if k > 0 {
                window += raw[k + 2 * patch] - raw[k - 1];
            }
            *z = window / width;
        }
        // The nearest point of the line through (s_k, z_k) to the centre (0, c_z) lies on a
        // segment next to its nearest vertex (the samples are far closer together than the
        // centre is to the road).
        let cz = f.centre.z;
        let s_of = |k: usize| (k as f64 - reach as f64) * step;
        let nearest = (0..smooth.len())
            .map(|k| (k, s_of(k).powi(2) + (cz - smooth[k]).powi(2)))
            .fold((0, f64::INFINITY), |m, x| if x.1 < m.1 { x } else { m })
            .0;
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for k in nearest.saturating_sub(1)..nearest.min(smooth.len() - 2) + 1 {
            let (a, b) = ((s_of(k), smooth[k]), (s_of(k + 1), smooth[k + 1]));
            let (ds, dz) = (b.0 - a.0, b.1 - a.1);
            let t = ((-a.0) * ds + (cz - a.1) * dz) / (ds * ds + dz * dz);
            let t = t.clamp(0.0, 1.0);
            let (qs, qz) = (a.0 + t * ds, a.1 + t * dz);
            let d2 = qs * qs + (cz - qz) * (cz - qz);
            if d2 < best.0 {
                best = (d2, qs, qz);
            }
        }
        let (d2, qs, qz) = best;
        let d = d2.sqrt();
        if !(d.is_finite() && d > 0.0 && d < radius_m) {
            return (None, f.down(self.normal));
        }
        let (n_s, n_z) = (-qs / d, (cz - qz) / d);
        let q = f.centre + e * qs;
        let w = LATERAL_SLOPE_HALF_WIDTH_M;
        let (left, right) = (q + lateral * w, q - lateral * w);
        let slope = (height(left.x, left.y) - height(right.x, right.y)) / (2.0 * w);
        let normal = (e * n_s + Vector::Z * n_z - lateral * (n_z * slope)).normalize();
        let distance = d / (1.0 + n_z * n_z * slope * slope).sqrt();
        (Some((normal, radius_m - distance)), f.down(normal))
    }

    /// Puts `road` on the road plane (see [`Self::contact`]).
    pub fn set_road(&mut self, road: Arc<RoadProfile>) {
        self.road = (!road.is_empty()).then_some(road);
    }

    /// Body `body`'s moment of inertia about the world axis `axis` (unit), kg m².
    fn axial_inertia_kgm2(&self, body: usize, axis: Vector) -> f64 {
        let rot = Matrix::from_quat(*self.world.bodies[self.bodies[body]].rotation());
        let inertia = rot * self.props[body].inertia_ls * rot.transpose();
        axis.dot(inertia * axis)
    }

    /// The gyroscopic term of Euler's equations for wheel i's body, −ω × H, as an external
    /// torque on its carrier evaluated at the start of the step (the joint passes it on; on the
    /// slow carrier an explicit torque has no step bias to speak of). In a steady turn it is
    /// constant and exact.
    ///
    /// H is the angular momentum of the wheel and its motor's rotor. The body's axial inertia
    /// carries J_w + G² J_m, right for the spin dynamics and the energy (eq. 5), but the rotor
    /// turns at G ω_w relative to the carrier with its own J_m. Assumed: the rotor turns in the
    /// wheel's sense about an axis parallel to the axle and fixed to the wheel's carrier (the
    /// knuckle of a steered wheel), and its inertia across that axis is part of the carrier's.
    /// Its axial angular momentum is then J_m (Ω_a + G ω_w), with Ω_a the carrier's rate about
    /// the axle, against G² J_m (Ω_a + ω_w) in the body: H = I ω + ΔH a with
    /// ΔH = J_m (Ω_a + G ω_w) − G² J_m (Ω_a + ω_w), which is 0 for a direct drive (G = 1).
    ///
    /// With impulse joints rapier integrates I ω̇ = τ for the wheel bodies and the whole −ω × H
    /// is applied here; the multibody's reduced coordinates include −ω × (I ω) themselves, so
    /// only the rotor's correction −ω × ΔH a is.
    fn apply_gyroscopic(
        &mut self,
        w: &WheelModel,
        i: usize,
        f: &WheelFrame,
        body: usize,
        carrier: usize,
    ) {
        // The wheel's angular velocity as the joint defines it: the carrier's plus the spin
        // about the axle. The body's own ω lags the turning axle by ω_w r dt, which would
        // enter as a yaw moment of first order in the step.
        let carrier_rb = &self.world.bodies[self.bodies[carrier]];
        let mut omega = carrier_rb.angvel() + f.axle * f.omega_w;
        // A kinematically steered wheel also turns about the steer axis.
        if let Some((
            SteerHandle::Kinematic {
                knuckle_in_body,
                steer_axis,
                ..
            },
            sj,
        )) = self.steer[i]
        {
            let axis = to_glam(&(knuckle_in_body.rotation * steer_axis.into_inner()));
            omega += *carrier_rb.rotation() * axis * (sj.sign * self.steer_rate_radps[i]);
        }
        let (g, j_m) = (w.gear_ratio, w.rotor_inertia_kgm2());
        let carrier_axial = omega.dot(f.axle) - f.omega_w;
        let rotor_correction = f.axle
            * (j_m * (carrier_axial + g * f.omega_w) - g * g * j_m * (carrier_axial + f.omega_w));
        let momentum = if self.settings.joints == JointFormulation::Multibody {
            rotor_correction
        } else {
            let rot = Matrix::from_quat(*self.world.bodies[self.bodies[body]].rotation());
            let inertia = rot * self.props[body].inertia_ls * rot.transpose();
            inertia * omega + rotor_correction
        };
        let torque = -omega.cross(momentum);
        self.world.bodies[self.bodies[carrier]].add_torque(torque, false);
    }

    /// Aerodynamic drag of eq. (9), at the combined COG, against the horizontal velocity.
    fn apply_drag(&mut self, model: &VehicleModel) {
        let v = self.in_road_plane(self.cog_velocity(model));
        let speed = v.length();
        if speed <= 0.0 {
            return;
        }
        let drag = -v / speed * model.aero.drag_force_n(speed);
        let point = self.cog_ws(model);
        self.add_force_at(0, drag, point);
    }

    /// Worst joint constraint error over the joints rapier solves (merged links have none):
    /// distance between the two joint anchors (m) and misalignment of the axes (rad), from the
    /// body poses.
    pub fn joint_error(&self) -> (f64, f64) {
        self.joints.iter().fold((0.0_f64, 0.0_f64), |worst, j| {
            let p = self.world.bodies[self.bodies[j.parent_body]].position();
            let c = self.world.bodies[self.bodies[j.child_body]].position();
            let expected = *p * j.origin_in_parent;
            let mut gap = c.translation - expected.translation;
            if let Some(free) = j.free_axis {
                let along = expected.rotation * free;
                gap -= along * gap.dot(along);
            }
            let dist = gap.length();
            let ang = (expected.rotation * j.axis).angle_between(c.rotation * j.axis);
            (worst.0.max(dist), worst.1.max(ang))
        })
    }

    /// Mechanical energy of the scene: kinetic (translation, rotation, wheel spin with the
    /// reflected rotors) plus gravitational potential (z = 0 at road level), J.
    pub fn mechanical_energy_j(&self, model: &VehicleModel) -> f64 {
        let g = model.gravity_mps2;
        (0..self.bodies.len())
            .map(|i| {
                let rb = &self.world.bodies[self.bodies[i]];
                let p = &self.props[i];
                let rot = Matrix::from_quat(*rb.rotation());
                let w = rb.angvel();
                let iw = rot * p.inertia_ls * rot.transpose() * w;
                0.5 * p.mass_kg * rb.linvel().length_squared()
                    + 0.5 * w.dot(iw)
                    + p.mass_kg * g * self.com_ws(i).z
            })
            .sum()
    }

    /// Energy stored in the tyres' radial springs, ½ k δ², J.
    pub fn tyre_spring_energy_j(&self, model: &VehicleModel, contacts: &[WheelContact]) -> f64 {
        model
            .wheels
            .iter()
            .zip(contacts)
            .map(|(w, c)| 0.5 * w.tyre.radial_stiffness_n_per_m * c.penetration_m.powi(2))
            .sum()
    }

    /// The transient tyre states (contact-patch deflections).
    pub fn tyre_states(&self) -> &[TransientSlip] {
        &self.tyres
    }
}

/// The chassis pose at the start: the flat-road equilibrium pose, moved so that the COG is over
/// the start position, turned to the start heading and tilted onto the road plane. Without a
/// start pose on a flat road, the equilibrium pose itself (chassis frame over the origin).
fn start_pose(model: &VehicleModel, start: Option<StartPose>, surface: &Surface) -> Isometry3<f64> {
    let flat = equilibrium_pose(model);
    let cog = flat * nalgebra::Point3::from(model.cog_cs());
    let start = match start {
        None if *surface == Surface::default() => return flat,
        None => StartPose {
            x_m: cog.x,
            y_m: cog.y,
            yaw_rad: 0.0,
        },
        Some(s) => s,
    };
    // Rotated about the ground point under the COG, the COG (at height h) moves by h along the
    // normal: that point is placed h n_xy back, so the COG is over the start position.
    let n = surface.normal();
    let (gx, gy) = (start.x_m - n.x * cog.z, start.y_m - n.y * cog.z);
    let place = Isometry3::translation(gx, gy, surface.height_m(gx, gy));
    let turn = Isometry3::from_parts(
        nalgebra::Translation3::identity(),
        surface.orientation(start.yaw_rad),
    );
    place * turn * Isometry3::translation(-cog.x, -cog.y, 0.0) * flat
}

/// Chassis pose with every tyre at its static deflection Z_i / k_i: height, pitch and roll
/// fitted to the wheel-centre heights (exact for three wheels).
fn equilibrium_pose(model: &VehicleModel) -> Isometry3<f64> {
    let loads = model.static_wheel_loads_n();
    let n = model.wheels.len();
    let a = nalgebra::DMatrix::from_fn(n, 3, |r, c| match c {
        0 => 1.0,
        1 => model.wheels[r].centre_cs.x,
        _ => model.wheels[r].centre_cs.y,
    });
    let b = nalgebra::DVector::from_fn(n, |r, _| {
        let w = &model.wheels[r];
        w.radius_m - loads[r] / w.tyre.radial_stiffness_n_per_m - w.centre_cs.z
    });
    let sol = (a.transpose() * &a)
        .try_inverse()
        .map(|inv| inv * a.transpose() * &b);
    let (z0, slope_x, slope_y) = match sol {
        Some(s) => (s[0], s[1], s[2]),
        None => (b.mean(), 0.0, 0.0),
    };
    // z_i = z0 − x_i sin(pitch) + y_i sin(roll) for small angles.
    let pitch = (-slope_x).asin();
    let roll = slope_y.asin();
    Isometry3::from_parts(
        nalgebra::Translation3::new(0.0, 0.0, z0),
        nalgebra::UnitQuaternion::from_euler_angles(roll, pitch, 0.0),
    )
}

/// Wheel loads after the vehicle has settled at rest on a flat road with friction `mu`:
/// the mean Z_i over the last quarter of `seconds` of simulation with zero torque, N.
pub fn settled_wheel_loads_n(model: &VehicleModel, dt_s: f64, seconds: f64, mu: f64) -> Vec<f64> {
    settle(model, dt_s, seconds, mu).0
}

/// [`settled_wheel_loads_n`] and the settled scene.
fn settle(model: &VehicleModel, dt_s: f64, seconds: f64, mu: f64) -> (Vec<f64>, VehicleWorld) {
    let n = model.wheels.len();
    let mut world = VehicleWorld::new(model, dt_s, PhysicsSettings::default(), 0.0);
    let actuation = Actuation::zero(n);
    let mus = vec![mu; n];
    let mut contacts = vec![WheelContact::default(); n];
    let steps = (seconds / dt_s).round().max(4.0) as usize;
    let averaged_from = steps - steps / 4;
    let mut sum = vec![0.0; n];
    for k in 0..steps {
        world.step(model, &actuation, &mus, &mut contacts);
        if k >= averaged_from {
            for (s, c) in sum.iter_mut().zip(&contacts) {
                *s += c.fz_n;
            }
        }
    }
    let count = (steps - averaged_from) as f64;
    (sum.into_iter().map(|s| s / count).collect(), world)
}

/// Largest difference between a settled wheel load and its static one, as a share of the mean
/// static load, for [`check_stands`].
const MAX_SETTLED_LOAD_DEVIATION: f64 = 0.25;

/// Whether the vehicle stands on its wheels: settled at rest on a flat road (1 s at 1 ms; 2 s when sprung),
/// every wheel load within 25 % of the mean static load of its statics value. A vehicle whose
/// wheels sink through the road (tyres too soft for the weight), whose body rests on the
/// ground or whose wheels carry no load fails with the two sets of loads.
pub fn check_stands(model: &VehicleModel) -> Result<(), String> {
    let statics = model.static_wheel_loads_n();
    // A sprung body (about 1.3 Hz, damping ratio 0.3) needs 2 s to come to rest on its springs.
    let seconds = if model.is_sprung() { 2.0 } else { 1.0 };
    let (settled, world) = settle(model, 0.001, seconds, 0.8);
    let mean = statics.iter().sum::<f64>() / statics.len().max(1) as f64;
    // Written so that a NaN anywhere fails.
    let stands = statics
        .iter()
        .zip(&settled)
        .all(|(a, b)| (a - b).abs() <= MAX_SETTLED_LOAD_DEVIATION * mean);
    if stands {
        return check_off_the_stops(model, &world);
    }
    let fmt = |z: &[f64]| {
        z.iter()
            .map(|v| format!("{v:.4e}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    Err(format!(
        "the vehicle does not stand on its wheels: settled wheel loads [{}] N against statics [{}] N (a tyre radial stiffness far too low or too high for the weight, wheels that do not reach the road, or a mass that is not physical?)",
        fmt(&settled),
        fmt(&statics)
    ))
}

/// A sprung vehicle at rest must not sit on its bump or rebound stops: in `world`, settled at
/// rest on a flat road, every strut's travel within its limits.
fn check_off_the_stops(model: &VehicleModel, world: &VehicleWorld) -> Result<(), String> {
    for (i, (s, st)) in model.suspension.iter().zip(&world.suspension).enumerate() {
        let Some(s) = s else { continue };
        if !(st.travel_m > s.travel_min_m && st.travel_m < s.travel_max_m) {
            return Err(format!(
                "wheel {} rests on its {} stop: travel {:.4} m at rest, limits [{}, {}] m ({}: suspension.{}: a preload or spring rate that cannot hold the vehicle at its design height?)",
                model.wheels[i].number,
                if st.travel_m >= s.travel_max_m {
                    "bump"
                } else {
                    "rebound"
                },
                st.travel_m,
                s.travel_min_m,
                s.travel_max_m,
                model.params_path.display(),
                s.group
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn preset() -> VehicleModel {
        let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../models/three_wheel_ev.urdf");
        match VehicleModel::load(&urdf, None) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn joint_error_measures_a_displaced_body() {
        let model = preset();
        let mut w = VehicleWorld::new(&model, 0.001, PhysicsSettings::default(), 0.0);
        assert!(w.joint_error().0 < 1e-12);
        // Move the rear wheel 1 mm off its axle and tilt it by 2 mrad.
        let rb = &mut w.world.bodies[w.bodies[w.link_body[model.wheels[2].link]]];
        let mut pose = *rb.position();
        pose.translation.x += 1e-3;
        pose.rotation = Rotation::from_axis_angle(Vector::X, 2e-3) * pose.rotation;
        rb.set_position(pose, false);
        let (m, rad) = w.joint_error();
        assert!((m - 1e-3).abs() < 1e-9, "{m}");
        assert!((rad - 2e-3).abs() < 1e-9, "{rad}");
    }

    /// The whole vehicle in the chassis frame, from one layout's bodies.
    fn whole(layout: &BodyLayout, model: &VehicleModel) -> MassProps {
        let bodies: Vec<MassProps> = layout
            .props
            .iter()
            .enumerate()
            .map(|(b, p)| p.transformed(&model.links[layout.root_link[b]].pose_cs))
            .collect();
        MassProps::combined(&bodies)
    }

    #[test]
    fn rigid_steering_merges_the_knuckles_without_changing_the_mass_properties() {
        let model = preset();
        let rigid = BodyLayout::of(&model, SteeringJoints::Rigid);
        let servo = BodyLayout::of(&model, SteeringJoints::Servo);
        assert_eq!((rigid.props.len(), servo.props.len()), (4, 6));
        // Every wheel's carrier is the chassis body.
        for w in &model.wheels {
            let carrier = model.links[w.link].parent;
            assert_eq!(carrier.map(|p| rigid.link_body[p]), Some(0));
        }
        // The chassis body by hand, from the URDF's numbers: chassis 310 kg at
        // (-0.710097, 0, 0.429032) with Iyy 141.6 kg m², knuckles 3 kg at (0, ±0.55, 0) with
        // Iyy 0.01 kg m²; Iyy about the common centre by the parallel-axis theorem.
        let chassis = &rigid.props[0];
        let (xc, zc) = (310.0 * -0.710097 / 316.0, 310.0 * 0.429032 / 316.0);
        let iyy = 141.6
            + 310.0 * ((-0.710097 - xc).powi(2) + (0.429032 - zc).powi(2))
            + 2.0 * (0.01 + 3.0 * (xc * xc + zc * zc));
        assert!((chassis.mass_kg - 316.0).abs() < 1e-12);
        assert!((chassis.com_m - Vector3::new(xc, 0.0, zc)).norm() < 1e-12);
        assert!(
            (chassis.inertia_kgm2[(1, 1)] - iyy).abs() < 1e-9,
            "{} vs {iyy}",
            chassis.inertia_kgm2[(1, 1)]
        );
        // Same total mass, the vehicle's COG, and the same inertia tensor about it.
        let (a, b) = (whole(&rigid, &model), whole(&servo, &model));
        for w in [a, b] {
            assert!((w.mass_kg - model.total_mass_kg()).abs() < 1e-9);
            assert!((w.com_m - model.cog_cs()).norm() < 1e-12);
        }
        let (ia, ib) = (a.inertia_kgm2, b.inertia_kgm2);
        assert!((ia - ib).norm() < 1e-9, "{ia} vs {ib}");
    }

    #[test]
    fn gyroscopic_torque_is_that_of_the_wheel_and_its_rotor() {
        let model = preset();
        // Typed from the URDF and Table A1: rear wheel J_w = 1.055 kg m² about the axle and
        // 0.5275 across it, G = 5.033, J_m = 0.096 kg m²; front wheel 0.6847 and 0.34235,
        // direct drive (G = 1), J_m = 0.060 kg m².
        let wheels = [
            (2, 1.055, 0.5275, 5.033, 0.096),
            (0, 0.6847, 0.34235, 1.0, 0.060),
        ];
        let (yaw_rate, spin) = (0.5, 70.0);
        for joints in [JointFormulation::Impulse, JointFormulation::Multibody] {
            let settings = PhysicsSettings {
                joints,
                ..PhysicsSettings::default()
            };
            let mut w = VehicleWorld::new(&model, 0.001, settings, 0.0);
            for (wheel, j_w, j_d, g, j_m) in wheels {
                // The carrier (the chassis) yaws, the wheel spins about its axle (world y in
                // the pitched equilibrium pose) relative to it.
                let body = w.link_body[model.wheels[wheel].link];
                let carrier = w.carrier_body(&model, wheel);
                assert_eq!(carrier, 0);
                w.world.bodies[w.bodies[carrier]]
                    .set_angvel(Vector::new(0.0, 0.0, yaw_rate), false);
                w.world.bodies[w.bodies[body]].set_angvel(Vector::new(0.0, spin, yaw_rate), false);
                w.world.bodies[w.bodies[carrier]].reset_torques(false);
                let f = w.wheel_frame(&model, wheel);
                w.apply_gyroscopic(&model.wheels[wheel], wheel, &f, body, carrier);
                let torque = w.world.bodies[w.bodies[carrier]].user_torque();
                // −ω × H with ω = Ω z + ω_w y and H = (J_w + G J_m) ω_w y + J_d Ω z is
                // Ω ω_w (J_w + G J_m − J_d) about x; the joint adds Ω ω_w J_d, the reaction of
                // turning the wheel's axle, so the carrier feels −Ω × H = Ω ω_w (J_w + G J_m).
                // The multibody's reduced coordinates hold −ω × (I ω) of the body, whose axial
                // inertia is J_w + G² J_m: only the rotor's share Ω ω_w (G − G²) J_m is added.
                let expected = match joints {
                    JointFormulation::Impulse => yaw_rate * spin * (j_w + g * j_m - j_d),
                    JointFormulation::Multibody => yaw_rate * spin * (g - g * g) * j_m,
                };
                // With G² J_m in H (impulse joints; the multibody had no term of its own).
                let reflected = yaw_rate * spin * (j_w + g * g * j_m - j_d);
                eprintln!(
                    "{joints:?}, wheel {}: torque {torque:?} N m, expected {expected} about x (impulse joints with G² J_m in H: {reflected})",
                    wheel + 1
                );
                assert!((torque.x - expected).abs() < 1e-9 * reflected, "{torque:?}");
                assert!(torque.y.abs() < 1e-9 && torque.z.abs() < 1e-9, "{torque:?}");
            }
        }
    }

    #[test]
    fn a_heightfield_tilted_as_a_plane_gives_the_planes_contact() {
        let model = preset();
        let (grade, cross) = (4.0, -3.0);
        let setup = |surface| WorldSetup {
            dt_s: 0.001,
            settings: PhysicsSettings::default(),
            steering: SteeringJoints::Rigid,
            initial_speed_mps: 5.0,
            start: Some(StartPose {
                x_m: 1.0,
                y_m: 0.5,
                yaw_rad: 0.3,
            }),
            surface,
        };
        let plane = VehicleWorld::build(
            &model,
            &setup(Surface {
                grade_percent: grade,
                cross_slope_percent: cross,
            }),
        );
        // The same plane as a grid of heights over a flat road.
        let mut heights = Vec::new();
        for j in 0..81 {
            for i in 0..81 {
                let (x, y) = (-20.0 + 0.5 * i as f64, -20.0 + 0.5 * j as f64);
                heights.push((grade * x + cross * y) / 100.0);
            }
        }
        let grid =
            evsim_road::profile::HeightGrid::new((-20.0, -20.0), (0.5, 0.5), (81, 81), heights)
                .unwrap_or_else(|e| panic!("{e}"));
        let mut field = VehicleWorld::build(&model, &setup(Surface::default()));
        field.set_road(Arc::new(RoadProfile::of_grid(grid)));
        // Every wheel of the vehicle placed on the plane, and lowered 1 and 5 mm into it.
        for i in 0..model.wheels.len() {
            let r = model.wheels[i].radius_m;
            for sink in [0.0, 0.001, 0.005] {
                let mut f = plane.wheel_frame(&model, i);
                f.centre -= plane.normal * sink;
                let (a, down_a) = plane.contact(&f, r);
                let (b, down_b) = field.contact(&f, r);
                let ((na, pa), (nb, pb)) = (
                    a.unwrap_or_else(|| panic!("plane: no contact")),
                    b.unwrap_or_else(|| panic!("grid: no contact")),
                );
                assert!((na - nb).length() < 1e-9, "{na:?} {nb:?}");
                assert!((pa - pb).abs() < 1e-9, "{pa} {pb}");
                assert!((down_a - down_b).length() < 1e-9);
            }
        }
    }

    #[test]
    fn initial_speed_rolls_every_wheel() {
        let model = preset();
        let w = VehicleWorld::new(&model, 0.001, PhysicsSettings::default(), 10.0);
        assert!((w.forward_speed_mps(&model) - 10.0).abs() < 1e-9);
        for i in 0..3 {
            let s = w.wheel_state(&model, i);
            assert!((s.omega_w_radps * 0.27 - 10.0).abs() < 1e-9);
        }
    }

    #[test]
    fn magic_formula_tyres_self_align_and_run_straight() {
        let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        let model = VehicleModel::load(
            &models.join("three_wheel_ev.urdf"),
            Some(&models.join("three_wheel_ev_mf.toml")),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let mut w = VehicleWorld::build(
            &model,
            &WorldSetup {
                dt_s: 0.001,
                settings: PhysicsSettings::default(),
                steering: SteeringJoints::Kinematic,
                initial_speed_mps: 10.0,
                start: None,
                surface: Surface::default(),
            },
        );
        let mut contacts = vec![WheelContact::default(); 3];
        let mut actuation = Actuation::zero(3);
        let mu = [0.807; 3];
        // Straight: the symmetrised tyres neither pull nor yaw the vehicle.
        for _ in 0..500 {
            w.step(&model, &actuation, &mu, &mut contacts);
        }
        let straight = w.chassis_motion(&model);
        assert!(straight.yaw_rate_radps.abs() < 1e-6, "{straight:?}");
        assert!(
            contacts.iter().all(|c| c.forces.mz_nm.abs() < 1e-3),
            "{contacts:?}"
        );
        // A left turn: every side force points left, every aligning moment turns its wheel
        // back to the right, with a pneumatic trail of a few cm.
        actuation.steer_rad = vec![0.03, 0.03, 0.0];
        for _ in 0..2500 {
            w.step(&model, &actuation, &mu, &mut contacts);
        }
        assert!(w.chassis_motion(&model).yaw_rate_radps > 0.1);
        for c in &contacts {
            let trail_m = -c.forces.mz_nm / c.forces.fy_n;
            assert!(c.forces.fy_n > 50.0 && c.forces.mz_nm < 0.0, "{c:?}");
            assert!(trail_m > 0.01 && trail_m < 0.05, "{trail_m} {c:?}");
        }
    }
}
