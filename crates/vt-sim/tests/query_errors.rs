//! Issue 13, item 2: queries cannot lie. Unknown ids and wrong buffer lengths are errors in both
//! backends, and `check_simulator` catches a backend that answers them with a plausible default
//! (the old behaviour: identity poses, silent truncation).

use crate::common;

use common::*;
use nalgebra::{Isometry3, Point3, Vector3};
use vt_sim::*;

fn scripted() -> ScriptedSim {
    ScriptedSim::new(robot(LIFT_HAND), 0.002, vec![Isometry3::identity()])
}

fn rapier() -> RapierSim {
    let mut s = SceneSpec::new(robot(LIFT_HAND));
    s.articulation.base_link = Some("palm".into());
    RapierSim::new(s.with_object(ball(0.05, 0.02), Placement::default())).unwrap()
}

fn assert_queries_refuse(sim: &mut dyn Simulator) {
    sim.reset(1).unwrap();
    let links = sim.model().links.len();
    let n = sim.model().num_dofs();
    match sim.link_pose(LinkId(links)) {
        Err(SimError::UnknownId { kind, id, count }) => {
            assert_eq!((kind, id, count), ("link", links, links))
        }
        other => panic!("link_pose of an unknown link: {other:?}"),
    }
    match sim.object_pose(ObjectId(1)) {
        Err(SimError::UnknownId { kind, id, count }) => {
            assert_eq!((kind, id, count), ("object", 1, 1))
        }
        other => panic!("object_pose of an unknown object: {other:?}"),
    }
    assert!(sim.link_twist(LinkId(usize::MAX)).is_err());
    assert!(sim.object_twist(ObjectId(usize::MAX)).is_err());
    let mut short = vec![7.0; n - 1];
    match sim.joint_positions(&mut short) {
        Err(SimError::WrongLength { expected, got, .. }) => assert_eq!((expected, got), (n, n - 1)),
        other => panic!("a short buffer: {other:?}"),
    }
    assert!(
        short.iter().all(|&v| v == 7.0),
        "a refused query wrote {short:?}"
    );
    assert!(sim.joint_velocities(&mut vec![0.0; n + 1]).is_err());
    let msg = sim.link_pose(LinkId(99)).unwrap_err().to_string();
    assert!(msg.contains("link") && msg.contains("#99"), "{msg}");
}

#[test]
fn both_backends_refuse_unknown_ids_and_wrong_lengths() {
    assert_queries_refuse(&mut scripted());
    assert_queries_refuse(&mut rapier());
}

/// What a query may get wrong, one defect at a time.
#[derive(Clone, Copy, Debug)]
enum Lie {
    /// The identity pose for an unknown link (the old `RapierSim::link_pose`).
    IdentityLink,
    /// The identity pose for an unknown object.
    IdentityObject,
    /// Writes the first `out.len()` joint positions of a wrong-length buffer.
    Truncate,
    /// Accepts a force on an unknown link.
    ForceAnywhere,
}

/// The scripted simulator with one lie.
struct Lying(ScriptedSim, Lie);

impl Simulator for Lying {
    fn name(&self) -> &str {
        "lying"
    }
    fn model(&self) -> &RobotModel {
        self.0.model()
    }
    fn dt(&self) -> f32 {
        self.0.dt()
    }
    fn time(&self) -> f64 {
        self.0.time()
    }
    fn num_objects(&self) -> usize {
        self.0.num_objects()
    }
    fn reset(&mut self, seed: u64) -> Result<()> {
        self.0.reset(seed)
    }
    fn set_joint_commands(&mut self, mode: CommandMode, values: &[f32]) -> Result<()> {
        self.0.set_joint_commands(mode, values)
    }
    fn set_joint_command(&mut self, joint: JointId, mode: CommandMode, value: f32) -> Result<()> {
        self.0.set_joint_command(joint, mode, value)
    }
    fn step(&mut self) {
        self.0.step()
    }
    fn joint_positions(&self, out: &mut [f32]) -> Result<()> {
        if let Lie::Truncate = self.1 {
            let mut all = vec![0.0; self.model().num_dofs()];
            self.0.joint_positions(&mut all)?;
            let k = out.len().min(all.len());
            out[..k].copy_from_slice(&all[..k]);
            return Ok(());
        }
        self.0.joint_positions(out)
    }
    fn joint_velocities(&self, out: &mut [f32]) -> Result<()> {
        self.0.joint_velocities(out)
    }
    fn link_pose(&self, link: LinkId) -> Result<Isometry3<f32>> {
        match self.1 {
            Lie::IdentityLink => Ok(self
                .0
                .link_pose(link)
                .unwrap_or_else(|_| Isometry3::identity())),
            _ => self.0.link_pose(link),
        }
    }
    fn link_twist(&self, link: LinkId) -> Result<Twist> {
        match self.1 {
            Lie::IdentityLink => Ok(self.0.link_twist(link).unwrap_or_default()),
            _ => self.0.link_twist(link),
        }
    }
    fn object_pose(&self, object: ObjectId) -> Result<Isometry3<f32>> {
        match self.1 {
            Lie::IdentityObject => Ok(self
                .0
                .object_pose(object)
                .unwrap_or_else(|_| Isometry3::identity())),
            _ => self.0.object_pose(object),
        }
    }
    fn object_twist(&self, object: ObjectId) -> Result<Twist> {
        self.0.object_twist(object)
    }
    fn contacts(&self, out: &mut Vec<Contact>) {
        self.0.contacts(out)
    }
    fn apply_link_force(
        &mut self,
        link: LinkId,
        force: Vector3<f32>,
        point: Point3<f32>,
    ) -> Result<()> {
        match self.1 {
            Lie::ForceAnywhere => Ok(()),
            _ => self.0.apply_link_force(link, force, point),
        }
    }
    fn clear_external_forces(&mut self) {
        self.0.clear_external_forces()
    }
}

#[test]
fn check_simulator_catches_each_lie() {
    for (lie, check) in [
        (Lie::IdentityLink, "unknown ids"),
        (Lie::IdentityObject, "unknown ids"),
        (Lie::Truncate, "buffer lengths"),
        (Lie::ForceAnywhere, "unknown ids"),
    ] {
        let mut sim = Lying(scripted(), lie);
        match check_simulator(&mut sim, 20) {
            Err(SimError::Conformance { check: c, .. }) => assert_eq!(c, check, "{lie:?}"),
            other => panic!("{lie:?} passed the conformance check: {other:?}"),
        }
    }
}

#[test]
fn scripted_helpers_refuse_unknown_ids() {
    let mut sim = scripted();
    assert!(sim
        .set_object_pose(ObjectId(3), Isometry3::identity())
        .is_err());
    assert!(sim.attach_object(ObjectId(0), Some(LinkId(1000))).is_err());
    assert!(sim.attach_object(ObjectId(5), None).is_err());
    assert_eq!(sim.attached_to(ObjectId(5)), None);
    assert_eq!(sim.command(JointId(1000)), None);
    assert!(sim.command(JointId(0)).is_some());
}
