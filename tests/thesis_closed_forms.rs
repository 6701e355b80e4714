//! The thesis's printed closed forms of the joint points and link centres of mass
//! (section 7.2–7.3, eqs 76–102), transcribed from the thesis text, checked against the
//! gold reference values and against the library's `thesis`-convention kinematics.
//!
//! The thesis prints these with the example robot's numbers already substituted
//! (section 7.3: "P=1, M=2, L=2, F=1/2"; the appendix's CoMs at half length, m = l = 1,
//! f = 0.25), so they hold for `Model::thesis()` only. `2.` is Mathematica's real 2.0.
//!
//! Transcription notes (the thesis text as printed, see `seed/000_64ab1c2db322a2c3.txt`):
//! * eqs 84, 88, 97, 101 (the y components of the toes and feet) print one `)` too many
//!   after `(2 − 0.5cos(θ2)sin(θ4)))` and end with an unmatched `)`; the only balanced
//!   reading that closes the `cos(θ2)(…)` group after `+ 2` (as the algebra and every
//!   other component require) is the one transcribed here.
//! * eq 102 leaves two groups open at its end (`… + 0.25cos(θ7)cos(θ8).`); it is read
//!   with the same grouping as its toe counterpart eq 89.
//! * eq 98 carries a stray `− 2.` inside its last group (and leaves the `cos(θ1)(…)` group
//!   unclosed, closed here before `+ sin(θ1)` as in eq 85 and eq 102): printed
//!   Fdz = correct Fdz − 2 sin θ1. eq 101 prints `0.12` for `0.125`: printed
//!   Fiy = correct Fiy + 0.005 sin θ5 sin θ8. Both are transcribed as printed in
//!   `*_as_printed` functions; the corrected forms (SPEC.md errata: trust the appendix
//!   algorithm) are used in the main comparisons.
//! * eq 82/83: the vector r_Dd is eq 82; its x component Ddx is printed without a number
//!   and the label `(83)` appears after eq 85; Ddx is taken as eq 83.

use biped_model::{thesis::chain, Convention, JointVector, Kinematics, LegPoint, Link, Model, Side};
use serde_json::Value;
use std::path::PathBuf;

type V3 = [f64; 3];

/// sin θ_i, cos θ_i with the thesis's 1-based joint numbers (index 0 unused).
struct Trig {
    s: [f64; 9],
    c: [f64; 9],
    /// cos(2θ_i)
    c2x: [f64; 9],
}

impl Trig {
    fn new(q: &[f64; 8]) -> Trig {
        let mut t = Trig { s: [0.0; 9], c: [0.0; 9], c2x: [0.0; 9] };
        for i in 1..=8 {
            t.s[i] = q[i - 1].sin();
            t.c[i] = q[i - 1].cos();
            t.c2x[i] = (2.0 * q[i - 1]).cos();
        }
        t
    }
}

// ---------------------------------------------------------------------------------------
// 7.2 Joint points in the pelvis frame
// ---------------------------------------------------------------------------------------

/// eq 76: r_Cd = (1, 0, 0).
fn eq76_hip_right() -> V3 {
    [1.0, 0.0, 0.0]
}

/// eq 77: r_Ci = −(1, 0, 0).
fn eq77_hip_left() -> V3 {
    [-1.0, 0.0, 0.0]
}

/// eq 78: r_Rd.
fn eq78_knee_right(t: &Trig) -> V3 {
    let (s, c) = (&t.s, &t.c);
    [1.0 - 2.0 * s[2], 2.0 * s[1] * c[2], -2.0 * c[1] * c[2]]
}

/// eq 79: r_Ri.
fn eq79_knee_left(t: &Trig) -> V3 {
    let (s, c) = (&t.s, &t.c);
    [-2.0 * s[6] - 1.0, 2.0 * s[5] * c[6], -2.0 * c[5] * c[6]]
}

/// eq 80: r_Td.
fn eq80_ankle_right(t: &Trig) -> V3 {
    let (s, c) = (&t.s, &t.c);
    [
        1.0 - 2.0 * s[2] * (c[3] + 1.0),
        2.0 * (s[1] * c[2] * (c[3] + 1.0) + c[1] * s[3]),
        2.0 * s[1] * s[3] - 2.0 * c[1] * c[2] * (c[3] + 1.0),
    ]
}

