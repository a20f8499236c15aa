//! Gymnasium's `HalfCheetah-v5`: a planar runner of seven capsule bodies, simulated as MuJoCo simulates
//! it and cross-checked against MuJoCo (`tests/cheetah_crosscheck.rs`, traces in `tests/data/mujoco`).
//!
//! **The model** is `robots::HALF_CHEETAH_URDF` (`model.rs`): bodies, capsules, masses and inertias, joint
//! origins, ranges, damping and gears; the joint fields URDF lacks (stiffness, armature) are in
//! [`JOINT_PASSIVE`], and `half_cheetah.xml`'s contact and limit softness and friction are
//! [`CONTACT_SOFTNESS`], [`LIMIT_SOFTNESS`] and [`FRICTION`].
//!
//! **The dynamics** (`planar.rs`) are the model's in reduced coordinates, MuJoCo's `qpos` and `qvel`
//! (rootx, rootz, rooty, then the six leg joints), in the plane the model moves in: the joint-space
//! inertia with MuJoCo's armature, the bias force, the springs to 0, the joint damping and the motors.
//!
//! **The step** (`step.rs`) is `mj_step`'s with the Euler integrator, `frame_skip` steps of `timestep`
//! per action (5 of 0.01 s): the joint limits and the floor contacts are MuJoCo's soft constraints
//! (`solref`, `solimp`, regularised by the model's own `body_invweight0` and `dof_invweight0`), the
//! contacts MuJoCo's capsule-plane points with a pyramidal friction cone, all solved together by the
//! same primal Newton solve as the Fetch arm's contacts (`sim::constraint`); the damping is implicit,
//! as in MuJoCo's Euler step.
//!
//! **The task** is Gymnasium's: action in `[-1, 1]^6`, torque = action × gear; observation = `qpos[1..]`
//! (8) then `qvel` (9); reward = forward velocity of the torso (x displacement over the control period)
//! − 0.1 Σ a²; truncation after 1000 steps; termination only when the physics blows up
//! ([`Info::unstable`]). The control cost uses the clipped action (Gymnasium's uses the action as given;
//! both clip the torque).

mod model;
mod planar;
mod step;

use crate::env::{Env, Info, Step};
use crate::solids::{Solid, SolidKind};
pub use model::{BodyModel, Capsule, CheetahModel, JOINT_NAMES, JOINT_PASSIVE, cheetah_from_urdf, cheetah_model};
use planar::PlanarModel;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rapier3d::prelude::{Pose, Rotation, SharedShape, Vector};
use std::sync::OnceLock;
pub use step::{CONTACT_SOFTNESS, FRICTION, LIMIT_SOFTNESS};
use step::{InverseWeights, Physics};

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

/// Settings of the task and of its stepping. The defaults are Gymnasium's `HalfCheetah-v5`.
#[derive(Debug, Clone, PartialEq)]
pub struct CheetahConfig {
    /// MuJoCo time steps per action (Gymnasium `frame_skip`, 5).
    pub frame_skip: usize,
    /// Length of one MuJoCo time step (s), the model's `<option timestep>`, 0.01; an action lasts
    /// `frame_skip × timestep` = 0.05 s.
    pub timestep: f32,
    /// Weight of the forward-velocity reward (1.0).
    pub forward_reward_weight: f32,
    /// Weight of the control cost `Σ a²` (0.1).
    pub ctrl_cost_weight: f32,
    /// Half-width of the uniform noise added to `qpos` at reset, and scale of the standard normal noise
    /// added to `qvel` (0.1).
    pub reset_noise_scale: f32,
    /// Steps after which an episode is truncated (1000).
    pub max_episode_steps: usize,
}

impl Default for CheetahConfig {
    fn default() -> Self {
        CheetahConfig {
            frame_skip: 5,
            timestep: 0.01,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 0.1,
            reset_noise_scale: 0.1,
            max_episode_steps: 1000,
        }
    }
}

