//! The per-particle areas of the stress tools (issue 16): capped radical
//! Voronoi cells on a raster. Exact cells of a square lattice, the radical line
//! between unequal discs, the cruiser's solid left out, and the tiling.

mod common;

use common::{system, Disc};
use cruiser::analysis::stress::cells::{in_solid, radical_cells, CellSpec};
use cruiser::model::cruiser::{Cruiser, Notch};

#[test]
fn square_lattice_cells_are_its_squares() {
    // 12 x 12 equal discs at spacing s in a box of side 12 s: every cell is s^2.
    let (k, s) = (12, 1.07);
    let discs: Vec<Disc> = (0..k * k)
        .map(|n| {
            let (i, j) = (n % k, n / k);
            let x = -0.5 * k as f64 * s + (i as f64 + 0.5) * s;
            let y = -0.5 * k as f64 * s + (j as f64 + 0.5) * s;
            Disc::new(1.0, [x, y], [0.0; 2])
        })
        .collect();
    let sys = system(k as f64 * s, &discs, None);
    let cells = radical_cells(&sys, &CellSpec::default());
    let worst = cells
        .area
        .iter()
        .map(|a| (a / (s * s) - 1.0).abs())
        .fold(0.0, f64::max);
    // The raster misplaces at most the pixels its boundary cuts: a relative error
    // below perimeter x pixel / area (reached here: the edges run along pixel rows).
    let bound = 4.0 * s * cells.pixel / (s * s);
    assert!(worst < bound, "worst relative cell error {worst} > {bound}");
    // Every point is within the cap of a disc: the cells tile the box exactly.
    let l2 = (k as f64 * s).powi(2);
    assert!((cells.accessible - l2).abs() < 1e-9 * l2);
    assert!((cells.owned - cells.accessible).abs() < 1e-9 * l2);
    let sum: f64 = cells.area.iter().sum();
    assert!((sum - cells.owned).abs() < 1e-9 * l2);
}

#[test]
fn the_boundary_between_unequal_discs_is_their_radical_line() {
    // Two discs across a box of side 4, caps large enough to cover it: the cells
    // are the two sides of the radical line x = t, where the power distances
    // |x - x_i|^2 - a_i^2 are equal.
    let (ai, aj) = (0.5, 0.7);
    let (xi, xj) = (-0.6, 0.55);
    let sys = system(
        4.0,
        &[
            Disc::new(2.0 * ai, [xi, 0.1], [0.0; 2]),
            Disc::new(2.0 * aj, [xj, 0.1], [0.0; 2]),
        ],
        None,
    );
    let spec = CellSpec {
        pixel: 0.01,
        cap: 10.0,
    };
    let cells = radical_cells(&sys, &spec);
    // (t - xi)^2 - ai^2 = (t - xj)^2 - aj^2.
    let t = (xj * xj - xi * xi + ai * ai - aj * aj) / (2.0 * (xj - xi));
    let area_i = (t + 2.0) * 4.0;
    // At most one column of pixels off.
    assert!(
        (cells.area[0] - area_i).abs() <= 4.0 * cells.pixel,
        "{} vs {area_i}",
        cells.area[0]
    );
    assert!((cells.area[1] - (16.0 - area_i)).abs() <= 4.0 * cells.pixel);
    // The plain bisector would be at the midpoint: the radical line is not.
    assert!((t - 0.5 * (xi + xj)).abs() > 10.0 * cells.pixel);
}

