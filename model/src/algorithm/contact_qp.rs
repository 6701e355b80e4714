//! Contact inverse dynamics under friction and sole limits: the contact wrenches of least
//! Σ ‖f_c‖² that carry the base's wrench (as in [`crate::algorithm::contact_inverse_dynamics`]) with,
//! per contact, a normal force that pushes (f_z ≥ 0, z the contact frame's normal into
//! the robot), the linearised friction pyramid |f_x|, |f_y| ≤ μ f_z, and for a flat
//! contact with a [`Sole`](crate::algorithm::contact_inverse_dynamics::Sole) the centre of pressure
//! (−n_y / f_z, n_x / f_z) inside it: |n_y| ≤ (length/2) f_z, |n_x| ≤ (width/2) f_z. The
//! moment about the normal is left free (no torsional friction model).
//!
//! A convex QP of 6 equalities and a few inequalities per contact, solved by Clarabel's
//! interior-point method (Goulart & Chen 2024). This path allocates (the solver builds its
//! matrices per call); the equality-only paths do not.
//!
//! When no distribution can hold the motion the error says why, with the figure that
//! would make it possible: how far the centre of pressure would leave a sole (found by
//! enlarging every sole until the QP is feasible), or the friction coefficient needed
//! (found by raising μ likewise) — never a wrench that breaks a constraint.

use crate::algorithm::contact_inverse_dynamics::{least_norm, motion_wrench, to_root, torques_from_contacts, Contact, ContactKind};
use crate::multibody::data::{Data, Force};
use crate::error::Error;
use crate::algorithm::inverse_dynamics::BaseState;
use crate::multibody::robot::Robot;
use crate::spatial::transform::Transform;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// What the solver did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QpReport {
    /// Interior-point iterations of the solve that gave the wrenches (0 when the
    /// least-norm distribution already met every limit and no QP was needed).
    pub iterations: u32,
}

/// The limits of one QP: friction, and how much the soles are enlarged (for the diagnosis).
#[derive(Clone, Copy)]
struct Limits {
    mu: Option<f64>,
    soles: bool,
    margin: f64,
}

enum Outcome {
    Solved(Vec<f64>, u32),
    Infeasible,
}

fn offsets(contacts: &[Contact]) -> Vec<usize> {
    let mut o = Vec::with_capacity(contacts.len() + 1);
    let mut n = 0;
    for c in contacts {
        o.push(n);
        n += c.dim();
    }
    o.push(n);
    o
}

