//! A recorded run as one SVG picture: panels of series (lines or dots), each with axes,
//! ticks and a legend. Every series is one `<polyline>` (or `<g>` of dots) with
//! `id="series-<id>"` and `data-label`, so that the picture can be checked by a program too.

use std::fmt::Write;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    Line,
    Dots,
    /// A closed outline (e.g. a support polygon), drawn without fill.
    Polygon,
}

#[derive(Clone, Debug)]
pub struct Series {
    /// Lowercase, dashes: the element's id is `series-<id>`.
    pub id: String,
    pub label: String,
    pub colour: &'static str,
    pub style: Style,
    /// (x, y) in data units; non-finite points are left out.
    pub points: Vec<(f64, f64)>,
    /// The axes leave out its far outliers (per axis), which are clipped: a noisy series (the model's ZMP from differenced accelerations) does not squash the
    /// others into a line.
    pub robust: bool,
}

#[derive(Clone, Debug)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// One data unit is as long on both axes (a ground plane).
    pub equal_aspect: bool,
    pub series: Vec<Series>,
}

/// At most this many points per series are drawn (evenly picked, first and last kept):
/// a 1 kHz run of ten minutes would otherwise make a picture of 600 000 points.
const MAX_POINTS: usize = 4000;

const WIDTH: f64 = 960.0;
const PANEL_HEIGHT: f64 = 420.0;
const MARGIN_LEFT: f64 = 80.0;
const MARGIN_RIGHT: f64 = 190.0;
const MARGIN_TOP: f64 = 40.0;
const MARGIN_BOTTOM: f64 = 55.0;
/// The title's room above the first panel.
const HEAD: f64 = 60.0;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// 1, 2 or 5 times a power of ten, about `span / 6`.
fn tick_step(span: f64) -> f64 {
    let raw = span / 6.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * p).find(|s| *s >= raw).unwrap_or(10.0 * p)
}

fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let mut r: Option<(f64, f64)> = None;
    for v in values.filter(|v| v.is_finite()) {
        r = Some(match r {
            None => (v, v),
            Some((a, b)) => (a.min(v), b.max(v)),
        });
    }
    // a flat series still gets an axis
    r.map(|(a, b)| if b - a < 1e-9 { (a - 0.5e-3 - a.abs() * 0.05, b + 0.5e-3 + b.abs() * 0.05) } else { (a, b) })
}

/// `values` without the far outliers (beyond Tukey's far-out fences, three interquartile
/// ranges outside the quartiles).
fn central(mut values: Vec<f64>) -> Vec<f64> {
    values.retain(|v| v.is_finite());
    if values.len() < 4 {
        return values;
    }
    values.sort_by(f64::total_cmp);
    let quartile = |f: f64| values[((values.len() - 1) as f64 * f).round() as usize];
    let (q1, q3) = (quartile(0.25), quartile(0.75));
    let (lo, hi) = (q1 - 3.0 * (q3 - q1), q3 + 3.0 * (q3 - q1));
    values.into_iter().filter(|v| (lo..=hi).contains(v)).collect()
}

/// The values the axes must cover on one axis (`x`: the first coordinate).
fn axis_values(series: &[Series], x: bool) -> Vec<f64> {
    let mut out = Vec::new();
    for s in series {
        let v: Vec<f64> = s.points.iter().map(|q| if x { q.0 } else { q.1 }).collect();
        out.extend(if s.robust { central(v) } else { v });
    }
    out
}

fn decimate(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let finite: Vec<(f64, f64)> = points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
    if finite.len() <= MAX_POINTS {
        return finite;
    }
    let step = (finite.len() - 1) as f64 / (MAX_POINTS - 1) as f64;
    (0..MAX_POINTS).map(|k| finite[((k as f64 * step).round() as usize).min(finite.len() - 1)]).collect()
}

fn label_number(v: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    format!("{:.*}", decimals, if v.abs() < step * 1e-6 { 0.0 } else { v })
}

