//! The method registry: one [`MethodEntry`] per method (paper, "Compared Methods"), read by
//! CLI parsing, `train`, `sweep` and `report`. Adding a method is one entry in [`METHODS`]
//! (plus a [`LearnerKind`] if it brings a learner the grasp loop does not know yet).

use crate::{Result, TaskError};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The finger actors of a multi-agent method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FingerKind {
    /// The visuo-tactile fusion actor.
    Fusion,
    /// An MLP with the fusion actor's parameter count ([`vt_nets::matched_mlp_config`]).
    MatchedMlp,
}

/// The grasp phase's learner of a method: what [`crate::train::build_grasp_learner`] builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LearnerKind {
    /// Seven agents with centralised critics (vt-marl's `Maddpg`, MLP arm and wrist actors):
    /// MADDPG, or with `twin` MATD3 (two critics, the minimum in the target, target policy
    /// smoothing; Ackermann et al. 2019).
    Maddpg {
        /// The finger actors.
        fingers: FingerKind,
        /// MATD3's twin critics and target smoothing.
        twin: bool,
    },
    /// One natural-policy-gradient agent (vt-marl's `Npg`, DAPG) over the global state and all
    /// 30 joints, rewarded with the sum of the seven agents' rewards ([`vt_marl::TeamEnv`]).
    Npg,
    /// One PPO agent (vt-marl's `Ppo`, DAPG), as [`LearnerKind::Npg`].
    Ppo,
}

impl LearnerKind {
    /// Whether the method is one agent over the whole hand (the single-agent baselines).
    pub fn single_agent(self) -> bool {
        !matches!(self, LearnerKind::Maddpg { .. })
    }
}

/// One method of the registry.
#[derive(Debug, PartialEq, Eq)]
pub struct MethodEntry {
    /// The CLI name (`--method`, `config.toml`, sweep folders, report rows).
    pub name: &'static str,
    /// The name in the paper's tables (or ours, for a method the paper does not have).
    pub label: &'static str,
    /// One line: what the method is.
    pub about: &'static str,
    /// How it learns the grasp phase.
    pub learner: LearnerKind,
    /// Whether the tactile inputs are given (false: zeroed — "visual state only").
    pub tactile: bool,
    /// Whether the paper compares it (Tables 1–4): the methods `vt-magic sweep` runs by default.
    pub in_paper: bool,
}

/// Every method, in the order of `--method` listings and sweeps (the paper's Table 1 order,
/// then the ablations, then methods of ours).
pub const METHODS: &[MethodEntry] = &[
    MethodEntry {
        name: "vt-magic",
        label: "VT-MAGIC",
        about: "7-agent MADDPG, fusion actors for the fingers, MLP actors for arm and wrist (the paper's)",
        learner: LearnerKind::Maddpg {
            fingers: FingerKind::Fusion,
            twin: false,
        },
        tactile: true,
        in_paper: true,
    },
    MethodEntry {
        name: "sapg",
        label: "SAPG",
        about: "one NPG agent over all 30 joints, visual state only",
        learner: LearnerKind::Npg,
        tactile: false,
        in_paper: true,
    },
    MethodEntry {
        name: "sappo",
        label: "SAPPO",
        about: "one PPO agent over all 30 joints, visual state only",
        learner: LearnerKind::Ppo,
        tactile: false,
        in_paper: true,
    },
    MethodEntry {
        name: "vt-sapg",
        label: "VT-SAPG",
        about: "SAPG plus the tactile state",
        learner: LearnerKind::Npg,
        tactile: true,
        in_paper: true,
    },
    MethodEntry {
        name: "vt-sappo",
        label: "VT-SAPPO",
        about: "SAPPO plus the tactile state",
        learner: LearnerKind::Ppo,
        tactile: true,
        in_paper: true,
    },
    MethodEntry {
        name: "vt-magic-nf",
        label: "VT-MAGIC-NF",
        about: "VT-MAGIC with the tactile inputs zeroed (paper, Table 4)",
        learner: LearnerKind::Maddpg {
            fingers: FingerKind::Fusion,
            twin: false,
        },
        tactile: false,
        in_paper: true,
    },
    MethodEntry {
        name: "vt-magic-mlp",
        label: "VT-MAGIC-MLP",
        about: "VT-MAGIC with matched-parameter MLP finger actors (paper, Table 4)",
        learner: LearnerKind::Maddpg {
            fingers: FingerKind::MatchedMlp,
            twin: false,
        },
        tactile: true,
        in_paper: true,
    },
    MethodEntry {
        name: "vt-matd3",
        label: "VT-MATD3",
        about: "VT-MAGIC with MATD3's twin critics and target policy smoothing (not in the paper)",
        learner: LearnerKind::Maddpg {
            fingers: FingerKind::Fusion,
            twin: true,
        },
        tactile: true,
        in_paper: false,
    },
];

