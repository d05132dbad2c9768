//! The coarse-grained contact stress field on a grid (Goldhirsch's method).
//!
//! `sigma(x) = sum_c W_c int_0^1 psi(x - x_o - s b_c) ds`, compressive positive:
//! each contact's virial `W_c = b_c (x) f_c` ([`super::virial`]) is spread along
//! its branch vector, from the partner's centre (pairs) or the contact point
//! (walls, cruiser) to the particle's centre, with Lucy's kernel `psi`
//! ([`super::kernel`]). The line integral is a composite 6-point Gauss-Legendre
//! sum (pieces of at most `c/4`) whose weights add up to 1, so the field
//! integrates to the total virial to the accuracy of the grid's sum of each
//! kernel (`1.1e-5` at the default spacing `c/10`, [`super::kernel`]), and in
//! static equilibrium `div sigma` balances the coarse-grained weight (the
//! hydrostatic test in `tests/stress_field.rs`).
//!
//! The field is computed in a [`Frame`]: positions and forces are turned into the
//! frame first, so a cruiser-frame field holds cruiser-frame components.
//! Nodes are the grid points; a node is *inside* when its world point lies in the
//! box (the kernel spills `c` past the walls: the integral needs those nodes, an
//! average over snapshots counts only the inside ones).

use super::contacts::Contact;
use super::frame::Frame;
use super::kernel::{Lucy, BRANCH_QUADRATURE};
use super::tensor::Tensor2;
use crate::model::walls::SimBox;

/// A regular grid of nodes `(x0 + ix h, y0 + iy h)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// First node's first coordinate.
    pub x0: f64,
    /// First node's second coordinate.
    pub y0: f64,
    /// Node spacing.
    pub h: f64,
    /// Nodes along the first axis.
    pub nx: usize,
    /// Nodes along the second axis.
    pub ny: usize,
}

impl Grid {
    /// Nodes from `lo` to at least `hi`, spacing `h`.
    pub fn covering(lo: [f64; 2], hi: [f64; 2], h: f64) -> Self {
        let n = |a: f64, b: f64| ((b - a) / h).ceil().max(0.0) as usize + 1;
        Self {
            x0: lo[0],
            y0: lo[1],
            h,
            nx: n(lo[0], hi[0]),
            ny: n(lo[1], hi[1]),
        }
    }

    /// Nodes `k h` for `|k h| <= half`, on both axes: a square centred on 0 with a
    /// node at the centre.
    pub fn centred(half: f64, h: f64) -> Self {
        let m = (half / h).floor() as usize;
        Self {
            x0: -(m as f64) * h,
            y0: -(m as f64) * h,
            h,
            nx: 2 * m + 1,
            ny: 2 * m + 1,
        }
    }

    /// The whole box of `b` plus `margin` on every side.
    pub fn box_with_margin(b: &SimBox, margin: f64, h: f64) -> Self {
        let r = b.half() + margin;
        Self::covering([-r, -r], [r, r], h)
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Whether the grid has no node.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Coordinates of node `(ix, iy)`.
    #[inline]
    pub fn node(&self, ix: usize, iy: usize) -> [f64; 2] {
        [self.x0 + ix as f64 * self.h, self.y0 + iy as f64 * self.h]
    }

    /// Node index range `[a, b]` along one axis whose coordinates lie in
    /// `[lo, hi]` (`None` if empty).
    fn range(start: f64, h: f64, n: usize, lo: f64, hi: f64) -> Option<(usize, usize)> {
        let a = ((lo - start) / h).ceil().max(0.0);
        let b = ((hi - start) / h).floor();
        if b < 0.0 || a > b || a as usize >= n {
            return None;
        }
        Some((a as usize, (b as usize).min(n - 1)))
    }
}

/// A coarse-grained stress field.
#[derive(Debug, Clone, PartialEq)]
pub struct StressField {
    /// Where the nodes are (frame coordinates).
    pub grid: Grid,
    /// The frame the field is in.
    pub frame: Frame,
    /// The kernel used.
    pub kernel: Lucy,
    /// `sigma` at each node (row-major: `iy * nx + ix`), frame components.
    pub sigma: Vec<Tensor2>,
    /// Whether the node's world point lies in the box.
    pub inside: Vec<bool>,
}

impl StressField {
    /// `sum_nodes sigma h^2`: the field's integral over the grid.
    pub fn integral(&self) -> Tensor2 {
        let mut s = Tensor2::ZERO;
        for t in &self.sigma {
            s.add_scaled(t, 1.0);
        }
        s.scaled(self.grid.h * self.grid.h)
    }
}

/// The coarse-grained field of `contacts` on `grid`, in `frame`.
pub fn coarse_grain(
    contacts: &[Contact],
    frame: &Frame,
    kernel: &Lucy,
    grid: Grid,
    sim_box: &SimBox,
) -> StressField {
    let mut sigma = vec![Tensor2::ZERO; grid.len()];
    let c = kernel.cutoff;
    for ct in contacts {
        let a = frame.point(ct.xo);
        let b = frame.point(ct.xi);
        let d = [b[0] - a[0], b[1] - a[1]];
        let w = Tensor2::outer(d, frame.vector(ct.f));
        // Composite rule: pieces no longer than c/4, so the line integral is
        // accurate to ~1e-6 of the kernel's peak at every node.
        let pieces = (4.0 * d[0].hypot(d[1]) / c).ceil().max(1.0) as usize;
        let xr = Grid::range(
            grid.x0,
            grid.h,
            grid.nx,
            a[0].min(b[0]) - c,
            a[0].max(b[0]) + c,
        );
        let yr = Grid::range(
            grid.y0,
            grid.h,
            grid.ny,
            a[1].min(b[1]) - c,
            a[1].max(b[1]) + c,
        );
        let (Some((x0, x1)), Some((y0, y1))) = (xr, yr) else {
            continue;
        };
        let inv = 1.0 / pieces as f64;
        for iy in y0..=y1 {
            let ny = grid.y0 + iy as f64 * grid.h;
            for ix in x0..=x1 {
                let nx = grid.x0 + ix as f64 * grid.h;
                let mut s = 0.0;
                for k in 0..pieces {
                    for q in &BRANCH_QUADRATURE {
                        let t = (k as f64 + q.0) * inv;
                        let (dx, dy) = (nx - (a[0] + t * d[0]), ny - (a[1] + t * d[1]));
                        s += q.1 * kernel.at_r2(dx * dx + dy * dy);
                    }
                }
                if s != 0.0 {
                    sigma[iy * grid.nx + ix].add_scaled(&w, s * inv);
                }
            }
        }
    }
    let half = sim_box.half();
    let mut inside = Vec::with_capacity(grid.len());
    for iy in 0..grid.ny {
        for ix in 0..grid.nx {
            let p = frame.world(grid.node(ix, iy));
            inside.push(p[0].abs() <= half && p[1].abs() <= half);
        }
    }
    StressField {
        grid,
        frame: *frame,
        kernel: *kernel,
        sigma,
        inside,
    }
}
