//! State files: a complete state as CSV with a header, so a run can restart from a
//! file and other tools (pandas with `comment='#'`, LAMMPS converters) can read it.
//!
//! ```text
//! # cruiser-state 1
//! # time = 123.45
//! # box_side = 75.6
//! kind,id,diameter,mass,x,y,vx,vy,heading_x,heading_y,notch_width,notch_depth,fixed
//! cruiser,0,15.12,228.6,0,-15.1,0,0,0,1,2,2,false
//! particle,1,1,1,3.2,-7.5,0.001,0,,,,,
//! ```
//! Floats are written in Rust's shortest round-trip form: reading a file back
//! gives the bit-identical state. Particles are written in id order.
//!
//! A cruiser whose indentation is not the rectangle of `notch_width x
//! notch_depth` has one more line, `# notch_shape = ...` (the shape as
//! [`Shape::to_text`] writes it: `v`, `trapezoid 1.5`, `rounded 16`,
//! `polygon u0 w0 u1 w1 ...`); its `notch_width` and `notch_depth` are then the
//! mouth's width and the depth (a polygon's, derived from its vertices). A build
//! without shapes refuses such a file (the line is not a number).

use crate::model::cruiser::{Cruiser, Notch};
use crate::model::indentation::Shape;
use crate::model::particles::Particles;
use crate::model::system::System;
use crate::model::walls::SimBox;
use std::fmt::Write as _;
use std::path::Path;

