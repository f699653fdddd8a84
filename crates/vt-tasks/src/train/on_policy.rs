//! The single-agent methods' learners (SAPG and SAPPO and their tactile variants) in the grasp
//! loop: one NPG or PPO agent over the global state and all 30 joints ([`TeamEnv`]), learning
//! from DAPG's demonstrations (the exploration prior's successful episodes) and then from its
//! own batches ([`OnPolicyAgent`]).

use super::grasp_loop::{GraspLearner, RoundTime};
use super::metrics::Window;
use super::off_policy::{play_episode, EpisodeLog};
use super::run::Progress;
use super::setup::{grasp_env, train_seed, Sim};
use super::{LearnerKind, Setup, TrainConfig};
use crate::envs::approach::NetActor;
use crate::envs::grasp::{GraspEnv, GraspOutcome};
use crate::Result;
use vt_marl::{Demonstrations, Env, Learner, Npg, NpgConfig, Ppo, TeamEnv, UpdateStats, VecEnv};
use vt_nets::Network;

/// The grasp env seen by one agent ([`TeamEnv`]), recording how its episodes end (for the
/// metrics; an on-policy learner collects whole trajectories out of sight).
pub struct TeamGrasp {
    team: TeamEnv<GraspEnv<Sim>>,
    ret: f64,
    /// Finished episodes not yet counted: outcome, team return, approach ok.
    ended: Vec<(GraspOutcome, f64, bool)>,
}

impl TeamGrasp {
    fn new(env: GraspEnv<Sim>) -> Self {
        TeamGrasp {
            team: TeamEnv::new(env),
            ret: 0.0,
            ended: Vec::new(),
        }
    }
}

