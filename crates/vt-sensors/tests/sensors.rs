//! Behaviour of the contact-force sensor on hand-written contacts, of every decorator, of the
//! dummy, and of the conformance check itself.

use crate::common;

use common::*;
use vt_sensors::*;
use vt_sim::{Body, Contact, LinkId, ObjectId};

const OBJ: Body = Body::Object(ObjectId(0));

/// Links 3 ("a"), 5 ("b"), 9 ("c"); group "ab".
fn abc(touch: TouchFilter) -> ContactForceSensor {
    ContactForceSensor::new(
        "abc",
        vec![
            SensingLink {
                link: LinkId(3),
                label: "a".into(),
            },
            SensingLink {
                link: LinkId(5),
                label: "b".into(),
            },
            SensingLink {
                link: LinkId(9),
                label: "c".into(),
            },
        ],
        vec![LinkGroup {
            label: "ab".into(),
            links: vec![LinkId(3), LinkId(5)],
        }],
        touch,
    )
    .unwrap()
}

fn read(sensor: &mut dyn TactileSensor, contacts: &[Contact]) -> Vec<f32> {
    let mut out = vec![f32::NAN; sensor.len()];
    sensor.read(contacts, &mut out).unwrap();
    out
}

fn dummy(values: &[f32]) -> DummySensor {
    let labels = (0..values.len()).map(|i| format!("r{i}")).collect();
    DummySensor::fixed(labels, values.to_vec()).unwrap()
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt())
}

// ---- ContactForceSensor ----

#[test]
fn contact_forces_add_up_per_link_and_per_group() {
    let mut s = abc(TouchFilter::default());
    assert_eq!(s.labels(), labels(&["a", "b", "c", "ab"]));
    let contacts = [
        contact(3, OBJ, 1.5),
        contact(3, Body::Object(ObjectId(1)), 2.0),
        contact(5, Body::Table, 0.25),
        contact(7, OBJ, 100.0), // not a sensing link
        contact(9, OBJ, 4.0),
        contact(9, Body::Link(LinkId(1)), 50.0), // robot links not felt by default
    ];
    assert_eq!(read(&mut s, &contacts), vec![3.5, 0.25, 4.0, 3.75]);
    assert_eq!(read(&mut s, &[]), vec![0.0; 4], "readings do not persist");
    assert_eq!(s.link_reading(LinkId(5)), Some(1));
    assert_eq!(s.link_reading(LinkId(4)), None);
    assert_eq!(s.link_reading(LinkId(usize::MAX)), None);
    assert_eq!(s.group_reading("ab"), Some(3));
    assert_eq!(s.group_reading("a"), None, "a link is not a group");
    assert_eq!((s.num_links(), s.num_groups()), (3, 1));
}

#[test]
fn the_touch_filter_selects_the_bodies_felt() {
    let contacts = [
        contact(3, OBJ, 1.0),
        contact(5, Body::Table, 2.0),
        contact(9, Body::Link(LinkId(3)), 4.0), // c touches a
        contact(5, Body::Link(LinkId(5)), 8.0), // a self-pair counts once
    ];
    assert_eq!(
        read(&mut abc(TouchFilter::OBJECTS_ONLY), &contacts),
        vec![1.0, 0.0, 0.0, 1.0]
    );
    assert_eq!(
        read(&mut abc(TouchFilter::OBJECTS_AND_TABLE), &contacts),
        vec![1.0, 2.0, 0.0, 3.0]
    );
    // Link–link: both links feel it.
    assert_eq!(
        read(&mut abc(TouchFilter::EVERYTHING), &contacts),
        vec![5.0, 10.0, 4.0, 15.0]
    );
}

#[test]
fn a_bad_force_on_a_counted_contact_is_an_error_and_elsewhere_ignored() {
    let mut s = abc(TouchFilter::OBJECTS_ONLY);
    let mut out = vec![0.0; 4];
    for f in [f32::NAN, f32::INFINITY, -1.0] {
        let err = s.read(&[contact(5, OBJ, f)], &mut out).unwrap_err();
        assert!(
            matches!(err, SensorError::BadContactForce { link: 5, .. }),
            "{err}"
        );
        // Not a sensing link, or a filtered-out body: not looked at.
        s.read(&[contact(4, OBJ, f), contact(5, Body::Table, f)], &mut out)
            .unwrap();
        assert_eq!(out, vec![0.0; 4]);
    }
    // -0.0 is a valid zero.
    s.read(&[contact(5, OBJ, -0.0)], &mut out).unwrap();
    // Huge finite forces saturate instead of overflowing.
    s.read(
        &[contact(3, OBJ, f32::MAX), contact(3, OBJ, f32::MAX)],
        &mut out,
    )
    .unwrap();
    assert_eq!(out[0], f32::MAX);
    assert_eq!(out[3], f32::MAX);
}

