//! The Gaussian policy: sampling, log-probabilities and their gradients, entropy, KL, and the
//! exact Fisher-vector product.

use dfdx::prelude::*;
use rand::SeedableRng;
use vt_nets::*;

fn policy() -> GaussianPolicy<f64> {
    let mut g = GaussianPolicyConfig {
        obs_dim: 3,
        act_dim: 2,
        hidden: vec![4],
        output_init_bound: 0.5,
        ..Default::default()
    }
    .build::<f64>(1)
    .unwrap();
    // Distinct σ per action.
    let off = g.log_std_offset();
    let mut th = g.params().as_slice().to_vec();
    th[off] = -0.4;
    th[off + 1] = 0.3;
    g.params_mut().set(&th).unwrap();
    g
}

fn data() -> (Vec<f64>, Vec<f64>) {
    let obs: Vec<f64> = (0..15).map(|i| ((i as f64) * 0.61).sin()).collect();
    let act: Vec<f64> = (0..10).map(|i| ((i as f64) * 1.3).cos()).collect();
    (obs, act)
}

#[test]
fn log_prob_matches_the_normal_density_and_its_gradient_matches_finite_differences() {
    let g = policy();
    let (obs, act) = data();
    let mut lp = vec![0.0; 5];
    g.log_prob_into(&obs, &act, 5, &mut lp).unwrap();
    let mut mean = vec![0.0; 10];
    g.forward_into(&obs, 5, &mut mean).unwrap();
    let ls = g.log_std();
    for r in 0..5 {
        let mut want = 0.0;
        for j in 0..2 {
            let s = ls[j].exp();
            want += -0.5 * ((act[r * 2 + j] - mean[r * 2 + j]) / s).powi(2)
                - s.ln()
                - 0.5 * (2.0 * std::f64::consts::PI).ln();
        }
        assert!((lp[r] - want).abs() < 1e-12);
    }
    // d/dθ Σ_r w_r log π(a_r|s_r) by the tape vs central differences, every parameter.
    let w = [0.3, -1.0, 0.5, 0.8, -0.2];
    let dev = Cpu::default();
    let ob = batch_from_slice(&dev, &obs, 5, 3).unwrap();
    let t = g.log_prob_taped(taped(&ob), &act).unwrap();
    let lpt = t.as_vec();
    for r in 0..5 {
        assert!((lpt[r] - lp[r]).abs() < 1e-12);
    }
    let loss = (t * dev.tensor_from_vec(w.to_vec(), (5,))).sum();
    let mut grads = loss.backward();
    let grad = g.params().grads(&mut grads).unwrap().to_vec();
    let f = |g: &GaussianPolicy<f64>| {
        let mut lp = vec![0.0; 5];
        g.log_prob_into(&obs, &act, 5, &mut lp).unwrap();
        lp.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>()
    };
    let th = g.params().as_slice().to_vec();
    let mut probe = g.clone();
    for k in 0..th.len() {
        let mut t = th.clone();
        t[k] += 1e-6;
        probe.params_mut().set(&t).unwrap();
        let fp = f(&probe);
        t[k] -= 2e-6;
        probe.params_mut().set(&t).unwrap();
        let fm = f(&probe);
        let fd = (fp - fm) / 2e-6;
        assert!(
            (fd - grad[k]).abs() < 1e-6 * (1.0 + fd.abs()),
            "θ[{k}]: {} vs {fd}",
            grad[k]
        );
    }
}

#[test]
fn entropy_and_its_gradient() {
    let g = policy();
    let want: f64 = g
        .log_std()
        .iter()
        .map(|l| l + 0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln())
        .sum();
    assert!((g.entropy() - want).abs() < 1e-12);
    let h = g.entropy_taped().unwrap();
    assert!((h.array() - want).abs() < 1e-12);
    let mut grads = h.backward();
    let grad = g.params().grads(&mut grads).unwrap();
    let off = g.log_std_offset();
    assert!(grad[..off].iter().all(|v| *v == 0.0));
    assert_eq!(&grad[off..], &[1.0, 1.0]);
}

#[test]
fn log_std_is_clamped_and_clamped_entries_get_no_gradient() {
    let mut g = policy();
    let off = g.log_std_offset();
    let mut th = g.params().as_slice().to_vec();
    th[off] = -10.0;
    g.params_mut().set(&th).unwrap();
    assert_eq!(g.log_std()[0], -3.0);
    let mut grads = g.entropy_taped().unwrap().backward();
    assert_eq!(g.params().grads(&mut grads).unwrap()[off], 0.0);
}

#[test]
fn sampling_is_seeded_and_has_the_right_moments() {
    let g = GaussianPolicyConfig {
        obs_dim: 2,
        act_dim: 2,
        init_log_std: -0.5,
        ..Default::default()
    }
    .build::<f64>(3)
    .unwrap();
    let obs = [0.2, -0.4];
    let mut mean = [0.0; 2];
    g.act(&obs, &mut mean).unwrap();
    let mut r1 = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut r2 = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let (mut a1, mut a2) = ([0.0; 2], [0.0; 2]);
    g.sample(&obs, &mut r1, &mut a1).unwrap();
    g.sample(&obs, &mut r2, &mut a2).unwrap();
    assert_eq!(a1, a2);
    let n = 20000;
    let (mut s, mut s2) = ([0.0; 2], [0.0; 2]);
    for _ in 0..n {
        g.sample(&obs, &mut r1, &mut a1).unwrap();
        for j in 0..2 {
            let z = a1[j] - mean[j];
            s[j] += z;
            s2[j] += z * z;
        }
    }
    let sd = (-0.5f64).exp();
    for j in 0..2 {
        assert!((s[j] / n as f64).abs() < 4.0 * sd / (n as f64).sqrt());
        assert!(((s2[j] / n as f64).sqrt() - sd).abs() < 0.02);
    }
}