fn solve(contacts: &[Contact], poses: &[Transform], w: &Force, lim: Limits) -> Result<Outcome, Error> {
    let off = offsets(contacts);
    let n = off[contacts.len()];
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut b: Vec<f64> = Vec::new();
    // Σ X*_c f_c = w.
    let wa = w.to_array();
    for r in 0..6 {
        rows.push(vec![0.0; n]);
        b.push(wa[r]);
    }
    for (k, (c, pose)) in contacts.iter().zip(poses).enumerate() {
        for i in 0..c.dim() {
            let e = Force::from_array(&std::array::from_fn(|m| if m == i { 1.0 } else { 0.0 }));
            let col = to_root(pose, &e).to_array();
            for r in 0..6 {
                rows[r][off[k] + i] = col[r];
            }
        }
    }
    let mut row = |entries: &[(usize, f64)]| {
        let mut v = vec![0.0; n];
        for &(i, a) in entries {
            v[i] += a;
        }
        rows.push(v);
        b.push(0.0);
    };
    for (k, c) in contacts.iter().enumerate() {
        let o = off[k];
        let (fx, fy, fz, nx, ny) = (o, o + 1, o + 2, o + 3, o + 4);
        row(&[(fz, -1.0)]);
        if let Some(mu) = lim.mu {
            row(&[(fx, 1.0), (fz, -mu)]);
            row(&[(fx, -1.0), (fz, -mu)]);
            row(&[(fy, 1.0), (fz, -mu)]);
            row(&[(fy, -1.0), (fz, -mu)]);
        }
        if let (true, ContactKind::Flat, Some(sole)) = (lim.soles, c.kind, c.sole) {
            let (hl, hw) = (sole.length / 2.0 + lim.margin, sole.width / 2.0 + lim.margin);
            row(&[(ny, 1.0), (fz, -hl)]);
            row(&[(ny, -1.0), (fz, -hl)]);
            row(&[(nx, 1.0), (fz, -hw)]);
            row(&[(nx, -1.0), (fz, -hw)]);
        }
    }
    let m = rows.len();
    let a = CscMatrix::from(&rows);
    let p = CscMatrix::identity(n);
    let q = vec![0.0; n];
    let cones = [SupportedConeT::ZeroConeT(6), SupportedConeT::NonnegativeConeT(m - 6)];
    let settings = DefaultSettings { verbose: false, tol_gap_abs: 1e-11, tol_gap_rel: 1e-11, tol_feas: 1e-11, max_iter: 200, ..DefaultSettings::default() };
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).map_err(|e| Error::Domain(format!("the contact QP could not be set up: {e:?}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(Outcome::Solved(solver.solution.x.clone(), solver.info.iterations)),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Ok(Outcome::Infeasible),
        other => Err(Error::Domain(format!("the contact QP solver stopped without an answer ({other:?})"))),
    }
}

fn feasible(contacts: &[Contact], poses: &[Transform], w: &Force, lim: Limits) -> Result<bool, Error> {
    Ok(matches!(solve(contacts, poses, w, lim)?, Outcome::Solved(..)))
}

/// How far outside its sole each flat contact's centre of pressure is (m, ≤ 0 inside).
fn cop_excess(c: &Contact, f: &Force) -> f64 {
    match (c.kind, c.sole) {
        (ContactKind::Flat, Some(sole)) => {
            let fz = f.linear.z.max(1e-300);
            ((f.angular.y.abs() - sole.length / 2.0 * f.linear.z) / fz).max((f.angular.x.abs() - sole.width / 2.0 * f.linear.z) / fz)
        }
        _ => f64::NEG_INFINITY,
    }
}

fn distance(d: f64) -> String {
    if d >= 0.01 {
        format!("{:.1} cm", d * 100.0)
    } else {
        format!("{:.1} mm", (d * 1000.0).max(0.1))
    }
}

/// Why no distribution holds the motion, in one line with the figure.
fn diagnose(robot: &Robot, contacts: &[Contact], poses: &[Transform], w: &Force, mu: Option<f64>) -> Result<Error, Error> {
    let names: Vec<&str> = contacts.iter().map(|c| robot.links[c.frame].name.as_str()).collect();
    let free = Limits { mu: None, soles: false, margin: 0.0 };
    if !feasible(contacts, poses, w, free)? {
        return Ok(Error::Domain(format!(
            "no contact wrenches hold this motion: the ground would have to pull on {} (a normal force below zero)",
            names.join(", ")
        )));
    }
    let has_soles = contacts.iter().any(|c| c.kind == ContactKind::Flat && c.sole.is_some());
    if has_soles && !feasible(contacts, poses, w, Limits { mu: None, soles: true, margin: 0.0 })? {
        // Enlarge every sole by d until the motion is held; the least such d is how far the
        // centre of pressure must leave the sole.
        let (mut lo, mut hi) = (0.0, 0.005);
        while !feasible(contacts, poses, w, Limits { mu: None, soles: true, margin: hi })? {
            lo = hi;
            hi *= 2.0;
            if hi > 1e3 {
                return Ok(Error::Domain(format!("the centres of pressure of {} would have to leave their soles by more than 1 km", names.join(", "))));
            }
        }
        while hi - lo > 1e-5 {
            let mid = 0.5 * (lo + hi);
            if feasible(contacts, poses, w, Limits { mu: None, soles: true, margin: mid })? {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        // The contact whose centre of pressure is farthest out at that margin.
        let which = match solve(contacts, poses, w, Limits { mu: None, soles: true, margin: hi })? {
            Outcome::Solved(x, _) => {
                let off = offsets(contacts);
                (0..contacts.len())
                    .map(|k| (k, cop_excess(&contacts[k], &wrench_of(&contacts[k], &x[off[k]..off[k + 1]]))))
                    .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a })
                    .0
            }
            Outcome::Infeasible => 0,
        };
        return Ok(Error::Domain(format!("the centre of pressure would leave the sole of {} by {}", names[which], distance(hi))));
    }
    let Some(mu) = mu else {
        return Ok(Error::Domain("the contact QP is infeasible although each of its limits alone is not".into()));
    };
    let with = |m: f64| Limits { mu: Some(m), soles: true, margin: 0.0 };
    let (mut lo, mut hi) = (mu, (2.0 * mu).max(0.05));
    while !feasible(contacts, poses, w, with(hi))? {
        lo = hi;
        hi *= 2.0;
        if hi > 1e6 {
            return Ok(Error::Domain(format!("friction cannot hold this motion at {} even with μ = 1e6", names.join(", "))));
        }
    }
    while hi - lo > 1e-4 * hi {
        let mid = 0.5 * (lo + hi);
        if feasible(contacts, poses, w, with(mid))? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    // Rounded up: the figure given is enough.
    let needed = (hi * 100.0 - 1e-9).ceil() / 100.0;
    Ok(Error::Domain(format!("friction cannot hold this motion: it needs μ ≥ {needed:.2} (μ is {mu})")))
}

fn wrench_of(c: &Contact, x: &[f64]) -> Force {
    let mut a = [0.0; 6];
    a[..c.dim()].copy_from_slice(x);
    Force::from_array(&a)
}

/// Does `f` meet every limit, to `tol` (N)?
fn meets(c: &Contact, f: &Force, mu: Option<f64>, tol: f64) -> bool {
    let (fl, n) = (&f.linear, &f.angular);
    let mut ok = fl.z >= -tol;
    if let Some(mu) = mu {
        ok &= fl.x.abs() <= mu * fl.z + tol && fl.y.abs() <= mu * fl.z + tol;
    }
    if let (ContactKind::Flat, Some(s)) = (c.kind, c.sole) {
        ok &= n.y.abs() <= s.length / 2.0 * fl.z + tol && n.x.abs() <= s.width / 2.0 * fl.z + tol;
    }
    ok
}

fn check_limits(robot: &Robot, contacts: &[Contact], mu: Option<f64>) -> Result<(), Error> {
    if let Some(mu) = mu {
        if !(mu.is_finite() && mu >= 0.0) {
            return Err(Error::InvalidValue { key: "friction coefficient μ".into(), value: format!("{mu}"), reason: "must be a finite number ≥ 0".into() });
        }
    }
    for c in contacts {
        if let Some(s) = c.sole {
            let name = &robot.links[c.frame].name;
            if c.kind == ContactKind::Point {
                return Err(Error::Domain(format!("contact '{name}' is a point contact: a sole applies to flat contacts only")));
            }
            if !(s.length.is_finite() && s.width.is_finite() && s.length > 0.0 && s.width > 0.0) {
                return Err(Error::InvalidValue {
                    key: format!("sole of '{name}'"),
                    value: format!("{} × {}", s.length, s.width),
                    reason: "length and width must be finite and positive (m)".into(),
                });
            }
        }
    }
    Ok(())
}

/// Joint torques (`data.tau`) and contact wrenches (`data.contact_wrench`) as
/// [`contact_inverse_dynamics`](crate::algorithm::contact_inverse_dynamics::contact_inverse_dynamics),
/// under unilateral contact, friction `mu` (None: no friction limit) and each flat
/// contact's sole. Allocates. An error, in one line with the figure, when no wrench
/// distribution can hold the motion.
///
/// ```
/// use biped_model::contact_inverse_dynamics::{Contact, Sole};
/// use biped_model::contact_qp::contact_inverse_dynamics_qp;
/// use biped_model::{BaseState, Data, Model};
/// let robot = Model::thesis().robot;
/// let mut data = Data::new(&robot);
/// let sole = Some(Sole { length: 0.2, width: 0.1 });
/// let feet = [robot.frame("right_foot").unwrap(), robot.frame("left_foot").unwrap()]
///     .map(|f| Contact { sole, ..Contact::flat(f) });
/// let zero = [0.0; 8];
/// contact_inverse_dynamics_qp(&robot, &mut data, &BaseState::default(), &zero, &zero, &zero, &feet, Some(0.7)).unwrap();
/// // Standing on both feet, the ground carries the weight between them.
/// let fz = data.contact_wrench[0].linear.z + data.contact_wrench[1].linear.z;
/// assert!((fz - robot.total_mass * robot.gravity).abs() < 1e-6);
/// ```
#[allow(clippy::too_many_arguments)]
pub fn contact_inverse_dynamics_qp(
    robot: &Robot,
    data: &mut Data,
    base: &BaseState,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    contacts: &[Contact],
    mu: Option<f64>,
) -> Result<QpReport, Error> {
    check_limits(robot, contacts, mu)?;
    let w = motion_wrench(robot, data, base, q, qd, qdd, contacts)?;
    let scale = w.to_array().iter().fold(robot.total_mass * robot.gravity, |a, v| a.max(v.abs())).max(1.0);
    let tol = 1e-9 * scale;
    // The least-norm distribution has the QP's objective: when it meets every limit it is
    // the QP's solution, and exact.
    // When even the equations cannot be met, that is the reason, before any limit.
    let tau = data.tau.clone();
    least_norm(robot, data, contacts, &w)?;
    if contacts.iter().zip(&data.contact_wrench).all(|(c, f)| meets(c, f, mu, 0.0)) {
        torques_from_contacts(robot, data, contacts);
        return Ok(QpReport { iterations: 0 });
    }
    data.tau.copy_from(&tau);
    let poses = data.contact_pose.clone();
    let lim = Limits { mu, soles: true, margin: 0.0 };
    let (x, iterations) = match solve(contacts, &poses, &w, lim)? {
        Outcome::Solved(x, it) => (x, it),
        Outcome::Infeasible => return Err(diagnose(robot, contacts, &poses, &w, mu)?),
    };
    let off = offsets(contacts);
    data.contact_wrench.clear();
    data.contact_root_wrench.clear();
    let mut carried = Force::default();
    for (k, (c, pose)) in contacts.iter().zip(&poses).enumerate() {
        let f = wrench_of(c, &x[off[k]..off[k + 1]]);
        if !meets(c, &f, mu, tol) {
            return Err(Error::Domain(format!(
                "the contact QP's answer breaks a limit at '{}' beyond {tol:.1e} N: refused",
                robot.links[c.frame].name
            )));
        }
        let root = to_root(pose, &f);
        carried.linear += root.linear;
        carried.angular += root.angular;
        data.contact_wrench.push(f);
        data.contact_root_wrench.push(root);
    }
    let miss = carried.to_array().iter().zip(w.to_array()).fold(0.0f64, |a, (c, w)| a.max((c - w).abs()));
    if !(miss <= tol) {
        return Err(Error::Domain(format!("the contact QP's wrenches leave {miss:.1e} of the base's wrench unbalanced: refused")));
    }
    torques_from_contacts(robot, data, contacts);
    Ok(QpReport { iterations })
}
