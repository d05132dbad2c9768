//! The ensemble: configurations x deltas, run in parallel, resumable and sharded.
//!
//! Every run is deterministic from the scenario seed and its configuration index,
//! so results do not depend on the thread count or the shard split. A prepared
//! configuration is saved once (`prepared/config_KKK.csv`) and every `delta` of it
//! starts from that same state, as in the paper.
//!
//! A configuration or run that fails by physics (a blow-up, the cruiser reaching
//! a wall, a FIRE stop) does not stop the others: its reason is written to
//! `prepared/config_KKK.failed.txt` or `runs/cKKK_dDELTA/failed.txt`, the
//! campaign goes on, and the failures are listed at the end. A rerun skips a
//! recorded failure (the run is deterministic, it would fail again); delete the
//! file to retry. File errors still stop the campaign.

use super::layout::{
    prepared_checkpoint_path, prepared_failure_path, prepared_friction_path, prepared_lock_path,
    prepared_path, run_dir, run_failure_path, run_lock_path,
};
use super::lock;
use super::run;
use super::{prepare_resumable, PrepCheckpoints, ProtocolError};
use crate::analysis::ensemble::{ensemble_stats, EjectionSummary, NStats, SUMMARY_HEADER};
use crate::engine::step_threads::JobShare;
use crate::io::output::atomic_write;
use crate::io::scenario::Scenario;
use crate::io::state_file;
use crate::model::system::System;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A slice `index/count` of the run list (`0 <= index < count`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard's index.
    pub index: u32,
    /// Number of shards.
    pub count: u32,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (a, b) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard `{s}`: expected i/n, e.g. 0/4"))?;
        let index: u32 = a
            .trim()
            .parse()
            .map_err(|_| format!("--shard `{s}`: bad index"))?;
        let count: u32 = b
            .trim()
            .parse()
            .map_err(|_| format!("--shard `{s}`: bad count"))?;
        if count == 0 || index >= count {
            return Err(format!("--shard `{s}`: need 0 <= i < n"));
        }
        Ok(Self { index, count })
    }
}

/// One run of the campaign.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunId {
    /// Configuration index.
    pub configuration: u32,
    /// Shift parameter.
    pub delta: f64,
}

/// All runs of a scenario, in a fixed order (configuration-major).
pub fn all_runs(sc: &Scenario) -> Vec<RunId> {
    let mut v = Vec::new();
    for c in 0..sc.protocol.configurations {
        for &d in &sc.protocol.deltas {
            v.push(RunId {
                configuration: c,
                delta: d,
            });
        }
    }
    v
}

/// Options of a campaign.
#[derive(Debug, Clone)]
pub struct CampaignOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// Which slice of the runs to do.
    pub shard: Option<Shard>,
    /// Show progress bars.
    pub progress: bool,
}

/// The settings that must match for results in one directory to belong together
/// (see [`super::fingerprint`]).
fn fingerprint(sc: &Scenario) -> String {
    super::fingerprint::fingerprint(sc)
}

/// Print a line above the progress bars, or to stderr when they are hidden
/// (`--quiet`, no terminal), so warnings are never swallowed.
fn say(bar: &ProgressBar, msg: String) {
    if bar.is_hidden() {
        eprintln!("{msg}");
    } else {
        bar.println(msg);
    }
}

/// A failure of one configuration or run, as recorded on disk.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// The configuration.
    pub configuration: u32,
    /// The run's delta (`None`: the preparation failed).
    pub delta: Option<f64>,
    /// What happened and what to change.
    pub reason: String,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.delta {
            None => write!(
                f,
                "config {} (preparation): {}",
                self.configuration, self.reason
            ),
            Some(d) => write!(
                f,
                "config {} delta {d}: {}",
                self.configuration, self.reason
            ),
        }
    }
}

/// Whether an error belongs to one configuration or run (physics, settings) and
/// so should not stop the others, unlike a file error.
fn isolated(e: &ProtocolError) -> bool {
    !matches!(e, ProtocolError::Io(_))
}

fn record_failure(path: &Path, reason: &str) -> Result<(), ProtocolError> {
    atomic_write(path, format!("{reason}\n").as_bytes())
        .map_err(|e| ProtocolError::Io(format!("{}: {e}", path.display())))
}

