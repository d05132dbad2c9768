//! Model parameters: one validated struct, every default from the paper (MODEL.md).
//!
//! Units are the reduced units of [`crate::model::units`]. Each field documents its
//! meaning, unit and default; each **(choice)** of MODEL.md is a named field here.
//! [`ModelParams::validate`] is the only gate: a value that passes it cannot make the
//! force law produce NaN.

use serde::{Deserialize, Serialize};

use super::range::{check_range, RangeError};

/// Which potential the box-wall and notch-wall image laws report.
///
/// MODEL.md gives the wall force `F = eps_W / d^2 * (d - 2h)` and the potential
/// `eps_W / (2 d^2) * (d - 2h)^2`. That potential is the image *pair's* energy: as
/// the particle moves by `dh` its image moves too, so `-dV/dh = 2 F`, twice the
/// force. The potential whose gradient *is* the force is `eps_W / (4 d^2) (d-2h)^2`
/// (also what LAMMPS `fix wall/gran hooke` reports). We default to that one so
/// energy is conserved and force = -grad V holds; the MODEL.md literal stays
/// available for exact reproduction of the specification.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum WallEnergy {
    /// `V = eps_W / (4 d^2) delta^2`: the potential of the wall force (default).
    #[default]
    Consistent,
    /// `V = eps_W / (2 d^2) delta^2`: MODEL.md's table, read literally.
    ImagePair,
}

/// Which cruiser laws a particle near the notch feels (`model.notch_rule`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum NotchRule {
    /// **(choice)** MODEL.md's partition: a centre in the notch channel
    /// (`|w| < width/2`, `u > R - depth`) feels the notch walls only, any other
    /// centre the circular body only (default). The force jumps where a centre
    /// crosses a channel edge: 137x beside the notch corners outside the body, and a
    /// grain inside the body beside a side wall, which feels no wall, can drift
    /// into the channel and find itself inside the wall (up to 0.5 eps gained).
    #[default]
    Channel,
    /// **(option, not in MODEL.md)** Continuous across the channel edge: every
    /// centre within reach of a notch wall feels it (the walls are solid from both
    /// sides, their ends are the notch corners), and the body spring is measured to
    /// the notched body: radially, as MODEL.md's body law, for a centre inside the
    /// body material (`r < R`, outside the channel); to the nearest point of the
    /// rim, the circle without the notch's opening, for a centre outside it. Outside
    /// the notch mouth this is MODEL.md's body law; the force is continuous
    /// everywhere a centre can reach without passing through a wall.
    Continuous,
}

/// The stiffness of the cruiser's body spring (`model.body_stiffness`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BodyStiffness {
    /// MODEL.md: the pair law with the mean diameter, `eps / d_iC^2`,
    /// `d_iC = d_i/2 + R` (about 65x softer than a small-small contact; default).
    #[default]
    PairMean,
    /// **(option, not in MODEL.md)** The grain's own length scale, `eps / d_i^2`
    /// (the scale of the wall law): a sensitivity test of the soft body.
    Grain,
}

/// The physical model: force-law constants, gravity and time step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelParams {
    /// Elastic energy scale `eps` (energy unit). Default 1.
    pub eps: f64,
    /// Wall stiffness ratio `eps_W / eps`. Default 2 (the image-disc law).
    pub wall_stiffness_ratio: f64,
    /// Particle-particle normal damping `b` (mass / time). Default 0.5.
    pub damping: f64,
    /// Notch-wall damping ratio `b_C / b`. Default 50 (so `b_C = 25`).
    pub notch_damping_ratio: f64,
    /// Gravitational acceleration `g` along `-y` (length / time^2). Default 1e-3.
    /// At exactly 0 no gravity term is evaluated at all.
    pub gravity: f64,
    /// **(option, not in the paper)** Tilt of gravity from `-y` towards `+x`, in
    /// degrees: `g (sin theta, -cos theta)`, i.e. the floor becomes an incline of
    /// angle `theta`. Default 0 (the paper's gravity along `-y`, computed exactly
    /// as without this option). `V_G = m g (cos theta (y + L/2) - sin theta x)`.
    pub gravity_tilt: f64,
    /// Time step `dt` (time). Default 0.01.
    pub dt: f64,
    /// **(choice)** Wall potential convention; see [`WallEnergy`].
    pub wall_energy: WallEnergy,
    /// Tangential friction per pair type (`[model.friction.pair]`, `.wall`,
    /// `.cruiser`, `.notch`: `mu`, `kt_ratio`, `gt_ratio`; and `cruiser_rotates`).
    /// Default: frictionless, the paper's model.
    pub friction: crate::model::friction::FrictionModel,
    /// **(choice)** The notch rule; see [`NotchRule`]. Default `"channel"`.
    #[serde(skip_serializing_if = "is_default")]
    pub notch_rule: NotchRule,
    /// The body spring's stiffness; see [`BodyStiffness`]. Default `"pair_mean"`.
    #[serde(skip_serializing_if = "is_default")]
    pub body_stiffness: BodyStiffness,
}

