//! Every network through `check_network` (f64 finite differences on every parameter tensor).

use vt_nets::*;

#[test]
fn linear_net_conforms() {
    let mut n = LinearNet::<f64>::new(5, 3, 1).unwrap();
    check_network(&mut n, 4, 8, 7, None).unwrap();
}

#[test]
fn mlp_conforms_for_each_activation() {
    for (k, act) in [Activation::Relu, Activation::Tanh, Activation::Identity]
        .into_iter()
        .enumerate()
    {
        let cfg = MlpConfig {
            in_dim: 6,
            out_dim: 3,
            hidden: vec![7, 5],
            activation: act,
            output_activation: Activation::Tanh,
            output_init_bound: None,
            init: WeightInit::Torch,
        };
        let mut n = cfg.build::<f64>(k as u64).unwrap();
        check_network(&mut n, 5, 10, 3, None).unwrap();
    }
}

#[test]
fn heads_conform() {
    let mut a = ActorConfig {
        obs_dim: 5,
        act_dim: 2,
        hidden: vec![8, 8],
        ..Default::default()
    }
    .build::<f64>(2)
    .unwrap();
    check_network(&mut a, 4, 8, 1, None).unwrap();
    let mut c = CriticConfig {
        obs_dim: 7,
        act_dim: 3,
        hidden: vec![9, 6],
        output_init_bound: None,
        ..Default::default()
    }
    .build::<f64>(3)
    .unwrap();
    check_network(&mut c, 4, 8, 2, None).unwrap();
    let mut v = ValueConfig {
        obs_dim: 6,
        hidden: vec![5],
        ..Default::default()
    }
    .build::<f64>(4)
    .unwrap();
    check_network(&mut v, 4, 8, 3, None).unwrap();
    let mut g = GaussianPolicyConfig {
        obs_dim: 5,
        act_dim: 3,
        hidden: vec![6, 6],
        output_init_bound: 0.5,
        ..Default::default()
    }
    .build::<f64>(5)
    .unwrap();
    check_network(&mut g, 4, 8, 4, None).unwrap();
}

#[test]
fn f32_networks_conform_loosely() {
    let mut n = MlpConfig {
        in_dim: 4,
        out_dim: 2,
        hidden: vec![6],
        activation: Activation::Tanh,
        ..Default::default()
    }
    .build::<f32>(9)
    .unwrap();
    check_network(&mut n, 3, 6, 5, None).unwrap();
}

/// A network that drops its tape (the dfdx MultiHeadAttention pitfall): values are right,
/// gradients are zero. The conformance check must reject it.
#[derive(Debug, Clone)]
struct TapeDropper(LinearNet<f64>);

impl Network<f64> for TapeDropper {
    fn kind(&self) -> &'static str {
        "linear"
    }
    fn in_dim(&self) -> usize {
        self.0.in_dim()
    }
    fn out_dim(&self) -> usize {
        self.0.out_dim()
    }
    fn params(&self) -> &Params<f64> {
        self.0.params()
    }
    fn params_mut(&mut self) -> &mut Params<f64> {
        self.0.params_mut()
    }
    fn forward_taped(&self, x: TapedBatch<f64>) -> Result<TapedBatch<f64>> {
        use dfdx::prelude::*;
        let (x, tape) = x.split_tape();
        let y = self.0.forward(&x)?;
        Ok(y.put_tape(tape))
    }
    fn forward_into(&self, x: &[f64], batch: usize, out: &mut [f64]) -> Result<()> {
        self.0.forward_into(x, batch, out)
    }
    fn box_clone(&self) -> Box<dyn Network<f64>> {
        Box::new(self.clone())
    }
    fn forward_train(&mut self, x: &[f64], batch: usize, out: &mut [f64]) -> Result<()> {
        self.0.forward_train(x, batch, out)
    }
    fn backward(
        &mut self,
        dy: &[f64],
        grad: Option<&mut [f64]>,
        dx: Option<&mut [f64]>,
    ) -> Result<()> {
        self.0.backward(dy, grad, dx)
    }
}

#[test]
fn conformance_check_rejects_a_network_that_drops_its_tape() {
    let mut n = TapeDropper(LinearNet::new(4, 2, 1).unwrap());
    let err = check_network(&mut n, 3, 4, 1, None).unwrap_err();
    assert!(err.contains("gradient"), "{err}");
}

/// A network whose tape-free backward drops the input gradient (what a critic must pass on
/// to an actor): the conformance check must reject it.
#[derive(Debug, Clone)]
struct DxDropper(LinearNet<f64>);

impl Network<f64> for DxDropper {
    fn kind(&self) -> &'static str {
        "linear"
    }
    fn in_dim(&self) -> usize {
        self.0.in_dim()
    }
    fn out_dim(&self) -> usize {
        self.0.out_dim()
    }
    fn params(&self) -> &Params<f64> {
        self.0.params()
    }
    fn params_mut(&mut self) -> &mut Params<f64> {
        self.0.params_mut()
    }
    fn forward_taped(&self, x: TapedBatch<f64>) -> Result<TapedBatch<f64>> {
        self.0.forward_taped(x)
    }
    fn forward_into(&self, x: &[f64], batch: usize, out: &mut [f64]) -> Result<()> {
        self.0.forward_into(x, batch, out)
    }
    fn box_clone(&self) -> Box<dyn Network<f64>> {
        Box::new(self.clone())
    }
    fn forward_train(&mut self, x: &[f64], batch: usize, out: &mut [f64]) -> Result<()> {
        self.0.forward_train(x, batch, out)
    }
    fn backward(
        &mut self,
        dy: &[f64],
        grad: Option<&mut [f64]>,
        dx: Option<&mut [f64]>,
    ) -> Result<()> {
        self.0.backward(dy, grad, None)?;
        if let Some(d) = dx {
            d.fill(0.0);
        }
        Ok(())
    }
}

