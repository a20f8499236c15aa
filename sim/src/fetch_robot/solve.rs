//! The step's constraint solve for the Fetch arm, in named steps: the joint-space dynamics, the weld,
//! limit and contact rows, MuJoCo's primal problem ([`crate::constraint`]) and the velocity update.

use super::contact::{Candidate, ContactSide, ContactSolve, PointContact};
use super::kinematics::{DofKind, world_inertia};
use super::mujoco_constants::{
    FINGER_LIMITS, MUJOCO_ARM_DOF_INVWEIGHT0, MUJOCO_FINGER_DOF_INVWEIGHT0, MUJOCO_GRIPPER_INVWEIGHT0, WELD_AXES,
};
use super::{PhysicsWorld, Robot};
use crate::constraint::{
    Cholesky, PrimalSolver, PyramidContact, Row, SoftConstraint, dot, regulariser, take_row, zeroed,
};
use rapier3d::parry::bounding_volume::BoundingSphere;
use rapier3d::parry::query::ContactManifold;
use rapier3d::prelude::{ColliderHandle, Multibody, RigidBodyHandle, RigidBodySet, Rotation, Vector};

/// The buffers of [`Robot::apply_constraints`] and [`Robot::integrate_positions`], kept from step to
/// step so that a warm step reuses their storage; no value in them outlives the call that fills it.
#[derive(Debug, Clone, Default)]
pub(super) struct ConstraintScratch {
    /// The rows' Jacobians of the last step, for the next step's rows.
    pub(super) spare_rows: Vec<Vec<f64>>,
    pub(super) rows: Vec<Row>,
    /// The joint velocities (f64; f32 in `qd`).
    pub(super) v: Vec<f64>,
    pub(super) qd: Vec<f32>,
    /// Joint-space inertia, smooth force, finger actuators, per link velocity and bias accelerations.
    pub(super) m: Vec<f64>,
    pub(super) force: Vec<f64>,
    pub(super) actuator: Vec<f64>,
    pub(super) kin: Vec<(Vector, Vector, Vector)>,
    /// `M`'s factors, the unconstrained acceleration `M⁻¹ F`, `M + h D`'s factors.
    pub(super) inertia: Cholesky,
    pub(super) a0: Vec<f64>,
    pub(super) damped: Cholesky,
    /// The coupled solve's.
    pub(super) coupled: CoupledScratch,
}

/// The buffers of [`Robot::coupled_solve`]: velocities, unconstrained accelerations and inertia of the
/// arm's and the object's DoFs, the primal solver, the contact candidates and manifolds and the contact
/// directions' Jacobians; the arm's constraint acceleration it returns.
#[derive(Debug, Clone, Default)]
pub(super) struct CoupledScratch {
    pub(super) vt: Vec<f64>,
    pub(super) a0t: Vec<f64>,
    pub(super) mt: Vec<f64>,
    pub(super) solver: PrimalSolver,
    /// The contact candidates of the action ([`Robot::detect_collisions`]).
    pub(super) candidates: Vec<Candidate>,
    pub(super) manifolds: Vec<ContactManifold<(), ()>>,
    /// A pair's contact points, from its manifolds or its cap contact.
    pub(super) points: Vec<PointContact>,
    /// Per convex pair (not two boxes), the direction its last contact test ended on, in the first
    /// collider's frame ([`super::contact::gap_along`]).
    pub(super) separating_axes: std::collections::HashMap<(ColliderHandle, ColliderHandle), Vector>,
    /// Each collider's local bounding sphere, by the index of its handle
    /// ([`super::contact::bounding_sphere`]).
    pub(super) bounding_spheres: Vec<Option<BoundingSphere>>,
    pub(super) directions_j: [Vec<f64>; 4],
    pub(super) acc: Vec<f64>,
}

