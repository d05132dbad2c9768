//! Every contact of a state, with its force and geometry, recorded through the
//! engine's own force loop ([`crate::engine::forces::accumulate`]): the stress
//! sees exactly the contacts and forces the integrator does.
//!
//! A contact joins the centre `x_i` of the particle the force `f` acts on to the
//! *other end* of its branch vector, `x_o`: the partner's centre for a particle
//! pair, the contact point for a box wall, the cruiser body or a notch wall (the
//! cruiser is a boundary here: its own stress is its surface load,
//! [`super::surface_load`]). The branch vector is `b = x_i - x_o`.
//!
//! Contact points, where each force enters the particle:
//! - pair: the midpoint of the part of the line of centres that lies in both
//!   discs, `x_c = x_i - (a_i - delta/2) n` for discs that overlap by less than a
//!   radius (`a` a radius, `delta` the overlap, `n` towards `i`), the standard
//!   choice for two bodies of one stiffness;
//! - cruiser body: the point of the disc's surface that faces the cruiser's
//!   centre, `x_i - a_i n`. The body law is soft (`eps / (a + R)^2`, 60x softer
//!   than a pair on the paper's cruiser), so particles sink into the nominal
//!   disc: in a relaxed paper-size state half the body contacts have the whole
//!   disc inside the circle (46 of 91 measured, overlaps up to 2.3 d_s). The
//!   disc stays a disc; its load enters at its surface, and the branch vector
//!   (length `a_i`) never points backwards, however deep the disc has sunk;
//! - box wall: the wall point nearest the centre (`x_i - h n`), the middle of the
//!   image-disc overlap `d_i - 2h`; the centre itself if it lies past the wall;
//! - notch wall: the nearest point of the wall segment (`x_i - offset`), the
//!   middle of its image-disc overlap.
//!
//! Gravity is a body force, not a contact: it is not recorded (the contact stress
//! carries the weight, see the hydrostatic test in `tests/stress_field.rs`).
//! Only normal forces exist in the frictionless model; frictional scenes are
//! refused ([`StressError::Frictional`]) because the tangential pass
//! (`engine/friction.rs`) sums its forces per particle, not per contact.

use crate::engine::candidates::Candidates;
use crate::engine::forces::{accumulate, ForceSink, LawContext};
use crate::model::contact_laws::{self, LawOut};
use crate::model::cruiser::Segment;
use crate::model::params::ModelParams;
use crate::model::system::System;

/// What the particle touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ContactKind {
    /// Another particle.
    Pair,
    /// A box wall.
    Wall,
    /// The cruiser's circular body.
    Body,
    /// A notch wall (segment index in [`Contact::segment`]).
    Notch,
}

impl ContactKind {
    /// Lower-case name, as in the CSV files.
    pub fn name(self) -> &'static str {
        match self {
            ContactKind::Pair => "pair",
            ContactKind::Wall => "wall",
            ContactKind::Body => "body",
            ContactKind::Notch => "notch",
        }
    }
}

/// One contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Kind.
    pub kind: ContactKind,
    /// Storage index of the particle `f` acts on.
    pub i: usize,
    /// Storage index of the partner (pairs only).
    pub j: Option<usize>,
    /// Notch wall segment (index into `Cruiser::notch_segments`), notch contacts only.
    pub segment: Option<usize>,
    /// Force on `i` (spring plus dashpot); `-f` acts on the partner or boundary.
    pub f: [f64; 2],
    /// Centre of `i`.
    pub xi: [f64; 2],
    /// Other end of the branch: partner centre (pair) or contact point.
    pub xo: [f64; 2],
    /// Contact point (middle of the overlap, see the module doc).
    pub xc: [f64; 2],
    /// Overlap.
    pub overlap: f64,
}

impl Contact {
    /// Branch vector `b = x_i - x_o`.
    #[inline]
    pub fn branch(&self) -> [f64; 2] {
        [self.xi[0] - self.xo[0], self.xi[1] - self.xo[1]]
    }

