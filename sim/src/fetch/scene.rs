//! The rapier scene of a task: the table, the object, and the robot (the arm, or the single gripper
//! body), their colliders and collision groups.

use super::physics::ModelParameters;
use super::{CONTROL_DT, Drive, FINGER_KP, GRAVITY, Scene};
use crate::fetch_robot::{FINGER_ARMATURE, Robot, RobotModel, RobotOptions};
use crate::model::{GripperModel, PlacedShape, RigidModel, Shape};
use crate::{FetchPhysics, FetchTask, PhysicsModel, model};
use rapier3d::prelude::{
    ActiveHooks, CoefficientCombineRule, ColliderBuilder, Group, InteractionGroups, InteractionTestMode, MotorModel,
    PhysicsWorld, PrismaticJointBuilder, Real, RigidBodyBuilder, RigidBodyHandle, SpringCoefficients, Vector,
};
use std::sync::OnceLock;

/// The parsed models, read once per process.
pub(super) struct Models {
    pub(super) gripper: GripperModel,
    pub(super) robot: RobotModel,
}

pub(super) fn models() -> &'static Models {
    static MODELS: OnceLock<Models> = OnceLock::new();
    MODELS.get_or_init(|| Models {
        // The embedded model is checked by tests; failing here is a build defect, not user input.
        gripper: model::gripper_from_urdf("fetch.urdf", robots::FETCH_URDF).expect("embedded fetch.urdf is valid"),
        robot: RobotModel::fetch().expect("embedded fetch.urdf is valid"),
    })
}

/// Gripper link frame to world frame for the fixed, downward gripper orientation (MuJoCo's mocap quaternion
/// `(1, 0, 1, 0)`: a quarter turn about y, so the link's x axis points down).
pub(super) fn gripper_to_world(v: [f32; 3]) -> Vector {
    Vector::new(v[2], v[1], -v[0])
}

/// The collision groups of the scene's bodies ([`crate::fetch_robot::groups`]).
pub(super) const ROBOT_GROUP: Group = crate::fetch_robot::groups::ARM;
pub(super) const SCENE_GROUP: Group = crate::fetch_robot::groups::SCENE;
pub(super) const FINGERS_GROUP: Group = crate::fetch_robot::groups::FINGERS;
pub(super) const OBJECT_GROUP: Group = crate::fetch_robot::groups::OBJECT;

pub(super) fn cuboid_half_extents(shape: &PlacedShape) -> [f32; 3] {
    match shape.shape {
        Shape::Cuboid { half_extents } => half_extents,
        Shape::Cylinder { radius, half_height } => [radius, radius, half_height],
    }
}

pub(super) fn collider_for(shape: &PlacedShape) -> ColliderBuilder {
    match shape.shape {
        Shape::Cuboid { half_extents: h } => ColliderBuilder::cuboid(h[0], h[1], h[2]),
        // rapier's cylinders stand along y; URDF's along z.
        Shape::Cylinder { radius, half_height } => {
            ColliderBuilder::cylinder(half_height, radius).rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
        }
    }
    .translation(Vector::new(shape.offset[0], shape.offset[1], shape.offset[2]))
}

