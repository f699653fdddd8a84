//! `bench-sim`: physics throughput on the full grasp scene (arm + hand + table + an object, the
//! fingers closed on it under Position control), with T independent worlds on T threads.

use crate::task::grasp_scene::{GraspScene, SceneConfig};
use crate::task::hand::{HandLayout, Part};
use crate::Result;
use serde::Serialize;
use std::time::Instant;
use vt_sim::{Body, CommandMode, Contact, ObjectId, Simulator};

/// Grasp stability measured during the timed hold (docs/design.md §3 / issue 2, "Stability").
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct StabilityReport {
    /// Height the object was lifted above its rest height before the hold (m).
    pub lifted_m: f64,
    /// Simulated hold duration (s).
    pub hold_s: f64,
    /// Deepest hand–object penetration seen during the hold (m).
    pub max_penetration_m: f64,
    /// Largest displacement of the object in the palm frame during the hold (m).
    pub max_drift_m: f64,
    /// Whether any state became NaN.
    pub nan: bool,
}

/// What `vt-magic bench-sim --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct BenchSimReport {
    /// The backend measured (its [`Simulator::name`]).
    pub backend: String,
    /// Physics steps per second of wall time, summed over threads.
    pub physics_steps_per_s: f64,
    /// Worlds (= threads).
    pub threads: usize,
    /// Steps per second of each thread.
    pub per_thread_steps_per_s: Vec<f64>,
    /// Total timed steps.
    pub steps: u64,
    /// Wall time of the timed part (s).
    pub wall_s: f64,
    /// Physics time step (s).
    pub dt: f64,
    /// The object held.
    pub object: String,
    /// Stability of thread 0's grasp.
    pub stability: StabilityReport,
}

/// Joint targets of a simple power grasp of a ball under the palm (the bench's fixed scene;
/// the task's reference grasps replace it elsewhere).
fn closed_hand(hand: &HandLayout, q: &mut [f32], close: f32) {
    for p in [Part::Index, Part::Middle, Part::Ring, Part::Little] {
        let j = hand.joints(p);
        let n = j.len();
        // Flexion joints are the last three (J2, J1, J0).
        for &id in &j[n - 3..] {
            q[id.0] = 1.0 * close;
        }
    }
    let th = hand.joints(Part::Thumb);
    for (id, v) in th.iter().zip([0.5f32, 1.0, 0.0, 0.3, -0.6]) {
        q[id.0] = v * close;
    }
}

/// A world with the ball grasped and lifted by [`grasp_ball`].
pub struct HeldBall {
    /// The world, on the scene's configured backend.
    pub sim: Box<dyn Simulator>,
    /// Object height gained since reset (m).
    pub lifted_m: f64,
    /// The object's pose in the palm frame right after the lift.
    rel0: nalgebra::Isometry3<f32>,
    palm: vt_sim::LinkId,
    contacts: Vec<Contact>,
    q: Vec<f32>,
}

/// Builds the world and drives it through the fixed ball grasp under Position control: start
/// 5 cm above the grasp height, descend in 0.4 s, close in 0.5 s, lift 10.5 cm in 0.5 s and
/// settle 0.3 s (the bench's fixed scene; the task's reference grasps replace it elsewhere).
pub fn grasp_ball(scene: &GraspScene) -> Result<HeldBall> {
    let hand = &scene.hand;
    let mut spec = scene.spec.clone();
    let arty = hand.lift;
    // With the default table (0.17 m) this puts the grasp point at the ball's centre.
    let grasp_arty = 0.045f32;
    let mut q0 = spec.initial_joint_positions.clone().unwrap_or_default();
    q0[arty.0] = (grasp_arty + 0.05) as f64;
    spec.initial_joint_positions = Some(q0.clone());
    let mut sim = crate::build_sim(&spec, &scene.config)?;
    let dt = sim.dt();
    let n = sim.model().num_dofs();
    let mut cmd: Vec<f32> = q0.iter().map(|&v| v as f32).collect();
    let rest_z = sim.object_pose(ObjectId(0))?.translation.z as f64;
    let steps_for = |t: f32| (t / dt).round() as usize;
    for k in 0..steps_for(0.4) {
        cmd[arty.0] = grasp_arty + 0.05 * (1.0 - k as f32 / steps_for(0.4) as f32);
        sim.set_joint_commands(CommandMode::Position, &cmd)?;
        sim.step();
    }
    for k in 0..steps_for(0.5) {
        closed_hand(hand, &mut cmd, (k + 1) as f32 / steps_for(0.5) as f32);
        sim.set_joint_commands(CommandMode::Position, &cmd)?;
        sim.step();
    }
    for k in 0..steps_for(0.8) {
        let s = ((k + 1) as f32 / steps_for(0.5) as f32).min(1.0);
        cmd[arty.0] = grasp_arty + 0.105 * s;
        sim.set_joint_commands(CommandMode::Position, &cmd)?;
        sim.step();
    }
    let lifted_m = sim.object_pose(ObjectId(0))?.translation.z as f64 - rest_z;
    let rel0 = sim.link_pose(hand.palm)?.inverse() * sim.object_pose(ObjectId(0))?;
    Ok(HeldBall {
        sim,
        lifted_m,
        rel0,
        palm: hand.palm,
        contacts: Vec::with_capacity(64),
        q: vec![0.0; n],
    })
}

