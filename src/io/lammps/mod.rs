//! Cross-check against LAMMPS: export a state and the model as a LAMMPS input,
//! run `lmp`, read the trajectory back and compare it with our integrator.
//!
//! The export implements MODEL.md exactly with stock LAMMPS styles (checked
//! against the `pair_granular.cpp` / `fix_wall_gran.cpp` sources of the Debian
//! package version, 29 Sep 2021):
//!
//! - particles: `atom_style sphere`, one atom type per distinct diameter (and mass),
//!   `set type T mass m` with our `m_i` written exactly (shortest round-trip
//!   decimal), so `m = d^2` holds bit for bit (`density/disc 4/pi` would give it
//!   only to round-off: `4/pi * pi / 4` is not exactly 1 in floating point);
//! - particle pairs: `pair_style granular`, `hooke k_n eta_n0` with
//!   `k_n = eps / d_ij^2`, `eta_n0 = b`, `damping velocity`. In LAMMPS `hooke` is
//!   `F_ne = k_n delta` and `damping velocity` is `F_damp = -eta_n0 (v_ij . n)`
//!   (no effective mass: that is `mass_velocity`), `v_ij = v_i - v_j`,
//!   `n = (x_i - x_j)/r`: exactly our `[eps/d_ij^2 delta - b (v_ij . n)] n`.
//!   `tangential linear_nohistory 0 0` (zero tangential damping, `mu = 0`) makes the
//!   discs frictionless, so no torque ever acts and rotation stays zero;
//! - box walls: `fix wall/gran granular hooke k 0 ... damping velocity` per
//!   particle type, `xplane`/`yplane` at `+-L/2`. LAMMPS's wall overlap is
//!   `d_i/2 - h`, half of our image overlap `d_i - 2h`, so `k = 2 eps_W / d_i^2`
//!   (`4 eps / d_i^2` at the default `eps_W = 2 eps`); undamped;
//! - the cruiser, *without its notch*: one more atom type of radius `R` and mass
//!   `m_C`; pair coefficient `k = eps / d_iC^2`, `d_iC = d_i/2 + R`, no damping,
//!   with every particle type. A notched cruiser is exported as a plain disc and
//!   [`Export::notch_dropped`] says so: the comparison is only meaningful while no
//!   particle is where the notch would act ([`notch_would_matter`]);
//! - `fix gravity g vector 0 -1 0` (left out when `g = 0`), `fix nve/sphere disc`,
//!   `fix enforce2d`; velocity Verlet as ours, with the damping evaluated from the
//!   half-step velocities as ours;
//! - neighbours: `neighbor 0.3 bin`, `neigh_modify delay 0 every 1 check yes` (a
//!   rebuild as soon as any atom has moved half the skin: no contact is missed);
//! - output: `dump custom ... id x y vx vy fx fy omegaz tqz`, `format float %.17g`,
//!   `sort id`: positions read back bit for bit;
//! - friction ([`crate::engine::friction`], when some `mu > 0`): `tangential linear_history
//!   k_t x_gammat mu` on every pair coefficient and box wall, `k_t = kt_ratio k_n`
//!   (LAMMPS wants it absolute, per type pair; at a wall on LAMMPS's overlap scale,
//!   `kt_ratio 2 eps_W / d_i^2`, so the tangential displacement is the same),
//!   `x_gammat = gt_ratio` (LAMMPS multiplies it by the normal damping prefactor,
//!   which under `damping velocity` is `eta_n0 = b`: `gamma_t = gt_ratio b`, 0 at
//!   walls and the cruiser body), `mu`; `linear_nohistory 0 0` where `mu = 0`.
//!   Initial spins go to the data file's `Velocities` (`wz`); `nve/sphere disc` has
//!   `I = m r^2 / 2 = m d^2 / 8` as ours; a cruiser that does not rotate is
//!   integrated by `fix nve` (its omega stays 0). Both codes cap at `mu` times the
//!   total normal force (spring plus dashpot, no `limit_damping`), both rotate the
//!   history into the tangent plane keeping its length and rescale it on sliding.
//!   LAMMPS's lever arms and first (`setup`) evaluation are not ours: our law
//!   adopts them with `convention = "lammps"`
//!   ([`crate::model::friction::Convention::Lammps`]); in our default convention the
//!   trajectories differ beyond round-off ([`Export::convention_differs`]).
//!
//! Convention differences that remain (none acts in a well-posed scene):
//! - a centre that crosses a box wall: LAMMPS's `wall/gran` takes `|h|` and pushes
//!   it further out; ours keeps pushing it back in (see [`crate::model::walls::SimBox`]).
//!   The LAMMPS box is made one diameter larger than the walls so such an atom is
//!   not lost at once, but the trajectories then differ;
//! - LAMMPS computes no potential energy for `granular` or `wall/gran`; energies
//!   of LAMMPS frames are evaluated here with our own laws;
//! - LAMMPS sums forces in a different order (pairs in neighbour order, then walls,
//!   then gravity) and divides by the mass where we multiply by a cached `1/m`, so
//!   the trajectories agree to round-off at first and then separate at the rate
//!   of the dynamics' chaos.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::engine::candidates::Candidates;
use crate::engine::detection::brute_force::BruteForce;
use crate::engine::detection::detector::Detector;
use crate::engine::detection::native::VerletList;
use crate::engine::forces::{accumulate, Breakdown, Energies, LawContext};
use crate::engine::simulation::{BlowUp, Simulation};
use crate::model::cruiser::Cruiser;
use crate::model::friction::{ContactCounts, Convention};
use crate::model::params::ModelParams;
use crate::model::system::System;

