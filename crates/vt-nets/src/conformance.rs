//! A dummy network and the conformance check every [`Network`] is run through.

use crate::error::Result;
use crate::float::Float;
use crate::kernels::{linear_bwd, linear_fwd};
use crate::network::{check_len, Network};
use crate::params::{Init, Params, ParamsBuilder};
use crate::tape::{batch_from_slice, taped, weighted_sum, Recorder, TapedBatch};
use dfdx::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The simplest [`Network`]: one affine map `y = x·W + b` (no activation). A test double for
/// learners (e.g. a linear critic whose optimum is known) and the reference the conformance
/// check is validated on. PyTorch equivalent: `nn.Linear(in_dim, out_dim)`.
#[derive(Clone, Debug)]
pub struct LinearNet<E: Float = f32> {
    in_dim: usize,
    out_dim: usize,
    params: Params<E>,
    /// Input of the last `forward_train` and its row count.
    train_x: Vec<E>,
    train_rows: Option<usize>,
}

impl<E: Float> LinearNet<E> {
    /// A seeded linear map with PyTorch's default init U(±1/√in_dim).
    pub fn new(in_dim: usize, out_dim: usize, seed: u64) -> Result<Self> {
        if in_dim == 0 || out_dim == 0 {
            return Err(crate::error::config_err(
                "LinearNet dims",
                format!("{in_dim}x{out_dim} must be > 0"),
            ));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut pb = ParamsBuilder::<E, _>::new(&mut rng);
        let b = 1.0 / (in_dim as f64).sqrt();
        pb.add("weight", &[in_dim, out_dim], Init::Uniform(b));
        pb.add("bias", &[out_dim], Init::Uniform(b));
        Ok(LinearNet {
            in_dim,
            out_dim,
            params: pb.finish(),
            train_x: Vec::new(),
            train_rows: None,
        })
    }
}

impl<E: Float> Network<E> for LinearNet<E> {
    fn kind(&self) -> &'static str {
        "linear"
    }
    fn in_dim(&self) -> usize {
        self.in_dim
    }
    fn out_dim(&self) -> usize {
        self.out_dim
    }
    fn params(&self) -> &Params<E> {
        &self.params
    }
    fn params_mut(&mut self) -> &mut Params<E> {
        &mut self.params
    }
    fn forward_taped(&self, x: TapedBatch<E>) -> Result<TapedBatch<E>> {
        let (b, i) = *x.shape();
        if i != self.in_dim {
            return Err(crate::error::shape_err(
                "LinearNet::forward_taped input",
                &[b, self.in_dim],
                &[b, i],
            ));
        }
        let (datas, rec) = Recorder::start(vec![x]);
        let (n, o) = (self.in_dim, self.out_dim);
        let p = self.params.shared();
        let mut y = vec![E::zero(); b * o];
        linear_fwd(&datas[0], b, n, o, &p[..n * o], &p[n * o..], &mut y);
        let x = datas.into_iter().next().expect("input");
        rec.finish(y, (b, o), Some(self.params.key()), move |dy, dxs, dp| {
            let (dw, db) = dp.split_at_mut(n * o);
            linear_bwd(&x, b, n, o, &p[..n * o], dy, dw, db, Some(&mut dxs[0]));
        })
    }
    fn forward_into(&self, x: &[E], batch: usize, out: &mut [E]) -> Result<()> {
        check_len("LinearNet::forward input", x.len(), batch, self.in_dim)?;
        check_len("LinearNet::forward output", out.len(), batch, self.out_dim)?;
        let (n, o) = (self.in_dim, self.out_dim);
        let p = self.params.as_slice();
        linear_fwd(x, batch, n, o, &p[..n * o], &p[n * o..], out);
        Ok(())
    }
    fn box_clone(&self) -> Box<dyn Network<E>> {
        Box::new(self.clone())
    }
    fn forward_train(&mut self, x: &[E], batch: usize, out: &mut [E]) -> Result<()> {
        self.forward_into(x, batch, out)?;
        self.train_x.clear();
        self.train_x.extend_from_slice(x);
        self.train_rows = Some(batch);
        Ok(())
    }
    fn backward(&mut self, dy: &[E], grad: Option<&mut [E]>, dx: Option<&mut [E]>) -> Result<()> {
        let Some(b) = self.train_rows else {
            return Err(crate::error::NetError::NoForward {
                network: "linear",
                reason: "no forward_train yet".into(),
            });
        };
        crate::network::check_backward("linear", 1, b, self.out_dim, dy.len())?;
        let (n, o) = (self.in_dim, self.out_dim);
        let p = self.params.as_slice();
        if let Some(d) = &dx {
            check_len("LinearNet::backward dx", d.len(), b, n)?;
        }
        match grad {
            Some(g) => {
                check_len("LinearNet::backward grad", g.len(), 1, n * o + o)?;
                let (dw, db) = g.split_at_mut(n * o);
                linear_bwd(&self.train_x, b, n, o, &p[..n * o], dy, dw, db, dx);
            }
            None => {
                if let Some(d) = dx {
                    let (mut dw, mut db) = (vec![E::zero(); n * o], vec![E::zero(); o]);
                    linear_bwd(
                        &self.train_x,
                        b,
                        n,
                        o,
                        &p[..n * o],
                        dy,
                        &mut dw,
                        &mut db,
                        Some(d),
                    );
                }
            }
        }
        Ok(())
    }
    fn jvp(
        &self,
        x: &[E],
        batch: usize,
        dir: &[E],
        out: &mut [E],
        tangent: &mut [E],
    ) -> Result<()> {
        self.forward_into(x, batch, out)?;
        check_len("LinearNet::jvp direction", dir.len(), 1, self.params.len())?;
        check_len("LinearNet::jvp tangent", tangent.len(), batch, self.out_dim)?;
        let (n, o) = (self.in_dim, self.out_dim);
        linear_fwd(x, batch, n, o, &dir[..n * o], &dir[n * o..], tangent);
        Ok(())
    }
}

