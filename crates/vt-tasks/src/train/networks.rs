//! The networks of a run: the approach phase's NPG learner, the grasp agents' actors and
//! critics, and the run's actors as a harness policy ([`Actors`]).

use super::config::FingerNet;
use super::method::LearnerKind;
use super::setup::grasp_env;
use super::{Setup, TrainConfig};
use crate::envs::approach::{ApproachEnv, NetActor};
use crate::{Actor, LearnedPolicy, Result};
use std::path::Path;
use vt_marl::{Checkpoint, Npg, NpgConfig, TeamEnv};
use vt_nets::{Activation, ActorConfig, FusionActorConfig, MlpConfig, Network, TactileGate};

/// The approach phase's NPG learner for `cfg` (mjrl's networks).
pub(crate) fn approach_learner(cfg: &TrainConfig, spec: &vt_marl::EnvSpec) -> Result<Npg> {
    let npg = NpgConfig {
        seed: cfg.seed.wrapping_mul(7919).wrapping_add(1),
        ..cfg.approach_training.npg.clone()
    };
    Ok(Npg::new(npg, spec)?)
}

/// Per agent: its actor, and its critics (one for MADDPG, two for MATD3).
type AgentNetworks = (Vec<Box<dyn Network>>, Vec<Vec<Box<dyn Network>>>);

/// Observation/action layout of the grasp phase, from a built env.
pub(crate) fn grasp_networks(
    cfg: &TrainConfig,
    spec: &vt_marl::ParallelEnvSpec,
) -> Result<AgentNetworks> {
    let g = &cfg.grasp_training;
    let cin = spec.state_dim
        + spec
            .agents
            .iter()
            .map(|a| a.action_space.dim())
            .sum::<usize>();
    let base = cfg.seed.wrapping_mul(1_000_003);
    let mut actors = Vec::new();
    let mut critics = Vec::new();
    for (i, ag) in spec.agents.iter().enumerate() {
        actors.push(actor_network(
            cfg,
            i,
            ag.obs_dim,
            ag.action_space.dim(),
            base + i as u64,
        )?);
        let n_critics = if g.maddpg.twin_critics { 2 } else { 1 };
        let mut cs: Vec<Box<dyn Network>> = Vec::new();
        for k in 0..n_critics {
            cs.push(Box::new(
                MlpConfig {
                    in_dim: cin,
                    out_dim: 1,
                    hidden: g.critic_hidden.clone(),
                    activation: Activation::Relu,
                    output_activation: Activation::Identity,
                    output_init_bound: None,
                    ..MlpConfig::default()
                }
                .build::<f32>(base + 100 + 10 * i as u64 + k)?,
            ));
        }
        critics.push(cs);
    }
    Ok((actors, critics))
}

/// Agent `i`'s actor network (initialised from `seed`).
pub fn actor_network(
    cfg: &TrainConfig,
    i: usize,
    obs_dim: usize,
    act_dim: usize,
    seed: u64,
) -> Result<Box<dyn Network>> {
    let g = &cfg.grasp_training;
    let finger = i >= 2;
    // A finger's fusion config from its observation layout `[visual | tactile | gate]`.
    let fusion = |fc: &FusionActorConfig| {
        let gate = crate::task::observe::Tactile::PER_FINGER + 1;
        FusionActorConfig {
            visual_dim: obs_dim - gate,
            tactile_dim: crate::task::observe::Tactile::PER_FINGER,
            act_dim,
            tactile_gate: TactileGate::InputColumn,
            ..fc.clone()
        }
    };
    Ok(match (&g.fingers, finger) {
        (FingerNet::Fusion(fc), true) => Box::new(fusion(fc).build::<f32>(seed)?),
        (FingerNet::MatchedMlp(fc), true) => {
            Box::new(vt_nets::matched_mlp_config(&fusion(fc)).build::<f32>(seed)?)
        }
        (FingerNet::Mlp { hidden }, true) => mlp_actor(obs_dim, hidden, act_dim, seed)?,
        (_, false) => mlp_actor(obs_dim, &g.actor_hidden, act_dim, seed)?,
    })
}