#[test]
fn conformance_check_rejects_a_backward_that_drops_the_input_gradient() {
    let mut n = DxDropper(LinearNet::new(4, 2, 1).unwrap());
    let err = check_network(&mut n, 3, 4, 1, None).unwrap_err();
    assert!(err.contains("input gradient"), "{err}");
}

#[test]
fn critic_gradient_reaches_the_actor_only_through_its_output() {
    use dfdx::prelude::*;
    // d/dθ of −mean Q(s, μθ(s)) by the tape vs finite differences in f64.
    let dev = Cpu::default();
    let actor = ActorConfig {
        obs_dim: 3,
        act_dim: 2,
        hidden: vec![5],
        output_init_bound: 0.5,
        ..Default::default()
    }
    .build::<f64>(1)
    .unwrap();
    let critic = CriticConfig {
        obs_dim: 3,
        act_dim: 2,
        hidden: vec![6],
        output_init_bound: None,
        ..Default::default()
    }
    .build::<f64>(2)
    .unwrap();
    let s: Vec<f64> = (0..12).map(|i| ((i as f64) * 0.37).sin()).collect();
    let sb = batch_from_slice(&dev, &s, 4, 3).unwrap();
    let loss_of = |actor: &Mlp<f64>| -> f64 {
        let mut a = vec![0.0; 8];
        actor.forward_into(&s, 4, &mut a).unwrap();
        let mut q = vec![0.0; 4];
        critic.q_into(&s, &a, 4, &mut q).unwrap();
        -q.iter().sum::<f64>() / 4.0
    };
    let a = actor.forward_taped(taped(&sb)).unwrap();
    let q = critic.q_taped(taped(&sb), a).unwrap();
    let loss = weighted_sum(q, &[-0.25; 4]).unwrap();
    let mut grads = loss.backward();
    let g = actor.params().grads(&mut grads).unwrap().to_vec();
    assert!(g.iter().any(|v| v.abs() > 1e-6));
    let theta = actor.params().as_slice().to_vec();
    let mut probe = actor.clone();
    for k in 0..theta.len() {
        let mut t = theta.clone();
        t[k] += 1e-6;
        probe.params_mut().set(&t).unwrap();
        let lp = loss_of(&probe);
        t[k] -= 2e-6;
        probe.params_mut().set(&t).unwrap();
        let lm = loss_of(&probe);
        let fd = (lp - lm) / 2e-6;
        assert!(
            (fd - g[k]).abs() <= 1e-6 + 1e-5 * fd.abs(),
            "param {k}: {} vs {fd}",
            g[k]
        );
    }
}

#[test]
fn misuse_of_shapes_is_a_typed_error() {
    use dfdx::prelude::*;
    let dev = Cpu::default();
    assert!(matches!(
        batch_from_slice(&dev, &[0.0f32; 5], 2, 3),
        Err(NetError::Shape { .. })
    ));
    let a = taped(&batch_from_slice(&dev, &[0.0f32; 6], 2, 3).unwrap());
    let b = taped(&batch_from_slice(&dev, &[0.0f32; 6], 3, 2).unwrap());
    assert!(matches!(
        concat_cols(vec![a, b]),
        Err(NetError::Shape { .. })
    ));
    let critic = CriticConfig {
        obs_dim: 3,
        act_dim: 2,
        ..Default::default()
    }
    .build::<f32>(0)
    .unwrap();
    let s = taped(&batch_from_slice(&dev, &[0.0f32; 6], 2, 3).unwrap());
    let wrong_a = taped(&batch_from_slice(&dev, &[0.0f32; 6], 2, 3).unwrap());
    let e = critic.q_taped(s, wrong_a).unwrap_err();
    assert!(e.to_string().contains("act"), "{e}");
    let mut q = [0.0f32; 2];
    assert!(critic.q_into(&[0.0; 6], &[0.0; 3], 2, &mut q).is_err());
    let g = GaussianPolicyConfig {
        obs_dim: 3,
        act_dim: 2,
        ..Default::default()
    }
    .build::<f32>(0)
    .unwrap();
    let mut out = [0.0f32; 6];
    assert!(g
        .fisher_vector_product(&[0.0; 6], 2, &[0.0; 3], &mut out)
        .is_err());
    let mut lp = [0.0f32; 2];
    assert!(g.log_prob_into(&[0.0; 6], &[0.0; 3], 2, &mut lp).is_err());
    // Bad configs.
    assert!(MlpConfig {
        hidden: vec![4, 0],
        ..Default::default()
    }
    .build::<f32>(0)
    .is_err());
    assert!(GaussianPolicyConfig {
        log_std_min: 1.0,
        log_std_max: -1.0,
        ..Default::default()
    }
    .build::<f32>(0)
    .is_err());
    assert!(LinearNet::<f32>::new(0, 2, 0).is_err());
}
