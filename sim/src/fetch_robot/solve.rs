//! The step's constraint solve: the weld, the limits and the fingers in joint space, and the contacts in
//! the same problem, solved in MuJoCo's primal form by Newton's method.

use super::*;

/// The buffers of [`Robot::apply_constraints`] and [`Robot::integrate_positions`], kept from step to
/// step so that a warm step allocates nothing; no value in them outlives the call that fills it.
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

/// The buffers of [`Robot::coupled_solve`]: velocities and unconstrained accelerations of the arm's and
/// the object's DoFs, their inertia, the rows' `D` and nonzero entries, the Newton iterations' vectors
/// and Hessian, the contact manifolds and the contact directions' Jacobians; the arm's constraint
/// acceleration it returns.
#[derive(Debug, Clone, Default)]
pub(super) struct CoupledScratch {
    pub(super) vt: Vec<f64>,
    pub(super) a0t: Vec<f64>,
    pub(super) mt: Vec<f64>,
    pub(super) d: Vec<f64>,
    pub(super) nonzero: Vec<(usize, f64)>,
    pub(super) nonzero_end: Vec<usize>,
    pub(super) a: Vec<f64>,
    pub(super) e: Vec<f64>,
    pub(super) js: Vec<f64>,
    pub(super) da: Vec<f64>,
    pub(super) grad: Vec<f64>,
    pub(super) step: Vec<f64>,
    pub(super) ms: Vec<f64>,
    pub(super) hess: Cholesky,
    /// The equality rows' share of the Hessian, and the rows the last Newton step took as active.
    pub(super) hess_eq: Vec<f64>,
    pub(super) active: Vec<bool>,
    /// The contact candidates of the action ([`Robot::detect_collisions`]).
    pub(super) candidates: Vec<Candidate>,
    pub(super) manifolds: Vec<ContactManifold<(), ()>>,
    /// A pair's contact points, from its manifolds or its cap contact.
    pub(super) points: Vec<PointContact>,
    /// Per convex pair (not two boxes), the direction its last contact test ended on, in the first
    /// collider's frame ([`gap_along`]).
    pub(super) separating_axes: std::collections::HashMap<(ColliderHandle, ColliderHandle), Vector>,
    /// Each collider's local bounding sphere, by the index of its handle ([`bounding_sphere`]).
    pub(super) bounding_spheres: Vec<Option<BoundingSphere>>,
    pub(super) directions_j: [Vec<f64>; 4],
    pub(super) acc: Vec<f64>,
}

/// A zeroed row of length `n`, reusing a spare one's storage.
pub(super) fn take_row(spare: &mut Vec<Vec<f64>>, n: usize) -> Vec<f64> {
    let mut j = spare.pop().unwrap_or_default();
    zeroed(&mut j, n);
    j
}

/// `buffer` as `n` zeros.
pub(super) fn zeroed(buffer: &mut Vec<f64>, n: usize) -> &mut Vec<f64> {
    buffer.clear();
    buffer.resize(n, 0.0);
    buffer
}