/// eq 81: r_Ti.
fn eq81_ankle_left(t: &Trig) -> V3 {
    let (s, c) = (&t.s, &t.c);
    [
        -2.0 * s[6] * (c[7] + 1.0) - 1.0,
        2.0 * (s[5] * c[6] * (c[7] + 1.0) + c[5] * s[7]),
        2.0 * s[5] * s[7] - 2.0 * c[5] * c[6] * (c[7] + 1.0),
    ]
}

/// eqs 82–85: r_Dd = (Ddx, Ddy, Ddz).
fn eq82_85_toe_right(t: &Trig) -> V3 {
    let (s, c, c2x) = (&t.s, &t.c, &t.c2x);
    // eq 83
    let ddx = s[2] * (c[3] * (0.5 * c[2] * s[4] - 2.0) - 0.5 * c[2] * s[4] + 0.5 * s[3] * c[4] - 2.0) + 1.0;
    // eq 84
    let ddy = c[1] * (s[3] * (2.0 - 0.5 * c[2] * s[4]) + 0.5 * c[3] * c[4])
        + s[1] * (c[2] * (c[3] * (2.0 - 0.5 * c[2] * s[4]) - 0.5 * s[3] * c[4] + 2.0) + (0.25 * c2x[2] - 0.25) * s[4]);
    // eq 85
    let ddz = c[1]
        * (s[4] * (0.25 - 0.25 * c2x[2]) + c[2] * (c[3] * (0.5 * c[2] * s[4] - 2.) + 0.5 * s[3] * c[4] - 2.0))
        + s[1] * (s[3] * (2.0 - 0.5 * c[2] * s[4]) + 0.5 * c[3] * c[4]);
    [ddx, ddy, ddz]
}

/// eqs 86–89: r_Di = (Dix, Diy, Diz).
fn eq86_89_toe_left(t: &Trig) -> V3 {
    let (s, c, c2x) = (&t.s, &t.c, &t.c2x);
    // eq 87
    let dix = s[6] * (c[7] * (0.5 * c[6] * s[8] - 2.0) - 0.5 * c[6] * s[8] + 0.5 * s[7] * c[8] - 2.0) - 1.0;
    // eq 88
    let diy = c[5] * (s[7] * (2.0 - 0.5 * c[6] * s[8]) + 0.5 * c[7] * c[8])
        + s[5] * (c[6] * (c[7] * (2.0 - 0.5 * c[6] * s[8]) - 0.5 * s[7] * c[8] + 2.0) + (0.25 * c2x[6] - 0.25) * s[8]);
    // eq 89
    let diz = c[5]
        * (s[8] * (0.25 - 0.25 * c2x[6]) + c[6] * (c[7] * (0.5 * c[6] * s[8] - 2.0) + 0.5 * s[7] * c[8] - 2.0))
        + s[5] * (s[7] * (2.0 - 0.5 * c[6] * s[8]) + 0.5 * c[7] * c[8]);
    [dix, diy, diz]
}

// ---------------------------------------------------------------------------------------
// 7.3 Link centres of mass in the pelvis frame
// ---------------------------------------------------------------------------------------

/// eq 90: r_P = 0.
fn eq90_pelvis() -> V3 {
    [0.0, 0.0, 0.0]
}

/// eq 91: r_Md.
fn eq91_thigh_right(t: &Trig) -> V3 {
    let (s, c) = (&t.s, &t.c);
    [1.0 - s[2], s[1] * c[2], -c[1] * c[2]]
}

/// eq 92: r_Mi.
fn eq92_thigh_left(t: &Trig) -> V3 {
    let (s, c) = (&t.s, &t.c);
    [-s[6] - 1.0, s[5] * c[6], -c[5] * c[6]]
}

/// eq 93: r_Ld.
fn eq93_shank_right(t: &Trig) -> V3 {
    let (s, c) = (&t.s, &t.c);
    [1.0 - s[2] * (c[3] + 2.0), s[1] * c[2] * (c[3] + 2.0) + c[1] * s[3], s[1] * s[3] - c[1] * c[2] * (c[3] + 2.0)]
}

/// eq 94: r_Li.
fn eq94_shank_left(t: &Trig) -> V3 {
    let (s, c) = (&t.s, &t.c);
    [s[6] * (-(c[7] + 2.0)) - 1.0, s[5] * c[6] * (c[7] + 2.0) + c[5] * s[7], s[5] * s[7] - c[5] * c[6] * (c[7] + 2.0)]
}

