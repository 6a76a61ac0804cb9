//! What a URDF alone says about a vehicle: its bodies, mass and COG, the joints that look
//! like wheels, steering and casters, and what could not be decided. `evsim vehicle FILE`
//! without a parameter file prints it, and `--template` writes a parameter file from it.
//!
//! Rules (chassis frame = the root link's, turned so that the given forward axis is +x; +x by
//! REP 103):
//! - a wheel is a `continuous` joint whose spin axis is lateral (±y within 8°) and whose link
//!   has a cylinder about that axis, a sphere or a mesh that gives a radius, with its lowest
//!   point within a quarter of its radius of the lowest wheel's (a spinning sensor up on the
//!   chassis is not a wheel);
//! - its steering joint is the `revolute` joint (or `continuous` joint with limits) directly
//!   above it, if its axis is within 60° of the vertical and its limits hold 0;
//! - a caster is a wheel under a swivel about a near-vertical axis that turns all the way round
//!   (`continuous` without limits, or limits a full turn apart):
//!   the wheel is passive and the swivel locked;
//! - every other movable joint is locked at its zero.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use crate::error::VehicleError;
use crate::model::{
    AXLE_MIN_LATERAL, JointKind, LinkModel, STEER_AXIS_MIN_UP, cog_of, compile_links,
    fixed_subtree_props, geometry_radius_m, left_axle_ls, off_centre, steer_limits,
    support_loads_n,
};
use crate::params::ForwardAxis;
use crate::urdf::{Urdf, UrdfJointType};

/// A joint that looks like a wheel's spin joint.
#[derive(Debug, Clone, PartialEq)]
pub struct WheelCandidate {
    /// The spin joint.
    pub joint: String,
    /// The wheel link.
    pub link: String,
    /// Radius, m, and the shape it came from.
    pub radius_m: f64,
    /// Where the radius came from.
    pub radius_source: String,
    /// Wheel centre in the chassis frame at zero joint angles, m.
    pub centre_cs: Vector3<f64>,
    /// The URDF spin axis in the chassis frame, unit.
    pub axis_cs: Vector3<f64>,
    /// Whether the URDF axis points to the right (a positive joint angle rolls backwards).
    pub axis_points_right: bool,
    /// The steering joint above it.
    pub steer_joint: Option<String>,
    /// The caster swivel above it (then the wheel is passive).
    pub caster_swivel: Option<String>,
    /// Mass of the wheel body (the link and what is fixed to it), kg.
    pub mass_kg: f64,
    /// Inertia about the axle, kg m².
    pub spin_inertia_kgm2: f64,
}

impl WheelCandidate {
    /// A wheel a motor may drive (casters roll passively).
    pub fn driven(&self) -> bool {
        self.caster_swivel.is_none()
    }
}

/// Everything [`discover`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Discovery {
    /// `<robot name>`.
    pub name: String,
    /// The URDF file.
    pub urdf_path: PathBuf,
    /// The root link's axis taken as forward.
    pub forward: ForwardAxis,
    /// Every link: name, mass (kg) and the body it belongs to once fixed and locked joints are
    /// merged.
    pub links: Vec<(String, f64, String)>,
    /// Total mass, kg.
    pub total_mass_kg: f64,
    /// Centre of gravity in the chassis frame, m.
    pub cog_cs: Vector3<f64>,
    /// Wheels, front to rear, left before right.
    pub wheels: Vec<WheelCandidate>,
    /// Static wheel loads of the wheels, N (statics, equal tyre stiffness).
    pub static_loads_n: Vec<f64>,
    /// Movable joints that are neither a wheel's spin nor steering joint, locked: name, type
    /// and why.
    pub locked: Vec<(String, UrdfJointType, String)>,
    /// What could not be decided, in words.
    pub undecided: Vec<String>,
    /// Bounding box of all shapes (and wheels) in the chassis frame: min and max corners, m.
    pub bounds_cs: Option<(Vector3<f64>, Vector3<f64>)>,
}

/// Limits this far apart (a turn, less a degree) make a swivel a caster's, rad.
const FULL_TURN_RAD: f64 = 2.0 * std::f64::consts::PI - 0.0175;

/// How far above the lowest wheel's contact point another wheel's may be, in its radius.
const CONTACT_TOLERANCE_RADII: f64 = 0.25;

