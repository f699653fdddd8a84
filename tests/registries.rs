//! The registries as a user meets them through the CLI: a method that is one entry of the
//! method registry (`vt-matd3`), and a run on a backend other than rapier (vt-sim's scripted
//! dummy) through the same `train` and `eval` code.

use crate::common;

use common::{tiny_config, vt_magic};

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

/// Trains `method` for 300 env steps with the tiny config plus `extra` TOML, then evaluates
/// it on 2 placements without the shake test; returns the run's config.toml and the eval JSON.
fn train_and_eval(method: &str, extra: &str) -> (String, serde_json::Value) {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("tiny.toml");
    std::fs::write(&cfg, format!("{}{extra}", tiny_config(300, 100, 100))).unwrap();
    let run = tmp.path().join("run");
    let (cfg, run) = (cfg.to_str().unwrap(), run.to_str().unwrap());
    let t = json(&vt_magic(&[
        "train", "--method", method, "--object", "ball", "--seed", "4", "--out", run, "--config",
        cfg, "--json",
    ]));
    assert!(t["env_steps"].as_u64().unwrap() >= 300, "{t}");
    let e = json(&vt_magic(&[
        "eval",
        "--run",
        run,
        "--trials",
        "2",
        "--no-shake",
        "--json",
    ]));
    assert_eq!(e["method"], method);
    let o = &e["objects"]["ball"];
    assert_eq!(o["trials"], 2, "{e}");
    let rate = o["success_rate"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&rate), "{e}");
    let config = std::fs::read_to_string(std::path::Path::new(run).join("config.toml")).unwrap();
    (config, e)
}

#[test]
fn vt_matd3_is_one_registry_entry_and_trains_and_evaluates_through_the_cli() {
    let (config, e) = train_and_eval("vt-matd3", "");
    // What the entry decides, in the config the run wrote: MATD3's twin critics and target
    // smoothing on the fusion fingers.
    let c: toml::Table = toml::from_str(&config).unwrap();
    let m = &c["grasp_training"]["maddpg"];
    assert_eq!(m["twin_critics"].as_bool(), Some(true), "{config}");
    assert_eq!(
        m["target_noise"].as_float().map(|v| v as f32),
        Some(0.2),
        "{config}"
    );
    assert_eq!(
        c["grasp_training"]["fingers"]["kind"].as_str(),
        Some("fusion")
    );
    assert_eq!(e["backend"], "rapier");
}

#[test]
fn a_run_on_the_scripted_backend_goes_through_the_same_train_and_eval() {
    let (config, e) = train_and_eval("vt-magic", "\n[scene]\nbackend = \"scripted\"\n");
    let c: toml::Table = toml::from_str(&config).unwrap();
    assert_eq!(c["scene"]["backend"].as_str(), Some("scripted"));
    // The trials ran on the dummy (the simulator's own name), where nothing moves the object:
    // every trial fails as not lifted, by exactly 0 m.
    assert_eq!(e["backend"], "scripted", "{e}");
    let failures = e["objects"]["ball"]["failures"].as_array().unwrap();
    assert_eq!(failures.len(), 2, "{e}");
    for f in failures {
        assert_eq!(f["why"], "not_lifted", "{e}");
        assert_eq!(f["max_rise_m"].as_f64(), Some(0.0), "{e}");
    }
}

#[test]
fn an_unknown_backend_is_a_one_line_error_listing_the_known_ones() {
    let out = vt_magic(&["bench-sim", "--seconds", "0.1", "--backend", "mujoko"]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    let last = err.trim().lines().last().unwrap();
    assert!(
        last.contains("mujoko") && last.contains("rapier, scripted"),
        "{err}"
    );
}
