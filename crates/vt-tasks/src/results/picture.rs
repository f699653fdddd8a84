//! Pictures of grasps (like the paper's Fig. 4): the hand, the object and the table, drawn by
//! vt-sim's software renderer from two views side by side — oblique from the front, and from
//! the side across the fingers.

use crate::eval::{run_trial, TrialResult};
use crate::grasp::ReferenceGrasp;
use crate::task::hand::{HandLayout, Part};
use crate::{GraspScene, Result};
use nalgebra::{Isometry3, Vector3};
use std::path::Path;
use vt_sim::render::{
    bounding_sphere, object_drawables, render_views, robot_drawables, table_drawable, Camera,
    Drawable, Image, Light, RenderOptions,
};
use vt_sim::{LinkId, ObjectId, ObjectSpec, RobotModel, Simulator, TableSpec};

/// Colours: the palm skin-toned, phalanges alternating light greys (so that neighbouring links
/// read apart), the thumb slightly warmer, the object saturated, the table wood.
const PALM: [u8; 3] = [226, 184, 152];
const OBJECT: [u8; 3] = [210, 45, 45];
const TABLE: [u8; 3] = [181, 146, 104];

/// What to draw besides the robot.
#[derive(Debug, Clone, Copy)]
pub struct Surroundings<'a> {
    /// The object and its world pose.
    pub object: (&'a ObjectSpec, Isometry3<f32>),
    /// The table, if any.
    pub table: Option<&'a TableSpec>,
    /// Size of each of the two views (pixels).
    pub view_size: (u32, u32),
}

/// Draws the robot at `link_poses` (world, one per link) with the object and the table,
/// framing the hand and the object.
pub fn grasp_picture(
    model: &RobotModel,
    hand: &HandLayout,
    link_poses: &[Isometry3<f32>],
    around: &Surroundings,
) -> Result<Image> {
    let (object, object_pose) = (around.object.0, &around.object.1);
    let (table, (width, height)) = (around.table, around.view_size);
    let thumb_links: Vec<LinkId> = (0..model.links.len())
        .filter(|&l| {
            model.links[l].parent_joint.is_some_and(|j| {
                hand.joints(Part::Thumb)
                    .iter()
                    .any(|d| model.dofs[d.0] == j)
            })
        })
        .map(LinkId)
        .collect();
    let mut drawables = robot_drawables(model, link_poses, |link| {
        if link == hand.palm {
            PALM
        } else if thumb_links.contains(&link) {
            if link.0 % 2 == 0 {
                [236, 226, 214]
            } else {
                [206, 196, 188]
            }
        } else if link.0 % 2 == 0 {
            [232, 232, 236]
        } else {
            [192, 196, 208]
        }
    })?;
    let obj = object_drawables(object, object_pose, OBJECT);
    let palm = link_poses[hand.palm.0];
    let focus_center = object_pose.translation.vector;
    let near = |d: &&Drawable| (d.pose.translation.vector - focus_center).norm() < 0.18;
    let focus: Vec<Drawable> = drawables.iter().chain(&obj).filter(near).cloned().collect();
    let (center, radius) =
        bounding_sphere(&focus).unwrap_or((nalgebra::Point3::from(focus_center), 0.1));
    drawables.extend(obj);
    if let Some(t) = table {
        drawables.push(table_drawable(t, TABLE));
    }
    // Fingers' direction (palm z) and across them (palm x), horizontal parts.
    let fingers = palm.rotation * Vector3::z();
    let across = palm.rotation * Vector3::x();
    let flat = |v: Vector3<f32>| {
        Vector3::new(v.x, v.y, 0.0)
            .try_normalize(1e-6)
            .unwrap_or(Vector3::x())
    };
    let front = -flat(fingers) * 0.8 + flat(across) * 0.5 + Vector3::new(0.0, 0.0, -0.55);
    let side = flat(across) + Vector3::new(0.0, 0.0, -0.25);
    let cams = [
        Camera::framing(center, radius, front, Vector3::z(), 0.6, width, height)?,
        Camera::framing(center, radius, side, Vector3::z(), 0.6, width, height)?,
    ];
    Ok(render_views(
        &drawables,
        &cams,
        &Light::default(),
        &RenderOptions::default(),
    ))
}

/// The reference grasp drawn kinematically (no physics): the object at `object_world`, the palm
/// at `object_world · grasp.palm`, the hand joints at the grasp's angles.
pub fn reference_picture(
    model: &RobotModel,
    hand: &HandLayout,
    grasp: &ReferenceGrasp,
    object: &ObjectSpec,
    object_world: &Isometry3<f64>,
    table: Option<&TableSpec>,
) -> Result<Image> {
    let mut q = vec![0.0; model.num_dofs()];
    for (name, v) in &grasp.joints {
        if let Ok(j) = model.joint_id(name) {
            q[j.0] = *v;
        }
    }
    let fk = model.forward_kinematics(&q);
    let palm_world = object_world * grasp.palm;
    let to_world = palm_world * fk[hand.palm.0].inverse();
    let poses: Vec<Isometry3<f32>> = fk.iter().map(|p| (to_world * p).cast::<f32>()).collect();
    grasp_picture(
        model,
        hand,
        &poses,
        &Surroundings {
            object: (object, object_world.cast::<f32>()),
            table,
            view_size: (640, 480),
        },
    )
}

/// The robot, the object and the table of `scene` as they are now in `sim`.
pub fn sim_picture<S: Simulator + ?Sized>(
    sim: &S,
    scene: &GraspScene,
    view_size: (u32, u32),
) -> Result<Image> {
    let model = &scene.spec.robot;
    let poses: Vec<_> = (0..model.links.len())
        .map(|l| sim.link_pose(LinkId(l)))
        .collect::<Result<_, _>>()?;
    grasp_picture(
        model,
        &scene.hand,
        &poses,
        &Surroundings {
            object: (&scene.object, sim.object_pose(ObjectId(0))?),
            table: scene.spec.table.as_ref(),
            view_size,
        },
    )
}

/// The final grasp of a trained run's learned policy (`dir`, see [`crate::train::load_run`])
/// after the evaluation harness's trial seeded `seed` (its object placement), and how that
/// trial went: what `vt-magic render --run` draws and the report's Fig. 4 tiles.
pub fn learned_grasp_picture(
    dir: &Path,
    seed: u64,
    view_size: (u32, u32),
) -> Result<(Image, TrialResult)> {
    let (cfg, setup, actors) = crate::train::load_run(dir)?;
    let mut policy = actors.policy(&cfg, &setup)?;
    let mut sim = setup.sim()?;
    let (r, _) = run_trial(
        &mut sim,
        &setup.scene.hand,
        &mut policy,
        &setup.eval,
        seed,
        None,
    )?;
    Ok((sim_picture(&sim, &setup.scene, view_size)?, r))
}
