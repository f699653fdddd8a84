//! Reduced-coordinate dynamics of the *carrier chain*: the serial joints from the robot's root
//! to its base link (for the hand: the arm's 6 joints and the wrist's 2, ending at the palm).
//!
//! Why our own model: rapier rebuilds and factorises every multibody's dense mass matrix at
//! every substep (cost ~ links × DoF²), so a 30-DoF hand+arm multibody runs at ~1,000 steps/s.
//! Simulating the fingers as separate small multibodies carried by the palm is ~10× faster, but
//! then the arm and wrist are not rapier joints and their dynamics must be integrated here
//! (ARCHITECTURE.md, "Simulation"). This module is backend-free: it knows rigid-body dynamics of
//! a serial chain (recursive Newton–Euler in the world frame), PD servos, torque commands, joint
//! damping, armature, limits, gravity compensation and external wrenches, nothing of rapier.
//!
//! Integration is semi-implicit Euler with implicit PD stiffness and damping:
//! `(M + h(D + K_d) + h² K_p) q̇' = M q̇ + h (τ − b(q, q̇) − K_p (q − q*))`, `q' = q + h q̇'`,
//! which is unconditionally stable for any gains (K_p, K_d only on position-controlled joints).
//!
//! Units: SI; every vector is in the world frame unless its name says otherwise.

use crate::model::{JointId, JointKind, RobotModel};
use crate::simulator::CommandMode;
use crate::{Result, SimError};
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Point3, Unit, Vector3, Vector6};

/// One movable joint of the chain and the rigid body it moves (all links up to the next
/// movable joint, merged).
#[derive(Debug, Clone)]
struct Stage {
    /// Pose of the joint frame in the previous stage's body frame at zero position.
    origin: Isometry3<f64>,
    /// Joint kind (revolute/continuous/prismatic).
    kind: JointKind,
    /// Unit axis in the joint frame.
    axis: Unit<Vector3<f64>>,
    /// The model DoF this joint is.
    dof: JointId,
    /// Mass (kg) of the merged body.
    mass: f64,
    /// Centre of mass in the body (= joint) frame.
    com: Vector3<f64>,
    /// Inertia about the centre of mass, body frame (kg·m²).
    inertia: Matrix3<f64>,
    kp: f64,
    kd: f64,
    damping: f64,
    armature: f64,
    lower: f64,
    upper: f64,
    effort: f64,
}

/// A force applied to a point of a stage's body.
#[derive(Debug, Clone, Copy)]
struct PointForce {
    stage: usize,
    force: Vector3<f64>,
    point: Point3<f64>,
}

/// The carrier chain's state and dynamics. See the module docs.
#[derive(Debug, Clone)]
pub struct Carrier {
    stages: Vec<Stage>,
    /// Pose of the base link's frame in the last stage's body frame (folded fixed joints).
    base_offset: Isometry3<f64>,
    /// Joint positions (rad or m), one per stage.
    pub q: DVector<f64>,
    /// Joint velocities.
    pub qd: DVector<f64>,
    modes: Vec<CommandMode>,
    commands: Vec<f64>,
    gravity: Vector3<f64>,
    gravity_compensation: bool,
    /// Extra static loads compensated with gravity: (mass, COM in base-link frame).
    carried_masses: Vec<(f64, Vector3<f64>)>,
    external: Vec<PointForce>,
    // Workspace, sized at build: no allocation per step.
    ws: Workspace,
}

