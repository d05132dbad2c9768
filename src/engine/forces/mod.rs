//! Force evaluation: the one loop over contact candidates that applies the laws of
//! [`crate::contact_laws`], shared by every backend.
//!
//! A backend ([`crate::detection`]) only fills a [`Candidates`] list, a superset of
//! the touching pairs; here each candidate is evaluated from the current exact
//! geometry, so a candidate that is not touching adds nothing. The loop is written
//! once, generic over a [`ForceSink`]: the integrator's sink only sums forces (and
//! energies when asked), the diagnostic sink keeps every term per particle.

use crate::contact_laws::{self, LawOut};
use crate::cruiser::Cruiser;
use crate::detection::Moved;
use crate::params::ModelParams;
use crate::system::System;
use crate::walls::Wall;

/// Contact candidates produced by a detector.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Candidates {
    /// Particle pairs `(i, j)`, storage indices, each pair once.
    pub pairs: Vec<[u32; 2]>,
    /// Particle-wall candidates: storage index and wall.
    pub walls: Vec<(u32, Wall)>,
    /// Particles that may touch the cruiser (body or notch), each once.
    pub cruiser: Vec<u32>,
}

impl Candidates {
    /// Empty all lists, keeping their capacity.
    pub fn clear(&mut self) {
        self.pairs.clear();
        self.walls.clear();
        self.cruiser.clear();
    }
}

/// Potential-energy terms of MODEL.md plus kinetic energy.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energies {
    /// Kinetic energy of particles and cruiser.
    pub kinetic: f64,
    /// `V_pair`: particle-particle springs.
    pub pair: f64,
    /// `V_wall`: particle-box wall springs.
    pub wall: f64,
    /// `V_cruiser`: particle-cruiser body springs.
    pub cruiser: f64,
    /// `V_notch`: particle-notch wall springs.
    pub notch: f64,
    /// `V_G`: gravity, measured from the floor.
    pub gravity: f64,
    /// Tangential (friction) springs; 0 in frictionless scenes.
    pub tangential: f64,
}

impl Energies {
    /// All springs: `V_pair + V_wall + V_cruiser + V_notch` (+ tangential springs).
    pub fn elastic(&self) -> f64 {
        self.pair + self.wall + self.cruiser + self.notch + self.tangential
    }
    /// `V_tot = V_elastic + V_G`, the relaxation criterion's energy.
    pub fn potential(&self) -> f64 {
        self.elastic() + self.gravity
    }
    /// Kinetic plus potential.
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential()
    }
}

/// Per-step constants, computed once from the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawContext {
    /// `eps`.
    pub eps: f64,
    /// `eps_W`.
    pub eps_wall: f64,
    /// `b`.
    pub b: f64,
    /// `b_C`.
    pub b_notch: f64,
    /// `g` (0 means no gravity term at all).
    pub g: f64,
    /// `(sin, cos)` of a tilted gravity (`None`: along `-y`).
    pub tilt: Option<[f64; 2]>,
    /// Wall potential factor (1/4 or 1/2).
    pub wall_energy_factor: f64,
}

impl LawContext {
    /// Constants of `model`.
    pub fn new(model: &ModelParams) -> Self {
        Self {
            eps: model.eps,
            eps_wall: model.eps_wall(),
            b: model.damping,
            b_notch: model.notch_damping(),
            g: model.gravity,
            tilt: model.gravity_tilt_sin_cos(),
            wall_energy_factor: model.wall_energy_factor(),
        }
    }
}

/// Receives every evaluated term. `ENERGY = false` lets the compiler drop the
/// energy bookkeeping from the integrator's loop.
pub trait ForceSink {
    /// Whether energies are wanted.
    const ENERGY: bool;
    /// A particle pair: `o.f` acts on `i`, `-o.f` on `j`.
    fn pair(&mut self, i: usize, j: usize, o: &LawOut);
    /// A box wall on `i`.
    fn wall(&mut self, i: usize, o: &LawOut);
    /// The cruiser body on `i` (`-o.f` on the cruiser).
    fn body(&mut self, i: usize, o: &LawOut);
    /// A notch wall on `i` (`-o.f` on the cruiser).
    fn notch(&mut self, i: usize, o: &LawOut);
    /// Gravity on particle `i`.
    fn gravity(&mut self, i: usize, o: &LawOut);
    /// Gravity on the cruiser.
    fn cruiser_gravity(&mut self, o: &LawOut);
}

/// Evaluate every law on the candidates, feeding `sink`. Order: gravity, pairs,
/// walls, cruiser (a fixed order, so a run is bit-reproducible).
pub fn accumulate<S: ForceSink>(sys: &System, cand: &Candidates, ctx: &LawContext, sink: &mut S) {
    let p = &sys.particles;
    let (x, y, vx, vy, d) = (&p.x[..], &p.y[..], &p.vx[..], &p.vy[..], &p.d[..]);
    let half = sys.sim_box.half();

    if ctx.g != 0.0 {
        match ctx.tilt {
            None => {
                for (i, (&m, &yi)) in p.m.iter().zip(y).enumerate() {
                    sink.gravity(i, &contact_laws::gravity(m, yi, ctx.g, half));
                }
                if let Some(c) = &sys.cruiser {
                    sink.cruiser_gravity(&contact_laws::gravity(c.mass, c.pos[1], ctx.g, half));
                }
            }
            Some(sc) => {
                for i in 0..p.len() {
                    let o = contact_laws::gravity_tilted(p.m[i], x[i], y[i], ctx.g, sc, half);
                    sink.gravity(i, &o);
                }
                if let Some(c) = &sys.cruiser {
                    let o =
                        contact_laws::gravity_tilted(c.mass, c.pos[0], c.pos[1], ctx.g, sc, half);
                    sink.cruiser_gravity(&o);
                }
            }
        }
    }

    for &[i, j] in &cand.pairs {
        let (i, j) = (i as usize, j as usize);
        let dij = 0.5 * (d[i] + d[j]);
        let o = contact_laws::pair(
            [x[i] - x[j], y[i] - y[j]],
            [vx[i] - vx[j], vy[i] - vy[j]],
            dij,
            ctx.eps,
            ctx.b,
        );
        if o.overlap > 0.0 {
            sink.pair(i, j, &o);
        }
    }

    walls_and_cruiser(sys, cand, ctx, sink);
}

/// The wall and cruiser terms of [`accumulate`] (the last two of its four stages).
fn walls_and_cruiser<S: ForceSink>(
    sys: &System,
    cand: &Candidates,
    ctx: &LawContext,
    sink: &mut S,
) {
    let p = &sys.particles;
    let (x, y, d) = (&p.x[..], &p.y[..], &p.d[..]);
    for &(i, w) in &cand.walls {
        let i = i as usize;
        let h = sys.sim_box.distance(w, x[i], y[i]);
        let o = contact_laws::wall(
            h,
            w.inward_normal(),
            d[i],
            ctx.eps_wall,
            ctx.wall_energy_factor,
        );
        if o.overlap > 0.0 {
            sink.wall(i, &o);
        }
    }

    if let Some(c) = &sys.cruiser {
        cruiser_contacts(c, sys, cand, ctx, sink);
    }
}

/// Per-pair constants of the candidate pairs, for the integrator's fast kernel
/// ([`forces_only`]): `d_ij = (d_i + d_j)/2` and `k_ij = eps / d_ij^2`, computed
/// once per detection by exactly the arithmetic of [`contact_laws::pair`], so the
/// kernel's forces are bit-identical to [`accumulate`]'s.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PairTable {
    /// `d_ij` per candidate pair (same order as [`Candidates::pairs`]).
    pub dij: Vec<f64>,
    /// `eps / d_ij^2` per candidate pair.
    pub k: Vec<f64>,
    /// Particle count the table was built for (indices checked against it).
    n: usize,
    /// `eps` it was built with.
    eps: f64,
    /// Two-thread split of the pair loop, if it pays (see [`PairTable::PARALLEL_MIN`]).
    split: Option<Split>,
    /// Scratch of the AVX2 kernel: `[x, y, vx, vy]` per particle (one aligned
    /// 256-bit load per particle instead of four gathers).
    rows: Vec<Row>,
    /// Scratch of the AVX2 kernel: `[fx, fy]` per particle (one 128-bit
    /// read-modify-write per particle and pair instead of two scalar ones).
    acc: Vec<F2>,
}

