//! The simulated Fetch robot: the 7-joint arm and the two fingers as one rapier multibody (reduced
//! coordinates, as MuJoCo), the robot's body as fixed colliders, and MuJoCo's mocap weld.
//!
//! Everything is read from `robots/urdf/fetch.urdf` (links, inertials, joint origins, axes, limits,
//! damping, collision shapes: the convex hulls MuJoCo collides with) except what URDF has no field for, which is MuJoCo's and named here:
//! the joint armature ([`JOINT_ARMATURE`], carried by rapier's per-DoF armature, which adds to the
//! joint-space inertia's diagonal exactly as MuJoCo's does), the joints MuJoCo holds still
//! ([`HELD_JOINTS`]), and the `solref`/`solimp` of the weld and of the arm's joint limits
//! ([`SoftConstraint`]).
//!
//! **What is held.** The base slides on joints with damping 1e11 and the torso lift has damping 1e7:
//! in MuJoCo they do not move within an episode (the torso creeps up by about 3 mm/s, pushed by its
//! lower limit, which it starts below), so here they are fixed at MuJoCo's reset values, as are the head
//! joints (damping 50 and 1000 with no load worth the name).
//!
//! **The weld.** MuJoCo's tasks move a mocap body to `gripper + 0.05 action[:3]` with the orientation
//! `normalize(gripper_quat + (1, 0, 1, 0))` each control step, and a soft weld pulls `gripper_link`
//! toward it. MuJoCo solves such a soft constraint so that, per constraint row, the acceleration is
//! `(1 - d) a0 + d a_ref`, with `a0` the row's acceleration without the weld, `a_ref = -b v - k r`,
//! `b = 2 / (dmax tau)`, `k = d / (dmax^2 tau^2 zeta^2)` (`solref = (tau, zeta)`) and the impedance
//! `d(|r|)` from `solimp`. A rapier acceleration-based joint motor with stiffness `K` and damping `C`
//! is an implicit spring: over a solver step `h` it gives `a = (a0 - K r - (C + h K) v) / S` with
//! `S = 1 + h^2 K + h C`, its regularisation proportional to each row's effective mass as MuJoCo's
//! is. Choosing `S = 1 / (1 - d)`, `K = d k S` and `C = (S - 1 - h^2 K) / h` reproduces MuJoCo's
//! leak `1 - d` and stiffness `d k` exactly; the damping comes out as `d / h` instead of `d b`
//! (95 against 100 1/s at `h` = 10 ms: the two agree at `h = 1 / b`). [`Weld::motor`] computes these
//! per row from the row's error each solver step, so nothing in the weld is fitted.

use crate::SimError;
use crate::arm::pose_of;
use crate::model::parse_urdf;
use rapier3d::prelude::*;
use urdf_rs::{Geometry, JointType};

/// The arm joints, shoulder to wrist, in MuJoCo's order (the `q_0..q_6` of traces).
pub use crate::arm::ARM_JOINTS;

/// The finger joints, right then left (MuJoCo's order, hence the observation's).
pub const FINGER_JOINTS: [&str; 2] = ["r_gripper_finger_joint", "l_gripper_finger_joint"];

/// MuJoCo's joint armature (kg m² or kg) from gymnasium-robotics' `fetch/robot.xml`, which URDF has no
/// field for (the URDF keeps each as a comment on its joint).
pub const JOINT_ARMATURE: [(&str, f32); 9] = [
    ("shoulder_pan_joint", 1.0),
    ("shoulder_lift_joint", 1.0),
    ("upperarm_roll_joint", 1.0),
    ("elbow_flex_joint", 1.0),
    ("forearm_roll_joint", 2.7538),
    ("wrist_flex_joint", 1.0),
    ("wrist_roll_joint", 1.0),
    ("r_gripper_finger_joint", 100.0),
    ("l_gripper_finger_joint", 100.0),
];

/// Joints MuJoCo's heavy damping (or the absence of load) holds still, at their values after MuJoCo's
/// reset (`tests/data/mujoco/facts.json`); every other non-arm joint is fixed in the URDF.
pub const HELD_JOINTS: [(&str, f32); 3] =
    [("torso_lift_joint", 0.00126), ("head_pan_joint", 0.0), ("head_tilt_joint", 0.06003)];