impl Robot {
    /// [`Robot::apply_constraints`] in the buffers `s`; false when the state has gone non-finite.
    pub(super) fn solve_constraints(
        &mut self,
        world: &mut PhysicsWorld,
        weld: &SoftConstraint,
        limits: &SoftConstraint,
        h: f32,
        object: Option<RigidBodyHandle>,
        s: &mut ConstraintScratch,
    ) -> bool {
        let mb = self.multibody(world);
        let n = mb.ndofs();
        s.v.clear();
        s.v.extend(mb.generalized_velocity().iter().map(|&x| x as f64));
        self.joint_space_dynamics(mb, &world.bodies, world.gravity, s);
        self.add_finger_actuators(mb, s);
        self.remove_held_dofs(n, s);
        // Positive definite in any finite state; a state gone non-finite (a solver blow-up) ends the solve.
        if !s.inertia.factor_from(&s.m, n) {
            return false;
        }
        s.a0.clear();
        s.a0.extend_from_slice(&s.force);
        s.inertia.solve(&mut s.a0);
        // The last step's rows lend their storage.
        s.spare_rows.extend(s.rows.drain(..).map(|r| r.j));
        self.push_weld_rows(mb, &world.bodies, weld, h, s);
        self.push_limit_rows(mb, limits, h, s);
        match self.contacts {
            ContactSolve::WithWeld => self.solve_with_contacts(world, h, object, s),
            ContactSolve::Rapier => self.solve_before_rapier_contacts(world, h, s),
        }
    }

    /// The joint-space inertia `M` (with MuJoCo's armature) and the smooth force `F`: gravity, minus the
    /// bias (Coriolis, centrifugal, gyroscopic) forces, minus the joint damping. Each link's angular
    /// velocity and its linear and angular bias accelerations (`qdd = 0`) at its centre of mass are
    /// propagated from its parent's, as the recursive Newton-Euler algorithm does.
    fn joint_space_dynamics(&self, mb: &Multibody, bodies: &RigidBodySet, gravity: Vector, s: &mut ConstraintScratch) {
        let n = mb.ndofs();
        let v = &s.v;
        let m = zeroed(&mut s.m, n * n);
        let force = zeroed(&mut s.force, n);
        for i in 0..n {
            m[i * n + i] = mb.armature()[i] as f64;
            force[i] = -(mb.damping()[i] as f64) * v[i];
        }
        let kin = &mut s.kin;
        kin.clear();
        for l in &self.dyn_links {
            let rb = &bodies[l.body];
            let (pose, c) = self.frame(bodies, l.body);
            let jac = self.jacobian(mb, l.link_id);
            // Only the DoFs that move the link: the other columns of its Jacobian are zero.
            let cols = &self.moved_by[l.link_id];
            let mut w = Vector::ZERO;
            for &c in cols {
                w += jac.column(c).1 * v[c] as f32;
            }
            let (wp, ap, alphap, cp) = match l.parent {
                Some(p) => (kin[p].0, kin[p].1, kin[p].2, self.frame(bodies, self.dyn_links[p].body).1),
                None => (Vector::ZERO, Vector::ZERO, Vector::ZERO, self.frame(bodies, l.parent_body).1),
            };
            let origin = self.frame(bodies, l.parent_body).0 * l.anchor;
            let axis = pose.rotation * l.axis;
            let qd = l.dof.map_or(0.0, |d| v[d] as f32);
            let (r1, r2) = (origin - cp, c - origin);
            let mut alpha = alphap;
            let mut a = ap + alphap.cross(r1) + wp.cross(wp.cross(r1));
            match l.kind {
                DofKind::Revolute => alpha += wp.cross(axis * qd),
                DofKind::Prismatic => a += 2.0 * wp.cross(axis * qd),
                DofKind::Fixed => {}
            }
            a += alpha.cross(r2) + w.cross(w.cross(r2));
            kin.push((w, a, alpha));
            let mass = rb.mass();
            let inertia = world_inertia(rb, &pose.rotation);
            let wrench_lin = gravity * mass - a * mass;
            let wrench_ang = -(inertia * alpha + w.cross(inertia * w));
            for (i1, &c1) in cols.iter().enumerate() {
                // M += Jᵀ diag(m, I) J, column c1 of the linear part and of the angular part.
                let (jl, ja) = jac.column(c1);
                force[c1] += (jl.dot(wrench_lin) + ja.dot(wrench_ang)) as f64;
                let ija = inertia * ja;
                for &c2 in &cols[i1..] {
                    let (kl, ka) = jac.column(c2);
                    let e = (mass * jl.dot(kl) + ija.dot(ka)) as f64;
                    m[c1 * n + c2] += e;
                    if c2 != c1 {
                        m[c2 * n + c1] += e;
                    }
                }
            }
        }
    }