impl Env for TeamGrasp {
    fn spec(&self) -> &vt_marl::EnvSpec {
        self.team.spec()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> vt_marl::Result<()> {
        self.ret = 0.0;
        self.team.reset(seed, obs)
    }
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> vt_marl::Result<vt_marl::Step> {
        let s = self.team.step(action, obs)?;
        self.ret += s.reward as f64;
        if s.done() {
            let e = self.team.inner();
            self.ended
                .push((e.outcome(), self.ret, e.approach_succeeded()));
        }
        Ok(s)
    }
}

/// What [`OnPolicyAgent`] needs of an on-policy learner. vt-marl's NPG collects from a slice of
/// env copies and its PPO from a [`VecEnv`] (it keeps episodes running across batches), so each
/// says how it holds its copies.
pub trait OnPolicy: Learner + Sized {
    /// The env copies as the learner collects from them.
    type Copies;
    /// The learner of the run `cfg` for the team env `spec`, seeded from the run's seed.
    fn build(cfg: &TrainConfig, spec: &vt_marl::EnvSpec) -> Result<Self>;
    /// Wraps the copies.
    fn copies(envs: Vec<TeamGrasp>) -> Result<Self::Copies>;
    /// Every copy, in order.
    fn envs(copies: &mut Self::Copies) -> Vec<&mut TeamGrasp>;
    /// Collects one batch.
    fn collect_batch(&mut self, copies: &mut Self::Copies) -> Result<()>;
    /// Learns from it.
    fn learn(&mut self) -> Result<UpdateStats>;
    /// The deterministic actor (the Gaussian policy's mean).
    fn actor(&self) -> Box<dyn Network>;
    /// DAPG: learn from these demonstrations too.
    fn demonstrations(&mut self, demos: Demonstrations) -> Result<()>;
    /// DAPG: behaviour-clone onto the demonstrations; returns the loss.
    fn clone_demonstrations(&mut self) -> Result<f32>;
}

/// The [`OnPolicy`] methods NPG and PPO share by name: vt-marl gives both learners the same
/// inherent `collect`, `update`, `policy`, `set_demonstrations` and `behaviour_clone`.
macro_rules! inherent_on_policy_methods {
    () => {
        fn collect_batch(&mut self, copies: &mut Self::Copies) -> Result<()> {
            Ok(self.collect(copies)?)
        }
        fn learn(&mut self) -> Result<UpdateStats> {
            Ok(self.update()?)
        }
        fn actor(&self) -> Box<dyn Network> {
            self.policy().box_clone()
        }
        fn demonstrations(&mut self, demos: Demonstrations) -> Result<()> {
            Ok(self.set_demonstrations(demos)?)
        }
        fn clone_demonstrations(&mut self) -> Result<f32> {
            Ok(self.behaviour_clone()?)
        }
    };
}

impl OnPolicy for Npg {
    type Copies = Vec<TeamGrasp>;
    fn build(cfg: &TrainConfig, spec: &vt_marl::EnvSpec) -> Result<Self> {
        let npg = NpgConfig {
            seed: cfg.seed.wrapping_mul(7919).wrapping_add(3),
            ..cfg.grasp_training.npg.clone()
        };
        Ok(Npg::new(npg, spec)?)
    }
    fn copies(envs: Vec<TeamGrasp>) -> Result<Self::Copies> {
        Ok(envs)
    }
    fn envs(copies: &mut Self::Copies) -> Vec<&mut TeamGrasp> {
        copies.iter_mut().collect()
    }
    inherent_on_policy_methods!();
}

impl OnPolicy for Ppo {
    type Copies = VecEnv<TeamGrasp>;
    fn build(cfg: &TrainConfig, spec: &vt_marl::EnvSpec) -> Result<Self> {
        let g = &cfg.grasp_training;
        let ppo = vt_marl::PpoConfig {
            // ≥ 1, so that the env copies' reset seeds (seed · 1 000 003 + k) are never the
            // evaluation's 0..49.
            seed: 1000 + cfg.seed,
            total_timesteps: g.env_steps,
            num_envs: g.envs,
            ..g.ppo.clone()
        };
        Ok(Ppo::new(ppo, spec)?)
    }
    fn copies(envs: Vec<TeamGrasp>) -> Result<Self::Copies> {
        Ok(VecEnv::new(envs, false)?)
    }
    fn envs(copies: &mut Self::Copies) -> Vec<&mut TeamGrasp> {
        copies.envs_mut().collect()
    }
    inherent_on_policy_methods!();
}

/// The single agent's policy network for `kind` (fresh, seeded from the run's seed): the
/// shape of the actor a single-agent run saves.
pub(crate) fn single_agent_policy(
    cfg: &TrainConfig,
    kind: LearnerKind,
    spec: &vt_marl::EnvSpec,
) -> Result<Box<dyn Network>> {
    match kind {
        LearnerKind::Ppo => Ok(<Ppo as OnPolicy>::build(cfg, spec)?.actor()),
        LearnerKind::Npg => Ok(<Npg as OnPolicy>::build(cfg, spec)?.actor()),
        LearnerKind::Maddpg { .. } => Err(crate::TaskError::Invalid {
            what: format!("method `{}`", cfg.method),
            message: "has seven agents, not a single-agent policy".into(),
        }),
    }
}

/// An on-policy learner with its env copies, as the grasp loop drives it: a round is one batch
/// collected and one update. The demonstration episodes' env steps count against the budget.
pub struct OnPolicyAgent<L: OnPolicy> {
    learner: L,
    copies: L::Copies,
    demo_steps: u64,
    /// Episodes so far (vt-marl's NPG and PPO checkpoints do not count them: a resumed run
    /// takes the count from its metrics, [`GraspLearner::resumed_episodes`]).
    episodes: u64,
}

impl<L: OnPolicy> OnPolicyAgent<L> {
    /// The learner of `cfg`'s method with `cfg.grasp_training.envs` copies of the grasp env,
    /// starting from the `approach` actor; plays DAPG's demonstration episodes and, unless the
    /// run is being resumed from a checkpoint (`resuming`: it holds the cloned start),
    /// behaviour-clones onto them.
    pub fn new(
        cfg: &TrainConfig,
        setup: &Setup,
        approach: &dyn Network,
        resuming: bool,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<Self> {
        let g = &cfg.grasp_training;
        let mut envs = Vec::new();
        for _ in 0..g.envs {
            envs.push(TeamGrasp::new(grasp_env(
                cfg,
                setup,
                Box::new(NetActor(approach.box_clone())),
            )?));
        }
        let Some(first) = envs.first() else {
            return Err(crate::TaskError::Invalid {
                what: "grasp_training.envs".into(),
                message: "0 must be > 0".into(),
            });
        };
        let spec = first.spec().clone();
        let mut learner = L::build(cfg, &spec)?;
        let (demos, demo_steps, demo_episodes) = single_agent_demos(cfg, setup, approach, &spec)?;
        if demos.is_none() && g.demo_episodes > 0 {
            progress(Progress::Note(format!(
                "DAPG: none of {} prior episodes succeeded ({demo_steps} env steps of the budget): \
                 no demonstrations",
                g.demo_episodes
            )));
        }
        if let Some(d) = demos {
            let n = d.len();
            learner.demonstrations(d)?;
            let loss = if resuming {
                0.0
            } else {
                learner.clone_demonstrations()?
            };
            progress(Progress::Note(format!(
                "DAPG: {demo_episodes} of {} prior episodes succeeded, {n} demonstrated steps \
                 ({demo_steps} env steps of the budget); behaviour-cloning loss {loss:.4}",
                g.demo_episodes
            )));
        }
        Ok(OnPolicyAgent {
            learner,
            copies: L::copies(envs)?,
            demo_steps,
            episodes: 0,
        })
    }
}

impl<L: OnPolicy> GraspLearner for OnPolicyAgent<L> {
    fn env_steps(&self) -> u64 {
        self.learner.env_steps() + self.demo_steps
    }
    fn episodes(&self) -> u64 {
        self.episodes
    }
    fn resumed_episodes(&mut self, episodes: u64) {
        self.episodes = episodes;
    }
    fn round(&mut self, _cfg: &TrainConfig, window: &mut Window) -> Result<RoundTime> {
        let t = std::time::Instant::now();
        self.learner.collect_batch(&mut self.copies)?;
        let rollout_s = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let stats = self.learner.learn()?;
        let update_s = t.elapsed().as_secs_f64();
        for e in L::envs(&mut self.copies) {
            for (outcome, ret, ok) in std::mem::take(&mut e.ended) {
                self.episodes += 1;
                window.add_team(outcome, ret, ok);
            }
        }
        window.stats(&stats);
        Ok(RoundTime {
            rollout_s,
            update_s,
        })
    }
    fn actors(&self) -> Vec<Box<dyn Network>> {
        vec![self.learner.actor()]
    }
    fn learner(&self) -> &dyn Learner {
        &self.learner
    }
    fn learner_mut(&mut self) -> &mut dyn Learner {
        &mut self.learner
    }
}

/// DAPG's demonstrations for a single-agent method: `grasp_training.demo_episodes` episodes
/// of the exploration prior (noise as in VT-MAGIC's prior episodes at the start), the global
/// state and the 30 concatenated actions of every step of the successful ones. Returns them
/// (none when no episode is asked for or none succeeded), the env steps played and the
/// successful episodes. Deterministic in the run's seed (resume plays them again).
fn single_agent_demos(
    cfg: &TrainConfig,
    setup: &Setup,
    approach: &dyn Network,
    spec: &vt_marl::EnvSpec,
) -> Result<(Option<vt_marl::Demonstrations>, u64, usize)> {
    let g = &cfg.grasp_training;
    if g.demo_episodes == 0 {
        return Ok((None, 0, 0));
    }
    let mut env = grasp_env(cfg, setup, Box::new(NetActor(approach.box_clone())))?;
    let explore = &g.exploration;
    let std = explore.std(0, g.env_steps) * explore.prior.noise_scale;
    let mut demos = vt_marl::Demonstrations::new(spec.obs_dim, spec.action_space.dim());
    let mut log = EpisodeLog::default();
    let (mut steps, mut ok) = (0u64, 0usize);
    let agents = vt_marl::ParallelEnv::spec(&env).agents.len();
    let mut action = Vec::with_capacity(spec.action_space.dim());
    for k in 0..g.demo_episodes as u64 {
        // Episode indices from 2⁴⁰ on: never a training episode's.
        let seed = train_seed(cfg.seed, (1 << 40) + k);
        let prior = explore.prior.sample(seed);
        play_episode(&mut env, &mut [], seed, std, explore, Some(prior), &mut log)?;
        steps += log.len as u64;
        if log.outcome != Some(GraspOutcome::Success) {
            continue;
        }
        ok += 1;
        for t in 0..log.len {
            action.clear();
            for i in 0..agents {
                action.extend_from_slice(log.action(i, t).unwrap_or_default());
            }
            demos.push(log.state(t).unwrap_or_default(), &action)?;
        }
    }
    Ok(((!demos.is_empty()).then_some(demos), steps, ok))
}
