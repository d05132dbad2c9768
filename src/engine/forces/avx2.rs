//! The AVX2 pair kernel on particle rows: the same arithmetic as [`pair_force`]
//! (IEEE lane-wise, no FMA), the same scatter order, so the same bits as the
//! portable kernel and [`accumulate`]. Each pair reads two aligned 256-bit rows
//! `[x, y, vx, vy]` (instead of eight scalar gathers) and adds to two 128-bit
//! `[fx, fy]` accumulators (instead of four scalar read-modify-writes): a
//! component sees exactly the operations of the scalar scatter, in order.

use super::law_loop::LawContext;
use super::pair_table::{keep_near, pair_force, PairTable, Part, Row, TallyIndex, TwoThreads, F2};
use crate::engine::candidates::Candidates;
use crate::engine::detection::detector::Moved;
use crate::engine::team::Team;
use crate::model::particles::Particles;
use std::arch::x86_64::*;
use std::sync::Arc;

/// Inputs of [`kernel`] (a contiguous part of the candidate list).
struct Kernel<'a> {
    pairs: &'a [[u32; 2]],
    /// With `KEPT`: each pair's position in the whole list of `whole` pairs
    /// ([`Kept`](super::pair_table::Kept): the tally's lanes).
    sel: &'a [u32],
    whole: usize,
    /// With `FILTER`: the kept pairs' skin.
    skin: f64,
    dij: &'a [f64],
    kij: &'a [f64],
    rows: &'a [Row],
    b: f64,
}

/// The rest of a force pass after the pairs, on one thread's accumulators
/// (with `(me, owner)` on a split pass, else every particle's): returns the
/// cruiser's force and the notch's power (thread 0's are the pass's).
pub(super) type Tail<'t> = dyn Fn(Option<(i64, &[i64])>, &mut [F2]) -> TailOut + Sync + 't;

/// What a [`Tail`] returns (and, with the pairs' part, [`pair_forces`]).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct TailOut {
    /// The cruiser's force (thread 0's is the pass's).
    pub fc: [f64; 2],
    /// The notch dashpots' power (thread 0's is the pass's).
    pub power_notch: f64,
    /// With the watch: the largest relative overlaps, `[pairs and walls,
    /// cruiser]`, of the terms this thread computed (else zeros).
    pub worst: [f64; 2],
}