fn read_failure(path: &Path) -> Option<String> {
    std::fs::read_to_string(path)
        .ok()
        .map(|t| t.trim_end().to_string())
}

/// What a preparation resumed from a checkpoint says (tests look for it).
pub const RESUMED_MESSAGE: &str = "resuming the settling from its checkpoint";

/// Load a prepared configuration, or prepare and save it.
pub fn prepared(
    sc: &Scenario,
    configuration: u32,
    out: &Path,
    bar: &ProgressBar,
) -> Result<System, ProtocolError> {
    let path = prepared_path(out, configuration);
    let ckpt = prepared_checkpoint_path(out, configuration);
    // One process prepares a configuration; another that needs it waits, then
    // loads what the first saved.
    let lock_path = prepared_lock_path(out, configuration);
    let _claim = lock::claim(&lock_path, &mut |holder| {
        say(
            bar,
            format!(
                "config {configuration}: being prepared by {holder} ({}); waiting for it",
                lock_path.display()
            ),
        )
    })
    .map_err(|e| ProtocolError::Io(format!("{}: {e}", lock_path.display())))?;
    if path.exists() {
        // Killed between saving the state and removing the checkpoint.
        let _ = std::fs::remove_file(&ckpt);
        let sys = state_file::read(&path).map_err(|e| {
            ProtocolError::Damaged(format!(
                "{e}: the prepared packing is damaged; delete it and the runs of configuration {configuration} (runs/c{configuration:03}_d*) to prepare it again"
            ))
        })?;
        super::integrity::check_prepared(sc, &sys, &path, configuration)
            .map_err(ProtocolError::Damaged)?;
        return Ok(sys);
    }
    let t = std::time::Instant::now();
    let on_resume = |step: u64| {
        say(
            bar,
            format!(
                "config {configuration}: {RESUMED_MESSAGE} at step {step} ({})",
                ckpt.display()
            ),
        )
    };
    let checkpoints = PrepCheckpoints {
        path: &ckpt,
        every: sc.output.checkpoint_stride,
        on_resume: &on_resume,
    };
    let (sys, rep) = prepare_resumable(
        sc,
        configuration,
        Some(checkpoints),
        &mut |stage, k, total| {
            bar.set_length(total);
            bar.set_position(k);
            bar.set_message(format!("config {configuration}: {stage}"));
        },
    )?;
    let wall_seconds = t.elapsed().as_secs_f64() + rep.resumed.map_or(0.0, |r| r.1);
    if let Some(text) = &rep.friction {
        let fp = prepared_friction_path(out, configuration);
        atomic_write(&fp, text.as_bytes())
            .map_err(|e| ProtocolError::Io(format!("{}: {e}", fp.display())))?;
    }
    // Where the settling left the cruiser: it is denser than the loose packing
    // and sinks (`cruiser_sink`: distance fallen below its start point, in d_s).
    let (cx, cy, sink) = match &sys.cruiser {
        Some(c) => (
            c.pos[0],
            c.pos[1],
            sc.cruiser.start[1] * sys.sim_box.side - c.pos[1],
        ),
        None => (f64::NAN, f64::NAN, f64::NAN),
    };
    let report = format!(
        "configuration,particles,removed,fire_steps,fire_max_overlap,fire_converged,relax_steps,relax_time,relax_converged,relax_eta,force_imbalance,cruiser_x,cruiser_y,cruiser_sink,wall_seconds\n{},{},{},{},{},{},{},{},{},{},{:e},{},{},{},{:.2}\n",
        configuration,
        sys.particles.len(),
        rep.removed,
        rep.fire.steps,
        rep.fire.max_overlap,
        rep.fire.converged,
        rep.relax.steps,
        rep.relax.time,
        rep.relax.converged,
        rep.relax.eta,
        rep.relax.imbalance,
        cx,
        cy,
        sink,
        wall_seconds
    );
    let rp = out
        .join("prepared")
        .join(format!("config_{configuration:03}.report.csv"));
    atomic_write(&rp, report.as_bytes())
        .map_err(|e| ProtocolError::Io(format!("{}: {e}", rp.display())))?;
    // The state last: its presence marks the preparation done (the report is
    // written before it, so a done preparation always has one).
    state_file::write(&sys, &path).map_err(|e| ProtocolError::Io(e.to_string()))?;
    let _ = std::fs::remove_file(&ckpt);
    if !rep.fire.converged {
        say(bar, format!(
            "WARNING config {configuration}: FIRE left a relative overlap of {:.2e} after {} steps (jammed); continuing with the settling under gravity (fire.stop_if_unconverged = true stops instead)",
            rep.fire.max_overlap, rep.fire.steps
        ));
    }
    say(bar, format!(
        "config {configuration}: removed {} particles, FIRE {} steps, settled in {} steps ({}converged), {:.1} s",
        rep.removed,
        rep.fire.steps,
        rep.relax.steps,
        if rep.relax.converged { "" } else { "NOT " },
        t.elapsed().as_secs_f64()
    ));
    Ok(sys)
}

