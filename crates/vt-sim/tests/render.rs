//! The software renderer: pixel tests on tiny images, depth order, determinism, PNG output.

use crate::common;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use vt_sim::render::{
    bounding_sphere, object_drawables, render, render_views, render_with, robot_drawables,
    table_drawable, Camera, Drawable, Image, Light, RenderOptions,
};
use vt_sim::*;

const RED: [u8; 3] = [220, 30, 30];
const BLUE: [u8; 3] = [30, 30, 220];

fn at(x: f32, y: f32, z: f32) -> Isometry3<f32> {
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
}

/// No anti-aliasing and no edges: every pixel is exactly one body's shaded colour.
fn plain() -> RenderOptions {
    RenderOptions {
        supersample: 1,
        edges: false,
        ..RenderOptions::default()
    }
}

/// 32×32 camera on the +z axis, 3 m away, looking at the origin; 1 m spans ~17 pixels.
fn top_camera() -> Camera {
    Camera::look_at(
        Point3::new(0.0, 0.0, 3.0),
        Point3::origin(),
        Vector3::y(),
        0.6,
        32,
        32,
    )
    .unwrap()
}

fn dominant(c: [u8; 3]) -> usize {
    (0..3).max_by_key(|&i| c[i]).unwrap()
}

fn box_shape() -> Shape {
    Shape::Box {
        size: Vector3::new(1.0, 1.0, 0.1),
    }
}

fn sphere() -> Shape {
    Shape::Sphere { radius: 0.2 }
}

#[test]
fn red_sphere_in_front_of_blue_box() {
    let (b, s) = (box_shape(), sphere());
    let scene = [
        Drawable::new(&b, at(0.0, 0.0, 0.0), BLUE),
        Drawable::new(&s, at(0.0, 0.0, 0.5), RED),
    ];
    let opts = plain();
    let img = render_with(&scene, &top_camera(), &Light::default(), &opts);
    assert_eq!((img.width(), img.height()), (32, 32));
    let centre = img.pixel(16, 16).unwrap();
    assert_eq!(dominant(centre), 0, "centre {centre:?} should be red");
    assert!(centre[0] > 100 && centre[1] < 60, "centre {centre:?}");
    // x = ±0.4 m on the box (outside the sphere, inside the box): 16 ± 6.9 pixels.
    for (x, y) in [(23, 16), (9, 16), (16, 23), (16, 9)] {
        let c = img.pixel(x, y).unwrap();
        assert_eq!(dominant(c), 2, "({x},{y}) = {c:?} should be blue");
    }
    for (x, y) in [(0, 0), (31, 0), (0, 31), (31, 31), (16, 0), (0, 16)] {
        assert_eq!(img.pixel(x, y), Some(opts.background), "({x},{y})");
    }
    assert_eq!(img.pixel(32, 0), None);
}

#[test]
fn depth_order_does_not_depend_on_drawing_order() {
    let (b, s) = (box_shape(), sphere());
    let cam = top_camera();
    let light = Light::default();
    let box_first = [
        Drawable::new(&b, at(0.0, 0.0, 0.0), BLUE),
        Drawable::new(&s, at(0.0, 0.0, 0.5), RED),
    ];
    let sphere_first = [box_first[1].clone(), box_first[0].clone()];
    let a = render_with(&box_first, &cam, &light, &plain());
    let b2 = render_with(&sphere_first, &cam, &light, &plain());
    assert_eq!(a, b2);
    // The sphere behind the box is hidden: the centre is blue.
    let behind = [
        Drawable::new(&s, at(0.0, 0.0, -0.5), RED),
        Drawable::new(&b, at(0.0, 0.0, 0.0), BLUE),
    ];
    let img = render_with(&behind, &cam, &light, &plain());
    assert_eq!(dominant(img.pixel(16, 16).unwrap()), 2);
}

