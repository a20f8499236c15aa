//! One MuJoCo time step of the half-cheetah (`mj_step`, Euler integrator), in MuJoCo's order and through
//! the soft-constraint solve the Fetch arm uses ([`crate::constraint`]):
//! 1. the bodies' poses and motions, the inertia `M` and the bias force ([`PlanarModel`]);
//! 2. the smooth force `F`: the motors (`gear × ctrl`), the springs `-k q`, the damping `-D v`, minus the
//!    bias; `a0 = M⁻¹ F`;
//! 3. the rows ([`Physics::push_rows`]): each leg joint past an end of its range, then each end sphere of
//!    a capsule at or below the floor, a friction pyramid at the midpoint of the overlap;
//! 4. the constrained acceleration `a` ([`PrimalSolver`]);
//! 5. `v⁺ = v + h (M + h D)⁻¹ M a` (damping implicit: `M a = F + Jᵀ f`), then `q⁺ = q + h v⁺`.

use super::NV;
use super::planar::{BodyState, PlanarModel, turn};
use crate::constraint::{Cholesky, PrimalSolver, PyramidContact, Row, SoftConstraint, regulariser, take_row};

/// `half_cheetah.xml`'s geoms and floor (its default class): `solref="0.02 1"`, `solimp="0.0 0.8 0.01"`.
pub const CONTACT_SOFTNESS: SoftConstraint = SoftConstraint { solref: [0.02, 1.0], solimp: [0.0, 0.8, 0.01, 0.5, 2.0] };

/// `half_cheetah.xml`'s joint limits: `solreflimit=".02 1"`, `solimplimit="0 .8 .03"`.
pub const LIMIT_SOFTNESS: SoftConstraint = SoftConstraint { solref: [0.02, 1.0], solimp: [0.0, 0.8, 0.03, 0.5, 2.0] };

/// Sliding friction of every geom and of the floor (`friction=".4 .1 .1"`; `condim="3"`, so the
/// torsional and rolling coefficients play no part).
pub const FRICTION: f32 = 0.4;

/// MuJoCo's `mj_setConst` constants at `qpos = 0` that its regularisers read: per body its translational
/// and rotational `body_invweight0`, per DoF its `dof_invweight0`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct InverseWeights {
    pub(super) body: Vec<[f64; 2]>,
    pub(super) dof: [f64; NV],
}

impl InverseWeights {
    /// As `mj_setConst` computes them: at `qpos = 0`, a body's are the mean diagonal of
    /// `J M⁻¹ Jᵀ` over the three translational and the three rotational rows of its centre of mass's
    /// Jacobian (of which the plane leaves two and one nonzero), a DoF's is `(M⁻¹)_ii`.
    pub(super) fn of(model: &PlanarModel) -> InverseWeights {
        let mut states = vec![BodyState::default(); model.bodies.len()];
        model.place(&[0.0; NV], &[0.0; NV], &mut states);
        let mut m = vec![0.0; NV * NV];
        model.inertia_and_bias(&states, &mut m, &mut [0.0; NV]);
        let inertia = Cholesky::new(m, NV).expect("the half-cheetah's inertia is positive definite");
        let quadratic = |j: &[f64; NV]| {
            let mut x = *j;
            inertia.solve(&mut x);
            j.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>()
        };
        let body = (0..model.bodies.len())
            .map(|i| {
                let (jx, jz) = model.point_jacobian(&states, i, states[i].com);
                let mut turn_j = [0.0; NV];
                for &k in &model.bodies[i].chain {
                    turn_j[model.bodies[k].dof] = 1.0;
                }
                [(quadratic(&jx) + quadratic(&jz)) / 3.0, quadratic(&turn_j) / 3.0]
            })
            .collect();
        let dof = std::array::from_fn(|i| {
            let mut e = [0.0; NV];
            e[i] = 1.0;
            quadratic(&e)
        });
        InverseWeights { body, dof }
    }
}

/// The state and the step's buffers; no value in the buffers outlives the step that fills it.
#[derive(Debug, Clone)]
pub(super) struct Physics {
    /// MuJoCo's `qpos` and `qvel`.
    pub(super) q: [f64; NV],
    pub(super) v: [f64; NV],
    pub(super) states: Vec<BodyState>,
    m: Vec<f64>,
    force: [f64; NV],
    a0: Vec<f64>,
    inertia: Cholesky,
    damped: Cholesky,
    rows: Vec<Row>,
    spare: Vec<Vec<f64>>,
    solver: PrimalSolver,
}

impl Physics {
    /// At `q`, `v`.
    pub(super) fn new(model: &PlanarModel, q: [f64; NV], v: [f64; NV]) -> Physics {
        let mut physics = Physics {
            q,
            v,
            states: vec![BodyState::default(); model.bodies.len()],
            m: vec![0.0; NV * NV],
            force: [0.0; NV],
            a0: vec![0.0; NV],
            inertia: Cholesky::default(),
            damped: Cholesky::default(),
            rows: Vec::new(),
            spare: Vec::new(),
            solver: PrimalSolver::default(),
        };
        model.place(&physics.q, &physics.v, &mut physics.states);
        physics
    }

