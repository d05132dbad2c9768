//! `cruiser stress INPUT`: the stress around the cruiser (issue 16, part 1).
//!
//! From a state file, or from every run of an output directory of
//! `cruiser scenario`, it re-simulates one ejection per starting state with the
//! protocol's own steps (`ejection::shift_pocketed`, `protocol::simulation`,
//! `relax::relax` with the scene's settings: the same ejection the run would make
//! next, bit for bit) and keeps the state at each phase boundary
//! ([`Boundary`]): before the shift, just after it, end of phase I, end of phase
//! II, relaxed. Then, per `delta`, it computes the stress of every kept state
//! ([`crate::analysis::stress`]) and writes:
//!
//! - `delta_D/pressure.{svg,png}`, `shear.{svg,png}`: the cruiser-frame fields
//!   (heading up) averaged over the ejections, one panel per boundary, and
//!   `field_<boundary>.csv` with the mean tensor, node counts and the pressure's
//!   standard error;
//! - `delta_D/surface_load.{csv,svg}`: the cruiser's mean surface load;
//! - `delta_D/chains.{svg,png}` and `delta_D/example/`: the force chains of the
//!   first ejection that ejected a grain (the first ejection if none did), its
//!   lab-frame pressure over the whole box, and its per-particle and per-contact
//!   tables;
//! - `snapshots/NAME/`: the kept states (state files, bit-exact) and
//!   `index.csv`; a rerun reuses them, so an interrupted command resumes after the
//!   last finished ejection, and only the cheap analysis is redone.
//!
//! With `--state-only` the given state itself is analysed (no ejection).

use crate::analysis::phases::Sample;
use crate::analysis::stress::average::{FieldMean, LoadMean, MeanField};
use crate::analysis::stress::contacts::StressError;
use crate::analysis::stress::field::StressField;
use crate::analysis::stress::frame::Frame;
use crate::analysis::stress::phase_watch::{Boundary, PhaseWatch};
use crate::analysis::stress::snapshot::{analyse, SnapshotStress, StressSpec};
use crate::analysis::stress::surface_load::LoadBin;
use crate::analysis::stress::tensor::Tensor2;
use crate::io::output::atomic_write;
use crate::io::scenario::Scenario;
use crate::io::state_file;
use crate::io::stress_csv;
use crate::io::stress_maps::{self, MapFigure, Panel};
use crate::model::system::System;
use crate::protocol::{ejection, layout, relax, ProtocolError};
use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Which states of an output directory start the re-simulated ejections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Source {
    /// Each run's latest relaxed state (`runs/cKKK_dD/state_NNN.csv`): ejection N+1.
    #[default]
    Latest,
    /// Each prepared configuration (`prepared/config_KKK.csv`) at every delta: ejection 1.
    Prepared,
    /// Both.
    Both,
}

impl Source {
    /// From the command line: `latest`, `prepared` or `both`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "latest" => Ok(Source::Latest),
            "prepared" => Ok(Source::Prepared),
            "both" => Ok(Source::Both),
            _ => Err(format!(
                "unknown source `{s}`: expected latest, prepared or both"
            )),
        }
    }
}

/// The command line of `stress`.
#[derive(Debug, Clone)]
pub struct StressArgs {
    /// A state file or an output directory.
    pub input: PathBuf,
    /// Scenario of a state file (default: `scenario.toml` of the output directory
    /// the state lies in, else the paper's).
    pub scenario: Option<String>,
    /// Deltas to eject with (default: the scenario's).
    pub deltas: Option<Vec<f64>>,
    /// Starting states of an output directory.
    pub from: Source,
    /// Output directory (default `DIR/stress`, or `STATE.stress/` beside a state).
    pub out: Option<PathBuf>,
    /// Analyse the state as it is, no ejection.
    pub state_only: bool,
    /// Every numerical setting.
    pub spec: StressSpec,
    /// Worker threads (0: all cores).
    pub threads: usize,
    /// No progress lines.
    pub quiet: bool,
}

/// One re-simulated ejection.
#[derive(Debug, Clone, PartialEq)]
struct Job {
    /// Directory name under `snapshots/`.
    name: String,
    /// The starting state.
    start: PathBuf,
    /// Shift.
    delta: f64,
    /// Which ejection of its run this is (1 from a prepared state).
    ejection: u32,
}

/// The header of a snapshot index.
const INDEX_HEADER: &str = "boundary,time_since_shift,step,force_e,velocity_e,displacement_e";

