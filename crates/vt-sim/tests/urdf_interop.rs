//! URDFs as ROS and PyBullet users write them (issue 14): each construct in a small URDF of our
//! own, the model it must give, and the malformed files that must keep failing with a one-line
//! error naming the file, the element and its line. (Search paths from `ROS_PACKAGE_PATH` and
//! the working directory are process-wide: they are tested in `urdf_environment.rs`.)

use std::path::{Path, PathBuf};
use vt_sim::*;

/// A closed tetrahedron as ASCII STL (10 cm).
const TETRA_STL: &str = "solid t
facet normal 0 0 0
outer loop
vertex 0 0 0
vertex 0 0.1 0
vertex 0.1 0 0
endloop
endfacet
facet normal 0 0 0
outer loop
vertex 0 0 0
vertex 0.1 0 0
vertex 0 0 0.1
endloop
endfacet
facet normal 0 0 0
outer loop
vertex 0 0 0
vertex 0 0 0.1
vertex 0 0.1 0
endloop
endfacet
facet normal 0 0 0
outer loop
vertex 0.1 0 0
vertex 0 0.1 0
vertex 0 0 0.1
endloop
endfacet
endsolid t
";

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

/// A one-link robot whose collision is the mesh `filename`.
fn mesh_robot(filename: &str) -> String {
    format!(
        r#"<robot name="m"><link name="base"><collision><geometry><mesh filename="{filename}"/></geometry></collision></link></robot>"#
    )
}

fn mesh_path(m: &RobotModel) -> PathBuf {
    match &m.links[0].collisions[0].shape {
        Shape::Mesh { path, .. } => path.clone(),
        other => panic!("expected a mesh, got {other:?}"),
    }
}

/// The error of a file that must be rejected: one line, naming the file.
fn rejected(xml: &str) -> String {
    let e = parse_urdf(xml, Path::new("bad.urdf")).expect_err("must be rejected");
    let s = e.to_string();
    assert!(!s.contains('\n'), "one line: {s}");
    assert!(s.contains("bad.urdf"), "names the file: {s}");
    s
}

#[test]
fn package_urls_resolve_in_the_urdf_folder_its_ancestors_and_sibling_packages() {
    let ws = tempfile::tempdir().unwrap();
    let mesh = ws.path().join("xarm_description/meshes/link.stl");
    write(&mesh, TETRA_STL);
    let url = "package://xarm_description/meshes/link.stl";
    // The URDF inside its own package (an ancestor is called like the package) ...
    let own = ws.path().join("xarm_description/urdf/xarm.urdf");
    write(&own, &mesh_robot(url));
    // ... and in a sibling package of the same workspace (an ancestor holds the package).
    let sibling = ws.path().join("xarm_gripper/urdf/gripper.urdf");
    write(&sibling, &mesh_robot(url));
    let canonical = mesh.canonicalize().unwrap();
    for urdf in [&own, &sibling] {
        let m = load_urdf(urdf).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(mesh_path(&m).canonicalize().unwrap(), canonical);
        assert!(mesh_path(&m).is_absolute());
    }
}

#[test]
fn package_urls_without_a_package_name_and_plain_paths_are_relative_to_the_urdf() {
    let dir = tempfile::tempdir().unwrap();
    write(&dir.path().join("robot/meshes/t.stl"), TETRA_STL);
    write(&dir.path().join("robot/t.stl"), TETRA_STL);
    for (url, want) in [
        ("package:///meshes/t.stl", "robot/meshes/t.stl"),
        ("package://t.stl", "robot/t.stl"),
        ("meshes/t.stl", "robot/meshes/t.stl"),
        // PyBullet's habit: the package name stands for the URDF's own folder.
        ("package://some_pkg/meshes/t.stl", "robot/meshes/t.stl"),
    ] {
        let urdf = dir.path().join("robot/r.urdf");
        write(&urdf, &mesh_robot(url));
        let m = load_urdf(&urdf).unwrap_or_else(|e| panic!("{url}: {e}"));
        assert_eq!(
            mesh_path(&m).canonicalize().unwrap(),
            dir.path().join(want).canonicalize().unwrap(),
            "{url}"
        );
    }
    let file_url = format!(
        "file://{}",
        dir.path().join("robot/t.stl").to_string_lossy()
    );
    let urdf = dir.path().join("robot/f.urdf");
    write(&urdf, &mesh_robot(&file_url));
    load_urdf(&urdf).unwrap();
}

#[test]
fn a_package_found_nowhere_is_one_line_naming_the_package_and_where_to_set_it() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("r.urdf");
    write(&urdf, &mesh_robot("package://nowhere_pkg/meshes/x.stl"));
    let e = load_urdf(&urdf).unwrap_err();
    assert!(matches!(e, SimError::BadMesh { .. }), "{e}");
    let s = e.to_string();
    assert!(!s.contains('\n'), "{s}");
    assert!(
        s.contains("link `base` <mesh> (line 1)")
            && s.contains("package `nowhere_pkg` not found")
            && s.contains("ROS_PACKAGE_PATH"),
        "{s}"
    );
}

