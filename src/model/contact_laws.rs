//! The force laws of MODEL.md as small pure functions.
//!
//! Each returns the force on the particle `i` it is called for and the potential
//! energy of the contact; the force on the partner is the negative (Newton's third
//! law is applied by the caller). A law acts only while its overlap is positive.
//! Both backends call exactly these functions, so a disagreement between backends is
//! a contact-detection bug, never a force-law typo.

/// Force on particle `i` and the contact's potential energy.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawOut {
    /// Force on `i`.
    pub f: [f64; 2],
    /// Potential energy of the contact (elastic part only).
    pub v: f64,
    /// Overlap `delta` (positive when in contact, else 0).
    pub overlap: f64,
    /// Length the overlap is measured against (`d_ij`, `d_i` or `d_iC`), for
    /// relative-overlap health checks.
    pub scale: f64,
    /// Power dissipated by the contact's dashpot, `b (v_rel . n)^2 >= 0` (0 for an
    /// undamped law): what the energy budget of an ejection sums over time.
    pub power: f64,
}

/// Particle-particle spring and normal dashpot.
///
/// `delta = d_ij - r_ij`, `d_ij = (d_i + d_j)/2`, `n = r_ij / |r_ij|` (towards `i`):
/// `F_i = [eps / d_ij^2 * delta - b (v_ij . n)] n`, `V = eps / (2 d_ij^2) delta^2`.
/// **(choice)** At `r_ij = 0`, `n = +x`: `i` (the caller's first particle) is pushed
/// along `+x` and its partner along `-x`.
///
/// `rij = x_i - x_j`, `vij = v_i - v_j`.
#[inline(always)]
pub fn pair(rij: [f64; 2], vij: [f64; 2], dij: f64, eps: f64, b: f64) -> LawOut {
    let r2 = rij[0] * rij[0] + rij[1] * rij[1];
    if r2 >= dij * dij {
        return LawOut::default();
    }
    let r = r2.sqrt();
    let n = if r > 0.0 {
        [rij[0] / r, rij[1] / r]
    } else {
        [1.0, 0.0]
    };
    let delta = dij - r;
    let k = eps / (dij * dij);
    let vn = vij[0] * n[0] + vij[1] * n[1];
    let fmag = k * delta - b * vn;
    LawOut {
        f: [fmag * n[0], fmag * n[1]],
        v: 0.5 * k * delta * delta,
        overlap: delta,
        scale: dij,
        power: b * vn * vn,
    }
}

/// Image-disc law against a flat wall (box wall, or a notch wall via [`notch_wall`]).
///
/// `delta = d_i - 2h` with `h` the centre-to-wall distance, `n` the unit normal from
/// the wall to the centre: `F_i = eps_W / d_i^2 * delta * n`,
/// `V = c eps_W / d_i^2 * delta^2` with `c` the [`crate::model::params::WallEnergy`] factor
/// (1/4 makes `F = -dV/dh`; MODEL.md's literal table has 1/2).
#[inline(always)]
pub fn wall(h: f64, n: [f64; 2], d: f64, eps_w: f64, energy_factor: f64) -> LawOut {
    let delta = d - 2.0 * h;
    if delta <= 0.0 {
        return LawOut::default();
    }
    let k = eps_w / (d * d);
    LawOut {
        f: [k * delta * n[0], k * delta * n[1]],
        v: energy_factor * k * delta * delta,
        overlap: delta,
        scale: d,
        power: 0.0,
    }
}

/// Particle-cruiser body spring (no damping), for a centre outside the notch channel.
///
/// `delta = d_iC - r_iC`, `d_iC = d_i/2 + R`, `n = r_iC / |r_iC|` (from the cruiser
/// centre to the particle): `F_i = eps / d_iC^2 * delta * n`,
/// `V = eps / (2 d_iC^2) delta^2`. **(choice)** At `r_iC = 0`, `n = -e`: the particle
/// leaves through the rear.
#[inline(always)]
pub fn cruiser_body(ric: [f64; 2], d: f64, radius: f64, heading: [f64; 2], eps: f64) -> LawOut {
    let dic = 0.5 * d + radius;
    cruiser_body_k(ric, d, radius, heading, eps / (dic * dic))
}

