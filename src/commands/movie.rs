//! `cruiser movie RUN_DIR|TRAJECTORY OUT.gif|OUT.mp4`: one ejection as a movie.
//!
//! The sources, in order of preference:
//! - a trajectory dump (`runs/cKKK_dD/trajectory_NNN.dump`, written with
//!   `output.trajectory_stride > 0`, or any such dump given directly): its frames;
//! - a run directory without a dump for ejection 1: ejection 1 re-simulated from
//!   the prepared packing (`protocol::replay`), bit for bit the recorded one,
//!   for as long as the movie lasts. Later ejections need a dump (only the
//!   latest state of a run is kept).
//!
//! The scenario comes from the campaign's `scenario.toml` two levels above the
//! run directory (or `--scenario`); the phases from the ejection's summary row
//! (`ejection_NNN.csv`), else from the frames' cruiser velocity.

use crate::analysis::ensemble::EjectionSummary;
use crate::analysis::phases::{self, PhaseRule, Sample};
use crate::io::dump;
use crate::io::movie::{self, MovieFrame, MovieOptions};
use crate::io::scenario::Scenario;
use crate::io::state_file;
use crate::model::cruiser::{Cruiser, Notch};
use crate::model::particles::Particles;
use crate::model::system::System;
use crate::model::walls::SimBox;
use crate::protocol::layout;
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// The command line of `movie`.
#[derive(Debug, Clone, clap::Args)]
pub struct MovieArgs {
    /// A run directory (runs/cKKK_dDELTA) or a trajectory dump.
    pub source: PathBuf,
    /// The movie, `.gif` (or `.mp4` if ffmpeg is on the PATH).
    pub out: PathBuf,
    /// Number of frames (at most).
    #[arg(long, default_value_t = 300)]
    pub frames: usize,
    /// Frame width in pixels.
    #[arg(long, default_value_t = 600)]
    pub width: u32,
    /// Frames per second.
    #[arg(long, default_value_t = 25)]
    pub fps: u32,
    /// Which ejection of a run directory (only 1 without a trajectory dump).
    #[arg(long, default_value_t = 1)]
    pub ejection: u32,
    /// End at this time since the shift (default: 3x the end of phase II, at least 20).
    #[arg(long)]
    pub until: Option<f64>,
    /// Draw the force chains (re-simulated movies).
    #[arg(long)]
    pub forces: bool,
    /// Scenario file (default: the campaign's scenario.toml).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
}

/// `cKKK_dD` -> `(KKK, D)`.
fn parse_run_name(dir: &Path) -> Option<(u32, f64)> {
    let name = dir.file_name()?.to_string_lossy().into_owned();
    let (c, d) = name.strip_prefix('c')?.split_once("_d")?;
    Some((c.parse().ok()?, d.parse().ok()?))
}

fn load_scenario(explicit: Option<&Path>, near: &Path) -> Result<Scenario> {
    let p = match explicit {
        Some(p) => p.to_path_buf(),
        None => near.join("scenario.toml"),
    };
    Scenario::load(&p).with_context(|| {
        format!(
            "{}: the movie needs the scenario (the campaign's scenario.toml, or --scenario FILE)",
            p.display()
        )
    })
}

fn summary_row(path: &Path) -> Option<EjectionSummary> {
    let t = std::fs::read_to_string(path).ok()?;
    t.lines().nth(1).and_then(EjectionSummary::parse)
}

/// Phases from the frames: the force rule on the velocity's slope (a dump has
/// no force unless written with forces), the contact rule on the grains shifted.
fn phases_from(frames: &[MovieFrame], ejected: &[u64], forces: Option<&[f64]>) -> Option<[f64; 2]> {
    let samples: Vec<Sample> = frames
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let idx: Vec<usize> = (0..f.sys.particles.len())
                .filter(|&i| ejected.contains(&f.sys.particles.id[i]))
                .collect();
            let next = frames.get(k + 1).map_or(f.velocity, |g| g.velocity);
            Sample {
                t: f.t,
                velocity: f.velocity,
                displacement: 0.0,
                ejected_touching: idx
                    .iter()
                    .filter(|&&i| crate::protocol::run::touches_cruiser(&f.sys, i))
                    .count(),
                force: forces.map_or(next - f.velocity, |fs| fs[k]),
            }
        })
        .collect();
    phases::detect(&samples, PhaseRule::Force).map(|p| [p.end_i, p.end_ii])
}

