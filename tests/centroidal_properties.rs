//! Centroidal momentum, frame Jacobians and contact inverse dynamics on random trees
//! (every joint type, unaligned axes, rotated origins and inertials, massless links, mimic
//! joints and chains of them),
//! against references computed here from forward kinematics alone:
//!
//! - A_G q̇ equals the sum of the bodies' momenta about the CoM, each body's velocity
//!   taken by central differences of its pose; for a floating base the linear part is m ċ;
//! - ḣ_G equals the central difference of h_G along a trajectory;
//! - frame Jacobians equal central differences of the frame's pose in all three
//!   references, fixed and floating; the acceleration bias equals the difference of J q̇;
//! - contact inverse dynamics satisfies M a + h = Sᵀ τ + Σ J_cᵀ f_c (M from the CRBA, h
//!   from RNEA at zero acceleration, J_c the checked LOCAL Jacobians) to 1e-9, and for one
//!   contact its wrench is the floating RNEA's base wrench moved to the contact;
//! - the QP's wrenches meet every limit; refused requests give the figure computed here.

mod common;

use biped_model::centroidal_map::{centroidal_map, centroidal_map_floating};
use biped_model::centroidal_momentum_rate::{centroidal_momentum_rate, centroidal_momentum_rate_floating};
use biped_model::contact_inverse_dynamics::{contact_inverse_dynamics, Contact, Sole};
use biped_model::contact_qp::contact_inverse_dynamics_qp;
use biped_model::frame_acceleration::{frame_acceleration_bias, frame_acceleration_bias_floating};
use biped_model::frame_jacobian::{frame_jacobian, frame_jacobian_floating, Reference};
use biped_model::inverse_dynamics::{self, BaseState};
use biped_model::urdf_import::robot_from_urdf;
use biped_model::{crba, kinematics, Data, Robot, Transform};
use common::random_tree::random_tree;
use common::Rng;
use nalgebra::{DVector, Matrix3, Rotation3, Vector3};

fn trees() -> Vec<Robot> {
    let mut rng = Rng(77);
    let trees: Vec<Robot> = (0..24)
        .map(|k| {
            let urdf = random_tree(&mut rng, 3 + k % 12, true).urdf;
            robot_from_urdf(&urdf).unwrap_or_else(|e| panic!("tree {k}: {e}\n{urdf}"))
        })
        .filter(|r| r.nq() > 0)
        .collect();
    assert!(trees.iter().filter(|r| r.njoints() > r.nv()).count() >= 5, "some trees have mimic joints");
    trees
}

fn values(rng: &mut Rng, n: usize, a: f64) -> Vec<f64> {
    (0..n).map(|_| rng.uniform(-a, a)).collect()
}

fn random_base(rng: &mut Rng) -> BaseState {
    let q: [f64; 4] = std::array::from_fn(|_| rng.uniform(-1.0, 1.0));
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    BaseState {
        position: std::array::from_fn(|_| rng.uniform(-1.0, 1.0)),
        orientation: q.map(|x| x / n),
        velocity: std::array::from_fn(|_| rng.uniform(-1.0, 1.0)),
        acceleration: std::array::from_fn(|_| rng.uniform(-1.0, 1.0)),
    }
}

fn close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    let scale = want.iter().fold(1.0f64, |a, b| a.max(b.abs()));
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol * scale, "{what}[{i}]: got {g}, want {w}\n got {got:?}\nwant {want:?}");
    }
}

fn v3(v: &Vector3<f64>) -> Vec<f64> {
    vec![v.x, v.y, v.z]
}

/// The base pose after moving for `t` with the body twist (v, ω) and body acceleration
/// (a, α), to second order (even errors cancel in central differences).
fn moved(base: &Transform, twist: &[f64; 6], acc: &[f64; 6], t: f64) -> Transform {
    let lin = Vector3::new(twist[0], twist[1], twist[2]) * t + Vector3::new(acc[0], acc[1], acc[2]) * (t * t / 2.0);
    let ang = Vector3::new(twist[3], twist[4], twist[5]) * t + Vector3::new(acc[3], acc[4], acc[5]) * (t * t / 2.0);
    let step = Transform::new(Rotation3::new(ang).into_inner(), lin);
    base.compose(&step)
}

