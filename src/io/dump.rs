//! Trajectories in the LAMMPS text dump format, which OVITO and ParaView read
//! directly:
//!
//! ```text
//! ITEM: TIMESTEP
//! 100
//! ITEM: NUMBER OF ATOMS
//! 3912
//! ITEM: BOX BOUNDS ff ff pp
//! -37.8 37.8
//! -37.8 37.8
//! -0.5 0.5
//! ITEM: ATOMS id type x y z radius vx vy fx fy flag
//! 1 1 3.25 -7.5 0 0.5 0.001 0 0 -0.001 0
//! ...
//! ```
//!
//! - atom types: small discs 1, large discs 2, the cruiser 3 (radius `R`), any other
//!   diameter 4, 5, ... in order of first appearance (stable within a file);
//! - atom ids: the particle ids of the state (shifted by one for every particle if
//!   some id is 0, since LAMMPS ids are positive); the cruiser is the id after the
//!   largest particle id and is written last;
//! - `fx fy` (optional): the force of the last evaluation, the one the integrator
//!   uses (contacts, damping and gravity); for the cruiser its total force;
//! - `flag` (optional): 0 for an ordinary particle, 1 for a particle whose centre is
//!   in the pocket, 2 for a particle ejected in the current ejection;
//! - `z = 0` for everything; floats are written in Rust's shortest round-trip form,
//!   so a reader gets the bit-identical numbers back.
//!
//! Frames are streamed through a `BufWriter`: writing costs a formatted line per
//! atom per frame and no allocation per frame. [`read_frames`] parses any LAMMPS
//! text dump (any columns); `crate::io::lammps::parse_dump` only reads the fixed
//! `id x y vx vy fx fy [omegaz tqz]` columns of the LAMMPS cross-check, so it is not reused here.

use crate::model::system::System;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Atom type of the small discs.
pub const TYPE_SMALL: u32 = 1;
/// Atom type of the large discs.
pub const TYPE_LARGE: u32 = 2;
/// Atom type of the cruiser.
pub const TYPE_CRUISER: u32 = 3;

/// Flag of a particle whose centre is in the pocket.
pub const FLAG_POCKETED: u8 = 1;
/// Flag of a particle ejected in the current ejection.
pub const FLAG_EJECTED: u8 = 2;

/// Relative tolerance when matching a diameter to `d_small` / `d_large`.
const SIZE_TOL: f64 = 1e-9;

/// A dump could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum DumpError {
    /// File I/O (a full disk shows up here, naming the file).
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A malformed dump.
    #[error("{file}: line {line}: {message}")]
    Parse {
        /// The file (as given to the parser).
        file: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// Which optional columns a trajectory has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DumpOptions {
    /// Write `fx fy`.
    pub forces: bool,
    /// Write `flag` (pocketed 1, ejected 2).
    pub flags: bool,
}

/// Shortest round-trip decimal, in exponent form only for very small or large values.
pub fn fmt_f64(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-5..1e16).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Append `v` as [`fmt_f64`] does, without allocating.
fn push_f64(l: &mut String, v: f64) {
    use std::fmt::Write as _;
    let a = v.abs();
    let _ = if v == 0.0 || (1e-5..1e16).contains(&a) {
        write!(l, " {v}")
    } else {
        write!(l, " {v:e}")
    };
}

/// Streams frames of one trajectory to a writer.
#[derive(Debug)]
pub struct TrajectoryWriter<W: Write> {
    out: W,
    file: PathBuf,
    opts: DumpOptions,
    d_small: f64,
    d_large: f64,
    extra: Vec<f64>,
    id_shift: Option<u64>,
    frames: u64,
    line: String,
}

impl TrajectoryWriter<BufWriter<File>> {
    /// Create (truncate) `path` and stream frames to it.
    pub fn create(
        path: &Path,
        d_small: f64,
        d_large: f64,
        opts: DumpOptions,
    ) -> Result<Self, DumpError> {
        let f = File::create(path).map_err(|source| DumpError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Ok(Self::new(
            BufWriter::with_capacity(1 << 16, f),
            path,
            d_small,
            d_large,
            opts,
        ))
    }
}

impl<W: Write> TrajectoryWriter<W> {
    /// A writer over any `Write`; `file` names it in error messages.
    pub fn new(out: W, file: &Path, d_small: f64, d_large: f64, opts: DumpOptions) -> Self {
        Self {
            out,
            file: file.to_path_buf(),
            opts,
            d_small,
            d_large,
            extra: Vec::new(),
            id_shift: None,
            frames: 0,
            line: String::with_capacity(160),
        }
    }

