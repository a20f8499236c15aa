//! The Fetch arm's kinematics for display: the replay page draws the whole robot from observations,
//! which hold the gripper's position but not the joint angles.
//!
//! [`DisplayArm::solve`] finds the 7 arm joint angles that put the gripper link where an observation
//! says it is, pointing down, by damped least squares from the previous frame's angles (the first frame
//! starts from MuJoCo's joint angles after reset), and [`DisplayArm::boxes`] places every link's URDF
//! visual box with forward kinematics. This is not the simulated arm ([`crate::fetch_robot`]): nothing
//! here moves the physics.
//!
//! The chain, origins, axes, limits and boxes are read from `robots/urdf/fetch.urdf` with urdf-rs.

use crate::SimError;
use crate::fetch::BASE_POSITION;
use crate::fetch_robot::{ARM_JOINTS, HELD_JOINTS};
use crate::model::{parse_urdf, pose_of};
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::na::{Matrix6, Vector6};
use urdf_rs::{Geometry, JointType};

/// MuJoCo's arm joint angles after a Fetch reset (gymnasium-robotics' FetchPickAndPlace-v4,
/// `tests/data/mujoco/facts.json`), in [`ARM_JOINTS`] order: the solver's first starting point.
pub const RESET_ARM_ANGLES: [f32; 7] = [0.00995, -0.82564, -0.00362, 1.44389, 0.00306, 0.95322, 0.00552];

/// The link whose pose the solver matches, and its orientation in the tasks: x pointing down.
const END_LINK: &str = "gripper_link";
const GRIPPER_DOWN: [f32; 4] = [std::f32::consts::FRAC_1_SQRT_2, 0.0, std::f32::consts::FRAC_1_SQRT_2, 0.0];

/// One link frame of the tree, in parent-before-child order.
#[derive(Debug, Clone)]
struct Frame {
    parent: Option<usize>,
    /// Joint origin in the parent frame.
    origin: Pose,
    /// Motion of the joint: its axis, and whether it slides (else it turns or is fixed).
    axis: Vector,
    prismatic: bool,
    /// Index into the arm angles, or the joint's constant value.
    variable: Option<usize>,
    constant: f32,
}

/// A link's visual box, placed in its link frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkBox {
    /// Link name in the URDF.
    pub link: String,
    /// Half extents along the box's axes (metres).
    pub half_extents: [f32; 3],
    /// The URDF material colour (RGB in 0..1).
    pub color: [f32; 3],
    frame: usize,
    offset: Pose,
}

/// A box in the world: centre and orientation quaternion `(w, x, y, z)`.
pub type BoxPose = ([f32; 3], [f32; 4]);

/// The Fetch robot's kinematic tree and visual boxes.
#[derive(Debug, Clone)]
pub struct DisplayArm {
    frames: Vec<Frame>,
    /// The link name of each frame.
    names: Vec<String>,
    end: usize,
    limits: [[f32; 2]; 7],
    boxes: Vec<LinkBox>,
}

impl DisplayArm {
    /// The embedded Fetch model.
    pub fn new() -> Result<Self, SimError> {
        Self::from_urdf("fetch.urdf", robots::FETCH_URDF)
    }