/// Gravity plus pair forces into the accumulators `t.acc` (overwritten), then
/// `tail`; returns the power dissipated by the pair dashpots (with `tally`, else
/// 0) and the tail's result. With `watch` (a minimiser's pass: not with `tally`,
/// the kept pairs or their filter) the pair overlaps go into the result's
/// `worst[0]`, and on two threads both threads' results are merged. With a `team` (and the table split by
/// [`PairTable::split_for_two`]) on two threads: the forces of the particles
/// thread 1 owns then land in `t.acc1` (`t.split_forces`), and each thread runs
/// the tail on its own. The caller checked AVX2 support, the table and the
/// array lengths.
#[allow(clippy::too_many_arguments)]
pub(super) fn pair_forces(
    cand: &Candidates,
    t: &mut PairTable,
    p: &Particles,
    ctx: &LawContext,
    rows_ready: bool,
    tally: bool,
    watch: bool,
    team: Option<&Team>,
    tail: &Tail,
) -> (f64, TailOut) {
    let n = p.len();
    if !(rows_ready && t.rows.len() == n && t.acc.len() == n) {
        t.rows.resize(n, Row::default());
        t.acc.resize(n, F2::default());
        // SAFETY: the caller checked AVX2 support.
        unsafe { load_rows(p, ctx.g, &mut t.rows, &mut t.acc) };
    }
    let pairs = &cand.pairs[..];
    // Filter the kept pairs in this pass, if the step asked for it: the pass
    // computes the whole list anyway, and marks the near pairs (on two threads
    // each its own, and keeps them in its part).
    let filter = t.kept_filter.take();
    // Only the kept pairs, if the step checked them for this pass.
    let kept = filter.is_none() && t.kept_armed && t.kept_reference().is_some();
    assert!(
        !watch || !(tally || kept || filter.is_some()),
        "the overlap watch runs the whole list, without the tally"
    );
    if team.is_some() && filter.is_none() {
        t.refill_parts(cand, team);
    }
    t.kept_armed = false;
    t.split_forces = false;
    t.last_pass_kept = kept;
    if kept && team.is_none() {
        // The one-thread kernel runs the list (a two-thread filter left it in parts).
        t.settle_kept();
    }
    if let (Some(team), Some(split)) = (team, t.two.as_mut()) {
        t.acc1.resize(n, F2::default());
        let (rows, acc0, acc1) = (&t.rows[..], &mut t.acc[..], &mut t.acc1[..]);
        let owner = &split.owner[..];
        let (b, g, m) = (ctx.b, ctx.g, &p.m[..]);
        // Thread 1 reads its accumulators only for the particles it owns: with a
        // contiguous range, only that range needs its start (and stays in its cache).
        let from = split.first1.unwrap_or(0);
        // Per thread: the pairs it runs and, filtering, its whole part's marks
        // and where it keeps the near ones.
        let (parts, mut filtering) = match filter {
            Some(skin) => {
                let [n0, n1] = &mut split.near;
                let [k0, k1] = &mut split.part;
                (
                    [&split.whole[0], &split.whole[1]],
                    [Some((skin, n0, k0)), Some((skin, n1, k1))],
                )
            }
            None => (
                TwoThreads::kernel_parts_of(split.list, &split.part, &split.whole),
                [None, None],
            ),
        };
        let [f0, f1] = &mut filtering;
        let [part0, part1] = parts;
        // With the tally: each thread's region of one power buffer, by the
        // index of the parts it runs (the whole ones when filtering); the
        // pass before (its buffer the other) is summed during this one.
        let before = if tally { t.tally_pending.take() } else { None };
        let mut index = None;
        let cur = usize::from(matches!(before, Some((0, _))));
        let [buf_a, buf_b] = &mut t.tally_power;
        let (write, read) = if cur == 1 {
            (buf_b, &*buf_a)
        } else {
            (buf_a, &*buf_b)
        };
        let (power0, power1): (&mut [f64], &mut [f64]) = if tally {
            let which = usize::from(filter.is_none() && split.list.is_some());
            let ix = split.tally[which].get_or_insert_with(|| {
                Arc::new(TallyIndex::new(parts, owner, pairs.len(), &mut split.merge))
            });
            // Each pass writes both regions whole: only the length (and the
            // zero slot) to set.
            if write.len() != ix.len {
                write.clear();
                write.resize(ix.len, 0.0);
            }
            index = Some(ix.clone());
            let (r0, r1) = write.split_at_mut(ix.from1);
            (&mut r0[..part0.pairs.len()], &mut r1[..part1.pairs.len()])
        } else {
            (&mut [], &mut [])
        };
        let before = before.map(|(_, ix)| ix);
        // SAFETY (every call): the caller checked AVX2 support.
        let ((w0, mut out, late), (w1, out1)) = team.join(
            || {
                // Thread 1's region of the pass before's powers, prefetched
                // along thread 0's part: the sum below then reads it from
                // this core's cache, not line by line from the other's
                // (its CPU time fell by 36 % and 72 % in two runs, `perf`;
                // the step by about 6 %: issue 17).
                let fetch = match &before {
                    Some(ix) => &read[ix.from1..],
                    None => &[][..],
                };
                let w =
                    unsafe { kernel_part(part0, rows, acc0, power0, b, tally, f0, watch, fetch) };
                let out = tail(Some((0, owner)), acc0);
                // Thread 0 has the lighter part (thread 1 also adds gravity,
                // and in a segment with the budget owns `SplitOrder::LIGHTER0`
                // more particles): the pass before's sum takes its wait.
                let late = before.map(|ix| unsafe { lane_sums(read, &ix) });
                (w, out, late)
            },
            || {
                // Thread 1's accumulators start from gravity, as `acc` does.
                let w = unsafe {
                    gravity(&m[from..], g, &mut acc1[from..]);
                    kernel_part(part1, rows, acc1, power1, b, tally, f1, watch, &[])
                };
                (w, tail(Some((-1, owner)), acc1))
            },
        );
        // The pass before's power (if it was pending); this pass's waits.
        if tally {
            debug_assert!(t.tally_late.is_none(), "a late power nobody took");
            t.tally_late = late;
            t.tally_deferred = true;
            t.tally_pending = index.map(|ix| (cur, ix));
        }
        if watch {
            // Maxima: the same in any grouping.
            out.worst[0] = out.worst[0].max(out1.worst[0]).max(w0).max(w1);
            out.worst[1] = out.worst[1].max(out1.worst[1]);
        }
        t.split_forces = true;
        if let Some(skin) = filter {
            // Each thread kept its near pairs: together, the kept pairs.
            t.kept_from_parts(&p.x, &p.y, skin);
        }
        // (With the tally, this pass's pair power comes with the next.)
        return (0.0, out);
    }
    let (pairs, sel, dij, kij) = if kept {
        (
            &t.kept.pairs[..],
            &t.kept.at[..],
            &t.kept.dij[..],
            &t.kept.k[..],
        )
    } else {
        (pairs, &[][..], &t.dij[..pairs.len()], &t.k[..pairs.len()])
    };
    let k = Kernel {
        pairs,
        sel,
        whole: cand.pairs.len(),
        skin: filter.unwrap_or(0.0),
        dij,
        kij,
        rows: &t.rows,
        b: ctx.b,
    };
    let acc = &mut t.acc[..];
    let near = &mut t.near;
    if filter.is_some() {
        near.clear();
        near.resize(pairs.len() / 4 + 1, 0);
    }
    // SAFETY (all): the caller checked AVX2 support.
    let mut worst = 0.0;
    let w = &mut worst;
    let power = match (kept, tally, filter.is_some(), watch) {
        (false, false, false, true) => unsafe {
            kernel::<false, false, false, true>(&k, acc, near, w)
        },
        (false, true, false, _) => unsafe { kernel::<false, true, false, false>(&k, acc, near, w) },
        (false, false, false, false) => unsafe {
            kernel::<false, false, false, false>(&k, acc, near, w)
        },
        (false, true, true, _) => unsafe { kernel::<false, true, true, false>(&k, acc, near, w) },
        (false, false, true, _) => unsafe { kernel::<false, false, true, false>(&k, acc, near, w) },
        (true, true, _, _) => unsafe { kernel::<true, true, false, false>(&k, acc, near, w) },
        (true, false, _, _) => unsafe { kernel::<true, false, false, false>(&k, acc, near, w) },
    };
    let mut out = tail(None, acc);
    out.worst[0] = out.worst[0].max(worst);
    if let Some(skin) = filter {
        // The pass marked the pairs near enough: they are the kept ones from now.
        t.kept_from_near(cand, &p.x, &p.y, skin);
    }
    (power, out)
}

