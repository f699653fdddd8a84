//! Replay-buffer properties, GAE against a hand-computed case, noise schedule.

#![allow(clippy::needless_range_loop)]

use proptest::prelude::*;
use rand::SeedableRng;
use vt_marl::{gae, NoiseConfig, NoiseKind, ReplayBuffer};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn sampling_never_out_of_range(cap in 1usize..64, pushes in 1usize..200, batch in 1usize..128, seed in 0u64..1000) {
        let mut rb = ReplayBuffer::new(cap, &[2, 1], seed).unwrap();
        for i in 0..pushes {
            rb.push(&[&[i as f32, -(i as f32)], &[1.0]]).unwrap();
        }
        let mut idx = Vec::new();
        rb.sample_indices(batch, &mut idx);
        prop_assert_eq!(idx.len(), batch);
        prop_assert_eq!(rb.len(), pushes.min(cap));
        let mut out = vec![0.0; batch * 2];
        rb.gather(0, &idx, &mut out).unwrap();
        for (k, &i) in idx.iter().enumerate() {
            prop_assert!(i < rb.len());
            // Only pushed values are ever sampled (never the zero-initialised tail).
            let v = out[2 * k];
            prop_assert!(v >= 0.0 && (v as usize) < pushes && out[2 * k + 1] == -v);
        }
    }

    #[test]
    fn wrap_around_keeps_the_newest(cap in 1usize..50, pushes in 1usize..300) {
        let mut rb = ReplayBuffer::new(cap, &[1], 0).unwrap();
        for i in 0..pushes {
            rb.push(&[&[i as f32]]).unwrap();
        }
        let mut stored: Vec<usize> = (0..rb.len()).map(|s| rb.get(0, s)[0] as usize).collect();
        stored.sort();
        let expected: Vec<usize> = (pushes.saturating_sub(cap)..pushes).collect();
        prop_assert_eq!(stored, expected);
    }
}

#[test]
fn sampling_is_seeded_and_covers_the_buffer() {
    let fill = |seed| {
        let mut rb = ReplayBuffer::new(10, &[1], seed).unwrap();
        for i in 0..10 {
            rb.push(&[&[i as f32]]).unwrap();
        }
        let mut idx = Vec::new();
        rb.sample_indices(1000, &mut idx);
        idx
    };
    assert_eq!(fill(7), fill(7));
    assert_ne!(fill(7), fill(8));
    let idx = fill(7);
    for s in 0..10 {
        let c = idx.iter().filter(|&&i| i == s).count();
        assert!((60..=140).contains(&c), "slot {s} drawn {c} times of 1000");
    }
    assert!(ReplayBuffer::new(0, &[1], 0).is_err());
    assert!(ReplayBuffer::new(5, &[1], 0)
        .unwrap()
        .push(&[&[1.0, 2.0]])
        .is_err());
}

#[test]
fn gae_matches_a_hand_computed_case() {
    // One env, 4 steps, γ = 0.9, λ = 0.8. Step 1 is truncated (bootstrap from V(final) = 2.0),
    // step 3 ends the rollout (bootstrap from V = 4.0). No termination.
    let (g, l) = (0.9f32, 0.8f32);
    let r = [1.0, 2.0, 0.5, -1.0];
    let v = [0.5, 1.0, 1.5, 2.5];
    let nv = [1.0, 2.0, 2.5, 4.0];
    let term = [false; 4];
    let end = [false, true, false, false];
    let mut adv = [0.0; 4];
    let mut ret = [0.0; 4];
    gae(1, &r, &v, &nv, &term, &end, g, l, &mut adv, &mut ret).unwrap();
    // δ = r + γ nv − v
    let d = [
        1.0 + 0.9 * 1.0 - 0.5,
        2.0 + 0.9 * 2.0 - 1.0,
        0.5 + 0.9 * 2.5 - 1.5,
        -1.0 + 0.9 * 4.0 - 2.5,
    ];
    let a3 = d[3];
    let a2 = d[2] + 0.72 * a3;
    let a1 = d[1]; // episode ended at step 1: trace cut
    let a0 = d[0] + 0.72 * a1;
    for (x, y) in adv.iter().zip([a0, a1, a2, a3]) {
        assert!((x - y).abs() < 1e-6, "{adv:?}");
    }
    for i in 0..4 {
        assert!((ret[i] - (adv[i] + v[i])).abs() < 1e-6);
    }
    // Termination zeroes the bootstrap.
    let term = [false, true, false, false];
    gae(1, &r, &v, &nv, &term, &end, g, l, &mut adv, &mut ret).unwrap();
    assert!((adv[1] - (2.0 - 1.0)).abs() < 1e-6);
    // Two interleaved envs are independent.
    let r2 = [1.0, 10.0, 2.0, 20.0];
    let mut adv2 = [0.0; 4];
    let mut ret2 = [0.0; 4];
    gae(
        2,
        &r2,
        &[0.0; 4],
        &[0.0; 4],
        &[false; 4],
        &[false; 4],
        1.0,
        1.0,
        &mut adv2,
        &mut ret2,
    )
    .unwrap();
    assert_eq!(adv2, [3.0, 30.0, 2.0, 20.0]);
    assert!(gae(
        3,
        &r2,
        &[0.0; 4],
        &[0.0; 4],
        &[false; 4],
        &[false; 4],
        1.0,
        1.0,
        &mut adv2,
        &mut ret2
    )
    .is_err());
}

#[test]
fn noise_decays_linearly_and_ou_is_reset() {
    let mut n = NoiseConfig {
        std_start: 1.0,
        std_end: 0.1,
        decay_steps: 10,
        ..Default::default()
    }
    .build(2)
    .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut a = [0.0f32; 2];
    assert_eq!(n.std(), 1.0);
    for _ in 0..5 {
        n.add(&mut rng, &mut a);
    }
    assert!((n.std() - 0.55).abs() < 1e-6);
    for _ in 0..20 {
        n.add(&mut rng, &mut a);
    }
    assert!((n.std() - 0.1).abs() < 1e-6);
    let mut ou = NoiseConfig {
        kind: NoiseKind::OrnsteinUhlenbeck,
        ..Default::default()
    }
    .build(1)
    .unwrap();
    for _ in 0..10 {
        ou.add(&mut rng, &mut [0.0]);
    }
    assert!(ou.x[0] != 0.0);
    ou.reset();
    assert_eq!(ou.x[0], 0.0);
    assert!(NoiseConfig {
        std_start: -1.0,
        ..Default::default()
    }
    .build(1)
    .is_err());
}
