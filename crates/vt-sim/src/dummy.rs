//! [`ScriptedSim`]: a physics-free [`Simulator`] for testing code that uses a simulator
//! (sensors, tasks, evaluation harnesses) quickly and exactly.
//!
//! Joints follow their commands by a first-order lag (position mode) or a unit-inertia double
//! integrator (torque mode), clamped to their limits; link poses come from the model's forward
//! kinematics with the root at the world origin; objects stay where they are put unless
//! attached to a link (then they move rigidly with it); contacts are whatever the test sets.
//! An optional per-step hook lets a test script the world (e.g. attach the object when the
//! fingers close).

use crate::error::{check_id, check_len};
use crate::model::{JointId, LinkId, RobotModel};
use crate::scene::SceneSpec;
use crate::simulator::{CommandMode, Contact, ObjectId, Simulator, Twist};
use crate::{Result, SimError};
use nalgebra::{Isometry3, Point3, Vector3};

/// A per-step script run after the joints have moved.
pub type StepHook = Box<dyn FnMut(&mut ScriptedSim) + Send>;

/// A scripted, physics-free simulator. See the module docs.
pub struct ScriptedSim {
    model: RobotModel,
    dt: f32,
    /// Time constant (s) of the position-mode lag (default: 0.02).
    pub tau: f32,
    time: f64,
    q: Vec<f32>,
    /// Joint positions (and position commands) at reset.
    initial_q: Vec<f32>,
    qd: Vec<f32>,
    modes: Vec<CommandMode>,
    commands: Vec<f32>,
    poses: Vec<Isometry3<f32>>,
    initial_objects: Vec<Isometry3<f32>>,
    objects: Vec<Isometry3<f32>>,
    object_vel: Vec<Twist>,
    attached: Vec<Option<(LinkId, Isometry3<f32>)>>,
    contacts: Vec<Contact>,
    forces: Vec<(LinkId, Vector3<f32>, Point3<f32>)>,
    hook: Option<StepHook>,
    /// Seed of the last reset (hooks may use it to randomise).
    pub last_seed: u64,
}

impl ScriptedSim {
    /// A scripted world with the robot and objects at the given initial poses.
    pub fn new(model: RobotModel, dt: f32, objects: Vec<Isometry3<f32>>) -> Self {
        let n = model.num_dofs();
        let m = objects.len();
        let mut s = ScriptedSim {
            model,
            dt,
            tau: 0.02,
            time: 0.0,
            q: vec![0.0; n],
            initial_q: vec![0.0; n],
            qd: vec![0.0; n],
            modes: vec![CommandMode::Position; n],
            commands: vec![0.0; n],
            poses: Vec::new(),
            initial_objects: objects.clone(),
            objects,
            object_vel: vec![Twist::default(); m],
            attached: vec![None; m],
            contacts: Vec::new(),
            forces: Vec::new(),
            hook: None,
            last_seed: 0,
        };
        s.clamp_and_fk();
        s
    }

    /// A scripted world of a backend-neutral scene: its robot at the scene's initial joint
    /// positions (held there by position commands), its time step, and each object at its
    /// placement's nominal pose resting on the table (no placement noise: a reset puts every
    /// object back there whatever the seed). The table and the physics beyond `dt` are not
    /// simulated. What the pipeline's non-rapier backend test runs on (vt-tasks' `scripted`
    /// backend).
    pub fn from_scene(spec: &SceneSpec) -> Result<Self> {
        let dt = spec.physics.dt;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SimError::InvalidValue {
                what: "physics.dt".into(),
                value: dt as f64,
                message: "must be a positive time step (s)".into(),
            });
        }
        let top = spec.table.as_ref().map_or(0.0, |t| t.top_z);
        let objects = spec
            .objects
            .iter()
            .map(|(o, p)| {
                let z = top - o.min_z() + p.drop_height;
                Isometry3::new(
                    Vector3::new(p.xy[0], p.xy[1], z).cast::<f32>(),
                    Vector3::z() * p.yaw as f32,
                )
            })
            .collect();
        let mut s = ScriptedSim::new(spec.robot.clone(), spec.physics.dt, objects);
        if let Some(q0) = &spec.initial_joint_positions {
            check_len("initial joint positions", s.q.len(), q0.len())?;
            s.initial_q = q0.iter().map(|&v| v as f32).collect();
        }
        s.reset(0)?;
        Ok(s)
    }

    /// Installs a hook run at the end of every step.
    pub fn set_hook(&mut self, hook: StepHook) {
        self.hook = Some(hook);
    }

    /// Moves an object (detaching it). Errors: [`SimError::UnknownId`] for an unknown object.
    pub fn set_object_pose(&mut self, object: ObjectId, pose: Isometry3<f32>) -> Result<()> {
        check_id("object", object.0, self.objects.len())?;
        self.objects[object.0] = pose;
        self.attached[object.0] = None;
        Ok(())
    }

    /// Attaches an object rigidly to a link at their current relative pose, or detaches it.
    /// Errors: [`SimError::UnknownId`] for an unknown object or link.
    pub fn attach_object(&mut self, object: ObjectId, link: Option<LinkId>) -> Result<()> {
        check_id("object", object.0, self.objects.len())?;
        if let Some(l) = link {
            check_id("link", l.0, self.poses.len())?;
        }
        self.attached[object.0] =
            link.map(|l| (l, self.poses[l.0].inverse() * self.objects[object.0]));
        Ok(())
    }

    /// Whether an object is attached, and to which link (`None` for an unknown object too).
    pub fn attached_to(&self, object: ObjectId) -> Option<LinkId> {
        self.attached
            .get(object.0)
            .copied()
            .flatten()
            .map(|(l, _)| l)
    }

    /// Replaces the contacts reported by [`Simulator::contacts`].
    pub fn set_contacts(&mut self, contacts: Vec<Contact>) {
        self.contacts = contacts;
    }

    /// The user forces currently applied (for tests that check they arrive).
    pub fn external_forces(&self) -> &[(LinkId, Vector3<f32>, Point3<f32>)] {
        &self.forces
    }

    /// The current command of a joint (`None` for an unknown joint).
    pub fn command(&self, joint: JointId) -> Option<(CommandMode, f32)> {
        Some((*self.modes.get(joint.0)?, self.commands[joint.0]))
    }

    fn clamp_and_fk(&mut self) {
        for (i, (lo, hi)) in self.model.dof_limits().into_iter().enumerate() {
            let c = (self.q[i] as f64).clamp(lo, hi) as f32;
            if c != self.q[i] {
                self.qd[i] = 0.0;
            }
            self.q[i] = c;
        }
        let q: Vec<f64> = self.q.iter().map(|&v| v as f64).collect();
        self.poses = self
            .model
            .forward_kinematics(&q)
            .into_iter()
            .map(|p| p.cast::<f32>())
            .collect();
    }
}

