//! The `vt-magic` command-line interface: one subcommand per job (see README.md and
//! docs/design.md §6). Every subcommand with `--json` prints exactly one JSON
//! object on stdout; logs and progress bars go to stderr.
//!
//! Exit status: 0 on success, 2 on any error (bad arguments, bad input files, failed runs),
//! with a one-line message on stderr naming the file and element at fault.

mod cmd;

use clap::{Parser, Subcommand};

/// Visuo-tactile multi-agent reinforcement learning for dexterous grasping.
#[derive(Parser, Debug)]
#[command(name = "vt-magic", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Load and validate a URDF robot model and summarise it.
    Model(cmd::model::Args),
    /// Benchmark the physics backend on the full grasp scene.
    BenchSim(cmd::bench_sim::Args),
    /// Benchmark the networks (inference and training steps).
    BenchNets(cmd::bench_nets::Args),
    /// Benchmark a method's grasp-phase training throughput, updates included.
    BenchTrain(cmd::bench_train::Args),
    /// Train a learner on a physics-free validation task and report its return.
    LearnCheck(cmd::learn_check::Args),
    /// Reference grasps: synthesis.
    Grasps(cmd::grasps::Args),
    /// Run the scripted grasp executor on the reference grasps (success rate).
    Scripted(cmd::scripted::Args),
    /// Evaluate the scripted executor: success rate, shake test, the paper's tables.
    EvalScripted(cmd::scripted::Args),
    /// Draw a picture of a grasp (PNG).
    Render(cmd::render::Args),
    /// Train a method (approach and grasp phases) on one object into a run directory.
    Train(cmd::train::Args),
    /// Evaluate a trained run: success rate, shake test, the paper's tables.
    Eval(cmd::eval::Args),
    /// Train and evaluate every (method, object, seed) of a grid, resumably, N at a time.
    Sweep(cmd::sweep::Args),
    /// A sweep's results: the paper's Tables 1–4, learning curves, Fig. 4, an index.
    Report(cmd::report::Args),
    /// The learned pipeline on its defaults: evaluate the shipped policies (or `--train`).
    Demo(cmd::demo::Args),
}

fn main() {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Model(a) => cmd::model::run(a),
        Command::BenchSim(a) => cmd::bench_sim::run(a),
        Command::BenchNets(a) => cmd::bench_nets::run(a),
        Command::BenchTrain(a) => cmd::bench_train::run(a),
        Command::LearnCheck(a) => cmd::learn_check::run(a),
        Command::Grasps(a) => cmd::grasps::run(a),
        Command::Scripted(a) => cmd::scripted::run(a, false),
        Command::EvalScripted(a) => cmd::scripted::run(a, true),
        Command::Render(a) => cmd::render::run(a),
        Command::Train(a) => cmd::train::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::Report(a) => cmd::report::run(a),
        Command::Demo(a) => cmd::demo::run(a),
    };
    if let Err(e) = result {
        if let Some(stopped) = e.downcast_ref::<cmd::Stopped>() {
            eprintln!("{stopped}");
            std::process::exit(130);
        }
        eprintln!("error: {}", one_line(&e));
        std::process::exit(2);
    }
}

/// The error chain on one line, joined with ": ", skipping causes that the message already
/// quotes (the crates' errors include their source's text).
fn one_line(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if !out.contains(&c) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&c);
        }
    }
    out.replace('\n', " ")
}
