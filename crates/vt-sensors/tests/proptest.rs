//! No input — contacts with any link ids, bodies and forces (NaN, ±∞, negative), any output
//! length, any configuration — makes a sensor panic; valid input always reads finite and ≥ 0.

use crate::common;

use common::contact;
use proptest::prelude::*;
use vt_sensors::*;
use vt_sim::{Body, Contact, LinkId, ObjectId};

fn force() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => 0.0f32..100.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(f32::MAX),
        1 => any::<f32>(),
    ]
}

fn param() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => 0.0f32..10.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::MAX),
        1 => any::<f32>(),
    ]
}

fn body() -> impl Strategy<Value = Body> {
    prop_oneof![
        (0usize..4).prop_map(|i| Body::Object(ObjectId(i))),
        Just(Body::Table),
        prop_oneof![0usize..12, any::<usize>()].prop_map(|i| Body::Link(LinkId(i))),
    ]
}

fn contacts() -> impl Strategy<Value = Vec<Contact>> {
    prop::collection::vec(
        (prop_oneof![0usize..12, any::<usize>()], body(), force())
            .prop_map(|(l, b, f)| contact(l, b, f)),
        0..40,
    )
}

fn valid(contacts: &[Contact]) -> bool {
    contacts
        .iter()
        .all(|c| c.normal_force.is_finite() && c.normal_force >= 0.0)
}

/// Link sensor over links 0, 2, 4, 6 with two groups, robot links felt.
fn base() -> ContactForceSensor {
    ContactForceSensor::new(
        "base",
        (0..4)
            .map(|i| SensingLink {
                link: LinkId(2 * i),
                label: format!("l{i}"),
            })
            .collect(),
        vec![
            LinkGroup {
                label: "g0".into(),
                links: vec![LinkId(0), LinkId(2)],
            },
            LinkGroup {
                label: "g1".into(),
                links: vec![LinkId(4), LinkId(6), LinkId(0)],
            },
        ],
        TouchFilter::EVERYTHING,
    )
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn no_input_panics(
        contacts in contacts(),
        out_len in 0usize..12,
        sigma in param(),
        sigma_rel in param(),
        min_force in param(),
        max_force in prop::option::of(param()),
        indices in prop::collection::vec(0usize..10, 0..4),
        fraction in param(),
        seed in any::<u64>(),
    ) {
        let mut sensors: Vec<Box<dyn TactileSensor>> = vec![Box::new(base())];
        if let Ok(s) = (NoisyConfig { sigma, sigma_rel, seed }).build(base()) {
            sensors.push(Box::new(s));
        }
        if let Ok(s) = (ThresholdConfig { min_force, max_force }).build(base()) {
            sensors.push(Box::new(s));
        }
        if let Ok(s) = (DeadTaxelsConfig { indices, fraction, seed }).build(base()) {
            sensors.push(Box::new(s));
        }
        let grouped = GroupedConfig {
            groups: vec![GroupConfig { label: "sum".into(), members: vec!["g0".into(), "l3".into()] }],
            keep_inner: seed % 2 == 0,
        };
        sensors.push(Box::new(grouped.build(base()).unwrap()));
        for s in &mut sensors {
            s.reset(seed);
            let mut out = vec![0.0f32; out_len];
            let r = s.read(&contacts, &mut out);
            if out_len != s.len() {
                prop_assert!(matches!(r, Err(SensorError::WrongLength { .. })), "{}", s.name());
                continue;
            }
            if valid(&contacts) {
                prop_assert!(r.is_ok(), "{}: {:?}", s.name(), r);
                prop_assert!(out.iter().all(|v| v.is_finite() && *v >= 0.0), "{}: {:?}", s.name(), out);
            }
        }
    }

    #[test]
    fn any_layout_is_built_or_rejected_without_panicking(
        links in prop::collection::vec((prop_oneof![0usize..16, any::<usize>()], 0u8..6), 0..6),
        groups in prop::collection::vec((0u8..8, prop::collection::vec(prop_oneof![0usize..16, any::<usize>()], 0..4)), 0..3),
        contacts in contacts(),
    ) {
        let links = links.into_iter().map(|(id, l)| SensingLink { link: LinkId(id), label: format!("x{l}") }).collect();
        let groups = groups.into_iter().map(|(l, ids)| LinkGroup {
            label: format!("x{l}"),
            links: ids.into_iter().map(LinkId).collect(),
        }).collect();
        if let Ok(mut s) = ContactForceSensor::new("p", links, groups, TouchFilter::default()) {
            let mut out = vec![0.0; s.len()];
            let r = s.read(&contacts, &mut out);
            if valid(&contacts) {
                prop_assert!(r.is_ok());
                prop_assert!(out.iter().all(|v| v.is_finite() && *v >= 0.0));
            }
        }
    }

    #[test]
    fn the_dummy_accepts_or_rejects_any_script(
        frames in prop::collection::vec(prop::collection::vec(force(), 0..4), 0..4),
        n in 0usize..4,
        out_len in 0usize..5,
    ) {
        let labels = (0..n).map(|i| format!("r{i}")).collect();
        if let Ok(mut s) = DummySensor::scripted(labels, frames) {
            let mut out = vec![0.0; out_len];
            for _ in 0..5 {
                let r = s.read(&[], &mut out);
                prop_assert_eq!(r.is_ok(), out_len == s.len());
                prop_assert!(r.is_err() || out.iter().all(|v| v.is_finite() && *v >= 0.0));
            }
        }
    }
}
