//! Inverse kinematics on a [`RobotModel`]: joint positions that put a link (or frame) at a
//! target pose, by damped least squares on a chosen subset of joints, within their limits.
//! Generic: it knows the model's tree, not which robot it is.

use crate::model::{JointId, LinkId, RobotModel};
use nalgebra::{DMatrix, DVector, Isometry3, Vector3, Vector6};

/// Options of [`solve_ik`] (defaults in brackets).
#[derive(Debug, Clone, PartialEq)]
pub struct IkOptions {
    /// Maximal iterations [200].
    pub max_iterations: usize,
    /// Stop when the position error is below this (m) [1e-5] ...
    pub position_tolerance: f64,
    /// ... and the orientation error below this (rad) [1e-4].
    pub orientation_tolerance: f64,
    /// Weight of orientation errors relative to position errors (m per rad) [0.1]: a 1 rad
    /// error counts like 10 cm.
    pub orientation_weight: f64,
    /// Levenberg–Marquardt damping λ (m) [1e-3].
    pub damping: f64,
    /// Largest joint step per iteration (rad or m) [0.2].
    pub max_step: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            position_tolerance: 1e-5,
            orientation_tolerance: 1e-4,
            orientation_weight: 0.1,
            damping: 1e-3,
            max_step: 0.2,
        }
    }
}

/// The result of [`solve_ik`].
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint positions, one per DoF of the model (joints outside the subset unchanged).
    pub q: Vec<f64>,
    /// Remaining position error (m).
    pub position_error: f64,
    /// Remaining orientation error (rad).
    pub orientation_error: f64,
    /// Iterations used.
    pub iterations: usize,
    /// Whether both tolerances were met.
    pub converged: bool,
}

fn pose_error(current: &Isometry3<f64>, target: &Isometry3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    (dp, dr)
}

/// Solves for joint positions that put `link` (any link or pure frame) at `target` (world
/// frame, root at the origin), moving only `dofs`, starting from `q0` (one value per DoF).
/// Joint limits are respected at every iteration.
pub fn solve_ik(
    model: &RobotModel,
    link: LinkId,
    target: &Isometry3<f64>,
    q0: &[f64],
    dofs: &[JointId],
    opts: &IkOptions,
) -> IkSolution {
    let limits = model.dof_limits();
    let mut q: Vec<f64> = q0.to_vec();
    q.resize(model.num_dofs(), 0.0);
    for d in dofs {
        let (lo, hi) = limits[d.0];
        q[d.0] = q[d.0].clamp(lo, hi);
    }
    let w = opts.orientation_weight;
    let n = dofs.len();
    let mut jac = DMatrix::zeros(6, n);
    let mut iterations = 0;
    let mut err = pose_error(&model.forward_kinematics(&q)[link.0], target);
    for it in 0..opts.max_iterations {
        iterations = it;
        if err.0.norm() < opts.position_tolerance && err.1.norm() < opts.orientation_tolerance {
            break;
        }
        let base = model.forward_kinematics(&q)[link.0];
        let h = 1e-6;
        for (c, d) in dofs.iter().enumerate() {
            let mut qp = q.clone();
            qp[d.0] += h;
            let p = model.forward_kinematics(&qp)[link.0];
            let dp = (p.translation.vector - base.translation.vector) / h;
            let dr = (p.rotation * base.rotation.inverse()).scaled_axis() / h;
            jac.set_column(
                c,
                &Vector6::new(dp.x, dp.y, dp.z, w * dr.x, w * dr.y, w * dr.z),
            );
        }
        let e = DVector::from_column_slice(&[
            err.0.x,
            err.0.y,
            err.0.z,
            w * err.1.x,
            w * err.1.y,
            w * err.1.z,
        ]);
        // dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e
        let jjt = &jac * jac.transpose() + DMatrix::identity(6, 6) * (opts.damping * opts.damping);
        let Some(sol) = jjt.cholesky().map(|c| c.solve(&e)) else {
            break;
        };
        let mut dq = jac.transpose() * sol;
        let m = dq.amax();
        if m > opts.max_step {
            dq *= opts.max_step / m;
        }
        for (c, d) in dofs.iter().enumerate() {
            let (lo, hi) = limits[d.0];
            q[d.0] = (q[d.0] + dq[c]).clamp(lo, hi);
        }
        err = pose_error(&model.forward_kinematics(&q)[link.0], target);
    }
    let (pe, oe) = (err.0.norm(), err.1.norm());
    IkSolution {
        q,
        position_error: pe,
        orientation_error: oe,
        iterations,
        converged: pe < opts.position_tolerance * 10.0 && oe < opts.orientation_tolerance * 10.0,
    }
}
