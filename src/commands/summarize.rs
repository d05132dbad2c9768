//! `cruiser summarize DIR`: aggregate whatever runs are in an output directory,
//! write `summary.csv`, `ensemble.csv`, the plots and `SUMMARY.txt`.

use crate::analysis::budget::{budget_stats, EnergyBudget, BUDGET_HEADER};
use crate::io::output::atomic_write;
use crate::io::plots;
use crate::io::scenario::Scenario;
use crate::protocol::{campaign, layout, run};
use anyhow::Result;
use std::fmt::Write as _;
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
    budget_summary(sc, out, &pd)?;
    let text = campaign::summary_text(sc, &agg);
    crate::io::output::atomic_write(&out.join("SUMMARY.txt"), text.as_bytes())?;
    Ok(text)
}

/// The energy budgets of every run in `out` (if the runs wrote any):
/// `energy.csv` (one row per ejection), `energy_by_delta.csv` (per delta, the mean
/// per ejection with `n > 0` of each quantity and its standard error over
/// configurations) and `plots/energy_budget.svg`.
fn budget_summary(sc: &Scenario, out: &Path, plots_dir: &Path) -> Result<()> {
    let mut rows: Vec<EnergyBudget> = campaign::all_runs(sc)
        .iter()
        .flat_map(|r| run::budgets(&layout::run_dir(out, r.configuration, r.delta)))
        .collect();
    if rows.is_empty() {
        return Ok(());
    }
    rows.sort_by(|a, b| {
        (a.configuration, a.delta, a.ejection)
            .partial_cmp(&(b.configuration, b.delta, b.ejection))
            .expect("finite deltas")
    });
    let mut s = format!("{BUDGET_HEADER}\n");
    for b in &rows {
        let _ = writeln!(s, "{}", b.csv_row());
    }
    atomic_write(&out.join("energy.csv"), s.as_bytes())?;
    let stats = budget_stats(&rows, &sc.protocol.deltas);
    let mut s = String::from("delta,configurations,ejections,quantity,mean,standard_error\n");
    for st in &stats {
        for (name, mean, se) in &st.columns {
            let _ = writeln!(
                s,
                "{},{},{},{name},{mean},{se}",
                st.delta, st.configurations, st.ejections
            );
        }
    }
    atomic_write(&out.join("energy_by_delta.csv"), s.as_bytes())?;
    plots::energy_budget(
        &stats,
        &format!(
            "{}: where the shift energy goes (per ejection with n > 0)",
            sc.name
        ),
        &plots_dir.join("energy_budget.svg"),
    )
    .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
    Ok(())
}
