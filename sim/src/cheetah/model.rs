//! The half-cheetah as `robots::HALF_CHEETAH_URDF` gives it, parsed with `urdf-rs`: bodies, capsules,
//! masses and inertias, joint origins, ranges, damping and gears (`<limit effort>`), plus the joint
//! fields URDF has no place for ([`JOINT_PASSIVE`]), checked against the URDF's joint names.

use crate::SimError;
use crate::model;
use rapier3d::prelude::Rotation;
use std::sync::OnceLock;

/// The six actuated joints, in MuJoCo's (and the action's) order.
pub const JOINT_NAMES: [&str; 6] = ["bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot"];

/// MuJoCo joint fields URDF has no place for, per leg joint in [`JOINT_NAMES`] order:
/// `(name, stiffness (N m/rad, spring to 0), armature (kg m²))`, from `half_cheetah.xml`.
pub const JOINT_PASSIVE: [(&str, f32, f32); 6] = [
    ("bthigh", 240.0, 0.1),
    ("bshin", 180.0, 0.1),
    ("bfoot", 120.0, 0.1),
    ("fthigh", 180.0, 0.1),
    ("fshin", 120.0, 0.1),
    ("ffoot", 60.0, 0.1),
];

/// A capsule in a body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// Centre in the body frame.
    pub offset: [f32; 3],
    /// Orientation in the body frame, `(w, x, y, z)`; the capsule's axis is its local z.
    pub rotation: [f32; 4],
    /// Radius (m).
    pub radius: f32,
    /// Half of the cylinder part's length (MuJoCo's second `size`).
    pub half_length: f32,
}

/// One body of the cheetah with the joint that attaches it to its parent.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyModel {
    /// Link name.
    pub name: String,
    /// Index of the parent body in [`CheetahModel::bodies`] (`None` for the torso).
    pub parent: Option<usize>,
    /// Joint origin in the parent's frame (for the torso: the world position at `qpos = 0`).
    pub origin: [f32; 3],
    /// Joint range (rad); the torso's root is unlimited.
    pub range: Option<[f32; 2]>,
    /// Joint damping (N m s/rad).
    pub damping: f32,
    /// Motor gear (N m per unit of action).
    pub gear: f32,
    /// Joint stiffness (N m/rad), spring to 0.
    pub stiffness: f32,
    /// Joint armature (kg m²).
    pub armature: f32,
    /// Mass (kg).
    pub mass: f32,
    /// Centre of mass in the body frame.
    pub com: [f32; 3],
    /// Principal moments of inertia (kg m²).
    pub principal_inertia: [f32; 3],
    /// Orientation of the principal axes in the body frame, `(w, x, y, z)`.
    pub inertia_rotation: [f32; 4],
    /// Collision capsules.
    pub capsules: Vec<Capsule>,
}

/// The parsed cheetah: torso first, then the leg bodies in [`JOINT_NAMES`] order.
#[derive(Debug, Clone, PartialEq)]
pub struct CheetahModel {
    /// Torso, bthigh, bshin, bfoot, fthigh, fshin, ffoot.
    pub bodies: Vec<BodyModel>,
}

fn model_error(reason: impl Into<String>) -> SimError {
    SimError::Model { model: "half_cheetah.urdf".into(), reason: reason.into() }
}