/// What a campaign (or shard) produced.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Every ejection row of the runs, sorted.
    pub rows: Vec<EjectionSummary>,
    /// Configurations and runs that failed (this time or, recorded, before).
    pub failures: Vec<Failure>,
}

/// Run the campaign (or its shard), resuming whatever is already done.
pub fn run_campaign(sc: &Scenario, opt: &CampaignOptions) -> Result<Outcome, ProtocolError> {
    crate::io::output::ensure_writable_dir(&opt.out).map_err(|e| {
        ProtocolError::Io(format!(
            "output directory {} is not writable: {e}",
            opt.out.display()
        ))
    })?;
    let scen_text = toml::to_string(sc).map_err(|e| ProtocolError::Io(e.to_string()))?;
    let sp = opt.out.join("scenario.toml");
    if let Ok(old) = Scenario::load(&sp) {
        if fingerprint(&old) != fingerprint(sc) {
            return Err(ProtocolError::Setup(format!(
                "{} holds results of a different scenario (model, packing, cruiser, protocol settings or backend differ); resuming would mix them: choose another --output or delete that directory",
                opt.out.display()
            )));
        }
    }
    atomic_write(&sp, scen_text.as_bytes())
        .map_err(|e| ProtocolError::Io(format!("{}: {e}", sp.display())))?;

    let runs: Vec<RunId> = all_runs(sc)
        .into_iter()
        .enumerate()
        .filter(|(k, _)| opt.shard.is_none_or(|s| *k as u32 % s.count == s.index))
        .map(|(_, r)| r)
        .collect();
    let pool = pool_of(opt.threads)?;

    let mp = MultiProgress::with_draw_target(if opt.progress {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let total = mp.add(ProgressBar::new(runs.len() as u64));
    total.set_style(
        ProgressStyle::with_template(
            "{prefix:>10} [{bar:30}] {pos}/{len} runs, elapsed {elapsed}, ETA {eta}",
        )
        .unwrap()
        .progress_chars("=> "),
    );
    total.set_prefix(sc.name.clone());
    let style = ProgressStyle::with_template("{prefix:>10} [{bar:30}] {msg}")
        .unwrap()
        .progress_chars("=> ");

    // Prepare each configuration needed, in parallel.
    let mut configs: Vec<u32> = runs.iter().map(|r| r.configuration).collect();
    configs.dedup();
    let failures = Mutex::new(Vec::new());
    let fail = |f: Failure, path: &Path| -> Result<(), ProtocolError> {
        record_failure(path, &f.reason)?;
        say(&total, format!("FAILED {f}"));
        failures.lock().expect("failures lock").push(f);
        Ok(())
    };
    // A failure recorded by an earlier invocation: skipped, and listed again.
    let skip_recorded = |configuration: u32, delta: Option<f64>, fp: &Path| -> bool {
        let Some(reason) = read_failure(fp) else {
            return false;
        };
        let f = Failure {
            configuration,
            delta,
            reason,
        };
        say(
            &total,
            format!(
                "skipping {f} (recorded in {}; delete it to retry)",
                fp.display()
            ),
        );
        failures.lock().expect("failures lock").push(f);
        true
    };
    // A lone job (one configuration to prepare, the last run) takes the spare
    // threads of the pool for its steps (`super::job`).
    let cores = pool.current_num_threads();
    let (prep_share, run_share) = (
        JobShare::on_cores(configs.len(), cores),
        JobShare::on_cores(runs.len(), cores),
    );
    // One job per configuration and per run (`with_max_len(1)`): rayon's
    // default splitting hands each thread a block of runs done in sequence,
    // so the last block ran on one core while the other idled (measured:
    // the paper's downward scene ended with 7 runs on one thread).
    let prepare_one = |&c: &u32| -> Result<Option<(u32, System)>, ProtocolError> {
        let _job = super::job(&prep_share);
        let fp = prepared_failure_path(&opt.out, c);
        if skip_recorded(c, None, &fp) {
            return Ok(None);
        }
        let bar = mp.add(ProgressBar::new(1));
        bar.set_style(style.clone());
        bar.set_prefix(format!("prepare {c}"));
        let s = prepared(sc, c, &opt.out, &bar);
        bar.finish_and_clear();
        match s {
            Ok(s) => Ok(Some((c, s))),
            Err(ProtocolError::Damaged(why)) => {
                let f = Failure {
                    configuration: c,
                    delta: None,
                    reason: why,
                };
                say(&total, format!("NOT RESUMED {f}"));
                failures.lock().expect("failures lock").push(f);
                Ok(None)
            }
            Err(e) if isolated(&e) => {
                let f = Failure {
                    configuration: c,
                    delta: None,
                    reason: e.to_string(),
                };
                fail(f, &fp)?;
                Ok(None)
            }
            Err(e) => Err(e),
        }
    };
    // The preparations, as the runs below: a short last round with the round
    // before it.
    let prepare = |configs: &[u32]| -> Result<Vec<(u32, System)>, ProtocolError> {
        configs
            .par_iter()
            .with_max_len(1)
            .map(prepare_one)
            .filter_map(Result::transpose)
            .collect()
    };
    let (head, tail) = configs.split_at(configs.len() - last_round(configs.len(), cores));
    let mut prepared_states = pool.install(|| prepare(head))?;
    if !tail.is_empty() {
        prepared_states.extend(pool_of(tail.len())?.install(|| prepare(tail))?);
    }

    let results = Mutex::new(Vec::new());
    let run_one = |r: &RunId| -> Result<(), ProtocolError> {
        let _job = super::job(&run_share);
        let Some((_, prep)) = prepared_states.iter().find(|(c, _)| *c == r.configuration) else {
            // Its preparation failed (already reported).
            total.inc(1);
            return Ok(());
        };
        let fp = run_failure_path(&opt.out, r.configuration, r.delta);
        // A failed run keeps the ejections it finished before failing.
        let finished = || run::completed(&run_dir(&opt.out, r.configuration, r.delta));
        // Claimed by another process (an overlapping shard, a second
        // invocation): left to it, never written over.
        let lp = run_lock_path(&opt.out, r.configuration, r.delta);
        let claim = lock::try_claim(&lp)
            .map_err(|e| ProtocolError::Io(format!("{}: {e}", lp.display())))?;
        let rows = if claim.is_none() {
            say(
                &total,
                format!(
                    "skipping config {} delta {}: claimed by {} ({}); summarize once it is done",
                    r.configuration,
                    r.delta,
                    lock::holder(&lp),
                    lp.display()
                ),
            );
            finished()
        } else if skip_recorded(r.configuration, Some(r.delta), &fp) {
            finished()
        } else if let Err(why) = super::integrity::check_run(
            &run_dir(&opt.out, r.configuration, r.delta),
            r.configuration,
            r.delta,
            prep,
        )
        .map(|warnings| warnings.into_iter().for_each(|w| say(&total, w)))
        {
            // Not recorded as a failure: once the damaged files are
            // deleted, a rerun goes on by itself.
            let f = Failure {
                configuration: r.configuration,
                delta: Some(r.delta),
                reason: format!("damaged run directory: {why}"),
            };
            say(&total, format!("NOT RESUMED {f}"));
            failures.lock().expect("failures lock").push(f);
            finished()
        } else {
            let before = finished().len();
            let bar = mp.add(ProgressBar::new(sc.protocol.ejections as u64));
            bar.set_style(style.clone());
            bar.set_prefix(format!("c{} d{}", r.configuration, r.delta));
            let max_steps = super::relax_settings(sc).max_steps;
            let res = run::run(sc, prep, r.configuration, r.delta, &opt.out, &mut |n, k| {
                bar.set_position(n as u64 - 1);
                bar.set_message(format!(
                    "ejection {n}/{}, relaxation step {k} (limit {max_steps})",
                    sc.protocol.ejections
                ));
            });
            bar.finish_and_clear();
            match res {
                Ok(rows) => {
                    if let Some(last) = rows.last() {
                        say(
                                    &total,
                                    format!(
                                        "config {} delta {}: {} ejections ({} new), displacement {:.3} d_s, {} not converged",
                                        r.configuration,
                                        r.delta,
                                        rows.len(),
                                        rows.len().saturating_sub(before),
                                        last.displacement,
                                        rows.iter().filter(|s| !s.converged).count()
                                    ),
                                );
                    }
                    rows
                }
                Err(e) if isolated(&e) => {
                    let f = Failure {
                        configuration: r.configuration,
                        delta: Some(r.delta),
                        reason: e.to_string(),
                    };
                    fail(f, &fp)?;
                    finished()
                }
                Err(e) => return Err(e),
            }
        };
        drop(claim);
        total.inc(1);
        results.lock().expect("results lock").extend(rows);
        Ok(())
    };
    // The runs, `cores` at a time, but those of the last round all at once
    // (`last_round`): they share the cores and end together, where a last run
    // alone would leave a core half idle (two threads on one system pay
    // 1.4-1.7x, not 2x). Every run gives the same bytes either way.
    let (head, tail) = runs.split_at(runs.len() - last_round(runs.len(), cores));
    pool.install(|| head.par_iter().with_max_len(1).try_for_each(run_one))?;
    if !tail.is_empty() {
        pool_of(tail.len())?.install(|| tail.par_iter().with_max_len(1).try_for_each(run_one))?;
    }
    total.finish_and_clear();
    let mut rows = results.into_inner().expect("results lock");
    sort_rows(&mut rows);
    let mut failures = failures.into_inner().expect("failures lock");
    sort_failures(&mut failures);
    Ok(Outcome { rows, failures })
}

/// A rayon pool of `threads` threads (0: one per core).
fn pool_of(threads: usize) -> Result<rayon::ThreadPool, ProtocolError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ProtocolError::Setup(e.to_string()))
}

