//! The pair table and the portable pair kernel of the integrator's force pass.
//!
//! [`PairTable`] holds the per-pair constants `d_ij`, `k_ij` of the candidate
//! pairs (computed once per detection), the two-thread split of the pair list
//! ([`TwoThreads`]) and the AVX2 kernel's scratch rows. The portable kernel
//! evaluates the pair law on it `LANES` pairs at a time, branch-free, with the
//! arithmetic of [`crate::model::contact_laws::pair`] and the scatter order of the
//! law loop, so its sums are bit-identical to [`super::law_loop::accumulate`]'s.

use crate::engine::candidates::Candidates;
use crate::engine::detection::detector::Moved;
use crate::engine::team::Team;
use crate::model::particles::Particles;
use std::sync::Arc;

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
    /// The two-thread split of the pair loop, once a two-thread step asked for it
    /// ([`PairTable::split_for_two`]; AVX2 kernel only).
    pub(super) two: Option<TwoThreads>,
    /// The last force pass ran on two threads: the forces of the particles thread
    /// 1 owns are in `acc1`, not `acc`.
    pub(super) split_forces: bool,
    /// Scratch of the AVX2 kernel: `[x, y, vx, vy]` per particle (one aligned
    /// 256-bit load per particle instead of four gathers).
    pub(super) rows: Vec<Row>,
    /// Scratch of the AVX2 kernel: `[fx, fy]` per particle (one 128-bit
    /// read-modify-write per particle and pair instead of two scalar ones).
    pub(super) acc: Vec<F2>,
    /// The accumulators of the second thread of a split pass (its own array, so
    /// the two threads never write to one cache line).
    pub(super) acc1: Vec<F2>,
    /// Builds so far (a split set aside is valid for the build it was made on).
    generation: u64,
    /// A split set aside by [`PairTable::park_split`].
    parked: Option<TwoThreads>,
    /// The pairs of the list near enough to touch before the particles move
    /// [`Kept::skin`] ([`PairTable::arm_kept`]).
    pub(super) kept: Kept,
    /// The next AVX2 pass may compute only [`PairTable::kept`]'s pairs (set by
    /// [`PairTable::arm_kept`], which checked them; every pass clears it).
    pub(super) kept_armed: bool,
    /// The last AVX2 pass computed only the kept pairs.
    pub(super) last_pass_kept: bool,
    /// The next AVX2 pass filters the kept pairs with this skin (set by
    /// [`PairTable::arm_kept`]; the pass computes the whole list).
    pub(super) kept_filter: Option<f64>,
    /// Scratch of a filtering pass: bit `c % 4` of `near[c / 4]` marks pair `c`.
    pub(super) near: Vec<u8>,
    /// The tally's per-pair powers of the split passes, two buffers: each
    /// thread writes its kernel part's, in part order, into its own region
    /// ([`TallyIndex::from1`]) of one, while thread 0 sums the pass before
    /// from the other ([`PairTable::late_tally`]).
    pub(super) tally_power: [Vec<f64>; 2],
    /// The last split pass with the tally, not summed yet: its buffer and index.
    pub(super) tally_pending: Option<(usize, Arc<TallyIndex>)>,
    /// The pair power of the pass before the last, summed during the last.
    pub(super) tally_late: Option<f64>,
    /// The last pass left its pair power pending.
    pub(super) tally_deferred: bool,
}

/// The pairs of the candidate list within `skin` of touching at the positions
/// `ref_x`, `ref_y`, in the list's order: until two particles have moved
/// `skin` between them since, no other pair of the list touches. The others
/// give `+0.0` terms, which change no sum (every accumulator starts at `+0.0`
/// or gravity, so never holds `-0.0`), so the kernel computes these alone with
/// the same bits. Near rest the list keeps the pairs within the detector's
/// skin for hundreds of steps, and a fifth of them never touch (issue 17: 12 352
/// pairs in rapier's list at skin 0.6 on the bench packing, 9 883 touching).
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct Kept {
    /// The filter's distance beyond touching.
    skin: f64,
    /// The kept pairs, named in the current storage order (a two-thread
    /// segment renames them with the list).
    pub(crate) pairs: Vec<[u32; 2]>,
    /// Each kept pair's position in the whole list, ascending (the tally sums
    /// a pair's power in its whole-list lane).
    pub(super) at: Vec<u32>,
    /// `d_ij` and `k_ij` of the kept pairs.
    pub(super) dij: Vec<f64>,
    pub(super) k: Vec<f64>,
    /// Positions at the filter, in the storage order of the moment (a
    /// two-thread segment carries them into its order and back).
    pub(crate) ref_x: Vec<f64>,
    pub(crate) ref_y: Vec<f64>,
    /// The table build it filtered (`None`: none yet).
    generation: Option<u64>,
    /// Filters so far (a two-thread split made from an older one is stale).
    pub(super) version: u64,
    /// A two-thread pass filtered: the kept pairs are its threads' parts, not
    /// yet merged into this list ([`PairTable::settle_kept`]; a two-thread
    /// step never needs the merged list).
    merge_pending: bool,
}

