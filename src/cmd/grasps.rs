//! `vt-magic grasps synth`: synthesise reference grasps and write `assets/grasps/<object>.toml`;
//! `vt-magic grasps check`: measure grasp files again from their recorded contacts.

use anyhow::Context;
use rayon::prelude::*;
use std::path::PathBuf;
use vt_tasks::grasp::{synthesize_candidates, SynthConfig};

/// Arguments of `vt-magic grasps`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub command: Sub,
}

/// `grasps` subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum Sub {
    /// Find one static reference grasp per object by search against its geometry.
    Synth {
        /// Object name (assets/objects/<name>.toml), a path to an object TOML, a mesh (.obj,
        /// .stl) or an object URDF, a comma-separated list of them, or `all` (the paper's 8).
        /// A mesh or URDF object's generated object file is written beside the grasps.
        #[arg(long)]
        object: String,
        /// How a mesh or URDF object is made.
        #[command(flatten)]
        mesh: super::MeshArgs,
        /// Output directory.
        #[arg(long, default_value = "assets/grasps")]
        out_dir: PathBuf,
        /// Seed of the local refinement.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print one JSON object summarising the grasps.
        #[arg(long)]
        json: bool,
        /// Physics check: the scripted executor must lift each candidate on this many seeded
        /// placements (seeds 1000…); 0 skips the check and keeps the best geometric grasp.
        /// [10: with 4 and no shake, kept grasps held the water bottle in 88 % and the light
        /// bulb in 60 % of the 50 evaluation trials; with 10, 96 % and 100 %; with the shake
        /// check as well, 100 % and 100 %.]
        #[arg(long, default_value_t = 10)]
        physics_trials: usize,
        /// Skip the shake part of the physics check (by default a candidate must also hold on
        /// through the evaluation's shake test along x, y and z, or else the one surviving the
        /// most shaking is kept).
        #[arg(long)]
        no_shake_check: bool,
        /// How many ranked candidates the physics check may try (the synthesis default if
        /// unset).
        #[arg(long)]
        candidates: Option<usize>,
        /// The search's settings: a TOML file of `SynthConfig` fields (yaws, offsets, palm
        /// gaps, pitches, refinement, ...); unset fields keep their defaults.
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Measure grasp files again from their recorded contacts: force closure, ε, the lift
    /// capacity, and the total grip (normal) force that holding the object's weight takes.
    Check {
        /// Object name (assets/objects/<name>.toml), a path to an object TOML, a mesh or an
        /// object URDF, a comma-separated list of them, or `all` (the paper's 8).
        #[arg(long)]
        object: String,
        /// How a mesh or URDF object is made.
        #[command(flatten)]
        mesh: super::MeshArgs,
        /// Directory of the grasp files.
        #[arg(long, default_value = "assets/grasps")]
        dir: PathBuf,
        /// Write the measured quality (force closure, ε, lift) back into each file
        /// (atomically); the rest of the file is kept as it is.
        #[arg(long)]
        update: bool,
        /// Print one JSON object, per object the measured and the recorded values.
        #[arg(long)]
        json: bool,
    },
}

/// `grasps check`.
fn check(
    object: String,
    mesh: &super::MeshArgs,
    dir: PathBuf,
    update: bool,
    json: bool,
) -> anyhow::Result<()> {
    let metric = SynthConfig::default().quality;
    let mut summary = std::collections::BTreeMap::new();
    for spec in super::resolve_objects(&object, mesh)? {
        let path = dir.join(format!("{}.toml", spec.name));
        let mut g = vt_tasks::grasp::ReferenceGrasp::load(&path)?;
        let r = g
            .measure(&spec, &metric)
            .with_context(|| format!("{}: quality", path.display()))?;
        // Total normal force holding the weight takes (N); none when it cannot.
        let grip = (r.lift > 0.0).then(|| spec.mass() * 9.81 / r.lift);
        tracing::info!(
            object = %spec.name,
            force_closure = r.force_closure,
            epsilon = r.epsilon,
            lift = r.lift,
            mass_kg = spec.mass(),
            grip_needed_n = grip,
            recorded_epsilon = g.quality.epsilon,
            "{}",
            path.display()
        );
        summary.insert(
            spec.name.clone(),
            CheckJson {
                path: path.clone(),
                force_closure: r.force_closure,
                epsilon: r.epsilon,
                lift: r.lift,
                mass_kg: spec.mass(),
                grip_needed_n: grip,
                recorded: QualityJson {
                    force_closure: g.quality.force_closure,
                    epsilon: g.quality.epsilon,
                    lift: g.quality.lift,
                },
            },
        );
        if update {
            g.quality.force_closure = r.force_closure;
            g.quality.epsilon = r.epsilon;
            g.quality.lift = r.lift;
            g.save(&path)?;
        }
    }
    if json {
        println!("{}", serde_json::to_string(&summary)?);
    }
    Ok(())
}

/// The physics check's record for a grasp file's `method`.
fn physics_note(check: &vt_tasks::PhysicsCheck, trials: usize) -> String {
    let ok = check.successes.get(check.chosen).copied().unwrap_or(0);
    let mut note = format!(
        "; physics check: candidate {} lifted and held {ok}/{trials} seeded placements",
        check.chosen
    );
    if !check.shake.is_empty() {
        let per_axis: Vec<String> = check
            .shake
            .iter()
            .map(|s| {
                let axis = ["x", "y", "z"].get(s.axis).copied().unwrap_or("?");
                if s.fell {
                    format!("{axis} fell after {} half-periods", s.half_periods_survived)
                } else {
                    format!("{axis} held")
                }
            })
            .collect();
        note += &format!(", shake test: {}", per_axis.join(", "));
    }
    note + &format!(
        " (successes of the candidates tried, best geometric first: {:?})",
        check.successes
    )
}

