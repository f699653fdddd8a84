//! The object-safe network interface the learners program against.

use crate::error::{NetError, Result};
use crate::float::Float;
use crate::params::Params;
use crate::tape::{Batch, TapedBatch};
use dfdx::prelude::TensorFromVec;
use dfdx::tensor::Cpu;
use std::path::Path;

/// A differentiable batch network `(B, in_dim) → (B, out_dim)` with flat parameters.
///
/// Object safe (`Box<dyn Network>` = `Box<dyn Network<f32>>`), so one learner can hold a fusion
/// actor for each finger and an MLP actor for the arm and wrist side by side.
///
/// * [`Network::forward_taped`] records on dfdx's tape: feed it a taped batch, and a critic can be
///   applied to its output so `loss.backward()` reaches this network; read this network's
///   gradient with `net.params().grads(&mut grads)` (flat, laid out like θ).
/// * [`Network::forward_train`] + [`Network::backward`] are the tape-free training path the
///   learners use: flat `dy` in, flat `dθ` (accumulated into the caller's buffer) and `dx` out.
/// * [`Network::forward_into`] is tape-free inference on row-major slices (target networks,
///   batched evaluation); [`Network::act`] is the single-observation path for acting
///   (no tensor, no allocation after warm-up).
/// * Parameters: [`Network::params`] / [`Network::params_mut`] give θ as one flat vector with a
///   named layout; [`crate::Adam`] steps it; [`Network::soft_update_from`], [`Network::save`],
///   [`Network::load`] and [`Network::num_params`] are provided.
///
/// Shape misuse is a typed [`NetError::Shape`], never a silent broadcast.
pub trait Network<E: Float = f32>: Send + Sync + std::fmt::Debug {
    /// A short kind name, stored in checkpoints (`"mlp"`, `"critic"`, `"fusion_actor"`...).
    fn kind(&self) -> &'static str;
    /// Input width.
    fn in_dim(&self) -> usize;
    /// Output width.
    fn out_dim(&self) -> usize;
    /// The parameters.
    fn params(&self) -> &Params<E>;
    /// The parameters, mutably (optimiser steps, soft updates, loads).
    fn params_mut(&mut self) -> &mut Params<E>;
    /// Forward pass recorded on the tape: `(B, in_dim) → (B, out_dim)`.
    fn forward_taped(&self, x: TapedBatch<E>) -> Result<TapedBatch<E>>;
    /// Tape-free forward on a row-major batch: `x.len() == batch·in_dim`,
    /// `out.len() == batch·out_dim`.
    fn forward_into(&self, x: &[E], batch: usize, out: &mut [E]) -> Result<()>;
    /// Clones into a box (fresh gradient key: see [`Params`]).
    fn box_clone(&self) -> Box<dyn Network<E>>;

    /// Training forward on a row-major batch: like [`Network::forward_into`], and keeps the
    /// activations [`Network::backward`] needs inside the network (replacing what the previous
    /// call kept). With `backward` this is the learners' training path: one forward and one
    /// backward per step, no tape, no allocation after warm-up.
    fn forward_train(&mut self, x: &[E], batch: usize, out: &mut [E]) -> Result<()>;
    /// Vector–Jacobian product of the last [`Network::forward_train`], at the current θ (call
    /// it before changing θ): `grad += (∂y/∂θ)ᵀ·dy` if `grad` is given (laid out like θ,
    /// accumulated, so several backward passes can add up), and `dx = (∂y/∂x)ᵀ·dy`
    /// (overwritten) if `dx` is given. `dy` is `(batch, out_dim)` of that forward pass.
    /// Passing no `grad` skips the parameter-gradient products (e.g. a critic that only
    /// back-propagates to an actor's action). [`NetError::NoForward`] before any forward.
    fn backward(&mut self, dy: &[E], grad: Option<&mut [E]>, dx: Option<&mut [E]>) -> Result<()>;

    /// The input gradient's columns `cols` only, of the last [`Network::forward_train`]:
    /// `dx = ((∂y/∂x)ᵀ·dy)[:, cols]`, `(batch, cols.len())`, overwritten; no parameter
    /// gradient. Why: a centralised critic's input is the state and every agent's action, and
    /// an actor's update needs dQ/da of its own few action columns only — the whole input
    /// gradient of the grasp critic's first layer (256 × 198 products per sample, for 4–6
    /// columns used) was ~4 % of a MADDPG update round's arithmetic. The MLP-based networks
    /// compute only those columns; the default runs [`Network::backward`] into a temporary
    /// (one allocation) and copies them.
    fn backward_input_cols(
        &mut self,
        dy: &[E],
        cols: std::ops::Range<usize>,
        dx: &mut [E],
    ) -> Result<()> {
        let (i, o) = (self.in_dim(), self.out_dim());
        check_cols(self.kind(), &cols, i)?;
        let rows = dy.len().checked_div(o).unwrap_or(0);
        check_len("backward_input_cols dx", dx.len(), rows, cols.len())?;
        let mut full = vec![E::zero(); rows * i];
        self.backward(dy, None, Some(&mut full))?;
        let n = cols.len();
        for r in 0..rows {
            dx[r * n..(r + 1) * n].copy_from_slice(&full[r * i + cols.start..r * i + cols.end]);
        }
        Ok(())
    }

