//! How a Fetch scene is simulated ([`FetchPhysics`]): the simulated arm or the single-body gripper
//! model ([`PhysicsModel`]) with its fitted terms, the steps per action, the contacts' solve.

use super::{GRAVITY, SHOULDER_LIFT_RADIUS, SHOULDER_LIFT_Z, SHOULDER_PAN_XY};
use crate::fetch_robot::SoftConstraint;
use crate::{ContactSolve, Named, TaskKind};
use rapier3d::prelude::Vector;
use std::str::FromStr;

/// What moves the gripper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PhysicsModel {
    /// The whole arm, simulated as a multibody behind MuJoCo's mocap weld ([`crate::fetch_robot`]).
    Arm,
    /// An approximation: the gripper alone, a rotation-locked body on a spring-damper weld with the
    /// arm's drift, recoil and reach as terms fitted to MuJoCo's free-space traces. Faster, and only as
    /// good as the fit inside the region those traces cover.
    SingleBody,
}

impl Named for PhysicsModel {
    const WHAT: &'static str = "physics model";
    const VALUES: &'static [Self] = &[PhysicsModel::Arm, PhysicsModel::SingleBody];

    fn name(self) -> &'static str {
        match self {
            PhysicsModel::Arm => "arm",
            PhysicsModel::SingleBody => "single-body",
        }
    }

    /// `gripper`, the single-body model's name in run folders written before 2026-12-24.
    const ALIASES: &'static [(&'static str, Self)] = &[("gripper", PhysicsModel::SingleBody)];
}

impl FromStr for PhysicsModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::from_name(s)
    }
}

/// The most rapier steps per action [`FetchPhysics::with_substeps`] takes: steps of 0.2 ms, ten times
/// finer than MuJoCo's.
pub const MAX_SUBSTEPS: usize = 200;

/// The parameters of one model of what moves the gripper ([`PhysicsModel`]).
#[derive(Debug, Clone, PartialEq)]
pub enum ModelParameters {
    /// The simulated arm: MuJoCo's softness of its weld and joint limits, nothing fitted.
    Arm(ArmParameters),
    /// The single-body approximation: the arm's effects as terms fitted to MuJoCo's traces.
    SingleBody(SingleBodyFit),
}

/// The simulated arm's parameters ([`PhysicsModel::Arm`]), MuJoCo's.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmParameters {
    /// The mocap weld's MuJoCo softness.
    pub weld: SoftConstraint,
    /// The arm joint limits' MuJoCo softness.
    pub joint_limits: SoftConstraint,
}

/// The single-body approximation's fitted terms ([`PhysicsModel::SingleBody`]), fitted to MuJoCo's
/// free-space traces by `tools/mujoco_traces/fit_weld.py`.
#[derive(Debug, Clone, PartialEq)]
pub struct SingleBodyFit {
    /// Weld stiffness `k` (1/s²): acceleration per metre of gripper-to-mocap error.
    pub weld_stiffness: f32,
    /// Weld damping `c` (1/s): acceleration per m/s of gripper velocity.
    pub weld_damping: f32,
    /// Mass the weld moves (kg): the gripper link plus what the arm adds in contact. Large, because the
    /// weld in MuJoCo drags the whole arm and the block barely slows it.
    pub gripper_mass: f32,
    /// The arm's drift under a mocap reset onto the gripper every step (gravity on the stretched or folded
    /// arm, which the simulated gripper does not feel): drift velocity (m/s) = `drift_weights` times
    /// `[dx, dy, dz, dx², dz²]`, `d` the gripper's offset from its reset position, plus the recoil.
    pub drift_weights: [[f32; 5]; 3],
    /// The arm's memory of its own motion, the recoil velocity added to the drift: MuJoCo's arm lags a
    /// fast move and then creeps back for up to a second, more slowly when stretched, which a drift
    /// that depends on the pose alone cannot show. Each substep of length `h`,
    /// `recoil <- lam recoil - (1 - lam) tau (recoil_gain v)` with `lam = exp(-h / tau)`.
    pub recoil_gain: [[f32; 3]; 3],
    /// Per axis, `ln tau` of the recoil's time constant `tau` (s) at the reset pose.
    pub recoil_log_time: [f32; 3],
    /// Change of `ln tau` per metre of the gripper's x offset from its reset pose.
    pub recoil_log_time_per_dx: [f32; 3],
    /// The arm's reach (m). Toward the elbow's full stretch MuJoCo's gripper slows, tilts in the soft
    /// weld and springs back when the command stops. Here the distance `dist` of the point
    /// `reach_offset` (outward from the shoulder-pan axis, up) from the grip site to the circle the
    /// shoulder-lift joint draws around that axis ([`SHOULDER_PAN_XY`], [`SHOULDER_LIFT_RADIUS`],
    /// [`SHOULDER_LIFT_Z`]) is limited: beyond `reach` the drift pulls the gripper back at
    /// `reach_pull` times the excess, and at `reach_hard` it stops. The point and the distances are
    /// fitted rather than the wrist and the arm's length, because the weld's tilt moves them.
    pub reach: f32,
    /// See [`SingleBodyFit::reach`]: the limited point's offset from the grip site, [outward, up] (m).
    pub reach_offset: [f32; 2],
    /// See [`SingleBodyFit::reach`]: pull-back rate (1/s) per metre beyond `reach`.
    pub reach_pull: f32,
    /// See [`SingleBodyFit::reach`]: where the gripper stops (m).
    pub reach_hard: f32,
}

