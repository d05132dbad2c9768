//! Import a packing made elsewhere: a LAMMPS data file (`atom_style sphere`:
//! `id type diameter density x y z`, optional `Velocities` section) or a LAMMPS text
//! dump (columns `id x y` plus `radius` or `diameter`, optional `vx vy`; the last
//! frame is taken), checked against a scenario and turned into a [`System`].
//!
//! Conventions:
//! - the box must be square with side `L` of the scene within a relative tolerance;
//!   the state takes the scene's `L` exactly, and positions are shifted so the box
//!   is centred on the origin (an exact no-op for centred files). A data file
//!   written by [`crate::io::lammps::export`] (recognised by its title line) has its
//!   box enlarged by `max(d_max, 1)` on every side, which is taken off again;
//! - the cruiser is the atom whose diameter is the scene's `2R` (relative 1e-6); it
//!   gets the scene's heading, notch and mass (`(2R)^2 * mass_factor`); at most one;
//! - every other atom is a particle with mass `d^2` (our model: densities and
//!   LAMMPS masses are ignored) and its diameter must be `d_small` or `d_large`
//!   (relative 1e-9) unless `any_sizes`;
//! - particle ids are the LAMMPS atom ids (the cruiser's is dropped); velocities
//!   default to zero; `z` and angular velocities are ignored;
//! - a dump's `TIMESTEP` gives the time `step * dt`; a data file starts at 0.

use crate::io::scenario::Scenario;
use crate::model::cruiser::Cruiser;
use crate::model::particles::Particles;
use crate::model::system::System;
use crate::model::units::disc_mass;
use crate::model::walls::SimBox;
use std::collections::{BTreeMap, HashSet};
use std::path::Path;

/// The title line [`crate::io::lammps::export`] writes into its data files.
pub const LAMMPS_EXPORT_TITLE: &str = "LAMMPS data file written by cruiser::lammps";

/// An import failed.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is malformed.
    #[error("{file}: line {line}: {message}")]
    Format {
        /// The file.
        file: String,
        /// 1-based line (0: the file as a whole).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The packing does not fit the scene.
    #[error("{file}: does not match scenario {scene}: {message}")]
    Mismatch {
        /// The file.
        file: String,
        /// The scenario's name.
        scene: String,
        /// What differs.
        message: String,
    },
}

/// Import options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImportOptions {
    /// Accept diameters other than the scene's `d_small` / `d_large`.
    pub any_sizes: bool,
    /// Relative tolerance on the box side against the scene's `L`.
    pub box_tolerance: f64,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self {
            any_sizes: false,
            box_tolerance: 1e-6,
        }
    }
}

/// One atom read from a file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Atom {
    /// LAMMPS atom id.
    pub id: u64,
    /// Diameter.
    pub d: f64,
    /// Position.
    pub pos: [f64; 2],
    /// Velocity.
    pub vel: [f64; 2],
    /// 1-based line it came from.
    pub line: usize,
}

/// What a file holds, before it is checked against a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Packing {
    /// Box low corner (x, y).
    pub lo: [f64; 2],
    /// Box high corner (x, y).
    pub hi: [f64; 2],
    /// The atoms.
    pub atoms: Vec<Atom>,
    /// The dump's timestep (data files: none).
    pub step: Option<u64>,
    /// Written by [`crate::io::lammps::export`] (its box has a margin).
    pub from_cruiser_export: bool,
}

fn num(s: &str, what: &str, file: &str, line: usize) -> Result<f64, ImportError> {
    let v: f64 = s.parse().map_err(|_| ImportError::Format {
        file: file.into(),
        line,
        message: format!("{what} `{s}` is not a number"),
    })?;
    if !v.is_finite() {
        return Err(ImportError::Format {
            file: file.into(),
            line,
            message: format!("{what} is not finite ({v})"),
        });
    }
    Ok(v)
}

fn atom_id(s: &str, file: &str, line: usize) -> Result<u64, ImportError> {
    // Dumps may write ids as floats; accept integral values.
    let v = num(s, "atom id", file, line)?;
    if v < 0.0 || v.fract() != 0.0 || v > 9.0e15 {
        return Err(ImportError::Format {
            file: file.into(),
            line,
            message: format!("atom id `{s}` is not a non-negative integer"),
        });
    }
    Ok(v as u64)
}