#[test]
fn a_wrong_output_length_is_an_error() {
    let mut s = abc(TouchFilter::default());
    for n in [0, 3, 5] {
        let err = s.read(&[], &mut vec![0.0; n]).unwrap_err();
        assert_eq!(
            err,
            SensorError::WrongLength {
                sensor: "abc".into(),
                expected: 4,
                got: n
            }
        );
    }
}

#[test]
fn invalid_layouts_are_rejected() {
    let l = |id, label: &str| SensingLink {
        link: LinkId(id),
        label: label.into(),
    };
    let g = |label: &str, links: Vec<usize>| LinkGroup {
        label: label.into(),
        links: links.into_iter().map(LinkId).collect(),
    };
    let t = TouchFilter::default();
    let new = ContactForceSensor::new;
    let cases: Vec<(Result<ContactForceSensor>, &str)> = vec![
        (new("s", vec![], vec![], t), "NoReadings"),
        (
            new("s", vec![l(1, "a"), l(1, "b")], vec![], t),
            "DuplicateLink",
        ),
        (
            new("s", vec![l(1, "a"), l(2, "a")], vec![], t),
            "DuplicateLabel",
        ),
        (
            new("s", vec![l(1, "a")], vec![g("a", vec![1])], t),
            "DuplicateLabel",
        ),
        (
            new("s", vec![l(1, "a")], vec![g("g", vec![])], t),
            "EmptyGroup",
        ),
        (
            new("s", vec![l(1, "a")], vec![g("g", vec![2])], t),
            "UnknownMember",
        ),
        (
            new("s", vec![l(1, "a")], vec![g("g", vec![usize::MAX])], t),
            "UnknownMember",
        ),
        (
            new("s", vec![l(1, "a")], vec![g("g", vec![1, 1])], t),
            "DuplicateMember",
        ),
        (
            new("s", vec![l(usize::MAX, "a")], vec![], t),
            "LinkIdTooLarge",
        ),
    ];
    for (r, want) in cases {
        let err = r.err().unwrap_or_else(|| panic!("expected {want}"));
        assert!(
            format!("{err:?}").starts_with(want),
            "{err:?} is not {want}"
        );
    }
}

#[test]
fn the_config_reads_from_toml_with_defaults() {
    let cfg: ContactForceConfig = toml::from_str(
        r#"
        links = ["ffdistal", "ffmiddle"]
        [[groups]]
        label = "index"
        members = ["ffdistal", "ffmiddle"]
        [touch]
        table = false
        "#,
    )
    .unwrap();
    assert_eq!(cfg.name, "contact_force");
    assert_eq!(cfg.touch, TouchFilter::OBJECTS_ONLY);
    assert_eq!(cfg.groups[0].members.len(), 2);
    assert!(toml::from_str::<ContactForceConfig>("linkz = []").is_err());
    let n: NoisyConfig = toml::from_str("sigma = 0.5").unwrap();
    assert_eq!((n.sigma, n.sigma_rel, n.seed), (0.5, 0.0, 0));
}

// ---- Noisy ----

#[test]
fn additive_noise_has_zero_mean_and_the_configured_std() {
    let sigma = 0.5;
    let mut s = NoisyConfig {
        sigma,
        ..Default::default()
    }
    .build(dummy(&[10.0; 4]))
    .unwrap();
    s.reset(11);
    let mut out = [0.0f32; 4];
    let mut err = Vec::new();
    for _ in 0..20_000 {
        s.read(&[], &mut out).unwrap();
        err.extend(out.iter().map(|&v| v as f64 - 10.0));
    }
    let (m, sd) = mean_std(&err);
    // 80,000 samples: the standard error of the mean is σ/283 ≈ 0.0018 N.
    assert!(m.abs() < 0.01, "mean {m}");
    assert!((sd / sigma as f64 - 1.0).abs() < 0.02, "std {sd}");
    // Readings are independent across channels and reads: lag-1 correlation ≈ 0.
    let c: f64 = err.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (err.len() as f64 * sd * sd);
    assert!(c.abs() < 0.02, "lag-1 correlation {c}");
}

