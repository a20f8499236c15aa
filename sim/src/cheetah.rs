//! Gymnasium's `HalfCheetah-v5` on rapier: a planar runner of seven capsule bodies, cross-checked against
//! MuJoCo (`tests/cheetah_crosscheck.rs`, traces in `tests/data/mujoco`).
//!
//! **The model** is `robots::HALF_CHEETAH_URDF`, parsed with `urdf-rs`: bodies, capsules, masses and
//! inertias, joint origins, ranges, damping and gears (`<limit effort>`). The joint fields URDF lacks
//! (stiffness, armature) are in [`JOINT_PASSIVE`], checked against the URDF's joint names.
//!
//! **The articulation** is one rapier multibody (reduced coordinates, as MuJoCo): a fixed root, the torso on
//! a 3-DoF joint whose free axes are MuJoCo's `rootx` (slide x), `rootz` (slide z) and `rooty` (hinge y) at
//! the torso origin, and six hinges about y. Its generalized coordinates are MuJoCo's `qpos` and `qvel`,
//! in MuJoCo's order. rapier's multibody handles joint damping implicitly (`dt · d` on the mass-matrix
//! diagonal) and armature as added diagonal inertia, exactly as MuJoCo's Euler integrator does; the joint
//! springs (to 0) and the motors are generalized forces computed from the state at the start of each
//! physics step, as MuJoCo's passive and actuator forces. (Seven rigid bodies with locked axes and impulse
//! revolute joints were tried too: without armature they tumble on the gait traces, and they were not
//! faster, because a rapier world step costs about as much as the multibody dynamics.)
//!
//! **Contacts.** MuJoCo's contacts here are soft (`solref 0.02 1`, `solimp 0 0.8 0.01`): the feet sink a few
//! millimetres and, more importantly, its regularized friction creeps under load, so the standing cheetah
//! slowly spreads its feet until the friction forces vanish. rapier's friction is rigid Coulomb, which
//! holds the feet where they land (the settled torso then stands 2 cm higher than MuJoCo's) and gives more
//! grip in a gait (about 40 % more distance). A contact hook ([`CheetahConfig::creep`]) lets each contact
//! slide at a speed proportional to the friction force it carried the step before, which is what MuJoCo's
//! regularization does at the cheetah's contact depths; with it the settled pose is within 5 mm and the gait
//! distance within 10 % of MuJoCo's.
//!
//! **Stepping.** An action lasts 0.05 s. MuJoCo takes five 0.01 s Euler steps; the default here is two
//! rapier steps of 0.025 s (one solver iteration each), which matches the traces about as well as five
//! (see [`CheetahConfig::physics_steps`]) at 2.5 times the speed: rapier recomputes the multibody's
//! joint-space mass matrix at every step, which is most of the cost.
//!
//! **The task** is Gymnasium's: action in `[-1, 1]^6`, torque = action × gear; observation = `qpos[1..]`
//! (8) then `qvel` (9); reward = forward velocity of the torso (x displacement over the control period)
//! − 0.1 Σ a²; truncation after 1000 steps; termination only when the physics blows up
//! ([`Info::unstable`]). The control cost uses the clipped action (Gymnasium's uses the action as given;
//! both clip the torque).

use crate::SimError;
use crate::env::{Env, Info, Step};
use crate::model;
use crate::solids::{Solid, SolidKind};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rapier3d::prelude::*;
use std::sync::OnceLock;

/// Generalized coordinates (MuJoCo `nq`): rootx, rootz, rooty, then the six leg joints.
pub const NQ: usize = 9;
/// Generalized velocities (MuJoCo `nv`).
pub const NV: usize = 9;
/// Length of the observation: `qpos[1..]` then `qvel`.
pub const OBS_DIM: usize = NQ - 1 + NV;
/// Length of the action: one motor per leg joint.
pub const ACTION_DIM: usize = 6;
/// Height of the torso origin at `rootz = 0` (MuJoCo `<body name="torso" pos="0 0 .7">`).
pub const TORSO_HEIGHT: f32 = 0.7;
/// The torso this far below the floor (m) means the physics blew up (the contacts let it through).
const BLOW_UP_DEPTH: f32 = 0.5;
/// A joint speed above this (m/s or rad/s) means the physics blew up: no motor produces it.
const BLOW_UP_SPEED: f32 = 1000.0;
/// Gravity (m/s²), as the model's `<option gravity>`.
const GRAVITY: f32 = -9.81;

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