fn panel_svg(out: &mut String, p: &Panel, top: f64, index: usize) {
    let (x0, x1) = (MARGIN_LEFT, WIDTH - MARGIN_RIGHT);
    let (y0, y1) = (top + MARGIN_TOP, top + PANEL_HEIGHT - MARGIN_BOTTOM);
    let (xs, ys) = (axis_values(&p.series, true), axis_values(&p.series, false));
    let (Some(mut xr), Some(mut yr)) = (range(xs.into_iter()), range(ys.into_iter())) else {
        let _ = write!(
            out,
            r#"<text x="{:.1}" y="{:.1}" font-size="14" text-anchor="middle">{}: no data</text>"#,
            (x0 + x1) / 2.0,
            (y0 + y1) / 2.0,
            escape(&p.title)
        );
        return;
    };
    // 4 % of room around the data
    let pad = |r: (f64, f64)| {
        let d = (r.1 - r.0) * 0.04;
        (r.0 - d, r.1 + d)
    };
    xr = pad(xr);
    yr = pad(yr);
    if p.equal_aspect {
        // metres per pixel: the larger of the two, the other range widened about its centre
        let s = ((xr.1 - xr.0) / (x1 - x0)).max((yr.1 - yr.0) / (y1 - y0));
        let (cx, cy) = ((xr.0 + xr.1) / 2.0, (yr.0 + yr.1) / 2.0);
        xr = (cx - s * (x1 - x0) / 2.0, cx + s * (x1 - x0) / 2.0);
        yr = (cy - s * (y1 - y0) / 2.0, cy + s * (y1 - y0) / 2.0);
    }
    let px = |x: f64| x0 + (x - xr.0) / (xr.1 - xr.0) * (x1 - x0);
    let py = |y: f64| y1 - (y - yr.0) / (yr.1 - yr.0) * (y1 - y0);
    let _ = write!(out, r#"<g class="panel" data-title="{}">"#, escape(&p.title));
    let _ = write!(
        out,
        r#"<text x="{:.1}" y="{:.1}" font-size="16" font-weight="bold" text-anchor="middle">{}</text>"#,
        (x0 + x1) / 2.0,
        top + 24.0,
        escape(&p.title)
    );
    let _ = write!(out, r##"<rect x="{x0:.1}" y="{y0:.1}" width="{:.1}" height="{:.1}" fill="#ffffff" stroke="#444444"/>"##, x1 - x0, y1 - y0);
    // grid and ticks
    for (axis, r) in [("x", xr), ("y", yr)] {
        let step = tick_step(r.1 - r.0);
        let mut v = (r.0 / step).ceil() * step;
        while v <= r.1 {
            if axis == "x" {
                let x = px(v);
                let _ = write!(out, r##"<line x1="{x:.1}" y1="{y0:.1}" x2="{x:.1}" y2="{y1:.1}" stroke="#e4e4e4"/>"##);
                let _ = write!(out, r#"<text x="{x:.1}" y="{:.1}" font-size="12" text-anchor="middle">{}</text>"#, y1 + 16.0, label_number(v, step));
            } else {
                let y = py(v);
                let _ = write!(out, r##"<line x1="{x0:.1}" y1="{y:.1}" x2="{x1:.1}" y2="{y:.1}" stroke="#e4e4e4"/>"##);
                let _ = write!(out, r#"<text x="{:.1}" y="{:.1}" font-size="12" text-anchor="end">{}</text>"#, x0 - 6.0, y + 4.0, label_number(v, step));
            }
            v += step;
        }
    }
    let _ = write!(
        out,
        r#"<text x="{:.1}" y="{:.1}" font-size="13" text-anchor="middle">{}</text>"#,
        (x0 + x1) / 2.0,
        y1 + 38.0,
        escape(&p.x_label)
    );
    let (lx, ly) = (x0 - 58.0, (y0 + y1) / 2.0);
    let _ = write!(
        out,
        r#"<text x="{lx:.1}" y="{ly:.1}" font-size="13" text-anchor="middle" transform="rotate(-90 {lx:.1} {ly:.1})">{}</text>"#,
        escape(&p.y_label)
    );
    let _ = write!(
        out,
        r#"<clipPath id="clip-{index}"><rect x="{x0:.1}" y="{y0:.1}" width="{:.1}" height="{:.1}"/></clipPath>"#,
        x1 - x0,
        y1 - y0
    );
    for (k, s) in p.series.iter().enumerate() {
        let pts = decimate(&s.points);
        let _ = write!(out, r#"<g clip-path="url(#clip-{index})">"#);
        let coords: Vec<String> = pts.iter().map(|&(x, y)| format!("{:.2},{:.2}", px(x), py(y))).collect();
        let (id, label) = (escape(&s.id), escape(&s.label));
        match s.style {
            Style::Line => {
                let _ = write!(
                    out,
                    r#"<polyline id="series-{id}" class="series" data-label="{label}" fill="none" stroke="{}" stroke-width="1.6" points="{}"/>"#,
                    s.colour,
                    coords.join(" ")
                );
            }
            Style::Polygon => {
                let _ = write!(
                    out,
                    r#"<polygon id="series-{id}" class="series" data-label="{label}" fill="none" stroke="{}" stroke-width="1.2" points="{}"/>"#,
                    s.colour,
                    coords.join(" ")
                );
            }
            Style::Dots => {
                let _ = write!(out, r#"<g id="series-{id}" class="series" data-label="{label}" fill="{}">"#, s.colour);
                for &(x, y) in &pts {
                    let _ = write!(out, r#"<circle cx="{:.2}" cy="{:.2}" r="2.2"/>"#, px(x), py(y));
                }
                out.push_str("</g>");
            }
        }
        out.push_str("</g>");
        // legend
        let (gx, gy) = (x1 + 16.0, y0 + 14.0 + 20.0 * k as f64);
        let _ = match s.style {
            Style::Dots => write!(out, r#"<circle cx="{:.1}" cy="{gy:.1}" r="3.5" fill="{}"/>"#, gx + 10.0, s.colour),
            _ => write!(out, r#"<line x1="{gx:.1}" y1="{gy:.1}" x2="{:.1}" y2="{gy:.1}" stroke="{}" stroke-width="3"/>"#, gx + 20.0, s.colour),
        };
        let _ = write!(out, r#"<text x="{:.1}" y="{:.1}" font-size="13">{label}</text>"#, gx + 28.0, gy + 4.0);
    }
    out.push_str("</g>");
}

/// The picture: a title and a smaller line under it, then the panels one below the other.
pub fn svg(title: &str, subtitle: &str, panels: &[Panel]) -> String {
    let height = HEAD + PANEL_HEIGHT * panels.len() as f64;
    let mut out = String::new();
    let _ = write!(
        out,
        r##"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{height}" viewBox="0 0 {WIDTH} {height}" font-family="sans-serif">
<rect width="100%" height="100%" fill="#fafafa"/>
<text x="{:.1}" y="26" font-size="18" text-anchor="middle">{}</text>
<text x="{:.1}" y="48" font-size="13" text-anchor="middle" fill="#444444">{}</text>
"##,
        WIDTH / 2.0,
        escape(title),
        WIDTH / 2.0,
        escape(subtitle)
    );
    for (k, p) in panels.iter().enumerate() {
        panel_svg(&mut out, p, HEAD + PANEL_HEIGHT * k as f64, k);
        out.push('\n');
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_are_named_and_scaled_into_the_panel() {
        let p = Panel {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            equal_aspect: false,
            series: vec![Series {
                id: "a".into(),
                label: "A <1>".into(),
                colour: "red",
                style: Style::Line,
                points: vec![(0.0, 0.0), (1.0, f64::NAN), (2.0, 1.0)],
                robust: false,
            }],
        };
        let s = svg("run", "of a test", &[p]);
        assert!(s.contains(r#"id="series-a""#) && s.contains("A &lt;1&gt;"));
        let pts = s.split(r#"points=""#).nth(1).unwrap().split('"').next().unwrap();
        let xy: Vec<(f64, f64)> = pts
            .split(' ')
            .map(|p| {
                let (a, b) = p.split_once(',').unwrap();
                (a.parse().unwrap(), b.parse().unwrap())
            })
            .collect();
        // the NaN point is left out; the others inside the frame, y up
        assert_eq!(xy.len(), 2);
        for &(x, y) in &xy {
            assert!(x > MARGIN_LEFT && x < WIDTH - MARGIN_RIGHT && y > HEAD + MARGIN_TOP && y < HEAD + PANEL_HEIGHT);
        }
        assert!(xy[1].0 > xy[0].0 && xy[1].1 < xy[0].1);
    }

    #[test]
    fn a_robust_series_leaves_its_outliers_out_of_the_axes() {
        let mut v: Vec<f64> = (0..40).map(|k| (k as f64 * 0.3).sin()).collect();
        v.extend([30.0, -25.0, f64::NAN]);
        let kept = central(v.clone());
        assert_eq!(kept.len(), 40);
        assert!(kept.iter().all(|x| x.abs() <= 1.0));
        let series = |robust| Series { id: "z".into(), label: "z".into(), colour: "red", style: Style::Dots, points: v.iter().map(|&y| (0.0, y)).collect(), robust };
        assert_eq!(axis_values(&[series(false)], false).len(), 43);
        assert_eq!(axis_values(&[series(true)], false).len(), 40);
        // every point is still drawn (the panel clips them)
        let s = svg("t", "", &[Panel { title: "p".into(), x_label: "x".into(), y_label: "y".into(), equal_aspect: false, series: vec![series(true)] }]);
        assert_eq!(s.matches("<circle cx").count(), 42 + 1);
        assert!(s.contains(r#"<g clip-path="url(#clip-0)">"#));
    }

    #[test]
    fn many_points_are_thinned_keeping_the_ends() {
        let pts: Vec<(f64, f64)> = (0..100_000).map(|k| (k as f64, (k as f64).sin())).collect();
        let d = decimate(&pts);
        assert_eq!(d.len(), MAX_POINTS);
        assert_eq!((d[0], d[d.len() - 1]), (pts[0], pts[pts.len() - 1]));
        assert_eq!(tick_step(10.0), 2.0);
        assert_eq!(tick_step(0.07), 0.02);
    }
}