#[test]
fn multiplicative_noise_scales_with_the_reading() {
    let mut s = NoisyConfig {
        sigma: 0.2,
        sigma_rel: 0.1,
        seed: 5,
    }
    .build(dummy(&[1.0, 20.0]))
    .unwrap();
    let mut out = [0.0f32; 2];
    let (mut lo, mut hi) = (Vec::new(), Vec::new());
    for _ in 0..40_000 {
        s.read(&[], &mut out).unwrap();
        lo.push(out[0] as f64);
        hi.push(out[1] as f64);
    }
    // std = sqrt(σ² + (σ_rel·r)²): 0.224 N at 1 N, 2.01 N at 20 N.
    for (x, r) in [(&lo, 1.0f64), (&hi, 20.0)] {
        let (m, sd) = mean_std(x);
        let want = (0.04 + (0.1 * r).powi(2)).sqrt();
        assert!((m - r).abs() < 4.0 * want / 200.0, "mean {m} at {r} N");
        assert!(
            (sd / want - 1.0).abs() < 0.03,
            "std {sd} vs {want} at {r} N"
        );
    }
}

#[test]
fn noise_never_reads_a_negative_force() {
    let mut s = NoisyConfig {
        sigma: 1.0,
        ..Default::default()
    }
    .build(dummy(&[0.0; 8]))
    .unwrap();
    let mut out = [0.0f32; 8];
    let mut x = Vec::new();
    for _ in 0..5_000 {
        s.read(&[], &mut out).unwrap();
        x.extend(out.iter().map(|&v| v as f64));
    }
    assert!(x.iter().all(|&v| v >= 0.0));
    let zeros = x.iter().filter(|&&v| v == 0.0).count() as f64 / x.len() as f64;
    assert!(
        (zeros - 0.5).abs() < 0.02,
        "{zeros} of the readings clamped"
    );
    // Mean of max(0, N(0, 1)) = 1/sqrt(2π) ≈ 0.399: the documented bias.
    let (m, _) = mean_std(&x);
    assert!((m - 0.399).abs() < 0.02, "mean {m}");
}

#[test]
fn noise_is_deterministic_per_seed() {
    let cfg = NoisyConfig {
        sigma: 0.3,
        sigma_rel: 0.05,
        seed: 9,
    };
    let trace = |s: &mut Noisy<DummySensor>| -> Vec<u32> {
        let mut out = [0.0f32; 3];
        (0..50)
            .flat_map(|_| {
                s.read(&[], &mut out).unwrap();
                out.map(f32::to_bits)
            })
            .collect()
    };
    let mut a = cfg.build(dummy(&[1.0, 2.0, 3.0])).unwrap();
    let mut b = cfg.build(dummy(&[1.0, 2.0, 3.0])).unwrap();
    let built = trace(&mut a);
    assert_eq!(built, trace(&mut b), "same config seed");
    a.reset(9);
    assert_eq!(trace(&mut a), built, "reset(9) = built with seed 9");
    a.reset(10);
    let other = trace(&mut a);
    assert_ne!(other, built, "another seed, other noise");
    a.reset(10);
    assert_eq!(trace(&mut a), other);
    assert_eq!(a.name(), "noisy(dummy)");
}

#[test]
fn invalid_noise_is_rejected() {
    for (sigma, sigma_rel) in [
        (-0.1, 0.0),
        (f32::NAN, 0.0),
        (0.1, f32::INFINITY),
        (0.1, -1.0),
    ] {
        let r = NoisyConfig {
            sigma,
            sigma_rel,
            seed: 0,
        }
        .build(dummy(&[1.0]));
        assert!(
            matches!(r, Err(SensorError::InvalidParameter { .. })),
            "σ = {sigma}, σ_rel = {sigma_rel}"
        );
    }
}

// ---- Threshold ----