/// One particle's `[x, y, vx, vy]`, 32-byte aligned.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(32))]
pub(super) struct Row(pub(super) [f64; 4]);

/// One particle's force `[fx, fy]`, 16-byte aligned.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(16))]
pub(super) struct F2(pub(super) [f64; 2]);

/// The owner-computes split of the pair loop over two threads. Each particle is
/// summed by one thread, its owner (the two halves of the packing, split at the
/// median along its longer side, so that few pairs have a particle on each
/// side). Each thread walks the pairs that have a particle it owns, in list
/// order (or in a [`sweep_order`], which keeps each owned particle's pairs in
/// list order), computes them and adds them to both particles in its own
/// accumulators, where only its own particles' slots are ever read (no owner
/// check in the scatter): every particle receives its terms in exactly the serial order,
/// so the forces are bit-identical to one thread's, whatever the storage order
/// and the order of the list. The pairs with a particle on each side are
/// computed by both (a few percent of the list on the paper's packing).
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct TwoThreads {
    /// Per particle: `-1` (every bit set) if thread 1 owns it, `0` if thread 0.
    pub(super) owner: Vec<i64>,
    /// Per thread, when the kernel runs the kept pairs ([`TwoThreads::list`]
    /// is some): its kept pairs, in the order of its whole part. On the whole
    /// list the kernel runs [`TwoThreads::whole`] ([`TwoThreads::kernel_parts`]):
    /// no copy.
    pub(super) part: [Part; 2],
    /// Per thread: its pairs of the whole list, in list order or in the sweep's
    /// (a pass that filters the kept pairs runs these, and each thread keeps
    /// its near ones).
    pub(super) whole: [Part; 2],
    /// Per thread, in a filtering pass: bit `c % 4` of `near[c / 4]` marks
    /// pair `c` of its whole part as near.
    pub(super) near: [Vec<u8>; 2],
    /// Where the tally finds each pair's power
    /// ([`PairTable::tally_power`]), for the split's whole parts (`[0]`) and
    /// its kept parts (`[1]`); `None`: not made since they changed.
    pub(super) tally: [Option<Arc<TallyIndex>>; 2],
    /// Thread 1's first particle when it owns a contiguous range of the storage
    /// ([`Owners::Index`]).
    pub(super) first1: Option<usize>,
    /// The list the parts were made from: the whole list (`None`) or the kept
    /// pairs of that [`Kept::version`].
    pub(super) list: Option<u64>,
    /// Pairs in that list.
    listed: usize,
    /// The parts are in [`sweep_order`] (only with [`TwoThreads::first1`]).
    sweep_parts: bool,
    /// Per thread: the scratch of its part's [`sweep_order`].
    sweep: [Sweep; 2],
    /// Scratch of [`PairTable::settle_kept`]: per pair of the whole list,
    /// where its kept copy is in the parts (and of [`TallyIndex::new`]).
    pub(super) merge: Vec<u32>,
}

/// Where a split pass's tally finds each pair's power in a buffer of
/// [`PairTable::tally_power`], in the order the one-thread kernel sums them: the
/// pairs of the whole list's full chunks of four in lane `c % 4`, in list
/// order, then the rest, in list order. A pair of the kernel's list is read
/// from the part of the thread that owns its first particle (cross pairs are
/// computed by both); a pair not in it adds `+0.0` on one thread, which
/// changes no sum, so it is left out here.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct TallyIndex {
    /// Step `s`: the slots of the `s`-th pair of each of the four lanes (the
    /// `+0.0` slot past a lane's end).
    pub(super) lanes: Vec<[u32; 4]>,
    /// The slots of the pairs past the whole list's last full chunk, in order.
    pub(super) tail: Vec<u32>,
    /// Where thread 1's region starts (thread 0's at 0): a cache line and more
    /// past thread 0's end, so the two threads never write one line.
    pub(super) from1: usize,
    /// The length of the power buffer; its last slot holds `+0.0`.
    pub(super) len: usize,
}

