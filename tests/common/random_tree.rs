//! Random kinematic trees as URDF text, with what each joint was made of, so that a test can
//! rebuild any link's pose without the code under test.

use super::Rng;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

#[derive(Clone, Debug)]
pub struct Spec {
    pub kind: &'static str,
    pub parent: usize,
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    pub axis: [f64; 3],
}

pub struct Tree {
    pub urdf: String,
    /// Per link (index = link number, 0 the root): the joint that carries it.
    pub joints: Vec<Option<Spec>>,
}

/// Links `l0..l{n_links-1}`, joints `j1..`, each joint's parent an earlier link. With
/// `mimics`, a quarter of the moving joints mimic an earlier one (chains of mimics arise).
/// The draws are in a fixed order, so a seed always gives the same tree.
pub fn random_tree(rng: &mut Rng, n_links: usize, mimics: bool) -> Tree {
    let mut joints: Vec<Option<Spec>> = vec![None];
    let mut urdf = String::from("<?xml version=\"1.0\"?>\n<robot name=\"random\">\n");
    let inertial = |rng: &mut Rng, massless: bool| -> String {
        if massless {
            return String::new();
        }
        // A physical inertia: principal moments obeying the triangle inequality, turned.
        let (a, b) = (rng.uniform(0.01, 0.5), rng.uniform(0.01, 0.5));
        let c = rng.uniform((a - b).abs() + 1e-3, a + b);
        let r = UnitQuaternion::from_euler_angles(rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0));
        let r = r.to_rotation_matrix().into_inner();
        let m = r * Matrix3::from_diagonal(&Vector3::new(a, b, c)) * r.transpose();
        format!(
            "<inertial><origin xyz=\"{:?} {:?} {:?}\" rpy=\"{:?} {:?} {:?}\"/><mass value=\"{:?}\"/>\
             <inertia ixx=\"{:?}\" ixy=\"{:?}\" ixz=\"{:?}\" iyy=\"{:?}\" iyz=\"{:?}\" izz=\"{:?}\"/></inertial>",
            rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2),
            rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0),
            rng.uniform(0.2, 3.0), m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 1)], m[(1, 2)], m[(2, 2)]
        )
    };
    urdf += &format!("<link name=\"l0\">{}</link>\n", inertial(rng, false));
    let mut movable: Vec<usize> = Vec::new();
    for l in 1..n_links {
        let kind = match rng.next_u64() % 8 {
            0..=2 => "revolute",
            3 | 4 => "continuous",
            5 => "prismatic",
            _ => "fixed",
        };
        let axis = match rng.next_u64() % 5 {
            0 => [1.0, 0.0, 0.0],
            1 => [0.0, -1.0, 0.0],
            2 => [0.0, 0.0, 1.0],
            _ => [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)],
        };
        let rpy = if rng.next_u64() % 2 == 0 { [0.0; 3] } else { [rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0)] };
        let parent = (rng.next_u64() % l as u64) as usize;
        let xyz = [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)];
        // Massless links only where a fixed joint hangs them, so that M stays definite.
        let massless = kind == "fixed" && rng.next_u64() % 2 == 0;
        let mimic = if mimics && kind != "fixed" && !movable.is_empty() && rng.next_u64() % 4 == 0 {
            let primary = movable[(rng.next_u64() % movable.len() as u64) as usize];
            format!("<mimic joint=\"j{primary}\" multiplier=\"{:?}\" offset=\"{:?}\"/>", rng.uniform(-2.0, 2.0), rng.uniform(-0.5, 0.5))
        } else {
            String::new()
        };
        if kind != "fixed" {
            movable.push(l);
        }
        urdf += &format!("<link name=\"l{l}\">{}</link>\n", inertial(rng, massless));
        urdf += &format!(
            "<joint name=\"j{l}\" type=\"{kind}\"><parent link=\"l{parent}\"/><child link=\"l{l}\"/>\
             <origin xyz=\"{:?} {:?} {:?}\" rpy=\"{:?} {:?} {:?}\"/><axis xyz=\"{:?} {:?} {:?}\"/>\
             <limit lower=\"-3\" upper=\"3\" effort=\"10\" velocity=\"5\"/>{mimic}</joint>\n",
            xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2], axis[0], axis[1], axis[2]
        );
        joints.push(Some(Spec { kind, parent, xyz, rpy, axis }));
    }
    urdf += "</robot>\n";
    Tree { urdf, joints }
}