/// Joint angles (rad) and finger positions (m), with their rates, in [`ARM_JOINTS`] then
/// [`FINGER_JOINTS`] order: MuJoCo's `qpos`/`qvel` of those joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    /// Positions.
    pub q: [f32; 9],
    /// Velocities.
    pub qd: [f32; 9],
}

/// A MuJoCo soft-constraint setting: `solref = (timeconst, dampratio)` and
/// `solimp = (dmin, dmax, width, midpoint, power)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftConstraint {
    /// `solref`: time constant (s) and damping ratio.
    pub solref: [f32; 2],
    /// `solimp`: impedance at zero error, impedance from `width` on, width (m or rad), midpoint, power.
    pub solimp: [f32; 5],
}

impl SoftConstraint {
    /// MuJoCo's default, which the Fetch weld (`fetch/shared.xml`: `solref="0.02 1"`,
    /// `solimp="0.9 0.95 0.001"`) and the arm's joint limits (no `solreflimit` set) both use.
    pub const MUJOCO_DEFAULT: SoftConstraint =
        SoftConstraint { solref: [0.02, 1.0], solimp: [0.9, 0.95, 0.001, 0.5, 2.0] };

    /// MuJoCo's impedance `d` at error `r` (`mju_impedance` in `engine_core_constraint.c`).
    pub fn impedance(&self, r: f32) -> f32 {
        let [dmin, dmax, width, mid, power] = self.solimp;
        let x = r.abs() / width;
        if x >= 1.0 || width <= 0.0 {
            return dmax;
        }
        let y = if x <= mid {
            x.powf(power) / mid.powf(power - 1.0)
        } else {
            1.0 - (1.0 - x).powf(power) / (1.0 - mid).powf(power - 1.0)
        };
        dmin + y * (dmax - dmin)
    }

    /// The acceleration-based motors that reproduce MuJoCo's soft row at error `r` over a solver step of
    /// `h` seconds (see the module documentation): the spring's `(stiffness, damping)` and the drag's
    /// damping toward the row's velocity at the start of the step. Valid for `h < dmax tau / 2`
    /// (9.5 ms for the Fetch weld), where the drag is not negative.
    pub fn motors(&self, r: f32, h: f32) -> (f32, f32, f32) {
        let [tau, zeta] = self.solref;
        let dmax = self.solimp[1];
        let d = self.impedance(r).clamp(1e-4, 0.9999);
        let k = d / (dmax * dmax * tau * tau * zeta * zeta);
        let b = 2.0 / (dmax * tau);
        let s = 1.0 / (1.0 - d);
        let stiffness = d * k * s;
        let damping = (d * b * s - h * stiffness).max(0.0);
        let drag = ((s - 1.0 - h * d * b * s) / h).max(0.0);
        (stiffness, damping, drag)
    }
}

/// One link of the tree below `base_link`, in parent-before-child order.
#[derive(Debug, Clone)]
struct LinkModel {
    name: String,
    parent: Option<usize>,
    joint_name: String,
    joint_type: JointType,
    /// Joint origin in the parent link's frame.
    origin: Pose,
    axis: Vector,
    limits: Option<[f32; 2]>,
    damping: f32,
    mass: MassProperties,
    /// Collision shapes in the link frame.
    shapes: Vec<(SharedShape, Pose)>,
}

/// The Fetch robot as read from URDF.
#[derive(Debug, Clone)]
pub struct RobotModel {
    links: Vec<LinkModel>,
    /// Index of each of [`ARM_JOINTS`] then [`FINGER_JOINTS`]' child link.
    dof_links: [usize; 9],
    gripper: usize,
    /// The `grip` site in `gripper_link`'s frame.
    grip_site: Vector,
}

impl RobotModel {
    /// The embedded Fetch model.
    pub fn fetch() -> Result<Self, SimError> {
        Self::from_urdf("fetch.urdf", robots::FETCH_URDF)
    }

