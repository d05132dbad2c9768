//! Figure of the cruiser's surface load: the normal load per unit length on the
//! body against the polar angle (0 = the heading, the notch mouth) and on the
//! notch walls against the position along them, one curve per labelled set
//! (e.g. per phase boundary). SVG through plotters, like [`crate::io::plots`].

use crate::analysis::stress::surface_load::{LoadBin, Part};
use plotters::prelude::*;
use std::path::Path;

const COLORS: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

/// Points of one curve.
type Curve = Vec<(f64, f64)>;

/// Body bins as `(angle centre, load)`; notch bins as `(position, load)`, one
/// curve per wall, the walls laid end to end (bottom, side +t, side -t) with a
/// gap of a quarter diameter.
fn curves(bins: &[LoadBin]) -> (Curve, Vec<Curve>) {
    let body = bins
        .iter()
        .filter(|b| b.part == Part::Body)
        .map(|b| (0.5 * (b.lo + b.hi), b.normal))
        .collect();
    let mut walls: Vec<Curve> = Vec::new();
    let (mut offset, mut len) = (0.0, 0.0);
    let mut cur = None;
    for b in bins.iter().filter(|b| b.part != Part::Body) {
        if cur != Some(b.part) {
            if cur.is_some() {
                offset += len + 0.25;
            }
            cur = Some(b.part);
            len = 0.0;
            walls.push(Vec::new());
        }
        len = f64::max(len, b.hi);
        if let Some(w) = walls.last_mut() {
            w.push((offset + 0.5 * (b.lo + b.hi), b.normal));
        }
    }
    (body, walls)
}

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if hi <= lo {
        hi = lo + 1.0;
    }
    (lo, hi + 0.05 * (hi - lo))
}

/// Write the figure of `sets` (label, bins) to `path` (SVG).
pub fn load_plot(
    sets: &[(String, Vec<LoadBin>)],
    title: &str,
    path: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (900, 720)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 18))?;
    let (top, bottom) = root.split_vertically(400);
    let all: Vec<_> = sets.iter().map(|(l, b)| (l, curves(b))).collect();
    let (lo, hi) = range(all.iter().flat_map(|(_, c)| c.0.iter().map(|p| p.1)));
    let mut chart = ChartBuilder::on(&top)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(-180.0..180.0, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("body: polar angle from the heading (degrees; +-180 = rear)")
        .y_desc("normal load per unit arc (eps/d_s^2)")
        .draw()?;
    for (k, (label, (body, _))) in all.iter().enumerate() {
        let col = COLORS[k % COLORS.len()];
        chart
            .draw_series(LineSeries::new(body.iter().copied(), col.stroke_width(2)))?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()?;
    let xmax = all
        .iter()
        .flat_map(|(_, c)| c.1.iter().flatten().map(|p| p.0))
        .fold(1.0f64, f64::max);
    let (lo, hi) = range(
        all.iter()
            .flat_map(|(_, c)| c.1.iter().flatten().map(|p| p.1)),
    );
    let mut chart = ChartBuilder::on(&bottom)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..xmax * 1.05, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("notch walls end to end: bottom, side +t, side -t (d_s)")
        .y_desc("normal load per unit length (eps/d_s^2)")
        .draw()?;
    for (k, (_, (_, walls))) in all.iter().enumerate() {
        let col = COLORS[k % COLORS.len()];
        for w in walls {
            chart.draw_series(LineSeries::new(w.iter().copied(), col.stroke_width(2)))?;
            chart.draw_series(w.iter().map(|&p| Circle::new(p, 3, col.filled())))?;
        }
    }
    root.present()?;
    Ok(())
}
