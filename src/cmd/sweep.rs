//! `vt-magic sweep`: every (method, object, seed) of a grid as one `vt-magic train` and one
//! `vt-magic eval` child process, into the layout of `vt_tasks::results::sweep`
//! (`OUT/<method>/<object>/seed<S>`), `--jobs` at a time. A run's state is read from its files
//! (eval.json: finished; train.json: trained; config.toml: interrupted, resumed with
//! `--resume`), so a sweep started again after a kill or a crash continues where each run's last
//! checkpoint was. Children are separate processes so that runs share no memory and a crash
//! of one is the failure of that run only. A run another process is training (its
//! `vt_tasks::RunLock`) is left to that process, so sweeps of overlapping grids share the work.

use anyhow::Context as _;
use std::io::{BufRead as _, Read as _, Write as _};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use vt_tasks::results::sweep::{
    budget, env_steps_done, RunKey, RunState, SweepDir, APPROACH_CACHE, EVAL_JSON, EVAL_LOG,
    SWEEP_JSON, TRAIN_JSON, TRAIN_LOG,
};
use vt_tasks::train::{Method, TrainConfig};

/// Set in the environment of the sweep's children: they watch their stdin ([`watch_parent`]).
const CHILD_ENV: &str = "VT_MAGIC_SWEEP_CHILD";

/// Arguments of `vt-magic sweep`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Methods: `all` (the seven the paper compares; others, such as vt-matd3, by name) or a
    /// comma-separated list of `vt-magic train --method` names.
    #[arg(long, default_value = "all")]
    pub methods: String,
    /// Objects: `all` (the paper's 8) or a comma-separated list of names or object files (a
    /// file's run directories are named by its stem).
    #[arg(long, default_value = "all")]
    pub objects: String,
    /// Training seeds, comma-separated.
    #[arg(long, default_value = "0,1,2")]
    pub seeds: String,
    /// The sweep's root directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Runs at a time [default: the available parallelism]; each child gets
    /// RAYON_NUM_THREADS = max(1, cores / jobs).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// A TOML of `TrainConfig` fields for new runs (resumed runs keep their own config.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Grasp-phase env-step budget of new and resumed runs (resumed: a longer budget).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Evaluation trials per run.
    #[arg(long, default_value_t = 50)]
    pub trials: usize,
    /// Print one JSON summary at the end.
    #[arg(long)]
    pub json: bool,
}

/// In a child of the sweep (its environment has [`CHILD_ENV`]): a thread reads stdin, which
/// the sweep holds open. A `stop` line sets `stop` (training checkpoints at the end of its
/// round and exits) or, without a flag, exits; end of input means the sweep is gone, however
/// it died (even SIGKILL), and the child exits at once, so that no orphan keeps writing a run
/// directory that a restarted sweep resumes. Lost: at most the work since the last checkpoint;
/// every file is written atomically, so nothing is left half-written.
pub fn watch_parent(stop: Option<Arc<AtomicBool>>) {
    if std::env::var_os(CHILD_ENV).is_none() {
        return;
    }
    std::thread::spawn(move || {
        let mut line = String::new();
        loop {
            line.clear();
            match std::io::stdin().lock().read_line(&mut line) {
                Ok(0) | Err(_) => std::process::exit(130),
                Ok(_) if line.trim() == "stop" => match &stop {
                    Some(s) => s.store(true, Ordering::SeqCst),
                    None => std::process::exit(130),
                },
                Ok(_) => {}
            }
        }
    });
}

/// One run of the grid.
struct Run {
    key: RunKey,
    /// What `--object` the children get (a name or a file).
    object_arg: String,
    dir: PathBuf,
    /// Grasp-phase env-step budget.
    budget: u64,
    /// Grasp-phase env steps done (metrics.csv).
    done: u64,
    state: RunState,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Train,
    Eval,
}

/// A running child.
struct Slot {
    run: usize,
    phase: Phase,
    child: Child,
    /// Held open while the child runs ([`watch_parent`]).
    stdin: Option<ChildStdin>,
    stdout: std::thread::JoinHandle<String>,
}

/// A failed run.
struct Failed {
    run: usize,
    phase: Phase,
    log: PathBuf,
    why: String,
}

fn parse_list<T>(
    arg: &str,
    what: &str,
    parse: impl Fn(&str) -> anyhow::Result<T>,
) -> anyhow::Result<Vec<T>> {
    arg.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| parse(s).with_context(|| format!("--{what}: `{s}`")))
        .collect()
}

/// `v` without repeats, in its order (a repeated method or seed would be one run twice).
fn unique<T: PartialEq>(v: Vec<T>) -> Vec<T> {
    let mut out = Vec::with_capacity(v.len());
    for x in v {
        if !out.contains(&x) {
            out.push(x);
        }
    }
    out
}

