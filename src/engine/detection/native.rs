//! Native contact detection: a cell list builds a Verlet list with a skin, rebuilt
//! only when some body has moved far enough that a contact could have been missed.
//!
//! Rebuild rule: a pair's distance changes by at most the sum of both
//! displacements since the build, so with candidates kept out to `d_ij + skin` no
//! contact is missed while `2 max|dx_i| <= skin`; for the cruiser, while
//! `|dx_C| + max|dx_i| <= skin`.

use super::detector::{Detector, Moved};
use crate::engine::candidates::Candidates;
use crate::engine::team::Team;
use crate::model::system::System;
use crate::model::walls::Wall;

/// Cell list + Verlet list detector (the native backend).
#[derive(Debug)]
pub struct VerletList {
    skin: f64,
    ref_x: Vec<f64>,
    ref_y: Vec<f64>,
    ref_c: [f64; 2],
    valid: bool,
    detections: u64,
    // Cell-list scratch, reused across rebuilds (no allocation once warm).
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    cell_fill: Vec<u32>,
    /// `[x, y, d]` of the particles in `cell_items`' order: the pair search
    /// reads a cell's particles from one contiguous run, not from all over the
    /// storage.
    cell_xyd: Vec<[f64; 3]>,
    /// The second thread's pairs of a two-thread rebuild.
    tail: Vec<[u32; 2]>,
}