/// Environment variable that overrides the `lmp` executable.
pub const LMP_ENV: &str = "CRUISER_LMP";

/// What can go wrong exporting, running or reading LAMMPS.
#[derive(Debug, thiserror::Error)]
pub enum LammpsError {
    /// No LAMMPS executable was found.
    #[error("LammpsMissing: no LAMMPS executable found ({searched}). Install the Debian package `lammps` (apt-get install -y lammps), which provides `lmp`, or set {LMP_ENV} to the binary")]
    LammpsMissing {
        /// What was looked for.
        searched: String,
    },
    /// File or process I/O.
    #[error("LAMMPS I/O in {dir}: {source}")]
    Io {
        /// Working directory.
        dir: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// `lmp` exited with an error.
    #[error("LAMMPS failed ({status}) in {dir} (kept for inspection); last output:\n{tail}")]
    Failed {
        /// Exit status.
        status: String,
        /// Working directory, left in place.
        dir: PathBuf,
        /// Last lines of its output.
        tail: String,
    },
    /// The dump could not be read.
    #[error("bad LAMMPS dump: {0}")]
    Parse(String),
    /// A state LAMMPS cannot represent, or a state that changed under us.
    #[error("cannot export to LAMMPS: {0}")]
    Unsupported(String),
    /// Our own run stopped.
    #[error("our simulation stopped: {0}")]
    Ours(#[from] BlowUp),
}

/// When LAMMPS writes a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DumpSchedule {
    /// Steps `0, n, 2n, ...`.
    Every(u64),
    /// Steps `0, 1..9, 10..90, 100..900, ...` (`logfreq(1,9,10)`).
    Log,
}

impl DumpSchedule {
    /// The dumped steps up to `steps`, in order.
    pub fn steps(&self, steps: u64) -> Vec<u64> {
        match *self {
            DumpSchedule::Every(n) => (0..=steps).step_by(n.max(1) as usize).collect(),
            DumpSchedule::Log => {
                let mut v = vec![0];
                let mut dec = 1;
                'outer: loop {
                    for k in 1..10 {
                        let s = k * dec;
                        if s > steps {
                            break 'outer;
                        }
                        v.push(s);
                    }
                    dec *= 10;
                }
                v
            }
        }
    }
}

/// One LAMMPS atom type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtomType {
    /// Diameter.
    pub d: f64,
    /// Mass.
    pub m: f64,
    /// Whether this type is the cruiser.
    pub cruiser: bool,
}