#[test]
fn same_input_gives_same_bytes() {
    let (b, s) = (box_shape(), sphere());
    let cap = Shape::Capsule {
        radius: 0.05,
        length: 0.3,
    };
    let cyl = Shape::Cylinder {
        radius: 0.1,
        length: 0.2,
    };
    let q = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1);
    let scene = [
        Drawable::new(
            &b,
            Isometry3::from_parts(Translation3::new(0.1, 0.0, 0.0), q),
            BLUE,
        ),
        Drawable::new(&s, at(0.2, 0.1, 0.5), RED),
        Drawable::new(&cap, at(-0.3, 0.2, 0.3), [200, 200, 200]),
        Drawable::new(&cyl, at(0.3, -0.3, 0.2), [20, 200, 20]),
    ];
    let cam = Camera::look_at(
        Point3::new(1.0, -1.5, 1.2),
        Point3::origin(),
        Vector3::z(),
        0.8,
        48,
        36,
    )
    .unwrap();
    let a = render(&scene, &cam, &Light::default());
    let b2 = render(&scene, &cam, &Light::default());
    assert_eq!(a.data(), b2.data());
    assert_eq!(a.data().len(), 48 * 36 * 3);
    // Every shape shows up somewhere: its colour dominates some pixel.
    let mut seen = [false; 3];
    for px in a.data().chunks(3) {
        let c = [px[0], px[1], px[2]];
        if c.iter().max().unwrap() - c.iter().min().unwrap() > 60 {
            seen[dominant(c)] = true;
        }
    }
    assert_eq!(
        seen,
        [true, true, true],
        "red, green and blue bodies visible"
    );
}

#[test]
fn every_primitive_covers_the_centre() {
    let shapes = [
        box_shape(),
        sphere(),
        Shape::Capsule {
            radius: 0.2,
            length: 0.3,
        },
        Shape::Cylinder {
            radius: 0.2,
            length: 0.3,
        },
        Shape::mesh(
            "tetra".into(),
            vec![
                Point3::new(-0.5, -0.5, 0.0),
                Point3::new(0.5, -0.5, 0.0),
                Point3::new(0.0, 0.5, 0.0),
                Point3::new(0.0, 0.0, 0.4),
            ],
            // Mixed windings on purpose: shading must not depend on them.
            vec![[0, 1, 2], [0, 1, 3], [1, 3, 2], [2, 3, 0]],
        )
        .unwrap(),
    ];
    for s in &shapes {
        let img = render_with(
            &[Drawable::new(s, at(0.0, 0.0, 0.0), RED)],
            &top_camera(),
            &Light::default(),
            &plain(),
        );
        let c = img.pixel(16, 16).unwrap();
        assert_eq!(dominant(c), 0, "{s:?}: centre {c:?}");
        // Facing the camera under the headlight and ambient light, never black.
        assert!(c[0] > 80, "{s:?}: centre {c:?} too dark");
        assert_eq!(img.pixel(0, 0), Some(plain().background), "{s:?}");
    }
}

#[test]
fn lit_faces_are_brighter_than_unlit_ones() {
    // A box seen from a corner: top face (towards the key light, +z) beats the others.
    let b = Shape::Box {
        size: Vector3::new(1.0, 1.0, 1.0),
    };
    let cam = Camera::look_at(
        Point3::new(3.0, 3.0, 3.0),
        Point3::origin(),
        Vector3::z(),
        0.6,
        64,
        64,
    )
    .unwrap();
    let light = Light {
        direction: Vector3::z(),
        headlight: 0.0,
        ..Light::default()
    };
    let img = render_with(
        &[Drawable::new(&b, at(0.0, 0.0, 0.0), [200, 200, 200])],
        &cam,
        &light,
        &plain(),
    );
    let top = img.pixel(32, 22).unwrap()[0];
    let side = img.pixel(26, 40).unwrap()[0];
    assert!(top > side + 50, "top {top} side {side}");
    // Side faces get only the ambient term.
    assert_eq!(side, (light.ambient * 200.0).round() as u8);
}

#[test]
fn silhouette_edges_are_dark() {
    let s = sphere();
    let scene = [Drawable::new(&s, at(0.0, 0.0, 0.0), [230, 230, 230])];
    let cam = top_camera();
    let with = render_with(
        &scene,
        &cam,
        &Light::default(),
        &RenderOptions {
            supersample: 1,
            ..RenderOptions::default()
        },
    );
    let without = render_with(&scene, &cam, &Light::default(), &plain());
    let row_min = |img: &Image| (0..32).map(|x| img.pixel(x, 16).unwrap()[0]).min().unwrap();
    assert!(
        row_min(&with) < row_min(&without) / 2,
        "edges {} vs none {}",
        row_min(&with),
        row_min(&without)
    );
    // The sphere's middle is untouched by the edge pass.
    assert_eq!(with.pixel(16, 16), without.pixel(16, 16));
}

