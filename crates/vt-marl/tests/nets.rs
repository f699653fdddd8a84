//! The MLP's derivatives against finite differences, Adam against PyTorch's formula, exact soft
//! target updates, and NPG's Fisher-vector product against a dense Fisher on a tiny policy.

#![allow(clippy::needless_range_loop)]

use vt_marl::{
    cg_solve, soft_update, Activation, AdamConfig, DiffNet, GaussianPolicy, Init, MlpConfig,
};

fn loss(net: &mut dyn DiffNet, x: &[f32], b: usize, w: &[f32]) -> f64 {
    let mut y = vec![0.0; b * net.out_dim()];
    net.forward(x, b, &mut y).unwrap();
    y.iter()
        .zip(w)
        .map(|(a, c)| (*a as f64) * (*c as f64))
        .sum()
}

#[test]
fn mlp_gradients_match_finite_differences() {
    for (act, out_act) in [
        (Activation::Tanh, Activation::Identity),
        (Activation::Relu, Activation::Tanh),
    ] {
        let mut net = MlpConfig::new(3, &[5, 4], 2, act)
            .with_output(out_act)
            .build(3)
            .unwrap();
        let b = 4;
        let x: Vec<f32> = (0..b * 3)
            .map(|i| ((i * 37 % 11) as f32 - 5.0) / 4.0)
            .collect();
        let w: Vec<f32> = (0..b * 2)
            .map(|i| ((i * 13 % 7) as f32 - 3.0) / 3.0)
            .collect();
        let mut y = vec![0.0; b * 2];
        net.zero_grad();
        net.forward_train(&x, b, &mut y).unwrap();
        let mut gx = vec![0.0; b * 3];
        net.backward(&w, Some(&mut gx)).unwrap();
        let g = net.grads().to_vec();
        let eps = 1e-2f32;
        for p in 0..net.params().len() {
            let orig = net.params()[p];
            net.params_mut()[p] = orig + eps;
            let lp = loss(&mut net, &x, b, &w);
            net.params_mut()[p] = orig - eps;
            let lm = loss(&mut net, &x, b, &w);
            net.params_mut()[p] = orig;
            let fd = (lp - lm) / (2.0 * eps as f64);
            assert!(
                (fd - g[p] as f64).abs() < 2e-3 + 1e-2 * fd.abs(),
                "param {p}: fd {fd} vs {}",
                g[p]
            );
        }
        for i in 0..x.len() {
            let mut xp = x.clone();
            xp[i] += eps;
            let lp = loss(&mut net, &xp, b, &w);
            xp[i] -= 2.0 * eps;
            let lm = loss(&mut net, &xp, b, &w);
            let fd = (lp - lm) / (2.0 * eps as f64);
            assert!(
                (fd - gx[i] as f64).abs() < 2e-3 + 1e-2 * fd.abs(),
                "input {i}: fd {fd} vs {}",
                gx[i]
            );
        }
        // JVP: J v against a directional finite difference.
        let v: Vec<f32> = (0..net.params().len())
            .map(|i| ((i * 29 % 17) as f32 - 8.0) / 8.0)
            .collect();
        let mut jv = vec![0.0; b * 2];
        net.jvp(&x, b, &v, &mut jv).unwrap();
        let base = net.params().to_vec();
        let mut yp = vec![0.0; b * 2];
        let mut ym = vec![0.0; b * 2];
        let h = 1e-3f32;
        let shifted: Vec<f32> = base.iter().zip(&v).map(|(p, d)| p + h * d).collect();
        net.params_mut().copy_from_slice(&shifted);
        net.forward(&x, b, &mut yp).unwrap();
        let shifted: Vec<f32> = base.iter().zip(&v).map(|(p, d)| p - h * d).collect();
        net.params_mut().copy_from_slice(&shifted);
        net.forward(&x, b, &mut ym).unwrap();
        net.params_mut().copy_from_slice(&base);
        for k in 0..jv.len() {
            let fd = (yp[k] - ym[k]) / (2.0 * h);
            assert!(
                (fd - jv[k]).abs() < 5e-3 + 2e-2 * fd.abs(),
                "jvp {k}: fd {fd} vs {}",
                jv[k]
            );
        }
    }
}

#[test]
fn forward_paths_agree_and_batches_are_rowwise() {
    let mut net = MlpConfig::new(4, &[8], 3, Activation::Tanh)
        .build(1)
        .unwrap();
    let x: Vec<f32> = (0..12).map(|i| i as f32 / 7.0 - 0.8).collect();
    let (mut a, mut b) = (vec![0.0; 9], vec![0.0; 9]);
    net.forward(&x, 3, &mut a).unwrap();
    net.forward_train(&x, 3, &mut b).unwrap();
    assert_eq!(a, b);
    let mut single = vec![0.0; 3];
    net.forward(&x[4..8], 1, &mut single).unwrap();
    for k in 0..3 {
        assert!((single[k] - a[3 + k]).abs() < 1e-6);
    }
    assert!(net.forward(&x, 2, &mut a).is_err());
    assert!(MlpConfig::new(0, &[8], 3, Activation::Tanh)
        .build(1)
        .is_err());
}

