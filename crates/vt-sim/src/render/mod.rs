//! A headless software renderer for pictures of a scene (e.g. a grasp, like the paper's Fig. 4):
//! z-buffered triangle rasterisation of tessellated [`Shape`](crate::Shape)s with Lambert +
//! ambient shading, no shadows, and dark silhouette edges so that touching bodies of similar
//! brightness stay apart.
//!
//! Why our own rasteriser: the pictures are for people checking grasps on a machine without a
//! GPU or display; a few hundred lines of CPU code draw a 640×480 frame of ~40 primitives in a
//! few tens of milliseconds with no system dependency (only `png` to encode).
//!
//! It knows shapes, not hands: [`robot_drawables`] draws any [`RobotModel`](crate::RobotModel)
//! from per-link world poses, [`object_drawables`] any [`ObjectSpec`](crate::ObjectSpec), and
//! [`table_drawable`] a [`TableSpec`](crate::TableSpec).
//!
//! ```no_run
//! # fn main() -> vt_sim::Result<()> {
//! use nalgebra::{Isometry3, Point3, Vector3};
//! use vt_sim::render::{render, Camera, Drawable, Light};
//! use vt_sim::Shape;
//! let ball = Shape::Sphere { radius: 0.035 };
//! let scene = [Drawable::new(&ball, Isometry3::identity(), [200, 40, 40])];
//! let cam = Camera::look_at(
//!     Point3::new(0.3, -0.3, 0.2), Point3::origin(), Vector3::z(), 0.7, 640, 480)?;
//! render(&scene, &cam, &Light::default()).write_png("ball.png")?;
//! # Ok(()) }
//! ```
//!
//! Frames and units: poses are `world_T_shape` in metres (f32, as [`Simulator`](crate::Simulator)
//! reports them); images are RGB8, row-major, top row first.

mod camera;
mod image;
mod raster;
mod scene;
mod tessellate;

pub use camera::{Camera, Light, RenderOptions};
pub use image::Image;
pub use raster::{render, render_views, render_with};
pub use scene::{bounding_sphere, object_drawables, robot_drawables, table_drawable, Drawable};
