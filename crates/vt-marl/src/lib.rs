//! vt-marl: environment APIs, Agent/Learner traits, buffers and the learners (NPG, PPO,
//! DDPG/TD3, MADDPG/MATD3), validated on physics-free tasks (Gymnasium Pendulum-v1, MPE-style
//! cooperative navigation). Nothing here knows about physics: vt-tasks implements [`Env`] /
//! [`ParallelEnv`] for the hand and drives these learners.
//!
//! # Plugging in a multi-agent environment (what vt-tasks does for the 7-agent grasp phase)
//! 1. Implement [`ParallelEnv`]: a [`ParallelEnvSpec`] with one [`AgentSpec`] per agent (own
//!    `obs_dim` and action box), `state_dim` for the centralised critics, `reset(seed, obs)`,
//!    `step(actions, obs, rewards) -> ParallelStep { terminated, truncated }` and `state(out)`.
//!    Test it with [`check_parallel_env`].
//! 2. Build the learner: [`Maddpg::new`] (vt-nets MLP actors/critics from [`MaddpgConfig`]) or
//!    [`Maddpg::with_networks`] with any `Box<dyn vt_nets::Network>` per agent — e.g. vt-nets'
//!    fusion actor for a finger, an MLP actor for the arm. MATD3: `twin_critics`, `target_noise`,
//!    `policy_delay`.
//! 3. Train with [`train_off_policy`] (episode seeds from [`episode_seed`], so a run resumed from a
//!    checkpoint saved at an episode boundary continues bit for bit), evaluate with
//!    [`evaluate_parallel`], checkpoint with [`Learner::save`] / [`Learner::load`].
//!
//! Single-agent tasks (the approach phase, SAPG/SAPPO baselines) implement [`Env`] and use
//! [`Npg`] / [`Ppo`] (vt-nets' `GaussianPolicy`) with a [`VecEnv`] (`collect` then `update`),
//! evaluated with [`evaluate`]. Both learn from [`Demonstrations`] by DAPG
//! (`set_demonstrations`, `behaviour_clone`; [`DapgConfig`]).
//!
//! # Networks
//! There is one network stack: vt-nets. Learners hold `vt_nets::Network`s, step them with
//! `vt_nets::Adam`, and train through the tape-free `forward_train` / `backward` path (one
//! forward and one backward per step); checkpoints store θ and the Adam moments bitwise.
//!
//! # Conventions
//! `terminated` = the MDP ended (no bootstrap), `truncated` = time limit (bootstrap from the value
//! of the final observation, which `step` writes before the caller resets). Actions handed to envs
//! are inside each agent's box; learners work in normalised `[-1, 1]` units internally. Every
//! random thing is seeded; the same seed gives bitwise the same run.

// Numeric kernels index several arrays in lockstep; `!(x > 0.0)` is deliberate (rejects NaN).
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod agent;
mod buffer;
mod check;
mod checkpoint;
mod demos;
mod env;
mod error;
mod maddpg;
mod noise;
mod normalize;
mod npg;
mod pendulum;
mod ppo;
mod runner;
mod spread;
mod validation;
mod vec_env;

pub use agent::{
    check_agent, check_learner_checkpoint, check_multi_agent, Agent, Learner, Mode, MultiAgent,
    NullLearner, RandomAgent, UpdateStats,
};
pub use buffer::{gae, ReplayBuffer, RolloutBuffer};
pub use check::{check_env, check_parallel_env, CheckReport};
pub use checkpoint::Checkpoint;
pub use demos::{behaviour_clone, DapgConfig, Demonstrations};
pub use env::{
    action_buffers, obs_buffers, validate_action, AgentSpec, BoxSpace, DummyEnv, DummyParallelEnv,
    Env, EnvSpec, ParallelEnv, ParallelEnvSpec, ParallelStep, SingleAgent, Step, TeamEnv,
};
pub use error::{MarlError, Result};
pub use maddpg::{CriticInput, Ddpg, Maddpg, MaddpgConfig, Transition};
pub use noise::{Noise, NoiseConfig, NoiseKind};
pub use normalize::RunningMeanStd;
pub use npg::{cg_solve, Npg, NpgConfig};
pub use pendulum::{angle_normalize, Pendulum, PendulumConfig};
pub use ppo::{Ppo, PpoConfig};
pub use runner::{
    episode_seed, eval_seed, evaluate, evaluate_parallel, train_off_policy, train_off_policy_vec,
    CurvePoint, EvalResult, OffPolicyRun,
};
pub use spread::{Spread, SpreadConfig};
pub use validation::{
    default_budget, learn_check, off_policy_preset, print_learning_curve, Algo, LearnCheckReport,
    Task, SPREAD_BUDGET,
};
pub use vec_env::VecEnv;
