//! Neural networks for vt-magic on dfdx 0.13 (CPU): MLPs, the deterministic actor, the critic
//! Q(s, a), the value V(s), the diagonal Gaussian policy, and the paper's visuo-tactile fusion
//! actor (see [`FusionActorConfig`]). Nothing here knows about physics or a particular RL
//! algorithm.
//!
//! # Design
//! * Sizes are runtime values (configs come from TOML; the five finger agents have different
//!   observation sizes), so the networks are our own structs, not dfdx's const-generic modules.
//! * Every network implements the object-safe [`Network`] trait (`Box<dyn Network>` over f32),
//!   so a learner can mix fusion actors and MLP actors. Structs are generic over the element
//!   type ([`Float`]: f32, f64) for the f64 finite-difference checks.
//! * Parameters are one flat vector per network ([`Params`]): Adam ([`Adam`]), soft updates,
//!   NPG's flat θ and Fisher-vector products all work on it. Checkpoints are safetensors.
//! * A taped forward pass is one dfdx operation whose backward is hand-written (measured: dfdx's
//!   generic ops were ~20 ms for one attention block at batch 256; see `kernels.rs`). Outputs are
//!   ordinary dfdx tensors on an [`OwnedTape`](dfdx::tensor::OwnedTape): compose them with dfdx
//!   ops, call `backward()`, read each network's gradient with [`Params::grads`].
//!
//! # Use from a learner (MADDPG actor update)
//! ```
//! use dfdx::prelude::*;
//! use vt_nets::{batch_from_slice, taped, ActorConfig, AdamConfig, CriticConfig, Network};
//! let dev = Cpu::default();
//! let actor = ActorConfig { obs_dim: 4, act_dim: 2, ..Default::default() }.build::<f32>(1)?;
//! let critic = CriticConfig { obs_dim: 4, act_dim: 2, ..Default::default() }.build::<f32>(2)?;
//! let mut actor: Box<dyn Network> = Box::new(actor);
//! let mut adam = AdamConfig::default().build::<f32>(actor.num_params())?;
//! let obs = batch_from_slice(&dev, &[0.1f32; 3 * 4], 3, 4)?;
//! let a = actor.forward_taped(taped(&obs))?;             // (3, 2) on the tape
//! let q = critic.q_taped(taped(&obs), a)?;               // (3, 1)
//! let loss = q.mean().negate();                          // L(θ) = −E[Q(s, μ(s))]
//! let mut grads = loss.backward();
//! adam.step_from(actor.params_mut(), &mut grads)?;       // only the actor moves
//! # Ok::<(), vt_nets::NetError>(())
//! ```
//! Target networks: `target.soft_update_from(&*online, tau)`; acting: `net.act(&obs, &mut a)`.
//!
//! # The learners' training path (no tape)
//! [`Network::forward_train`] keeps the activations inside the network, and
//! [`Network::backward`]`(dy, Some(&mut grad), dx)` accumulates dθ into a buffer the caller owns
//! and writes dx: one forward and one backward per training step, no allocation after warm-up.
//! vt-marl trains every network this way; [`check_network`] checks it against the tape.
//!
//! # Heterogeneous agents
//! `Vec<Box<dyn Network>>` may hold a [`FusionActor`] per finger (each its own
//! [`FusionActorConfig::visual_dim`]) and an MLP actor ([`ActorConfig`]) for the arm and wrist.
//! A centralised critic's input is `[s_all | a_all]`; build it with [`concat_cols`] from constant
//! parts ([`taped`]) and the one agent's taped actions, or use [`Critic::q_taped`].
//!
//! # Natural gradient
//! [`Params::as_slice`] / [`Params::set`] give θ flat; `params().grads(&mut grads)` the flat
//! gradient; [`Network::jvp`] an exact forward-mode Jacobian-vector product (MLP-based
//! networks); [`GaussianPolicy::fisher_vector_product`] the exact Fisher-vector product
//! `Jᵀ Σ⁻¹ J v ⊕ 2 v_logσ`; [`GaussianPolicy::mean_kl`] the KL for line searches.
//!
//! # Conformance
//! [`check_network`] runs any [`Network`] through the trait's contract (forward paths agree,
//! finite-difference gradients on every parameter tensor, shape errors, bit-exact checkpoint
//! round trip, soft update, clone independence); [`LinearNet`] is the dummy implementation.

mod adam;
mod conformance;
mod critic;
mod error;
mod float;
mod fusion;
mod gaussian;
mod kernels;
mod mlp;
mod network;
mod params;
mod tape;

/// The dfdx version the networks are built on (use it to name tensors, tapes and ops).
pub use dfdx;

pub use adam::{clip_grad_norm, grad_norm, Adam, AdamConfig};
pub use conformance::{check_network, LinearNet};
pub use critic::{Critic, CriticConfig};
pub use error::{NetError, Result};
pub use float::Float;
pub use fusion::{matched_mlp_config, FusionActor, FusionActorConfig, TactileGate};
pub use gaussian::{GaussianPolicy, GaussianPolicyConfig};
pub use kernels::{machine_gemm_gflop_per_s, Activation};
pub use mlp::{ActorConfig, Flops, Mlp, MlpConfig, ValueConfig, WeightInit};
pub use network::{check_len, Network};
pub use params::{serialize_safetensors, tensor_checksum, write_atomic, ParamSpec, Params};
pub use tape::{
    batch_from_slice, concat_cols, taped, weighted_sum, Batch, Grads, Taped, TapedBatch,
};