/// Settings of the task and of the physics. The defaults are Gymnasium's `HalfCheetah-v5` and the physics
/// the MuJoCo cross-check (`tests/cheetah_crosscheck.rs`) was run with.
#[derive(Debug, Clone, PartialEq)]
pub struct CheetahConfig {
    /// MuJoCo time steps per action (Gymnasium `frame_skip`, 5).
    pub frame_skip: usize,
    /// Length of one MuJoCo time step (s), 0.01; an action lasts `frame_skip × timestep` = 0.05 s.
    pub timestep: f32,
    /// rapier world steps per action (2), each `frame_skip × timestep / physics_steps` long. Collision
    /// detection, the spring forces and the contact hook run once per step; `physics_steps = frame_skip`
    /// is MuJoCo's own stepping (0.01 s), 2.5 times slower and no closer to the traces. The explicit
    /// springs need steps under about 0.04 s.
    pub physics_steps: usize,
    /// rapier's solver iterations per rapier step (1): its internal substeps, each of which recomputes the
    /// multibody dynamics.
    pub solver_iterations: usize,
    /// Weight of the forward-velocity reward (1.0).
    pub forward_reward_weight: f32,
    /// Weight of the control cost `Σ a²` (0.1).
    pub ctrl_cost_weight: f32,
    /// Half-width of the uniform noise added to `qpos` at reset, and scale of the standard normal noise
    /// added to `qvel` (0.1).
    pub reset_noise_scale: f32,
    /// Steps after which an episode is truncated (1000).
    pub max_episode_steps: usize,
    /// Coulomb friction of every geom and the floor (MuJoCo `friction=".4"`, combined by maximum).
    pub friction: f32,
    /// Natural frequency (Hz) and damping ratio of the soft ground contacts (8 Hz, 1: MuJoCo's
    /// `solref 0.02 1` is a critically damped 50 rad/s spring).
    pub contact_softness: [f32; 2],
    /// Natural frequency (Hz) and damping ratio of the soft joint limits (8 Hz, 1: MuJoCo's
    /// `solreflimit 0.02 1`).
    pub limit_softness: [f32; 2],
    /// Use rapier's implicit joint springs (`dt² k` on the mass-matrix diagonal) instead of MuJoCo's
    /// explicit spring forces recomputed at each physics step.
    pub implicit_springs: bool,
    /// rapier's contact prediction distance (m, 0.05): closer pairs get (speculative) contacts, so that a
    /// foot coming down fast within one step is caught.
    pub prediction_distance: f32,
    /// Run rapier's continuous collision detection (off: it never triggered on the traces and costs 7 %).
    pub ccd: bool,
    /// Tangential contact compliance (m/s of slip per N of friction force, 0.01): each contact slides at
    /// `-creep × F` under the friction force `F` it carried the step before, as MuJoCo's regularized
    /// friction creeps under load (its `solimp`/`solref` at the resting depth give about 0.0075; 0.01 fits
    /// the gait traces best). 0 is rapier's rigid Coulomb friction.
    pub creep: f32,
}

impl Default for CheetahConfig {
    fn default() -> Self {
        CheetahConfig {
            frame_skip: 5,
            timestep: 0.01,
            physics_steps: 2,
            solver_iterations: 1,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 0.1,
            reset_noise_scale: 0.1,
            max_episode_steps: 1000,
            friction: 0.4,
            contact_softness: [8.0, 1.0],
            limit_softness: [8.0, 1.0],
            implicit_springs: false,
            prediction_distance: 0.05,
            creep: 0.01,
            ccd: false,
        }
    }
}

