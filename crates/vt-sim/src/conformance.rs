//! [`check_simulator`]: the behaviour every [`Simulator`] backend must show, as library code so
//! that each backend's tests (and a user's new backend) run the same checks.

use crate::model::{JointId, LinkId};
use crate::simulator::{CommandMode, Contact, ObjectId, Simulator};
use crate::{Result, SimError};

/// Runs the conformance checks on a simulator for `steps` steps (≥ 10 recommended):
///
/// 1. `dt() > 0` and `time()` advances by `dt` per step and restarts at reset;
/// 2. commands of the wrong length or non-finite values are rejected with an error;
/// 3. joint positions stay within limits under maximal commands (both directions), and all
///    reported state (joint values, link and object poses, contacts) is finite;
/// 4. determinism: the same seed and the same commands give bitwise-identical joint
///    positions and object poses;
/// 5. queries cannot lie: unknown link, joint and object ids (one past the end and
///    `usize::MAX`) are errors for every query, command and force, never a default pose or
///    twist; joint-state buffers one too long or one too short are errors, never truncated or
///    partly written; every known id answers.
pub fn check_simulator(sim: &mut dyn Simulator, steps: usize) -> Result<()> {
    let backend = sim.name().to_owned();
    let fail = |check: &'static str, message: String| SimError::Conformance {
        backend: backend.clone(),
        check,
        message,
    };
    let dt = sim.dt();
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(fail(
            "dt",
            format!("dt() = {dt} is not a positive time step"),
        ));
    }
    let n = sim.model().num_dofs();
    let limits = sim.model().dof_limits();
    sim.reset(7)?;
    if sim.time() != 0.0 {
        return Err(fail("time", format!("time() = {} after reset", sim.time())));
    }
    if sim
        .set_joint_commands(CommandMode::Position, &vec![0.0; n + 1])
        .is_ok()
    {
        return Err(fail("command length", "accepted n + 1 commands".into()));
    }
    if n > 0
        && sim
            .set_joint_command(JointId(0), CommandMode::Position, f32::NAN)
            .is_ok()
    {
        return Err(fail("command values", "accepted a NaN command".into()));
    }
    check_queries(sim, &fail)?;

    let mut q = vec![0.0f32; n];
    let mut contacts: Vec<Contact> = Vec::new();
    let run = |sim: &mut dyn Simulator,
               seed: u64,
               q: &mut Vec<f32>,
               contacts: &mut Vec<Contact>|
     -> Result<Vec<u32>> {
        sim.reset(seed)?;
        let mut trace = Vec::new();
        for k in 0..steps {
            // Alternate maximal commands.
            let cmd: Vec<f32> = limits
                .iter()
                .map(|(lo, hi)| {
                    let v = if (k / 5) % 2 == 0 { *hi } else { *lo };
                    if v.is_finite() {
                        v as f32
                    } else {
                        0.0
                    }
                })
                .collect();
            sim.set_joint_commands(CommandMode::Position, &cmd)?;
            sim.step();
            sim.joint_positions(q)?;
            for (i, (&v, (lo, hi))) in q.iter().zip(&limits).enumerate() {
                let tol = 1e-3 + 1e-3 * (hi - lo).abs().min(10.0);
                if !v.is_finite() || (v as f64) < lo - tol || (v as f64) > hi + tol {
                    return Err(fail(
                        "limits",
                        format!(
                            "joint `{}` at {v} outside [{lo}, {hi}] at step {k}",
                            sim.model().dof(JointId(i)).name
                        ),
                    ));
                }
            }
            trace.extend(q.iter().map(|v| v.to_bits()));
            for o in 0..sim.num_objects() {
                let p = sim.object_pose(crate::ObjectId(o))?;
                if !p.translation.vector.iter().all(|v| v.is_finite()) {
                    return Err(fail(
                        "finite",
                        format!("object {o} pose is not finite at step {k}"),
                    ));
                }
                trace.extend(p.translation.vector.iter().map(|v| v.to_bits()));
                trace.extend(p.rotation.coords.iter().map(|v| v.to_bits()));
            }
            for l in 0..sim.model().links.len() {
                let p = sim.link_pose(crate::LinkId(l))?;
                if !p.translation.vector.iter().all(|v| v.is_finite()) {
                    return Err(fail(
                        "finite",
                        format!("link {l} pose is not finite at step {k}"),
                    ));
                }
            }
            sim.contacts(contacts);
            for c in contacts.iter() {
                if !(c.normal_force.is_finite()
                    && c.normal_force >= 0.0
                    && c.point.iter().all(|v| v.is_finite()))
                {
                    return Err(fail("contacts", format!("bad contact {c:?} at step {k}")));
                }
            }
        }
        Ok(trace)
    };
    let a = run(sim, 3, &mut q, &mut contacts)?;
    let t = sim.time();
    let expected = steps as f64 * dt as f64;
    if (t - expected).abs() > 1e-6 * expected.max(1.0) {
        return Err(fail(
            "time",
            format!("time() = {t} after {steps} steps of {dt} s"),
        ));
    }
    let b = run(sim, 3, &mut q, &mut contacts)?;
    check_queries(sim, &fail)?;
    if a != b {
        return Err(fail(
            "determinism",
            "the same seed and commands gave different states".into(),
        ));
    }
    Ok(())
}