#[test]
fn kl_is_zero_for_itself_and_matches_the_closed_form() {
    let g = policy();
    let (obs, _) = data();
    assert!(g.mean_kl(&g, &obs, 5).unwrap().abs() < 1e-15);
    let mut h = g.clone();
    let off = h.log_std_offset();
    let mut th = h.params().as_slice().to_vec();
    th[off] += 0.2;
    h.params_mut().set(&th).unwrap();
    // Same means, σ_new = σ_old·e^0.2 on action 0: KL = 0.2 + e^-0.4/2 − 1/2.
    let want = 0.2 + (-0.4f64).exp() / 2.0 - 0.5;
    assert!((h.mean_kl(&g, &obs, 5).unwrap() - want).abs() < 1e-12);
}

#[test]
fn fisher_vector_product_equals_the_explicit_fisher() {
    // F = (1/B) Σ_s J_sᵀ Σ⁻¹ J_s (+ 2I on log σ), built column by column from finite-difference
    // Jacobians of the mean, then compared to the fast product on random vectors.
    let g = policy();
    let (obs, _) = data();
    let n = g.num_params();
    let off = g.log_std_offset();
    let b = 5;
    let th = g.params().as_slice().to_vec();
    let mut probe = g.clone();
    let mut jac = vec![vec![0.0; b * 2]; n]; // jac[k] = ∂mean/∂θ_k, (B × A)
    for (k, col) in jac.iter_mut().enumerate() {
        let mut t = th.clone();
        t[k] += 1e-6;
        probe.params_mut().set(&t).unwrap();
        let mut mp = vec![0.0; b * 2];
        probe.forward_into(&obs, b, &mut mp).unwrap();
        t[k] -= 2e-6;
        probe.params_mut().set(&t).unwrap();
        let mut mm = vec![0.0; b * 2];
        probe.forward_into(&obs, b, &mut mm).unwrap();
        for i in 0..b * 2 {
            col[i] = (mp[i] - mm[i]) / 2e-6;
        }
    }
    let inv_var: Vec<f64> = g.log_std().iter().map(|l| (-2.0 * l).exp()).collect();
    let v: Vec<f64> = (0..n).map(|k| ((k as f64) * 0.9).sin()).collect();
    let mut want = vec![0.0; n];
    for k in 0..n {
        let mut s = 0.0;
        for (l, vl) in v.iter().enumerate() {
            let mut f = 0.0;
            for i in 0..b * 2 {
                f += jac[k][i] * inv_var[i % 2] * jac[l][i];
            }
            s += f * vl / b as f64;
        }
        want[k] = s;
    }
    want[off] += 2.0 * v[off];
    want[off + 1] += 2.0 * v[off + 1];
    let mut got = vec![0.0; n];
    g.fisher_vector_product(&obs, b, &v, &mut got).unwrap();
    for k in 0..n {
        assert!(
            (got[k] - want[k]).abs() < 1e-6 * (1.0 + want[k].abs()),
            "F v [{k}]: {} vs {}",
            got[k],
            want[k]
        );
    }
}

#[test]
fn tape_free_log_prob_path_matches_the_tape() {
    // The learners' path (log_prob_train → log_prob_backward + entropy_grad) against the
    // taped log-probability and entropy; log σ entry 1 pushed beyond its upper clamp gets no
    // gradient on either path, and clamp_log_std brings it back inside.
    let mut g = policy();
    let (obs, act) = data();
    let w = [0.3, -1.0, 0.5, 0.8, -0.2];
    let dev = Cpu::default();
    let ob = batch_from_slice(&dev, &obs, 5, 3).unwrap();
    for beyond in [false, true] {
        if beyond {
            let off = g.log_std_offset();
            let mut th = g.params().as_slice().to_vec();
            th[off + 1] = 1.7;
            g.params_mut().set(&th).unwrap();
        }
        let lp = g.log_prob_taped(taped(&ob), &act).unwrap();
        let wt = dev.tensor_from_vec(w.to_vec(), (5,));
        let loss = (lp * wt).sum() + g.entropy_taped().unwrap() * 0.25;
        let mut grads = loss.backward();
        let want = g.params().grads(&mut grads).unwrap().to_vec();
        let mut logp = vec![0.0; 5];
        g.log_prob_train(&obs, &act, 5, &mut logp).unwrap();
        let mut lp2 = vec![0.0; 5];
        g.log_prob_into(&obs, &act, 5, &mut lp2).unwrap();
        assert_eq!(logp, lp2);
        let mut grad = vec![0.0; g.num_params()];
        g.log_prob_backward(&act, &w, &mut grad).unwrap();
        g.entropy_grad(0.25, &mut grad).unwrap();
        for (k, (a, b)) in grad.iter().zip(&want).enumerate() {
            assert!((a - b).abs() < 1e-12, "[{k}] {a} vs {b}");
        }
        if beyond {
            assert_eq!(grad[g.log_std_offset() + 1], 0.0);
        }
    }
    g.clamp_log_std();
    let off = g.log_std_offset();
    assert_eq!(g.params().as_slice()[off + 1], 1.0);
    let mut ls = [0.0; 2];
    g.log_std_into(&mut ls).unwrap();
    assert_eq!(ls.to_vec(), g.log_std());
    assert!(g.log_prob_backward(&act[..4], &w, &mut [0.0; 3]).is_err());
}