    /// The finger actuators' explicit force, added to the smooth force (the velocity change carries it
    /// too).
    fn add_finger_actuators(&self, mb: &Multibody, s: &mut ConstraintScratch) {
        let actuator = zeroed(&mut s.actuator, mb.ndofs());
        if let (Some((targets, kp)), Some(_)) = (self.finger_drive, self.finger_limits) {
            for (k, &id) in self.dof_link_ids[7..].iter().enumerate() {
                let link = mb.link(id).expect("finger link exists");
                actuator[link.assembly_id()] = (kp * (targets[k] - link.joint.coords()[0])) as f64;
            }
        }
        for (f, a) in s.force.iter_mut().zip(actuator.iter()) {
            *f += a;
        }
    }

    /// A held DoF leaves the problem: its row and column of `M` are the identity's and no force or
    /// constraint moves it, so its acceleration is zero and the rest is the arm with it locked.
    fn remove_held_dofs(&self, n: usize, s: &mut ConstraintScratch) {
        for &d in &self.held_dofs {
            for c in 0..n {
                s.m[d * n + c] = 0.0;
                s.m[c * n + d] = 0.0;
            }
            s.m[d * n + d] = 1.0;
            s.force[d] = 0.0;
            s.actuator[d] = 0.0;
        }
    }

    /// The weld's six equality rows: the gripper link's position error and the imaginary part of
    /// `conj(q_mocap) q_gripper`, at the impedance of the six-row error's norm.
    fn push_weld_rows(
        &self,
        mb: &Multibody,
        bodies: &RigidBodySet,
        weld: &SoftConstraint,
        h: f32,
        s: &mut ConstraintScratch,
    ) {
        let n = mb.ndofs();
        let (pose, com) = self.frame(bodies, self.gripper);
        let jac = self.jacobian(mb, self.gripper_link_id);
        let d = pose.translation - com;
        let qg = pose.rotation;
        let qm = self.mocap.rotation;
        let lin_err = pose.translation - self.mocap.translation;
        let rot = qm.conjugate() * qg;
        let rot_err = Vector::new(rot.x, rot.y, rot.z);
        let r6 = [lin_err.x, lin_err.y, lin_err.z, rot_err.x, rot_err.y, rot_err.z];
        let norm = r6.iter().map(|x| x * x).sum::<f32>().sqrt();
        let imp = weld.impedance(norm).clamp(1e-4, 0.9999);
        // d/dt imag(conj(qm) qg) = E w, E's column k = imag(0.5 conj(qm) (0, e_k) qg).
        let e_cols = [Vector::X, Vector::Y, Vector::Z].map(|e| {
            let p = qm.conjugate() * Rotation::from_xyzw(e.x, e.y, e.z, 0.0) * qg;
            Vector::new(p.x, p.y, p.z) * 0.5
        });
        for k in 0..6 {
            let mut j = take_row(&mut s.spare_rows, n);
            for (c, out) in j.iter_mut().enumerate() {
                let (jl, ja) = jac.column(c);
                *out = if k < 3 {
                    (jl + ja.cross(d))[k] as f64
                } else {
                    (e_cols[0] * ja.x + e_cols[1] * ja.y + e_cols[2] * ja.z)[k - 3] as f64
                };
            }
            let invweight = MUJOCO_GRIPPER_INVWEIGHT0[usize::from(k >= 3)];
            s.rows.push(Row::new(j, r6[k], imp, regulariser(imp, invweight), weld.gains(h), &s.v, false));
        }
    }