/// A state file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    /// The file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A malformed line or value.
    #[error("{file}: line {line}: {message}")]
    Format {
        /// The file.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

const HEADER: &str =
    "kind,id,diameter,mass,x,y,vx,vy,heading_x,heading_y,notch_width,notch_depth,fixed";

/// The state as CSV text.
pub fn to_csv(sys: &System) -> String {
    let mut s = String::with_capacity(64 * (sys.particles.len() + 4));
    let _ = writeln!(s, "# cruiser-state 1");
    let _ = writeln!(s, "# time = {}", sys.time);
    let _ = writeln!(s, "# box_side = {}", sys.sim_box.side);
    if let Some(c) = &sys.cruiser {
        let shape = c.shape();
        if shape != Shape::Rectangle {
            let _ = writeln!(s, "# notch_shape = {}", shape.to_text());
        }
    }
    let _ = writeln!(s, "{HEADER}");
    if let Some(c) = &sys.cruiser {
        let _ = writeln!(
            s,
            "cruiser,0,{},{},{},{},{},{},{},{},{},{},{}",
            2.0 * c.radius,
            c.mass,
            c.pos[0],
            c.pos[1],
            c.vel[0],
            c.vel[1],
            c.heading[0],
            c.heading[1],
            c.notch.width,
            c.notch.depth,
            c.fixed
        );
    }
    let p = &sys.particles;
    for i in p.order_by_id() {
        let _ = writeln!(
            s,
            "particle,{},{},{},{},{},{},{},,,,,",
            p.id[i], p.d[i], p.m[i], p.x[i], p.y[i], p.vx[i], p.vy[i]
        );
    }
    s
}

/// Write a state file atomically.
pub fn write(sys: &System, path: &Path) -> Result<(), StateError> {
    crate::io::output::atomic_write(path, to_csv(sys).as_bytes()).map_err(|source| StateError::Io {
        file: path.display().to_string(),
        source,
    })
}

/// Read a state file.
pub fn read(path: &Path) -> Result<System, StateError> {
    let text = std::fs::read_to_string(path).map_err(|source| StateError::Io {
        file: path.display().to_string(),
        source,
    })?;
    from_csv(&text, &path.display().to_string())
}

/// Parse state CSV text; `file` is only used in messages. Refuses non-finite
/// numbers, naming the particle and the field.
pub fn from_csv(text: &str, file: &str) -> Result<System, StateError> {
    let err = |line: usize, message: String| StateError::Format {
        file: file.to_string(),
        line,
        message,
    };
    let mut time = None;
    let mut side = None;
    let mut header_seen = false;
    let mut particles = Particles::default();
    let mut cruiser = None;
    let mut seen = std::collections::HashMap::new();
    let mut shape = Shape::Rectangle;
    for (ln, raw) in text.lines().enumerate() {
        let line = ln + 1;
        let t = raw.trim();
        if t.is_empty() {
            continue;
        }
        if let Some(meta) = t.strip_prefix('#') {
            if let Some((k, v)) = meta.split_once('=') {
                if k.trim() == "notch_shape" {
                    if cruiser.is_some() {
                        return Err(err(
                            line,
                            "`notch_shape` must come before the cruiser row".into(),
                        ));
                    }
                    shape = Shape::from_text(v.trim())
                        .map_err(|e| err(line, format!("notch_shape: {e}")))?;
                    continue;
                }
                let v: f64 = v
                    .trim()
                    .parse()
                    .map_err(|_| err(line, format!("bad number in `{t}`")))?;
                if !v.is_finite() {
                    return Err(err(line, format!("`{}` is not finite ({v})", k.trim())));
                }
                match k.trim() {
                    "time" => time = Some(v),
                    "box_side" => side = Some(v),
                    _ => {}
                }
            }
            continue;
        }
        if !header_seen {
            if t != HEADER {
                return Err(err(line, format!("expected the header `{HEADER}`")));
            }
            header_seen = true;
            continue;
        }
        let f: Vec<&str> = t.split(',').map(str::trim).collect();
        if f.len() != 13 {
            return Err(err(line, format!("expected 13 fields, found {}", f.len())));
        }
        let id: u64 = f[1]
            .parse()
            .map_err(|_| err(line, format!("bad id `{}`", f[1])))?;
        let names = [
            "",
            "",
            "diameter",
            "mass",
            "x",
            "y",
            "vx",
            "vy",
            "heading_x",
            "heading_y",
            "notch_width",
            "notch_depth",
        ];
        let num = |k: usize| -> Result<f64, StateError> {
            let v: f64 = f[k].parse().map_err(|_| {
                err(
                    line,
                    format!(
                        "{} id {id}: field `{}` = `{}` is not a number",
                        f[0], names[k], f[k]
                    ),
                )
            })?;
            if !v.is_finite() {
                return Err(err(
                    line,
                    format!("{} id {id}: field `{}` is not finite ({v})", f[0], names[k]),
                ));
            }
            Ok(v)
        };
        let (d, m) = (num(2)?, num(3)?);
        if d <= 0.0 || m <= 0.0 {
            return Err(err(
                line,
                format!("{} id {id}: diameter and mass must be positive", f[0]),
            ));
        }
        let pos = [num(4)?, num(5)?];
        let vel = [num(6)?, num(7)?];
        match f[0] {
            "particle" => {
                // Ids label particles for good (outputs, friction histories).
                if let Some(first) = seen.insert(id, line) {
                    return Err(err(
                        line,
                        format!("particle id {id} appears twice (first on line {first})"),
                    ));
                }
                particles.push(id, d, m, pos, vel)
            }
            "cruiser" => {
                if cruiser.is_some() {
                    return Err(err(line, "more than one cruiser".into()));
                }
                let heading = [num(8)?, num(9)?];
                if heading[0].hypot(heading[1]) < 1e-12 {
                    return Err(err(line, "cruiser heading is zero".into()));
                }
                let notch = Notch {
                    width: num(10)?,
                    depth: num(11)?,
                };
                let mut c = Cruiser::with_shape(pos, 0.5 * d, heading, notch, &shape)
                    .map_err(|e| err(line, e.to_string()))?;
                // A heading we wrote is a unit vector already: keep its bits
                // (normalising it again may change the last one, and a resumed
                // run would then differ from an uninterrupted one).
                if (heading[0].hypot(heading[1]) - 1.0).abs() <= 4.0 * f64::EPSILON {
                    c.heading = heading;
                }
                // Huge components overflow the normalisation to a zero heading.
                if !(c.heading.iter().all(|v| v.is_finite())
                    && (c.heading[0].hypot(c.heading[1]) - 1.0).abs() < 1e-6)
                {
                    return Err(err(
                        line,
                        format!(
                            "cruiser heading ({}, {}) cannot be normalised",
                            heading[0], heading[1]
                        ),
                    ));
                }
                // A polygon's sizes are derived: the columns must say the same.
                if (c.notch.width - notch.width).abs() > 1e-9
                    || (c.notch.depth - notch.depth).abs() > 1e-9
                {
                    return Err(err(
                        line,
                        format!(
                            "notch_width, notch_depth = {}, {} differ from the notch_shape polygon's {}, {}",
                            notch.width, notch.depth, c.notch.width, c.notch.depth
                        ),
                    ));
                }
                c.mass = m;
                c.vel = vel;
                c.fixed = f[12] == "true";
                cruiser = Some(c);
            }
            k => {
                return Err(err(
                    line,
                    format!("unknown kind `{k}` (expected particle or cruiser)"),
                ))
            }
        }
    }
    let side = side.ok_or_else(|| err(0, "missing `# box_side = ...` line".into()))?;
    if side <= 0.0 {
        return Err(err(0, format!("box_side must be positive, found {side}")));
    }
    Ok(System {
        sim_box: SimBox::new(side),
        particles,
        cruiser,
        time: time.unwrap_or(0.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> System {
        let mut p = Particles::default();
        p.push(7, 1.0, 1.0, [0.1, 1.0 / 3.0], [1e-17, -2.5]);
        p.push(3, 1.37, 1.37f64.powi(2), [-5.0, 2.0], [0.0, 0.0]);
        let mut c = Cruiser::new(
            [0.3, -4.0],
            3.0,
            [0.6, 0.8],
            Notch {
                width: 1.5,
                depth: 1.0,
            },
        );
        c.vel = [0.01, std::f64::consts::PI];
        System {
            sim_box: SimBox::new(20.0),
            particles: p,
            cruiser: Some(c),
            time: 12.345678901234567,
        }
    }

    #[test]
    fn round_trip_is_bit_identical() {
        let s = sample();
        let back = from_csv(&to_csv(&s), "mem").unwrap();
        // Written in id order: compare per id.
        let o = s.particles.order_by_id();
        for (k, &i) in o.iter().enumerate() {
            assert_eq!(back.particles.id[k], s.particles.id[i]);
            assert_eq!(back.particles.x[k].to_bits(), s.particles.x[i].to_bits());
            assert_eq!(back.particles.vx[k].to_bits(), s.particles.vx[i].to_bits());
            assert_eq!(back.particles.d[k].to_bits(), s.particles.d[i].to_bits());
        }
        assert_eq!(back.cruiser, s.cruiser);
        assert_eq!(back.time.to_bits(), s.time.to_bits());
    }

    #[test]
    fn a_duplicate_id_is_refused_naming_both_lines() {
        let text = to_csv(&sample());
        let row = text.lines().find(|l| l.starts_with("particle,7,")).unwrap();
        let e = from_csv(&format!("{text}{row}\n"), "s.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.csv: line 8") && e.contains("id 7 appears twice (first on line 7)"),
            "{e}"
        );
    }

    #[test]
    fn a_unit_heading_keeps_its_bits_and_others_are_normalised() {
        // Found by tests/tools_fuzz_state.rs: (-0.0023893768505387305,
        // -0.9999971454350588) was normalised again to ...387300, ...350587.
        let mut s = sample();
        let h = [-0.0023893768505387305, -0.9999971454350588];
        s.cruiser.as_mut().unwrap().heading = h;
        let back = from_csv(&to_csv(&s), "mem").unwrap();
        assert_eq!(back.cruiser.unwrap().heading, h);
        let text = to_csv(&s).replace("-0.0023893768505387305,-0.9999971454350588", "3,4");
        let c = from_csv(&text, "mem").unwrap().cruiser.unwrap();
        assert_eq!(c.heading, [0.6, 0.8]);
    }

    #[test]
    fn a_heading_that_cannot_be_normalised_is_refused() {
        // Found by tests/tools_fuzz_state.rs: it loaded and wrote back as (0, 0).
        let text = to_csv(&sample()).replace(",0.6,0.8,", ",1e300,1e300,");
        let e = from_csv(&text, "s.csv").unwrap_err().to_string();
        assert!(
            e.contains("s.csv: line 5") && e.contains("cannot be normalised"),
            "{e}"
        );
    }

    #[test]
    fn every_shape_round_trips_bit_identically() {
        let u1 = (9.0f64 - 0.64).sqrt();
        for shape in [
            Shape::V,
            Shape::Trapezoid { bottom_width: 0.7 },
            Shape::Rounded { segments: 7 },
            Shape::Polygon {
                vertices: vec![[u1, -0.8], [1.5, -0.2], [2.0, 0.3], [u1, 0.8]],
            },
        ] {
            let mut s = sample();
            let old = s.cruiser.take().unwrap();
            let notch = Notch {
                width: 1.6,
                depth: 1.2,
            };
            let mut c = Cruiser::with_shape(old.pos, 3.0, old.heading, notch, &shape).unwrap();
            c.vel = old.vel;
            s.cruiser = Some(c);
            let text = to_csv(&s);
            assert!(text.contains("# notch_shape = "), "{text}");
            let back = from_csv(&text, "mem").unwrap();
            assert_eq!(back.cruiser, s.cruiser, "{shape:?}");
            assert_eq!(to_csv(&back), text);
        }
        // The rectangle writes no shape line: files as before.
        assert!(!to_csv(&sample()).contains("notch_shape"));
        // A polygon whose size columns were edited is refused.
        let mut s = sample();
        let c = s.cruiser.take().unwrap();
        let v = vec![[u1, -0.8], [1.5, 0.0], [u1, 0.8]];
        s.cruiser = Some(
            Cruiser::with_shape(
                c.pos,
                3.0,
                c.heading,
                c.notch,
                &Shape::Polygon { vertices: v },
            )
            .unwrap(),
        );
        let text = to_csv(&s);
        let w = format!(",{},", s.cruiser.as_ref().unwrap().notch.width);
        let e = from_csv(&text.replacen(&w, ",1.7,", 1), "s.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("differ from the notch_shape polygon"), "{e}");
        let e = from_csv(
            &text.replace("# notch_shape = polygon", "# notch_shape = hexagon"),
            "s.csv",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("s.csv") && e.contains("unknown shape"), "{e}");
    }

    #[test]
    fn no_cruiser_is_fine() {
        let mut s = sample();
        s.cruiser = None;
        assert!(from_csv(&to_csv(&s), "mem").unwrap().cruiser.is_none());
    }

    #[test]
    fn nan_is_refused_naming_particle_and_field() {
        let text = to_csv(&sample()).replace("particle,7,1,1,0.1,", "particle,7,1,1,NaN,");
        let e = from_csv(&text, "s.csv").unwrap_err().to_string();
        assert!(
            e.contains("id 7") && e.contains("`x`") && e.contains("s.csv"),
            "{e}"
        );
        let text = to_csv(&sample()).replace(",-2.5,", ",inf,");
        let e = from_csv(&text, "s.csv").unwrap_err().to_string();
        assert!(e.contains("id 7") && e.contains("`vy`"), "{e}");
    }
}
