//! The coarse-graining function: Lucy's kernel in 2D, and the quadrature that
//! spreads a contact along its branch vector.
//!
//! `psi(r) = 5 / (pi c^2) (1 + 3 r/c) (1 - r/c)^3` for `r < c`, 0 beyond: compact
//! (a contact reaches the nodes within `c` of its branch only), twice
//! continuously differentiable, normalised to 1 over the plane. Its standard
//! deviation per axis is `c sqrt(5/56) ~= 0.299 c` (the `w` of an equivalent
//! Gaussian); the default cutoff `c = 3 d_s` gives `w ~= 0.90 d_s`, about one
//! small diameter: fine enough for the 2 d_s notch, wide enough to average over a
//! few discs.
//!
//! On a grid of spacing `h` the sum `h^2 sum_nodes psi` is 1 to within `1.1e-5` at
//! `h = c/10` (the default) wherever the kernel's centre lies, `3e-5` at `c/8`
//! (tested below): the error of a field's integral per contact.

/// Lucy's kernel with cutoff `c`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lucy {
    /// Cutoff `c` (length): the kernel is 0 at and beyond it.
    pub cutoff: f64,
    norm: f64,
}

/// Gauss-Legendre nodes and weights on `[0, 1]` (6 points, exact to degree 11).
pub const BRANCH_QUADRATURE: [(f64, f64); 6] = [
    (0.033_765_242_898_423_975, 0.085_662_246_189_585_25),
    (0.169_395_306_766_867_7, 0.180_380_786_524_069_3),
    (0.380_690_406_958_401_5, 0.233_956_967_286_345_52),
    (0.619_309_593_041_598_5, 0.233_956_967_286_345_52),
    (0.830_604_693_233_132_4, 0.180_380_786_524_069_3),
    (0.966_234_757_101_576, 0.085_662_246_189_585_25),
];

impl Lucy {
    /// The kernel with cutoff `c > 0`.
    pub fn new(cutoff: f64) -> Self {
        Self {
            cutoff,
            norm: 5.0 / (std::f64::consts::PI * cutoff * cutoff),
        }
    }

    /// `psi` at squared distance `r2`.
    #[inline]
    pub fn at_r2(&self, r2: f64) -> f64 {
        let c = self.cutoff;
        if r2 >= c * c {
            return 0.0;
        }
        let x = r2.sqrt() / c;
        let m = 1.0 - x;
        self.norm * (1.0 + 3.0 * x) * m * m * m
    }

    /// Standard deviation per axis, `c sqrt(5/56)`.
    pub fn std_per_axis(&self) -> f64 {
        self.cutoff * (5.0f64 / 56.0).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `int_0^c f(r) 2 pi r dr` by composite Simpson.
    fn radial(f: impl Fn(f64) -> f64, c: f64) -> f64 {
        let n = 20_000;
        let h = c / n as f64;
        let g = |r: f64| f(r) * 2.0 * std::f64::consts::PI * r;
        let mut s = g(0.0) + g(c);
        for k in 1..n {
            s += if k % 2 == 1 { 4.0 } else { 2.0 } * g(k as f64 * h);
        }
        s * h / 3.0
    }

    #[test]
    fn lucy_is_normalised_with_the_stated_width() {
        for c in [1.0, 3.0, 4.5] {
            let k = Lucy::new(c);
            let mass = radial(|r| k.at_r2(r * r), c);
            assert!((mass - 1.0).abs() < 1e-10, "{mass}");
            // <r^2> = 2 std^2 in 2D.
            let m2 = radial(|r| r * r * k.at_r2(r * r), c);
            assert!((m2 - 2.0 * k.std_per_axis().powi(2)).abs() < 1e-10 * c * c);
            assert_eq!(k.at_r2(c * c), 0.0);
            assert!(k.at_r2(0.999 * 0.999 * c * c) > 0.0);
        }
    }

    /// `h^2 sum psi(node - p)` over a grid for kernel centres `p` in one cell.
    fn worst_grid_sum_error(c: f64, h: f64) -> f64 {
        let k = Lucy::new(c);
        let n = (c / h).ceil() as i64 + 1;
        let mut worst = 0.0f64;
        for (fx, fy) in [
            (0.0, 0.0),
            (0.5, 0.5),
            (0.13, 0.71),
            (0.9, 0.2),
            (0.37, 0.0),
        ] {
            let (px, py) = (fx * h, fy * h);
            let mut s = 0.0;
            for i in -n..=n {
                for j in -n..=n {
                    let (dx, dy) = (i as f64 * h - px, j as f64 * h - py);
                    s += k.at_r2(dx * dx + dy * dy);
                }
            }
            worst = worst.max((s * h * h - 1.0).abs());
        }
        worst
    }

    #[test]
    fn grid_sums_of_the_kernel_are_one_to_the_stated_accuracy() {
        assert!(worst_grid_sum_error(3.0, 0.3) < 1.1e-5);
        assert!(worst_grid_sum_error(1.0, 0.1) < 1.1e-5);
        assert!(worst_grid_sum_error(3.0, 0.375) < 3e-5);
        // Coarser grids are worse: the bound is not vacuous.
        assert!(worst_grid_sum_error(3.0, 0.75) > 1e-4);
    }

    #[test]
    fn branch_quadrature_is_gauss_legendre() {
        let w: f64 = BRANCH_QUADRATURE.iter().map(|q| q.1).sum();
        assert!((w - 1.0).abs() < 1e-15);
        // Exact for s^11 (degree 2n - 1), not for s^12.
        let m = |p: i32| {
            BRANCH_QUADRATURE
                .iter()
                .map(|q| q.1 * q.0.powi(p))
                .sum::<f64>()
        };
        assert!((m(11) - 1.0 / 12.0).abs() < 1e-15);
        assert!((m(12) - 1.0 / 13.0).abs() > 1e-9);
    }
}
