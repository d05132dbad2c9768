//! `cruiser scenario FILE`: run a scene end to end (prepare, eject, relax, write
//! the summaries, plots and the summary text), resumable.

use crate::engine::detection::Backend;
use crate::io::scenario::Scenario;
use crate::protocol::campaign::{self, CampaignOptions, Shard};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

use super::summarize::summarize;

/// The command line of `scenario`: the file and its overrides.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ScenarioArgs {
    /// Scenario file; a bare name such as `upward.toml` resolves to `scenarios/upward.toml`.
    pub file: String,
    /// Override protocol.configurations.
    #[arg(long)]
    pub configurations: Option<u32>,
    /// Override protocol.deltas (comma separated, e.g. 0.5,2,3.5).
    #[arg(long, value_delimiter = ',')]
    pub deltas: Option<Vec<f64>>,
    /// Override protocol.ejections.
    #[arg(long)]
    pub ejections: Option<u32>,
    /// Override the backend (rapier or native).
    #[arg(long, value_parser = parse_backend)]
    pub backend: Option<Backend>,
    /// The paper-sized campaign: 10 configurations, deltas 0.5, 2, 3.5, 20 ejections.
    #[arg(long)]
    pub paper: bool,
    /// A cheaper stopping rule for the relaxations after an ejection (a tenth of
    /// check_interval: Delta_t = 100 instead of 1000; the settling is MODEL.md's),
    /// 0.26 of the relaxation steps, no significant bias against the paper campaign
    /// (validation/PERFORMANCE.md). Not the default.
    #[arg(long)]
    pub fast: bool,
    /// Worker threads (default: all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Output directory (default: output.dir of the scene, else output/<name>).
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Run only slice i of n of the runs (for job arrays); combine with `summarize`.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// `--backend`'s values.
fn parse_backend(s: &str) -> Result<Backend, String> {
    match s {
        "rapier" => Ok(Backend::Rapier),
        "native" => Ok(Backend::Native),
        _ => Err(format!("unknown backend `{s}`: expected rapier or native")),
    }
}

/// The `--fast` preset's relaxation check interval as a fraction of the scene's
/// `check_interval` (1000 -> 100 time units in the paper's scenes). The settling
/// keeps the scene's interval, so the packings are the default's. Never the
/// default. Measured against the paper's horizontal campaign
/// (validation/PERFORMANCE.md, "Error against run time"): 0.26 of the relaxation
/// steps; no reported quantity significantly biased (paired over the same
/// packings, the largest of 18 |bias| is 2.1 of its own standard error), but one
/// campaign's values are up to 4.1 of the reference's standard errors away, as
/// for any rule that changes the (chaotic) trajectories.
pub const FAST_RELAX_CHECK_FRACTION: f64 = 0.1;

/// Apply the `--fast` preset to a scenario.
pub fn apply_fast(sc: &mut Scenario) {
    sc.protocol.relax_check_interval = Some(sc.protocol.check_interval * FAST_RELAX_CHECK_FRACTION);
}

/// The output directory of a scene: `output.dir`, else `output/<name>`.
pub fn default_out(sc: &Scenario) -> PathBuf {
    if sc.output.dir.is_empty() {
        Path::new("output").join(&sc.name)
    } else {
        PathBuf::from(&sc.output.dir)
    }
}

/// Run the scene of `args`; an error if a configuration or run failed (the others
/// finish and are summarised).
pub fn run(args: ScenarioArgs) -> Result<()> {
    let ScenarioArgs {
        file,
        configurations,
        deltas,
        ejections,
        backend,
        paper,
        fast,
        threads,
        output,
        shard,
        quiet,
    } = args;

    let path = Scenario::resolve(&file);
    let mut sc = Scenario::load(&path)?;
    if paper {
        sc.protocol.configurations = 10;
        sc.protocol.deltas = vec![0.5, 2.0, 3.5];
        sc.protocol.ejections = 20;
    }
    if let Some(c) = configurations {
        sc.protocol.configurations = c;
    }
    if let Some(d) = deltas {
        sc.protocol.deltas = d;
    }
    if let Some(n) = ejections {
        sc.protocol.ejections = n;
    }
    if let Some(b) = backend {
        sc.backend = b;
    }
    if fast {
        apply_fast(&mut sc);
    }
    sc.validate()
        .with_context(|| format!("{} (after command-line overrides)", path.display()))?;
    let dt_crit = sc
        .model
        .critical_dt(sc.packing.d_small.min(sc.packing.d_large));
    if sc.model.dt > 0.5 * dt_crit {
        eprintln!(
            "warning: model.dt = {} is {:.0}% of the stability limit {dt_crit:.4} of the stiffest contact (the notch wall); results may be inaccurate or blow up",
            sc.model.dt,
            100.0 * sc.model.dt / dt_crit
        );
    }
    // A --fast campaign never resumes into (or is refused by) the default's directory.
    let out = output.unwrap_or_else(|| {
        let d = default_out(&sc);
        if fast {
            d.with_file_name(format!(
                "{}-fast",
                d.file_name().and_then(|n| n.to_str()).unwrap_or("scene")
            ))
        } else {
            d
        }
    });
    if fast {
        eprintln!(
            "--fast: relaxations checked every {} time units instead of {} (not MODEL.md's rule: 0.26 of its relaxation steps, no significant bias in the paper's horizontal campaign but values up to 4 standard errors off; see validation/PERFORMANCE.md)",
            sc.protocol.relax_check_interval.unwrap_or(f64::NAN),
            sc.protocol.check_interval
        );
    }
    eprintln!(
        "scene {} from {}: {} configuration(s) x deltas {:?} x {} ejections, backend {:?}, output {}",
        sc.name,
        path.display(),
        sc.protocol.configurations,
        sc.protocol.deltas,
        sc.protocol.ejections,
        sc.backend,
        out.display()
    );
    let t = std::time::Instant::now();
    let opt = CampaignOptions {
        out: out.clone(),
        threads,
        shard,
        progress: !quiet,
    };
    let outcome = campaign::run_campaign(&sc, &opt)?;
    let text = summarize(&sc, &out)?;
    eprintln!(
        "{text}wall time {:.1} s; results in {}",
        t.elapsed().as_secs_f64(),
        out.display()
    );
    if !outcome.failures.is_empty() {
        bail!(
            "{} configuration(s) or run(s) failed; the others finished and their results are in {} (the reasons are listed above)",
            outcome.failures.len(),
            out.display()
        );
    }
    Ok(())
}