/// A state and model written as LAMMPS input.
#[derive(Debug, Clone, PartialEq)]
pub struct Export {
    /// The data file (`read_data data.cruiser`).
    pub data: String,
    /// The input script (reads `data.cruiser`, writes `dump.cruiser`).
    pub input: String,
    /// Atom types, index `t - 1` for LAMMPS type `t`.
    pub types: Vec<AtomType>,
    /// Our particle id of LAMMPS atom `k` is `ids[k - 1]`; the cruiser, if any, is
    /// atom `ids.len() + 1`.
    pub ids: Vec<u64>,
    /// The cruiser had a notch, exported as a plain disc.
    pub notch_dropped: bool,
    /// The model is frictional but uses our lever-arm convention
    /// ([`Convention::Contact`]), which LAMMPS cannot express: LAMMPS runs its
    /// own, so the trajectories differ beyond round-off (see the README).
    pub convention_differs: bool,
}

/// File names inside the run directory.
pub const DATA_FILE: &str = "data.cruiser";
/// Input script name.
pub const INPUT_FILE: &str = "in.cruiser";
/// Dump file name.
pub const DUMP_FILE: &str = "dump.cruiser";

/// Whether the cruiser has a notch that can act (a zero-width notch is none).
pub fn has_notch(c: &Cruiser) -> bool {
    c.notch.width > 0.0 && c.notch.depth > 0.0
}

/// Shortest decimal that reads back as exactly `v`.
fn num(v: f64) -> String {
    format!("{v:e}")
}

/// Write `sys` and `model` as a LAMMPS data file and input script that run
/// `steps` steps, dumping on `schedule`. Particles start without spin.
pub fn export(
    sys: &System,
    model: &ModelParams,
    steps: u64,
    schedule: DumpSchedule,
) -> Result<Export, LammpsError> {
    export_state(sys, None, model, steps, schedule)
}

