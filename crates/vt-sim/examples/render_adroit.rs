//! Renders the Adroit arm+hand URDF at zero joint positions with a ball at its grasp point, as
//! two views side by side (oblique, and along the palm normal), and reports the median render
//! time of one 640×480 view. An optional FLEX (rad) bends every hand joint (all but the 8 arm
//! and wrist DoFs) by that much, clamped to its limits, to see fingers near the ball.
//!
//! `cargo run --release -p vt-sim --example render_adroit -- OUT.png [FLEX]`

use nalgebra::{Isometry3, Point3, Vector3};
use std::time::Instant;
use vt_sim::render::{
    bounding_sphere, object_drawables, render_views, render_with, robot_drawables, table_drawable,
    Camera, Drawable, Light, RenderOptions,
};
use vt_sim::{load_urdf, ObjectSpec, TableSpec};

fn main() -> anyhow::Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "adroit_ball.png".into());
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets");
    let model = load_urdf(format!("{root}/urdf/adroit_arm_hand.urdf"))?;
    let ball = ObjectSpec::load(format!("{root}/objects/ball.toml"))?;
    let flex: f64 = std::env::args().nth(2).map_or(Ok(0.0), |a| a.parse())?;
    let q: Vec<f64> = model
        .dof_limits()
        .iter()
        .enumerate()
        .map(|(i, &(lo, hi))| if i < 8 { 0.0 } else { flex.clamp(lo, hi) })
        .collect();
    let poses: Vec<Isometry3<f32>> = model
        .forward_kinematics(&q)
        .iter()
        .map(|p| p.cast::<f32>())
        .collect();
    let palm = model.link_id("palm")?;
    let grasp = model.link_id("grasp_point")?;
    for name in ["palm", "palm_center", "grasp_point", "thtip", "fftip"] {
        let id = model.link_id(name)?;
        eprintln!("{name}: {:?}", poses[id.0].translation.vector);
    }
    eprintln!(
        "palm rotation: {:?}",
        poses[palm.0].rotation.to_rotation_matrix()
    );

    // Hand: palm a skin tone, finger links alternating two light greys so that phalanges read.
    let palm_color = [226, 184, 152];
    let mut hand = robot_drawables(&model, &poses, |link| {
        if link == palm {
            palm_color
        } else if link.0 % 2 == 0 {
            [232, 232, 236]
        } else {
            [198, 200, 210]
        }
    })?;
    let ball_pose = poses[grasp.0];
    let ball_d = object_drawables(&ball, &ball_pose, [220, 40, 40]);
    // Frame the hand and the ball, not the forearm behind them.
    let near_ball =
        |d: &&Drawable| (d.pose.translation.vector - ball_pose.translation.vector).norm() < 0.16;
    let focus: Vec<Drawable> = hand
        .iter()
        .chain(&ball_d)
        .filter(near_ball)
        .cloned()
        .collect();
    let (centre, radius) = bounding_sphere(&focus).expect("non-empty");
    let ball_bottom = ball_pose.translation.vector.z - 0.035;
    let table = TableSpec {
        top_z: ball_bottom as f64,
        center_xy: [
            ball_pose.translation.vector.x as f64,
            ball_pose.translation.vector.y as f64,
        ],
        ..TableSpec::default()
    };
    hand.extend(ball_d);
    hand.push(table_drawable(&table, [181, 146, 104]));

    let oblique = Camera::framing(
        centre,
        radius,
        Vector3::new(-0.35, -1.0, -0.45),
        Vector3::z(),
        0.6,
        640,
        480,
    )?;
    let palm_normal = poses[palm.0].rotation * Vector3::y();
    let along = Camera::framing(
        Point3::from(ball_pose.translation.vector),
        0.12,
        -palm_normal,
        Vector3::z(),
        0.6,
        640,
        480,
    )?;
    let light = Light::default();
    let opts = RenderOptions::default();
    let mut times = Vec::new();
    for _ in 0..7 {
        let t = Instant::now();
        let img = render_with(&hand, &oblique, &light, &opts);
        times.push(t.elapsed().as_secs_f64());
        std::hint::black_box(img);
    }
    times.sort_by(f64::total_cmp);
    eprintln!(
        "{} drawables; median render time per 640x480 view: {:.1} ms (min {:.1}, max {:.1})",
        hand.len(),
        times[3] * 1e3,
        times[0] * 1e3,
        times[6] * 1e3
    );
    render_views(&hand, &[oblique, along], &light, &opts).write_png(&out)?;
    eprintln!("wrote {out}");
    Ok(())
}
