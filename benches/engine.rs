//! Criterion benchmarks of the general engine on the robots of the Pinocchio anchor
//! (`benches/compare.sh` runs it when it is present): the thesis robot's tree, Bolt and
//! the 29-joint humanoid, root fixed and free-flying. Same input pool as the anchor:
//! 1000 random configurations, joint coordinates uniform in ±π, velocities and
//! accelerations in ±1, random unit base quaternions and positions in ±1, each call on
//! the next one. Every algorithm includes its forward kinematics, as Pinocchio's
//! `forwardKinematics + centerOfMass`, `jacobianCenterOfMass(q)`, `rnea(q, v, a)`,
//! `crba(q)` and `computeGeneralizedGravity(q)` do.
//!
//!     cargo bench --bench engine            (or: benches/compare.sh, for the table)

use biped_model::centroidal_map::{centroidal_map, centroidal_map_floating};
use biped_model::centroidal_momentum_rate::{centroidal_momentum_rate, centroidal_momentum_rate_floating};
use biped_model::contact_inverse_dynamics::{contact_inverse_dynamics, Contact, Sole};
use biped_model::contact_qp::contact_inverse_dynamics_qp;
use biped_model::frame_jacobian::{frame_jacobian, frame_jacobian_floating, Reference};
use biped_model::inverse_dynamics::{self, BaseState};
use biped_model::urdf_import::robot_from_urdf_file;
use biped_model::{centre_of_mass, crba, kinematics, Data, Model, Robot, Transform};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

mod common;

use common::{Rng, POOL};

struct Sample {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    base: BaseState,
    base_pose: Transform,
}

fn pool(n: usize) -> Vec<Sample> {
    let mut rng = Rng(54321);
    (0..POOL)
        .map(|_| {
            let quat: [f64; 4] = std::array::from_fn(|_| rng.uniform(-1.0, 1.0));
            let norm = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
            let base = BaseState {
                position: std::array::from_fn(|_| rng.uniform(-1.0, 1.0)),
                orientation: quat.map(|x| x / norm),
                velocity: std::array::from_fn(|_| rng.uniform(-1.0, 1.0)),
                acceleration: std::array::from_fn(|_| rng.uniform(-1.0, 1.0)),
            };
            Sample {
                q: (0..n).map(|_| rng.uniform(-std::f64::consts::PI, std::f64::consts::PI)).collect(),
                qd: (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect(),
                qdd: (0..n).map(|_| rng.uniform(-1.0, 1.0)).collect(),
                base_pose: Transform::from_position_xyzw(base.position, &base.orientation).unwrap(),
                base,
            }
        })
        .collect()
}

/// The robots, with the two feet whose frame Jacobian and contacts are timed (the first
/// also in the Pinocchio anchor's extended rows).
fn robots() -> Vec<(&'static str, Robot, [&'static str; 2])> {
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gold/urdf"));
    let mut robots = vec![
        ("thesis", Model::thesis().robot, ["right_foot", "left_foot"]),
        ("bolt", robot_from_urdf_file(&dir.join("bolt.urdf")).unwrap(), ["FR_FOOT", "FL_FOOT"]),
        ("humanoid", robot_from_urdf_file(&dir.join("simple_humanoid_classical.urdf")).unwrap(), ["r_ankle", "l_ankle"]),
    ];
    match robot_from_urdf_file(&dir.join("talos_reduced.urdf")) {
        Ok(r) => robots.push(("talos", r, ["right_sole_link", "left_sole_link"])),
        Err(e) => eprintln!("talos_reduced.urdf not benchmarked: {e}"),
    }
    robots
}

