//! The notched cruiser: a translating disc of radius `R` with a rectangular notch
//! (the paper's `Delta x Delta` square by default) cut into its edge on the heading.
//!
//! Cruiser frame of a point `p`: `u = (p - C).e` along the heading, `w = (p - C).t`
//! with `t` the heading turned by +90 degrees (MODEL.md).

use serde::{Deserialize, Serialize};

/// Notch size in the cruiser frame: `width` across the heading, `depth` along it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Notch {
    /// Extent across the heading (`|w| <= width/2`). Paper: `Delta = 2 d_s`.
    pub width: f64,
    /// Extent along the heading (`R - depth <= u <= R`). Paper: `Delta = 2 d_s`.
    pub depth: f64,
}

impl Default for Notch {
    fn default() -> Self {
        Self {
            width: 2.0,
            depth: 2.0,
        }
    }
}

/// A notch wall segment in world coordinates, with the normal used when a centre
/// lies exactly on it (pointing into the channel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// First end point.
    pub a: [f64; 2],
    /// Second end point.
    pub b: [f64; 2],
    /// **(choice)** Direction of the push when the centre is exactly on the segment.
    pub normal: [f64; 2],
}

impl Segment {
    /// Vector from the closest point of the segment to `p`.
    #[inline]
    pub fn offset_to(&self, p: [f64; 2]) -> [f64; 2] {
        let ab = [self.b[0] - self.a[0], self.b[1] - self.a[1]];
        let ap = [p[0] - self.a[0], p[1] - self.a[1]];
        let l2 = ab[0] * ab[0] + ab[1] * ab[1];
        let s = ((ap[0] * ab[0] + ap[1] * ab[1]) / l2).clamp(0.0, 1.0);
        [ap[0] - s * ab[0], ap[1] - s * ab[1]]
    }
}

/// The cruiser: geometry plus its translational state.
#[derive(Debug, Clone, PartialEq)]
pub struct Cruiser {
    /// Centre position `C`.
    pub pos: [f64; 2],
    /// Velocity `v_C`.
    pub vel: [f64; 2],
    /// Total force on the cruiser from the last force evaluation.
    pub force: [f64; 2],
    /// Radius `R`.
    pub radius: f64,
    /// Mass `m_C` (MODEL.md: `(2R)^2`, the full disc, notch ignored).
    pub mass: f64,
    /// Unit heading `e` (the notch faces it). Never turns in the paper's model.
    pub heading: [f64; 2],
    /// Notch size.
    pub notch: Notch,
    /// Held fixed (overlap removal): forces are summed but it does not move.
    pub fixed: bool,
}

impl Cruiser {
    /// A cruiser at rest at `pos`, heading `e` (normalised here), mass `(2R)^2`.
    pub fn new(pos: [f64; 2], radius: f64, heading: [f64; 2], notch: Notch) -> Self {
        let n = (heading[0] * heading[0] + heading[1] * heading[1]).sqrt();
        Self {
            pos,
            vel: [0.0; 2],
            force: [0.0; 2],
            radius,
            mass: (2.0 * radius) * (2.0 * radius),
            heading: [heading[0] / n, heading[1] / n],
            notch,
            fixed: false,
        }
    }

    /// Tangent `t`: the heading turned by +90 degrees.
    #[inline]
    pub fn tangent(&self) -> [f64; 2] {
        [-self.heading[1], self.heading[0]]
    }

    /// Cruiser-frame coordinates `(u, w)` of a world point.
    #[inline]
    pub fn frame(&self, p: [f64; 2]) -> (f64, f64) {
        let dx = p[0] - self.pos[0];
        let dy = p[1] - self.pos[1];
        let e = self.heading;
        (dx * e[0] + dy * e[1], -dx * e[1] + dy * e[0])
    }

    /// Pocket (the notch rectangle, closed): `R - depth <= u <= R`, `|w| <= width/2`.
    #[inline]
    pub fn in_pocket(&self, p: [f64; 2]) -> bool {
        let (u, w) = self.frame(p);
        u >= self.radius - self.notch.depth && u <= self.radius && w.abs() <= 0.5 * self.notch.width
    }

    /// **(choice)** Notch channel: `|w| < width/2` and `u > R - depth`. A centre in
    /// the channel feels the notch walls only; any other centre the body only.
    #[inline]
    pub fn in_channel(&self, p: [f64; 2]) -> bool {
        let (u, w) = self.frame(p);
        w.abs() < 0.5 * self.notch.width && u > self.radius - self.notch.depth
    }

    /// Inside the body material: within the circle and outside the notch channel
    /// (the `continuous` notch rule measures the body spring radially there).
    #[inline]
    pub fn in_body_material(&self, p: [f64; 2]) -> bool {
        let (u, w) = self.frame(p);
        u * u + w * w < self.radius * self.radius && !self.in_channel(p)
    }