    /// One time step of `h` seconds under the motor commands `ctrl` (one per leg joint, in `[-1, 1]`);
    /// false when the state has gone non-finite, which leaves it as it was.
    pub(super) fn step(&mut self, model: &PlanarModel, weights: &InverseWeights, ctrl: &[f64; 6], h: f64) -> bool {
        model.place(&self.q, &self.v, &mut self.states);
        let mut bias = [0.0; NV];
        model.inertia_and_bias(&self.states, &mut self.m, &mut bias);
        for i in 0..NV {
            let motor = if i >= 3 { model.gear[i] * ctrl[i - 3] } else { 0.0 };
            self.force[i] = motor - model.stiffness[i] * self.q[i] - model.damping[i] * self.v[i] - bias[i];
        }
        if !self.inertia.factor_from(&self.m, NV) {
            return false;
        }
        self.a0.copy_from_slice(&self.force);
        self.inertia.solve(&mut self.a0);
        self.spare.extend(self.rows.drain(..).map(|r| r.j));
        self.push_rows(model, weights, h as f32);
        let a: &[f64] = if self.rows.is_empty() {
            &self.a0
        } else {
            if !self.solver.minimise(&self.rows, &self.m, &self.a0) {
                return false;
            }
            self.solver.acceleration()
        };
        // M a = F + Jᵀ f; (M + h D) holds the damping implicit, as MuJoCo's Euler does.
        let mut dv: [f64; NV] = std::array::from_fn(|r| (0..NV).map(|c| self.m[r * NV + c] * a[c]).sum());
        for i in 0..NV {
            self.m[i * NV + i] += h * model.damping[i];
        }
        if !self.damped.factor_from(&self.m, NV) {
            return false;
        }
        self.damped.solve(&mut dv);
        let v: [f64; NV] = std::array::from_fn(|i| self.v[i] + h * dv[i]);
        let q: [f64; NV] = std::array::from_fn(|i| self.q[i] + h * v[i]);
        if !q.iter().chain(&v).all(|x| x.is_finite()) {
            return false;
        }
        (self.q, self.v) = (q, v);
        model.place(&self.q, &self.v, &mut self.states);
        true
    }

    /// The constraint rows at the placed state, as `mj_makeConstraint` orders them: the joint limits
    /// (`mj_instantiateLimit`: a row while `q - lo` or `hi - q` is below the margin, 0), then the contacts
    /// (`mjc_PlaneCapsule`: each end sphere of each capsule whose distance to the floor is at most the
    /// margin, at the midpoint of the overlap, its first tangent the capsule's axis made level).
    fn push_rows(&mut self, model: &PlanarModel, weights: &InverseWeights, h: f32) {
        let (rows, spare, v) = (&mut self.rows, &mut self.spare, &self.v);
        let limit_gains = LIMIT_SOFTNESS.gains(h);
        for (dof, range) in model.range.iter().enumerate() {
            let Some([lo, hi]) = *range else { continue };
            for (dist, sign) in [(self.q[dof] - lo, 1.0), (hi - self.q[dof], -1.0)] {
                if dist < 0.0 {
                    let imp = LIMIT_SOFTNESS.impedance(dist as f32);
                    let mut j = take_row(spare, NV);
                    j[dof] = sign;
                    let r = regulariser(imp, weights.dof[dof] as f32);
                    rows.push(Row::new(j, dist as f32, imp, r, limit_gains, v, true));
                }
            }
        }
        let gains = CONTACT_SOFTNESS.gains(h);
        let no_slip = [0.0; NV];
        for (body, (b, s)) in model.bodies.iter().zip(&self.states).enumerate() {
            for c in &b.capsules {
                let centre = turn(s.angle, c.centre);
                let centre = [s.origin[0] + centre[0], s.origin[1] + centre[1]];
                let axis = turn(s.angle, c.axis);
                for end in [1.0, -1.0] {
                    let sphere = [centre[0] + end * c.half_length * axis[0], centre[1] + end * c.half_length * axis[1]];
                    let dist = sphere[1] - c.radius;
                    if dist > 0.0 {
                        continue;
                    }
                    let point = [sphere[0], sphere[1] - c.radius - 0.5 * dist];
                    let (jx, jz) = model.point_jacobian(&self.states, body, point);
                    // The first tangent is the axis made level, ±x (x where the axis is vertical); the
                    // second, y, moves no DoF, yet its two edges bear the normal's share.
                    let sign = if axis[0].abs() < 1e-15 { 1.0 } else { axis[0].signum() };
                    let slip = jx.map(|x| sign * x);
                    let contact = PyramidContact {
                        dist: dist as f32,
                        margin: 0.0,
                        soft: CONTACT_SOFTNESS,
                        mu: FRICTION,
                        tran: weights.body[body][0] as f32,
                        gains,
                    };
                    let tangents = [(&slip[..], FRICTION), (&no_slip[..], FRICTION)].into_iter();
                    contact.push_rows(&jz, tangents, v, rows, spare);
                }
            }
        }
    }
}
