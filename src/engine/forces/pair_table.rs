//! The pair table and the portable pair kernel of the integrator's force pass.
//!
//! [`PairTable`] holds the per-pair constants `d_ij`, `k_ij` of the candidate
//! pairs (computed once per detection), the two-thread split of the pair list and
//! the AVX2 kernel's scratch rows. The portable kernel evaluates the pair law on
//! it `LANES` pairs at a time, branch-free, with the arithmetic of
//! [`crate::model::contact_laws::pair`] and the scatter order of the law loop, so
//! its sums are bit-identical to [`super::law_loop::accumulate`]'s.

use crate::engine::candidates::Candidates;
use crate::model::particles::Particles;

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
    pub(super) split: Option<Split>,
    /// Scratch of the AVX2 kernel: `[x, y, vx, vy]` per particle (one aligned
    /// 256-bit load per particle instead of four gathers).
    pub(super) rows: Vec<Row>,
    /// Scratch of the AVX2 kernel: `[fx, fy]` per particle (one 128-bit
    /// read-modify-write per particle and pair instead of two scalar ones).
    pub(super) acc: Vec<F2>,
}

/// One particle's `[x, y, vx, vy]`, 32-byte aligned.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(32))]
pub(super) struct Row(pub(super) [f64; 4]);

/// One particle's force `[fx, fy]`, 16-byte aligned.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(16))]
pub(super) struct F2(pub(super) [f64; 2]);

/// The owner-computes split of the pair loop: particles `< split` are summed by the
/// first thread over pairs `..end0`, the others by the second over pairs `start1..`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Split {
    pub(super) split: usize,
    pub(super) end0: usize,
    pub(super) start1: usize,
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

/// The portable pair pass: forces into `fx`, `fy`; with `tally`, also returns the
/// power dissipated by the pair dashpots (else 0).
pub(super) fn pair_forces(
    cand: &Candidates,
    t: &PairTable,
    p: &Particles,
    b: f64,
    fx: &mut [f64],
    fy: &mut [f64],
    tally: bool,
) -> f64 {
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
        let (p0, p1) = rayon::join(
            || dispatch::<true>(&k0, 0, fx0, fy0, tally),
            || dispatch::<true>(&k1, s.split, fx1, fy1, tally),
        );
        p0 + p1
    } else {
        dispatch::<false>(&k, 0, fx, fy, tally)
    }
}

/// Inputs of the pair kernel (a contiguous part of the candidate list).
pub(super) struct Kernel<'a> {
    pub(super) pairs: &'a [[u32; 2]],
    pub(super) dij: &'a [f64],
    pub(super) kij: &'a [f64],
    pub(super) x: &'a [f64],
    pub(super) y: &'a [f64],
    pub(super) vx: &'a [f64],
    pub(super) vy: &'a [f64],
    pub(super) b: f64,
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

/// The portable kernel (CPUs without AVX2; AVX2 ones take `avx2`), with or
/// without the dissipation tally (a separate instantiation, so the plain one
/// computes nothing extra).
pub(super) fn dispatch<const OWNED: bool>(
    k: &Kernel,
    lo: usize,
    fx: &mut [f64],
    fy: &mut [f64],
    tally: bool,
) -> f64 {
    if tally {
        pair_kernel::<OWNED, true, Portable>(k, lo, fx, fy)
    } else {
        pair_kernel::<OWNED, false, Portable>(k, lo, fx, fy)
    }
}

/// Forces of one chunk of `LANES` pairs from their separations.
pub(super) trait Chunk {
    /// `(f_x, f_y)` on `i` and the dashpot's dissipated power per lane, as
    /// [`pair_force`] computes them.
    #[allow(clippy::type_complexity)]
    fn forces(
        dx: [f64; LANES],
        dy: [f64; LANES],
        dvx: [f64; LANES],
        dvy: [f64; LANES],
        d: [f64; LANES],
        k: [f64; LANES],
        b: f64,
    ) -> ([f64; LANES], [f64; LANES], [f64; LANES]);
}

/// Lane by lane with [`pair_force`].
pub(super) struct Portable;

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
    ) -> ([f64; LANES], [f64; LANES], [f64; LANES]) {
        let mut f0 = [0.0; LANES];
        let mut f1 = [0.0; LANES];
        let mut pw = [0.0; LANES];
        for l in 0..LANES {
            (f0[l], f1[l], pw[l]) = pair_force(dx[l], dy[l], dvx[l], dvy[l], d[l], k[l], b);
        }
        (f0, f1, pw)
    }
}

/// Lanes per chunk of the pair kernel.
pub(super) const LANES: usize = 4;

/// Pair forces, `LANES` pairs at a time: gather, compute branch-free (vectorised),
/// then scatter in pair order (the order of [`accumulate`], so sums are identical).
/// `fx`, `fy` hold particles `lo..lo + fx.len()`; with `OWNED` the contributions to
/// other particles are skipped, without it `lo = 0` and the arrays hold every
/// particle. With `TALLY` it returns the power dissipated by the dashpots of the
/// pairs whose first particle it owns (so two threads count each pair once), else 0.
#[inline(always)]
pub(super) fn pair_kernel<const OWNED: bool, const TALLY: bool, C: Chunk>(
    k: &Kernel,
    lo: usize,
    fx: &mut [f64],
    fy: &mut [f64],
) -> f64 {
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
    let owns = |i: usize| !OWNED || i.wrapping_sub(lo) < nf;
    let mut power = [0.0; LANES];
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
        let (f0, f1, pw) = C::forces(dx, dy, dvx, dvy, dd, kk, b);
        for l in 0..LANES {
            let [i, j] = pc[l];
            scatter(i as usize, j as usize, f0[l], f1[l]);
        }
        if TALLY {
            for l in 0..LANES {
                if owns(pc[l][0] as usize) {
                    power[l] += pw[l];
                }
            }
        }
    }
    for (k, &[i, j]) in pairs.iter().enumerate().skip(full) {
        let (i, j) = (i as usize, j as usize);
        let (f0, f1, pw) = pair_force(
            x[i] - x[j],
            y[i] - y[j],
            vx[i] - vx[j],
            vy[i] - vy[j],
            dij[k],
            kij[k],
            b,
        );
        scatter(i, j, f0, f1);
        if TALLY && owns(i) {
            power[0] += pw;
        }
    }
    power.iter().sum()
}

/// The arithmetic of [`contact_laws::pair`] with selects for its branches: the
/// force on `i` of a touching pair and its dashpot's dissipated power
/// `b (v_ij . n)^2`, `(+0.0, +0.0, +0.0)` otherwise.
///
/// The selects are bit masks, not `if`: with `if`, LLVM turns them back into
/// per-lane branches (to skip the divisions), which mispredict and stop the
/// vectorisation. Every lane computes everything (a division by `r = 0` gives
/// inf/NaN that the mask then discards).
#[inline(always)]
pub(super) fn pair_force(
    dx: f64,
    dy: f64,
    dvx: f64,
    dvy: f64,
    d: f64,
    k: f64,
    b: f64,
) -> (f64, f64, f64) {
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
    let vn = dvx * n0 + dvy * n1;
    let fmag = k * delta - b * vn;
    let touch = mask(r2 < d * d) & mask(delta > 0.0);
    // `+0.0` has all bits clear.
    (
        f64::from_bits((fmag * n0).to_bits() & touch),
        f64::from_bits((fmag * n1).to_bits() & touch),
        f64::from_bits((b * vn * vn).to_bits() & touch),
    )
}
