//! Tangential friction: the Cundall-Strack spring-dashpot with a Coulomb cap
//! (the paper's "next step"), as a pure function of one contact's history.
//!
//! Per contact a tangential displacement `xi` is accumulated. Each step:
//! 1. rotate `xi` into the current tangent plane, keeping its length
//!    (`xi <- |xi| * unit(xi - (xi.n) n)`), since the contact normal turned;
//! 2. `xi += v_t dt` with `v_t` the tangential relative velocity at the contact;
//! 3. `F_t = -k_t xi - gamma_t v_t`;
//! 4. Coulomb: if `|F_t| > mu |F_n|`, cap `F_t` to `mu |F_n|` along itself and
//!    rescale the spring so it holds exactly the capped force:
//!    `xi = -(F_t + gamma_t v_t) / k_t` (sliding).
//!
//! This is LAMMPS's `tangential linear_history` convention, so the cross-check can
//! compare like with like.

use serde::{Deserialize, Serialize};

/// Friction parameters of one pair type.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrictionParams {
    /// Coulomb coefficient `mu`. 0 (default) means frictionless: no tangential
    /// state is built and no rotation is integrated.
    pub mu: f64,
    /// Tangential over normal stiffness `k_t / k_n`. Default 2/7.
    pub kt_ratio: f64,
    /// Tangential over normal damping `gamma_t / gamma_n`. Default 1/2.
    pub gt_ratio: f64,
}

impl Default for FrictionParams {
    fn default() -> Self {
        Self {
            mu: 0.0,
            kt_ratio: 2.0 / 7.0,
            gt_ratio: 0.5,
        }
    }
}

/// What one tangential evaluation gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tangential {
    /// Tangential force on particle `i`.
    pub f: [f64; 2],
    /// The updated history `xi`.
    pub xi: [f64; 2],
    /// Whether the Coulomb cap was active.
    pub sliding: bool,
}

/// The normal side of a contact, as the tangential law needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalContact {
    /// Unit normal towards `i`.
    pub n: [f64; 2],
    /// Normal stiffness `k_n`.
    pub k_n: f64,
    /// Normal damping `gamma_n`.
    pub gamma_n: f64,
    /// Magnitude of the normal force (spring + dashpot, as LAMMPS uses for the
    /// Coulomb limit).
    pub f_n: f64,
}

/// One step of the Cundall-Strack law (see the module doc). `v_t` is the
/// tangential relative velocity of `i`'s contact point against its partner's.
#[inline]
pub fn cundall_strack(
    xi: [f64; 2],
    c: &NormalContact,
    v_t: [f64; 2],
    dt: f64,
    p: &FrictionParams,
) -> Tangential {
    let NormalContact {
        n,
        k_n,
        gamma_n,
        f_n,
    } = *c;
    let k_t = p.kt_ratio * k_n;
    let g_t = p.gt_ratio * gamma_n;
    // 1. Rotate the history into the current tangent plane, keeping its length.
    let len = (xi[0] * xi[0] + xi[1] * xi[1]).sqrt();
    let dot = xi[0] * n[0] + xi[1] * n[1];
    let mut x = [xi[0] - dot * n[0], xi[1] - dot * n[1]];
    let plen = (x[0] * x[0] + x[1] * x[1]).sqrt();
    if plen > 0.0 {
        x = [x[0] * len / plen, x[1] * len / plen];
    }
    // 2. Accumulate.
    x = [x[0] + v_t[0] * dt, x[1] + v_t[1] * dt];
    // 3. Spring and dashpot.
    let mut f = [-k_t * x[0] - g_t * v_t[0], -k_t * x[1] - g_t * v_t[1]];
    let fm = (f[0] * f[0] + f[1] * f[1]).sqrt();
    let cap = p.mu * f_n.abs();
    // 4. Coulomb cap with the spring rescaled to hold the capped force.
    let sliding = fm > cap;
    if sliding {
        let s = if fm > 0.0 { cap / fm } else { 0.0 };
        f = [f[0] * s, f[1] * s];
        if k_t > 0.0 {
            x = [-(f[0] + g_t * v_t[0]) / k_t, -(f[1] + g_t * v_t[1]) / k_t];
        }
    }
    Tangential { f, xi: x, sliding }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[allow(clippy::too_many_arguments)]
    fn cs(
        xi: [f64; 2],
        n: [f64; 2],
        v_t: [f64; 2],
        k_n: f64,
        gamma_n: f64,
        f_n: f64,
        dt: f64,
        p: &FrictionParams,
    ) -> Tangential {
        cundall_strack(
            xi,
            &NormalContact {
                n,
                k_n,
                gamma_n,
                f_n,
            },
            v_t,
            dt,
            p,
        )
    }

    const P: FrictionParams = FrictionParams {
        mu: 0.5,
        kt_ratio: 2.0 / 7.0,
        gt_ratio: 0.5,
    };

    #[test]
    fn sticking_is_a_spring_plus_dashpot() {
        let t = cs([0.0, 0.01], [1.0, 0.0], [0.0, 0.1], 1.0, 0.5, 1.0, 0.01, &P);
        let kt = 2.0 / 7.0;
        assert!(!t.sliding);
        assert!((t.xi[1] - 0.011).abs() < 1e-15);
        assert!((t.f[1] - (-kt * 0.011 - 0.25 * 0.1)).abs() < 1e-15);
        assert_eq!(t.f[0], 0.0);
    }

    #[test]
    fn coulomb_cap_and_spring_rescaled() {
        let t = cs([0.0, 10.0], [1.0, 0.0], [0.0, 0.2], 1.0, 0.5, 0.4, 0.01, &P);
        assert!(t.sliding);
        let fm = t.f[0].hypot(t.f[1]);
        assert!((fm - 0.2).abs() < 1e-15, "{fm}");
        // The rescaled spring reproduces the capped force.
        let kt = 2.0 / 7.0;
        assert!((-kt * t.xi[1] - 0.25 * 0.2 - t.f[1]).abs() < 1e-15);
    }

    #[test]
    fn history_is_rotated_into_the_tangent_plane_keeping_length() {
        // Normal turned from +x to +y: an old history along +y (tangent before)
        // becomes one along -x or +x with the same length.
        let t = cs(
            [0.3, 0.4],
            [0.0, 1.0],
            [0.0, 0.0],
            1.0,
            0.0,
            100.0,
            0.01,
            &P,
        );
        assert!((t.xi[0].abs() - 0.5).abs() < 1e-15 && t.xi[1].abs() < 1e-15);
    }

    #[test]
    fn frictionless_gives_nothing() {
        let p = FrictionParams { mu: 0.0, ..P };
        let t = cs([0.0, 0.1], [1.0, 0.0], [0.0, 1.0], 1.0, 0.5, 1.0, 0.01, &p);
        assert_eq!(t.f, [0.0, 0.0]);
    }
}
