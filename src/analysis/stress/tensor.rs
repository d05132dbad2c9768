//! A 2D tensor (stress or virial) and its invariants.
//!
//! Components are stored in full (`xy` and `yx` separately): a virial
//! `b (x) f` of a central force is symmetric only up to rounding, and we keep
//! what was computed. Pressure and shear are taken from the symmetric part.

/// A 2x2 tensor `T_ab`, `a` the row.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tensor2 {
    /// `T_xx`.
    pub xx: f64,
    /// `T_xy`.
    pub xy: f64,
    /// `T_yx`.
    pub yx: f64,
    /// `T_yy`.
    pub yy: f64,
}

impl Tensor2 {
    /// The zero tensor.
    pub const ZERO: Tensor2 = Tensor2 {
        xx: 0.0,
        xy: 0.0,
        yx: 0.0,
        yy: 0.0,
    };

    /// The dyadic product `a (x) b`: `T_ab = a_a b_b`.
    #[inline]
    pub fn outer(a: [f64; 2], b: [f64; 2]) -> Self {
        Self {
            xx: a[0] * b[0],
            xy: a[0] * b[1],
            yx: a[1] * b[0],
            yy: a[1] * b[1],
        }
    }

    /// `self += s * t`.
    #[inline]
    pub fn add_scaled(&mut self, t: &Tensor2, s: f64) {
        self.xx += s * t.xx;
        self.xy += s * t.xy;
        self.yx += s * t.yx;
        self.yy += s * t.yy;
    }

    /// `s * self`.
    #[inline]
    pub fn scaled(&self, s: f64) -> Self {
        Self {
            xx: s * self.xx,
            xy: s * self.xy,
            yx: s * self.yx,
            yy: s * self.yy,
        }
    }

    /// Components in the orthonormal basis `(ex, ey)`: `T'_ab = e_a . T . e_b`.
    pub fn in_basis(&self, ex: [f64; 2], ey: [f64; 2]) -> Self {
        let c = |a: [f64; 2], b: [f64; 2]| {
            a[0] * (self.xx * b[0] + self.xy * b[1]) + a[1] * (self.yx * b[0] + self.yy * b[1])
        };
        Self {
            xx: c(ex, ex),
            xy: c(ex, ey),
            yx: c(ey, ex),
            yy: c(ey, ey),
        }
    }

    /// Pressure `p = (T_xx + T_yy) / 2` (compressive positive with our sign).
    #[inline]
    pub fn pressure(&self) -> f64 {
        0.5 * (self.xx + self.yy)
    }

    /// Largest shear stress of the symmetric part, `sqrt(((T_xx - T_yy)/2)^2 + T_s^2)`
    /// with `T_s = (T_xy + T_yx)/2`: the radius of Mohr's circle, frame-invariant.
    #[inline]
    pub fn shear(&self) -> f64 {
        let d = 0.5 * (self.xx - self.yy);
        let s = 0.5 * (self.xy + self.yx);
        d.hypot(s)
    }

    /// Largest absolute component.
    pub fn max_abs(&self) -> f64 {
        self.xx
            .abs()
            .max(self.xy.abs())
            .max(self.yx.abs())
            .max(self.yy.abs())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invariants_do_not_depend_on_the_basis() {
        let t = Tensor2 {
            xx: 3.0,
            xy: 0.7,
            yx: 0.7,
            yy: -1.0,
        };
        for ang in [0.3f64, 1.1, 2.5, -0.8] {
            let ex = [ang.cos(), ang.sin()];
            let ey = [-ang.sin(), ang.cos()];
            let r = t.in_basis(ex, ey);
            assert!((r.pressure() - t.pressure()).abs() < 1e-14);
            assert!((r.shear() - t.shear()).abs() < 1e-14);
        }
        // Mohr's circle by hand: centre 1, radius sqrt(2^2 + 0.7^2).
        assert!((t.shear() - (4.0f64 + 0.49).sqrt()).abs() < 1e-15);
        assert_eq!(t.pressure(), 1.0);
    }

    #[test]
    fn rotating_a_dyad_rotates_its_vectors() {
        let (a, b) = ([1.0, 2.0], [-0.5, 0.25]);
        let ang = 0.9f64;
        let ex = [ang.cos(), ang.sin()];
        let ey = [-ang.sin(), ang.cos()];
        let rot = |v: [f64; 2]| [v[0] * ex[0] + v[1] * ex[1], v[0] * ey[0] + v[1] * ey[1]];
        let direct = Tensor2::outer(rot(a), rot(b));
        let turned = Tensor2::outer(a, b).in_basis(ex, ey);
        for (p, q) in [
            (direct.xx, turned.xx),
            (direct.xy, turned.xy),
            (direct.yx, turned.yx),
            (direct.yy, turned.yy),
        ] {
            assert!((p - q).abs() < 1e-15, "{direct:?} {turned:?}");
        }
    }
}
