//! The support polygon: the convex hull of the contact points on the floor (Andrew's
//! monotone chain), and a point's signed distance to its boundary (positive inside), the
//! balance margin of the capture point or the ZMP. Points are 2-D floor coordinates.
//! Fixed capacity, no allocation: two rectangular soles are 8 points.

use crate::error::Error;

/// Most points a support polygon is built from.
pub const SUPPORT_CAPACITY: usize = 16;

/// A convex polygon, counter-clockwise, without repeated or collinear vertices; one vertex
/// is a point foot, two a segment (two point feet, or soles seen edge-on).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupportPolygon {
    vertices: [[f64; 2]; SUPPORT_CAPACITY],
    len: usize,
}

impl Default for SupportPolygon {
    fn default() -> Self {
        SupportPolygon { vertices: [[0.0; 2]; SUPPORT_CAPACITY], len: 0 }
    }
}

impl SupportPolygon {
    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.vertices[..self.len]
    }
}

fn cross(o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// `polygon` := the convex hull of `points` (at least one, at most [`SUPPORT_CAPACITY`],
/// finite). Points closer than 1e-12 of the points' extent count as one, and vertices
/// on a straight edge are dropped.
///
/// ```
/// use biped_model::support_polygon::{convex_hull, signed_distance, SupportPolygon};
/// let mut hull = SupportPolygon::default();
/// // Two 0.2 x 0.1 soles side by side, 0.3 apart: a 0.2 x 0.4 rectangle.
/// let soles = [[0.1, 0.2], [-0.1, 0.2], [-0.1, 0.1], [0.1, 0.1], [0.1, -0.1], [-0.1, -0.1], [-0.1, -0.2], [0.1, -0.2]];
/// convex_hull(&soles, &mut hull).unwrap();
/// assert_eq!(hull.vertices().len(), 4);
/// assert!((signed_distance(&hull, [0.0, 0.0]) - 0.1).abs() < 1e-15);
/// assert!((signed_distance(&hull, [0.0, 0.5]) + 0.3).abs() < 1e-15);
/// ```
pub fn convex_hull(points: &[[f64; 2]], polygon: &mut SupportPolygon) -> Result<(), Error> {
    if points.is_empty() || points.len() > SUPPORT_CAPACITY {
        return Err(Error::Domain(format!(
            "support polygon: {} points; between 1 and {SUPPORT_CAPACITY} are supported",
            points.len()
        )));
    }
    if !points.iter().all(|p| p[0].is_finite() && p[1].is_finite()) {
        return Err(Error::Domain("support polygon: the points must be finite".into()));
    }
    let mut sorted = [[0.0; 2]; SUPPORT_CAPACITY];
    let n = points.len();
    sorted[..n].copy_from_slice(points);
    // Insertion sort by (x, y): at most 16 points, in place.
    for i in 1..n {
        let mut j = i;
        while j > 0 && (sorted[j][0], sorted[j][1]) < (sorted[j - 1][0], sorted[j - 1][1]) {
            sorted.swap(j, j - 1);
            j -= 1;
        }
    }
    let extent = sorted[..n].iter().fold(0.0_f64, |e, p| e.max((p[0] - sorted[0][0]).abs()).max((p[1] - sorted[0][1]).abs()));
    let tol = 1e-12 * extent.max(f64::MIN_POSITIVE);
    // The chain: lower hull left to right, then upper hull back; a turn that is not
    // strictly left (within tol times the edge length) pops the middle point.
    let mut hull = [[0.0; 2]; 2 * SUPPORT_CAPACITY];
    let mut k = 0;
    let left = |o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]| cross(o, a, b) > tol * extent.max(tol);
    for i in 0..n {
        while k >= 2 && !left(&hull[k - 2], &hull[k - 1], &sorted[i]) {
            k -= 1;
        }
        hull[k] = sorted[i];
        k += 1;
    }
    let lower = k + 1;
    for i in (0..n.saturating_sub(1)).rev() {
        while k >= lower && !left(&hull[k - 2], &hull[k - 1], &sorted[i]) {
            k -= 1;
        }
        hull[k] = sorted[i];
        k += 1;
    }
    // The last point is the first again (n > 1); a single point, or all points one.
    let mut len = if n > 1 { k - 1 } else { 1 };
    let near = |a: &[f64; 2], b: &[f64; 2]| (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol;
    if len == 2 && near(&hull[0], &hull[1]) {
        len = 1;
    }
    polygon.vertices[..len].copy_from_slice(&hull[..len]);
    polygon.len = len;
    Ok(())
}

/// Distance from `p` to the segment a–b.
fn segment_distance(p: &[f64; 2], a: &[f64; 2], b: &[f64; 2]) -> f64 {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let (px, py) = (p[0] - a[0], p[1] - a[1]);
    let l2 = ex * ex + ey * ey;
    let t = if l2 > 0.0 { ((px * ex + py * ey) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (px - t * ex).hypot(py - t * ey)
}

/// The signed distance from `p` to the polygon's boundary: positive inside (how far the
/// point may move before it leaves), negative outside (how far it is out). A point or a
/// segment has no inside: the distance to it, negated. An empty polygon: −∞.
pub fn signed_distance(polygon: &SupportPolygon, p: [f64; 2]) -> f64 {
    let v = polygon.vertices();
    match v.len() {
        0 => f64::NEG_INFINITY,
        1 => -(p[0] - v[0][0]).hypot(p[1] - v[0][1]),
        2 => -segment_distance(&p, &v[0], &v[1]),
        n => {
            let mut inside = true;
            let mut d = f64::INFINITY;
            for i in 0..n {
                let (a, b) = (&v[i], &v[(i + 1) % n]);
                inside &= cross(a, b, &p) >= 0.0;
                d = d.min(segment_distance(&p, a, b));
            }
            if inside {
                d
            } else {
                -d
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hull(points: &[[f64; 2]]) -> SupportPolygon {
        let mut h = SupportPolygon::default();
        convex_hull(points, &mut h).unwrap();
        h
    }

    #[test]
    fn hulls_by_hand() {
        // A triangle with interior and collinear points: only the corners, counter-clockwise.
        let h = hull(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [1.0, 0.0], [1.0, 0.5], [0.5, 0.5]]);
        assert_eq!(h.vertices(), [[0.0, 0.0], [2.0, 0.0], [1.0, 1.0]]);
        // A repeated point, a segment.
        assert_eq!(hull(&[[1.0, 2.0], [1.0, 2.0]]).vertices(), [[1.0, 2.0]]);
        assert_eq!(hull(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).vertices(), [[0.0, 0.0], [2.0, 2.0]]);
        // Two skewed rectangles: a hexagon (hand-drawn).
        let a = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]];
        let b = [[1.0, 2.0], [3.0, 2.0], [3.0, 3.0], [1.0, 3.0]];
        let all: Vec<[f64; 2]> = a.iter().chain(&b).copied().collect();
        assert_eq!(hull(&all).vertices(), [[0.0, 0.0], [2.0, 0.0], [3.0, 2.0], [3.0, 3.0], [1.0, 3.0], [0.0, 1.0]]);
        let mut h = SupportPolygon::default();
        assert!(convex_hull(&[], &mut h).is_err());
        assert!(convex_hull(&[[f64::NAN, 0.0]], &mut h).is_err());
        assert!(convex_hull(&[[0.0; 2]; SUPPORT_CAPACITY + 1], &mut h).is_err());
    }

    #[test]
    fn signed_distances_by_hand() {
        let square = hull(&[[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]);
        assert_eq!(signed_distance(&square, [0.5, 1.0]), 0.5);
        assert_eq!(signed_distance(&square, [3.0, 1.0]), -1.0);
        assert_eq!(signed_distance(&square, [5.0, 6.0]), -5.0); // to the corner (2, 2): 3-4-5
        assert_eq!(signed_distance(&square, [2.0, 1.0]), 0.0);
        let point = hull(&[[1.0, 1.0]]);
        assert_eq!(signed_distance(&point, [4.0, 5.0]), -5.0);
        let segment = hull(&[[0.0, 0.0], [4.0, 0.0]]);
        assert_eq!(signed_distance(&segment, [2.0, 3.0]), -3.0);
        assert_eq!(signed_distance(&segment, [7.0, 4.0]), -5.0);
        assert_eq!(signed_distance(&SupportPolygon::default(), [0.0, 0.0]), f64::NEG_INFINITY);
    }
}