impl TallyIndex {
    /// The index for the kernel parts `parts` of the whole list of `whole`
    /// pairs with the owners `owner` (`mark`: scratch).
    pub(super) fn new(parts: [&Part; 2], owner: &[i64], whole: usize, mark: &mut Vec<u32>) -> Self {
        const NONE: u32 = u32::MAX;
        let [a, b] = parts;
        // Thread 1's region past a gap of eight slots (64 bytes), then the zero slot.
        let from1 = a.pairs.len() + 8;
        let zero = from1 + b.pairs.len() + 8;
        assert!(
            zero < u32::MAX as usize,
            "too many pairs for the tally's index"
        );
        mark.clear();
        mark.resize(whole, NONE);
        for (t, (part, base)) in [(a, 0), (b, from1)].into_iter().enumerate() {
            for (c, (&[i, _], &at)) in part.pairs.iter().zip(&part.at).enumerate() {
                if (owner[i as usize] != 0) == (t == 1) {
                    let w = &mut mark[at as usize];
                    debug_assert_eq!(*w, NONE, "pair {at} in two parts as its owner's");
                    *w = (base + c) as u32;
                }
            }
        }
        let full = whole / 4 * 4;
        // At most `full / 4` steps (every pair listed), cut to the longest lane.
        // Branch-free (a fifth of the list is not kept, at random): every mark
        // is written at its lane's next step, which moves on past a listed
        // pair only; what is left at a lane's end is put back to the zero slot.
        let zero = zero as u32;
        let mut lanes = vec![[zero; 4]; full / 4];
        let mut next = [0usize; 4];
        for (c, chunk) in mark[..full].chunks_exact(4).enumerate() {
            for (l, &w) in chunk.iter().enumerate() {
                let s = next[l].min(c);
                lanes[s][l] = w;
                next[l] += (w != NONE) as usize;
            }
        }
        for (l, &s) in next.iter().enumerate() {
            if let Some(step) = lanes.get_mut(s) {
                step[l] = zero;
            }
        }
        lanes.truncate(next.into_iter().max().unwrap_or(0));
        let tail = mark[full..]
            .iter()
            .copied()
            .filter(|&w| w != NONE)
            .collect();
        Self {
            lanes,
            tail,
            from1,
            len: zero as usize + 1,
        }
    }
}

impl TwoThreads {
    /// Per thread: its pairs of the kernel's list, in list order.
    pub(super) fn kernel_parts(&self) -> [&Part; 2] {
        Self::kernel_parts_of(self.list, &self.part, &self.whole)
    }

    /// [`TwoThreads::kernel_parts`] from the fields (for a caller that
    /// borrows others mutably).
    pub(super) fn kernel_parts_of<'a>(
        list: Option<u64>,
        part: &'a [Part; 2],
        whole: &'a [Part; 2],
    ) -> [&'a Part; 2] {
        let p = if list.is_some() { part } else { whole };
        [&p[0], &p[1]]
    }
}

/// One thread's pairs of a [`TwoThreads`] split.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct Part {
    pub(super) pairs: Vec<[u32; 2]>,
    pub(super) dij: Vec<f64>,
    pub(super) kij: Vec<f64>,
    /// Where each pair is in the whole list.
    pub(super) at: Vec<u32>,
}

