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

fn robots() -> Vec<(&'static str, Robot)> {
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gold/urdf"));
    vec![
        ("thesis", Model::thesis().robot),
        ("bolt", robot_from_urdf_file(&dir.join("bolt.urdf")).unwrap()),
        ("humanoid", robot_from_urdf_file(&dir.join("simple_humanoid_classical.urdf")).unwrap()),
    ]
}

fn benchmarks(c: &mut Criterion) {
    for (name, robot) in robots() {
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
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = benchmarks
}
criterion_main!(benches);
