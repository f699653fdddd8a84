//! Checkpoints, soft updates, Adam.

use vt_nets::*;

fn fusion() -> FusionActor<f32> {
    FusionActorConfig {
        visual_dim: 6,
        tactile_dim: 3,
        act_dim: 2,
        ..Default::default()
    }
    .build(7)
    .unwrap()
}

#[test]
fn safetensors_file_round_trip_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("actor.safetensors");
    let a = fusion();
    a.save(&path).unwrap();
    let mut b = FusionActorConfig {
        visual_dim: 6,
        tactile_dim: 3,
        act_dim: 2,
        ..Default::default()
    }
    .build::<f32>(8)
    .unwrap();
    assert_ne!(a.params().as_slice(), b.params().as_slice());
    b.load(&path).unwrap();
    let bits = |p: &[f32]| p.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(a.params().as_slice()), bits(b.params().as_slice()));
    // No temp file left behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    // f64 too.
    let m = MlpConfig::default().build::<f64>(3).unwrap();
    let p64 = dir.path().join("m.safetensors");
    m.save(&p64).unwrap();
    let mut m2 = MlpConfig::default().build::<f64>(4).unwrap();
    m2.load(&p64).unwrap();
    assert_eq!(m.params().as_slice(), m2.params().as_slice());
}

fn load_err(net: &mut dyn Network, bytes: &[u8]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.safetensors");
    std::fs::write(&path, bytes).unwrap();
    let before = net.params().as_slice().to_vec();
    let e = net.load(&path).unwrap_err();
    assert!(matches!(e, NetError::Checkpoint { .. }), "{e}");
    assert_eq!(
        net.params().as_slice(),
        before.as_slice(),
        "a failed load must not change θ"
    );
    let msg = e.to_string();
    assert!(msg.contains("x.safetensors"), "error names the file: {msg}");
    msg
}

#[test]
fn mismatched_and_corrupt_checkpoints_are_typed_errors() {
    let a = fusion();
    let good = a.params().to_safetensors(a.kind()).unwrap();
    let mut net = fusion();
    // Another kind of network.
    let mlp = MlpConfig::default().build::<f32>(0).unwrap();
    let m = load_err(&mut net, &mlp.params().to_safetensors(mlp.kind()).unwrap());
    assert!(m.contains("mlp"), "{m}");
    // Same kind, other sizes: names a tensor and both shapes.
    let other = FusionActorConfig {
        visual_dim: 7,
        tactile_dim: 3,
        act_dim: 2,
        ..Default::default()
    }
    .build::<f32>(0)
    .unwrap();
    let m = load_err(
        &mut net,
        &other.params().to_safetensors(other.kind()).unwrap(),
    );
    assert!(
        m.contains("visual_tokens.weight") && m.contains("[7, 16]"),
        "{m}"
    );
    // f64 file into an f32 network.
    let f64net = FusionActorConfig {
        visual_dim: 6,
        tactile_dim: 3,
        act_dim: 2,
        ..Default::default()
    }
    .build::<f64>(7)
    .unwrap();
    let m = load_err(
        &mut net,
        &f64net.params().to_safetensors("fusion_actor").unwrap(),
    );
    assert!(m.contains("dtype"), "{m}");
    // Truncated.
    load_err(&mut net, &good[..good.len() / 2]);
    // Garbage header.
    load_err(&mut net, b"not a safetensors file at all");
    // One flipped data byte (safetensors has no checksum; ours catches it).
    let mut flipped = good.clone();
    let k = flipped.len() - 5;
    flipped[k] ^= 0x40;
    let m = load_err(&mut net, &flipped);
    assert!(m.contains("checksum"), "{m}");
    // Missing file.
    let e = net
        .load(std::path::Path::new("/nonexistent/dir/a.safetensors"))
        .unwrap_err();
    assert!(e.to_string().contains("a.safetensors"));
    // And the good bytes still load.
    net.params_mut()
        .load_safetensors(&good, "fusion_actor", std::path::Path::new("mem"))
        .unwrap();
    assert_eq!(net.params().as_slice(), a.params().as_slice());
}