/// A kept state.
#[derive(Debug, Clone, PartialEq)]
struct Snap {
    boundary: Boundary,
    step: u64,
    /// The sample at the boundary (`None` before the shift).
    sample: Option<Sample>,
    sys: System,
}

/// A fingerprint of the scenario a snapshot was made with (FNV-1a of its TOML).
fn fingerprint(sc: &Scenario) -> String {
    let text = toml::to_string(sc).unwrap_or_default();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The sample `protocol::run` records at an observation, with the same
/// arithmetic (force, velocity and displacement along the heading).
fn sample(sys: &System, t0: f64, x0: [f64; 2], ejected: &[usize]) -> Sample {
    let c = sys.cruiser.as_ref().expect("an ejection has a cruiser");
    let h = c.heading;
    let along = |v: [f64; 2]| v[0] * h[0] + v[1] * h[1];
    Sample {
        t: sys.time - t0,
        velocity: along(c.vel),
        displacement: along([c.pos[0] - x0[0], c.pos[1] - x0[1]]),
        ejected_touching: ejected
            .iter()
            .filter(|&&i| crate::protocol::run::touches_cruiser(sys, i))
            .count(),
        force: along(c.force),
    }
}

/// Re-simulate one ejection from `start` and keep the state at every boundary
/// (in [`Boundary::ALL`] order), plus the number of particles ejected.
fn simulate_ejection(
    sc: &Scenario,
    start: System,
    delta: f64,
) -> Result<(Vec<Snap>, usize), ProtocolError> {
    let x0 = start
        .cruiser
        .as_ref()
        .ok_or_else(|| ProtocolError::Setup("the state has no cruiser to eject with".into()))?
        .pos;
    let mut snaps = vec![Snap {
        boundary: Boundary::BeforeShift,
        step: 0,
        sample: None,
        sys: start.clone(),
    }];
    let mut sys = start;
    let ids = ejection::shift_pocketed(&mut sys, delta);
    let ejected: Vec<usize> = (0..sys.particles.len())
        .filter(|&i| ids.contains(&sys.particles.id[i]))
        .collect();
    let mut sim = crate::protocol::simulation(sc, sys)?;
    let t0 = sim.sys.time;
    // The run's own settings and observer stride (chunking never changes the
    // bits, but nothing is left to chance).
    let mut settings = crate::protocol::relax_settings(sc);
    settings.stride = crate::io::dump::EjectionTrajectory::observer_stride(
        sc.output.series_stride,
        sc.output.trajectory_stride,
    );
    let stride = sc.output.series_stride;
    let mut watch = PhaseWatch::new(sc.output.phase_rule);
    let rep = relax::relax(&mut sim, &settings, &mut |s, k| {
        if !k.is_multiple_of(stride) {
            return;
        }
        let smp = sample(&s.sys, t0, x0, &ejected);
        let keep = |b: Boundary, snaps: &mut Vec<Snap>| {
            snaps.push(Snap {
                boundary: b,
                step: k,
                sample: Some(smp),
                sys: s.sys.clone(),
            })
        };
        if k == 0 {
            keep(Boundary::AfterShift, &mut snaps);
        }
        let crossed = watch.push(&smp);
        if crossed.end_i {
            keep(Boundary::EndPhaseI, &mut snaps);
        }
        if crossed.end_ii {
            keep(Boundary::EndPhaseII, &mut snaps);
        }
    })
    .map_err(|cause| ProtocolError::BlowUp {
        stage: format!("re-simulated ejection (delta {delta})"),
        cause,
    })?;
    let relaxed_sample = sample(&sim.sys, t0, x0, &ejected);
    let relaxed = Snap {
        boundary: Boundary::Relaxed,
        step: rep.steps,
        sample: Some(relaxed_sample),
        sys: sim.sys,
    };
    // A boundary that never came is the relaxed state (as `phases::detect` puts
    // it at the end of the series).
    for b in [Boundary::EndPhaseI, Boundary::EndPhaseII] {
        if !snaps.iter().any(|s| s.boundary == b) {
            snaps.push(Snap {
                boundary: b,
                ..relaxed.clone()
            });
        }
    }
    snaps.push(relaxed);
    snaps.sort_by_key(|s| s.boundary);
    Ok((snaps, ids.len()))
}

/// Write the snapshots of `job` (states first, the index last: its presence
/// marks the ejection done).
fn write_snapshots(dir: &Path, job: &Job, sc: &Scenario, snaps: &[Snap], n: usize) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| dir.display().to_string())?;
    let mut idx = String::new();
    let _ = writeln!(idx, "# source = {}", job.start.display());
    let _ = writeln!(idx, "# delta = {}", job.delta);
    let _ = writeln!(idx, "# ejection = {}", job.ejection);
    let _ = writeln!(idx, "# ejected = {n}");
    let _ = writeln!(idx, "# scenario = {}", fingerprint(sc));
    idx.push_str(INDEX_HEADER);
    idx.push('\n');
    for s in snaps {
        state_file::write(&s.sys, &dir.join(format!("{}.csv", s.boundary.name())))?;
        let (t, f, v, d) = s.sample.map_or((0.0, f64::NAN, f64::NAN, 0.0), |x| {
            (x.t, x.force, x.velocity, x.displacement)
        });
        let num = |x: f64| {
            if x.is_finite() {
                x.to_string()
            } else {
                String::new()
            }
        };
        let _ = writeln!(
            idx,
            "{},{},{},{},{},{}",
            s.boundary.name(),
            t,
            s.step,
            num(f),
            num(v),
            d
        );
    }
    let p = dir.join("index.csv");
    atomic_write(&p, idx.as_bytes()).with_context(|| p.display().to_string())?;
    Ok(())
}

