//! Reduced units, stated once for the whole crate.
//!
//! Length: the small-disc diameter `d_s = 1`. Mass: the small-disc mass `m_s = 1`.
//! Energy: the elastic energy scale `eps = 1`. Time: `tau = d_s sqrt(m_s / eps) = 1`.
//! Every `f64` in the physics is in these units; nothing else is ever converted.

/// Small-disc diameter `d_s` (the length unit).
pub const D_SMALL: f64 = 1.0;
/// Large-disc diameter `d_l = 1.4 d_s` (the paper's size ratio).
pub const D_LARGE: f64 = 1.4;
/// Elastic energy scale `eps` (the energy unit).
pub const EPS: f64 = 1.0;

/// Mass of a disc of diameter `d`: proportional to area, `m = d^2` (so `m_s = 1`).
#[inline]
pub fn disc_mass(d: f64) -> f64 {
    d * d
}
