//! [`check_simulator`]: the behaviour every [`Simulator`] backend must show, as library code so
//! that each backend's tests (and a user's new backend) run the same checks.

use crate::model::JointId;
use crate::simulator::{CommandMode, Contact, Simulator};
use crate::{Result, SimError};

/// Runs the conformance checks on a simulator for `steps` steps (≥ 10 recommended):
///
/// 1. `dt() > 0` and `time()` advances by `dt` per step and restarts at reset;
/// 2. commands of the wrong length or non-finite values are rejected with an error;
/// 3. joint positions stay within limits under maximal commands (both directions), and all
///    reported state (joint values, link and object poses, contacts) is finite;
/// 4. determinism: the same seed and the same commands give bitwise-identical joint
///    positions and object poses;
/// 5. forces on unknown links are rejected.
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
    if sim
        .apply_link_force(
            crate::LinkId(usize::MAX),
            Default::default(),
            Default::default(),
        )
        .is_ok()
    {
        return Err(fail(
            "forces",
            "accepted a force on a link that does not exist".into(),
        ));
    }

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
            sim.joint_positions(q);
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
                let p = sim.object_pose(crate::ObjectId(o));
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
                let p = sim.link_pose(crate::LinkId(l));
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
    if a != b {
        return Err(fail(
            "determinism",
            "the same seed and commands gave different states".into(),
        ));
    }
    Ok(())
}