/// One particle's `[x, y, vx, vy]`, 32-byte aligned.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(32))]
struct Row([f64; 4]);

/// One particle's force `[fx, fy]`, 16-byte aligned.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(16))]
struct F2([f64; 2]);

/// The owner-computes split of the pair loop: particles `< split` are summed by the
/// first thread over pairs `..end0`, the others by the second over pairs `start1..`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Split {
    split: usize,
    end0: usize,
    start1: usize,
}

impl PairTable {
    /// Rebuild for `cand` and the diameters `d`. Panics if a pair index is out of
    /// range (the kernel relies on this check).
    pub fn build(&mut self, cand: &Candidates, d: &[f64], eps: f64) {
        let n = d.len();
        self.dij.clear();
        self.k.clear();
        self.dij.reserve(cand.pairs.len());
        self.k.reserve(cand.pairs.len());
        for &[i, j] in &cand.pairs {
            let (i, j) = (i as usize, j as usize);
            assert!(i < n && j < n, "pair index out of range");
            let dij = 0.5 * (d[i] + d[j]);
            self.dij.push(dij);
            self.k.push(eps / (dij * dij));
        }
        self.n = n;
        self.eps = eps;
        self.split = None;
        if Self::parallel(n) {
            let split = n / 2;
            let p = &cand.pairs;
            let end0 = p
                .iter()
                .rposition(|&[i, j]| (i.min(j) as usize) < split)
                .map_or(0, |k| k + 1);
            let start1 = p
                .iter()
                .position(|&[i, j]| (i.max(j) as usize) >= split)
                .unwrap_or(p.len());
            // Worth it only if the two ranges barely overlap (storage sorted by
            // cell, as `Simulation::sort_by_cell` makes it).
            if end0.saturating_sub(start1) < p.len() / 8 {
                self.split = Some(Split {
                    split,
                    end0,
                    start1,
                });
            }
        }
    }

    /// Particle count from which the pair loop runs on two threads (when the
    /// rayon pool has two and the storage is sorted by cell), and the drift pass
    /// and the unpacking of the forces as well (any storage order).
    pub const PARALLEL_MIN: usize = 50_000;

    /// Whether the per-particle passes over `n` particles run on two threads.
    pub fn parallel(n: usize) -> bool {
        n >= Self::PARALLEL_MIN && rayon::current_num_threads() >= 2
    }

    /// Whether the table is valid for `cand`, `n` particles and `eps`.
    pub fn fits(&self, cand: &Candidates, n: usize, eps: f64) -> bool {
        self.n == n && self.dij.len() == cand.pairs.len() && self.eps == eps
    }
}

/// The integrator's force pass without energies: the same terms, the same order and
/// bit-identical sums as [`accumulate`] with a `SumSink<false>`, written for speed
/// (gravity fused with the zeroing, a branch-free, chunked pair kernel on the
/// precomputed [`PairTable`], compiled for AVX2 when the CPU has it). Overwrites
/// `fx`, `fy` and returns the force on the cruiser.
///
/// Bit-identity: a pair that does not touch adds `+0.0`, which leaves every sum
/// unchanged (a force sum starting from `+0.0` is never `-0.0` in round-to-nearest).
pub fn forces_only(
    sys: &System,
    cand: &Candidates,
    table: &mut PairTable,
    ctx: &LawContext,
    fx: &mut [f64],
    fy: &mut [f64],
) -> [f64; 2] {
    forces_only_prepared(sys, cand, table, ctx, fx, fy, false, false).0
}

/// [`forces_only`]; `rows_ready`: the kernel's rows and accumulators were filled
/// from the current state by [`kick_drift_pass`] (which said so). `keep_in_acc`:
/// leave the particle forces in the kernel's accumulators (`fx`, `fy` untouched),
/// for the next [`kick_drift_pass`] to read; the second value returned says whether
/// that happened (only on the AVX2 path).
#[allow(clippy::too_many_arguments)]
pub(crate) fn forces_only_prepared(
    sys: &System,
    cand: &Candidates,
    table: &mut PairTable,
    ctx: &LawContext,
    fx: &mut [f64],
    fy: &mut [f64],
    rows_ready: bool,
    keep_in_acc: bool,
) -> ([f64; 2], bool) {
    let p = &sys.particles;
    let n = p.len();
    assert!(table.fits(cand, n, ctx.eps), "pair table out of date");
    assert!(fx.len() == n && fy.len() == n);
    assert!(p.vx.len() == n && p.vy.len() == n && p.y.len() == n && p.m.len() == n);
    let g = ctx.g;
    let mut fc = [0.0; 2];
    if g != 0.0 {
        if let Some(c) = &sys.cruiser {
            match ctx.tilt {
                None => fc[1] += -c.mass * g,
                Some([sn, cs]) => {
                    let mg = c.mass * g;
                    fc[0] += mg * sn;
                    fc[1] += -(mg * cs);
                }
            }
        }
    }
    #[cfg(target_arch = "x86_64")]
    {
        // The AVX2 kernel knows gravity along -y only; a tilted gravity (an
        // option for tests and inclines) takes the portable path.
        if ctx.tilt.is_none() && std::arch::is_x86_feature_detected!("avx2") {
            aos::pair_forces(cand, table, p, ctx, rows_ready);
            // The walls and the cruiser into the accumulators: each component sees
            // the operations of `SumSink`, in the same order.
            let mut sink = AccSink {
                acc: &mut table.acc[..n],
                fc,
            };
            walls_and_cruiser(sys, cand, ctx, &mut sink);
            let fc = sink.fc;
            if !keep_in_acc {
                aos::unpack_all(&table.acc, fx, fy);
            }
            return (fc, keep_in_acc);
        }
    }
    fx.fill(0.0);
    if let (true, Some([s, c])) = (g != 0.0, ctx.tilt) {
        // Tilted gravity: the terms of `contact_laws::gravity_tilted`.
        for i in 0..n {
            let mg = p.m[i] * g;
            fx[i] = 0.0 + mg * s;
            fy[i] = 0.0 + -(mg * c);
        }
    } else if g != 0.0 {
        // `0.0 + (-m g)`: exactly the zeroed array plus the gravity term.
        for (f, &m) in fy.iter_mut().zip(&p.m) {
            *f = 0.0 + -m * g;
        }
    } else {
        fy.fill(0.0);
    }
    pair_forces(cand, table, p, ctx.b, fx, fy);
    let mut sink = SumSink::<false>::new(fx, fy);
    sink.fc = fc;
    walls_and_cruiser(sys, cand, ctx, &mut sink);
    (sink.fc, false)
}

/// [`SumSink<false>`] on the AVX2 kernel's `[fx, fy]` accumulators.
struct AccSink<'a> {
    acc: &'a mut [F2],
    fc: [f64; 2],
}

impl ForceSink for AccSink<'_> {
    const ENERGY: bool = false;
    #[inline(always)]
    fn pair(&mut self, i: usize, j: usize, o: &LawOut) {
        self.acc[i].0[0] += o.f[0];
        self.acc[i].0[1] += o.f[1];
        self.acc[j].0[0] -= o.f[0];
        self.acc[j].0[1] -= o.f[1];
    }
    #[inline(always)]
    fn wall(&mut self, i: usize, o: &LawOut) {
        self.acc[i].0[0] += o.f[0];
        self.acc[i].0[1] += o.f[1];
    }
    #[inline(always)]
    fn body(&mut self, i: usize, o: &LawOut) {
        self.acc[i].0[0] += o.f[0];
        self.acc[i].0[1] += o.f[1];
        self.fc[0] -= o.f[0];
        self.fc[1] -= o.f[1];
    }
    #[inline(always)]
    fn notch(&mut self, i: usize, o: &LawOut) {
        self.body(i, o);
    }
    #[inline(always)]
    fn gravity(&mut self, i: usize, o: &LawOut) {
        self.acc[i].0[1] += o.f[1];
    }
    #[inline(always)]
    fn cruiser_gravity(&mut self, o: &LawOut) {
        self.fc[1] += o.f[1];
    }
}

