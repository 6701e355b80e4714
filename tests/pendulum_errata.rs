//! The thesis's printed equations of motion of the inverted pendulum (section 7.6,
//! eqs 107–111), transcribed from the thesis text, against the library's corrected
//! `pendulum::generalized_forces`.
//!
//! The thesis writes the potential as M g cos α (eqs 37, 106) instead of M g l cos α
//! (SPEC.md errata). Eqs 107, 108 and 110 do not involve the potential and are right as
//! printed; eq 109 comes out with M g sin α where the correct Q_α has M g l sin α, and
//! eq 111 lacks the + M g cos α of the correct F_l. The thesis sets the right-hand sides
//! of eqs 109 and 110 to 0 (a point foot exerts no torque); here each left-hand side is
//! the printed expression for Q_α, Q_φ.
//!
//! Notation: q = (x, y, α, φ, l) with x = x_A, y = y_A; `d` = first, `dd` = second time
//! derivatives.

use biped_model::thesis::pendulum::{generalized_forces, PendulumCoords, PendulumForces};
use serde_json::Value;
use std::path::PathBuf;

/// eq 107 as printed:
/// M cos(α)(2α̇(l̇ cos(φ) − l φ̇ sin(φ)) + l α̈ cos(φ))
///   + M sin(α)(cos(φ)(l̈ − l(α̇² + φ̇²)) − sin(φ)(2 l̇ φ̇ + l φ̈)) + M ẍ = F_x.
fn eq107_f_x(q: &PendulumCoords, d: &PendulumCoords, dd: &PendulumCoords, m: f64) -> f64 {
    let (sa, ca, sp, cp) = (q.alpha.sin(), q.alpha.cos(), q.phi.sin(), q.phi.cos());
    let l = q.l;
    m * ca * (2.0 * d.alpha * (d.l * cp - l * d.phi * sp) + l * dd.alpha * cp)
        + m * sa * (cp * (dd.l - l * (d.alpha.powi(2) + d.phi.powi(2))) - sp * (2.0 * d.l * d.phi + l * dd.phi))
        + m * dd.x
}

/// eq 108 as printed:
/// M sin(φ)(sin(α)(l̈ − l(α̇² + φ̇²)) + cos(α)(2 l̇ α̇ + l α̈))
///   + M cos(φ)(2φ̇(l̇ sin(α) + l α̇ cos(α)) + l sin(α) φ̈) + M ÿ = F_y.
fn eq108_f_y(q: &PendulumCoords, d: &PendulumCoords, dd: &PendulumCoords, m: f64) -> f64 {
    let (sa, ca, sp, cp) = (q.alpha.sin(), q.alpha.cos(), q.phi.sin(), q.phi.cos());
    let l = q.l;
    m * sp * (sa * (dd.l - l * (d.alpha.powi(2) + d.phi.powi(2))) + ca * (2.0 * d.l * d.alpha + l * dd.alpha))
        + m * cp * (2.0 * d.phi * (d.l * sa + l * d.alpha * ca) + l * sa * dd.phi)
        + m * dd.y
}

/// eq 109 as printed (left-hand side; the thesis sets it to 0):
/// M(l(2 l̇ α̇ + l α̈ + cos(α)(−l sin(α) φ̇² + ẍ cos(φ) + ÿ sin(φ))) − g sin(α)).
/// Wrong gravity term: − M g sin α instead of − M g l sin α.
fn eq109_q_alpha_as_printed(q: &PendulumCoords, d: &PendulumCoords, dd: &PendulumCoords, m: f64, g: f64) -> f64 {
    let (sa, ca, sp, cp) = (q.alpha.sin(), q.alpha.cos(), q.phi.sin(), q.phi.cos());
    let l = q.l;
    m * (l * (2.0 * d.l * d.alpha + l * dd.alpha + ca * (-l * sa * d.phi.powi(2) + dd.x * cp + dd.y * sp)) - g * sa)
}

/// eq 110 as printed (left-hand side; the thesis sets it to 0):
/// M l sin(α)(2φ̇(l̇ sin(α) + l α̇ cos(α)) + l sin(α) φ̈ − ẍ sin(φ) + ÿ cos(φ)).
fn eq110_q_phi(q: &PendulumCoords, d: &PendulumCoords, dd: &PendulumCoords, m: f64) -> f64 {
    let (sa, ca, sp, cp) = (q.alpha.sin(), q.alpha.cos(), q.phi.sin(), q.phi.cos());
    let l = q.l;
    m * l * sa * (2.0 * d.phi * (d.l * sa + l * d.alpha * ca) + l * sa * dd.phi - dd.x * sp + dd.y * cp)
}

/// eq 111 as printed:
/// M(l̈ − l(α̇² + sin²(α) φ̇²) + sin(α)(ẍ cos(φ) + ÿ sin(φ))) = F_l.
/// Missing gravity term: + M g cos α.
fn eq111_f_l_as_printed(q: &PendulumCoords, d: &PendulumCoords, dd: &PendulumCoords, m: f64) -> f64 {
    let (sa, sp, cp) = (q.alpha.sin(), q.phi.sin(), q.phi.cos());
    let l = q.l;
    m * (dd.l - l * (d.alpha.powi(2) + sa.powi(2) * d.phi.powi(2)) + sa * (dd.x * cp + dd.y * sp))
}