impl VerletList {
    /// Detector with the given skin (length). Default skin: [`VerletList::DEFAULT_SKIN`].
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            ref_x: Vec::new(),
            ref_y: Vec::new(),
            ref_c: [0.0; 2],
            valid: false,
            detections: 0,
            cell_of: Vec::new(),
            cell_start: Vec::new(),
            cell_items: Vec::new(),
            cell_fill: Vec::new(),
            cell_xyd: Vec::new(),
            tail: Vec::new(),
        }
    }

    /// Skin used when a scene does not set one (tuned by `bench`).
    pub const DEFAULT_SKIN: f64 = 0.3;

    /// Whether some body moved far enough to require a rebuild.
    fn needs_rebuild(&self, sys: &System) -> bool {
        let p = &sys.particles;
        if !self.valid || self.ref_x.len() != p.len() {
            return true;
        }
        let mut max2: f64 = 0.0;
        for i in 0..p.len() {
            let dx = p.x[i] - self.ref_x[i];
            let dy = p.y[i] - self.ref_y[i];
            max2 = max2.max(dx * dx + dy * dy);
        }
        self.moved_too_far(sys, max2)
    }

    /// The rebuild rule from the largest squared displacement.
    fn moved_too_far(&self, sys: &System, max2: f64) -> bool {
        let maxd = max2.sqrt();
        if 2.0 * maxd > self.skin {
            return true;
        }
        if let Some(c) = &sys.cruiser {
            let dc =
                ((c.pos[0] - self.ref_c[0]).powi(2) + (c.pos[1] - self.ref_c[1]).powi(2)).sqrt();
            if dc + maxd > self.skin {
                return true;
            }
        }
        false
    }

    /// Rebuild the candidates; with a `team`, the pair search on two threads
    /// (the same list, in the same order).
    fn rebuild(&mut self, sys: &System, cand: &mut Candidates, team: Option<&Team>) {
        cand.clear();
        let p = &sys.particles;
        let n = p.len();
        let skin = self.skin;
        let half = sys.sim_box.half();
        let dmax = p.max_diameter();
        // Cells at least one interaction range wide, so neighbours are in adjacent cells.
        let range = dmax + skin;
        let side = sys.sim_box.side;
        let nc = ((side / range).floor() as usize).clamp(1, 1 << 15);
        let cell_w = side / nc as f64;
        let ncells = nc * nc;

        self.cell_of.resize(n, 0);
        self.cell_start.clear();
        self.cell_start.resize(ncells + 1, 0);
        self.cell_items.resize(n, 0);
        let cell_coord = |v: f64| (((v + half) / cell_w).floor().max(0.0) as usize).min(nc - 1);
        for i in 0..n {
            let c = cell_coord(p.y[i]) * nc + cell_coord(p.x[i]);
            self.cell_of[i] = c as u32;
            self.cell_start[c + 1] += 1;
        }
        for c in 0..ncells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        // Counting sort of particle indices by cell (stable: ascending index per cell).
        self.cell_fill.clear();
        self.cell_fill.extend_from_slice(&self.cell_start[..ncells]);
        for i in 0..n {
            let c = self.cell_of[i] as usize;
            self.cell_items[self.cell_fill[c] as usize] = i as u32;
            self.cell_fill[c] += 1;
        }

        let (x, y, d) = (&p.x[..], &p.y[..], &p.d[..]);
        self.cell_xyd.clear();
        self.cell_xyd.extend(self.cell_items.iter().map(|&i| {
            let i = i as usize;
            [x[i], y[i], d[i]]
        }));
        let cells = Cells {
            nc,
            start: &self.cell_start,
            items: &self.cell_items,
            xyd: &self.cell_xyd,
        };
        let search = |rows: std::ops::Range<usize>, out: &mut Vec<[u32; 2]>| {
            cells.pairs_in_rows(rows, skin, out)
        };
        match team {
            Some(team) if nc >= 2 => {
                // The rows split where half the particles lie below, and the
                // upper rows' pairs appended after the lower rows': the
                // one-thread list, in its order.
                let cut = (1..nc)
                    .find(|&cy| cells.start[cy * nc] as usize >= n / 2)
                    .unwrap_or(nc - 1);
                let mut tail = std::mem::take(&mut self.tail);
                tail.clear();
                team.join(
                    || search(0..cut, &mut cand.pairs),
                    || search(cut..nc, &mut tail),
                );
                cand.pairs.extend_from_slice(&tail);
                self.tail = tail;
            }
            _ => search(0..nc, &mut cand.pairs),
        }

        for i in 0..n {
            let reach = 0.5 * d[i] + skin;
            for w in Wall::ALL {
                if sys.sim_box.distance(w, x[i], y[i]) < reach {
                    cand.walls.push((i as u32, w));
                }
            }
        }

        if let Some(c) = &sys.cruiser {
            for i in 0..n {
                let reach = c.radius + 0.5 * d[i] + skin;
                let dx = x[i] - c.pos[0];
                let dy = y[i] - c.pos[1];
                if dx * dx + dy * dy < reach * reach {
                    cand.cruiser.push(i as u32);
                }
            }
            self.ref_c = c.pos;
        }

        self.ref_x.clear();
        self.ref_x.extend_from_slice(x);
        self.ref_y.clear();
        self.ref_y.extend_from_slice(y);
        self.valid = true;
        self.detections += 1;
    }

    /// Cell index of every particle at the last rebuild (for locality sorting).
    pub fn cells(&self) -> &[u32] {
        &self.cell_of
    }
}

/// The cell list of a rebuild: particle indices by cell, row-major cells.
struct Cells<'a> {
    nc: usize,
    start: &'a [u32],
    items: &'a [u32],
    /// `[x, y, d]` of `items[k]` at `k`.
    xyd: &'a [[f64; 3]],
}

impl Cells<'_> {
    /// The candidate pairs of the cells in rows `rows`, in the order of the
    /// one-thread search, appended to `out`.
    fn pairs_in_rows(&self, rows: std::ops::Range<usize>, skin: f64, out: &mut Vec<[u32; 2]>) {
        let (nc, start, items, xyd) = (self.nc, self.start, self.items, self.xyd);
        // Half shell: the same cell plus E, NE, N, NW, so each pair is seen once.
        const SHELL: [(isize, isize); 4] = [(1, 0), (1, 1), (0, 1), (-1, 1)];
        for cy in rows {
            for cx in 0..nc {
                let c = cy * nc + cx;
                let (s, e) = (start[c] as usize, start[c + 1] as usize);
                for k in s..e {
                    let (i, a) = (items[k], xyd[k]);
                    for q in k + 1..e {
                        push_if_near(out, i, a, items[q], xyd[q], skin);
                    }
                    for (ox, oy) in SHELL {
                        let (nx, ny) = (cx as isize + ox, cy as isize + oy);
                        if nx < 0 || ny < 0 || nx >= nc as isize || ny >= nc as isize {
                            continue;
                        }
                        let nb = ny as usize * nc + nx as usize;
                        for q in start[nb] as usize..start[nb + 1] as usize {
                            push_if_near(out, i, a, items[q], xyd[q], skin);
                        }
                    }
                }
            }
        }
    }
}