/// Physics settings of the Fetch scenes. The defaults are the ones the MuJoCo cross-check was run with.
#[derive(Debug, Clone, PartialEq)]
pub struct FetchPhysics {
    /// What moves the gripper, with that model's own parameters.
    pub parameters: ModelParameters,
    /// rapier steps per action (each of `CONTROL_DT / substeps` seconds).
    pub substeps: usize,
    /// rapier's solver iterations per step (its internal substeps).
    pub solver_iterations: usize,
    /// Gauss-Seidel passes of each solver iteration.
    pub pgs_iterations: usize,
    /// Softness of contacts with fixed bodies, the table above all: rapier's contact spring, natural
    /// frequency (Hz) and damping ratio. MuJoCo's contacts are soft (solref 0.02 s); on rapier's stiff
    /// default (60 Hz) a block pushed along the table pivots on its front edge and tips or turns where
    /// MuJoCo's slides (push expert 0.755 over 200 episodes; 0.935 at 8 Hz, measured). With the
    /// simulated arm only the object touches fixed bodies: the robot's own contacts are
    /// [`FetchPhysics::robot_contact_hz`]'s.
    pub table_contact_hz: f32,
    /// See [`FetchPhysics::table_contact_hz`].
    pub table_contact_damping: f32,
    /// How deep a body resting on such a soft table sinks into it (m, measured: 3.6 mm at 8 Hz, about
    /// g / (2 pi f)^2). The table is raised by this much, so that a block at rest sits where MuJoCo's
    /// does (checked by the free-space traces' final block positions).
    pub table_sink: f32,
    /// Softness of contacts between moving bodies (rapier's `contact_softness`): natural frequency (Hz)
    /// and damping ratio. With the single-body model that is the fingers on the block, at rapier's
    /// default: softening it lets grasps slip (pick-and-place expert 0.46 at 8 Hz). With the simulated
    /// arm it is the robot's contacts with the table and the object, as in MuJoCo, where the robot's
    /// geoms carry their own stiffer `solref` (0.01 s, `fetch/shared.xml`) and the table and object the
    /// default 0.02 s. The robot touches a kinematic copy of the table for this, which rapier counts as
    /// moving. The arm's contacts with its own fixed body (base, torso, head) stay contacts with a fixed
    /// body, at [`FetchPhysics::table_contact_hz`]: a kinematic root breaks rapier's multibody (the
    /// free-space traces end 54 mm from MuJoCo's, measured).
    pub robot_contact_hz: f32,
    /// See [`FetchPhysics::robot_contact_hz`].
    pub robot_contact_damping: f32,
    /// How the contacts are solved: with the arm's weld, MuJoCo's way (the arm's default;
    /// `docs/physics.md`, "How a step is solved"), or by rapier (the single-body model's
    /// only one). With the former the contact softness above and `table_sink` do not apply: the
    /// contacts are MuJoCo's.
    pub contacts: ContactSolve,
    /// rapier's continuous collision detection, which stops a body that would pass a fixed collider
    /// within one step at the first impact. MuJoCo has none, no replay of the arm changes without it,
    /// and it recomputes every fast hull's bounding box each step (`docs/physics.md`, "Why
    /// the defaults").
    pub continuous_collision: bool,
}