fn base_state_at(pose: &Transform, velocity: [f64; 6], acceleration: [f64; 6]) -> BaseState {
    BaseState { position: pose.translation.into(), orientation: pose.quaternion_xyzw(), velocity, acceleration }
}

/// Angular velocity (world) from rotations a step ±h apart: R₊ R₋ᵀ = exp(2h [ω]×), whose
/// skew part is sin(2h|ω|) [ω/|ω|]× (the trace loses the small angle to rounding).
fn omega(rp: &Matrix3<f64>, rm: &Matrix3<f64>, h: f64) -> Vector3<f64> {
    let d = rp * rm.transpose();
    let k = (d - d.transpose()) * 0.5;
    Vector3::new(k[(2, 1)], k[(0, 2)], k[(1, 0)]) / (2.0 * h)
}

fn add(q: &[f64], d: &[f64], t: f64) -> Vec<f64> {
    q.iter().zip(d).map(|(a, b)| a + b * t).collect()
}

/// h_G from the bodies' poses at ±h along (base twist, q̇): Σ m ċ_k, Σ I_k ω_k + m_k (c_k − c) × ċ_k.
fn momentum_by_bodies(robot: &Robot, base: Option<&BaseState>, q: &[f64], qd: &[f64]) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let h = 1e-6;
    let mut poses = Vec::new();
    for t in [h, -h] {
        let mut data = Data::new(robot);
        let qt = add(q, qd, t);
        match base {
            None => kinematics::forward_kinematics(robot, &mut data, &qt).unwrap(),
            Some(b) => kinematics::forward_kinematics_floating(robot, &mut data, &moved(&b.pose().unwrap(), &b.velocity, &[0.0; 6], t), &qt).unwrap(),
        }
        poses.push((data.body_pose.clone(), data.com));
    }
    let mut data = Data::new(robot);
    match base {
        None => kinematics::forward_kinematics(robot, &mut data, q).unwrap(),
        Some(b) => kinematics::forward_kinematics_floating(robot, &mut data, &b.pose().unwrap(), q).unwrap(),
    }
    let c = data.com;
    let com_velocity = (poses[0].1 - poses[1].1) / (2.0 * h);
    let (mut lin, mut ang) = (Vector3::zeros(), Vector3::zeros());
    for (b, body) in robot.bodies.iter().enumerate() {
        let i = &body.inertial;
        let at = |p: &Transform| p.act(&i.com);
        let cb = at(&data.body_pose[b]);
        let vb = (at(&poses[0].0[b]) - at(&poses[1].0[b])) / (2.0 * h);
        let w = omega(&poses[0].0[b].rotation, &poses[1].0[b].rotation, h);
        let r = data.body_pose[b].rotation;
        lin += vb * i.mass;
        ang += r * i.inertia * r.transpose() * w + (cb - c).cross(&vb) * i.mass;
    }
    (lin, ang, com_velocity * robot.total_mass)
}