/// As [`export`], with the particles' initial angular velocities `omega` (by
/// storage index, as [`crate::engine::friction::FrictionState::omega`]).
pub fn export_state(
    sys: &System,
    omega: Option<&[f64]>,
    model: &ModelParams,
    steps: u64,
    schedule: DumpSchedule,
) -> Result<Export, LammpsError> {
    model
        .validate("model.")
        .map_err(|e| LammpsError::Unsupported(e.to_string()))?;
    let p = &sys.particles;
    if p.is_empty() {
        return Err(LammpsError::Unsupported("no particles".into()));
    }
    if let Some(w) = omega {
        if w.len() != p.len() || w.iter().any(|v| !v.is_finite()) {
            return Err(LammpsError::Unsupported(format!(
                "{} angular velocities for {} particles (or not finite)",
                w.len(),
                p.len()
            )));
        }
    }
    let fr = &model.friction;
    let friction = fr.is_on();
    // Types: one per distinct (diameter, mass), in ascending order.
    let mut keys: BTreeMap<(u64, u64), usize> = BTreeMap::new();
    for i in 0..p.len() {
        if !(p.d[i] > 0.0 && p.m[i] > 0.0) {
            return Err(LammpsError::Unsupported(format!(
                "particle id {} has diameter {} and mass {}",
                p.id[i], p.d[i], p.m[i]
            )));
        }
        keys.insert((p.d[i].to_bits(), p.m[i].to_bits()), 0);
    }
    let mut types: Vec<AtomType> = Vec::new();
    let mut sorted: Vec<(u64, u64)> = keys.keys().copied().collect();
    sorted.sort_by(|a, b| {
        f64::from_bits(a.0)
            .total_cmp(&f64::from_bits(b.0))
            .then(f64::from_bits(a.1).total_cmp(&f64::from_bits(b.1)))
    });
    for (t, k) in sorted.iter().enumerate() {
        keys.insert(*k, t + 1);
        types.push(AtomType {
            d: f64::from_bits(k.0),
            m: f64::from_bits(k.1),
            cruiser: false,
        });
    }
    let n_ptypes = types.len();
    let mut notch_dropped = false;
    if let Some(c) = &sys.cruiser {
        notch_dropped = has_notch(c);
        types.push(AtomType {
            d: 2.0 * c.radius,
            m: c.mass,
            cruiser: true,
        });
    }
    let ntypes = types.len();
    let half = sys.sim_box.half();
    let margin = p.max_diameter().max(1.0);
    let order = p.order_by_id();
    let ids: Vec<u64> = order.iter().map(|&i| p.id[i]).collect();
    let natoms = p.len() + usize::from(sys.cruiser.is_some());

    // Data file.
    let mut data = String::new();
    let _ = writeln!(data, "LAMMPS data file written by cruiser::lammps\n");
    let _ = writeln!(data, "{natoms} atoms\n{ntypes} atom types\n");
    let (lo, hi) = (num(-half - margin), num(half + margin));
    let _ = writeln!(
        data,
        "{lo} {hi} xlo xhi\n{lo} {hi} ylo yhi\n-0.5 0.5 zlo zhi\n"
    );
    let _ = writeln!(data, "Atoms # sphere\n");
    for (k, &i) in order.iter().enumerate() {
        let t = keys[&(p.d[i].to_bits(), p.m[i].to_bits())];
        // Density is overwritten by `set type T mass` in the input script.
        let _ = writeln!(
            data,
            "{} {t} {} 1 {} {} 0",
            k + 1,
            num(p.d[i]),
            num(p.x[i]),
            num(p.y[i])
        );
    }
    if let Some(c) = &sys.cruiser {
        let _ = writeln!(
            data,
            "{} {ntypes} {} 1 {} {} 0",
            p.len() + 1,
            num(2.0 * c.radius),
            num(c.pos[0]),
            num(c.pos[1])
        );
    }
    let _ = writeln!(data, "\nVelocities\n");
    for (k, &i) in order.iter().enumerate() {
        let w = omega.map_or(0.0, |w| w[i]);
        let _ = writeln!(
            data,
            "{} {} {} 0 0 0 {}",
            k + 1,
            num(p.vx[i]),
            num(p.vy[i]),
            num(w)
        );
    }
    if let Some(c) = &sys.cruiser {
        if c.fixed {
            return Err(LammpsError::Unsupported(
                "a cruiser held fixed (overlap removal) is not exported".into(),
            ));
        }
        let _ = writeln!(
            data,
            "{} {} {} 0 0 0 0",
            p.len() + 1,
            num(c.vel[0]),
            num(c.vel[1])
        );
    }

    // Input script.
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Written by cruiser::lammps: the model of MODEL.md{}.",
        if notch_dropped {
            " (cruiser exported WITHOUT its notch)"
        } else {
            ""
        }
    );
    let _ = writeln!(
        s,
        "units lj\ndimension 2\natom_style sphere\nboundary f f p\ncomm_modify vel yes\nnewton on"
    );
    let _ = writeln!(s, "read_data {DATA_FILE}");
    for (t, ty) in types.iter().enumerate() {
        let _ = writeln!(s, "set type {} mass {}", t + 1, num(ty.m));
    }
    let _ = writeln!(s, "pair_style granular");
    let eps = model.eps;
    for i in 0..ntypes {
        for j in i..ntypes {
            let (a, b) = (&types[i], &types[j]);
            let dij = 0.5 * a.d + 0.5 * b.d;
            let k = eps / (dij * dij);
            // Particle-cruiser body: undamped (MODEL.md). Cruiser-cruiser: one atom.
            let body = a.cruiser || b.cruiser;
            let damp = if body { 0.0 } else { model.damping };
            // Friction: `linear_history k_t x_gammat mu` with `k_t = kt_ratio k_n`
            // absolute and `x_gammat = gt_ratio` relative to the normal damping
            // prefactor (`gamma_t = x_gammat eta_n0` under `damping velocity`).
            let fp = if body { fr.cruiser } else { fr.pair };
            let tangential = if fp.mu > 0.0 {
                format!(
                    "linear_history {} {} {}",
                    num(fp.kt_ratio * k),
                    num(fp.gt_ratio),
                    num(fp.mu)
                )
            } else {
                "linear_nohistory 0.0 0.0".to_string()
            };
            let _ = writeln!(
                s,
                "pair_coeff {} {} hooke {} {} tangential {tangential} damping velocity",
                i + 1,
                j + 1,
                num(k),
                num(damp)
            );
        }
    }
    let _ = writeln!(
        s,
        "neighbor 0.3 bin\nneigh_modify delay 0 every 1 check yes"
    );
    let (wlo, whi) = (num(-half), num(half));
    for (t, ty) in types.iter().enumerate().take(n_ptypes) {
        let t = t + 1;
        let k = 2.0 * model.eps_wall() / (ty.d * ty.d);
        let _ = writeln!(s, "group t{t} type {t}");
        // Wall friction: `k_t = kt_ratio k` on the same (LAMMPS) overlap scale as
        // the normal `k`: the tangential displacement is the same in both codes.
        let tangential = if fr.wall.mu > 0.0 {
            format!(
                "linear_history {} {} {}",
                num(fr.wall.kt_ratio * k),
                num(fr.wall.gt_ratio),
                num(fr.wall.mu)
            )
        } else {
            "linear_nohistory 0.0 0.0".to_string()
        };
        for plane in ["xplane", "yplane"] {
            let _ = writeln!(
                s,
                "fix wall_{t}_{plane} t{t} wall/gran granular hooke {} 0.0 tangential {tangential} damping velocity {plane} {wlo} {whi}",
                num(k)
            );
        }
    }
    if model.gravity != 0.0 {
        // A tilted gravity (`model.gravity_tilt`) points along (sin, -cos).
        let [sx, sy] = model
            .gravity_tilt_sin_cos()
            .map_or([0.0, -1.0], |[sn, cs]| [sn, -cs]);
        let _ = writeln!(
            s,
            "fix gravity all gravity {} vector {} {} 0",
            num(model.gravity),
            num(sx),
            num(sy)
        );
    }
    if friction && sys.cruiser.is_some() && !fr.cruiser_rotates {
        // A cruiser that does not turn: translation only (`fix nve` leaves omega 0).
        let _ = writeln!(
            s,
            "group discs type 1:{n_ptypes}\ngroup body type {ntypes}\nfix nve discs nve/sphere disc\nfix nve_body body nve\nfix e2d all enforce2d"
        );
    } else {
        let _ = writeln!(s, "fix nve all nve/sphere disc\nfix e2d all enforce2d");
    }
    let _ = writeln!(s, "timestep {}", num(model.dt));
    let _ = writeln!(
        s,
        "thermo_style custom step ke\nthermo_modify norm no\nthermo {}",
        steps.clamp(1, 10000)
    );
    match schedule {
        DumpSchedule::Every(n) => {
            let _ = writeln!(
                s,
                "dump d all custom {} {DUMP_FILE} id x y vx vy fx fy omegaz tqz\ndump_modify d format float %.17g sort id",
                n.max(1)
            );
        }
        DumpSchedule::Log => {
            let _ = writeln!(
                s,
                "variable dstep equal logfreq(1,9,10)\ndump d all custom 1 {DUMP_FILE} id x y vx vy fx fy omegaz tqz\ndump_modify d first yes every v_dstep format float %.17g sort id"
            );
        }
    }
    let _ = writeln!(s, "run {steps}");
    Ok(Export {
        data,
        input: s,
        types,
        ids,
        notch_dropped,
        convention_differs: friction && fr.convention == Convention::Contact,
    })
}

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

