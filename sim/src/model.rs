//! Typed views of the URDF models in `robots`, parsed with `urdf-rs`.
//!
//! `rapier3d-urdf` inserts a whole robot with every joint; the single-body model
//! ([`crate::PhysicsModel::SingleBody`]) simulates only the gripper subtree, so its links, joints and
//! inertials are read here and its rapier bodies are built by the task. The simulated arm reads the
//! whole robot ([`crate::fetch_robot::RobotModel`]).

use crate::SimError;
use rapier3d::math::{Pose, Rotation, Vector};
use urdf_rs::{Geometry, Robot};

/// A URDF `<origin>` as a pose.
pub(crate) fn pose_of(origin: &urdf_rs::Pose) -> Pose {
    let [x, y, z] = origin.xyz.0.map(|v| v as f32);
    let [roll, pitch, yaw] = origin.rpy.0.map(|v| v as f32);
    // URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
    Pose::from_parts(Vector::new(x, y, z), Rotation::from_euler(glam_zyx(), yaw, pitch, roll))
}

fn glam_zyx() -> rapier3d::glamx::EulerRot {
    rapier3d::glamx::EulerRot::ZYX
}

/// A collision or visual shape in a link's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A box with these half extents.
    Cuboid {
        /// Half extents along the link's x, y, z.
        half_extents: [f32; 3],
    },
    /// A cylinder along the link's z axis.
    Cylinder {
        /// Radius.
        radius: f32,
        /// Half of the height.
        half_height: f32,
    },
}

/// A shape placed in a link frame (URDF `<collision>`; rotations are not used by these models).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedShape {
    /// The shape.
    pub shape: Shape,
    /// Its centre in the link frame.
    pub offset: [f32; 3],
}

/// One finger of the parallel gripper.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerModel {
    /// Link name in the URDF.
    pub name: String,
    /// Joint origin in the gripper link's frame.
    pub origin: [f32; 3],
    /// Opening direction in the gripper link's frame.
    pub axis: [f32; 3],
    /// Joint range (m).
    pub range: [f32; 2],
    /// Link mass (kg), without armature.
    pub mass: f32,
    /// Joint damping (N s/m).
    pub damping: f32,
    /// The finger pad.
    pub collider: PlacedShape,
}

/// The Fetch gripper: palm, two fingers and the grip site the tasks observe.
#[derive(Debug, Clone, PartialEq)]
pub struct GripperModel {
    /// The palm's collision box in the gripper link's frame.
    pub palm: PlacedShape,
    /// Right then left finger (MuJoCo's joint order, hence the observation order).
    pub fingers: [FingerModel; 2],
    /// The `grip` site in the gripper link's frame.
    pub grip_site: [f32; 3],
}

/// A single rigid body: the table, the block or the puck.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidModel {
    /// Mass (kg).
    pub mass: f32,
    /// Collision shape.
    pub collider: PlacedShape,
}

fn model_error(model: &str, reason: impl Into<String>) -> SimError {
    SimError::Model { model: model.to_string(), reason: reason.into() }
}

/// Parses URDF text, naming the model in the error.
pub fn parse_urdf(model: &str, text: &str) -> Result<Robot, SimError> {
    urdf_rs::read_from_string(text).map_err(|e| model_error(model, format!("malformed URDF: {e}")))
}

fn vec3(v: &[f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

fn find_link<'a>(model: &str, robot: &'a Robot, link: &str) -> Result<&'a urdf_rs::Link, SimError> {
    robot.links.iter().find(|l| l.name == link).ok_or_else(|| model_error(model, format!("no link named '{link}'")))
}

fn first_collision(model: &str, robot: &Robot, link: &str) -> Result<PlacedShape, SimError> {
    let link_data = find_link(model, robot, link)?;
    let collision =
        link_data.collision.first().ok_or_else(|| model_error(model, format!("link '{link}' has no <collision>")))?;
    placed_shape(model, link, &collision.geometry, &collision.origin)
}

/// The first `<visual>` box of a link: the gripper approximation's palm, whose collision mesh the
/// single-body model replaces by its bounding box.
fn first_visual(model: &str, robot: &Robot, link: &str) -> Result<PlacedShape, SimError> {
    let link_data = find_link(model, robot, link)?;
    let visual =
        link_data.visual.first().ok_or_else(|| model_error(model, format!("link '{link}' has no <visual>")))?;
    placed_shape(model, link, &visual.geometry, &visual.origin)
}

fn placed_shape(model: &str, link: &str, geometry: &Geometry, origin: &urdf_rs::Pose) -> Result<PlacedShape, SimError> {
    let shape = match geometry {
        Geometry::Box { size } => {
            let s = vec3(size);
            Shape::Cuboid { half_extents: [s[0] / 2.0, s[1] / 2.0, s[2] / 2.0] }
        }
        Geometry::Cylinder { radius, length } => {
            Shape::Cylinder { radius: *radius as f32, half_height: *length as f32 / 2.0 }
        }
        other => {
            return Err(model_error(model, format!("link '{link}': unsupported collision geometry {other:?}")));
        }
    };
    let dims_ok = match shape {
        Shape::Cuboid { half_extents } => half_extents.iter().all(|h| h.is_finite() && *h > 0.0),
        Shape::Cylinder { radius, half_height } => {
            radius > 0.0 && half_height > 0.0 && radius.is_finite() && half_height.is_finite()
        }
    };
    if !dims_ok {
        return Err(model_error(model, format!("link '{link}': collision shape sizes must be positive")));
    }
    Ok(PlacedShape { shape, offset: vec3(&origin.xyz) })
}

