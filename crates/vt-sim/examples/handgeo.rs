use vt_sim::*;
fn main() -> anyhow::Result<()> {
    let m = load_urdf("assets/urdf/adroit_arm_hand.urdf")?;
    let palm = m.link_id("palm")?;
    let tips = ["fftip", "mftip", "rftip", "lftip", "thtip"];
    let show = |q: &Vec<f64>, label: &str| {
        let fk = m.forward_kinematics(q);
        let p0 = fk[palm.0].inverse();
        print!("{label:28}");
        for t in tips {
            let p = (p0 * fk[m.link_id(t).unwrap().0]).translation.vector;
            print!(" {t}=({:.3},{:.3},{:.3})", p.x, p.y, p.z);
        }
        println!();
    };
    let j = |n: &str| m.joint_id(n).unwrap().0;
    for c in [0.0, 0.5, 1.0] {
        let mut q = vec![0.0; 30];
        for f in ["FF", "MF", "RF", "LF"] {
            for k in ["J2", "J1", "J0"] {
                q[j(&format!("{f}{k}"))] = 1.5 * c;
            }
        }
        show(&q, &format!("fingers c={c}"));
    }
    for th in [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [0.5, 1.0, 0.0, 0.3, -0.6],
        [1.0, 1.2, 0.0, 0.5, -0.5],
        [1.0, 0.6, 0.2, 0.5, -0.3],
        [0.8, 1.3, 0.2, 0.0, -1.0],
        [-0.5, 1.0, 0.0, 0.3, -0.6],
    ] {
        let mut q = vec![0.0; 30];
        for (i, v) in th.iter().enumerate() {
            q[j(&format!("THJ{}", 4 - i))] = *v;
        }
        show(&q, &format!("thumb {:?}", th));
    }
    Ok(())
}