/// [`cruiser_body`] with the stiffness `k` given (MODEL.md's is `eps / d_iC^2`;
/// the `grain` option of [`crate::model::params::BodyStiffness`] is `eps / d_i^2`).
#[inline(always)]
pub fn cruiser_body_k(ric: [f64; 2], d: f64, radius: f64, heading: [f64; 2], k: f64) -> LawOut {
    let dic = 0.5 * d + radius;
    let r2 = ric[0] * ric[0] + ric[1] * ric[1];
    if r2 >= dic * dic {
        return LawOut::default();
    }
    let r = r2.sqrt();
    let n = if r > 0.0 {
        [ric[0] / r, ric[1] / r]
    } else {
        [-heading[0], -heading[1]]
    };
    let delta = dic - r;
    LawOut {
        f: [k * delta * n[0], k * delta * n[1]],
        v: 0.5 * k * delta * delta,
        overlap: delta,
        scale: dic,
        power: 0.0,
    }
}

/// The body spring measured to the rim, for a centre outside the body material
/// (the `continuous` notch rule): `offset` is the vector from the nearest point of
/// the rim (the circle without the notch's opening) to the centre, `h = |offset|`,
/// `delta = d_i/2 - h`, `n = offset / h` (or `normal` at `h = 0`, **(choice)**):
/// `F_i = k delta n`, `V = k/2 delta^2`, no damping. Outside the notch's opening
/// `h = r - R` and this is [`cruiser_body_k`]. `scale` is `d_iC`, as the body law's.
#[inline(always)]
pub fn cruiser_rim(offset: [f64; 2], normal: [f64; 2], d: f64, k: f64, scale: f64) -> LawOut {
    let h2 = offset[0] * offset[0] + offset[1] * offset[1];
    if 4.0 * h2 >= d * d {
        return LawOut::default();
    }
    let h = h2.sqrt();
    let n = if h > 0.0 {
        [offset[0] / h, offset[1] / h]
    } else {
        normal
    };
    let delta = 0.5 * d - h;
    LawOut {
        f: [k * delta * n[0], k * delta * n[1]],
        v: 0.5 * k * delta * delta,
        overlap: delta,
        scale,
        power: 0.0,
    }
}

/// Notch-wall law: the wall law plus a dashpot on the velocity relative to the
/// cruiser, for a centre inside the notch channel.
///
/// `offset` is the vector from the closest point of the wall segment to the centre,
/// `h = |offset|`, `n = offset / h` (or the segment's channel-side `normal` if
/// `h = 0`, **(choice)**). `F_i = [eps_W / d_i^2 delta - b_C (v_iC . n)] n`,
/// `v_iC = v_i - v_C`; `V` as in [`wall`].
#[inline(always)]
pub fn notch_wall(
    offset: [f64; 2],
    normal: [f64; 2],
    v_ic: [f64; 2],
    d: f64,
    eps_w: f64,
    b_c: f64,
    energy_factor: f64,
) -> LawOut {
    let h2 = offset[0] * offset[0] + offset[1] * offset[1];
    if 4.0 * h2 >= d * d {
        return LawOut::default();
    }
    let h = h2.sqrt();
    let n = if h > 0.0 {
        [offset[0] / h, offset[1] / h]
    } else {
        normal
    };
    let mut out = wall(h, n, d, eps_w, energy_factor);
    let vn = v_ic[0] * n[0] + v_ic[1] * n[1];
    let damp = -b_c * vn;
    out.f[0] += damp * n[0];
    out.f[1] += damp * n[1];
    if out.overlap > 0.0 {
        out.power = b_c * vn * vn;
    }
    out
}

