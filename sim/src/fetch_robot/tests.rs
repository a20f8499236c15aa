use super::*;
use crate::constraint::Cholesky;
use rapier3d::parry::query::TrackedContact;
use rapier3d::parry::query::{ContactManifold, DefaultQueryDispatcher, PersistentQueryDispatcher};
use rapier3d::parry::shape::PackedFeatureId;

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
fn a_gap_along_an_axis_bounds_the_distance_where_parrys_test_sees_an_overlap() {
    // A finger box and the slide's puck from a slide episode: 2.7 mm apart (sampled), where
    // parry's GJK reports the two overlapping by 0.9 mm.
    let finger = Cuboid::new(Vector::new(0.0385, 0.007, 0.0135));
    let puck = Cylinder::new(0.02, 0.025);
    let pos12 = Pose::from_parts(
        Vector::new(0.050832763, 0.021443319, 0.03462263),
        Rotation::from_xyzw(0.5433677, -0.4583044, 0.41782054, 0.5658044),
    );
    let axis = Vector::new(0.20546292, 0.62806606, 0.7505452).normalize();
    let gap = gap_along(axis, &pos12, &finger, &puck);
    assert!(gap > 0.002 && gap < 0.00273, "gap {gap}");
    // Along the axis the other way, or across it, they overlap.
    assert!(gap_along(-axis, &pos12, &finger, &puck) < 0.0);
    let mut manifolds: Vec<ContactManifold<(), ()>> = Vec::new();
    let _ = DefaultQueryDispatcher.contact_manifolds(&pos12, &finger, &puck, 0.0, &mut manifolds, &mut None);
    let deepest = manifolds.iter().flat_map(|m| m.points.iter().map(|p| p.dist)).fold(f32::INFINITY, f32::min);
    assert!(
        deepest < 0.0,
        "parry's test now finds the pair apart ({deepest}): the separating axes only save time (docs/physics.md)"
    );
}

#[test]
fn mujocos_collision_keeps_every_point_of_two_boxes_and_the_deepest_of_other_pairs() {
    let manifold = |dists: &[f32]| {
        let mut m = ContactManifold::<(), ()>::new();
        for &d in dists {
            m.points.push(TrackedContact::new(
                Vector::ZERO,
                Vector::ZERO,
                PackedFeatureId::UNKNOWN,
                PackedFeatureId::UNKNOWN,
                d,
            ));
        }
        m
    };
    let mut boxes = vec![manifold(&[0.001, -0.002, 0.0])];
    keep_mujocos_points(&mut boxes, true);
    assert_eq!(boxes[0].points.len(), 3);
    let mut convex = vec![manifold(&[0.001, -0.002]), manifold(&[-0.003, -0.001, -0.003])];
    keep_mujocos_points(&mut convex, false);
    assert!(convex[0].points.is_empty());
    assert_eq!(convex[1].points.iter().map(|p| p.dist).collect::<Vec<_>>(), [-0.003]);
}

#[test]
fn the_arms_own_kinematics_are_rapiers() {
    let model = RobotModel::fetch().expect("the embedded model loads");
    let mut world = PhysicsWorld::new();
    let state = JointState { q: [0.3, -0.4, 0.5, 1.2, -0.6, 0.9, 0.7, 0.02, 0.03], qd: [0.0; 9] };
    let options = RobotOptions { block_gripper: false, friction: 1.0, contacts: ContactSolve::WithWeld };
    let mut robot = Robot::insert(&mut world, &model, Vector::new(0.4, 0.5, 0.0), &state, options);
    // Every joint moved by a step, then rapier's forward kinematics on a copy of the multibody.
    for (c, v) in robot.multibody_mut(&mut world).generalized_velocity_mut().iter_mut().enumerate() {
        *v = 0.3 + 0.1 * c as f32;
    }
    robot.integrate_positions(0.05);
    let chain = robot.chain.as_ref().expect("the arm is integrated here");
    let mut joints = chain.joints.clone();
    let mb = joints.get_mut(robot.root_joint).expect("root joint exists").0;
    mb.forward_kinematics(&chain.bodies, false);
    for id in 0..mb.num_links() {
        let (theirs, ours) = (mb.link(id).expect("link exists").local_to_world(), chain.kinematics.poses[id]);
        assert!((theirs.translation - ours.translation).length() < 1e-6, "link {id}: {theirs:?} {ours:?}");
        assert!(theirs.rotation.dot(ours.rotation).abs() > 1.0 - 1e-6, "link {id}: {theirs:?} {ours:?}");
        let (theirs, ours) = (mb.body_jacobian(id), chain.kinematics.jacobian(id));
        for c in 0..mb.ndofs() {
            let (lin, ang) = ours.column(c);
            for r in 0..6 {
                let (a, b) = (theirs[(r, c)], if r < 3 { lin[r] } else { ang[r - 3] });
                assert!((a - b).abs() <= 1e-5 * (1.0 + a.abs()), "link {id} ({r}, {c}): rapier {a}, here {b}");
            }
        }
    }
    // The world's links follow at the end of an action.
    let gripper = chain.kinematics.poses[robot.gripper_link_id];
    robot.move_world_links(&mut world);
    assert_eq!(*world.bodies[robot.gripper].position(), gripper);
}

#[test]
fn the_envelope_factor_is_the_dense_one() {
    // The dense factorisation, as it was before rows skipped their leading zeros.
    fn dense(a: &[f64], n: usize, b: &mut [f64]) {
        let mut l = a.to_vec();
        for j in 0..n {
            let mut d = l[j * n + j];
            for k in 0..j {
                d -= l[j * n + k] * l[j * n + k];
            }
            let d = d.sqrt();
            l[j * n + j] = d;
            for i in j + 1..n {
                let mut s = l[i * n + j];
                for k in 0..j {
                    s -= l[i * n + k] * l[j * n + k];
                }
                l[i * n + j] = s / d;
            }
        }
        for i in 0..n {
            let mut s = b[i];
            for k in 0..i {
                s -= l[i * n + k] * b[k];
            }
            b[i] = s / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for k in i + 1..n {
                s -= l[k * n + i] * b[k];
            }
            b[i] = s / l[i * n + i];
        }
    }
    // A 9 + 6 block-diagonal matrix (arm and object apart), then one contact joining them.
    let n = 15;
    let entry = |i: usize, j: usize| ((i * 7 + j * 3) % 11) as f64 * 0.1 - 0.5;
    let mut a = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            let same_block = (i < 9) == (j < 9);
            a[i * n + j] = if i == j {
                20.0
            } else if same_block {
                entry(i.max(j), i.min(j))
            } else {
                0.0
            };
        }
    }
    for joined in [false, true] {
        if joined {
            a[12 * n + 4] = 0.7;
            a[4 * n + 12] = 0.7;
        }
        let rhs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let (mut expected, mut got) = (rhs.clone(), rhs.clone());
        dense(&a, n, &mut expected);
        let c = Cholesky::new(a.clone(), n).expect("positive definite");
        c.solve(&mut got);
        assert_eq!(got, expected, "joined: {joined}");
    }
}

#[test]
fn impedance_is_mujocos() {
    let w = SoftConstraint::MUJOCO_DEFAULT;
    assert!((w.impedance(0.0) - 0.9).abs() < 1e-6 && (w.impedance(0.01) - 0.95).abs() < 1e-6);
}