#[test]
fn camera_inside_geometry_and_behind_it_do_not_panic() {
    let b = box_shape();
    let scene = [Drawable::new(&b, at(0.0, 0.0, 0.0), BLUE)];
    // Eye inside the box: near-plane clipping, inner faces drawn two-sided.
    let inside = Camera::look_at(
        Point3::new(0.0, 0.0, 0.01),
        Point3::new(1.0, 0.0, 0.0),
        Vector3::z(),
        1.0,
        16,
        16,
    )
    .unwrap();
    let img = render(&scene, &inside, &Light::default());
    assert_eq!(dominant(img.pixel(8, 8).unwrap()), 2);
    // Everything behind the camera: only background.
    let away = Camera::look_at(
        Point3::new(0.0, 0.0, 3.0),
        Point3::new(0.0, 0.0, 4.0),
        Vector3::y(),
        1.0,
        16,
        16,
    )
    .unwrap();
    let img = render_with(&scene, &away, &Light::default(), &plain());
    assert_eq!(img, Image::new(16, 16, plain().background));
}

#[test]
fn bad_cameras_are_typed_errors() {
    let p = Point3::new(1.0, 0.0, 0.0);
    let o = Point3::origin();
    let bad = [
        Camera::look_at(p, p, Vector3::z(), 0.5, 10, 10),
        Camera::look_at(p, o, Vector3::x(), 0.5, 10, 10),
        Camera::look_at(p, o, Vector3::z(), 0.0, 10, 10),
        Camera::look_at(p, o, Vector3::z(), 4.0, 10, 10),
        Camera::look_at(p, o, Vector3::z(), 0.5, 0, 10),
        Camera::look_at(p, o, Vector3::z(), 0.5, 10, 100_000),
        Camera::look_at(
            Point3::new(f32::NAN, 0.0, 0.0),
            o,
            Vector3::z(),
            0.5,
            10,
            10,
        ),
        Camera::framing(o, 0.0, Vector3::x(), Vector3::z(), 0.5, 10, 10),
        Camera::framing(o, 1.0, Vector3::zeros(), Vector3::z(), 0.5, 10, 10),
    ];
    for (i, r) in bad.into_iter().enumerate() {
        assert!(
            matches!(r, Err(SimError::InvalidValue { .. })),
            "case {i}: {r:?}"
        );
    }
}

#[test]
fn framing_keeps_the_sphere_in_view() {
    let s = Shape::Sphere { radius: 0.3 };
    let scene = [Drawable::new(&s, at(1.0, 2.0, 0.5), RED)];
    let (c, r) = bounding_sphere(&scene).unwrap();
    assert!((c - Point3::new(1.0, 2.0, 0.5)).norm() < 1e-6 && (r - 0.3).abs() < 1e-6);
    let cam = Camera::framing(
        c,
        r,
        Vector3::new(1.0, 1.0, -1.0),
        Vector3::z(),
        0.7,
        40,
        30,
    )
    .unwrap();
    let img = render_with(&scene, &cam, &Light::default(), &plain());
    let bg = plain().background;
    assert_eq!(dominant(img.pixel(20, 15).unwrap()), 0);
    // Fits: the border is background all round, and the sphere spans most of the height.
    for x in 0..40 {
        assert_eq!(img.pixel(x, 0), Some(bg));
        assert_eq!(img.pixel(x, 29), Some(bg));
    }
    let covered = (0..30).filter(|&y| img.pixel(20, y) != Some(bg)).count();
    assert!(covered > 20, "sphere covers {covered} of 30 rows");
    assert!(bounding_sphere(&[]).is_none());
}

