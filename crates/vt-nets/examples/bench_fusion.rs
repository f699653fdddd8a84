//! Side-by-side timing of the default fusion actor and its matched MLP (issue 12 item 3):
//! training step (`forward_train` + `backward` + Adam) at batch 256 and single-sample `act`,
//! interleaved in one run so the ratio is measured under the same load.
//!
//! `cargo run --release -p vt-nets --example bench_fusion [reps] [fusion|mlp|act]`
//! (`fusion`/`mlp`: `reps` training steps of that network alone; `act`: `reps` single-sample
//! fusion `act` calls alone — both for `perf stat` or callgrind.)

use std::time::Instant;
use vt_nets::{matched_mlp_config, AdamConfig, FusionActorConfig, Network};

fn seq(n: usize, k: f32) -> Vec<f32> {
    (0..n).map(|i| ((i as f32) * k + 0.3).sin()).collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    v[v.len() / 2]
}

/// Per-phase timer of one training step: (forward, backward, adam) in ms.
struct Step {
    x: Vec<f32>,
    c: Vec<f32>,
    y: Vec<f32>,
    grad: Vec<f32>,
    adam: vt_nets::Adam<f32>,
}

impl Step {
    fn new(net: &dyn Network, batch: usize) -> Self {
        Step {
            x: seq(batch * net.in_dim(), 0.013),
            c: seq(batch * net.out_dim(), 0.7),
            y: vec![0.0; batch * net.out_dim()],
            grad: vec![0.0; net.num_params()],
            adam: AdamConfig::default()
                .build::<f32>(net.num_params())
                .expect("adam"),
        }
    }
    fn run(&mut self, net: &mut dyn Network, batch: usize) -> [f64; 3] {
        let t0 = Instant::now();
        net.forward_train(&self.x, batch, &mut self.y).expect("fwd");
        let t1 = Instant::now();
        net.backward(&self.c, Some(&mut self.grad), None)
            .expect("bwd");
        let t2 = Instant::now();
        self.adam.step(net.params_mut(), &self.grad).expect("adam");
        self.grad.fill(0.0);
        let t3 = Instant::now();
        [
            (t1 - t0).as_secs_f64() * 1e3,
            (t2 - t1).as_secs_f64() * 1e3,
            (t3 - t2).as_secs_f64() * 1e3,
        ]
    }
}

fn act_us(net: &dyn Network, obs: &[f32], out: &mut [f32], n: usize) -> f64 {
    let t0 = Instant::now();
    for _ in 0..n {
        net.act(obs, out).expect("act");
    }
    t0.elapsed().as_secs_f64() * 1e6 / n as f64
}

fn main() -> anyhow::Result<()> {
    let reps: usize = match std::env::args().nth(1) {
        Some(s) => s.parse().map_err(|e| {
            anyhow::anyhow!(
                "reps: {s:?} is not a count ({e}); usage: bench_fusion [reps] [fusion|mlp]"
            )
        })?,
        None => 30,
    };
    let batch = 256;
    let fcfg = FusionActorConfig::default();
    let mcfg = matched_mlp_config(&fcfg);
    let mut fusion = fcfg.build::<f32>(1).expect("fusion");
    let mut mlp = mcfg.build::<f32>(1).expect("mlp");
    println!(
        "fusion {} params, matched MLP {:?} {} params",
        fusion.num_params(),
        mcfg.hidden,
        mlp.num_params()
    );
    let (ff, fm) = (fcfg.flops_per_sample(), mcfg.flops_per_sample());
    println!(
        "FLOPs per sample: fusion forward {} (matmul {}) training {}; mlp forward {} (matmul {}) training {}; ratio forward {:.1}x training {:.1}x",
        ff.forward,
        ff.forward_matmul,
        ff.training(),
        fm.forward,
        fm.forward_matmul,
        fm.training(),
        ff.forward as f64 / fm.forward as f64,
        ff.training() as f64 / fm.training() as f64
    );
    let mut sf = Step::new(&fusion, batch);
    let mut sm = Step::new(&mlp, batch);
    // `bench_fusion N fusion|mlp|act`: N training steps of one network, or N single-sample
    // fusion acts, only (for `perf stat` or callgrind).
    if let Some(which) = std::env::args().nth(2) {
        let (net, st): (&mut dyn Network, &mut Step) = match which.as_str() {
            "fusion" => (&mut fusion, &mut sf),
            "mlp" => (&mut mlp, &mut sm),
            "act" => {
                let obs = seq(fusion.in_dim(), 0.37);
                let mut out = vec![0.0; fusion.out_dim()];
                act_us(&fusion, &obs, &mut out, reps);
                println!("{:?}", out);
                return Ok(());
            }
            other => anyhow::bail!("{other:?}: expected fusion, mlp or act"),
        };
        for _ in 0..reps {
            st.run(net, batch);
        }
        return Ok(());
    }
    for _ in 0..3 {
        sf.run(&mut fusion, batch);
        sm.run(&mut mlp, batch);
    }
    let (obs_f, obs_m) = (seq(fusion.in_dim(), 0.37), seq(mlp.in_dim(), 0.37));
    let (mut of, mut om) = (vec![0.0; fusion.out_dim()], vec![0.0; mlp.out_dim()]);
    let mut ph = [Vec::new(), Vec::new(), Vec::new()];
    let (mut tf, mut tm, mut rt) = (Vec::new(), Vec::new(), Vec::new());
    let (mut inf, mut inm, mut ri) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..reps {
        // Several MLP steps per fusion step so both see the same stretch of load.
        let f = sf.run(&mut fusion, batch);
        let m: f64 = (0..4)
            .map(|_| sm.run(&mut mlp, batch).iter().sum::<f64>())
            .sum::<f64>()
            / 4.0;
        let fs: f64 = f.iter().sum();
        for k in 0..3 {
            ph[k].push(f[k]);
        }
        tf.push(fs);
        tm.push(m);
        rt.push(fs / m);
        let a = act_us(&fusion, &obs_f, &mut of, 200);
        let b = act_us(&mlp, &obs_m, &mut om, 200);
        inf.push(a);
        inm.push(b);
        ri.push(a / b);
    }
    println!(
        "train step: fusion {:.3} ms (fwd {:.3}, bwd {:.3}, adam {:.3}), mlp {:.4} ms, ratio {:.1}x (min fusion {:.3})",
        median(tf.clone()),
        median(ph[0].clone()),
        median(ph[1].clone()),
        median(ph[2].clone()),
        median(tm),
        median(rt),
        tf.iter().cloned().fold(f64::INFINITY, f64::min),
    );
    println!(
        "inference: fusion {:.2} us, mlp {:.3} us, ratio {:.1}x",
        median(inf),
        median(inm),
        median(ri)
    );
    Ok(())
}