/// Who owns a particle in a [`TwoThreads`] split.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Owners {
    /// The half of the packing it is in: split at the median along its longer side
    /// (any storage order).
    Space,
    /// Its storage index: thread 1 owns `first1..`, thread 0 the rest (storage
    /// sorted in space by [`crate::engine::split_order`]). The per-particle passes
    /// then split at the same index, so each thread touches the rows it owns.
    /// `sweep`: each thread's pairs in [`sweep_order`] (where the list's own
    /// order is not one in space, [`Detector::list_in_space`](crate::engine::detection::detector::Detector::list_in_space)).
    Index { first1: usize, sweep: bool },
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
        self.two = None;
        self.parked = None;
        self.split_forces = false;
        self.kept_armed = false;
        self.kept_filter = None;
        self.kept.merge_pending = false;
        self.generation += 1;
    }

    /// Builds so far: the list, its constants and a parked split stay as they
    /// are while this does.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Refilter when the two largest displacements since the filter add up to
    /// this fraction of its skin (a margin far above rounding).
    const KEPT_MARGIN: f64 = 0.999;

    /// Let the next AVX2 pass compute only the pairs within `skin` of touching
    /// ([`Kept`]) if the last filter still holds: it is of this build and skin,
    /// and `moved` (the drift pass's summary against
    /// [`PairTable::kept_reference`]) says no two particles have closed `skin`
    /// since. Else the next pass filters them afresh: it computes the whole list,
    /// whose distances it has anyway, and marks the near pairs. Returns whether
    /// it filters. Only the AVX2 kernel knows the kept pairs: elsewhere this
    /// does nothing. `n`: the particle count (checked).
    pub(crate) fn arm_kept(
        &mut self,
        cand: &Candidates,
        n: usize,
        skin: f64,
        moved: Option<Moved>,
    ) -> bool {
        assert!(self.n == n && self.dij.len() == cand.pairs.len());
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        let still = self.kept_reference().is_some()
            && self.kept.skin == skin
            && moved.is_some_and(|m| m.m1.sqrt() + m.m2.sqrt() < Self::KEPT_MARGIN * skin);
        self.kept_armed = avx2 && still;
        self.kept_filter = (avx2 && !still).then_some(skin);
        self.kept_filter.is_some()
    }

    /// [`Kept`] from the marks of a filtering pass (`near`) at `x`, `y`.
    pub(super) fn kept_from_near(&mut self, cand: &Candidates, x: &[f64], y: &[f64], skin: f64) {
        let near = &self.near;
        let (d, k, g) = (&self.dij[..], &self.k[..], self.generation);
        compact_kept(&mut self.kept, g, cand, d, k, x, y, skin, |c| {
            (near[c / 4] >> (c % 4)) & 1 != 0
        });
    }

    /// [`Kept`] afresh: the pairs of `cand` within `skin` of touching at `x`, `y`
    /// (the scalar filter; the kernel marks them as it goes).
    #[cfg(test)]
    pub(super) fn filter_kept(&mut self, cand: &Candidates, x: &[f64], y: &[f64], skin: f64) {
        let n = x.len();
        let (x, y) = (&x[..n], &y[..n]);
        let pairs = &cand.pairs[..];
        let (d, k, g) = (&self.dij[..], &self.k[..], self.generation);
        compact_kept(&mut self.kept, g, cand, d, k, x, y, skin, |c| {
            let [i, j] = pairs[c];
            let (i, j) = (i as usize, j as usize);
            let (dx, dy) = (x[i] - x[j], y[i] - y[j]);
            let reach = d[c] + skin;
            dx * dx + dy * dy < reach * reach
        });
    }

    /// The positions of the last [`Kept`] filter, if it is of this build (the
    /// drift pass then summarises the displacements from them).
    pub(crate) fn kept_reference(&self) -> Option<(&[f64], &[f64])> {
        self.kept_valid()
            .then_some((&self.kept.ref_x[..], &self.kept.ref_y[..]))
    }

    /// The last [`Kept`] filter is of this build and particle count.
    fn kept_valid(&self) -> bool {
        self.kept.generation == Some(self.generation) && self.kept.ref_x.len() == self.n
    }

    /// [`PairTable::kept_reference`] and the kept pairs, to carry into another
    /// storage order.
    #[allow(clippy::type_complexity)]
    pub(crate) fn kept_mut(
        &mut self,
    ) -> Option<(&mut Vec<f64>, &mut Vec<f64>, &mut Vec<[u32; 2]>)> {
        self.settle_kept();
        let valid = self.kept_valid();
        let k = &mut self.kept;
        valid.then_some((&mut k.ref_x, &mut k.ref_y, &mut k.pairs))
    }

    /// Pairs the last pass computed, and filters so far.
    pub fn kept_stats(&mut self) -> (usize, u64) {
        self.settle_kept();
        let m = if self.last_pass_kept {
            self.kept.at.len()
        } else {
            self.dij.len()
        };
        (m, self.kept.version)
    }

    /// Split the pair loop over two threads ([`TwoThreads`]) at the positions
    /// `x`, `y` (any positions give the same forces; these only decide how evenly
    /// the work is shared). The table must be built for `cand`.
    pub(crate) fn split_for_two(
        &mut self,
        cand: &Candidates,
        x: &[f64],
        y: &[f64],
        team: Option<&Team>,
    ) {
        let n = x.len();
        assert!(self.n == n && y.len() == n && self.dij.len() == cand.pairs.len());
        self.split_owned_by(cand, Owners::Space, x, y, team);
    }

    /// Split the pair loop over two threads ([`TwoThreads`]) with the owners
    /// `owners` (positions `x`, `y` for [`Owners::Space`]). Any owners give the
    /// same forces; they decide how evenly the work is shared and which rows
    /// each thread touches.
    /// With a `team`, each thread makes its own part.
    pub(crate) fn split_owned_by(
        &mut self,
        cand: &Candidates,
        owners: Owners,
        x: &[f64],
        y: &[f64],
        team: Option<&Team>,
    ) {
        let n = x.len();
        assert!(self.n == n && y.len() == n && self.dij.len() == cand.pairs.len());
        // The kept pairs may still be in the old split's parts.
        self.settle_kept();
        let mut two = self.two.take().unwrap_or_default();
        two.owner.clear();
        match owners {
            Owners::Index { first1, sweep } => {
                assert!(first1 <= n, "thread 1's first particle out of range");
                two.owner.resize(first1, 0);
                two.owner.resize(n, -1);
                two.first1 = Some(first1);
                two.sweep_parts = sweep;
            }
            Owners::Space => {
                two.first1 = None;
                two.sweep_parts = false;
                Self::owners_in_space(&mut two.owner, x, y);
            }
        }
        split_list(
            &two.owner,
            two.first1,
            two.sweep_parts,
            &cand.pairs,
            None,
            &self.dij,
            &self.k,
            &mut two.whole,
            &mut two.sweep,
            team,
        );
        two.tally = [None, None];
        self.two = Some(two);
        self.fill_parts(cand, team);
    }

    /// The kernel's list in a split pass: [`PairTable::kept`]'s pairs if armed,
    /// else the whole list.
    fn kernel_list(&self) -> Option<u64> {
        self.kept_armed.then_some(self.kept.version)
    }

    /// Make the split's parts from the kernel's current list, if they were made
    /// from another (the owners stay).
    pub(super) fn refill_parts(&mut self, cand: &Candidates, team: Option<&Team>) {
        let want = self.kernel_list();
        if self.two.as_ref().is_some_and(|t| t.list != want) {
            self.fill_parts(cand, team);
        }
    }

    /// The parts of the split (its owners set) from the kernel's current list
    /// (with a `team`, each thread makes its own).
    fn fill_parts(&mut self, cand: &Candidates, team: Option<&Team>) {
        self.settle_kept();
        let list = self.kernel_list();
        let mut two = self.two.take().expect("a split to fill");
        if list.is_some() {
            let k = &self.kept;
            let at = Some(&k.at[..]);
            split_list(
                &two.owner,
                two.first1,
                two.sweep_parts,
                &k.pairs,
                at,
                &k.dij,
                &k.k,
                &mut two.part,
                &mut two.sweep,
                team,
            );
        }
        // (On the whole list the kernel runs the split's own parts.)
        two.list = list;
        two.listed = if list.is_some() {
            self.kept.at.len()
        } else {
            cand.pairs.len()
        };
        two.tally[1] = None;
        self.two = Some(two);
        self.split_forces = false;
    }

    /// [`Kept`] from the parts a filtering two-thread pass kept (each thread's
    /// near pairs of its whole part, [`keep_near`]), filtered at `x`, `y`: the
    /// list itself is merged from them when it is needed
    /// ([`PairTable::settle_kept`]).
    pub(super) fn kept_from_parts(&mut self, x: &[f64], y: &[f64], skin: f64) {
        set_reference(&mut self.kept, self.generation, x, y, skin);
        self.kept.merge_pending = true;
        let two = self.two.as_mut().expect("a split pass");
        two.list = Some(self.kept.version);
        two.tally[1] = None;
    }

    /// The kept pairs' list, if the last filter left it in the threads' parts:
    /// the two merged in list order, a pair on both sides once.
    pub(crate) fn settle_kept(&mut self) {
        if !self.kept.merge_pending {
            return;
        }
        self.kept.merge_pending = false;
        let Some(two) = self.two.as_mut() else {
            // The parts are gone (never so far): filter afresh.
            self.kept.generation = None;
            return;
        };
        let kept = &mut self.kept;
        // The parts need not be in list order (a segment's parts are in the
        // sweep's, `sweep_order`): each kept pair is marked at its whole-list
        // position, and the marks read in order (a pair on both sides once).
        const NONE: u32 = u32::MAX;
        const SECOND: u32 = 1 << 31;
        let [a, b] = &two.part;
        let mark = &mut two.merge;
        mark.clear();
        mark.resize(self.dij.len(), NONE);
        for (c, &at) in a.at.iter().enumerate() {
            mark[at as usize] = c as u32;
        }
        for (c, &at) in b.at.iter().enumerate() {
            if mark[at as usize] == NONE {
                mark[at as usize] = c as u32 | SECOND;
            }
        }
        let m = a.at.len() + b.at.len();
        kept.pairs.clear();
        kept.at.clear();
        kept.dij.clear();
        kept.k.clear();
        kept.pairs.reserve(m);
        kept.at.reserve(m);
        kept.dij.reserve(m);
        kept.k.reserve(m);
        for &w in mark.iter().filter(|&&w| w != NONE) {
            let (p, c) = if w & SECOND == 0 {
                (a, w as usize)
            } else {
                (b, (w & !SECOND) as usize)
            };
            kept.pairs.push(p.pairs[c]);
            kept.at.push(p.at[c]);
            kept.dij.push(p.dij[c]);
            kept.k.push(p.kij[c]);
        }
        two.listed = kept.at.len();
    }

    /// [`Owners::Space`]: `-1` (thread 1) above the median along the packing's
    /// longer side, `0` below.
    fn owners_in_space(owner: &mut Vec<i64>, x: &[f64], y: &[f64]) {
        let (along, _) = along_longer_side(x, y);
        let mut sorted: Vec<f64> = along.iter().copied().filter(|v| !v.is_nan()).collect();
        let median = if sorted.is_empty() {
            0.0
        } else {
            let mid = sorted.len() / 2;
            *sorted.select_nth_unstable_by(mid, f64::total_cmp).1
        };
        owner.extend(along.iter().map(|&v| if v > median { -1 } else { 0 }));
    }

    /// Set the two-thread split aside (its indices are no longer the storage's):
    /// the next two-thread pass splits afresh, unless the storage order comes
    /// back and [`PairTable::resume_split`] brings it back first.
    pub(crate) fn park_split(&mut self) {
        // The kept pairs may still be in its parts.
        self.settle_kept();
        self.parked = self.two.take();
        self.split_forces = false;
    }

    /// Bring back the split [`PairTable::park_split`] set aside, if the table
    /// was not rebuilt since. Returns whether there was one.
    pub(crate) fn resume_split(&mut self) -> bool {
        // The kept pairs may still be in the current split's parts.
        self.settle_kept();
        self.split_forces = false;
        match self.parked.take() {
            Some(t) => {
                self.two = Some(t);
                true
            }
            None => false,
        }
    }

    /// The pair power of the split passes with the tally, which each reach
    /// the budget one pass late: thread 0 sums a pass's powers lane by lane
    /// (a serial chain whose loads come from the other core, about 6 us a
    /// step at N = 4000) during the next pass, after its part, where it
    /// would otherwise wait for thread 1. Returns the power summed during
    /// the last pass (the one before it) and whether the last pass left its
    /// own pending (then [`flush_tally`](super::fast_pass::flush_tally) or the next split pass
    /// sums it); both are taken.
    pub(crate) fn late_tally(&mut self) -> (Option<f64>, bool) {
        (
            self.tally_late.take(),
            std::mem::take(&mut self.tally_deferred),
        )
    }

    /// Pairs the two threads of the split both compute (a particle on each side).
    pub(crate) fn cross_pairs(&self) -> usize {
        self.two.as_ref().map_or(0, |t| {
            let [a, b] = t.kernel_parts();
            (a.pairs.len() + b.pairs.len()).saturating_sub(t.listed)
        })
    }

    /// Thread 1's first particle if it owns a contiguous range of the storage
    /// (where the per-particle passes split too), else `None`.
    pub(crate) fn first1(&self) -> Option<usize> {
        self.two.as_ref().and_then(|t| t.first1)
    }

    /// Particle count from which a step may run on two threads (when its rayon
    /// pool has two or more): the drift pass, the pair loop and the unpacking
    /// split in two. Below it the forks and joins (a few microseconds a step)
    /// cost more than they save (`cruiser bench`, issue 17).
    pub const PARALLEL_MIN: usize = 2_000;

    /// Whether a step over `n` particles may run on two threads in the current
    /// rayon pool.
    pub fn parallel(n: usize) -> bool {
        n >= Self::PARALLEL_MIN && rayon::current_num_threads() >= 2
    }

    /// Whether the table is valid for `cand`, `n` particles and `eps`.
    pub fn fits(&self, cand: &Candidates, n: usize, eps: f64) -> bool {
        self.n == n && self.dij.len() == cand.pairs.len() && self.eps == eps
    }
}

