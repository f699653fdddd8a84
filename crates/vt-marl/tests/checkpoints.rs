//! Issue 13, item 3: checkpoint checks that can fail. `check_learner_checkpoint` loads into a
//! learner built with a different seed, so a `load` that does nothing (or forgets a generator)
//! fails it; wrong algorithms, shapes, truncated and corrupted files are typed errors naming the
//! tensor; a config that cannot be serialised is an error, not an empty config.

use std::path::Path;
use vt_marl::{
    check_learner_checkpoint, Checkpoint, Env, Learner, Maddpg, MaddpgConfig, MarlError, Npg,
    NpgConfig, ParallelEnv, PendulumConfig, Ppo, PpoConfig, SingleAgent,
};

fn pendulum_spec() -> vt_marl::EnvSpec {
    PendulumConfig::default().build().unwrap().spec().clone()
}

fn ddpg(seed: u64) -> Maddpg {
    let env = SingleAgent::new(PendulumConfig::default().build().unwrap());
    Maddpg::new(
        MaddpgConfig {
            hidden: vec![8],
            seed,
            ..MaddpgConfig::default()
        },
        env.spec(),
    )
    .unwrap()
}

#[test]
fn every_learner_passes_the_check_against_another_seed() {
    let dir = tempfile::tempdir().unwrap();
    let spec = pendulum_spec();
    let npg = |seed| {
        Npg::new(
            NpgConfig {
                seed,
                ..NpgConfig::default()
            },
            &spec,
        )
        .unwrap()
    };
    check_learner_checkpoint(&npg(1), &mut npg(2), dir.path()).unwrap();
    let ppo = |seed| {
        Ppo::new(
            PpoConfig {
                seed,
                ..PpoConfig::default()
            },
            &spec,
        )
        .unwrap()
    };
    check_learner_checkpoint(&ppo(1), &mut ppo(2), dir.path()).unwrap();
    check_learner_checkpoint(&ddpg(1), &mut ddpg(2), dir.path()).unwrap();
}

#[test]
fn the_same_seed_cannot_prove_a_load() {
    let dir = tempfile::tempdir().unwrap();
    let err = check_learner_checkpoint(&ddpg(1), &mut ddpg(1), dir.path()).unwrap_err();
    assert!(err.to_string().contains("cannot tell"), "{err}");
}

/// A MADDPG learner whose `load` forgets part of the state.
struct Forgetful {
    inner: Maddpg,
    /// Restore nothing at all (else: everything but the generator).
    nothing: bool,
}

impl Learner for Forgetful {
    fn algo(&self) -> &'static str {
        self.inner.algo()
    }
    fn env_steps(&self) -> u64 {
        self.inner.env_steps()
    }
    fn save(&self, path: &Path, include_replay: bool) -> vt_marl::Result<()> {
        self.inner.save(path, include_replay)
    }
    fn load(&mut self, path: &Path) -> vt_marl::Result<()> {
        if self.nothing {
            // Still refuses what is not a checkpoint of its kind.
            Checkpoint::load(path, "maddpg")?;
            return Ok(());
        }
        let mut c = Checkpoint::load(path, "maddpg")?;
        // Keep our own generator: write ours into the checkpoint, then load that.
        let mine = tempfile::NamedTempFile::new().unwrap();
        self.inner.save(mine.path(), true)?;
        let ours = Checkpoint::load(mine.path(), "maddpg")?;
        c.put_meta("rng", ours.meta("rng")?);
        let tmp = tempfile::NamedTempFile::new().unwrap();
        c.save(tmp.path())?;
        self.inner.load(tmp.path())
    }
}

#[test]
fn a_load_that_forgets_state_fails_the_check() {
    let dir = tempfile::tempdir().unwrap();
    for nothing in [true, false] {
        let mut f = Forgetful {
            inner: ddpg(2),
            nothing,
        };
        match check_learner_checkpoint(&ddpg(1), &mut f, dir.path()) {
            Err(MarlError::Conformance { problem, .. }) => {
                let want = if nothing { "tensor" } else { "metadata `rng`" };
                assert!(problem.contains(want), "nothing={nothing}: {problem}");
            }
            other => panic!("nothing={nothing}: passed: {other:?}"),
        }
    }
}

fn element(r: vt_marl::Result<()>) -> String {
    match r {
        Err(MarlError::Checkpoint { element, .. }) => element,
        other => panic!("not a checkpoint error: {other:?}"),
    }
}

#[test]
fn bad_files_are_errors_naming_the_tensor() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.safetensors");
    ddpg(1).save(&path, false).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let c = Checkpoint::load(&path, "maddpg").unwrap();
    // Cut inside the data: names a tensor whose bytes are missing.
    let cut = dir.path().join("cut.safetensors");
    std::fs::write(&cut, &bytes[..bytes.len() - 3]).unwrap();
    let e = element(ddpg(2).load(&cut));
    assert!(c.tensor_names().any(|n| n == e), "{e}");
    // A flipped byte in the data: the checksum names the tensor.
    let mut flipped = bytes.clone();
    let k = flipped.len() - 10;
    flipped[k] ^= 1;
    let f = dir.path().join("flipped.safetensors");
    std::fs::write(&f, &flipped).unwrap();
    let e = element(ddpg(2).load(&f));
    assert!(c.tensor_names().any(|n| n == e), "{e}");
    // A tensor of another length.
    let name = c.tensor_names().next().unwrap().to_string();
    let mut wrong = c.clone();
    wrong.put(name.as_str(), &[1.0]);
    let w = dir.path().join("wrong.safetensors");
    wrong.save(&w).unwrap();
    assert_eq!(element(ddpg(2).load(&w)), name);
    // Another algorithm.
    let mut ppo = Ppo::new(PpoConfig::default(), &pendulum_spec()).unwrap();
    assert_eq!(element(ppo.load(&path)), "kind");
}

struct Unserialisable;

impl serde::Serialize for Unserialisable {
    fn serialize<S: serde::Serializer>(&self, _: S) -> Result<S::Ok, S::Error> {
        Err(serde::ser::Error::custom("no"))
    }
}

#[test]
fn a_config_that_cannot_be_serialised_is_an_error() {
    let mut c = Checkpoint::new("x");
    match c.put_config(&Unserialisable) {
        Err(MarlError::Checkpoint { element, .. }) => assert_eq!(element, "config"),
        other => panic!("{other:?}"),
    }
    assert!(c.meta("config").is_err(), "an empty config was stored");
}