/// Whether the notch could act on some particle of `sys`: a centre in the notch
/// channel and within reach of the body. While this is false, our notched cruiser
/// and LAMMPS's plain disc exert identical forces.
pub fn notch_would_matter(sys: &System) -> bool {
    let Some(c) = &sys.cruiser else {
        return false;
    };
    if !has_notch(c) {
        return false;
    }
    let p = &sys.particles;
    (0..p.len()).any(|i| {
        let pos = [p.x[i], p.y[i]];
        let (dx, dy) = (pos[0] - c.pos[0], pos[1] - c.pos[1]);
        let reach = c.radius + 0.5 * p.d[i];
        dx * dx + dy * dy < reach * reach && c.in_channel(pos)
    })
}

/// Every force term of our model at the state `sys` (all-pairs detection).
pub fn our_breakdown(sys: &System, model: &ModelParams) -> Breakdown {
    let mut cand = Candidates::default();
    BruteForce::default().update(sys, &mut cand);
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(sys, &cand, &LawContext::new(model), &mut b);
    b.energies.kinetic = sys.kinetic_energy();
    b
}

/// Our energy terms at the state `sys` (kinetic from its velocities).
pub fn our_energies(sys: &System, model: &ModelParams) -> Energies {
    let mut cand = Candidates::default();
    VerletList::new(0.3).update(sys, &mut cand);
    let mut b = Breakdown::new(sys.particles.len());
    accumulate(sys, &cand, &LawContext::new(model), &mut b);
    let mut e = b.energies;
    e.kinetic = sys.kinetic_energy();
    e
}