/// One row of an index: time since the shift and the cruiser's velocity along
/// `e` (none before the shift).
#[derive(Debug, Clone, Copy, PartialEq)]
struct IndexRow {
    t: f64,
    velocity: Option<f64>,
}

/// The rows of a finished index (one per boundary) and the number ejected.
type Index = (Vec<(Boundary, IndexRow)>, usize);

/// A finished snapshot directory: its index rows and the number ejected, or
/// `None` if it is not complete. An index made with another scenario is an error.
fn read_index(dir: &Path, sc: &Scenario) -> Result<Option<Index>> {
    let p = dir.join("index.csv");
    let Ok(text) = std::fs::read_to_string(&p) else {
        return Ok(None);
    };
    let mut rows = Vec::new();
    let mut n = 0;
    for line in text.lines() {
        if let Some(v) = line.strip_prefix("# ejected = ") {
            n = v.trim().parse().unwrap_or(0);
        }
        if let Some(v) = line.strip_prefix("# scenario = ") {
            if v.trim() != fingerprint(sc) {
                bail!(
                    "{}: these snapshots were made with another scenario; delete {} or choose another --out",
                    p.display(),
                    dir.display()
                );
            }
        }
        if line.starts_with('#') || line == INDEX_HEADER {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let b = f.first().and_then(|s| Boundary::parse(s));
        let (Some(b), Some(t)) = (b, f.get(1).and_then(|s| s.parse().ok())) else {
            bail!("{}: bad row `{line}`", p.display());
        };
        let opt = |k: usize| f.get(k).and_then(|s| s.parse().ok());
        rows.push((
            b,
            IndexRow {
                t,
                velocity: opt(4),
            },
        ));
    }
    if rows.iter().map(|r| r.0).collect::<Vec<_>>() != Boundary::ALL {
        return Ok(None);
    }
    Ok(Some((rows, n)))
}

/// The jobs of an output directory.
fn discover(dir: &Path, sc: &Scenario, from: Source, deltas: &[f64]) -> Vec<Job> {
    let mut jobs = Vec::new();
    for k in 0..sc.protocol.configurations {
        for &d in deltas {
            if matches!(from, Source::Latest | Source::Both) {
                let rd = layout::run_dir(dir, k, d);
                let latest = std::fs::read_dir(&rd)
                    .into_iter()
                    .flatten()
                    .flatten()
                    .filter_map(|e| {
                        let name = e.file_name().to_string_lossy().into_owned();
                        name.strip_prefix("state_")?
                            .strip_suffix(".csv")?
                            .parse::<u32>()
                            .ok()
                    })
                    .max();
                if let Some(n) = latest {
                    if !layout::run_failure_path(dir, k, d).exists() {
                        jobs.push(Job {
                            name: format!("c{k:03}_d{d}_e{:03}", n + 1),
                            start: rd.join(format!("state_{n:03}.csv")),
                            delta: d,
                            ejection: n + 1,
                        });
                    }
                }
            }
            if matches!(from, Source::Prepared | Source::Both) {
                let p = layout::prepared_path(dir, k);
                if p.exists() {
                    jobs.push(Job {
                        name: format!("c{k:03}_d{d}_e001"),
                        start: p,
                        delta: d,
                        ejection: 1,
                    });
                }
            }
        }
    }
    jobs.sort_by(|a, b| a.delta.total_cmp(&b.delta).then(a.name.cmp(&b.name)));
    jobs.dedup_by(|a, b| a.name == b.name);
    jobs
}

/// The scenario of a state file: `--scenario`, else the `scenario.toml` of the
/// output directory the state lies in (`prepared/` or `runs/cKKK_dD/`), else the
/// paper's.
fn state_scenario(state: &Path, arg: Option<&str>) -> Result<(Scenario, String)> {
    if let Some(a) = arg {
        let p = Scenario::resolve(a);
        return Ok((Scenario::load(&p)?, p.display().to_string()));
    }
    let mut dir = state.parent();
    for _ in 0..3 {
        let Some(d) = dir else { break };
        let p = d.join("scenario.toml");
        if p.is_file() {
            return Ok((Scenario::load(&p)?, p.display().to_string()));
        }
        dir = d.parent();
    }
    Ok((Scenario::default(), "the paper's defaults".into()))
}

/// Node values of a field for a map: `None` outside the box.
fn field_values(f: &StressField, q: Quantity) -> Vec<Option<f64>> {
    f.sigma
        .iter()
        .zip(&f.inside)
        .map(|(t, &inside)| inside.then(|| q(t)))
        .collect()
}

/// Node values of a mean field: `None` where no snapshot had the node in the box.
fn mean_values(m: &MeanField, q: Quantity) -> Vec<Option<f64>> {
    m.sigma
        .iter()
        .zip(&m.count)
        .map(|(t, &c)| (c > 0).then(|| q(t)))
        .collect()
}

/// A scalar of a tensor that a map shows.
type Quantity = fn(&Tensor2) -> f64;

fn pressure(t: &Tensor2) -> f64 {
    t.pressure()
}

fn shear(t: &Tensor2) -> f64 {
    t.shear()
}

/// The kernel, frame and units line of a figure.
fn note(spec: &StressSpec, frame: &str, what: &str) -> String {
    format!(
        "{frame}; {what}; Lucy cutoff {} d_s (std {:.2} d_s); stress in eps/d_s^2, compressive positive; colours 0.5-99.5 percentile per panel",
        spec.cutoff,
        spec.kernel().std_per_axis()
    )
}

/// What one ejection contributes to its delta's averages.
struct JobResult {
    job: Job,
    rows: Vec<(Boundary, IndexRow)>,
    ejected: usize,
    /// Per boundary: the cruiser-frame field, the surface load bins, the analysis
    /// (kept only for the example job).
    fields: Vec<StressField>,
    loads: Vec<Vec<LoadBin>>,
    stats: Vec<Stats>,
    example: Option<Vec<(System, SnapshotStress)>>,
}

/// Figures of one snapshot for the summary.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Stats {
    contacts: usize,
    /// Mean contact pressure over the accessible area, `tr W / (2 A)`.
    mean_pressure: f64,
    kinetic_ratio: f64,
    /// Contact force on the cruiser along its heading.
    cruiser_force_e: f64,
}

