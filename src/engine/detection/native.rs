//! Native contact detection: a cell list builds a Verlet list with a skin, rebuilt
//! only when some body has moved far enough that a contact could have been missed.
//!
//! Rebuild rule: a pair's distance changes by at most the sum of both
//! displacements since the build, so with candidates kept out to `d_ij + skin` no
//! contact is missed while `2 max|dx_i| <= skin`; for the cruiser, while
//! `|dx_C| + max|dx_i| <= skin`.

use super::detector::{Detector, Moved};
use crate::engine::candidates::Candidates;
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

    fn rebuild(&mut self, sys: &System, cand: &mut Candidates) {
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

        let (x, y, d) = (&p.x, &p.y, &p.d);
        let start = &self.cell_start;
        let items = &self.cell_items;
        // Half shell: the same cell plus E, NE, N, NW, so each pair is seen once.
        const SHELL: [(isize, isize); 4] = [(1, 0), (1, 1), (0, 1), (-1, 1)];
        for cy in 0..nc {
            for cx in 0..nc {
                let c = cy * nc + cx;
                let a = &items[start[c] as usize..start[c + 1] as usize];
                for (k, &i) in a.iter().enumerate() {
                    let iu = i as usize;
                    for &j in &a[k + 1..] {
                        push_if_near(cand, iu, j as usize, x, y, d, skin);
                    }
                    for (ox, oy) in SHELL {
                        let (nx, ny) = (cx as isize + ox, cy as isize + oy);
                        if nx < 0 || ny < 0 || nx >= nc as isize || ny >= nc as isize {
                            continue;
                        }
                        let nb = ny as usize * nc + nx as usize;
                        for &j in &items[start[nb] as usize..start[nb + 1] as usize] {
                            push_if_near(cand, iu, j as usize, x, y, d, skin);
                        }
                    }
                }
            }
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

#[inline(always)]
fn push_if_near(
    cand: &mut Candidates,
    i: usize,
    j: usize,
    x: &[f64],
    y: &[f64],
    d: &[f64],
    skin: f64,
) {
    let dx = x[i] - x[j];
    let dy = y[i] - y[j];
    let reach = 0.5 * (d[i] + d[j]) + skin;
    if dx * dx + dy * dy < reach * reach {
        let (a, b) = if i < j { (i, j) } else { (j, i) };
        cand.pairs.push([a as u32, b as u32]);
    }
}

impl Detector for VerletList {
    fn update(&mut self, sys: &System, cand: &mut Candidates) -> bool {
        if self.needs_rebuild(sys) {
            self.rebuild(sys, cand);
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
    fn update_moved(&mut self, sys: &System, cand: &mut Candidates, moved: Moved) -> bool {
        if self.needs_update(sys, moved) {
            self.rebuild(sys, cand);
            true
        } else {
            false
        }
    }
    fn name(&self) -> String {
        "native".into()
    }
    fn cruiser_reference(&self) -> Option<[f64; 2]> {
        self.valid.then_some(self.ref_c)
    }
    fn detections(&self) -> u64 {
        self.detections
    }
}