/// Newton iterations of the coupled solve at most (it usually ends in a few).
pub(super) const NEWTON_ITERATIONS: usize = 30;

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
        let gravity = world.gravity;
        let mb = self.multibody(world);
        let bodies = &world.bodies;
        let n = mb.ndofs();
        s.v.clear();
        s.v.extend(mb.generalized_velocity().iter().map(|&x| x as f64));
        let v = &s.v;
        // Joint-space inertia M (with MuJoCo's armature) and the smooth force: gravity, minus the bias
        // (Coriolis, centrifugal, gyroscopic) forces, minus the joint damping, plus the finger actuators.
        let m = zeroed(&mut s.m, n * n);
        let force = zeroed(&mut s.force, n);
        for i in 0..n {
            m[i * n + i] = mb.armature()[i] as f64;
            force[i] = -(mb.damping()[i] as f64) * v[i];
        }
        // Per link: angular velocity, linear and angular bias acceleration (qdd = 0) at the centre of mass.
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
        // The finger actuators' explicit force, which the velocity change carries too.
        let actuator = zeroed(&mut s.actuator, n);
        if let (Some((targets, kp)), Some(_)) = (self.finger_drive, self.finger_limits) {
            for (k, &id) in self.dof_link_ids[7..].iter().enumerate() {
                let link = mb.link(id).expect("finger link exists");
                actuator[link.assembly_id()] = (kp * (targets[k] - link.joint.coords()[0])) as f64;
            }
        }
        for (f, a) in force.iter_mut().zip(actuator.iter()) {
            *f += a;
        }
        // A held DoF leaves the problem: its row and column of M are the identity's and no force or
        // constraint moves it, so its acceleration is zero and the rest is the arm with it locked.
        for &d in &self.held_dofs {
            for c in 0..n {
                m[d * n + c] = 0.0;
                m[c * n + d] = 0.0;
            }
            m[d * n + d] = 1.0;
            force[d] = 0.0;
            actuator[d] = 0.0;
        }
        // Positive definite in any finite state; a state gone non-finite (a solver blow-up) ends the solve.
        if !s.inertia.factor_from(m, n) {
            return false;
        }
        let chol = &s.inertia;
        s.a0.clear();
        s.a0.extend_from_slice(force);
        let a0 = &mut s.a0;
        chol.solve(a0);

        // Constraint rows: Jacobian, error, MuJoCo's reference acceleration and regulariser, inequality.
        // The last step's rows lend their storage.
        let (rows, spare) = (&mut s.rows, &mut s.spare_rows);
        spare.extend(rows.drain(..).map(|r| r.j));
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
            let mut j = take_row(spare, n);
            for (c, out) in j.iter_mut().enumerate() {
                let (jl, ja) = jac.column(c);
                *out = if k < 3 {
                    (jl + ja.cross(d))[k] as f64
                } else {
                    (e_cols[0] * ja.x + e_cols[1] * ja.y + e_cols[2] * ja.z)[k - 3] as f64
                };
            }
            let invweight = MUJOCO_GRIPPER_INVWEIGHT0[usize::from(k >= 3)];
            rows.push(Row::new(j, r6[k], imp, regulariser(imp, invweight), weld.gains(h), v, false));
        }
        // A joint past a limit gets one inequality row on its own DoF.
        let state = self.joint_state_of(mb);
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

        if self.contacts == ContactSolve::WithWeld {
            let Some(dv_object) = self.coupled_solve(world, mb, rows, spare, m, a0, v, h, object, &mut s.coupled)
            else {
                return false;
            };
            let dv = &s.coupled.acc;
            // MuJoCo's Euler step, implicit in the joint damping: `v + h (M + h D)⁻¹ (F + Jᵀ f)`, with
            // `F` the smooth force above (actuators included) and `Jᵀ f = M dv`.
            let total = force;
            for (r, t) in total.iter_mut().enumerate() {
                *t += (0..n).map(|c| m[r * n + c] * dv[c]).sum::<f64>();
            }
            let mh = m;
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
                vel[c] = (v[c] + h as f64 * total[c]) as f32;
            }
            if let Some(o) = object {
                let rb = &mut world.bodies[o];
                let lin = Vector::new(dv_object[0], dv_object[1], dv_object[2]) * h;
                let ang = Vector::new(dv_object[3], dv_object[4], dv_object[5]) * h;
                rb.set_linvel(rb.linvel() + lin, true);
                rb.set_angvel(rb.angvel() + ang, true);
            }
            return true;
        }
        // X = M⁻¹ Jᵀ, A = J X; solve (A + R) f = aref - J a0 over the active rows (MuJoCo's soft
        // constraints are exact there: equality rows always, a limit while it pushes).
        let nr = rows.len();
        let mact = actuator;
        chol.solve(mact);
        let x: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| {
                let mut col = r.j.clone();
                chol.solve(&mut col);
                col
            })
            .collect();
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
        let amat: Vec<f64> = (0..nr * nr).map(|ij| dot(&rows[ij / nr].j, &x[ij % nr])).collect();
        let b: Vec<f64> = rows.iter().map(|r| r.aref - dot(&r.j, a0)).collect();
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
            let Some(system) = Cholesky::new(sys, k) else { return false };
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
        // MuJoCo's velocity at the end of the step, `v + h (M + h D)⁻¹ (F + Jᵀ f)`, which the weld holds
        // the gripper to while rapier solves the contacts: per row, a velocity motor that takes out the
        // share `A / (A + R)` of a disturbance that MuJoCo's coupled solve lets the weld take.
        let total = force;
        for (row, &fi) in rows.iter().zip(f.iter()).take(nr) {
            for (t, &jc) in total.iter_mut().zip(row.j.iter()).take(n) {
                *t += jc * fi;
            }
        }
        let mh = m;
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
            let share = (amat[k * nr + k] / (amat[k * nr + k] + rows[k].r)).min(0.999) * WELD_HOLD;
            let damping = (share / (h as f64 * (1.0 - share))) as f32;
            joint.set_motor(axis, 0.0, targets[k], 0.0, damping);
        }
        true
    }

    /// MuJoCo's constraint solve with the contacts in it ([`ContactSolve::WithWeld`]): the weld
    /// and limit `rows` (over the arm's `n` DoFs) and one row per edge of each contact's friction
    /// pyramid (MuJoCo's default cone, `condim` 3, or 4 with the fingers' torsional friction), over the
    /// arm's DoFs and the object's six (linear, angular velocity, world frame). The contacts of each
    /// candidate pair ([`Robot::detect_collisions`]) are computed afresh at the current poses, as
    /// MuJoCo's collision runs at the start of its step (a finger that passed 5 mm over a block's edge
    /// since the action began would meet its side face); each point
    /// sits midway between the two surfaces. Their `solref`/`solimp` are the two geoms' mean,
    /// their margin the larger, their `diagApprox` and regulariser MuJoCo's (`mj_diagApprox`,
    /// `mj_makeImpedance`). Solved in MuJoCo's primal form by Newton's method. Returns the constraint
    /// acceleration of the arm's DoFs and of the object, or `None` when the state has gone non-finite.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn coupled_solve(
        &self,
        world: &PhysicsWorld,
        mb: &Multibody,
        rows: &mut Vec<Row>,
        spare: &mut Vec<Vec<f64>>,
        m_arm: &[f64],
        a0: &[f64],
        v_arm: &[f64],
        h: f32,
        object: Option<RigidBodyHandle>,
        s: &mut CoupledScratch,
    ) -> Option<[f32; 6]> {
        let bodies = &world.bodies;
        let n = v_arm.len();
        let no = if object.is_some() { 6 } else { 0 };
        let nt = n + no;
        for r in rows.iter_mut() {
            r.j.resize(nt, 0.0);
        }
        let v = &mut s.vt;
        v.clear();
        v.extend_from_slice(v_arm);
        // The object's mass and world inertia.
        let mut mass = 0.0f32;
        let mut inertia = [[0.0f32; 3]; 3];
        if let Some(o) = object {
            let rb = &bodies[o];
            v.extend([rb.linvel().x, rb.linvel().y, rb.linvel().z].map(f64::from));
            v.extend([rb.angvel().x, rb.angvel().y, rb.angvel().z].map(f64::from));
            mass = rb.mass();
            let i = rb.mass_properties().effective_angular_inertia();
            inertia = [[i.m11, i.m12, i.m13], [i.m12, i.m22, i.m23], [i.m13, i.m23, i.m33]];
        }
        // Adds `sign` times the Jacobian of (linear velocity along `lin` at `p` + angular velocity along `ang`).
        let add = |j: &mut [f64], side: ContactSide, sign: f32, lin: Vector, ang: Vector, p: Vector| match side {
            ContactSide::Fixed => {}
            ContactSide::Link(id, body) => {
                let jac = self.jacobian(mb, id);
                let r = p - self.frame(bodies, body).1;
                let mut add_column = |c: usize| {
                    if !self.held_dofs.contains(&c) {
                        let (jl, ja) = jac.column(c);
                        j[c] += (sign * (lin.dot(jl + ja.cross(r)) + ang.dot(ja))) as f64;
                    }
                };
                // Only the DoFs that move the link: the other columns of its Jacobian are zero.
                self.moved_by[id].iter().for_each(|&c| add_column(c));
            }
            ContactSide::Object(body) => {
                let r = p - bodies[body].center_of_mass();
                let rl = r.cross(lin) + ang;
                for k in 0..3 {
                    j[n + k] += (sign * lin[k]) as f64;
                    j[n + 3 + k] += (sign * rl[k]) as f64;
                }
            }
        };
        let collider_pose = |co: &Collider| match co.parent() {
            Some(p) => self.frame(bodies, p).0 * co.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY),
            None => *co.position(),
        };
        let manifolds = &mut s.manifolds;
        let points = &mut s.points;
        let sphere_cache = &mut s.bounding_spheres;
        let directions_j = &mut s.directions_j;
        for j in directions_j.iter_mut() {
            zeroed(j, nt);
        }
        for candidate in s.candidates.iter_mut() {
            let Candidate { colliders: key, sides: (s1, s2), margin, soft, torsion, mu, tran, .. } = *candidate;
            let (c1, c2) = (&world.colliders[key.0], &world.colliders[key.1]);
            let (pose1, pose2) = (collider_pose(c1), collider_pose(c2));
            let far = margin + SEPARATION_SLACK;
            // Cheap lower bounds on their distance first. Any convex pair but two boxes: a bound found at
            // an earlier step less how far the two have drifted since, then their bounding spheres' gap.
            // Two boxes: their separation along their faces' normals (parry's box test takes the largest
            // over these and the edges' axes, and finds nothing within the margin beyond it; its points
            // lie along a face or edge axis, on which they may be closer than the distance).
            let spheres = match (c1.shape().as_cuboid(), c2.shape().as_cuboid()) {
                (Some(b1), Some(b2)) => {
                    let pos12 = pose1.inv_mul(&pose2);
                    let apart = cuboid_cuboid_find_local_separating_normal_oneway(b1, b2, &pos12)
                        .0
                        .max(cuboid_cuboid_find_local_separating_normal_oneway(b2, b1, &pos12.inverse()).0);
                    if apart > far {
                        continue;
                    }
                    None
                }
                _ => {
                    let spheres = (bounding_sphere(sphere_cache, key.0, c1), bounding_sphere(sphere_cache, key.1, c2));
                    if let Some((gap, from1, from2)) = candidate.apart
                        && gap - drift(&from1, &pose1, &spheres.0) - drift(&from2, &pose2, &spheres.1) > far
                    {
                        continue;
                    }
                    Some(spheres)
                }
            };
            let pos12 = pose1.inv_mul(&pose2);
            let both_boxes = spheres.is_none();
            if let Some((s1, s2)) = spheres {
                let apart = (pose1 * s1.center - pose2 * s2.center).length() - s1.radius - s2.radius;
                // A convex pair still apart along its last separating axis has no point within the margin.
                let apart = match candidate.separating_axis {
                    Some(axis) if apart <= far => apart.max(gap_along(axis, &pos12, c1.shape(), c2.shape())),
                    _ => apart,
                };
                if apart > far {
                    candidate.apart = Some((apart, pose1, pose2));
                    continue;
                }
            }
            let gains = soft.gains(h);
            // The pair's points: a cylinder's cap on a box face is MuJoCo's rim point, any other pair's
            // parry's, of which MuJoCo's collision keeps what `keep_mujocos_points` says.
            points.clear();
            if let Some(cap) = cylinder_cap_on_box_face(c1.shape(), &pose1, c2.shape(), &pose2) {
                points.push(cap);
            } else {
                manifolds.clear();
                // Every pair of the Fetch scene is of convex shapes, which the default dispatcher supports.
                let _ = DefaultQueryDispatcher.contact_manifolds(
                    &pos12,
                    c1.shape(),
                    c2.shape(),
                    margin,
                    manifolds,
                    &mut None,
                );
                if !both_boxes {
                    // Each point lies at least the distance apart along the direction GJK ended on (the
                    // contact normal, or a separating axis where the pair is beyond the margin).
                    candidate.separating_axis =
                        manifolds.first().map(|m| m.local_n1).filter(|n| n.length_squared() > 0.5);
                }
                keep_mujocos_points(manifolds, both_boxes);
                for manifold in manifolds.iter() {
                    let pose1 = manifold.subshape_pos1().map_or(pose1, |s| pose1 * *s);
                    let pose2 = manifold.subshape_pos2().map_or(pose2, |s| pose2 * *s);
                    let normal = (pose1.rotation * manifold.local_n1).normalize();
                    points.extend(manifold.points.iter().map(|point| PointContact {
                        point: (pose1 * point.local_p1 + pose2 * point.local_p2) * 0.5,
                        normal,
                        dist: point.dist,
                    }));
                }
            }
            for &PointContact { point: p, normal, dist } in points.iter() {
                if dist >= margin {
                    continue;
                }
                // MuJoCo's contact frame (`mju_makeFrame`): the first tangent is y (or z) made normal.
                let seed = if normal.y.abs() < 0.5 { Vector::Y } else { Vector::Z };
                let t1 = (seed - normal * normal.dot(seed)).normalize();
                let t2 = normal.cross(t1);
                // The Jacobians of the normal, the two tangents and (with torsion) the spin about the normal.
                let directions =
                    [(normal, Vector::ZERO), (t1, Vector::ZERO), (t2, Vector::ZERO), (Vector::ZERO, normal)];
                let count = if torsion.is_some() { 4 } else { 3 };
                for (j, &(lin, ang)) in directions_j.iter_mut().zip(&directions).take(count) {
                    j.fill(0.0);
                    add(j, s2, 1.0, lin, ang, p);
                    add(j, s1, -1.0, lin, ang, p);
                }
                let (jn, tangents) = directions_j.split_first().expect("four directions");
                let frictions = [mu, mu, torsion.unwrap_or(0.0)];
                let imp = soft.impedance(dist - margin).clamp(1e-4, 0.9999);
                let r0 = (1.0 - imp) / imp * tran * (1.0 + mu * mu);
                let rpy = (2.0 * mu * mu * r0).max(1e-12) as f64;
                for (jt, m) in tangents.iter().zip(frictions).take(count - 1) {
                    for sign in [1.0f64, -1.0] {
                        let mut j = take_row(spare, 0);
                        j.extend(jn.iter().zip(jt).map(|(a, b)| a + sign * m as f64 * b));
                        rows.push(Row::new(j, dist - margin, imp, rpy, gains, v, true));
                    }
                }
            }
        }
        // MuJoCo's primal problem (its Newton solver): the acceleration `a` minimising
        // `0.5 (a - a0)ᵀ M (a - a0) + sum 0.5 D (J a - aref)²` over the equality rows and the inequality
        // rows with `J a < aref`, `D = 1 / R`; the force of a row is `-D (J a - aref)`. `M` is
        // block-diagonal (the arm's, the object's); the cost is piecewise quadratic and convex, so Newton
        // steps with an exact line search end on the minimum.
        let rows = &*rows;
        let mt = zeroed(&mut s.mt, nt * nt);
        for r in 0..n {
            mt[r * nt..r * nt + n].copy_from_slice(&m_arm[r * n..r * n + n]);
        }
        if no > 0 {
            for k in 0..3 {
                mt[(n + k) * nt + n + k] = mass as f64;
                for c in 0..3 {
                    mt[(n + 3 + k) * nt + n + 3 + c] = inertia[k][c] as f64;
                }
            }
        }
        let mt = &*mt;
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
        let a0t = &mut s.a0t;
        a0t.clear();
        a0t.extend_from_slice(a0);
        if no > 0 {
            a0t.extend([0.0, 0.0, world.gravity.z as f64, 0.0, 0.0, 0.0]);
        }
        let a0t = &*a0t;
        let d = &mut s.d;
        d.clear();
        d.extend(rows.iter().map(|r| 1.0 / r.r));
        let mul_m = |x: &[f64], out: &mut [f64]| {
            for (r, o) in out.iter_mut().enumerate() {
                *o = dot(&mt[r * nt..(r + 1) * nt], x);
            }
        };
        let is_active = |i: usize, e: f64| !rows[i].inequality || e < 0.0;
        // Each row touches few DoFs (a block on the table only the block's six): the products below run
        // over a row's nonzero entries, which gives the same sums as the dense ones.
        // Row i's entries are `nonzero[nonzero_end[i - 1]..nonzero_end[i]]`.
        let (nonzero, nonzero_end) = (&mut s.nonzero, &mut s.nonzero_end);
        nonzero.clear();
        nonzero_end.clear();
        for r in rows {
            nonzero.extend(r.j.iter().copied().enumerate().filter(|&(_, x)| x != 0.0));
            nonzero_end.push(nonzero.len());
        }
        let entries = |i: usize| &nonzero[if i == 0 { 0 } else { nonzero_end[i - 1] }..nonzero_end[i]];
        let row_dot = |i: usize, x: &[f64]| entries(i).iter().map(|&(k, jk)| jk * x[k]).sum::<f64>();
        let (e, js) = (zeroed(&mut s.e, rows.len()), zeroed(&mut s.js, rows.len()));
        let (da, grad) = (zeroed(&mut s.da, nt), zeroed(&mut s.grad, nt));
        let a = &mut s.a;
        a.clear();
        a.extend_from_slice(a0t);
        let (step, ms) = (zeroed(&mut s.step, nt), zeroed(&mut s.ms, nt));
        // The Hessian `M + sum D Jᵀ J` over the active rows, only its lower triangle (the Cholesky
        // factorisation reads no other). The equality rows (the weld's) come first and are always
        // active: their share, summed once here, is the same at every iteration.
        let n_eq = rows.iter().take_while(|r| !r.inequality).count();
        let add_to_hessian = |h: &mut [f64], i: usize| {
            let entries = entries(i);
            for &(p, jp) in entries {
                let (row, djp) = (&mut h[p * nt..(p + 1) * nt], d[i] * jp);
                for &(q, jq) in entries.iter().take_while(|&&(q, _)| q <= p) {
                    row[q] += djp * jq;
                }
            }
        };
        let hess_eq = &mut s.hess_eq;
        hess_eq.clear();
        hess_eq.extend_from_slice(mt);
        for i in 0..n_eq {
            add_to_hessian(hess_eq, i);
        }
        let hess = &mut s.hess;
        zeroed(&mut hess.l, nt * nt);
        hess.n = nt;
        let active = &mut s.active;
        active.clear();
        active.resize(rows.len(), false);
        let mut full_step = false;
        for _ in 0..NEWTON_ITERATIONS {
            for (i, ei) in e.iter_mut().enumerate() {
                *ei = row_dot(i, a) - rows[i].aref;
            }
            // A full Newton step on the piece of the cost where the rows it took as active are the
            // active ones ends on that piece's minimum: if they still are, it is the cost's.
            if full_step && (0..rows.len()).all(|i| is_active(i, e[i]) == active[i]) {
                break;
            }
            for (i, flag) in active.iter_mut().enumerate() {
                *flag = is_active(i, e[i]);
            }
            for ((d, x), y) in da.iter_mut().zip(a.iter()).zip(a0t) {
                *d = x - y;
            }
            mul_m(da, grad);
            hess.l.copy_from_slice(hess_eq);
            for i in 0..rows.len() {
                if !active[i] {
                    continue;
                }
                for &(p, jp) in entries(i) {
                    grad[p] += d[i] * e[i] * jp;
                }
                if i >= n_eq {
                    add_to_hessian(&mut hess.l, i);
                }
            }
            for (s, g) in step.iter_mut().zip(grad.iter()) {
                *s = -g;
            }
            if !hess.factor() {
                return None;
            }
            hess.solve(step);
            // Exact line search on the piecewise quadratic: 1-D Newton from alpha = 1.
            for (i, j) in js.iter_mut().enumerate() {
                *j = row_dot(i, step);
            }
            mul_m(step, ms);
            let (sms, das) = (dot(step, ms), dot(da, ms));
            let mut alpha = 1.0f64;
            for _ in 0..20 {
                let (mut d1, mut d2) = (das + alpha * sms, sms);
                for i in 0..rows.len() {
                    let ei = e[i] + alpha * js[i];
                    if is_active(i, ei) {
                        d1 += d[i] * ei * js[i];
                        d2 += d[i] * js[i] * js[i];
                    }
                }
                let next = alpha - d1 / d2;
                if (next - alpha).abs() <= 1e-12 * alpha.abs().max(1.0) {
                    alpha = next;
                    break;
                }
                alpha = next;
            }
            full_step = (alpha - 1.0).abs() <= 1e-9;
            let mut moved = 0.0f64;
            for (x, s) in a.iter_mut().zip(step.iter()) {
                *x += alpha * s;
                moved = moved.max((alpha * s).abs());
            }
            if moved <= 1e-10 * (1.0 + a.iter().fold(0.0f64, |m, x| m.max(x.abs()))) {
                break;
            }
        }
        let acc = &mut s.acc;
        acc.clear();
        acc.extend(a.iter().zip(a0t).map(|(x, y)| x - y));
        let mut object_acc = [0.0f32; 6];
        for k in 0..no {
            object_acc[k] = acc[n + k] as f32;
        }
        acc.truncate(n);
        Some(object_acc)
    }
}
