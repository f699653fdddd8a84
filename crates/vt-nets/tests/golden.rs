//! Forward passes against golden values from the independent numpy reference
//! `tools/nets_golden/golden.py` (its output `golden.json` is checked in).

use serde_json::Value;
use vt_nets::*;

const GOLDEN: &str = include_str!("../../../tools/nets_golden/golden.json");

fn build<E: Float>(case: &Value) -> Box<dyn Network<E>> {
    let cfg = case["config"].clone();
    match case["network"].as_str().unwrap() {
        "mlp" => Box::new(
            serde_json::from_value::<MlpConfig>(cfg)
                .unwrap()
                .build::<E>(0)
                .unwrap(),
        ),
        "fusion_actor" => Box::new(
            serde_json::from_value::<FusionActorConfig>(cfg)
                .unwrap()
                .build::<E>(0)
                .unwrap(),
        ),
        other => panic!("unknown network {other}"),
    }
}

fn check<E: Float>(tol: f64) {
    let golden: Value = serde_json::from_str(GOLDEN).unwrap();
    let cases = golden["cases"].as_array().unwrap();
    assert!(cases.len() >= 5);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let mut net = build::<E>(case);
        // The layout the reference assumed is the network's, tensor by tensor.
        let layout = case["layout"].as_array().unwrap();
        let specs = net.params().specs();
        assert_eq!(layout.len(), specs.len(), "{name}: tensor count");
        for (l, s) in layout.iter().zip(specs) {
            let shape: Vec<usize> = l[1]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap() as usize)
                .collect();
            assert_eq!(
                (l[0].as_str().unwrap(), &shape),
                (s.name.as_str(), &s.shape),
                "{name}"
            );
        }
        let theta: Vec<E> = (0..net.num_params())
            .map(|k| {
                let k = k as f64;
                E::of(0.5 * (0.0137 * k * k + 0.37 * k + 0.11).sin())
            })
            .collect();
        net.params_mut().set(&theta).unwrap();
        let batch = case["batch"].as_u64().unwrap() as usize;
        let x: Vec<E> = case["inputs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| E::of(v.as_f64().unwrap()))
            .collect();
        let want: Vec<f64> = case["outputs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let mut y = vec![E::zero(); batch * net.out_dim()];
        net.forward_into(&x, batch, &mut y).unwrap();
        for (k, (a, b)) in y.iter().zip(&want).enumerate() {
            assert!((a.f64() - b).abs() <= tol, "{name}[{k}]: {a} vs numpy {b}");
        }
        // The single-sample path agrees too.
        let (i, o) = (net.in_dim(), net.out_dim());
        let mut y1 = vec![E::zero(); o];
        for r in 0..batch {
            net.act(&x[r * i..(r + 1) * i], &mut y1).unwrap();
            for k in 0..o {
                assert!(
                    (y1[k].f64() - want[r * o + k]).abs() <= tol,
                    "{name} act row {r}"
                );
            }
        }
    }
}

#[test]
fn forward_matches_numpy_in_f64() {
    check::<f64>(1e-10);
}

#[test]
fn forward_matches_numpy_in_f32() {
    check::<f32>(2e-5);
}
