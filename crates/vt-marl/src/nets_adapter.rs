//! Plugs any vt-nets network (`Box<dyn vt_nets::Network>`: MLP actor, critic, value, the
//! visuo-tactile fusion actor) into every learner of this crate by implementing [`DiffNet`] on it.
//!
//! Why an adapter rather than programming the learners against vt-nets directly: the learners were
//! written (in parallel with vt-nets) against the flat [`DiffNet`] contract — forward, a cached
//! vector–Jacobian product with input gradient, optional JVP, flat θ and gradients — which any
//! network library can meet. vt-nets records on dfdx's tape; `backward` here replays the taped
//! forward on the cached input and pulls `Jᵀ·g` out of dfdx's gradients, so one training step costs
//! one extra forward pass compared with a native implementation.

use dfdx::tensor::Cpu;
use vt_nets::{batch_from_slice, taped, weighted_sum, Network};

use crate::error::{check_len, Result};
use crate::nn::DiffNet;

/// A vt-nets network seen through [`DiffNet`].
pub struct NetsNet {
    net: Box<dyn Network>,
    grads: Vec<f32>,
    x: Vec<f32>,
    batch: usize,
    dev: Cpu,
}

impl NetsNet {
    /// Wraps a vt-nets network.
    pub fn new(net: Box<dyn Network>) -> Self {
        Self {
            grads: vec![0.0; net.num_params()],
            net,
            x: Vec::new(),
            batch: 0,
            dev: Cpu::default(),
        }
    }
    /// Boxes a concrete vt-nets network as a `Box<dyn DiffNet>` (what the learners take).
    pub fn boxed(net: impl Network + 'static) -> Box<dyn DiffNet> {
        Box::new(Self::new(Box::new(net)))
    }
    /// The wrapped network.
    pub fn inner(&self) -> &dyn Network {
        self.net.as_ref()
    }
}

impl DiffNet for NetsNet {
    fn kind(&self) -> &str {
        self.net.kind()
    }
    fn in_dim(&self) -> usize {
        self.net.in_dim()
    }
    fn out_dim(&self) -> usize {
        self.net.out_dim()
    }
    fn params(&self) -> &[f32] {
        self.net.params().as_slice()
    }
    fn params_mut(&mut self) -> &mut [f32] {
        self.net.params_mut().as_mut_slice()
    }
    fn grads(&self) -> &[f32] {
        &self.grads
    }
    fn grads_mut(&mut self) -> &mut [f32] {
        &mut self.grads
    }
    fn params_grads_mut(&mut self) -> (&mut [f32], &mut [f32]) {
        (self.net.params_mut().as_mut_slice(), &mut self.grads)
    }
    fn forward(&mut self, x: &[f32], batch: usize, out: &mut [f32]) -> Result<()> {
        if batch == 1 {
            self.net.act(x, out)?;
        } else {
            self.net.forward_into(x, batch, out)?;
        }
        Ok(())
    }
    fn forward_train(&mut self, x: &[f32], batch: usize, out: &mut [f32]) -> Result<()> {
        self.net.forward_into(x, batch, out)?;
        self.x.clear();
        self.x.extend_from_slice(x);
        self.batch = batch;
        Ok(())
    }
    fn backward(&mut self, grad_out: &[f32], grad_in: Option<&mut [f32]>) -> Result<()> {
        let (b, i) = (self.batch, self.net.in_dim());
        check_len("vt-nets grad_out", b * self.net.out_dim(), grad_out.len())?;
        let xb = batch_from_slice(&self.dev, &self.x, b, i)?;
        let y = self.net.forward_taped(taped(&xb))?;
        let loss = weighted_sum(y, grad_out)?;
        let mut g = dfdx::prelude::Backward::backward(loss);
        let pg = self.net.params().grads(&mut g)?;
        for (a, d) in self.grads.iter_mut().zip(pg) {
            *a += d;
        }
        if let Some(gi) = grad_in {
            check_len("vt-nets grad_in", b * i, gi.len())?;
            let gx = g.get_or_alloc_mut(&xb).map_err(vt_nets::NetError::from)?;
            gi.copy_from_slice(&gx[..b * i]);
        }
        Ok(())
    }
    fn jvp(&mut self, x: &[f32], batch: usize, tangent: &[f32], out: &mut [f32]) -> Result<()> {
        let mut y = vec![0.0f32; batch * self.net.out_dim()];
        match self.net.jvp(x, batch, tangent, &mut y, out) {
            Err(vt_nets::NetError::Unsupported { .. }) => {
                Err(crate::error::MarlError::Unsupported {
                    net: self.net.kind().to_string(),
                    op: "jvp",
                })
            }
            r => Ok(r?),
        }
    }
    fn clone_box(&self) -> Box<dyn DiffNet> {
        Box::new(Self {
            net: self.net.box_clone(),
            grads: self.grads.clone(),
            x: Vec::new(),
            batch: 0,
            dev: Cpu::default(),
        })
    }
}
