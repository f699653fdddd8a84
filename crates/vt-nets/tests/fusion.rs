//! The fusion actor: finite-difference gradients on every parameter tensor (f64), the tactile
//! switch, sizes, and the matched MLP.

use dfdx::prelude::Backward;
use vt_nets::*;

fn small(gate: TactileGate) -> FusionActorConfig {
    FusionActorConfig {
        visual_dim: 5,
        tactile_dim: 3,
        act_dim: 2,
        d_model: 4,
        heads: 2,
        ffn_hidden: 6,
        self_layers: 1,
        head_hidden: vec![5],
        activation: Activation::Relu,
        tactile_gate: gate,
        ln_eps: 1e-5,
        output_init_bound: 0.5,
    }
}

fn inputs(cfg: &FusionActorConfig, batch: usize, gates: &[f64]) -> Vec<f64> {
    let w = cfg.in_dim();
    let mut x: Vec<f64> = (0..batch * w)
        .map(|i| ((i as f64) * 0.731 + 0.2).sin())
        .collect();
    if cfg.tactile_gate == TactileGate::InputColumn {
        for r in 0..batch {
            x[r * w + w - 1] = gates[r % gates.len()];
        }
    }
    x
}

#[test]
fn fusion_gradients_match_finite_differences_on_every_tensor() {
    for (seed, gate) in [TactileGate::Always, TactileGate::InputColumn]
        .into_iter()
        .enumerate()
    {
        let cfg = small(gate);
        let mut net = cfg.build::<f64>(seed as u64).unwrap();
        assert_eq!(net.num_params(), cfg.num_params());
        let x = inputs(&cfg, 4, &[0.9, 0.3, 0.6, 0.5]);
        check_network(&mut net, 4, 6, 11, Some(&x)).unwrap();
        // Batches of 8 and more take the sample-lane attention kernels; check_network also
        // compares them with the per-sample path (`act`, row by row).
        let x = inputs(&cfg, 11, &[0.9, 0.3, 0.6, 0.5, 0.2]);
        check_network(&mut net, 11, 6, 13, Some(&x)).unwrap();
    }
    // Two self-attention layers and no feed-forward sublayer.
    let cfg = FusionActorConfig {
        self_layers: 2,
        ffn_hidden: 0,
        head_hidden: vec![],
        ..small(TactileGate::Always)
    };
    let mut net = cfg.build::<f64>(5).unwrap();
    assert_eq!(net.num_params(), cfg.num_params());
    check_network(&mut net, 3, 6, 12, Some(&inputs(&cfg, 3, &[1.0]))).unwrap();
}

#[test]
fn both_encoders_get_gradient_through_cross_attention() {
    // The dfdx MultiHeadAttention pitfall: keys/values entering without a tape. Check the
    // tactile tokeniser's gradient is non-zero and equals finite differences even when only the
    // VISUAL half of the head input matters (tactile reaches it only as keys/values).
    let cfg = small(TactileGate::Always);
    let net = cfg.build::<f64>(3).unwrap();
    let x = inputs(&cfg, 2, &[1.0]);
    let dev = dfdx::tensor::Cpu::default();
    let xb = batch_from_slice(&dev, &x, 2, cfg.in_dim()).unwrap();
    let y = net.forward_taped(taped(&xb)).unwrap();
    let loss = weighted_sum(y, &[1.0, -0.5, 0.25, 0.75]).unwrap();
    let mut grads = loss.backward();
    let g = net.params().grads(&mut grads).unwrap().to_vec();
    for name in [
        "tactile_tokens.weight",
        "visual_tokens.weight",
        "tactile_self.0.attn.in_proj_weight",
        "visual_self.0.attn.in_proj_weight",
    ] {
        let s = net.params().spec(name).unwrap();
        let n: f64 = g[s.range()].iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(n > 1e-6, "{name} has gradient norm {n}");
    }
}