    /// One inequality row on its own DoF for each joint past a limit: the arm's with `limits`, the
    /// fingers' with their own softness.
    fn push_limit_rows(&self, mb: &Multibody, limits: &SoftConstraint, h: f32, s: &mut ConstraintScratch) {
        let n = mb.ndofs();
        let state = self.joint_state_of(mb);
        let (rows, spare, v) = (&mut s.rows, &mut s.spare_rows, &s.v);
        let mut limit_rows = |k: usize, [lo, hi]: [f32; 2], invweight: f32, softness: &SoftConstraint| {
            let q = state.q[k];
            let dof = mb.link(self.dof_link_ids[k]).expect("joint link exists").assembly_id();
            for (dist, sign) in [(q - lo, 1.0), (hi - q, -1.0)] {
                if dist < 0.0 {
                    let mut j = take_row(spare, n);
                    j[dof] = sign;
                    let imp = softness.impedance(dist).clamp(1e-4, 0.9999);
                    rows.push(Row::new(j, dist, imp, regulariser(imp, invweight), softness.gains(h), v, true));
                }
            }
        };
        for (k, range) in self.arm_limits.iter().enumerate() {
            if let Some(range) = *range {
                limit_rows(k, range, MUJOCO_ARM_DOF_INVWEIGHT0[k], limits);
            }
        }
        if let Some(range) = self.finger_limits {
            for k in 7..9 {
                limit_rows(k, range, MUJOCO_FINGER_DOF_INVWEIGHT0, &FINGER_LIMITS);
            }
        }
    }

    /// [`ContactSolve::WithWeld`]: the contacts join the weld and the limits in one problem
    /// ([`Robot::coupled_solve`]), then MuJoCo's Euler step, implicit in the joint damping, sets the
    /// arm's end-of-step velocities, `v + h (M + h D)⁻¹ (F + Jᵀ f)` with `Jᵀ f = M dv`, and the object's.
    fn solve_with_contacts(
        &mut self,
        world: &mut PhysicsWorld,
        h: f32,
        object: Option<RigidBodyHandle>,
        s: &mut ConstraintScratch,
    ) -> bool {
        let mb = self.multibody(world);
        let n = mb.ndofs();
        let Some(dv_object) = self.coupled_solve(world, mb, h, object, s) else {
            return false;
        };
        let dv = &s.coupled.acc;
        let total = &mut s.force;
        for (r, t) in total.iter_mut().enumerate() {
            *t += (0..n).map(|c| s.m[r * n + c] * dv[c]).sum::<f64>();
        }
        let mh = &mut s.m;
        for i in 0..n {
            if !self.held_dofs.contains(&i) {
                mh[i * n + i] += h as f64 * mb.damping()[i] as f64;
            }
        }
        if !s.damped.factor_from(mh, n) {
            return false;
        }
        s.damped.solve(total);
        let mut vel = self.multibody_mut(world).generalized_velocity_mut();
        for c in 0..n {
            vel[c] = (s.v[c] + h as f64 * total[c]) as f32;
        }
        if let Some(o) = object {
            let rb = &mut world.bodies[o];
            let lin = Vector::new(dv_object[0], dv_object[1], dv_object[2]) * h;
            let ang = Vector::new(dv_object[3], dv_object[4], dv_object[5]) * h;
            rb.set_linvel(rb.linvel() + lin, true);
            rb.set_angvel(rb.angvel() + ang, true);
        }
        true
    }

