//! Tangential friction: the Cundall-Strack spring-dashpot with a Coulomb cap
//! (the paper's "next step"), as a pure function of one contact's history, and
//! its parameters per pair type. The pass that applies it to every contact of a
//! step is [`crate::engine::friction`].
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
//!
//! Two details differ from LAMMPS (29 Sep 2021, `pair granular`, `fix wall/gran
//! granular`); [`Convention::Lammps`] adopts LAMMPS's instead (for the
//! cross-check, see validation/lammps/README.md):
//! - lever arms: ours are the centre-to-contact distances for both the contact
//!   velocity and the torque (`d_i/2 - delta/2` in a pair, `h` at a wall, the image
//!   disc's contact point), so the power of the tangential force and its torques
//!   is exactly `F_t . v_t`, what the spring stores and the dashpot and sliding
//!   dissipate; LAMMPS takes the radius `d_i/2` for the velocity, and for the
//!   torque `d_i/2 - delta/2` in a pair (so that balance holds only to
//!   `O(delta / d)`) but `d_i/2` at a wall;
//! - an evaluation that does not advance the history (the force at a state, e.g.
//!   the first one of a run, or after restoring a friction state): both use the
//!   stored history as it is, so a restored state gets the force the uninterrupted
//!   run had; but where the stored history is zero and the dashpot alone exceeds
//!   the cap, LAMMPS (its `setup`) gives no tangential force at all, ours the
//!   capped dashpot force.
//!
//! (Until 2026-12-13 our non-advancing evaluation rotated and accumulated the
//! history as a step would, which gave a restored state a force off by about
//! `k_t v_t dt` per contact; frictionless results never depended on it.)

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

/// The tangential force from the stored history `xi` without advancing it (no
/// rotation, no accumulation): LAMMPS's `setup` evaluation, used by
/// [`Convention::Lammps`] for a force at a state. `F_t = -k_t xi - gamma_t v_t`,
/// capped at `mu |F_n|` with the spring rescaled as in [`cundall_strack`]; a zero
/// history over the cap gives no force (LAMMPS's `shrmag == 0` branch).
#[inline]
pub fn stored_history_force(
    xi: [f64; 2],
    c: &NormalContact,
    v_t: [f64; 2],
    p: &FrictionParams,
    lammps_zero_history: bool,
) -> Tangential {
    let k_t = p.kt_ratio * c.k_n;
    let g_t = p.gt_ratio * c.gamma_n;
    let mut x = xi;
    let mut f = [-k_t * x[0] - g_t * v_t[0], -k_t * x[1] - g_t * v_t[1]];
    let fm = (f[0] * f[0] + f[1] * f[1]).sqrt();
    let cap = p.mu * c.f_n.abs();
    let sliding = fm > cap;
    if sliding {
        if lammps_zero_history && x[0] == 0.0 && x[1] == 0.0 {
            f = [0.0; 2];
        } else {
            let s = cap / fm;
            f = [f[0] * s, f[1] * s];
            if k_t > 0.0 {
                x = [-(f[0] + g_t * v_t[0]) / k_t, -(f[1] + g_t * v_t[1]) / k_t];
            }
        }
    }
    Tangential { f, xi: x, sliding }
}

/// Contacts of one kind at the last advancing evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ContactCount {
    /// Touching contacts.
    pub touching: usize,
    /// Of those, contacts at the Coulomb cap.
    pub sliding: usize,
}

