//! Hostile sizes and values that used to abort, use gigabytes or quote a whole file: large
//! generated robots, axes and angles at the ends of the f64 range, files that are not
//! descriptions at all, and joint names of a megabyte in service requests.

use biped_dynamics::msgs::JointTorquesRequest;
use biped_dynamics::node::engine::Core;
use biped_dynamics::node::settings::{NodeParams, RobotSettings};
use biped_model::urdf_import::robot_from_urdf;
use biped_model::{crba, kinematics, Data, Model};
use std::alloc::{GlobalAlloc, Layout, System};

/// Counts, per thread, the bytes allocated now and the most at any time: tests run on
/// parallel threads, and one test's megabyte names must not count in another's peak.
struct Peak;

thread_local! {
    // const-initialised Cells: no allocation and no destructor, as an allocator needs.
    static NOW: std::cell::Cell<isize> = const { std::cell::Cell::new(0) };
    static PEAK: std::cell::Cell<isize> = const { std::cell::Cell::new(0) };
}

fn count(delta: isize) {
    let _ = NOW.try_with(|now| {
        now.set(now.get() + delta);
        let _ = PEAK.try_with(|p| p.set(p.get().max(now.get())));
    });
}

unsafe impl GlobalAlloc for Peak {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count(layout.size() as isize);
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count(layout.size() as isize);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        count(-(layout.size() as isize));
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Peak = Peak;

/// The most bytes this thread allocated at once while `f` runs, above what it held before.
fn peak_bytes<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let before = NOW.with(|n| n.get());
    PEAK.with(|p| p.set(before));
    let out = f();
    (out, (PEAK.with(|p| p.get()) - before).max(0) as usize)
}


/// A binary tree of `n` joints (`kind`: a URDF joint type), every tenth link with mass.
fn tree_urdf(n: usize, kind: &str) -> String {
    let mut s = String::from("<robot name='big'>");
    for i in 0..=n {
        if i % 10 == 0 {
            s += &format!("<link name='l{i}'><inertial><mass value='1'/><inertia ixx='0.01' ixy='0' ixz='0' iyy='0.01' iyz='0' izz='0.01'/></inertial></link>");
        } else {
            s += &format!("<link name='l{i}'/>");
        }
    }
    for i in 1..=n {
        s += &format!("<joint name='j{i}' type='{kind}'><parent link='l{}'/><child link='l{i}'/><origin xyz='0.01 0 0'/></joint>", (i - 1) / 2);
    }
    s + "</robot>"
}

fn node_core(urdf: String) -> Core {
    Core::new(RobotSettings::from_urdf(&NodeParams::default(), urdf, "test".into()).unwrap()).unwrap()
}

/// The node's start-up on a URDF robot (model, workspace, every output sized) takes
/// memory linear in the robot: it never makes the dense mass matrices (2 × 1.6 GB for
/// 10⁴ joints before), and ten times the joints take about ten times the memory.
#[test]
fn node_start_up_memory_is_linear_in_the_robot() {
    let (small, large) = (tree_urdf(1_000, "continuous"), tree_urdf(10_000, "continuous"));
    let (core, small_peak) = peak_bytes(|| node_core(small));
    assert_eq!(core.robot().nq(), 1_000);
    drop(core);
    let (core, large_peak) = peak_bytes(|| node_core(large));
    assert_eq!(core.robot().nq(), 10_000);
    // (most of the peak is transient: the URDF parsed again for the markers' visuals)
    assert!(large_peak < 96 << 20, "10 000 joints took {} MiB", large_peak >> 20);
    // a quadratic term would make this 100; Vec capacities doubling make linear up to 20
    assert!(large_peak < 30 * small_peak, "1 000 joints: {small_peak} bytes, 10 000: {large_peak}");
    // fixed links cost the same way (TF static transforms, markers)
    let (core, fixed_peak) = peak_bytes(|| node_core(tree_urdf(10_000, "fixed")));
    assert_eq!((core.robot().nq(), core.robot().links.len()), (0, 10_001));
    // (each fixed link is a frame, a static transform and a marker: about 6.5 kB with
    // the URDF parse; the dense matrices this guards against would be gigabytes)
    assert!(fixed_peak < 96 << 20, "10 000 fixed links took {} MiB", fixed_peak >> 20);
}