#[derive(Debug, Clone)]
struct Workspace {
    pose: Vec<Isometry3<f64>>,
    axis_w: Vec<Vector3<f64>>,
    omega: Vec<Vector3<f64>>,
    alpha: Vec<Vector3<f64>>,
    acc: Vec<Vector3<f64>>,
    /// Per stage at `pose` (see [`Carrier::update_body_terms`]): the centre of mass's offset
    /// from the stage origin and the inertia about the centre of mass, both world-aligned, and
    /// the composite spatial inertia of this stage's body and all after it, about the world
    /// origin; valid when `body_terms_ok`.
    com_w: Vec<Vector3<f64>>,
    inertia_w: Vec<Matrix3<f64>>,
    composite: Vec<SpatialInertia>,
    body_terms_ok: bool,
    tau: DVector<f64>,
    /// Mass matrix at the start of the step (armature included).
    mass: DMatrix<f64>,
    /// The mass matrix at the start of the step, then (once `base_inverse_inertia` asked for
    /// it: every few steps, so not factorised every step) its Cholesky factor (lower), valid
    /// when `chol_ok`.
    chol: DMatrix<f64>,
    chol_ok: bool,
    /// Whether `minv_jt` and `inv_inertia` are those of the last step's `chol` and `jac`.
    inv_inertia_fresh: bool,
    /// The implicit integration system `M + h(D + K_d) + h² K_p` of the last step, factorised.
    sys: DMatrix<f64>,
    sys_ok: bool,
    rhs: DVector<f64>,
    bias: DVector<f64>,
    /// Base Jacobian at the start of the step (6×n, linear rows first).
    jac: nalgebra::OMatrix<f64, nalgebra::U6, nalgebra::Dyn>,
    /// `M⁻¹ Jᵀ` (n×6) and `J M⁻¹ Jᵀ` (6×6) at the start of the step, when
    /// `inv_inertia_fresh`.
    minv_jt: nalgebra::OMatrix<f64, nalgebra::Dyn, nalgebra::U6>,
    inv_inertia: nalgebra::Matrix6<f64>,
    /// One column of scratch (n).
    col: Vec<f64>,
    /// The joint positions `pose` and `axis_w` were computed at (`q` is public, so the poses
    /// are known fresh only by comparing): a step's forward kinematics at the start is the
    /// one that ended the last step or the last `apply_base_impulse`.
    fk_q: Vec<f64>,
}

/// A rigid body's (or a composite's) spatial inertia about the world origin `O`: mass `m`,
/// first moment `h = m c` (`c` the centre of mass) and rotational inertia about `O`,
/// `ī = I_c − m [c]×²`. Bodies' inertias about one point add, which is what makes the
/// composite-rigid-body mass matrix a sum (Featherstone, *Rigid Body Dynamics Algorithms*, §6.2).
#[derive(Debug, Clone, Copy, Default)]
struct SpatialInertia {
    m: f64,
    h: Vector3<f64>,
    ibar: Matrix3<f64>,
}

impl SpatialInertia {
    fn of_body(m: f64, c: &Vector3<f64>, inertia_c: &Matrix3<f64>) -> Self {
        let cx = c.cross_matrix();
        SpatialInertia {
            m,
            h: c * m,
            ibar: inertia_c - cx * cx * m,
        }
    }

    /// The momentum (linear, angular about `O`) of the body moving with the twist `(v, ω)`
    /// (`v` the velocity of the point at `O`): `(m v − h × ω, h × v + ī ω)`.
    fn momentum(&self, v: &Vector3<f64>, w: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (
            v * self.m - self.h.cross(w),
            self.h.cross(v) + self.ibar * w,
        )
    }
}

/// In-place Cholesky factorisation `A = Uᵀ U` of a symmetric positive-definite matrix, `U`
/// upper triangular, into the upper triangle (the strict lower triangle is left as it was and
/// never read). Returns `false` if `A` is not positive definite. (n ≤ ~10 here: a dense
/// hand-written loop is faster than any general routine and allocates nothing; the upper
/// factor of a column-major matrix keeps every inner product on two contiguous columns.)
fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    let s = a.as_mut_slice();
    for j in 0..n {
        // Column j of U above the diagonal: U[i, j] = (A[i, j] − U[..i, i]·U[..i, j]) / U[i, i].
        for i in 0..j {
            let (head, col_j) = s.split_at_mut(j * n);
            let col_i = &head[i * n..i * n + i];
            let dot: f64 = col_i.iter().zip(&col_j[..i]).map(|(x, y)| x * y).sum();
            col_j[i] = (col_j[i] - dot) / head[i * n + i];
        }
        let col_j = &mut s[j * n..j * n + j + 1];
        let d = col_j[j] - col_j[..j].iter().map(|x| x * x).sum::<f64>();
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        col_j[j] = d.sqrt();
    }
    true
}