#[test]
fn centroidal_momentum_is_the_sum_of_the_bodies_momenta() {
    let mut rng = Rng(3);
    for (k, robot) in trees().iter().enumerate() {
        let mut data = Data::new(robot);
        let (q, qd) = (values(&mut rng, robot.nq(), 2.0), values(&mut rng, robot.nq(), 1.5));
        let (lin, ang, mcd) = momentum_by_bodies(robot, None, &q, &qd);
        centroidal_map(robot, &mut data, &q, &qd).unwrap();
        close(&format!("tree {k} fixed linear"), &v3(&data.centroidal_momentum.linear), &v3(&lin), 1e-7);
        close(&format!("tree {k} fixed angular"), &v3(&data.centroidal_momentum.angular), &v3(&ang), 1e-7);
        let hg = data.centroidal_map.clone() * DVector::from_vec(qd.clone());
        close(&format!("tree {k} A_G q̇"), hg.as_slice(), &data.centroidal_momentum.to_array(), 1e-12);
        let base = random_base(&mut rng);
        let (lin, ang, mcd) = {
            let _ = mcd;
            momentum_by_bodies(robot, Some(&base), &q, &qd)
        };
        centroidal_map_floating(robot, &mut data, &base, &q, &qd).unwrap();
        close(&format!("tree {k} floating linear"), &v3(&data.centroidal_momentum.linear), &v3(&lin), 1e-7);
        close(&format!("tree {k} floating linear = m ċ"), &v3(&data.centroidal_momentum.linear), &v3(&mcd), 1e-7);
        close(&format!("tree {k} floating angular"), &v3(&data.centroidal_momentum.angular), &v3(&ang), 1e-7);
        let mut v = base.velocity.to_vec();
        v.extend(&qd);
        let hg = data.centroidal_map_floating.clone() * DVector::from_vec(v);
        close(&format!("tree {k} floating A_G v"), hg.as_slice(), &data.centroidal_momentum.to_array(), 1e-12);
        // The rate's h equals the map's.
        let h = data.centroidal_momentum;
        centroidal_momentum_rate_floating(robot, &mut data, &base, &q, &qd, &vec![0.0; robot.nq()]).unwrap();
        close(&format!("tree {k} rate's h"), &data.centroidal_momentum.to_array(), &h.to_array(), 1e-12);
    }
}

#[test]
fn centroidal_momentum_rate_is_the_derivative_of_the_momentum() {
    let mut rng = Rng(4);
    let h = 1e-5;
    for (k, robot) in trees().iter().enumerate() {
        let mut data = Data::new(robot);
        let n = robot.nq();
        let (q, qd, qdd) = (values(&mut rng, n, 2.0), values(&mut rng, n, 1.5), values(&mut rng, n, 3.0));
        let at = |t: f64, data: &mut Data| -> [f64; 6] {
            let qt: Vec<f64> = (0..n).map(|i| q[i] + qd[i] * t + qdd[i] * t * t / 2.0).collect();
            let qdt = add(&qd, &qdd, t);
            centroidal_map(robot, data, &qt, &qdt).unwrap();
            data.centroidal_momentum.to_array()
        };
        let (p, m) = (at(h, &mut data), at(-h, &mut data));
        let fd: Vec<f64> = (0..6).map(|i| (p[i] - m[i]) / (2.0 * h)).collect();
        centroidal_momentum_rate(robot, &mut data, &q, &qd, &qdd).unwrap();
        close(&format!("tree {k} fixed ḣ"), &data.centroidal_momentum_rate.to_array(), &fd, 1e-6);
        let base = random_base(&mut rng);
        let b0 = base.pose().unwrap();
        let at = |t: f64, data: &mut Data| -> [f64; 6] {
            let qt: Vec<f64> = (0..n).map(|i| q[i] + qd[i] * t + qdd[i] * t * t / 2.0).collect();
            let qdt = add(&qd, &qdd, t);
            let vt: [f64; 6] = std::array::from_fn(|i| base.velocity[i] + base.acceleration[i] * t);
            let bt = base_state_at(&moved(&b0, &base.velocity, &base.acceleration, t), vt, [0.0; 6]);
            centroidal_map_floating(robot, data, &bt, &qt, &qdt).unwrap();
            data.centroidal_momentum.to_array()
        };
        let (p, m) = (at(h, &mut data), at(-h, &mut data));
        let fd: Vec<f64> = (0..6).map(|i| (p[i] - m[i]) / (2.0 * h)).collect();
        centroidal_momentum_rate_floating(robot, &mut data, &base, &q, &qd, &qdd).unwrap();
        close(&format!("tree {k} floating ḣ"), &data.centroidal_momentum_rate.to_array(), &fd, 1e-6);
    }
}