/// A method: a reference to its [`METHODS`] entry. Serialised as its name.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Method(&'static MethodEntry);

impl Method {
    /// Every method of the registry, in [`METHODS`] order.
    pub fn all() -> impl Iterator<Item = Method> {
        METHODS.iter().map(Method)
    }

    /// The method named `s` (one-line error listing the known ones).
    pub fn parse(s: &str) -> Result<Method> {
        Method::all()
            .find(|m| m.name() == s)
            .ok_or_else(|| TaskError::Invalid {
                what: format!("method `{s}`"),
                message: format!(
                    "unknown; known: {}",
                    Method::all()
                        .map(|m| m.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })
    }

    /// The methods the paper compares, in [`METHODS`] order.
    pub fn paper() -> impl Iterator<Item = Method> {
        Method::all().filter(|m| m.0.in_paper)
    }

    /// The paper's method, VT-MAGIC.
    pub fn vt_magic() -> Method {
        Method(&METHODS[0])
    }

    /// The tables' name of the method called `name`: its entry's label, or for a name the
    /// registry does not know (a sweep folder of a method since removed) the name in capitals.
    pub fn label_of(name: &str) -> String {
        Method::parse(name).map_or_else(|_| name.to_uppercase(), |m| m.0.label.to_string())
    }

    /// Its registry entry.
    pub fn entry(self) -> &'static MethodEntry {
        self.0
    }

    /// Its name in the tables.
    pub fn label(self) -> &'static str {
        self.0.label
    }

    /// One line: what it is.
    pub fn about(self) -> &'static str {
        self.0.about
    }

    /// The CLI name.
    pub fn name(self) -> &'static str {
        self.0.name
    }

    /// How it learns the grasp phase.
    pub fn learner(self) -> LearnerKind {
        self.0.learner
    }

    /// Whether the tactile inputs are given.
    pub fn tactile(self) -> bool {
        self.0.tactile
    }

    /// Whether it is one agent over the whole hand.
    pub fn single_agent(self) -> bool {
        self.0.learner.single_agent()
    }
}

impl Default for Method {
    fn default() -> Self {
        Method::vt_magic()
    }
}

impl std::fmt::Debug for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for Method {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Method {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        Method::parse(&s).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_round_trip() {
        let names: Vec<_> = Method::all().map(|m| m.name()).collect();
        let mut sorted = names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(
            sorted.len(),
            names.len(),
            "duplicate method names: {names:?}"
        );
        for m in Method::all() {
            assert_eq!(Method::parse(m.name()).unwrap(), m);
            let t = toml::to_string(&std::collections::BTreeMap::from([("method", m)])).unwrap();
            let back: std::collections::BTreeMap<String, Method> = toml::from_str(&t).unwrap();
            assert_eq!(back["method"], m);
        }
        let e = Method::parse("vt-magik").unwrap_err().to_string();
        assert!(e.contains("vt-magik") && e.contains("vt-matd3"), "{e}");
    }
}
