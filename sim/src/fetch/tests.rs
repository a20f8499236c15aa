use super::*;
use crate::fetch_robot::ContactSolve;

#[test]
fn a_free_body_steps_as_rapiers_step_moves_it() {
    // A tilted, spinning, damped box off its centre of mass, falling, 50 steps: rapier's step and
    // `integrate_free_body` from the same state.
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, GRAVITY);
    world.integration_parameters.dt = 0.002;
    // One solver iteration, as the arm's physics has it: rapier's step is one substep then.
    world.integration_parameters.num_solver_iterations = 1;
    let body = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(Vector::new(0.1, 0.2, 0.5), Rotation::from_xyzw(0.1, -0.2, 0.3, 0.9).normalize()))
            .linvel(Vector::new(0.3, -0.2, 0.1))
            .angvel(Vector::new(4.0, -7.0, 11.0))
            .linear_damping(0.5)
            .angular_damping(0.3),
    );
    world.colliders.insert_with_parent(
        ColliderBuilder::cuboid(0.03, 0.02, 0.01).translation(Vector::new(0.01, 0.0, -0.005)).density(800.0),
        body,
        &mut world.bodies,
    );
    world.bodies[body].recompute_mass_properties_from_colliders(&world.colliders);
    let mut ours = world.bodies[body].clone();
    for _ in 0..50 {
        world.step();
        integrate_free_body(&mut ours, world.gravity, 0.002);
    }
    // The same arithmetic: the same bits.
    let theirs = &world.bodies[body];
    assert_eq!(ours.position(), theirs.position());
    assert_eq!((ours.linvel(), ours.angvel()), (theirs.linvel(), theirs.angvel()));
}

#[test]
fn observation_layout_matches_gymnasium_robotics() {
    let mut env = FetchEnv::new(TaskKind::PickAndPlace);
    let obs = env.reset(Some(3));
    assert_eq!(obs.observation.len(), 25);
    let grip = &obs.observation[0..3];
    let object = &obs.observation[3..6];
    for i in 0..3 {
        assert!((obs.observation[6 + i] - (object[i] - grip[i])).abs() < 1e-6);
        assert!((grip[i] - env.task().initial_gripper_pos[i]).abs() < 1e-5);
    }
    assert_eq!(obs.achieved_goal, [object[0], object[1], object[2]]);
    let reach = FetchEnv::new(TaskKind::Reach).reset(Some(3));
    assert_eq!(reach.observation.len(), 10);
    assert_eq!(reach.achieved_goal, [reach.observation[0], reach.observation[1], reach.observation[2]]);
}

#[test]
fn same_seed_same_episode() {
    let run = |seed| {
        let mut env = FetchEnv::new(TaskKind::Push);
        let mut obs = vec![env.reset(Some(seed))];
        for t in 0..20 {
            let a = [(t as f32 * 0.3).sin(), (t as f32 * 0.2).cos(), -0.5, 0.0];
            obs.push(env.step(&a).observation);
        }
        obs
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7)[0].desired_goal, run(8)[0].desired_goal);
}

#[test]
fn reset_distribution_respects_gymnasium_rules() {
    let mut env = FetchEnv::new(TaskKind::PickAndPlace);
    let g = env.task().initial_gripper_pos;
    let (mut in_air, n) = (0, 400);
    for seed in 0..n {
        let obs = env.reset(Some(seed));
        let o = obs.achieved_goal;
        let d = ((o[0] - g[0]).powi(2) + (o[1] - g[1]).powi(2)).sqrt();
        assert!(d >= 0.1 && (o[0] - g[0]).abs() <= 0.15 && (o[1] - g[1]).abs() <= 0.15);
        let goal = obs.desired_goal;
        assert!(goal[2] >= env.height_offset() - 1e-6 && goal[2] <= env.height_offset() + 0.45);
        if goal[2] > env.height_offset() + 1e-6 {
            in_air += 1;
        }
    }
    let fraction = in_air as f32 / n as f32;
    assert!((0.4..0.6).contains(&fraction), "in-air fraction {fraction}");
}