fn tol<E: Float>() -> (f64, f64) {
    // (finite-difference step, relative tolerance)
    if E::BYTES == 8 {
        (1e-6, 1e-5)
    } else {
        (1e-2, 5e-2)
    }
}

fn close(a: f64, b: f64, rtol: f64, scale: f64) -> bool {
    (a - b).abs() <= rtol * (a.abs().max(b.abs()).max(scale))
}

/// Runs a network through the contract of [`Network`]; `Err` describes the first violation.
///
/// Checks, on a seeded batch `x` of `batch` rows: (1) `forward_into`, `forward_taped` and
/// row-by-row `act` agree; (2) the taped gradient of `L = Σ c ⊙ f(x)` (random `c`) matches
/// central finite differences on up to `per_tensor` entries of EVERY parameter tensor and on
/// the input; (3) [`Network::jvp`], when supported, matches finite differences of `f` along a
/// random direction; (2b) `forward_train` + `backward` agree with the tape (gradients
/// accumulated into the caller's buffer, with and without a θ gradient; no forward → error);
/// (4) wrong input/output sizes are typed errors; (5) `set`/safetensors round
/// trips are bit-exact; (6) soft updates with τ = 0 and τ = 1; (7) `box_clone` is independent.
///
/// Use f64 networks: f32 finite differences only catch gross errors. `inputs`, if given,
/// supplies `x` (e.g. to put a fusion actor's gate column in range); otherwise x ~ U(−1, 1).
pub fn check_network<E: Float>(
    net: &mut dyn Network<E>,
    batch: usize,
    per_tensor: usize,
    seed: u64,
    inputs: Option<&[E]>,
) -> std::result::Result<(), String> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (i, o) = (net.in_dim(), net.out_dim());
    let x: Vec<E> = match inputs {
        Some(v) => v.to_vec(),
        None => (0..batch * i)
            .map(|_| E::of(rng.gen_range(-1.0..1.0)))
            .collect(),
    };
    if x.len() != batch * i {
        return Err(format!(
            "inputs: {} values for batch {batch} × in_dim {i}",
            x.len()
        ));
    }
    let c: Vec<E> = (0..batch * o)
        .map(|_| E::of(rng.gen_range(-1.0..1.0)))
        .collect();
    let dev = Cpu::default();
    let e = |r: crate::error::NetError| r.to_string();
    // (1) agreement of the three forward paths
    let mut y = vec![E::zero(); batch * o];
    net.forward_into(&x, batch, &mut y).map_err(e)?;
    let xb = batch_from_slice(&dev, &x, batch, i).map_err(e)?;
    let yt = net.forward_taped(taped(&xb)).map_err(e)?;
    let yt_v = yt.as_vec();
    let mut y1 = vec![E::zero(); o];
    for r in 0..batch {
        net.act(&x[r * i..(r + 1) * i], &mut y1).map_err(e)?;
        for k in 0..o {
            let (a, b, t) = (y[r * o + k].f64(), yt_v[r * o + k].f64(), y1[k].f64());
            if !close(a, b, 1e-5, 1e-6) || !close(a, t, 1e-5, 1e-6) {
                return Err(format!(
                    "forward paths disagree at row {r} col {k}: batch {a}, taped {b}, act {t}"
                ));
            }
        }
    }
    // (2) gradients vs finite differences
    let loss = weighted_sum(yt, &c).map_err(e)?;
    let mut grads = loss.backward();
    let g = net.params().grads(&mut grads).map_err(e)?.to_vec();
    let gx = grads
        .get_or_alloc_mut(&xb)
        .map_err(|d| format!("{d:?}"))?
        .to_vec();
    let (h, rtol) = tol::<E>();
    let lossf = |net: &dyn Network<E>, x: &[E]| -> std::result::Result<f64, String> {
        let mut y = vec![E::zero(); batch * o];
        net.forward_into(x, batch, &mut y).map_err(e)?;
        Ok(y.iter().zip(&c).map(|(a, b)| a.f64() * b.f64()).sum())
    };
    let theta0 = net.params().as_slice().to_vec();
    let gscale = g
        .iter()
        .map(|v| v.f64().abs())
        .fold(0.0, f64::max)
        .max(1e-8)
        * 1e-4;
    let specs = net.params().specs().to_vec();
    for s in &specs {
        let n = s.numel();
        let picks: Vec<usize> = if n <= per_tensor {
            (0..n).collect()
        } else {
            let mut v = vec![0, n - 1];
            while v.len() < per_tensor {
                v.push(rng.gen_range(0..n));
            }
            v
        };
        for k in picks {
            let idx = s.offset + k;
            let mut th = theta0.clone();
            th[idx] = theta0[idx] + E::of(h);
            net.params_mut().set(&th).map_err(e)?;
            let lp = lossf(net, &x)?;
            th[idx] = theta0[idx] - E::of(h);
            net.params_mut().set(&th).map_err(e)?;
            let lm = lossf(net, &x)?;
            net.params_mut().set(&theta0).map_err(e)?;
            let fd = (lp - lm) / (2.0 * h);
            if !close(fd, g[idx].f64(), rtol, gscale) {
                return Err(format!(
                    "gradient of `{}`[{k}]: backward {} vs finite difference {fd}",
                    s.name, g[idx]
                ));
            }
        }
    }
    for k in 0..x.len().min(per_tensor * 4) {
        let mut xp = x.clone();
        xp[k] = x[k] + E::of(h);
        let lp = lossf(net, &xp)?;
        xp[k] = x[k] - E::of(h);
        let lm = lossf(net, &xp)?;
        let fd = (lp - lm) / (2.0 * h);
        if !close(fd, gx[k].f64(), rtol, gscale) {
            return Err(format!(
                "input gradient [{k}]: backward {} vs finite difference {fd}",
                gx[k]
            ));
        }
    }
    // (2b) the tape-free training path: forward_train + backward give the same output and
    // the same gradients as the tape (accumulating into the caller's buffer), with and
    // without a parameter gradient.
    let mut fresh = net.box_clone();
    if fresh.backward(&c, None, None).is_ok() {
        return Err("backward without a forward_train was accepted".into());
    }
    let mut y2 = vec![E::zero(); batch * o];
    net.forward_train(&x, batch, &mut y2).map_err(e)?;
    let mut g2 = vec![E::zero(); g.len()];
    let mut gx2 = vec![E::zero(); x.len()];
    net.backward(&c, Some(&mut g2), Some(&mut gx2)).map_err(e)?;
    net.backward(&c, Some(&mut g2), Some(&mut gx2)).map_err(e)?;
    let same = if E::BYTES == 8 { 1e-9 } else { 1e-4 };
    let mut gx3 = vec![E::zero(); x.len()];
    net.backward(&c, None, Some(&mut gx3)).map_err(e)?;
    for k in 0..y.len() {
        if !close(y2[k].f64(), y[k].f64(), 1e-6, 1e-9) {
            return Err(format!(
                "forward_train [{k}] = {} but forward_into = {}",
                y2[k], y[k]
            ));
        }
    }
    for k in 0..g.len() {
        if !close(g2[k].f64(), 2.0 * g[k].f64(), same, gscale) {
            return Err(format!(
                "two backward passes accumulated {} at [{k}], the tape's gradient is {}",
                g2[k], g[k]
            ));
        }
    }
    for k in 0..x.len() {
        if !close(gx2[k].f64(), gx[k].f64(), same, gscale)
            || !close(gx3[k].f64(), gx[k].f64(), same, gscale)
        {
            return Err(format!(
                "backward input gradient [{k}] = {} / {} (no θ gradient) but the tape's = {}",
                gx2[k], gx3[k], gx[k]
            ));
        }
    }
    if net.backward(&c[..c.len() - 1], None, None).is_ok() {
        return Err("backward accepted a dy of the wrong size".into());
    }
    // (2c) backward_input_cols: the tape's input gradient, column ranges of it (the middle,
    // the last column, all, none); columns beyond the input are an error.
    for cols in [i / 3..i - i / 3, i - 1..i, 0..i, i / 2..i / 2] {
        let n = cols.len();
        let mut gc = vec![E::zero(); batch * n];
        net.backward_input_cols(&c, cols.clone(), &mut gc)
            .map_err(e)?;
        for r in 0..batch {
            for (k, col) in cols.clone().enumerate() {
                let (a, t) = (gc[r * n + k].f64(), gx[r * i + col].f64());
                if !close(a, t, same, gscale) {
                    return Err(format!(
                        "backward_input_cols({cols:?}) [{r}, {col}] = {a} but the tape's = {t}"
                    ));
                }
            }
        }
    }
    let mut gc = vec![E::zero(); batch];
    if net.backward_input_cols(&c, i..i + 1, &mut gc).is_ok() {
        return Err("backward_input_cols accepted a column beyond the input".into());
    }
    // (3) jvp
    let dir: Vec<E> = (0..theta0.len())
        .map(|_| E::of(rng.gen_range(-1.0..1.0)))
        .collect();
    let mut out = vec![E::zero(); batch * o];
    let mut tan = vec![E::zero(); batch * o];
    match net.jvp(&x, batch, &dir, &mut out, &mut tan) {
        Err(crate::error::NetError::Unsupported { .. }) => {}
        Err(err) => return Err(err.to_string()),
        Ok(()) => {
            let shifted = |sgn: f64| -> Vec<E> {
                theta0
                    .iter()
                    .zip(&dir)
                    .map(|(t, d)| *t + E::of(sgn * h) * *d)
                    .collect()
            };
            let mut yp = vec![E::zero(); batch * o];
            let mut ym = vec![E::zero(); batch * o];
            net.params_mut().set(&shifted(1.0)).map_err(e)?;
            net.forward_into(&x, batch, &mut yp).map_err(e)?;
            net.params_mut().set(&shifted(-1.0)).map_err(e)?;
            net.forward_into(&x, batch, &mut ym).map_err(e)?;
            net.params_mut().set(&theta0).map_err(e)?;
            let tscale = tan
                .iter()
                .map(|v| v.f64().abs())
                .fold(0.0, f64::max)
                .max(1e-8)
                * 1e-4;
            for k in 0..batch * o {
                let fd = (yp[k].f64() - ym[k].f64()) / (2.0 * h);
                if !close(fd, tan[k].f64(), rtol, tscale)
                    || !close(out[k].f64(), y[k].f64(), 1e-9, 1e-12)
                {
                    return Err(format!("jvp [{k}]: {} vs finite difference {fd}", tan[k]));
                }
            }
        }
    }
    // (4) shape errors
    let mut bad = vec![E::zero(); o];
    if net
        .forward_into(&x[..i.saturating_sub(1)], 1, &mut bad)
        .is_ok()
    {
        return Err("forward_into accepted a short input".into());
    }
    if net.forward_into(&x[..i], 1, &mut bad[..o - 1]).is_ok() {
        return Err("forward_into accepted a short output".into());
    }
    let wrong = batch_from_slice(&dev, &vec![E::zero(); i + 1], 1, i + 1).map_err(e)?;
    if net.forward_taped(taped(&wrong)).is_ok() {
        return Err("forward_taped accepted a wrong input width".into());
    }
    // (5) round trips
    let bytes = net.params().to_safetensors(net.kind()).map_err(e)?;
    let mut th = theta0.clone();
    th.iter_mut().for_each(|v| *v += E::one());
    net.params_mut().set(&th).map_err(e)?;
    let kind = net.kind();
    net.params_mut()
        .load_safetensors(&bytes, kind, std::path::Path::new("<memory>"))
        .map_err(e)?;
    if net
        .params()
        .as_slice()
        .iter()
        .zip(&theta0)
        .any(|(a, b)| a.to_ne_bytes_vec() != b.to_ne_bytes_vec())
    {
        return Err("safetensors round trip is not bit-exact".into());
    }
    // (6) soft update
    let mut target = net.box_clone();
    target.params_mut().set(&th).map_err(e)?;
    target.soft_update_from(&*net, 0.0).map_err(e)?;
    if target.params().as_slice() != th.as_slice() {
        return Err("soft update with tau = 0 changed the target".into());
    }
    target.soft_update_from(&*net, 1.0).map_err(e)?;
    if target.params().as_slice() != theta0.as_slice() {
        return Err("soft update with tau = 1 did not copy the online parameters".into());
    }
    // (7) clone independence
    target.params_mut().set(&th).map_err(e)?;
    if net.params().as_slice() != theta0.as_slice() {
        return Err("mutating a box_clone changed the original".into());
    }
    Ok(())
}

trait Bits {
    fn to_ne_bytes_vec(&self) -> Vec<u8>;
}
impl<E: Float> Bits for E {
    fn to_ne_bytes_vec(&self) -> Vec<u8> {
        let mut v = Vec::new();
        self.put_le(&mut v);
        v
    }
}
