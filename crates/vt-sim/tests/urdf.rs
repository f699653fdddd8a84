//! URDF loading: the shipped hand model, every validation error, and no panic on any input.

use crate::common;

use proptest::prelude::*;
use std::path::Path;
use vt_sim::*;

const ADROIT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/urdf/adroit_arm_hand.urdf"
);

#[test]
fn adroit_model_has_thirty_named_joints_and_frames() {
    let m = load_urdf(ADROIT).unwrap();
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    assert_eq!(m.num_dofs(), 30);
    let names = m.dof_names();
    assert_eq!(
        &names[..8],
        &["ARTx", "ARTy", "ARTz", "ARRx", "ARRy", "ARRz", "WRJ1", "WRJ0"]
    );
    assert_eq!(names[29], "THJ0");
    for f in ["fftip", "mftip", "rftip", "lftip", "thtip", "grasp_point"] {
        let id = m.link_id(f).unwrap();
        assert!(m.is_pure_frame(id), "{f} should be a massless frame");
    }
    let j = m.dof(m.joint_id("FFJ2").unwrap());
    let l = j.limits.unwrap();
    assert_eq!((l.lower, l.upper), (0.0, 1.571));
    assert_eq!(j.servo.kp, 1.0);
    assert!((j.servo.armature - 0.001).abs() < 1e-12);
    // The grasp point is 4 cm below the palm centre along the palm normal (palm −y).
    let gp = m.frame_by_name("grasp_point").unwrap();
    let pc = m.frame_by_name("palm_center").unwrap();
    assert_eq!(gp.body, pc.body);
    let d = gp.offset.translation.vector - pc.offset.translation.vector;
    assert!((d - nalgebra::Vector3::new(0.0, -0.04, 0.0)).norm() < 1e-12);
}

#[test]
fn fixture_robot_parses() {
    let m = common::robot(common::LIFT_HAND);
    assert_eq!(m.dof_names(), vec!["lift", "wrist", "f1", "f2"]);
    assert!(m.is_pure_frame(m.link_id("tip1").unwrap()));
}

fn parse(xml: &str) -> Result<RobotModel, SimError> {
    parse_urdf(xml, Path::new("bad.urdf"))
}

fn err_line(xml: &str) -> String {
    let e = parse(xml).expect_err("must be rejected");
    let s = e.to_string();
    assert!(!s.contains('\n'), "error must be one line: {s}");
    assert!(s.contains("bad.urdf"), "error must name the file: {s}");
    s
}

const TWO_LINKS: &str = r#"<robot name="r"><link name="a"/><link name="b"/>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/><limit lower="LO" upper="HI" effort="1" velocity="1"/></joint></robot>"#;

#[test]
fn missing_links_are_named() {
    let ok = TWO_LINKS.replace("LO", "0").replace("HI", "1");
    let s = err_line(&ok.replace("<child link=\"b\"/>", "<child link=\"nope\"/>"));
    assert!(
        s.contains("joint `j`") && s.contains("child link `nope`"),
        "{s}"
    );
    let s = err_line(&ok.replace("<parent link=\"a\"/>", "<parent link=\"ghost\"/>"));
    assert!(s.contains("parent link `ghost`"), "{s}");
    let e = parse(&ok.replace("<child link=\"b\"/>", "<child link=\"nope\"/>")).unwrap_err();
    assert!(matches!(e, SimError::MissingLink { role: "child", .. }));
}

#[test]
fn cycles_and_double_parents_are_rejected() {
    let cyc = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
      <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>
      <joint name="cb" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"#;
    let s = err_line(cyc);
    assert!(s.contains("two parent joints"), "{s}");
    let cyc2 = r#"<robot name="r"><link name="a"/><link name="b"/>
      <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
      <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#;
    let e = parse(cyc2).unwrap_err();
    assert!(matches!(e, SimError::NotATree { .. }), "{e}");
    assert!(e.to_string().contains("cycle"), "{e}");
}

#[test]
fn bad_limits_mass_type_and_nan_are_named() {
    let s = err_line(&TWO_LINKS.replace("LO", "1.0").replace("HI", "0.5"));
    assert!(
        s.contains("joint `j`") && s.contains("lower limit 1 > upper limit 0.5"),
        "{s}"
    );

    let mass = r#"<robot name="r"><link name="a"><inertial><mass value="-2"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>"#;
    let s = err_line(mass);
    assert!(s.contains("link `a`") && s.contains("-2"), "{s}");
    assert!(matches!(parse(mass).unwrap_err(), SimError::BadMass { .. }));
    let s = err_line(&mass.replace("-2", "nan"));
    assert!(s.contains("link `a`") && s.contains("mass"), "{s}");
    // Mass 0 is a massless link (here the static root), not an error: see tests/urdf_interop.rs.
    let zero = parse(&mass.replace("-2", "0")).unwrap();
    assert!(zero.links[0].inertial.is_none());

    let s = err_line(
        &TWO_LINKS
            .replace("LO", "0")
            .replace("HI", "1")
            .replace("revolute", "helical"),
    );
    assert!(
        s.contains("joint `j`") && s.contains("unknown joint type `helical`"),
        "{s}"
    );

    let s = err_line(&TWO_LINKS.replace("LO", "nan").replace("HI", "1"));
    assert!(
        s.contains("joint `j` <limit>") && s.contains("lower"),
        "{s}"
    );
    let s = err_line(&TWO_LINKS.replace("LO", "0").replace("HI", "1.x"));
    assert!(
        s.contains("joint `j` <limit>") && s.contains("not a number"),
        "{s}"
    );
    let inf_origin = TWO_LINKS.replace("LO", "0").replace("HI", "1").replace(
        "<parent link=\"a\"/>",
        "<parent link=\"a\"/><origin xyz=\"0 inf 0\"/>",
    );
    let e = parse(&inf_origin).unwrap_err();
    assert!(matches!(e, SimError::NotFinite { .. }), "{e}");
}