impl HeldBall {
    /// Updates `st` with the penetration, drift and NaN state now.
    pub fn sample(&mut self, st: &mut StabilityReport) {
        self.sim.contacts(&mut self.contacts);
        for c in &self.contacts {
            if c.other == Body::Object(ObjectId(0)) {
                st.max_penetration_m = st.max_penetration_m.max(c.penetration as f64);
            }
        }
        // The ids and the buffer are this world's own; a refused query is a broken state.
        let (Ok(palm), Ok(object), Ok(())) = (
            self.sim.link_pose(self.palm),
            self.sim.object_pose(ObjectId(0)),
            self.sim.joint_positions(&mut self.q),
        ) else {
            st.nan = true;
            return;
        };
        let rel = palm.inverse() * object;
        st.max_drift_m = st
            .max_drift_m
            .max((rel.translation.vector - self.rel0.translation.vector).norm() as f64);
        if !rel.translation.vector.iter().all(|v| v.is_finite())
            || !self.q.iter().all(|v| v.is_finite())
        {
            st.nan = true;
        }
    }

    /// A fresh report for the hold that starts now.
    pub fn report(&self) -> StabilityReport {
        StabilityReport {
            lifted_m: self.lifted_m,
            hold_s: 0.0,
            max_penetration_m: 0.0,
            max_drift_m: 0.0,
            nan: false,
        }
    }

    /// Holds for `seconds` of simulated time, sampling stability every 0.1 s.
    pub fn hold(&mut self, seconds: f64) -> StabilityReport {
        let mut st = self.report();
        let n = (seconds / self.sim.dt() as f64).round() as usize;
        for k in 0..n {
            self.sim.step();
            if k % 50 == 49 {
                self.sample(&mut st);
            }
        }
        st.hold_s = n as f64 * self.sim.dt() as f64;
        st
    }
}

/// Grasps, then holds for `seconds` of wall time; returns (steps, wall seconds, stability).
fn run_one(
    scene: &GraspScene,
    seconds: f64,
    max_steps: Option<u64>,
    barrier: &std::sync::Barrier,
) -> Result<(u64, f64, StabilityReport)> {
    let mut held = grasp_ball(scene)?;
    let mut st = held.report();
    barrier.wait();
    let t0 = Instant::now();
    let mut steps = 0u64;
    loop {
        for _ in 0..50 {
            held.sim.step();
        }
        steps += 50;
        // Stability sample every 0.1 s of simulated time (cheap next to 50 steps).
        held.sample(&mut st);
        let done = match max_steps {
            Some(n) => steps >= n,
            None => t0.elapsed().as_secs_f64() >= seconds,
        };
        if done {
            break;
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    st.hold_s = steps as f64 * held.sim.dt() as f64;
    Ok((steps, wall, st))
}

/// Runs the benchmark: `threads` independent worlds, each timed for `seconds` of wall time, or,
/// with `max_steps`, each stepped exactly that many times (rounded up to 50) whatever the time:
/// the same work for every build, so that instruction counts (valgrind) compare builds on a
/// machine whose speed drifts.
pub fn bench_sim(
    cfg: &SceneConfig,
    object: &str,
    seconds: f64,
    max_steps: Option<u64>,
    threads: usize,
) -> Result<BenchSimReport> {
    let threads = threads.max(1);
    let mut cfg = cfg.clone();
    cfg.object_xy_noise = 0.0;
    cfg.object_yaw_noise = 0.0;
    let scene = GraspScene::new(&cfg, object, None)?;
    let barrier = std::sync::Barrier::new(threads);
    let results: Vec<Result<(u64, f64, StabilityReport)>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|_| s.spawn(|| run_one(&scene, seconds, max_steps, &barrier)))
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(crate::TaskError::Invalid {
                        what: "bench thread".into(),
                        message: "panicked".into(),
                    })
                })
            })
            .collect()
    });
    let mut per = Vec::new();
    let mut steps = 0;
    let mut wall: f64 = 0.0;
    let mut stability = None;
    for r in results {
        let (s, w, st) = r?;
        per.push(s as f64 / w);
        steps += s;
        wall = wall.max(w);
        stability.get_or_insert(st);
    }
    Ok(BenchSimReport {
        backend: crate::backend(&cfg.backend)?.name.into(),
        physics_steps_per_s: steps as f64 / wall,
        threads,
        per_thread_steps_per_s: per,
        steps,
        wall_s: wall,
        dt: cfg.physics.dt as f64,
        object: object.to_owned(),
        stability: stability.expect("at least one thread"),
    })
}
