//! The frames a field is computed in: the lab, or the cruiser's with its heading
//! up, so that fields of ejections with the cruiser anywhere, heading any way,
//! can be averaged node by node.
//!
//! Frame coordinates `(xi, eta)` of a world point `p`: `xi = (p - o) . ex`,
//! `eta = (p - o) . ey`. The cruiser frame has `o = C`, `ey = e` (the heading, up
//! in a picture) and `ex = -t` (to the right of the heading), so `(xi, eta) =
//! (-w, u)` in MODEL.md's cruiser coordinates; it is a proper rotation. For the
//! upward scene (`e = +y`) the cruiser frame is the lab frame moved to `C`.

use crate::model::cruiser::Cruiser;

/// An orthonormal frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Origin (world).
    pub origin: [f64; 2],
    /// First axis (world components).
    pub ex: [f64; 2],
    /// Second axis (world components).
    pub ey: [f64; 2],
}

impl Frame {
    /// The lab frame.
    pub fn lab() -> Self {
        Self {
            origin: [0.0; 2],
            ex: [1.0, 0.0],
            ey: [0.0, 1.0],
        }
    }

    /// The cruiser's frame, heading up.
    pub fn cruiser(c: &Cruiser) -> Self {
        let e = c.heading;
        Self {
            origin: c.pos,
            ex: [e[1], -e[0]],
            ey: e,
        }
    }

    /// Frame coordinates of a world point.
    #[inline]
    pub fn point(&self, p: [f64; 2]) -> [f64; 2] {
        self.vector([p[0] - self.origin[0], p[1] - self.origin[1]])
    }

    /// Frame components of a world vector.
    #[inline]
    pub fn vector(&self, v: [f64; 2]) -> [f64; 2] {
        [
            v[0] * self.ex[0] + v[1] * self.ex[1],
            v[0] * self.ey[0] + v[1] * self.ey[1],
        ]
    }

    /// World point of frame coordinates `q`.
    #[inline]
    pub fn world(&self, q: [f64; 2]) -> [f64; 2] {
        [
            self.origin[0] + q[0] * self.ex[0] + q[1] * self.ey[0],
            self.origin[1] + q[0] * self.ex[1] + q[1] * self.ey[1],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::cruiser::Notch;

    #[test]
    fn cruiser_frame_has_the_heading_up_and_its_right_to_the_right() {
        for e in [[1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [0.6, 0.8]] {
            let c = Cruiser::new([2.0, -3.0], 5.0, e, Notch::default());
            let f = Frame::cruiser(&c);
            let ahead = [c.pos[0] + e[0], c.pos[1] + e[1]];
            let q = f.point(ahead);
            assert!(q[0].abs() < 1e-15 && (q[1] - 1.0).abs() < 1e-15);
            // MODEL.md: (xi, eta) = (-w, u).
            let p = [c.pos[0] + 0.3, c.pos[1] - 1.7];
            let (u, w) = c.frame(p);
            let q = f.point(p);
            assert!((q[0] + w).abs() < 1e-14 && (q[1] - u).abs() < 1e-14);
            // Proper rotation, and world() inverts point().
            assert!((f.ex[0] * f.ey[1] - f.ex[1] * f.ey[0] - 1.0).abs() < 1e-15);
            let back = f.world(q);
            assert!((back[0] - p[0]).abs() < 1e-14 && (back[1] - p[1]).abs() < 1e-14);
        }
        // Heading up: only a shift.
        let c = Cruiser::new([2.0, -3.0], 5.0, [0.0, 1.0], Notch::default());
        assert_eq!(Frame::cruiser(&c).vector([0.25, 0.5]), [0.25, 0.5]);
    }
}