/// eq 96: Fdx.
fn eq96_fdx(t: &Trig) -> f64 {
    let (s, c) = (&t.s, &t.c);
    s[2] * (c[3] * (0.25 * c[2] * s[4] - 2.0) - 0.25 * c[2] * s[4] + 0.25 * s[3] * c[4] - 2.0) + 1.0
}

/// eq 97: Fdy.
fn eq97_fdy(t: &Trig) -> f64 {
    let (s, c, c2x) = (&t.s, &t.c, &t.c2x);
    c[1] * (s[3] * (2.0 - 0.25 * c[2] * s[4]) + 0.25 * c[3] * c[4])
        + s[1]
            * (c[2] * (c[3] * (2.0 - 0.25 * c[2] * s[4]) - 0.25 * s[3] * c[4] + 2.0) + (0.125 * c2x[2] - 0.125) * s[4])
}

/// eq 98 corrected: Fdz without the stray `− 2.` (the foot counterpart of eq 85).
fn eq98_fdz(t: &Trig) -> f64 {
    let (s, c, c2x) = (&t.s, &t.c, &t.c2x);
    c[1] * (s[4] * (0.125 - 0.125 * c2x[2]) + c[2] * (c[3] * (0.25 * c[2] * s[4] - 2.) + 0.25 * s[3] * c[4] - 2.))
        + s[1] * (s[3] * (2.0 - 0.25 * c[2] * s[4]) + 0.25 * c[3] * c[4])
}

/// eq 98 as printed: `… + sin(θ1)(sin(θ3)(2 − 0.25cos(θ2)sin(θ4)) + 0.25cos(θ3)cos(θ4) − 2.)`.
fn eq98_fdz_as_printed(t: &Trig) -> f64 {
    let (s, c, c2x) = (&t.s, &t.c, &t.c2x);
    c[1] * (s[4] * (0.125 - 0.125 * c2x[2]) + c[2] * (c[3] * (0.25 * c[2] * s[4] - 2.) + 0.25 * s[3] * c[4] - 2.))
        + s[1] * (s[3] * (2.0 - 0.25 * c[2] * s[4]) + 0.25 * c[3] * c[4] - 2.)
}

/// eqs 95–98: r_Fd = (Fdx, Fdy, Fdz), eq 98 corrected.
fn eq95_98_foot_right(t: &Trig) -> V3 {
    [eq96_fdx(t), eq97_fdy(t), eq98_fdz(t)]
}

/// eqs 95–98 with eq 98 as printed.
fn eq95_98_foot_right_as_printed(t: &Trig) -> V3 {
    [eq96_fdx(t), eq97_fdy(t), eq98_fdz_as_printed(t)]
}

/// eq 100: Fix.
fn eq100_fix(t: &Trig) -> f64 {
    let (s, c) = (&t.s, &t.c);
    s[6] * (c[7] * (0.25 * c[6] * s[8] - 2.0) - 0.25 * c[6] * s[8] + 0.25 * s[7] * c[8] - 2.0) - 1.0
}

/// eq 101 with a coefficient for the constant the thesis misprints.
fn eq101_fiy_with(t: &Trig, constant: f64) -> f64 {
    let (s, c, c2x) = (&t.s, &t.c, &t.c2x);
    c[5] * (s[7] * (2.0 - 0.25 * c[6] * s[8]) + 0.25 * c[7] * c[8])
        + s[5]
            * (c[6] * (c[7] * (2.0 - 0.25 * c[6] * s[8]) - 0.25 * s[7] * c[8] + 2.0)
                + (0.125 * c2x[6] - constant) * s[8])
}

/// eq 101 corrected: `(0.125cos(2θ6) − 0.125)sin(θ8)`, as in eq 97.
fn eq101_fiy(t: &Trig) -> f64 {
    eq101_fiy_with(t, 0.125)
}

/// eq 101 as printed: `(0.125cos(2θ6) − 0.12)sin(θ8)`.
fn eq101_fiy_as_printed(t: &Trig) -> f64 {
    eq101_fiy_with(t, 0.12)
}

