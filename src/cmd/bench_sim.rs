//! `vt-magic bench-sim`: physics throughput of the full grasp scene.

/// Arguments of `vt-magic bench-sim`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Wall time to measure per world (s).
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    /// Step each world exactly this many times (rounded up to 50) instead of for `--seconds`:
    /// the same work for every build, for instruction-count comparisons (valgrind) on a
    /// machine whose speed drifts.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Independent worlds, one per thread.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// The object held (a name from assets/objects or a TOML path).
    #[arg(long, default_value = "ball")]
    pub object: String,
    /// The simulator backend.
    #[command(flatten)]
    pub backend: super::BackendArgs,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.seconds > 0.0 && args.seconds.is_finite(),
        "--seconds must be positive, got {}",
        args.seconds
    );
    anyhow::ensure!(args.steps != Some(0), "--steps must be positive, got 0");
    anyhow::ensure!(
        (1..=256).contains(&args.threads),
        "--threads must be in 1..=256, got {}",
        args.threads
    );
    let cfg = args.backend.scene_config()?;
    tracing::info!(seconds = args.seconds, threads = args.threads, object = %args.object, "bench-sim");
    let r = vt_tasks::bench_sim(&cfg, &args.object, args.seconds, args.steps, args.threads)?;
    if args.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!(
            "{:.0} physics steps/s ({} thread(s): {:?}); dt {} s; hold {:.1} s: lifted {:.1} cm, penetration {:.2} mm, drift {:.2} mm, NaN {}",
            r.physics_steps_per_s,
            r.threads,
            r.per_thread_steps_per_s.iter().map(|v| v.round()).collect::<Vec<_>>(),
            r.dt,
            r.stability.hold_s,
            r.stability.lifted_m * 100.0,
            r.stability.max_penetration_m * 1000.0,
            r.stability.max_drift_m * 1000.0,
            r.stability.nan
        );
    }
    Ok(())
}