fn mlp_actor(obs: usize, hidden: &[usize], act: usize, seed: u64) -> Result<Box<dyn Network>> {
    Ok(Box::new(
        ActorConfig {
            obs_dim: obs,
            act_dim: act,
            hidden: hidden.to_vec(),
            ..ActorConfig::default()
        }
        .build::<f32>(seed)?,
    ))
}

/// The actors of a run: approach mean + 7 grasp actors, as networks.
pub struct Actors {
    /// The approach actor (NPG mean).
    pub approach: Box<dyn Network>,
    /// The grasp actors, [`crate::Part::ALL`] order; for a single-agent method one actor over
    /// the global state and all 30 joints.
    pub grasp: Vec<Box<dyn Network>>,
}

impl Actors {
    /// Saves the actors only (what `eval` and the shipped policies need), atomically.
    pub fn save(&self, path: &Path, cfg: &TrainConfig) -> Result<()> {
        let mut c = Checkpoint::new("vt-magic-policy");
        c.put_meta("method", cfg.method.name());
        c.put_meta("object", &cfg.object);
        c.put("approach", self.approach.params().as_slice());
        for (i, a) in self.grasp.iter().enumerate() {
            c.put(format!("agent{i}"), a.params().as_slice());
        }
        Ok(c.save(path)?)
    }

    /// Builds the networks `cfg` describes for `setup` and loads their parameters from
    /// `path` (a file of another method or shape is a typed error naming the tensor).
    pub fn load(path: &Path, cfg: &TrainConfig, setup: &Setup) -> Result<Self> {
        let mut a = Self::build(cfg, setup)?;
        let c = Checkpoint::load(path, "vt-magic-policy")?;
        let n = a.approach.num_params();
        a.approach.params_mut().set(c.get("approach", n)?)?;
        for (i, net) in a.grasp.iter_mut().enumerate() {
            let n = net.num_params();
            net.params_mut().set(c.get(&format!("agent{i}"), n)?)?;
        }
        Ok(a)
    }

    /// Fresh networks of the shapes `cfg` gives for `setup`.
    pub fn build(cfg: &TrainConfig, setup: &Setup) -> Result<Self> {
        let env = ApproachEnv::new(
            setup.sim()?,
            &setup.scene.hand,
            &setup.grasp,
            cfg.approach.clone(),
        )?;
        let npg = approach_learner(cfg, vt_marl::Env::spec(&env))?;
        let genv = grasp_env(cfg, setup, Box::new(NetActor(npg.policy().box_clone())))?;
        let grasp = match cfg.method.learner() {
            LearnerKind::Maddpg { .. } => {
                let spec = vt_marl::ParallelEnv::spec(&genv).clone();
                grasp_networks(cfg, &spec)?.0
            }
            kind @ (LearnerKind::Npg | LearnerKind::Ppo) => {
                let team = TeamEnv::new(genv);
                let spec = vt_marl::Env::spec(&team).clone();
                vec![super::on_policy::single_agent_policy(cfg, kind, &spec)?]
            }
        };
        Ok(Actors {
            approach: npg.policy().box_clone(),
            grasp,
        })
    }

    /// The learned pipeline as a harness policy.
    pub fn policy(&self, cfg: &TrainConfig, setup: &Setup) -> Result<LearnedPolicy> {
        LearnedPolicy::new(
            cfg.method.name(),
            &setup.scene.spec.robot,
            &setup.scene.hand,
            &setup.grasp,
            setup.eval.probe(),
            cfg.approach.clone(),
            Box::new(NetActor(self.approach.clone())),
            &cfg.grasp,
            self.grasp
                .iter()
                .map(|a| Box::new(NetActor(a.clone())) as Box<dyn Actor>)
                .collect(),
        )
    }
}