    /// Reads the tree below `base_link` from URDF text; `model` names it in errors.
    pub fn from_urdf(model: &str, text: &str) -> Result<Self, SimError> {
        let robot = parse_urdf(model, text)?;
        let error = |what: String| SimError::Model { model: model.to_string(), reason: what };
        let link_data = |name: &str| robot.links.iter().find(|l| l.name == name);
        let mut links: Vec<LinkModel> = Vec::new();
        let mut queue = vec![("base_link".to_string(), None::<usize>, None::<&urdf_rs::Joint>)];
        while let Some((name, parent, joint)) = queue.pop() {
            let data = link_data(&name).ok_or_else(|| error(format!("no link named '{name}'")))?;
            let inertial = &data.inertial;
            let mass = inertial.mass.value as f32;
            let principal =
                Vector::new(inertial.inertia.ixx as f32, inertial.inertia.iyy as f32, inertial.inertia.izz as f32);
            if !(mass.is_finite() && mass >= 0.0 && principal.is_finite() && principal.min_element() >= 0.0) {
                return Err(error(format!("link '{name}': mass and inertia must be finite and non-negative")));
            }
            let frame = pose_of(&inertial.origin);
            let mut shapes = Vec::new();
            for c in &data.collision {
                let shape = match &c.geometry {
                    Geometry::Box { size } => {
                        let half = size.0.map(|s| s as f32 / 2.0);
                        if !half.iter().all(|h| h.is_finite() && *h > 0.0) {
                            return Err(error(format!("link '{name}': collision box sizes must be positive")));
                        }
                        SharedShape::cuboid(half[0], half[1], half[2])
                    }
                    Geometry::Mesh { filename, .. } => {
                        let text = robots::fetch_mesh(filename)
                            .ok_or_else(|| error(format!("link '{name}': no embedded mesh '{filename}'")))?;
                        let points = read_obj_vertices(text).map_err(|e| error(format!("{filename}: {e}")))?;
                        SharedShape::convex_hull(&points)
                            .ok_or_else(|| error(format!("{filename}: the vertices span no volume")))?
                    }
                    other => return Err(error(format!("link '{name}': unsupported collision geometry {other:?}"))),
                };
                shapes.push((shape, pose_of(&c.origin)));
            }
            let (joint_name, joint_type, origin, axis, limits, damping) = match joint {
                None => (String::new(), JointType::Fixed, Pose::IDENTITY, Vector::X, None, 0.0),
                Some(j) => {
                    let axis = Vector::from(j.axis.xyz.0.map(|v| v as f32)).normalize_or_zero();
                    let limited = matches!(j.joint_type, JointType::Revolute | JointType::Prismatic);
                    let limits = limited.then(|| [j.limit.lower as f32, j.limit.upper as f32]);
                    if let Some([lo, hi]) = limits {
                        if !(lo <= hi) {
                            return Err(error(format!("joint '{}' needs lower <= upper limits", j.name)));
                        }
                    }
                    let damping = j.dynamics.as_ref().map_or(0.0, |d| d.damping as f32);
                    (j.name.clone(), j.joint_type.clone(), pose_of(&j.origin), axis, limits, damping)
                }
            };
            let index = links.len();
            links.push(LinkModel {
                name: name.clone(),
                parent,
                joint_name,
                joint_type,
                origin,
                axis,
                limits,
                damping,
                mass: MassProperties::with_principal_inertia_frame(frame.translation, mass, principal, frame.rotation),
                shapes,
            });
            for j in robot.joints.iter().filter(|j| j.parent.link == name).rev() {
                queue.push((j.child.link.clone(), Some(index), Some(j)));
            }
        }
        let find_joint = |joint: &str| {
            links.iter().position(|l| l.joint_name == joint).ok_or_else(|| error(format!("no joint named '{joint}'")))
        };
        let mut dof_links = [0; 9];
        for (k, joint) in ARM_JOINTS.iter().chain(FINGER_JOINTS.iter()).enumerate() {
            dof_links[k] = find_joint(joint)?;
        }
        for (joint, _) in HELD_JOINTS {
            find_joint(joint)?;
        }
        let gripper = links
            .iter()
            .position(|l| l.name == "gripper_link")
            .ok_or_else(|| error("no link named 'gripper_link'".into()))?;
        let grip = links
            .iter()
            .find(|l| l.joint_name == "grip_site")
            .ok_or_else(|| error("no joint named 'grip_site'".into()))?;
        if grip.parent != Some(gripper) {
            return Err(error("joint 'grip_site' must hang from gripper_link".into()));
        }
        Ok(RobotModel { grip_site: grip.origin.translation, links, dof_links, gripper })
    }

    /// The `grip` site in `gripper_link`'s frame.
    pub fn grip_site(&self) -> Vector {
        self.grip_site
    }

    /// Whether link `i` moves: it is the first arm joint's child or below it.
    fn moves(&self, mut i: usize) -> bool {
        let first = self.dof_links[0];
        loop {
            if i == first {
                return true;
            }
            match self.links[i].parent {
                Some(p) => i = p,
                None => return false,
            }
        }
    }