#[test]
fn orthogonal_init_is_orthogonal() {
    let net = MlpConfig::new(6, &[4], 1, Activation::Tanh)
        .with_init(Init::Orthogonal {
            gain: 2.0,
            output_gain: 1.0,
        })
        .build(5)
        .unwrap();
    // First layer W (4×6): rows orthogonal with norm = gain.
    let w = &net.params()[..24];
    for i in 0..4 {
        for j in 0..4 {
            let d: f32 = (0..6).map(|k| w[i * 6 + k] * w[j * 6 + k]).sum();
            let want = if i == j { 4.0 } else { 0.0 };
            assert!((d - want).abs() < 1e-4, "{i},{j}: {d}");
        }
    }
    assert!(net.params()[24..28].iter().all(|b| *b == 0.0));
}

#[test]
fn adam_matches_pytorch_formula() {
    let mut opt = AdamConfig {
        lr: 0.1,
        ..Default::default()
    }
    .build(2)
    .unwrap();
    let mut p = [1.0f32, -2.0];
    let grads = [[0.5f32, -1.0], [0.25, 2.0]];
    // Hand-computed PyTorch Adam (β = 0.9/0.999, ε = 1e-8).
    let (mut m, mut v) = ([0.0f64; 2], [0.0f64; 2]);
    let mut want = [1.0f64, -2.0];
    for (t, g) in grads.iter().enumerate() {
        let t = t as i32 + 1;
        for i in 0..2 {
            m[i] = 0.9 * m[i] + 0.1 * g[i] as f64;
            v[i] = 0.999 * v[i] + 0.001 * (g[i] as f64).powi(2);
            let mh = m[i] / (1.0 - 0.9f64.powi(t));
            let vh = v[i] / (1.0 - 0.999f64.powi(t));
            want[i] -= 0.1 * mh / (vh.sqrt() + 1e-8);
        }
        opt.step(&mut p, g).unwrap();
    }
    for i in 0..2 {
        assert!((p[i] as f64 - want[i]).abs() < 1e-6, "{p:?} vs {want:?}");
    }
    assert!(AdamConfig {
        lr: -1.0,
        ..Default::default()
    }
    .build(1)
    .is_err());
}

#[test]
fn soft_update_is_exact() {
    let online = MlpConfig::new(3, &[4], 2, Activation::Relu)
        .build(1)
        .unwrap();
    let mut target = MlpConfig::new(3, &[4], 2, Activation::Relu)
        .build(2)
        .unwrap();
    let before = target.params().to_vec();
    let tau = 0.005f32;
    soft_update(&mut target, &online, tau);
    for ((t, b), o) in target.params().iter().zip(&before).zip(online.params()) {
        assert_eq!(t.to_bits(), (tau * o + (1.0 - tau) * b).to_bits());
    }
    soft_update(&mut target, &online, 1.0);
    assert_eq!(target.params(), online.params());
}

/// Dense Fisher of the mean-KL metric: (1/N) Σ_n J_nᵀ Σ⁻¹ J_n for the mean parameters (J_n row k
/// obtained by back-propagating a unit vector through sample n alone), 2·I for log σ.
fn dense_fisher(p: &mut GaussianPolicy, obs: &[f32], n: usize) -> Vec<Vec<f64>> {
    let (od, ad) = (p.obs_dim(), p.act_dim());
    let np = p.mean.params().len();
    let d = np + ad;
    let mut f = vec![vec![0.0f64; d]; d];
    let mut out = vec![0.0f32; ad];
    for s in 0..n {
        for k in 0..ad {
            p.mean.zero_grad();
            p.mean
                .forward_train(&obs[s * od..(s + 1) * od], 1, &mut out)
                .unwrap();
            let mut e = vec![0.0f32; ad];
            e[k] = 1.0;
            p.mean.backward(&e, None).unwrap();
            let row: Vec<f64> = p.mean.grads().iter().map(|g| *g as f64).collect();
            let inv_var = (-2.0 * p.log_std[k] as f64).exp();
            for i in 0..np {
                for j in 0..np {
                    f[i][j] += row[i] * row[j] * inv_var / n as f64;
                }
            }
        }
    }
    for k in 0..ad {
        f[np + k][np + k] = 2.0;
    }
    p.mean.zero_grad();
    f
}