impl CheetahConfig {
    /// Seconds of simulated time per action (Gymnasium's `dt`, 0.05 s by default).
    pub fn control_dt(&self) -> f32 {
        self.frame_skip as f32 * self.timestep
    }
}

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

fn quat(q: [f32; 4]) -> Rotation {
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

const ROBOT_GROUP: Group = Group::GROUP_1;
const FLOOR_GROUP: Group = Group::GROUP_2;

/// The rapier world between steps.
struct Scene {
    world: PhysicsWorld,
    /// Torso then the leg bodies.
    bodies: Vec<RigidBodyHandle>,
    /// The torso's joint handle, which names the multibody.
    root_joint: MultibodyJointHandle,
    /// The contact hook (MuJoCo-like friction creep).
    hooks: CreepHooks,
}

/// Lets contacts slide under load, as MuJoCo's regularized (soft) friction does: each solver contact's
/// target slip velocity is `-creep` times the friction force it carried in the previous step.
struct CreepHooks {
    floor: ColliderHandle,
    creep: f32,
    /// Length of a solver substep: the stored impulses are per substep.
    dt: f32,
}

impl PhysicsHooks for CreepHooks {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let floor_first = context.collider1 == self.floor;
        let (creep, dt) = (self.creep, self.dt);
        let Some(m) = context.rigid_mut() else { return };
        for c in m.solver_contacts.iter_mut() {
            let id = (c.contact_id[0] & !NEW_CONTACT_BIT) as usize;
            let Some(point) = m.manifold.points.get(id) else { continue };
            // Friction force on the first collider's body during the last step.
            let f1 = point.data.warmstart_tangent_world / dt;
            let f_body = if floor_first { -f1 } else { f1 };
            let slip = f_body * -creep;
            // `tangent_velocity` moves the first collider's surface: the body follows the floor's surface
            // when the floor is first, and moves against its own surface otherwise.
            c.tangent_velocity = if floor_first { slip } else { -slip };
        }
    }
}

fn new_world(config: &CheetahConfig) -> (PhysicsWorld, ColliderHandle) {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, GRAVITY);
    world.integration_parameters.dt = config.control_dt() / config.physics_steps as f32;
    world.integration_parameters.num_solver_iterations = config.solver_iterations;
    let softness = SpringCoefficients::new(config.contact_softness[0], config.contact_softness[1]);
    world.integration_parameters.contact_softness = softness;
    world.integration_parameters.static_contact_softness = softness;
    world.integration_parameters.normalized_prediction_distance = config.prediction_distance;
    if !config.ccd {
        world.integration_parameters.max_ccd_substeps = 0;
    }
    // MuJoCo's floor plane (contype 1, conaffinity 1); the body geoms (conaffinity 0) never touch each other.
    let floor = world.bodies.insert(RigidBodyBuilder::fixed());
    let hooks = if config.creep > 0.0 { ActiveHooks::MODIFY_SOLVER_CONTACTS } else { ActiveHooks::empty() };
    let floor = world.colliders.insert_with_parent(
        ColliderBuilder::new(SharedShape::halfspace(Vector::Z))
            .friction(config.friction)
            .friction_combine_rule(CoefficientCombineRule::Max)
            .collision_groups(InteractionGroups::new(FLOOR_GROUP, ROBOT_GROUP, InteractionTestMode::And))
            .active_hooks(hooks),
        floor,
        &mut world.bodies,
    );
    (world, floor)
}

fn insert_capsules(world: &mut PhysicsWorld, config: &CheetahConfig, b: &BodyModel, handle: RigidBodyHandle) {
    let robot_groups = InteractionGroups::new(ROBOT_GROUP, FLOOR_GROUP, InteractionTestMode::And);
    for c in &b.capsules {
        world.colliders.insert_with_parent(
            ColliderBuilder::capsule_z(c.half_length, c.radius)
                .position(Pose::from_parts(Vector::from_array(c.offset), quat(c.rotation)))
                .density(0.0)
                .friction(config.friction)
                .friction_combine_rule(CoefficientCombineRule::Max)
                .collision_groups(robot_groups),
            handle,
            &mut world.bodies,
        );
    }
}