/// Solves `Uᵀ U x = b` in place given the factor from [`cholesky_in_place`].
fn cholesky_solve(u: &DMatrix<f64>, b: &mut [f64]) {
    let n = u.nrows();
    let s = u.as_slice();
    // Uᵀ y = b: row i of Uᵀ is column i of U.
    for i in 0..n {
        let col = &s[i * n..i * n + i + 1];
        let dot: f64 = col[..i].iter().zip(&b[..i]).map(|(x, y)| x * y).sum();
        b[i] = (b[i] - dot) / col[i];
    }
    // U x = y, column by column from the last.
    for i in (0..n).rev() {
        let col = &s[i * n..i * n + i + 1];
        let x = b[i] / col[i];
        b[i] = x;
        for (bk, u) in b[..i].iter_mut().zip(&col[..i]) {
            *bk -= u * x;
        }
    }
}

impl Carrier {
    /// Builds the chain from the model's root to `base` (a link id). Fixed joints are folded;
    /// links hanging off the chain must be attached by fixed joints only (merged into the chain).
    /// `exclude` lists joints (model joint indices) whose subtrees are simulated elsewhere and so
    /// are not part of the chain's bodies (the branches from the base link).
    pub fn new(
        model: &RobotModel,
        base: crate::LinkId,
        gravity: Vector3<f64>,
        gravity_compensation: bool,
    ) -> Result<Self> {
        // Path of joints from the root to the base.
        let mut path = Vec::new();
        let mut cur = base;
        while let Some(j) = model.links[cur.0].parent_joint {
            path.push(j);
            cur = model.joints[j].parent;
        }
        path.reverse();
        let on_path: std::collections::HashSet<usize> = path.iter().copied().collect();

        let mut stages: Vec<Stage> = Vec::new();
        // Pose of the current joint frame in the current stage's body frame, accumulated over
        // fixed joints.
        let mut pending = Isometry3::identity();
        // Accumulator for the current body's mass properties (in the stage body frame).
        let mut acc_mass: Vec<(f64, Vector3<f64>, Matrix3<f64>)> = Vec::new();
        let flush = |stage: Option<&mut Stage>,
                     acc: &mut Vec<(f64, Vector3<f64>, Matrix3<f64>)>| {
            if let Some(s) = stage {
                let (m, c, i) = combine(acc);
                s.mass = m;
                s.com = c;
                s.inertia = i;
            }
            acc.clear();
        };
        // Walk: root link, then each joint on the path.
        let mut link = model.root;
        let add_link_mass = |link: crate::LinkId,
                             frame: &Isometry3<f64>,
                             acc: &mut Vec<(f64, Vector3<f64>, Matrix3<f64>)>|
         -> Result<()> {
            // The link itself and everything attached to it by fixed joints off the path.
            let mut stack = vec![(link, *frame)];
            while let Some((l, t)) = stack.pop() {
                if let Some(inr) = &model.links[l.0].inertial {
                    let pose = t * inr.origin;
                    let r = pose.rotation.to_rotation_matrix();
                    acc.push((
                        inr.mass,
                        pose.translation.vector,
                        r.matrix() * inr.inertia * r.matrix().transpose(),
                    ));
                }
                for &cj in &model.links[l.0].child_joints {
                    let joint = &model.joints[cj];
                    if on_path.contains(&cj) || l == base {
                        continue;
                    }
                    if joint.kind.is_movable() {
                        return Err(SimError::BadScene {
                            message: format!(
                                "the chain from the root to the base link `{}` branches at link `{}` (movable joint `{}`); choose a base link where the branches start",
                                model.links[base.0].name, model.links[l.0].name, joint.name
                            ),
                        });
                    }
                    stack.push((joint.child, t * joint.origin));
                }
            }
            Ok(())
        };
        // Root body is fixed: its mass does not matter; skip it.
        let _ = link;
        for &j in &path {
            let joint = &model.joints[j];
            link = joint.child;
            if joint.kind.is_movable() {
                flush(stages.last_mut(), &mut acc_mass);
                let lim = joint.limits.expect("movable joints have limits");
                let dof = joint.dof.expect("movable joints have a dof");
                stages.push(Stage {
                    origin: pending * joint.origin,
                    kind: joint.kind,
                    axis: joint.axis,
                    dof,
                    mass: 0.0,
                    com: Vector3::zeros(),
                    inertia: Matrix3::zeros(),
                    kp: joint.servo.kp,
                    kd: joint.servo.kd,
                    damping: joint.damping,
                    armature: joint.servo.armature,
                    lower: lim.lower,
                    upper: lim.upper,
                    effort: lim.effort,
                });
                pending = Isometry3::identity();
                if link != base {
                    add_link_mass(link, &Isometry3::identity(), &mut acc_mass)?;
                } else if let Some(inr) = &model.links[link.0].inertial {
                    let r = inr.origin.rotation.to_rotation_matrix();
                    acc_mass.push((
                        inr.mass,
                        inr.origin.translation.vector,
                        r.matrix() * inr.inertia * r.matrix().transpose(),
                    ));
                }
            } else {
                pending *= joint.origin;
                if !stages.is_empty() {
                    if link != base {
                        add_link_mass(link, &pending, &mut acc_mass)?;
                    } else if let Some(inr) = &model.links[link.0].inertial {
                        let pose = pending * inr.origin;
                        let r = pose.rotation.to_rotation_matrix();
                        acc_mass.push((
                            inr.mass,
                            pose.translation.vector,
                            r.matrix() * inr.inertia * r.matrix().transpose(),
                        ));
                    }
                }
            }
        }
        flush(stages.last_mut(), &mut acc_mass);
        let n = stages.len();
        for s in &stages {
            if s.mass + s.armature <= 0.0 {
                return Err(SimError::BadScene {
                    message: format!(
                        "carrier joint `{}` moves no mass and has no armature: its dynamics are singular",
                        model.dof(s.dof).name
                    ),
                });
            }
        }
        let ws = Workspace {
            pose: vec![Isometry3::identity(); n],
            axis_w: vec![Vector3::zeros(); n],
            omega: vec![Vector3::zeros(); n],
            alpha: vec![Vector3::zeros(); n],
            acc: vec![Vector3::zeros(); n],
            com_w: vec![Vector3::zeros(); n],
            inertia_w: vec![Matrix3::zeros(); n],
            composite: vec![SpatialInertia::default(); n],
            body_terms_ok: false,
            tau: DVector::zeros(n),
            mass: DMatrix::zeros(n, n),
            chol: DMatrix::zeros(n, n),
            chol_ok: false,
            inv_inertia_fresh: false,
            sys: DMatrix::zeros(n, n),
            sys_ok: false,
            rhs: DVector::zeros(n),
            bias: DVector::zeros(n),
            jac: nalgebra::OMatrix::<f64, nalgebra::U6, nalgebra::Dyn>::zeros(n),
            minv_jt: nalgebra::OMatrix::<f64, nalgebra::Dyn, nalgebra::U6>::zeros(n),
            inv_inertia: nalgebra::Matrix6::zeros(),
            col: vec![0.0; n],
            // NaN never equals: the first forward kinematics runs.
            fk_q: vec![f64::NAN; n],
        };
        let mut c = Carrier {
            stages,
            base_offset: pending,
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            modes: vec![CommandMode::Position; n],
            commands: vec![0.0; n],
            gravity,
            gravity_compensation,
            carried_masses: Vec::new(),
            external: Vec::new(),
            ws,
        };
        c.forward_kinematics();
        Ok(c)
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.stages.len()
    }

