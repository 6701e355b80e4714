//! Runs one hot path many times, for `valgrind --tool=callgrind` (instruction counts are
//! repeatable where wall-clock timings on a shared machine are not).
//!     cargo build --release --example profile_hot_paths
//!     valgrind --tool=callgrind target/release/examples/profile_hot_paths com_jacobian 10000
use biped_model::thesis::rnea::{self, DynamicsWorkspace};
use biped_model::{thesis::chain, thesis::com, JointVector, Kinematics, Model};
use std::hint::black_box;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args.get(1).map(String::as_str).unwrap_or("fk_com");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    if let Some(file) = which.strip_prefix("urdf:") {
        // urdf:ALGO:FILE — the general engine on any URDF (crba, rnea, fk_com).
        let (algo, file) = file.split_once(':').expect("urdf:ALGO:FILE");
        let robot = biped_model::urdf_import::robot_from_urdf_file(file.as_ref()).unwrap();
        let mut data = biped_model::Data::new(&robot);
        let mut acc = 0.0;
        let mut q = vec![0.0; robot.nq()];
        for i in 0..n {
            let t = i as f64 * 1e-3;
            for (k, v) in q.iter_mut().enumerate() {
                *v = (t * (k as f64 + 1.0)).sin() * 2.0;
            }
            acc += match algo {
                "crba" => {
                    biped_model::crba::crba(&robot, &mut data, black_box(&q)).unwrap();
                    data.mass_matrix[(0, 0)]
                }
                "rnea" => {
                    biped_model::inverse_dynamics::rnea(&robot, &mut data, black_box(&q), &q, &q).unwrap();
                    data.tau[0]
                }
                "fk_com" => {
                    biped_model::kinematics::forward_kinematics(&robot, &mut data, black_box(&q)).unwrap();
                    data.com.x
                }
                "input_only" => q[3],
                other => panic!("unknown path {other}"),
            };
        }
        println!("{acc}");
        return;
    }
    let model = Model::thesis();
    let mut kin = Kinematics::new();
    let mut ws = DynamicsWorkspace::new();
    let mut acc = 0.0;
    for i in 0..n {
        let t = i as f64 * 1e-3;
        let q = JointVector(std::array::from_fn(|k| (t * (k as f64 + 1.0)).sin() * 2.0));
        acc += match which {
            "fk_com" => {
                chain::forward_kinematics(&model, &mut kin, black_box(&q));
                kin.com.x
            }
            "com_jacobian" => {
                chain::forward_kinematics(&model, &mut kin, black_box(&q));
                com::com_jacobian(&model, &kin)[(0, 0)]
            }
            "rnea_fixed" => rnea::inverse_dynamics(&model, &mut ws, &q, &q, &q).unwrap()[0],
            "mass_matrix" => rnea::mass_matrix(&model, &mut ws, &q).unwrap()[(0, 0)],
            "input_only" => q[3],
            other => panic!("unknown path {other}"),
        };
    }
    println!("{acc}");
}