fn mass_properties(b: &BodyModel) -> MassProperties {
    MassProperties::with_principal_inertia_frame(
        Vector::from_array(b.com),
        b.mass,
        Vector::from_array(b.principal_inertia),
        quat(b.inertia_rotation),
    )
}

fn build_scene(config: &CheetahConfig, model: &CheetahModel, qpos: &[f32; NQ], qvel: &[f32; NV]) -> Scene {
    let (mut world, floor) = new_world(config);
    let anchor = world.bodies.insert(RigidBodyBuilder::fixed());
    let limit_softness = SpringCoefficients::new(config.limit_softness[0], config.limit_softness[1]);
    let mut bodies: Vec<RigidBodyHandle> = Vec::with_capacity(model.bodies.len());
    let mut root_joint = None;
    for b in &model.bodies {
        let handle = world
            .bodies
            .insert(RigidBodyBuilder::dynamic().additional_mass_properties(mass_properties(b)).can_sleep(false));
        insert_capsules(&mut world, config, b, handle);
        let origin = Vector::from_array(b.origin);
        match b.parent {
            None => {
                let joint =
                    GenericJointBuilder::new(JointAxesMask::LIN_Y | JointAxesMask::ANG_X | JointAxesMask::ANG_Z)
                        .local_anchor1(origin)
                        .local_anchor2(Vector::ZERO);
                root_joint = world.multibody_joints.insert(anchor, handle, joint, true);
            }
            Some(parent) => {
                let range = b.range.expect("leg joints have ranges");
                let joint =
                    GenericJointBuilder::new(JointAxesMask::LIN_AXES | JointAxesMask::ANG_X | JointAxesMask::ANG_Z)
                        .local_anchor1(origin)
                        .local_anchor2(Vector::ZERO)
                        .limits(JointAxis::AngY, range)
                        .softness(limit_softness);
                world.multibody_joints.insert(bodies[parent], handle, joint, true).expect("the cheetah is a tree");
            }
        }
        bodies.push(handle);
    }
    let root_joint = root_joint.expect("the torso has a root joint");

    // Resolve the fixed root (so the DoFs are the 9 of MuJoCo), then set MuJoCo's per-DoF parameters and
    // the state.
    let (mb, _) = world.multibody_joints.get_mut(root_joint).expect("root joint exists");
    mb.forward_kinematics(&world.bodies, true);
    assert_eq!(mb.ndofs(), NV, "the cheetah multibody has MuJoCo's 9 DoFs");
    for dof in 0..3 {
        mb.damping_mut()[dof] = 0.0; // rapier's default 0.1 on free angular DoFs; MuJoCo's root has none.
    }
    for (i, b) in model.bodies.iter().enumerate().skip(1) {
        let dof = 2 + i;
        mb.damping_mut()[dof] = b.damping;
        mb.armature_mut()[dof] = b.armature;
        if config.implicit_springs {
            mb.link_mut(i + 1).expect("link exists").joint.set_spring(4, b.stiffness, 0.0);
        }
    }
    mb.apply_displacements(qpos);
    mb.generalized_velocity_mut().iter_mut().zip(qvel).for_each(|(v, q)| *v = *q);
    mb.forward_kinematics(&world.bodies, false);
    mb.update_rigid_bodies(&mut world.bodies, true);
    let dt = world.integration_parameters.dt / config.solver_iterations as f32;
    Scene { world, bodies, root_joint, hooks: CreepHooks { floor, creep: config.creep, dt } }
}

/// Gymnasium's `HalfCheetah-v5` on rapier.
pub struct HalfCheetahEnv {
    config: CheetahConfig,
    scene: Scene,
    rng: Xoshiro256PlusPlus,
    elapsed_steps: usize,
}

impl HalfCheetahEnv {
    /// The task with Gymnasium's settings.
    pub fn new() -> Self {
        Self::with_config(CheetahConfig::default())
    }

