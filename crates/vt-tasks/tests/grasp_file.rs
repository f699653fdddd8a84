//! The reference-grasp file format: the shipped files load and are force closure; round trip;
//! bad files give typed, one-line errors naming the element.

use std::path::Path;
use vt_tasks::grasp::ReferenceGrasp;
use vt_tasks::*;

#[test]
fn shipped_grasps_load_and_are_force_closure() {
    let model = vt_sim::load_urdf(default_urdf()).unwrap();
    for name in PAPER_OBJECTS {
        let g = ReferenceGrasp::load(grasp_path(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(g.joints.len(), 24, "{name}");
        assert_eq!(g.fingertips.len(), 5, "{name}");
        for (j, _) in &g.joints {
            assert!(model.joint_id(j).is_ok(), "{name}: joint {j}");
        }
        assert!(
            g.quality.force_closure && g.quality.epsilon > 0.0,
            "{name}: not force closure"
        );
        assert!(
            g.quality.max_penetration_m <= 0.002,
            "{name}: penetration {}",
            g.quality.max_penetration_m
        );
    }
}

#[test]
fn shipped_grasps_record_the_quality_of_their_contacts() {
    // The recorded ε and lift capacity are what the recorded contacts measure (the file is
    // honest about itself), and holding the object's weight takes a finite grip.
    let metric = vt_tasks::grasp::SynthConfig::default().quality;
    for name in PAPER_OBJECTS {
        let g = ReferenceGrasp::load(grasp_path(name)).unwrap();
        let object = vt_sim::ObjectSpec::load(object_path(name)).unwrap();
        let r = g.measure(&object, &metric).unwrap();
        assert_eq!(r.force_closure, g.quality.force_closure, "{name}");
        assert!((r.epsilon - g.quality.epsilon).abs() < 1e-12, "{name}");
        assert!((r.lift - g.quality.lift).abs() < 1e-12, "{name}");
        assert!(r.lift > 0.0, "{name}: cannot carry its weight");
    }
}

#[test]
fn a_file_without_lift_loads_with_zero() {
    let text = ReferenceGrasp::load(grasp_path("ball")).unwrap().to_toml();
    let old: String = text
        .lines()
        .filter(|l| !l.starts_with("lift = "))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(old, text);
    let g = ReferenceGrasp::parse(&old, Path::new("old.toml")).unwrap();
    assert_eq!(g.quality.lift, 0.0);
}

#[test]
fn round_trip_is_exact() {
    let g = ReferenceGrasp::load(grasp_path("ball")).unwrap();
    let text = g.to_toml();
    let back = ReferenceGrasp::parse(&text, Path::new("ball.toml")).unwrap();
    assert_eq!(back.to_toml(), text);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("sub/ball.toml");
    g.save(&p).unwrap();
    assert_eq!(ReferenceGrasp::load(&p).unwrap().to_toml(), text);
}

fn err(text: &str) -> String {
    let e = ReferenceGrasp::parse(text, Path::new("bad.toml")).expect_err("must be rejected");
    let s = e.to_string();
    assert!(!s.contains('\n') && s.contains("bad.toml"), "{s}");
    s
}

#[test]
fn bad_files_name_the_element() {
    let good = ReferenceGrasp::load(grasp_path("ball")).unwrap().to_toml();
    // A joint missing.
    let first_joint = good
        .lines()
        .find(|l| l.starts_with("FFJ0"))
        .unwrap()
        .to_string();
    let s = err(&good.replace(&(first_joint + "\n"), ""));
    assert!(s.contains("joints") && s.contains("24"), "{s}");
    // NaN.
    let s = err(&good.replacen("FFJ1 = ", "FFJ1 = nan #", 1));
    assert!(s.contains("joints.FFJ1") && s.contains("not finite"), "{s}");
    // Unknown finger.
    let s = err(&good.replacen("index = [", "pinky = [", 1));
    assert!(s.contains("fingertips"), "{s}");
    // Malformed TOML.
    let s = err(&good.replacen("[palm]", "[palm", 1));
    assert!(s.contains("line"), "{s}");
    // A contact normal that is not a unit vector.
    let s = err(&good.replacen("normal = [", "normal = [3.0, ", 1));
    assert!(s.contains("quality.contacts"), "{s}");
    // A missing file.
    let e = ReferenceGrasp::load("/nonexistent/none.toml").unwrap_err();
    assert!(matches!(e, TaskError::Io { .. }));
}

#[test]
fn a_via_posture_round_trips_and_must_name_a_set_joint() {
    // The hammer's shipped grasp closes straight from open.
    let straight = ReferenceGrasp::load(grasp_path("hammer")).unwrap();
    assert!(straight.via.is_empty(), "the hammer closes straight");
    let text = straight.to_toml();
    assert!(!text.contains("[via]"), "no empty [via] table is written");
    let with_via = format!("{text}\n[via]\nTHJ4 = -0.5\nTHJ3 = 0.25\n");
    let g = ReferenceGrasp::parse(&with_via, Path::new("via.toml")).unwrap();
    assert_eq!(
        g.via,
        vec![("THJ3".to_owned(), 0.25), ("THJ4".to_owned(), -0.5)]
    );
    let again = ReferenceGrasp::parse(&g.to_toml(), Path::new("via.toml")).unwrap();
    assert_eq!(again.via, g.via);
    let s = err(&format!("{text}\n[via]\nXXJ9 = 0.1\n"));
    assert!(s.contains("via.XXJ9"), "{s}");
    let s = err(&format!("{text}\n[via]\nTHJ4 = nan\n"));
    assert!(s.contains("via.THJ4"), "{s}");
}