#[test]
fn batch_rewards_use_the_five_centimetre_threshold() {
    let env = FetchEnv::new(TaskKind::Reach);
    let achieved = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
    let desired = [0.049, 0.0, 0.0, 0.0, 0.051, 0.0, 1.0, 1.0, 1.0];
    let mut out = [9.0; 3];
    env.compute_rewards(&achieved, &desired, &mut out);
    assert_eq!(out, [0.0, -1.0, 0.0]);
}

#[test]
fn episode_truncates_after_fifty_steps() {
    let mut env = FetchEnv::new(TaskKind::Reach);
    env.reset(Some(1));
    for t in 1..=EPISODE_STEPS {
        let step = env.step(&[0.1, 0.0, 0.0, 0.0]);
        assert_eq!(step.truncated, t == EPISODE_STEPS);
        assert!(!step.terminated);
    }
}

#[test]
fn object_off_the_table_is_rejected() {
    let mut env = FetchEnv::new(TaskKind::Push);
    let err = env.reset_to(Some(0), Some([2.0, 0.75]), None).unwrap_err();
    assert!(err.to_string().contains("off the table"), "{err}");
    assert!(env.reset_to(Some(0), Some([1.3, 0.75]), None).is_ok());
}

#[test]
fn a_blow_up_terminates_the_episode_and_is_flagged() {
    let mut env = FetchEnv::new(TaskKind::Push);
    env.reset(Some(0));
    assert!(!env.step(&[0.0; 4]).info.unstable);
    // What a solver explosion looks like: the block flung at 1 km/s.
    let block = env.scene.object.unwrap();
    env.scene.world.bodies[block].set_linvel(Vector::new(1000.0, 0.0, 0.0), true);
    let step = env.step(&[0.0; 4]);
    assert!(step.info.unstable && step.terminated);
    // A state gone non-finite inside the arm's solve (seen once in a slide run, in the 40th epoch)
    // ends the step and is flagged, rather than failing to factor the joint-space inertia, under
    // either contact solve.
    for contacts in [ContactSolve::WithWeld, ContactSolve::Rapier] {
        let physics = FetchPhysics::of_model_with(PhysicsModel::Arm, contacts).unwrap();
        let mut env = FetchEnv::with_physics(FetchTask::new(TaskKind::Slide), physics);
        env.reset(Some(0));
        let Drive::Arm(robot) = &mut env.scene.drive else { unreachable!("the arm drives") };
        robot.multibody_mut(&mut env.scene.world).generalized_velocity_mut()[3] = f32::NAN;
        let step = env.step(&[0.0; 4]);
        assert!(step.info.unstable && step.terminated, "{contacts:?}");
        // Stepped on regardless (a lockstep rollout does), it stays flagged and stands still.
        assert!(env.step(&[1.0; 4]).info.unstable, "{contacts:?}");
    }
    // NaN actions are treated as zero instead of poisoning the state.
    env.reset(Some(0));
    let step = env.step(&[f32::NAN, 0.0, 0.0, f32::NAN]);
    assert!(!step.info.unstable && step.observation.observation.iter().all(|v| v.is_finite()));
}

#[test]
fn fingers_open_and_close() {
    let mut env = FetchEnv::new(TaskKind::PickAndPlace);
    env.reset(Some(0));
    for _ in 0..3 {
        env.step(&[0.0, 0.0, 0.0, 1.0]);
    }
    let open = env.finger_positions();
    assert!(open.iter().all(|q| (q - 0.05).abs() < 0.003), "{open:?}");
    for _ in 0..5 {
        env.step(&[0.0, 0.0, 0.0, -1.0]);
    }
    // MuJoCo's fingers bounce off the closed limit too: 0.0003 to 0.0026 m over the same steps.
    let closed = env.finger_positions();
    assert!(closed.iter().all(|q| *q < 0.006), "{closed:?}");
}