    /// Force magnitude.
    #[inline]
    pub fn magnitude(&self) -> f64 {
        self.f[0].hypot(self.f[1])
    }
}

/// The stress of a state cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StressError {
    /// The scene has friction.
    #[error("the scene is frictional (model.friction mu > 0): the stress tools need every contact force, and the tangential forces are summed per particle by the friction pass, not reported per contact; run them on frictionless scenes")]
    Frictional,
}

/// The sink that records every contact the law loop evaluates.
struct Recorder<'a> {
    sys: &'a System,
    ctx: &'a LawContext,
    segs: Vec<Segment>,
    out: Vec<Contact>,
    /// Particle and segment of the last notch call: the law loop calls the
    /// touching segments of one particle in segment order.
    last_notch: Option<(usize, usize)>,
}

impl Recorder<'_> {
    fn centre(&self, i: usize) -> [f64; 2] {
        [self.sys.particles.x[i], self.sys.particles.y[i]]
    }
}

/// Distance from the centre of a disc of radius `a` towards a body of radius `b`
/// whose centre is `r` away, to the midpoint of the part of the line of centres
/// inside both: `a - delta/2` (`delta = a + b - r`) for a partial overlap
/// (`r >= |b - a|`), 0 when the body contains the whole disc (`r <= b - a`), `r`
/// when the disc contains the whole body (`r <= a - b`).
#[inline]
fn overlap_middle(a: f64, r: f64, b: f64) -> f64 {
    let lo = (-a).max(r - b);
    let hi = a.min(r + b);
    0.5 * (lo + hi)
}

/// Unit vector of `v`, or `fallback` at zero length (the laws' own choices).
fn unit_or(v: [f64; 2], fallback: [f64; 2]) -> [f64; 2] {
    let r = v[0].hypot(v[1]);
    if r > 0.0 {
        [v[0] / r, v[1] / r]
    } else {
        fallback
    }
}

impl ForceSink for Recorder<'_> {
    const ENERGY: bool = false;

    fn pair(&mut self, i: usize, j: usize, o: &LawOut) {
        let (xi, xj) = (self.centre(i), self.centre(j));
        // The law's direction: towards i, +x at zero distance.
        let n = unit_or([xi[0] - xj[0], xi[1] - xj[1]], [1.0, 0.0]);
        let d = &self.sys.particles.d;
        let r = (xi[0] - xj[0]).hypot(xi[1] - xj[1]);
        let l = overlap_middle(0.5 * d[i], r, 0.5 * d[j]);
        self.out.push(Contact {
            kind: ContactKind::Pair,
            i,
            j: Some(j),
            segment: None,
            f: o.f,
            xi,
            xo: xj,
            xc: [xi[0] - l * n[0], xi[1] - l * n[1]],
            overlap: o.overlap,
        });
    }

    fn wall(&mut self, i: usize, o: &LawOut) {
        // The wall law is `k delta n` with `n` an axis (one component exactly 0),
        // and delta > 0: the force names its wall.
        let n = if o.f[0].abs() > o.f[1].abs() {
            [o.f[0].signum(), 0.0]
        } else {
            [0.0, o.f[1].signum()]
        };
        let xi = self.centre(i);
        // `delta = d - 2h`; a centre past the wall (h < 0) is its own contact point.
        let h = (0.5 * (self.sys.particles.d[i] - o.overlap)).max(0.0);
        let xc = [xi[0] - h * n[0], xi[1] - h * n[1]];
        self.out.push(Contact {
            kind: ContactKind::Wall,
            i,
            j: None,
            segment: None,
            f: o.f,
            xi,
            xo: xc,
            xc,
            overlap: o.overlap,
        });
    }

    fn body(&mut self, i: usize, o: &LawOut) {
        let c = self
            .sys
            .cruiser
            .as_ref()
            .expect("a body contact needs the cruiser");
        let xi = self.centre(i);
        let n = unit_or(
            [xi[0] - c.pos[0], xi[1] - c.pos[1]],
            [-c.heading[0], -c.heading[1]],
        );
        let l = 0.5 * self.sys.particles.d[i];
        let xc = [xi[0] - l * n[0], xi[1] - l * n[1]];
        self.out.push(Contact {
            kind: ContactKind::Body,
            i,
            j: None,
            segment: None,
            f: o.f,
            xi,
            xo: xc,
            xc,
            overlap: o.overlap,
        });
    }

    fn notch(&mut self, i: usize, o: &LawOut) {
        let c = self
            .sys
            .cruiser
            .as_ref()
            .expect("a notch contact needs the cruiser");
        let p = &self.sys.particles;
        let xi = self.centre(i);
        let v_ic = [p.vx[i] - c.vel[0], p.vy[i] - c.vel[1]];
        let first = match self.last_notch {
            Some((li, k)) if li == i => k + 1,
            _ => 0,
        };
        // The next segment, in the law loop's order, that this particle touches
        // by the law loop's own test.
        let k = (first..self.segs.len())
            .find(|&k| {
                let s = &self.segs[k];
                contact_laws::notch_wall(
                    s.offset_to(xi),
                    s.normal,
                    v_ic,
                    p.d[i],
                    self.ctx.eps_wall,
                    self.ctx.b_notch,
                    self.ctx.wall_energy_factor,
                )
                .overlap
                    > 0.0
            })
            .expect("the law loop called a notch contact that no segment makes");
        self.last_notch = Some((i, k));
        let off = self.segs[k].offset_to(xi);
        let xc = [xi[0] - off[0], xi[1] - off[1]];
        self.out.push(Contact {
            kind: ContactKind::Notch,
            i,
            j: None,
            segment: Some(k),
            f: o.f,
            xi,
            xo: xc,
            xc,
            overlap: o.overlap,
        });
    }

    fn gravity(&mut self, _i: usize, _o: &LawOut) {}

    fn cruiser_gravity(&mut self, _o: &LawOut) {}
}

