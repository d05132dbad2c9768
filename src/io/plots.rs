//! SVG plots of campaign results (plotters, SVG backend only).

use crate::analysis::budget::BudgetStats;
use crate::analysis::ensemble::NStats;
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

/// Figure (b): mean displacement against `N` (top) and mean `n` against `N`
/// (bottom), one curve per delta, error bars one standard deviation over
/// configurations. The deltas are offset a little along `N` so that their error
/// bars do not hide each other.
pub fn ensemble_vs_n(stats: &[NStats], deltas: &[f64], title: &str, path: &Path) -> PlotResult {
    let root = SVGBackend::new(path, (720, 760)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    let (top, bottom) = root.split_vertically(440);
    ensemble_panel(stats, deltas, false, &top)?;
    ensemble_panel(stats, deltas, true, &bottom)?;
    root.present()?;
    Ok(())
}

fn ensemble_panel<DB: DrawingBackend>(
    stats: &[NStats],
    deltas: &[f64],
    ejected: bool,
    area: &DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let val = |t: &NStats| {
        if ejected {
            (t.mean_ejected, t.std_ejected)
        } else {
            (t.mean_displacement, t.std_displacement)
        }
    };
    let nmax = stats.iter().map(|t| t.ejection).max().unwrap_or(1) as f64;
    let (ylo, yhi) = range_of(stats.iter().flat_map(|t| {
        let (m, s) = val(t);
        [m - s, m + s]
    }));
    let mut chart = ChartBuilder::on(area)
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
    let spread = 0.12 * (deltas.len().saturating_sub(1)) as f64;
    for (k, &d) in deltas.iter().enumerate() {
        let col = COLORS[k % COLORS.len()];
        let dx = if deltas.len() > 1 {
            -spread + 2.0 * spread * k as f64 / (deltas.len() - 1) as f64
        } else {
            0.0
        };
        let pts: Vec<(f64, f64, f64)> = stats
            .iter()
            .filter(|t| t.delta == d)
            .map(|t| {
                let (m, s) = val(t);
                (t.ejection as f64 + dx, m, s)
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
    if !ejected {
        // One legend for both panels: the colours are the same.
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()?;
    }
    Ok(())
}

/// Figure (a): one ejection's time series (a `series_NNN.csv`): total force,
/// velocity and displacement along the heading against time, three rows. The
/// left column zooms on the start (phases I and II last tens of time units, the
/// relaxation thousands), the right column shows the whole relaxation. `phases`
/// (`[end_I, end_II]`) shades phase I orange, II blue and III grey.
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
    // The zoom shows phases I and II and as much of phase III again.
    let tzoom = phases
        .map_or(tmax, |[_, p2]| (3.0 * p2).max(20.0))
        .min(tmax);
    let root = SVGBackend::new(path, (1100, 760)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    let panels = root.split_evenly((3, 2));
    let names = [
        "total force along e",
        "velocity along e",
        "displacement along e / d_s",
    ];
    let shades = [
        (RGBColor(255, 200, 150), "I"),
        (RGBColor(170, 210, 255), "II"),
        (RGBColor(215, 215, 215), "III"),
    ];
    for (i, area) in panels.iter().enumerate() {
        let (k, t1) = (i / 2, if i % 2 == 0 { tzoom } else { tmax });
        let shown = || rows.iter().filter(|r| r[0] <= t1);
        let (lo, hi) = range_of(shown().map(|r| r[k + 1]));
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t1, lo..hi)?;
        chart
            .configure_mesh()
            .y_desc(names[k])
            .x_desc(if i % 2 == 0 {
                "t since ejection (start)"
            } else {
                "t since ejection (whole relaxation)"
            })
            .draw()?;
        if let Some([p1, p2]) = phases {
            for (&(c, label), (a, b)) in shades.iter().zip([(0.0, p1), (p1, p2), (p2, t1)]) {
                let (a, b) = (a.min(t1), b.min(t1));
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(a, lo), (b, hi)],
                    c.mix(0.5).filled(),
                )))?;
                if k == 0 && b - a > 0.03 * t1 {
                    chart.draw_series(std::iter::once(Text::new(
                        label,
                        (a + 0.01 * t1, hi - 0.02 * (hi - lo)),
                        ("sans-serif", 14),
                    )))?;
                }
            }
        }
        chart.draw_series(LineSeries::new(
            shown().map(|r| (r[0], r[k + 1])),
            COLORS[k].stroke_width(1),
        ))?;
    }
    root.present()?;
    Ok(())
}

/// Where the shift energy goes, per delta: grouped bars of the mean per ejection
/// (with `n > 0`) of the stored energy, the pair and notch dissipation (by phase
/// for the pairs), the thrust's work on the cruiser, its peak kinetic energy and
/// the elastic energy left, error bars one standard error over configurations.
pub fn energy_budget(stats: &[BudgetStats], title: &str, path: &Path) -> PlotResult {
    const SHOWN: [(&str, &str); 9] = [
        ("shift_total", "shift stores"),
        ("partition", "notch rule creates"),
        ("dissipated_pair_i", "pairs, phase I"),
        ("dissipated_pair_ii", "pairs, to end II"),
        ("dissipated_pair", "pairs, total"),
        ("dissipated_notch", "notch dashpots"),
        ("cruiser_work_positive", "thrust work"),
        ("cruiser_peak_kinetic", "cruiser peak KE"),
        ("elastic_left", "elastic left"),
    ];
    let get = |s: &BudgetStats, name: &str| {
        s.columns
            .iter()
            .find(|c| c.0 == name)
            .map_or((f64::NAN, 0.0), |c| (c.1, c.2))
    };
    let ymax = stats
        .iter()
        .flat_map(|s| SHOWN.iter().map(move |q| get(s, q.0)))
        .map(|(m, e)| m + e)
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max)
        * 1.1;
    let ymin = stats
        .iter()
        .flat_map(|s| SHOWN.iter().map(move |q| get(s, q.0).0))
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::min)
        * 1.1;
    let root = SVGBackend::new(path, (1080, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(90)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..SHOWN.len() as f64, ymin..ymax.max(1e-6))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(4 * SHOWN.len() + 1)
        .x_label_formatter(&|x| {
            // One label at the middle of each group.
            let k = (x - 0.5).round();
            if (x - 0.5 - k).abs() < 1e-6 && k >= 0.0 {
                SHOWN
                    .get(k as usize)
                    .map_or(String::new(), |q| q.1.to_string())
            } else {
                String::new()
            }
        })
        .y_desc("energy per ejection (eps)")
        .draw()?;
    let nd = stats.len().max(1) as f64;
    let w = 0.8 / nd;
    for (k, s) in stats.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let x0 = |q: usize| q as f64 + 0.1 + k as f64 * w;
        chart
            .draw_series(SHOWN.iter().enumerate().map(|(q, name)| {
                let (m, _) = get(s, name.0);
                Rectangle::new([(x0(q), 0.0), (x0(q) + w, m)], color.filled())
            }))?
            .label(format!(
                "delta = {} ({} configurations, {} ejections)",
                s.delta, s.configurations, s.ejections
            ))
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
        chart.draw_series(SHOWN.iter().enumerate().map(|(q, name)| {
            let (m, e) = get(s, name.0);
            let xc = x0(q) + 0.5 * w;
            ErrorBar::new_vertical(xc, m - e, m, m + e, BLACK.stroke_width(1), 4)
        }))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    root.present()?;
    Ok(())
}