fn stats_of(sys: &System, st: &SnapshotStress) -> Stats {
    let fe = match (&sys.cruiser, &st.load) {
        (Some(c), Some(l)) => l.total[0] * c.heading[0] + l.total[1] * c.heading[1],
        _ => 0.0,
    };
    Stats {
        contacts: st.contacts.len(),
        mean_pressure: 0.5 * (st.virial.xx + st.virial.yy) / st.cells.accessible,
        kinetic_ratio: st.kinetic_ratio,
        cruiser_force_e: fe,
    }
}

/// Analyse the five snapshots of a finished job.
fn analyse_job(
    job: &Job,
    dir: &Path,
    sc: &Scenario,
    spec: &StressSpec,
    example: bool,
) -> Result<JobResult> {
    let (rows, ejected) = read_index(dir, sc)?
        .with_context(|| format!("{}: the snapshots are incomplete", dir.display()))?;
    let mut r = JobResult {
        job: job.clone(),
        rows,
        ejected,
        fields: Vec::new(),
        loads: Vec::new(),
        stats: Vec::new(),
        example: example.then(Vec::new),
    };
    for b in Boundary::ALL {
        let sys = state_file::read(&dir.join(format!("{}.csv", b.name())))?;
        let st = analyse(&sys, &sc.model, spec, example)?;
        r.stats.push(stats_of(&sys, &st));
        r.fields
            .push(st.cruiser.clone().context("the snapshot has no cruiser")?);
        r.loads
            .push(st.load.as_ref().map(|l| l.bins.clone()).unwrap_or_default());
        if let Some(ex) = &mut r.example {
            ex.push((sys, st));
        }
    }
    Ok(r)
}