/// eq 102: Fiz.
fn eq102_fiz(t: &Trig) -> f64 {
    let (s, c, c2x) = (&t.s, &t.c, &t.c2x);
    c[5] * (s[8] * (0.125 - 0.125 * c2x[6]) + c[6] * (c[7] * (0.25 * c[6] * s[8] - 2.) + 0.25 * s[7] * c[8] - 2.))
        + s[5] * (s[7] * (2.0 - 0.25 * c[6] * s[8]) + 0.25 * c[7] * c[8])
}

/// eqs 99–102: r_Fi = (Fix, Fiy, Fiz), eq 101 corrected.
fn eq99_102_foot_left(t: &Trig) -> V3 {
    [eq100_fix(t), eq101_fiy(t), eq102_fiz(t)]
}

/// eqs 99–102 with eq 101 as printed.
fn eq99_102_foot_left_as_printed(t: &Trig) -> V3 {
    [eq100_fix(t), eq101_fiy_as_printed(t), eq102_fiz(t)]
}

// ---------------------------------------------------------------------------------------
// Everything at once, named like the gold file
// ---------------------------------------------------------------------------------------

/// (side, gold key, value) of every closed form, the corrected eqs 98 and 101 included.
fn closed_forms(q: &[f64; 8]) -> Vec<(Side, &'static str, V3)> {
    let t = Trig::new(q);
    vec![
        (Side::Right, "hip", eq76_hip_right()),
        (Side::Left, "hip", eq77_hip_left()),
        (Side::Right, "knee", eq78_knee_right(&t)),
        (Side::Left, "knee", eq79_knee_left(&t)),
        (Side::Right, "ankle", eq80_ankle_right(&t)),
        (Side::Left, "ankle", eq81_ankle_left(&t)),
        (Side::Right, "toe", eq82_85_toe_right(&t)),
        (Side::Left, "toe", eq86_89_toe_left(&t)),
        (Side::Right, "thigh", eq91_thigh_right(&t)),
        (Side::Left, "thigh", eq92_thigh_left(&t)),
        (Side::Right, "shank", eq93_shank_right(&t)),
        (Side::Left, "shank", eq94_shank_left(&t)),
        (Side::Right, "foot", eq95_98_foot_right(&t)),
        (Side::Left, "foot", eq99_102_foot_left(&t)),
    ]
}

/// The library's value for a gold key.
fn library_value(kin: &Kinematics, side: Side, key: &str) -> V3 {
    let v = match key {
        "hip" => kin.points[side][LegPoint::Hip],
        "knee" => kin.points[side][LegPoint::Knee],
        "ankle" => kin.points[side][LegPoint::Ankle],
        "toe" => kin.points[side][LegPoint::Toe],
        "thigh" => kin.link_com[Link::of_leg(side, 0)],
        "shank" => kin.link_com[Link::of_leg(side, 1)],
        "foot" => kin.link_com[Link::of_leg(side, 2)],
        other => panic!("unknown key {other}"),
    };
    [v.x, v.y, v.z]
}

fn max_abs_diff(a: &V3, b: &V3) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

fn thesis_kinematics(q: &[f64; 8]) -> Kinematics {
    let model = Model::thesis().with_convention(Convention::Thesis);
    let mut kin = Kinematics::new();
    chain::forward_kinematics(&model, &mut kin, &JointVector(*q));
    kin
}

/// SplitMix64: a fixed, dependency-free sequence of test angles.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn angles(&mut self, bound: f64) -> [f64; 8] {
        std::array::from_fn(|_| self.uniform(-bound, bound))
    }
}

const RANDOM_CASES: usize = 500;

/// 500 angle vectors uniform in ±1.2 rad, always the same.
fn random_angles() -> Vec<[f64; 8]> {
    let mut rng = SplitMix64(0x5EED_B1BE_D000_0001);
    (0..RANDOM_CASES).map(|_| rng.angles(1.2)).collect()
}

// ---------------------------------------------------------------------------------------
// Gold reference values
// ---------------------------------------------------------------------------------------

fn gold() -> Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/gold/reference.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("the gold reference file {} is required: {e}", path.display()));
    serde_json::from_str(&text).expect("gold/reference.json is valid JSON")
}

fn as_f64s(v: &Value) -> Vec<f64> {
    v.as_array().expect("an array").iter().map(|x| x.as_f64().expect("a number")).collect()
}

fn as_v3(v: &Value) -> V3 {
    let a = as_f64s(v);
    assert_eq!(a.len(), 3);
    [a[0], a[1], a[2]]
}