#[test]
fn the_simulated_arm_starts_where_mujocos_does_and_reports_its_joints() {
    for kind in TaskKind::ALL {
        let mut env = FetchEnv::with_model(kind, PhysicsModel::Arm);
        let obs = env.reset(Some(0));
        let want = env.task().initial_gripper_pos;
        let error = FetchEnv::distance(&obs.observation[0..3], &want);
        assert!(error < 1e-4, "{}: grip site {error} m from MuJoCo's after reset", kind.name());
        let q = env.arm_joint_angles().expect("the arm has joints");
        assert!((q[3] - env.task().initial_joints.q[3]).abs() < 1e-5, "elbow starts at MuJoCo's angle");
        for _ in 0..5 {
            env.step(&[0.0, 0.0, 1.0, 1.0]);
        }
        let moved = env.arm_joint_angles().unwrap();
        assert!(moved.iter().zip(&q).any(|(a, b)| (a - b).abs() > 0.01), "lifting the gripper turns the arm's joints");
    }
    let mut env = FetchEnv::with_model(TaskKind::PickAndPlace, PhysicsModel::Arm);
    env.reset(Some(0));
    for _ in 0..3 {
        env.step(&[0.0, 0.0, 0.0, 1.0]);
    }
    assert!(env.finger_positions().iter().all(|q| (q - 0.05).abs() < 0.003), "{:?}", env.finger_positions());
    assert!(FetchEnv::new(TaskKind::Reach).arm_joint_angles().is_some(), "the default physics is the arm");
    let single = FetchEnv::with_model(TaskKind::Reach, PhysicsModel::SingleBody);
    assert!(single.arm_joint_angles().is_none(), "the single-body model has no arm");
}

/// Settles `env`'s object at `[1.1, 0.6]` for 20 steps, launches it at `(vx, vy)` m/s and steps
/// with zero actions: after each of `checkpoints` steps (in increasing order), how far it went on the
/// table (m) and how far it turned (rad).
fn launch(env: FetchEnv, v: (f32, f32), checkpoints: &[usize]) -> Vec<(f32, f32)> {
    launch_from(env, [1.1, 0.6], v, checkpoints)
}

/// [`launch`] from `start` on the table.
fn launch_from(mut env: FetchEnv, start: [f32; 2], (vx, vy): (f32, f32), checkpoints: &[usize]) -> Vec<(f32, f32)> {
    env.reset_to(Some(0), Some(start), None).unwrap();
    for _ in 0..20 {
        env.step(&[0.0; 4]);
    }
    let start = env.object_pos().unwrap();
    let object = env.scene.object.unwrap();
    env.scene.world.bodies[object].set_linvel(Vector::new(vx, vy, 0.0), true);
    let mut stepped = 0;
    let mut out = Vec::with_capacity(checkpoints.len());
    for &steps in checkpoints {
        for _ in stepped..steps {
            env.step(&[0.0; 4]);
        }
        stepped = steps;
        let end = env.object_pos().unwrap();
        let travelled = ((end[0] - start[0]).powi(2) + (end[1] - start[1]).powi(2)).sqrt();
        out.push((travelled, env.scene.world.bodies[object].rotation().to_axis_angle().1));
    }
    out
}