/// The dense matrices of a robot larger than the workspace limit are not made: the
/// algorithm that needs them refuses by name instead of the allocation aborting.
#[test]
fn mass_matrices_over_the_limit_are_refused_by_name() {
    let robot = robot_from_urdf(&tree_urdf(6_000, "continuous")).unwrap();
    let (mut data, bytes) = peak_bytes(|| Data::new(&robot));
    assert!(bytes < 16 << 20, "the workspace took {} MiB", bytes >> 20);
    assert!(!data.has_mass_matrices());
    let q = vec![0.1; robot.nq()];
    for e in [crba::crba(&robot, &mut data, &q).unwrap_err(), crba::crba_floating(&robot, &mut data, &q).unwrap_err()] {
        let e = e.to_string();
        assert!(e.contains("robot 'big' has 6000 joints") && e.contains("6006 × 6006, 275 MiB") && e.contains("256 MiB"), "{e}");
    }
    // everything else still runs on it
    kinematics::forward_kinematics(&robot, &mut data, &q).unwrap();

    let bolt = robot_from_urdf(include_str!("data/gold/urdf/bolt.urdf")).unwrap();
    let q = vec![0.2; bolt.nq()];
    let mut full = Data::new(&bolt);
    crba::crba(&bolt, &mut full, &q).unwrap();
    assert!(full.mass_matrix[(0, 0)] > 0.0);
    let mut light = Data::without_mass_matrices(&bolt);
    let e = crba::crba(&bolt, &mut light, &q).unwrap_err().to_string();
    assert!(e.contains("without mass matrices") && e.contains("Data::new"), "{e}");
}

fn one_joint(axis: &str, rpy: &str) -> String {
    format!(
        "<robot name='r'><link name='a'/><link name='b'><inertial><mass value='1'/><origin xyz='0 0 -0.5'/>\
         <inertia ixx='0.1' ixy='0' ixz='0' iyy='0.1' iyz='0' izz='0.1'/></inertial></link>\
         <joint name='j' type='revolute'><parent link='a'/><child link='b'/><origin xyz='0 0 0' rpy='{rpy}'/>\
         <axis xyz='{axis}'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>"
    )
}

/// An axis is a direction whatever its length: [1e200, 0, 0] and [5e-324, 0, 0] are x
/// (their norms overflow and underflow), and the kinematics are those of [1, 0, 0].
#[test]
fn axes_at_the_ends_of_the_range_are_directions() {
    let unit = robot_from_urdf(&one_joint("1 0 0", "0 0 0")).unwrap();
    let mut want = Data::without_mass_matrices(&unit);
    kinematics::forward_kinematics(&unit, &mut want, &[0.7]).unwrap();
    for axis in ["1e200 0 0", "5e-324 0 0", "1e308 1e308 0"] {
        let robot = robot_from_urdf(&one_joint(axis, "0 0 0")).unwrap_or_else(|e| panic!("{axis}: {e}"));
        let a = robot.joints[0].axis;
        assert!((a.norm() - 1.0).abs() < 1e-15, "{axis}: {a:?}");
        if axis != "1e308 1e308 0" {
            assert_eq!(a, nalgebra::Vector3::x(), "{axis}");
            let mut data = Data::without_mass_matrices(&robot);
            kinematics::forward_kinematics(&robot, &mut data, &[0.7]).unwrap();
            assert_eq!(data.com, want.com, "{axis}");
        } else {
            assert!((a - nalgebra::Vector3::new(1.0, 1.0, 0.0).normalize()).norm() < 1e-15, "{a:?}");
        }
    }
    let e = robot_from_urdf(&one_joint("0 0 0", "0 0 0")).unwrap_err().to_string();
    assert_eq!(e, "joint 'j': axis is zero (got [0.0, 0.0, 0.0])");
    // the thesis robot's YAML axes too
    let yaml = format!("{}joint_axes:\n  knee: [1.0e+200, 0, 0]\n  hip_roll: [0, 5.0e-324, 0]\n", include_str!("../config/thesis.yaml"));
    let m = Model::from_yaml(&yaml).unwrap();
    let unit = Model::from_yaml(&format!("{}joint_axes:\n  knee: [1, 0, 0]\n  hip_roll: [0, 1, 0]\n", include_str!("../config/thesis.yaml"))).unwrap();
    assert_eq!(format!("{:?}", m.axes), format!("{:?}", unit.axes));
}