fn v3(v: &[f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

/// URDF `rpy` (fixed-axis roll, pitch, yaw) as a quaternion `(w, x, y, z)`.
fn rpy_to_quat(rpy: [f32; 3]) -> [f32; 4] {
    let q = Rotation::from_rotation_z(rpy[2]) * Rotation::from_rotation_y(rpy[1]) * Rotation::from_rotation_x(rpy[0]);
    [q.w, q.x, q.y, q.z]
}

pub(super) fn quat(q: [f32; 4]) -> Rotation {
    Rotation::from_xyzw(q[1], q[2], q[3], q[0]).normalize()
}

/// Reads the cheetah from URDF text (`robots::HALF_CHEETAH_URDF`), adding [`JOINT_PASSIVE`].
pub fn cheetah_from_urdf(text: &str) -> Result<CheetahModel, SimError> {
    let robot = model::parse_urdf("half_cheetah.urdf", text)?;
    let link = |name: &str| {
        robot.links.iter().find(|l| l.name == name).ok_or_else(|| model_error(format!("no link named '{name}'")))
    };
    let joint = |name: &str| {
        robot.joints.iter().find(|j| j.name == name).ok_or_else(|| model_error(format!("no joint named '{name}'")))
    };
    // The planar root: rootx (slide x) -> rootz (slide z) -> rooty (hinge y) -> torso.
    let expect_axis = |name: &str, axis: [f32; 3]| -> Result<(), SimError> {
        let j = joint(name)?;
        if v3(&j.axis.xyz) != axis {
            return Err(model_error(format!("joint '{name}' must have axis {axis:?}")));
        }
        Ok(())
    };
    expect_axis("rootx", [1.0, 0.0, 0.0])?;
    expect_axis("rootz", [0.0, 0.0, 1.0])?;
    expect_axis("rooty", [0.0, 1.0, 0.0])?;
    if joint("rooty")?.child.link != "torso" {
        return Err(model_error("joint 'rooty' must carry the torso"));
    }
    let root_origin = {
        let mut o = [0.0f32; 3];
        for name in ["rootx", "rootz", "rooty"] {
            let xyz = v3(&joint(name)?.origin.xyz);
            for i in 0..3 {
                o[i] += xyz[i];
            }
        }
        o
    };

    let body = |name: &str, parent: Option<usize>, origin: [f32; 3]| -> Result<BodyModel, SimError> {
        let l = link(name)?;
        let inertial = &l.inertial;
        let i = &inertial.inertia;
        if i.ixy != 0.0 || i.ixz != 0.0 || i.iyz != 0.0 {
            return Err(model_error(format!(
                "link '{name}': inertia must be principal (rotate it with the origin's rpy)"
            )));
        }
        let mass = inertial.mass.value as f32;
        if !(mass.is_finite() && mass > 0.0) {
            return Err(model_error(format!("link '{name}' needs a positive <mass>")));
        }
        let mut capsules = Vec::new();
        for c in &l.collision {
            match c.geometry {
                urdf_rs::Geometry::Capsule { radius, length } if radius > 0.0 && length >= 0.0 => {
                    capsules.push(Capsule {
                        offset: v3(&c.origin.xyz),
                        rotation: rpy_to_quat(v3(&c.origin.rpy)),
                        radius: radius as f32,
                        half_length: length as f32 / 2.0,
                    })
                }
                ref other => {
                    return Err(model_error(format!("link '{name}': collisions must be capsules, found {other:?}")));
                }
            }
        }
        if capsules.is_empty() {
            return Err(model_error(format!("link '{name}' has no <collision>")));
        }
        Ok(BodyModel {
            name: name.to_string(),
            parent,
            origin,
            range: None,
            damping: 0.0,
            gear: 0.0,
            stiffness: 0.0,
            armature: 0.0,
            mass,
            com: v3(&inertial.origin.xyz),
            principal_inertia: [i.ixx as f32, i.iyy as f32, i.izz as f32],
            inertia_rotation: rpy_to_quat(v3(&inertial.origin.rpy)),
            capsules,
        })
    };

    let mut bodies = vec![body("torso", None, root_origin)?];
    for (name, (passive_name, stiffness, armature)) in JOINT_NAMES.iter().zip(JOINT_PASSIVE) {
        debug_assert_eq!(*name, passive_name);
        let j = joint(name)?;
        if j.child.link != *name {
            return Err(model_error(format!("joint '{name}' must carry link '{name}'")));
        }
        if j.joint_type != urdf_rs::JointType::Revolute {
            return Err(model_error(format!("joint '{name}' must be revolute")));
        }
        if v3(&j.axis.xyz) != [0.0, 1.0, 0.0] || v3(&j.origin.rpy) != [0.0; 3] {
            return Err(model_error(format!(
                "joint '{name}' must turn about y with an unrotated origin (planar model)"
            )));
        }
        let parent = bodies
            .iter()
            .position(|b| b.name == j.parent.link)
            .ok_or_else(|| model_error(format!("joint '{name}': parent '{}' must come before it", j.parent.link)))?;
        let range = [j.limit.lower as f32, j.limit.upper as f32];
        if !(range[0] < range[1]) {
            return Err(model_error(format!("joint '{name}' needs lower < upper limits")));
        }
        let mut b = body(name, Some(parent), v3(&j.origin.xyz))?;
        b.range = Some(range);
        b.damping = j.dynamics.as_ref().map_or(0.0, |d| d.damping as f32);
        b.gear = j.limit.effort as f32;
        b.stiffness = stiffness;
        b.armature = armature;
        bodies.push(b);
    }
    Ok(CheetahModel { bodies })
}

/// The embedded model, parsed once per process.
pub fn cheetah_model() -> &'static CheetahModel {
    static MODEL: OnceLock<CheetahModel> = OnceLock::new();
    // The embedded model is checked by tests; failing here is a build defect, not user input.
    MODEL.get_or_init(|| cheetah_from_urdf(robots::HALF_CHEETAH_URDF).expect("embedded half_cheetah.urdf is valid"))
}