pub(super) fn build_scene(
    task: &FetchTask,
    physics: &FetchPhysics,
    object_model: &RigidModel,
    table_model: &RigidModel,
    object_pos: Option<[f32; 3]>,
) -> Scene {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, GRAVITY);
    world.integration_parameters.dt = CONTROL_DT / physics.substeps as f32;
    world.integration_parameters.num_solver_iterations = physics.solver_iterations;
    world.integration_parameters.static_contact_softness =
        SpringCoefficients::new(physics.table_contact_hz, physics.table_contact_damping);
    world.integration_parameters.contact_softness =
        SpringCoefficients::new(physics.robot_contact_hz, physics.robot_contact_damping);

    world.integration_parameters.num_internal_pgs_iterations = physics.pgs_iterations;
    if !physics.continuous_collision {
        world.integration_parameters.max_ccd_substeps = 0;
    }
    let scene_groups = InteractionGroups::new(SCENE_GROUP, Group::ALL, InteractionTestMode::And);
    let (gripper, fingers, drive) = match physics.model() {
        PhysicsModel::Arm => {
            let b = task.base_position;
            let options = RobotOptions { block_gripper: task.block_gripper, friction: 1.0, contacts: physics.contacts };
            let robot = Robot::insert(
                &mut world,
                &models().robot,
                Vector::new(b[0], b[1], b[2]),
                &task.initial_joints,
                options,
            );
            (robot.gripper, robot.fingers, Drive::Arm(Box::new(robot)))
        }
        PhysicsModel::SingleBody => insert_single_body(&mut world, task, physics),
    };

    let table_half = cuboid_half_extents(&table_model.collider);
    let table_collider = || {
        ColliderBuilder::cuboid(table_half[0], table_half[1], table_half[2])
            .friction(task.table_friction)
            .friction_combine_rule(CoefficientCombineRule::Max)
    };
    let table_at = |sink: f32| Vector::new(task.table_center[0], task.table_center[1], task.table_center[2] + sink);
    // MuJoCo's own contact model (the coupled solve) sinks the object as MuJoCo's does.
    let coupled = physics.contacts_with_weld();
    let sink = if coupled { 0.0 } else { physics.table_sink };
    let table = world.bodies.insert(RigidBodyBuilder::fixed().translation(table_at(sink)));
    let table_groups = match physics.model() {
        // The object alone touches the fixed table; the robot touches its kinematic copy below.
        PhysicsModel::Arm => InteractionGroups::new(SCENE_GROUP, OBJECT_GROUP, InteractionTestMode::And),
        PhysicsModel::SingleBody => scene_groups,
    };
    world.colliders.insert_with_parent(table_collider().collision_groups(table_groups), table, &mut world.bodies);
    if physics.model() == PhysicsModel::Arm {
        // A kinematic body at rest, so that rapier gives its contacts the moving bodies' softness
        // (`robot_contact_hz`). It is not raised by `table_sink`: the stiff contact barely sinks.
        // Solved with the weld, the softness is MuJoCo's (the coupled solve's), so the copy need not
        // count as moving: a fixed body, which the robot's kinematic links meet (`KINEMATIC_FIXED`).
        let body = if coupled { RigidBodyBuilder::fixed() } else { RigidBodyBuilder::kinematic_velocity_based() };
        let robot_table = world.bodies.insert(body.translation(table_at(0.0)));
        let robot_only = InteractionGroups::new(SCENE_GROUP, ROBOT_GROUP | FINGERS_GROUP, InteractionTestMode::And);
        world.colliders.insert_with_parent(
            table_collider().collision_groups(robot_only),
            robot_table,
            &mut world.bodies,
        );
    }
    // MuJoCo's floor plane at z = 0, as a thick slab.
    let floor = world.bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(0.8, 0.75, -0.5)));
    world.colliders.insert_with_parent(
        ColliderBuilder::cuboid(5.0, 5.0, 0.5).friction(1.0).collision_groups(scene_groups),
        floor,
        &mut world.bodies,
    );

    let object = object_pos.map(|pos| {
        let shape = &object_model.collider;
        // MuJoCo's free-joint damping (0.01 N s/m and N m s/rad) as rapier's per-mass damping rates.
        let h = cuboid_half_extents(shape);
        let inertia = object_model.mass * (h[0] * h[0] + h[2] * h[2]) / 3.0;
        let body = world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(pos[0], pos[1], pos[2]))
                .linear_damping(0.01 / object_model.mass)
                .angular_damping(0.01 / inertia)
                .can_sleep(false),
        );
        world.colliders.insert_with_parent(
            collider_for(&PlacedShape { shape: shape.shape, offset: [0.0; 3] })
                .mass(object_model.mass)
                .friction(task.object_friction)
                .friction_combine_rule(CoefficientCombineRule::Max)
                .collision_groups(InteractionGroups::new(
                    SCENE_GROUP | OBJECT_GROUP,
                    Group::ALL,
                    InteractionTestMode::And,
                )),
            body,
            &mut world.bodies,
        );
        body
    });

    if coupled {
        // Every contact is solved with the weld (`Robot::apply_constraints`), none by rapier's solver,
        // and every pair passes the robot's contact filter, which records the candidates.
        for (_, co) in world.colliders.iter_mut() {
            co.set_solver_groups(InteractionGroups::none());
            co.set_active_hooks(ActiveHooks::FILTER_CONTACT_PAIRS);
        }
    }
    Scene { world, gripper, fingers, object, drive, blown_up: false }
}