    /// Frames written so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    fn io(&self, source: std::io::Error) -> DumpError {
        DumpError::Io {
            file: self.file.clone(),
            source,
        }
    }

    /// Atom type of a particle of diameter `d` (1 small, 2 large, 4.. others).
    pub fn type_of(&mut self, d: f64) -> u32 {
        let close = |a: f64, b: f64| (a - b).abs() <= SIZE_TOL * b.abs();
        if close(d, self.d_small) {
            return TYPE_SMALL;
        }
        if close(d, self.d_large) {
            return TYPE_LARGE;
        }
        let k = match self.extra.iter().position(|&e| close(d, e)) {
            Some(k) => k,
            None => {
                self.extra.push(d);
                self.extra.len() - 1
            }
        };
        TYPE_CRUISER + 1 + k as u32
    }

    /// The column header of this writer's frames.
    pub fn columns(&self) -> String {
        let mut s = String::from("id type x y z radius vx vy");
        if self.opts.forces {
            s.push_str(" fx fy");
        }
        if self.opts.flags {
            s.push_str(" flag");
        }
        s
    }

    /// Write one frame at `step`. `flags[i]` is the flag of the particle in storage
    /// slot `i` (ignored unless the writer has the flag column; missing means 0).
    pub fn write_frame(&mut self, step: u64, sys: &System, flags: &[u8]) -> Result<(), DumpError> {
        use std::fmt::Write as _;
        let p = &sys.particles;
        let shift = *self.id_shift.get_or_insert_with(|| {
            u64::from(p.id.contains(&0)) // LAMMPS ids start at 1
        });
        let natoms = p.len() + usize::from(sys.cruiser.is_some());
        let h = fmt_f64(sys.sim_box.half());
        let mh = fmt_f64(-sys.sim_box.half());
        let header = format!(
            "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{natoms}\nITEM: BOX BOUNDS ff ff pp\n{mh} {h}\n{mh} {h}\n-0.5 0.5\nITEM: ATOMS {}\n",
            self.columns()
        );
        self.out
            .write_all(header.as_bytes())
            .map_err(|e| self.io(e))?;
        let mut max_id = 0;
        for i in p.order_by_id() {
            let id = p.id[i] + shift;
            max_id = max_id.max(id);
            let ty = self.type_of(p.d[i]);
            let mut l = std::mem::take(&mut self.line);
            l.clear();
            let _ = write!(l, "{id} {ty}");
            push_f64(&mut l, p.x[i]);
            push_f64(&mut l, p.y[i]);
            l.push_str(" 0");
            push_f64(&mut l, 0.5 * p.d[i]);
            push_f64(&mut l, p.vx[i]);
            push_f64(&mut l, p.vy[i]);
            if self.opts.forces {
                push_f64(&mut l, p.fx[i]);
                push_f64(&mut l, p.fy[i]);
            }
            if self.opts.flags {
                let _ = write!(l, " {}", flags.get(i).copied().unwrap_or(0));
            }
            l.push('\n');
            let r = self.out.write_all(l.as_bytes());
            self.line = l;
            r.map_err(|e| self.io(e))?;
        }
        if let Some(c) = &sys.cruiser {
            let mut l = format!(
                "{} {TYPE_CRUISER} {} {} 0 {} {} {}",
                max_id + 1,
                fmt_f64(c.pos[0]),
                fmt_f64(c.pos[1]),
                fmt_f64(c.radius),
                fmt_f64(c.vel[0]),
                fmt_f64(c.vel[1])
            );
            if self.opts.forces {
                l.push_str(&format!(" {} {}", fmt_f64(c.force[0]), fmt_f64(c.force[1])));
            }
            if self.opts.flags {
                l.push_str(" 0");
            }
            l.push('\n');
            self.out.write_all(l.as_bytes()).map_err(|e| self.io(e))?;
        }
        self.frames += 1;
        Ok(())
    }

    /// Flush everything and hand back the writer.
    pub fn finish(mut self) -> Result<W, DumpError> {
        self.out.flush().map_err(|e| self.io(e))?;
        Ok(self.out)
    }
}

/// Per storage slot: 2 for the `ejected` slots, 1 for centres in the pocket, else 0.
pub fn pocket_flags(sys: &System, ejected: &[usize]) -> Vec<u8> {
    let p = &sys.particles;
    let mut f = vec![0u8; p.len()];
    if let Some(c) = &sys.cruiser {
        for (i, fi) in f.iter_mut().enumerate() {
            if c.in_pocket([p.x[i], p.y[i]]) {
                *fi = FLAG_POCKETED;
            }
        }
    }
    for &i in ejected {
        if i < f.len() {
            f[i] = FLAG_EJECTED;
        }
    }
    f
}