    /// The task with explicit settings.
    pub fn with_config(config: CheetahConfig) -> Self {
        assert!(
            config.frame_skip > 0 && config.physics_steps > 0 && config.solver_iterations > 0,
            "step counts must be positive"
        );
        assert!(config.timestep > 0.0 && config.timestep.is_finite(), "the timestep must be positive");
        let scene = build_scene(&config, cheetah_model(), &[0.0; NQ], &[0.0; NV]);
        let mut env = HalfCheetahEnv { config, scene, rng: Xoshiro256PlusPlus::seed_from_u64(0), elapsed_steps: 0 };
        env.reset(Some(0));
        env
    }

    /// The scene's solids at the current state: the capsules of the torso and the legs, and the floor
    /// (a half-space).
    pub fn solids(&self) -> Vec<Solid> {
        let world = &self.scene.world;
        world
            .colliders
            .iter()
            .map(|(handle, _)| {
                let kind = if handle == self.scene.hooks.floor { SolidKind::Floor } else { SolidKind::Robot };
                Solid::of_collider(world, handle, kind)
            })
            .collect()
    }

    /// The settings.
    pub fn config(&self) -> &CheetahConfig {
        &self.config
    }

    /// Resets with the generator reseeded from `seed`; without `reset_noise` the state is MuJoCo's
    /// `init_qpos`/`init_qvel` exactly (all zero: the torso 0.7 m up, legs straight, at rest).
    pub fn reset_to(&mut self, seed: u64, reset_noise: bool) -> Vec<f32> {
        self.rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let scale = if reset_noise { self.config.reset_noise_scale } else { 0.0 };
        self.start(scale)
    }

    fn start(&mut self, scale: f32) -> Vec<f32> {
        // Gymnasium v5: qpos += U(-s, s), then qvel += s N(0, 1).
        let mut qpos = [0.0f32; NQ];
        let mut qvel = [0.0f32; NV];
        if scale > 0.0 {
            for q in &mut qpos {
                *q = self.rng.random_range(-scale..scale);
            }
            for v in &mut qvel {
                *v = scale * self.rng.sample::<f32, _>(StandardNormal);
            }
        }
        self.scene = build_scene(&self.config, cheetah_model(), &qpos, &qvel);
        self.elapsed_steps = 0;
        self.observe()
    }

    /// Puts the half-cheetah at MuJoCo's `qpos` and `qvel` ([`HalfCheetahEnv::state`]'s order), as
    /// Gymnasium's `MujocoEnv.set_state`; the episode's step count is kept.
    pub fn set_state(&mut self, qpos: &[f32; NQ], qvel: &[f32; NV]) {
        self.scene = build_scene(&self.config, cheetah_model(), qpos, qvel);
    }

    /// MuJoCo's `qpos` and `qvel`: rootx, rootz, rooty, bthigh, bshin, bfoot, fthigh, fshin, ffoot.
    pub fn state(&self) -> ([f32; NQ], [f32; NV]) {
        let mb = self.scene.world.multibody_joints.get(self.scene.root_joint).expect("root joint exists").0;
        let mut q = [0.0f32; NQ];
        // Link 0 is the fixed anchor, 1 the torso (x, z, pitch), 2.. the leg joints (angle about y).
        let root = mb.link(1).expect("torso link").joint().coords();
        q[0] = root[0];
        q[1] = root[2];
        q[2] = root[4];
        for i in 0..6 {
            q[3 + i] = mb.link(2 + i).expect("leg link").joint().coords()[4];
        }
        let v = mb.generalized_velocity();
        (q, std::array::from_fn(|i| v[i]))
    }

    /// MuJoCo's `qpos`: rootx, rootz, rooty, bthigh, bshin, bfoot, fthigh, fshin, ffoot.
    pub fn qpos(&self) -> [f32; NQ] {
        self.state().0
    }

    /// MuJoCo's `qvel`, in the order of [`Self::qpos`].
    pub fn qvel(&self) -> [f32; NV] {
        self.state().1
    }

    /// The torso's x (MuJoCo `qpos[0]`), the distance run.
    pub fn torso_x(&self) -> f32 {
        self.qpos()[0]
    }