/// [`Kept`]: the pairs `c` of `cand` with `near(c)`, filtered at `x`, `y`.
#[allow(clippy::too_many_arguments)]
fn compact_kept(
    kept: &mut Kept,
    generation: u64,
    cand: &Candidates,
    all_d: &[f64],
    all_k: &[f64],
    x: &[f64],
    y: &[f64],
    skin: f64,
    near: impl Fn(usize) -> bool,
) {
    let m = cand.pairs.len();
    // Branch-free: every pair written, the next write kept if it is near.
    kept.pairs.resize(m, [0; 2]);
    kept.at.resize(m, 0);
    kept.dij.resize(m, 0.0);
    kept.k.resize(m, 0.0);
    let (pairs, at) = (&mut kept.pairs[..m], &mut kept.at[..m]);
    let (dij, k) = (&mut kept.dij[..m], &mut kept.k[..m]);
    let (all_d, all_k) = (&all_d[..m], &all_k[..m]);
    let mut q = 0;
    for (c, &p) in cand.pairs.iter().enumerate() {
        pairs[q] = p;
        at[q] = c as u32;
        dij[q] = all_d[c];
        k[q] = all_k[c];
        q += near(c) as usize;
    }
    kept.pairs.truncate(q);
    kept.at.truncate(q);
    kept.dij.truncate(q);
    kept.k.truncate(q);
    kept.merge_pending = false;
    set_reference(kept, generation, x, y, skin);
}