/// The frame's pose at t along direction (base twist, joint rates).
fn frame_pose(robot: &Robot, base: Option<&Transform>, twist: &[f64; 6], q: &[f64], dq: &[f64], link: usize, t: f64) -> Transform {
    let mut data = Data::new(robot);
    let qt = add(q, dq, t);
    match base {
        None => kinematics::forward_kinematics(robot, &mut data, &qt).unwrap(),
        Some(b) => kinematics::forward_kinematics_floating(robot, &mut data, &moved(b, twist, &[0.0; 6], t), &qt).unwrap(),
    }
    kinematics::update_link_poses(robot, &mut data);
    data.link_pose[link]
}

/// The frame's velocity in `reference` by central differences of its pose.
fn velocity_by_differences(robot: &Robot, base: Option<&Transform>, twist: &[f64; 6], q: &[f64], dq: &[f64], link: usize, reference: Reference) -> [f64; 6] {
    let h = 1e-6;
    let (p, m) = (frame_pose(robot, base, twist, q, dq, link, h), frame_pose(robot, base, twist, q, dq, link, -h));
    let now = frame_pose(robot, base, twist, q, dq, link, 0.0);
    let v = (p.translation - m.translation) / (2.0 * h);
    let w = omega(&p.rotation, &m.rotation, h);
    let (lin, ang) = match reference {
        Reference::LocalWorldAligned => (v, w),
        Reference::World => (v - w.cross(&now.translation), w),
        Reference::Local => (now.rotation.transpose() * v, now.rotation.transpose() * w),
    };
    [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]
}

#[test]
fn frame_jacobians_are_the_differences_of_the_frame_pose() {
    let mut rng = Rng(5);
    for (k, robot) in trees().iter().enumerate() {
        let mut data = Data::new(robot);
        let n = robot.nq();
        let q = values(&mut rng, n, 2.0);
        let base = random_base(&mut rng);
        let b0 = base.pose().unwrap();
        for link in [robot.links.len() - 1, (rng.next_u64() % robot.links.len() as u64) as usize] {
            let frame = robot.frame(&robot.links[link].name).unwrap();
            for reference in Reference::ALL {
                let what = format!("tree {k} link {link} {}", reference.name());
                frame_jacobian(robot, &mut data, frame, reference, &q).unwrap();
                for j in 0..n {
                    let dq: Vec<f64> = (0..n).map(|i| if i == j { 1.0 } else { 0.0 }).collect();
                    let fd = velocity_by_differences(robot, None, &[0.0; 6], &q, &dq, link, reference);
                    let col: Vec<f64> = data.frame_jacobian.column(j).iter().copied().collect();
                    close(&format!("{what} fixed column {j}"), &col, &fd, 1e-7);
                }
                frame_jacobian_floating(robot, &mut data, &b0, frame, reference, &q).unwrap();
                for j in 0..6 + n {
                    let twist: [f64; 6] = std::array::from_fn(|i| if i == j { 1.0 } else { 0.0 });
                    let dq: Vec<f64> = (0..n).map(|i| if i + 6 == j { 1.0 } else { 0.0 }).collect();
                    let fd = velocity_by_differences(robot, Some(&b0), &twist, &q, &dq, link, reference);
                    let col: Vec<f64> = data.frame_jacobian_floating.column(j).iter().copied().collect();
                    close(&format!("{what} floating column {j}"), &col, &fd, 1e-7);
                }
            }
        }
    }
}