/// Whether a value is its type's default (left out of a written scenario, so the
/// scenario of a run made before the key existed still matches).
fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

impl Default for ModelParams {
    fn default() -> Self {
        Self {
            eps: crate::model::units::EPS,
            wall_stiffness_ratio: 2.0,
            damping: 0.5,
            notch_damping_ratio: 50.0,
            gravity: 1e-3,
            gravity_tilt: 0.0,
            dt: 0.01,
            wall_energy: WallEnergy::Consistent,
            friction: crate::model::friction::FrictionModel::default(),
            notch_rule: NotchRule::Channel,
            body_stiffness: BodyStiffness::PairMean,
        }
    }
}

impl ModelParams {
    /// Validate every field against its physical range; `prefix` is the TOML table.
    pub fn validate(&self, prefix: &str) -> Result<(), RangeError> {
        let k = |s: &str| format!("{prefix}{s}");
        check_range(&k("eps"), self.eps, 0.0, true, 1e6, false)?;
        check_range(
            &k("wall_stiffness_ratio"),
            self.wall_stiffness_ratio,
            0.0,
            true,
            1e6,
            false,
        )?;
        check_range(&k("damping"), self.damping, 0.0, false, 1e4, false)?;
        check_range(
            &k("notch_damping_ratio"),
            self.notch_damping_ratio,
            0.0,
            false,
            1e6,
            false,
        )?;
        check_range(&k("gravity"), self.gravity, 0.0, false, 10.0, false)?;
        check_range(
            &k("gravity_tilt"),
            self.gravity_tilt,
            -90.0,
            true,
            90.0,
            true,
        )?;
        check_range(&k("dt"), self.dt, 0.0, true, 1.0, false)?;
        self.friction.validate(&k("friction."))?;
        Ok(())
    }

    /// `(sin theta, cos theta)` of a tilted gravity; `None` at `gravity_tilt = 0`.
    pub fn gravity_tilt_sin_cos(&self) -> Option<[f64; 2]> {
        (self.gravity_tilt != 0.0).then(|| {
            let t = self.gravity_tilt.to_radians();
            [t.sin(), t.cos()]
        })
    }

    /// The gravitational acceleration vector: `[0, -g]` exactly without tilt.
    pub fn gravity_vector(&self) -> [f64; 2] {
        match self.gravity_tilt_sin_cos() {
            None => [0.0, -self.gravity],
            Some([s, c]) => [self.gravity * s, -(self.gravity * c)],
        }
    }

    /// Wall stiffness `eps_W = ratio * eps`.
    #[inline]
    pub fn eps_wall(&self) -> f64 {
        self.wall_stiffness_ratio * self.eps
    }

    /// Notch-wall damping `b_C = ratio * b`.
    #[inline]
    pub fn notch_damping(&self) -> f64 {
        self.notch_damping_ratio * self.damping
    }

    /// Prefactor `c` of the wall potential `V = c * eps_W / d^2 * delta^2`.
    #[inline]
    pub fn wall_energy_factor(&self) -> f64 {
        match self.wall_energy {
            WallEnergy::Consistent => 0.25,
            WallEnergy::ImagePair => 0.5,
        }
    }
}

impl ModelParams {
    /// The stiffest contact's damped stability limit: the notch wall on a disc of
    /// diameter `d_min` (effective stiffness `2 eps_W / d^2`, damping `b_C`),
    /// against a small-small pair and the box wall. Velocity Verlet diverges above it.
    pub fn critical_dt(&self, d_min: f64) -> f64 {
        let m = d_min * d_min;
        let k_wall = 2.0 * self.eps_wall() / (d_min * d_min);
        let notch = ContactTimescale::new(k_wall, self.notch_damping(), m);
        let wall = ContactTimescale::new(k_wall, 0.0, m);
        let pair = ContactTimescale::new(self.eps / (d_min * d_min), self.damping, 0.5 * m);
        notch
            .dt_crit_damped()
            .min(wall.dt_crit_damped())
            .min(pair.dt_crit_damped())
    }
}

