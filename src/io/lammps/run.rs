//! Running `lmp` on an export and reading its dump back.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::error::{LammpsError, LMP_ENV};
use super::export::{export_state, DumpSchedule, Export, DATA_FILE, DUMP_FILE, INPUT_FILE};
use crate::model::params::ModelParams;
use crate::model::system::System;

/// Find the LAMMPS executable: `$CRUISER_LMP`, else `lmp` or `lmp_serial` on PATH.
pub fn find_lmp() -> Result<PathBuf, LammpsError> {
    if let Some(p) = std::env::var_os(LMP_ENV) {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(LammpsError::LammpsMissing {
                searched: format!("{LMP_ENV}={} does not exist", p.display()),
            })
        };
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    for dir in std::env::split_paths(&path) {
        for name in ["lmp", "lmp_serial"] {
            let c = dir.join(name);
            if c.is_file() {
                return Ok(c);
            }
        }
    }
    Err(LammpsError::LammpsMissing {
        searched: "`lmp`, `lmp_serial` on PATH".into(),
    })
}

/// One dumped frame, atoms in LAMMPS id order (index `k - 1` for atom `k`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Frame {
    /// Time step number.
    pub step: u64,
    /// Position x.
    pub x: Vec<f64>,
    /// Position y.
    pub y: Vec<f64>,
    /// Velocity x.
    pub vx: Vec<f64>,
    /// Velocity y.
    pub vy: Vec<f64>,
    /// Force x.
    pub fx: Vec<f64>,
    /// Force y.
    pub fy: Vec<f64>,
    /// Angular velocity (z), 0 in a dump without it.
    pub omega: Vec<f64>,
    /// Torque (z), 0 in a dump without it.
    pub torque: Vec<f64>,
}

/// Read a `dump custom id x y vx vy fx fy [omegaz tqz]` file.
pub fn parse_dump(text: &str) -> Result<Vec<Frame>, LammpsError> {
    let bad = |m: String| LammpsError::Parse(m);
    let mut frames = Vec::new();
    let mut lines = text.lines();
    while let Some(l) = lines.next() {
        if l.trim().is_empty() {
            continue;
        }
        if l.trim() != "ITEM: TIMESTEP" {
            return Err(bad(format!("expected ITEM: TIMESTEP, got {l:?}")));
        }
        let step: u64 = lines
            .next()
            .and_then(|s| s.trim().parse().ok())
            .ok_or_else(|| bad("bad timestep".into()))?;
        let mut n = 0usize;
        let spin;
        loop {
            let l = lines
                .next()
                .ok_or_else(|| bad(format!("truncated frame at step {step}")))?;
            if l.starts_with("ITEM: NUMBER OF ATOMS") {
                n = lines
                    .next()
                    .and_then(|s| s.trim().parse().ok())
                    .ok_or_else(|| bad("bad atom count".into()))?;
            } else if let Some(cols) = l.strip_prefix("ITEM: ATOMS") {
                let cols: Vec<&str> = cols.split_whitespace().collect();
                let base = ["id", "x", "y", "vx", "vy", "fx", "fy"];
                spin = if cols == base {
                    false
                } else if cols[..] == [&base[..], &["omegaz", "tqz"]].concat()[..] {
                    true
                } else {
                    return Err(bad(format!("unexpected columns {cols:?}")));
                };
                break;
            }
        }
        let mut f = Frame {
            step,
            x: vec![f64::NAN; n],
            y: vec![f64::NAN; n],
            vx: vec![f64::NAN; n],
            vy: vec![f64::NAN; n],
            fx: vec![f64::NAN; n],
            fy: vec![f64::NAN; n],
            omega: vec![0.0; n],
            torque: vec![0.0; n],
        };
        for _ in 0..n {
            let l = lines
                .next()
                .ok_or_else(|| bad(format!("truncated atoms at step {step}")))?;
            let mut it = l.split_whitespace();
            let id: usize = it
                .next()
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| bad(format!("bad id in {l:?}")))?;
            if id == 0 || id > n {
                return Err(bad(format!("atom id {id} out of 1..={n}")));
            }
            let mut v = [0.0; 8];
            for slot in &mut v[..if spin { 8 } else { 6 }] {
                *slot = it
                    .next()
                    .and_then(|s| s.parse().ok())
                    .ok_or_else(|| bad(format!("bad number in {l:?}")))?;
            }
            let k = id - 1;
            (f.x[k], f.y[k], f.vx[k], f.vy[k], f.fx[k], f.fy[k]) =
                (v[0], v[1], v[2], v[3], v[4], v[5]);
            (f.omega[k], f.torque[k]) = (v[6], v[7]);
        }
        frames.push(f);
    }
    Ok(frames)
}

