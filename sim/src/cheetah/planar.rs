//! The half-cheetah's rigid-body dynamics in its plane of motion: the kinematics, the joint-space
//! inertia `M`, the bias force and the point Jacobians of MuJoCo's `mj_kinematics`, `mj_crb` and
//! `mj_rne`, written for a chain whose every joint slides along x or z or turns about y.
//!
//! Why by hand: the model moves in the x-z plane only (its root is MuJoCo's `rootx`, `rootz`, `rooty`;
//! every leg joint turns about y), so a body's state is a point and an angle and `M` is a sum of
//! 2 x 2 translational and 1 x 1 rotational terms over at most six columns per body. rapier's multibody
//! computes the same `M` in three dimensions at every step, which cost most of its step; here the whole
//! dynamics is a few hundred multiplications. Nothing is approximated: the dynamics of a rigid body held
//! to a plane is planar (the gyroscopic torque of a spin about y lies in that plane's x and z, which the
//! joints hold).

use super::NV;
use super::model::{CheetahModel, quat};
use crate::SimError;
use rapier3d::prelude::Vector;

/// A point or a direction in the plane of motion: its world (or body) x and z.
pub(super) type Vec2 = [f64; 2];

/// Gravity (m/s²) along z, as the model's `<option gravity>`.
pub(super) const GRAVITY: f64 = -9.81;

/// `v` turned by `angle` about +y, MuJoCo's hinge axis: `x' = x cos + z sin`, `z' = -x sin + z cos`.
pub(super) fn turn(angle: f64, v: Vec2) -> Vec2 {
    let (s, c) = angle.sin_cos();
    [c * v[0] + s * v[1], -s * v[0] + c * v[1]]
}

/// The velocity of point `p` under a unit turning rate about +y through `centre`: `ŷ × (p - centre)`.
fn swing(p: Vec2, centre: Vec2) -> Vec2 {
    [p[1] - centre[1], centre[0] - p[0]]
}

/// A capsule in a body frame, in the plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PlanarCapsule {
    /// Centre.
    pub(super) centre: Vec2,
    /// Unit axis (the capsule's local z).
    pub(super) axis: Vec2,
    /// Half the cylinder part's length (MuJoCo's second `size`).
    pub(super) half_length: f64,
    pub(super) radius: f64,
}

/// One body and the hinge that turns it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct PlanarBody {
    /// The hinge's position in the parent's frame (the torso's: its world position at `qpos = 0`).
    pub(super) origin: Vec2,
    /// The hinge's DoF (the torso's is `rooty`, 2).
    pub(super) dof: usize,
    pub(super) mass: f64,
    /// Centre of mass in the body frame.
    pub(super) com: Vec2,
    /// Moment of inertia about y through the centre of mass.
    pub(super) inertia: f64,
    /// The bodies from the torso to this one, this one last: the hinges that move it.
    pub(super) chain: Vec<usize>,
    pub(super) capsules: Vec<PlanarCapsule>,
}

/// The model in the plane, with the per-DoF joint parameters MuJoCo's step reads.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct PlanarModel {
    /// Torso first, then the legs (each after its parent).
    pub(super) bodies: Vec<PlanarBody>,
    /// Per DoF: armature, damping, stiffness (a spring to 0) and the motor's gear (0 on the root).
    pub(super) armature: [f64; NV],
    pub(super) damping: [f64; NV],
    pub(super) stiffness: [f64; NV],
    pub(super) gear: [f64; NV],
    /// Per DoF: the joint's range, `None` on the root.
    pub(super) range: [Option<[f64; 2]>; NV],
}

/// A body's pose and the two motions the dynamics needs: its turning rate and the bias acceleration
/// (at zero joint accelerations) of its origin and of its centre of mass.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct BodyState {
    pub(super) origin: Vec2,
    pub(super) angle: f64,
    pub(super) com: Vec2,
    rate: f64,
    origin_bias: Vec2,
    com_bias: Vec2,
}

fn planar_error(body: &str, what: &str) -> SimError {
    SimError::Model {
        model: "half_cheetah.urdf".into(),
        reason: format!("link '{body}': {what} must lie in the x-z plane"),
    }
}