/// Predicted critical time steps of one linear spring-dashpot contact.
///
/// For `m_eff x'' + c x' + k x = 0` integrated by velocity Verlet, the undamped
/// limit is `2 / omega_0`; with damping it shrinks to
/// `(2 / omega_0) (sqrt(1 + zeta^2) - zeta)`, `zeta = c / (2 sqrt(k m_eff))`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactTimescale {
    /// Natural frequency `omega_0 = sqrt(k / m_eff)`.
    pub omega0: f64,
    /// Damping ratio `zeta`.
    pub zeta: f64,
}

impl ContactTimescale {
    /// Build from stiffness `k` (force / overlap), damping `c` and effective mass.
    pub fn new(k: f64, c: f64, m_eff: f64) -> Self {
        let omega0 = (k / m_eff).sqrt();
        Self {
            omega0,
            zeta: c / (2.0 * (k * m_eff).sqrt()),
        }
    }
    /// Undamped stability limit `2 / omega_0`.
    pub fn dt_crit_undamped(&self) -> f64 {
        2.0 / self.omega0
    }
    /// Damped stability limit `(2/omega_0)(sqrt(1+zeta^2) - zeta)`.
    pub fn dt_crit_damped(&self) -> f64 {
        2.0 / self.omega0 * ((1.0 + self.zeta * self.zeta).sqrt() - self.zeta)
    }
    /// Restitution coefficient `e = exp(-pi zeta / sqrt(1 - zeta^2))` (underdamped).
    pub fn restitution(&self) -> f64 {
        if self.zeta >= 1.0 {
            0.0
        } else {
            (-std::f64::consts::PI * self.zeta / (1.0 - self.zeta * self.zeta).sqrt()).exp()
        }
    }
    /// Contact duration `t_c = pi / (omega_0 sqrt(1 - zeta^2))` (underdamped).
    pub fn contact_time(&self) -> f64 {
        std::f64::consts::PI / (self.omega0 * (1.0 - self.zeta * self.zeta).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers() {
        let p = ModelParams::default();
        assert_eq!(p.damping, 0.5);
        assert_eq!(p.notch_damping(), 25.0);
        assert_eq!(p.eps_wall(), 2.0);
        assert_eq!(p.gravity, 1e-3);
        // No tilt: gravity is exactly (0, -g), and no tilt is built.
        assert_eq!(p.gravity_tilt_sin_cos(), None);
        assert_eq!(p.gravity_vector(), [0.0, -1e-3]);
        let tilted = ModelParams {
            gravity_tilt: 30.0,
            ..Default::default()
        };
        let [gx, gy] = tilted.gravity_vector();
        assert!((gx - 0.5e-3).abs() < 1e-18 && (gy + 0.75f64.sqrt() * 1e-3).abs() < 1e-18);
        assert_eq!(p.dt, 0.01);
        p.validate("model.").unwrap();
    }

    #[test]
    fn out_of_range_names_key_and_range() {
        let p = ModelParams {
            dt: -1.0,
            ..Default::default()
        };
        let e = p.validate("model.").unwrap_err().to_string();
        assert!(
            e.contains("model.dt") && e.contains("-1") && e.contains("0 < dt"),
            "{e}"
        );
        let p = ModelParams {
            damping: f64::NAN,
            ..Default::default()
        };
        assert!(p.validate("model.").is_err());
    }

    #[test]
    fn paper_restitution_values() {
        // small-small: k = 1, m_eff = 1/2; small-large: k = 1/1.2^2, m_eff = 1.96/2.96.
        let ss = ContactTimescale::new(1.0, 0.5, 0.5);
        assert!(
            (ss.restitution() - 0.305).abs() < 1e-3,
            "{}",
            ss.restitution()
        );
        let sl = ContactTimescale::new(1.0 / 1.44, 0.5, 1.96 / 2.96);
        assert!(
            (sl.restitution() - 0.288).abs() < 1e-3,
            "{}",
            sl.restitution()
        );
        // Notch wall, small disc: k_eff = 4 eps / d^2, b_C = 25 -> zeta = 6.25.
        let nw = ContactTimescale::new(4.0, 25.0, 1.0);
        assert!((nw.zeta - 6.25).abs() < 1e-12);
        // (2/omega_0)(sqrt(1 + zeta^2) - zeta) = sqrt(40.0625) - 6.25 = 0.0795.
        assert!((nw.dt_crit_damped() - 0.0795).abs() < 1e-4);
        // The model's limit is the notch wall's for the paper's parameters.
        assert!((ModelParams::default().critical_dt(1.0) - nw.dt_crit_damped()).abs() < 1e-12);
    }
}