#[test]
fn missing_mesh_and_malformed_xml_are_reported() {
    let mesh = r#"<robot name="r"><link name="a"><collision><geometry><mesh filename="package://r/meshes/none.stl"/></geometry></collision></link></robot>"#;
    let e = parse(mesh).unwrap_err();
    assert!(matches!(e, SimError::BadMesh { .. }), "{e}");
    let s = e.to_string();
    assert!(
        s.contains("link `a` <mesh>") && s.contains("none.stl") && s.contains("not found"),
        "{s}"
    );
    let s = err_line("<robot name=\"r\"><link name=\"a\"</robot>");
    assert!(s.contains("malformed XML"), "{s}");
    let s = err_line("<robot name=\"r\"></robot>");
    assert!(s.contains("no links"), "{s}");
    let s = err_line(&TWO_LINKS.replace(
        r#"<limit lower="LO" upper="HI" effort="1" velocity="1"/>"#,
        "",
    ));
    assert!(s.contains("needs <limit>"), "{s}");
}

#[test]
fn meshes_load_from_obj_and_stl() {
    let dir = tempfile::tempdir().unwrap();
    // A unit tetrahedron, as OBJ and as ASCII STL.
    std::fs::write(
        dir.path().join("t.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    )
    .unwrap();
    let stl = "solid t\n".to_string()
        + &[[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
            .iter()
            .map(|t| {
                let v = [
                    [0.0, 0.0, 0.0],
                    [1.0, 0.0, 0.0],
                    [0.0, 1.0, 0.0],
                    [0.0, 0.0, 1.0],
                ];
                let mut s = "facet normal 0 0 0\nouter loop\n".to_string();
                for &i in t {
                    s += &format!("vertex {} {} {}\n", v[i][0], v[i][1], v[i][2]);
                }
                s + "endloop\nendfacet\n"
            })
            .collect::<String>()
        + "endsolid t\n";
    std::fs::write(dir.path().join("t.stl"), stl).unwrap();
    for f in ["t.obj", "t.stl"] {
        let xml = format!(
            r#"<robot name="r"><link name="a"><collision><geometry><mesh filename="{f}" scale="0.1 0.1 0.1"/></geometry></collision></link></robot>"#
        );
        let m = parse_urdf(&xml, &dir.path().join("r.urdf")).unwrap();
        let Shape::Mesh {
            vertices,
            triangles,
            ..
        } = &m.links[0].collisions[0].shape
        else {
            panic!("expected a mesh")
        };
        assert_eq!(triangles.len(), 4, "{f}");
        let vol = m.links[0].collisions[0].shape.volume();
        assert!((vol - 0.001 / 6.0).abs() < 1e-9, "{f}: volume {vol}");
        assert!(vertices.iter().all(|v| v.coords.amax() <= 0.1 + 1e-9));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, .. ProptestConfig::default() })]

    /// Random edits of a valid URDF (deleting, duplicating or replacing a span with junk)
    /// never panic: they parse or give an error.
    #[test]
    fn malformed_urdf_never_panics(start in 0usize..4000, len in 0usize..40, junk in "[<>/=\" a-z0-9.\\-]{0,12}", mode in 0u8..3) {
        let base = common::LIFT_HAND;
        let start = start % base.len();
        let end = (start + len).min(base.len());
        if base.is_char_boundary(start) && base.is_char_boundary(end) {
            let text = match mode {
                0 => format!("{}{}", &base[..start], &base[end..]),
                1 => format!("{}{}{}", &base[..end], &base[start..end], &base[end..]),
                _ => format!("{}{}{}", &base[..start], junk, &base[end..]),
            };
            let _ = parse_urdf(&text, Path::new("fuzz.urdf"));
        }
    }

    /// Any numeric attribute value, however wrong, gives a result and no panic.
    #[test]
    fn any_number_text_never_panics(v in "\\PC{0,10}") {
        let text = TWO_LINKS.replace("LO", &v.replace('"', "")).replace("HI", "1");
        let _ = parse_urdf(&text, Path::new("fuzz.urdf"));
    }
}
