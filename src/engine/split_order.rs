//! The storage order of a two-thread segment ([`SplitOrder`]).
//!
//! On two threads the pair loop is split by owner (each particle summed by one
//! thread, [`PairTable::split_owned_by`](crate::engine::forces::PairTable)) and
//! the per-particle passes by storage index. In the protocol's storage order,
//! which is random in space, about half the particles' rows then cross from one
//! core to the other every step, and the second thread costs more than it
//! saves (issue 17). So while [`Simulation::run`] runs a block on two threads,
//! the particles are stored in two contiguous halves of the packing, one per
//! thread, each in cell order: thread 0 owns the slots `..first1`, thread 1
//! the rest, in every pass.
//!
//! The same bits as one thread in the original order: the candidate list keeps
//! its order (only its indices are renamed), so every particle receives its
//! force terms in exactly the one-thread order, and the per-particle passes are
//! element-wise. Where the list's order is not one in space (rapier's, sorted
//! by index), each thread runs its pairs in a sweep through the sorted storage
//! that keeps every owned particle's pairs in list order
//! (`PairTable`'s `sweep_order`): the same sums, with the rows in order. What
//! sums over the particles in storage order (an observed step's energies, the
//! health check) and the detector (its list order follows the storage order)
//! run in the original order: a segment ends before a
//! checked step, before a detection and at the end of a block. Nothing outside
//! [`Simulation::run`] ever sees the sorted order.
//!
//! [`Simulation::run`]: crate::engine::simulation::Simulation::run

use crate::engine::candidates::Candidates;
use crate::engine::forces::pair_table::{along_longer_side, Owners};
use crate::engine::forces::PairTable;
use crate::engine::team::Team;
use crate::model::particles::Particles;

/// The permutation of a two-thread segment and the original-order state it
/// keeps aside (buffers reused from segment to segment: no allocation once
/// they have grown).
#[derive(Debug, Clone, Default)]
pub struct SplitOrder {
    /// A segment is running: the simulation's particles, candidates and tally
    /// regions are in the sorted order.
    pub(super) active: bool,
    /// Slot `k` of the sorted storage holds the particle at original index `order[k]`.
    order: Vec<u32>,
    /// Original index `i` is at slot `inv[i]`.
    inv: Vec<u32>,
    /// Thread 1's first slot.
    first1: usize,
    /// During a segment: the particles in the original order (positions,
    /// velocities and forces stale; the rest exact).
    particles: Particles,
    /// During a segment: the candidates in the original indices.
    cand: Candidates,
    /// The detector's reference positions in the sorted order.
    pub(super) ref_x: Vec<f64>,
    pub(super) ref_y: Vec<f64>,
    /// The pair table's kept-pairs reference in the other order (the original
    /// during a segment).
    kept_x: Vec<f64>,
    kept_y: Vec<f64>,
    /// During a segment: the tally's regions in the original order (if the
    /// tally keeps them).
    regions: Option<Vec<(bool, u64)>>,
    /// Scratch of the counting sort: a cell per particle, a count per cell.
    cell: Vec<u32>,
    count: Vec<u32>,
    /// The pair table's generation `order`, `inv`, the renamed candidates and
    /// the reference were made for: while it stays, the next segment reuses them
    /// (and the table's parked split), and sorts only the particles' values.
    generation: Option<u64>,
    /// The pairs across the cut right after the last sort; `stale`: the
    /// particles have moved so far since that the next segment sorts afresh.
    cross_sorted: usize,
    stale: bool,
    /// Segments run so far.
    pub segments: u64,
    /// Segments that sorted afresh (the others reused the last order).
    pub sorts: u64,
    /// Segments ended by a detection (the step then went on in a new one).
    pub detections: u64,
}

impl SplitOrder {
    /// Fewest steps worth a segment (sorting in and out costs about two steps).
    pub const MIN_STEPS: u64 = 16;
    /// Crossing pairs above twice those right after a sort that still do not
    /// call for a new one (a few particles wandering across a clean cut).
    const CROSS_SLACK: usize = 64;

    /// With the energy budget, the fraction of the particles thread 1 takes
    /// beyond half: thread 0 also sums the pass before's tally in the kernel's
    /// fork-join ([`PairTable::late_tally`](crate::engine::forces::PairTable::late_tally)).
    /// Any cut gives the same bits. Measured (throw-away harness: rapier, two
    /// threads, 10 000 steps after an ejection, best of five, AMD EPYC Zen 3):
    /// 38.6 us a step at 0, 37.5 at 0.05, 38.1 at 0.07, 39.7 at 0.1
    /// (30.8 without the budget).
    pub(super) const LIGHTER0: f64 = 0.05;