/// Check 5: unknown ids and wrong buffer lengths are errors; known ids answer.
fn check_queries(
    sim: &mut dyn Simulator,
    fail: &dyn Fn(&'static str, String) -> SimError,
) -> Result<()> {
    let n = sim.model().num_dofs();
    let links = sim.model().links.len();
    let objects = sim.num_objects();
    for id in [links, links + 1, usize::MAX] {
        let link = LinkId(id);
        if let Ok(p) = sim.link_pose(link) {
            return Err(fail(
                "unknown ids",
                format!("link_pose(#{id}) of a {links}-link model answered {p:?}"),
            ));
        }
        if let Ok(t) = sim.link_twist(link) {
            return Err(fail(
                "unknown ids",
                format!("link_twist(#{id}) of a {links}-link model answered {t:?}"),
            ));
        }
        if sim
            .apply_link_force(link, Default::default(), Default::default())
            .is_ok()
        {
            return Err(fail(
                "unknown ids",
                format!("accepted a force on link #{id} of a {links}-link model"),
            ));
        }
    }
    for id in [objects, objects + 1, usize::MAX] {
        let object = ObjectId(id);
        if let Ok(p) = sim.object_pose(object) {
            return Err(fail(
                "unknown ids",
                format!("object_pose(#{id}) with {objects} objects answered {p:?}"),
            ));
        }
        if let Ok(t) = sim.object_twist(object) {
            return Err(fail(
                "unknown ids",
                format!("object_twist(#{id}) with {objects} objects answered {t:?}"),
            ));
        }
    }
    for id in [n, usize::MAX] {
        if sim
            .set_joint_command(JointId(id), CommandMode::Position, 0.0)
            .is_ok()
        {
            return Err(fail(
                "unknown ids",
                format!("accepted a command for joint #{id} of a {n}-DoF model"),
            ));
        }
    }
    let mut lengths = vec![n + 1];
    if n > 0 {
        lengths.push(n - 1);
    }
    for len in lengths {
        // A sentinel shows whether a refused call wrote anyway.
        let mut buf = vec![f32::MAX; len];
        for (what, r) in [
            ("joint_positions", sim.joint_positions(&mut buf)),
            ("joint_velocities", sim.joint_velocities(&mut buf)),
        ] {
            if r.is_ok() {
                return Err(fail(
                    "buffer lengths",
                    format!("{what} accepted a buffer of {len} for {n} DoFs"),
                ));
            }
        }
        if buf.iter().any(|&v| v != f32::MAX) {
            return Err(fail(
                "buffer lengths",
                format!("a refused joint-state query wrote into a buffer of {len}"),
            ));
        }
    }
    let mut buf = vec![0.0; n];
    sim.joint_positions(&mut buf)?;
    sim.joint_velocities(&mut buf)?;
    for l in 0..links {
        sim.link_pose(LinkId(l))?;
        sim.link_twist(LinkId(l))?;
    }
    for o in 0..objects {
        sim.object_pose(ObjectId(o))?;
        sim.object_twist(ObjectId(o))?;
    }
    Ok(())
}