fn pair_forces(
    cand: &Candidates,
    t: &PairTable,
    p: &crate::particles::Particles,
    b: f64,
    fx: &mut [f64],
    fy: &mut [f64],
) {
    let pairs = &cand.pairs[..];
    let k = Kernel {
        pairs,
        dij: &t.dij[..pairs.len()],
        kij: &t.k[..pairs.len()],
        x: &p.x,
        y: &p.y,
        vx: &p.vx,
        vy: &p.vy,
        b,
    };
    if let Some(s) = t.split {
        // Owner computes: each half of the particles is summed by one thread, which
        // walks (in list order) the part of the pair list that can touch it and
        // adds only to its own particles. Every particle therefore receives its
        // contributions in exactly the serial order: bit-identical to one thread.
        let (fx0, fx1) = fx.split_at_mut(s.split);
        let (fy0, fy1) = fy.split_at_mut(s.split);
        let (k0, k1) = (k.range(0, s.end0), k.range(s.start1, pairs.len()));
        rayon::join(
            || dispatch::<true>(&k0, 0, fx0, fy0),
            || dispatch::<true>(&k1, s.split, fx1, fy1),
        );
    } else {
        dispatch::<false>(&k, 0, fx, fy);
    }
}

/// Inputs of the pair kernel (a contiguous part of the candidate list).
struct Kernel<'a> {
    pairs: &'a [[u32; 2]],
    dij: &'a [f64],
    kij: &'a [f64],
    x: &'a [f64],
    y: &'a [f64],
    vx: &'a [f64],
    vy: &'a [f64],
    b: f64,
}

impl<'a> Kernel<'a> {
    fn range(&self, a: usize, b: usize) -> Kernel<'a> {
        Kernel {
            pairs: &self.pairs[a..b],
            dij: &self.dij[a..b],
            kij: &self.kij[a..b],
            ..*self
        }
    }
}

/// The portable kernel (CPUs without AVX2; AVX2 ones take [`aos`]).
fn dispatch<const OWNED: bool>(k: &Kernel, lo: usize, fx: &mut [f64], fy: &mut [f64]) {
    pair_kernel::<OWNED, Portable>(k, lo, fx, fy);
}

/// Forces of one chunk of `LANES` pairs from their separations.
trait Chunk {
    /// `(f_x, f_y)` on `i` per lane, as [`pair_force`] computes them.
    fn forces(
        dx: [f64; LANES],
        dy: [f64; LANES],
        dvx: [f64; LANES],
        dvy: [f64; LANES],
        d: [f64; LANES],
        k: [f64; LANES],
        b: f64,
    ) -> ([f64; LANES], [f64; LANES]);
}

/// Lane by lane with [`pair_force`].
struct Portable;

impl Chunk for Portable {
    #[inline(always)]
    fn forces(
        dx: [f64; LANES],
        dy: [f64; LANES],
        dvx: [f64; LANES],
        dvy: [f64; LANES],
        d: [f64; LANES],
        k: [f64; LANES],
        b: f64,
    ) -> ([f64; LANES], [f64; LANES]) {
        let mut f0 = [0.0; LANES];
        let mut f1 = [0.0; LANES];
        for l in 0..LANES {
            (f0[l], f1[l]) = pair_force(dx[l], dy[l], dvx[l], dvy[l], d[l], k[l], b);
        }
        (f0, f1)
    }
}

/// The AVX2 pair kernel on particle rows: the same arithmetic as [`pair_force`]
/// (IEEE lane-wise, no FMA), the same scatter order, so the same bits as the
/// portable kernel and [`accumulate`]. Each pair reads two aligned 256-bit rows
/// `[x, y, vx, vy]` (instead of eight scalar gathers) and adds to two 128-bit
/// `[fx, fy]` accumulators (instead of four scalar read-modify-writes): a
/// component sees exactly the operations of the scalar scatter, in order.
#[cfg(target_arch = "x86_64")]
mod aos {
    use super::{Row, F2};
    use crate::detection::Moved;
    use crate::forces::{Candidates, LawContext, PairTable};
    use crate::particles::Particles;
    use std::arch::x86_64::*;

