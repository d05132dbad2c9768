//! The area each particle's stress is divided by: its radical (Laguerre) Voronoi
//! cell in the space the particles can reach, measured on a fine raster.
//!
//! Why this area: the cells tile the accessible space (the box minus the
//! cruiser's solid, the pocket included), so the area-weighted mean of the
//! per-particle stresses is the contact stress of the whole packing, as for the
//! coarse-grained field; the radical (power) distance `|x - x_i|^2 - a_i^2` puts
//! the boundary between two touching discs on their radical line, inside the
//! overlap, which a plain Voronoi cell of a bidisperse packing does not. The
//! disc-area-over-packing-fraction alternative needs a packing fraction that is
//! itself ill-defined next to walls and the cruiser, where the stress matters.
//!
//! Two choices, both stated in the output:
//! - **cap**: a point belongs to a cell only if it lies within `a_i + cap` of the
//!   centre (default `cap = d_s / 2`), so particles at a free surface do not own
//!   the empty box above it. In a packing at `phi ~ 0.83` every void point is
//!   within ~0.3 d_s of a disc, so the cap removes only space outside the packing.
//! - **raster**: square pixels of side ~[`CellSpec::pixel`] (default 0.025 d_s) tile
//!   the box; each pixel goes to the candidate of least power (ties to the lower
//!   storage index), none if it is solid cruiser. A cell's area is then exact to
//!   the pixels its boundary cuts: below perimeter x pixel / area (2.5 % on a
//!   small disc's cell whose edges run along pixel rows), 0.45 % rms and 1.5 % at
//!   worst in a disordered packing (`tests/stress_cells.rs` measures both); the
//!   tiling is exact: every accessible pixel within the caps is owned once.
//!
//! The cruiser's solid is left out except where a disc lies: the soft body law
//! lets particles sink into the nominal disc (by up to 2.3 d_s in a relaxed
//! paper-size state, [`super::contacts`]), and a disc occupies its own area
//! wherever it is. So a pixel of the solid can belong only to a particle whose
//! disc covers it, and a disc wholly inside the body (or just shifted into it)
//! still has a cell. A particle whose cell is empty anyway (every pixel of its
//! disc won by neighbours) gets its disc's area in the per-particle stress
//! (flagged in the output).

use crate::model::cruiser::Cruiser;
use crate::model::system::System;

/// Raster and cap of the cells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellSpec {
    /// Requested pixel side (length); the raster uses the nearest side that tiles
    /// the box exactly, coarsened if the box would need more than [`MAX_PIXELS`].
    pub pixel: f64,
    /// A cell reaches at most this far beyond its disc's surface (length).
    pub cap: f64,
}

impl Default for CellSpec {
    fn default() -> Self {
        Self {
            pixel: 0.025,
            cap: 0.5,
        }
    }
}

/// Largest raster (pixels): 9 bytes each with the scratch arrays (the paper's box
/// at the default pixel takes 9.1e6).
pub const MAX_PIXELS: usize = 1 << 25;

/// The cells of a state.
#[derive(Debug, Clone, PartialEq)]
pub struct Cells {
    /// Cell area per particle (storage order); 0 for an empty cell.
    pub area: Vec<f64>,
    /// Pixel side used.
    pub pixel: f64,
    /// Accessible area of the box: the box minus the cruiser's solid, plus the
    /// parts of the solid covered by a disc, on the raster.
    pub accessible: f64,
    /// Area owned by some cell (accessible and within a cap).
    pub owned: f64,
}

/// Whether `p` is in the cruiser's nominal solid: inside its disc and not in the
/// notch channel (MODEL.md's partition: the channel is open space).
#[inline]
pub fn in_solid(c: &Cruiser, p: [f64; 2]) -> bool {
    let (dx, dy) = (p[0] - c.pos[0], p[1] - c.pos[1]);
    dx * dx + dy * dy <= c.radius * c.radius && !c.in_channel(p)
}

/// The capped radical cells of every particle of `sys`.
pub fn radical_cells(sys: &System, spec: &CellSpec) -> Cells {
    let l = sys.sim_box.side;
    let half = 0.5 * l;
    let mut nx = (l / spec.pixel).round().max(1.0) as usize;
    while nx * nx > MAX_PIXELS {
        nx = nx * 3 / 4;
    }
    let h = l / nx as f64;
    let centre = |k: usize| -half + (k as f64 + 0.5) * h;
    let span = |lo: f64, hi: f64| {
        let a = ((lo + half) / h - 0.5).ceil().max(0.0) as usize;
        let b = ((hi + half) / h - 0.5).floor();
        if b < 0.0 {
            return (1, 0);
        }
        (a, (b as usize).min(nx - 1))
    };
    let mut solid = vec![false; nx * nx];
    let mut solid_count = 0usize;
    if let Some(c) = &sys.cruiser {
        let (x0, x1) = span(c.pos[0] - c.radius, c.pos[0] + c.radius);
        let (y0, y1) = span(c.pos[1] - c.radius, c.pos[1] + c.radius);
        for iy in y0..=y1.min(nx - 1) {
            for ix in x0..=x1.min(nx - 1) {
                if in_solid(c, [centre(ix), centre(iy)]) {
                    solid[iy * nx + ix] = true;
                    solid_count += 1;
                }
            }
        }
    }
    let p = &sys.particles;
    // f32 powers: ties resolve to ~1e-7 d_s^2, far below a pixel.
    let mut best = vec![f32::INFINITY; nx * nx];
    let mut owner = vec![u32::MAX; nx * nx];
    for i in 0..p.len() {
        let a = 0.5 * p.d[i];
        let reach = a + spec.cap;
        let (xi, yi) = (p.x[i], p.y[i]);
        let (x0, x1) = span(xi - reach, xi + reach);
        let (y0, y1) = span(yi - reach, yi + reach);
        for iy in y0..=y1 {
            let dy = centre(iy) - yi;
            for ix in x0..=x1 {
                let dx = centre(ix) - xi;
                let d2 = dx * dx + dy * dy;
                if d2 > reach * reach {
                    continue;
                }
                let k = iy * nx + ix;
                let pw = (d2 - a * a) as f32;
                if pw < best[k] && (!solid[k] || d2 <= a * a) {
                    best[k] = pw;
                    owner[k] = i as u32;
                }
            }
        }
    }
    let px = h * h;
    let mut count = vec![0u64; p.len()];
    let mut owned = 0u64;
    let mut solid_owned = 0usize;
    for (k, &o) in owner.iter().enumerate() {
        if o != u32::MAX {
            count[o as usize] += 1;
            owned += 1;
            solid_owned += usize::from(solid[k]);
        }
    }
    Cells {
        area: count.iter().map(|&c| c as f64 * px).collect(),
        pixel: h,
        accessible: (nx * nx - solid_count + solid_owned) as f64 * px,
        owned: owned as f64 * px,
    }
}