fn as_q(v: &Value) -> [f64; 8] {
    as_f64s(v).try_into().expect("8 joint angles")
}

/// Whether a gold case uses the thesis's example robot, the only one the printed
/// closed forms describe.
fn is_thesis_robot(params: &Value) -> bool {
    let expected = [("P", 1.0), ("M", 2.0), ("L", 2.0), ("F", 0.5), ("m", 1.0), ("l", 1.0), ("f", 0.25)];
    expected.iter().all(|(k, v)| params[*k].as_f64() == Some(*v))
}

fn side_key(side: Side) -> &'static str {
    match side {
        Side::Right => "right",
        Side::Left => "left",
    }
}

// ---------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------

/// (a) Every gold case of the thesis robot: the closed forms equal the gold `thesis`
/// joint points and link CoMs to 1e-12.
#[test]
fn closed_forms_match_gold_thesis_values() {
    let gold = gold();
    let cases = gold["kinematics"].as_array().expect("kinematics cases");
    let mut checked = 0;
    for (n, case) in cases.iter().enumerate() {
        if !is_thesis_robot(&case["params"]) {
            continue;
        }
        let q = as_q(&case["q"]);
        for (side, key, value) in closed_forms(&q) {
            let expected = as_v3(&case["thesis"][side_key(side)][key]);
            let d = max_abs_diff(&value, &expected);
            assert!(
                d <= 1e-12,
                "case {n}, q = {q:?}: {} {key}: closed form {value:?}, gold {expected:?} (|Δ| = {d:e})",
                side_key(side)
            );
        }
        assert_eq!(eq90_pelvis(), [0.0; 3]);
        checked += 1;
    }
    assert!(checked >= 5, "expected several gold cases of the thesis robot, found {checked}");
}

/// The whole-body CoM (eq 28 over eqs 90–102; eq 103 is not printed) from the closed
/// forms, with the appendix masses (pelvis, thighs, shanks m0 = 1, feet m0/2), equals
/// the gold `thesis` CoM.
#[test]
fn closed_form_com_matches_gold() {
    let gold = gold();
    for case in gold["kinematics"].as_array().unwrap() {
        if !is_thesis_robot(&case["params"]) {
            continue;
        }
        let q = as_q(&case["q"]);
        let mass = &case["params"]["mass"];
        let m = |k: &str| mass[k].as_f64().unwrap();
        let mut weighted = [0.0; 3];
        let mut total = m("pelvis");
        for (_, key, value) in closed_forms(&q) {
            let w = match key {
                "thigh" | "shank" | "foot" => m(key),
                _ => continue,
            };
            total += w;
            for i in 0..3 {
                weighted[i] += w * value[i];
            }
        }
        let com = weighted.map(|x| x / total);
        let expected = as_v3(&case["thesis"]["com"]);
        assert!(max_abs_diff(&com, &expected) <= 1e-12, "q = {q:?}: {com:?} vs gold {expected:?}");
    }
}

/// (b) At 500 random angle vectors in ±1.2 rad, the closed forms equal the library's
/// `thesis`-convention forward kinematics to 1e-12.
#[test]
fn closed_forms_match_library_thesis_convention() {
    let model = Model::thesis().with_convention(Convention::Thesis);
    let mut kin = Kinematics::new();
    let mut worst = 0.0f64;
    for q in random_angles() {
        chain::forward_kinematics(&model, &mut kin, &JointVector(q));
        for (side, key, value) in closed_forms(&q) {
            let lib = library_value(&kin, side, key);
            let d = max_abs_diff(&value, &lib);
            worst = worst.max(d);
            assert!(
                d <= 1e-12,
                "q = {q:?}: {} {key}: closed form {value:?}, library {lib:?} (|Δ| = {d:e})",
                side_key(side)
            );
        }
        assert!(kin.link_com[Link::Pelvis].norm() == 0.0, "eq 90: the pelvis CoM is the origin");
    }
    eprintln!("closed forms vs library (thesis convention), {RANDOM_CASES} cases: max |Δ| = {worst:e}");
}