impl CheetahConfig {
    /// Seconds of simulated time per action (Gymnasium's `dt`, 0.05 s by default).
    pub fn control_dt(&self) -> f32 {
        self.frame_skip as f32 * self.timestep
    }
}

/// The embedded model in the plane and its inverse weights, computed once per process.
fn planar_model() -> &'static (PlanarModel, InverseWeights) {
    static MODEL: OnceLock<(PlanarModel, InverseWeights)> = OnceLock::new();
    // The embedded model is checked by tests; failing here is a build defect, not user input.
    MODEL.get_or_init(|| {
        let model = PlanarModel::new(cheetah_model()).expect("embedded half_cheetah.urdf is planar");
        let weights = InverseWeights::of(&model);
        (model, weights)
    })
}

/// Gymnasium's `HalfCheetah-v5`.
#[derive(Debug, Clone)]
pub struct HalfCheetahEnv {
    config: CheetahConfig,
    physics: Physics,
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
        assert!(config.frame_skip > 0, "frame_skip must be positive");
        assert!(config.timestep > 0.0 && config.timestep.is_finite(), "the timestep must be positive");
        let physics = Physics::new(&planar_model().0, [0.0; NQ], [0.0; NV]);
        let mut env = HalfCheetahEnv { config, physics, rng: Xoshiro256PlusPlus::seed_from_u64(0), elapsed_steps: 0 };
        env.reset(Some(0));
        env
    }

    /// The scene's solids at the current state: the capsules of the torso and the legs, in the model's
    /// order, and the floor (a half-space).
    pub fn solids(&self) -> Vec<Solid> {
        let mut solids = Vec::new();
        for (b, (origin, rotation)) in cheetah_model().bodies.iter().zip(self.body_frames()) {
            for c in &b.capsules {
                let local = Pose::from_parts(Vector::from_array(c.offset), model::quat(c.rotation));
                solids.push(Solid {
                    id: solids.len() as u32,
                    shape: SharedShape::capsule_z(c.half_length, c.radius),
                    pose: Pose::from_parts(origin, rotation) * local,
                    kind: SolidKind::Robot,
                });
            }
        }
        let id = solids.len() as u32;
        solids.push(Solid {
            id,
            shape: SharedShape::halfspace(Vector::Z),
            pose: Pose::IDENTITY,
            kind: SolidKind::Floor,
        });
        solids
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
        self.set_state(&qpos, &qvel);
        self.elapsed_steps = 0;
        self.observe()
    }

    /// Puts the half-cheetah at MuJoCo's `qpos` and `qvel` ([`HalfCheetahEnv::state`]'s order), as
    /// Gymnasium's `MujocoEnv.set_state`; the episode's step count is kept.
    pub fn set_state(&mut self, qpos: &[f32; NQ], qvel: &[f32; NV]) {
        self.physics = Physics::new(&planar_model().0, qpos.map(f64::from), qvel.map(f64::from));
    }

    /// MuJoCo's `qpos` and `qvel`: rootx, rootz, rooty, bthigh, bshin, bfoot, fthigh, fshin, ffoot.
    pub fn state(&self) -> ([f32; NQ], [f32; NV]) {
        (self.physics.q.map(|x| x as f32), self.physics.v.map(|x| x as f32))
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
        self.physics.q[0] as f32
    }

    /// World poses of the seven bodies (torso, bthigh, bshin, bfoot, fthigh, fshin, ffoot), as translation
    /// and quaternion `(w, x, y, z)` of each body frame: what a viewer draws, with
    /// [`CheetahModel::bodies`]' capsules.
    pub fn body_poses(&self) -> Vec<([f32; 3], [f32; 4])> {
        self.body_frames().map(|(p, q)| (p.to_array(), [q.w, q.x, q.y, q.z])).collect()
    }

    /// Each body frame's world position and rotation (a turn about y).
    fn body_frames(&self) -> impl Iterator<Item = (Vector, Rotation)> + '_ {
        self.physics.states.iter().map(|s| {
            (Vector::new(s.origin[0] as f32, 0.0, s.origin[1] as f32), Rotation::from_rotation_y(s.angle as f32))
        })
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
        let ctrl = a.map(f64::from);
        let x_before = self.torso_x();
        let (model, weights) = planar_model();
        let mut finite = true;
        for _ in 0..self.config.frame_skip {
            finite = finite && self.physics.step(model, weights, &ctrl, self.config.timestep as f64);
        }
        self.elapsed_steps += 1;
        let (qpos, qvel) = self.state();
        let unstable = !finite || Self::is_unstable(&qpos, &qvel);
        let x_velocity = (qpos[0] - x_before) / self.config.control_dt();
        let ctrl_cost = self.config.ctrl_cost_weight * a.iter().map(|v| v * v).sum::<f32>();
        let reward = self.config.forward_reward_weight * x_velocity - ctrl_cost;
        let mut observation = Vec::with_capacity(OBS_DIM);
        observation.extend_from_slice(&qpos[1..]);
        observation.extend_from_slice(&qvel);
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
    use super::model::quat;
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

