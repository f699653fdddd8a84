//! `vt-magic render`: a picture of a grasp — the final pose after a trial of the scripted
//! executor, or of a trained run's learned policy (`--run`), or the reference grasp drawn
//! kinematically.

use std::path::PathBuf;
use vt_tasks::eval::{run_trial, EvalConfig};
use vt_tasks::grasp::scripted::{ScriptConfig, ScriptedGrasp};
use vt_tasks::grasp::ReferenceGrasp;
use vt_tasks::results::picture::{learned_grasp_picture, reference_picture, sim_picture};
use vt_tasks::{grasp_path, GraspScene};

/// Arguments of `vt-magic render`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Object name (assets/objects/<name>.toml), or a path to an object TOML, a mesh or an
    /// object URDF (a generated object's file is written beside `--out`); not with `--run`.
    #[arg(long, required_unless_present = "run", conflicts_with = "run")]
    pub object: Option<String>,
    /// A trained run directory: draw the learned policy's final grasp.
    #[arg(long)]
    pub run: Option<PathBuf>,
    /// How a mesh or URDF object is made (give the same as to `grasps synth`).
    #[command(flatten)]
    pub mesh: super::MeshArgs,
    /// The simulator backend (with `--run`, the run's own config decides).
    #[command(flatten)]
    pub backend: super::BackendArgs,
    /// The PNG to write (atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the trial (object placement).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Draw the reference grasp kinematically instead of simulating the executor.
    #[arg(long)]
    pub reference: bool,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(dir) = &args.run {
        return render_run(dir, &args);
    }
    let cfg = args.backend.scene_config()?;
    let object = vt_tasks::resolve_object(
        args.object.as_deref().unwrap_or_default(),
        &args.mesh.options(),
    )?;
    if let Some(dir) = args.out.parent() {
        super::write_generated_objects(std::slice::from_ref(&object), dir)?;
    }
    let scene = GraspScene::for_object(&cfg, object, None)?;
    let grasp = ReferenceGrasp::load(grasp_path(&scene.object.name))?;
    let model = &scene.spec.robot;
    let table = scene.spec.table.clone();
    let img = if args.reference {
        let object_world = nalgebra::Isometry3::translation(
            cfg.object_xy[0],
            cfg.object_xy[1],
            cfg.table_top_z - scene.object.min_z(),
        );
        reference_picture(
            model,
            &scene.hand,
            &grasp,
            &scene.object,
            &object_world,
            table.as_ref(),
        )?
    } else {
        let mut sim = scene.sim()?;
        let mut policy = ScriptedGrasp::new(
            model.clone(),
            scene.hand.clone(),
            grasp,
            ScriptConfig::default(),
        )?;
        let (r, _) = run_trial(
            &mut sim,
            &scene.hand,
            &mut policy,
            &vt_tasks::eval_config_for(&scene, &EvalConfig::default()),
            args.seed,
            None,
        )?;
        tracing::info!(success = r.success, rise_m = r.max_rise_m, failure = ?r.failure, "trial {}", args.seed);
        sim_picture(&sim, &scene, (640, 480))?
    };
    img.write_png(&args.out)?;
    tracing::info!("wrote {}", args.out.display());
    Ok(())
}

/// The learned policy's final grasp after the trial seeded `--seed`.
fn render_run(dir: &std::path::Path, args: &Args) -> anyhow::Result<()> {
    let (img, r) = learned_grasp_picture(dir, args.seed, (640, 480))?;
    tracing::info!(success = r.success, rise_m = r.max_rise_m, failure = ?r.failure, "trial {}", args.seed);
    img.write_png(&args.out)?;
    tracing::info!("wrote {}", args.out.display());
    Ok(())
}