/// The accumulators back to the force arrays (from `t.acc1` for the particles
/// thread 1 summed, after a split pass); on two threads with a `team`.
pub(super) fn unpack_all(t: &PairTable, fx: &mut [f64], fy: &mut [f64], team: Option<&Team>) {
    let n = t.acc.len();
    let (fx, fy) = (&mut fx[..n], &mut fy[..n]);
    let split = match (t.split_forces, &t.two) {
        (true, Some(s)) => Some((&t.acc1[..n], &s.owner[..n])),
        _ => None,
    };
    if let Some(team) = team {
        // Where the owners split, if they split the storage (each thread then
        // unpacks what it summed).
        let k = t.first1().unwrap_or(n / 2);
        let (a0, a1) = t.acc.split_at(k);
        let (fx0, fx1) = fx.split_at_mut(k);
        let (fy0, fy1) = fy.split_at_mut(k);
        let (s0, s1) = match split {
            Some((b, o)) => {
                let ((b0, b1), (o0, o1)) = (b.split_at(k), o.split_at(k));
                (Some((b0, o0)), Some((b1, o1)))
            }
            None => (None, None),
        };
        team.join(
            // SAFETY: the caller checked AVX2 support.
            || unsafe { unpack(a0, s0, fx0, fy0) },
            || unsafe { unpack(a1, s1, fx1, fy1) },
        );
    } else {
        // SAFETY: the caller checked AVX2 support.
        unsafe { unpack(&t.acc, split, fx, fy) };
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
    /// After a split pass: thread 1's accumulators and the owners (the forces of
    /// a particle with owner `-1` are read there).
    pub split: Option<(&'a [F2], &'a [i64])>,
    /// The detector's reference and the kept pairs' ([`PairTable::kept_reference`]):
    /// each summarised if given.
    pub refs: [Option<(&'a [f64], &'a [f64])>; 2],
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
        let (s0, s1) = match self.split {
            Some((b, o)) => {
                let ((b0, b1), (o0, o1)) = (b.split_at(k), o.split_at(k));
                (Some((b0, o0)), Some((b1, o1)))
            }
            None => (None, None),
        };
        let halves = |r: Option<(&'a [f64], &'a [f64])>| match r {
            Some((rx, ry)) => {
                let ((rx0, rx1), (ry0, ry1)) = (rx.split_at(k), ry.split_at(k));
                (Some((rx0, ry0)), Some((rx1, ry1)))
            }
            None => (None, None),
        };
        let ((h0, h1), (q0, q1)) = (halves(self.refs[0]), halves(self.refs[1]));
        let (f0, f1) = ([h0, q0], [h1, q1]);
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
                split: s0,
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
                split: s1,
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
) -> [Option<Moved>; 2] {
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
        split,
        refs,
    } = d;
    let n = x.len();
    assert!(rows.len() == n && acc.len() == n);
    // The forces of thread 1's particles after a split pass (read from the
    // accumulators only).
    let (acc1, owner) = match split {
        Some((b, o)) if FROM_ACC => (&b[..n], &o[..n]),
        _ => (&[][..], &[][..]),
    };
    let with_split = FROM_ACC && split.is_some();
    let (x, y, vx, vy) = (&mut x[..n], &mut y[..n], &mut vx[..n], &mut vy[..n]);
    let (fx, fy, inv_m, m) = (&fx[..n], &fy[..n], &inv_m[..n], &m[..n]);
    let (rx, ry) = match refs[0] {
        Some((rx, ry)) => (&rx[..n], &ry[..n]),
        None => (&[][..], &[][..]),
    };
    let (kx, ky) = match refs[1] {
        Some((rx, ry)) => (&rx[..n], &ry[..n]),
        None => (&[][..], &[][..]),
    };
    let with_refs = refs[0].is_some();
    let with_kept = refs[1].is_some();
    let full = n / 4 * 4;
    let (hv, dtv, gv) = (_mm256_set1_pd(h), _mm256_set1_pd(dt), _mm256_set1_pd(g));
    let zero = _mm256_setzero_pd();
    let sign = _mm256_set1_pd(-0.0);
    let (mut m1, mut m2) = (zero, zero);
    let (mut k1, mut k2) = (zero, zero);
    let rp = rows.as_mut_ptr() as *mut f64;
    let ap = acc.as_mut_ptr() as *mut f64;
    let bp = acc1.as_ptr() as *const f64;
    let mut i = 0;
    while i < full {
        // SAFETY: i + 4 <= n = the length of every array (checked above);
        // rows are 32-byte aligned (the accumulators only 16: unaligned stores).
        unsafe {
            let s = _mm256_mul_pd(hv, _mm256_loadu_pd(inv_m.as_ptr().add(i)));
            let (fxv, fyv) = if FROM_ACC {
                // [fx0, fy0, fx1, fy1], [fx2, fy2, fx3, fy3] -> [fx0..fx3], [fy0..fy3]
                let mut a01 = _mm256_loadu_pd(ap.add(2 * i));
                let mut a23 = _mm256_loadu_pd(ap.add(2 * i + 4));
                if with_split {
                    // Each particle's force from its owner's accumulators.
                    let o = _mm256_loadu_si256(owner.as_ptr().add(i) as *const __m256i);
                    let o01 = _mm256_castsi256_pd(_mm256_permute4x64_epi64::<0b01_01_00_00>(o));
                    let o23 = _mm256_castsi256_pd(_mm256_permute4x64_epi64::<0b11_11_10_10>(o));
                    a01 = _mm256_blendv_pd(a01, _mm256_loadu_pd(bp.add(2 * i)), o01);
                    a23 = _mm256_blendv_pd(a23, _mm256_loadu_pd(bp.add(2 * i + 4)), o23);
                }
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
            // The two largest squared displacements per lane from a reference.
            macro_rules! top_two {
                ($rx:expr, $ry:expr, $m1:ident, $m2:ident) => {{
                    let dx = _mm256_sub_pd(xn, _mm256_loadu_pd($rx.as_ptr().add(i)));
                    let dy = _mm256_sub_pd(yn, _mm256_loadu_pd($ry.as_ptr().add(i)));
                    let d2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
                    // maxpd returns its second operand for NaN: NaN -> 0, ignored.
                    let d2 = _mm256_max_pd(d2, zero);
                    $m2 = _mm256_max_pd($m2, _mm256_min_pd($m1, d2));
                    $m1 = _mm256_max_pd($m1, d2);
                }};
            }
            if with_refs {
                top_two!(rx, ry, m1, m2);
            }
            if with_kept {
                top_two!(kx, ky, k1, k2);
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
        let [fxi, fyi] = match (FROM_ACC, with_split && owner[i] != 0) {
            (true, true) => acc1[i].0,
            (true, false) => acc[i].0,
            _ => [fx[i], fy[i]],
        };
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
    // The lanes' two largest and the tail's.
    let merge = |m1: __m256d, m2: __m256d, rx: &[f64], ry: &[f64]| {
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
        out
    };
    [
        with_refs.then(|| merge(m1, m2, rx, ry)),
        with_kept.then(|| merge(k1, k2, kx, ky)),
    ]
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

/// The accumulators `acc` set to gravity, `[0.0, 0.0 + (-m g)]`, as
/// [`load_rows`] sets them.
#[target_feature(enable = "avx2")]
fn gravity(m: &[f64], g: f64, acc: &mut [F2]) {
    let n = acc.len();
    let m = &m[..n];
    if g != 0.0 {
        for i in 0..n {
            acc[i] = F2([0.0, 0.0 + -m[i] * g]);
        }
    } else {
        acc.fill(F2::default());
    }
}

/// Accumulators back to the force arrays; with `split`, the particles owned by
/// thread 1 (owner `-1`) from its accumulators.
#[target_feature(enable = "avx2")]
fn unpack(acc: &[F2], split: Option<(&[F2], &[i64])>, fx: &mut [f64], fy: &mut [f64]) {
    let n = acc.len();
    let (fx, fy) = (&mut fx[..n], &mut fy[..n]);
    match split {
        None => {
            for i in 0..n {
                fx[i] = acc[i].0[0];
                fy[i] = acc[i].0[1];
            }
        }
        Some((acc1, owner)) => {
            let (acc1, owner) = (&acc1[..n], &owner[..n]);
            for i in 0..n {
                let a = if owner[i] != 0 { acc1[i] } else { acc[i] };
                fx[i] = a.0[0];
                fy[i] = a.0[1];
            }
        }
    }
}

/// The one-thread kernel's tally from the two threads' per-pair powers
/// `power` (a buffer of [`PairTable::tally_power`]): lane by lane in list
/// order, then the pairs past the last full chunk, as [`kernel`] sums them
/// (the pairs `index` leaves out add `+0.0` there). One add per step of the
/// index; the loads from the other core's region bound it unless they were
/// prefetched ([`pair_forces`] does, along thread 0's part). Two threads of
/// two lanes each took as long as one of four, the order of the regions made
/// no difference, and neither did a prefetch in this loop nor this sum in
/// steps inside thread 0's kernel loop (slower: 39.5 against 35.8 us a step,
/// issue 17).
#[target_feature(enable = "avx2")]
pub(super) fn lane_sums(power: &[f64], index: &TallyIndex) -> f64 {
    // Every slot is below `index.len` (made so).
    assert!(power.len() == index.len);
    let p = power.as_ptr();
    let mut sum = _mm256_setzero_pd();
    for s in &index.lanes {
        // SAFETY: four slots below `power.len()`. (Four loads beat a gather.)
        let v = unsafe {
            let at = |l: usize| *p.add(*s.get_unchecked(l) as usize);
            _mm256_set_pd(at(3), at(2), at(1), at(0))
        };
        sum = _mm256_add_pd(sum, v);
    }
    let mut tail = 0.0;
    for &s in &index.tail {
        tail += power[s as usize];
    }
    let mut lanes = [0.0; 4];
    // SAFETY: a store into a local array of four f64.
    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), sum) };
    lanes.iter().sum::<f64>() + tail
}

/// The pair kernel on the whole list (with `KEPT`, on the kept pairs), into
/// `acc` (all particles). With `TALLY` it returns the power dissipated by the
/// dashpots, else 0. With `FILTER`, bit `c % 4` of `near[c / 4]` says whether
/// pair `c` is within `k.skin` of touching. With `WATCH`, `worst` becomes the
/// largest of itself and the touching pairs' relative overlaps `delta / d_ij`.
#[target_feature(enable = "avx2")]
unsafe fn kernel<const KEPT: bool, const TALLY: bool, const FILTER: bool, const WATCH: bool>(
    k: &Kernel,
    acc: &mut [F2],
    near: &mut [u8],
    worst: &mut f64,
) -> f64 {
    assert!(acc.len() == k.rows.len());
    assert!(!FILTER || near.len() > k.pairs.len() / 4);
    // SAFETY: forwarded (the caller checked AVX2 support).
    unsafe { core::<false, KEPT, TALLY, FILTER, WATCH>(k, acc, &mut [], near, worst, &[]) }
}

/// One thread's part of a split pass ([`TwoThreads`](super::pair_table::TwoThreads)):
/// its pairs, added to both particles in `acc` (only the slots of the particles
/// it owns are read after); with `tally`, each pair's power written at its
/// place in the part (`power`, as long as the part). With
/// `watch` (never with `tally` or a `filter`: [`pair_forces`] checks) it
/// returns the part's largest relative overlap (`0.0` if none touch), else `0.0`.
/// With `tally`, a non-empty `fetch` is prefetched along the part (a hint:
/// nothing read or written changes).
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn kernel_part(
    part: &Part,
    rows: &[Row],
    acc: &mut [F2],
    power: &mut [f64],
    b: f64,
    tally: bool,
    filter: &mut Option<(f64, &mut Vec<u8>, &mut Part)>,
    watch: bool,
    fetch: &[f64],
) -> f64 {
    let n = rows.len();
    assert!(acc.len() == n);
    let m = part.pairs.len();
    assert!(part.dij.len() == m && part.kij.len() == m && part.at.len() == m);
    // The tally writes each pair's power at its place in the part.
    assert!(!tally || power.len() == m);
    let k = Kernel {
        pairs: &part.pairs,
        sel: &[],
        whole: 0,
        skin: filter.as_ref().map_or(0.0, |f| f.0),
        dij: &part.dij,
        kij: &part.kij,
        rows,
        b,
    };
    let mut none = Vec::new();
    let filtering = filter.is_some();
    let near = match filter {
        Some((_, near, _)) => {
            near.clear();
            near.resize(m / 4 + 1, 0);
            near
        }
        None => &mut none,
    };
    let mut worst = 0.0;
    let w = &mut worst;
    // SAFETY: forwarded (the caller checked AVX2 support); the checks above.
    unsafe {
        let (no, f) = (&mut [][..], fetch);
        match (tally, filtering, watch) {
            (true, false, _) => core::<true, false, true, false, false>(&k, acc, power, near, w, f),
            (false, false, false) => {
                core::<true, false, false, false, false>(&k, acc, no, near, w, f)
            }
            (false, false, true) => {
                core::<true, false, false, false, true>(&k, acc, no, near, w, f)
            }
            (true, true, _) => core::<true, false, true, true, false>(&k, acc, power, near, w, f),
            (false, true, _) => core::<true, false, false, true, false>(&k, acc, no, near, w, f),
        };
    }
    if let Some((_, near, kept)) = filter {
        // This thread's near pairs, in order: its part of the kept pairs.
        keep_near(part, near, kept);
    }
    worst
}

/// The kernel's body: the arithmetic of [`pair_force`], four pairs at a time, and
/// the scatter in pair order, to both particles of every pair. Without `SPLIT`
/// the tally is summed lane by lane and returned; with `SPLIT` it is written
/// per pair to `power_out[c]`.
/// With `KEPT` (one thread, the kept pairs) it sums each pair's power in the
/// lane of its position `k.sel` in the whole list: the pairs it skips add
/// `+0.0`, so the tally has the bits of the whole list's. With `FILTER` (not
/// with `KEPT`) bit `c % 4` of `near[c / 4]` says whether pair `c` is within
/// `k.skin` of touching. A non-empty `fetch` is prefetched, one cache line
/// per chunk from its start.
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn core<
    const SPLIT: bool,
    const KEPT: bool,
    const TALLY: bool,
    const FILTER: bool,
    const WATCH: bool,
>(
    k: &Kernel,
    acc: &mut [F2],
    power_out: &mut [f64],
    near: &mut [u8],
    worst: &mut f64,
    fetch: &[f64],
) -> f64 {
    let n = k.rows.len();
    // Every index was checked against the particle count when the table was
    // built, and the rows and the accumulators were sized to it.
    assert!(acc.len() == n);
    let (pairs, dij, kij) = (k.pairs, k.dij, k.kij);
    let sel = k.sel;
    assert!(!(KEPT && (SPLIT || FILTER)));
    let m = pairs.len();
    assert!(!FILTER || near.len() > m / 4);
    let sv = _mm256_set1_pd(k.skin);
    assert!(dij.len() == m && kij.len() == m);
    assert!(!(SPLIT && TALLY) || power_out.len() == m);
    assert!(!(KEPT && TALLY) || sel.len() == m);
    // With `KEPT`, the whole list's lanes: `a & 3` below `whole`, else the tail (4).
    let whole = k.whole / 4 * 4;
    let lane = |a: u32| {
        if (a as usize) < whole {
            a as usize & 3
        } else {
            4
        }
    };
    let mut kept_power = [0.0; 5];
    let sp = k.rows.as_ptr() as *const f64;
    let ap = acc.as_mut_ptr() as *mut f64;
    let bv = _mm256_set1_pd(k.b);
    let zero = _mm256_setzero_pd();
    let one = _mm256_set1_pd(1.0);
    // SAFETY (both macros): indices < n = rows.len() = acc.len() (checked at
    // table build and above); rows are 32-byte and accumulators 16-byte aligned.
    macro_rules! row {
        ($q:expr) => {
            _mm256_load_pd(sp.add($q as usize * 4))
        };
    }
    // With `SPLIT` too, every particle of a pair is added to, the other
    // thread's as well: those slots of this thread's accumulators are never
    // read (the drift pass and the unpacking take a particle's force from its
    // owner's), and the owner check before each update was most of what the
    // split pass cost beyond half the one-thread pass (`perf`, issue 17).
    macro_rules! add_to {
        ($q:expr, $f:expr, $op:ident) => {{
            let a = ap.add(2 * $q as usize);
            _mm_store_pd(a, $op(_mm_load_pd(a), $f));
        }};
    }
    let mut power = zero;
    let mut worst_v = zero;
    let full = m / 4 * 4;
    // Lines of `fetch` spread over the part, at most one per chunk, so that
    // their misses overlap the kernel's own work (with none, one compare a
    // chunk).
    let stride = fetch.len().div_ceil((m / 4).max(1)).div_ceil(8) * 8;
    let fp = fetch.as_ptr();
    let mut ahead = 0;
    let mut c = 0;
    while c < full {
        if ahead < fetch.len() {
            _mm_prefetch::<_MM_HINT_T0>(fp.add(ahead) as *const i8);
            ahead += stride;
        }
        let pc = pairs.as_ptr().add(c);
        let ([i0, j0], [i1, j1], [i2, j2], [i3, j3]) = (*pc, *pc.add(1), *pc.add(2), *pc.add(3));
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
        if WATCH {
            // The law loop's `delta / d_ij` where touching (`+0.0` elsewhere,
            // which a maximum from `0.0` ignores, as it ignores the law's NaN).
            let rel = _mm256_and_pd(_mm256_div_pd(delta, d), touch);
            worst_v = _mm256_max_pd(worst_v, rel);
        }
        if FILTER {
            // `r2 < (d + skin)^2`, as `PairTable::filter_kept`.
            let reach = _mm256_add_pd(d, sv);
            let is_near = _mm256_cmp_pd::<_CMP_LT_OQ>(r2, _mm256_mul_pd(reach, reach));
            *near.get_unchecked_mut(c / 4) = _mm256_movemask_pd(is_near) as u8;
        }
        if TALLY {
            let pw = _mm256_and_pd(_mm256_mul_pd(_mm256_mul_pd(bv, vn), vn), touch);
            if SPLIT {
                // Every pair's power at its place in the part (the index
                // reads a cross pair's from its first particle's owner).
                _mm256_storeu_pd(power_out.as_mut_ptr().add(c), pw);
            } else if KEPT {
                // Each pair in its whole-list lane, in list order.
                let mut lanes = [0.0; 4];
                _mm256_storeu_pd(lanes.as_mut_ptr(), pw);
                for (l, v) in lanes.into_iter().enumerate() {
                    *kept_power.get_unchecked_mut(lane(*sel.get_unchecked(c + l))) += v;
                }
            } else {
                power = _mm256_add_pd(power, pw);
            }
        }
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
    let mut tail = 0.0;
    for c in full..m {
        let [i, j] = pairs[c];
        let (a, b) = (k.rows[i as usize].0, k.rows[j as usize].0);
        let (f0, f1, pw) = pair_force(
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
        if WATCH {
            let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
            let (r2, d) = (dx * dx + dy * dy, dij[c]);
            if r2 < d * d {
                *worst = worst.max((d - r2.sqrt()) / d);
            }
        }
        if FILTER {
            let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
            let reach = dij[c] + k.skin;
            near[c / 4] |= ((dx * dx + dy * dy < reach * reach) as u8) << (c % 4);
        }
        if TALLY {
            if SPLIT {
                power_out[c] = pw;
            } else if KEPT {
                kept_power[lane(sel[c])] += pw;
            } else {
                tail += pw;
            }
        }
    }
    if WATCH {
        let mut lanes = [0.0; 4];
        // SAFETY: a store into a local array of four f64.
        unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), worst_v) };
        *worst = lanes.iter().fold(*worst, |w, &x| w.max(x));
    }
    if !TALLY || SPLIT {
        return 0.0;
    }
    if KEPT {
        // As below: the four lanes, then the tail.
        return kept_power[..4].iter().sum::<f64>() + kept_power[4];
    }
    let mut lanes = [0.0; 4];
    // SAFETY: a store into a local array of four f64.
    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), power) };
    lanes.iter().sum::<f64>() + tail
}