/// Reads what the URDF says about the vehicle (see the module's rules). Errors are the URDF's
/// structural ones; everything else is reported in [`Discovery::undecided`].
pub fn discover(
    robot: &Urdf,
    urdf_path: &Path,
    package_paths: &[PathBuf],
    forward: ForwardAxis,
) -> Result<Discovery, VehicleError> {
    let links = compile_links(robot, forward).map_err(|e| e.in_file(urdf_path))?;
    let mut undecided = Vec::new();
    let mut candidates: Vec<(usize, WheelCandidate)> = Vec::new();
    for (i, link) in links.iter().enumerate() {
        let Some(joint) = link.joint.as_ref().filter(|j| j.kind == JointKind::Spin) else {
            continue;
        };
        let raw = robot
            .joints
            .iter()
            .find(|j| j.name == joint.name)
            .map_or([0.0; 3], |j| j.axis);
        let Ok(axle_ls) = left_axle_ls(link, joint, raw) else {
            continue; // not lateral: a sensor, a swivel or a steering wheel
        };
        let (radius_m, radius_source) = match geometry_radius_m(
            robot,
            &links,
            i,
            &axle_ls,
            urdf_path,
            package_paths,
        ) {
            Ok((r, source, centre)) if off_centre(&centre, &axle_ls, r).is_some() => {
                undecided.push(format!(
                    "joint {}: {} ({source})",
                    joint.name,
                    off_centre(&centre, &axle_ls, r).unwrap_or_default()
                ));
                continue;
            }
            Ok((r, source, _)) if !(r.is_finite() && r > 0.0) => {
                undecided.push(format!(
                        "joint {} spins about a lateral axis but its radius {r} m ({source}) is not > 0",
                        joint.name
                    ));
                continue;
            }
            Ok((r, source, _)) => (r, source),
            Err(reason) => {
                undecided.push(format!(
                    "joint {} spins about a lateral axis but its radius is unknown: {reason}",
                    joint.name
                ));
                continue;
            }
        };
        let body = fixed_subtree_props(&links, i);
        let parent_joint = link
            .parent
            .and_then(|p| links[p].joint.as_ref().map(|j| (p, j)));
        let vertical = |p: usize, axis: &Vector3<f64>| {
            (links[p].pose_cs.rotation * axis).z.abs() >= STEER_AXIS_MIN_UP
        };
        let limits = |name: &str| {
            robot
                .joints
                .iter()
                .find(|u| u.name == name)
                .and_then(steer_limits)
        };
        // A swivel that turns all the way round (no limits, or limits a turn apart) is a
        // caster's; one with a steering range steers.
        let full_turn = |name: &str| limits(name).is_none_or(|(lo, hi)| hi - lo >= FULL_TURN_RAD);
        let steer_joint = parent_joint
            .filter(|(p, j)| {
                limits(&j.name).is_some_and(|(lo, hi)| lo <= 0.0 && 0.0 <= hi)
                    && !full_turn(&j.name)
                    && vertical(*p, &j.axis)
            })
            .map(|(_, j)| j.name.clone());
        let caster_swivel = parent_joint
            .filter(|(p, j)| {
                j.urdf_type != UrdfJointType::Fixed && full_turn(&j.name) && vertical(*p, &j.axis)
            })
            .map(|(_, j)| j.name.clone());
        let axle_cs = link.pose_cs.rotation * joint.axis.into_inner();
        candidates.push((
            i,
            WheelCandidate {
                joint: joint.name.clone(),
                link: link.name.clone(),
                radius_m,
                radius_source,
                centre_cs: link.pose_cs.translation.vector,
                axis_cs: axle_cs,
                axis_points_right: axle_cs.y < 0.0,
                steer_joint,
                caster_swivel,
                mass_kg: body.mass_kg,
                spin_inertia_kgm2: axle_ls.dot(&(body.inertia_kgm2 * axle_ls.into_inner())),
            },
        ));
    }
    // Only wheels that reach the ground.
    let lowest = candidates
        .iter()
        .map(|(_, w)| w.centre_cs.z - w.radius_m)
        .fold(f64::INFINITY, f64::min);
    candidates.retain(|(_, w)| {
        let high = w.centre_cs.z - w.radius_m - lowest > CONTACT_TOLERANCE_RADII * w.radius_m;
        if high {
            undecided.push(format!(
                "joint {} looks like a wheel but its lowest point is {:.3} m above the lowest wheel's: not a wheel (locked)",
                w.joint,
                w.centre_cs.z - w.radius_m - lowest
            ));
        }
        !high
    });
    // Front to rear, then left to right, to the millimetre (turned frames leave round-off).
    let mm = |v: f64| (v * 1000.0).round() as i64;
    candidates.sort_by_key(|(_, w)| (-mm(w.centre_cs.x), -mm(w.centre_cs.y)));
    let used = |name: &str| {
        candidates
            .iter()
            .any(|(_, w)| w.joint == name || w.steer_joint.as_deref() == Some(name))
    };
    let locked = links
        .iter()
        .filter_map(|l| l.joint.as_ref())
        .filter(|j| j.urdf_type != UrdfJointType::Fixed && !used(&j.name))
        .map(|j| {
            let why = if candidates
                .iter()
                .any(|(_, w)| w.caster_swivel.as_deref() == Some(&j.name))
            {
                "caster swivel".to_string()
            } else if j.urdf_type == UrdfJointType::Prismatic {
                "a prismatic joint: name it in a [suspension.NAME] group's joints to make it the strut of the wheel below it".to_string()
            } else {
                format!("a {} joint that is no wheel's", j.urdf_type.name())
            };
            (j.name.clone(), j.urdf_type, why)
        })
        .collect();
    let total_mass_kg: f64 = links.iter().map(|l| l.mass_kg).sum();
    let cog_cs = cog_of(&links);
    if candidates.len() < 3 {
        let along_x = links.iter().any(|l| {
            l.joint.as_ref().is_some_and(|j| {
                j.kind == JointKind::Spin
                    && (l.pose_cs.rotation * j.axis.into_inner()).x.abs() >= AXLE_MIN_LATERAL
            })
        });
        undecided.push(format!(
            "{} wheel(s) found; a vehicle needs at least 3 that touch the ground{}",
            candidates.len(),
            if along_x {
                " (some continuous joints spin about the forward axis: is the vehicle's forward another axis of the root link? try --forward +y or --forward -y)"
            } else {
                ""
            }
        ));
    }
    let centres: Vec<Vector3<f64>> = candidates.iter().map(|(_, w)| w.centre_cs).collect();
    let weight = total_mass_kg * 9.81;
    let static_loads_n = if centres.is_empty() {
        Vec::new()
    } else {
        support_loads_n(&centres, weight, weight * cog_cs.x, weight * cog_cs.y)
    };
    if static_loads_n.iter().any(|z| *z < 0.0) {
        undecided.push(
            "the centre of gravity lies outside the wheels' support polygon (a negative static load)"
                .into(),
        );
    }
    Ok(Discovery {
        name: robot.name.clone(),
        urdf_path: urdf_path.to_path_buf(),
        forward,
        links: link_bodies(&links, &|name| used(name)),
        total_mass_kg,
        cog_cs,
        bounds_cs: bounds_cs(robot, &links, &candidates),
        wheels: candidates.into_iter().map(|(_, w)| w).collect(),
        static_loads_n,
        locked,
        undecided,
    })
}

