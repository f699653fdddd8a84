//! The validation runs behind `vt-magic learn-check` and the examples: one function that trains a
//! named algorithm on a named physics-free task with the documented preset and reports the final
//! evaluation (mean return over 10 evaluation episodes, seeds [`crate::eval_seed`]).

use serde::{Deserialize, Serialize};

use crate::agent::UpdateStats;
use crate::env::SingleAgent;
use crate::error::{MarlError, Result};
use crate::maddpg::{CriticInput, Maddpg, MaddpgConfig};
use crate::pendulum::PendulumConfig;
use crate::runner::{evaluate_parallel, train_off_policy, CurvePoint, OffPolicyRun};
use crate::spread::SpreadConfig;

/// Algorithms `learn-check` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    /// DDPG (CleanRL preset); on a multi-agent task: independent DDPG (local critics).
    Ddpg,
    /// TD3 (CleanRL preset); on a multi-agent task: independent TD3.
    Td3,
    /// MADDPG (centralised critics).
    Maddpg,
    /// MATD3 (centralised twin critics, smoothing, delayed actor).
    Matd3,
    /// PPO (CleanRL continuous).
    Ppo,
    /// NPG (mjrl).
    Npg,
}

impl Algo {
    /// Lower-case name.
    pub fn name(&self) -> &'static str {
        match self {
            Algo::Ddpg => "ddpg",
            Algo::Td3 => "td3",
            Algo::Maddpg => "maddpg",
            Algo::Matd3 => "matd3",
            Algo::Ppo => "ppo",
            Algo::Npg => "npg",
        }
    }
    /// Parses a lower-case name.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "ddpg" => Algo::Ddpg,
            "td3" => Algo::Td3,
            "maddpg" => Algo::Maddpg,
            "matd3" => Algo::Matd3,
            "ppo" => Algo::Ppo,
            "npg" => Algo::Npg,
            _ => return None,
        })
    }
}

/// Validation tasks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Task {
    /// Gymnasium Pendulum-v1.
    Pendulum,
    /// Three-agent cooperative navigation.
    Spread,
}

impl Task {
    /// Lower-case name.
    pub fn name(&self) -> &'static str {
        match self {
            Task::Pendulum => "Pendulum-v1",
            Task::Spread => "Spread-v0",
        }
    }
    /// Parses `pendulum` or `spread`.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "pendulum" | "Pendulum-v1" => Task::Pendulum,
            "spread" | "Spread-v0" => Task::Spread,
            _ => return None,
        })
    }
}

/// What a validation run reports (the `learn-check --json` object).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnCheckReport {
    /// Algorithm name.
    pub algo: String,
    /// Environment id.
    pub env: String,
    /// Mean return over the final 10 evaluation episodes.
    pub final_mean_return: f64,
    /// Env steps consumed.
    pub env_steps: u64,
    /// Wall-clock seconds of the whole run (training and evaluations).
    pub wall_s: f64,
    /// Mean return over 100 evaluation episodes (seeds `eval_seed(0..100)`, a superset of the
    /// final 10): a lower-variance figure for comparisons, logged but not part of the JSON.
    #[serde(skip)]
    pub mean_return_100: f64,
}

/// Default env-step budget of each (algo, task) pair: the budgets of the targets in issue 5.
pub fn default_budget(algo: Algo, task: Task) -> u64 {
    match (algo, task) {
        (Algo::Ppo, _) => 200_000,
        (Algo::Npg, _) => 500_000,
        (_, Task::Pendulum) => 20_000,
        (_, Task::Spread) => SPREAD_BUDGET,
    }
}

/// Env-step budget on spread, shared by MADDPG and independent DDPG (8 000 episodes).
pub const SPREAD_BUDGET: u64 = 200_000;

/// The off-policy preset used for `algo` on `task`.
///
/// Pendulum: CleanRL's DDPG/TD3 defaults ([`MaddpgConfig::ddpg`], [`MaddpgConfig::td3`]); MADDPG
/// and MATD3 with one agent use the same settings with a centralised critic (state = observation).
/// Spread: openai/maddpg's defaults ([`MaddpgConfig::default`]) except updates every 25 steps (once
/// per episode) instead of 100 so that the 200k-step budget gets 8 000 updates; DDPG/TD3 are the same
/// with local critics (independent learners).
pub fn off_policy_preset(algo: Algo, task: Task, seed: u64) -> Result<MaddpgConfig> {
    let mut c = match task {
        Task::Pendulum => match algo {
            Algo::Ddpg | Algo::Maddpg => MaddpgConfig::ddpg(),
            Algo::Td3 | Algo::Matd3 => MaddpgConfig::td3(),
            _ => {
                return Err(MarlError::UnsupportedTask {
                    algo: algo.name(),
                    task: task.name(),
                    reason: "not an off-policy algorithm",
                })
            }
        },
        Task::Spread => {
            let base = MaddpgConfig {
                update_every: 25,
                ..MaddpgConfig::default()
            };
            match algo {
                Algo::Ddpg | Algo::Maddpg => base,
                Algo::Td3 | Algo::Matd3 => MaddpgConfig {
                    twin_critics: true,
                    target_noise: 0.2,
                    policy_delay: 2,
                    ..base
                },
                _ => {
                    return Err(MarlError::UnsupportedTask {
                        algo: algo.name(),
                        task: task.name(),
                        reason: "not an off-policy algorithm",
                    })
                }
            }
        }
    };
    c.critic = match algo {
        Algo::Ddpg | Algo::Td3 => CriticInput::Local,
        _ => CriticInput::Centralised,
    };
    c.seed = seed;
    Ok(c)
}