#[test]
fn tactile_gate_masks_the_tactile_stream() {
    let cfg = small(TactileGate::InputColumn);
    let net = cfg.build::<f32>(4).unwrap();
    let w = cfg.in_dim();
    let mut x: Vec<f32> = (0..w).map(|i| (i as f32 * 0.3).cos()).collect();
    let mut y0 = vec![0.0; 2];
    let mut y1 = vec![0.0; 2];
    // Gate 0: tactile values are irrelevant.
    x[w - 1] = 0.0;
    net.act(&x, &mut y0).unwrap();
    x[5] += 3.0;
    x[6] -= 2.0;
    net.act(&x, &mut y1).unwrap();
    assert_eq!(y0, y1);
    // Gate 1: they matter.
    x[w - 1] = 1.0;
    net.act(&x, &mut y0).unwrap();
    x[5] -= 3.0;
    net.act(&x, &mut y1).unwrap();
    assert_ne!(y0, y1);
    // `Off` equals gate 0 with the same parameters.
    let off = FusionActorConfig {
        tactile_gate: TactileGate::Off,
        ..cfg.clone()
    }
    .build::<f32>(4)
    .unwrap();
    let mut yo = vec![0.0; 2];
    off.act(&x[..w - 1], &mut yo).unwrap();
    x[w - 1] = 0.0;
    net.act(&x, &mut y0).unwrap();
    assert_eq!(yo, y0);
}

#[test]
fn per_finger_sizes_build_and_run() {
    // thumb/little: 5 own + 4 adjacent; index/ring: 4 + 9; middle: 4 + 8; plus 3-D + scalar distance.
    for (own, adj, links) in [(5, 4, 4), (4, 9, 4), (4, 8, 4), (4, 9, 4), (5, 4, 4)] {
        let cfg = FusionActorConfig {
            visual_dim: own + adj + 4,
            tactile_dim: links,
            act_dim: own,
            ..Default::default()
        };
        let net: Box<dyn Network> = Box::new(cfg.build::<f32>(1).unwrap());
        let x = vec![0.1f32; net.in_dim()];
        let mut a = vec![0.0f32; own];
        net.act(&x, &mut a).unwrap();
        assert!(a.iter().all(|v| v.is_finite() && v.abs() <= 1.0));
        assert!(net.act(&x[1..], &mut a).is_err());
    }
}

#[test]
fn bad_configs_are_errors() {
    for cfg in [
        FusionActorConfig {
            heads: 3,
            ..Default::default()
        },
        FusionActorConfig {
            tactile_dim: 0,
            ..Default::default()
        },
        FusionActorConfig {
            d_model: 0,
            ..Default::default()
        },
        FusionActorConfig {
            ln_eps: 0.0,
            ..Default::default()
        },
    ] {
        assert!(
            matches!(cfg.build::<f32>(0), Err(NetError::BadConfig { .. })),
            "{cfg:?}"
        );
    }
}

#[test]
fn matched_mlp_is_within_ten_percent_and_takes_the_same_input() {
    for gate in [TactileGate::Always, TactileGate::InputColumn] {
        let f = FusionActorConfig {
            tactile_gate: gate,
            ..Default::default()
        };
        let m = matched_mlp_config(&f);
        let (pf, pm) = (
            f.build::<f32>(0).unwrap().num_params(),
            m.build::<f32>(0).unwrap().num_params(),
        );
        let rel = (pm as f64 - pf as f64).abs() / pf as f64;
        assert!(rel <= 0.10, "fusion {pf} vs mlp {pm}");
        assert_eq!(m.in_dim, f.in_dim());
        assert_eq!(m.out_dim, f.act_dim);
    }
}

#[test]
fn same_seed_same_network_bitwise() {
    let a = FusionActorConfig::default().build::<f32>(42).unwrap();
    let b = FusionActorConfig::default().build::<f32>(42).unwrap();
    let c = FusionActorConfig::default().build::<f32>(43).unwrap();
    assert_eq!(a.params().as_slice(), b.params().as_slice());
    assert_ne!(a.params().as_slice(), c.params().as_slice());
}

// Issue 12 item 3: the sample-lane attention kernels work in tiles of 64 samples. Batches that
// span several tiles, with a last tile below the lane path's minimum of 8, must give the same
// forward values as acting sample by sample, and the gradients must still match finite
// differences (across a tile boundary, with the tactile gate in use).