/// How many of `jobs` jobs (runs or preparations) on `cores` cores start
/// together at the end. With `r = jobs % cores` jobs left over for a last
/// round (`0 < r`, after at least one full round), the last `cores + r`:
/// sharing the cores they take `(cores + r) / cores` of a job's time, against
/// one job's time and then the `r` jobs' on all the cores (three runs on two
/// cores: 1.5 against 1.7-1.8 run times, with two threads on one system at
/// the 1.23-1.43x measured for the main job's last run, validation/PERFORMANCE.md).
/// Else none.
fn last_round(jobs: usize, cores: usize) -> usize {
    let r = jobs % cores.max(1);
    if cores >= 2 && jobs > cores && r > 0 {
        cores + r
    } else {
        0
    }
}

fn sort_failures(f: &mut [Failure]) {
    f.sort_by(|a, b| {
        (a.configuration, a.delta.unwrap_or(f64::NEG_INFINITY))
            .partial_cmp(&(b.configuration, b.delta.unwrap_or(f64::NEG_INFINITY)))
            .expect("finite deltas")
    });
}

fn sort_rows(rows: &mut [EjectionSummary]) {
    rows.sort_by(|a, b| {
        (a.configuration, a.delta, a.ejection)
            .partial_cmp(&(b.configuration, b.delta, b.ejection))
            .expect("finite deltas")
    });
}

