//! URDF loading against the process's environment: package search paths from
//! `ROS_PACKAGE_PATH` / `AMENT_PREFIX_PATH`, and the working directory. One test in its own
//! binary, because both are process-wide and tests in one binary run on parallel threads.

use std::path::Path;
use vt_sim::*;

fn write(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

const CUBE_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

#[test]
fn package_search_paths_and_working_directories() {
    let root = tempfile::tempdir().unwrap();
    let root = root.path().canonicalize().unwrap();
    // A package installed elsewhere, found only through the environment.
    write(
        &root.join("ros_ws/src/gripper_pkg/meshes/finger.obj"),
        CUBE_OBJ,
    );
    write(&root.join("ament/share/hand_pkg/meshes/palm.obj"), CUBE_OBJ);
    let urdf = root.join("robots/hand/hand.urdf");
    write(
        &urdf,
        r#"<robot name="hand">
  <link name="palm"><collision><geometry><mesh filename="package://hand_pkg/meshes/palm.obj" scale="0.05 0.05 0.01"/></geometry></collision></link>
  <link name="finger"><inertial><mass value="0.01"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <collision><geometry><mesh filename="package://gripper_pkg/meshes/finger.obj" scale="0.01 0.01 0.04"/></geometry></collision></link>
  <joint name="j" type="revolute"><parent link="palm"/><child link="finger"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
</robot>"#,
    );
    std::env::remove_var("ROS_PACKAGE_PATH");
    std::env::remove_var("AMENT_PREFIX_PATH");
    let e = load_urdf(&urdf).unwrap_err().to_string();
    assert!(e.contains("package `hand_pkg` not found"), "{e}");
    std::env::set_var("AMENT_PREFIX_PATH", root.join("ament"));
    let e = load_urdf(&urdf).unwrap_err().to_string();
    assert!(e.contains("package `gripper_pkg` not found"), "{e}");
    let elsewhere =
        std::env::join_paths([root.join("nothing_here"), root.join("ros_ws/src")]).unwrap();
    std::env::set_var("ROS_PACKAGE_PATH", &elsewhere);
    let absolute = load_urdf(&urdf).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(absolute.links.len(), 2);

    // The same file, named relative to two working directories, gives the same model.
    let mut models = Vec::new();
    for (cwd, name) in [
        (root.join("robots"), "hand/hand.urdf"),
        (
            root.join("ros_ws/src/gripper_pkg"),
            "../../../robots/hand/hand.urdf",
        ),
    ] {
        std::env::set_current_dir(&cwd).unwrap();
        let mut m = load_urdf(name).unwrap_or_else(|e| panic!("from {cwd:?}: {e}"));
        assert_eq!(m.source, Path::new(name), "errors name the file as given");
        m.source = absolute.source.clone();
        models.push(m);
    }
    assert_eq!(models[0], models[1]);
    assert_eq!(models[0], absolute);
    for l in &models[0].links {
        let Shape::Mesh { path, .. } = &l.collisions[0].shape else {
            panic!("mesh")
        };
        assert!(path.is_absolute(), "{path:?}");
    }
}