#[cfg(test)]
mod mujoco_step_tests {
    use super::*;

    /// MuJoCo 3.3.7's `body_invweight0` and `dof_invweight0` of `HalfCheetah-v5` (read off the compiled
    /// model; `tools/mujoco_traces/cheetah_steps.py` prints them).
    const MUJOCO_BODY_INVWEIGHT0: [[f64; 2]; 7] = [
        [0.0641575195, 0.138782354],
        [0.0969110156, 1.009907631],
        [0.1272092253, 1.472577362],
        [0.2437492835, 3.7721405817],
        [0.0814837948, 1.0918034788],
        [0.1319968179, 1.8871844609],
        [0.2661441029, 4.1971599273],
    ];
    const MUJOCO_DOF_INVWEIGHT0: [f64; NV] = [
        0.1067357282,
        0.0845922916,
        0.416347062,
        2.7297886449,
        5.8932489842,
        8.8948770041,
        3.0813926055,
        6.8827959623,
        9.4681349628,
    ];

    #[test]
    fn the_inverse_weights_are_mujocos() {
        let (_, w) = planar_model();
        for (ours, theirs) in w.body.iter().zip(MUJOCO_BODY_INVWEIGHT0) {
            for k in 0..2 {
                assert!((ours[k] - theirs[k]).abs() < 1e-6 * theirs[k], "{ours:?} against {theirs:?}");
            }
        }
        for (ours, theirs) in w.dof.iter().zip(MUJOCO_DOF_INVWEIGHT0) {
            assert!((ours - theirs).abs() < 1e-6 * theirs, "{ours} against {theirs}");
        }
    }

    #[test]
    fn one_time_step_with_two_contacts_is_mujocos() {
        let mut env = HalfCheetahEnv::with_config(CheetahConfig { frame_skip: 1, ..Default::default() });
        env.set_state(
            &[0.0, -0.1, 0.1, 0.2, -0.3, 0.2, 0.1, -0.2, 0.3],
            &[1.0, -0.5, 0.3, 1.0, -1.0, 0.5, 0.2, -0.4, 0.6],
        );
        env.step(&[0.5, -0.3, 0.2, -0.8, 0.9, -0.1]);
        let (q, v) = env.state();
        let mujoco_q = [
            0.0072509896,
            -0.0959768475,
            0.0897310375,
            0.2120773864,
            -0.2785110401,
            0.1911645308,
            0.1219366852,
            -0.2038151352,
            0.2954558207,
        ];
        let mujoco_v = [
            0.7250989579,
            0.4023152536,
            -1.026896254,
            1.2077386364,
            2.1488959886,
            -0.8835469158,
            2.1936685196,
            -0.3815135176,
            -0.4544179281,
        ];
        for i in 0..NV {
            assert!((q[i] as f64 - mujoco_q[i]).abs() < 1e-5, "qpos[{i}] {} against {}", q[i], mujoco_q[i]);
            assert!((v[i] as f64 - mujoco_v[i]).abs() < 1e-4, "qvel[{i}] {} against {}", v[i], mujoco_v[i]);
        }
    }
}
