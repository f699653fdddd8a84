//! Issue 11, items 2 and 3: `vt-magic report` on a hand-made sweep directory (the table numbers
//! are computed here by hand; missing runs are "—"), and `vt-magic sweep` on a tiny grid: a run
//! trains and evaluates, a failing run is reported with its log while the other finishes, and a
//! second sweep retrains nothing.
//!
//! Deterministic and short: the hand-made sweep has no policies (Fig. 4 draws "—" tiles), the
//! real sweep trains 200 grasp-phase env steps with tiny networks; nothing is timed.

use crate::common;

use common::{tiny_config, vt_magic};
use std::path::Path;

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

/// One run directory as `vt-magic sweep` leaves it: config.toml, metrics.csv, train.json and,
/// if `eval` is given, eval.json with the success rate and the shake results `(axis, fell,
/// displacement cm, half-periods)`.
/// A shake result: axis, fell, displacement (cm), half-periods survived.
type Shake<'a> = (&'a str, bool, f64, u64);

/// An evaluation: success rate and the shake results.
type Eval<'a> = Option<(f64, &'a [Shake<'a>])>;

fn fake_run(dir: &Path, object: &str, wall_s: f64, eval: Eval) {
    write(
        &dir.join("config.toml"),
        "seed = 0\n[grasp_training]\nenv_steps = 600\n",
    );
    let mut csv = String::from("env_steps,wall_s,episodes");
    for p in ["arm", "wrist", "thumb", "index", "middle", "ring", "little"] {
        csv += &format!(",return_{p}");
    }
    csv +=
        ",success,knocked_away,time_limit,faults,approach_ok,eval_success,critic_loss,actor_loss\n";
    csv += "300,10,5,1,1,1,1,1,1,1,0,0,0,0,5,,0.1,0.1\n";
    csv += "600,20,10,2,2,2,2,2,2,2,1,0,0,0,5,0.5,0.1,0.1\n";
    write(&dir.join("metrics.csv"), &csv);
    let Some((success, shakes)) = eval else {
        return;
    };
    write(
        &dir.join("train.json"),
        &serde_json::json!({"env_steps": 600, "approach_env_steps": 1000, "wall_s": wall_s,
            "interrupted": false})
        .to_string(),
    );
    let shake: Vec<_> = shakes
        .iter()
        .map(|(axis, fell, cm, half)| {
            serde_json::json!({"axis": axis, "seed": 0, "fell": fell,
                "max_displacement_cm": if *fell { None } else { Some(cm) },
                "half_periods_survived": half})
        })
        .collect();
    write(
        &dir.join("eval.json"),
        &serde_json::json!({"method": "vt-magic", "average_success_rate": success,
            "objects": {object: {"success_rate": success, "trials": 10, "successes": 0,
                "wall_s": 7.0, "failures": [], "shake": shake}}})
        .to_string(),
    );
}

/// Gives a [`fake_run`]'s metrics.csv today's last columns (team return, prior episodes, prior
/// successes), row k having `prior_episodes[k]` episodes of the exploration prior.
fn add_prior_columns(run: &Path, prior_episodes: &[u64]) {
    let csv = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let mut lines = csv.lines();
    let mut out = format!(
        "{},team_return,prior_episodes,prior_success\n",
        lines.next().unwrap()
    );
    for (l, p) in lines.zip(prior_episodes) {
        out += &format!("{l},1.0,{p},0\n");
    }
    write(&run.join("metrics.csv"), &out);
}

/// A CSV's row whose first fields are `key`, as fields.
fn csv_row(text: &str, key: &[&str]) -> Vec<String> {
    text.lines()
        .map(|l| l.split(',').map(String::from).collect::<Vec<_>>())
        .find(|c| c.len() >= key.len() && c.iter().zip(key).all(|(a, b)| a == b))
        .unwrap_or_else(|| panic!("no row {key:?} in\n{text}"))
}

fn num(s: &str) -> f64 {
    s.parse()
        .unwrap_or_else(|_| panic!("`{s}` is not a number"))
}

/// `vt-magic report --sweep SWEEP --out OUT EXTRA…`, asserted successful; its stdout.
fn report(sweep: &Path, out: &Path, extra: &[&str]) -> Vec<u8> {
    let mut args = vec![
        "report",
        "--sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let out = vt_magic(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// `vt-magic sweep` of VT-MAGIC on `objects`, seed 0, into `out` with the `--config` `cfg`,
/// 2 evaluation trials, `jobs` at a time, then `extra`.
fn sweep_args(out: &Path, cfg: &Path, objects: &str, jobs: u32, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = [
        "sweep",
        "--methods",
        "vt-magic",
        "--objects",
        objects,
        "--seeds",
        "0",
        "--out",
        out.to_str().unwrap(),
        "--config",
        cfg.to_str().unwrap(),
        "--trials",
        "2",
        "--jobs",
        &jobs.to_string(),
    ]
    .map(String::from)
    .to_vec();
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

#[test]
fn report_tables_give_mean_spread_and_seeds_and_dashes_for_missing_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("sweep");
    // VT-MAGIC: both objects, both seeds. VT-MAGIC-NF: the ball's seed 0 evaluated without
    // a shake (no successful grasp), its seed 1 interrupted; the water bottle never run.
    let ball0: &[_] = &[
        ("x", false, 0.4, 12),
        ("y", false, 0.6, 12),
        ("z", true, 0.0, 3),
    ];
    let ball1: &[_] = &[
        ("x", false, 0.6, 12),
        ("y", true, 0.0, 5),
        ("z", true, 0.0, 1),
    ];
    let wb0: &[_] = &[
        ("x", true, 0.0, 3),
        ("y", true, 0.0, 4),
        ("z", true, 0.0, 5),
    ];
    let wb1: &[_] = &[
        ("x", true, 0.0, 5),
        ("y", true, 0.0, 4),
        ("z", false, 1.0, 12),
    ];
    let runs: [(&str, &str, u64, f64, Eval); 6] = [
        ("vt-magic", "ball", 0, 100.0, Some((0.8, ball0))),
        ("vt-magic", "ball", 1, 200.0, Some((0.9, ball1))),
        ("vt-magic", "water_bottle", 0, 300.0, Some((0.5, wb0))),
        ("vt-magic", "water_bottle", 1, 400.0, Some((0.7, wb1))),
        ("vt-magic-nf", "ball", 0, 50.0, Some((0.6, &[]))),
        ("vt-magic-nf", "ball", 1, 0.0, None),
    ];
    for (m, o, seed, wall_s, eval) in runs {
        fake_run(
            &sweep.join(m).join(o).join(format!("seed{seed}")),
            o,
            wall_s,
            eval,
        );
    }
    // Failed trials: a hover recorded the old way (the rise only in the detail), a drop, and
    // a trial that never left the table.
    let with_failures = |run: &str, failures: serde_json::Value| {
        let path = sweep.join(run).join("eval.json");
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let o = v["objects"]
            .as_object_mut()
            .unwrap()
            .values_mut()
            .next()
            .unwrap();
        o["failures"] = failures;
        write(&path, &v.to_string());
    };
    with_failures(
        "vt-magic/ball/seed0",
        serde_json::json!([
            {"seed": 3, "why": "not_lifted", "detail": "lifted only 0.073 m"},
            {"seed": 5, "why": "dropped", "detail": "dropped after 1.2 s of hold",
             "max_rise_m": 0.12, "held_s": 1.2},
        ]),
    );
    with_failures(
        "vt-magic/water_bottle/seed1",
        serde_json::json!([{"seed": 1, "why": "not_lifted", "detail": "lifted only 0.010 m",
            "max_rise_m": 0.01, "held_s": 0.0}]),
    );
    // The ball's two VT-MAGIC runs found a perfect held-aside evaluation (their last rows).
    for seed in [0, 1] {
        let path = sweep.join(format!("vt-magic/ball/seed{seed}/metrics.csv"));
        let csv = std::fs::read_to_string(&path).unwrap();
        write(&path, &csv.replace(",0.5,0.1,0.1\n", ",1.0,0.1,0.1\n"));
    }
    // One VT-MAGIC run trained with the exploration prior (metrics of today's layout).
    add_prior_columns(&sweep.join("vt-magic/ball/seed0"), &[2, 1]);

    let docs = tmp.path().join("docs");
    let v: serde_json::Value = serde_json::from_slice(&report(&sweep, &docs, &["--json"])).unwrap();
    assert_eq!(v["runs"], 6);
    assert_eq!(v["evaluated"], 5);
    let read = |name: &str| std::fs::read_to_string(docs.join(name)).unwrap();

    // Table 1: success over seeds, mean ± sample s.d. (seeds).
    let t1 = read("table1.csv");
    let ball = csv_row(&t1, &["ball", "vt-magic"]);
    assert_eq!(ball[2], "2");
    assert!((num(&ball[3]) - 0.85).abs() < 1e-12, "{ball:?}");
    assert!(
        (num(&ball[4]) - 0.05 * 2f64.sqrt()).abs() < 1e-12,
        "{ball:?}"
    );
    let wb = csv_row(&t1, &["water_bottle", "vt-magic"]);
    assert!((num(&wb[3]) - 0.6).abs() < 1e-12 && (num(&wb[4]) - 0.1 * 2f64.sqrt()).abs() < 1e-12);
    let avg = csv_row(&t1, &["average", "vt-magic"]);
    assert!((num(&avg[3]) - 0.725).abs() < 1e-12, "{avg:?}");
    assert_eq!(avg[5], "0.86", "the paper's average beside ours");
    // A method with no run at all: empty in the CSV, "—" in the Markdown.
    assert_eq!(csv_row(&t1, &["ball", "sapg"])[2..5], ["0", "", ""]);
    let md = read("tables.md");
    assert!(
        md.contains("| Ball | 85.0 ± 7.1 (2) | — | — | — | — |"),
        "{md}"
    );
    assert!(md.contains("| Elephant | — | — | — | — | — |"), "{md}");
    assert!(md.contains("72.5 (2 of 8 objects)"), "{md}");
    // Table 4: the interrupted seed does not count; the untried object is "—".
    let t4 = read("table4.csv");
    let nf = csv_row(&t4, &["ball", "vt-magic-nf"]);
    assert_eq!(
        (nf[2].as_str(), num(&nf[3]), nf[4].as_str()),
        ("1", 0.6, "")
    );
    assert_eq!(csv_row(&t4, &["water_bottle", "vt-magic-nf"])[2], "0");
    assert!(
        md.contains("| Ball | 85.0 ± 7.1 (2) | 60.0 (1) | — |"),
        "{md}"
    );

    // Table 2: displacements over the seeds where the object held; falls counted apart.
    let t2 = read("table2.csv");
    let x = csv_row(&t2, &["vt-magic", "ball", "x"]);
    assert_eq!((x[3].as_str(), x[4].as_str()), ("2", "0"));
    assert!((num(&x[5]) - 0.5).abs() < 1e-12 && (num(&x[6]) - 0.1 * 2f64.sqrt()).abs() < 1e-12);
    assert_eq!(x[9], "0.458", "the paper's figure beside ours");
    let y = csv_row(&t2, &["vt-magic", "ball", "y"]);
    assert_eq!((y[3].as_str(), y[4].as_str(), num(&y[5])), ("2", "1", 0.6));
    assert!(md.contains("| 0.600 (1) + Fall (1) / 0.826 |"), "{md}");
    assert!(md.contains("| Fall (2) / 0.175 |"), "{md}");
    // Water bottle: half-periods over every seed, fallen or not.
    let z = csv_row(&t2, &["vt-magic", "water_bottle", "z"]);
    assert!((num(&z[7]) - 8.5).abs() < 1e-12 && (num(&z[8]) - 3.5 * 2f64.sqrt()).abs() < 1e-12);
    assert_eq!(z[9], "6 Times");
    // Table 3: evaluated but never shaken, and never run: "—", with the paper's numbers.
    let t3 = read("table3.csv");
    assert_eq!(csv_row(&t3, &["vt-magic-nf", "ball", "x"])[3], "0");
    assert!(md.contains("| VT-MAGIC-NF | x (cm) | — / 2.380 |"), "{md}");
    // The failures by kind: trials, successes (the success rates × trials: 8 + 9 + 5 + 7),
    // not lifted, hovered, dropped, on the table, lost contact, other.
    assert!(
        md.contains("| VT-MAGIC | 40 | 29 | 1 | 1 | 1 | 0 | 0 | 0 |"),
        "{md}"
    );
    let failures = read("failures.csv");
    assert!(
        failures.contains("vt-magic,ball,2,20,17,0,1,1,0,0,0\n"),
        "{failures}"
    );

    // Learning curves where there are metrics; Fig. 4 with "—" tiles; the index's figures.
    assert!(docs.join("curves/ball.png").exists());
    assert!(docs.join("curves/water_bottle.png").exists());
    assert!(!docs.join("curves/elephant.png").exists());
    let fig = std::fs::read(docs.join("fig4.png")).unwrap();
    assert!(fig.starts_with(b"\x89PNG"));
    let index = read("index.md");
    assert!(index.contains("600 env steps (6 runs)"), "{index}");
    assert!(
        index.contains("1050 s"),
        "summed train.json wall_s: {index}"
    );
    assert!(index.contains("[fig4.png](fig4.png)") && index.contains("curves/ball.png"));
    assert!(index.contains("cores"), "{index}");
    // The orderings: VT-MAGIC's ball 0.85 (seeds 0.8, 0.9) against NF's 0.6 (its seed 0).
    assert!(
        index.contains(
            "VT-MAGIC is **above** VT-MAGIC-NF (85.0 vs 60.0 %, 1 object; seed 0: above 80.0 vs \
             60.0 %, 1 object)"
        ),
        "{index}"
    );
    // Per run, per method: median (min–max) of the env steps and wall times trained.
    assert!(
        index.contains(
            "vt-magic (4 runs): 600 (600–600) env steps, 250 s (100–400 s); \
             vt-magic-nf (1 run): 600 (600–600) env steps, 50 s (50–50 s)"
        ),
        "{index}"
    );
    // Checkpoint selection: the runs with a perfect held-aside peak against the others (ball
    // 0.8 and 0.9; water bottle 0.5, 0.7 and NF ball 0.6, each with best held-aside 0.5).
    assert!(
        index.contains(
            "2 of 5 evaluated runs reached a perfect held-aside evaluation: evaluation mean \
             85.0 % (lowest 80.0 %); the other 3: best held-aside mean 0.50, evaluation mean \
             60.0 %"
        ),
        "{index}"
    );
    // Which runs learnt from the prior, and that the comparison is then not like for like.
    assert!(
        index.contains(
            "used by vt-magic (1 of 4 runs, 3 episodes); not by vt-magic-nf — \
             **not a like-for-like comparison**"
        ),
        "{index}"
    );

    // The archive: every run's small files in the sweep layout, from which a report rebuilt
    // alone (the sweep directory gone) gives the same tables.
    assert!(index.contains("[runs/](runs/)"), "{index}");
    let archive = docs.join("runs");
    for f in ["config.toml", "metrics.csv", "train.json", "eval.json"] {
        assert_eq!(
            std::fs::read(archive.join("vt-magic/ball/seed0").join(f)).unwrap(),
            std::fs::read(sweep.join("vt-magic/ball/seed0").join(f)).unwrap(),
            "{f}"
        );
    }
    assert!(archive.join("vt-magic-nf/ball/seed1/config.toml").exists());
    assert!(!archive.join("vt-magic-nf/ball/seed1/eval.json").exists());
    std::fs::remove_dir_all(&sweep).unwrap();
    let again = tmp.path().join("again");
    let v: serde_json::Value =
        serde_json::from_slice(&report(&archive, &again, &["--no-figure", "--json"])).unwrap();
    assert_eq!(
        (v["runs"].as_u64(), v["evaluated"].as_u64()),
        (Some(6), Some(5))
    );
    for f in [
        "tables.md",
        "table1.csv",
        "table2.csv",
        "table3.csv",
        "table4.csv",
    ] {
        assert_eq!(
            std::fs::read_to_string(again.join(f)).unwrap(),
            read(f),
            "{f} rebuilt from the archive"
        );
    }
    assert!(again.join("curves/ball.png").exists());
    // `--no-figure` draws no Fig. 4: none linked where there is none, and one an earlier report
    // drew stays, linked as not redrawn.
    let again_index = std::fs::read_to_string(again.join("index.md")).unwrap();
    assert!(!again_index.contains("fig4.png"), "{again_index}");
    report(&archive, &docs, &["--no-figure"]);
    assert_eq!(std::fs::read(docs.join("fig4.png")).unwrap(), fig);
    let index = read("index.md");
    assert!(
        index.contains("[fig4.png](fig4.png)") && index.contains("not redrawn"),
        "{index}"
    );
}

/// The report's prior row: the single-agent baselines learn from the prior by DAPG (the
/// `demo_episodes` of their config.toml), so a sweep whose every method used the prior is like
/// for like; a run of a version before DAPG (no such field) counts as not using it.
#[test]
fn report_counts_dapg_demonstrations_as_learning_from_the_prior() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("sweep");
    let ok: &[Shake] = &[("x", false, 0.1, 12)];
    for (m, seed) in [("vt-magic", 0), ("sapg", 0), ("sapg", 1)] {
        fake_run(
            &sweep.join(m).join("ball").join(format!("seed{seed}")),
            "ball",
            10.0,
            Some((1.0, ok)),
        );
    }
    add_prior_columns(&sweep.join("vt-magic/ball/seed0"), &[4, 4]);
    write(
        &sweep.join("sapg/ball/seed0/config.toml"),
        "seed = 0\n[grasp_training]\nenv_steps = 600\ndemo_episodes = 60\n",
    );
    let report = |docs: &str| {
        let docs = tmp.path().join(docs);
        report(&sweep, &docs, &["--no-figure"]);
        std::fs::read_to_string(docs.join("index.md")).unwrap()
    };
    // sapg's seed 1 predates DAPG; its seed 0 used it, so sapg counts as using the prior.
    let index = report("a");
    assert!(
        index.contains(
            "used by vt-magic (1 of 1 runs, 8 episodes), sapg (1 of 2 runs, 60 episodes played \
             first, DAPG) |"
        ),
        "{index}"
    );
    assert!(!index.contains("not by"), "{index}");
    std::fs::remove_dir_all(sweep.join("vt-magic")).unwrap();
    std::fs::remove_dir_all(sweep.join("sapg/ball/seed0")).unwrap();
    let index = report("b");
    assert!(index.contains("no run used it"), "{index}");
}

#[test]
fn sweep_trains_evaluates_reports_a_failed_run_and_does_not_retrain() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("tiny.toml");
    write(&cfg, &tiny_config(200, 100, 100));
    // An object without a reference grasp: its training fails at once.
    let pebble = tmp.path().join("pebble.toml");
    write(
        &pebble,
        "name = \"pebble\"\nmass = 0.1\n[[parts]]\nshape = \"sphere\"\nradius = 0.03\n",
    );
    let out = tmp.path().join("sweep");
    let objects = format!("ball,{}", pebble.display());
    let args = |objects: &str| sweep_args(&out, &cfg, objects, 2, &["--json"]);
    let first = vt_magic(
        &args(&objects)
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    let err = String::from_utf8_lossy(&first.stderr);
    assert_eq!(
        first.status.code(),
        Some(2),
        "the failed run fails the sweep: {err}"
    );
    let last = err.trim().lines().last().unwrap();
    assert!(
        last.contains("vt-magic/pebble/seed0") && last.contains("train.log"),
        "names the run and its log: {last}"
    );
    let v: serde_json::Value = serde_json::from_slice(&first.stdout).unwrap();
    assert_eq!(
        (v["runs"].as_u64(), v["finished"].as_u64()),
        (Some(2), Some(1))
    );
    let pebble_log = out.join("vt-magic/pebble/seed0/train.log");
    let log = std::fs::read_to_string(&pebble_log).unwrap();
    assert!(log.contains("reference grasp of `pebble`"), "{log}");

    let ball = out.join("vt-magic/ball/seed0");
    // The ball's approach is shared through the sweep's cache, which is not a method's runs.
    // (One entry per object, seed and settings: `seed0-<hash of its key>`.)
    let cached: Vec<_> = std::fs::read_dir(out.join("approach/ball"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("seed0-")
        })
        .collect();
    assert_eq!(cached.len(), 1, "{cached:?}");
    let cached = &cached[0];
    assert_eq!(
        std::fs::read(cached.join("approach_policy.safetensors")).unwrap(),
        std::fs::read(ball.join("approach_policy.safetensors")).unwrap()
    );
    let keys = vt_tasks::results::sweep::SweepDir(out.clone())
        .scan()
        .unwrap();
    assert!(keys.iter().all(|k| k.method == "vt-magic"), "{keys:?}");
    let train: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ball.join("train.json")).unwrap()).unwrap();
    // (Training stops at the first round boundary at or past its budget.)
    assert!(train["env_steps"].as_u64() >= Some(200), "{train}");
    assert_eq!(train["interrupted"], false);
    let eval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ball.join("eval.json")).unwrap()).unwrap();
    assert_eq!(eval["objects"]["ball"]["trials"], 2, "{eval}");
    assert!(ball.join("train.log").exists() && ball.join("eval.log").exists());
    assert!(out.join("sweep.json").exists());
    let stamp = |f: &str| std::fs::metadata(ball.join(f)).unwrap().modified().unwrap();
    let before = (
        stamp("train.json"),
        stamp("eval.json"),
        stamp("policy.safetensors"),
    );

    // Again, on the finished run alone: nothing is run.
    let second = vt_magic(&args("ball").iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        second.status.success(),
        "{}",
        String::from_utf8_lossy(&second.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&second.stdout).unwrap();
    assert_eq!(
        (v["runs"].as_u64(), v["finished"].as_u64()),
        (Some(1), Some(1))
    );
    let after = (
        stamp("train.json"),
        stamp("eval.json"),
        stamp("policy.safetensors"),
    );
    assert_eq!(
        before, after,
        "a finished run is not trained or evaluated again"
    );
}