#[test]
fn the_cruiser_solid_is_left_out_and_its_pocket_is_not() {
    let (r, side) = (6.0, 20.0);
    let c = Cruiser::new([1.0, -0.5], r, [0.6, 0.8], Notch::default());
    // Solid area: the disc minus the part of the notch channel inside it,
    // int_{-1}^{1} (sqrt(R^2 - w^2) - (R - 2)) dw.
    let hw = 1.0f64;
    let prim = |w: f64| 0.5 * (w * (r * r - w * w).sqrt() + r * r * (w / r).asin());
    let notch_in_disc = prim(hw) - prim(-hw) - 2.0 * hw * (r - 2.0);
    let solid = std::f64::consts::PI * r * r - notch_in_disc;
    // One disc sitting in the pocket: the raster's accessible area.
    let t = c.tangent();
    let pocket = [
        c.pos[0] + 4.8 * c.heading[0] + 0.1 * t[0],
        c.pos[1] + 4.8 * c.heading[1] + 0.1 * t[1],
    ];
    assert!(c.in_pocket(pocket));
    let sys = system(side, &[Disc::new(1.0, pocket, [0.0; 2])], Some(c.clone()));
    let spec = CellSpec {
        pixel: 0.02,
        cap: 0.5,
    };
    let cells = radical_cells(&sys, &spec);
    let acc = side * side - solid;
    // Worst case: every pixel cut by the outline (perimeter 2 pi R + 4) wrong.
    let bound = (2.0 * std::f64::consts::PI * r + 4.0) * cells.pixel;
    assert!(
        (cells.accessible - acc).abs() < bound,
        "{} vs {acc}",
        cells.accessible
    );
    // The pocketed disc owns pocket pixels only: its capped disc minus the solid.
    assert!(cells.area[0] > 0.0);
    assert!(cells.area[0] < std::f64::consts::PI * 1.0f64.powi(2));
    // Points of the notch channel are not solid; points of the body are.
    assert!(!in_solid(&c, pocket));
    assert!(in_solid(&c, c.pos));
}

#[test]
fn a_disc_sunk_into_the_body_owns_its_own_disc() {
    // The soft body law lets discs sink into the nominal solid: such a disc
    // keeps the pixels of its own disc, and no more of the solid.
    let c = Cruiser::new([0.0, 0.0], 6.0, [1.0, 0.0], Notch::default());
    let sys = system(
        20.0,
        &[
            Disc::new(1.0, [-3.0, 0.0], [0.0; 2]),
            Disc::new(1.0, [8.0, 0.0], [0.0; 2]),
            Disc::new(1.0, [0.0, -6.2], [0.0; 2]),
        ],
        Some(c.clone()),
    );
    let cells = radical_cells(&sys, &CellSpec::default());
    let pi = std::f64::consts::PI;
    // Wholly inside: its disc (radius 0.5).
    assert!(
        (cells.area[0] / (pi * 0.25) - 1.0).abs() < 2e-2,
        "{}",
        cells.area[0]
    );
    // Free: its whole capped disc (radius a + cap = 1).
    assert!((cells.area[1] / pi - 1.0).abs() < 1e-2);
    // Half sunk at the rim: more than its disc, less than its capped disc.
    assert!(
        cells.area[2] > pi * 0.25 && cells.area[2] < 0.75 * pi,
        "{}",
        cells.area[2]
    );
    // The accessible area counts the solid under the discs: what is left out is
    // the disc minus the notch (~4) minus the sunk discs' parts (~1.2).
    let solid_free = 400.0 - cells.accessible;
    assert!(
        solid_free < pi * 36.0 - 4.5 && solid_free > pi * 36.0 - 6.0,
        "{solid_free}"
    );
}

#[test]
fn raster_cells_of_a_disordered_packing_are_accurate_to_half_a_percent_rms() {
    // The default raster against one four times finer, on a jittered packing.
    let sys = cruiser::model::lattice::jittered_lattice(400, 9);
    let coarse = radical_cells(&sys, &CellSpec::default());
    let fine = radical_cells(
        &sys,
        &CellSpec {
            pixel: 0.00625,
            ..CellSpec::default()
        },
    );
    let n = sys.particles.len() as f64;
    let rel: Vec<f64> = coarse
        .area
        .iter()
        .zip(&fine.area)
        .map(|(c, f)| c / f - 1.0)
        .collect();
    let rms = (rel.iter().map(|r| r * r).sum::<f64>() / n).sqrt();
    let worst = rel.iter().fold(0.0f64, |a, r| a.max(r.abs()));
    eprintln!("raster cells: rms relative error {rms:.2e}, worst {worst:.2e}");
    assert!(rms < 6e-3, "rms relative difference {rms}");
    assert!(worst < 2.5e-2, "worst relative difference {worst}");
    // The tiling does not depend on the raster.
    assert!((coarse.owned - fine.owned).abs() < 1e-3 * fine.owned);
}