const SECTIONS: [&str; 14] = [
    "Atoms",
    "Velocities",
    "Masses",
    "Ellipsoids",
    "Lines",
    "Triangles",
    "Bodies",
    "Bonds",
    "Angles",
    "Dihedrals",
    "Impropers",
    "Pair Coeffs",
    "PairIJ Coeffs",
    "Bond Coeffs",
];

/// Parse a LAMMPS data file with `atom_style sphere` atoms.
pub fn read_data(text: &str, file: &str) -> Result<Packing, ImportError> {
    let fmt = |line: usize, message: String| ImportError::Format {
        file: file.into(),
        line,
        message,
    };
    let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l));
    let title = lines.next().map(|(_, l)| l.trim()).unwrap_or("");
    let from_cruiser_export = title == LAMMPS_EXPORT_TITLE;
    let mut natoms: Option<usize> = None;
    let mut xb: Option<[f64; 2]> = None;
    let mut yb: Option<[f64; 2]> = None;
    let mut section = String::new();
    let mut atoms: BTreeMap<u64, Atom> = BTreeMap::new();
    let mut vels: Vec<(usize, u64, [f64; 2])> = Vec::new();
    for (ln, raw) in lines {
        let l = raw.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        let head = SECTIONS
            .iter()
            .find(|s| l == **s || l.starts_with(&format!("{s} ")));
        if let Some(s) = head {
            section = s.to_string();
            if *s == "Atoms" {
                if let Some(style) = raw.split('#').nth(1).map(str::trim) {
                    if !style.is_empty() && style != "sphere" {
                        return Err(fmt(
                            ln,
                            format!("atom style `{style}`: only `atom_style sphere` (id type diameter density x y z) is supported"),
                        ));
                    }
                }
            }
            continue;
        }
        if l.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) {
            section = l.to_string(); // an unknown section: skipped
            continue;
        }
        let w: Vec<&str> = l.split_whitespace().collect();
        if section.is_empty() {
            // Header.
            if w.len() == 2 && w[1] == "atoms" {
                natoms = Some(
                    w[0].parse()
                        .map_err(|_| fmt(ln, format!("bad atom count `{}`", w[0])))?,
                );
            } else if w.len() == 4 && w[2] == "xlo" {
                xb = Some([num(w[0], "xlo", file, ln)?, num(w[1], "xhi", file, ln)?]);
            } else if w.len() == 4 && w[2] == "ylo" {
                yb = Some([num(w[0], "ylo", file, ln)?, num(w[1], "yhi", file, ln)?]);
            } else if w.len() >= 3 && w[w.len() - 1] == "yz" {
                let tilt: Result<Vec<f64>, _> = w[..3].iter().map(|s| s.parse::<f64>()).collect();
                if tilt.map(|t| t.iter().any(|&x| x != 0.0)).unwrap_or(true) {
                    return Err(fmt(ln, "triclinic box: a square box is needed".into()));
                }
            }
            continue;
        }
        match section.as_str() {
            "Atoms" => {
                if w.len() < 7 {
                    return Err(fmt(
                        ln,
                        format!("atom line has {} values; atom_style sphere needs id type diameter density x y z", w.len()),
                    ));
                }
                let id = atom_id(w[0], file, ln)?;
                let d = num(w[2], &format!("atom {id}: diameter"), file, ln)?;
                if d <= 0.0 {
                    return Err(fmt(ln, format!("atom {id}: diameter {d} must be positive (point particles are not discs)")));
                }
                let x = num(w[4], &format!("atom {id}: x"), file, ln)?;
                let y = num(w[5], &format!("atom {id}: y"), file, ln)?;
                if atoms
                    .insert(
                        id,
                        Atom {
                            id,
                            d,
                            pos: [x, y],
                            vel: [0.0; 2],
                            line: ln,
                        },
                    )
                    .is_some()
                {
                    return Err(fmt(ln, format!("atom id {id} appears twice")));
                }
            }
            "Velocities" => {
                if w.len() < 3 {
                    return Err(fmt(ln, "velocity line needs id vx vy ...".into()));
                }
                let id = atom_id(w[0], file, ln)?;
                let v = [
                    num(w[1], &format!("atom {id}: vx"), file, ln)?,
                    num(w[2], &format!("atom {id}: vy"), file, ln)?,
                ];
                vels.push((ln, id, v));
            }
            _ => {}
        }
    }
    for (ln, id, v) in vels {
        match atoms.get_mut(&id) {
            Some(a) => a.vel = v,
            None => {
                return Err(fmt(
                    ln,
                    format!("velocity for atom {id}, which has no Atoms line"),
                ))
            }
        }
    }
    let xb = xb.ok_or_else(|| fmt(0, "no `xlo xhi` line".into()))?;
    let yb = yb.ok_or_else(|| fmt(0, "no `ylo yhi` line".into()))?;
    if let Some(n) = natoms {
        if n != atoms.len() {
            return Err(fmt(
                0,
                format!(
                    "header says {n} atoms, the Atoms section has {}",
                    atoms.len()
                ),
            ));
        }
    }
    if atoms.is_empty() {
        return Err(fmt(
            0,
            "no atoms (an `Atoms # sphere` section is needed)".into(),
        ));
    }
    let mut atoms: Vec<Atom> = atoms.into_values().collect();
    atoms.sort_by_key(|a| a.line);
    Ok(Packing {
        lo: [xb[0], yb[0]],
        hi: [xb[1], yb[1]],
        atoms,
        step: None,
        from_cruiser_export,
    })
}

