//! The robot's model read from `robots/urdf/fetch.urdf` and the collision hulls, and its insertion into a
//! rapier world ([`Robot::insert`]).

use super::contact::{ContactBody, ContactFilter, FINGER_GEOM, GeomContact, ROBOT_GEOM};
use super::kinematics::{ArmChain, DofKind, DynLink, LinkKinematics, dofs_moving_links};
use super::mujoco_constants::{MUJOCO_BODY_INVWEIGHT0, WELD_AXES};
use super::solve::ConstraintScratch;
use super::{ARM_JOINTS, FINGER_JOINTS, HELD_JOINTS, JOINT_ARMATURE, JointState, Robot, RobotOptions};
use crate::hull::simplified_hull;
use crate::model::{parse_urdf, pose_of};
use crate::{ContactSolve, SimError};
use rapier3d::prelude::{
    ActiveCollisionTypes, ActiveHooks, CoefficientCombineRule, ColliderBuilder, ColliderSet, FixedJointBuilder,
    GenericJoint, ImpulseJointHandle, InteractionGroups, InteractionTestMode, MassProperties, MotorModel, Multibody,
    MultibodyJointHandle, MultibodyJointSet, PhysicsWorld, Pose, PrismaticJointBuilder, RevoluteJointBuilder,
    RigidBodyBuilder, RigidBodyHandle, RigidBodySet, Rotation, SharedShape, Vector,
};
use urdf_rs::{Geometry, JointType};

/// One link of the tree below `base_link`, in parent-before-child order.
#[derive(Debug, Clone)]
pub(super) struct LinkModel {
    pub(super) name: String,
    pub(super) parent: Option<usize>,
    pub(super) joint_name: String,
    pub(super) joint_type: JointType,
    /// Joint origin in the parent link's frame.
    pub(super) origin: Pose,
    pub(super) axis: Vector,
    pub(super) limits: Option<[f32; 2]>,
    pub(super) damping: f32,
    pub(super) mass: MassProperties,
    /// Collision shapes in the link frame.
    pub(super) shapes: Vec<(SharedShape, Pose)>,
}

/// The Fetch robot as read from URDF.
#[derive(Debug, Clone)]
pub struct RobotModel {
    pub(super) links: Vec<LinkModel>,
    /// Index of each of [`ARM_JOINTS`] then [`FINGER_JOINTS`]' child link.
    pub(super) dof_links: [usize; 9],
    pub(super) gripper: usize,
    /// The `grip` site in `gripper_link`'s frame.
    pub(super) grip_site: Vector,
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
                    let limits = limited.then_some([j.limit.lower as f32, j.limit.upper as f32]);
                    if let Some([lo, hi]) = limits
                        && !(lo <= hi)
                    {
                        return Err(error(format!("joint '{}' needs lower <= upper limits", j.name)));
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
        let mut model = RobotModel { grip_site: grip.origin.translation, links, dof_links, gripper };
        // Every contact query's support points scan a hull's vertices, the fixed body's as well.
        for link in &mut model.links {
            for (shape, _) in &mut link.shapes {
                if let Some(simpler) =
                    shape.as_convex_polyhedron().and_then(|h| simplified_hull(h.points(), HULL_TOLERANCE))
                {
                    *shape = SharedShape::new(simpler);
                }
            }
        }
        Ok(model)
    }

    /// The `grip` site in `gripper_link`'s frame.
    pub fn grip_site(&self) -> Vector {
        self.grip_site
    }