    /// Inputs of [`kernel`] (a contiguous part of the candidate list).
    struct Kernel<'a> {
        pairs: &'a [[u32; 2]],
        dij: &'a [f64],
        kij: &'a [f64],
        rows: &'a [Row],
        b: f64,
    }

    impl<'a> Kernel<'a> {
        fn range(&self, a: usize, b: usize) -> Kernel<'a> {
            Kernel {
                pairs: &self.pairs[a..b],
                dij: &self.dij[a..b],
                kij: &self.kij[a..b],
                ..*self
            }
        }
    }

    /// Gravity plus pair forces into the accumulators `t.acc` (overwritten). The
    /// caller checked AVX2 support, the table and the array lengths.
    pub(super) fn pair_forces(
        cand: &Candidates,
        t: &mut PairTable,
        p: &Particles,
        ctx: &LawContext,
        rows_ready: bool,
    ) {
        let n = p.len();
        if !(rows_ready && t.rows.len() == n && t.acc.len() == n) {
            t.rows.resize(n, Row::default());
            t.acc.resize(n, F2::default());
            // SAFETY: the caller checked AVX2 support.
            unsafe { load_rows(p, ctx.g, &mut t.rows, &mut t.acc) };
        }
        let pairs = &cand.pairs[..];
        let k = Kernel {
            pairs,
            dij: &t.dij[..pairs.len()],
            kij: &t.k[..pairs.len()],
            rows: &t.rows,
            b: ctx.b,
        };
        let acc = &mut t.acc[..];
        if let Some(s) = t.split {
            // Owner computes, as in `super::pair_forces`: bit-identical to one thread.
            let (a0, a1) = acc.split_at_mut(s.split);
            let (k0, k1) = (k.range(0, s.end0), k.range(s.start1, pairs.len()));
            rayon::join(
                // SAFETY: the caller checked AVX2 support.
                || unsafe { kernel::<true>(&k0, 0, a0) },
                || unsafe { kernel::<true>(&k1, s.split, a1) },
            );
        } else {
            // SAFETY: the caller checked AVX2 support.
            unsafe { kernel::<false>(&k, 0, acc) };
        }
    }

    /// The accumulators back to the force arrays (two threads for large `n`).
    pub(super) fn unpack_all(acc: &[F2], fx: &mut [f64], fy: &mut [f64]) {
        let n = acc.len();
        let (fx, fy) = (&mut fx[..n], &mut fy[..n]);
        if PairTable::parallel(n) {
            let k = n / 2;
            let (a0, a1) = acc.split_at(k);
            let (fx0, fx1) = fx.split_at_mut(k);
            let (fy0, fy1) = fy.split_at_mut(k);
            rayon::join(
                // SAFETY: the caller checked AVX2 support.
                || unsafe { unpack(a0, fx0, fy0) },
                || unsafe { unpack(a1, fx1, fy1) },
            );
        } else {
            // SAFETY: the caller checked AVX2 support.
            unsafe { unpack(acc, fx, fy) };
        }
    }

    /// The particle arrays of [`kick_drift`] (one contiguous range of particles).
    pub(super) struct Drift<'a> {
        pub x: &'a mut [f64],
        pub y: &'a mut [f64],
        pub vx: &'a mut [f64],
        pub vy: &'a mut [f64],
        pub fx: &'a [f64],
        pub fy: &'a [f64],
        pub inv_m: &'a [f64],
        pub m: &'a [f64],
        pub rows: &'a mut [Row],
        pub acc: &'a mut [F2],
        pub refs: Option<(&'a [f64], &'a [f64])>,
    }

    impl<'a> Drift<'a> {
        /// Particles `..k` and `k..`.
        pub fn split_at(self, k: usize) -> (Drift<'a>, Drift<'a>) {
            let (x0, x1) = self.x.split_at_mut(k);
            let (y0, y1) = self.y.split_at_mut(k);
            let (vx0, vx1) = self.vx.split_at_mut(k);
            let (vy0, vy1) = self.vy.split_at_mut(k);
            let (fx0, fx1) = self.fx.split_at(k);
            let (fy0, fy1) = self.fy.split_at(k);
            let (im0, im1) = self.inv_m.split_at(k);
            let (m0, m1) = self.m.split_at(k);
            let (r0, r1) = self.rows.split_at_mut(k);
            let (a0, a1) = self.acc.split_at_mut(k);
            let (f0, f1) = match self.refs {
                Some((rx, ry)) => {
                    let ((rx0, rx1), (ry0, ry1)) = (rx.split_at(k), ry.split_at(k));
                    (Some((rx0, ry0)), Some((rx1, ry1)))
                }
                None => (None, None),
            };
            (
                Drift {
                    x: x0,
                    y: y0,
                    vx: vx0,
                    vy: vy0,
                    fx: fx0,
                    fy: fy0,
                    inv_m: im0,
                    m: m0,
                    rows: r0,
                    acc: a0,
                    refs: f0,
                },
                Drift {
                    x: x1,
                    y: y1,
                    vx: vx1,
                    vy: vy1,
                    fx: fx1,
                    fy: fy1,
                    inv_m: im1,
                    m: m1,
                    rows: r1,
                    acc: a1,
                    refs: f1,
                },
            )
        }
    }

    /// [`super::kick_drift_pass`] on AVX2: four particles per iteration, the same
    /// IEEE operations lane by lane (no FMA), then the rows, the accumulators and
    /// the per-lane two largest squared displacements, merged at the end (the
    /// two largest of a set are among the two largest of each of its parts).
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn kick_drift<const PENDING: bool, const FROM_ACC: bool>(
        d: Drift,
        h: f64,
        dt: f64,
        g: f64,
    ) -> Option<Moved> {
        let Drift {
            x,
            y,
            vx,
            vy,
            fx,
            fy,
            inv_m,
            m,
            rows,
            acc,
            refs,
        } = d;
        let n = x.len();
        assert!(rows.len() == n && acc.len() == n);
        let (x, y, vx, vy) = (&mut x[..n], &mut y[..n], &mut vx[..n], &mut vy[..n]);
        let (fx, fy, inv_m, m) = (&fx[..n], &fy[..n], &inv_m[..n], &m[..n]);
        let (rx, ry) = match refs {
            Some((rx, ry)) => (&rx[..n], &ry[..n]),
            None => (&[][..], &[][..]),
        };
        let with_refs = refs.is_some();
        let full = n / 4 * 4;
        let (hv, dtv, gv) = (_mm256_set1_pd(h), _mm256_set1_pd(dt), _mm256_set1_pd(g));
        let zero = _mm256_setzero_pd();
        let sign = _mm256_set1_pd(-0.0);
        let (mut m1, mut m2) = (zero, zero);
        let rp = rows.as_mut_ptr() as *mut f64;
        let ap = acc.as_mut_ptr() as *mut f64;
        let mut i = 0;
        while i < full {
            // SAFETY: i + 4 <= n = the length of every array (checked above);
            // rows are 32-byte aligned (the accumulators only 16: unaligned stores).
            unsafe {
                let s = _mm256_mul_pd(hv, _mm256_loadu_pd(inv_m.as_ptr().add(i)));
                let (fxv, fyv) = if FROM_ACC {
                    // [fx0, fy0, fx1, fy1], [fx2, fy2, fx3, fy3] -> [fx0..fx3], [fy0..fy3]
                    let a01 = _mm256_loadu_pd(ap.add(2 * i));
                    let a23 = _mm256_loadu_pd(ap.add(2 * i + 4));
                    (
                        _mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_unpacklo_pd(a01, a23)),
                        _mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_unpackhi_pd(a01, a23)),
                    )
                } else {
                    (
                        _mm256_loadu_pd(fx.as_ptr().add(i)),
                        _mm256_loadu_pd(fy.as_ptr().add(i)),
                    )
                };
                let sfx = _mm256_mul_pd(s, fxv);
                let sfy = _mm256_mul_pd(s, fyv);
                let mut u = _mm256_loadu_pd(vx.as_ptr().add(i));
                let mut w = _mm256_loadu_pd(vy.as_ptr().add(i));
                if PENDING {
                    u = _mm256_add_pd(u, sfx);
                    w = _mm256_add_pd(w, sfy);
                }
                let u = _mm256_add_pd(u, sfx);
                let w = _mm256_add_pd(w, sfy);
                _mm256_storeu_pd(vx.as_mut_ptr().add(i), u);
                _mm256_storeu_pd(vy.as_mut_ptr().add(i), w);
                let xn = _mm256_add_pd(_mm256_loadu_pd(x.as_ptr().add(i)), _mm256_mul_pd(dtv, u));
                let yn = _mm256_add_pd(_mm256_loadu_pd(y.as_ptr().add(i)), _mm256_mul_pd(dtv, w));
                _mm256_storeu_pd(x.as_mut_ptr().add(i), xn);
                _mm256_storeu_pd(y.as_mut_ptr().add(i), yn);
                if with_refs {
                    let dx = _mm256_sub_pd(xn, _mm256_loadu_pd(rx.as_ptr().add(i)));
                    let dy = _mm256_sub_pd(yn, _mm256_loadu_pd(ry.as_ptr().add(i)));
                    let d2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
                    // maxpd returns its second operand for NaN: NaN -> 0, ignored.
                    let d2 = _mm256_max_pd(d2, zero);
                    m2 = _mm256_max_pd(m2, _mm256_min_pd(m1, d2));
                    m1 = _mm256_max_pd(m1, d2);
                }
                let t0 = _mm256_unpacklo_pd(xn, yn);
                let t1 = _mm256_unpackhi_pd(xn, yn);
                let t2 = _mm256_unpacklo_pd(u, w);
                let t3 = _mm256_unpackhi_pd(u, w);
                let r = rp.add(4 * i);
                _mm256_store_pd(r, _mm256_permute2f128_pd::<0x20>(t0, t2));
                _mm256_store_pd(r.add(4), _mm256_permute2f128_pd::<0x20>(t1, t3));
                _mm256_store_pd(r.add(8), _mm256_permute2f128_pd::<0x31>(t0, t2));
                _mm256_store_pd(r.add(12), _mm256_permute2f128_pd::<0x31>(t1, t3));
                let a = ap.add(2 * i);
                if g != 0.0 {
                    // `0.0 + (-m g)`, as `load_rows`.
                    let mv = _mm256_loadu_pd(m.as_ptr().add(i));
                    let gm = _mm256_add_pd(zero, _mm256_mul_pd(_mm256_xor_pd(mv, sign), gv));
                    let lo = _mm256_unpacklo_pd(zero, gm);
                    let hi = _mm256_unpackhi_pd(zero, gm);
                    _mm256_storeu_pd(a, _mm256_permute2f128_pd::<0x20>(lo, hi));
                    _mm256_storeu_pd(a.add(4), _mm256_permute2f128_pd::<0x31>(lo, hi));
                } else {
                    _mm256_storeu_pd(a, zero);
                    _mm256_storeu_pd(a.add(4), zero);
                }
            }
            i += 4;
        }
        for i in full..n {
            let s = h * inv_m[i];
            let [fxi, fyi] = if FROM_ACC { acc[i].0 } else { [fx[i], fy[i]] };
            let (mut u, mut w) = (vx[i], vy[i]);
            if PENDING {
                (u, w) = (u + s * fxi, w + s * fyi);
            }
            let (u, w) = (u + s * fxi, w + s * fyi);
            vx[i] = u;
            vy[i] = w;
            x[i] += dt * u;
            y[i] += dt * w;
            rows[i] = Row([x[i], y[i], u, w]);
            acc[i] = if g != 0.0 {
                F2([0.0, 0.0 + -m[i] * g])
            } else {
                F2::default()
            };
        }
        if !with_refs {
            return None;
        }
        let (mut l1, mut l2) = ([0.0; 4], [0.0; 4]);
        // SAFETY: stores into local arrays of four f64.
        unsafe {
            _mm256_storeu_pd(l1.as_mut_ptr(), m1);
            _mm256_storeu_pd(l2.as_mut_ptr(), m2);
        }
        let mut out = Moved::of(&x[full..], &y[full..], &rx[full..], &ry[full..]);
        for d2 in l1.into_iter().chain(l2) {
            out.insert(d2);
        }
        Some(out)
    }

    /// Rows `[x, y, vx, vy]` of `p`, and the accumulators set to gravity,
    /// `[0.0, 0.0 + (-m g)]` (exactly the zeroed arrays plus the gravity term), or
    /// zero when `g = 0`.
    #[target_feature(enable = "avx2")]
    fn load_rows(p: &Particles, g: f64, rows: &mut [Row], acc: &mut [F2]) {
        let n = rows.len();
        assert!(acc.len() == n && p.len() == n);
        let (x, y, vx, vy, m) = (&p.x[..n], &p.y[..n], &p.vx[..n], &p.vy[..n], &p.m[..n]);
        for i in 0..n {
            rows[i] = Row([x[i], y[i], vx[i], vy[i]]);
        }
        if g != 0.0 {
            for i in 0..n {
                acc[i] = F2([0.0, 0.0 + -m[i] * g]);
            }
        } else {
            acc.fill(F2::default());
        }
    }

    /// Accumulators back to the force arrays.
    #[target_feature(enable = "avx2")]
    fn unpack(acc: &[F2], fx: &mut [f64], fy: &mut [f64]) {
        let n = acc.len();
        let (fx, fy) = (&mut fx[..n], &mut fy[..n]);
        for i in 0..n {
            fx[i] = acc[i].0[0];
            fy[i] = acc[i].0[1];
        }
    }

    /// `acc` holds particles `lo..lo + acc.len()`; with `OWNED` contributions to
    /// other particles are skipped, without it `lo = 0` and `acc` holds them all.
    #[target_feature(enable = "avx2")]
    unsafe fn kernel<const OWNED: bool>(k: &Kernel, lo: usize, acc: &mut [F2]) {
        let n = k.rows.len();
        let nf = acc.len();
        // Every index was checked against the particle count when the table was
        // built, and the rows were sized to it.
        assert!(OWNED || (lo == 0 && nf == n));
        let (pairs, dij, kij) = (k.pairs, k.dij, k.kij);
        assert!(dij.len() == pairs.len() && kij.len() == pairs.len());
        let sp = k.rows.as_ptr() as *const f64;
        let ap = acc.as_mut_ptr() as *mut f64;
        let bv = _mm256_set1_pd(k.b);
        let zero = _mm256_setzero_pd();
        let one = _mm256_set1_pd(1.0);
        // SAFETY (both macros): indices < n = rows.len() (checked at table build);
        // rows are 32-byte and accumulators 16-byte aligned; an accumulator index
        // is < nf (OWNED: checked; else nf = n).
        macro_rules! row {
            ($q:expr) => {
                _mm256_load_pd(sp.add($q as usize * 4))
            };
        }
        macro_rules! add_to {
            ($q:expr, $f:expr, $op:ident) => {{
                let q = ($q as usize).wrapping_sub(lo);
                if !OWNED || q < nf {
                    let a = ap.add(2 * q);
                    _mm_store_pd(a, $op(_mm_load_pd(a), $f));
                }
            }};
        }
        let full = pairs.len() / 4 * 4;
        let mut c = 0;
        while c < full {
            let pc = pairs.as_ptr().add(c);
            let ([i0, j0], [i1, j1], [i2, j2], [i3, j3]) =
                (*pc, *pc.add(1), *pc.add(2), *pc.add(3));
            // Rows of differences [dx, dy, dvx, dvy] per pair, then transposed.
            let d0 = _mm256_sub_pd(row!(i0), row!(j0));
            let d1 = _mm256_sub_pd(row!(i1), row!(j1));
            let d2 = _mm256_sub_pd(row!(i2), row!(j2));
            let d3 = _mm256_sub_pd(row!(i3), row!(j3));
            let t0 = _mm256_unpacklo_pd(d0, d1);
            let t1 = _mm256_unpackhi_pd(d0, d1);
            let t2 = _mm256_unpacklo_pd(d2, d3);
            let t3 = _mm256_unpackhi_pd(d2, d3);
            let dx = _mm256_permute2f128_pd::<0x20>(t0, t2);
            let dvx = _mm256_permute2f128_pd::<0x31>(t0, t2);
            let dy = _mm256_permute2f128_pd::<0x20>(t1, t3);
            let dvy = _mm256_permute2f128_pd::<0x31>(t1, t3);
            let d = _mm256_loadu_pd(dij.as_ptr().add(c));
            let kk = _mm256_loadu_pd(kij.as_ptr().add(c));
            // The arithmetic of `pair_force`, operation for operation.
            let r2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
            let r = _mm256_sqrt_pd(r2);
            let pos = _mm256_cmp_pd::<_CMP_GT_OQ>(r, zero);
            let n0 = _mm256_blendv_pd(one, _mm256_div_pd(dx, r), pos);
            let n1 = _mm256_blendv_pd(zero, _mm256_div_pd(dy, r), pos);
            let delta = _mm256_sub_pd(d, r);
            let vn = _mm256_add_pd(_mm256_mul_pd(dvx, n0), _mm256_mul_pd(dvy, n1));
            let fmag = _mm256_sub_pd(_mm256_mul_pd(kk, delta), _mm256_mul_pd(bv, vn));
            let touch = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_LT_OQ>(r2, _mm256_mul_pd(d, d)),
                _mm256_cmp_pd::<_CMP_GT_OQ>(delta, zero),
            );
            let f0 = _mm256_and_pd(_mm256_mul_pd(fmag, n0), touch);
            let f1 = _mm256_and_pd(_mm256_mul_pd(fmag, n1), touch);
            // [f0, f1] per lane, then the scatter in pair order.
            let u0 = _mm256_unpacklo_pd(f0, f1);
            let u1 = _mm256_unpackhi_pd(f0, f1);
            let l0 = _mm256_castpd256_pd128(u0);
            let l1 = _mm256_castpd256_pd128(u1);
            let l2 = _mm256_extractf128_pd::<1>(u0);
            let l3 = _mm256_extractf128_pd::<1>(u1);
            add_to!(i0, l0, _mm_add_pd);
            add_to!(j0, l0, _mm_sub_pd);
            add_to!(i1, l1, _mm_add_pd);
            add_to!(j1, l1, _mm_sub_pd);
            add_to!(i2, l2, _mm_add_pd);
            add_to!(j2, l2, _mm_sub_pd);
            add_to!(i3, l3, _mm_add_pd);
            add_to!(j3, l3, _mm_sub_pd);
            c += 4;
        }
        for c in full..pairs.len() {
            let [i, j] = pairs[c];
            let (a, b) = (k.rows[i as usize].0, k.rows[j as usize].0);
            let (f0, f1) = super::pair_force(
                a[0] - b[0],
                a[1] - b[1],
                a[2] - b[2],
                a[3] - b[3],
                dij[c],
                kij[c],
                k.b,
            );
            let l = _mm_set_pd(f1, f0);
            add_to!(i, l, _mm_add_pd);
            add_to!(j, l, _mm_sub_pd);
        }
    }
}