#[test]
fn the_dead_band_zeroes_small_readings_and_saturation_caps_large_ones() {
    let values = [0.0, 0.1, 0.29, 0.3, 1.0, 19.9, 20.0, 50.0];
    let mut s = ThresholdConfig::default().build(dummy(&values)).unwrap();
    assert_eq!(
        read(&mut s, &[]),
        vec![0.0, 0.0, 0.0, 0.3, 1.0, 19.9, 20.0, 50.0]
    );
    let mut s = ThresholdConfig {
        min_force: 0.3,
        max_force: Some(20.0),
    }
    .build(dummy(&values))
    .unwrap();
    assert_eq!(
        read(&mut s, &[]),
        vec![0.0, 0.0, 0.0, 0.3, 1.0, 19.9, 20.0, 20.0]
    );
    for (min_force, max_force) in [
        (-1.0, None),
        (f32::NAN, None),
        (1.0, Some(0.5)),
        (0.0, Some(f32::INFINITY)),
    ] {
        let r = ThresholdConfig {
            min_force,
            max_force,
        }
        .build(dummy(&values));
        assert!(
            matches!(r, Err(SensorError::InvalidParameter { .. })),
            "{min_force} {max_force:?}"
        );
    }
}

#[test]
fn a_threshold_above_the_noise_reads_clean_zeros_without_contact() {
    let noisy = NoisyConfig::default()
        .build(abc(TouchFilter::default()))
        .unwrap();
    let mut s = ThresholdConfig::default().build(noisy).unwrap();
    let mut out = [0.0f32; 4];
    let mut nonzero = 0;
    for _ in 0..2_000 {
        s.read(&[], &mut out).unwrap();
        nonzero += out.iter().filter(|&&v| v != 0.0).count();
    }
    // P(|N(0, 0.1)| clamped > 0.3) = 0.135 %, of 8,000 readings ≈ 11.
    assert!(nonzero < 30, "{nonzero} spurious readings");
    s.read(&[contact(3, OBJ, 2.0)], &mut out).unwrap();
    assert!((out[0] - 2.0).abs() < 0.6 && out[3] > 1.0, "{out:?}");
}

// ---- DeadTaxels ----

#[test]
fn listed_dead_taxels_always_read_zero() {
    let mut s = DeadTaxelsConfig {
        indices: vec![1, 3],
        ..Default::default()
    }
    .build(dummy(&[1.0, 2.0, 3.0, 4.0, 5.0]))
    .unwrap();
    for seed in 0..5 {
        s.reset(seed);
        assert_eq!(read(&mut s, &[]), vec![1.0, 0.0, 3.0, 0.0, 5.0]);
    }
    assert_eq!(s.dead_indices(), vec![1, 3]);
}

#[test]
fn a_random_fraction_of_taxels_dies_at_each_reset() {
    let values: Vec<f32> = (1..=10).map(|v| v as f32).collect();
    let mut s = DeadTaxelsConfig {
        indices: vec![0],
        fraction: 0.5,
        seed: 1,
    }
    .build(dummy(&values))
    .unwrap();
    let mut count = [0usize; 10];
    let mut sets = std::collections::HashSet::new();
    let seeds = 3_000;
    for seed in 0..seeds {
        s.reset(seed);
        let dead = s.dead_indices();
        assert_eq!(dead.len(), 6, "index 0 plus round(0.5 · 10) = 5");
        assert!(dead.contains(&0));
        let r = read(&mut s, &[]);
        for i in 0..10 {
            assert_eq!(r[i] == 0.0, dead.contains(&i));
            count[i] += dead.contains(&i) as usize;
        }
        s.reset(seed);
        assert_eq!(s.dead_indices(), dead, "same seed, same dead set");
        sets.insert(dead);
    }
    assert!(sets.len() > 100, "only {} distinct dead sets", sets.len());
    // Uniform over the 9 others: each dead with p = 5/9 (binomial sd ≈ 0.009).
    for (i, &c) in count.iter().enumerate().skip(1) {
        let p = c as f64 / seeds as f64;
        assert!((p - 5.0 / 9.0).abs() < 0.04, "taxel {i} dead {p}");
    }
}

