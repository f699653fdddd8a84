//! The rasteriser: near-plane clipping, perspective projection, z-buffer, per-pixel Lambert
//! shading with perspective-correct normals, silhouette edges and box-filter supersampling.

use super::camera::{Camera, Light, RenderOptions};
use super::image::Image;
use super::scene::Drawable;
use super::tessellate::tessellate;
use nalgebra::Vector3;

/// Renders `drawables` seen by `camera` under `light` with default [`RenderOptions`].
/// Deterministic: the same input gives the same bytes.
pub fn render(drawables: &[Drawable<'_>], camera: &Camera, light: &Light) -> Image {
    render_with(drawables, camera, light, &RenderOptions::default())
}

/// Renders one view per camera and puts them side by side (4-pixel gap), e.g. an oblique view
/// beside a view along the palm normal.
pub fn render_views(
    drawables: &[Drawable<'_>],
    cameras: &[Camera],
    light: &Light,
    options: &RenderOptions,
) -> Image {
    let views: Vec<Image> = cameras
        .iter()
        .map(|c| render_with(drawables, c, light, options))
        .collect();
    Image::hstack(&views, 4, options.background)
}

/// A triangle vertex after projection: screen position (pixels, y down), 1/depth and the
/// world normal divided by depth (interpolated linearly in screen space = perspective-correct).
#[derive(Clone, Copy)]
struct ScreenVertex {
    x: f32,
    y: f32,
    inv_z: f32,
    n_over_z: Vector3<f32>,
}

/// A vertex before projection: camera-space position and world normal.
#[derive(Clone, Copy)]
struct CamVertex {
    c: Vector3<f32>,
    n: Vector3<f32>,
}

/// The supersampled frame being drawn.
struct Frame {
    w: usize,
    h: usize,
    color: Vec<[f32; 3]>,
    depth: Vec<f32>,
    /// Drawable index + 1 per sample; 0 = background.
    id: Vec<u32>,
}

/// Per-render shading constants.
struct Shading {
    key_dir: Vector3<f32>,
    head_dir: Vector3<f32>,
    light: Light,
}

impl Shading {
    fn shade(&self, n: &Vector3<f32>, color: &[f32; 3]) -> [f32; 3] {
        let i = self.light.ambient
            + self.light.key * n.dot(&self.key_dir).max(0.0)
            + self.light.headlight * n.dot(&self.head_dir).max(0.0);
        color.map(|c| (c * i).min(1.0))
    }
}

/// Renders with explicit options. The image is `camera.width()`×`camera.height()`.
pub fn render_with(
    drawables: &[Drawable<'_>],
    camera: &Camera,
    light: &Light,
    options: &RenderOptions,
) -> Image {
    let ss = options.supersample.clamp(1, 4) as usize;
    let (w, h) = (camera.width() as usize * ss, camera.height() as usize * ss);
    let bg = options.background.map(|c| c as f32 / 255.0);
    let mut frame = Frame {
        w,
        h,
        color: vec![bg; w * h],
        depth: vec![f32::INFINITY; w * h],
        id: vec![0; w * h],
    };
    let shading = Shading {
        key_dir: light.direction.try_normalize(1e-12).unwrap_or(Vector3::z()),
        head_dir: -camera.forward(),
        light: light.clone(),
    };
    let focal = camera.focal_px(h as u32);
    let near = if options.near.is_finite() && options.near > 0.0 {
        options.near
    } else {
        RenderOptions::default().near
    };
    let eye = camera.eye();
    let mut world = Vec::new();
    let mut cam = Vec::new();
    let mut normals = Vec::new();
    for (index, d) in drawables.iter().enumerate() {
        let mesh = tessellate(d.shape(), options.segments);
        let color = d.color.map(|c| c as f32 / 255.0);
        world.clear();
        world.extend(mesh.positions.iter().map(|p| d.pose * p));
        cam.clear();
        cam.extend(world.iter().map(|p| camera.to_camera(p)));
        normals.clear();
        normals.extend(mesh.normals.iter().map(|n| d.pose.rotation * n));
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| i as usize);
            // Geometric normal turned towards the eye; vertex normals follow it, so that
            // winding and normal orientation of the input do not matter.
            let mut g = (world[b] - world[a]).cross(&(world[c] - world[a]));
            if g.norm_squared() < 1e-24 {
                continue;
            }
            if g.dot(&(eye - world[a])) < 0.0 {
                g = -g;
            }
            let vert = |i: usize| {
                let n = normals[i];
                CamVertex {
                    c: cam[i],
                    n: if n.dot(&g) < 0.0 { -n } else { n },
                }
            };
            let clipped = clip_near([vert(a), vert(b), vert(c)], near);
            let project = |v: &CamVertex| {
                let inv_z = 1.0 / v.c.z;
                ScreenVertex {
                    x: 0.5 * w as f32 + focal * v.c.x * inv_z,
                    y: 0.5 * h as f32 - focal * v.c.y * inv_z,
                    inv_z,
                    n_over_z: v.n * inv_z,
                }
            };
            let sv: Vec<ScreenVertex> = clipped.iter().map(project).collect();
            for k in 1..sv.len().saturating_sub(1) {
                raster_triangle(
                    &mut frame,
                    [sv[0], sv[k], sv[k + 1]],
                    index as u32 + 1,
                    &color,
                    &shading,
                );
            }
        }
    }
    if options.edges {
        draw_edges(&mut frame, options);
    }
    downsample(&frame, ss, camera.width(), camera.height())
}

/// Sutherland–Hodgman clipping of a triangle against the plane z = `near` (camera frame):
/// 0, 3 or 4 vertices come out.
fn clip_near(tri: [CamVertex; 3], near: f32) -> Vec<CamVertex> {
    let mut out = Vec::with_capacity(4);
    for i in 0..3 {
        let (p, q) = (tri[i], tri[(i + 1) % 3]);
        let (pin, qin) = (p.c.z >= near, q.c.z >= near);
        if pin {
            out.push(p);
        }
        if pin != qin {
            let t = (near - p.c.z) / (q.c.z - p.c.z);
            out.push(CamVertex {
                c: p.c + (q.c - p.c) * t,
                n: p.n + (q.n - p.n) * t,
            });
        }
    }
    out
}

/// Twice the signed area of the triangle (a, b, p). Only the sign convention's consistency
/// matters: [`raster_triangle`] orders vertices so that inside samples give three values ≥ 0.
#[inline]
fn edge(ax: f32, ay: f32, bx: f32, by: f32, px: f32, py: f32) -> f32 {
    (bx - ax) * (py - ay) - (by - ay) * (px - ax)
}

fn raster_triangle(
    frame: &mut Frame,
    mut v: [ScreenVertex; 3],
    id: u32,
    color: &[f32; 3],
    shading: &Shading,
) {
    let mut area = edge(v[0].x, v[0].y, v[1].x, v[1].y, v[2].x, v[2].y);
    if area.is_nan() || area.abs() <= 1e-9 {
        return; // degenerate or NaN
    }
    if area < 0.0 {
        v.swap(1, 2);
        area = -area;
    }
    let min_x = v.iter().map(|p| p.x).fold(f32::INFINITY, f32::min);
    let max_x = v.iter().map(|p| p.x).fold(f32::NEG_INFINITY, f32::max);
    let min_y = v.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    let max_y = v.iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max);
    // Samples at pixel centres (x + 0.5, y + 0.5) inside the bounding box.
    let x0 = (min_x - 0.5).ceil().max(0.0) as usize;
    let y0 = (min_y - 0.5).ceil().max(0.0) as usize;
    let x1 = ((max_x - 0.5).floor().min(frame.w as f32 - 1.0)).max(-1.0);
    let y1 = ((max_y - 0.5).floor().min(frame.h as f32 - 1.0)).max(-1.0);
    if x1 < 0.0 || y1 < 0.0 {
        return;
    }
    let (x1, y1) = (x1 as usize, y1 as usize);
    let inv_area = 1.0 / area;
    for y in y0..=y1 {
        let py = y as f32 + 0.5;
        let row = y * frame.w;
        for x in x0..=x1 {
            let px = x as f32 + 0.5;
            let w0 = edge(v[1].x, v[1].y, v[2].x, v[2].y, px, py);
            let w1 = edge(v[2].x, v[2].y, v[0].x, v[0].y, px, py);
            let w2 = edge(v[0].x, v[0].y, v[1].x, v[1].y, px, py);
            if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                continue;
            }
            let (b0, b1, b2) = (w0 * inv_area, w1 * inv_area, w2 * inv_area);
            let inv_z = b0 * v[0].inv_z + b1 * v[1].inv_z + b2 * v[2].inv_z;
            if inv_z.is_nan() || inv_z <= 0.0 {
                continue;
            }
            let z = 1.0 / inv_z;
            let i = row + x;
            // Coplanar faces of different bodies (touching boxes) would z-fight into noise;
            // the first drawn wins unless the new one is clearly (relative 2e-5) in front.
            if z < frame.depth[i] * (1.0 - 2e-5) {
                let n = (v[0].n_over_z * b0 + v[1].n_over_z * b1 + v[2].n_over_z * b2)
                    .try_normalize(1e-20)
                    .unwrap_or(shading.head_dir);
                frame.depth[i] = z;
                frame.id[i] = id;
                frame.color[i] = shading.shade(&n, color);
            }
        }
    }
}