/// The integrator's half kick and drift, `v += (h / m) F` then `x += dt v`,
/// particle by particle with the arithmetic of `Simulation::kick_drift`, fused
/// with what the step needs next from the particles:
/// - with `refs` (a detector's [`Detector::reference`](crate::detection::Detector::reference)),
///   the [`Moved`] summary of the new positions, for
///   [`Detector::update_moved`](crate::detection::Detector::update_moved);
/// - on AVX2 CPUs, the pair kernel's rows and gravity-initialised accumulators in
///   `table`: the returned flag says they are ready for
///   [`forces_only_prepared`] (as long as the particles are not touched again).
///
/// `pending`: first the previous step's closing half kick `v += (h / m) F` (the
/// forces have not changed since), i.e. `v = (v + s F) + s F`. `forces_in_acc`:
/// the forces are in the kernel's accumulators (see [`forces_only_prepared`]),
/// not in `p.fx`, `p.fy`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn kick_drift_pass(
    p: &mut crate::particles::Particles,
    h: f64,
    dt: f64,
    g: f64,
    pending: bool,
    forces_in_acc: bool,
    table: &mut PairTable,
    refs: Option<(&[f64], &[f64])>,
) -> (bool, Option<Moved>) {
    let n = p.len();
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            table.rows.resize(n, Row::default());
            table.acc.resize(n, F2::default());
            // SAFETY: the CPU supports AVX2 (checked just above).
            let n_ = n;
            let d = aos::Drift {
                x: &mut p.x[..n_],
                y: &mut p.y[..n_],
                vx: &mut p.vx[..n_],
                vy: &mut p.vy[..n_],
                fx: &p.fx[..n_],
                fy: &p.fy[..n_],
                inv_m: &p.inv_m[..n_],
                m: &p.m[..n_],
                rows: &mut table.rows[..],
                acc: &mut table.acc[..],
                refs: refs.map(|(rx, ry)| (&rx[..n_], &ry[..n_])),
            };
            // SAFETY (both calls): the CPU supports AVX2 (checked just above).
            let run = |d: aos::Drift| unsafe {
                match (pending, forces_in_acc) {
                    (true, true) => aos::kick_drift::<true, true>(d, h, dt, g),
                    (true, false) => aos::kick_drift::<true, false>(d, h, dt, g),
                    (false, true) => aos::kick_drift::<false, true>(d, h, dt, g),
                    (false, false) => aos::kick_drift::<false, false>(d, h, dt, g),
                }
            };
            let moved = if PairTable::parallel(n) {
                // Element-wise, and the two largest displacements of the whole are
                // the two largest of the two halves': the same bits as one thread.
                let (d0, d1) = d.split_at(n / 8 * 4);
                let (a, b) = rayon::join(|| run(d0), || run(d1));
                a.zip(b).map(|(mut a, b)| {
                    a.insert(b.m1);
                    a.insert(b.m2);
                    a
                })
            } else {
                run(d)
            };
            return (true, moved);
        }
    }
    assert!(
        !forces_in_acc,
        "forces kept in the accumulators without AVX2"
    );
    (false, kick_drift_scalar(p, h, dt, pending, refs))
}