/// The job whose chains and tables illustrate a delta: the first that ejected a
/// grain, the first job if every pocket was empty.
fn example_index(ejected: impl IntoIterator<Item = usize>) -> usize {
    ejected.into_iter().position(|n| n > 0).unwrap_or(0)
}

/// Write the per-delta outputs; returns the summary lines.
fn write_delta(
    out: &Path,
    delta: f64,
    results: &[JobResult],
    example: usize,
    spec: &StressSpec,
) -> Result<String> {
    let dd = out.join(format!("delta_{delta}"));
    let ex_dir = dd.join("example");
    std::fs::create_dir_all(&ex_dir).with_context(|| ex_dir.display().to_string())?;
    let first = &results[0];
    let grid = first.fields[0].grid;
    let mut means: Vec<FieldMean> = Boundary::ALL.iter().map(|_| FieldMean::new(grid)).collect();
    let mut loads: Vec<LoadMean> = first.loads.iter().map(|b| LoadMean::new(b)).collect();
    for r in results {
        for (k, f) in r.fields.iter().enumerate() {
            means[k].add(f).map_err(anyhow::Error::msg)?;
            loads[k].add(&r.loads[k]).map_err(anyhow::Error::msg)?;
        }
    }
    let shown = &results[example];
    let ex = shown
        .example
        .as_ref()
        .expect("the example job keeps its snapshots");
    let cruiser = ex[0].0.cruiser.clone().expect("an ejection has a cruiser");
    let n = results.len();
    let mean_fields: Vec<MeanField> = means.iter().map(FieldMean::mean).collect();
    for (k, b) in Boundary::ALL.iter().enumerate() {
        let p = dd.join(format!("field_{}.csv", b.name()));
        let comment = format!(
            "mean over {n} ejection(s) at delta {delta}, {}; cruiser frame (xi right of the heading, eta along it); Lucy cutoff {}",
            b.label(),
            spec.cutoff
        );
        atomic_write(
            &p,
            stress_csv::mean_field_csv(&mean_fields[k], &comment).as_bytes(),
        )
        .with_context(|| p.display().to_string())?;
    }
    // Mean cruiser-frame maps.
    let cframe = Frame::cruiser(&cruiser);
    let solid = stress_maps::cruiser_polygon(&cruiser, &cframe);
    let extent = stress_maps::grid_extent(&grid);
    for (name, q, label) in [
        ("pressure", pressure as Quantity, "pressure"),
        ("shear", shear as Quantity, "shear stress"),
    ] {
        let panels = Boundary::ALL
            .iter()
            .enumerate()
            .map(|(k, b)| Panel {
                title: b.label().into(),
                extent,
                heat: Some((grid, mean_values(&mean_fields[k], q))),
                solids: vec![solid.clone()],
                outlines: vec![],
                chains: vec![],
            })
            .collect();
        let fig = MapFigure {
            title: format!(
                "{label} around the cruiser, delta = {delta}, mean over {n} ejection(s)"
            ),
            note: note(
                spec,
                "cruiser frame, heading up",
                "grey: never inside the box",
            ),
            panels,
            panel_px: 340,
        };
        stress_maps::write_both(&fig, &dd.join(name))?;
    }
    // The example: chains in the cruiser frame, pressure in the lab frame.
    let chain_panels = ex
        .iter()
        .zip(Boundary::ALL)
        .map(|((sys, st), b)| {
            let f = Frame::cruiser(sys.cruiser.as_ref().expect("cruiser"));
            Panel {
                title: b.label().into(),
                extent,
                heat: None,
                solids: vec![stress_maps::cruiser_polygon(
                    sys.cruiser.as_ref().expect("cruiser"),
                    &f,
                )],
                outlines: vec![stress_maps::box_polygon(&sys.sim_box, &f)],
                chains: stress_maps::chains(&st.contacts, &f),
            }
        })
        .collect();
    let fig = MapFigure {
        title: format!(
            "force chains, delta = {delta}, ejection {} of {} ({} ejected)",
            shown.job.ejection, shown.job.name, shown.ejected
        ),
        note: "cruiser frame, heading up; every contact along its branch vector, width by force over the panel's mean force".into(),
        panels: chain_panels,
        panel_px: 480,
    };
    stress_maps::write_both(&fig, &dd.join("chains"))?;
    let lab_panels = ex
        .iter()
        .zip(Boundary::ALL)
        .map(|((sys, st), b)| {
            let f = st.lab.as_ref().expect("the example has its lab field");
            Panel {
                title: b.label().into(),
                extent: stress_maps::grid_extent(&f.grid),
                heat: Some((f.grid, field_values(f, pressure))),
                solids: vec![stress_maps::cruiser_polygon(
                    sys.cruiser.as_ref().expect("cruiser"),
                    &Frame::lab(),
                )],
                outlines: vec![stress_maps::box_polygon(&sys.sim_box, &Frame::lab())],
                chains: vec![],
            }
        })
        .collect();
    let fig = MapFigure {
        title: format!(
            "pressure, delta = {delta}, ejection {} of {}",
            shown.job.ejection, shown.job.name
        ),
        note: note(spec, "lab frame", "grey: outside the box"),
        panels: lab_panels,
        panel_px: 340,
    };
    stress_maps::write_both(&fig, &ex_dir.join("lab_pressure"))?;
    for ((sys, st), b) in ex.iter().zip(Boundary::ALL) {
        let w = |name: &str, text: String| {
            let p = ex_dir.join(format!("{name}_{}.csv", b.name()));
            atomic_write(&p, text.as_bytes()).with_context(|| p.display().to_string())
        };
        w("particles", stress_csv::particles_csv(sys, &st.particles))?;
        w("contacts", stress_csv::contacts_csv(sys, &st.contacts))?;
        if let Some(f) = &st.cruiser {
            w("field_cruiser", stress_csv::field_csv(f))?;
        }
    }
    // Surface load.
    let load_sets: Vec<(String, Vec<LoadBin>)> = Boundary::ALL
        .iter()
        .zip(&loads)
        .map(|(b, l)| (b.label().to_string(), l.mean()))
        .collect();
    let rows: Vec<(&str, &[LoadBin])> = Boundary::ALL
        .iter()
        .zip(&load_sets)
        .map(|(b, s)| (b.name(), &s.1[..]))
        .collect();
    let p = dd.join("surface_load.csv");
    atomic_write(&p, stress_csv::load_csv(&rows).as_bytes())
        .with_context(|| p.display().to_string())?;
    crate::io::load_plot::load_plot(
        &load_sets,
        &format!("cruiser surface load, delta = {delta}, mean over {n} ejection(s)"),
        &dd.join("surface_load.svg"),
    )
    .map_err(|e| anyhow::anyhow!("{}: {e}", dd.join("surface_load.svg").display()))?;

    let mut s = String::new();
    let _ = writeln!(
        s,
        "delta {delta}: {n} ejection(s) averaged, mean particles ejected {:.2} ({} with an empty pocket); maps in {}",
        results.iter().map(|r| r.ejected as f64).sum::<f64>() / n as f64,
        results.iter().filter(|r| r.ejected == 0).count(),
        dd.display()
    );
    let _ = writeln!(
        s,
        "  boundary        t since shift  velocity_e  contacts  mean pressure  cruiser force_e  kinetic/virial"
    );
    for (k, b) in Boundary::ALL.iter().enumerate() {
        let m = |f: &dyn Fn(&JobResult) -> f64| results.iter().map(f).sum::<f64>() / n as f64;
        let _ = writeln!(
            s,
            "  {:<15} {:>13.2} {:>11.3e} {:>9.0} {:>14.4e} {:>16.4e} {:>15.3e}",
            b.name(),
            m(&|r| r.rows[k].1.t),
            m(&|r| r.rows[k].1.velocity.unwrap_or(0.0)),
            m(&|r| r.stats[k].contacts as f64),
            m(&|r| r.stats[k].mean_pressure),
            m(&|r| r.stats[k].cruiser_force_e),
            m(&|r| r.stats[k].kinetic_ratio),
        );
    }
    Ok(s)
}