impl PlanarModel {
    /// The planar model of `model`; an error where a centre of mass, a capsule or a principal axis leaves
    /// the x-z plane.
    pub(super) fn new(model: &CheetahModel) -> Result<PlanarModel, SimError> {
        let mut bodies: Vec<PlanarBody> = Vec::with_capacity(model.bodies.len());
        let mut armature = [0.0; NV];
        let mut damping = [0.0; NV];
        let mut stiffness = [0.0; NV];
        let mut gear = [0.0; NV];
        let mut range = [None; NV];
        for (i, b) in model.bodies.iter().enumerate() {
            let in_plane = |v: [f32; 3], what: &str| {
                if v[1].abs() > 1e-6 { Err(planar_error(&b.name, what)) } else { Ok([v[0] as f64, v[2] as f64]) }
            };
            let rotation = quat(b.inertia_rotation);
            let axes = [Vector::X, Vector::Y, Vector::Z].map(|a| rotation * a);
            // One principal axis must be y, so that the inertia about y is a principal moment.
            if !axes.iter().any(|a| (a.y.abs() - 1.0).abs() < 1e-5) {
                return Err(planar_error(&b.name, "two principal axes of inertia"));
            }
            let inertia = (0..3).map(|k| b.principal_inertia[k] as f64 * (axes[k].y as f64).powi(2)).sum();
            let mut capsules = Vec::with_capacity(b.capsules.len());
            for c in &b.capsules {
                let axis = quat(c.rotation) * Vector::Z;
                capsules.push(PlanarCapsule {
                    centre: in_plane(c.offset, "every capsule")?,
                    axis: in_plane(axis.to_array(), "every capsule's axis")?,
                    half_length: c.half_length as f64,
                    radius: c.radius as f64,
                });
            }
            let origin = match b.parent {
                None => [b.origin[0] as f64, b.origin[2] as f64],
                Some(_) => in_plane(b.origin, "the joint origin")?,
            };
            let mut chain = b.parent.map_or_else(Vec::new, |p| bodies[p].chain.clone());
            chain.push(i);
            let dof = 2 + i;
            armature[dof] = b.armature as f64;
            damping[dof] = b.damping as f64;
            stiffness[dof] = b.stiffness as f64;
            gear[dof] = b.gear as f64;
            range[dof] = b.range.map(|[lo, hi]| [lo as f64, hi as f64]);
            bodies.push(PlanarBody {
                origin,
                dof,
                mass: b.mass as f64,
                com: in_plane(b.com, "the centre of mass")?,
                inertia,
                chain,
                capsules,
            });
        }
        Ok(PlanarModel { bodies, armature, damping, stiffness, gear, range })
    }

    /// The bodies' poses at `q`, and with `v` their turning rates and bias accelerations (`mj_kinematics`,
    /// and the velocity pass of `mj_rne`): a point fixed on a body, at `r` from the body's origin,
    /// accelerates by `a_origin - rate² r` when no joint accelerates.
    pub(super) fn place(&self, q: &[f64; NV], v: &[f64; NV], out: &mut [BodyState]) {
        for (i, b) in self.bodies.iter().enumerate() {
            let s = match b.chain.len() {
                1 => BodyState {
                    origin: [b.origin[0] + q[0], b.origin[1] + q[1]],
                    angle: q[b.dof],
                    rate: v[b.dof],
                    ..BodyState::default()
                },
                n => {
                    let p = out[b.chain[n - 2]];
                    let arm = turn(p.angle, b.origin);
                    BodyState {
                        origin: [p.origin[0] + arm[0], p.origin[1] + arm[1]],
                        angle: p.angle + q[b.dof],
                        rate: p.rate + v[b.dof],
                        origin_bias: [
                            p.origin_bias[0] - p.rate * p.rate * arm[0],
                            p.origin_bias[1] - p.rate * p.rate * arm[1],
                        ],
                        ..BodyState::default()
                    }
                }
            };
            let r = turn(s.angle, b.com);
            out[i] = BodyState {
                com: [s.origin[0] + r[0], s.origin[1] + r[1]],
                com_bias: [s.origin_bias[0] - s.rate * s.rate * r[0], s.origin_bias[1] - s.rate * s.rate * r[1]],
                ..s
            };
        }
    }

    /// The Jacobian of the world velocity of point `p` fixed on body `body`, as its x and z rows; only
    /// the columns of the root's slides and of `body`'s chain are nonzero.
    pub(super) fn point_jacobian(&self, states: &[BodyState], body: usize, p: Vec2) -> ([f64; NV], [f64; NV]) {
        let (mut jx, mut jz) = ([0.0; NV], [0.0; NV]);
        jx[0] = 1.0;
        jz[1] = 1.0;
        for &k in &self.bodies[body].chain {
            let [x, z] = swing(p, states[k].origin);
            jx[self.bodies[k].dof] = x;
            jz[self.bodies[k].dof] = z;
        }
        (jx, jz)
    }

    /// MuJoCo's joint-space inertia `M` at the placed `states` (`mj_crb`, armature on the diagonal),
    /// row-major into `m`, and its bias force `C(q, v) v - G(q)` (`mj_rne` with zero accelerations:
    /// Coriolis, centrifugal and gravity) into `bias`.
    pub(super) fn inertia_and_bias(&self, states: &[BodyState], m: &mut [f64], bias: &mut [f64; NV]) {
        m.fill(0.0);
        bias.fill(0.0);
        for i in 0..NV {
            m[i * NV + i] = self.armature[i];
        }
        let mut cols = [0usize; NV];
        for (body, (b, s)) in self.bodies.iter().zip(states).enumerate() {
            let (jx, jz) = self.point_jacobian(states, body, s.com);
            cols[0] = 0;
            cols[1] = 1;
            for (c, &k) in cols[2..].iter_mut().zip(&b.chain) {
                *c = self.bodies[k].dof;
            }
            let cols = &cols[..2 + b.chain.len()];
            // Every hinge of the chain turns the body at unit rate; the slides do not turn it.
            let turns = |c: usize| if c >= 2 { 1.0 } else { 0.0 };
            for &r in cols {
                for &c in cols {
                    m[r * NV + c] += b.mass * (jx[r] * jx[c] + jz[r] * jz[c]) + b.inertia * turns(r) * turns(c);
                }
            }
            let force = [b.mass * s.com_bias[0], b.mass * (s.com_bias[1] - GRAVITY)];
            for &c in cols {
                bias[c] += jx[c] * force[0] + jz[c] * force[1];
            }
        }
    }
}