/// Parse the last frame of a LAMMPS text dump.
pub fn read_dump(text: &str, file: &str) -> Result<Packing, ImportError> {
    let frames = crate::io::dump::read_frames(text, file).map_err(|e| match e {
        crate::io::dump::DumpError::Parse { line, message, .. } => ImportError::Format {
            file: file.into(),
            line,
            message,
        },
        crate::io::dump::DumpError::Io { source, .. } => ImportError::Io {
            file: file.into(),
            source,
        },
    })?;
    let fr = frames.last().ok_or_else(|| ImportError::Format {
        file: file.into(),
        line: 0,
        message: "no frames".into(),
    })?;
    let fmt = |line: usize, message: String| ImportError::Format {
        file: file.into(),
        line,
        message,
    };
    if fr.bounds.len() < 2 {
        return Err(fmt(0, "box bounds need x and y".into()));
    }
    fn col(
        fr: &crate::io::dump::DumpFrame,
        names: &[&'static str],
    ) -> Option<(usize, &'static str)> {
        names.iter().find_map(|n| fr.column(n).map(|k| (k, *n)))
    }
    let col = |names: &[&'static str]| col(fr, names);
    let (ci, _) = col(&["id"]).ok_or_else(|| fmt(0, "no `id` column".into()))?;
    let (cx, xname) = col(&["x", "xu", "xs", "xsu"])
        .ok_or_else(|| fmt(0, "no position column (x, xu or xs)".into()))?;
    let (cy, _) = col(&["y", "yu", "ys", "ysu"])
        .ok_or_else(|| fmt(0, "no position column (y, yu or ys)".into()))?;
    let (cd, dname) = col(&["radius", "diameter"])
        .ok_or_else(|| fmt(0, "no `radius` or `diameter` column".into()))?;
    let cv = col(&["vx"]).zip(col(&["vy"]));
    let scaled = xname.starts_with("xs");
    let (xl, yl) = (fr.bounds[0], fr.bounds[1]);
    let mut atoms = Vec::with_capacity(fr.rows.len());
    let mut seen = HashSet::new();
    for (k, r) in fr.rows.iter().enumerate() {
        let ln = fr.first_row_line + k;
        if r.iter().any(|v| !v.is_finite()) {
            let c = r.iter().position(|v| !v.is_finite()).unwrap_or(0);
            return Err(fmt(ln, format!("column `{}` is not finite", fr.columns[c])));
        }
        let id = atom_id(&r[ci].to_string(), file, ln)?;
        if !seen.insert(id) {
            return Err(fmt(ln, format!("atom id {id} appears twice in the frame")));
        }
        let d = if dname == "radius" {
            2.0 * r[cd]
        } else {
            r[cd]
        };
        if d <= 0.0 {
            return Err(fmt(
                ln,
                format!("atom {id}: {dname} {} must be positive", r[cd]),
            ));
        }
        let pos = if scaled {
            [
                xl[0] + r[cx] * (xl[1] - xl[0]),
                yl[0] + r[cy] * (yl[1] - yl[0]),
            ]
        } else {
            [r[cx], r[cy]]
        };
        let vel = cv.map_or([0.0; 2], |((a, _), (b, _))| [r[a], r[b]]);
        atoms.push(Atom {
            id,
            d,
            pos,
            vel,
            line: ln,
        });
    }
    Ok(Packing {
        lo: [xl[0], yl[0]],
        hi: [xl[1], yl[1]],
        atoms,
        step: Some(fr.step),
        from_cruiser_export: false,
    })
}

/// Check a packing against the scene and build the state.
pub fn to_system(
    pk: &Packing,
    sc: &Scenario,
    opt: &ImportOptions,
    file: &str,
) -> Result<System, ImportError> {
    let mismatch = |message: String| ImportError::Mismatch {
        file: file.into(),
        scene: sc.name.clone(),
        message,
    };
    if !(opt.box_tolerance.is_finite() && opt.box_tolerance >= 0.0) {
        return Err(mismatch(format!(
            "box tolerance {} must be a finite number >= 0",
            opt.box_tolerance
        )));
    }
    let l = sc.packing.box_side();
    let r_c = sc.cruiser.radius_fraction * l;
    let is_cruiser = |d: f64| sc.cruiser.enabled && (d - 2.0 * r_c).abs() <= 1e-6 * 2.0 * r_c;
    let mut margin = 0.0;
    if pk.from_cruiser_export {
        let dmax = pk
            .atoms
            .iter()
            .filter(|a| !is_cruiser(a.d))
            .map(|a| a.d)
            .fold(0.0, f64::max);
        margin = dmax.max(1.0);
    }
    for (k, axis) in ["x", "y"].iter().enumerate() {
        let side = pk.hi[k] - pk.lo[k] - 2.0 * margin;
        if (side - l).abs() > opt.box_tolerance * l {
            return Err(mismatch(format!(
                "box side along {axis} is {side} (bounds {} .. {}{}), the scene's L is {l} (from packing.n_small, packing.n_large, packing.d_small, packing.d_large, packing.packing_fraction); relative difference {:.3e} > tolerance {:.1e}",
                pk.lo[k],
                pk.hi[k],
                if margin > 0.0 { format!(", less the cruiser::lammps export margin {margin} per side") } else { String::new() },
                (side - l).abs() / l,
                opt.box_tolerance
            )));
        }
    }
    let centre = [0.5 * (pk.lo[0] + pk.hi[0]), 0.5 * (pk.lo[1] + pk.hi[1])];
    let half = 0.5 * l;
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
    let (ds, dl) = (sc.packing.d_small, sc.packing.d_large);
    let mut particles = Particles::default();
    let mut cruiser: Option<Cruiser> = None;
    let mut odd: Vec<String> = Vec::new();
    let mut n_odd = 0usize;
    for a in &pk.atoms {
        let pos = [a.pos[0] - centre[0], a.pos[1] - centre[1]];
        if is_cruiser(a.d) {
            if cruiser.is_some() {
                return Err(mismatch(format!(
                    "more than one atom has the cruiser's diameter 2R = {} (atom {}, line {})",
                    2.0 * r_c,
                    a.id,
                    a.line
                )));
            }
            // The scene's indentation, of any shape.
            let mut c = sc
                .cruiser
                .build_at(pos, 0.5 * a.d)
                .map_err(|e| mismatch(e.to_string()))?;
            c.mass *= sc.cruiser.mass_factor;
            c.vel = a.vel;
            cruiser = Some(c);
            continue;
        }
        if !opt.any_sizes && !close(a.d, ds) && !close(a.d, dl) {
            n_odd += 1;
            if odd.len() < 5 {
                odd.push(format!("atom {} (line {}): diameter {}", a.id, a.line, a.d));
            }
        }
        if pos[0].abs() > half || pos[1].abs() > half {
            return Err(mismatch(format!(
                "atom {} (line {}) has its centre ({}, {}) outside the box [-{half}, {half}]^2",
                a.id, a.line, pos[0], pos[1]
            )));
        }
        // A diameter so small its mass underflows (found by
        // tests/tools_fuzz_import.rs: d = 1e-320 with --any-sizes) would give an
        // infinite 1/m and NaN in the first step.
        let m = disc_mass(a.d);
        if !(m > 0.0 && (1.0 / m).is_finite() && m.is_finite()) {
            return Err(mismatch(format!(
                "atom {} (line {}): diameter {:e} gives the mass {m:e}, which the dynamics cannot use",
                a.id, a.line, a.d
            )));
        }
        particles.push(a.id, a.d, m, pos, a.vel);
    }
    if n_odd > 0 {
        return Err(mismatch(format!(
            "{n_odd} particle(s) have diameters other than the scene's packing.d_small = {ds} and packing.d_large = {dl}{}: {}{} (pass --any-sizes to accept them)",
            if sc.cruiser.enabled { format!(" or the cruiser's 2R = {}", 2.0 * r_c) } else { String::new() },
            odd.join("; "),
            if n_odd > odd.len() { ", ..." } else { "" }
        )));
    }
    if particles.is_empty() {
        return Err(mismatch("no particles besides the cruiser".into()));
    }
    Ok(System {
        sim_box: SimBox::new(l),
        particles,
        cruiser,
        time: pk.step.map_or(0.0, |s| s as f64 * sc.model.dt),
    })
}

/// Whether text looks like a LAMMPS dump (else it is read as a data file).
pub fn is_dump(text: &str) -> bool {
    text.lines()
        .find(|l| !l.trim().is_empty())
        .is_some_and(|l| l.trim().starts_with("ITEM:"))
}

/// Read `path` (dump or data file, by content) and build the state for `sc`.
pub fn import_file(path: &Path, sc: &Scenario, opt: &ImportOptions) -> Result<System, ImportError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ImportError::Io {
        file: file.clone(),
        source,
    })?;
    let pk = if is_dump(&text) {
        read_dump(&text, &file)?
    } else {
        read_data(&text, &file)?
    };
    to_system(&pk, sc, opt, &file)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> Scenario {
        let mut sc = Scenario::default();
        sc.packing.n_small = 50;
        sc.packing.n_large = 50;
        sc
    }

    #[test]
    fn data_file_with_wrong_box_names_the_side() {
        let sc = scene();
        let text = "title\n\n2 atoms\n1 atom types\n0 10 xlo xhi\n0 10 ylo yhi\n-0.5 0.5 zlo zhi\n\nAtoms # sphere\n\n1 1 1 1 2 2 0\n2 1 1 1 4 4 0\n";
        let pk = read_data(text, "a.data").unwrap();
        let e = to_system(&pk, &sc, &ImportOptions::default(), "a.data")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("box side along x is 10") && e.contains("L is"),
            "{e}"
        );
    }

    #[test]
    fn odd_sizes_are_named_unless_allowed() {
        let sc = scene();
        let l = sc.packing.box_side();
        let text = format!("title\n\n2 atoms\n{} {} xlo xhi\n{} {} ylo yhi\n\nAtoms # sphere\n\n1 1 1 1 2 2 0\n2 1 1.2 1 4 4 0\n", -l / 2.0, l / 2.0, -l / 2.0, l / 2.0);
        let pk = read_data(&text, "a.data").unwrap();
        let e = to_system(&pk, &sc, &ImportOptions::default(), "a.data")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("atom 2") && e.contains("1.2") && e.contains("--any-sizes"),
            "{e}"
        );
        let opt = ImportOptions {
            any_sizes: true,
            ..Default::default()
        };
        let s = to_system(&pk, &sc, &opt, "a.data").unwrap();
        assert_eq!(s.particles.len(), 2);
        assert_eq!(s.particles.m[1], 1.44);
    }

    #[test]
    fn a_diameter_whose_mass_underflows_is_refused() {
        let sc = scene();
        let l = sc.packing.box_side();
        let text = format!("title\n\n2 atoms\n{} {} xlo xhi\n{} {} ylo yhi\n\nAtoms # sphere\n\n1 1 1 1 2 2 0\n2 1 1e-320 1 4 4 0\n", -l / 2.0, l / 2.0, -l / 2.0, l / 2.0);
        let pk = read_data(&text, "a.data").unwrap();
        let opt = ImportOptions {
            any_sizes: true,
            ..Default::default()
        };
        let e = to_system(&pk, &sc, &opt, "a.data").unwrap_err().to_string();
        assert!(
            e.starts_with("a.data") && e.contains("atom 2 (line 10)") && e.contains("mass"),
            "{e}"
        );
    }

    #[test]
    fn other_atom_styles_are_refused() {
        let e = read_data(
            "t\n1 atoms\n0 1 xlo xhi\n0 1 ylo yhi\nAtoms # atomic\n1 1 0 0 0\n",
            "a",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("atomic"), "{e}");
    }
}
