//! The cruiser's stress load: the contact forces on its surface per unit length
//! of outline.
//!
//! - Body: binned by the polar angle `theta = atan2(w, u)` of the contact point
//!   in the cruiser frame (0 at the heading, i.e. the notch mouth; +-180 degrees
//!   the rear), over the full circle; a bin's length is its arc `R dtheta`. (A
//!   body contact can sit at an angle inside the mouth's span: a centre just
//!   outside the channel edge feels the body law, MODEL.md.)
//! - Notch walls: binned by the distance of the contact point from each
//!   segment's first end (`Cruiser::notch_segments`: bottom, side `+t`, side `-t`).
//!
//! Per bin: the number of contacts, the total force on the cruiser in the
//! cruiser frame `(u, w)`, and the load per unit length normal to the outline
//! (compressive positive: the particles press on the cruiser) and along it.

use super::contacts::{Contact, ContactKind};
use crate::model::cruiser::Cruiser;

/// Which part of the outline a bin lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// The circular body.
    Body,
    /// Notch wall segment `k`.
    Notch(usize),
}

impl Part {
    /// Name in the CSV files: `body`, `notch0`, `notch1`, ...
    pub fn name(self) -> String {
        match self {
            Part::Body => "body".into(),
            Part::Notch(k) => format!("notch{k}"),
        }
    }
}

/// Bins of the outline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadSpec {
    /// Bins over the full circle (default 36: 10 degrees, about one small diameter of
    /// arc on the paper's cruiser).
    pub body_bins: usize,
    /// Bins per notch wall (default 4: half a small diameter on the paper's notch).
    pub notch_bins: usize,
}

impl Default for LoadSpec {
    fn default() -> Self {
        Self {
            body_bins: 36,
            notch_bins: 4,
        }
    }
}

/// One bin of the outline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadBin {
    /// Where.
    pub part: Part,
    /// Start: degrees (body) or distance from the segment's first end (notch).
    pub lo: f64,
    /// End, same unit.
    pub hi: f64,
    /// Length of outline covered.
    pub length: f64,
    /// Contacts in the bin.
    pub contacts: u32,
    /// Total force on the cruiser, cruiser frame `(u, w)`.
    pub force: [f64; 2],
    /// Normal load per unit length, compressive positive.
    pub normal: f64,
    /// Tangential force on the cruiser per unit length, along increasing `theta`
    /// (body) or from the segment's first end to its second (notch).
    pub tangential: f64,
}

/// The load on the whole outline.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceLoad {
    /// Body bins first (by angle), then each notch wall's.
    pub bins: Vec<LoadBin>,
    /// Total contact force on the cruiser, lab frame.
    pub total: [f64; 2],
}

fn empty(part: Part, lo: f64, hi: f64, length: f64) -> LoadBin {
    LoadBin {
        part,
        lo,
        hi,
        length,
        contacts: 0,
        force: [0.0; 2],
        normal: 0.0,
        tangential: 0.0,
    }
}

/// The empty bins of `c`'s outline.
pub fn bins(c: &Cruiser, spec: &LoadSpec) -> Vec<LoadBin> {
    let nb = spec.body_bins.max(1);
    let dth = 360.0 / nb as f64;
    let mut v: Vec<LoadBin> = (0..nb)
        .map(|k| {
            let lo = -180.0 + k as f64 * dth;
            empty(Part::Body, lo, lo + dth, c.radius * dth.to_radians())
        })
        .collect();
    let nn = spec.notch_bins.max(1);
    for (k, s) in c.notch_segments().iter().enumerate() {
        let len = (s.b[0] - s.a[0]).hypot(s.b[1] - s.a[1]);
        let ds = len / nn as f64;
        for m in 0..nn {
            v.push(empty(
                Part::Notch(k),
                m as f64 * ds,
                (m + 1) as f64 * ds,
                ds,
            ));
        }
    }
    v
}

/// The surface load of `c` from the contacts of its state.
pub fn surface_load(c: &Cruiser, contacts: &[Contact], spec: &LoadSpec) -> SurfaceLoad {
    let mut bins = bins(c, spec);
    let nb = spec.body_bins.max(1);
    let nn = spec.notch_bins.max(1);
    let segs = c.notch_segments();
    let (e, t) = (c.heading, c.tangent());
    let frame = |v: [f64; 2]| [v[0] * e[0] + v[1] * e[1], v[0] * t[0] + v[1] * t[1]];
    let mut total = [0.0; 2];
    for ct in contacts {
        let on_c = [-ct.f[0], -ct.f[1]];
        let (k, n_out, along) = match ct.kind {
            ContactKind::Body => {
                let (u, w) = c.frame(ct.xc);
                let th = w.atan2(u).to_degrees();
                let k = (((th + 180.0) / 360.0 * nb as f64).floor() as usize).min(nb - 1);
                let r = u.hypot(w);
                let (nu, nw) = if r > 0.0 { (u / r, w / r) } else { (-1.0, 0.0) };
                // Back to the lab frame: n = nu e + nw t; the tangent is n turned +90.
                let n = [nu * e[0] + nw * t[0], nu * e[1] + nw * t[1]];
                (k, n, [-n[1], n[0]])
            }
            ContactKind::Notch => {
                let s = ct.segment.expect("a notch contact names its segment");
                let seg = &segs[s];
                let ab = [seg.b[0] - seg.a[0], seg.b[1] - seg.a[1]];
                let len = ab[0].hypot(ab[1]);
                let dir = [ab[0] / len, ab[1] / len];
                let pos = (ct.xc[0] - seg.a[0]) * dir[0] + (ct.xc[1] - seg.a[1]) * dir[1];
                let m = ((pos / len * nn as f64).floor().max(0.0) as usize).min(nn - 1);
                (nb + s * nn + m, seg.normal, dir)
            }
            ContactKind::Pair | ContactKind::Wall => continue,
        };
        total[0] += on_c[0];
        total[1] += on_c[1];
        let b = &mut bins[k];
        b.contacts += 1;
        let fc = frame(on_c);
        b.force[0] += fc[0];
        b.force[1] += fc[1];
        // The particle's force f pushes outward where it presses on the cruiser.
        b.normal += (ct.f[0] * n_out[0] + ct.f[1] * n_out[1]) / b.length;
        b.tangential += (on_c[0] * along[0] + on_c[1] * along[1]) / b.length;
    }
    SurfaceLoad { bins, total }
}