fn benchmarks(c: &mut Criterion) {
    for (name, robot, feet) in robots() {
        let foot = robot.frame(feet[0]).unwrap();
        let other = robot.frame(feet[1]).unwrap();
        let samples = pool(robot.nq());
        let mut data = Data::new(&robot);
        let mut i = 0usize;
        let mut next = move || {
            i = if i + 1 == POOL { 0 } else { i + 1 };
            i
        };
        let mut g = c.benchmark_group(format!("{name}_fixed"));
        g.bench_function("fk_com", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                kinematics::forward_kinematics(&robot, &mut data, &s.q).unwrap();
                data.com.x
            })
        });
        g.bench_function("com_jacobian", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                centre_of_mass::com_jacobian(&robot, &mut data, &s.q).unwrap();
                data.com_jacobian[(0, 0)]
            })
        });
        g.bench_function("rnea", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                inverse_dynamics::rnea(&robot, &mut data, &s.q, &s.qd, &s.qdd).unwrap();
                data.tau[0]
            })
        });
        g.bench_function("crba", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                crba::crba(&robot, &mut data, &s.q).unwrap();
                data.mass_matrix[(0, 0)]
            })
        });
        g.bench_function("gravity", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                inverse_dynamics::gravity_torques(&robot, &mut data, &s.q).unwrap();
                data.tau[0]
            })
        });
        g.bench_function("frame_jacobian", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                frame_jacobian(&robot, &mut data, foot, Reference::LocalWorldAligned, &s.q).unwrap();
                data.frame_jacobian[(0, 0)]
            })
        });
        g.bench_function("centroidal", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                centroidal_map(&robot, &mut data, &s.q, &s.qd).unwrap();
                data.centroidal_momentum.linear.x
            })
        });
        g.bench_function("momentum_rate", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                centroidal_momentum_rate(&robot, &mut data, &s.q, &s.qd, &s.qdd).unwrap();
                data.centroidal_momentum_rate.linear.x
            })
        });
        g.finish();
        let mut g = c.benchmark_group(format!("{name}_floating"));
        g.bench_function("fk_com", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                kinematics::forward_kinematics_floating(&robot, &mut data, &s.base_pose, &s.q).unwrap();
                data.com.x
            })
        });
        g.bench_function("com_jacobian", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                centre_of_mass::com_jacobian_floating(&robot, &mut data, &s.base_pose, &s.q).unwrap();
                data.com_jacobian_floating[(0, 0)]
            })
        });
        g.bench_function("rnea", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                inverse_dynamics::rnea_floating(&robot, &mut data, &s.base, &s.q, &s.qd, &s.qdd).unwrap()[0]
            })
        });
        g.bench_function("crba", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                crba::crba_floating(&robot, &mut data, &s.q).unwrap();
                data.mass_matrix_floating[(0, 0)]
            })
        });
        g.bench_function("gravity", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                inverse_dynamics::gravity_torques_floating(&robot, &mut data, &s.base, &s.q).unwrap()[0]
            })
        });
        g.bench_function("frame_jacobian", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                frame_jacobian_floating(&robot, &mut data, &s.base_pose, foot, Reference::LocalWorldAligned, &s.q).unwrap();
                data.frame_jacobian_floating[(0, 0)]
            })
        });
        g.bench_function("centroidal", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                centroidal_map_floating(&robot, &mut data, &s.base, &s.q, &s.qd).unwrap();
                data.centroidal_momentum.linear.x
            })
        });
        g.bench_function("momentum_rate", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                centroidal_momentum_rate_floating(&robot, &mut data, &s.base, &s.q, &s.qd, &s.qdd).unwrap();
                data.centroidal_momentum_rate.linear.x
            })
        });
        let one = [Contact::flat(foot)];
        g.bench_function("contact_one", |b| {
            b.iter(|| {
                let s = black_box(&samples[next()]);
                contact_inverse_dynamics(&robot, &mut data, &s.base, &s.q, &s.qd, &s.qdd, &one).unwrap();
                data.tau[0]
            })
        });
        // The QP, standing still with the base accelerating and rolling: one flat contact
        // (its wrench is unique: checked against the limits, no solver iteration) on a
        // roomy sole; two on long, 2 cm wide soles, where the least-norm wrenches would put
        // the roll moment under each sole and the solver moves it into the feet's normal
        // forces instead. μ = 0.7.
        let zero = vec![0.0; robot.nq()];
        let qp_base = BaseState { acceleration: [0.3, 0.2, 0.0, 10.0, 0.0, 0.0], ..BaseState::default() };
        let (roomy, small) = (Some(Sole { length: 4.0, width: 4.0 }), Some(Sole { length: 4.0, width: 0.02 }));
        for (label, set) in [
            ("qp_one", vec![Contact { sole: roomy, ..Contact::flat(foot) }]),
            ("qp_two", vec![Contact { sole: small, ..Contact::flat(foot) }, Contact { sole: small, ..Contact::flat(other) }]),
        ] {
            match contact_inverse_dynamics_qp(&robot, &mut data, &qp_base, &zero, &zero, &zero, &set, Some(0.7)) {
                Ok(report) => {
                    println!("{name}_floating/{label}: {} solver iterations", report.iterations);
                    g.bench_function(label, |b| {
                        b.iter(|| contact_inverse_dynamics_qp(&robot, &mut data, &qp_base, &zero, &zero, &zero, black_box(&set), Some(0.7)).unwrap())
                    });
                }
                Err(e) => println!("{name}_floating/{label}: refused ({e})"),
            }
        }
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = benchmarks
}
criterion_main!(benches);