/// The single-body approximation's gripper and fingers ([`PhysicsModel::SingleBody`]).
pub(super) fn insert_single_body(
    world: &mut PhysicsWorld,
    task: &FetchTask,
    physics: &FetchPhysics,
) -> (RigidBodyHandle, [RigidBodyHandle; 2], Drive) {
    let gripper_model = &models().gripper;
    let ModelParameters::SingleBody(fit) = &physics.parameters else {
        unreachable!("the single-body gripper is the single-body model's")
    };
    let gripper_mass = fit.gripper_mass;
    let robot_groups = InteractionGroups::new(ROBOT_GROUP, SCENE_GROUP, InteractionTestMode::And);
    let site = gripper_to_world(gripper_model.grip_site);
    let p = task.initial_gripper_pos;
    let gripper_origin = Vector::new(p[0], p[1], p[2]) - site;

    let gripper = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(gripper_origin)
            .lock_rotations()
            .gravity_scale(0.0)
            .additional_mass(gripper_mass)
            .can_sleep(false),
    );
    let palm = &gripper_model.palm;
    let palm_half = gripper_to_world(cuboid_half_extents(palm)).abs();
    world.colliders.insert_with_parent(
        ColliderBuilder::cuboid(palm_half.x, palm_half.y, palm_half.z)
            .translation(gripper_to_world(palm.offset))
            .density(0.0)
            .friction(1.0)
            .friction_combine_rule(CoefficientCombineRule::Max)
            .collision_groups(robot_groups),
        gripper,
        &mut world.bodies,
    );

    let mut fingers = [gripper; 2];
    let mut finger_joints = Vec::with_capacity(2);
    let mut finger_axes = [Vector::ZERO; 2];
    let mut finger_origins = [Vector::ZERO; 2];
    for (i, finger) in gripper_model.fingers.iter().enumerate() {
        let origin = gripper_to_world(finger.origin);
        let axis = gripper_to_world(finger.axis);
        let body = world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(gripper_origin + origin)
                .lock_rotations()
                .gravity_scale(0.0)
                .additional_mass(finger.mass + FINGER_ARMATURE)
                .can_sleep(false),
        );
        let half = gripper_to_world(cuboid_half_extents(&finger.collider)).abs();
        world.colliders.insert_with_parent(
            ColliderBuilder::cuboid(half.x, half.y, half.z)
                .translation(gripper_to_world(finger.collider.offset))
                .density(0.0)
                .friction(1.0)
                .friction_combine_rule(CoefficientCombineRule::Max)
                .collision_groups(robot_groups),
            body,
            &mut world.bodies,
        );
        let range = if task.block_gripper { [0.0, 0.0] } else { finger.range };
        let joint = PrismaticJointBuilder::new(axis)
            .local_anchor1(origin)
            .local_anchor2(Vector::ZERO)
            .limits(range)
            .motor_model(MotorModel::ForceBased)
            .motor_position(0.0, if task.block_gripper { 0.0 } else { FINGER_KP }, finger.damping)
            .motor_max_force(Real::MAX);
        finger_joints.push(world.impulse_joints.insert(gripper, body, joint, true));
        fingers[i] = body;
        finger_axes[i] = axis;
        finger_origins[i] = origin;
    }

    let drive = Drive::SingleBody {
        finger_joints: [finger_joints[0], finger_joints[1]],
        finger_axes,
        finger_origins,
        arm_recoil: Vector::ZERO,
    };
    (gripper, fingers, drive)
}