/// The closed forms describe the `thesis` convention, not the `chained` one: with hip
/// roll and knee both bent, the ankle axis and so the toe and foot CoM differ.
#[test]
fn closed_forms_are_not_the_chained_convention() {
    let model = Model::thesis().with_convention(Convention::Chained);
    let mut kin = Kinematics::new();
    let mut worst = 0.0f64;
    for q in random_angles() {
        chain::forward_kinematics(&model, &mut kin, &JointVector(q));
        for (side, key, value) in closed_forms(&q) {
            let d = max_abs_diff(&value, &library_value(&kin, side, key));
            match key {
                // Hip and knee axes agree in both conventions: everything above the ankle too.
                "hip" | "knee" | "ankle" | "thigh" | "shank" => assert!(d <= 1e-12, "{key}: {d:e}"),
                _ => worst = worst.max(d),
            }
        }
    }
    assert!(worst > 1e-3, "toe/foot should differ between conventions, max |Δ| = {worst:e}");
}

/// (c) eq 98 and eq 101 as printed differ from the appendix algorithm (the library's
/// `thesis` convention and the gold values), by exactly −2 sin θ1 and +0.005 sin θ5 sin θ8.
#[test]
fn printed_eq98_and_eq101_differ_from_the_algorithm() {
    let mut worst98 = 0.0f64;
    let mut worst101 = 0.0f64;
    for q in random_angles() {
        let t = Trig::new(&q);
        let kin = thesis_kinematics(&q);
        let right = library_value(&kin, Side::Right, "foot");
        let left = library_value(&kin, Side::Left, "foot");
        let printed_right = eq95_98_foot_right_as_printed(&t);
        let printed_left = eq99_102_foot_left_as_printed(&t);
        // Only the misprinted component differs.
        assert!((printed_right[0] - right[0]).abs() <= 1e-12 && (printed_right[1] - right[1]).abs() <= 1e-12);
        assert!((printed_left[0] - left[0]).abs() <= 1e-12 && (printed_left[2] - left[2]).abs() <= 1e-12);
        let d98 = printed_right[2] - right[2];
        let d101 = printed_left[1] - left[1];
        assert!(
            (d98 - (-2.0 * t.s[1])).abs() <= 1e-12,
            "eq 98: printed − algorithm = {d98}, expected −2 sin θ1 = {}",
            -2.0 * t.s[1]
        );
        assert!(
            (d101 - 0.005 * t.s[5] * t.s[8]).abs() <= 1e-12,
            "eq 101: printed − algorithm = {d101}, expected 0.005 sin θ5 sin θ8 = {}",
            0.005 * t.s[5] * t.s[8]
        );
        worst98 = worst98.max(d98.abs());
        worst101 = worst101.max(d101.abs());
    }
    eprintln!("eq 98 as printed: max |Δ| = {worst98:e}; eq 101 as printed: max |Δ| = {worst101:e}");
    assert!(worst98 > 1e-6, "eq 98 as printed should differ from the algorithm");
    assert!(worst101 > 1e-6, "eq 101 as printed should differ from the algorithm");

    // And against the gold values: at the gold case with every joint bent, both misprints show.
    let gold = gold();
    let mut seen98 = false;
    let mut seen101 = false;
    for case in gold["kinematics"].as_array().unwrap() {
        if !is_thesis_robot(&case["params"]) {
            continue;
        }
        let q = as_q(&case["q"]);
        let t = Trig::new(&q);
        let right = as_v3(&case["thesis"]["right"]["foot"]);
        let left = as_v3(&case["thesis"]["left"]["foot"]);
        seen98 |= (eq98_fdz_as_printed(&t) - right[2]).abs() > 1e-6;
        seen101 |= (eq101_fiy_as_printed(&t) - left[1]).abs() > 1e-6;
    }
    assert!(seen98 && seen101, "the gold cases should expose both misprints (eq 98: {seen98}, eq 101: {seen101})");
}

/// The misprints' effects carry the factors sin θ1 (eq 98) and sin θ5 sin θ8 (eq 101):
/// with θ1 = θ5 = θ8 = 0 and every other joint bent, the printed forms are right.
#[test]
fn misprints_vanish_where_their_factor_does() {
    let mut q = [0.0; 8];
    q[1] = 0.7;
    q[2] = -0.4;
    q[3] = 0.9;
    q[5] = 0.3;
    q[6] = 0.5;
    let t = Trig::new(&q);
    assert!((eq98_fdz_as_printed(&t) - eq98_fdz(&t)).abs() < 1e-15);
    assert!((eq101_fiy_as_printed(&t) - eq101_fiy(&t)).abs() < 1e-15);
}