/// A new [`Kept`] filtered at `x`, `y` with `skin`, for the table build `generation`.
fn set_reference(kept: &mut Kept, generation: u64, x: &[f64], y: &[f64], skin: f64) {
    kept.ref_x.clear();
    kept.ref_x.extend_from_slice(x);
    kept.ref_y.clear();
    kept.ref_y.extend_from_slice(y);
    kept.skin = skin;
    kept.generation = Some(generation);
    kept.version += 1;
}

/// The near pairs of `whole` (bit `c % 4` of `near[c / 4]`) into `out`, in order.
pub(super) fn keep_near(whole: &Part, near: &[u8], out: &mut Part) {
    let m = whole.pairs.len();
    out.pairs.resize(m, [0; 2]);
    out.at.resize(m, 0);
    out.dij.resize(m, 0.0);
    out.kij.resize(m, 0.0);
    let mut q = 0;
    for c in 0..m {
        out.pairs[q] = whole.pairs[c];
        out.at[q] = whole.at[c];
        out.dij[q] = whole.dij[c];
        out.kij[q] = whole.kij[c];
        q += ((near[c / 4] >> (c % 4)) & 1) as usize;
    }
    out.pairs.truncate(q);
    out.at.truncate(q);
    out.dij.truncate(q);
    out.kij.truncate(q);
}