/// Trains `algo` on `task` for `budget` env steps (default [`default_budget`]) and evaluates.
/// `eval_every` > 0 adds learning-curve points, passed to `on_point`.
pub fn learn_check(
    algo: Algo,
    task: Task,
    seed: u64,
    budget: Option<u64>,
    eval_every: u64,
    on_point: &mut dyn FnMut(&CurvePoint, Option<&UpdateStats>),
) -> Result<LearnCheckReport> {
    let t0 = std::time::Instant::now();
    let budget = budget.unwrap_or_else(|| default_budget(algo, task));
    let run = OffPolicyRun {
        total_env_steps: budget,
        seed,
        eval_every,
        eval_episodes: 10,
    };
    let (final_mean_return, mean_return_100, env_steps) = match (algo, task) {
        (Algo::Ppo, Task::Pendulum) => {
            crate::ppo::pendulum_run(seed, budget, eval_every, on_point)?
        }
        (Algo::Npg, Task::Pendulum) => {
            crate::npg::pendulum_run(seed, budget, eval_every, on_point)?
        }
        (Algo::Ppo | Algo::Npg, Task::Spread) => {
            return Err(MarlError::UnsupportedTask {
                algo: algo.name(),
                task: task.name(),
                reason: "single-agent algorithm on a multi-agent task",
            })
        }
        (_, Task::Pendulum) => {
            let cfg = off_policy_preset(algo, task, seed)?;
            let mut env = SingleAgent::new(PendulumConfig::default().build()?);
            let mut eval_env = SingleAgent::new(PendulumConfig::default().build()?);
            let mut l = Maddpg::new(cfg, crate::env::ParallelEnv::spec(&env))?;
            train_off_policy(&mut env, &mut eval_env, &mut l, &run, on_point)?;
            let e = evaluate_parallel(&mut eval_env, &mut l, 100)?;
            let ten = e.returns[..10].iter().sum::<f64>() / 10.0;
            (ten, e.mean_return, crate::agent::Learner::env_steps(&l))
        }
        (_, Task::Spread) => {
            let cfg = off_policy_preset(algo, task, seed)?;
            let mut env = SpreadConfig::default().build()?;
            let mut eval_env = SpreadConfig::default().build()?;
            let mut l = Maddpg::new(cfg, crate::env::ParallelEnv::spec(&env))?;
            train_off_policy(&mut env, &mut eval_env, &mut l, &run, on_point)?;
            let e = evaluate_parallel(&mut eval_env, &mut l, 100)?;
            let ten = e.returns[..10].iter().sum::<f64>() / 10.0;
            (ten, e.mean_return, crate::agent::Learner::env_steps(&l))
        }
    };
    Ok(LearnCheckReport {
        algo: algo.name().into(),
        env: task.name().into(),
        final_mean_return,
        env_steps,
        wall_s: t0.elapsed().as_secs_f64(),
        mean_return_100,
    })
}

/// Runs [`learn_check`] and prints its learning curve as CSV on stdout
/// (`env_steps,eval_return,train_return`, one row every `eval_every` env steps, then a `#` summary
/// line) — what the examples do.
pub fn print_learning_curve(
    algo: Algo,
    task: Task,
    seed: u64,
    budget: Option<u64>,
    eval_every: u64,
) -> Result<LearnCheckReport> {
    println!("algo,env_steps,eval_return,train_return");
    let r = learn_check(algo, task, seed, budget, eval_every, &mut |p, _| {
        println!(
            "{},{},{:.2},{:.2}",
            algo.name(),
            p.env_steps,
            p.eval_return,
            p.train_return
        );
    })?;
    println!(
        "# {} on {}: final mean return {:.2} (10 episodes), {:.2} (100 episodes), {} env steps, {:.1} s",
        r.algo, r.env, r.final_mean_return, r.mean_return_100, r.env_steps, r.wall_s
    );
    Ok(r)
}
