//! The model crate knows nothing of ROS: its dependency tree (normal dependencies, as a
//! user of `biped_model` gets them) holds no ros2-client, rustdds or mio.

#[test]
fn the_model_crate_depends_on_no_ros_or_dds_crate() {
    let out = std::process::Command::new(env!("CARGO"))
        .args(["tree", "--offline", "-p", "biped_model", "-e", "normal", "--prefix", "none"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(out.status.success(), "cargo tree failed: {}", String::from_utf8_lossy(&out.stderr));
    let tree = String::from_utf8(out.stdout).unwrap();
    let crates: Vec<&str> = tree.lines().filter_map(|l| l.split_whitespace().next()).collect();
    assert!(crates.contains(&"biped_model") && crates.contains(&"nalgebra") && crates.contains(&"quick-xml"), "{tree}");
    for banned in ["ros2-client", "rustdds", "mio", "futures", "smol"] {
        assert!(!crates.contains(&banned), "biped_model depends on {banned}:\n{tree}");
    }
    // The ROS crate, on the other hand, does (the check above could not pass vacuously).
    let out = std::process::Command::new(env!("CARGO"))
        .args(["tree", "--offline", "-p", "biped_dynamics", "-e", "normal", "--prefix", "none"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let tree = String::from_utf8(out.stdout).unwrap();
    assert!(tree.lines().any(|l| l.starts_with("rustdds ")), "the ROS crate uses rustdds");
}