/// Split a list (`pairs` with their constants, at the whole-list positions
/// `at`, or their own) between the two threads by the owners: each thread's
/// part holds the pairs with a particle it owns, in list order. With a
/// `team`, each thread makes its own part (the same parts).
#[allow(clippy::too_many_arguments)]
fn split_list(
    owner: &[i64],
    first1: Option<usize>,
    sweep_parts: bool,
    pairs: &[[u32; 2]],
    at: Option<&[u32]>,
    dij: &[f64],
    kij: &[f64],
    out: &mut [Part; 2],
    sweep: &mut [Sweep; 2],
    team: Option<&Team>,
) {
    let [p0, p1] = out;
    let [s0, s1] = sweep;
    let list = List {
        owner,
        first1,
        sweep: sweep_parts,
        pairs,
        at,
        dij,
        kij,
    };
    Team::both(team, || list.part_of(0, p0, s0), || list.part_of(1, p1, s1));
}

/// The arguments of [`split_list`].
struct List<'a> {
    owner: &'a [i64],
    first1: Option<usize>,
    /// Put the parts in [`sweep_order`] (with `first1` only).
    sweep: bool,
    pairs: &'a [[u32; 2]],
    at: Option<&'a [u32]>,
    dij: &'a [f64],
    kij: &'a [f64],
}

impl List<'_> {
    /// Thread `t`'s part: the pairs with a particle it owns, in list order.
    fn part_of(&self, t: usize, part: &mut Part, sweep: &mut Sweep) {
        let m = self.dij.len();
        let (pairs, owner) = (&self.pairs[..m], self.owner);
        // Whether thread `t` owns a particle of the pair (the owners from the
        // indices where they follow them: no table lookups).
        let has = |i: u32, j: u32| -> bool {
            let (oi, oj) = match self.first1 {
                Some(f) => (i as usize >= f, j as usize >= f),
                None => (owner[i as usize] != 0, owner[j as usize] != 0),
            };
            if t == 0 {
                !(oi && oj)
            } else {
                oi || oj
            }
        };
        // Two passes: count, then fill the exact length.
        let len = pairs.iter().filter(|&&[i, j]| has(i, j)).count();
        part.pairs.resize(len, [0; 2]);
        part.dij.resize(len, 0.0);
        part.kij.resize(len, 0.0);
        part.at.resize(len, 0);
        let mut q = 0;
        for (c, &[i, j]) in pairs.iter().enumerate() {
            if has(i, j) {
                part.pairs[q] = [i, j];
                part.dij[q] = self.dij[c];
                part.kij[q] = self.kij[c];
                part.at[q] = self.at.map_or(c, |a| a[c] as usize) as u32;
                q += 1;
            }
        }
        // Storage sorted in space (a segment's) and a list that is not.
        if let (Some(f), true) = (self.first1, self.sweep) {
            let owned = |i: u32| (i as usize >= f) == (t == 1);
            sweep_order(part, owner.len(), owned, sweep);
        }
    }
}