fn link_mass(model: &str, robot: &Robot, link: &str) -> Result<f32, SimError> {
    let mass = robot
        .links
        .iter()
        .find(|l| l.name == link)
        .map(|l| l.inertial.mass.value as f32)
        .ok_or_else(|| model_error(model, format!("no link named '{link}'")))?;
    if !(mass.is_finite() && mass > 0.0) {
        return Err(model_error(model, format!("link '{link}' needs a positive <mass>")));
    }
    Ok(mass)
}

/// Reads the gripper subtree of the Fetch URDF.
pub fn gripper_from_urdf(model: &str, text: &str) -> Result<GripperModel, SimError> {
    let robot = parse_urdf(model, text)?;
    let joint = |name: &str| {
        robot
            .joints
            .iter()
            .find(|j| j.name == name)
            .ok_or_else(|| model_error(model, format!("no joint named '{name}'")))
    };
    let finger = |link: &str, joint_name: &str| -> Result<FingerModel, SimError> {
        let j = joint(joint_name)?;
        if j.parent.link != "gripper_link" || j.child.link != link {
            return Err(model_error(model, format!("joint '{joint_name}' must join gripper_link to {link}")));
        }
        if j.joint_type != urdf_rs::JointType::Prismatic {
            return Err(model_error(model, format!("joint '{joint_name}' must be prismatic")));
        }
        let range = [j.limit.lower as f32, j.limit.upper as f32];
        if !(range[0] < range[1]) {
            return Err(model_error(model, format!("joint '{joint_name}' needs lower < upper limits")));
        }
        Ok(FingerModel {
            name: link.to_string(),
            origin: vec3(&j.origin.xyz),
            axis: vec3(&j.axis.xyz),
            range,
            mass: link_mass(model, &robot, link)?,
            damping: j.dynamics.as_ref().map_or(0.0, |d| d.damping as f32),
            collider: first_collision(model, &robot, link)?,
        })
    };
    let grip = joint("grip_site")?;
    Ok(GripperModel {
        palm: first_visual(model, &robot, "gripper_link")?,
        fingers: [
            finger("r_gripper_finger_link", "r_gripper_finger_joint")?,
            finger("l_gripper_finger_link", "l_gripper_finger_joint")?,
        ],
        grip_site: vec3(&grip.origin.xyz),
    })
}

/// Reads a one-link model (table, block, puck).
pub fn rigid_from_urdf(model: &str, text: &str) -> Result<RigidModel, SimError> {
    let robot = parse_urdf(model, text)?;
    let link = robot.links.first().ok_or_else(|| model_error(model, "no <link>"))?.name.clone();
    Ok(RigidModel { mass: link_mass(model, &robot, &link)?, collider: first_collision(model, &robot, &link)? })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_fetch_gripper_has_mujoco_dimensions() {
        let g = gripper_from_urdf("fetch.urdf", robots::FETCH_URDF).unwrap();
        assert_eq!(g.grip_site, [0.02, 0.0, 0.0]);
        assert_eq!(g.fingers[0].origin, [0.0, 0.0159, 0.0]);
        assert_eq!(g.fingers[1].axis, [0.0, -1.0, 0.0]);
        assert_eq!(g.fingers[0].range, [0.0, 0.05]);
        assert_eq!(g.fingers[0].mass, 4.0);
        assert_eq!(g.fingers[0].damping, 1000.0);
        assert_eq!(
            g.fingers[0].collider,
            PlacedShape { shape: Shape::Cuboid { half_extents: [0.0385, 0.007, 0.0135] }, offset: [0.0, -0.008, 0.0] }
        );
    }

    #[test]
    fn embedded_block_and_tables_parse() {
        let block = rigid_from_urdf("block.urdf", robots::BLOCK_URDF).unwrap();
        assert_eq!(block.mass, 2.0);
        assert_eq!(block.collider.shape, Shape::Cuboid { half_extents: [0.025, 0.025, 0.025] });
        let puck = rigid_from_urdf("puck.urdf", robots::PUCK_URDF).unwrap();
        assert_eq!(puck.collider.shape, Shape::Cylinder { radius: 0.025, half_height: 0.02 });
        rigid_from_urdf("table.urdf", robots::TABLE_URDF).unwrap();
        rigid_from_urdf("slide_table.urdf", robots::SLIDE_TABLE_URDF).unwrap();
    }

    #[test]
    fn malformed_urdf_names_the_model() {
        let err = rigid_from_urdf("broken.urdf", "<robot name='x'><link name='a'>").unwrap_err();
        assert!(err.to_string().starts_with("broken.urdf: malformed URDF"), "{err}");
        let err = gripper_from_urdf("empty.urdf", "<robot name='x'><link name='a'/></robot>").unwrap_err();
        assert_eq!(err.to_string(), "empty.urdf: no joint named 'grip_site'");
    }
}
