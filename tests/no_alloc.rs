//! The hot paths allocate nothing: a counting global allocator watches this thread while
//! each algorithm runs on reused workspaces.

use biped_model::thesis::pendulum::{self, PendulumCoords, Pivot, Stance};
use biped_model::thesis::rnea::{self, DynamicsWorkspace};
use biped_model::{thesis::chain, thesis::com, BaseState, JointVector, Kinematics, Model};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // try_with: the thread-local may already be gone while a thread shuts down.
        let _ = ARMED.try_with(|armed| {
            if armed.get() {
                COUNT.with(|c| c.set(c.get() + 1));
            }
        });
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    f();
    ARMED.with(|a| a.set(false));
    COUNT.with(|c| c.get())
}

#[test]
fn hot_paths_do_not_allocate() {
    // The counter is live: a Vec is seen.
    assert_eq!(allocations(|| drop(std::hint::black_box(vec![1u8; 16]))), 1);

    let small = Model::from_file(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/small_biped.yaml"))).unwrap();
    for model in [Model::thesis(), small] {
        let mut kin = Kinematics::new();
        let mut ws = DynamicsWorkspace::new();
        let q = JointVector([0.3, -0.2, 0.5, 0.1, -0.4, 0.3, -0.6, 0.2]);
        let qd = JointVector([0.1; 8]);
        let base = BaseState { orientation: [0.1, 0.2, 0.3, 0.9], velocity: [0.1; 6], acceleration: [0.2; 6], ..BaseState::default() };
        let p = PendulumCoords { x: 0.1, y: 0.2, alpha: 0.3, phi: 0.4, l: 1.0 };
        let n = allocations(|| {
            for _ in 0..100 {
                chain::forward_kinematics(&model, &mut kin, &q);
                std::hint::black_box(com::com_jacobian(&model, &kin));
                std::hint::black_box(com::com_velocity(&model, &kin, &qd));
                let robot = pendulum::robot_pendulum(&kin, Stance::Auto, Pivot::FootCentre).unwrap();
                std::hint::black_box(pendulum::robot_pendulum_rates(&model, &kin, &robot, &qd));
                std::hint::black_box(pendulum::generalized_forces(&p, &p, &p, 6.0, 9.8));
                std::hint::black_box(pendulum::checked_generalized_forces(&p, &p, &p, 6.0, 9.8).unwrap());
                std::hint::black_box(rnea::inverse_dynamics(&model, &mut ws, &q, &qd, &qd).unwrap());
                std::hint::black_box(rnea::inverse_dynamics_floating(&model, &mut ws, &base, &q, &qd, &qd).unwrap());
                std::hint::black_box(rnea::mass_matrix(&model, &mut ws, &q).unwrap());
                std::hint::black_box(rnea::mass_matrix_floating(&model, &mut ws, &q).unwrap());
                std::hint::black_box(rnea::gravity_torques(&model, &mut ws, &q).unwrap());
            }
        });
        assert_eq!(n, 0, "{} allocations on the hot paths of {}", n, model.description.name);
    }
}

/// The general engine on the URDF robots: workspaces sized when the model is built, then
/// no allocation on any algorithm, fixed or floating.
#[test]
fn general_engine_does_not_allocate() {
    use biped_model::urdf_import::robot_from_urdf_file;
    use biped_model::{centre_of_mass, crba, inverse_dynamics, kinematics, Data};
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gold/urdf"));
    // Panda and the random mimic tree have mimic joints: inputs expanded, results folded,
    // in the workspace's own buffers; a full joint vector (njoints values) as well.
    for file in ["bolt.urdf", "simple_humanoid_classical.urdf", "random_tree_2.urdf", "panda.urdf", "random_mimic_tree.urdf"] {
        let robot = robot_from_urdf_file(&dir.join(file)).unwrap();
        let mut data = Data::new(&robot);
        let q: Vec<f64> = (0..robot.nq()).map(|i| 0.1 * i as f64 - 0.5).collect();
        let qd: Vec<f64> = (0..robot.nq()).map(|i| 0.05 * i as f64).collect();
        let q_full: Vec<f64> = (0..robot.njoints()).map(|i| 0.1 * i as f64 - 0.5).collect();
        let base = BaseState { orientation: [0.1, 0.2, 0.3, 0.9], velocity: [0.1; 6], acceleration: [0.2; 6], ..BaseState::default() };
        let n = allocations(|| {
            for _ in 0..100 {
                kinematics::forward_kinematics(&robot, &mut data, &q).unwrap();
                kinematics::update_link_poses(&robot, &mut data);
                centre_of_mass::com_jacobian(&robot, &mut data, &q).unwrap();
                std::hint::black_box(centre_of_mass::com_velocity(&robot, &mut data, &q, &qd).unwrap());
                inverse_dynamics::rnea(&robot, &mut data, &q, &qd, &qd).unwrap();
                std::hint::black_box(inverse_dynamics::rnea_floating(&robot, &mut data, &base, &q, &qd, &qd).unwrap());
                inverse_dynamics::gravity_torques(&robot, &mut data, &q).unwrap();
                std::hint::black_box(inverse_dynamics::gravity_torques_floating(&robot, &mut data, &base, &q).unwrap());
                crba::crba(&robot, &mut data, &q).unwrap();
                crba::crba_floating(&robot, &mut data, &q).unwrap();
                kinematics::forward_kinematics(&robot, &mut data, &q_full).unwrap();
                inverse_dynamics::rnea(&robot, &mut data, &q_full, &q_full, &qd).unwrap();
                std::hint::black_box(centre_of_mass::com_velocity(&robot, &mut data, &q, &q_full).unwrap());
            }
        });
        assert_eq!(n, 0, "{n} allocations on the general engine's hot paths for {file}");
    }
}

/// Centroidal momentum, frame Jacobians and their bias, and contact inverse dynamics
/// without friction limits (one flat contact, least-norm over several): no allocation.
#[test]
fn centroidal_frames_and_contacts_do_not_allocate() {
    use biped_model::centroidal_map::{centroidal_map, centroidal_map_floating};
    use biped_model::centroidal_momentum_rate::{centroidal_momentum_rate, centroidal_momentum_rate_floating};
    use biped_model::contact_inverse_dynamics::{contact_inverse_dynamics, Contact};
    use biped_model::frame_acceleration::{frame_acceleration_bias, frame_acceleration_bias_floating};
    use biped_model::frame_jacobian::{frame_jacobian, frame_jacobian_floating, Reference};
    use biped_model::urdf_import::robot_from_urdf_file;
    use biped_model::Data;
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gold/urdf"));
    for (file, a, b) in [("bolt.urdf", "FL_FOOT", "FR_FOOT"), ("simple_humanoid_classical.urdf", "l_ankle", "r_ankle"), ("random_mimic_tree.urdf", "link16", "link2")] {
        let robot = robot_from_urdf_file(&dir.join(file)).unwrap();
        let mut data = Data::new(&robot);
        let q: Vec<f64> = (0..robot.nq()).map(|i| 0.1 * i as f64 - 0.5).collect();
        let qd: Vec<f64> = (0..robot.nq()).map(|i| 0.05 * i as f64).collect();
        let base = BaseState { orientation: [0.1, 0.2, 0.3, 0.9], velocity: [0.1; 6], acceleration: [0.2; 6], ..BaseState::default() };
        let pose = base.pose().unwrap();
        let (fa, fb) = (robot.frame(a).unwrap(), robot.frame(b).unwrap());
        let one = [Contact::flat(fa)];
        let two = [Contact::flat(fa), Contact::flat(fb)];
        let points = [Contact::point(fa), Contact::point(fb), Contact::flat(robot.frame(robot.root_link()).unwrap())];
        let n = allocations(|| {
            for _ in 0..100 {
                centroidal_map(&robot, &mut data, &q, &qd).unwrap();
                centroidal_map_floating(&robot, &mut data, &base, &q, &qd).unwrap();
                centroidal_momentum_rate(&robot, &mut data, &q, &qd, &qd).unwrap();
                centroidal_momentum_rate_floating(&robot, &mut data, &base, &q, &qd, &qd).unwrap();
                for r in Reference::ALL {
                    frame_jacobian(&robot, &mut data, fa, r, &q).unwrap();
                    frame_jacobian_floating(&robot, &mut data, &pose, fb, r, &q).unwrap();
                    std::hint::black_box(frame_acceleration_bias(&robot, &mut data, fa, r, &q, &qd).unwrap());
                    std::hint::black_box(frame_acceleration_bias_floating(&robot, &mut data, &base, fb, r, &q, &qd).unwrap());
                }
                contact_inverse_dynamics(&robot, &mut data, &base, &q, &qd, &qd, &one).unwrap();
                contact_inverse_dynamics(&robot, &mut data, &base, &q, &qd, &qd, &two).unwrap();
                contact_inverse_dynamics(&robot, &mut data, &base, &q, &qd, &qd, &points).unwrap();
            }
        });
        assert_eq!(n, 0, "{n} allocations in the centroidal, frame and contact algorithms for {file}");
    }
}

/// The centre of pressure of a foot's wrench and the ZMP of both: no allocation.
#[test]
fn centre_of_pressure_and_zmp_do_not_allocate() {
    use biped_model::centre_of_pressure::{centre_of_pressure, zero_moment_point, Plane, PointWrench};
    use nalgebra::Vector3;
    let floor = Plane { point: Vector3::new(0.0, 0.0, -0.9), normal: Vector3::z() };
    let feet = [
        PointWrench { point: Vector3::new(0.0, 0.1, -0.85), force: Vector3::new(1.0, 2.0, 300.0), torque: Vector3::new(0.5, -1.0, 0.1) },
        PointWrench { point: Vector3::new(0.05, -0.1, -0.86), force: Vector3::new(-1.0, 0.5, 100.0), torque: Vector3::new(-0.2, 0.3, 0.0) },
    ];
    let n = allocations(|| {
        for _ in 0..100 {
            std::hint::black_box(centre_of_pressure(&floor, &feet[0]));
            std::hint::black_box(zero_moment_point(&floor, std::hint::black_box(&feet)));
        }
    });
    assert_eq!(n, 0, "{n} allocations in the centre of pressure and the ZMP");
}

/// The ZMP, the support polygon's hull and a point's signed distance to it: no allocation.
#[test]
fn zero_moment_point_and_support_polygon_do_not_allocate() {
    use biped_model::data::Force;
    use biped_model::support_polygon::{convex_hull, signed_distance, SupportPolygon};
    use biped_model::zero_moment_point::zero_moment_point;
    use nalgebra::Vector3;
    let robot = Model::thesis().robot;
    let rate = Force { linear: Vector3::new(1.0, -2.0, 3.0), angular: Vector3::new(0.1, 0.2, -0.3) };
    let (com, floor) = (Vector3::new(0.1, 0.2, 1.0), Vector3::new(0.0, 0.0, -0.9));
    let up = Vector3::new(0.1, 0.0, 1.0).normalize();
    let soles = [[0.1, 0.2], [-0.1, 0.2], [-0.1, 0.1], [0.1, 0.1], [0.15, -0.1], [-0.05, -0.1], [-0.05, -0.2], [0.15, -0.2]];
    let mut hull = SupportPolygon::default();
    let n = allocations(|| {
        for _ in 0..100 {
            let p = zero_moment_point(&robot, &com, &rate, &up, &floor).unwrap();
            convex_hull(&soles, &mut hull).unwrap();
            std::hint::black_box(signed_distance(&hull, [p.x, p.y]));
        }
    });
    assert_eq!(n, 0, "{n} allocations in the ZMP and the support polygon");
}