    /// Forward-mode Jacobian-vector product with respect to the parameters: for a direction
    /// `dir` in θ-space (`dir.len() == num_params`), writes `out = f(x)` and
    /// `tangent = (∂f(x)/∂θ)·dir`, both `(batch, out_dim)`. Exact (not finite differences).
    /// Provided by the MLP-based networks; others return [`NetError::Unsupported`].
    fn jvp(
        &self,
        x: &[E],
        batch: usize,
        dir: &[E],
        out: &mut [E],
        tangent: &mut [E],
    ) -> Result<()> {
        let _ = (x, batch, dir, out, tangent);
        Err(NetError::Unsupported {
            op: "jvp",
            network: self.kind(),
        })
    }

    /// Floating-point operations per sample, counted analytically from the architecture
    /// ([`crate::Flops`]), or `None` for a network that does not count them. Learners add these
    /// up into the arithmetic of an update, so a benchmark can say how close to the machine's
    /// floating-point rate a training loop runs.
    fn flops_per_sample(&self) -> Option<crate::Flops> {
        None
    }

    /// Single-observation forward (acting): `obs.len() == in_dim`, `out.len() == out_dim`.
    fn act(&self, obs: &[E], out: &mut [E]) -> Result<()> {
        self.forward_into(obs, 1, out)
    }
    /// Tape-free forward on a dfdx batch.
    fn forward(&self, x: &Batch<E>) -> Result<Batch<E>> {
        let (b, i) = *dfdx::prelude::HasShape::shape(x);
        if i != self.in_dim() {
            return Err(crate::error::shape_err(
                "Network::forward input",
                &[b, self.in_dim()],
                &[b, i],
            ));
        }
        let mut out = vec![E::zero(); b * self.out_dim()];
        self.forward_into(&x.as_vec(), b, &mut out)?;
        Ok(Cpu::default().tensor_from_vec(out, (b, self.out_dim())))
    }
    /// Number of scalar parameters.
    fn num_params(&self) -> usize {
        self.params().len()
    }
    /// θ_T ← (1−τ)θ_T + τθ with `self` the target and `online` the trained network.
    fn soft_update_from(&mut self, online: &dyn Network<E>, tau: f64) -> Result<()> {
        if online.kind() != self.kind() {
            return Err(NetError::LayoutMismatch {
                reason: format!(
                    "soft update of a `{}` from a `{}`",
                    self.kind(),
                    online.kind()
                ),
            });
        }
        self.params_mut().soft_update_from(online.params(), tau)
    }
    /// Saves θ as safetensors, atomically.
    fn save(&self, path: &Path) -> Result<()> {
        self.params().save(path, self.kind())
    }
    /// Loads θ from a file written by [`Network::save`] for a network of the same kind and
    /// layout; typed error (naming the file and tensor) otherwise.
    fn load(&mut self, path: &Path) -> Result<()> {
        let kind = self.kind();
        self.params_mut().load(path, kind)
    }
}

impl<E: Float> Clone for Box<dyn Network<E>> {
    fn clone(&self) -> Self {
        self.box_clone()
    }
}

/// The length check of every caller-supplied slice in vt-nets, vt-marl and vt-tasks: `got`
/// values for a `rows × cols` tensor (a plain vector is `rows = 1`), or a
/// [`NetError::Shape`](crate::NetError::Shape) naming `what` with both shapes.
pub fn check_len(what: &str, got: usize, rows: usize, cols: usize) -> Result<()> {
    if got != rows * cols {
        let expected: &[usize] = if rows == 1 { &[cols] } else { &[rows, cols] };
        return Err(crate::error::shape_err(what, expected, &[got]));
    }
    Ok(())
}

/// Checks that a backward pass has a matching training forward: `cached` is non-zero once a
/// forward ran, `rows` its batch, and `dy_len` must be `rows · out_dim`.
/// `cols` is a range of input columns of a network with `in_dim` inputs.
pub(crate) fn check_cols(
    network: &'static str,
    cols: &std::ops::Range<usize>,
    in_dim: usize,
) -> Result<()> {
    if cols.start > cols.end || cols.end > in_dim {
        return Err(crate::error::shape_err(
            &format!("{network} backward_input_cols: columns [start, end) within [0, in_dim]"),
            &[0, in_dim],
            &[cols.start, cols.end],
        ));
    }
    Ok(())
}

pub(crate) fn check_backward(
    network: &'static str,
    cached: usize,
    rows: usize,
    out_dim: usize,
    dy_len: usize,
) -> Result<()> {
    if cached == 0 {
        return Err(NetError::NoForward {
            network,
            reason: "no forward_train yet".into(),
        });
    }
    if dy_len != rows * out_dim {
        return Err(NetError::NoForward {
            network,
            reason: format!(
                "dy has {dy_len} values, the last forward_train had {rows} rows × {out_dim}"
            ),
        });
    }
    Ok(())
}
