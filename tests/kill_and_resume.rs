//! Issue 13, item 5: `kill -9` survives. A short `vt-magic train` is killed with SIGKILL as soon
//! as its first grasp-phase checkpoint exists, resumed with `--resume`, and then: every file of
//! the run directory loads, at most one checkpoint interval was lost, and the resumed
//! metrics.csv continues the interrupted one (its rows up to the checkpoint unchanged, then one
//! row per logging interval, none duplicated or missing, up to the budget).
//!
//! Deterministic: the kill point varies with the machine's speed, but every assertion holds for
//! any kill point after the first checkpoint; nothing is timed.

use crate::common;

use std::path::Path;
use std::process::{Command, Stdio};

const LOG_EVERY: u64 = 200;
const CHECKPOINT_EVERY: u64 = 400;
const BUDGET: u64 = 2400;

/// The tiny training config with a longer grasp budget.
fn config() -> String {
    common::tiny_config(BUDGET, CHECKPOINT_EVERY, LOG_EVERY)
}

fn train(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vt-magic"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .arg("train")
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// The env-step column of metrics.csv, after checking every row is whole.
fn rows(text: &str) -> Vec<u64> {
    let mut lines = text.lines();
    let header = lines.next().expect("metrics.csv has a header");
    let width = header.split(',').count();
    lines
        .map(|l| {
            assert_eq!(l.split(',').count(), width, "a partial row: {l}");
            l.split(',').next().unwrap().parse().expect(l)
        })
        .collect()
}

/// Loads every file of the run directory; returns the grasp checkpoint's env steps.
fn all_files_load(dir: &Path) -> u64 {
    let mut grasp_steps = None;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        match name.as_str() {
            "config.toml" => {
                vt_tasks::train::TrainConfig::load(&path).unwrap();
            }
            "metrics.csv" | "approach.csv" => {
                let text = std::fs::read_to_string(&path).unwrap();
                let width = text.lines().next().unwrap().split(',').count();
                assert!(text.ends_with('\n'), "{name} ends mid-row");
                for l in text.lines() {
                    assert_eq!(l.split(',').count(), width, "{name}: {l}");
                }
            }
            "grasp.safetensors" => {
                let c = vt_marl::Checkpoint::load(&path, "maddpg").unwrap();
                grasp_steps = Some(c.meta_parse::<u64>("env_steps").unwrap());
            }
            "approach.safetensors" => {
                vt_marl::Checkpoint::load(&path, "npg").unwrap();
            }
            "approach_policy.safetensors" => {
                vt_marl::Checkpoint::load(&path, "approach-actor").unwrap();
            }
            "policy.safetensors" => {} // loaded with the run below
            "train.json" => {
                let t: vt_tasks::results::sweep::TrainSummary =
                    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
                assert!(t.env_steps >= BUDGET && t.wall_s > 0.0, "{t:?}");
            }
            "policy_last.safetensors" => {
                vt_marl::Checkpoint::load(&path, "vt-magic-policy").unwrap();
            }
            "selected.json" => {
                let s: vt_tasks::train::Selected =
                    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
                assert!((0.0..=1.0).contains(&s.eval_success), "{s:?}");
            }
            "curve.png" => {
                let b = std::fs::read(&path).unwrap();
                assert!(b.starts_with(b"\x89PNG\r\n\x1a\n"), "curve.png");
                assert_eq!(
                    &b[b.len() - 8..b.len() - 4],
                    b"IEND",
                    "curve.png is cut short"
                );
            }
            // The killed trainer's claim on the directory: stale once it is gone.
            ".train.lock" => {
                let text = std::fs::read_to_string(&path).unwrap();
                assert!(text.starts_with("pid "), "{text}");
                assert_eq!(
                    vt_tasks::RunLock::holder(dir),
                    None,
                    "a dead holder: {text}"
                );
            }
            // A write the kill interrupted leaves its temporary (never read by anything).
            n if n.starts_with('.') && n.contains(".tmp") => {}
            other => panic!("unexpected file {other} in the run directory"),
        }
    }
    // (Killed between the learner's and the actors' save, the actors are not there yet.)
    if dir.join("policy.safetensors").exists() {
        vt_tasks::train::load_run(dir).unwrap();
    }
    grasp_steps.expect("a grasp checkpoint")
}

#[test]
fn a_run_killed_with_sigkill_resumes_where_its_checkpoint_was() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("tiny.toml");
    std::fs::write(&cfg, config()).unwrap();
    let out = tmp.path().join("run");
    let out_s = out.to_str().unwrap();
    let mut child = train(&[
        "--object",
        "ball",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out_s,
    ])
    .spawn()
    .unwrap();
    // Kill as soon as the first grasp checkpoint exists (mid-grasp training).
    let ckpt = out.join("grasp.safetensors");
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("train ended ({status}) before the kill: raise BUDGET");
        }
        if ckpt.exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    let status = child.wait().unwrap();
    assert!(!status.success(), "{status}");

    assert!(
        out.join(vt_tasks::RunLock::FILE).exists(),
        "a killed trainer cannot remove its lock"
    );
    let at_kill = all_files_load(&out);
    assert!(
        !out.join("train.json").exists(),
        "a killed run says it was trained"
    );
    let before = std::fs::read_to_string(out.join("metrics.csv")).unwrap_or_default();
    let before_rows = if before.is_empty() {
        vec![]
    } else {
        rows(&before)
    };
    // At most one checkpoint interval lost: the rows run past the checkpoint by less than one
    // more checkpoint boundary.
    let last = before_rows.last().copied().unwrap_or(0);
    assert!(
        last / CHECKPOINT_EVERY <= at_kill / CHECKPOINT_EVERY + 1,
        "rows up to {last} but the checkpoint holds {at_kill} env steps"
    );
    assert!(at_kill < BUDGET, "killed after the budget ({at_kill})");

    let done = train(&["--resume", "--out", out_s]).output().unwrap();
    assert!(
        done.status.success(),
        "resume failed: {}",
        String::from_utf8_lossy(&done.stderr)
    );
    // The resumed trainer took the stale lock over and released it.
    assert!(!out.join(vt_tasks::RunLock::FILE).exists());
    let end = all_files_load(&out);
    assert!(end >= BUDGET, "resumed run stopped at {end}");
    // Trained to its budget, without --json: the run says so itself (what sweep/report read).
    let summary: vt_tasks::results::sweep::TrainSummary =
        serde_json::from_str(&std::fs::read_to_string(out.join("train.json")).unwrap()).unwrap();
    assert_eq!(summary.env_steps, end);
    let after = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    // The rows up to the checkpoint are kept as they were, byte for byte.
    let kept: Vec<&str> = before
        .lines()
        .filter(|l| {
            l.split(',')
                .next()
                .and_then(|c| c.parse::<u64>().ok())
                .is_none_or(|s| s <= at_kill)
        })
        .collect();
    let resumed: Vec<&str> = after.lines().collect();
    assert_eq!(&resumed[..kept.len()], &kept[..], "the kept rows changed");
    // One row per logging interval from the first to the budget: none duplicated or missing.
    let steps = rows(&after);
    let intervals: Vec<u64> = steps.iter().map(|s| s / LOG_EVERY).collect();
    let expected: Vec<u64> = (1..=intervals.len() as u64).collect();
    assert_eq!(intervals, expected, "env steps of the rows: {steps:?}");
    assert!(*steps.last().unwrap() >= BUDGET, "{steps:?}");
}
