//! MuJoCo's soft constraints and their solve, independent of any robot.
//!
//! A robot in joint space (the Fetch arm, with the object's six DoFs beside it) writes its constraints
//! as [`Row`]s: a Jacobian over its DoFs, MuJoCo's reference acceleration `aref = -b J v - k d r` and
//! regulariser `R = (1 - d) / d diagApprox`, from a [`SoftConstraint`] (`solref`, `solimp`). The
//! [`PrimalSolver`] then finds the constrained acceleration as MuJoCo's Newton solver does, by
//! minimising its primal cost; [`Cholesky`] factors the matrices on the way.
//!
//! The steps, as `mj_step` takes them with the Euler integrator:
//! 1. the joint-space inertia `M` (armature included) and the smooth force `F` (the robot's);
//! 2. the unconstrained acceleration `a0 = M⁻¹ F` ([`Cholesky`]);
//! 3. the constraint rows ([`Row::new`], [`SoftConstraint::gains`], [`SoftConstraint::impedance`],
//!    [`regulariser`]);
//! 4. the constrained acceleration `a` ([`PrimalSolver::minimise`]);
//! 5. the velocity update `v⁺ = v + h (M + h D)⁻¹ (F + M (a - a0))`, implicit in the joint damping `D`,
//!    and the positions `q⁺ = q + h v⁺` (the robot's).

mod cholesky;
mod newton;

pub(crate) use cholesky::Cholesky;
pub(crate) use newton::PrimalSolver;

/// A MuJoCo soft-constraint setting: `solref = (timeconst, dampratio)` and
/// `solimp = (dmin, dmax, width, midpoint, power)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftConstraint {
    /// `solref`: time constant (s) and damping ratio.
    pub solref: [f32; 2],
    /// `solimp`: impedance at zero error, impedance from `width` on, width (m or rad), midpoint, power.
    pub solimp: [f32; 5],
}

impl SoftConstraint {
    /// MuJoCo's default, which the Fetch weld (`fetch/shared.xml`: `solref="0.02 1"`,
    /// `solimp="0.9 0.95 0.001"`) and the arm's joint limits (no `solreflimit` set) both use.
    pub const MUJOCO_DEFAULT: SoftConstraint =
        SoftConstraint { solref: [0.02, 1.0], solimp: [0.9, 0.95, 0.001, 0.5, 2.0] };

    /// MuJoCo's reference-acceleration gains `(k, b)` in steps of `h` seconds, for `aref = -b J v - k d r`
    /// (`mj_makeImpedance`: the time constant no shorter than `2 h`, its `refsafe`).
    pub(crate) fn gains(&self, h: f32) -> (f32, f32) {
        let [timeconst, dampratio] = self.solref;
        let tau = timeconst.max(2.0 * h);
        let dmax = self.solimp[1].clamp(MIN_IMPEDANCE, MAX_IMPEDANCE);
        (1.0 / (dmax * dmax * tau * tau * dampratio * dampratio), 2.0 / (dmax * tau))
    }

    /// MuJoCo's impedance `d` at error `r` (`getimpedance` in `engine_core_constraint.c`), with `dmin`
    /// and `dmax` first held within MuJoCo's `[mjMINIMP, mjMAXIMP]` = `[0.0001, 0.9999]` as its
    /// `getsolparam` holds them (the half-cheetah's `solimp` starts at 0).
    pub fn impedance(&self, r: f32) -> f32 {
        let [dmin, dmax, width, mid, power] = self.solimp;
        let (dmin, dmax) = (dmin.clamp(MIN_IMPEDANCE, MAX_IMPEDANCE), dmax.clamp(MIN_IMPEDANCE, MAX_IMPEDANCE));
        let x = r.abs() / width;
        if x >= 1.0 || width <= 0.0 {
            return dmax;
        }
        let y = if x <= mid {
            x.powf(power) / mid.powf(power - 1.0)
        } else {
            1.0 - (1.0 - x).powf(power) / (1.0 - mid).powf(power - 1.0)
        };
        dmin + y * (dmax - dmin)
    }
}

/// MuJoCo's `mjMINIMP` and `mjMAXIMP`: the impedance of any row lies between them.
pub(crate) const MIN_IMPEDANCE: f32 = 1e-4;
pub(crate) const MAX_IMPEDANCE: f32 = 0.9999;