#[test]
fn soft_update_follows_the_formula_and_checks_layouts() {
    let online = fusion();
    let mut target = FusionActorConfig {
        visual_dim: 6,
        tactile_dim: 3,
        act_dim: 2,
        ..Default::default()
    }
    .build::<f32>(99)
    .unwrap();
    let t0 = target.params().as_slice().to_vec();
    target.soft_update_from(&online, 0.01).unwrap();
    for ((t, t_old), o) in target
        .params()
        .as_slice()
        .iter()
        .zip(&t0)
        .zip(online.params().as_slice())
    {
        assert_eq!(*t, 0.99f32 * t_old + 0.01f32 * o);
    }
    assert!(target.soft_update_from(&online, 1.5).is_err());
    let mlp = MlpConfig::default().build::<f32>(0).unwrap();
    assert!(matches!(
        target.soft_update_from(&mlp, 0.1),
        Err(NetError::LayoutMismatch { .. })
    ));
    let other = FusionActorConfig::default().build::<f32>(0).unwrap();
    assert!(matches!(
        target.soft_update_from(&other, 0.1),
        Err(NetError::LayoutMismatch { .. })
    ));
}

#[test]
fn adam_matches_the_reference_update_and_clips() {
    let mut net = LinearNet::<f64>::new(2, 1, 0).unwrap();
    let cfg = AdamConfig {
        lr: 0.1,
        ..Default::default()
    };
    let mut adam = cfg.build::<f64>(net.num_params()).unwrap();
    let g = [0.5, -2.0, 4.0];
    let th0 = net.params().as_slice().to_vec();
    adam.step(net.params_mut(), &g).unwrap();
    // First step: m̂ = g, v̂ = g², so Δθ = −lr·g/(|g| + eps) = −lr·sign(g).
    for ((t, t0), gi) in net.params().as_slice().iter().zip(&th0).zip(&g) {
        let want = t0 - 0.1 * gi / (gi.abs() + 1e-8);
        assert!((t - want).abs() < 1e-12, "{t} vs {want}");
    }
    // Clipping: the returned norm is the raw one, the step uses the clipped gradient.
    let mut a2 = AdamConfig {
        lr: 0.1,
        max_grad_norm: Some(1.0),
        ..Default::default()
    }
    .build::<f64>(3)
    .unwrap();
    let mut n2 = LinearNet::<f64>::new(2, 1, 0).unwrap();
    let norm = a2.step(n2.params_mut(), &g).unwrap();
    assert!((norm - (0.25f64 + 4.0 + 16.0).sqrt()).abs() < 1e-12);
    assert!(a2.step(n2.params_mut(), &[1.0]).is_err());
    assert!(AdamConfig {
        lr: -1.0,
        ..Default::default()
    }
    .build::<f32>(3)
    .is_err());
    assert!(AdamConfig {
        beta1: 1.0,
        ..Default::default()
    }
    .build::<f32>(3)
    .is_err());
}

#[test]
fn adam_on_taped_gradients_fits_a_linear_target() {
    use dfdx::prelude::*;
    // Regress y = 2·x0 − x1 + 0.5 with a LinearNet: MSE through dfdx ops + our Adam.
    let dev = Cpu::default();
    let mut net = LinearNet::<f32>::new(2, 1, 3).unwrap();
    let mut adam = vt_nets::AdamConfig {
        lr: 0.05,
        ..Default::default()
    }
    .build::<f32>(net.num_params())
    .unwrap();
    let xs: Vec<f32> = (0..64).map(|i| ((i as f32) * 0.77).sin()).collect();
    let ys: Vec<f32> = xs.chunks(2).map(|c| 2.0 * c[0] - c[1] + 0.5).collect();
    let x = batch_from_slice(&dev, &xs, 32, 2).unwrap();
    let y = batch_from_slice(&dev, &ys, 32, 1).unwrap();
    let mut last = f32::MAX;
    for _ in 0..400 {
        let pred = net.forward_taped(taped(&x)).unwrap();
        let loss = (pred - y.clone()).square().mean();
        last = loss.array();
        let mut grads = loss.backward();
        adam.step_from(net.params_mut(), &mut grads).unwrap();
    }
    assert!(last < 1e-4, "final loss {last}");
    let p = net.params().as_slice();
    assert!(
        (p[0] - 2.0).abs() < 0.02 && (p[1] + 1.0).abs() < 0.02 && (p[2] - 0.5).abs() < 0.02,
        "{p:?}"
    );
}