#[test]
fn invalid_dead_taxels_are_rejected() {
    let err = DeadTaxelsConfig {
        indices: vec![2, 7],
        ..Default::default()
    }
    .build(dummy(&[1.0; 3]))
    .unwrap_err();
    assert!(
        matches!(
            err,
            SensorError::IndexOutOfRange {
                index: 7,
                len: 3,
                ..
            }
        ),
        "{err}"
    );
    for fraction in [-0.1, 1.01, f32::NAN] {
        let r = DeadTaxelsConfig {
            fraction,
            ..Default::default()
        }
        .build(dummy(&[1.0; 3]));
        assert!(
            matches!(r, Err(SensorError::InvalidParameter { .. })),
            "{fraction}"
        );
    }
    let all = DeadTaxelsConfig {
        indices: vec![1],
        fraction: 1.0,
        seed: 0,
    }
    .build(dummy(&[1.0; 3]))
    .unwrap();
    assert_eq!(all.dead_indices(), vec![0, 1, 2]);
}

// ---- Grouped ----

#[test]
fn grouped_sums_the_decorated_link_readings() {
    let links = ContactForceSensor::new(
        "links",
        (0..3)
            .map(|i| SensingLink {
                link: LinkId(i),
                label: format!("l{i}"),
            })
            .collect(),
        vec![],
        TouchFilter::default(),
    )
    .unwrap();
    // Noise first, then the dead link: a dead taxel reads 0, noise and all.
    let noisy = NoisyConfig {
        sigma: 0.1,
        ..Default::default()
    }
    .build(links)
    .unwrap();
    let dead = DeadTaxelsConfig {
        indices: vec![1],
        ..Default::default()
    }
    .build(noisy)
    .unwrap();
    let cfg = GroupedConfig {
        groups: vec![GroupConfig {
            label: "finger".into(),
            members: labels(&["l0", "l1", "l2"]),
        }],
        keep_inner: true,
    };
    let mut s = cfg.build(dead).unwrap();
    assert_eq!(s.labels(), labels(&["l0", "l1", "l2", "finger"]));
    let contacts = [
        contact(0, OBJ, 1.0),
        contact(1, OBJ, 5.0),
        contact(2, OBJ, 2.0),
    ];
    let r = read(&mut s, &contacts);
    assert_eq!(r[1], 0.0, "the dead link");
    assert_eq!(
        r[3],
        r[0] + r[1] + r[2],
        "the group is the sum of what the links read"
    );
    assert!((r[3] - 3.0).abs() < 0.5, "{r:?}");
    // Group sums only.
    let mut only = GroupedConfig {
        keep_inner: false,
        ..cfg.clone()
    }
    .build(s.into_inner())
    .unwrap();
    assert_eq!(only.labels(), labels(&["finger"]));
    assert_eq!(read(&mut only, &contacts).len(), 1);
    for bad in [
        GroupedConfig::default(),
        GroupedConfig {
            groups: vec![GroupConfig {
                label: "g".into(),
                members: labels(&["l9"]),
            }],
            keep_inner: true,
        },
        GroupedConfig {
            groups: vec![GroupConfig {
                label: "l0".into(),
                members: labels(&["l1"]),
            }],
            keep_inner: true,
        },
    ] {
        assert!(bad.build(dummy(&[1.0, 1.0])).is_err(), "{bad:?}");
    }
}

// ---- DummySensor ----

#[test]
fn the_dummy_plays_its_script_and_rewinds_on_reset() {
    let mut s =
        DummySensor::scripted(labels(&["x", "y"]), vec![vec![1.0, 2.0], vec![3.0, 4.0]]).unwrap();
    assert_eq!(read(&mut s, &[]), vec![1.0, 2.0]);
    assert_eq!(read(&mut s, &[]), vec![3.0, 4.0]);
    assert_eq!(read(&mut s, &[]), vec![1.0, 2.0]);
    s.reset(0);
    assert_eq!(read(&mut s, &[]), vec![1.0, 2.0]);
    assert_eq!(s.num_frames(), 2);
    assert!(DummySensor::scripted(labels(&["x"]), vec![]).is_err());
    assert!(DummySensor::scripted(labels(&["x"]), vec![vec![1.0, 2.0]]).is_err());
    assert!(DummySensor::fixed(labels(&["x"]), vec![f32::NAN]).is_err());
    assert!(DummySensor::fixed(labels(&["x"]), vec![-1.0]).is_err());
    assert!(DummySensor::fixed(labels(&["x", "x"]), vec![1.0, 1.0]).is_err());
    assert!(DummySensor::fixed(vec![], vec![]).is_err());
}

