//! Issue 12 item 3: the sample-lane attention kernels work in tiles of 64 samples. Batches that
//! span several tiles, with a last tile below the lane path's minimum of 8, must give the same
//! forward values as acting sample by sample, and the gradients must still match finite
//! differences (across a tile boundary, with the tactile gate in use).

use vt_nets::*;

fn cfg(gate: TactileGate) -> FusionActorConfig {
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

fn inputs(cfg: &FusionActorConfig, batch: usize) -> Vec<f64> {
    let w = cfg.in_dim();
    let mut x: Vec<f64> = (0..batch * w)
        .map(|i| ((i as f64) * 0.417 + 0.3).sin())
        .collect();
    if cfg.tactile_gate == TactileGate::InputColumn {
        for r in 0..batch {
            x[r * w + w - 1] = 0.1 + 0.8 * ((r % 7) as f64) / 6.0;
        }
    }
    x
}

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
    let c = cfg(TactileGate::InputColumn);
    let mut net = c.build::<f64>(3).unwrap();
    let x = inputs(&c, 70);
    check_network(&mut net, 70, 4, 17, Some(&x)).unwrap();
}