/// The portable [`kick_drift_pass`] (no rows): the reference arithmetic.
fn kick_drift_scalar(
    p: &mut crate::particles::Particles,
    h: f64,
    dt: f64,
    pending: bool,
    refs: Option<(&[f64], &[f64])>,
) -> Option<Moved> {
    let n = p.len();
    let (x, y, vx, vy) = (&mut p.x[..n], &mut p.y[..n], &mut p.vx[..n], &mut p.vy[..n]);
    let (fx, fy, inv_m) = (&p.fx[..n], &p.fy[..n], &p.inv_m[..n]);
    for i in 0..n {
        let s = h * inv_m[i];
        let (mut u, mut w) = (vx[i], vy[i]);
        if pending {
            (u, w) = (u + s * fx[i], w + s * fy[i]);
        }
        let (u, w) = (u + s * fx[i], w + s * fy[i]);
        vx[i] = u;
        vy[i] = w;
        x[i] += dt * u;
        y[i] += dt * w;
    }
    refs.map(|(rx, ry)| Moved::of(x, y, rx, ry))
}

/// Lanes per chunk of the pair kernel.
const LANES: usize = 4;

/// Pair forces, `LANES` pairs at a time: gather, compute branch-free (vectorised),
/// then scatter in pair order (the order of [`accumulate`], so sums are identical).
/// `fx`, `fy` hold particles `lo..lo + fx.len()`; with `OWNED` the contributions to
/// other particles are skipped, without it `lo = 0` and the arrays hold every
/// particle.
#[inline(always)]
fn pair_kernel<const OWNED: bool, C: Chunk>(k: &Kernel, lo: usize, fx: &mut [f64], fy: &mut [f64]) {
    let (x, y, vx, vy) = (k.x, k.y, k.vx, k.vy);
    let n = x.len();
    // Every index was checked against the particle count when the table was built
    // and `forces_only` checked that every array has that length.
    assert!(y.len() == n && vx.len() == n && vy.len() == n && fy.len() == fx.len());
    assert!(OWNED || (lo == 0 && fx.len() == n));
    let nf = fx.len();
    let (pairs, dij, kij, b) = (k.pairs, k.dij, k.kij, k.b);
    // Full chunks with a constant trip count (the gather stays in registers: a
    // variable count spills it to the stack, and narrow stores do not forward to
    // the wide loads of the vector code), then the tail one pair at a time.
    let full = pairs.len() / LANES * LANES;
    let mut scatter = |i: usize, j: usize, f0: f64, f1: f64| {
        if OWNED {
            let (i, j) = (i.wrapping_sub(lo), j.wrapping_sub(lo));
            if i < nf {
                fx[i] += f0;
                fy[i] += f1;
            }
            if j < nf {
                fx[j] -= f0;
                fy[j] -= f1;
            }
        } else {
            // SAFETY: i, j < n = fx.len() = fy.len() (see above).
            unsafe {
                *fx.get_unchecked_mut(i) += f0;
                *fy.get_unchecked_mut(i) += f1;
                *fx.get_unchecked_mut(j) -= f0;
                *fy.get_unchecked_mut(j) -= f1;
            }
        }
    };
    for ((pc, dc), kc) in pairs[..full]
        .chunks_exact(LANES)
        .zip(dij[..full].chunks_exact(LANES))
        .zip(kij[..full].chunks_exact(LANES))
    {
        let mut dx = [0.0; LANES];
        let mut dy = [0.0; LANES];
        let mut dvx = [0.0; LANES];
        let mut dvy = [0.0; LANES];
        for l in 0..LANES {
            let [i, j] = pc[l];
            let (i, j) = (i as usize, j as usize);
            // SAFETY: i, j < n (see above).
            unsafe {
                dx[l] = x.get_unchecked(i) - x.get_unchecked(j);
                dy[l] = y.get_unchecked(i) - y.get_unchecked(j);
                dvx[l] = vx.get_unchecked(i) - vx.get_unchecked(j);
                dvy[l] = vy.get_unchecked(i) - vy.get_unchecked(j);
            }
        }
        let mut dd = [0.0; LANES];
        let mut kk = [0.0; LANES];
        dd.copy_from_slice(dc);
        kk.copy_from_slice(kc);
        let (f0, f1) = C::forces(dx, dy, dvx, dvy, dd, kk, b);
        for l in 0..LANES {
            let [i, j] = pc[l];
            scatter(i as usize, j as usize, f0[l], f1[l]);
        }
    }
    for (k, &[i, j]) in pairs.iter().enumerate().skip(full) {
        let (i, j) = (i as usize, j as usize);
        let (f0, f1) = pair_force(
            x[i] - x[j],
            y[i] - y[j],
            vx[i] - vx[j],
            vy[i] - vy[j],
            dij[k],
            kij[k],
            b,
        );
        scatter(i, j, f0, f1);
    }
}

/// The arithmetic of [`contact_laws::pair`] with selects for its branches: the
/// force on `i` of a touching pair, `(+0.0, +0.0)` otherwise.
///
/// The selects are bit masks, not `if`: with `if`, LLVM turns them back into
/// per-lane branches (to skip the divisions), which mispredict and stop the
/// vectorisation. Every lane computes everything (a division by `r = 0` gives
/// inf/NaN that the mask then discards).
#[inline(always)]
fn pair_force(dx: f64, dy: f64, dvx: f64, dvy: f64, d: f64, k: f64, b: f64) -> (f64, f64) {
    #[inline(always)]
    fn mask(c: bool) -> u64 {
        (c as u64).wrapping_neg()
    }
    #[inline(always)]
    fn sel(m: u64, a: f64, b: f64) -> f64 {
        f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
    }
    let r2 = dx * dx + dy * dy;
    let r = r2.sqrt();
    let pos = mask(r > 0.0);
    let n0 = sel(pos, dx / r, 1.0);
    let n1 = sel(pos, dy / r, 0.0);
    let delta = d - r;
    let fmag = k * delta - b * (dvx * n0 + dvy * n1);
    let touch = mask(r2 < d * d) & mask(delta > 0.0);
    // `+0.0` has all bits clear.
    (
        f64::from_bits((fmag * n0).to_bits() & touch),
        f64::from_bits((fmag * n1).to_bits() & touch),
    )
}

/// Particle-cruiser contacts with MODEL.md's channel rule: a centre in the notch
/// channel feels the three notch walls, any other centre the circular body.
fn cruiser_contacts<S: ForceSink>(
    c: &Cruiser,
    sys: &System,
    cand: &Candidates,
    ctx: &LawContext,
    sink: &mut S,
) {
    let p = &sys.particles;
    let segs = c.notch_segments();
    for &i in &cand.cruiser {
        let i = i as usize;
        let pos = [p.x[i], p.y[i]];
        if c.in_channel(pos) {
            let v_ic = [p.vx[i] - c.vel[0], p.vy[i] - c.vel[1]];
            for s in &segs {
                let o = contact_laws::notch_wall(
                    s.offset_to(pos),
                    s.normal,
                    v_ic,
                    p.d[i],
                    ctx.eps_wall,
                    ctx.b_notch,
                    ctx.wall_energy_factor,
                );
                if o.overlap > 0.0 {
                    sink.notch(i, &o);
                }
            }
        } else {
            let o = contact_laws::cruiser_body(
                [pos[0] - c.pos[0], pos[1] - c.pos[1]],
                p.d[i],
                c.radius,
                c.heading,
                ctx.eps,
            );
            if o.overlap > 0.0 {
                sink.body(i, &o);
            }
        }
    }
}