/// What `summarize` found.
#[derive(Debug, Clone)]
pub struct Aggregate {
    /// Every ejection row found, sorted.
    pub rows: Vec<EjectionSummary>,
    /// Runs of the scenario with fewer than `ejections` rows (and how many they have).
    pub incomplete: Vec<(RunId, usize)>,
    /// Recorded failures (preparations and runs).
    pub failures: Vec<Failure>,
    /// Per `(delta, N)`: mean and standard deviation of the displacement, mean `n`,
    /// number of configurations.
    pub stats: Vec<NStats>,
}

/// Read every run of the scenario in `out` and aggregate.
pub fn aggregate(sc: &Scenario, out: &Path) -> Aggregate {
    let mut rows = Vec::new();
    let mut incomplete = Vec::new();
    let mut failures = Vec::new();
    for c in 0..sc.protocol.configurations {
        if let Some(reason) = read_failure(&prepared_failure_path(out, c)) {
            failures.push(Failure {
                configuration: c,
                delta: None,
                reason,
            });
        }
    }
    for r in all_runs(sc) {
        if let Some(reason) = read_failure(&run_failure_path(out, r.configuration, r.delta)) {
            failures.push(Failure {
                configuration: r.configuration,
                delta: Some(r.delta),
                reason,
            });
        }
        let done = run::completed(&run_dir(out, r.configuration, r.delta));
        if done.len() < sc.protocol.ejections as usize {
            incomplete.push((r, done.len()));
        }
        rows.extend(done);
    }
    sort_rows(&mut rows);
    let stats = ensemble_stats(&rows, &sc.protocol.deltas, sc.protocol.ejections);
    sort_failures(&mut failures);
    Aggregate {
        rows,
        incomplete,
        failures,
        stats,
    }
}