    /// Whether the chain has no joints.
    pub fn is_empty(&self) -> bool {
        self.stages.is_empty()
    }

    /// The model DoF of stage `i`.
    pub fn dof(&self, i: usize) -> JointId {
        self.stages[i].dof
    }

    /// Sets positions (clamped into limits) and zero velocities.
    pub fn set_state(&mut self, q: &[f64]) {
        for (i, s) in self.stages.iter().enumerate() {
            self.q[i] = q[i].clamp(s.lower, s.upper);
            self.commands[i] = if self.modes[i] == CommandMode::Position {
                self.q[i]
            } else {
                0.0
            };
        }
        self.qd.fill(0.0);
        self.forward_kinematics();
    }

    /// Sets stage `i`'s command.
    pub fn set_command(&mut self, i: usize, mode: CommandMode, value: f64) {
        self.modes[i] = mode;
        self.commands[i] = value;
    }

    /// Declares masses carried by the base link (kg, COM in the base-link frame) whose weight
    /// gravity compensation should cancel (the branches' links).
    pub fn set_carried_masses(&mut self, masses: Vec<(f64, Vector3<f64>)>) {
        self.carried_masses = masses;
    }

    /// Adds a force (N) at a world point (m) on stage `i`'s body, kept until cleared.
    pub fn add_external_force(&mut self, i: usize, force: Vector3<f64>, point: Point3<f64>) {
        self.external.push(PointForce {
            stage: i,
            force,
            point,
        });
    }