/// Each link with its mass and the link whose body it is merged into: through fixed joints
/// and the locked ones (every joint `kept` does not name).
fn link_bodies(links: &[LinkModel], kept: &dyn Fn(&str) -> bool) -> Vec<(String, f64, String)> {
    let mut body = vec![0usize; links.len()];
    for (i, l) in links.iter().enumerate() {
        body[i] = match (l.parent, &l.joint) {
            (Some(p), Some(j)) if !kept(&j.name) => body[p],
            _ => i,
        };
    }
    links
        .iter()
        .zip(&body)
        .map(|(l, &b)| (l.name.clone(), l.mass_kg, links[b].name.clone()))
        .collect()
}

/// The box around every box, cylinder and sphere shape of the links (meshes by their origin
/// only) and the wheels, in the chassis frame.
fn bounds_cs(
    robot: &Urdf,
    links: &[LinkModel],
    wheels: &[(usize, WheelCandidate)],
) -> Option<(Vector3<f64>, Vector3<f64>)> {
    use crate::urdf::Geometry;
    let mut points: Vec<Vector3<f64>> = Vec::new();
    for link in links {
        let Some(u) = robot.link(&link.name) else {
            continue;
        };
        for shape in u.collisions.iter().chain(&u.visuals) {
            let half = match shape.geometry {
                Geometry::Box { size_m } => Vector3::from(size_m) / 2.0,
                Geometry::Cylinder { radius_m, length_m } => {
                    Vector3::new(radius_m, radius_m, length_m / 2.0)
                }
                Geometry::Sphere { radius_m } => Vector3::repeat(radius_m),
                Geometry::Mesh { .. } => Vector3::zeros(),
            };
            let pose = link.pose_cs * shape.origin;
            for corner in 0..8 {
                let sign = |bit: usize| if corner & bit == 0 { -1.0 } else { 1.0 };
                let c = Vector3::new(half.x * sign(1), half.y * sign(2), half.z * sign(4));
                points.push((pose * nalgebra::Point3::from(c)).coords);
            }
        }
    }
    for (_, w) in wheels {
        points.push(w.centre_cs - Vector3::z() * w.radius_m);
        points.push(w.centre_cs + Vector3::z() * w.radius_m);
    }
    let first = *points.first()?;
    Some(
        points
            .iter()
            .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const WHEEL: &str = "<inertial><mass value=\"10\"/><inertia ixx=\"0.2\" ixy=\"0\" ixz=\"0\" iyy=\"0.4\" iyz=\"0\" izz=\"0.2\"/></inertial>\
        <collision><origin rpy=\"1.5708 0 0\"/><geometry><cylinder radius=\"0.3\" length=\"0.2\"/></geometry></collision>";

    fn robot() -> Urdf {
        Urdf::parse(&robot_text()).unwrap_or_else(|e| panic!("{e}"))
    }

    fn robot_text() -> String {
        let mut text = String::from(
            "<robot name=\"cart\"><link name=\"base_footprint\"/>\
             <link name=\"base\"><inertial><origin xyz=\"0 0 0.1\"/><mass value=\"100\"/>\
             <inertia ixx=\"10\" ixy=\"0\" ixz=\"0\" iyy=\"20\" iyz=\"0\" izz=\"25\"/></inertial></link>\
             <joint name=\"fp\" type=\"fixed\"><parent link=\"base_footprint\"/><child link=\"base\"/><origin xyz=\"0 0 0.3\"/></joint>\
             <link name=\"lidar\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial>\
             <visual><geometry><cylinder radius=\"0.05\" length=\"0.05\"/></geometry></visual></link>\
             <joint name=\"spin_lidar\" type=\"continuous\"><parent link=\"base\"/><child link=\"lidar\"/><origin xyz=\"0 0 0.5\"/><axis xyz=\"0 0 1\"/></joint>\
             <link name=\"swivel\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial></link>\
             <joint name=\"caster\" type=\"continuous\"><parent link=\"base\"/><child link=\"swivel\"/><origin xyz=\"-0.8 0 -0.15\"/><axis xyz=\"0 0 1\"/></joint>",
        );
        for (name, parent, xyz, axis) in [
            ("fl", "base", "0.5 0.4 0", "0 1 0"),
            ("fr", "base", "0.5 -0.4 0", "0 -1 0"),
            ("c", "swivel", "-0.05 0 0", "0 1 0"),
        ] {
            let r = if name == "c" { "0.15" } else { "0.3" };
            text.push_str(&format!(
                "<link name=\"w_{name}\">{}</link><joint name=\"j_{name}\" type=\"continuous\"><parent link=\"{parent}\"/>\
                 <child link=\"w_{name}\"/><origin xyz=\"{xyz}\"/><axis xyz=\"{axis}\"/></joint>",
                WHEEL.replace("0.3\"", &format!("{r}\""))
            ));
        }
        text.push_str("</robot>");
        text
    }

    #[test]
    fn finds_wheels_casters_and_locks_the_rest() {
        let d = discover(&robot(), Path::new("cart.urdf"), &[], ForwardAxis::PlusX)
            .unwrap_or_else(|e| panic!("{e}"));
        let names: Vec<&str> = d.wheels.iter().map(|w| w.joint.as_str()).collect();
        assert_eq!(names, ["j_fl", "j_fr", "j_c"]);
        assert!(d.wheels[1].axis_points_right && !d.wheels[0].axis_points_right);
        assert_eq!(d.wheels[2].caster_swivel.as_deref(), Some("caster"));
        assert!(!d.wheels[2].driven() && d.wheels[0].driven());
        assert!((d.wheels[0].radius_m - 0.3).abs() < 1e-12);
        let locked: Vec<&str> = d.locked.iter().map(|l| l.0.as_str()).collect();
        assert_eq!(locked, ["spin_lidar", "caster"]);
        assert!((d.total_mass_kg - 132.0).abs() < 1e-9);
        // Statics: the loads carry the weight.
        let sum: f64 = d.static_loads_n.iter().sum();
        assert!((sum - 132.0 * 9.81).abs() < 1e-6);
        assert_eq!(d.links[1].2, "base_footprint");
        assert!(d.undecided.is_empty(), "{:?}", d.undecided);
    }

    #[test]
    fn a_tyre_on_a_fixed_child_link_gives_the_radius() {
        let mut text = robot_text();
        text = text.replace(
            "</robot>",
            "<link name=\"tyre\"><collision><origin rpy=\"1.5708 0 0\"/><geometry><cylinder radius=\"0.45\" length=\"0.2\"/></geometry></collision></link>\
             <joint name=\"tyre_fix\" type=\"fixed\"><parent link=\"w_fl\"/><child link=\"tyre\"/></joint></robot>",
        );
        let robot = Urdf::parse(&text).unwrap_or_else(|e| panic!("{e}"));
        let d = discover(&robot, Path::new("cart.urdf"), &[], ForwardAxis::PlusX)
            .unwrap_or_else(|e| panic!("{e}"));
        let fl = d.wheels.iter().find(|w| w.joint == "j_fl");
        assert!(
            fl.is_some_and(|w| (w.radius_m - 0.45).abs() < 1e-12),
            "{:?}",
            d.wheels
        );
    }
}