/// A finished LAMMPS run: the export and the frames read back.
#[derive(Debug, Clone)]
pub struct LammpsRun {
    /// What was run.
    pub export: Export,
    /// The dumped frames, in step order.
    pub frames: Vec<Frame>,
    /// LAMMPS's screen output.
    pub log: String,
}

impl LammpsRun {
    /// `base` with particle and cruiser positions and velocities from `frame`
    /// (the cruiser keeps `base`'s notch).
    pub fn state_at(&self, base: &System, frame: &Frame) -> System {
        let mut s = base.clone();
        let order = s.particles.order_by_id();
        let p = &mut s.particles;
        for (k, &i) in order.iter().enumerate() {
            p.x[i] = frame.x[k];
            p.y[i] = frame.y[k];
            p.vx[i] = frame.vx[k];
            p.vy[i] = frame.vy[k];
            p.fx[i] = frame.fx[k];
            p.fy[i] = frame.fy[k];
        }
        let n = order.len();
        if let Some(c) = &mut s.cruiser {
            c.pos = [frame.x[n], frame.y[n]];
            c.vel = [frame.vx[n], frame.vy[n]];
            c.force = [frame.fx[n], frame.fy[n]];
        }
        s
    }
}

/// Export `sys`, run LAMMPS for `steps` steps in a fresh temporary directory and
/// read the dump. The directory is removed after a successful run, kept on failure.
pub fn run(
    sys: &System,
    model: &ModelParams,
    steps: u64,
    schedule: DumpSchedule,
) -> Result<LammpsRun, LammpsError> {
    run_state(sys, None, model, steps, schedule)
}

/// As [`run`], with the particles' initial angular velocities (see
/// [`export_state`]).
pub fn run_state(
    sys: &System,
    omega: Option<&[f64]>,
    model: &ModelParams,
    steps: u64,
    schedule: DumpSchedule,
) -> Result<LammpsRun, LammpsError> {
    let lmp = find_lmp()?;
    let export = export_state(sys, omega, model, steps, schedule)?;
    let dir = unique_dir();
    let io = |dir: &Path| {
        let d = dir.to_path_buf();
        move |source| LammpsError::Io {
            dir: d.clone(),
            source,
        }
    };
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    std::fs::write(dir.join(DATA_FILE), &export.data).map_err(io(&dir))?;
    std::fs::write(dir.join(INPUT_FILE), &export.input).map_err(io(&dir))?;
    let out = Command::new(&lmp)
        .args(["-in", INPUT_FILE, "-log", "log.lammps", "-nocite"])
        .current_dir(&dir)
        .output()
        .map_err(io(&dir))?;
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    if !out.status.success() || log.contains("ERROR") {
        let tail: Vec<&str> = log.lines().rev().take(15).collect();
        return Err(LammpsError::Failed {
            status: out.status.to_string(),
            dir,
            tail: tail.into_iter().rev().collect::<Vec<_>>().join("\n"),
        });
    }
    let text = std::fs::read_to_string(dir.join(DUMP_FILE)).map_err(io(&dir))?;
    let frames = parse_dump(&text)?;
    let want = schedule.steps(steps);
    let got: Vec<u64> = frames.iter().map(|f| f.step).collect();
    if got != want {
        return Err(LammpsError::Parse(format!(
            "dumped steps {got:?}, expected {want:?} (dir {})",
            dir.display()
        )));
    }
    let natoms = export.ids.len() + usize::from(sys.cruiser.is_some());
    if frames.iter().any(|f| f.x.len() != natoms) {
        return Err(LammpsError::Parse(format!(
            "atom count changed (lost atoms?), expected {natoms}"
        )));
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(LammpsRun {
        export,
        frames,
        log,
    })
}

fn unique_dir() -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    std::env::temp_dir().join(format!(
        "cruiser-lammps-{}-{}-{t}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ))
}