    /// World poses of the seven bodies (torso, bthigh, bshin, bfoot, fthigh, fshin, ffoot), as translation
    /// and quaternion `(w, x, y, z)` of each body frame: what a viewer draws, with
    /// [`CheetahModel::bodies`]' capsules.
    pub fn body_poses(&self) -> Vec<([f32; 3], [f32; 4])> {
        self.scene
            .bodies
            .iter()
            .map(|h| {
                let body = &self.scene.world.bodies[*h];
                let (p, q) = (body.translation(), body.rotation());
                ([p.x, p.y, p.z], [q.w, q.x, q.y, q.z])
            })
            .collect()
    }

    fn observe(&self) -> Vec<f32> {
        let (q, v) = self.state();
        let mut obs = Vec::with_capacity(OBS_DIM);
        obs.extend_from_slice(&q[1..]);
        obs.extend_from_slice(&v);
        obs
    }

    fn is_unstable(qpos: &[f32; NQ], qvel: &[f32; NV]) -> bool {
        let finite = qpos.iter().chain(qvel).all(|v| v.is_finite());
        !finite || qpos[1] < -TORSO_HEIGHT - BLOW_UP_DEPTH || qvel.iter().any(|v| v.abs() > BLOW_UP_SPEED)
    }

    fn apply_torques(&mut self, torques: &[f32; 6]) {
        let model = cheetah_model();
        let q = if self.config.implicit_springs { [0.0; NQ] } else { self.qpos() };
        let scene = &mut self.scene;
        for h in &scene.bodies {
            scene.world.bodies[*h].reset_torques(false);
        }
        for i in 0..6 {
            let b = &model.bodies[i + 1];
            let tau = torques[i] - b.stiffness * q[3 + i];
            let parent = scene.bodies[b.parent.expect("leg bodies have parents")];
            scene.world.bodies[scene.bodies[i + 1]].add_torque(Vector::new(0.0, tau, 0.0), false);
            scene.world.bodies[parent].add_torque(Vector::new(0.0, -tau, 0.0), false);
        }
    }
}

impl Default for HalfCheetahEnv {
    fn default() -> Self {
        Self::new()
    }
}

impl Env for HalfCheetahEnv {
    type Observation = Vec<f32>;

    fn action_dim(&self) -> usize {
        ACTION_DIM
    }

    fn observation_dim(&self) -> usize {
        OBS_DIM
    }