    /// Whether link `i` moves: it is the first arm joint's child or below it.
    pub(super) fn moves(&self, mut i: usize) -> bool {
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
    pub(super) fn link_poses(&self, base: Vector, q: &[f32; 9]) -> Vec<Pose> {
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

/// How far (m) a link's collision hull may be from MuJoCo's. Its hull is rebuilt from the fewest vertices
/// within this distance ([`simplified_hull`]), because rapier's per-step bounding box of a moving hull and
/// every support point of a contact query cost one pass over its vertices. MuJoCo's hulls of the arm's
/// links have 262 to 663 vertices, of which 21 to 36 are corners (the fixed body's up to 979): the rest
/// lie on their faces, and a tolerance of 0.01 mm gives the same replays as this one.
pub const HULL_TOLERANCE: f32 = 0.1e-3;

/// The `v x y z` lines of an OBJ file (faces are not needed for a convex hull).
pub(super) fn read_obj_vertices(text: &str) -> Result<Vec<Vector>, String> {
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

/// The arm's multibody, named by its first joint `root`: in `chain` when the robot integrates the arm,
/// else in the world.
pub(super) fn arm_multibody<'a>(
    chain: Option<&'a ArmChain>,
    world: &'a PhysicsWorld,
    root: MultibodyJointHandle,
) -> &'a Multibody {
    let joints = chain.map_or(&world.multibody_joints, |c| &c.joints);
    joints.get(root).expect("root joint exists").0
}

/// What [`Robot::insert`] put in the world per model link, before the multibody's link ids are known.
struct InsertedLinks {
    /// Per model link, its world body and the body the multibody holds (the same, or its copy in the
    /// arm's own chain); `None` for sites.
    handles: Vec<Option<RigidBodyHandle>>,
    mb_handles: Vec<Option<RigidBodyHandle>>,
    /// The first arm joint.
    root_joint: MultibodyJointHandle,
    /// (model link index, body, parent body) of each moving link, parents first.
    moving: Vec<(usize, RigidBodyHandle, RigidBodyHandle)>,
    /// (model link index, body, `invweight0`, contact parameters) of each link with colliders.
    contact_bodies: Vec<(usize, RigidBodyHandle, [f32; 2], GeomContact)>,
}

/// The collision groups of the robot's colliders: the moving links, the fingers, the fixed body.
fn robot_groups() -> [InteractionGroups; 3] {
    use super::groups::{ARM, BODY, FINGERS, SCENE};
    [
        InteractionGroups::new(ARM, ARM | FINGERS | SCENE | BODY, InteractionTestMode::And),
        InteractionGroups::new(FINGERS, ARM | SCENE | BODY, InteractionTestMode::And),
        InteractionGroups::new(BODY, ARM | FINGERS | SCENE, InteractionTestMode::And),
    ]
}

/// The joint of moving link `l` to its parent, in the multibody.
fn link_joint(l: &LinkModel, block_gripper: bool) -> GenericJoint {
    let frame1 = l.origin;
    match l.joint_type {
        JointType::Revolute | JointType::Continuous => {
            // No limits here: the limits are MuJoCo's soft ones, rows of the step's solve
            // (`Robot::apply_constraints`).
            RevoluteJointBuilder::new(l.axis)
                .local_anchor1(frame1.translation)
                .local_anchor2(Vector::ZERO)
                .contacts_enabled(false)
                .build()
                .into()
        }
        JointType::Prismatic => {
            // Blocked fingers are held shut; free ones have MuJoCo's soft limits
            // (`Robot::apply_constraints`).
            let builder = PrismaticJointBuilder::new(l.axis)
                .local_anchor1(frame1.translation)
                .local_anchor2(Vector::ZERO)
                .contacts_enabled(false);
            let builder = if block_gripper { builder.limits([0.0, 0.0]) } else { builder };
            builder.build().into()
        }
        _ => FixedJointBuilder::new().local_frame1(frame1).contacts_enabled(false).build().into(),
    }
}

/// Inserts every link of `model` with a body at `poses`: its world body (fixed, or moving: kinematic
/// when the arm is integrated here, else dynamic), its copy in the arm's own `chain` if there is one, its
/// colliders, and its joint to its parent in the multibody.
fn insert_links(
    world: &mut PhysicsWorld,
    model: &RobotModel,
    poses: &[Pose],
    options: RobotOptions,
    chain: &mut Option<ArmChain>,
) -> InsertedLinks {
    let [arm_groups, finger_groups, body_groups] = robot_groups();
    let finger_links = [model.dof_links[7], model.dof_links[8]];
    let own_integration = chain.is_some();
    // Integrated here, the world's links are kinematic bodies that carry the colliders, which must still
    // meet the table and the robot's fixed body.
    let link_collisions = if own_integration {
        ActiveCollisionTypes::default()
            | ActiveCollisionTypes::KINEMATIC_FIXED
            | ActiveCollisionTypes::KINEMATIC_KINEMATIC
    } else {
        ActiveCollisionTypes::default()
    };
    let mut handles: Vec<Option<RigidBodyHandle>> = vec![None; model.links.len()];
    let mut mb_handles: Vec<Option<RigidBodyHandle>> = vec![None; model.links.len()];
    let mut root_joint = None;
    let mut moving = Vec::new();
    let mut contact_bodies = Vec::new();
    for (i, l) in model.links.iter().enumerate() {
        if l.shapes.is_empty() && l.mass.mass() == 0.0 {
            continue; // A site such as `grip`.
        }
        let moves = model.moves(i);
        let builder = if !moves {
            RigidBodyBuilder::fixed()
        } else if own_integration {
            RigidBodyBuilder::kinematic_position_based().additional_mass_properties(l.mass)
        } else {
            RigidBodyBuilder::dynamic().additional_mass_properties(l.mass).can_sleep(false)
        };
        let handle = world.bodies.insert(builder.pose(poses[i]));
        // The body the multibody holds: the world's, or its copy in the chain.
        let mb_handle = match chain {
            Some(c) => {
                let body = if moves {
                    RigidBodyBuilder::dynamic().additional_mass_properties(l.mass)
                } else {
                    RigidBodyBuilder::fixed()
                };
                c.bodies.insert(body.pose(poses[i]))
            }
            None => handle,
        };
        let groups = if finger_links.contains(&i) {
            finger_groups
        } else if moves {
            arm_groups
        } else {
            body_groups
        };
        let hooks = if own_integration { ActiveHooks::FILTER_CONTACT_PAIRS } else { ActiveHooks::empty() };
        for (shape, offset) in &l.shapes {
            world.colliders.insert_with_parent(
                ColliderBuilder::new(shape.clone())
                    .position(*offset)
                    .density(0.0)
                    .friction(options.friction)
                    .friction_combine_rule(CoefficientCombineRule::Max)
                    .active_collision_types(if moves { link_collisions } else { ActiveCollisionTypes::default() })
                    .active_hooks(hooks)
                    .collision_groups(groups),
                handle,
                &mut world.bodies,
            );
        }
        // rapier sums a body's mass properties at its first step; the dynamics here read them before.
        world.bodies[handle].recompute_mass_properties_from_colliders(&world.colliders);
        if let Some(c) = chain.as_mut() {
            c.bodies[mb_handle].recompute_mass_properties_from_colliders(&ColliderSet::new());
        }
        handles[i] = Some(handle);
        mb_handles[i] = Some(mb_handle);
        if !l.shapes.is_empty() {
            let invweight = MUJOCO_BODY_INVWEIGHT0.iter().find(|(n, _)| *n == l.name).map_or([0.0; 2], |(_, w)| *w);
            let geom = if finger_links.contains(&i) { FINGER_GEOM } else { ROBOT_GEOM };
            contact_bodies.push((i, handle, invweight, geom));
        }
        if moves {
            let parent_index = l.parent.expect("moving links have parents");
            let parent = handles[parent_index].expect("parents come first");
            let mb_parent = mb_handles[parent_index].expect("parents come first");
            moving.push((i, handle, parent));
            let joint = link_joint(l, options.block_gripper);
            if let Some(c) = chain.as_mut() {
                // The links meet each other, as a multibody's do, but not their parents.
                c.filter.jointed.push((parent, handle));
            }
            let joints = chain.as_mut().map_or(&mut world.multibody_joints, |c| &mut c.joints);
            let inserted = joints.insert(mb_parent, mb_handle, joint, true).expect("the robot is a tree");
            if i == model.dof_links[0] {
                root_joint = Some(inserted);
            }
        }
    }
    InsertedLinks {
        handles,
        mb_handles,
        root_joint: root_joint.expect("the arm has a first joint"),
        moving,
        contact_bodies,
    }
}

/// Sets the multibody's joint damping and MuJoCo's armature per DoF, and moves it to `state` (held
/// fingers at 0, at rest).
fn set_joint_state(
    mb: &mut Multibody,
    bodies: &mut RigidBodySet,
    model: &RobotModel,
    dof_link_ids: &[usize; 9],
    state: &JointState,
    hold_fingers: bool,
) {
    mb.forward_kinematics(bodies, true);
    debug_assert_eq!(mb.ndofs(), 9, "7 arm joints and 2 fingers");
    let mut q = vec![0.0; mb.ndofs()];
    for (k, &link_id) in dof_link_ids.iter().enumerate() {
        let link = mb.link(link_id).expect("link exists");
        let (l, dof) = (&model.links[model.dof_links[k]], link.assembly_id());
        let name = &l.joint_name;
        let armature = JOINT_ARMATURE.iter().find(|(n, _)| n == name).map_or(0.0, |(_, a)| *a);
        mb.damping_mut()[dof] = l.damping;
        mb.armature_mut()[dof] = armature;
        q[dof] = if hold_fingers && k >= 7 { 0.0 } else { state.q[k] };
    }
    // The bodies were placed at `state.q`; the joint coordinates start at zero, so move them there.
    mb.apply_displacements(&q);
    for (k, &link_id) in dof_link_ids.iter().enumerate() {
        let dof = mb.link(link_id).expect("link exists").assembly_id();
        mb.generalized_velocity_mut()[dof] = if hold_fingers && k >= 7 { 0.0 } else { state.qd[k] };
    }
    mb.forward_kinematics(bodies, false);
}

/// The moving links' data for the joint-space dynamics, parents first.
fn dyn_links(
    model: &RobotModel,
    mb: &Multibody,
    moving: &[(usize, RigidBodyHandle, RigidBodyHandle)],
    link_ids: &[usize],
) -> Vec<DynLink> {
    moving
        .iter()
        .zip(link_ids)
        .map(|(&(i, body, parent_body), &link_id)| {
            let l = &model.links[i];
            let link = mb.link(link_id).expect("link exists");
            let kind = match l.joint_type {
                JointType::Revolute | JointType::Continuous => DofKind::Revolute,
                JointType::Prismatic => DofKind::Prismatic,
                _ => DofKind::Fixed,
            };
            DynLink {
                body,
                parent: moving.iter().position(|&(_, b, _)| b == parent_body),
                parent_body,
                anchor: l.origin.translation,
                axis: l.axis,
                kind,
                dof: (kind != DofKind::Fixed).then(|| link.assembly_id()),
                link_id,
            }
        })
        .collect()
}

/// The weld's hold on the contacts, at the mocap pose: a 6-DoF joint from a fixed anchor to
/// `gripper_link`, every axis a velocity motor toward the velocity MuJoCo's solve gives the step
/// (`Robot::apply_constraints`). Enabled only when rapier solves the contacts: solved with the weld,
/// rapier computes no contact impulse.
fn insert_weld_hold(world: &mut PhysicsWorld, gripper: RigidBodyHandle, contacts: ContactSolve) -> ImpulseJointHandle {
    let mocap = *world.bodies[gripper].position();
    let anchor = world.bodies.insert(RigidBodyBuilder::fixed());
    let mut hold = GenericJoint::default();
    hold.set_contacts_enabled(false);
    hold.set_local_frame1(mocap);
    for axis in WELD_AXES {
        hold.set_motor_model(axis, MotorModel::AccelerationBased);
    }
    hold.set_enabled(contacts == ContactSolve::Rapier);
    world.impulse_joints.insert(anchor, gripper, hold, true)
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
        let poses = model.link_poses(base, &state.q);
        // Solved with the weld, the arm is integrated here ([`Robot::integrate_positions`]): its
        // multibody is an `ArmChain` of its own.
        let own_integration = options.contacts == ContactSolve::WithWeld;
        // MuJoCo's tasks with `block_gripper` put the fingers back at 0 every step.
        let hold_fingers = own_integration && options.block_gripper;
        let mut chain = own_integration.then(|| ArmChain {
            bodies: RigidBodySet::new(),
            joints: MultibodyJointSet::new(),
            proxies: Vec::new(),
            kinematics: LinkKinematics::default(),
            link_of_body: Vec::new(),
            filter: ContactFilter::default(),
        });
        let links = insert_links(world, model, &poses, options, &mut chain);
        let root_joint = links.root_joint;
        let gripper = links.handles[model.gripper].expect("gripper_link is a body");
        let fingers = [7, 8].map(|k| links.handles[model.dof_links[k]].expect("fingers are bodies"));
        let (mb_bodies, mb_joints) = match &mut chain {
            Some(c) => (&mut c.bodies, &mut c.joints),
            None => (&mut world.bodies, &mut world.multibody_joints),
        };
        // The multibody link id of model link `i`.
        let link_of = |joints: &MultibodyJointSet, i: usize| {
            let body = links.mb_handles[i].expect("moving links are bodies");
            joints.rigid_body_link(body).expect("moving links are multibody links").id
        };
        let dof_link_ids = model.dof_links.map(|i| link_of(mb_joints, i));
        let link_ids: Vec<usize> = links.moving.iter().map(|&(i, _, _)| link_of(mb_joints, i)).collect();
        let gripper_link_id = link_of(mb_joints, model.gripper);
        let contact_bodies: Vec<ContactBody> = links
            .contact_bodies
            .iter()
            .map(|&(i, body, invweight, geom)| ContactBody {
                body,
                link_id: model.moves(i).then(|| link_of(mb_joints, i)),
                invweight,
                geom,
            })
            .collect();
        let (mb, _) = mb_joints.get_mut(root_joint).expect("root joint exists");
        set_joint_state(mb, mb_bodies, model, &dof_link_ids, state, hold_fingers);
        if !own_integration {
            // The links are the world's bodies; in a chain of their own nothing reads their poses, only
            // their kinematic copies' in the world (`ArmChain::move_proxies`).
            mb.update_rigid_bodies(mb_bodies, true);
        }
        let moved_by = dofs_moving_links(mb);
        if let Some(c) = &mut chain {
            c.attach_proxies(&links.moving, &link_ids, root_joint, &moved_by, &mut world.bodies);
        }
        let mb = arm_multibody(chain.as_ref(), world, root_joint);
        let dyn_links = dyn_links(model, mb, &links.moving, &link_ids);
        let held_dofs: Vec<usize> = if hold_fingers {
            dof_link_ids[7..].iter().map(|&id| mb.link(id).expect("finger link exists").assembly_id()).collect()
        } else {
            Vec::new()
        };
        let mocap = *world.bodies[gripper].position();
        let weld_hold = insert_weld_hold(world, gripper, options.contacts);
        let arm_limits = std::array::from_fn(|k| model.links[model.dof_links[k]].limits);
        Robot {
            mocap,
            weld_hold,
            contacts: options.contacts,
            dyn_links,
            moved_by,
            gripper_link_id,
            contact_bodies,
            arm_limits,
            finger_limits: (!options.block_gripper)
                .then(|| model.links[model.dof_links[7]].limits.unwrap_or([0.0, 0.05])),
            finger_drive: None,
            held_dofs,
            chain,
            root_joint,
            dof_link_ids,
            gripper,
            fingers,
            grip_site: model.grip_site,
            scratch: ConstraintScratch::default(),
        }
    }
}