/// The sweep's record of how it was started (`sweep.json`, read by `report`).
#[derive(serde::Serialize)]
struct SweepJson<'a> {
    command: &'a str,
    machine: String,
    jobs: usize,
    rayon_threads_per_run: usize,
}

/// What `sweep --json` prints.
#[derive(serde::Serialize)]
struct SweepOutJson<'a> {
    sweep: &'a std::path::Path,
    runs: usize,
    finished: usize,
    failed: Vec<FailedJson<'a>>,
    /// Runs left to the processes that hold their locks.
    locked: Vec<String>,
    /// Whether Ctrl-C stopped it.
    stopped: bool,
}

/// A run of the sweep that failed, and where its log is.
#[derive(serde::Serialize)]
struct FailedJson<'a> {
    run: String,
    phase: &'static str,
    log: &'a std::path::Path,
    why: &'a str,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(args.trials > 0, "--trials must be at least 1");
    let methods: Vec<Method> = unique(if args.methods == "all" {
        Method::paper().collect()
    } else {
        parse_list(&args.methods, "methods", |s| Ok(Method::parse(s)?))?
    });
    let objects: Vec<(String, String)> = super::object_names(&args.objects)
        .into_iter()
        .filter(|o| !o.is_empty())
        .map(|o| {
            let spec = vt_tasks::resolve_object(&o, &Default::default())
                .with_context(|| format!("--objects: `{o}`"))?;
            Ok((spec.name, o))
        })
        .collect::<anyhow::Result<_>>()?;
    for (k, (name, arg)) in objects.iter().enumerate() {
        if let Some((_, other)) = objects[..k].iter().find(|(n, _)| n == name) {
            anyhow::bail!("--objects: `{other}` and `{arg}` are both the object `{name}`");
        }
    }
    let seeds: Vec<u64> = unique(parse_list(&args.seeds, "seeds", |s| Ok(s.parse()?))?);
    anyhow::ensure!(
        !methods.is_empty() && !objects.is_empty() && !seeds.is_empty(),
        "the grid is empty: give --methods, --objects and --seeds"
    );
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = args.jobs.unwrap_or(cores);
    anyhow::ensure!(jobs > 0, "--jobs must be at least 1");
    let threads = (cores / jobs).max(1);
    // The budget of a new run: what its train child will use.
    let new_budget = match (args.steps, &args.config) {
        (Some(s), _) => s,
        (None, Some(f)) => TrainConfig::load(f)?.grasp_training.env_steps,
        (None, None) => TrainConfig::default().grasp_training.env_steps,
    };
    let sweep = SweepDir(args.out.clone());
    let mut runs = Vec::new();
    for m in &methods {
        for (name, arg) in &objects {
            for &seed in &seeds {
                let key = RunKey {
                    method: m.name().into(),
                    object: name.clone(),
                    seed,
                };
                let dir = sweep.run(&key);
                let state = RunState::of(&dir);
                let own = budget(&dir)?;
                let budget = match state {
                    RunState::New => new_budget,
                    RunState::Interrupted => args.steps.or(own).unwrap_or(new_budget),
                    _ => own.unwrap_or(new_budget),
                };
                let done = match state {
                    RunState::Trained | RunState::Finished => budget,
                    _ => env_steps_done(&dir).min(budget),
                };
                runs.push(Run {
                    key,
                    object_arg: arg.clone(),
                    dir,
                    budget,
                    done,
                    state,
                });
            }
        }
    }
    let command = super::command_line();
    vt_tasks::write_atomic(
        &args.out.join(SWEEP_JSON),
        serde_json::to_string_pretty(&SweepJson {
            command: &command,
            machine: super::machine(),
            jobs,
            rayon_threads_per_run: threads,
        })?
        .as_bytes(),
    )?;
    let count = |s: RunState| runs.iter().filter(|r| r.state == s).count();
    eprintln!(
        "sweep {}: {} runs ({} finished, {} to evaluate, {} to resume, {} new); {jobs} at a time, \
         {threads} thread(s) each",
        args.out.display(),
        runs.len(),
        count(RunState::Finished),
        count(RunState::Trained),
        count(RunState::Interrupted),
        count(RunState::New)
    );

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                // Again: quit now; the children see their stdin close and exit too.
                std::process::exit(130);
            }
            eprintln!("\nCtrl-C: the running children checkpoint and stop (again to quit now)");
        })?;
    }
    let total: u64 = runs.iter().map(|r| r.budget).sum();
    let bar = super::progress_bar(
        total,
        "sweep [{bar:30}] {pos}/{len} grasp env steps, {msg} {elapsed} (eta {eta})",
    );
    bar.set_position(runs.iter().map(|r| r.done).sum());
    // The rate, hence the ETA, counts only the steps of this session.
    bar.reset_eta();

    let exe = std::env::current_exe().context("cannot find the vt-magic binary")?;
    let spawn = |i: usize, run: &Run, phase: Phase| -> anyhow::Result<Slot> {
        std::fs::create_dir_all(&run.dir)
            .with_context(|| format!("{}: cannot create", run.dir.display()))?;
        let mut cmd = Command::new(&exe);
        let dir = run.dir.to_string_lossy().into_owned();
        let log = match phase {
            Phase::Train => {
                let seed = run.key.seed.to_string();
                cmd.args(["train", "--method", &run.key.method, "--object"])
                    .args([&run.object_arg, "--seed", &seed, "--out", &dir, "--json"]);
                if run.state == RunState::Interrupted {
                    cmd.arg("--resume");
                } else if let Some(c) = &args.config {
                    cmd.arg("--config").arg(c);
                }
                if let Some(s) = args.steps {
                    cmd.args(["--steps", &s.to_string()]);
                }
                // Every method of one object and seed shares one approach phase.
                cmd.arg("--approach-cache")
                    .arg(args.out.join(APPROACH_CACHE));
                TRAIN_LOG
            }
            Phase::Eval => {
                let out = run.dir.join(EVAL_JSON);
                cmd.args(["eval", "--run", &dir, "--trials", &args.trials.to_string()])
                    .args(["--json", "--out"])
                    .arg(out);
                EVAL_LOG
            }
        };
        let log = run.dir.join(log);
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log)
            .with_context(|| format!("{}: cannot open", log.display()))?;
        let argv: Vec<String> = cmd
            .get_args()
            .map(|a| a.to_string_lossy().into_owned())
            .collect();
        writeln!(file, "=== vt-magic {} (from `{command}`)", argv.join(" "))?;
        let mut child = cmd
            .env("RAYON_NUM_THREADS", threads.to_string())
            .env(CHILD_ENV, "1")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(file)
            .spawn()
            .with_context(|| format!("cannot start {}", exe.display()))?;
        let mut out = child.stdout.take().context("the child has no stdout")?;
        let stdout = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = out.read_to_string(&mut s);
            s
        });
        Ok(Slot {
            run: i,
            phase,
            stdin: child.stdin.take(),
            child,
            stdout,
        })
    };

    let mut queue: std::collections::VecDeque<usize> = (0..runs.len())
        .filter(|&i| runs[i].state != RunState::Finished)
        .collect();
    let mut slots: Vec<Slot> = Vec::new();
    let mut failed: Vec<Failed> = Vec::new();
    // Runs another process is training (`vt_tasks::RunLock`): not started here.
    let mut locked: Vec<usize> = Vec::new();
    let mut stop_sent = false;
    let say = |msg: String| bar.suspend(|| eprintln!("{msg}"));
    loop {
        let stopping = stop.load(Ordering::SeqCst);
        while slots.len() < jobs && !stopping {
            let Some(i) = queue.pop_front() else { break };
            if let Some(holder) = vt_tasks::RunLock::holder(&runs[i].dir) {
                say(format!(
                    "{}: being trained by {holder}; left to it (if that process is gone, \
                     delete {})",
                    runs[i].key,
                    runs[i].dir.join(vt_tasks::RunLock::FILE).display()
                ));
                locked.push(i);
                continue;
            }
            let phase = if runs[i].state == RunState::Trained {
                Phase::Eval
            } else {
                Phase::Train
            };
            match spawn(i, &runs[i], phase) {
                Ok(s) => slots.push(s),
                Err(e) => failed.push(Failed {
                    run: i,
                    phase,
                    log: runs[i].dir.clone(),
                    why: format!("{e:#}"),
                }),
            }
        }
        if slots.is_empty() && (queue.is_empty() || stopping) {
            break;
        }
        if stopping && !stop_sent {
            for s in &mut slots {
                if let Some(stdin) = &mut s.stdin {
                    let _ = writeln!(stdin, "stop");
                }
            }
            stop_sent = true;
        }
        std::thread::sleep(std::time::Duration::from_millis(500));
        let mut k = 0;
        while k < slots.len() {
            let status = match slots[k].child.try_wait() {
                Ok(None) => {
                    k += 1;
                    continue;
                }
                Ok(Some(status)) => Ok(status),
                Err(e) => Err(e),
            };
            let slot = slots.swap_remove(k);
            let i = slot.run;
            let stdout = slot.stdout.join().unwrap_or_default();
            drop(slot.stdin);
            let run = &mut runs[i];
            let log = run.dir.join(match slot.phase {
                Phase::Train => TRAIN_LOG,
                Phase::Eval => EVAL_LOG,
            });
            let outcome = match (slot.phase, status) {
                (_, Err(e)) => Err(format!("cannot wait for the child: {e}")),
                (_, Ok(s)) if !s.success() && stop.load(Ordering::SeqCst) => {
                    say(format!("{}: stopped", run.key));
                    continue;
                }
                (_, Ok(s)) if !s.success() => Err(format!("exit status {s}")),
                (Phase::Train, Ok(_)) => match serde_json::from_str::<serde_json::Value>(&stdout) {
                    Err(e) => Err(format!("train printed no JSON ({e})")),
                    Ok(v) if v["interrupted"].as_bool() == Some(true) => {
                        run.state = RunState::Interrupted;
                        say(format!("{}: interrupted at its checkpoint", run.key));
                        continue;
                    }
                    // (`train` writes its train.json itself, before it prints.)
                    Ok(_) if !run.dir.join(TRAIN_JSON).exists() => {
                        Err(format!("train wrote no {TRAIN_JSON}"))
                    }
                    Ok(_) => {
                        run.state = RunState::Trained;
                        run.done = run.budget.max(run.done);
                        Ok(())
                    }
                },
                (Phase::Eval, Ok(_)) if run.dir.join(EVAL_JSON).exists() => {
                    run.state = RunState::Finished;
                    say(format!("{}: finished", run.key));
                    Ok(())
                }
                (Phase::Eval, Ok(_)) => Err(format!("eval wrote no {EVAL_JSON}")),
            };
            match outcome {
                Err(why) => {
                    say(format!(
                        "{}: {} failed ({why}); its log: {}",
                        run.key,
                        match slot.phase {
                            Phase::Train => "training",
                            Phase::Eval => "evaluation",
                        },
                        log.display()
                    ));
                    failed.push(Failed {
                        run: i,
                        phase: slot.phase,
                        log,
                        why,
                    });
                }
                Ok(()) if run.state == RunState::Trained && !stop.load(Ordering::SeqCst) => {
                    match spawn(i, run, Phase::Eval) {
                        Ok(s) => slots.push(s),
                        Err(e) => failed.push(Failed {
                            run: i,
                            phase: Phase::Eval,
                            log,
                            why: format!("{e:#}"),
                        }),
                    }
                }
                Ok(()) => {}
            }
        }
        for s in &slots {
            let r = &mut runs[s.run];
            if s.phase == Phase::Train {
                r.done = env_steps_done(&r.dir).min(r.budget);
            }
        }
        bar.set_position(runs.iter().map(|r| r.done).sum());
        let finished = runs
            .iter()
            .filter(|r| r.state == RunState::Finished)
            .count();
        bar.set_message(format!(
            "{finished}/{} runs finished, {} running, {} failed",
            runs.len(),
            slots.len(),
            failed.len()
        ));
    }
    bar.finish_and_clear();
    let finished = runs
        .iter()
        .filter(|r| r.state == RunState::Finished)
        .count();
    let stopped = stop.load(Ordering::SeqCst);
    eprintln!(
        "sweep {}: {finished} of {} runs finished, {} failed{}{}",
        args.out.display(),
        runs.len(),
        failed.len(),
        if locked.is_empty() {
            String::new()
        } else {
            format!(", {} left to the processes training them", locked.len())
        },
        if stopped { ", stopped" } else { "" }
    );
    if args.json {
        let out = SweepOutJson {
            sweep: &args.out,
            runs: runs.len(),
            finished,
            failed: failed
                .iter()
                .map(|f| FailedJson {
                    run: runs[f.run].key.to_string(),
                    phase: match f.phase {
                        Phase::Train => "train",
                        Phase::Eval => "eval",
                    },
                    log: &f.log,
                    why: &f.why,
                })
                .collect(),
            locked: locked.iter().map(|&i| runs[i].key.to_string()).collect(),
            stopped,
        };
        println!("{}", serde_json::to_string(&out)?);
    }
    if !failed.is_empty() {
        let list: Vec<String> = failed
            .iter()
            .map(|f| format!("{} (log {})", runs[f.run].key, f.log.display()))
            .collect();
        anyhow::bail!(
            "{} of {} runs failed: {}",
            failed.len(),
            runs.len(),
            list.join("; ")
        );
    }
    if stopped {
        return Err(super::Stopped(format!(
            "stopped with {} of {} runs unfinished; the same command continues them",
            runs.len() - finished,
            runs.len()
        ))
        .into());
    }
    Ok(())
}
