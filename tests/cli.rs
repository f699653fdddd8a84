//! End-to-end tests of the `vt-magic` binary: the JSON interfaces of docs/design.md §6 and the
//! one-line errors (exit status 2, naming the file and the element) on bad input.

use crate::common;

use common::vt_magic;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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

#[test]
fn grasps_synth_writes_each_listed_object_and_names_a_bad_one() {
    // A coarse search without the physics check: seconds.
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(
        dir.path(),
        "coarse.toml",
        "yaw_steps = 1\npitches_deg = [0.0]\npalm_gaps = [0.0]\nxy_step = 0.03\n\
         refine_iterations = 2\nrefine_seeds = 1\nthumb_via_samples = 0\n",
    );
    let out = dir.path().join("grasps");
    let args = |objects: &'static str| {
        vec![
            "grasps".to_owned(),
            "synth".into(),
            "--object".into(),
            objects.into(),
            "--physics-trials".into(),
            "0".into(),
            "--config".into(),
            cfg.to_str().unwrap().into(),
            "--out-dir".into(),
            out.to_str().unwrap().into(),
            "--json".into(),
        ]
    };
    let a = args("ball,light_bulb");
    let v = json(&vt_magic(&a.iter().map(String::as_str).collect::<Vec<_>>()));
    for name in ["ball", "light_bulb"] {
        assert_eq!(v[name]["force_closure"], true, "{v}");
        let g = vt_tasks::grasp::ReferenceGrasp::load(out.join(format!("{name}.toml"))).unwrap();
        assert_eq!(g.object, name);
    }
    // A bad name fails before any search, and what was written before is kept.
    std::fs::remove_file(out.join("light_bulb.toml")).unwrap();
    let a = args("light_bulb,no_such_object");
    let err = one_line_error(&vt_magic(&a.iter().map(String::as_str).collect::<Vec<_>>()));
    assert!(err.contains("no_such_object"), "{err}");
    assert!(
        !out.join("light_bulb.toml").exists(),
        "searched despite a bad name"
    );
    assert!(out.join("ball.toml").exists(), "what was written is kept");
}

/// Runs the binary in `dir` (so that `assets/grasps/` there is where grasps are written and read).
fn vt_magic_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vt-magic"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

#[test]
fn a_users_mesh_and_object_urdf_go_through_synth_and_scripted_with_no_code() {
    // The shipped example meshes, copied where a user keeps their own.
    let dir = tempfile::tempdir().unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/meshes");
    let mine = dir.path().join("my_objects");
    std::fs::create_dir_all(&mine).unwrap();
    for f in ["cup.obj", "cup.urdf"] {
        std::fs::copy(shipped.join(f), mine.join(f)).unwrap();
    }
    let cfg = write(
        dir.path(),
        "coarse.toml",
        "yaw_steps = 1\npitches_deg = [0.0]\npalm_gaps = [0.0]\nxy_step = 0.03\n\
         refine_iterations = 2\nrefine_seeds = 1\nthumb_via_samples = 0\n",
    );
    let cfg = cfg.to_str().unwrap();
    // A bare mesh in millimetres would be 84 m across: one line that says so.
    let err = one_line_error(&vt_magic_in(
        dir.path(),
        &[
            "grasps",
            "synth",
            "--object",
            "my_objects/cup.obj",
            "--scale",
            "1000",
        ],
    ));
    assert!(
        err.contains("cup.obj") && err.contains("--scale 0.001"),
        "{err}"
    );
    let synth = |object: &str, extra: &[&str]| {
        let mut a = vec![
            "grasps",
            "synth",
            "--object",
            object,
            "--physics-trials",
            "0",
            "--config",
            cfg,
            "--json",
        ];
        a.extend_from_slice(extra);
        json(&vt_magic_in(dir.path(), &a))
    };
    // (The coarse search need not find force closure; the default one does, see README.)
    let v = synth("my_objects/cup.obj", &["--mass", "0.3"]);
    assert!(v["cup"]["contacts"].as_u64().unwrap() > 0, "{v}");
    let grasp = dir.path().join("assets/grasps/cup.toml");
    assert_eq!(
        vt_tasks::grasp::ReferenceGrasp::load(&grasp)
            .unwrap()
            .object,
        "cup"
    );
    // The generated object file records the options and defaults, and reads back as the object.
    let generated = dir.path().join("assets/grasps/cup.object.toml");
    let text = std::fs::read_to_string(&generated).unwrap();
    assert!(
        text.contains("mass = 0.3") && text.contains("friction = 1.0"),
        "{text}"
    );
    let spec = vt_sim::ObjectSpec::load(&generated).unwrap();
    assert!((spec.mass() - 0.3).abs() < 1e-12);
    // The scripted executor runs on the mesh as given, and on its generated file.
    for object in ["my_objects/cup.obj", generated.to_str().unwrap()] {
        let mut a = vec!["scripted", "--object", object, "--trials", "1", "--json"];
        if object.ends_with(".obj") {
            a.extend(["--mass", "0.3"]);
        }
        let v = json(&vt_magic_in(dir.path(), &a));
        assert_eq!(v["objects"]["cup"]["trials"], 1, "{v}");
    }
    // PyBullet's object URDF: mass and friction from the file.
    std::fs::remove_file(&grasp).unwrap();
    let v = synth("my_objects/cup.urdf", &[]);
    assert!(v["cup"]["contacts"].as_u64().unwrap() > 0, "{v}");
    let spec = vt_sim::ObjectSpec::load(&generated).unwrap();
    assert!((spec.mass() - 0.25).abs() < 1e-12 && spec.friction == 0.9);
    // Options do not apply to a shipped object: one line.
    let err = one_line_error(&vt_magic_in(
        dir.path(),
        &["scripted", "--object", "ball", "--mass", "1"],
    ));
    assert!(err.contains("--mass") && err.contains("ball"), "{err}");
}

#[test]
fn demo_evaluates_the_shipped_policies_side_by_side_as_eval_does_one_by_one() {
    // The main job on two objects and 3 trials each: the objects are evaluated in parallel, and
    // each one's report is the one `vt-magic eval` gives on the same shipped run alone.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let demo = vt_magic(&[
        "demo",
        "--object",
        "ball,rubber_duck",
        "--trials",
        "3",
        "--out",
        out,
    ]);
    assert!(
        demo.status.success(),
        "{}",
        String::from_utf8_lossy(&demo.stderr)
    );
    let tables = String::from_utf8_lossy(&demo.stdout);
    assert!(
        tables.contains("ball") && tables.contains("rubber_duck"),
        "{tables}"
    );
    for name in ["ball", "rubber_duck"] {
        let run = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("assets/policies/{name}"));
        let alone = json(&vt_magic(&[
            "eval",
            "--run",
            run.to_str().unwrap(),
            "--trials",
            "3",
            "--json",
        ]));
        let side: serde_json::Value = serde_json::from_slice(
            &std::fs::read(dir.path().join(format!("{name}.json"))).unwrap(),
        )
        .unwrap();
        let (a, s) = (&alone["objects"][name], &side["objects"][name]);
        assert_eq!(a["trials"], 3, "{alone}");
        for field in ["success_rate", "failures", "shake", "approach_success_rate"] {
            assert_eq!(a[field], s[field], "{name} {field}");
        }
    }
}