/// Force agreement at one frame: ours from the frame's state against LAMMPS's dump.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceAgreement {
    /// Largest `|F_lammps - F_ours|` over particles (and the cruiser).
    pub max_abs: f64,
    /// `max_abs` over the largest `|F_ours|`.
    pub rel_to_max: f64,
    /// Largest `|F_lammps - F_ours| / |F_ours|` over particles whose force is above
    /// `1e-6` of the largest.
    pub max_rel: f64,
    /// Largest `|F_ours|`.
    pub max_force: f64,
    /// Difference of the total force on the cruiser, if any.
    pub cruiser_abs: f64,
    /// Largest particle torque difference (frictional comparisons; 0 otherwise).
    pub torque_abs: f64,
    /// Largest `|torque_ours|`.
    pub max_torque: f64,
}

/// Compare LAMMPS's forces in `frame` with ours evaluated at the same positions
/// (frictionless forces: a frictional force needs the contact histories, see
/// [`compare_state`] for step 0).
pub fn force_agreement(
    run: &LammpsRun,
    base: &System,
    model: &ModelParams,
    frame: &Frame,
) -> ForceAgreement {
    let s = run.state_at(base, frame);
    let b = our_breakdown(&s, model);
    let order = s.particles.order_by_id();
    agreement(
        &order,
        &|i| b.total(i),
        None,
        s.cruiser.as_ref().map(|_| b.cruiser_force),
        frame,
    )
}

/// Force (and torque) agreement of our per-particle values with `frame`.
fn agreement(
    order: &[usize],
    force: &dyn Fn(usize) -> [f64; 2],
    torque: Option<&[f64]>,
    cruiser: Option<[f64; 2]>,
    frame: &Frame,
) -> ForceAgreement {
    let mut max_force: f64 = 0.0;
    let (mut torque_abs, mut max_torque): (f64, f64) = (0.0, 0.0);
    let mut diffs = Vec::with_capacity(order.len());
    for (k, &i) in order.iter().enumerate() {
        let f = force(i);
        let m = f[0].hypot(f[1]);
        let d = (frame.fx[k] - f[0]).hypot(frame.fy[k] - f[1]);
        max_force = max_force.max(m);
        diffs.push((d, m));
        if let Some(t) = torque {
            torque_abs = torque_abs.max((frame.torque[k] - t[i]).abs());
            max_torque = max_torque.max(t[i].abs());
        }
    }
    let mut cruiser_abs = 0.0;
    if let Some(f) = cruiser {
        let n = order.len();
        max_force = max_force.max(f[0].hypot(f[1]));
        cruiser_abs = (frame.fx[n] - f[0]).hypot(frame.fy[n] - f[1]);
    }
    let max_abs = diffs.iter().map(|x| x.0).fold(cruiser_abs, f64::max);
    let max_rel = diffs
        .iter()
        .filter(|x| x.1 > 1e-6 * max_force)
        .map(|x| x.0 / x.1)
        .fold(0.0, f64::max);
    ForceAgreement {
        max_abs,
        rel_to_max: max_abs / max_force,
        max_rel,
        max_force,
        cruiser_abs,
        torque_abs,
        max_torque,
    }
}

/// One sampled step of a comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareRow {
    /// Step number.
    pub step: u64,
    /// Simulated time.
    pub time: f64,
    /// Largest particle position difference `|x_ours - x_lammps|`.
    pub max_dx: f64,
    /// Largest particle velocity difference.
    pub max_dv: f64,
    /// Largest particle angular velocity difference (0 when frictionless).
    pub max_dw: f64,
    /// Cruiser position difference (0 without a cruiser).
    pub cruiser_dx: f64,
    /// Our cruiser's angular velocity (0 unless it rotates).
    pub cruiser_omega: f64,
    /// Cruiser angular velocity difference.
    pub cruiser_dw: f64,
    /// Our energy terms.
    pub ours: Energies,
    /// Energy terms of the LAMMPS state (evaluated with our laws). In a frictional
    /// comparison the kinetic energy includes the dumped spins' (`I = m d^2 / 8`),
    /// but the tangential spring energy is missing (LAMMPS's contact histories are
    /// not dumped), while ours includes it.
    pub lammps: Energies,
    /// Whether the notch could act on some particle in our state at this step.
    pub notch_active: bool,
}