/// The integrator's sink: total force per particle and on the cruiser, plus the
/// energy terms and the largest relative pair overlap when `E` is true.
pub struct SumSink<'a, const E: bool> {
    /// Particle force x.
    pub fx: &'a mut [f64],
    /// Particle force y.
    pub fy: &'a mut [f64],
    /// Total force on the cruiser.
    pub fc: [f64; 2],
    /// Energy terms (only when `E`).
    pub energies: Energies,
    /// Largest relative overlap `delta / d_ij` of a pair or `(d_i - 2h) / d_i` of a
    /// wall contact (only when `E`); 1 means a centre reached its partner or the wall.
    pub max_overlap: f64,
    /// Largest relative particle-cruiser overlap (body or notch; only when `E`).
    pub max_cruiser_overlap: f64,
    /// Number of particles touching the cruiser (body or notch; only when `E`).
    pub cruiser_contacts: usize,
}

impl<'a, const E: bool> SumSink<'a, E> {
    /// A sink writing into the given force arrays (which must be zeroed first).
    pub fn new(fx: &'a mut [f64], fy: &'a mut [f64]) -> Self {
        Self {
            fx,
            fy,
            fc: [0.0; 2],
            energies: Energies::default(),
            max_overlap: 0.0,
            max_cruiser_overlap: 0.0,
            cruiser_contacts: 0,
        }
    }
}

impl<const E: bool> ForceSink for SumSink<'_, E> {
    const ENERGY: bool = E;
    #[inline(always)]
    fn pair(&mut self, i: usize, j: usize, o: &LawOut) {
        self.fx[i] += o.f[0];
        self.fy[i] += o.f[1];
        self.fx[j] -= o.f[0];
        self.fy[j] -= o.f[1];
        if E {
            self.energies.pair += o.v;
            self.max_overlap = self.max_overlap.max(o.overlap / o.scale);
        }
    }
    #[inline(always)]
    fn wall(&mut self, i: usize, o: &LawOut) {
        self.fx[i] += o.f[0];
        self.fy[i] += o.f[1];
        if E {
            self.energies.wall += o.v;
            self.max_overlap = self.max_overlap.max(o.overlap / o.scale);
        }
    }
    #[inline(always)]
    fn body(&mut self, i: usize, o: &LawOut) {
        self.fx[i] += o.f[0];
        self.fy[i] += o.f[1];
        self.fc[0] -= o.f[0];
        self.fc[1] -= o.f[1];
        if E {
            self.energies.cruiser += o.v;
            self.max_cruiser_overlap = self.max_cruiser_overlap.max(o.overlap / o.scale);
            self.cruiser_contacts += 1;
        }
    }
    #[inline(always)]
    fn notch(&mut self, i: usize, o: &LawOut) {
        self.fx[i] += o.f[0];
        self.fy[i] += o.f[1];
        self.fc[0] -= o.f[0];
        self.fc[1] -= o.f[1];
        if E {
            self.energies.notch += o.v;
            self.max_cruiser_overlap = self.max_cruiser_overlap.max(o.overlap / o.scale);
            self.cruiser_contacts += 1;
        }
    }
    #[inline(always)]
    fn gravity(&mut self, i: usize, o: &LawOut) {
        // `o.f[0]` is an exact 0.0 unless gravity is tilted.
        self.fx[i] += o.f[0];
        self.fy[i] += o.f[1];
        if E {
            self.energies.gravity += o.v;
        }
    }
    #[inline(always)]
    fn cruiser_gravity(&mut self, o: &LawOut) {
        self.fc[0] += o.f[0];
        self.fc[1] += o.f[1];
        if E {
            self.energies.gravity += o.v;
        }
    }
}

/// Every force and energy term per particle, for the `forces` command and tests.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Breakdown {
    /// Particle-particle force (spring + dashpot) per particle.
    pub pair: Vec<[f64; 2]>,
    /// Box-wall force per particle.
    pub wall: Vec<[f64; 2]>,
    /// Cruiser body force per particle.
    pub body: Vec<[f64; 2]>,
    /// Notch-wall force per particle.
    pub notch: Vec<[f64; 2]>,
    /// Gravity per particle.
    pub gravity: Vec<[f64; 2]>,
    /// Potential energy per particle: half of each pair's, all of its wall, body,
    /// notch and gravity terms.
    pub energy: Vec<f64>,
    /// Total force on the cruiser.
    pub cruiser_force: [f64; 2],
    /// Energy totals.
    pub energies: Energies,
}

impl Breakdown {
    /// Zeroed breakdown for `n` particles.
    pub fn new(n: usize) -> Self {
        Self {
            pair: vec![[0.0; 2]; n],
            wall: vec![[0.0; 2]; n],
            body: vec![[0.0; 2]; n],
            notch: vec![[0.0; 2]; n],
            gravity: vec![[0.0; 2]; n],
            energy: vec![0.0; n],
            ..Default::default()
        }
    }

    /// Total force on particle `i`.
    pub fn total(&self, i: usize) -> [f64; 2] {
        let mut f = [0.0; 2];
        for t in [
            &self.pair,
            &self.wall,
            &self.body,
            &self.notch,
            &self.gravity,
        ] {
            f[0] += t[i][0];
            f[1] += t[i][1];
        }
        f
    }
}

fn add(a: &mut [f64; 2], f: [f64; 2], s: f64) {
    a[0] += s * f[0];
    a[1] += s * f[1];
}

impl ForceSink for Breakdown {
    const ENERGY: bool = true;
    fn pair(&mut self, i: usize, j: usize, o: &LawOut) {
        add(&mut self.pair[i], o.f, 1.0);
        add(&mut self.pair[j], o.f, -1.0);
        self.energy[i] += 0.5 * o.v;
        self.energy[j] += 0.5 * o.v;
        self.energies.pair += o.v;
    }
    fn wall(&mut self, i: usize, o: &LawOut) {
        add(&mut self.wall[i], o.f, 1.0);
        self.energy[i] += o.v;
        self.energies.wall += o.v;
    }
    fn body(&mut self, i: usize, o: &LawOut) {
        add(&mut self.body[i], o.f, 1.0);
        add(&mut self.cruiser_force, o.f, -1.0);
        self.energy[i] += o.v;
        self.energies.cruiser += o.v;
    }
    fn notch(&mut self, i: usize, o: &LawOut) {
        add(&mut self.notch[i], o.f, 1.0);
        add(&mut self.cruiser_force, o.f, -1.0);
        self.energy[i] += o.v;
        self.energies.notch += o.v;
    }
    fn gravity(&mut self, i: usize, o: &LawOut) {
        add(&mut self.gravity[i], o.f, 1.0);
        self.energy[i] += o.v;
        self.energies.gravity += o.v;
    }
    fn cruiser_gravity(&mut self, o: &LawOut) {
        add(&mut self.cruiser_force, o.f, 1.0);
        self.energies.gravity += o.v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cruiser::{Cruiser, Notch};
    use crate::detection::{native::VerletList, Detector};
    use crate::particles::Particles;
    use crate::walls::SimBox;
    use rand::{Rng, SeedableRng};

    /// Dense random discs (deep overlaps, some coincident centres) around a cruiser.
    fn random_system(seed: u64) -> System {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut p = Particles::default();
        for k in 0..1500u64 {
            let d = if k % 2 == 0 { 1.0 } else { 1.4 };
            let pos = [rng.random_range(-19.9..19.9), rng.random_range(-19.9..19.9)];
            let vel = [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)];
            p.push(k, d, d * d, pos, vel);
        }
        // Coincident centres exercise the r = 0 choice.
        p.x[1] = p.x[0];
        p.y[1] = p.y[0];
        let c = Cruiser::new([0.0, -5.0], 7.56, [0.0, 1.0], Notch::default());
        System {
            sim_box: SimBox::new(40.0),
            particles: p,
            cruiser: Some(c),
            time: 0.0,
        }
    }