    fn max_episode_steps(&self) -> usize {
        self.config.max_episode_steps
    }

    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        if let Some(seed) = seed {
            self.rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        }
        self.start(self.config.reset_noise_scale)
    }

    fn step(&mut self, action: &[f32]) -> Step<Vec<f32>> {
        assert_eq!(action.len(), ACTION_DIM, "HalfCheetah actions have 6 components");
        // NaN actions count as 0, like a zeroed command, rather than poisoning the physics.
        let a: [f32; 6] = std::array::from_fn(|i| if action[i].is_nan() { 0.0 } else { action[i].clamp(-1.0, 1.0) });
        let model = cheetah_model();
        let torques: [f32; 6] = std::array::from_fn(|i| a[i] * model.bodies[i + 1].gear);
        let x_before = self.torso_x();
        for _ in 0..self.config.physics_steps {
            self.apply_torques(&torques);
            let scene = &mut self.scene;
            scene.world.step_with_events(&scene.hooks, &());
        }
        self.elapsed_steps += 1;
        let (qpos, qvel) = self.state();
        let unstable = Self::is_unstable(&qpos, &qvel);
        let x_velocity = (qpos[0] - x_before) / self.config.control_dt();
        let ctrl_cost = self.config.ctrl_cost_weight * a.iter().map(|v| v * v).sum::<f32>();
        let reward = self.config.forward_reward_weight * x_velocity - ctrl_cost;
        let mut observation = Vec::with_capacity(OBS_DIM);
        observation.extend_from_slice(&qpos[1..]);
        observation.extend_from_slice(&qvel);
        if unstable {
            observation.iter_mut().for_each(|v| {
                if !v.is_finite() {
                    *v = 0.0;
                }
            });
        }
        Step {
            observation,
            reward: if reward.is_finite() { reward } else { 0.0 },
            terminated: unstable,
            truncated: self.elapsed_steps >= self.config.max_episode_steps,
            info: Info { is_success: false, unstable },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_model_matches_mujoco() {
        let m = cheetah_model();
        let names: Vec<&str> = m.bodies.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names, ["torso", "bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot"]);
        let total: f32 = m.bodies.iter().map(|b| b.mass).sum();
        assert!((total - 14.0).abs() < 1e-4, "settotalmass 14, got {total}");
        let gears: Vec<f32> = m.bodies[1..].iter().map(|b| b.gear).collect();
        assert_eq!(gears, [120.0, 90.0, 60.0, 120.0, 60.0, 30.0]);
        assert_eq!(m.bodies[0].origin, [0.0, 0.0, TORSO_HEIGHT]);
        assert_eq!(m.bodies[0].capsules.len(), 2);
        assert_eq!(m.bodies[1].range, Some([-0.52, 1.05]));
        assert_eq!(m.bodies[1].damping, 6.0);
        assert_eq!(m.bodies[4].parent, Some(0));
        assert_eq!(m.bodies[3].parent, Some(2));
        // The torso's inertia about y at its centre of mass (MuJoCo: diag rotated by iquat).
        let b = &m.bodies[0];
        let r = quat(b.inertia_rotation);
        let axes = [Vector::X, Vector::Y, Vector::Z];
        let iyy: f32 = (0..3).map(|k| b.principal_inertia[k] * (r * axes[k]).y.powi(2)).sum();
        assert!((iyy - 0.897_117_7).abs() < 1e-5, "torso I_yy {iyy}");
        // The bthigh capsule's axis as MuJoCo's (axisangle 0 1 0 -3.8).
        let axis = quat(m.bodies[1].capsules[0].rotation) * Vector::Z;
        assert!((axis.x - (-3.8f32).sin()).abs() < 1e-5 && (axis.z - (-3.8f32).cos()).abs() < 1e-5, "{axis:?}");
    }

    #[test]
    fn observation_is_qpos_without_x_then_qvel() {
        let mut env = HalfCheetahEnv::new();
        let obs = env.reset_to(3, true);
        assert_eq!(obs.len(), OBS_DIM);
        assert_eq!(env.observation_dim(), 17);
        let (q, v) = (env.qpos(), env.qvel());
        assert_eq!(&obs[..8], &q[1..]);
        assert_eq!(&obs[8..], &v[..]);
        // Noise is within ±0.1 on qpos and applied to every coordinate.
        assert!(q.iter().all(|x| x.abs() <= 0.1 + 1e-6) && q.iter().all(|x| *x != 0.0), "{q:?}");
        // The body frames follow the coordinates: torso at (x, 0, 0.7 + z).
        let torso = env.body_poses()[0].0;
        assert!((torso[0] - q[0]).abs() < 1e-6 && (torso[2] - (TORSO_HEIGHT + q[1])).abs() < 1e-6, "{torso:?} {q:?}");
        let exact = env.reset_to(3, false);
        assert!(exact.iter().all(|v| *v == 0.0));
        assert_eq!(env.torso_x(), 0.0);
        assert_eq!(env.body_poses()[0].0, [0.0, 0.0, TORSO_HEIGHT]);
        // Straight legs at qpos = 0: the bthigh joint is 0.5 m behind the torso origin.
        assert!((env.body_poses()[1].0[0] + 0.5).abs() < 1e-6);
    }

    #[test]
    fn joint_sign_convention_is_mujocos() {
        // A positive bthigh torque turns the bthigh body about +y (the foot swings backward-up).
        let mut env = HalfCheetahEnv::new();
        env.reset_to(0, false);
        let step = env.step(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(step.observation[2] > 0.01, "bthigh angle {}", step.observation[2]);
        assert!(step.observation[11] > 0.1, "bthigh velocity {}", step.observation[11]);
    }

    #[test]
    fn same_seed_same_episode() {
        let run = |seed| {
            let mut env = HalfCheetahEnv::new();
            let mut obs = vec![env.reset(Some(seed))];
            for t in 0..30 {
                let a: Vec<f32> = (0..6).map(|j| ((t + j) as f32 * 0.7).sin()).collect();
                obs.push(env.step(&a).observation);
            }
            obs
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5)[0], run(6)[0]);
        // `None` continues the stream: two resets differ.
        let mut env = HalfCheetahEnv::new();
        let first = env.reset(Some(1));
        assert_ne!(first, env.reset(None));
    }

    #[test]
    fn reward_is_forward_velocity_minus_control_cost() {
        let mut env = HalfCheetahEnv::new();
        env.reset_to(2, true);
        for t in 0..10 {
            let a = [0.5, -0.3, 0.9, 2.0, -1.5, (t as f32).sin()];
            let x = env.torso_x();
            let step = env.step(&a);
            let clipped: Vec<f32> = a.iter().map(|v| v.clamp(-1.0, 1.0)).collect();
            let ctrl = 0.1 * clipped.iter().map(|v| v * v).sum::<f32>();
            let expected = (env.torso_x() - x) / 0.05 - ctrl;
            assert!((step.reward - expected).abs() < 1e-4, "{} vs {expected}", step.reward);
            assert!(!step.terminated && !step.truncated);
        }
    }

    #[test]
    fn episode_truncates_at_the_limit() {
        let mut env = HalfCheetahEnv::with_config(CheetahConfig { max_episode_steps: 5, ..Default::default() });
        env.reset(Some(0));
        for t in 1..=5 {
            assert_eq!(env.step(&[0.0; 6]).truncated, t == 5);
        }
    }

    #[test]
    fn random_actions_never_blow_up() {
        let mut env = HalfCheetahEnv::new();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        env.reset(Some(11));
        for steps in 0..20_000 {
            let a: Vec<f32> = (0..6).map(|_| rng.random_range(-1.0f32..1.0)).collect();
            let step = env.step(&a);
            assert!(step.observation.iter().all(|v| v.is_finite()) && step.reward.is_finite());
            assert!(!step.info.unstable, "unstable after {steps} steps: {:?}", step.observation);
            if step.truncated {
                env.reset(None);
            }
        }
        let q = env.qpos();
        assert!(q.iter().all(|v| v.is_finite()));
    }
}
#[cfg(test)]
mod set_state_tests {
    use super::*;