/// The trajectory of one ejection's relaxation, as the protocol writes it: streamed
/// to a hidden `.trajectory_NNN.dump.partial` and renamed to `trajectory_NNN.dump`
/// when the relaxation ends, so a killed run never leaves a truncated trajectory
/// under the final name (a rerun redoes the ejection and rewrites it).
#[derive(Debug)]
pub struct EjectionTrajectory {
    writer: TrajectoryWriter<BufWriter<File>>,
    stride: u64,
    partial: PathBuf,
    path: PathBuf,
    error: Option<DumpError>,
}

impl EjectionTrajectory {
    /// Start the trajectory of ejection `n` in `dir`, or `None` when the scenario
    /// has `output.trajectory_stride = 0` (off).
    pub fn start(
        sc: &crate::io::scenario::Scenario,
        dir: &Path,
        n: u32,
    ) -> Result<Option<Self>, DumpError> {
        let stride = sc.output.trajectory_stride;
        if stride == 0 {
            return Ok(None);
        }
        let path = dir.join(format!("trajectory_{n:03}.dump"));
        let partial = dir.join(format!(".trajectory_{n:03}.dump.partial"));
        let writer = TrajectoryWriter::create(
            &partial,
            sc.packing.d_small,
            sc.packing.d_large,
            DumpOptions {
                forces: sc.output.trajectory_forces,
                flags: true,
            },
        )?;
        Ok(Some(Self {
            writer,
            stride,
            partial,
            path,
            error: None,
        }))
    }

    /// Observer stride the relaxation needs so that both the series (every
    /// `series_stride`) and the trajectory (every `trajectory_stride`) are sampled.
    pub fn observer_stride(series_stride: u64, trajectory_stride: u64) -> u64 {
        fn gcd(a: u64, b: u64) -> u64 {
            if b == 0 {
                a
            } else {
                gcd(b, a % b)
            }
        }
        if trajectory_stride == 0 {
            series_stride
        } else {
            gcd(series_stride, trajectory_stride).max(1)
        }
    }

    /// Called at relaxation step `k`: writes a frame when `k` is a multiple of the
    /// stride. The first error is kept and returned by [`EjectionTrajectory::finish`].
    pub fn observe(&mut self, k: u64, sys: &System, ejected: &[usize]) {
        if self.error.is_some() || !k.is_multiple_of(self.stride) {
            return;
        }
        let flags = pocket_flags(sys, ejected);
        if let Err(e) = self.writer.write_frame(k, sys, &flags) {
            self.error = Some(e);
        }
    }

    /// Flush, sync and move the file to its final name.
    pub fn finish(self) -> Result<PathBuf, DumpError> {
        if let Some(e) = self.error {
            return Err(e);
        }
        let partial = self.partial.clone();
        let io = |source| DumpError::Io {
            file: partial.clone(),
            source,
        };
        let w = self.writer.finish()?;
        let f = w.into_inner().map_err(|e| io(e.into_error()))?;
        f.sync_all().map_err(io)?;
        std::fs::rename(&self.partial, &self.path).map_err(io)?;
        Ok(self.path)
    }
}

/// One parsed frame of any LAMMPS text dump.
#[derive(Debug, Clone, PartialEq)]
pub struct DumpFrame {
    /// `ITEM: TIMESTEP`.
    pub step: u64,
    /// `ITEM: BOX BOUNDS` flags (e.g. `["ff", "ff", "pp"]`).
    pub boundary: Vec<String>,
    /// Low and high bounds per dimension (x, y, z; z may be missing in 2D files).
    pub bounds: Vec<[f64; 2]>,
    /// Column names of `ITEM: ATOMS`.
    pub columns: Vec<String>,
    /// One row per atom, in file order.
    pub rows: Vec<Vec<f64>>,
    /// 1-based line number of the first atom row (for messages).
    pub first_row_line: usize,
}

impl DumpFrame {
    /// Index of a column by name.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
}