#[test]
fn frame_acceleration_bias_is_the_derivative_of_the_frame_velocity() {
    let mut rng = Rng(6);
    let h = 1e-5;
    for (k, robot) in trees().iter().enumerate() {
        let mut data = Data::new(robot);
        let n = robot.nq();
        let (q, qd) = (values(&mut rng, n, 2.0), values(&mut rng, n, 1.5));
        let base = random_base(&mut rng);
        let b0 = base.pose().unwrap();
        let link = robot.links.len() - 1;
        let frame = robot.frame(&robot.links[link].name).unwrap();
        for floating in [false, true] {
            // J(t) v along the motion with constant rates (q̈ = 0, constant body twist).
            let jv = |t: f64, reference: Reference, data: &mut Data| -> [f64; 6] {
                let qt = add(&q, &qd, t);
                let mut out = [0.0; 6];
                if floating {
                    frame_jacobian_floating(robot, data, &moved(&b0, &base.velocity, &[0.0; 6], t), frame, reference, &qt).unwrap();
                    let v: Vec<f64> = base.velocity.iter().chain(&qd).copied().collect();
                    let r = data.frame_jacobian_floating.clone() * DVector::from_vec(v);
                    out.copy_from_slice(r.as_slice());
                } else {
                    frame_jacobian(robot, data, frame, reference, &qt).unwrap();
                    let r = data.frame_jacobian.clone() * DVector::from_vec(qd.clone());
                    out.copy_from_slice(r.as_slice());
                }
                out
            };
            let bias = |reference: Reference, data: &mut Data| {
                if floating {
                    frame_acceleration_bias_floating(robot, data, &base, frame, reference, &q, &qd).unwrap()
                } else {
                    frame_acceleration_bias(robot, data, frame, reference, &q, &qd).unwrap()
                }
            };
            let what = format!("tree {k} floating {floating}");
            // Local-world-aligned: exactly d/dt (J q̇) = (p̈, ω̇).
            let d: Vec<f64> = {
                let (p, m) = (jv(h, Reference::LocalWorldAligned, &mut data), jv(-h, Reference::LocalWorldAligned, &mut data));
                (0..6).map(|i| (p[i] - m[i]) / (2.0 * h)).collect()
            };
            let lwa = bias(Reference::LocalWorldAligned, &mut data);
            close(&format!("{what} local_world_aligned"), &lwa.to_array(), &d, 1e-6);
            // Local: the same acceleration in the frame's axes.
            let pose = data.frame_pose;
            let local = bias(Reference::Local, &mut data);
            let want = [pose.rotation.transpose() * lwa.linear, pose.rotation.transpose() * lwa.angular];
            close(&format!("{what} local"), &local.to_array(), &[v3(&want[0]), v3(&want[1])].concat(), 1e-12);
            // World: the spatial acceleration d/dt (J_world v) plus ω × v_o (Pinocchio's classical).
            let (p, m) = (jv(h, Reference::World, &mut data), jv(-h, Reference::World, &mut data));
            let v = jv(0.0, Reference::World, &mut data);
            let (vo, w) = (Vector3::new(v[0], v[1], v[2]), Vector3::new(v[3], v[4], v[5]));
            let corr = w.cross(&vo);
            let want: Vec<f64> = (0..6).map(|i| (p[i] - m[i]) / (2.0 * h) + if i < 3 { corr[i] } else { 0.0 }).collect();
            close(&format!("{what} world"), &bias(Reference::World, &mut data).to_array(), &want, 1e-6);
        }
    }
}

/// M a + h − Sᵀ τ − Σ J_cᵀ f_c, from the CRBA, RNEA at zero acceleration and the LOCAL
/// frame Jacobians.
fn equation_of_motion_residual(robot: &Robot, base: &BaseState, q: &[f64], qd: &[f64], qdd: &[f64], contacts: &[Contact], data: &Data) -> (Vec<f64>, f64) {
    let n = robot.nq();
    let mut work = Data::new(robot);
    crba::crba_floating(robot, &mut work, q).unwrap();
    let m = work.mass_matrix_floating.clone();
    let at_rest = BaseState { acceleration: [0.0; 6], ..*base };
    let hb = inverse_dynamics::rnea_floating(robot, &mut work, &at_rest, q, qd, &vec![0.0; n]).unwrap();
    let mut rhs: Vec<f64> = hb.iter().chain(work.tau.iter()).copied().collect();
    let a: Vec<f64> = base.acceleration.iter().chain(qdd).copied().collect();
    let ma = m * DVector::from_vec(a);
    for i in 0..6 + n {
        rhs[i] += ma[i];
    }
    let scale = rhs.iter().fold(robot.total_mass * robot.gravity, |s, v| s.max(v.abs()));
    for j in 0..n {
        rhs[6 + j] -= data.tau[j];
    }
    for (c, f) in contacts.iter().zip(&data.contact_wrench) {
        frame_jacobian_floating(robot, &mut work, &base.pose().unwrap(), c.frame, Reference::Local, q).unwrap();
        let fv = f.to_array();
        for col in 0..6 + n {
            let jt: f64 = (0..6).map(|r| work.frame_jacobian_floating[(r, col)] * fv[r]).sum();
            rhs[col] -= jt;
        }
    }
    (rhs, scale)
}