    /// The vector from the nearest point of the rim to `p`, in world coordinates,
    /// and the outward radial direction there. The rim is the circle without the
    /// notch's opening: the arc between the two notch corners
    /// `(sqrt(R^2 - width^2/4), +-width/2)` the long way round. A point whose
    /// direction from the centre lies in the opening is nearest to a corner (the one
    /// on its side); any other point to its radial projection. At the centre the
    /// radial direction is `-e` **(choice)**, as the body law's.
    pub fn rim_offset(&self, p: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let (u, w) = self.frame(p);
        let (e, t) = (self.heading, self.tangent());
        let world = |a: f64, b: f64| [a * e[0] + b * t[0], a * e[1] + b * t[1]];
        let hw = 0.5 * self.notch.width;
        let uc = self.side_wall_end();
        let r = (u * u + w * w).sqrt();
        let radial = if r > 0.0 {
            world(u / r, w / r)
        } else {
            [-e[0], -e[1]]
        };
        // In the opening's sector: u > 0 and |w| / u < hw / uc.
        if u > 0.0 && w.abs() * uc < hw * u {
            let q = [uc, hw.copysign(w)];
            (world(u - q[0], w - q[1]), radial)
        } else {
            let s = r - self.radius;
            ([s * radial[0], s * radial[1]], radial)
        }
    }

    /// `u` where the notch side walls meet the circle: `sqrt(R^2 - width^2/4)`.
    #[inline]
    pub fn side_wall_end(&self) -> f64 {
        (self.radius * self.radius - 0.25 * self.notch.width * self.notch.width).sqrt()
    }

    /// The three notch walls in world coordinates: bottom, side `+t`, side `-t`.
    pub fn notch_segments(&self) -> [Segment; 3] {
        let (r, hw, dp) = (self.radius, 0.5 * self.notch.width, self.notch.depth);
        let u0 = r - dp;
        let u1 = self.side_wall_end();
        let e = self.heading;
        let t = self.tangent();
        let world = |u: f64, w: f64| {
            [
                self.pos[0] + u * e[0] + w * t[0],
                self.pos[1] + u * e[1] + w * t[1],
            ]
        };
        [
            Segment {
                a: world(u0, -hw),
                b: world(u0, hw),
                normal: e,
            },
            Segment {
                a: world(u0, hw),
                b: world(u1, hw),
                normal: [-t[0], -t[1]],
            },
            Segment {
                a: world(u0, -hw),
                b: world(u1, -hw),
                normal: t,
            },
        ]
    }

    /// Check the notch fits inside the disc; names the offending scenario key.
    pub fn validate_geometry(
        radius: f64,
        notch: &Notch,
    ) -> Result<(), crate::model::range::RangeError> {
        use crate::model::range::check_range;
        check_range(
            "cruiser.notch_width",
            notch.width,
            0.0,
            true,
            2.0 * radius,
            true,
        )?;
        let min_depth = radius - (radius * radius - 0.25 * notch.width * notch.width).sqrt();
        check_range(
            "cruiser.notch_depth",
            notch.depth,
            min_depth,
            true,
            radius,
            true,
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(heading: [f64; 2]) -> Cruiser {
        Cruiser::new([1.0, -2.0], 7.56, heading, Notch::default())
    }

    #[test]
    fn mass_is_full_disc() {
        let cr = c([1.0, 0.0]);
        assert!((cr.mass - 228.6).abs() < 0.1);
    }

    #[test]
    fn pocket_and_channel_all_headings() {
        for e in [[1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [0.6, 0.8]] {
            let cr = c(e);
            let t = cr.tangent();
            let at = |u: f64, w: f64| {
                [
                    cr.pos[0] + u * e[0] + w * t[0],
                    cr.pos[1] + u * e[1] + w * t[1],
                ]
            };
            assert!(cr.in_pocket(at(6.5, 0.0)));
            assert!(cr.in_pocket(at(7.55, 0.999)));
            assert!(!cr.in_pocket(at(7.57, 0.0)));
            assert!(!cr.in_pocket(at(5.5, 0.0)));
            assert!(!cr.in_pocket(at(6.5, 1.01)));
            assert!(cr.in_channel(at(9.0, 0.99)));
            assert!(!cr.in_channel(at(9.0, 1.001)));
            assert!(!cr.in_channel(at(5.55, 0.0)));
            assert!(!cr.in_channel(at(-6.5, 0.0)));
        }
    }

    #[test]
    fn segments_end_on_the_circle() {
        let cr = c([0.0, 1.0]);
        let s = cr.notch_segments();
        for seg in &s[1..] {
            let d = ((seg.b[0] - cr.pos[0]).powi(2) + (seg.b[1] - cr.pos[1]).powi(2)).sqrt();
            assert!((d - cr.radius).abs() < 1e-12);
        }
        // Bottom wall at u = R - 2 from w = -1 to 1 for heading +y, t = -x.
        assert!((s[0].a[1] - (cr.pos[1] + 5.56)).abs() < 1e-12);
        assert!((s[0].a[0] - (cr.pos[0] + 1.0)).abs() < 1e-12);
    }

    #[test]
    fn notch_must_fit() {
        assert!(Cruiser::validate_geometry(7.56, &Notch::default()).is_ok());
        let e = Cruiser::validate_geometry(
            7.56,
            &Notch {
                width: 20.0,
                depth: 2.0,
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("cruiser.notch_width"));
        assert!(Cruiser::validate_geometry(
            7.56,
            &Notch {
                width: 2.0,
                depth: 8.0
            }
        )
        .is_err());
    }
}
