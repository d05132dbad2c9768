//! A state and the model written as a LAMMPS data file and input script (the
//! mapping of every law onto stock LAMMPS styles is in [`super`]).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::error::LammpsError;
use crate::model::cruiser::Cruiser;
use crate::model::friction::Convention;
use crate::model::indentation::Indentation;
use crate::model::params::ModelParams;
use crate::model::system::System;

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
    /// The cruiser had a notch (of any shape: LAMMPS has no indentation), exported
    /// as a plain disc.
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

/// Whether the cruiser has a notch that can act (a zero-width notch is none; a
/// shaped indentation always has walls).
pub fn has_notch(c: &Cruiser) -> bool {
    match c.indentation {
        Indentation::Rectangle => c.notch.width > 0.0 && c.notch.depth > 0.0,
        Indentation::Polygon(_) => true,
    }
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