fn contact_sets(robot: &Robot, rng: &mut Rng) -> Vec<Vec<Contact>> {
    let nl = robot.links.len();
    let pick = |rng: &mut Rng| robot.frame(&robot.links[1 + (rng.next_u64() % (nl as u64 - 1)) as usize].name).unwrap();
    let a = pick(rng);
    let mut b = pick(rng);
    while b == a {
        b = robot.frame(&robot.links[(b.index() % (nl - 1)) + 1].name).unwrap();
        if b == a {
            return vec![vec![Contact::flat(a)]];
        }
    }
    let c = robot.frame(&robot.links[0].name).unwrap();
    vec![vec![Contact::flat(a)], vec![Contact::flat(a), Contact::flat(b)], vec![Contact::flat(a), Contact::point(b)], vec![Contact::point(a), Contact::point(b), Contact::flat(c)]]
        .into_iter()
        .filter(|set| set.iter().enumerate().all(|(i, x)| set[..i].iter().all(|y| y.frame != x.frame)))
        .collect()
}

#[test]
fn contact_inverse_dynamics_satisfies_the_equation_of_motion() {
    let mut rng = Rng(8);
    for (k, robot) in trees().iter().enumerate() {
        if robot.links.len() < 3 {
            continue;
        }
        let mut data = Data::new(robot);
        let n = robot.nq();
        let (q, qd, qdd) = (values(&mut rng, n, 2.0), values(&mut rng, n, 1.5), values(&mut rng, n, 3.0));
        let base = random_base(&mut rng);
        for set in contact_sets(robot, &mut rng) {
            contact_inverse_dynamics(robot, &mut data, &base, &q, &qd, &qdd, &set).unwrap();
            let (res, scale) = equation_of_motion_residual(robot, &base, &q, &qd, &qdd, &set, &data);
            close(&format!("tree {k} {} contacts: EoM residual", set.len()), &res, &vec![0.0; res.len()], 1e-9 * scale);
            if set.len() == 1 {
                // The unique wrench: the floating RNEA's base wrench, moved to the contact.
                let f = data.contact_wrench[0];
                let mut work = Data::new(robot);
                let w = inverse_dynamics::rnea_floating(robot, &mut work, &base, &q, &qd, &qdd).unwrap();
                kinematics::forward_kinematics(robot, &mut work, &q).unwrap();
                kinematics::update_link_poses(robot, &mut work);
                let x = work.link_pose[set[0].frame];
                let force = x.rotation * f.linear;
                let moment = x.rotation * f.angular + x.translation.cross(&force);
                close(&format!("tree {k} base wrench"), &[v3(&force), v3(&moment)].concat(), &w, 1e-9);
                let tau_rnea = work.tau.clone();
                // The joints off the contact's support keep the RNEA's torques.
                let mut on = vec![false; n];
                let mut b = robot.links[set[0].frame].body;
                while b != 0 {
                    on[robot.mimic.column_of(b - 1).0 .0] = true;
                    b = robot.joints[b - 1].parent;
                }
                for j in (0..n).filter(|&j| !on[j]) {
                    assert!((data.tau[j] - tau_rnea[j]).abs() <= 1e-12 * (1.0 + tau_rnea[j].abs()), "tree {k} joint {j} off the support");
                }
            }
        }
    }
}

/// A standing robot on flat soles: a chain pelvis–legs of the thesis robot's tree.
fn thesis() -> Robot {
    biped_model::Model::thesis().robot
}