/// Frames of a trajectory dump (`id type x y ... radius vx vy [fx fy] flag`).
fn dump_frames(
    path: &Path,
    sc: &Scenario,
    max_frames: usize,
) -> Result<(Vec<MovieFrame>, Vec<u64>, Vec<f64>)> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).with_context(|| file.clone())?;
    let all = dump::read_frames(&text, &file)?;
    if all.is_empty() {
        bail!("{file}: no frames");
    }
    let col = |f: &dump::DumpFrame, name: &str| {
        f.column(name)
            .with_context(|| format!("{file}: the dump has no `{name}` column"))
    };
    let stride = all.len().div_ceil(max_frames.max(1));
    let mut frames = Vec::new();
    let mut ejected = Vec::new();
    let mut forces = Vec::new();
    let s0 = all[0].step;
    for f in all.iter().step_by(stride) {
        let (id, ty, x, y, r, vx, vy) = (
            col(f, "id")?,
            col(f, "type")?,
            col(f, "x")?,
            col(f, "y")?,
            col(f, "radius")?,
            col(f, "vx")?,
            col(f, "vy")?,
        );
        let (flag, fx, fy) = (f.column("flag"), f.column("fx"), f.column("fy"));
        let side = f.bounds.first().map_or(0.0, |b| b[1] - b[0]);
        if side.is_nan() || side <= 0.0 {
            bail!("{file}: step {}: bad box bounds", f.step);
        }
        let mut p = Particles::default();
        let mut cruiser = None;
        let mut force = 0.0;
        for row in &f.rows {
            let d = 2.0 * row[r];
            if row[ty] == 3.0 {
                let mut c = Cruiser::new(
                    [row[x], row[y]],
                    0.5 * d,
                    sc.cruiser.heading,
                    Notch {
                        width: sc.cruiser.notch_width,
                        depth: sc.cruiser.notch_depth,
                    },
                );
                c.vel = [row[vx], row[vy]];
                if let (Some(a), Some(b)) = (fx, fy) {
                    force = row[a] * c.heading[0] + row[b] * c.heading[1];
                }
                cruiser = Some(c);
                continue;
            }
            let pid = row[id] as u64;
            if frames.is_empty() && flag.is_some_and(|k| row[k] == 2.0) {
                ejected.push(pid);
            }
            p.push(pid, d, d * d, [row[x], row[y]], [row[vx], row[vy]]);
        }
        let Some(c) = cruiser else {
            bail!("{file}: step {}: no cruiser (type 3) in the frame", f.step);
        };
        let velocity = c.vel[0] * c.heading[0] + c.vel[1] * c.heading[1];
        let t = (f.step - s0) as f64 * sc.model.dt;
        forces.push(force);
        frames.push(MovieFrame {
            sys: System {
                sim_box: SimBox::new(side),
                particles: p,
                cruiser: Some(c),
                time: t,
            },
            t,
            velocity,
            chains: Vec::new(),
        });
    }
    let has_forces = all[0].column("fx").is_some();
    Ok((
        frames,
        ejected,
        if has_forces { forces } else { Vec::new() },
    ))
}