    /// [`ContactSolve::Rapier`]: the weld's and the limits' forces alone ([`weld_and_limit_forces`]),
    /// applied as the velocity change `h M⁻¹ Jᵀ f`; rapier's step integrates the arm and solves the
    /// contacts after, while the weld holds the gripper to MuJoCo's end-of-step velocity
    /// `v + h (M + h D)⁻¹ (F + Jᵀ f)`: per row, a velocity motor that takes out the share `A / (A + R)`
    /// of a disturbance that MuJoCo's coupled solve lets the weld take.
    fn solve_before_rapier_contacts(&mut self, world: &mut PhysicsWorld, h: f32, s: &mut ConstraintScratch) -> bool {
        let mb = self.multibody(world);
        let n = mb.ndofs();
        let (rows, v) = (&s.rows, &s.v);
        let nr = rows.len();
        // X = M⁻¹ Jᵀ, A = J X.
        let mact = &mut s.actuator;
        s.inertia.solve(mact);
        let x: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| {
                let mut col = r.j.clone();
                s.inertia.solve(&mut col);
                col
            })
            .collect();
        let amat: Vec<f64> = (0..nr * nr).map(|ij| dot(&rows[ij / nr].j, &x[ij % nr])).collect();
        let b: Vec<f64> = rows.iter().map(|r| r.aref - dot(&r.j, &s.a0)).collect();
        let Some(f) = weld_and_limit_forces(rows, &amat, &b) else { return false };
        let total = &mut s.force;
        for (row, &fi) in rows.iter().zip(f.iter()).take(nr) {
            for (t, &jc) in total.iter_mut().zip(row.j.iter()).take(n) {
                *t += jc * fi;
            }
        }
        let mh = &mut s.m;
        for i in 0..n {
            mh[i * n + i] += h as f64 * mb.damping()[i] as f64;
        }
        if !s.damped.factor_from(mh, n) {
            return false;
        }
        s.damped.solve(total);
        let v_end: Vec<f64> = (0..n).map(|c| v[c] + h as f64 * total[c]).collect();
        let lin =
            Vector::new(dot(&rows[0].j, &v_end) as f32, dot(&rows[1].j, &v_end) as f32, dot(&rows[2].j, &v_end) as f32);
        let jac = self.jacobian(mb, self.gripper_link_id);
        let mut ang = Vector::ZERO;
        for (c, &vc) in v_end.iter().enumerate() {
            ang += jac.column(c).1 * vc as f32;
        }
        let inv = self.mocap.rotation.inverse();
        let (lin, ang) = (inv * lin, inv * ang);
        let targets = [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z];
        let mut vel = self.multibody_mut(world).generalized_velocity_mut();
        for c in 0..n {
            let dv: f64 = ((0..nr).map(|i| x[i][c] * f[i]).sum::<f64>() + mact[c]) * h as f64;
            vel[c] += dv as f32;
        }
        let joint = &mut world.impulse_joints.get_mut(self.weld_hold, false).expect("weld exists").data;
        joint.set_local_frame1(self.mocap);
        for (k, axis) in WELD_AXES.into_iter().enumerate() {
            let share = (amat[k * nr + k] / (amat[k * nr + k] + rows[k].r)).min(0.999);
            let damping = (share / (h as f64 * (1.0 - share))) as f32;
            joint.set_motor(axis, 0.0, targets[k], 0.0, damping);
        }
        true
    }

    /// MuJoCo's constraint solve with the contacts in it ([`ContactSolve::WithWeld`]): the weld and
    /// limit rows over the arm's DoFs, one row per edge of each contact's friction pyramid
    /// ([`Robot::push_contact_rows`]) over the arm's DoFs and the object's six (linear, angular velocity,
    /// world frame), solved in MuJoCo's primal form by Newton's method ([`PrimalSolver`]). Returns the
    /// constraint acceleration of the object, the arm's in `s.coupled.acc`, or `None` when the state has
    /// gone non-finite.
    fn coupled_solve(
        &self,
        world: &PhysicsWorld,
        mb: &Multibody,
        h: f32,
        object: Option<RigidBodyHandle>,
        s: &mut ConstraintScratch,
    ) -> Option<[f32; 6]> {
        let ConstraintScratch { rows, spare_rows, m, a0, v, coupled, .. } = s;
        let n = v.len();
        let no = if object.is_some() { 6 } else { 0 };
        let nt = n + no;
        for r in rows.iter_mut() {
            r.j.resize(nt, 0.0);
        }
        coupled.vt.clear();
        coupled.vt.extend_from_slice(v);
        // The object's velocity, mass and world inertia.
        let mut mass = 0.0f32;
        let mut inertia = [[0.0f32; 3]; 3];
        if let Some(o) = object {
            let rb = &world.bodies[o];
            coupled.vt.extend([rb.linvel().x, rb.linvel().y, rb.linvel().z].map(f64::from));
            coupled.vt.extend([rb.angvel().x, rb.angvel().y, rb.angvel().z].map(f64::from));
            mass = rb.mass();
            let i = rb.mass_properties().effective_angular_inertia();
            inertia = [[i.m11, i.m12, i.m13], [i.m12, i.m22, i.m23], [i.m13, i.m23, i.m33]];
        }
        self.push_contact_rows(world, mb, h, nt, rows, spare_rows, coupled);
        // `M` is block-diagonal: the arm's, the object's.
        let mt = zeroed(&mut coupled.mt, nt * nt);
        for r in 0..n {
            mt[r * nt..r * nt + n].copy_from_slice(&m[r * n..r * n + n]);
        }
        if no > 0 {
            for k in 0..3 {
                mt[(n + k) * nt + n + k] = mass as f64;
                for c in 0..3 {
                    mt[(n + 3 + k) * nt + n + 3 + c] = inertia[k][c] as f64;
                }
            }
        }
        let a0t = &mut coupled.a0t;
        a0t.clear();
        a0t.extend_from_slice(a0);
        if no > 0 {
            a0t.extend([0.0, 0.0, world.gravity.z as f64, 0.0, 0.0, 0.0]);
        }
        if !coupled.solver.minimise(rows, &coupled.mt, &coupled.a0t) {
            return None;
        }
        let acc = &mut coupled.acc;
        acc.clear();
        acc.extend(coupled.solver.acceleration().iter().zip(coupled.a0t.iter()).map(|(x, y)| x - y));
        let mut object_acc = [0.0f32; 6];
        for k in 0..no {
            object_acc[k] = acc[n + k] as f32;
        }
        acc.truncate(n);
        Some(object_acc)
    }

    /// The contact rows over `nt` DoFs: for each candidate pair within its margin, its points as MuJoCo's
    /// collision gives them ([`Robot::pair_contact_points`]), each a friction pyramid
    /// ([`Robot::push_friction_pyramid`]).
    #[allow(clippy::too_many_arguments)]
    fn push_contact_rows(
        &self,
        world: &PhysicsWorld,
        mb: &Multibody,
        h: f32,
        nt: usize,
        rows: &mut Vec<Row>,
        spare: &mut Vec<Vec<f64>>,
        c: &mut CoupledScratch,
    ) {
        for j in c.directions_j.iter_mut() {
            zeroed(j, nt);
        }
        let jacobians = ContactJacobian { robot: self, mb, bodies: &world.bodies, n: mb.ndofs() };
        for candidate in c.candidates.iter_mut() {
            if !self.pair_contact_points(world, candidate, &mut c.manifolds, &mut c.points, &mut c.bounding_spheres) {
                continue;
            }
            let gains = candidate.soft.gains(h);
            for point in c.points.iter() {
                if point.dist >= candidate.margin {
                    continue;
                }
                let pyramid = FrictionPyramid { candidate, point, gains };
                pyramid.push_rows(&jacobians, &mut c.directions_j, &c.vt, rows, spare);
            }
        }
    }
}