#[test]
fn contact_qp_meets_every_limit_and_is_the_least_norm_when_that_does() {
    let robot = thesis();
    let mut data = Data::new(&robot);
    let mut rng = Rng(9);
    let feet = [robot.frame("right_foot").unwrap(), robot.frame("left_foot").unwrap()];
    let sole = Sole { length: 0.6, width: 0.3 };
    let (mut solved, mut refused) = (0, 0);
    for trial in 0..30 {
        let q = values(&mut rng, 8, 0.3);
        let qd = values(&mut rng, 8, 0.3);
        let qdd = values(&mut rng, 8, 0.5);
        let base = BaseState { velocity: std::array::from_fn(|_| rng.uniform(-0.1, 0.1)), acceleration: std::array::from_fn(|_| rng.uniform(-0.3, 0.3)), ..BaseState::default() };
        let mut mu = 0.3 + 0.5 * (trial % 3) as f64;
        let set: Vec<Contact> = feet.iter().map(|&f| Contact { sole: Some(sole), ..Contact::flat(f) }).collect();
        let mut result = contact_inverse_dynamics_qp(&robot, &mut data, &base, &q, &qd, &qdd, &set, Some(mu));
        if let Err(e) = &result {
            // Too little friction: the figure given must be enough.
            let e = e.to_string();
            let figure = e.split("needs μ ≥ ").nth(1).and_then(|t| t.split(' ').next()).unwrap_or_else(|| panic!("trial {trial}: {e}"));
            let needed: f64 = figure.parse().unwrap();
            assert!(needed > mu, "trial {trial}: {e}");
            mu = needed;
            result = contact_inverse_dynamics_qp(&robot, &mut data, &base, &q, &qd, &qdd, &set, Some(mu));
            refused += 1;
        }
        match result {
            Ok(_) => {
                solved += 1;
                let (res, scale) = equation_of_motion_residual(&robot, &base, &q, &qd, &qdd, &set, &data);
                close(&format!("trial {trial}: EoM residual"), &res, &vec![0.0; res.len()], 1e-9 * scale);
                let tol = 1e-9 * scale;
                for f in &data.contact_wrench {
                    let (fl, n) = (f.linear, f.angular);
                    assert!(fl.z >= -tol, "trial {trial}: normal force {}", fl.z);
                    assert!(fl.x.abs() <= mu * fl.z + tol && fl.y.abs() <= mu * fl.z + tol, "trial {trial}: friction {fl:?} μ {mu}");
                    assert!(n.y.abs() <= sole.length / 2.0 * fl.z + tol && n.x.abs() <= sole.width / 2.0 * fl.z + tol, "trial {trial}: CoP {n:?} {fl:?}");
                }
                // None carrying the base wrench has a smaller Σ‖f‖² than the least-norm one.
                let qp: f64 = data.contact_wrench.iter().map(|f| f.linear.norm_squared() + f.angular.norm_squared()).sum();
                let mut free = Data::new(&robot);
                contact_inverse_dynamics(&robot, &mut free, &base, &q, &qd, &qdd, &set).unwrap();
                let ln: f64 = free.contact_wrench.iter().map(|f| f.linear.norm_squared() + f.angular.norm_squared()).sum();
                assert!(ln <= qp * (1.0 + 1e-9), "trial {trial}: least norm {ln} above the QP's {qp}");
            }
            Err(e) => panic!("trial {trial}: with μ = {mu} (the figure given) still refused: {e}"),
        }
    }
    assert_eq!(solved, 30);
    assert!(refused < 30, "some trials need no more friction than given");
}

