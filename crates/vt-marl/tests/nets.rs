//! The networks the learners build (all vt-nets): their initialisation follows the reference
//! implementations (mjrl's 0.01-scaled last layer, CleanRL's orthogonal layers), they pass
//! vt-nets' network check on the tape-free training path the learners use, and NPG's conjugate
//! gradient solves the damped Fisher system of a policy.

use vt_marl::{cg_solve, Env, EnvSpec, Npg, NpgConfig, PendulumConfig, Ppo, PpoConfig};
use vt_nets::Network;

fn pendulum() -> EnvSpec {
    PendulumConfig::default().build().unwrap().spec().clone()
}

#[test]
fn npg_policy_is_mjrls_and_ppo_policy_is_cleanrls() {
    let spec = pendulum();
    // mjrl: PyTorch default init, last layer ×0.01 → U(±0.01/√64) for a [64, 64] policy.
    let npg = Npg::policy_config(&NpgConfig::default(), &spec)
        .build::<f32>(1)
        .unwrap();
    let p = npg.params();
    let bound = 0.01 / 8.0;
    for name in ["mean.layers.2.weight", "mean.layers.2.bias"] {
        let s = p.spec(name).unwrap();
        let v = &p.as_slice()[s.range()];
        assert!(v.iter().all(|x| x.abs() <= bound), "{name}");
        assert!(v.iter().any(|x| x.abs() > bound / 10.0), "{name} all ~0");
    }
    assert_eq!(npg.log_std(), vec![0.0]);
    // CleanRL: orthogonal, output gain 0.01, zero biases: ‖W_out‖ = 0.01 for one action.
    let ppo = Ppo::policy_config(&PpoConfig::default(), &spec)
        .build::<f32>(1)
        .unwrap();
    let p = ppo.params();
    let s = p.spec("mean.layers.2.weight").unwrap();
    let n2: f32 = p.as_slice()[s.range()].iter().map(|x| x * x).sum();
    assert!((n2.sqrt() - 0.01).abs() < 1e-5, "{}", n2.sqrt());
    for l in 0..3 {
        let s = p.spec(&format!("mean.layers.{l}.bias")).unwrap();
        assert!(p.as_slice()[s.range()].iter().all(|b| *b == 0.0));
    }
}

/// In f64 (f32 finite differences through ReLU kinks and layer norms are too coarse). MADDPG's
/// default actors and critics are vt-nets MLPs and the fusion actor, checked by vt-nets' tests.
#[test]
fn learner_networks_pass_the_network_check() {
    let spec = pendulum();
    let small = NpgConfig {
        hidden: vec![6],
        ..Default::default()
    };
    let mut nets: Vec<Box<dyn Network<f64>>> = vec![
        Box::new(Npg::policy_config(&small, &spec).build::<f64>(2).unwrap()),
        Box::new(
            Ppo::policy_config(
                &PpoConfig {
                    hidden: vec![5],
                    ..Default::default()
                },
                &spec,
            )
            .build::<f64>(3)
            .unwrap(),
        ),
    ];
    for n in nets.iter_mut() {
        vt_nets::check_network(n.as_mut(), 3, 6, 7, None)
            .unwrap_or_else(|e| panic!("{}: {e}", n.kind()));
    }
}

#[test]
fn cg_solves_the_damped_fisher_system_of_a_policy() {
    let spec = pendulum();
    let mut pol = Npg::policy_config(
        &NpgConfig {
            hidden: vec![3],
            ..Default::default()
        },
        &spec,
    )
    .build::<f64>(9)
    .unwrap();
    // Larger output weights than mjrl's so the Fisher is not nearly singular.
    let th: Vec<f64> = pol
        .params()
        .as_slice()
        .iter()
        .enumerate()
        .map(|(i, v)| v + ((i * 7 % 5) as f64 - 2.0) * 0.3)
        .collect();
    pol.params_mut().set(&th).unwrap();
    let n = 5;
    let obs: Vec<f64> = (0..n * 3)
        .map(|i| ((i * 7 % 5) as f64 - 2.0) / 1.5)
        .collect();
    let d = pol.num_params();
    let g: Vec<f32> = (0..d).map(|i| ((i * 3 % 7) as f32 - 3.0) / 3.0).collect();
    let damping = 1e-2;
    let fvp = |v: &[f32], out: &mut [f32]| -> vt_marl::Result<()> {
        let v64: Vec<f64> = v.iter().map(|x| *x as f64).collect();
        let mut o = vec![0.0f64; d];
        pol.fisher_vector_product(&obs, n, &v64, &mut o)?;
        for ((a, b), x) in out.iter_mut().zip(&o).zip(&v64) {
            *a = (b + damping * x) as f32;
        }
        Ok(())
    };
    let x = cg_solve(fvp, &g, &vec![0.0; d], 200).unwrap();
    let mut fx = vec![0.0f32; d];
    fvp(&x, &mut fx).unwrap();
    for i in 0..d {
        assert!(
            (fx[i] - g[i]).abs() < 1e-3,
            "residual at {i}: {} vs {}",
            fx[i],
            g[i]
        );
    }
}