/// Our run against LAMMPS from one initial state.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// Sampled steps.
    pub rows: Vec<CompareRow>,
    /// Forces at step 0.
    pub initial_forces: ForceAgreement,
    /// The cruiser's notch was dropped for LAMMPS.
    pub notch_dropped: bool,
    /// Time step.
    pub dt: f64,
    /// Our contact counts summed over every step (contact-steps; frictional
    /// models only): how many touching contacts stuck and slid.
    pub contact_steps: ContactCounts,
    /// Steps in which at least one contact slid (frictional models only).
    pub steps_with_sliding: u64,
    /// Our model is frictional in our own convention, which LAMMPS cannot
    /// express (see [`Export::convention_differs`]): agreement is not expected.
    pub convention_differs: bool,
}

/// Run our [`Simulation`] (native [`VerletList`] detector, skin 0.3) and LAMMPS
/// from the same `sys` for `steps` steps, sampling on `schedule`.
pub fn compare(
    sys: &System,
    model: &ModelParams,
    steps: u64,
    schedule: DumpSchedule,
) -> Result<Comparison, LammpsError> {
    compare_with(sys, model, model, steps, schedule)
}

/// As [`compare`], but LAMMPS runs `lammps_model` while we run `model`: measures
/// how large a trajectory difference a given model discrepancy makes (the
/// sensitivity that justifies a tolerance). Energies of both are evaluated with
/// `model`.
pub fn compare_with(
    sys: &System,
    model: &ModelParams,
    lammps_model: &ModelParams,
    steps: u64,
    schedule: DumpSchedule,
) -> Result<Comparison, LammpsError> {
    compare_state(sys, None, model, lammps_model, steps, schedule)
}

