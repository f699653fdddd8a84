//! Issue 13, item 4: the loaders under attack. Seeded property tests mutate valid files — the
//! robot URDF, object and grasp TOMLs, training configs and safetensors checkpoints — by
//! deletion, duplication, junk, truncation, byte flips, huge / negative / NaN numbers and
//! missing lines, and require a typed error or a valid result: never a panic.
//!
//! Deterministic: a fixed ChaCha seed per test, no failure-persistence files.

use crate::common;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use std::path::Path;

/// Runs `test` on `cases` values of `strategy` from a fixed seed; a panic in `test` fails.
fn run<S: Strategy>(
    seed: u8,
    cases: u32,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) {
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(
        config,
        TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]),
    );
    if let Err(e) = runner.run(&strategy, test) {
        panic!("{e}");
    }
}

/// Numbers that break naive loaders.
const NUMBERS: &[&str] = &[
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e999",
    "-0",
    "0",
    "-1",
    "1e-320",
    "99999999999999999999",
    "-99999999999999999999",
    "18446744073709551616",
    "4294967296",
    "0x10",
    "1.5.3",
    "",
    "+",
    "1e",
    "--1",
];

/// One edit of a text file.
#[derive(Debug, Clone)]
enum Edit {
    /// Remove bytes start..start+len.
    Delete(usize, usize),
    /// Repeat bytes start..start+len.
    Duplicate(usize, usize),
    /// Replace bytes start..start+len by junk.
    Junk(usize, usize, String),
    /// Replace the k-th number by one of [`NUMBERS`].
    Number(usize, usize),
    /// Remove the k-th line (a missing field).
    DropLine(usize),
    /// Keep the first bytes only.
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 0usize..60).prop_map(|(s, l)| Edit::Delete(s, l)),
        (any::<usize>(), 0usize..60).prop_map(|(s, l)| Edit::Duplicate(s, l)),
        (
            any::<usize>(),
            0usize..20,
            "[<>/=\"'\\[\\]{}#,. a-z0-9\\-\n]{0,12}"
        )
            .prop_map(|(s, l, j)| Edit::Junk(s, l, j)),
        (any::<usize>(), 0..NUMBERS.len()).prop_map(|(k, n)| Edit::Number(k, n)),
        (any::<usize>(), any::<usize>()).prop_map(|(k, n)| Edit::Number(k, n % NUMBERS.len())),
        any::<usize>().prop_map(Edit::DropLine),
        any::<usize>().prop_map(Edit::Truncate),
    ]
}

/// Applies up to a few edits (on char boundaries, so the result is still UTF-8 text).
fn mutate(base: &str, edits: &[Edit]) -> String {
    let mut t = base.to_string();
    for e in edits {
        let boundary = |t: &str, mut i: usize| {
            i = i.min(t.len());
            while !t.is_char_boundary(i) {
                i -= 1;
            }
            i
        };
        let span = |t: &str, s: usize, l: usize| {
            let a = boundary(t, s % t.len().max(1));
            (a, boundary(t, a + l))
        };
        t = match e {
            Edit::Delete(s, l) => {
                let (a, b) = span(&t, *s, *l);
                format!("{}{}", &t[..a], &t[b..])
            }
            Edit::Duplicate(s, l) => {
                let (a, b) = span(&t, *s, *l);
                format!("{}{}{}", &t[..b], &t[a..b], &t[b..])
            }
            Edit::Junk(s, l, j) => {
                let (a, b) = span(&t, *s, *l);
                format!("{}{j}{}", &t[..a], &t[b..])
            }
            Edit::Number(k, n) => {
                let nums: Vec<(usize, usize)> = number_spans(&t);
                if nums.is_empty() {
                    continue;
                }
                let (a, b) = nums[k % nums.len()];
                format!("{}{}{}", &t[..a], NUMBERS[*n], &t[b..])
            }
            Edit::DropLine(k) => {
                let lines: Vec<&str> = t.lines().collect();
                let k = k % lines.len().max(1);
                lines
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != k)
                    .map(|(_, l)| *l)
                    .collect::<Vec<_>>()
                    .join("\n")
            }
            Edit::Truncate(n) => {
                let b = boundary(&t, n % (t.len() + 1));
                t[..b].to_string()
            }
        };
    }
    t
}

/// Byte spans of the decimal numbers in a text.
fn number_spans(t: &str) -> Vec<(usize, usize)> {
    let b = t.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit()
            || (b[i] == b'-' && b.get(i + 1).is_some_and(|c| c.is_ascii_digit()))
        {
            let s = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_digit() || b"._eE-+".contains(&b[i])) {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec(edit(), 1..4)
}

fn asset(rel: &str) -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets")
            .join(rel),
    )
    .unwrap()
}

#[test]
fn mutated_robot_urdfs_load_or_are_errors() {
    let base = asset("urdf/adroit_arm_hand.urdf");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/urdf/fuzz.urdf");
    run(1, 600, edits(), |e| {
        let text = mutate(&base, &e);
        if let Ok(m) = vt_sim::parse_urdf(&text, &path) {
            // A model that loads is usable: its kinematics are finite or it has refused.
            let q = vec![0.0; m.num_dofs()];
            let _ = m.forward_kinematics(&q);
        }
        Ok(())
    });
}