    /// Sort `p` for two threads into `self.order` / `self.inv`: the packing
    /// cut into two halves across its longer side, each half in cell order
    /// (cells along the longer side major, so the first `first1` slots are
    /// the lower half); within a cell, ascending original index.
    fn sort(&mut self, p: &Particles, side: f64, lighter0: bool) {
        let n = p.len();
        let (major, minor) = along_longer_side(&p.x, &p.y);
        // Cells about one interaction range wide (as `system::cell_order`),
        // at most ~4 per particle so that the counts stay small in a sparse box.
        let range = p.max_diameter().max(1e-9) + 0.3;
        let cap = ((4 * n + 16) as f64).sqrt() as usize;
        let nc = ((side / range).floor() as usize).clamp(1, cap.max(1));
        let w = side / nc as f64;
        let half = 0.5 * side;
        // NaN and positions outside the box land in the edge cells: only the
        // locality depends on the cells, never the forces.
        let cell = |v: f64| (((v + half) / w).floor().max(0.0) as usize).min(nc - 1);
        self.cell.clear();
        self.cell
            .extend((0..n).map(|i| (cell(major[i]) * nc + cell(minor[i])) as u32));
        self.count.clear();
        self.count.resize(nc * nc + 1, 0);
        for &c in &self.cell {
            self.count[c as usize + 1] += 1;
        }
        for c in 1..self.count.len() {
            self.count[c] += self.count[c - 1];
        }
        self.order.clear();
        self.order.resize(n, 0);
        self.inv.clear();
        self.inv.resize(n, 0);
        for (i, &c) in self.cell.iter().enumerate() {
            let k = &mut self.count[c as usize];
            self.order[*k as usize] = i as u32;
            self.inv[i] = *k;
            *k += 1;
        }
        // A multiple of four near the middle (the drift pass's lanes); with
        // `lighter0`, [`SplitOrder::LIGHTER0`] of the particles before it.
        let shift = if lighter0 {
            (n as f64 * Self::LIGHTER0) as usize
        } else {
            0
        };
        self.first1 = (n / 2 - shift.min(n / 2)) / 4 * 4;
    }
}

/// `dst[k] = src[order[k]]` (reusing `dst`'s buffer).
fn gather<T: Copy>(dst: &mut Vec<T>, src: &[T], order: &[u32]) {
    dst.clear();
    dst.extend(order.iter().map(|&i| src[i as usize]));
}

/// `dst[order[k]] = src[k]`.
fn scatter<T: Copy>(dst: &mut [T], src: &[T], order: &[u32]) {
    for (k, &i) in order.iter().enumerate() {
        dst[i as usize] = src[k];
    }
}

/// The parts of a simulation indexed by storage, which a segment sorts.
pub(super) struct Stored<'a> {
    pub particles: &'a mut Particles,
    /// The box side (the cells of the sort).
    pub side: f64,
    pub cand: &'a mut Candidates,
    /// Built for `cand` (indexed by the list's positions, which do not move,
    /// and `d_ij` by the particles it names: built for either order alike).
    pub table: &'a mut PairTable,
    /// The energy budget's per-particle regions, if the budget is kept.
    pub tally_region: Option<&'a mut Vec<(bool, u64)>>,
}