const INERTIA: &str = r#"<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>"#;

#[test]
fn mass_zero_and_missing_inertials_are_massless_links_warned_about_where_nothing_moved_has_mass() {
    let xml = format!(
        r#"<robot name="r">
  <link name="base"><inertial><mass value="0"/>{INERTIA}</inertial>
    <collision><geometry><box size="0.2 0.2 0.02"/></geometry></collision></link>
  <link name="tool0"><inertial><mass value="0.0"/>{INERTIA}</inertial></link>
  <link name="arm"><inertial><mass value="1"/>{INERTIA}</inertial></link>
  <link name="pad"/>
  <link name="ghost">
    <collision><geometry><sphere radius="0.01"/></geometry></collision></link>
  <joint name="fix_tool" type="fixed"><parent link="base"/><child link="tool0"/></joint>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <joint name="fix_pad" type="fixed"><parent link="arm"/><child link="pad"/></joint>
  <joint name="spin" type="continuous"><parent link="arm"/><child link="ghost"/></joint>
</robot>"#
    );
    let m = parse_urdf(&xml, Path::new("r.urdf")).unwrap();
    for name in ["base", "tool0", "pad", "ghost"] {
        assert!(
            m.link(m.link_id(name).unwrap()).inertial.is_none(),
            "{name}"
        );
    }
    assert!(m.is_pure_frame(m.link_id("tool0").unwrap()));
    // The static root and the frames are as documented; only `ghost` moves without mass.
    assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
    let w = &m.warnings[0];
    assert!(
        w.contains("r.urdf")
            && w.contains("link `ghost` (line 7)")
            && w.contains("joint `spin`")
            && !w.contains('\n'),
        "{w}"
    );
    // A massless link that moves a massive link beyond it is no warning.
    let carried = xml.replace(
        r#"<link name="pad"/>"#,
        r#"<link name="pad"/><link name="weight"><inertial><mass value="0.1"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>"#,
    )
    .replace(
        "</robot>",
        r#"<joint name="stacked" type="revolute"><parent link="ghost"/><child link="weight"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>"#,
    );
    let m = parse_urdf(&carried, Path::new("r.urdf")).unwrap();
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
}

const ONE_JOINT: &str = r#"<robot name="r" VERSION><link name="a"/><link name="b"/>
<joint name="j" type="TYPE"><parent link="a"/><child link="b"/>LIMIT</joint></robot>"#;

fn one_joint(version: &str, ty: &str, limit: &str) -> String {
    ONE_JOINT
        .replace("VERSION", version)
        .replace("TYPE", ty)
        .replace("LIMIT", limit)
}