#[test]
fn infeasible_contacts_are_refused_with_the_figure() {
    // One flat contact: its wrench is unique, so the centre of pressure and the friction
    // it needs are computed here from the least-norm (unique) solution.
    let robot = thesis();
    let mut data = Data::new(&robot);
    let foot = robot.frame("right_foot").unwrap();
    let q = [0.3, 0.1, -0.2, 0.1, 0.0, 0.0, 0.0, 0.0];
    let zero = [0.0; 8];
    // Accelerating sideways: a tangential force.
    let base = BaseState { acceleration: [2.0, 1.0, 0.0, 0.0, 0.0, 0.0], ..BaseState::default() };
    contact_inverse_dynamics(&robot, &mut data, &base, &q, &zero, &zero, &[Contact::flat(foot)]).unwrap();
    let f = data.contact_wrench[0];
    assert!(f.linear.z > 0.0);
    let cop = [-f.angular.y / f.linear.z, f.angular.x / f.linear.z];
    let needed_mu = f.linear.x.abs().max(f.linear.y.abs()) / f.linear.z;
    // A sole just 2 cm too short for the centre of pressure along x (and wide enough).
    let length = 2.0 * (cop[0].abs() - 0.02);
    let width = 4.0 * cop[1].abs() + 0.1;
    assert!(length > 0.0, "the test needs the CoP off-centre along x: {cop:?}");
    let contact = Contact { sole: Some(Sole { length, width }), ..Contact::flat(foot) };
    let e = contact_inverse_dynamics_qp(&robot, &mut data, &base, &q, &zero, &zero, &[contact], Some(10.0)).unwrap_err().to_string();
    assert_eq!(e, "the centre of pressure would leave the sole of right_foot by 2.0 cm", "{e}");
    // Friction: μ a little below what the tangential force needs.
    let roomy = Contact { sole: Some(Sole { length: 4.0 * cop[0].abs() + 0.1, width }), ..Contact::flat(foot) };
    let e = contact_inverse_dynamics_qp(&robot, &mut data, &base, &q, &zero, &zero, &[roomy], Some(needed_mu * 0.8)).unwrap_err().to_string();
    let want = format!("{:.2}", (needed_mu * 100.0).ceil() / 100.0);
    assert!(e.contains(&format!("needs μ ≥ {want}")), "{e} (want μ ≥ {want}, the ratio is {needed_mu})");
    // Enough friction: solved, and the unique wrench.
    contact_inverse_dynamics_qp(&robot, &mut data, &base, &q, &zero, &zero, &[roomy], Some(needed_mu * 1.01)).unwrap();
    close("unique wrench", &data.contact_wrench[0].to_array(), &f.to_array(), 1e-9);
    // Falling faster than gravity: the ground would have to pull.
    let down = BaseState { acceleration: [0.0, 0.0, -20.0, 0.0, 0.0, 0.0], ..BaseState::default() };
    let e = contact_inverse_dynamics_qp(&robot, &mut data, &down, &q, &zero, &zero, &[roomy], Some(1.0)).unwrap_err().to_string();
    assert!(e.contains("would have to pull"), "{e}");
}

#[test]
fn standing_still_is_holding_torques() {
    // At rest on one foot: the torques hold the pose, so the forward dynamics with them
    // and the contact wrench gives no acceleration; here, equivalently, the fixed-foot
    // gravity torques of the tree re-rooted at the foot are not available, so check the
    // weight: the ground carries m g at the CoM.
    let robot = thesis();
    let mut data = Data::new(&robot);
    let q = [0.2, -0.1, 0.3, -0.2, 0.1, 0.2, -0.3, 0.1];
    let zero = [0.0; 8];
    let foot = robot.frame("left_foot").unwrap();
    contact_inverse_dynamics(&robot, &mut data, &BaseState::default(), &q, &zero, &zero, &[Contact::flat(foot)]).unwrap();
    let f = data.contact_wrench[0];
    let mut work = Data::new(&robot);
    kinematics::forward_kinematics(&robot, &mut work, &q).unwrap();
    kinematics::update_link_poses(&robot, &mut work);
    let x = work.link_pose[foot];
    let force = x.rotation * f.linear;
    let moment = x.rotation * f.angular + x.translation.cross(&force);
    let weight = robot.total_mass * robot.gravity;
    close("ground force", &v3(&force), &[0.0, 0.0, weight], 1e-12);
    // Its moment about the root origin is that of the weight at the CoM.
    let want = work.com.cross(&Vector3::new(0.0, 0.0, weight));
    close("ground moment", &v3(&moment), &v3(&want), 1e-12);
}
