use vt_sim::*;
fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let th: Vec<f32> = args
        .get(1)
        .map(|s| s.split(',').map(|v| v.parse().unwrap()).collect())
        .unwrap_or(vec![0.5, 1.0, 0.0, 0.3, -0.6]);
    let fl: f32 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(1.0);
    let model = load_urdf("assets/urdf/adroit_arm_hand.urdf")?;
    let ball = ObjectSpec::parse(
        "mass = 0.18\n[[parts]]\nshape = \"sphere\"\nradius = 0.035\n",
        std::path::Path::new("ball.toml"),
    )?;
    let mut spec = SceneSpec::new(model.clone()).with_table(TableSpec {
        top_z: 0.155,
        ..Default::default()
    });
    spec = spec.with_object(
        ball,
        Placement {
            xy: [0.0, -0.20],
            xy_noise: 0.0,
            yaw_noise: 0.0,
            ..Default::default()
        },
    );
    spec.articulation.base_link = Some("palm".into());
    let mut q0 = vec![0.0; model.num_dofs()];
    q0[model.joint_id("ARTy")?.0] = 0.08;
    spec.initial_joint_positions = Some(q0);
    let mut sim = RapierSim::new(spec)?;
    let palm = model.link_id("palm")?;
    let n = model.num_dofs();
    let mut cmd = vec![0.0f32; n];
    let j = |s: &str| model.joint_id(s).unwrap().0;
    let mut contacts = Vec::new();
    let t0 = std::time::Instant::now();
    let steps = 3500;
    let mut rel0 = None;
    let mut max_drift = 0.0f32;
    let mut max_pen = 0.0f32;
    let mut q = vec![0.0f32; n];
    for k in 0..steps {
        let t = k as f32 * 0.002;
        let arty = if t < 0.5 {
            0.08
        } else if t < 1.0 {
            0.08 - 0.05 * (t - 0.5) / 0.5
        } else if t < 1.6 {
            0.03
        } else if t < 2.1 {
            0.03 + 0.1 * (t - 1.6) / 0.5
        } else {
            0.13
        };
        cmd[j("ARTy")] = arty;
        let close = ((t - 1.0) / 0.5).clamp(0.0, 1.0);
        for f in ["FF", "MF", "RF", "LF"] {
            for (jn, v) in [("J2", fl), ("J1", fl), ("J0", fl)] {
                cmd[j(&format!("{f}{jn}"))] = v * close;
            }
        }
        for (i, v) in th.iter().enumerate() {
            cmd[j(&format!("THJ{}", 4 - i))] = v * close;
        }
        sim.set_joint_commands(CommandMode::Position, &cmd)?;
        sim.step();
        sim.contacts(&mut contacts);
        for c in &contacts {
            if matches!(c.other, Body::Object(_)) {
                max_pen = max_pen.max(c.penetration);
            }
        }
        let rel = sim.link_pose(palm).inverse() * sim.object_pose(ObjectId(0));
        if t > 2.2 {
            if rel0.is_none() {
                rel0 = Some(rel.translation.vector);
            }
            max_drift = max_drift.max((rel.translation.vector - rel0.unwrap()).norm());
        }
        if k == 249 || k == 245 {
            for c in &contacts {
                println!(
                    "  contact {} {:?} {:.2} N",
                    model.links[c.link.0].name, c.other, c.normal_force
                );
            }
            sim.joint_positions(&mut q);
            println!("  q {:?}", &q[8..]);
        }
        if k % 250 == 249 || (std::env::var("DBG").is_ok() && k % 20 == 0 && t > 0.9 && t < 1.8) {
            let op = sim.object_pose(ObjectId(0));
            let fsum: f32 = contacts
                .iter()
                .filter(|c| matches!(c.other, Body::Object(_)))
                .map(|c| c.normal_force)
                .sum();
            sim.joint_positions(&mut q);
            println!("w={:.2?} t={:.2} obj z={:.4} xy=({:.4},{:.4}) ncontacts={} Fn_obj={:.2} palm z={:.4} ARTy={:.4} FFJ2={:.2} FFJ0={:.2} ", sim.branch_wrench().0.data.0[0], sim.time(), op.translation.z, op.translation.x, op.translation.y,
                contacts.iter().filter(|c| matches!(c.other, Body::Object(_))).count(), fsum, sim.link_pose(palm).translation.z, q[j("ARTy")], q[j("FFJ2")], q[j("FFJ0")]);
        }
    }
    println!(
        "{:.0} steps/s; drift {:.2} mm, max pen {:.2} mm",
        steps as f64 / t0.elapsed().as_secs_f64(),
        max_drift * 1000.0,
        max_pen * 1000.0
    );
    for name in ["fftip", "mftip", "thtip"] {
        let p = sim.link_pose(model.link_id(name)?);
        println!(
            "{name} {:?} dist to ball {:.4}",
            p.translation.vector.data.0[0],
            (p.translation.vector - sim.object_pose(ObjectId(0)).translation.vector).norm()
        );
    }
    Ok(())
}
#[allow(dead_code)]
fn dummy() {}
