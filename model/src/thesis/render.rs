//! Pictures without ROS: front and side views of a pose as SVG, like the thesis's
//! figures 18–21 — links coloured by segment, joints as dots, the CoM in red, the
//! pendulum pivot and leg line.

use crate::thesis::chain::Kinematics;
use crate::thesis::joints::{LegPoint, Side};
use crate::thesis::pendulum::RobotPendulum;
use crate::io::urdf_export::SEGMENT_COLOURS;
use nalgebra::Vector3;
use std::fmt::Write;

/// How a view maps model points to the picture: u = horizontal, model z is up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// Seen from in front (the robot faces the viewer): the robot's right on the left.
    Front,
    /// Seen from the robot's right: forward (+y) to the right.
    Side,
}

impl View {
    pub fn name(self) -> &'static str {
        match self {
            View::Front => "front",
            View::Side => "side",
        }
    }
    /// Horizontal picture coordinate of a model point (metres).
    pub fn horizontal(self, p: &Vector3<f64>) -> f64 {
        match self {
            View::Front => -p.x,
            View::Side => p.y,
        }
    }
}

const PANEL: f64 = 400.0;
const MARGIN: f64 = 30.0;

fn colour(seg: usize) -> String {
    let c = SEGMENT_COLOURS[seg].1;
    format!("rgb({:.0},{:.0},{:.0})", c[0] * 255.0, c[1] * 255.0, c[2] * 255.0)
}

/// The SVG text of both views of `kin`, with the pendulum when given.
pub fn svg(kin: &Kinematics, pendulum: Option<&RobotPendulum>, title: &str) -> String {
    // One scale for both views, from the extent of every drawn point.
    let mut pts: Vec<Vector3<f64>> = kin.points.iter().flatten().copied().collect();
    pts.push(kin.com);
    pts.push(Vector3::zeros());
    if let Some(p) = pendulum {
        pts.push(p.pivot);
    }
    let extent = |f: &dyn Fn(&Vector3<f64>) -> f64| {
        let (lo, hi) = pts.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| (lo.min(f(p)), hi.max(f(p))));
        (lo, hi)
    };
    let (z_lo, z_hi) = extent(&|p| p.z);
    let mut span = z_hi - z_lo;
    let mut centres = [0.0; 2];
    for (i, view) in [View::Front, View::Side].into_iter().enumerate() {
        let (lo, hi) = extent(&|p| view.horizontal(p));
        span = span.max(hi - lo);
        centres[i] = 0.5 * (lo + hi);
    }
    let scale = (PANEL - 2.0 * MARGIN) / span.max(1e-9);
    let z_centre = 0.5 * (z_lo + z_hi);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" font-family=\"sans-serif\">",
        2.0 * PANEL, PANEL + 30.0, 2.0 * PANEL, PANEL + 30.0
    );
    let _ = writeln!(out, "<title>{}</title>", escape(title));
    let _ = writeln!(out, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    for (i, view) in [View::Front, View::Side].into_iter().enumerate() {
        let ox = i as f64 * PANEL + PANEL / 2.0 - scale * centres[i];
        let oy = PANEL / 2.0 + 30.0 + scale * z_centre;
        let at = |p: &Vector3<f64>| (ox + scale * view.horizontal(p), oy - scale * p.z);
        let _ = writeln!(
            out,
            "<g id=\"{v}\" data-scale=\"{scale:.9}\" data-origin-x=\"{ox:.6}\" data-origin-y=\"{oy:.6}\">",
            v = view.name()
        );
        let _ = writeln!(out, "<text x=\"{:.1}\" y=\"22\" font-size=\"16\">{} view</text>", i as f64 * PANEL + 12.0, view.name());
        let mut line = |id: &str, a: &Vector3<f64>, b: &Vector3<f64>, stroke: &str, width: f64, dash: &str| {
            let ((x1, y1), (x2, y2)) = (at(a), at(b));
            let _ = writeln!(
                out,
                "<line id=\"{}-{id}\" x1=\"{x1:.4}\" y1=\"{y1:.4}\" x2=\"{x2:.4}\" y2=\"{y2:.4}\" stroke=\"{stroke}\" stroke-width=\"{width}\" stroke-linecap=\"round\"{dash}/>",
                view.name()
            );
        };
        let (r_hip, l_hip) = (kin.point(Side::Right, LegPoint::Hip), kin.point(Side::Left, LegPoint::Hip));
        line("pelvis", &r_hip, &l_hip, &colour(0), 6.0, "");
        for side in Side::THESIS_ORDER {
            let p = &kin.points[side];
            for (seg, name) in [(1, "thigh"), (2, "shank"), (3, "foot")] {
                line(&format!("{}_{name}", side.name()), &p[seg - 1], &p[seg], &colour(seg), 5.0, "");
            }
        }
        if let Some(pend) = pendulum {
            line("leg_line", &pend.pivot, &kin.com, "rgb(120,120,120)", 1.5, " stroke-dasharray=\"6 4\"");
        }
        for side in Side::THESIS_ORDER {
            for point in LegPoint::ALL {
                let (x, y) = at(&kin.point(side, point));
                let _ = writeln!(
                    out,
                    "<circle id=\"{}-{}_{}\" cx=\"{x:.4}\" cy=\"{y:.4}\" r=\"4\" fill=\"black\"/>",
                    view.name(), side.name(), point.name()
                );
            }
        }
        if let Some(pend) = pendulum {
            let (x, y) = at(&pend.pivot);
            let _ = writeln!(out, "<rect id=\"{}-pivot\" x=\"{:.4}\" y=\"{:.4}\" width=\"10\" height=\"10\" fill=\"none\" stroke=\"black\" stroke-width=\"2\" data-cx=\"{x:.4}\" data-cy=\"{y:.4}\"/>", view.name(), x - 5.0, y - 5.0);
        }
        let (x, y) = at(&kin.com);
        let _ = writeln!(out, "<circle id=\"{}-com\" cx=\"{x:.4}\" cy=\"{y:.4}\" r=\"7\" fill=\"red\"/>", view.name());
        let _ = writeln!(out, "</g>");
    }
    let _ = writeln!(out, "</svg>");
    out
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}
