//! `vt-magic bench-train`: grasp-phase training throughput of a method, network updates
//! included (docs/design.md §6) — the speed goal of a sweep, measured rather than asserted.

/// Arguments of `vt-magic bench-train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The method (`vt-magic`, `sapg`, … see `train --help`).
    #[arg(long, default_value = "vt-magic")]
    pub method: String,
    /// Object name (assets/objects/<name>.toml) or object file.
    #[arg(long, default_value = "ball")]
    pub object: String,
    /// Wall seconds to train for (the approach is not trained: an untrained approach actor
    /// starts each episode, which costs the same per step).
    #[arg(long, default_value_t = 30.0)]
    pub seconds: f64,
    /// Threads of the pool the env copies and updates run on.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// A TOML of `TrainConfig` fields (as `train --config`).
    #[arg(long)]
    pub config: Option<std::path::PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        (1..=256).contains(&args.threads),
        "--threads must be in 1..=256, got {}",
        args.threads
    );
    anyhow::ensure!(
        args.seconds.is_finite() && args.seconds > 0.0,
        "--seconds must be > 0, got {}",
        args.seconds
    );
    let mut cfg = match &args.config {
        Some(p) => vt_tasks::train::TrainConfig::load(p)?,
        None => vt_tasks::train::TrainConfig::default(),
    };
    cfg.method = vt_tasks::train::Method::parse(&args.method)?;
    cfg.object = args.object.clone();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()?;
    let r = pool.install(|| vt_tasks::train::bench_train(&cfg, args.seconds))?;
    if args.json {
        let mut v = serde_json::to_value(&r)?;
        v["threads"] = args.threads.into();
        println!("{v}");
    } else {
        println!(
            "{} on {}: {:.1} env steps/s, {:.2} updates/s ({} steps in {:.1} s; rollouts {:.1} s, updates {:.1} s) on {} threads",
            r.method, r.object, r.env_steps_per_s, r.updates_per_s, r.env_steps, r.wall_s,
            r.rollout_s, r.update_s, args.threads
        );
        if let (Some(f), Some(rate)) = (r.update_flops_per_env_step, r.update_gflop_per_s) {
            println!(
                "updates: {:.1} MFLOP per env step at {rate:.1} GFLOP/s (this machine's large products: {:.1} GFLOP/s, so at most {:.0} env steps/s at this update schedule)",
                f / 1e6,
                r.machine_gemm_gflop_per_s,
                r.update_bound_env_steps_per_s.unwrap_or(f64::NAN)
            );
        }
    }
    Ok(())
}
