//! The camera (a pinhole looking from an eye at a target), the light and the render options.

use crate::{Result, SimError};
use nalgebra::{Point3, Unit, Vector3};

/// A pinhole camera. Built only through validated constructors, so that [`render`](super::render)
/// never meets a degenerate one.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    eye: Point3<f32>,
    target: Point3<f32>,
    /// Right, up and forward unit axes of the camera, world frame.
    right: Vector3<f32>,
    up: Vector3<f32>,
    forward: Vector3<f32>,
    fov_y: f32,
    width: u32,
    height: u32,
}

/// Largest image side accepted (pixels): keeps a typo from allocating gigabytes.
const MAX_SIDE: u32 = 8192;

impl Camera {
    /// A camera at `eye` (world, m) looking at `target`, with `up` (world) pointing up in the
    /// picture, vertical field of view `fov_y` (rad, in (0, π)) and an image of
    /// `width`×`height` pixels (1..=8192 each).
    ///
    /// Errors ([`SimError::InvalidValue`]): eye = target, `up` parallel to the view direction,
    /// a non-finite value, fov out of range, or a zero/oversized image.
    pub fn look_at(
        eye: Point3<f32>,
        target: Point3<f32>,
        up: Vector3<f32>,
        fov_y: f32,
        width: u32,
        height: u32,
    ) -> Result<Self> {
        let invalid = |what: &str, value: f32, message: &str| SimError::InvalidValue {
            what: format!("camera {what}"),
            value: value as f64,
            message: message.to_owned(),
        };
        for (what, v) in eye
            .iter()
            .chain(target.iter())
            .chain(up.iter())
            .map(|v| ("coordinate", *v))
            .chain([("fov_y", fov_y)])
        {
            if !v.is_finite() {
                return Err(invalid(what, v, "must be finite"));
            }
        }
        if !(fov_y > 0.0 && fov_y < std::f32::consts::PI) {
            return Err(invalid("fov_y", fov_y, "must be in (0, π) rad"));
        }
        for (what, side) in [("width", width), ("height", height)] {
            if side == 0 || side > MAX_SIDE {
                return Err(invalid(what, side as f32, "must be 1..=8192 pixels"));
            }
        }
        let forward = Unit::try_new(target - eye, 1e-9)
            .ok_or_else(|| invalid("eye", (target - eye).norm(), "eye and target coincide"))?
            .into_inner();
        let right = Unit::try_new(forward.cross(&up), 1e-6)
            .ok_or_else(|| {
                invalid(
                    "up",
                    up.norm(),
                    "up is zero or parallel to the viewing direction",
                )
            })?
            .into_inner();
        Ok(Self {
            eye,
            target,
            right,
            up: right.cross(&forward),
            forward,
            fov_y,
            width,
            height,
        })
    }

    /// A camera looking along `view_dir` (world) at a sphere (`center`, `radius` in m) and
    /// placed so that the sphere just fits the smaller image side (with a 10 % margin). Use
    /// with [`bounding_sphere`](super::bounding_sphere) to frame a set of drawables.
    pub fn framing(
        center: Point3<f32>,
        radius: f32,
        view_dir: Vector3<f32>,
        up: Vector3<f32>,
        fov_y: f32,
        width: u32,
        height: u32,
    ) -> Result<Self> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(SimError::InvalidValue {
                what: "camera framing radius".into(),
                value: radius as f64,
                message: "must be a positive length (m)".into(),
            });
        }
        let dir = Unit::try_new(view_dir, 1e-9).ok_or_else(|| SimError::InvalidValue {
            what: "camera view direction".into(),
            value: view_dir.norm() as f64,
            message: "must be non-zero".into(),
        })?;
        // Half-angle of the narrower side of the view frustum.
        let aspect = width.max(1) as f32 / height.max(1) as f32;
        let half_y = 0.5 * fov_y;
        let half = if aspect < 1.0 {
            (half_y.tan() * aspect).atan()
        } else {
            half_y
        };
        let dist = 1.1 * radius / half.sin().max(1e-3);
        Self::look_at(
            center - dir.into_inner() * dist,
            center,
            up,
            fov_y,
            width,
            height,
        )
    }

    /// Eye position, world (m).
    pub fn eye(&self) -> Point3<f32> {
        self.eye
    }
    /// Target point, world (m).
    pub fn target(&self) -> Point3<f32> {
        self.target
    }
    /// Unit viewing direction, world.
    pub fn forward(&self) -> Vector3<f32> {
        self.forward
    }
    /// Vertical field of view (rad).
    pub fn fov_y(&self) -> f32 {
        self.fov_y
    }
    /// Image width (pixels).
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Image height (pixels).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// World point → camera coordinates (x right, y up, z forward = depth, m).
    pub(crate) fn to_camera(&self, p: &Point3<f32>) -> Vector3<f32> {
        let d = p - self.eye;
        Vector3::new(d.dot(&self.right), d.dot(&self.up), d.dot(&self.forward))
    }

    /// Focal length in pixels of an image `height` pixels high.
    pub(crate) fn focal_px(&self, height: u32) -> f32 {
        0.5 * height as f32 / (0.5 * self.fov_y).tan()
    }
}

/// Lighting: one directional key light, a weak headlight from the camera (so that nothing the
/// camera sees is black) and ambient light. No shadows: pictures are for telling shapes apart.
/// Intensities multiply a drawable's colour; their sum is best kept near 1.
#[derive(Debug, Clone, PartialEq)]
pub struct Light {
    /// Direction *towards* the key light, world frame (default: (0.3, −0.2, 1): nearly
    /// overhead, so that tops are bright and undersides dim from any viewing side).
    pub direction: Vector3<f32>,
    /// Key light intensity (default: 0.5).
    pub key: f32,
    /// Headlight intensity (default: 0.3): what faces the camera is never dark, whichever side
    /// the camera is on.
    pub headlight: f32,
    /// Ambient intensity (default: 0.25).
    pub ambient: f32,
}

impl Default for Light {
    fn default() -> Self {
        Self {
            direction: Vector3::new(0.3, -0.2, 1.0),
            key: 0.5,
            headlight: 0.3,
            ambient: 0.25,
        }
    }
}

/// How to draw (beyond camera and light).
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Background colour (default: [236, 240, 244], a light blue-grey that no body uses).
    pub background: [u8; 3],
    /// Samples per pixel side (default: 2, i.e. 4 samples a pixel: smooth edges at 4× the
    /// raster work; 1 turns anti-aliasing off). Clamped to 1..=4.
    pub supersample: u32,
    /// Darken silhouette pixels, where the visible body changes or depth jumps (default: true):
    /// fingers in front of a palm of the same colour stay apart.
    pub edges: bool,
    /// Edge colour multiplier (default: 0.25).
    pub edge_darkness: f32,
    /// Relative depth jump within one body that counts as an edge (default: 0.03 = 3 %).
    pub edge_depth_jump: f32,
    /// Segments around a sphere, capsule or cylinder (default: 32); spheres get half as many
    /// rings.
    pub segments: u32,
    /// Near clipping distance (m) (default: 0.005): closer geometry is cut away.
    pub near: f32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            background: [236, 240, 244],
            supersample: 2,
            edges: true,
            edge_darkness: 0.25,
            edge_depth_jump: 0.03,
            segments: 32,
            near: 0.005,
        }
    }
}