#[test]
fn fisher_vector_product_matches_dense_fisher() {
    let mean = MlpConfig::new(2, &[3], 2, Activation::Tanh)
        .build(9)
        .unwrap();
    let mut p = GaussianPolicy::new(Box::new(mean), -0.3, None, None);
    p.log_std[1] = 0.4;
    let n = 5;
    let obs: Vec<f32> = (0..n * 2)
        .map(|i| ((i * 7 % 5) as f32 - 2.0) / 1.5)
        .collect();
    let f = dense_fisher(&mut p, &obs, n);
    let d = p.num_params();
    let damping = 1e-4f32;
    for trial in 0..3 {
        let v: Vec<f32> = (0..d)
            .map(|i| (((i + trial * 5) * 31 % 13) as f32 - 6.0) / 6.0)
            .collect();
        let mut fv = vec![0.0f32; d];
        p.fisher_vector_product(&obs, n, &v, damping, &mut fv)
            .unwrap();
        for i in 0..d {
            let want: f64 =
                (0..d).map(|j| f[i][j] * v[j] as f64).sum::<f64>() + damping as f64 * v[i] as f64;
            assert!(
                (fv[i] as f64 - want).abs() < 1e-5 + 1e-4 * want.abs(),
                "trial {trial} row {i}: {} vs {want}",
                fv[i]
            );
        }
    }
    // CG on the exact product solves F x = g (F is positive definite with damping).
    let g: Vec<f32> = (0..d).map(|i| ((i * 3 % 7) as f32 - 3.0) / 3.0).collect();
    let x = cg_solve(
        |v, out| p.fisher_vector_product(&obs, n, v, 1e-2, out),
        &g,
        &vec![0.0; d],
        200,
    )
    .unwrap();
    let mut fx = vec![0.0f32; d];
    p.fisher_vector_product(&obs, n, &x, 1e-2, &mut fx).unwrap();
    for i in 0..d {
        assert!(
            (fx[i] - g[i]).abs() < 1e-3,
            "CG residual at {i}: {} vs {}",
            fx[i],
            g[i]
        );
    }
}

#[test]
fn log_prob_gradient_matches_finite_differences() {
    let mean = MlpConfig::new(2, &[4], 2, Activation::Tanh)
        .build(4)
        .unwrap();
    let mut p = GaussianPolicy::new(Box::new(mean), 0.2, None, None);
    let obs = [0.3f32, -0.7, 1.1, 0.2];
    let act = [0.5f32, -0.1, -0.4, 0.9];
    let w = [0.7f32, -1.3];
    let mut lp = [0.0f32; 2];
    p.zero_grad();
    p.forward_log_prob(&obs, &act, 2, &mut lp).unwrap();
    p.backward_log_prob(&act, &w, &[0.0, 0.0]).unwrap();
    let mut g = Vec::new();
    p.flat_grads(&mut g);
    let mut theta = Vec::new();
    p.flat_params(&mut theta);
    let f = |p: &mut GaussianPolicy| {
        let mut lp = [0.0f32; 2];
        p.forward_log_prob(&obs, &act, 2, &mut lp).unwrap();
        (w[0] * lp[0] + w[1] * lp[1]) as f64
    };
    let eps = 1e-2f32;
    for i in 0..theta.len() {
        let mut t = theta.clone();
        t[i] += eps;
        p.set_flat_params(&t).unwrap();
        let a = f(&mut p);
        t[i] -= 2.0 * eps;
        p.set_flat_params(&t).unwrap();
        let b = f(&mut p);
        let fd = (a - b) / (2.0 * eps as f64);
        assert!(
            (fd - g[i] as f64).abs() < 3e-3 + 1e-2 * fd.abs(),
            "param {i}: {fd} vs {}",
            g[i]
        );
    }
}