/// Every contact of `sys` among the candidates `cand` (any detector's: the law
/// loop keeps only the touching ones), in the law loop's order: pairs, walls,
/// cruiser.
pub fn collect(
    sys: &System,
    cand: &Candidates,
    model: &ModelParams,
) -> Result<Vec<Contact>, StressError> {
    if model.friction.is_on() {
        return Err(StressError::Frictional);
    }
    let ctx = LawContext::new(model);
    let mut rec = Recorder {
        sys,
        ctx: &ctx,
        segs: sys
            .cruiser
            .as_ref()
            .map(|c| c.notch_segments().to_vec())
            .unwrap_or_default(),
        out: Vec::with_capacity(2 * sys.particles.len() + 16),
        last_notch: None,
    };
    accumulate(sys, cand, &ctx, &mut rec);
    Ok(rec.out)
}

/// Every contact of `sys`, with candidates from a fresh native detector.
pub fn collect_state(sys: &System, model: &ModelParams) -> Result<Vec<Contact>, StressError> {
    use crate::engine::detection::detector::Detector;
    let mut det = crate::engine::detection::native::VerletList::new(
        crate::engine::detection::native::VerletList::DEFAULT_SKIN,
    );
    let mut cand = Candidates::default();
    det.update(sys, &mut cand);
    collect(sys, &cand, model)
}

#[cfg(test)]
mod tests {
    use super::overlap_middle;

    #[test]
    fn overlap_middle_cases() {
        // Touching discs a = 0.5, b = 0.7 at r = 1.1: delta = 0.1, a - delta/2.
        assert!((overlap_middle(0.5, 1.1, 0.7) - 0.45).abs() < 1e-15);
        // The disc inside a body of radius 7: the disc's centre.
        assert_eq!(overlap_middle(0.5, 3.0, 7.0), 0.0);
        // Just touching from inside: r + a = b.
        assert!(overlap_middle(0.5, 6.5, 7.0).abs() < 1e-15);
        // A body inside the disc: the body's centre.
        assert!((overlap_middle(0.7, 0.1, 0.5) - 0.1).abs() < 1e-15);
        // Coincident centres.
        assert_eq!(overlap_middle(0.5, 0.0, 0.7), 0.0);
    }
}