impl Default for FetchPhysics {
    /// The simulated arm ([`FetchPhysics::arm`]).
    fn default() -> Self {
        FetchPhysics::arm()
    }
}

impl FetchPhysics {
    /// What moves the gripper.
    pub fn model(&self) -> PhysicsModel {
        match self.parameters {
            ModelParameters::Arm(_) => PhysicsModel::Arm,
            ModelParameters::SingleBody(_) => PhysicsModel::SingleBody,
        }
    }

    /// The physics of `model`: [`FetchPhysics::arm`] or [`FetchPhysics::single_body`].
    pub fn of_model(model: PhysicsModel) -> Self {
        match model {
            PhysicsModel::Arm => FetchPhysics::arm(),
            PhysicsModel::SingleBody => FetchPhysics::single_body(),
        }
    }

    /// The physics of `model` with its contacts solved by `contacts`; [`ContactSolve::WithWeld`] needs
    /// the arm (the single-body model has no weld to solve them with).
    pub fn of_model_with(model: PhysicsModel, contacts: ContactSolve) -> Result<Self, String> {
        if contacts != ContactSolve::Rapier && model != PhysicsModel::Arm {
            return Err(format!("contacts {} apply to the arm physics only, not {}", contacts.name(), model.name()));
        }
        Ok(FetchPhysics { contacts, ..FetchPhysics::of_model(model) })
    }

    /// Whether the contacts are solved with the arm's weld ([`ContactSolve::WithWeld`] on the arm): the
    /// robot then integrates the arm itself and steps the object here, rapier's detection finds the
    /// contact candidates once per action, and its solver has nothing to do.
    pub fn contacts_with_weld(&self) -> bool {
        self.model() == PhysicsModel::Arm && self.contacts == ContactSolve::WithWeld
    }

    /// These physics with `substeps` rapier steps per action, each of `CONTROL_DT / substeps`; refused
    /// outside `1..=MAX_SUBSTEPS`, with a message that follows the setting's name.
    pub fn with_substeps(self, substeps: usize) -> Result<Self, String> {
        if !(1..=MAX_SUBSTEPS).contains(&substeps) {
            return Err(format!("must be between 1 and {MAX_SUBSTEPS} (steps of 40 ms / N), got {substeps}"));
        }
        Ok(FetchPhysics { substeps, ..self })
    }

    /// The rapier steps per action a `kind` task takes on `model` unless told otherwise: the model's,
    /// except slide on the arm, which takes MuJoCo's 20 of 2 ms. Slide's puck carries any error of the
    /// strike across the table, and at 4 ms the arm brings the gripper into the strike slightly faster
    /// than MuJoCo's does (docs/results.md, "Slide at MuJoCo's 2 ms step, three seeds").
    pub fn default_substeps(kind: TaskKind, model: PhysicsModel) -> usize {
        if kind == TaskKind::Slide && model == PhysicsModel::Arm { 20 } else { FetchPhysics::of_model(model).substeps }
    }

    /// These physics with the steps per action a `kind` task takes unless told otherwise
    /// ([`FetchPhysics::default_substeps`]).
    pub fn for_task(self, kind: TaskKind) -> Self {
        FetchPhysics { substeps: FetchPhysics::default_substeps(kind, self.model()), ..self }
    }

    /// The simulated arm ([`PhysicsModel::Arm`]): steps of 4 ms; before each, MuJoCo's weld, joint
    /// limits and contacts are solved in one joint-space problem ([`Robot::apply_constraints`](crate::fetch_robot::Robot::apply_constraints),
    /// [`ContactSolve::WithWeld`]). With [`ContactSolve::Rapier`] rapier's solver takes the contacts
    /// instead (one solver iteration, 4 Gauss-Seidel passes, the contact softness below). 2 ms steps
    /// (MuJoCo's) are closer still and half as fast (`docs/physics.md`).
    pub fn arm() -> Self {
        FetchPhysics {
            parameters: ModelParameters::Arm(ArmParameters {
                weld: SoftConstraint::MUJOCO_DEFAULT,
                joint_limits: SoftConstraint::MUJOCO_DEFAULT,
            }),
            substeps: 10,
            solver_iterations: 1,
            pgs_iterations: 4,
            // The object on the table: critically damped, as MuJoCo's `solref` (0.02, 1); the frequency
            // is tuned (docs/physics.md, "The single-body model").
            table_contact_hz: 16.0,
            table_contact_damping: 1.0,
            table_sink: -GRAVITY / (2.0 * std::f32::consts::PI * 16.0).powi(2),
            // The robot's contacts stiffer than the object's, as in MuJoCo. At the object's softness the
            // weld presses the fingers through the table; at rapier's default for moving bodies (30 Hz)
            // `arm_press_table` ends 12.7 mm from MuJoCo's, at 60 Hz (its default for fixed ones) 8.8 mm.
            robot_contact_hz: 60.0,
            robot_contact_damping: 10.0,
            contacts: ContactSolve::WithWeld,
            continuous_collision: false,
        }
    }

