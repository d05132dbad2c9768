//! SVG plots of campaign results (plotters, SVG backend only).

use crate::protocol::campaign::Aggregate;
use plotters::prelude::*;
use std::path::Path;

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

type PlotResult = Result<(), Box<dyn std::error::Error>>;

fn range_of(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v {
        if x.is_finite() {
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-9);
    (lo - pad, hi + pad)
}

/// Mean displacement (or mean `n` when `ejected`) against `N`, one curve per
/// delta, error bars one standard deviation over configurations.
pub fn ensemble_vs_n(
    agg: &Aggregate,
    deltas: &[f64],
    ejected: bool,
    title: &str,
    path: &Path,
) -> PlotResult {
    let val = |t: &crate::protocol::campaign::NStats| {
        if ejected {
            (t.mean_ejected, t.std_ejected)
        } else {
            (t.mean_displacement, t.std_displacement)
        }
    };
    let nmax = agg.stats.iter().map(|t| t.ejection).max().unwrap_or(1) as f64;
    let (ylo, yhi) = range_of(agg.stats.iter().flat_map(|t| {
        let (m, s) = val(t);
        [m - s, m + s]
    }));
    let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..nmax + 1.0, ylo.min(0.0)..yhi)?;
    chart
        .configure_mesh()
        .x_desc("ejection N")
        .y_desc(if ejected {
            "particles ejected n"
        } else {
            "displacement along e / d_s"
        })
        .draw()?;
    for (k, &d) in deltas.iter().enumerate() {
        let col = COLORS[k % COLORS.len()];
        let pts: Vec<(f64, f64, f64)> = agg
            .stats
            .iter()
            .filter(|t| t.delta == d)
            .map(|t| {
                let (m, s) = val(t);
                (t.ejection as f64, m, s)
            })
            .collect();
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|p| (p.0, p.1)),
                col.stroke_width(2),
            ))?
            .label(format!("delta = {d}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
        chart
            .draw_series(pts.iter().map(|p| {
                ErrorBar::new_vertical(p.0, p.1 - p.2, p.1, p.1 + p.2, col.filled(), 6)
            }))?;
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()?;
    root.present()?;
    Ok(())
}

/// One ejection's time series (a `series_NNN.csv`): total force, velocity and
/// displacement along the heading against time, three panels. `phases` shades
/// phase I and II when given (`[end_I, end_II]`).
pub fn ejection_series(
    series_csv: &Path,
    title: &str,
    phases: Option<[f64; 2]>,
    path: &Path,
) -> PlotResult {
    let mut rdr = csv::Reader::from_path(series_csv)?;
    let hdr = rdr.headers()?.clone();
    let col = |name: &str| {
        hdr.iter()
            .position(|h| h == name)
            .ok_or(format!("no column {name}"))
    };
    let (it, ifc, iv, ix) = (
        col("t")?,
        col("force_e")?,
        col("velocity_e")?,
        col("displacement_e")?,
    );
    let mut rows: Vec<[f64; 4]> = Vec::new();
    for r in rdr.records() {
        let r = r?;
        rows.push([
            r[it].parse()?,
            r[ifc].parse()?,
            r[iv].parse()?,
            r[ix].parse()?,
        ]);
    }
    let tmax = rows.last().map(|r| r[0]).unwrap_or(1.0).max(1e-9);
    let root = SVGBackend::new(path, (760, 760)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    let panels = root.split_evenly((3, 1));
    let names = [
        "total force along e",
        "velocity along e",
        "displacement along e / d_s",
    ];
    for (k, area) in panels.iter().enumerate() {
        let (lo, hi) = range_of(rows.iter().map(|r| r[k + 1]));
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..tmax, lo..hi)?;
        chart
            .configure_mesh()
            .y_desc(names[k])
            .x_desc("t since ejection")
            .draw()?;
        if let Some([p1, p2]) = phases {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(0.0, lo), (p1, hi)],
                RGBColor(255, 220, 180).mix(0.5).filled(),
            )))?;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(p1, lo), (p2, hi)],
                RGBColor(200, 230, 255).mix(0.5).filled(),
            )))?;
        }
        chart.draw_series(LineSeries::new(
            rows.iter().map(|r| (r[0], r[k + 1])),
            COLORS[k].stroke_width(1),
        ))?;
    }
    root.present()?;
    Ok(())
}