/// Analyse a state as it is: tables, fields and maps in `out`.
fn state_only(sys: &System, sc: &Scenario, spec: &StressSpec, out: &Path) -> Result<String> {
    std::fs::create_dir_all(out).with_context(|| out.display().to_string())?;
    let st = analyse(sys, &sc.model, spec, true)?;
    let w = |name: &str, text: String| {
        let p = out.join(name);
        atomic_write(&p, text.as_bytes()).with_context(|| p.display().to_string())
    };
    w(
        "particles.csv",
        stress_csv::particles_csv(sys, &st.particles),
    )?;
    w("contacts.csv", stress_csv::contacts_csv(sys, &st.contacts))?;
    let lab = st.lab.as_ref().expect("asked for the lab field");
    w("field_lab.csv", stress_csv::field_csv(lab))?;
    let mut frames = vec![("lab", Frame::lab(), lab)];
    if let (Some(c), Some(f)) = (&sys.cruiser, &st.cruiser) {
        w("field_cruiser.csv", stress_csv::field_csv(f))?;
        frames.push(("cruiser", Frame::cruiser(c), f));
        if let Some(l) = &st.load {
            w(
                "surface_load.csv",
                stress_csv::load_csv(&[("state", &l.bins)]),
            )?;
            crate::io::load_plot::load_plot(
                &[("state".into(), l.bins.clone())],
                "cruiser surface load",
                &out.join("surface_load.svg"),
            )
            .map_err(|e| anyhow::anyhow!("{}: {e}", out.join("surface_load.svg").display()))?;
        }
    }
    for (name, frame, f) in frames {
        let extent = stress_maps::grid_extent(&f.grid);
        let solids: Vec<_> = sys
            .cruiser
            .iter()
            .map(|c| stress_maps::cruiser_polygon(c, &frame))
            .collect();
        let outlines = vec![stress_maps::box_polygon(&sys.sim_box, &frame)];
        let panel = |title: &str,
                     heat: Option<(crate::analysis::stress::field::Grid, Vec<Option<f64>>)>,
                     chains: Vec<stress_maps::Chain>| Panel {
            title: title.into(),
            extent,
            heat,
            solids: solids.clone(),
            outlines: outlines.clone(),
            chains,
        };
        let fig = MapFigure {
            title: format!("stress of {} at t = {}", name, sys.time),
            note: note(
                spec,
                if name == "lab" {
                    "lab frame"
                } else {
                    "cruiser frame, heading up"
                },
                "grey: outside the box",
            ),
            panels: vec![
                panel(
                    "pressure",
                    Some((f.grid, field_values(f, pressure))),
                    vec![],
                ),
                panel(
                    "shear stress",
                    Some((f.grid, field_values(f, shear))),
                    vec![],
                ),
                panel(
                    "force chains",
                    None,
                    stress_maps::chains(&st.contacts, &frame),
                ),
            ],
            panel_px: 340,
        };
        stress_maps::write_both(&fig, &out.join(name))?;
    }
    let s = stats_of(sys, &st);
    Ok(format!(
        "{} contacts, mean contact pressure {:.4e} over the accessible area {:.2} ({:.1}% of it in cells), kinetic/virial {:.3e}; results in {}\n",
        s.contacts,
        s.mean_pressure,
        st.cells.accessible,
        100.0 * st.cells.owned / st.cells.accessible,
        s.kinetic_ratio,
        out.display()
    ))
}

