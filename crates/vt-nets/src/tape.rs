//! Glue between the plain-Rust kernels and dfdx's tape, plus batch helpers.
//!
//! A network's taped forward pass is ONE dfdx operation: it reads its taped inputs, runs the
//! kernels, and records a backward closure on the merged tape. That closure reads dL/dy from
//! dfdx's `Gradients`, and accumulates dL/dx into each input's gradient and dL/dθ into the
//! network's gradient-key entry. So outputs compose with any dfdx op (a critic applied to an
//! actor's output, losses, sums) and `loss.backward()` reaches every network involved.

use crate::error::{shape_err, Result};
use crate::float::Float;
use dfdx::prelude::{HasShape, Merge, PutTape, ReshapeTo, SplitTape, TensorFromVec};
use dfdx::shapes::Shape;
use dfdx::tensor::{Cpu, Gradients, NoneTape, OwnedTape, Tape, Tensor};

/// A `(rows, cols)` runtime-shaped dfdx tensor on the CPU (row = sample).
pub type Batch<E = f32, T = NoneTape> = Tensor<(usize, usize), E, Cpu, T>;
/// The tape type the networks record on.
pub type Taped<E = f32> = OwnedTape<E, Cpu>;
/// A batch carrying a gradient tape.
pub type TapedBatch<E = f32> = Batch<E, Taped<E>>;
/// dfdx's gradient container for our tapes.
pub type Grads<E = f32> = Gradients<E, Cpu>;

/// Makes a `(rows, cols)` batch from row-major data (typed error on a size mismatch).
pub fn batch_from_slice<E: Float>(
    dev: &Cpu,
    data: &[E],
    rows: usize,
    cols: usize,
) -> Result<Batch<E>> {
    if data.len() != rows * cols {
        return Err(shape_err("batch_from_slice", &[rows, cols], &[data.len()]));
    }
    Ok(dev.tensor_from_vec(data.to_vec(), (rows, cols)))
}

/// Starts a fresh tape on a constant batch (an input that needs no gradient, or a leaf whose
/// gradient you want: dfdx records it under the batch's id).
pub fn taped<E: Float>(x: &Batch<E>) -> TapedBatch<E> {
    x.retaped::<Taped<E>>()
}

/// Concatenates batches with the same row count along the columns; each part may carry a
/// tape (merged). Used to build a centralised critic's input `[s_all | a_all]` where only one
/// agent's actions are taped. PyTorch equivalent: `torch.cat(parts, dim=1)`.
pub fn concat_cols<E: Float>(parts: Vec<TapedBatch<E>>) -> Result<TapedBatch<E>> {
    if parts.is_empty() {
        return Err(shape_err("concat_cols: no parts", &[1], &[0]));
    }
    let rows = parts[0].shape().0;
    let widths: Vec<usize> = parts.iter().map(|p| p.shape().1).collect();
    for p in &parts {
        if p.shape().0 != rows {
            return Err(shape_err("concat_cols rows", &[rows], &[p.shape().0]));
        }
    }
    let total: usize = widths.iter().sum();
    let (datas, recorder) = Recorder::start(parts);
    let mut out = vec![E::zero(); rows * total];
    let mut c0 = 0;
    for (d, &w) in datas.iter().zip(&widths) {
        for r in 0..rows {
            out[r * total + c0..r * total + c0 + w].copy_from_slice(&d[r * w..(r + 1) * w]);
        }
        c0 += w;
    }
    recorder.finish(out, (rows, total), None, move |dy, dxs, _| {
        let mut c0 = 0;
        for (dx, &w) in dxs.iter_mut().zip(&widths) {
            for r in 0..rows {
                dx[r * w..(r + 1) * w].copy_from_slice(&dy[r * total + c0..r * total + c0 + w]);
            }
            c0 += w;
        }
    })
}

/// Collects taped inputs of a custom op, and records the op.
pub(crate) struct Recorder<E: Float> {
    inputs: Vec<Batch<E>>,
    tape: Taped<E>,
}

impl<E: Float> Recorder<E> {
    /// Splits off the inputs' tapes (merged) and returns contiguous copies of their data.
    pub(crate) fn start(parts: Vec<TapedBatch<E>>) -> (Vec<Vec<E>>, Self) {
        let mut tape = Taped::<E>::default();
        let mut inputs = Vec::with_capacity(parts.len());
        let mut datas = Vec::with_capacity(parts.len());
        for p in parts {
            // A no-op for contiguous tensors (same id); makes strided views contiguous.
            let shape = *p.shape();
            let p = p.reshape_like(&shape);
            let (p, t) = p.split_tape();
            tape = tape.merge(t);
            datas.push(p.as_vec());
            inputs.push(p);
        }
        (datas, Recorder { inputs, tape })
    }

    /// Creates the output tensor and records `backward(dy, dxs, dparams)`, where `dxs[i]` is a
    /// zeroed buffer for input `i` (row-major, its shape) and `dparams` the network's gradient
    /// buffer (accumulate into it) when `key` is given.
    pub(crate) fn finish<S: Shape, F>(
        self,
        out: Vec<E>,
        shape: S,
        key: Option<&Tensor<(usize,), E, Cpu>>,
        backward: F,
    ) -> Result<Tensor<S, E, Cpu, Taped<E>>>
    where
        F: 'static + FnOnce(&[E], &mut [Vec<E>], &mut [E]),
    {
        let Recorder { inputs, mut tape } = self;
        let dev = Cpu::default();
        let y = dev.try_tensor_from_vec(out, shape)?;
        let y_id = y.clone();
        let key = key.cloned();
        tape.add_backward_op(move |grads: &mut Gradients<E, Cpu>| {
            let dy: Vec<E> = grads.get_or_alloc_mut(&y_id)?.to_vec();
            let mut dxs: Vec<Vec<E>> = inputs
                .iter()
                .map(|x| vec![E::zero(); x.shape().num_elements()])
                .collect();
            match &key {
                Some(k) => {
                    let dp = grads.get_or_alloc_mut(k)?;
                    backward(&dy, &mut dxs, dp.as_mut_slice());
                }
                None => backward(&dy, &mut dxs, &mut []),
            }
            for (x, dx) in inputs.iter().zip(&dxs) {
                let g = grads.get_or_alloc_mut(x)?;
                for (a, b) in g.iter_mut().zip(dx) {
                    *a += *b;
                }
            }
            Ok(())
        });
        Ok(y.put_tape(tape))
    }
}

/// `Σ_ij c_ij · x_ij` on the tape (a test loss whose gradient w.r.t. x is `c`).
pub fn weighted_sum<E: Float>(x: TapedBatch<E>, c: &[E]) -> Result<Tensor<(), E, Cpu, Taped<E>>> {
    let (r, k) = *x.shape();
    if c.len() != r * k {
        return Err(shape_err("weighted_sum weights", &[r, k], &[c.len()]));
    }
    let (datas, rec) = Recorder::start(vec![x]);
    let s = datas[0]
        .iter()
        .zip(c)
        .fold(E::zero(), |s, (a, b)| s + *a * *b);
    let c = c.to_vec();
    rec.finish(vec![s], (), None, move |dy, dxs, _| {
        for (d, w) in dxs[0].iter_mut().zip(&c) {
            *d = dy[0] * *w;
        }
    })
}
