//! vt-marl: environment APIs, Agent/Learner traits, buffers and the learners (NPG, PPO,
//! DDPG/TD3, MADDPG/MATD3), validated on physics-free tasks. See ARCHITECTURE.md, "Learning".
//!
//! Nothing here knows about physics: vt-tasks implements [`ParallelEnv`]/[`Env`] for the hand and
//! drives these learners through the runners.

mod agent;
mod buffer;
mod check;
mod checkpoint;
mod env;
mod error;
mod nn;
mod noise;
mod pendulum;
mod spread;
mod vec_env;

pub use agent::{
    check_agent, Agent, Learner, Mode, MultiAgent, NullLearner, RandomAgent, UpdateStats,
};
pub use buffer::{gae, ReplayBuffer, RolloutBuffer};
pub use check::{check_env, check_parallel_env, CheckReport};
pub use checkpoint::{write_atomic, Checkpoint};
pub use env::{
    action_buffers, obs_buffers, AgentSpec, BoxSpace, DummyEnv, DummyParallelEnv, Env, EnvSpec,
    ParallelEnv, ParallelEnvSpec, ParallelStep, SingleAgent, Step,
};
pub use error::{MarlError, Result};
pub use nn::{
    adam_step, clip_grad_norm, grad_norm, soft_update, Activation, Adam, AdamConfig, DiffNet, Init,
    Mlp, MlpConfig,
};
pub use noise::{Noise, NoiseConfig, NoiseKind};
pub use pendulum::{angle_normalize, Pendulum, PendulumConfig};
pub use spread::{Spread, SpreadConfig};
pub use vec_env::VecEnv;