/// Scratch of [`sweep_order`] (reused from build to build: no allocation once
/// grown). Never part of a table's value: any two are equal.
#[derive(Debug, Clone, Default)]
pub(super) struct Sweep {
    /// Per owned particle: the key of its last pair so far.
    last: Vec<u32>,
    /// Per pair: its key.
    key: Vec<u32>,
    /// The counting sort's counts.
    count: Vec<u32>,
    /// The part in the new order, swapped in.
    out: Part,
}

impl PartialEq for Sweep {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Put a thread's `part` (its pairs, in list order) in the order of a sweep
/// through the storage: by the smaller index of each pair, raised to the key
/// of the earlier pairs of each particle it `owns`, ties in list order. Along
/// each owned particle's pairs the keys never fall, so it receives its terms
/// in list order and its force has the same bits (the other particles' slots
/// of the thread's accumulators are never read). On storage sorted in space
/// the rows then come in order, as in native's cell-ordered list: rapier's
/// list is sorted by index, which in a segment's storage is no order in space,
/// and there its pairs cost 10 % more (issue 17). One pass for the keys, a
/// counting sort: `O(pairs + particles)`.
pub(super) fn sweep_order(part: &mut Part, n: usize, owns: impl Fn(u32) -> bool, s: &mut Sweep) {
    let m = part.pairs.len();
    s.last.clear();
    s.last.resize(n, 0);
    s.key.clear();
    s.key.resize(m, 0);
    s.count.clear();
    s.count.resize(n + 1, 0);
    for (q, &[i, j]) in part.pairs.iter().enumerate() {
        let (oi, oj) = (owns(i), owns(j));
        let (i, j) = (i as usize, j as usize);
        let mut k = i.min(j) as u32;
        if oi {
            k = k.max(s.last[i]);
        }
        if oj {
            k = k.max(s.last[j]);
        }
        if oi {
            s.last[i] = k;
        }
        if oj {
            s.last[j] = k;
        }
        s.key[q] = k;
        s.count[k as usize + 1] += 1;
    }
    for k in 1..=n {
        s.count[k] += s.count[k - 1];
    }
    let o = &mut s.out;
    o.pairs.resize(m, [0; 2]);
    o.dij.resize(m, 0.0);
    o.kij.resize(m, 0.0);
    o.at.resize(m, 0);
    for q in 0..m {
        let c = &mut s.count[s.key[q] as usize];
        let r = *c as usize;
        *c += 1;
        o.pairs[r] = part.pairs[q];
        o.dij[r] = part.dij[q];
        o.kij[r] = part.kij[q];
        o.at[r] = part.at[q];
    }
    std::mem::swap(part, o);
}

/// The coordinates `(along, across)` of the packing's longer side first: a
/// two-thread split cuts across it, so that the cut is short.
pub(crate) fn along_longer_side<'a>(x: &'a [f64], y: &'a [f64]) -> (&'a [f64], &'a [f64]) {
    let extent = |v: &[f64]| {
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &c| {
                (a.min(c), b.max(c))
            });
        hi - lo
    };
    if extent(x) >= extent(y) {
        (x, y)
    } else {
        (y, x)
    }
}

/// The portable pair pass (one thread): forces into `fx`, `fy`; with `tally`,
/// also returns the power dissipated by the pair dashpots (else 0).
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
    if tally {
        pair_kernel::<true, Portable>(&k, fx, fy)
    } else {
        pair_kernel::<false, Portable>(&k, fx, fy)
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
/// With `TALLY` it returns the power dissipated by the dashpots, else 0.
#[inline(always)]
pub(super) fn pair_kernel<const TALLY: bool, C: Chunk>(
    k: &Kernel,
    fx: &mut [f64],
    fy: &mut [f64],
) -> f64 {
    let (x, y, vx, vy) = (k.x, k.y, k.vx, k.vy);
    let n = x.len();
    // Every index was checked against the particle count when the table was built
    // and `forces_only` checked that every array has that length.
    assert!(y.len() == n && vx.len() == n && vy.len() == n && fx.len() == n && fy.len() == n);
    let (pairs, dij, kij, b) = (k.pairs, k.dij, k.kij, k.b);
    // Full chunks with a constant trip count (the gather stays in registers: a
    // variable count spills it to the stack, and narrow stores do not forward to
    // the wide loads of the vector code), then the tail one pair at a time.
    let full = pairs.len() / LANES * LANES;
    let mut power = [0.0; LANES];
    let mut scatter = |i: usize, j: usize, f0: f64, f1: f64| {
        // SAFETY: i, j < n = fx.len() = fy.len() (see above).
        unsafe {
            *fx.get_unchecked_mut(i) += f0;
            *fy.get_unchecked_mut(i) += f1;
            *fx.get_unchecked_mut(j) -= f0;
            *fy.get_unchecked_mut(j) -= f1;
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
                power[l] += pw[l];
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
        if TALLY {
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