    #[test]
    fn fast_kernel_is_bit_identical_to_accumulate() {
        for seed in 0..4 {
            let sys = random_system(seed);
            let n = sys.particles.len();
            let mut cand = Candidates::default();
            VerletList::new(0.3).update(&sys, &mut cand);
            // Tilted gravity (an option) takes the portable path.
            for (g, tilt) in [(1e-3, 0.0), (0.0, 0.0), (1e-3, 20.0)] {
                let model = ModelParams {
                    gravity: g,
                    gravity_tilt: tilt,
                    ..ModelParams::default()
                };
                let ctx = LawContext::new(&model);
                let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
                let mut sink = SumSink::<false>::new(&mut ax, &mut ay);
                accumulate(&sys, &cand, &ctx, &mut sink);
                let fc = sink.fc;
                let mut t = PairTable::default();
                t.build(&cand, &sys.particles.d, ctx.eps);
                // Garbage in the output arrays must not matter.
                let (mut bx, mut by) = (vec![7.0; n], vec![-3.0; n]);
                let fc2 = forces_only(&sys, &cand, &mut t, &ctx, &mut bx, &mut by);
                for i in 0..n {
                    assert_eq!(ax[i].to_bits(), bx[i].to_bits(), "fx {i} seed {seed}");
                    assert_eq!(ay[i].to_bits(), by[i].to_bits(), "fy {i} seed {seed}");
                }
                assert_eq!(fc[0].to_bits(), fc2[0].to_bits());
                assert_eq!(fc[1].to_bits(), fc2[1].to_bits());
            }
        }
    }

    fn avx2() -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            std::arch::is_x86_feature_detected!("avx2")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }

    #[test]
    fn fused_drift_pass_is_bit_identical_to_the_scalar_one() {
        for pending in [false, true] {
            for n in [1499, 1500] {
                let full = random_system(3).particles;
                let mut p = Particles::default();
                for i in 0..n {
                    let (pos, vel) = ([full.x[i], full.y[i]], [full.vx[i], full.vy[i]]);
                    p.push(full.id[i], full.d[i], full.m[i], pos, vel);
                }
                let p0 = {
                    let p = &mut p;
                    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
                    for i in 0..n {
                        p.fx[i] = rng.random_range(-1.0..1.0);
                        p.fy[i] = rng.random_range(-1.0..1.0);
                    }
                    p.clone()
                };
                // References with a NaN, a tie for the largest, and an exact zero.
                let mut rx: Vec<f64> = p0.x.iter().map(|v| v - 0.01).collect();
                let mut ry = p0.y.clone();
                rx[7] = f64::NAN;
                rx[9] = p0.x[9] - 0.5;
                rx[11] = p0.x[11] - 0.5;
                ry[11] = p0.y[11];
                let (mut a, mut b) = (p0.clone(), p0.clone());
                let mut t = PairTable::default();
                // Forces read from the accumulators (garbage in `a.fx`) when on AVX2.
                let in_acc = pending && cfg!(target_arch = "x86_64") && avx2();
                if in_acc {
                    t.acc = (0..n).map(|i| F2([p0.fx[i], p0.fy[i]])).collect();
                    a.fx.fill(f64::NAN);
                    a.fy.fill(f64::NAN);
                }
                let (ready, ma) = kick_drift_pass(
                    &mut a,
                    0.05,
                    0.1,
                    1e-3,
                    pending,
                    in_acc,
                    &mut t,
                    Some((&rx, &ry)),
                );
                if in_acc {
                    (a.fx, a.fy) = (p0.fx.clone(), p0.fy.clone());
                }
                let mb = kick_drift_scalar(&mut b, 0.05, 0.1, pending, Some((&rx, &ry)));
                assert_eq!(
                    ma.map(|m| (m.m1.to_bits(), m.m2.to_bits())),
                    mb.map(|m| (m.m1.to_bits(), m.m2.to_bits()))
                );
                for (u, v) in [(&a.x, &b.x), (&a.y, &b.y), (&a.vx, &b.vx), (&a.vy, &b.vy)] {
                    assert!(u.iter().zip(v).all(|(u, v)| u.to_bits() == v.to_bits()));
                }
                if ready {
                    // The rows and accumulators are those `load_rows` makes.
                    let (rows, acc) = (t.rows.clone(), t.acc.clone());
                    let mut u = PairTable::default();
                    let ctx = LawContext::new(&ModelParams {
                        gravity: 1e-3,
                        ..ModelParams::default()
                    });
                    let sys2 = System {
                        particles: a.clone(),
                        ..random_system(3)
                    };
                    let cand = Candidates::default();
                    u.build(&cand, &sys2.particles.d, ctx.eps);
                    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
                    forces_only(&sys2, &cand, &mut u, &ctx, &mut fx, &mut fy);
                    assert_eq!(rows, u.rows);
                    assert_eq!(
                        acc.iter()
                            .map(|f| f.0.map(f64::to_bits))
                            .collect::<Vec<_>>(),
                        u.acc
                            .iter()
                            .map(|f| f.0.map(f64::to_bits))
                            .collect::<Vec<_>>()
                    );
                }
            }
        }
    }

    #[test]
    fn portable_and_avx2_kernels_agree_bit_for_bit() {
        // Pairs only (no gravity, walls or cruiser): the portable kernel against
        // `forces_only`, which takes the AVX2 row kernel where available.
        let mut sys = random_system(11);
        sys.cruiser = None;
        let n = sys.particles.len();
        let mut cand = Candidates::default();
        VerletList::new(0.3).update(&sys, &mut cand);
        cand.walls.clear();
        let ctx = LawContext::new(&ModelParams {
            gravity: 0.0,
            damping: 0.5,
            ..ModelParams::default()
        });
        let mut t = PairTable::default();
        t.build(&cand, &sys.particles.d, ctx.eps);
        let p = &sys.particles;
        let k = Kernel {
            pairs: &cand.pairs,
            dij: &t.dij,
            kij: &t.k,
            x: &p.x,
            y: &p.y,
            vx: &p.vx,
            vy: &p.vy,
            b: ctx.b,
        };
        let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
        pair_kernel::<false, Portable>(&k, 0, &mut ax, &mut ay);
        let (mut bx, mut by) = (vec![0.0; n], vec![0.0; n]);
        forces_only(&sys, &cand, &mut t, &ctx, &mut bx, &mut by);
        for i in 0..n {
            assert_eq!(ax[i].to_bits(), bx[i].to_bits(), "fx {i}");
            assert_eq!(ay[i].to_bits(), by[i].to_bits(), "fy {i}");
        }
    }

    #[test]
    fn two_thread_kernel_is_bit_identical() {
        // A dense random packing big enough for the split, sorted by cell.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let side = 250.0;
        let mut p = Particles::default();
        for k in 0..60_000u64 {
            let d = if k % 2 == 0 { 1.0 } else { 1.4 };
            let h = 0.5 * side - 1.0;
            let pos = [rng.random_range(-h..h), rng.random_range(-h..h)];
            let vel = [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)];
            p.push(k, d, d * d, pos, vel);
        }
        let mut sys = System {
            sim_box: SimBox::new(side),
            particles: p,
            cruiser: None,
            time: 0.0,
        };
        let order = crate::simulation::cell_order(&sys);
        sys.particles.permute(&order);
        let n = sys.particles.len();
        let mut cand = Candidates::default();
        VerletList::new(0.3).update(&sys, &mut cand);
        let ctx = LawContext::new(&ModelParams::default());
        let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
        let mut sink = SumSink::<false>::new(&mut ax, &mut ay);
        accumulate(&sys, &cand, &ctx, &mut sink);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let (bx, by, split) = pool.install(|| {
            let mut t = PairTable::default();
            t.build(&cand, &sys.particles.d, ctx.eps);
            let (mut bx, mut by) = (vec![0.0; n], vec![0.0; n]);
            forces_only(&sys, &cand, &mut t, &ctx, &mut bx, &mut by);
            (bx, by, t.split)
        });
        assert!(split.is_some(), "the split should apply to sorted storage");
        for i in 0..n {
            assert_eq!(ax[i].to_bits(), bx[i].to_bits(), "fx {i}");
            assert_eq!(ay[i].to_bits(), by[i].to_bits(), "fy {i}");
        }
    }
}