    #[test]
    fn set_state_puts_the_cheetah_at_the_state_it_then_reports() {
        let mut env = HalfCheetahEnv::new();
        let qpos = [0.2, -0.15, 0.3, -0.2, 0.5, 0.1, 0.3, -0.4, 0.2];
        let qvel = [1.0, -0.5, 0.2, 0.3, -0.1, 0.4, -0.3, 0.2, 0.1];
        env.set_state(&qpos, &qvel);
        let (q, v) = env.state();
        for i in 0..NQ {
            assert!((q[i] - qpos[i]).abs() < 1e-5, "qpos[{i}]: {} for {}", q[i], qpos[i]);
            assert!((v[i] - qvel[i]).abs() < 1e-5, "qvel[{i}]: {} for {}", v[i], qvel[i]);
        }
        // The torso at x 0.2, 0.7 - 0.15 m up, pitched 0.3 rad; the back thigh's joint 0.5 m behind.
        let poses = env.body_poses();
        assert!((poses[0].0[0] - 0.2).abs() < 1e-5 && (poses[0].0[2] - 0.55).abs() < 1e-5, "{:?}", poses[0]);
        let (s, c) = 0.3f32.sin_cos();
        let thigh = [0.2 - 0.5 * c, 0.0, 0.55 + 0.5 * s];
        assert!((0..3).all(|k| (poses[1].0[k] - thigh[k]).abs() < 1e-5), "{:?} for {thigh:?}", poses[1]);
    }
}