#[test]
fn vt_nets_networks_plug_in_through_the_adapter() {
    use vt_marl::NetsNet;
    let fusion = vt_nets::FusionActorConfig {
        visual_dim: 3,
        tactile_dim: 2,
        act_dim: 2,
        d_model: 8,
        heads: 2,
        ffn_hidden: 8,
        head_hidden: vec![8],
        ..Default::default()
    }
    .build::<f32>(1)
    .unwrap();
    let actor = vt_nets::ActorConfig {
        obs_dim: 5,
        act_dim: 2,
        hidden: vec![6],
        ..Default::default()
    }
    .build::<f32>(2)
    .unwrap();
    for mut net in [NetsNet::boxed(fusion), NetsNet::boxed(actor)] {
        let b = 3;
        let x: Vec<f32> = (0..b * 5)
            .map(|i| ((i * 37 % 11) as f32 - 5.0) / 5.0)
            .collect();
        let w: Vec<f32> = (0..b * 2)
            .map(|i| ((i * 13 % 7) as f32 - 3.0) / 3.0)
            .collect();
        let mut y = vec![0.0; b * 2];
        net.zero_grad();
        net.forward_train(&x, b, &mut y).unwrap();
        let mut gx = vec![0.0; b * 5];
        net.backward(&w, Some(&mut gx)).unwrap();
        let g = net.grads().to_vec();
        assert!(g.iter().any(|v| *v != 0.0));
        let eps = 1e-2f32;
        // Input gradient and a sample of parameter gradients against finite differences.
        for i in 0..x.len() {
            let mut xp = x.clone();
            xp[i] += eps;
            let lp = loss(net.as_mut(), &xp, b, &w);
            xp[i] -= 2.0 * eps;
            let lm = loss(net.as_mut(), &xp, b, &w);
            let fd = (lp - lm) / (2.0 * eps as f64);
            assert!(
                (fd - gx[i] as f64).abs() < 3e-3 + 2e-2 * fd.abs(),
                "{} input {i}: {fd} vs {}",
                net.kind(),
                gx[i]
            );
        }
        let n = net.params().len();
        for p in (0..n).step_by((n / 40).max(1)) {
            let orig = net.params()[p];
            net.params_mut()[p] = orig + eps;
            let lp = loss(net.as_mut(), &x, b, &w);
            net.params_mut()[p] = orig - eps;
            let lm = loss(net.as_mut(), &x, b, &w);
            net.params_mut()[p] = orig;
            let fd = (lp - lm) / (2.0 * eps as f64);
            assert!(
                (fd - g[p] as f64).abs() < 3e-3 + 2e-2 * fd.abs(),
                "{} param {p}: {fd} vs {}",
                net.kind(),
                g[p]
            );
        }
    }
}

#[test]
fn every_network_type_passes_the_diff_net_check() {
    use vt_marl::{check_diff_net, NetsNet};
    let mut nets: Vec<Box<dyn DiffNet>> = vec![
        Box::new(
            MlpConfig::new(4, &[6, 5], 3, Activation::Tanh)
                .build(1)
                .unwrap(),
        ),
        Box::new(
            MlpConfig::new(4, &[6], 2, Activation::Relu)
                .with_output(Activation::Tanh)
                .build(2)
                .unwrap(),
        ),
        NetsNet::boxed(
            vt_nets::ActorConfig {
                obs_dim: 4,
                act_dim: 2,
                hidden: vec![6],
                ..Default::default()
            }
            .build::<f32>(3)
            .unwrap(),
        ),
        NetsNet::boxed(
            vt_nets::FusionActorConfig {
                visual_dim: 2,
                tactile_dim: 2,
                act_dim: 2,
                d_model: 4,
                heads: 1,
                ffn_hidden: 4,
                head_hidden: vec![4],
                ..Default::default()
            }
            .build::<f32>(4)
            .unwrap(),
        ),
    ];
    for n in nets.iter_mut() {
        check_diff_net(n.as_mut(), 7, 1e-3, 3e-3, 2e-2, 60)
            .unwrap_or_else(|e| panic!("{}: {e}", n.kind()));
    }
    // The check can fail: a network whose backward drops the input gradient.
    struct NoInputGrad(vt_marl::Mlp);
    impl DiffNet for NoInputGrad {
        fn kind(&self) -> &str {
            "broken"
        }
        fn in_dim(&self) -> usize {
            self.0.in_dim()
        }
        fn out_dim(&self) -> usize {
            self.0.out_dim()
        }
        fn params(&self) -> &[f32] {
            self.0.params()
        }
        fn params_mut(&mut self) -> &mut [f32] {
            self.0.params_mut()
        }
        fn grads(&self) -> &[f32] {
            self.0.grads()
        }
        fn grads_mut(&mut self) -> &mut [f32] {
            self.0.grads_mut()
        }
        fn params_grads_mut(&mut self) -> (&mut [f32], &mut [f32]) {
            self.0.params_grads_mut()
        }
        fn forward(&mut self, x: &[f32], b: usize, o: &mut [f32]) -> vt_marl::Result<()> {
            self.0.forward(x, b, o)
        }
        fn forward_train(&mut self, x: &[f32], b: usize, o: &mut [f32]) -> vt_marl::Result<()> {
            self.0.forward_train(x, b, o)
        }
        fn backward(&mut self, g: &[f32], gi: Option<&mut [f32]>) -> vt_marl::Result<()> {
            self.0.backward(g, None)?;
            if let Some(gi) = gi {
                gi.fill(0.0);
            }
            Ok(())
        }
        fn clone_box(&self) -> Box<dyn DiffNet> {
            Box::new(NoInputGrad(self.0.clone()))
        }
    }
    let mut broken = NoInputGrad(
        MlpConfig::new(3, &[4], 1, Activation::Tanh)
            .build(0)
            .unwrap(),
    );
    assert!(check_diff_net(&mut broken, 0, 1e-2, 3e-3, 2e-2, 60).is_err());
}