    /// The single-body approximation ([`PhysicsModel::SingleBody`]), as fitted.
    pub fn single_body() -> Self {
        FetchPhysics {
            parameters: ModelParameters::SingleBody(SingleBodyFit {
                weld_stiffness: 2811.1,
                weld_damping: 97.13,
                gripper_mass: 200.0,
                drift_weights: [
                    [0.018887, 0.003503, 0.019954, 0.796283, -0.256316],
                    [-0.005411, -0.005119, -0.000961, 0.019933, 0.007531],
                    [-0.012811, -0.001503, 0.018031, -0.283586, -0.189505],
                ],
                recoil_gain: [
                    [1.264599, -0.022086, 0.277994],
                    [-0.188985, 1.845814, -0.99773],
                    [-0.229087, 0.008971, 0.513685],
                ],
                recoil_log_time: [-2.623986, -6.224131, -3.259479],
                recoil_log_time_per_dx: [8.821381, 11.224245, -14.226546],
                reach: 0.4493,
                reach_offset: [-0.24209, 0.23468],
                reach_pull: 3.043,
                reach_hard: 0.64608,
            }),
            substeps: 4,
            solver_iterations: 4,
            pgs_iterations: 1,
            table_contact_hz: 8.0,
            table_contact_damping: 5.0,
            table_sink: 0.0036,
            robot_contact_hz: 30.0,
            robot_contact_damping: 10.0,
            contacts: ContactSolve::Rapier,
            continuous_collision: true,
        }
    }
}

impl SingleBodyFit {
    /// The arm's gravity drift (m/s) with the grip site at offset `d` from its reset position.
    pub(super) fn pose_drift(&self, d: Vector) -> Vector {
        let features = [d.x, d.y, d.z, d.x * d.x, d.z * d.z];
        let row = |weights: &[f32; 5]| weights.iter().zip(&features).map(|(w, f)| w * f).sum::<f32>();
        Vector::new(row(&self.drift_weights[0]), row(&self.drift_weights[1]), row(&self.drift_weights[2]))
    }

    /// The distance that [`SingleBodyFit::reach`] limits, with the grip site at `grip`, and the
    /// direction in which it grows (zero on the shoulder's axis or circle, where it has none).
    pub(super) fn reach_distance(&self, grip: Vector) -> (f32, Vector) {
        let radial = Vector::new(grip.x - SHOULDER_PAN_XY[0], grip.y - SHOULDER_PAN_XY[1], 0.0);
        let rho = radial.length();
        let out_radial = rho + self.reach_offset[0] - SHOULDER_LIFT_RADIUS;
        let out_up = grip.z + self.reach_offset[1] - SHOULDER_LIFT_Z;
        let dist = (out_radial * out_radial + out_up * out_up).sqrt();
        if dist > 0.0 && rho > 0.0 {
            (dist, radial * (out_radial / (rho * dist)) + Vector::Z * (out_up / dist))
        } else {
            (dist, Vector::ZERO)
        }
    }

    /// The recoil after a substep of `h` seconds at gripper velocity `v`, `dx` the grip site's x offset
    /// from its reset position ([`SingleBodyFit::recoil_gain`]).
    pub(super) fn next_recoil(&self, recoil: Vector, v: Vector, dx: f32, h: f32) -> Vector {
        let g = &self.recoil_gain;
        let pull = [0, 1, 2].map(|i| g[i][0] * v.x + g[i][1] * v.y + g[i][2] * v.z);
        let [rx, ry, rz] = [0, 1, 2].map(|i| {
            let tau = (self.recoil_log_time[i] + self.recoil_log_time_per_dx[i] * dx).exp();
            let lam = (-h / tau).exp();
            lam * recoil[i] - (1.0 - lam) * tau * pull[i]
        });
        Vector::new(rx, ry, rz)
    }
}