/// One `grasps synth` run's settings, shared by the objects it synthesises.
struct SynthJob<'a> {
    model: &'a vt_sim::RobotModel,
    hand: &'a vt_tasks::HandLayout,
    cfg: &'a SynthConfig,
    out_dir: &'a std::path::Path,
    physics_trials: usize,
    shake_check: bool,
}

impl SynthJob<'_> {
    /// Synthesises, checks and writes the grasp of the object `spec` (`name` as given on the
    /// command line); returns its JSON summary.
    fn run(&self, name: &str, spec: &vt_sim::ObjectSpec) -> anyhow::Result<(String, SynthJson)> {
        let t0 = std::time::Instant::now();
        let scene_cfg = vt_tasks::SceneConfig::default();
        let candidates = synthesize_candidates(self.model, self.hand, spec, &scene_cfg, self.cfg)
            .with_context(|| format!("object `{name}`"))?;
        let g = if self.physics_trials > 0 {
            let seeds: Vec<u64> = (1000..1000 + self.physics_trials as u64).collect();
            let shake_cfg = vt_tasks::eval::ShakeConfig::default();
            let (mut g, check) = vt_tasks::select_by_physics(
                &scene_cfg,
                spec,
                candidates,
                &seeds,
                &vt_tasks::grasp::scripted::ScriptConfig::default(),
                self.shake_check.then_some(&shake_cfg),
            )?;
            g.method += &physics_note(&check, self.physics_trials);
            g
        } else {
            let first = candidates.into_iter().next();
            first.expect("synthesis returns at least one")
        };
        let path = self.out_dir.join(format!("{}.toml", spec.name));
        g.save(&path)?;
        let q = &g.quality;
        tracing::info!(
            object = %spec.name,
            force_closure = q.force_closure,
            epsilon = q.epsilon,
            lift = q.lift,
            contacts = q.contacts.len(),
            penetration_mm = q.max_penetration_m * 1e3,
            seconds = t0.elapsed().as_secs_f64(),
            "wrote {}",
            path.display()
        );
        let fingertips: std::collections::BTreeMap<&'static str, f64> = q
            .fingertip_distance_m
            .iter()
            .map(|(p, d)| (p.name(), *d))
            .collect();
        Ok((
            spec.name.clone(),
            SynthJson {
                path: path.clone(),
                force_closure: q.force_closure,
                epsilon: q.epsilon,
                lift: q.lift,
                contacts: q.contacts.len(),
                max_penetration_m: q.max_penetration_m,
                fingertip_distance_m: fingertips,
                seconds: t0.elapsed().as_secs_f64(),
            },
        ))
    }
}

/// What `grasps check --json` says of one object: the quality measured now, and what its file
/// records.
#[derive(serde::Serialize)]
struct CheckJson {
    path: std::path::PathBuf,
    force_closure: bool,
    epsilon: f64,
    lift: f64,
    mass_kg: f64,
    /// The total normal force the object's weight takes (N; `null` without lift capacity).
    grip_needed_n: Option<f64>,
    recorded: QualityJson,
}

/// A grasp file's recorded quality.
#[derive(serde::Serialize)]
struct QualityJson {
    force_closure: bool,
    epsilon: f64,
    lift: f64,
}

/// What `grasps synth --json` says of one object's new grasp.
#[derive(serde::Serialize)]
pub struct SynthJson {
    path: std::path::PathBuf,
    force_closure: bool,
    epsilon: f64,
    lift: f64,
    contacts: usize,
    max_penetration_m: f64,
    /// Per finger: fingertip-to-surface signed distance (m).
    fingertip_distance_m: std::collections::BTreeMap<&'static str, f64>,
    seconds: f64,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Sub::Synth {
            object,
            mesh,
            out_dir,
            seed,
            json,
            physics_trials,
            no_shake_check,
            candidates,
            config,
        } => {
            let objects = super::object_names(&object);
            let model = vt_sim::load_urdf(vt_tasks::default_urdf())?;
            let hand = vt_tasks::HandLayout::new(&model)?;
            let defaults: SynthConfig = match &config {
                None => SynthConfig::default(),
                Some(path) => super::load_toml(path, "synthesis config")?,
            };
            let cfg = SynthConfig {
                seed,
                candidates: candidates.unwrap_or(defaults.candidates).max(1),
                ..defaults
            };
            // Every object is read before any work starts: a bad one fails fast.
            let resolved = super::resolve_objects(&object, &mesh)?;
            super::write_generated_objects(&resolved, &out_dir)?;
            let specs: Vec<_> = objects.iter().zip(&resolved).collect();
            // Objects in parallel on rayon's pool (each search is single-threaded and
            // independent, so the files are the same as one at a time).
            let bar = super::progress_bar(
                objects.len() as u64,
                "grasps synth [{bar:30}] {pos}/{len} objects {elapsed} {msg}",
            );
            let job = SynthJob {
                model: &model,
                hand: &hand,
                cfg: &cfg,
                out_dir: &out_dir,
                physics_trials,
                shake_check: !no_shake_check,
            };
            let results: Vec<anyhow::Result<(String, SynthJson)>> = specs
                .par_iter()
                .map(|(name, spec)| {
                    let r = job.run(name, spec);
                    bar.inc(1);
                    bar.set_message(spec.name.clone());
                    r
                })
                .collect();
            bar.finish_and_clear();
            let mut summary = std::collections::BTreeMap::new();
            for r in results {
                let (name, v) = r?;
                summary.insert(name, v);
            }
            if json {
                println!("{}", serde_json::to_string(&summary)?);
            }
            Ok(())
        }
        Sub::Check {
            object,
            mesh,
            dir,
            update,
            json,
        } => check(object, &mesh, dir, update, json),
    }
}