    /// Removes all external forces.
    pub fn clear_external_forces(&mut self) {
        self.external.clear();
    }

    /// World pose of stage `i`'s body frame (valid after the last update).
    pub fn stage_pose(&self, i: usize) -> Isometry3<f64> {
        self.ws.pose[i]
    }

    /// World pose of the base link.
    pub fn base_pose(&self) -> Isometry3<f64> {
        match self.ws.pose.last() {
            Some(p) => p * self.base_offset,
            None => self.base_offset,
        }
    }

    /// World twist (linear velocity of `point`, angular velocity) of stage `i`'s body.
    pub fn stage_twist(&self, i: usize, point: &Point3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let mut v = Vector3::zeros();
        let mut w = Vector3::zeros();
        for k in 0..=i {
            let a = self.ws.axis_w[k];
            let o = self.ws.pose[k].translation.vector;
            match self.stages[k].kind {
                JointKind::Prismatic => v += a * self.qd[k],
                _ => {
                    w += a * self.qd[k];
                    v += a.cross(&(point.coords - o)) * self.qd[k];
                }
            }
        }
        (v, w)
    }

    /// World twist of the base link's frame origin.
    pub fn base_twist(&self) -> (Vector3<f64>, Vector3<f64>) {
        match self.stages.len() {
            0 => (Vector3::zeros(), Vector3::zeros()),
            n => self.stage_twist(n - 1, &Point3::from(self.base_pose().translation.vector)),
        }
    }

    fn forward_kinematics(&mut self) {
        if self.ws.fk_q.as_slice() == self.q.as_slice() {
            return;
        }
        self.ws.fk_q.copy_from_slice(self.q.as_slice());
        self.ws.body_terms_ok = false;
        let mut parent = Isometry3::identity();
        for (i, s) in self.stages.iter().enumerate() {
            let joint_frame = parent * s.origin;
            self.ws.axis_w[i] = joint_frame.rotation * s.axis.into_inner();
            let motion = match s.kind {
                JointKind::Prismatic => Isometry3::from_parts(
                    (s.axis.into_inner() * self.q[i]).into(),
                    Default::default(),
                ),
                _ => Isometry3::from_parts(
                    Default::default(),
                    nalgebra::UnitQuaternion::from_axis_angle(&s.axis, self.q[i]),
                ),
            };
            self.ws.pose[i] = joint_frame * motion;
            parent = self.ws.pose[i];
        }
    }

    /// The bodies' world-frame terms at the current poses, once per forward kinematics (both
    /// the Newton–Euler pass and the mass matrix read them): centre-of-mass offsets, inertias
    /// about the centres of mass and the composite spatial inertias (see [`Workspace`]).
    fn update_body_terms(&mut self) {
        if self.ws.body_terms_ok {
            return;
        }
        let n = self.stages.len();
        let mut after = SpatialInertia::default();
        for i in (0..n).rev() {
            let s = &self.stages[i];
            let pose = &self.ws.pose[i];
            let rot = pose.rotation.to_rotation_matrix();
            let c = rot * s.com;
            let iw = rot.matrix() * s.inertia * rot.matrix().transpose();
            self.ws.com_w[i] = c;
            self.ws.inertia_w[i] = iw;
            let body = SpatialInertia::of_body(s.mass, &(pose.translation.vector + c), &iw);
            after = SpatialInertia {
                m: after.m + body.m,
                h: after.h + body.h,
                ibar: after.ibar + body.ibar,
            };
            self.ws.composite[i] = after;
        }
        self.ws.body_terms_ok = true;
    }

