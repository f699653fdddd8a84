//! What to draw: [`Drawable`]s and helpers that collect them from a robot, an object and a table.

use super::tessellate::bounding_radius;
use crate::model::{LinkId, RobotModel, Shape};
use crate::object::ObjectSpec;
use crate::scene::TableSpec;
use crate::{Result, SimError};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use std::borrow::Cow;

/// One shape at a world pose with a flat colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Drawable<'a> {
    /// The shape, borrowed from a model or owned (e.g. a table box made on the fly).
    pub shape: Cow<'a, Shape>,
    /// `world_T_shape` (m).
    pub pose: Isometry3<f32>,
    /// Base colour (sRGB); shading scales it.
    pub color: [u8; 3],
}

impl<'a> Drawable<'a> {
    /// A drawable borrowing `shape`.
    pub fn new(shape: &'a Shape, pose: Isometry3<f32>, color: [u8; 3]) -> Self {
        Self {
            shape: Cow::Borrowed(shape),
            pose,
            color,
        }
    }

    /// A drawable owning `shape`.
    pub fn owned(shape: Shape, pose: Isometry3<f32>, color: [u8; 3]) -> Drawable<'static> {
        Drawable {
            shape: Cow::Owned(shape),
            pose,
            color,
        }
    }

    /// The shape.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }
}

/// Every collision shape of `model`, each at `world_T_link * link_T_collision`, coloured by
/// `color(link)` (e.g. one colour for the palm, another for the fingers, alternating shades
/// along a finger). `link_poses` are world poses indexed like [`RobotModel::links`]: from
/// [`Simulator::link_pose`](crate::Simulator::link_pose) for every link, or
/// [`RobotModel::forward_kinematics`] cast to f32.
///
/// Errors: [`SimError::WrongLength`] if `link_poses` has not one pose per link.
pub fn robot_drawables<'a>(
    model: &'a RobotModel,
    link_poses: &[Isometry3<f32>],
    mut color: impl FnMut(LinkId) -> [u8; 3],
) -> Result<Vec<Drawable<'a>>> {
    if link_poses.len() != model.links.len() {
        return Err(SimError::WrongLength {
            what: "link poses for rendering",
            expected: model.links.len(),
            got: link_poses.len(),
        });
    }
    let mut out = Vec::new();
    for (i, (link, pose)) in model.links.iter().zip(link_poses).enumerate() {
        if link.collisions.is_empty() {
            continue;
        }
        let c = color(LinkId(i));
        for col in &link.collisions {
            out.push(Drawable::new(
                &col.shape,
                pose * col.origin.cast::<f32>(),
                c,
            ));
        }
    }
    Ok(out)
}

/// Every part of `object` at `world_T_object` = `pose`, in one colour.
pub fn object_drawables<'a>(
    object: &'a ObjectSpec,
    pose: &Isometry3<f32>,
    color: [u8; 3],
) -> Vec<Drawable<'a>> {
    object
        .parts
        .iter()
        .map(|p| Drawable::new(&p.shape, pose * p.origin.cast::<f32>(), color))
        .collect()
}

/// The table of a scene as a box whose top face is at `table.top_z`.
pub fn table_drawable(table: &TableSpec, color: [u8; 3]) -> Drawable<'static> {
    let [sx, sy, sz] = table.size;
    let centre = Vector3::new(
        table.center_xy[0],
        table.center_xy[1],
        table.top_z - 0.5 * sz,
    );
    Drawable::owned(
        Shape::Box {
            size: Vector3::new(sx, sy, sz),
        },
        Isometry3::from_parts(
            Translation3::from(centre.cast::<f32>()),
            UnitQuaternion::identity(),
        ),
        color,
    )
}

/// A sphere (centre, radius in m, world) containing every drawable: the centre of the union
/// of their bounding boxes and the largest reach from it. `None` for an empty slice. Use with
/// [`Camera::framing`](super::Camera::framing).
pub fn bounding_sphere(drawables: &[Drawable<'_>]) -> Option<(Point3<f32>, f32)> {
    let spheres: Vec<(Point3<f32>, f32)> = drawables
        .iter()
        .map(|d| {
            (
                Point3::from(d.pose.translation.vector),
                bounding_radius(d.shape()),
            )
        })
        .collect();
    let first = spheres.first()?;
    let (mut lo, mut hi) = (first.0.coords, first.0.coords);
    for (c, r) in &spheres {
        lo = lo.inf(&(c.coords - Vector3::repeat(*r)));
        hi = hi.sup(&(c.coords + Vector3::repeat(*r)));
    }
    let centre = Point3::from((lo + hi) * 0.5);
    let radius = spheres
        .iter()
        .map(|(c, r)| (c - centre).norm() + r)
        .fold(0.0, f32::max);
    Some((centre, radius.max(1e-6)))
}
