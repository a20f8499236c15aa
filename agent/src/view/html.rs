//! `agent replay --html`: one self-contained HTML file that replays a Fetch episode in 3D.
//!
//! The page (`agent/assets/replay.html`) draws the table, the gripper's palm and fingers, the arm (its
//! pose solved from the gripper's, see `arm_tracks`), the block and the goal with its own perspective projection on a 2D canvas (painter's algorithm; no WebGL, no
//! network, no library), so it opens from disk in any browser. It has play/pause, a time slider, arrow
//! keys and space, an orbiting camera (drag, wheel) and per-step readouts. A second trace (MuJoCo's, say)
//! can be overlaid translucent for side-by-side watching.

use crate::error::{Error, Result};
use crate::io::csv::{Table, write_atomic};
use serde::Serialize;
use sim::{Named, TaskKind};
use std::path::Path;

/// The page, with `/*REPLAY_DATA*/null` where the data goes.
const TEMPLATE: &str = include_str!("../../assets/replay.html");
const PLACEHOLDER: &str = "/*REPLAY_DATA*/null";

/// One rigid box moving through the episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodyTrack {
    /// Shown in the legend.
    pub name: String,
    /// Half extents along the body's own axes, metres.
    pub half_extents: [f32; 3],
    /// RGB in 0..1.
    pub color: [f32; 3],
    /// Per frame: centre (world, metres) and orientation quaternion `(w, x, y, z)`.
    pub poses: Vec<([f32; 3], [f32; 4])>,
    /// Part of the robot drawn from solved kinematics rather than observed (see `arm_tracks`);
    /// overlays leave these out, so that two traces compare by what they observe.
    pub arm: bool,
}

/// Everything the page shows. Every per-frame vector has one entry per frame (the goal's length is the
/// frame count); overlay tracks may be shorter (they hold their last pose).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayData {
    /// Page heading.
    pub title: String,
    /// The table: centre and half extents (axis-aligned), metres.
    pub table: ([f32; 3], [f32; 3]),
    /// The moving boxes of the main trace.
    pub bodies: Vec<BodyTrack>,
    /// Desired goal per frame.
    pub goal: Vec<[f32; 3]>,
    /// Achieved goal per frame (block, or grip site for reach): the distance readout is to the goal.
    pub achieved: Vec<[f32; 3]>,
    /// The trace's `t` per frame: the step within the episode (0 after reset); a decrease starts a
    /// new episode.
    pub step: Vec<f32>,
    /// Simulated seconds per step (Fetch: 0.04): the playback rate at speed 1.
    pub dt: f32,
    /// Reward per frame.
    pub reward: Vec<f32>,
    /// Success flag per frame.
    pub success: Vec<bool>,
    /// Name of the main trace in the legend (e.g. "ours").
    pub label: String,
    /// A second trace drawn translucent over the first.
    pub overlay: Option<Vec<BodyTrack>>,
    /// The overlay's distance from its achieved to its desired goal per frame (empty without one).
    pub overlay_distance: Vec<f32>,
    /// Name of the overlay in the legend (e.g. "MuJoCo").
    pub overlay_label: String,
}

impl ReplayData {
    /// Adds `other`'s bodies as the translucent overlay, named `label` and drawn in [`OVERLAY_COLOR`].
    pub fn with_overlay(mut self, other: ReplayData, label: &str) -> ReplayData {
        let mut bodies = other.bodies;
        bodies.retain(|b| !b.arm);
        for b in &mut bodies {
            b.color = OVERLAY_COLOR;
        }
        self.overlay = Some(bodies);
        self.overlay_distance = other.achieved.iter().zip(&other.goal).map(|(a, g)| distance(*a, *g)).collect();
        self.overlay_label = label.to_string();
        self
    }

    /// The number of frames.
    pub fn frames(&self) -> usize {
        self.goal.len()
    }

    /// Checks that every per-frame vector has one entry per frame.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.frames();
        if n == 0 {
            return Err("the replay has no frames".into());
        }
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return Err(format!("dt must be positive, not {}", self.dt));
        }
        let lengths = [
            ("achieved", self.achieved.len()),
            ("step", self.step.len()),
            ("reward", self.reward.len()),
            ("success", self.success.len()),
        ];
        for (name, len) in lengths {
            if len != n {
                return Err(format!("{name} has {len} frames, the goal {n}"));
            }
        }
        for b in &self.bodies {
            if b.poses.len() != n {
                return Err(format!("body '{}' has {} frames, the goal {n}", b.name, b.poses.len()));
            }
        }
        for b in self.overlay.iter().flatten() {
            if b.poses.is_empty() {
                return Err(format!("overlay body '{}' has no frames", b.name));
            }
        }
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        let bad = self
            .bodies
            .iter()
            .chain(self.overlay.iter().flatten())
            .find(|b| !b.poses.iter().all(|(p, q)| finite(p) && finite(q)) || !finite(&b.half_extents));
        if let Some(b) = bad {
            return Err(format!("body '{}' has a non-finite pose", b.name));
        }
        Ok(())
    }
}

