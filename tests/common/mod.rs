//! Shared by the integration tests: the gold reference file and model construction.
#![allow(dead_code)]

pub mod random_tree;

use biped_model::{Convention, Model, RobotDescription};
use serde_json::Value;

/// `tests/data/gold/reference.json` (provenance: `tests/data/gold/README.md`): values computed outside the
/// project (numpy, sympy, Pinocchio 4.1). Missing gold is a failure, never a skip.
pub fn gold() -> Value {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/gold/reference.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("gold file {}: {e}", path.display()));
    serde_json::from_str(&text).expect("gold reference is JSON")
}

pub fn vec_f64(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

/// The model of a gold case's parameters.
pub fn model_of(params: &Value, convention: Convention) -> Model {
    let mut d = RobotDescription::thesis();
    let g = &mut d.geometry;
    let p = |k: &str| params[k].as_f64().unwrap();
    g.pelvis_half_width = p("P");
    g.thigh_length = p("M");
    g.shank_length = p("L");
    g.foot_length = p("F");
    g.thigh_com = p("m");
    g.shank_com = p("l");
    g.foot_com = p("f");
    let m = &params["mass"];
    d.masses.pelvis = m["pelvis"].as_f64().unwrap();
    d.masses.thigh = m["thigh"].as_f64().unwrap();
    d.masses.shank = m["shank"].as_f64().unwrap();
    d.masses.foot = m["foot"].as_f64().unwrap();
    d.axis_convention = convention;
    Model::new(d).expect("gold parameters are valid")
}

pub fn assert_close(what: &str, got: &[f64], want: &[f64], abs: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= abs, "{what}[{i}]: got {g}, want {w} (|diff| {:e} > {abs:e})", (g - w).abs());
    }
}

/// Relative to the vector's scale (so that small entries of a large vector are judged
/// fairly), with a floor of 1.
pub fn assert_rel(what: &str, got: &[f64], want: &[f64], rel: f64) {
    let scale = want.iter().fold(1.0f64, |a, b| a.max(b.abs()));
    assert_close(what, got, want, rel * scale);
}

/// A small deterministic PRNG (SplitMix64) for random test states.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn joints(&mut self, amplitude: f64) -> biped_model::JointVector {
        let mut q = biped_model::JointVector::ZERO;
        for i in 0..8 {
            q[i] = self.uniform(-amplitude, amplitude);
        }
        q
    }
}
