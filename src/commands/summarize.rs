//! `cruiser summarize DIR`: aggregate whatever runs are in an output directory,
//! write `summary.csv`, `ensemble.csv`, the plots and `SUMMARY.txt`.

use crate::io::plots;
use crate::io::scenario::Scenario;
use crate::protocol::campaign;
use anyhow::Result;
use std::path::Path;

/// Aggregate, write summary CSVs and plots, and return the summary text.
pub fn summarize(sc: &Scenario, out: &Path) -> Result<String> {
    // One summarizer at a time: the last to start (after every process's runs)
    // is the last to write, so the files end up complete.
    let lp = crate::protocol::layout::summary_lock_path(out);
    let _claim = crate::protocol::lock::claim(&lp, &mut |_| {})
        .map_err(|e| anyhow::anyhow!("{}: {e}", lp.display()))?;
    let agg = campaign::aggregate(sc, out);
    campaign::write_aggregate(&agg, out)?;
    let pd = out.join("plots");
    std::fs::create_dir_all(&pd)?;
    let deltas = &sc.protocol.deltas;
    plots::ensemble_vs_n(
        &agg.stats,
        deltas,
        &format!("{}: displacement and particles ejected vs N", sc.name),
        &pd.join("displacement_vs_n.svg"),
    )
    .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
    // One ejection's time series per delta: the first with exactly two particles
    // ejected (as in the paper's figure), else the first ejection.
    for &d in deltas {
        let pick = agg
            .rows
            .iter()
            .filter(|r| r.delta == d)
            .find(|r| r.ejected == 2)
            .or_else(|| agg.rows.iter().find(|r| r.delta == d));
        if let Some(r) = pick {
            let series = crate::protocol::layout::run_dir(out, r.configuration, d)
                .join(format!("series_{:03}.csv", r.ejection));
            if series.exists() {
                plots::ejection_series(
                    &series,
                    &format!(
                        "{}: config {}, delta {d}, ejection {} (n = {})",
                        sc.name, r.configuration, r.ejection, r.ejected
                    ),
                    Some([r.phase_i_end, r.phase_ii_end]),
                    &pd.join(format!("series_delta{d}.svg")),
                )
                .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
            }
        }
    }
    let text = campaign::summary_text(sc, &agg);
    crate::io::output::atomic_write(&out.join("SUMMARY.txt"), text.as_bytes())?;
    Ok(text)
}
