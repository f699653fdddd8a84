//! End-to-end tests of the `vt-magic` binary: the JSON interfaces of DESIGN.md §6 and the
//! one-line errors (exit status 2, naming the file and the element) on bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn vt_magic(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vt-magic"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

/// The error of a failed run: exit status 2 and exactly one line on stderr.
fn one_line_error(out: &Output) -> String {
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr).trim().to_string();
    assert_eq!(err.lines().count(), 1, "not one line: {err}");
    err
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn model_prints_the_adroit_summary() {
    let v = json(&vt_magic(&[
        "model",
        "--urdf",
        "assets/urdf/adroit_arm_hand.urdf",
        "--json",
    ]));
    assert_eq!(v["joints"], 30);
    let names = v["joint_names"].as_array().unwrap();
    assert_eq!(names.len(), 30);
    assert_eq!(names[0], "ARTx");
    assert_eq!(names[29], "THJ0");
    assert!(v["links"].as_u64().unwrap() >= 31);
}

#[test]
fn a_bad_urdf_is_a_one_line_error_naming_file_and_element() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = write(
        dir.path(),
        "bad.urdf",
        r#"<robot name="r"><link name="a"/><joint name="j" type="revolute"><parent link="a"/><child link="missing"/><axis xyz="0 0 1"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>"#,
    );
    let err = one_line_error(&vt_magic(&["model", "--urdf", urdf.to_str().unwrap()]));
    assert!(err.contains("bad.urdf"), "{err}");
    assert!(err.contains("missing") || err.contains('j'), "{err}");
}

#[test]
fn scripted_reports_a_success_rate_per_object() {
    let v = json(&vt_magic(&[
        "scripted", "--object", "ball", "--trials", "2", "--json",
    ]));
    let ball = &v["objects"]["ball"];
    assert_eq!(ball["trials"], 2);
    let rate = ball["success_rate"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&rate));
    // The ball's reference grasp holds (seeded and deterministic: trials 0 and 1).
    assert_eq!(rate, 1.0, "{v}");
}

#[test]
fn grasps_check_measures_the_shipped_files() {
    let v = json(&vt_magic(&[
        "grasps", "check", "--object", "ball", "--json",
    ]));
    let ball = &v["ball"];
    assert_eq!(ball["force_closure"], true);
    assert_eq!(ball["epsilon"], ball["recorded"]["epsilon"]);
    // 0.18 kg: m·g / lift, a few newtons.
    let grip = ball["grip_needed_n"].as_f64().unwrap();
    let expected = 0.18 * 9.81 / ball["lift"].as_f64().unwrap();
    assert!(
        (grip - expected).abs() < 1e-9 && grip > 1.0 && grip < 20.0,
        "{grip}"
    );
}

#[test]
fn bad_settings_files_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let script = write(dir.path(), "script.toml", "clos_s = 1.0\n");
    let err = one_line_error(&vt_magic(&[
        "scripted",
        "--object",
        "ball",
        "--trials",
        "1",
        "--script",
        script.to_str().unwrap(),
    ]));
    assert!(
        err.contains("script.toml") && err.contains("clos_s"),
        "{err}"
    );
    let synth = write(dir.path(), "synth.toml", "xy_step = \"wide\"\n");
    let out = dir.path().join("out");
    let err = one_line_error(&vt_magic(&[
        "grasps",
        "synth",
        "--object",
        "ball",
        "--out-dir",
        out.to_str().unwrap(),
        "--config",
        synth.to_str().unwrap(),
    ]));
    assert!(err.contains("synth.toml"), "{err}");
    assert!(
        !out.join("ball.toml").exists(),
        "nothing written on bad input"
    );
    let err = one_line_error(&vt_magic(&["scripted", "--object", "no_such_object"]));
    assert!(err.contains("no_such_object"), "{err}");
}