/// All five printed forms, in the order (F_x, F_y, Q_α, Q_φ, F_l).
fn as_printed(q: &PendulumCoords, d: &PendulumCoords, dd: &PendulumCoords, m: f64, g: f64) -> [f64; 5] {
    [
        eq107_f_x(q, d, dd, m),
        eq108_f_y(q, d, dd, m),
        eq109_q_alpha_as_printed(q, d, dd, m, g),
        eq110_q_phi(q, d, dd, m),
        eq111_f_l_as_printed(q, d, dd, m),
    ]
}

/// The exact differences correct − printed for eqs 109 and 111 (SPEC.md errata):
/// Q_α: −M g l sin α − (−M g sin α) = M g sin α (1 − l); F_l: + M g cos α.
fn gravity_corrections(q: &PendulumCoords, m: f64, g: f64) -> (f64, f64) {
    (-m * g * q.l * q.alpha.sin() + m * g * q.alpha.sin(), m * g * q.alpha.cos())
}

/// |a − b| ≤ tol · scale, with the scale the size of the terms involved (at least 1).
fn assert_close(what: &str, a: f64, b: f64, scale: f64, tol: f64) {
    let s = scale.abs().max(a.abs()).max(b.abs()).max(1.0);
    assert!((a - b).abs() <= tol * s, "{what}: {a} vs {b} (|Δ| = {:e}, scale {s:e})", (a - b).abs());
}

/// A scale for the forces of a state: M times the size of every acceleration-like term.
fn force_scale(q: &PendulumCoords, d: &PendulumCoords, dd: &PendulumCoords, m: f64, g: f64) -> f64 {
    let l = q.l.abs().max(1.0);
    let rates = d.alpha.abs() + d.phi.abs() + d.l.abs();
    let accels = dd.x.abs() + dd.y.abs() + dd.alpha.abs() * l + dd.phi.abs() * l + dd.l.abs();
    m * l * (accels + l * rates * rates + g)
}

struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// (q, q̇, q̈, M, g) of random pendulum states, always the same.
fn random_states(n: usize) -> Vec<(PendulumCoords, PendulumCoords, PendulumCoords, f64, f64)> {
    let mut r = SplitMix64(0x00DE_11A5_0000_0109);
    (0..n)
        .map(|_| {
            let q = PendulumCoords {
                x: r.uniform(-2.0, 2.0),
                y: r.uniform(-2.0, 2.0),
                alpha: r.uniform(-1.5, 1.5),
                phi: r.uniform(-3.2, 3.2),
                l: r.uniform(0.1, 5.0),
            };
            let mut rate = || PendulumCoords {
                x: r.uniform(-2.0, 2.0),
                y: r.uniform(-2.0, 2.0),
                alpha: r.uniform(-2.0, 2.0),
                phi: r.uniform(-2.0, 2.0),
                l: r.uniform(-2.0, 2.0),
            };
            let (d, dd) = (rate(), rate());
            let m = r.uniform(0.5, 60.0);
            let g = if r.uniform(0.0, 1.0) < 0.1 { 0.0 } else { r.uniform(1.0, 12.0) };
            (q, d, dd, m, g)
        })
        .collect()
}

fn gold() -> Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/gold/reference.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("the gold reference file {} is required: {e}", path.display()));
    serde_json::from_str(&text).expect("gold/reference.json is valid JSON")
}

fn coords(v: &Value) -> PendulumCoords {
    let a: Vec<f64> = v.as_array().expect("an array").iter().map(|x| x.as_f64().unwrap()).collect();
    PendulumCoords::from_array(a.try_into().expect("5 coordinates"))
}

fn five(v: &Value) -> [f64; 5] {
    let a: Vec<f64> = v.as_array().expect("an array").iter().map(|x| x.as_f64().unwrap()).collect();
    a.try_into().expect("5 values")
}

/// Every gold pendulum case, as (q, q̇, q̈, M, g, Q_correct, Q_as_printed).
#[allow(clippy::type_complexity)]
fn gold_cases() -> Vec<(PendulumCoords, PendulumCoords, PendulumCoords, f64, f64, [f64; 5], [f64; 5])> {
    let gold = gold();
    let cases = gold["pendulum"].as_array().expect("pendulum cases");
    assert!(!cases.is_empty());
    cases
        .iter()
        .map(|c| {
            let order: Vec<&str> = c["order"].as_array().unwrap().iter().map(|s| s.as_str().unwrap()).collect();
            assert_eq!(order, ["F_x", "F_y", "Q_alpha", "Q_phi", "F_l"]);
            (
                coords(&c["q"]),
                coords(&c["qd"]),
                coords(&c["qdd"]),
                c["M"].as_f64().unwrap(),
                c["g"].as_f64().unwrap(),
                five(&c["Q_correct"]),
                five(&c["Q_as_printed"]),
            )
        })
        .collect()
}