/// [`ContactCount`] per pair type.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ContactCounts {
    /// Particle-particle.
    pub pair: ContactCount,
    /// Particle-box wall.
    pub wall: ContactCount,
    /// Particle-cruiser body.
    pub cruiser: ContactCount,
    /// Particle-notch wall.
    pub notch: ContactCount,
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
    fn stored_history_force_neither_rotates_nor_accumulates() {
        let c = NormalContact {
            n: [1.0, 0.0],
            k_n: 1.0,
            gamma_n: 0.5,
            f_n: 1.0,
        };
        let kt = 2.0 / 7.0;
        let t = stored_history_force([0.1, 0.2], &c, [0.0, 0.1], &P, false);
        assert!(!t.sliding);
        assert_eq!(t.xi, [0.1, 0.2]);
        assert!((t.f[1] - (-kt * 0.2 - 0.25 * 0.1)).abs() < 1e-15);
        assert!((t.f[0] - (-kt * 0.1)).abs() < 1e-15);
        // Over the cap: rescaled as in a step; a zero history gives nothing.
        let t = stored_history_force([0.0, 10.0], &c, [0.0, 0.0], &P, false);
        assert!(t.sliding && (t.f[1] + 0.5).abs() < 1e-15);
        // A zero history over the cap: LAMMPS gives nothing, ours the capped dashpot.
        let t = stored_history_force([0.0, 0.0], &c, [0.0, 10.0], &P, true);
        assert!(t.sliding && t.f == [0.0, 0.0]);
        let t = stored_history_force([0.0, 0.0], &c, [0.0, 10.0], &P, false);
        assert!(t.sliding && (t.f[1] + 0.5).abs() < 1e-15 && t.f[0] == 0.0);
    }

    #[test]
    fn convention_is_read_from_toml_and_defaults_to_ours() {
        let m: FrictionModel =
            toml::from_str("convention = \"lammps\"\n[pair]\nmu = 0.5\n").unwrap();
        assert_eq!(m.convention, Convention::Lammps);
        assert_eq!(m.pair.mu, 0.5);
        let m: FrictionModel = toml::from_str("[pair]\nmu = 0.5\n").unwrap();
        assert_eq!(m.convention, Convention::Contact);
        assert!(toml::from_str::<FrictionModel>("convention = \"other\"\n").is_err());
    }

    #[test]
    fn frictionless_gives_nothing() {
        let p = FrictionParams { mu: 0.0, ..P };
        let t = cs([0.0, 0.1], [1.0, 0.0], [0.0, 1.0], 1.0, 0.5, 1.0, 0.01, &p);
        assert_eq!(t.f, [0.0, 0.0]);
    }
}

/// Conventions of the tangential law where ours and LAMMPS's differ (see the module
/// doc). TOML: `[model.friction] convention = "contact"` (default) or `"lammps"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Convention {
    /// Ours: contact-point lever arms for velocity and torque; a non-advancing
    /// evaluation uses the stored history (a zero one over the cap gives the capped
    /// dashpot force).
    #[default]
    Contact,
    /// LAMMPS 29 Sep 2021: radius lever arm for the contact velocity, contact
    /// distance (pair, cruiser body) or radius (wall) for the torque; a
    /// non-advancing evaluation uses the stored history as it is, and a zero
    /// history over the cap gives no force. The notch, which LAMMPS lacks, keeps ours.
    Lammps,
}

/// Friction parameters per pair type. All `mu = 0` (the default) is the paper's
/// frictionless model: then no tangential state exists and no rotation is
/// integrated, so a frictionless scene computes exactly what it did before.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct FrictionModel {
    /// Particle-particle contacts.
    pub pair: FrictionParams,
    /// Particle-box wall contacts.
    pub wall: FrictionParams,
    /// Particle-cruiser body contacts.
    pub cruiser: FrictionParams,
    /// Particle-notch wall contacts.
    pub notch: FrictionParams,
    /// Lever-arm and evaluation conventions (ours by default; LAMMPS's for the
    /// cross-check).
    pub convention: Convention,
    /// Let the cruiser rotate (its notch, pocket and shift turn with it). Set from
    /// the scenario's `cruiser.rotates`.
    #[serde(skip)]
    pub cruiser_rotates: bool,
}

impl FrictionModel {
    /// Whether any pair type has friction.
    pub fn is_on(&self) -> bool {
        [self.pair, self.wall, self.cruiser, self.notch]
            .iter()
            .any(|p| p.mu > 0.0)
    }

    /// The same `mu` for every pair type, other ratios at their defaults.
    pub fn uniform(mu: f64) -> Self {
        let p = FrictionParams {
            mu,
            ..Default::default()
        };
        Self {
            pair: p,
            wall: p,
            cruiser: p,
            notch: p,
            convention: Convention::Contact,
            cruiser_rotates: false,
        }
    }

    /// Check every value; `prefix` is the TOML table.
    pub fn validate(&self, prefix: &str) -> Result<(), crate::model::range::RangeError> {
        use crate::model::range::check_range;
        for (name, p) in [
            ("pair", self.pair),
            ("wall", self.wall),
            ("cruiser", self.cruiser),
            ("notch", self.notch),
        ] {
            check_range(
                &format!("{prefix}{name}.mu"),
                p.mu,
                0.0,
                false,
                100.0,
                false,
            )?;
            check_range(
                &format!("{prefix}{name}.kt_ratio"),
                p.kt_ratio,
                0.0,
                false,
                100.0,
                false,
            )?;
            check_range(
                &format!("{prefix}{name}.gt_ratio"),
                p.gt_ratio,
                0.0,
                false,
                100.0,
                false,
            )?;
        }
        Ok(())
    }
}