#[test]
fn png_round_trip() {
    let (b, s) = (box_shape(), sphere());
    let scene = [
        Drawable::new(&b, at(0.0, 0.0, 0.0), BLUE),
        Drawable::new(&s, at(0.0, 0.0, 0.5), RED),
    ];
    let img = render(&scene, &top_camera(), &Light::default());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pic.png");
    img.write_png(&path).unwrap();
    // Overwriting works too (rename over an existing file).
    img.write_png(&path).unwrap();
    let entries: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(entries.len(), 1, "no temp file left behind");
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (32, 32));
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    assert_eq!(&buf[..info.buffer_size()], img.data());
}

#[test]
fn bad_png_paths_are_typed_errors_and_leave_nothing() {
    let img = Image::new(4, 4, [1, 2, 3]);
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no_such_dir").join("pic.png");
    match img.write_png(&missing) {
        Err(SimError::Write { path, .. }) => assert_eq!(path, missing),
        other => panic!("expected Write error, got {other:?}"),
    }
    // The target is an existing directory: rename fails, the temp file is removed.
    let sub = dir.path().join("taken");
    std::fs::create_dir(&sub).unwrap();
    let err = img.write_png(&sub).unwrap_err();
    assert!(matches!(err, SimError::Write { .. }), "{err}");
    assert!(err.to_string().contains("taken"), "{err}");
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("taken")]);
    assert!(std::fs::read_dir(&sub).unwrap().next().is_none());
}

#[test]
fn side_by_side_views() {
    let s = sphere();
    let scene = [Drawable::new(&s, at(0.0, 0.0, 0.0), RED)];
    let cam = top_camera();
    let opts = plain();
    let two = render_views(
        &scene,
        &[cam.clone(), cam.clone()],
        &Light::default(),
        &opts,
    );
    assert_eq!((two.width(), two.height()), (32 + 4 + 32, 32));
    let one = render_with(&scene, &cam, &Light::default(), &opts);
    for y in 0..32 {
        for x in 0..32 {
            assert_eq!(two.pixel(x, y), one.pixel(x, y));
            assert_eq!(two.pixel(x + 36, y), one.pixel(x, y));
        }
        assert_eq!(two.pixel(33, y), Some(opts.background));
    }
}

#[test]
fn robot_object_and_table_helpers() {
    let model = parse_urdf(common::LIFT_HAND, std::path::Path::new("<lift_hand>")).unwrap();
    let poses: Vec<Isometry3<f32>> = model
        .forward_kinematics(&vec![0.0; model.num_dofs()])
        .iter()
        .map(|p| p.cast::<f32>())
        .collect();
    let palm = model.link_id("palm").unwrap();
    let hand = robot_drawables(&model, &poses, |l| if l == palm { RED } else { BLUE }).unwrap();
    let n_collisions: usize = model.links.iter().map(|l| l.collisions.len()).sum();
    assert_eq!(hand.len(), n_collisions);
    assert_eq!(hand.iter().filter(|d| d.color == RED).count(), 1);
    // Shapes sit at link pose · collision origin.
    let f1 = model.link_id("finger1").unwrap();
    let want = poses[f1.0] * model.links[f1.0].collisions[0].origin.cast::<f32>();
    assert!(hand
        .iter()
        .any(|d| (d.pose.translation.vector - want.translation.vector).norm() < 1e-6));
    assert!(matches!(
        robot_drawables(&model, &poses[1..], |_| RED),
        Err(SimError::WrongLength { .. })
    ));

    let obj = ObjectSpec::parse(
        "mass = 0.1\n[[parts]]\nshape = \"sphere\"\nradius = 0.02\npos = [0.0, 0.0, 0.01]\n",
        std::path::Path::new("<inline>"),
    )
    .unwrap();
    let od = object_drawables(&obj, &at(0.0, 0.0, 0.1), [0, 255, 0]);
    assert_eq!(od.len(), 1);
    assert!((od[0].pose.translation.vector.z - 0.11).abs() < 1e-6);

    let table = TableSpec {
        top_z: 0.2,
        ..TableSpec::default()
    };
    let t = table_drawable(&table, [100, 80, 60]);
    let top = t.pose.translation.vector.z + 0.5 * 0.05;
    assert!((top - 0.2).abs() < 1e-6, "table top at {top}");
}