#[test]
fn batches_spanning_several_tiles_match_per_sample_acting() {
    // 130 = 64 + 64 + 2: two full tiles and a tail below the lane minimum.
    for batch in [64, 65, 130] {
        let c = FusionActorConfig::default();
        let net = c.build::<f32>(7).unwrap();
        let x: Vec<f32> = (0..batch * c.in_dim())
            .map(|i| ((i as f32) * 0.013 + 0.3).sin())
            .collect();
        let mut y = vec![0.0f32; batch * c.act_dim];
        net.forward_into(&x, batch, &mut y).unwrap();
        let (i, o) = (c.in_dim(), c.act_dim);
        let mut y1 = vec![0.0f32; o];
        for r in 0..batch {
            net.act(&x[r * i..(r + 1) * i], &mut y1).unwrap();
            for (a, b) in y1.iter().zip(&y[r * o..(r + 1) * o]) {
                assert!((a - b).abs() <= 1e-5, "batch {batch}, row {r}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn gradients_across_tile_boundaries_match_finite_differences() {
    let c = small(TactileGate::InputColumn);
    let mut net = c.build::<f64>(3).unwrap();
    let gates: Vec<f64> = (0..7).map(|k| 0.1 + 0.8 * k as f64 / 6.0).collect();
    let x = inputs(&c, 70, &gates);
    check_network(&mut net, 70, 4, 17, Some(&x)).unwrap();
}

/// The networks' `Network::flops_per_sample` is their config's count, so a learner summing
/// them (MADDPG's `update_flops`) sums what the FLOP table of the README says.
#[test]
fn networks_report_their_configs_flop_counts() {
    use vt_nets::{FusionActorConfig, MlpConfig, Network};
    let m = MlpConfig {
        in_dim: 21,
        hidden: vec![92, 92],
        out_dim: 4,
        ..MlpConfig::default()
    };
    let net = m.build::<f32>(0).unwrap();
    assert_eq!(net.flops_per_sample(), Some(m.flops_per_sample()));
    assert_eq!(
        m.flops_per_sample().forward_matmul,
        2 * (21 * 92 + 92 * 92 + 92 * 4)
    );
    let f = FusionActorConfig::default();
    let actor = f.build::<f32>(0).unwrap();
    assert_eq!(actor.flops_per_sample(), Some(f.flops_per_sample()));
}

/// The tiles of a batch run as rayon tasks (`fusion.rs`, `TILE`): outputs, input gradients and
/// the accumulated parameter gradient must be bitwise the same on pools of 1, 2 and 3 threads,
/// and the parameter gradient of the whole batch must be the sum of its tiles' gradients (a
/// tile dropped, counted twice or read at the wrong rows fails).
#[test]
fn tiled_training_is_the_same_on_any_number_of_threads() {
    let c = FusionActorConfig::default();
    let (i, o) = (c.in_dim(), c.act_dim);
    let batch = 200; // 64 + 64 + 64 + 8
    let x: Vec<f32> = (0..batch * i)
        .map(|k| ((k as f32) * 0.017 + 0.1).sin())
        .collect();
    let dy: Vec<f32> = (0..batch * o)
        .map(|k| ((k as f32) * 0.29 + 0.4).cos() / batch as f32)
        .collect();
    let train = |rows: std::ops::Range<usize>, g0: f32| {
        let mut net = c.build::<f32>(5).unwrap();
        let b = rows.len();
        let mut y = vec![0.0f32; b * o];
        net.forward_train(&x[rows.start * i..rows.end * i], b, &mut y)
            .unwrap();
        let mut g = vec![g0; net.num_params()];
        let mut dx = vec![0.0f32; b * i];
        net.backward(
            &dy[rows.start * o..rows.end * o],
            Some(&mut g),
            Some(&mut dx),
        )
        .unwrap();
        let mut yi = vec![0.0f32; b * o];
        net.forward_into(&x[rows.start * i..rows.end * i], b, &mut yi)
            .unwrap();
        assert_eq!(y, yi, "forward_train and forward_into differ");
        (y, g, dx)
    };
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| train(0..batch, 1e-3))
    };
    let one = on(1);
    assert!(one.1.iter().all(|g| g.is_finite()));
    assert_eq!(one, on(2), "1 vs 2 threads");
    assert_eq!(one, on(3), "1 vs 3 threads");
    // The whole batch's gradient (on top of the 1e-3 it started from: backward accumulates,
    // and row by row, so a larger start would round each row's term to its ulp) is its tiles'
    // sum.
    let mut sum = vec![0.0f64; one.1.len()];
    for r0 in (0..batch).step_by(64) {
        let (_, g, _) = train(r0..(r0 + 64).min(batch), 0.0);
        for (s, g) in sum.iter_mut().zip(&g) {
            *s += *g as f64;
        }
    }
    let scale = sum.iter().fold(0.0f64, |m, s| m.max(s.abs()));
    assert!(scale > 1e-4, "no gradient: {scale}");
    for (k, (s, g)) in sum.iter().zip(&one.1).enumerate() {
        let d = (*g as f64 - 1e-3 - s).abs();
        assert!(d <= 1e-5 * scale + 1e-7, "param {k}: {g} - 1e-3 vs {s}");
    }
}