/// One row of MuJoCo's constraint problem.
#[derive(Debug, Clone)]
pub(crate) struct Row {
    /// The Jacobian over the problem's DoFs.
    pub(crate) j: Vec<f64>,
    /// MuJoCo's reference acceleration `-b J v - k d r`.
    pub(crate) aref: f64,
    /// MuJoCo's regulariser `(1 - d) / d diagApprox`.
    pub(crate) r: f64,
    /// An inequality (a limit or a contact's pyramid edge), active while it pushes; else an equality.
    pub(crate) inequality: bool,
}

impl Row {
    /// The row of Jacobian `j` at velocities `v`: error `err` at impedance `imp`, regulariser `r`, and
    /// its softness's [`SoftConstraint::gains`] `(k, b)`.
    pub(crate) fn new(j: Vec<f64>, err: f32, imp: f32, r: f64, (k, b): (f32, f32), v: &[f64], inequality: bool) -> Row {
        let vel: f64 = j.iter().zip(v).map(|(a, b)| a * b).sum();
        let aref = -(b as f64) * vel - (k * imp * err) as f64;
        Row { j, aref, r, inequality }
    }
}

/// MuJoCo's regulariser `(1 - d) / d diagApprox` of a row at impedance `imp`.
pub(crate) fn regulariser(imp: f32, diag_approx: f32) -> f64 {
    ((1.0 - imp) / imp * diag_approx) as f64
}

/// One contact point of MuJoCo's pyramidal friction cone (`mjCONE_PYRAMIDAL`, its default): two rows
/// per friction direction `t` of coefficient `mu_t`, the cone's edges `J_n ± mu_t J_t`, each an
/// inequality with the normal's error and impedance and MuJoCo's edge regulariser
/// `2 mu² (1 - d) / d tran (1 + mu²)` (`mj_makeImpedance` at `impratio` 1; `mu` the sliding friction,
/// `tran` the two bodies' translational `body_invweight0` summed).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PyramidContact {
    /// Signed distance between the surfaces (negative in penetration).
    pub(crate) dist: f32,
    /// The pair's margin: the contact is active below it, and its error is `dist - margin`.
    pub(crate) margin: f32,
    /// The pair's `solref` and `solimp`.
    pub(crate) soft: SoftConstraint,
    /// The pair's sliding friction coefficient.
    pub(crate) mu: f32,
    /// The sum of the two bodies' translational `body_invweight0`.
    pub(crate) tran: f32,
    /// `soft`'s [`SoftConstraint::gains`] at the step's length.
    pub(crate) gains: (f32, f32),
}

impl PyramidContact {
    /// Pushes the edges of the normal Jacobian `jn` with each of `tangents` (a direction's Jacobian and
    /// its friction coefficient), at velocities `v`, their Jacobians taken from `spare`.
    pub(crate) fn push_rows<'a>(
        &self,
        jn: &[f64],
        tangents: impl Iterator<Item = (&'a [f64], f32)>,
        v: &[f64],
        rows: &mut Vec<Row>,
        spare: &mut Vec<Vec<f64>>,
    ) {
        let PyramidContact { dist, margin, soft, mu, tran, gains } = *self;
        let imp = soft.impedance(dist - margin).clamp(MIN_IMPEDANCE, MAX_IMPEDANCE);
        let r0 = (1.0 - imp) / imp * tran * (1.0 + mu * mu);
        let rpy = (2.0 * mu * mu * r0).max(1e-12) as f64;
        for (jt, m) in tangents {
            for sign in [1.0f64, -1.0] {
                let mut j = take_row(spare, 0);
                j.extend(jn.iter().zip(jt).map(|(a, b)| a + sign * m as f64 * b));
                rows.push(Row::new(j, dist - margin, imp, rpy, gains, v, true));
            }
        }
    }
}

/// A zeroed row of length `n`, reusing a spare one's storage.
pub(crate) fn take_row(spare: &mut Vec<Vec<f64>>, n: usize) -> Vec<f64> {
    let mut j = spare.pop().unwrap_or_default();
    zeroed(&mut j, n);
    j
}

/// `buffer` as `n` zeros.
pub(crate) fn zeroed(buffer: &mut Vec<f64>, n: usize) -> &mut Vec<f64> {
    buffer.clear();
    buffer.resize(n, 0.0);
    buffer
}

/// The dot product of two slices.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>()
}