    /// Recursive Newton–Euler: the joint torques that produce zero joint accelerations at the
    /// current positions and velocities, with the user's point forces, the wrench `(force,
    /// torque about the base origin)` exerted on the last body and, if `gravity`, gravity, into
    /// `ws.tau`. Needs [`Carrier::update_body_terms`].
    fn rnea(&mut self, gravity: bool, (ef, et): (&Vector3<f64>, &Vector3<f64>)) {
        debug_assert!(
            self.ws.body_terms_ok,
            "rnea needs the body terms of these poses"
        );
        let n = self.stages.len();
        let g = if gravity {
            self.gravity
        } else {
            Vector3::zeros()
        };
        let (mut w_p, mut al_p, mut acc_p) = (Vector3::zeros(), Vector3::zeros(), -g);
        let mut o_p = Vector3::zeros();
        for i in 0..n {
            let s = &self.stages[i];
            let a = self.ws.axis_w[i];
            let o = self.ws.pose[i].translation.vector;
            let qd = self.qd[i];
            let r = o - o_p;
            let mut acc = acc_p + al_p.cross(&r) + w_p.cross(&w_p.cross(&r));
            let (w, al);
            match s.kind {
                JointKind::Prismatic => {
                    w = w_p;
                    al = al_p;
                    acc += 2.0 * w_p.cross(&(a * qd));
                }
                _ => {
                    w = w_p + a * qd;
                    al = al_p + w_p.cross(&(a * qd));
                }
            }
            self.ws.omega[i] = w;
            self.ws.alpha[i] = al;
            self.ws.acc[i] = acc;
            (w_p, al_p, acc_p, o_p) = (w, al, acc, o);
        }
        // Backward pass.
        let (mut f_c, mut n_c, mut o_c) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        for i in (0..n).rev() {
            let s = &self.stages[i];
            let o = self.ws.pose[i].translation.vector;
            let c = self.ws.com_w[i];
            let iw = &self.ws.inertia_w[i];
            let (w, al) = (self.ws.omega[i], self.ws.alpha[i]);
            let acc_c = self.ws.acc[i] + al.cross(&c) + w.cross(&w.cross(&c));
            let big_f = acc_c * s.mass;
            let big_n = iw * al + w.cross(&(iw * w));
            let mut f = big_f + f_c;
            let mut m = big_n + c.cross(&big_f) + n_c + (o_c - o).cross(&f_c);
            for e in self.external.iter().filter(|e| e.stage == i) {
                f -= e.force;
                m -= (e.point.coords - o).cross(&e.force);
            }
            if i + 1 == n {
                let bo = self.base_pose().translation.vector;
                f -= ef;
                m -= et + (bo - o).cross(ef);
            }
            let a = self.ws.axis_w[i];
            self.ws.tau[i] = match s.kind {
                JointKind::Prismatic => a.dot(&f),
                _ => a.dot(&m),
            };
            (f_c, n_c, o_c) = (f, m, o);
        }
    }

    /// Joint-space mass matrix at the current configuration (armature included), into `ws.mass`,
    /// by the composite-rigid-body algorithm: with joint `i`'s motion as a twist `sᵢ` about the
    /// world origin, `M[j, i] = sⱼᵀ I꜀ᵢ sᵢ` for `j ≤ i`, `I꜀ᵢ` the composite inertia of the bodies
    /// joint `i` moves (stage `i` and all after it). Needs [`Carrier::update_body_terms`].
    fn mass_matrix(&mut self) {
        debug_assert!(
            self.ws.body_terms_ok,
            "mass_matrix needs the body terms of these poses"
        );
        let n = self.stages.len();
        for i in 0..n {
            let (vi, wi) = self.twist_at_origin(i);
            let (li, hi) = self.ws.composite[i].momentum(&vi, &wi);
            for j in 0..=i {
                let (vj, wj) = self.twist_at_origin(j);
                let v = vj.dot(&li) + wj.dot(&hi);
                self.ws.mass[(i, j)] = v;
                self.ws.mass[(j, i)] = v;
            }
            self.ws.mass[(i, i)] += self.stages[i].armature;
        }
    }

    /// Joint `i`'s unit motion as a twist about the world origin: (velocity of the point at
    /// the origin, angular velocity).
    #[inline]
    fn twist_at_origin(&self, i: usize) -> (Vector3<f64>, Vector3<f64>) {
        let a = self.ws.axis_w[i];
        match self.stages[i].kind {
            JointKind::Prismatic => (a, Vector3::zeros()),
            _ => (self.ws.pose[i].translation.vector.cross(&a), a),
        }
    }