impl Simulator for ScriptedSim {
    fn name(&self) -> &str {
        "scripted"
    }
    fn model(&self) -> &RobotModel {
        &self.model
    }
    fn dt(&self) -> f32 {
        self.dt
    }
    fn time(&self) -> f64 {
        self.time
    }
    fn num_objects(&self) -> usize {
        self.objects.len()
    }
    fn reset(&mut self, seed: u64) -> Result<()> {
        self.last_seed = seed;
        self.time = 0.0;
        self.q.copy_from_slice(&self.initial_q);
        self.qd.fill(0.0);
        self.modes.fill(CommandMode::Position);
        self.commands.copy_from_slice(&self.initial_q);
        self.objects.clone_from(&self.initial_objects);
        self.object_vel.fill(Twist::default());
        self.attached.fill(None);
        self.contacts.clear();
        self.forces.clear();
        self.clamp_and_fk();
        Ok(())
    }
    fn set_joint_commands(&mut self, mode: CommandMode, values: &[f32]) -> Result<()> {
        check_len("joint commands", self.q.len(), values.len())?;
        for (i, v) in values.iter().enumerate() {
            self.set_joint_command(JointId(i), mode, *v)?;
        }
        Ok(())
    }
    fn set_joint_command(&mut self, joint: JointId, mode: CommandMode, value: f32) -> Result<()> {
        check_id("joint", joint.0, self.q.len())?;
        if !value.is_finite() {
            return Err(SimError::InvalidValue {
                what: format!("command of joint `{}`", self.model.dof(joint).name),
                value: value as f64,
                message: "must be finite".into(),
            });
        }
        self.modes[joint.0] = mode;
        self.commands[joint.0] = value;
        Ok(())
    }
    fn step(&mut self) {
        let dt = self.dt;
        let alpha = (dt / self.tau.max(dt)).min(1.0);
        for i in 0..self.q.len() {
            let prev = self.q[i];
            match self.modes[i] {
                CommandMode::Position => self.q[i] += alpha * (self.commands[i] - self.q[i]),
                CommandMode::Torque => {
                    self.qd[i] += dt * self.commands[i];
                    self.q[i] += dt * self.qd[i];
                }
            }
            if self.modes[i] == CommandMode::Position {
                self.qd[i] = (self.q[i] - prev) / dt;
            }
        }
        self.clamp_and_fk();
        for k in 0..self.objects.len() {
            if let Some((l, rel)) = self.attached[k] {
                let new = self.poses[l.0] * rel;
                let v = (new.translation.vector - self.objects[k].translation.vector) / dt;
                self.object_vel[k] = Twist {
                    linear: v,
                    angular: Vector3::zeros(),
                };
                self.objects[k] = new;
            } else {
                self.object_vel[k] = Twist::default();
            }
        }
        self.time += dt as f64;
        if let Some(mut hook) = self.hook.take() {
            hook(self);
            self.hook = Some(hook);
        }
    }
    fn joint_positions(&self, out: &mut [f32]) -> Result<()> {
        check_len("joint positions", self.q.len(), out.len())?;
        out.copy_from_slice(&self.q);
        Ok(())
    }
    fn joint_velocities(&self, out: &mut [f32]) -> Result<()> {
        check_len("joint velocities", self.qd.len(), out.len())?;
        out.copy_from_slice(&self.qd);
        Ok(())
    }
    fn link_pose(&self, link: LinkId) -> Result<Isometry3<f32>> {
        check_id("link", link.0, self.poses.len())?;
        Ok(self.poses[link.0])
    }
    fn link_twist(&self, link: LinkId) -> Result<Twist> {
        check_id("link", link.0, self.poses.len())?;
        Ok(Twist::default())
    }
    fn object_pose(&self, object: ObjectId) -> Result<Isometry3<f32>> {
        check_id("object", object.0, self.objects.len())?;
        Ok(self.objects[object.0])
    }
    fn object_twist(&self, object: ObjectId) -> Result<Twist> {
        check_id("object", object.0, self.object_vel.len())?;
        Ok(self.object_vel[object.0])
    }
    fn contacts(&self, out: &mut Vec<Contact>) {
        out.clear();
        out.extend_from_slice(&self.contacts);
    }
    fn apply_link_force(
        &mut self,
        link: LinkId,
        force: Vector3<f32>,
        point: Point3<f32>,
    ) -> Result<()> {
        check_id("link", link.0, self.model.links.len())?;
        self.forces.push((link, force, point));
        Ok(())
    }
    fn clear_external_forces(&mut self) {
        self.forces.clear();
    }
}