/// The Jacobians of a contact's directions at a point of either side: a robot link's over the arm's
/// DoFs, the object's over its six (after the arm's `n`).
struct ContactJacobian<'a> {
    robot: &'a Robot,
    mb: &'a Multibody,
    bodies: &'a RigidBodySet,
    /// The arm's DoFs, the first of the problem's.
    n: usize,
}

impl ContactJacobian<'_> {
    /// Adds to `j` `sign` times the Jacobian of `side`'s linear velocity along `lin` at `p` plus its
    /// angular velocity along `ang`.
    fn add(&self, j: &mut [f64], side: ContactSide, sign: f32, (lin, ang): (Vector, Vector), p: Vector) {
        match side {
            ContactSide::Fixed => {}
            ContactSide::Link(id, body) => {
                let jac = self.robot.jacobian(self.mb, id);
                let r = p - self.robot.frame(self.bodies, body).1;
                // Only the DoFs that move the link: the other columns of its Jacobian are zero.
                for &c in &self.robot.moved_by[id] {
                    if !self.robot.held_dofs.contains(&c) {
                        let (jl, ja) = jac.column(c);
                        j[c] += (sign * (lin.dot(jl + ja.cross(r)) + ang.dot(ja))) as f64;
                    }
                }
            }
            ContactSide::Object(body) => {
                let r = p - self.bodies[body].center_of_mass();
                let rl = r.cross(lin) + ang;
                for k in 0..3 {
                    j[self.n + k] += (sign * lin[k]) as f64;
                    j[self.n + 3 + k] += (sign * rl[k]) as f64;
                }
            }
        }
    }
}