/// Gravity tilted by `theta` from `-y` towards `+x` (`sc = [sin, cos]`):
/// `F = m g (sin, -cos)`, `V = m g (cos (y + L/2) - sin x)`.
#[inline]
pub fn gravity_tilted(m: f64, x: f64, y: f64, g: f64, sc: [f64; 2], half_side: f64) -> LawOut {
    let mg = m * g;
    LawOut {
        f: [mg * sc[0], -(mg * sc[1])],
        v: mg * (sc[1] * (y + half_side) - sc[0] * x),
        overlap: 0.0,
        scale: 0.0,
        power: 0.0,
    }
}

/// Gravity on a body of mass `m` at height `y`: `F = -m g y_hat`,
/// **(choice)** `V = m g (y + L/2)`, measured from the floor.
#[inline(always)]
pub fn gravity(m: f64, y: f64, g: f64, half_side: f64) -> LawOut {
    LawOut {
        f: [0.0, -m * g],
        v: m * g * (y + half_side),
        overlap: 0.0,
        scale: 0.0,
        power: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 1e-6;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
    }

    /// Central finite difference of an energy function at `p`.
    fn grad(v: impl Fn([f64; 2]) -> f64, p: [f64; 2]) -> [f64; 2] {
        [
            (v([p[0] + H, p[1]]) - v([p[0] - H, p[1]])) / (2.0 * H),
            (v([p[0], p[1] + H]) - v([p[0], p[1] - H])) / (2.0 * H),
        ]
    }

    #[test]
    fn pair_hand_values() {
        // Small-large at r = 1.0: d_ij = 1.2, delta = 0.2, k = 1/1.44.
        let o = pair([0.6, 0.8], [0.0, 0.0], 1.2, 1.0, 0.5);
        let fm = 0.2 / 1.44;
        assert!(close(o.f[0], fm * 0.6, 1e-14) && close(o.f[1], fm * 0.8, 1e-14));
        assert!(close(o.v, 0.5 / 1.44 * 0.04, 1e-14));
        // Approaching at 1 along n: damping adds +b*1 pushing apart.
        let o = pair([1.0, 0.0], [-1.0, 0.0], 1.2, 1.0, 0.5);
        assert!(close(o.f[0], 0.2 / 1.44 + 0.5, 1e-14));
        // Out of contact: nothing, even with a velocity.
        assert_eq!(
            pair([1.3, 0.0], [-1.0, 0.0], 1.2, 1.0, 0.5),
            LawOut::default()
        );
    }

    #[test]
    fn pair_force_is_minus_gradient() {
        for p in [[0.3, 0.5], [-0.7, 0.2], [0.05, -0.9]] {
            let o = pair(p, [0.0; 2], 1.2, 1.0, 0.0);
            let g = grad(|q| pair(q, [0.0; 2], 1.2, 1.0, 0.0).v, p);
            assert!(
                close(o.f[0], -g[0], 1e-7) && close(o.f[1], -g[1], 1e-7),
                "{o:?} {g:?}"
            );
        }
    }

    #[test]
    fn zero_distance_is_finite_and_documented() {
        let o = pair([0.0, 0.0], [0.0, 0.0], 1.0, 1.0, 0.5);
        assert_eq!(o.f, [1.0, 0.0]);
        let o = cruiser_body([0.0, 0.0], 1.0, 7.56, [0.0, 1.0], 1.0);
        assert!(o.f[0] == 0.0 && o.f[1] < 0.0 && o.f[1].is_finite());
        let o = notch_wall([0.0, 0.0], [0.0, 1.0], [0.0, 0.0], 1.0, 2.0, 25.0, 0.25);
        assert_eq!(o.f, [0.0, 2.0]);
    }

    #[test]
    fn wall_hand_values_and_gradient() {
        // Small disc at h = 0.4: delta = 0.2, F = 2 * 0.2 = 0.4 along n.
        let o = wall(0.4, [0.0, 1.0], 1.0, 2.0, 0.25);
        assert!(close(o.f[1], 0.4, 1e-14) && o.f[0] == 0.0);
        assert!(close(o.v, 0.25 * 2.0 * 0.04, 1e-14));
        // Consistent convention: F = -dV/dh.
        let dv = (wall(0.4 + H, [0.0, 1.0], 1.4, 2.0, 0.25).v
            - wall(0.4 - H, [0.0, 1.0], 1.4, 2.0, 0.25).v)
            / (2.0 * H);
        let f = wall(0.4, [0.0, 1.0], 1.4, 2.0, 0.25).f[1];
        assert!(close(f, -dv, 1e-7), "{f} {dv}");
        // MODEL.md literal convention doubles the energy (and breaks F = -dV/dh).
        assert!(close(
            wall(0.4, [0.0, 1.0], 1.4, 2.0, 0.5).v,
            2.0 * wall(0.4, [0.0, 1.0], 1.4, 2.0, 0.25).v,
            1e-14
        ));
        assert_eq!(wall(0.5, [1.0, 0.0], 1.0, 2.0, 0.25), LawOut::default());
        // A centre past the wall (h < 0) is pushed back in.
        assert!(wall(-0.1, [1.0, 0.0], 1.0, 2.0, 0.25).f[0] > 0.0);
    }

    #[test]
    fn cruiser_body_hand_values_and_gradient() {
        let (d, r) = (1.4, 7.56);
        let dic = 0.7 + 7.56;
        let o = cruiser_body([0.0, 8.0], d, r, [1.0, 0.0], 1.0);
        assert!(close(o.f[1], (dic - 8.0) / (dic * dic), 1e-14));
        assert!(close(
            o.v,
            0.5 * (dic - 8.0f64).powi(2) / (dic * dic),
            1e-14
        ));
        let p = [3.0, -6.5];
        let o = cruiser_body(p, d, r, [1.0, 0.0], 1.0);
        let g = grad(|q| cruiser_body(q, d, r, [1.0, 0.0], 1.0).v, p);
        assert!(close(o.f[0], -g[0], 1e-7) && close(o.f[1], -g[1], 1e-7));
    }

    #[test]
    fn notch_wall_damps_relative_velocity() {
        // Particle 0.3 above a wall, moving down at 0.1 relative to the cruiser.
        let o = notch_wall([0.0, 0.3], [0.0, 1.0], [0.0, -0.1], 1.0, 2.0, 25.0, 0.25);
        assert!(close(o.f[1], 2.0 * 0.4 + 25.0 * 0.1, 1e-14));
        assert_eq!(
            notch_wall([0.0, 0.6], [0.0, 1.0], [0.0, -1.0], 1.0, 2.0, 25.0, 0.25),
            LawOut::default()
        );
    }

    #[test]
    fn gravity_from_the_floor() {
        let o = gravity(1.96, -37.8, 1e-3, 37.8);
        assert_eq!(o.f, [0.0, -1.96e-3]);
        assert_eq!(o.v, 0.0);
        let dv =
            (gravity(2.0, 1.0 + H, 1e-3, 10.0).v - gravity(2.0, 1.0 - H, 1e-3, 10.0).v) / (2.0 * H);
        assert!(close(gravity(2.0, 1.0, 1e-3, 10.0).f[1], -dv, 1e-7));
    }

    #[test]
    fn tilted_gravity_is_minus_the_gradient_of_its_potential() {
        let t = 25f64.to_radians();
        let sc = [t.sin(), t.cos()];
        let (m, g, half) = (1.96, 1e-3, 10.0);
        let o = gravity_tilted(m, 2.0, 1.0, g, sc, half);
        let dvx = (gravity_tilted(m, 2.0 + H, 1.0, g, sc, half).v
            - gravity_tilted(m, 2.0 - H, 1.0, g, sc, half).v)
            / (2.0 * H);
        let dvy = (gravity_tilted(m, 2.0, 1.0 + H, g, sc, half).v
            - gravity_tilted(m, 2.0, 1.0 - H, g, sc, half).v)
            / (2.0 * H);
        assert!(close(o.f[0], -dvx, 1e-7) && close(o.f[1], -dvy, 1e-7));
        // Magnitude m g, pointing down the incline (+x, -y).
        assert!(close(o.f[0].hypot(o.f[1]), m * g, 1e-14));
        assert!(o.f[0] > 0.0 && o.f[1] < 0.0);
    }
}