#[test]
fn limit_attributes_default_as_the_urdf_spec_says() {
    let limits = |xml: &str| {
        let m = parse_urdf(xml, Path::new("r.urdf")).unwrap_or_else(|e| panic!("{e}"));
        let l = m.dof(JointId(0)).limits.unwrap();
        let range_warnings = m.warnings.iter().filter(|w| w.contains("<limit>")).count();
        (l.lower, l.upper, l.effort, l.velocity, range_warnings)
    };
    // URDF 1.0: lower and upper default to 0 (an empty range is warned about).
    let only_upper = one_joint(
        "",
        "revolute",
        r#"<limit upper="1.5" effort="2" velocity="3"/>"#,
    );
    assert_eq!(limits(&only_upper), (0.0, 1.5, 2.0, 3.0, 0));
    let none = one_joint("", "prismatic", r#"<limit effort="2" velocity="3"/>"#);
    assert_eq!(limits(&none), (0.0, 0.0, 2.0, 3.0, 1));
    let m = parse_urdf(&none, Path::new("r.urdf")).unwrap();
    assert!(
        m.warnings
            .iter()
            .any(|w| w.contains("joint `j` (line 2) <limit>") && w.contains("cannot move")),
        "{:?}",
        m.warnings
    );
    // A continuous joint's <limit> carries only effort and velocity.
    let cont = one_joint("", "continuous", r#"<limit effort="2" velocity="3"/>"#);
    let m = parse_urdf(&cont, Path::new("r.urdf")).unwrap();
    let l = m.dof(JointId(0)).limits.unwrap();
    assert_eq!((l.lower, l.upper), (f64::NEG_INFINITY, f64::INFINITY));
    // URDF 1.2: omitted limits mean none.
    let v12 = one_joint(r#"version="1.2""#, "revolute", "<limit/>");
    let inf = f64::INFINITY;
    assert_eq!(limits(&v12), (-inf, inf, inf, inf, 0));
    // Before 1.2, effort and velocity are required: one line naming the element and its line.
    for (attr, limit) in [
        ("velocity", r#"<limit lower="0" upper="1" effort="1"/>"#),
        ("effort", r#"<limit lower="0" upper="1" velocity="1"/>"#),
    ] {
        let s = rejected(&one_joint("", "revolute", limit));
        assert!(
            s.contains("joint `j` <limit> (line 2)") && s.contains(&format!("`{attr}`")),
            "{s}"
        );
    }
}

const CLEAN: &str = r#"<robot name="r">
<link name="a"/>
<link name="b"><inertial><mass value="0.5"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.1" rpy="0 0 0.5"/>
<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

#[test]
fn xml_declarations_and_comments_where_ros_and_pybullet_accept_them() {
    let clean = parse_urdf(CLEAN, Path::new("r.urdf")).unwrap();
    let variants = [
        // A comment header, then the declaration (tinyxml accepts it; the XML spec does not).
        format!("<!-- generated by hand -->\n<?xml version=\"1.0\" encoding=\"utf-8\"?>\n{CLEAN}"),
        format!("\n\n  <?xml version=\"1.0\"?>\n{CLEAN}"),
        format!("\u{feff}<?xml version=\"1.0\"?>{CLEAN}"),
        format!("<?xml version=\"1.0\" ?>\n<!-- a -->\n<!-- b -->\n{CLEAN}\n<!-- trailing -->\n"),
        // Comments inside elements, between links, inside joints.
        CLEAN
            .replace(
                "<link name=\"a\"/>",
                "<!-- root --><link name=\"a\"><!-- empty --></link>",
            )
            .replace("<axis", "<!-- the axis: --> <axis")
            .replace("</joint>", "<!-- end of j --></joint>")
            .replace(
                "<inertial>",
                "<inertial><!-- a comment\n spanning lines -->",
            ),
    ];
    for text in &variants {
        let m = parse_urdf(text, Path::new("r.urdf")).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(m, clean, "{text}");
    }
    // Errors after a moved declaration still name the right line.
    let bad = variants[0].replace("velocity=\"1\"", "velocity=\"x\"");
    let s = parse_urdf(&bad, Path::new("r.urdf"))
        .unwrap_err()
        .to_string();
    assert!(s.contains("joint `j` <limit> (line 7)"), "{s}");
}

#[test]
fn malformed_files_keep_failing_on_one_line_with_the_element_and_line() {
    let four_rpy = CLEAN.replace("rpy=\"0 0 0.5\"", "rpy=\"0 0 0.5 1\"");
    let s = rejected(&four_rpy);
    assert!(
        s.contains("joint `j` <origin> (line 4)") && s.contains("must hold 3 number(s)"),
        "{s}"
    );
    let xacro_value = CLEAN.replace("upper=\"1\"", "upper=\"${pi/2}\"");
    let s = rejected(&xacro_value);
    assert!(
        s.contains("joint `j` <limit> (line 5)") && s.contains("xacro"),
        "{s}"
    );
    let xacro_element = CLEAN
        .replace(
            "<robot name=\"r\">",
            "<robot name=\"r\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">",
        )
        .replace(
            "<link name=\"a\"/>",
            "<xacro:property name=\"len\" value=\"0.1\"/>\n<link name=\"a\"/>",
        );
    let s = rejected(&xacro_element);
    assert!(
        s.contains("<property> (line 2)") && s.contains("xacro"),
        "{s}"
    );
    let undeclared = CLEAN.replace(
        "<link name=\"a\"/>",
        "<xacro:include filename=\"arm.xacro\"/><link name=\"a\"/>",
    );
    let s = rejected(&undeclared);
    assert!(s.contains("malformed XML") && s.contains("2:"), "{s}");
    let filename = CLEAN.replace(
        "<link name=\"a\"/>",
        "<link name=\"a\"><collision><geometry><mesh filename=\"$(find arm)/m.stl\"/></geometry></collision></link>",
    );
    let s = rejected(&filename);
    assert!(
        s.contains("link `a` <mesh> (line 2)") && s.contains("xacro"),
        "{s}"
    );
    let spherical = CLEAN.replace("revolute", "spherical");
    let s = rejected(&spherical);
    assert!(
        s.contains("joint `j` (line 4)") && s.contains("`spherical` is not URDF"),
        "{s}"
    );
    let no_limit = one_joint("", "revolute", "");
    let s = rejected(&no_limit);
    assert!(s.contains("needs <limit>"), "{s}");
}

#[test]
fn pybullet_contact_friction_is_kept() {
    let xml = r#"<?xml version="1.0"?>
<robot name="cube.urdf">
  <link name="baseLink">
    <contact><lateral_friction value="0.7"/><rolling_friction value="0.0"/><spinning_friction value="0.001"/></contact>
    <inertial><origin rpy="0 0 0" xyz="0 0 0"/><mass value="0.2"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual><geometry><box size="0.05 0.05 0.05"/></geometry><material name="white"><color rgba="1 1 1 1"/></material></visual>
    <collision><geometry><box size="0.05 0.05 0.05"/></geometry></collision>
  </link>
</robot>"#;
    let m = parse_urdf(xml, Path::new("cube.urdf")).unwrap();
    assert_eq!(m.links[0].contact_friction, Some(0.7));
    let s = rejected(&xml.replace("0.7", "-1"));
    assert!(
        s.contains("link `baseLink`") && s.contains("negative"),
        "{s}"
    );
}