/// Darkens samples on both sides of a change of body or a depth jump.
fn draw_edges(frame: &mut Frame, options: &RenderOptions) {
    let (w, h) = (frame.w, frame.h);
    let mut mark = vec![false; w * h];
    let jump = options.edge_depth_jump.max(0.0);
    let differs = |i: usize, j: usize| {
        let (a, b) = (frame.id[i], frame.id[j]);
        if a != b {
            return true;
        }
        if a == 0 {
            return false;
        }
        let (da, db) = (frame.depth[i], frame.depth[j]);
        (da - db).abs() > jump * da.min(db)
    };
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if x + 1 < w && differs(i, i + 1) {
                mark[i] = true;
                mark[i + 1] = true;
            }
            if y + 1 < h && differs(i, i + w) {
                mark[i] = true;
                mark[i + w] = true;
            }
        }
    }
    let k = options.edge_darkness.clamp(0.0, 1.0);
    for (c, m) in frame.color.iter_mut().zip(&mark) {
        if *m {
            *c = c.map(|v| v * k);
        }
    }
}

/// Box filter of `ss`×`ss` samples per output pixel.
fn downsample(frame: &Frame, ss: usize, width: u32, height: u32) -> Image {
    let mut img = Image::new(width, height, [0, 0, 0]);
    let norm = 1.0 / (ss * ss) as f32;
    for y in 0..height as usize {
        for x in 0..width as usize {
            let mut acc = [0.0f32; 3];
            for sy in 0..ss {
                let row = (y * ss + sy) * frame.w + x * ss;
                for c in &frame.color[row..row + ss] {
                    for k in 0..3 {
                        acc[k] += c[k];
                    }
                }
            }
            img.set_pixel(
                x as u32,
                y as u32,
                acc.map(|a| (a * norm * 255.0).round().clamp(0.0, 255.0) as u8),
            );
        }
    }
    img
}