    /// World pose of every link with `base_link` at `base` and the moving joints at `q`
    /// ([`JointState::q`] order).
    fn link_poses(&self, base: Vector, q: &[f32; 9]) -> Vec<Pose> {
        let mut poses: Vec<Pose> = Vec::with_capacity(self.links.len());
        for (i, l) in self.links.iter().enumerate() {
            let value = match self.dof_links.iter().position(|&d| d == i) {
                Some(k) => q[k],
                None => HELD_JOINTS.iter().find(|(n, _)| *n == l.joint_name).map_or(0.0, |(_, v)| *v),
            };
            let motion = match l.joint_type {
                JointType::Prismatic => Pose::from_translation(l.axis * value),
                JointType::Revolute | JointType::Continuous => {
                    Pose::from_rotation(Rotation::from_axis_angle(l.axis, value))
                }
                _ => Pose::IDENTITY,
            };
            let parent = l.parent.map_or(Pose::from_translation(base), |p| poses[p]);
            poses.push(parent * l.origin * motion);
        }
        poses
    }
}

/// The `v x y z` lines of an OBJ file (faces are not needed for a convex hull).
fn read_obj_vertices(text: &str) -> Result<Vec<Vector>, String> {
    let mut points = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut fields = line.split_whitespace();
        if fields.next() != Some("v") {
            continue;
        }
        let xyz: Vec<f32> =
            fields.take(3).map(str::parse).collect::<Result<_, _>>().map_err(|e| format!("line {}: {e}", i + 1))?;
        if xyz.len() != 3 || !xyz.iter().all(|v| v.is_finite()) {
            return Err(format!("line {}: a vertex needs three finite coordinates", i + 1));
        }
        points.push(Vector::new(xyz[0], xyz[1], xyz[2]));
    }
    Ok(points)
}

/// Collision groups of the Fetch scenes, as MuJoCo's `contype`/`conaffinity` (all 1 there) leave them:
/// everything collides except a body with its parent, and fixed bodies with each other.
pub mod groups {
    use rapier3d::prelude::Group;
    /// The moving links: arm, gripper, fingers.
    pub const ARM: Group = Group::GROUP_1;
    /// The scene: table, floor, object.
    pub const SCENE: Group = Group::GROUP_2;
    /// The robot's fixed body: base, torso, head.
    pub const BODY: Group = Group::GROUP_3;
    /// The two fingers, which MuJoCo's `fetch/shared.xml` excludes from colliding with each other.
    pub const FINGERS: Group = Group::GROUP_4;
}

/// The robot inside a rapier world.
#[derive(Debug, Clone)]
pub struct Robot {
    /// The first arm joint, which names the multibody.
    root_joint: MultibodyJointHandle,
    /// The multibody link id of each of [`JointState`]'s DoFs, and the DoF's index.
    dof_link_ids: [usize; 9],
    /// `gripper_link`'s body.
    pub gripper: RigidBodyHandle,
    /// The fingers' bodies, right then left.
    pub fingers: [RigidBodyHandle; 2],
    /// Every moving link's body, in [`RobotModel`] order (for drawing).
    pub link_bodies: Vec<(String, RigidBodyHandle)>,
    weld: ImpulseJointHandle,
    /// The weld's second half: a drag toward the velocity at the start of each step ([`SoftConstraint::motors`]).
    weld_drag: ImpulseJointHandle,
    /// The arm joints' limits (none for the continuous rolls).
    arm_limits: [Option<[f32; 2]>; 7],
    grip_site: Vector,
}

/// Options for [`Robot::insert`].
#[derive(Debug, Clone, Copy)]
pub struct RobotOptions {
    /// Hold the fingers closed (`block_gripper`).
    pub block_gripper: bool,
    /// Friction of the robot's colliders (MuJoCo's 1, combined by maximum).
    pub friction: f32,
}

