use rand::{Rng, SeedableRng};
fn main() -> anyhow::Result<()> {
    let model = vt_sim::load_urdf(vt_tasks::default_urdf())?;
    let hand = vt_tasks::HandLayout::new(&model)?;
    let th = hand.joints(vt_tasks::Part::Thumb).to_vec();
    let lim = model.dof_limits();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let tip = hand.finger(vt_tasks::Part::Thumb).tip;
    let mut best = Vec::new();
    for _ in 0..20000 {
        let mut q = vec![0.0; model.num_dofs()];
        for id in &th { let (lo, hi) = lim[id.0]; q[id.0] = rng.gen_range(lo..hi); }
        let fk = model.forward_kinematics(&q);
        let p = fk[hand.palm.0].inverse() * fk[tip.0];
        let t = p.translation.vector;
        best.push((t.x, t.y, t.z));
    }
    // For each depth below the palm, the smallest z (towards the wrist) reachable
    for yb in [-0.02, -0.03, -0.04, -0.05, -0.06, -0.07] {
        let sel: Vec<_> = best.iter().filter(|p| (p.1 - yb).abs() < 0.005).collect();
        let zmin = sel.iter().map(|p| p.2).fold(f64::INFINITY, f64::min);
        let zmax = sel.iter().map(|p| p.2).fold(f64::NEG_INFINITY, f64::max);
        let xmin = sel.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let xmax = sel.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
        println!("y={yb}: n={} z {zmin:.3}..{zmax:.3} x {xmin:.3}..{xmax:.3}", sel.len());
    }
    let fk = model.forward_kinematics(&vec![0.0; model.num_dofs()]);
    for n in ["palm_center", "grasp_point", "fftip", "mftip", "thtip", "ffproximal", "thbase"] {
        let l = model.link_id(n)?;
        println!("{n}: {:?}", (fk[hand.palm.0].inverse() * fk[l.0]).translation.vector.as_slice());
    }
    Ok(())
}