/// Run the `stress` command; returns the summary it also writes to `SUMMARY.txt`.
pub fn run(args: &StressArgs) -> Result<String> {
    args.spec.validate().map_err(anyhow::Error::msg)?;
    let (sc, jobs, out, origin) = if args.input.is_dir() {
        let p = args.input.join("scenario.toml");
        if !p.is_file() {
            bail!(
                "{} is not an output directory of `cruiser scenario` (no scenario.toml) nor a state file",
                args.input.display()
            );
        }
        if args.state_only {
            bail!("--state-only takes a state file, not a directory");
        }
        let sc = Scenario::load(&p)?;
        let deltas = args
            .deltas
            .clone()
            .unwrap_or_else(|| sc.protocol.deltas.clone());
        let jobs = discover(&args.input, &sc, args.from, &deltas);
        if jobs.is_empty() {
            bail!(
                "{}: no starting state found (from {:?}: runs/cKKK_dD/state_NNN.csv or prepared/config_KKK.csv for deltas {deltas:?})",
                args.input.display(),
                args.from
            );
        }
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| args.input.join("stress"));
        (sc, jobs, out, p.display().to_string())
    } else {
        let (sc, origin) = state_scenario(&args.input, args.scenario.as_deref())?;
        let stem = args
            .input
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "state".into());
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| args.input.with_file_name(format!("{stem}.stress")));
        if args.state_only {
            if sc.model.friction.is_on() {
                return Err(StressError::Frictional.into());
            }
            let sys = state_file::read(&args.input)?;
            let text = state_only(&sys, &sc, &args.spec, &out)?;
            let text = format!("{}: scenario from {origin}\n{text}", args.input.display());
            atomic_write(&out.join("SUMMARY.txt"), text.as_bytes())?;
            return Ok(text);
        }
        let deltas = args
            .deltas
            .clone()
            .unwrap_or_else(|| sc.protocol.deltas.clone());
        let jobs = deltas
            .iter()
            .map(|&d| Job {
                name: format!("{stem}_d{d}"),
                start: args.input.clone(),
                delta: d,
                ejection: 1,
            })
            .collect();
        (sc, jobs, out, origin)
    };
    if sc.model.friction.is_on() {
        return Err(StressError::Frictional.into());
    }
    if let Some(d) = args
        .deltas
        .iter()
        .flatten()
        .find(|d| !(d.is_finite() && **d >= 0.0))
    {
        bail!("--deltas: {d} is out of range: a shift delta must be >= 0");
    }
    let snap_dir = |j: &Job| out.join("snapshots").join(&j.name);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .context("thread pool")?;
    let t = std::time::Instant::now();
    // 1. Re-simulate what is not on disk yet, one job per thread.
    let todo: Vec<&Job> = jobs
        .iter()
        .map(|j| Ok((j, read_index(&snap_dir(j), &sc)?.is_some())))
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .filter(|(_, done)| !done)
        .map(|(j, _)| j)
        .collect();
    let reused = jobs.len() - todo.len();
    if !args.quiet {
        eprintln!(
            "stress: {} ejection(s) from {}, {} already simulated, scenario from {origin}; output {}",
            jobs.len(),
            args.input.display(),
            reused,
            out.display()
        );
    }
    pool.install(|| {
        todo.par_iter()
            .with_max_len(1)
            .map(|j| -> Result<()> {
                let start = state_file::read(&j.start)?;
                let tj = std::time::Instant::now();
                let (snaps, n) = simulate_ejection(&sc, start, j.delta)
                    .with_context(|| format!("{} (from {})", j.name, j.start.display()))?;
                write_snapshots(&snap_dir(j), j, &sc, &snaps, n)?;
                if !args.quiet {
                    eprintln!(
                        "  {}: {} ejected, relaxed after {} steps, {:.1} s",
                        j.name,
                        n,
                        snaps[4].step,
                        tj.elapsed().as_secs_f64()
                    );
                }
                Ok(())
            })
            .collect::<Result<Vec<()>>>()
    })?;
    let sim_time = t.elapsed().as_secs_f64();
    // 2. Analyse per delta.
    let mut text = format!(
        "stress of {} (scenario from {origin}): {} ejection(s), {} re-simulated in {:.1} s, {} reused\n",
        args.input.display(),
        jobs.len(),
        todo.len(),
        sim_time,
        reused
    );
    let mut deltas: Vec<f64> = jobs.iter().map(|j| j.delta).collect();
    deltas.dedup();
    for d in deltas {
        let of_delta: Vec<&Job> = jobs.iter().filter(|j| j.delta == d).collect();
        // An empty pocket's chains show nothing of an ejection, so the example is
        // the first ejection that ejected a grain (the first if none did), chosen
        // from the snapshot indexes before the analysis.
        let ejected = of_delta
            .iter()
            .map(|j| Ok(read_index(&snap_dir(j), &sc)?.map_or(0, |(_, n)| n)))
            .collect::<Result<Vec<usize>>>()?;
        let ex = example_index(ejected);
        let results: Vec<JobResult> = pool.install(|| {
            of_delta
                .par_iter()
                .enumerate()
                .map(|(k, j)| analyse_job(j, &snap_dir(j), &sc, &args.spec, k == ex))
                .collect::<Result<Vec<_>>>()
        })?;
        text.push_str(&write_delta(&out, d, &results, ex, &args.spec)?);
    }
    let _ = writeln!(
        text,
        "total {:.1} s; cells: pixel {} d_s, cap {} d_s; fields: Lucy cutoff {} d_s, spacing {} d_s, cruiser window +-{} R",
        t.elapsed().as_secs_f64(),
        args.spec.cells.pixel,
        args.spec.cells.cap,
        args.spec.cutoff,
        args.spec.spacing,
        args.spec.window
    );
    atomic_write(&out.join("SUMMARY.txt"), text.as_bytes())?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::example_index;

    #[test]
    fn the_example_is_the_first_ejection_that_ejected_a_grain() {
        assert_eq!(example_index([0, 0, 3, 1]), 2);
        assert_eq!(example_index([2, 0]), 0);
        // Every pocket empty: the first ejection, so a delta always has its example.
        assert_eq!(example_index([0, 0, 0]), 0);
    }
}