impl Robot {
    /// Builds the robot in `world` with `base_link` at `base` and the joints at `state`, the weld's
    /// target on the gripper.
    pub fn insert(
        world: &mut PhysicsWorld,
        model: &RobotModel,
        base: Vector,
        state: &JointState,
        options: RobotOptions,
    ) -> Robot {
        use groups::*;
        let poses = model.link_poses(base, &state.q);
        let arm_groups = InteractionGroups::new(ARM, ARM | FINGERS | SCENE | BODY, InteractionTestMode::And);
        let finger_groups = InteractionGroups::new(FINGERS, ARM | SCENE | BODY, InteractionTestMode::And);
        let body_groups = InteractionGroups::new(BODY, ARM | FINGERS | SCENE, InteractionTestMode::And);
        let finger_links = [model.dof_links[7], model.dof_links[8]];
        let mut handles: Vec<Option<RigidBodyHandle>> = vec![None; model.links.len()];
        let mut root_joint = None;
        let mut link_bodies = Vec::new();
        for (i, l) in model.links.iter().enumerate() {
            if l.shapes.is_empty() && l.mass.mass() == 0.0 {
                continue; // A site such as `grip`.
            }
            let moves = model.moves(i);
            let builder = if moves {
                RigidBodyBuilder::dynamic().additional_mass_properties(l.mass).can_sleep(false)
            } else {
                RigidBodyBuilder::fixed()
            };
            let handle = world.bodies.insert(builder.pose(poses[i]));
            for (shape, offset) in &l.shapes {
                world.colliders.insert_with_parent(
                    ColliderBuilder::new(shape.clone())
                        .position(*offset)
                        .density(0.0)
                        .friction(options.friction)
                        .friction_combine_rule(CoefficientCombineRule::Max)
                        .collision_groups(if finger_links.contains(&i) {
                            finger_groups
                        } else if moves {
                            arm_groups
                        } else {
                            body_groups
                        }),
                    handle,
                    &mut world.bodies,
                );
            }
            handles[i] = Some(handle);
            if moves {
                link_bodies.push((l.name.clone(), handle));
                let parent = handles[l.parent.expect("moving links have parents")].expect("parents come first");
                let frame1 = l.origin;
                let joint: GenericJoint = match l.joint_type {
                    JointType::Revolute | JointType::Continuous => {
                        // The limits are MuJoCo's soft ones, motors set each step (`Robot::update_limits`).
                        RevoluteJointBuilder::new(l.axis)
                            .local_anchor1(frame1.translation)
                            .local_anchor2(Vector::ZERO)
                            .contacts_enabled(false)
                            .build()
                            .into()
                    }
                    JointType::Prismatic => {
                        let limits = if options.block_gripper { [0.0, 0.0] } else { l.limits.unwrap_or([0.0, 0.0]) };
                        PrismaticJointBuilder::new(l.axis)
                            .local_anchor1(frame1.translation)
                            .local_anchor2(Vector::ZERO)
                            .limits(limits)
                            .motor_model(MotorModel::ForceBased)
                            .contacts_enabled(false)
                            .build()
                            .into()
                    }
                    _ => FixedJointBuilder::new().local_frame1(frame1).contacts_enabled(false).build().into(),
                };
                let inserted = world.multibody_joints.insert(parent, handle, joint, true).expect("the robot is a tree");
                if i == model.dof_links[0] {
                    root_joint = Some(inserted);
                }
            }
        }
        let root_joint = root_joint.expect("the arm has a first joint");
        let gripper = handles[model.gripper].expect("gripper_link is a body");
        let fingers = [7, 8].map(|k| handles[model.dof_links[k]].expect("fingers are bodies"));
        let dof_link_ids = model.dof_links.map(|i| {
            let body = handles[i].expect("joint links are bodies");
            world.multibody_joints.rigid_body_link(body).expect("moving links are multibody links").id
        });

        let (mb, _) = world.multibody_joints.get_mut(root_joint).expect("root joint exists");
        mb.forward_kinematics(&world.bodies, true);
        debug_assert_eq!(mb.ndofs(), 9, "7 arm joints and 2 fingers");
        let mut q = vec![0.0; mb.ndofs()];
        for (k, &link_id) in dof_link_ids.iter().enumerate() {
            let link = mb.link(link_id).expect("link exists");
            let (l, dof) = (&model.links[model.dof_links[k]], link.assembly_id());
            let name = &l.joint_name;
            let armature = JOINT_ARMATURE.iter().find(|(n, _)| n == name).map_or(0.0, |(_, a)| *a);
            mb.damping_mut()[dof] = l.damping;
            mb.armature_mut()[dof] = armature;
            q[dof] = state.q[k];
        }
        // The bodies were placed at `state.q`; the joint coordinates start at zero, so move them there.
        mb.apply_displacements(&q);
        for (k, &link_id) in dof_link_ids.iter().enumerate() {
            let dof = mb.link(link_id).expect("link exists").assembly_id();
            mb.generalized_velocity_mut()[dof] = state.qd[k];
        }
        mb.forward_kinematics(&world.bodies, false);
        mb.update_rigid_bodies(&mut world.bodies, true);

        // The weld: a 6-DoF joint from a fixed anchor (whose frame is the mocap pose) to gripper_link,
        // every axis a motor, all free.
        let anchor = world.bodies.insert(RigidBodyBuilder::fixed());
        let mut weld = GenericJoint::default();
        weld.set_contacts_enabled(false);
        weld.set_local_frame1(*world.bodies[gripper].position());
        for axis in
            [JointAxis::LinX, JointAxis::LinY, JointAxis::LinZ, JointAxis::AngX, JointAxis::AngY, JointAxis::AngZ]
        {
            weld.set_motor_model(axis, MotorModel::AccelerationBased);
        }
        let weld_drag = world.impulse_joints.insert(anchor, gripper, weld.clone(), true);
        let weld = world.impulse_joints.insert(anchor, gripper, weld, true);
        let arm_limits = std::array::from_fn(|k| model.links[model.dof_links[k]].limits);
        Robot {
            weld_drag,
            arm_limits,
            root_joint,
            dof_link_ids,
            gripper,
            fingers,
            link_bodies,
            weld,
            grip_site: model.grip_site,
        }
    }