/// As [`compare_with`], from a state whose particles spin at `omega` (by storage
/// index; needs a frictional `model`, else the spins are ignored by us).
pub fn compare_state(
    sys: &System,
    omega: Option<&[f64]>,
    model: &ModelParams,
    lammps_model: &ModelParams,
    steps: u64,
    schedule: DumpSchedule,
) -> Result<Comparison, LammpsError> {
    let lr = run_state(sys, omega, lammps_model, steps, schedule)?;
    let mut sim = Simulation::new(sys.clone(), model.clone(), Box::new(VerletList::new(0.3)));
    if let (Some(w), Some(f)) = (omega, &mut sim.friction) {
        f.omega.copy_from_slice(w);
        sim.refresh_forces();
    }
    let order = sys.particles.order_by_id();
    // Step 0: frictionless, our force breakdown at LAMMPS's positions; frictional,
    // the simulation's own first forces and torques (every history is zero in both).
    let initial_forces = match &sim.friction {
        None => force_agreement(&lr, sys, model, &lr.frames[0]),
        Some(fs) => {
            let p = &sim.sys.particles;
            agreement(
                &order,
                &|i| [p.fx[i], p.fy[i]],
                Some(&fs.torque),
                sim.sys.cruiser.as_ref().map(|c| c.force),
                &lr.frames[0],
            )
        }
    };
    let mut rows = Vec::with_capacity(lr.frames.len());
    let mut contact_steps = ContactCounts::default();
    let mut steps_with_sliding = 0;
    for f in &lr.frames {
        if sim.friction.is_some() {
            while sim.steps < f.step {
                sim.run(1)?;
                let c = sim.friction.as_ref().map(|s| s.counts).unwrap_or_default();
                let mut slid = false;
                for (sum, one) in [
                    (&mut contact_steps.pair, c.pair),
                    (&mut contact_steps.wall, c.wall),
                    (&mut contact_steps.cruiser, c.cruiser),
                    (&mut contact_steps.notch, c.notch),
                ] {
                    sum.touching += one.touching;
                    sum.sliding += one.sliding;
                    slid |= one.sliding > 0;
                }
                steps_with_sliding += u64::from(slid);
            }
        } else {
            sim.run(f.step - sim.steps)?;
        }
        let s = &sim.sys;
        let p = &s.particles;
        let (mut max_dx, mut max_dv, mut max_dw): (f64, f64, f64) = (0.0, 0.0, 0.0);
        let spin = sim.friction.as_ref().map(|s| &s.omega);
        for (k, &i) in order.iter().enumerate() {
            max_dx = max_dx.max((p.x[i] - f.x[k]).hypot(p.y[i] - f.y[k]));
            max_dv = max_dv.max((p.vx[i] - f.vx[k]).hypot(p.vy[i] - f.vy[k]));
            max_dw = max_dw.max((spin.map_or(0.0, |w| w[i]) - f.omega[k]).abs());
        }
        let n = order.len();
        let cruiser_dx = s
            .cruiser
            .as_ref()
            .map_or(0.0, |c| (c.pos[0] - f.x[n]).hypot(c.pos[1] - f.y[n]));
        let cruiser_omega = sim.friction.as_ref().map_or(0.0, |s| s.cruiser_omega);
        let cruiser_dw = if s.cruiser.is_some() {
            (cruiser_omega - f.omega[n]).abs()
        } else {
            0.0
        };
        let notch_active = notch_would_matter(s);
        let ours = sim.energies();
        let mut lammps = our_energies(&lr.state_at(sys, f), model);
        if sim.friction.is_some() {
            lammps.kinetic += order
                .iter()
                .enumerate()
                .map(|(k, &i)| {
                    let q = &sys.particles;
                    q.m[i] * q.d[i] * q.d[i] / 16.0 * f.omega[k] * f.omega[k]
                })
                .sum::<f64>();
        }
        rows.push(CompareRow {
            step: f.step,
            time: f.step as f64 * model.dt,
            max_dx,
            max_dv,
            max_dw,
            cruiser_dx,
            cruiser_omega,
            cruiser_dw,
            ours,
            lammps,
            notch_active,
        });
    }
    Ok(Comparison {
        rows,
        initial_forces,
        notch_dropped: lr.export.notch_dropped,
        dt: model.dt,
        contact_steps,
        steps_with_sliding,
        convention_differs: model.friction.is_on()
            && model.friction.convention == Convention::Contact,
    })
}

impl Comparison {
    /// Exponential growth rate `lambda` (per unit time) of the position difference,
    /// `max_dx ~ exp(lambda t)`: least-squares slope of `ln max_dx` against time
    /// over the rows with `lo <= max_dx <= hi` (the chaotic, still-linearised
    /// regime). `None` with fewer than three such rows.
    pub fn growth_rate(&self, lo: f64, hi: f64) -> Option<f64> {
        let pts: Vec<(f64, f64)> = self
            .rows
            .iter()
            .filter(|r| r.step > 0 && r.max_dx >= lo && r.max_dx <= hi)
            .map(|r| (r.time, r.max_dx.ln()))
            .collect();
        if pts.len() < 3 {
            return None;
        }
        let n = pts.len() as f64;
        let mt = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let ml = pts.iter().map(|p| p.1).sum::<f64>() / n;
        let sxy: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - ml)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mt) * (p.0 - mt)).sum();
        (sxx > 0.0).then(|| sxy / sxx)
    }

    /// Largest position difference over the rows up to and including `step`.
    pub fn max_dx_until(&self, step: u64) -> f64 {
        self.rows
            .iter()
            .filter(|r| r.step <= step)
            .map(|r| r.max_dx)
            .fold(0.0, f64::max)
    }

    /// The rows as CSV (one line per sampled step).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "step,time,max_dx,max_dv,cruiser_dx,ke_ours,pe_ours,ke_lammps,pe_lammps,notch_active\n",
        );
        for r in &self.rows {
            let _ = writeln!(
                s,
                "{},{},{:e},{:e},{:e},{:.17e},{:.17e},{:.17e},{:.17e},{}",
                r.step,
                r.time,
                r.max_dx,
                r.max_dv,
                r.cruiser_dx,
                r.ours.kinetic,
                r.ours.potential(),
                r.lammps.kinetic,
                r.lammps.potential(),
                r.notch_active
            );
        }
        s
    }
}