    /// Reads the tree below `base_link` from URDF text; `model` names it in errors.
    pub fn from_urdf(model: &str, text: &str) -> Result<Self, SimError> {
        let robot = parse_urdf(model, text)?;
        let error = |what: String| SimError::Model { model: model.to_string(), reason: what };
        let mut frames = vec![Frame {
            parent: None,
            origin: Pose::from_translation(Vector::from(BASE_POSITION)),
            axis: Vector::X,
            prismatic: false,
            variable: None,
            constant: 0.0,
        }];
        let mut names = vec!["base_link".to_string()];
        // Breadth-first from the base: every joint whose parent is already placed.
        let mut i = 0;
        while i < names.len() {
            let parent = names[i].clone();
            for joint in robot.joints.iter().filter(|j| j.parent.link == parent) {
                let axis = joint.axis.xyz.0.map(|v| v as f32);
                let variable = ARM_JOINTS.iter().position(|n| *n == joint.name);
                let constant = HELD_JOINTS.iter().find(|(n, _)| *n == joint.name).map_or(0.0, |(_, v)| *v);
                let (prismatic, moves) = match joint.joint_type {
                    JointType::Prismatic => (true, true),
                    JointType::Revolute | JointType::Continuous => (false, true),
                    _ => (false, false),
                };
                frames.push(Frame {
                    parent: Some(i),
                    origin: pose_of(&joint.origin),
                    axis: Vector::from(axis).normalize_or_zero(),
                    prismatic,
                    variable: if moves { variable } else { None },
                    constant: if moves { constant } else { 0.0 },
                });
                names.push(joint.child.link.clone());
            }
            i += 1;
        }
        for joint in ARM_JOINTS {
            if !robot.joints.iter().any(|j| j.name == joint) {
                return Err(error(format!("no joint named '{joint}'")));
            }
        }
        let end =
            names.iter().position(|n| n == END_LINK).ok_or_else(|| error(format!("no link named '{END_LINK}'")))?;
        let mut limits = [[-std::f32::consts::PI * 4.0, std::f32::consts::PI * 4.0]; 7];
        for (k, name) in ARM_JOINTS.iter().enumerate() {
            let joint = robot.joints.iter().find(|j| j.name == *name).expect("checked above");
            if matches!(joint.joint_type, JointType::Revolute) {
                limits[k] = [joint.limit.lower as f32, joint.limit.upper as f32];
            }
        }
        let mut boxes = Vec::new();
        for link in &robot.links {
            let Some(frame) = names.iter().position(|n| *n == link.name) else { continue };
            for visual in &link.visual {
                if let Geometry::Box { size } = &visual.geometry {
                    let rgba = visual
                        .material
                        .as_ref()
                        .and_then(|m| m.color.as_ref())
                        .map_or([0.8, 0.8, 0.8, 1.0], |c| c.rgba.0);
                    boxes.push(LinkBox {
                        link: link.name.clone(),
                        half_extents: size.0.map(|s| s as f32 / 2.0),
                        color: [rgba[0] as f32, rgba[1] as f32, rgba[2] as f32],
                        frame,
                        offset: pose_of(&visual.origin),
                    });
                }
            }
        }
        Ok(DisplayArm { frames, names, end, limits, boxes })
    }

    /// World poses of every frame for arm angles `q`.
    fn frame_poses(&self, q: &[f32; 7]) -> Vec<Pose> {
        let mut poses: Vec<Pose> = Vec::with_capacity(self.frames.len());
        for f in &self.frames {
            let value = f.variable.map_or(f.constant, |k| q[k]);
            let motion = if f.prismatic {
                Pose::from_translation(f.axis * value)
            } else if value != 0.0 {
                Pose::from_rotation(Rotation::from_axis_angle(f.axis, value))
            } else {
                Pose::IDENTITY
            };
            let parent = f.parent.map_or(Pose::IDENTITY, |p| poses[p]);
            poses.push(parent * f.origin * motion);
        }
        poses
    }

    /// The world position of a link's frame (its parent joint) for arm angles `q`; `None` for a link
    /// the model does not have.
    pub fn link_position(&self, link: &str, q: &[f32; 7]) -> Option<[f32; 3]> {
        let frame = self.names.iter().position(|n| n == link)?;
        Some(self.frame_poses(q)[frame].translation.into())
    }

    /// The gripper link's world pose for arm angles `q`.
    pub fn gripper_pose(&self, q: &[f32; 7]) -> Pose {
        self.frame_poses(q)[self.end]
    }

    /// Arm angles that put the gripper link at `position`, pointing down, starting from `start`
    /// (the previous frame's answer): damped least squares, at most 100 steps, within the joint
    /// limits. The pose is reached to well under a millimetre inside the arm's workspace; outside
    /// it the closest reachable pose is returned.
    pub fn solve(&self, position: [f32; 3], start: &[f32; 7]) -> [f32; 7] {
        let target = Pose::from_parts(Vector::from(position), Rotation::from_array(quat_xyzw(GRIPPER_DOWN)));
        let mut q = *start;
        let damping = 0.02f32;
        for _ in 0..100 {
            let poses = self.frame_poses(&q);
            let end = poses[self.end];
            let position_error = target.translation - end.translation;
            let rotation_error = (target.rotation * end.rotation.inverse()).to_scaled_axis();
            if position_error.length() < 1e-5 && rotation_error.length() < 1e-4 {
                break;
            }
            let error = Vector6::new(
                position_error.x,
                position_error.y,
                position_error.z,
                rotation_error.x,
                rotation_error.y,
                rotation_error.z,
            );
            // Geometric Jacobian: a turning joint with world axis a at p moves the end by a x (end - p).
            let mut jacobian = rapier3d::na::SMatrix::<f32, 6, 7>::zeros();
            for f in &self.frames {
                let Some(k) = f.variable else { continue };
                let joint_pose = f.parent.map_or(Pose::IDENTITY, |p| poses[p]) * f.origin;
                let axis = joint_pose.rotation * f.axis;
                let linear = axis.cross(end.translation - joint_pose.translation);
                let column = [linear.x, linear.y, linear.z, axis.x, axis.y, axis.z];
                for (row, v) in column.into_iter().enumerate() {
                    jacobian[(row, k)] = v;
                }
            }
            let jjt: Matrix6<f32> = jacobian * jacobian.transpose() + Matrix6::identity() * damping * damping;
            let Some(step) = jjt.cholesky().map(|c| jacobian.transpose() * c.solve(&error)) else { break };
            for k in 0..7 {
                q[k] = (q[k] + step[k]).clamp(self.limits[k][0], self.limits[k][1]);
            }
        }
        q
    }