/// A non-finite angle is reported as the file gives it: the three rpy values, not the
/// nine entries of the rotation matrix they make.
#[test]
fn non_finite_rpy_is_reported_as_the_rpy() {
    let e = robot_from_urdf(&one_joint("1 0 0", "nan 0 0.5")).unwrap_err().to_string();
    assert_eq!(e, "joint 'j' origin rpy: must be 3 finite numbers (got 'nan 0 0.5')");
    let inertial = one_joint("1 0 0", "0 0 0").replace("<origin xyz='0 0 -0.5'/>", "<origin xyz='0 0 -0.5' rpy='0 inf 0'/>");
    let e = robot_from_urdf(&inertial).unwrap_err().to_string();
    assert_eq!(e, "link 'b': inertial origin rpy: must be 3 finite numbers (got '0 inf 0')");
}

/// An error about a file names the file and what is wrong, and quotes none of its
/// content beyond a short token.
#[test]
fn file_errors_name_the_file_not_its_content() {
    let dir = std::env::temp_dir().join(format!("biped_hardening_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let secret = "root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin\n";
    let passwd = dir.join("passwd");
    std::fs::write(&passwd, secret).unwrap();
    let e = Model::from_file(&passwd).unwrap_err().to_string();
    assert!(e.contains(&passwd.display().to_string()) && e.contains("not a mapping of description keys"), "{e}");
    assert!(!e.contains("root") && !e.contains("daemon"), "{e}");

    // a value in the right place but of the wrong kind: at most a 16-character token
    let long = "s".repeat(5000);
    let yaml = include_str!("../config/thesis.yaml").replace("gravity: 9.80665", &format!("gravity: {long}"));
    assert!(yaml.contains(&long));
    let file = dir.join("bad.yaml");
    std::fs::write(&file, yaml).unwrap();
    let e = Model::from_file(&file).unwrap_err().to_string();
    assert!(e.contains(&file.display().to_string()) && e.contains(&format!("\"{}…\"", "s".repeat(16))), "{e}");
    assert!(e.len() < 300, "{e}");

    // the same through the node's parameter (as `-p config_file:=/etc/passwd` gives it)
    let e = RobotSettings::from_description(&NodeParams { config_file: passwd.display().to_string(), ..Default::default() }).unwrap_err();
    assert!(e.starts_with("parameter 'config_file'") && !e.contains("root:x"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A robot_description from a parameter file is held to config_file's limit (16 MiB),
/// although a parameter file itself may be twice that.
#[test]
fn robot_description_parameter_has_the_file_limit() {
    let max = biped_model::description::MAX_DESCRIPTION_BYTES as usize;
    let big = format!("<robot name='r'><link name='a'/><!--{}--></robot>", "x".repeat(max));
    let p = NodeParams { robot_description: big, ..Default::default() };
    let e = biped_dynamics::node::settings::urdf_source(&p).unwrap_err();
    assert!(e.contains("parameter 'robot_description'") && e.contains(&format!("maximum of {max} bytes")), "{e}");
    let ok = NodeParams { robot_description: "<robot name='r'><link name='a'/></robot>".into(), ..Default::default() };
    assert!(biped_dynamics::node::settings::urdf_source(&ok).unwrap().is_some());
}

/// A megabyte-long unknown joint name is quoted cut to a short prefix in the reply, on
/// both engines.
#[test]
fn long_unknown_joint_names_are_cut_in_service_replies() {
    let name = "q".repeat(1 << 20);
    let req = JointTorquesRequest { name: vec![name.clone()], position: vec![0.0], ..Default::default() };
    let mut chain = Core::new(RobotSettings::from_description(&NodeParams::default()).unwrap()).unwrap();
    let mut urdf = node_core(include_str!("data/gold/urdf/bolt.urdf").to_string());
    for reply in [chain.joint_torques(&req), urdf.joint_torques(&req)] {
        assert!(!reply.success);
        assert!(reply.message.len() < 600, "{} bytes: {}…", reply.message.len(), &reply.message[..200]);
        assert!(reply.message.contains(&format!("unknown joint name '{}…' ({} bytes)", "q".repeat(64), 1 << 20)), "{}", reply.message);
    }
}


