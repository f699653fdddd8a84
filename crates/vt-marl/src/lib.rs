//! vt-marl: environment APIs, Agent/Learner traits, buffers and the learners (NPG, PPO,
//! DDPG/TD3, MADDPG/MATD3), validated on physics-free tasks. See ARCHITECTURE.md, "Learning".
//!
//! Nothing here knows about physics: vt-tasks implements [`ParallelEnv`]/[`Env`] for the hand and
//! drives these learners through the runners.

// Numeric kernels index several arrays in lockstep; `!(x > 0.0)` is deliberate (rejects NaN).
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

mod agent;
mod buffer;
mod check;
mod checkpoint;
mod env;
mod error;
mod gaussian;
mod maddpg;
mod nets_adapter;
mod nn;
mod noise;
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
pub use checkpoint::{write_atomic, Checkpoint};
pub use env::{
    action_buffers, obs_buffers, AgentSpec, BoxSpace, DummyEnv, DummyParallelEnv, Env, EnvSpec,
    ParallelEnv, ParallelEnvSpec, ParallelStep, SingleAgent, Step,
};
pub use error::{MarlError, Result};
pub use gaussian::{GaussianPolicy, RunningMeanStd};
pub use maddpg::{CriticInput, Ddpg, Maddpg, MaddpgConfig, Transition};
pub use nets_adapter::NetsNet;
pub use nn::{
    adam_step, check_diff_net, clip_grad_norm, grad_norm, soft_update, Activation, Adam,
    AdamConfig, DiffNet, Init, Mlp, MlpConfig,
};
pub use noise::{Noise, NoiseConfig, NoiseKind};
pub use npg::{cg_solve, Npg, NpgConfig};
pub use pendulum::{angle_normalize, Pendulum, PendulumConfig};
pub use ppo::{Ppo, PpoConfig};
pub use runner::{
    episode_seed, eval_seed, evaluate, evaluate_parallel, train_off_policy, CurvePoint, EvalResult,
    OffPolicyRun,
};
pub use spread::{Spread, SpreadConfig};
pub use validation::{
    default_budget, learn_check, off_policy_preset, Algo, LearnCheckReport, Task, SPREAD_BUDGET,
};
pub use vec_env::VecEnv;