#[test]
fn configs_round_trip_through_toml_with_documented_defaults() {
    let f = FusionActorConfig::default();
    let s = toml::to_string(&f).unwrap();
    assert_eq!(toml::from_str::<FusionActorConfig>(&s).unwrap(), f);
    // Partial configs take defaults; unknown fields are errors.
    let p: FusionActorConfig =
        toml::from_str("visual_dim = 13\ntactile_gate = \"input_column\"").unwrap();
    assert_eq!(
        (p.visual_dim, p.tactile_gate, p.d_model),
        (13, TactileGate::InputColumn, 16)
    );
    assert!(toml::from_str::<FusionActorConfig>("visual_dims = 13").is_err());
    let c: CriticConfig = toml::from_str("obs_dim = 150").unwrap();
    assert_eq!(
        (c.obs_dim, c.act_dim, c.hidden.clone()),
        (150, 30, vec![256, 256])
    );
    let _: AdamConfig = toml::from_str("lr = 3e-4\nmax_grad_norm = 0.5").unwrap();
    let _: GaussianPolicyConfig = toml::from_str("obs_dim = 10\nact_dim = 3").unwrap();
}

#[test]
fn orthogonal_init_is_orthogonal_with_zero_biases() {
    // CleanRL's `layer_init`: orthogonal weights times the gain, zero biases. PyTorch's weight is
    // (out, in) = the transpose of ours; here (in 6, out 4): the 4 columns are orthogonal with
    // norm = gain (the 6-vector rows of PyTorch's (4, 6) matrix).
    let cfg = MlpConfig {
        in_dim: 6,
        out_dim: 1,
        hidden: vec![4],
        init: WeightInit::Orthogonal {
            gain: 2.0,
            output_gain: 0.5,
        },
        ..Default::default()
    };
    let net = cfg.build::<f64>(5).unwrap();
    let p = net.params().as_slice();
    let w = |r: usize, c: usize| p[r * 4 + c];
    for i in 0..4 {
        for j in 0..4 {
            let d: f64 = (0..6).map(|k| w(k, i) * w(k, j)).sum();
            let want = if i == j { 4.0 } else { 0.0 };
            assert!((d - want).abs() < 1e-9, "{i},{j}: {d}");
        }
    }
    assert!(p[24..28].iter().all(|b| *b == 0.0));
    // The last layer (4 → 1): one unit vector times 0.5.
    let last: f64 = p[28..32].iter().map(|v| v * v).sum();
    assert!((last - 0.25).abs() < 1e-12, "{last}");
    assert_eq!(p[32], 0.0);
    // Seeded.
    assert_eq!(cfg.build::<f64>(5).unwrap().params().as_slice(), p);
    assert!(MlpConfig {
        init: WeightInit::Orthogonal {
            gain: f64::NAN,
            output_gain: 1.0
        },
        ..cfg
    }
    .build::<f64>(1)
    .is_err());
}

#[test]
fn joint_gradient_clipping_is_pytorchs() {
    let mut a = vec![3.0f32, 0.0];
    let mut b = vec![4.0f32];
    let n = clip_grad_norm(&mut [&mut a, &mut b], 1.0);
    assert!((n - 5.0).abs() < 1e-12);
    let c = (1.0 / (5.0 + 1e-6)) as f32;
    assert_eq!(a, vec![3.0 * c, 0.0]);
    assert_eq!(b, vec![4.0 * c]);
    // Below the limit nothing changes.
    let n = clip_grad_norm(&mut [&mut a, &mut b], 10.0);
    assert!((n - 1.0).abs() < 1e-5);
    assert_eq!(b, vec![4.0 * c]);
    // Adam's state round-trips through state/restore.
    let mut adam = AdamConfig::default().build::<f32>(3).unwrap();
    let mut p = LinearNet::<f32>::new(2, 1, 0).unwrap();
    adam.step(p.params_mut(), &[0.1, -0.2, 0.3]).unwrap();
    let (m, v, t) = adam.state();
    let (m, v) = (m.to_vec(), v.to_vec());
    let mut other = AdamConfig::default().build::<f32>(3).unwrap();
    other.restore(&m, &v, t).unwrap();
    assert_eq!(other.state(), (&m[..], &v[..], 1));
    assert!(other.restore(&m[..2], &v, t).is_err());
}
