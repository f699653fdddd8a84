//! The centralised critic Q(s, a).

use crate::error::{shape_err, Result};
use crate::float::Float;
use crate::kernels::Activation;
use crate::mlp::{mlp_taped, Mlp, MlpArch, MlpConfig};
use crate::network::{check_len, Network};
use crate::params::Params;
use crate::tape::{concat_cols, TapedBatch};
use dfdx::prelude::HasShape;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Configuration of a [`Critic`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CriticConfig {
    /// Width of the state part s (default: 168 — the grasp phase's seven agents' observations
    /// concatenated, see [`CriticConfig::GRASP_OBS_DIM`]).
    pub obs_dim: usize,
    /// Width of the action part a (default: 30 = all seven agents' actions, 6+2+5+4+4+4+5).
    pub act_dim: usize,
    /// Hidden widths (default: `[256, 256]`, the TD3 reference critic, Fujimoto et al. 2018;
    /// openai/maddpg uses 64, too small for ~200 inputs).
    pub hidden: Vec<usize>,
    /// Hidden activation (default: `relu`, TD3/openai-maddpg).
    pub activation: Activation,
    /// Final-layer init bound U(±b) (default: 3e-3, as DDPG's final layers, Lillicrap et al. 2016).
    pub output_init_bound: Option<f64>,
}

impl CriticConfig {
    /// The default width of the grasp phase's centralised state. Counting the paper's
    /// observations with the fusion actor's default tokenisation: fingers' visual parts (own +
    /// adjacent joints + 3-D and scalar fingertip distance) thumb 13, index 17, middle 16, ring
    /// 17, little 13 = 76, their tactile parts 5 × 4 = 20, arm 6 + 4, wrist 2 + 4: 112. The
    /// default takes 168 (within the 150–200 the design estimates once object and reference
    /// terms are added), so the benchmark is not optimistic; the grasp task sets the real value.
    pub const GRASP_OBS_DIM: usize = 168;
}

impl Default for CriticConfig {
    fn default() -> Self {
        CriticConfig {
            obs_dim: Self::GRASP_OBS_DIM,
            act_dim: 30,
            hidden: vec![256, 256],
            activation: Activation::Relu,
            output_init_bound: Some(3e-3),
        }
    }
}

impl CriticConfig {
    /// The equivalent MLP config (input `obs_dim + act_dim`, output 1).
    pub fn mlp(&self) -> MlpConfig {
        MlpConfig {
            in_dim: self.obs_dim + self.act_dim,
            out_dim: 1,
            hidden: self.hidden.clone(),
            activation: self.activation,
            output_activation: Activation::Identity,
            output_init_bound: self.output_init_bound,
            init: crate::mlp::WeightInit::Torch,
        }
    }
    /// Validates and builds (seeded).
    pub fn build<E: Float>(&self, seed: u64) -> Result<Critic<E>> {
        if self.obs_dim == 0 {
            return Err(crate::error::config_err("obs_dim", "must be > 0"));
        }
        let mut mlp = self.mlp().build::<E>(seed)?;
        mlp.kind = "critic";
        Ok(Critic {
            arch: mlp.arch_arc(),
            mlp,
            obs_dim: self.obs_dim,
            act_dim: self.act_dim,
        })
    }
}

/// Action-value function Q(s, a): an MLP over the concatenation `[s | a]` → (B, 1)
/// (DDPG/MADDPG critic; the paper's critics see all agents' states and actions).
/// PyTorch equivalent: `mlp(torch.cat([s, a], dim=1))`.
///
/// As a [`Network`] its input is the concatenated `[s | a]`; [`Critic::q_taped`] takes the two
/// parts separately (the action part typically taped from an actor).
#[derive(Clone, Debug)]
pub struct Critic<E: Float = f32> {
    mlp: Mlp<E>,
    arch: Arc<MlpArch>,
    obs_dim: usize,
    act_dim: usize,
}

impl<E: Float> Critic<E> {
    /// State width.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    /// Action width.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }
    /// Q(s, a) with both parts on the tape (`taped(&s)` for a constant state).
    pub fn q_taped(&self, obs: TapedBatch<E>, act: TapedBatch<E>) -> Result<TapedBatch<E>> {
        let (bo, o) = *obs.shape();
        let (ba, a) = *act.shape();
        if o != self.obs_dim || ba != bo {
            return Err(shape_err(
                "Critic::q_taped obs",
                &[ba, self.obs_dim],
                &[bo, o],
            ));
        }
        if a != self.act_dim {
            return Err(shape_err(
                "Critic::q_taped act",
                &[bo, self.act_dim],
                &[ba, a],
            ));
        }
        let x = concat_cols(vec![obs, act])?;
        mlp_taped(&self.arch, self.mlp.params(), x, "Critic::q_taped")
    }
    /// Tape-free Q for row-major `obs (B × obs_dim)` and `act (B × act_dim)` into `out (B)`.
    pub fn q_into(&self, obs: &[E], act: &[E], batch: usize, out: &mut [E]) -> Result<()> {
        check_len("Critic::q obs", obs.len(), batch, self.obs_dim)?;
        check_len("Critic::q act", act.len(), batch, self.act_dim)?;
        let w = self.obs_dim + self.act_dim;
        let mut x = vec![E::zero(); batch * w];
        for r in 0..batch {
            x[r * w..r * w + self.obs_dim]
                .copy_from_slice(&obs[r * self.obs_dim..(r + 1) * self.obs_dim]);
            x[r * w + self.obs_dim..(r + 1) * w]
                .copy_from_slice(&act[r * self.act_dim..(r + 1) * self.act_dim]);
        }
        self.mlp.forward_into(&x, batch, out)
    }
}

impl<E: Float> Network<E> for Critic<E> {
    fn kind(&self) -> &'static str {
        "critic"
    }
    fn flops_per_sample(&self) -> Option<crate::Flops> {
        self.mlp.flops_per_sample()
    }
    fn in_dim(&self) -> usize {
        self.obs_dim + self.act_dim
    }
    fn out_dim(&self) -> usize {
        1
    }
    fn params(&self) -> &Params<E> {
        self.mlp.params()
    }
    fn params_mut(&mut self) -> &mut Params<E> {
        self.mlp.params_mut()
    }
    fn forward_taped(&self, x: TapedBatch<E>) -> Result<TapedBatch<E>> {
        mlp_taped(
            &self.arch,
            self.mlp.params(),
            x,
            "Critic::forward_taped input",
        )
    }
    fn forward_into(&self, x: &[E], batch: usize, out: &mut [E]) -> Result<()> {
        self.mlp.forward_into(x, batch, out)
    }
    fn box_clone(&self) -> Box<dyn Network<E>> {
        Box::new(self.clone())
    }
    fn forward_train(&mut self, x: &[E], batch: usize, out: &mut [E]) -> Result<()> {
        self.mlp.forward_train(x, batch, out)
    }
    fn backward(&mut self, dy: &[E], grad: Option<&mut [E]>, dx: Option<&mut [E]>) -> Result<()> {
        self.mlp.backward(dy, grad, dx)
    }
    fn backward_input_cols(
        &mut self,
        dy: &[E],
        cols: std::ops::Range<usize>,
        dx: &mut [E],
    ) -> Result<()> {
        self.mlp.backward_input_cols(dy, cols, dx)
    }
    fn jvp(
        &self,
        x: &[E],
        batch: usize,
        dir: &[E],
        out: &mut [E],
        tangent: &mut [E],
    ) -> Result<()> {
        self.mlp.jvp(x, batch, dir, out, tangent)
    }
}