/// Write `summary.csv` (every ejection) and `ensemble.csv` (per delta and N).
pub fn write_aggregate(agg: &Aggregate, out: &Path) -> Result<(), ProtocolError> {
    let mut s = String::new();
    s.push_str(SUMMARY_HEADER);
    s.push('\n');
    for r in &agg.rows {
        s.push_str(&r.csv_row());
        s.push('\n');
    }
    let p = out.join("summary.csv");
    atomic_write(&p, s.as_bytes())
        .map_err(|e| ProtocolError::Io(format!("{}: {e}", p.display())))?;
    let mut s = String::from("delta,ejection,configurations,mean_displacement,std_displacement,mean_ejected,std_ejected\n");
    for t in &agg.stats {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            t.delta,
            t.ejection,
            t.count,
            t.mean_displacement,
            t.std_displacement,
            t.mean_ejected,
            t.std_ejected
        );
    }
    let p = out.join("ensemble.csv");
    atomic_write(&p, s.as_bytes()).map_err(|e| ProtocolError::Io(format!("{}: {e}", p.display())))
}

/// The end-of-run summary: per delta, mean displacement after the last ejection
/// with its spread, and mean `n` per ejection.
pub fn summary_text(sc: &Scenario, agg: &Aggregate) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "scene {}: {} ejection rows", sc.name, agg.rows.len());
    for &d in &sc.protocol.deltas {
        let last = agg
            .stats
            .iter()
            .filter(|t| t.delta == d)
            .max_by_key(|t| t.ejection);
        let rows: Vec<&EjectionSummary> = agg.rows.iter().filter(|r| r.delta == d).collect();
        let mean_n = rows.iter().map(|r| r.ejected as f64).sum::<f64>() / rows.len().max(1) as f64;
        let nc = rows.iter().filter(|r| !r.converged).count();
        if let Some(t) = last {
            let _ = writeln!(
                s,
                "  delta {d}: after N = {} ejections displacement {:.3} +- {:.3} d_s over {} configuration(s); mean n = {:.2} per ejection; {} relaxation(s) hit the time limit",
                t.ejection, t.mean_displacement, t.std_displacement, t.count, mean_n, nc
            );
        }
    }
    if !agg.failures.is_empty() {
        let _ = writeln!(s, "  FAILED (delete the failed.txt file to retry):");
        for f in &agg.failures {
            let _ = writeln!(s, "    {f}");
        }
    }
    if !agg.incomplete.is_empty() {
        let _ = writeln!(s, "  incomplete runs:");
        for (r, n) in &agg.incomplete {
            let _ = writeln!(
                s,
                "    config {} delta {}: {n} of {} ejections",
                r.configuration, r.delta, sc.protocol.ejections
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::last_round;

    #[test]
    fn the_last_round_starts_together_only_when_it_would_run_short() {
        // The main job: three runs on two cores, all at once.
        assert_eq!(last_round(3, 2), 3);
        // Full rounds only (the paper's 30 runs): as before.
        assert_eq!(last_round(30, 2), 0);
        assert_eq!(last_round(2, 2), 0);
        // Fewer runs than cores: the lone run takes the spare threads.
        assert_eq!(last_round(1, 2), 0);
        // Two full rounds then one run: the last round and the run together.
        assert_eq!(last_round(5, 2), 3);
        assert_eq!(last_round(7, 4), 7);
        assert_eq!(last_round(9, 4), 5);
        // One core: nothing to share.
        assert_eq!(last_round(3, 1), 0);
    }
}