impl SplitOrder {
    /// Start a segment: sort the storage for two threads. `reference`: the
    /// detector's reference positions (original order). The forces must be in
    /// the particles (`p.fx`, `p.fy`), as after a step's closing half kick, or
    /// about to be recomputed (right after a detection). `list_in_space`: the
    /// pair list's order is one in space
    /// ([`Detector::list_in_space`](crate::engine::detection::detector::Detector::list_in_space)).
    /// With a `team`, the copies and the split run on two threads.
    pub(super) fn enter(
        &mut self,
        st: Stored,
        reference: (&[f64], &[f64]),
        list_in_space: bool,
        team: Option<&Team>,
    ) {
        debug_assert!(!self.active);
        let n = st.particles.len();
        // The same list as the last segment's: its order, renamed list,
        // reference and split still hold (a reference moves only with a new
        // list, and the order decides only locality and balance, never the bits).
        let reuse = self.generation == Some(st.table.generation())
            && self.order.len() == n
            && st.table.resume_split();
        // After a detection the last order still serves (the particles moved
        // less than a skin) until the cut's crossing pairs have doubled.
        let resort = !reuse && (self.order.len() != n || self.stale);
        if resort {
            // With the budget thread 0 also sums the pass before's tally.
            let lighter0 = st.tally_region.is_some();
            self.sort(st.particles, st.side, lighter0);
            self.sorts += 1;
        }
        let (p, o, inv) = (&*st.particles, &self.order[..], &self.inv[..]);
        let Particles {
            id,
            d,
            m,
            inv_m,
            x,
            y,
            vx,
            vy,
            fx,
            fy,
        } = &mut self.particles;
        let (cand, c) = (&mut self.cand, &*st.cand);
        let (ref_x, ref_y) = (&mut self.ref_x, &mut self.ref_y);
        // Plain copies: any split of them over threads gives the same arrays.
        let first = || {
            gather(id, &p.id, o);
            gather(d, &p.d, o);
            gather(m, &p.m, o);
            gather(inv_m, &p.inv_m, o);
            gather(x, &p.x, o);
            gather(y, &p.y, o);
        };
        let second = || {
            gather(vx, &p.vx, o);
            gather(vy, &p.vy, o);
            gather(fx, &p.fx, o);
            gather(fy, &p.fy, o);
            if !reuse {
                // The candidates renamed, in their order.
                let r = |i: u32| inv[i as usize];
                cand.pairs.clear();
                cand.pairs
                    .extend(c.pairs.iter().map(|&[i, j]| [r(i), r(j)]));
                cand.walls.clear();
                cand.walls.extend(c.walls.iter().map(|&(i, w)| (r(i), w)));
                cand.cruiser.clear();
                cand.cruiser.extend(c.cruiser.iter().map(|&i| r(i)));
                gather(ref_x, reference.0, o);
                gather(ref_y, reference.1, o);
            }
        };
        Team::both(team, first, second);
        std::mem::swap(st.particles, &mut self.particles);
        std::mem::swap(st.cand, &mut self.cand);
        // The kept pairs and their reference, if any, into the segment's order.
        if let Some((kx, ky, pairs)) = st.table.kept_mut() {
            gather(&mut self.kept_x, kx, o);
            gather(&mut self.kept_y, ky, o);
            std::mem::swap(kx, &mut self.kept_x);
            std::mem::swap(ky, &mut self.kept_y);
            let inv = &self.inv[..];
            for p in pairs.iter_mut() {
                *p = [inv[p[0] as usize], inv[p[1] as usize]];
            }
        }
        self.regions = st.tally_region.map(|regions| {
            if regions.len() != n {
                // What the tally's first step would set them to (in any order).
                regions.clear();
                regions.resize(n, (false, u64::MAX));
            }
            let mut v = self.regions.take().unwrap_or_default();
            gather(&mut v, regions, o);
            std::mem::swap(&mut v, regions);
            v
        });
        if !reuse {
            let p = &*st.particles;
            st.table.split_owned_by(
                st.cand,
                Owners::Index {
                    first1: self.first1,
                    sweep: !list_in_space,
                },
                &p.x,
                &p.y,
                team,
            );
            self.generation = Some(st.table.generation());
            let cross = st.table.cross_pairs();
            if resort {
                self.cross_sorted = cross;
            }
            self.stale = cross > 2 * self.cross_sorted + Self::CROSS_SLACK;
        }
        self.active = true;
        self.segments += 1;
    }

    /// End a segment: back to the original order. The forces must be in the
    /// particles, or about to be recomputed (a detection).
    /// With a `team`, on two threads.
    pub(super) fn leave(&mut self, st: Stored, team: Option<&Team>) {
        debug_assert!(self.active);
        let (p, q, o) = (&*st.particles, &mut self.particles, &self.order[..]);
        let Particles {
            x,
            y,
            vx,
            vy,
            fx,
            fy,
            ..
        } = q;
        // Plain copies, as in `enter`.
        let first = || {
            scatter(x, &p.x, o);
            scatter(y, &p.y, o);
            scatter(vx, &p.vx, o);
        };
        let second = || {
            scatter(vy, &p.vy, o);
            scatter(fx, &p.fx, o);
            scatter(fy, &p.fy, o);
        };
        Team::both(team, first, second);
        std::mem::swap(st.particles, &mut self.particles);
        std::mem::swap(st.cand, &mut self.cand);
        // The kept pairs and their reference, if any, are in the segment's
        // order (carried in, or filtered during the segment).
        if let Some((kx, ky, pairs)) = st.table.kept_mut() {
            let n = kx.len();
            self.kept_x.resize(n, 0.0);
            self.kept_y.resize(n, 0.0);
            scatter(&mut self.kept_x, kx, o);
            scatter(&mut self.kept_y, ky, o);
            std::mem::swap(kx, &mut self.kept_x);
            std::mem::swap(ky, &mut self.kept_y);
            for p in pairs.iter_mut() {
                *p = [o[p[0] as usize], o[p[1] as usize]];
            }
        }
        if let (Some(regions), Some(mut v)) = (st.tally_region, self.regions.take()) {
            scatter(&mut v, regions, o);
            std::mem::swap(&mut v, regions);
            self.regions = Some(v);
        }
        // The split names sorted slots: set aside for the next segment.
        st.table.park_split();
        self.active = false;
    }
}