#[test]
fn mutated_object_tomls_load_or_are_errors() {
    let bases: Vec<String> = ["ball", "hammer", "water_bottle", "light_bulb"]
        .iter()
        .map(|o| asset(&format!("objects/{o}.toml")))
        .collect();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/objects/fuzz.toml");
    run(2, 800, (0..bases.len(), edits()), |(k, e)| {
        let text = mutate(&bases[k], &e);
        if let Ok(o) = vt_sim::ObjectSpec::parse(&text, &path) {
            prop_assert!(o.mass().is_finite() && o.mass() > 0.0, "mass {}", o.mass());
            let _ = o.surface_points(0.01);
        }
        Ok(())
    });
}

#[test]
fn mutated_grasp_tomls_load_or_are_errors() {
    let bases: Vec<String> = ["ball", "hammer", "water_bottle"]
        .iter()
        .map(|o| asset(&format!("grasps/{o}.toml")))
        .collect();
    let path = Path::new("fuzz_grasp.toml");
    run(3, 800, (0..bases.len(), edits()), |(k, e)| {
        let text = mutate(&bases[k], &e);
        let _ = vt_tasks::grasp::ReferenceGrasp::parse(&text, path);
        Ok(())
    });
}

/// A training config as a user writes one: a few sections and numbers.
fn train_toml() -> String {
    format!(
        "seed = 3\nobject = \"ball\"\n{}",
        common::tiny_config(600, 200, 100)
    )
}

#[test]
fn mutated_training_configs_load_or_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("config.toml");
    let base = train_toml();
    vt_tasks::train::TrainConfig::load(&{
        std::fs::write(&path, &base).unwrap();
        path.clone()
    })
    .expect("the base config loads");
    run(4, 600, edits(), |e| {
        std::fs::write(&path, mutate(&base, &e)).unwrap();
        let _ = vt_tasks::train::TrainConfig::load(&path);
        Ok(())
    });
}

/// One edit of a binary file.
#[derive(Debug, Clone)]
enum ByteEdit {
    Truncate(usize),
    Flip(usize, u8),
    /// Overwrite 8 bytes (e.g. the header length) with a value.
    Word(usize, u64),
    /// Edit the JSON header as text.
    Header(Vec<Edit>),
}

fn byte_edits() -> impl Strategy<Value = Vec<ByteEdit>> {
    let one = prop_oneof![
        any::<usize>().prop_map(ByteEdit::Truncate),
        (any::<usize>(), 1u8..=255).prop_map(|(i, b)| ByteEdit::Flip(i, b)),
        (
            0usize..64,
            prop_oneof![Just(0u64), Just(u64::MAX), Just(1 << 40), any::<u64>()]
        )
            .prop_map(|(i, v)| ByteEdit::Word(i, v)),
        edits().prop_map(ByteEdit::Header),
    ];
    prop::collection::vec(one, 1..3)
}

fn mutate_bytes(base: &[u8], edits: &[ByteEdit]) -> Vec<u8> {
    let mut b = base.to_vec();
    for e in edits {
        match e {
            ByteEdit::Truncate(n) => b.truncate(n % (b.len() + 1)),
            ByteEdit::Flip(i, x) if !b.is_empty() => {
                let k = i % b.len();
                b[k] ^= x;
            }
            ByteEdit::Word(i, v) if b.len() >= 8 => {
                let k = i % (b.len() - 7);
                b[k..k + 8].copy_from_slice(&v.to_le_bytes());
            }
            ByteEdit::Header(edits) if b.len() >= 8 => {
                let n = (u64::from_le_bytes(b[..8].try_into().unwrap()) as usize).min(b.len() - 8);
                let Ok(header) = std::str::from_utf8(&b[8..8 + n]) else {
                    continue;
                };
                let h = mutate(header, edits);
                let mut out = (h.len() as u64).to_le_bytes().to_vec();
                out.extend_from_slice(h.as_bytes());
                out.extend_from_slice(&b[8 + n..]);
                b = out;
            }
            _ => {}
        }
    }
    b
}

#[test]
fn mutated_learner_checkpoints_load_or_are_errors() {
    use vt_marl::{Learner, ParallelEnv};
    let dir = tempfile::tempdir().unwrap();
    let env = vt_marl::SingleAgent::new(vt_marl::PendulumConfig::default().build().unwrap());
    let cfg = vt_marl::MaddpgConfig {
        hidden: vec![4],
        ..Default::default()
    };
    let learner = vt_marl::Maddpg::new(cfg.clone(), env.spec()).unwrap();
    let base_path = dir.path().join("base.safetensors");
    learner.save(&base_path, false).unwrap();
    let base = std::fs::read(&base_path).unwrap();
    let path = dir.path().join("fuzz.safetensors");
    let mut target = vt_marl::Maddpg::new(cfg, env.spec()).unwrap();
    let target = std::cell::RefCell::new(&mut target);
    run(5, 1200, byte_edits(), |e| {
        std::fs::write(&path, mutate_bytes(&base, &e)).unwrap();
        let _ = vt_marl::Checkpoint::load(&path, "maddpg");
        let _ = target.borrow_mut().load(&path);
        Ok(())
    });
}

#[test]
fn mutated_network_checkpoints_load_or_are_errors() {
    use vt_nets::Network;
    let net = vt_nets::MlpConfig {
        in_dim: 3,
        out_dim: 2,
        hidden: vec![4],
        ..Default::default()
    }
    .build::<f32>(1)
    .unwrap();
    let base = net.params().to_safetensors(net.kind()).unwrap();
    let mut target = net.clone();
    let target = std::cell::RefCell::new(&mut target);
    run(6, 1200, byte_edits(), |e| {
        let bytes = mutate_bytes(&base, &e);
        let mut t = target.borrow_mut();
        let kind = t.kind();
        let _ = t
            .params_mut()
            .load_safetensors(&bytes, kind, Path::new("fuzz.safetensors"));
        Ok(())
    });
}