    /// The links' visual boxes (everything but the gripper palm and fingers, which the tasks
    /// observe directly).
    pub fn arm_boxes(&self) -> impl Iterator<Item = &LinkBox> {
        self.boxes
            .iter()
            .filter(|b| !matches!(b.link.as_str(), "gripper_link" | "r_gripper_finger_link" | "l_gripper_finger_link"))
    }

    /// World poses of [`DisplayArm::arm_boxes`], in the same order, for arm angles `q`.
    pub fn boxes(&self, q: &[f32; 7]) -> Vec<BoxPose> {
        let poses = self.frame_poses(q);
        self.arm_boxes()
            .map(|b| {
                let world = poses[b.frame] * b.offset;
                let r = world.rotation;
                (world.translation.to_array(), [r.w, r.x, r.y, r.z])
            })
            .collect()
    }
}

/// `(w, x, y, z)` to glam's `[x, y, z, w]`.
fn quat_xyzw(q: [f32; 4]) -> [f32; 4] {
    [q[1], q[2], q[3], q[0]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reset_angles_put_the_gripper_where_mujoco_has_it() {
        let arm = DisplayArm::new().unwrap();
        // MuJoCo's gripper_link after a FetchPickAndPlace-v4 reset (facts.json world_pose).
        let pose = arm.gripper_pose(&RESET_ARM_ANGLES);
        let expected = Vector::new(1.3419, 0.7491, 0.5547);
        assert!((pose.translation - expected).length() < 2e-3, "{:?}", pose.translation);
        let down = pose.rotation * Vector::X;
        assert!(down.z < -0.999, "gripper x axis {down:?}");
    }

    #[test]
    fn reach_limit_circle_is_the_urdf_shoulder() {
        // FetchEnv's reach limit is measured from the circle the shoulder-lift joint draws around the
        // shoulder-pan axis; its constants must be this model's.
        let arm = DisplayArm::new().unwrap();
        for pan in [0.0, 0.7, -1.2] {
            let q = [pan, 0.3, 0.0, 0.5, 0.0, 0.2, 0.0];
            let axis = arm.link_position("shoulder_pan_link", &q).unwrap();
            let lift = arm.link_position("shoulder_lift_link", &q).unwrap();
            assert!(
                (axis[0] - crate::fetch::SHOULDER_PAN_XY[0]).abs() < 1e-4
                    && (axis[1] - crate::fetch::SHOULDER_PAN_XY[1]).abs() < 1e-4
            );
            let radius = ((lift[0] - axis[0]).powi(2) + (lift[1] - axis[1]).powi(2)).sqrt();
            assert!((radius - crate::fetch::SHOULDER_LIFT_RADIUS).abs() < 1e-4, "radius {radius}");
            assert!((lift[2] - crate::fetch::SHOULDER_LIFT_Z).abs() < 1e-4, "height {}", lift[2]);
        }
        assert!(arm.link_position("no_such_link", &RESET_ARM_ANGLES).is_none());
    }

    #[test]
    fn solver_tracks_a_path_across_the_table() {
        let arm = DisplayArm::new().unwrap();
        let mut q = RESET_ARM_ANGLES;
        for i in 0..=20 {
            let s = i as f32 / 20.0;
            let target = [1.15 + 0.3 * s, 0.55 + 0.4 * s, 0.45 + 0.2 * s];
            q = arm.solve(target, &q);
            let pose = arm.gripper_pose(&q);
            let err = (pose.translation - Vector::from(target)).length();
            assert!(err < 1e-3, "frame {i}: {err} m from {target:?}");
            assert!((pose.rotation * Vector::X).z < -0.99);
        }
        let boxes = arm.boxes(&q);
        assert_eq!(boxes.len(), arm.arm_boxes().count());
        assert!(boxes.len() >= 12, "every link but the gripper has a box: {}", boxes.len());
        assert!(boxes.iter().all(|(p, q)| p.iter().chain(q).all(|v| v.is_finite())));
    }
}