const NAMES: [&str; 5] = ["F_x", "F_y", "Q_alpha", "Q_phi", "F_l"];

fn check_against_library(case: &str, q: &PendulumCoords, d: &PendulumCoords, dd: &PendulumCoords, m: f64, g: f64) {
    let lib: PendulumForces = generalized_forces(q, d, dd, m, g);
    let printed = as_printed(q, d, dd, m, g);
    let scale = force_scale(q, d, dd, m, g);
    // eqs 107, 108, 110 are right as printed.
    assert_close(&format!("{case}: F_x (eq 107)"), printed[0], lib.f_x, scale, 1e-9);
    assert_close(&format!("{case}: F_y (eq 108)"), printed[1], lib.f_y, scale, 1e-9);
    assert_close(&format!("{case}: Q_phi (eq 110)"), printed[3], lib.q_phi, scale, 1e-9);
    // eqs 109, 111 differ from the correct ones by exactly the gravity terms.
    let (d_alpha, d_l) = gravity_corrections(q, m, g);
    assert_close(&format!("{case}: Q_alpha − eq 109"), lib.q_alpha - printed[2], d_alpha, scale, 1e-9);
    assert_close(&format!("{case}: F_l − eq 111"), lib.f_l - printed[4], d_l, scale, 1e-9);
}

/// Gold pendulum cases: the printed forms reproduce gold `Q_as_printed`, the library gold
/// `Q_correct`, and the two differ as the errata say.
#[test]
fn printed_pendulum_equations_at_gold_cases() {
    for (n, (q, d, dd, m, g, correct, printed_gold)) in gold_cases().into_iter().enumerate() {
        let case = format!("gold pendulum case {n}");
        let printed = as_printed(&q, &d, &dd, m, g);
        let lib = generalized_forces(&q, &d, &dd, m, g).to_array();
        let scale = force_scale(&q, &d, &dd, m, g);
        for k in 0..5 {
            assert_close(
                &format!("{case}: printed {} vs gold Q_as_printed", NAMES[k]),
                printed[k],
                printed_gold[k],
                scale,
                1e-9,
            );
            assert_close(&format!("{case}: library {} vs gold Q_correct", NAMES[k]), lib[k], correct[k], scale, 1e-9);
        }
        check_against_library(&case, &q, &d, &dd, m, g);
        // The gold pair itself differs by the gravity terms only.
        let (d_alpha, d_l) = gravity_corrections(&q, m, g);
        assert_close(
            &format!("{case}: gold Q_correct − Q_as_printed (α)"),
            correct[2] - printed_gold[2],
            d_alpha,
            scale,
            1e-9,
        );
        assert_close(
            &format!("{case}: gold Q_correct − Q_as_printed (l)"),
            correct[4] - printed_gold[4],
            d_l,
            scale,
            1e-9,
        );
        for k in [0, 1, 3] {
            assert_close(
                &format!("{case}: gold {} correct = printed", NAMES[k]),
                correct[k],
                printed_gold[k],
                scale,
                1e-9,
            );
        }
    }
}

/// 2000 random states: eqs 107, 108, 110 as printed equal the library; eqs 109, 111 as
/// printed differ from it by exactly the gravity terms.
#[test]
fn printed_pendulum_equations_at_random_states() {
    for (n, (q, d, dd, m, g)) in random_states(2000).into_iter().enumerate() {
        check_against_library(&format!("random state {n}"), &q, &d, &dd, m, g);
    }
}

/// The printed eqs 109 and 111 are wrong whenever gravity acts (l ≠ 1 for eq 109), and
/// the printed eq 111 would hold a pendulum at rest with no leg force.
#[test]
fn printed_gravity_terms_are_wrong() {
    let m = 6.0;
    let g = 9.80665;
    let q = PendulumCoords { x: 0.0, y: 0.0, alpha: 0.3, phi: 0.4, l: 3.0 };
    let zero = PendulumCoords::default();
    let lib = generalized_forces(&q, &zero, &zero, m, g);
    // At rest: the leg must carry the weight's component along it, and the ankle the
    // gravity torque M g l sin α.
    assert_close("F_l at rest", lib.f_l, m * g * q.alpha.cos(), 1.0, 1e-12);
    assert_close("Q_alpha at rest", lib.q_alpha, -m * g * q.l * q.alpha.sin(), 1.0, 1e-12);
    assert_eq!(eq111_f_l_as_printed(&q, &zero, &zero, m), 0.0);
    let printed109 = eq109_q_alpha_as_printed(&q, &zero, &zero, m, g);
    assert_close("eq 109 at rest", printed109, -m * g * q.alpha.sin(), 1.0, 1e-12);
    assert!((printed109 - lib.q_alpha).abs() > 1.0);
    // With l = 1 (where M g sin α happens to equal M g l sin α) eq 109 is right.
    let q1 = PendulumCoords { l: 1.0, ..q };
    let lib1 = generalized_forces(&q1, &zero, &zero, m, g);
    assert_close("eq 109 at l = 1", eq109_q_alpha_as_printed(&q1, &zero, &zero, m, g), lib1.q_alpha, 1.0, 1e-12);
}