/// Parse every frame of a LAMMPS text dump (`file` only names it in messages).
pub fn read_frames(text: &str, file: &str) -> Result<Vec<DumpFrame>, DumpError> {
    let bad = |line: usize, message: String| DumpError::Parse {
        file: file.to_string(),
        line,
        message,
    };
    let lines: Vec<&str> = text.lines().collect();
    let mut k = 0;
    let mut frames = Vec::new();
    let next = |k: &mut usize, what: &str| -> Result<(usize, &str), DumpError> {
        let l = lines
            .get(*k)
            .ok_or_else(|| bad(*k + 1, format!("file ends where {what} was expected")))?;
        *k += 1;
        Ok((*k, l.trim()))
    };
    while k < lines.len() {
        if lines[k].trim().is_empty() {
            k += 1;
            continue;
        }
        let (mut ln, mut l) = next(&mut k, "ITEM: TIMESTEP")?;
        // `dump_modify time yes` / `units yes` put these items before the timestep.
        while l == "ITEM: TIME" || l == "ITEM: UNITS" {
            next(&mut k, "a value")?;
            (ln, l) = next(&mut k, "ITEM: TIMESTEP")?;
        }
        if l != "ITEM: TIMESTEP" {
            return Err(bad(ln, format!("expected `ITEM: TIMESTEP`, found `{l}`")));
        }
        let (ln, l) = next(&mut k, "the timestep")?;
        let step: u64 = l
            .parse()
            .map_err(|_| bad(ln, format!("bad timestep `{l}`")))?;
        let mut natoms: Option<usize> = None;
        let mut boundary = Vec::new();
        let mut bounds = Vec::new();
        let columns: Vec<String>;
        loop {
            let (ln, l) = next(&mut k, "ITEM: ATOMS")?;
            if l == "ITEM: NUMBER OF ATOMS" {
                let (ln, l) = next(&mut k, "the atom count")?;
                natoms = Some(
                    l.parse()
                        .map_err(|_| bad(ln, format!("bad atom count `{l}`")))?,
                );
            } else if let Some(flags) = l.strip_prefix("ITEM: BOX BOUNDS") {
                boundary = flags.split_whitespace().map(String::from).collect();
                if boundary.iter().any(|b| b == "xy" || b == "xz" || b == "yz") {
                    return Err(bad(
                        ln,
                        "triclinic boxes are not supported (a square box is needed)".into(),
                    ));
                }
                let dims = if boundary.len() == 2 { 2 } else { 3 };
                for d in 0..dims {
                    let (ln, l) = next(&mut k, "box bounds")?;
                    let v: Vec<f64> = l
                        .split_whitespace()
                        .map(|s| s.parse::<f64>())
                        .collect::<Result<_, _>>()
                        .map_err(|_| bad(ln, format!("bad box bounds `{l}`")))?;
                    if v.len() < 2 || !v[0].is_finite() || !v[1].is_finite() || v[1] <= v[0] {
                        return Err(bad(ln, format!("bad box bounds `{l}` for dimension {d}")));
                    }
                    bounds.push([v[0], v[1]]);
                }
            } else if let Some(cols) = l.strip_prefix("ITEM: ATOMS") {
                columns = cols.split_whitespace().map(String::from).collect();
                if columns.is_empty() {
                    return Err(bad(ln, "`ITEM: ATOMS` without column names".into()));
                }
                break;
            } else if l.starts_with("ITEM:") {
                // Unknown items (e.g. ITEM: TIME) are skipped with their value line.
                next(&mut k, "a value")?;
            } else {
                return Err(bad(ln, format!("unexpected line `{l}`")));
            }
        }
        let n = natoms.ok_or_else(|| bad(k, "no `ITEM: NUMBER OF ATOMS` in frame".into()))?;
        if bounds.is_empty() {
            return Err(bad(k, "no `ITEM: BOX BOUNDS` in frame".into()));
        }
        let first_row_line = k + 1;
        // Reserve no more rows than lines remain: the count comes from the file
        // (found by tests/tools_fuzz_import.rs: a huge count aborted on allocation).
        let mut rows = Vec::with_capacity(n.min(lines.len().saturating_sub(k)));
        for _ in 0..n {
            let (ln, l) = next(&mut k, "an atom row")?;
            let v: Vec<f64> = l
                .split_whitespace()
                .map(|s| s.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| bad(ln, format!("non-numeric value in `{l}`")))?;
            if v.len() != columns.len() {
                return Err(bad(
                    ln,
                    format!(
                        "{} values for {} columns ({})",
                        v.len(),
                        columns.len(),
                        columns.join(" ")
                    ),
                ));
            }
            rows.push(v);
        }
        frames.push(DumpFrame {
            step,
            boundary,
            bounds,
            columns,
            rows,
            first_row_line,
        });
    }
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::cruiser::{Cruiser, Notch};
    use crate::model::particles::Particles;
    use crate::model::walls::SimBox;

    fn sample() -> System {
        let mut p = Particles::default();
        p.push(2, 1.0, 1.0, [0.1, 1.0 / 3.0], [1e-17, -2.5]);
        p.push(1, 1.4, 1.96, [-5.0, 2.0], [0.0, 0.0]);
        p.push(5, 1.2, 1.44, [3.0, -4.0], [0.5, 0.25]);
        let c = Cruiser::new([-2.0, -6.0], 3.0, [0.0, 1.0], Notch::default());
        System {
            sim_box: SimBox::new(20.0),
            particles: p,
            cruiser: Some(c),
            time: 0.0,
        }
    }

    #[test]
    fn frame_reads_back_exactly() {
        let s = sample();
        let mut w = TrajectoryWriter::new(
            Vec::new(),
            Path::new("mem"),
            1.0,
            1.4,
            DumpOptions {
                forces: true,
                flags: true,
            },
        );
        w.write_frame(0, &s, &[0, 2, 1]).unwrap();
        w.write_frame(10, &s, &[]).unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let fr = read_frames(&text, "mem").unwrap();
        assert_eq!(fr.len(), 2);
        assert_eq!(fr[1].step, 10);
        let f = &fr[0];
        assert_eq!(f.columns.join(" "), "id type x y z radius vx vy fx fy flag");
        assert_eq!(f.bounds[0], [-10.0, 10.0]);
        assert_eq!(f.boundary, ["ff", "ff", "pp"]);
        // id order: 1 (large), 2 (small), 5 (other), then the cruiser as id 6.
        let ids: Vec<f64> = f.rows.iter().map(|r| r[0]).collect();
        assert_eq!(ids, [1.0, 2.0, 5.0, 6.0]);
        let types: Vec<f64> = f.rows.iter().map(|r| r[1]).collect();
        assert_eq!(types, [2.0, 1.0, 4.0, 3.0]);
        assert_eq!(f.rows[1][2].to_bits(), 0.1f64.to_bits());
        assert_eq!(f.rows[1][3].to_bits(), (1.0f64 / 3.0).to_bits());
        assert_eq!(f.rows[1][6].to_bits(), 1e-17f64.to_bits());
        assert_eq!(f.rows[3][5], 3.0);
        // Flags by storage slot: slot 0 (id 2) 0, slot 1 (id 1) 2, slot 2 (id 5) 1.
        let flags: Vec<f64> = f.rows.iter().map(|r| r[10]).collect();
        assert_eq!(flags, [2.0, 0.0, 1.0, 0.0]);
    }

    #[test]
    fn zero_ids_are_shifted() {
        let mut s = sample();
        s.particles.id = vec![0, 1, 2];
        let mut w = TrajectoryWriter::new(
            Vec::new(),
            Path::new("mem"),
            1.0,
            1.4,
            DumpOptions::default(),
        );
        w.write_frame(0, &s, &[]).unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let f = &read_frames(&text, "mem").unwrap()[0];
        let ids: Vec<f64> = f.rows.iter().map(|r| r[0]).collect();
        assert_eq!(ids, [1.0, 2.0, 3.0, 4.0]);
        assert_eq!(f.columns.len(), 8);
    }

    #[test]
    fn full_device_is_a_clear_error() {
        let p = Path::new("/dev/full");
        if !p.exists() {
            return;
        }
        let mut w = TrajectoryWriter::create(p, 1.0, 1.4, DumpOptions::default()).unwrap();
        let s = sample();
        let mut res = Ok(());
        for k in 0..200 {
            res = w.write_frame(k, &s, &[]);
            if res.is_err() {
                break;
            }
        }
        let e = match res {
            Err(e) => e,
            Ok(()) => w.finish().unwrap_err(),
        };
        let m = e.to_string();
        assert!(m.contains("/dev/full") && m.contains("No space"), "{m}");
    }

    #[test]
    fn a_huge_atom_count_is_an_error_not_an_abort() {
        let text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n6825176421576269112\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n-0.5 0.5\nITEM: ATOMS id x y\n1 0 0\n";
        let e = read_frames(text, "h.dump").unwrap_err().to_string();
        assert!(
            e.contains("h.dump") && e.contains("line 11") && e.contains("file ends"),
            "{e}"
        );
    }

    #[test]
    fn truncated_dump_is_refused_with_line() {
        let s = sample();
        let mut w = TrajectoryWriter::new(
            Vec::new(),
            Path::new("mem"),
            1.0,
            1.4,
            DumpOptions::default(),
        );
        w.write_frame(0, &s, &[]).unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let cut = &text[..text.len() - 20];
        let e = read_frames(cut, "t.dump").unwrap_err().to_string();
        assert!(e.contains("t.dump") && e.contains("line"), "{e}");
    }
}