#[test]
fn a_run_another_process_trains_is_left_to_it_by_sweep_and_refused_by_train() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("tiny.toml");
    write(&cfg, &tiny_config(200, 100, 100));
    let out = tmp.path().join("sweep");
    let run = out.join("vt-magic/ball/seed0");
    // This test process plays the other trainer: alive, on this machine.
    let lock = vt_tasks::RunLock::acquire(&run).unwrap();
    let holder = format!("pid {}", std::process::id());
    let (cfg_s, run_s) = (cfg.to_str().unwrap(), run.to_str().unwrap());
    let sweep_ball = || {
        let a = sweep_args(&out, &cfg, "ball", 1, &["--json"]);
        vt_magic(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let sweep = sweep_ball();
    let err = String::from_utf8_lossy(&sweep.stderr);
    assert!(sweep.status.success(), "{err}");
    assert!(
        err.contains("vt-magic/ball/seed0: being trained by")
            && err.contains(&holder)
            && err.contains(".train.lock"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_slice(&sweep.stdout).unwrap();
    assert_eq!(
        v["locked"],
        serde_json::json!(["vt-magic/ball/seed0"]),
        "{v}"
    );
    assert_eq!(v["finished"], 0, "{v}");
    assert!(
        !run.join("config.toml").exists(),
        "the sweep wrote into a locked run"
    );

    // By hand: a one-line error naming the lock file and its holder, nothing written.
    let train = vt_magic(&[
        "train", "--object", "ball", "--seed", "0", "--out", run_s, "--config", cfg_s, "--json",
    ]);
    let err = String::from_utf8_lossy(&train.stderr);
    assert_eq!(train.status.code(), Some(2), "{err}");
    let last = err.trim().lines().last().unwrap();
    assert!(
        last.contains(".train.lock") && last.contains(&holder),
        "{last}"
    );
    assert!(!run.join("config.toml").exists());
    let files: Vec<_> = std::fs::read_dir(&run).unwrap().collect();
    assert_eq!(files.len(), 1, "only the lock: {files:?}");

    // Released: the sweep trains and evaluates the run.
    drop(lock);
    let again = sweep_ball();
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(
        (v["finished"].as_u64(), v["locked"].as_array().map(Vec::len)),
        (Some(1), Some(0))
    );
    assert!(run.join("eval.json").exists() && !run.join(vt_tasks::RunLock::FILE).exists());
}

/// Ctrl-C on a sweep: the running child checkpoints, the sweep exits with status 130 (not an
/// error's 2, so a batch scheduler can tell "stopped" from "failed") naming how many runs are
/// unfinished, and the same command continues the run from its checkpoint.
#[test]
fn a_sweep_stopped_by_ctrl_c_exits_130_and_continues_from_the_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("tiny.toml");
    // A budget the run cannot reach before the signal; a checkpoint every 400 steps.
    std::fs::write(&cfg, tiny_config(1_000_000, 400, 200)).unwrap();
    let out = tmp.path().join("sweep");
    let args = |extra: &[&str]| sweep_args(&out, &cfg, "ball", 1, extra);
    let mut sweep = std::process::Command::new(env!("CARGO_BIN_EXE_vt-magic"))
        .args(args(&[]))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let run = out.join("vt-magic/ball/seed0");
    while !run.join("grasp.safetensors").exists() {
        if let Some(status) = sweep.try_wait().unwrap() {
            panic!("the sweep ended ({status}) before its first grasp checkpoint");
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    // What the terminal's Ctrl-C sends (to the sweep only: the sweep tells its child).
    let kill = std::process::Command::new("sh")
        .args(["-c", &format!("kill -INT {}", sweep.id())])
        .status()
        .unwrap();
    assert!(kill.success());
    let stopped = sweep.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&stopped.stderr);
    assert_eq!(stopped.status.code(), Some(130), "{err}");
    let last = err.trim().lines().last().unwrap();
    assert!(
        last.contains("stopped with 1 of 1 runs unfinished"),
        "{last}"
    );
    assert!(!last.starts_with("error"), "{last}");
    assert!(
        !run.join("train.json").exists(),
        "a stopped run is not trained"
    );
    let at_stop = vt_marl::Checkpoint::load(&run.join("grasp.safetensors"), "maddpg")
        .unwrap()
        .meta_parse::<u64>("env_steps")
        .unwrap();
    assert!(at_stop >= 400, "{at_stop}");

    // The same command, with a budget the checkpoint has reached: resumed, trained, evaluated.
    let again = vt_magic(
        &args(&["--steps", "400", "--json"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(again.status.success(), "{err}");
    assert!(err.contains("1 to resume"), "{err}");
    let train: vt_tasks::results::sweep::TrainSummary =
        serde_json::from_str(&std::fs::read_to_string(run.join("train.json")).unwrap()).unwrap();
    assert_eq!(train.env_steps, at_stop, "continued from the checkpoint");
    assert!(run.join("eval.json").exists());
}