/// Make the movie; returns a one-line description of what was done.
pub fn run(a: &MovieArgs) -> Result<String> {
    let t_start = std::time::Instant::now();
    let src = &a.source;
    let (frames, ejected, phases, title, how) = if src.is_dir() {
        let (configuration, delta) = parse_run_name(src).with_context(|| {
            format!(
                "{}: not a run directory (runs/cKKK_dDELTA) nor a trajectory dump",
                src.display()
            )
        })?;
        let out = src
            .parent()
            .and_then(Path::parent)
            .with_context(|| format!("{}: no campaign directory above it", src.display()))?;
        let sc = load_scenario(a.scenario.as_deref(), out)?;
        let n = a.ejection.max(1);
        let row = summary_row(&src.join(format!("ejection_{n:03}.csv")));
        let phases = row.as_ref().map(|r| [r.phase_i_end, r.phase_ii_end]);
        let until = a.until.unwrap_or_else(|| {
            let ii = row.as_ref().map_or(20.0, |r| r.phase_ii_end);
            let cap = row.as_ref().map_or(f64::INFINITY, |r| r.relax_time);
            (3.0 * ii).max(20.0).min(cap)
        });
        let title = format!(
            "{} config {configuration} delta {delta} ejection {n}",
            sc.name
        );
        let dumpf = src.join(format!("trajectory_{n:03}.dump"));
        if dumpf.exists() {
            let (mut frames, ejected, forces) = dump_frames(&dumpf, &sc, usize::MAX)?;
            frames.retain(|f| f.t <= until + 1e-9);
            let phases = phases.or_else(|| {
                phases_from(
                    &frames,
                    &ejected,
                    (!forces.is_empty()).then_some(&forces[..]),
                )
            });
            let stride = frames.len().div_ceil(a.frames.max(1));
            let frames: Vec<MovieFrame> = frames.into_iter().step_by(stride.max(1)).collect();
            (
                frames,
                ejected,
                phases,
                title,
                format!("from {}", dumpf.display()),
            )
        } else if n == 1 {
            let prep = layout::prepared_path(out, configuration);
            let sys = state_file::read(&prep).with_context(|| {
                format!(
                    "{}: ejection 1 is re-simulated from the prepared packing, which is missing (the campaign keeps it in prepared/)",
                    prep.display()
                )
            })?;
            if sys.cruiser.is_none() {
                bail!("{}: the packing has no cruiser", prep.display());
            }
            let friction =
                std::fs::read_to_string(layout::prepared_friction_path(out, configuration)).ok();
            let steps = (until / sc.model.dt).round().max(1.0) as u64;
            // Frames at t = 0, every, 2 every, ...: at most `frames` of them.
            let every = steps
                .div_ceil(a.frames.saturating_sub(1).max(1) as u64)
                .max(1);
            let (ids, shots) = crate::protocol::replay::first_ejection(
                &sc,
                &sys,
                friction.as_deref(),
                delta,
                steps,
                every,
                a.forces,
            )?;
            let forces: Vec<f64> = shots.iter().map(|s| s.force).collect();
            let frames: Vec<MovieFrame> = shots
                .into_iter()
                .map(|s| MovieFrame {
                    sys: s.sys,
                    t: s.t,
                    velocity: s.velocity,
                    chains: s.chains,
                })
                .collect();
            let phases = phases.or_else(|| phases_from(&frames, &ids, Some(&forces)));
            (
                frames,
                ids,
                phases,
                title,
                format!("re-simulated from {}", prep.display()),
            )
        } else {
            bail!(
                "{}: ejection {n} has no trajectory ({} is missing: the campaign ran with output.trajectory_stride = 0) and only ejection 1 can be re-simulated (from the prepared packing); use --ejection 1, or rerun the campaign with output.trajectory_stride > 0",
                src.display(),
                dumpf.display()
            );
        }
    } else if src.is_file() {
        let near = src
            .parent()
            .and_then(Path::parent)
            .and_then(Path::parent)
            .unwrap_or(Path::new("."));
        let sc = load_scenario(a.scenario.as_deref(), near)?;
        let (mut frames, ejected, forces) = dump_frames(src, &sc, usize::MAX)?;
        if let Some(u) = a.until {
            frames.retain(|f| f.t <= u + 1e-9);
        }
        let n: Option<u32> = src.file_stem().and_then(|s| {
            s.to_string_lossy()
                .strip_prefix("trajectory_")
                .and_then(|n| n.parse().ok())
        });
        let row = n.and_then(|n| summary_row(&src.with_file_name(format!("ejection_{n:03}.csv"))));
        let phases = row.map(|r| [r.phase_i_end, r.phase_ii_end]).or_else(|| {
            phases_from(
                &frames,
                &ejected,
                (!forces.is_empty()).then_some(&forces[..]),
            )
        });
        let stride = frames.len().div_ceil(a.frames.max(1));
        let frames: Vec<MovieFrame> = frames.into_iter().step_by(stride.max(1)).collect();
        (
            frames,
            ejected,
            phases,
            format!("{} {}", sc.name, src.display()),
            format!("from {}", src.display()),
        )
    } else {
        bail!(
            "{}: no such run directory or trajectory dump",
            src.display()
        );
    };
    let t_end = frames.last().map_or(1.0, |f| f.t).max(1e-9);
    let o = MovieOptions {
        width: a.width,
        fps: a.fps,
        ejected: ejected.clone(),
        phases,
        t_end,
        title,
    };
    let t_sim = t_start.elapsed().as_secs_f64();
    movie::write_movie(&a.out, &frames, &o)?;
    Ok(format!(
        "{}: {} frames, t = 0 .. {:.1} ({how}; {} grains ejected; phases {}), {:.1} s ({:.1} s of it before drawing)",
        a.out.display(),
        frames.len(),
        t_end,
        ejected.len(),
        phases.map_or("unknown".to_string(), |p| format!("I to {:.1}, II to {:.1}", p[0], p[1])),
        t_start.elapsed().as_secs_f64(),
        t_sim
    ))
}
