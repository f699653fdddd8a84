//! `vt-magic model`: load and validate a URDF, print a summary.

use anyhow::Context;
use std::path::PathBuf;

/// Arguments of `vt-magic model`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The URDF file.
    #[arg(long)]
    pub urdf: PathBuf,
    /// Print one JSON object: `{"joints": N, "links": N, "joint_names": [...], ...}`.
    #[arg(long)]
    pub json: bool,
}

/// What `model --json` prints (docs/design.md §6).
#[derive(serde::Serialize)]
struct ModelJson<'a, F: serde::Serialize, W: serde::Serialize> {
    robot: &'a str,
    /// Moving joints (DoFs).
    joints: usize,
    links: usize,
    joint_names: &'a [&'a str],
    fixed_joints: usize,
    /// Links with no collision or inertia (pure frames, e.g. fingertip sites).
    frames: &'a F,
    root: &'a str,
    total_mass_kg: f64,
    warnings: &'a W,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let model = vt_sim::load_urdf(&args.urdf).with_context(|| "invalid robot model".to_string())?;
    for w in &model.warnings {
        tracing::warn!("{w}");
    }
    let names = model.dof_names();
    let frames: Vec<&str> = (0..model.links.len())
        .filter(|&i| model.is_pure_frame(vt_sim::LinkId(i)))
        .map(|i| model.links[i].name.as_str())
        .collect();
    let mass: f64 = model
        .links
        .iter()
        .filter_map(|l| l.inertial.as_ref().map(|i| i.mass))
        .sum();
    if args.json {
        let out = ModelJson {
            robot: &model.name,
            joints: names.len(),
            links: model.links.len(),
            joint_names: &names,
            fixed_joints: model.joints.len() - names.len(),
            frames: &frames,
            root: &model.links[model.root.0].name,
            total_mass_kg: mass,
            warnings: &model.warnings,
        };
        println!("{}", serde_json::to_string(&out)?);
    } else {
        println!(
            "robot `{}`: {} movable joints, {} links ({} pure frames), {:.3} kg, root `{}`",
            model.name,
            names.len(),
            model.links.len(),
            frames.len(),
            mass,
            model.links[model.root.0].name
        );
        for d in 0..model.num_dofs() {
            let j = model.dof(vt_sim::JointId(d));
            let l = j.limits.expect("movable joints have limits");
            println!(
                "  {:>2} {:<6} {:?} [{:.3}, {:.3}] kp {} kd {}",
                d, j.name, j.kind, l.lower, l.upper, j.servo.kp, j.servo.kd
            );
        }
    }
    Ok(())
}