/// The pair `i`, `j` (with `[x, y, d]` `a`, `b`) if within `d_ij + skin`.
#[inline(always)]
fn push_if_near(out: &mut Vec<[u32; 2]>, i: u32, a: [f64; 3], j: u32, b: [f64; 3], skin: f64) {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let reach = 0.5 * (a[2] + b[2]) + skin;
    if dx * dx + dy * dy < reach * reach {
        out.push(if i < j { [i, j] } else { [j, i] });
    }
}

impl Detector for VerletList {
    fn update(&mut self, sys: &System, cand: &mut Candidates) -> bool {
        if self.needs_rebuild(sys) {
            self.rebuild(sys, cand, None);
            true
        } else {
            false
        }
    }
    fn invalidate(&mut self) {
        self.valid = false;
    }
    fn reference(&self, n: usize) -> Option<(&[f64], &[f64])> {
        (self.valid && self.ref_x.len() == n).then_some((&self.ref_x[..], &self.ref_y[..]))
    }
    fn needs_update(&self, sys: &System, moved: Moved) -> bool {
        // `moved.m1` is the `max2` of `needs_rebuild` (the largest squared
        // displacement; both ignore NaN).
        !self.valid || self.ref_x.len() != sys.particles.len() || self.moved_too_far(sys, moved.m1)
    }
    fn update_moved_on(
        &mut self,
        sys: &System,
        cand: &mut Candidates,
        moved: Moved,
        team: Option<&Team>,
    ) -> bool {
        if self.needs_update(sys, moved) {
            self.rebuild(sys, cand, team);
            true
        } else {
            false
        }
    }
    fn name(&self) -> String {
        "native".into()
    }
    fn list_in_space(&self) -> bool {
        // The rebuild lists the pairs cell by cell.
        true
    }
    fn cruiser_reference(&self) -> Option<[f64; 2]> {
        self.valid.then_some(self.ref_c)
    }
    fn detections(&self) -> u64 {
        self.detections
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_two_thread_rebuild_lists_the_same_candidates_in_the_same_order() {
        let mut sys = crate::model::lattice::jittered_lattice(3000, 7);
        // Shuffled storage (the protocol's order is random in space) and a cruiser.
        let n = sys.particles.len();
        let order: Vec<usize> = (0..n).map(|k| (k * 2654435761) % n).collect();
        sys.particles.permute(&order);
        let side = sys.sim_box.side;
        sys.cruiser = Some(crate::model::cruiser::Cruiser::new(
            [0.0, -0.2 * side],
            0.1 * side,
            [0.0, 1.0],
            crate::model::cruiser::Notch::default(),
        ));
        let (mut one, mut two) = (VerletList::new(0.3), VerletList::new(0.3));
        let (mut a, mut b) = (Candidates::default(), Candidates::default());
        one.rebuild(&sys, &mut a, None);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| Team::with_helper(|team| two.rebuild(&sys, &mut b, Some(team))));
        assert!(a.pairs.len() > 5000 && !a.walls.is_empty() && !a.cruiser.is_empty());
        // The second thread found a good part of the pairs, appended in order.
        assert!(
            two.tail.len() > a.pairs.len() / 4,
            "{} of {}",
            two.tail.len(),
            a.pairs.len()
        );
        assert!(a == b, "the two-thread list differs");
        assert_eq!((one.ref_x, one.ref_c), (two.ref_x, two.ref_c));
    }
}
