//! The notched cruiser: a translating disc of radius `R` with a rectangular notch
//! (the paper's `Delta x Delta` square by default) or an indentation of any shape
//! ([`crate::model::indentation`]) cut into its edge on the heading.
//!
//! Cruiser frame of a point `p`: `u = (p - C).e` along the heading, `w = (p - C).t`
//! with `t` the heading turned by +90 degrees (MODEL.md).

use crate::model::indentation::{self, Indentation, Polygon, Shape};
pub use crate::model::indentation::{Segment, Segments};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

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
    /// Notch size: the rectangle's, or a shaped indentation's mouth width and
    /// depth (a polygon's derived from its vertices); read-only for a shaped one.
    pub notch: Notch,
    /// Held fixed (overlap removal): forces are summed but it does not move.
    pub fixed: bool,
    /// The indentation's shape: the rectangle of `notch` (default) or a polygon
    /// ([`crate::model::indentation`]); build it with [`Cruiser::with_shape`].
    pub indentation: Indentation,
}

impl Cruiser {
    /// A cruiser at rest at `pos`, heading `e` (normalised here), mass `(2R)^2`,
    /// with the rectangular notch `notch`.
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
            indentation: Indentation::Rectangle,
        }
    }

    /// As [`Cruiser::new`] with an indentation of any `shape` (mouth width and
    /// depth from `notch`, except for a polygon); checked, errors name the
    /// scenario key. [`Shape::Rectangle`] is exactly [`Cruiser::new`].
    pub fn with_shape(
        pos: [f64; 2],
        radius: f64,
        heading: [f64; 2],
        notch: Notch,
        shape: &Shape,
    ) -> Result<Self, crate::model::range::RangeError> {
        let mut c = Self::new(pos, radius, heading, notch);
        if *shape == Shape::Rectangle {
            Self::validate_geometry(radius, &notch)?;
            return Ok(c);
        }
        let poly = Polygon::new(radius, notch.width, notch.depth, shape)?;
        if let Shape::Polygon { .. } = shape {
            c.notch = Notch {
                width: poly.width(),
                depth: poly.depth(),
            };
        }
        c.indentation = Indentation::Polygon(Arc::new(poly));
        Ok(c)
    }

    /// The indentation's shape.
    pub fn shape(&self) -> Shape {
        match &self.indentation {
            Indentation::Rectangle => Shape::Rectangle,
            Indentation::Polygon(p) => p.shape().clone(),
        }
    }

    /// Number of notch walls ([`Cruiser::notch_segments`]).
    pub fn wall_count(&self) -> usize {
        match &self.indentation {
            Indentation::Rectangle => 3,
            Indentation::Polygon(p) => p.walls().len(),
        }
    }

    /// Number of smooth joints between the notch walls (0 for the rectangle).
    pub fn smooth_joints(&self) -> usize {
        match &self.indentation {
            Indentation::Rectangle => 0,
            Indentation::Polygon(p) => (0..p.walls().len()).filter(|&k| p.smooth_joint(k)).count(),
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

    /// World point of cruiser-frame `(u, w)`.
    #[inline]
    pub fn world(&self, u: f64, w: f64) -> [f64; 2] {
        let e = self.heading;
        let t = self.tangent();
        [
            self.pos[0] + u * e[0] + w * t[0],
            self.pos[1] + u * e[1] + w * t[1],
        ]
    }

    /// Pocket: the rectangle (closed) `R - depth <= u <= R`, `|w| <= width/2`;
    /// for a shaped indentation its closed region up to `u = R`
    /// ([`crate::model::indentation`]).
    #[inline]
    pub fn in_pocket(&self, p: [f64; 2]) -> bool {
        let (u, w) = self.frame(p);
        match &self.indentation {
            Indentation::Rectangle => {
                u >= self.radius - self.notch.depth
                    && u <= self.radius
                    && w.abs() <= 0.5 * self.notch.width
            }
            Indentation::Polygon(poly) => poly.in_pocket([u, w]),
        }
    }

    /// **(choice)** Notch channel: `|w| < width/2` and `u > R - depth` (for a
    /// shaped indentation, its region). A centre in the channel feels the notch
    /// walls only; any other centre the body only.
    #[inline]
    pub fn in_channel(&self, p: [f64; 2]) -> bool {
        match &self.indentation {
            Indentation::Rectangle => self.in_rectangle_channel(p),
            Indentation::Polygon(poly) => {
                let (u, w) = self.frame(p);
                poly.in_region([u, w])
            }
        }
    }

    /// MODEL.md's channel of the rectangle, `|w| < width/2` and `u > R - depth`
    /// (whatever the indentation; the default force loop's own test).
    #[inline]
    pub fn in_rectangle_channel(&self, p: [f64; 2]) -> bool {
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
    /// `(sqrt(R^2 - width^2/4), +-width/2)` the long way round (for a shaped
    /// indentation, its two mouth corners). A point whose direction from the
    /// centre lies in the opening is nearest to a corner (the one on its side, the
    /// nearer one); any other point to its radial projection. At the centre the
    /// radial direction is `-e` **(choice)**, as the body law's.
    pub fn rim_offset(&self, p: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let (u, w) = self.frame(p);
        let (e, t) = (self.heading, self.tangent());
        let world = |a: f64, b: f64| [a * e[0] + b * t[0], a * e[1] + b * t[1]];
        if let Indentation::Polygon(poly) = &self.indentation {
            let (o, n) = poly.rim_offset([u, w]);
            return (world(o[0], o[1]), world(n[0], n[1]));
        }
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

    /// The mouth corners `[u, w]` on the rim: the `-t` one, then the `+t` one.
    pub fn mouth(&self) -> ([f64; 2], [f64; 2]) {
        match &self.indentation {
            Indentation::Rectangle => {
                let (uc, hw) = (self.side_wall_end(), 0.5 * self.notch.width);
                ([uc, -hw], [uc, hw])
            }
            Indentation::Polygon(poly) => poly.mouth(),
        }
    }

    /// The inner vertices `[u, w]` of the indentation, from the `-t` mouth
    /// corner's side to the `+t` one (the rectangle's two bottom corners).
    pub fn inner_vertices(&self) -> Vec<[f64; 2]> {
        match &self.indentation {
            Indentation::Rectangle => {
                let (u0, hw) = (self.radius - self.notch.depth, 0.5 * self.notch.width);
                vec![[u0, -hw], [u0, hw]]
            }
            Indentation::Polygon(poly) => {
                let v = poly.vertices();
                v[1..v.len() - 1].to_vec()
            }
        }
    }

    /// The rectangle's three notch walls in world coordinates: bottom, side `+t`,
    /// side `-t` (MODEL.md's notch, whatever the indentation).
    #[inline]
    pub fn rectangle_segments(&self) -> [Segment; 3] {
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

    /// The notch walls in world coordinates: the rectangle's bottom, side `+t`,
    /// side `-t`; a shaped indentation's walls `P_k P_{k+1}` in order, with their
    /// smooth joints (a chain of segments acts as one wall:
    /// [`Segments::for_each_wall`]).
    pub fn notch_segments(&self) -> Segments {
        let mut out = Segments::new();
        match &self.indentation {
            Indentation::Rectangle => {
                for s in self.rectangle_segments() {
                    out.push(s);
                }
            }
            Indentation::Polygon(poly) => {
                let (e, t) = (self.heading, self.tangent());
                for (k, s) in poly.walls().iter().enumerate() {
                    out.push_joined(
                        Segment {
                            a: self.world(s.a[0], s.a[1]),
                            b: self.world(s.b[0], s.b[1]),
                            normal: [
                                s.normal[0] * e[0] + s.normal[1] * t[0],
                                s.normal[0] * e[1] + s.normal[1] * t[1],
                            ],
                        },
                        poly.smooth_joint(k),
                    );
                }
            }
        }
        out
    }

    /// Corners `[u, w]` of the pocket (it lies in their convex hull).
    pub fn pocket_corners(&self) -> Vec<[f64; 2]> {
        match &self.indentation {
            Indentation::Rectangle => {
                let (r, hw) = (self.radius, 0.5 * self.notch.width);
                let u0 = r - self.notch.depth;
                vec![[u0, -hw], [u0, hw], [r, -hw], [r, hw]]
            }
            Indentation::Polygon(poly) => poly.pocket_corners(),
        }
    }

    /// The largest `delta` whose shift by `-(R + delta) e` keeps the whole pocket
    /// inside the disc (MODEL.md's shift into the rear half).
    pub fn max_shift_delta(&self) -> f64 {
        indentation::max_shift_delta(self.radius, &self.pocket_corners())
    }

    /// Check that a shift by `-(R + delta) e` lands the pocket in the rear half
    /// of the disc (`0 <= delta <= `[`Cruiser::max_shift_delta`]); names `key`.
    pub fn validate_shift(
        &self,
        key: &str,
        delta: f64,
    ) -> Result<(), crate::model::range::RangeError> {
        let max = self.max_shift_delta();
        if (0.0..=max).contains(&delta) {
            return Ok(());
        }
        Err(crate::model::range::RangeError {
            key: key.into(),
            value: format!("{delta}"),
            allowed: format!(
                "0 <= delta <= {max} for this cruiser (R = {}, notch_shape = \"{}\", width {}, depth {}): a shift by R + delta must land the whole pocket in the rear half of the disc",
                self.radius,
                self.shape().kind().name(),
                self.notch.width,
                self.notch.depth
            ),
        })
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