/// MuJoCo's FetchSlide-v4 puck rests on one point of its rim (one contact point per convex pair)
/// and, once friction has slowed it, rocks on that point and creeps on where Coulomb's law would have
/// stopped it. One launch of it is chaotic: a micrometre changes where it ends by centimetres. So
/// the two simulators are held to the means of an ensemble, `tools/mujoco_traces/object_slide.py
/// --ensemble`: 45 launches from (1.6, 0.75) at 0.3-0.7 m/s in nine directions, in MuJoCo 3.3.7 on
/// average 0.1861 m slid after 1 s and a creep of 22.2 mm over the next second. At MuJoCo's 2 ms
/// step (slide's default on the arm) and at the arm's 4 ms.
#[test]
fn launched_pucks_creep_on_as_mujocos_after_friction_stops_them() {
    let (mujoco_1s, mujoco_creep) = (0.1861f32, 0.0222f32);
    for substeps in [20, 10] {
        let physics =
            FetchPhysics { contacts: ContactSolve::WithWeld, ..FetchPhysics::arm() }.with_substeps(substeps).unwrap();
        let mut sums = (0.0f32, 0.0f32);
        let mut n = 0.0f32;
        for speed in [0.3f32, 0.4, 0.5, 0.6, 0.7] {
            for k in 0..9 {
                let a = (-110.0f32 + 27.5 * k as f32).to_radians();
                let env = FetchEnv::with_physics(FetchTask::new(TaskKind::Slide), physics.clone());
                let path = launch_from(env, [1.6, 0.75], (speed * a.cos(), speed * a.sin()), &[25, 50]);
                sums.0 += path[0].0;
                sums.1 += path[1].0 - path[0].0;
                n += 1.0;
            }
        }
        let (after_1s, creep) = (sums.0 / n, sums.1 / n);
        eprintln!("{substeps} substeps: {after_1s:.4} m after 1 s on average, a creep of {creep:.4} m from 1 s to 2 s");
        assert!(
            (after_1s - mujoco_1s).abs() < 0.005,
            "{substeps} substeps: {after_1s:.4} m after 1 s on average, MuJoCo {mujoco_1s} m"
        );
        assert!(
            (creep - mujoco_creep).abs() < 0.006,
            "{substeps} substeps: a creep of {creep:.4} m on average from 1 s to 2 s, MuJoCo {mujoco_creep} m"
        );
    }
}

#[test]
fn a_launched_block_slides_as_mujocos_when_contacts_are_solved_with_the_weld() {
    // MuJoCo's FetchPush-v4 block launched at 1 m/s (`tools/mujoco_traces/object_slide.py --env
    // FetchPush-v4`): 0.045 m along an axis, 0.071 m along a diagonal, where its pyramidal cone is
    // weaker; it stays upright. With rapier's contacts the block tips over its front edge.
    use std::f32::consts::FRAC_1_SQRT_2;
    let physics = FetchPhysics { contacts: ContactSolve::WithWeld, ..FetchPhysics::arm() };
    for (v, mujoco) in [((1.0f32, 0.0f32), 0.045f32), ((FRAC_1_SQRT_2, FRAC_1_SQRT_2), 0.071)] {
        let env = FetchEnv::with_physics(FetchTask::new(TaskKind::Push), physics.clone());
        let (travelled, tilt) = launch(env, v, &[25])[0];
        assert!((travelled - mujoco).abs() < 0.1 * mujoco, "v = {v:?}: {travelled:.4} m, MuJoCo {mujoco} m");
        assert!(tilt < 0.05, "v = {v:?}: the block turned {tilt:.3} rad");
    }
}

/// With rapier's contacts the slide table's friction is Coulomb's: a puck launched at speed `v` stops
/// after `v² / (2 mu g)`, in every direction. MuJoCo's FetchSlide-v4 does the same with its
/// multi-point convex collision (`mjENBL_MULTICCD`) along the axes, but not with its default
/// single-point one, and its pyramidal friction cone (which the contacts solved with the weld share)
/// is weaker along diagonals (`tools/mujoco_traces/object_slide.py`, docs/physics.md).
#[test]
fn a_launched_puck_stops_where_coulomb_friction_says() {
    let rapier = |model| FetchPhysics::of_model_with(model, ContactSolve::Rapier).unwrap();
    for physics in [rapier(PhysicsModel::Arm), rapier(PhysicsModel::SingleBody)] {
        let model = physics.model();
        for (vx, vy) in [(0.5f32, 0.0f32), (0.0, 1.0), (0.7, 0.7)] {
            let env = FetchEnv::with_physics(FetchTask::new(TaskKind::Slide), physics.clone());
            let mu = env.task().table_friction.max(env.task().object_friction);
            let (travelled, _) = launch(env, (vx, vy), &[50])[0];
            let coulomb = (vx * vx + vy * vy) / (2.0 * mu * -GRAVITY);
            assert!(
                (travelled - coulomb).abs() < 0.01 * coulomb.max(0.2),
                "{model:?} v = ({vx}, {vy}): travelled {travelled:.4} m, Coulomb {coulomb:.4} m"
            );
        }
    }
}