// ---- conformance ----

#[test]
fn every_sensor_and_decorator_passes_the_conformance_check() {
    let boxed = |s: Box<dyn TactileSensor>| s;
    let mut sensors: Vec<Box<dyn TactileSensor>> = vec![
        Box::new(abc(TouchFilter::default())),
        Box::new(abc(TouchFilter::EVERYTHING)),
        Box::new(dummy(&[1.0, 2.0])),
        Box::new(
            DummySensor::scripted(labels(&["x"]), vec![vec![1.0], vec![0.0]])
                .unwrap()
                .with_name("script"),
        ),
        Box::new(
            NoisyConfig::default()
                .build(abc(TouchFilter::default()))
                .unwrap(),
        ),
        Box::new(
            NoisyConfig {
                sigma: 1e30,
                sigma_rel: 1e30,
                seed: 0,
            }
            .build(abc(TouchFilter::default()))
            .unwrap(),
        ),
        Box::new(
            ThresholdConfig::default()
                .build(abc(TouchFilter::default()))
                .unwrap(),
        ),
        Box::new(
            DeadTaxelsConfig {
                fraction: 0.5,
                ..Default::default()
            }
            .build(abc(TouchFilter::default()))
            .unwrap(),
        ),
        Box::new(
            GroupedConfig {
                groups: vec![GroupConfig {
                    label: "all".into(),
                    members: labels(&["a", "b", "c", "ab"]),
                }],
                keep_inner: false,
            }
            .build(abc(TouchFilter::default()))
            .unwrap(),
        ),
    ];
    // A full stack over a boxed sensor.
    let stack = ThresholdConfig::default()
        .build(
            NoisyConfig::default()
                .build(
                    DeadTaxelsConfig {
                        fraction: 0.3,
                        ..Default::default()
                    }
                    .build(boxed(Box::new(abc(TouchFilter::default()))))
                    .unwrap(),
                )
                .unwrap(),
        )
        .unwrap();
    assert_eq!(stack.name(), "threshold(noisy(dead_taxels(abc)))");
    sensors.push(Box::new(stack));
    for s in &mut sensors {
        check_sensor(s.as_mut()).unwrap_or_else(|e| panic!("{e}"));
        check_sensor(s).unwrap_or_else(|e| panic!("boxed: {e}"));
    }
}

/// A sensor with a configurable defect, to show that the check catches each.
struct Broken {
    defect: &'static str,
    calls: u32,
}

impl TactileSensor for Broken {
    fn name(&self) -> &str {
        self.defect
    }
    fn len(&self) -> usize {
        2
    }
    fn labels(&self) -> Vec<String> {
        match self.defect {
            "labels" => labels(&["x"]),
            "duplicate" => labels(&["x", "x"]),
            _ => labels(&["x", "y"]),
        }
    }
    fn read(&mut self, contacts: &[Contact], out: &mut [f32]) -> vt_sensors::Result<()> {
        self.calls += 1;
        if out.len() != 2 && self.defect != "length" {
            return Err(SensorError::WrongLength {
                sensor: self.defect.into(),
                expected: 2,
                got: out.len(),
            });
        }
        match self.defect {
            "nan" if !contacts.is_empty() => out[0] = f32::NAN,
            "negative" => out[1] = -1.0,
            "state" => out[0] = self.calls as f32, // not reset by reset()
            "stale" => out[1] = contacts.len() as f32, // leaves out[0] as it was
            "overflow" => {
                out[0] = contacts.iter().map(|c| c.normal_force).sum();
                out[1] = 0.0;
            }
            _ => out.fill(0.0),
        }
        Ok(())
    }
}

#[test]
fn the_conformance_check_catches_broken_sensors() {
    for defect in [
        "labels",
        "duplicate",
        "length",
        "nan",
        "negative",
        "state",
        "stale",
        "overflow",
    ] {
        let err = check_sensor(&mut Broken { defect, calls: 0 })
            .err()
            .unwrap_or_else(|| panic!("`{defect}` passed"));
        assert!(
            matches!(
                err,
                SensorError::Conformance { .. } | SensorError::WrongLength { .. }
            ),
            "{defect}: {err}"
        );
    }
    check_sensor(&mut Broken {
        defect: "fine",
        calls: 0,
    })
    .unwrap();
}