    fn multibody<'a>(&self, world: &'a PhysicsWorld) -> &'a Multibody {
        world.multibody_joints.get(self.root_joint).expect("root joint exists").0
    }

    /// The joint positions and velocities.
    pub fn joint_state(&self, world: &PhysicsWorld) -> JointState {
        let mb = self.multibody(world);
        let v = mb.generalized_velocity();
        let mut state = JointState { q: [0.0; 9], qd: [0.0; 9] };
        for (k, &id) in self.dof_link_ids.iter().enumerate() {
            let link = mb.link(id).expect("link exists");
            let coords = link.joint().coords();
            // Revolute joints turn about their local x (angular coordinate 3), prismatic ones slide along it.
            state.q[k] = if k < 7 { coords[3] } else { coords[0] };
            state.qd[k] = v[link.assembly_id()];
        }
        state
    }

    /// `gripper_link`'s world pose.
    pub fn gripper_pose(&self, world: &PhysicsWorld) -> Pose {
        *world.bodies[self.gripper].position()
    }

    /// The grip site's world position and velocity (what the tasks observe).
    pub fn grip_site(&self, world: &PhysicsWorld) -> (Vector, Vector) {
        let body = &world.bodies[self.gripper];
        let p = body.position() * self.grip_site;
        (p, body.velocity_at_point(p))
    }

    /// MuJoCo's `mocap_set_action`: the mocap moves to the gripper link's position plus `displacement`,
    /// with the orientation `normalize(gripper_quat + (1, 0, 1, 0))`.
    pub fn move_mocap(&self, world: &mut PhysicsWorld, displacement: Vector) {
        let pose = self.gripper_pose(world);
        let q = pose.rotation;
        // Quaternions in MuJoCo's (w, x, y, z) order; rapier's `Rotation` is glam's (x, y, z, w).
        let (w, x, y, z) = (q.w + 1.0, q.x, q.y + 1.0, q.z);
        let n = (w * w + x * x + y * y + z * z).sqrt();
        let rotation = Rotation::from_xyzw(x / n, y / n, z / n, w / n);
        let mocap = Pose::from_parts(pose.translation + displacement, rotation);
        for handle in [self.weld, self.weld_drag] {
            world.impulse_joints.get_mut(handle, false).expect("weld exists").data.set_local_frame1(mocap);
        }
    }

    /// Sets the weld's motors for the current error and velocity, for a solver step of `h` seconds
    /// ([`SoftConstraint::motors`]).
    pub fn update_weld(&self, world: &mut PhysicsWorld, weld: &SoftConstraint, h: f32) {
        let pose = self.gripper_pose(world);
        let body = &world.bodies[self.gripper];
        let (linvel, angvel) = (body.velocity_at_point(pose.translation), body.angvel());
        let mocap = world.impulse_joints.get(self.weld).expect("weld exists").data.local_frame1;
        let inv = mocap.rotation.inverse();
        let lin = inv * (pose.translation - mocap.translation);
        let rel = inv * pose.rotation;
        let ang = Vector::new(rel.x, rel.y, rel.z) * (2.0 * rel.w.signum());
        let (v, w) = (inv * linvel, inv * angvel);
        let rows = [(lin.x, v.x), (lin.y, v.y), (lin.z, v.z), (ang.x, w.x), (ang.y, w.y), (ang.z, w.z)];
        let axes =
            [JointAxis::LinX, JointAxis::LinY, JointAxis::LinZ, JointAxis::AngX, JointAxis::AngY, JointAxis::AngZ];
        for (axis, (r, velocity)) in axes.into_iter().zip(rows) {
            let (stiffness, damping, drag) = weld.motors(r, h);
            world
                .impulse_joints
                .get_mut(self.weld, false)
                .expect("weld exists")
                .data
                .set_motor(axis, 0.0, 0.0, stiffness, damping);
            world
                .impulse_joints
                .get_mut(self.weld_drag, false)
                .expect("weld exists")
                .data
                .set_motor(axis, 0.0, velocity, 0.0, drag);
        }
    }

    /// Sets the arm joints' limit motors for a solver step of `h` seconds: MuJoCo's soft limit
    /// ([`SoftConstraint::motors`], with the drag folded into the motor's damping and target velocity),
    /// on each joint that is past a limit at the start of the step, and none elsewhere.
    pub fn update_limits(&self, world: &mut PhysicsWorld, limits: &SoftConstraint, h: f32) {
        let state = self.joint_state(world);
        let (mb, _) = world.multibody_joints.get_mut(self.root_joint).expect("root joint exists");
        for (k, range) in self.arm_limits.iter().enumerate() {
            let Some([lo, hi]) = *range else { continue };
            let (q, qd) = (state.q[k], state.qd[k]);
            let joint = &mut mb.link_mut(self.dof_link_ids[k]).expect("arm link exists").joint.data;
            let bound = if q > hi {
                Some(hi)
            } else if q < lo {
                Some(lo)
            } else {
                None
            };
            match bound {
                Some(bound) => {
                    let (stiffness, damping, drag) = limits.motors(q - bound, h);
                    let total = damping + drag;
                    joint.set_motor(JointAxis::AngX, bound, drag * qd / total, stiffness, total);
                    joint.set_motor_max_force(JointAxis::AngX, Real::MAX);
                }
                None => {
                    // A motor without gains would be a rigid velocity lock: switch it off instead.
                    joint.set_motor_max_force(JointAxis::AngX, 0.0);
                }
            }
        }
    }

    /// Drives the fingers like MuJoCo's position actuators: force `kp (target - q)`.
    pub fn set_finger_targets(&self, world: &mut PhysicsWorld, targets: [f32; 2], kp: f32) {
        let (mb, _) = world.multibody_joints.get_mut(self.root_joint).expect("root joint exists");
        for (i, target) in targets.into_iter().enumerate() {
            let link = mb.link_mut(self.dof_link_ids[7 + i]).expect("finger link exists");
            link.joint.data.set_motor_position(JointAxis::LinX, target, kp, 0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_model_has_mujocos_arm() {
        let m = RobotModel::fetch().unwrap();
        let shoulder = &m.links[m.dof_links[0]];
        assert_eq!(shoulder.joint_name, "shoulder_pan_joint");
        assert_eq!(shoulder.damping, 50.0);
        assert_eq!(shoulder.limits, Some([-1.6056, 1.6056]));
        assert!(m.links[m.dof_links[2]].limits.is_none(), "upperarm roll is continuous");
        assert_eq!(m.grip_site(), Vector::new(0.02, 0.0, 0.0));
        assert!((0..m.links.len()).filter(|&i| m.moves(i)).count() >= 10);
    }

    #[test]
    fn weld_motors_reproduce_mujocos_leak_stiffness_and_damping() {
        let w = SoftConstraint::MUJOCO_DEFAULT;
        assert!((w.impedance(0.0) - 0.9).abs() < 1e-6 && (w.impedance(0.01) - 0.95).abs() < 1e-6);
        let h = 0.008;
        let (k, c, drag) = w.motors(0.01, h);
        let s = 1.0 + h * h * k + h * c + h * drag;
        assert!((1.0 / s - 0.05).abs() < 1e-4, "leak {}", 1.0 / s);
        assert!((k / s - 2500.0).abs() < 1.0, "stiffness {}", k / s);
        assert!(((c + h * k) / s - 100.0).abs() < 0.1, "damping {}", (c + h * k) / s);
    }
}