    /// The 6×n Jacobian of the base frame origin (rows: linear, angular), into `ws.jac`.
    fn base_jacobian(&mut self) {
        let p = self.base_pose().translation.vector;
        for k in 0..self.stages.len() {
            let a = self.ws.axis_w[k];
            let o = self.ws.pose[k].translation.vector;
            let col = match self.stages[k].kind {
                JointKind::Prismatic => Vector6::new(a.x, a.y, a.z, 0.0, 0.0, 0.0),
                _ => {
                    let v = a.cross(&(p - o));
                    Vector6::new(v.x, v.y, v.z, a.x, a.y, a.z)
                }
            };
            self.ws.jac.set_column(k, &col);
        }
    }

    /// Advances the chain by `dt` under its commands, gravity (and compensation), external
    /// forces and the wrench (force N, torque N·m about the base-link origin, world frame)
    /// exerted on the base link by what it carries. Also keeps, at the start-of-step
    /// configuration, the mass matrix and the base Jacobian, from which
    /// [`Carrier::base_inverse_inertia`] (on demand) and [`Carrier::apply_base_impulse`] work.
    pub fn step(&mut self, dt: f64, base_force: &Vector3<f64>, base_torque: &Vector3<f64>) {
        let n = self.stages.len();
        if n == 0 {
            return;
        }
        self.forward_kinematics();
        self.update_body_terms();
        self.mass_matrix();
        self.ws.chol.copy_from(&self.ws.mass);
        self.ws.inv_inertia_fresh = false;
        self.base_jacobian();
        // Bias: velocity terms, gravity, external forces and the base wrench. With gravity
        // compensation the servo adds the static torque that holds the chain and the carried
        // masses, `g(q) − Jᵀ w_carried`; the bias includes `g(q)` too, and Newton–Euler is
        // linear in gravity and wrenches, so the two cancel into one pass without gravity
        // whose base wrench is the given one minus the carried masses' weight.
        let (mut f, mut t) = (*base_force, *base_torque);
        if self.gravity_compensation {
            let base = self.base_pose();
            for (m, c) in &self.carried_masses {
                let wf = self.gravity * *m;
                let p = base * Point3::from(*c);
                f -= wf;
                t -= (p.coords - base.translation.vector).cross(&wf);
            }
        }
        self.rnea(!self.gravity_compensation, (&f, &t));
        self.ws.bias.copy_from(&self.ws.tau);
        self.ws.sys.copy_from(&self.ws.mass);
        self.ws.mass.mul_to(&self.qd, &mut self.ws.rhs);
        for i in 0..n {
            let s = &self.stages[i];
            let mut kp = 0.0;
            let mut kd = 0.0;
            let tau;
            match self.modes[i] {
                CommandMode::Position => {
                    let target = self.commands[i].clamp(s.lower, s.upper);
                    // Saturate: if the PD torque would exceed the effort, apply the limit
                    // explicitly this step.
                    let pd = s.kp * (target - self.q[i]) - s.kd * self.qd[i];
                    if pd.abs() > s.effort {
                        tau = pd.signum() * s.effort;
                    } else {
                        kp = s.kp;
                        kd = s.kd;
                        tau = kp * (target - self.q[i]);
                    }
                }
                CommandMode::Torque => tau = self.commands[i].clamp(-s.effort, s.effort),
            }
            self.ws.sys[(i, i)] += dt * (s.damping + kd) + dt * dt * kp;
            self.ws.rhs[i] += dt * (tau - self.ws.bias[i]);
        }
        // The system matrix is the SPD mass matrix plus a non-negative diagonal.
        self.ws.sys_ok = cholesky_in_place(&mut self.ws.sys);
        if self.ws.sys_ok {
            cholesky_solve(&self.ws.sys, self.ws.rhs.as_mut_slice());
            self.qd.copy_from(&self.ws.rhs);
        }
        self.q.axpy(dt, &self.qd, 1.0);
        self.enforce_limits();
        self.forward_kinematics();
    }

