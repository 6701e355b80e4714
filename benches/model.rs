//! Criterion benchmarks of the model's hot paths, on the same robot and the same kind of
//! input pool as the Pinocchio anchor of `benches/compare.sh`: 1000
//! random configurations, angles uniform in ±π, velocities and accelerations in ±1, each
//! call on the next one. Every algorithm includes its forward kinematics, as Pinocchio's
//! `jacobianCenterOfMass(q)`, `rnea(q, v, a)` and `crba(q)` do.
//!
//!     cargo bench --bench model            (or: benches/compare.sh, for the table)

use biped_model::thesis::pendulum::{generalized_forces, PendulumCoords};
use biped_model::thesis::rnea::{self, DynamicsWorkspace};
use biped_model::{thesis::chain, thesis::com, BaseState, JointVector, Kinematics, Model};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

mod common;

use common::{Rng, POOL};

fn joints(rng: &mut Rng, a: f64) -> JointVector {
    JointVector(std::array::from_fn(|_| rng.uniform(-a, a)))
}

struct Sample {
    q: JointVector,
    qd: JointVector,
    qdd: JointVector,
    base: BaseState,
    pendulum: [PendulumCoords; 3],
}

fn pool() -> Vec<Sample> {
    let mut rng = Rng(54321);
    (0..POOL)
        .map(|_| {
            let quat: [f64; 4] = std::array::from_fn(|_| rng.uniform(-1.0, 1.0));
            let n = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
            Sample {
                q: joints(&mut rng, std::f64::consts::PI),
                qd: joints(&mut rng, 1.0),
                qdd: joints(&mut rng, 1.0),
                base: BaseState {
                    position: std::array::from_fn(|_| rng.uniform(-1.0, 1.0)),
                    orientation: quat.map(|x| x / n),
                    velocity: std::array::from_fn(|_| rng.uniform(-1.0, 1.0)),
                    acceleration: std::array::from_fn(|_| rng.uniform(-1.0, 1.0)),
                },
                pendulum: [
                    PendulumCoords::from_array([rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(0.0, 1.5), rng.uniform(-3.0, 3.0), rng.uniform(0.5, 5.0)]),
                    PendulumCoords::from_array(std::array::from_fn(|_| rng.uniform(-1.0, 1.0))),
                    PendulumCoords::from_array(std::array::from_fn(|_| rng.uniform(-1.0, 1.0))),
                ],
            }
        })
        .collect()
}

/// Runs `f` on the pool's samples in turn.
fn bench_pool(c: &mut Criterion, name: &str, samples: &[Sample], mut f: impl FnMut(&Sample) -> f64) {
    let mut i = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            i = if i + 1 == POOL { 0 } else { i + 1 };
            black_box(f(black_box(&samples[i])))
        })
    });
}

fn benchmarks(c: &mut Criterion) {
    let model = Model::thesis();
    let samples = pool();
    let mut kin = Kinematics::new();
    let mut ws = DynamicsWorkspace::new();

    bench_pool(c, "fk_com", &samples, |s| {
        chain::forward_kinematics(&model, &mut kin, &s.q);
        kin.com.x
    });
    bench_pool(c, "com_jacobian", &samples, |s| {
        chain::forward_kinematics(&model, &mut kin, &s.q);
        com::com_jacobian(&model, &kin)[(0, 0)]
    });
    bench_pool(c, "pendulum_forces", &samples, |s| {
        let [q, qd, qdd] = &s.pendulum;
        generalized_forces(q, qd, qdd, 6.0, 9.80665).f_x
    });
    bench_pool(c, "rnea_fixed", &samples, |s| rnea::inverse_dynamics(&model, &mut ws, &s.q, &s.qd, &s.qdd).unwrap()[0]);
    bench_pool(c, "rnea_floating", &samples, |s| {
        rnea::inverse_dynamics_floating(&model, &mut ws, &s.base, &s.q, &s.qd, &s.qdd).unwrap().0[0]
    });
    bench_pool(c, "mass_matrix", &samples, |s| rnea::mass_matrix(&model, &mut ws, &s.q).unwrap()[(0, 0)]);
    bench_pool(c, "mass_matrix_floating", &samples, |s| rnea::mass_matrix_floating(&model, &mut ws, &s.q).unwrap()[(0, 0)]);
    bench_pool(c, "gravity", &samples, |s| rnea::gravity_torques(&model, &mut ws, &s.q).unwrap()[0]);
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = benchmarks
}
criterion_main!(benches);