/// The page for `data`, as text.
pub fn replay_html(data: &ReplayData) -> Result<String, String> {
    data.validate()?;
    let json = serde_json::to_string(data).map_err(|e| e.to_string())?;
    // Inside <script>, "</" could close the element: JSON allows "<\/" for it.
    let json = json.replace("</", "<\\/");
    Ok(TEMPLATE.replacen(PLACEHOLDER, &json, 1))
}

/// Writes the replay page for `data` to `out` (atomically).
pub fn write_replay_html(data: &ReplayData, out: &Path) -> Result<()> {
    let html = replay_html(data).map_err(|e| Error::file(out, None, e))?;
    write_atomic(out, html.as_bytes())
}

/// The gripper's and fingers' colour (RGB in 0..1).
pub const GRIPPER_COLOR: [f32; 3] = [0.33, 0.34, 0.37];
/// The block's colour.
pub const BLOCK_COLOR: [f32; 3] = [0.10, 0.16, 0.38];
/// The colour of an `--overlay` trace.
pub const OVERLAY_COLOR: [f32; 3] = [0.95, 0.55, 0.10];

fn distance(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The table of a task: centre (the simulator's, [`sim::FetchTask::table_center`]) and half extents
/// (from the MuJoCo scenes).
pub fn fetch_table(task: TaskKind) -> ([f32; 3], [f32; 3]) {
    let half_extents = match task {
        TaskKind::Slide => [0.625, 0.45, 0.2],
        _ => [0.25, 0.35, 0.2],
    };
    (sim::FetchTask::new(task).table_center, half_extents)
}

/// Gripper geometry, world frame with the gripper pointing down: the gripper link origin is this far
/// above the grip site.
const GRIP_TO_LINK: f32 = 0.02;
/// Palm: centre above the link origin, and half extents.
const PALM_ABOVE_LINK: f32 = 0.093;
const PALM_HALF: [f32; 3] = [0.04, 0.063, 0.061];
/// Fingers: y offset of each finger's centre from the link origin at zero opening, and half extents.
const FINGER_Y: f32 = 0.0159 - 0.008;
const FINGER_HALF: [f32; 3] = [0.0135, 0.007, 0.0385];
/// Half size of the block (and of the puck, drawn as a box).
const BLOCK_HALF: f32 = 0.025;

const IDENTITY: [f32; 4] = [1.0, 0.0, 0.0, 0.0];

/// Quaternion `(w, x, y, z)` of gymnasium-robotics Euler angles (`rotations.mat2euler`'s output): the
/// rotation `Rx(e0) Ry(e1) Rz(e2)`.
pub fn euler_to_quat(e: [f32; 3]) -> [f32; 4] {
    let axis = |i: usize, a: f32| {
        let mut q = [(a / 2.0).cos(), 0.0, 0.0, 0.0];
        q[1 + i] = (a / 2.0).sin();
        q
    };
    quat_mul(quat_mul(axis(0, e[0]), axis(1, e[1])), axis(2, e[2]))
}

fn quat_mul(a: [f32; 4], b: [f32; 4]) -> [f32; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// Builds the replay of a Fetch trace (`t,obs_0..,ag_0..2,dg_0..2,reward,success`, as `agent rollout`
/// and the MuJoCo recorder write). `source` names the trace in errors and in the default title.
pub fn replay_from_fetch_trace(trace: &Table, source: &Path, task: TaskKind) -> Result<ReplayData> {
    let err = |what: String| Error::file(source, None, what);
    let column = |name: &str| -> Result<Vec<f64>> {
        trace.column(name).ok_or_else(|| err(format!("not a Fetch trace: no column '{name}'")))
    };
    let object = task != TaskKind::Reach;
    let (needed, fingers) = if object { (25, (9, 10)) } else { (10, (3, 4)) };
    let obs_dim = (0..).take_while(|i| trace.column_index(&format!("obs_{i}")).is_some()).count();
    if obs_dim != needed {
        return Err(err(format!(
            "{} traces have {needed} observations (obs_0..obs_{}), this one has {obs_dim}: wrong --env?",
            task.name(),
            needed - 1
        )));
    }
    if trace.rows.is_empty() {
        return Err(err("the trace has no rows".into()));
    }
    let obs: Vec<Vec<f64>> = (0..obs_dim).map(|i| column(&format!("obs_{i}"))).collect::<Result<_>>()?;
    let triple = |prefix: &str| -> Result<Vec<[f32; 3]>> {
        let c: Vec<Vec<f64>> = (0..3).map(|i| column(&format!("{prefix}_{i}"))).collect::<Result<_>>()?;
        Ok((0..trace.rows.len()).map(|r| [c[0][r] as f32, c[1][r] as f32, c[2][r] as f32]).collect())
    };
    let achieved = triple("ag")?;
    let goal = triple("dg")?;
    let reward: Vec<f32> = column("reward")?.into_iter().map(|v| v as f32).collect();
    let success: Vec<bool> = column("success")?.into_iter().map(|v| v > 0.5).collect();
    let n = trace.rows.len();
    let step: Vec<f32> = match trace.column("t") {
        Some(t) => t.into_iter().map(|v| v as f32).collect(),
        None => (0..n).map(|i| i as f32).collect(),
    };
    let at = |i: usize, r: usize| obs[i][r] as f32;
    let track = |name: &str, half: [f32; 3], color: [f32; 3]| BodyTrack {
        name: name.into(),
        half_extents: half,
        color,
        poses: Vec::with_capacity(n),
        arm: false,
    };
    let mut palm = track("palm", PALM_HALF, GRIPPER_COLOR);
    let mut right = track("right finger", FINGER_HALF, GRIPPER_COLOR);
    let mut left = track("left finger", FINGER_HALF, GRIPPER_COLOR);
    let mut block = track(if task == TaskKind::Slide { "puck" } else { "block" }, [BLOCK_HALF; 3], BLOCK_COLOR);
    for r in 0..n {
        let link = [at(0, r), at(1, r), at(2, r) + GRIP_TO_LINK];
        let (q_r, q_l) = (at(fingers.0, r), at(fingers.1, r));
        palm.poses.push(([link[0], link[1], link[2] + PALM_ABOVE_LINK], IDENTITY));
        right.poses.push(([link[0], link[1] + FINGER_Y + q_r, link[2]], IDENTITY));
        left.poses.push(([link[0], link[1] - FINGER_Y - q_l, link[2]], IDENTITY));
        if object {
            block.poses.push(([at(3, r), at(4, r), at(5, r)], euler_to_quat([at(11, r), at(12, r), at(13, r)])));
        }
    }
    let mut bodies = vec![palm, right, left];
    if object {
        bodies.push(block);
    }
    // Traces of the simulated arm (and MuJoCo's) carry its joint angles; older ones only the gripper.
    let joint_columns: Option<Vec<Vec<f64>>> = (0..7).map(|i| trace.column(&format!("q_{i}"))).collect();
    let joint_angles =
        joint_columns.map(|q| (0..n).map(|r| std::array::from_fn(|j| q[j][r] as f32)).collect::<Vec<_>>());
    bodies.extend(arm_tracks(&palm_link_positions(&bodies[0]), joint_angles.as_deref())?);
    let name = source.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(ReplayData {
        title: format!("{} ({}): {name}", task.gym_id(), task.name()),
        table: fetch_table(task),
        bodies,
        goal,
        achieved,
        step,
        dt: sim::fetch::CONTROL_DT,
        reward,
        success,
        label: "trace".into(),
        overlay: None,
        overlay_distance: Vec::new(),
        overlay_label: String::new(),
    })
}

/// The gripper link's position per frame, from the palm track.
fn palm_link_positions(palm: &BodyTrack) -> Vec<[f32; 3]> {
    palm.poses.iter().map(|(p, _)| [p[0], p[1], p[2] - PALM_ABOVE_LINK]).collect()
}

/// The arm's links (and the robot's base, torso and head) per frame: placed by forward kinematics from
/// the trace's joint angles where it has them (`q_0..q_6`: the simulated arm's and MuJoCo's traces),
/// and otherwise (the single-body gripper model) solved for each frame from the gripper's position
/// ([`sim::display_arm::DisplayArm::solve`], warm-started from the previous frame).
fn arm_tracks(gripper_link: &[[f32; 3]], joint_angles: Option<&[[f32; 7]]>) -> Result<Vec<BodyTrack>> {
    let arm = sim::display_arm::DisplayArm::new().map_err(|e| Error(e.to_string()))?;
    let mut tracks: Vec<BodyTrack> = arm
        .arm_boxes()
        .map(|b| BodyTrack {
            name: b.link.clone(),
            half_extents: b.half_extents,
            color: b.color,
            poses: Vec::with_capacity(gripper_link.len()),
            arm: true,
        })
        .collect();
    let mut angles = sim::display_arm::RESET_ARM_ANGLES;
    for (frame, &position) in gripper_link.iter().enumerate() {
        angles = match joint_angles {
            Some(q) => q[frame],
            None => arm.solve(position, &angles),
        };
        for (track, pose) in tracks.iter_mut().zip(arm.boxes(&angles)) {
            track.poses.push(pose);
        }
    }
    Ok(tracks)
}

#[cfg(test)]
mod tests {
    use super::{BodyTrack, PLACEHOLDER, ReplayData, euler_to_quat, replay_from_fetch_trace, replay_html};
    use crate::io::csv::Table;
    use sim::TaskKind;
    use sim::rotations::{mat2euler, quat_to_mat};
    use std::path::Path;

    #[test]
    fn euler_to_quat_inverts_mat2euler() {
        let qs = [[0.9f32, 0.1, -0.3, 0.2], [0.2, 0.7, 0.1, -0.5], [1.0, 0.0, 0.0, 0.0], [0.5, -0.5, 0.5, 0.5]];
        for q in qs {
            let n = q.iter().map(|x| x * x).sum::<f32>().sqrt();
            let q = q.map(|x| x / n);
            let m = quat_to_mat(q[0], q[1], q[2], q[3]);
            let back = euler_to_quat(mat2euler(m));
            let m2 = quat_to_mat(back[0], back[1], back[2], back[3]);
            for i in 0..3 {
                for j in 0..3 {
                    assert!((m[i][j] - m2[i][j]).abs() < 1e-4, "{q:?}: {m:?} vs {m2:?}");
                }
            }
        }
    }

    fn tiny_trace() -> Table {
        let mut columns = vec!["t".to_string()];
        columns.extend((0..10).map(|i| format!("obs_{i}")));
        for c in ["ag_0", "ag_1", "ag_2", "dg_0", "dg_1", "dg_2", "reward", "success"] {
            columns.push(c.into());
        }
        let mut t = Table::new(columns);
        for r in 0..3 {
            let mut row = vec![r as f64 * 0.04, 1.3, 0.75, 0.5, 0.02, 0.03];
            row.extend([0.0; 5]);
            row.extend([1.3, 0.75, 0.5, 1.4, 0.7, 0.45, -1.0, 0.0]);
            t.rows.push(row);
        }
        t
    }

    #[test]
    fn reach_trace_builds_gripper_and_page() {
        let data = replay_from_fetch_trace(&tiny_trace(), Path::new("x.csv"), TaskKind::Reach).unwrap();
        assert_eq!(data.frames(), 3);
        // Palm, two fingers, then the robot's other links with their URDF boxes.
        assert!(data.bodies.len() > 12, "{} bodies", data.bodies.len());
        assert!(data.bodies.iter().any(|b| b.name == "elbow_flex_link"));
        let (right, left) = (data.bodies[1].poses[0].0, data.bodies[2].poses[0].0);
        assert!((right[1] - (0.75 + 0.0079 + 0.02)).abs() < 1e-6);
        assert!((left[1] - (0.75 - 0.0079 - 0.03)).abs() < 1e-6);
        assert!((data.bodies[0].poses[0].0[2] - (0.5 + 0.02 + 0.093)).abs() < 1e-6);
        let html = replay_html(&data).unwrap();
        assert!(!html.contains(PLACEHOLDER) && html.contains("\"palm\""));
        let e = replay_from_fetch_trace(&tiny_trace(), Path::new("x.csv"), TaskKind::Push).unwrap_err();
        assert!(e.0.contains("25 observations"), "{e}");
    }

    #[test]
    fn joint_angles_in_a_trace_place_the_arm() {
        let mut trace = tiny_trace();
        trace.columns.extend((0..7).map(|i| format!("q_{i}")));
        let mut q = sim::display_arm::RESET_ARM_ANGLES;
        q[0] += 0.4;
        q[3] -= 0.3;
        for row in &mut trace.rows {
            row.extend(q.iter().map(|&v| v as f64));
        }
        let data = replay_from_fetch_trace(&trace, Path::new("x.csv"), TaskKind::Reach).unwrap();
        let expected = sim::display_arm::DisplayArm::new().unwrap().boxes(&q);
        let arm: Vec<&BodyTrack> = data.bodies.iter().filter(|b| b.arm).collect();
        assert_eq!(arm.len(), expected.len());
        for (track, pose) in arm.iter().zip(&expected) {
            assert_eq!(track.poses[2], *pose, "{}", track.name);
        }
        // Without the columns the angles are solved from the gripper, which these do not match.
        let solved = replay_from_fetch_trace(&tiny_trace(), Path::new("x.csv"), TaskKind::Reach).unwrap();
        let elbow = |d: &ReplayData| d.bodies.iter().find(|b| b.name == "elbow_flex_link").unwrap().poses[2];
        assert_ne!(elbow(&solved), elbow(&data));
    }

    #[test]
    fn script_end_in_a_title_is_escaped() {
        let mut data = replay_from_fetch_trace(&tiny_trace(), Path::new("x.csv"), TaskKind::Reach).unwrap();
        data.title = "</script><b>".into();
        let html = replay_html(&data).unwrap();
        assert!(!html.contains("</script><b>"));
    }
}