/// One contact point of a candidate pair, as MuJoCo's pyramidal friction cone writes it: two rows per
/// friction direction (`condim` 3: the two tangents; 4: and the spin about the normal), `J_n ± mu J_t`.
struct FrictionPyramid<'a> {
    candidate: &'a Candidate,
    point: &'a PointContact,
    /// The pair's [`SoftConstraint::gains`].
    gains: (f32, f32),
}

impl FrictionPyramid<'_> {
    /// Pushes the point's rows, their Jacobians built in `directions_j`, at velocities `v`.
    fn push_rows(
        &self,
        jacobians: &ContactJacobian,
        directions_j: &mut [Vec<f64>; 4],
        v: &[f64],
        rows: &mut Vec<Row>,
        spare: &mut Vec<Vec<f64>>,
    ) {
        let Candidate { sides: (s1, s2), margin, soft, torsion, mu, tran, .. } = *self.candidate;
        let PointContact { point: p, normal, dist } = *self.point;
        // MuJoCo's contact frame (`mju_makeFrame`): the first tangent is y (or z) made normal.
        let seed = if normal.y.abs() < 0.5 { Vector::Y } else { Vector::Z };
        let t1 = (seed - normal * normal.dot(seed)).normalize();
        let t2 = normal.cross(t1);
        // The Jacobians of the normal, the two tangents and (with torsion) the spin about the normal.
        let directions = [(normal, Vector::ZERO), (t1, Vector::ZERO), (t2, Vector::ZERO), (Vector::ZERO, normal)];
        let count = if torsion.is_some() { 4 } else { 3 };
        for (j, &direction) in directions_j.iter_mut().zip(&directions).take(count) {
            j.fill(0.0);
            jacobians.add(j, s2, 1.0, direction, p);
            jacobians.add(j, s1, -1.0, direction, p);
        }
        let (jn, tangents) = directions_j.split_first().expect("four directions");
        let frictions = [mu, mu, torsion.unwrap_or(0.0)];
        let contact = PyramidContact { dist, margin, soft, mu, tran, gains: self.gains };
        let tangents = tangents.iter().map(Vec::as_slice).zip(frictions).take(count - 1);
        contact.push_rows(jn, tangents, v, rows, spare);
    }
}

/// The weld's and the limits' forces `f` of MuJoCo's soft constraints alone, exact over the active
/// rows (the equality rows always, a limit while it pushes): `(A + R) f = b` with `A = J M⁻¹ Jᵀ`
/// (`amat`, `nr` x `nr`) and `b = aref - J a0`, the active set found by trying. `None` when the system
/// is not positive definite.
fn weld_and_limit_forces(rows: &[Row], amat: &[f64], b: &[f64]) -> Option<Vec<f64>> {
    let nr = rows.len();
    let mut active: Vec<bool> = vec![true; nr];
    let mut f = vec![0.0f64; nr];
    for _ in 0..8 {
        let idx: Vec<usize> = (0..nr).filter(|&i| active[i]).collect();
        let k = idx.len();
        let mut sys = vec![0.0f64; k * k];
        let mut rhs: Vec<f64> = idx.iter().map(|&i| b[i]).collect();
        for (p, &i) in idx.iter().enumerate() {
            for (q, &jj) in idx.iter().enumerate() {
                sys[p * k + q] = amat[i * nr + jj];
            }
            sys[p * k + p] += rows[i].r;
        }
        let system = Cholesky::new(sys, k)?;
        system.solve(&mut rhs);
        f.iter_mut().for_each(|x| *x = 0.0);
        for (p, &i) in idx.iter().enumerate() {
            f[i] = rhs[p];
        }
        // An inequality row is active where it pushes: f >= 0, equivalently J a <= aref.
        let mut changed = false;
        for i in 0..nr {
            if !rows[i].inequality {
                continue;
            }
            let jar = (0..nr).map(|jj| amat[i * nr + jj] * f[jj]).sum::<f64>() - b[i];
            let want = if active[i] { f[i] > 0.0 } else { jar < 0.0 };
            if want != active[i] {
                active[i] = want;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    Some(f)
}