    /// `M⁻¹ Jᵀ` and `J M⁻¹ Jᵀ` from the last step's mass matrix (factorised here) and base
    /// Jacobian.
    fn update_base_inertia(&mut self) {
        self.ws.chol_ok = cholesky_in_place(&mut self.ws.chol);
        self.ws.inv_inertia_fresh = true;
        if !self.ws.chol_ok {
            self.ws.minv_jt.fill(0.0);
            self.ws.inv_inertia.fill(0.0);
            return;
        }
        for r in 0..6 {
            for (i, c) in self.ws.col.iter_mut().enumerate() {
                *c = self.ws.jac[(r, i)];
            }
            cholesky_solve(&self.ws.chol, &mut self.ws.col);
            for (i, c) in self.ws.col.iter().enumerate() {
                self.ws.minv_jt[(i, r)] = *c;
            }
        }
        self.ws
            .jac
            .mul_to(&self.ws.minv_jt, &mut self.ws.inv_inertia);
    }

    /// Applies an impulse (N·s, about the base origin, world frame) to the base link during the
    /// step just taken, as if its force `p / dt` had been part of that step's implicit solve:
    /// `Δq̇ = (M + h(D + K_d) + h² K_p)⁻¹ Jᵀ p`, `Δq = h Δq̇` (how contacts and forces on the base
    /// proxy feed back). Solving with the step's system matrix rather than `M` keeps a constant
    /// force's steady state exact (`F / k_p`) instead of biased by the damping split `h c / M`.
    pub fn apply_base_impulse(&mut self, linear: &Vector3<f64>, angular: &Vector3<f64>, dt: f64) {
        let n = self.stages.len();
        if n == 0 || !self.ws.sys_ok {
            return;
        }
        let p = Vector6::new(
            linear.x, linear.y, linear.z, angular.x, angular.y, angular.z,
        );
        for (i, d) in self.ws.col.iter_mut().enumerate() {
            *d = self.ws.jac.column(i).dot(&p);
        }
        cholesky_solve(&self.ws.sys, &mut self.ws.col);
        for (i, d) in self.ws.col.iter().enumerate() {
            self.qd[i] += d;
            self.q[i] += d * dt;
        }
        self.enforce_limits();
        self.forward_kinematics();
    }

    fn enforce_limits(&mut self) {
        for (i, s) in self.stages.iter().enumerate() {
            if self.q[i] < s.lower {
                self.q[i] = s.lower;
                self.qd[i] = self.qd[i].max(0.0);
            } else if self.q[i] > s.upper {
                self.q[i] = s.upper;
                self.qd[i] = self.qd[i].min(0.0);
            }
        }
    }

    /// The base link's effective inverse inertia `J M⁻¹ Jᵀ` (6×6; linear rows first, about the
    /// base origin, world frame) at the start of the last step; zero before the first step or
    /// if the mass matrix was not positive definite. Computed on the first call after a step
    /// (the proxy needs it every few steps, not every step).
    pub fn base_inverse_inertia(&mut self) -> nalgebra::Matrix6<f64> {
        if !self.ws.inv_inertia_fresh {
            self.update_base_inertia();
        }
        self.ws.inv_inertia
    }

    /// Kinetic energy (J) — used by tests of energy conservation.
    pub fn kinetic_energy(&mut self) -> f64 {
        self.forward_kinematics();
        self.update_body_terms();
        self.mass_matrix();
        0.5 * self.qd.dot(&(&self.ws.mass * &self.qd))
    }

    /// Gravitational potential energy (J) of the chain's bodies (excluding carried masses).
    pub fn potential_energy(&self) -> f64 {
        let mut e = 0.0;
        for (i, s) in self.stages.iter().enumerate() {
            let c = self.ws.pose[i] * Point3::from(s.com);
            e -= s.mass * self.gravity.dot(&c.coords);
        }
        e
    }
}

/// Combines point masses with inertias (mass, COM, inertia about own COM in a common frame)
/// into one body: total mass, COM, inertia about the COM.
fn combine(parts: &[(f64, Vector3<f64>, Matrix3<f64>)]) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let m: f64 = parts.iter().map(|p| p.0).sum();
    if m <= 0.0 {
        return (0.0, Vector3::zeros(), Matrix3::zeros());
    }
    let c = parts.iter().map(|p| p.1 * p.0).sum::<Vector3<f64>>() / m;
    let mut i = Matrix3::zeros();
    for (pm, pc, pi) in parts {
        let d = pc - c;
        i += pi + (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * *pm;
    }
    (m, c, i)
}
