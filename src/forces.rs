//! Force evaluation: the one loop over contact candidates that applies the laws of
//! [`crate::contact_laws`], shared by every backend.
//!
//! A backend ([`crate::detection`]) only fills a [`Candidates`] list, a superset of
//! the touching pairs; here each candidate is evaluated from the current exact
//! geometry, so a candidate that is not touching adds nothing. The loop is written
//! once, generic over a [`ForceSink`]: the integrator's sink only sums forces (and
//! energies when asked), the diagnostic sink keeps every term per particle.

use crate::contact_laws::{self, LawOut};
use crate::cruiser::Cruiser;
use crate::params::ModelParams;
use crate::system::System;
use crate::walls::Wall;

/// Contact candidates produced by a detector.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Candidates {
    /// Particle pairs `(i, j)`, storage indices, each pair once.
    pub pairs: Vec<[u32; 2]>,
    /// Particle-wall candidates: storage index and wall.
    pub walls: Vec<(u32, Wall)>,
    /// Particles that may touch the cruiser (body or notch), each once.
    pub cruiser: Vec<u32>,
}

impl Candidates {
    /// Empty all lists, keeping their capacity.
    pub fn clear(&mut self) {
        self.pairs.clear();
        self.walls.clear();
        self.cruiser.clear();
    }
}

/// Potential-energy terms of MODEL.md plus kinetic energy.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energies {
    /// Kinetic energy of particles and cruiser.
    pub kinetic: f64,
    /// `V_pair`: particle-particle springs.
    pub pair: f64,
    /// `V_wall`: particle-box wall springs.
    pub wall: f64,
    /// `V_cruiser`: particle-cruiser body springs.
    pub cruiser: f64,
    /// `V_notch`: particle-notch wall springs.
    pub notch: f64,
    /// `V_G`: gravity, measured from the floor.
    pub gravity: f64,
}

impl Energies {
    /// All springs: `V_pair + V_wall + V_cruiser + V_notch`.
    pub fn elastic(&self) -> f64 {
        self.pair + self.wall + self.cruiser + self.notch
    }
    /// `V_tot = V_elastic + V_G`, the relaxation criterion's energy.
    pub fn potential(&self) -> f64 {
        self.elastic() + self.gravity
    }
    /// Kinetic plus potential.
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential()
    }
}

/// Per-step constants, computed once from the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawContext {
    /// `eps`.
    pub eps: f64,
    /// `eps_W`.
    pub eps_wall: f64,
    /// `b`.
    pub b: f64,
    /// `b_C`.
    pub b_notch: f64,
    /// `g` (0 means no gravity term at all).
    pub g: f64,
    /// Wall potential factor (1/4 or 1/2).
    pub wall_energy_factor: f64,
}

impl LawContext {
    /// Constants of `model`.
    pub fn new(model: &ModelParams) -> Self {
        Self {
            eps: model.eps,
            eps_wall: model.eps_wall(),
            b: model.damping,
            b_notch: model.notch_damping(),
            g: model.gravity,
            wall_energy_factor: model.wall_energy_factor(),
        }
    }
}

/// Receives every evaluated term. `ENERGY = false` lets the compiler drop the
/// energy bookkeeping from the integrator's loop.
pub trait ForceSink {
    /// Whether energies are wanted.
    const ENERGY: bool;
    /// A particle pair: `o.f` acts on `i`, `-o.f` on `j`.
    fn pair(&mut self, i: usize, j: usize, o: &LawOut);
    /// A box wall on `i`.
    fn wall(&mut self, i: usize, o: &LawOut);
    /// The cruiser body on `i` (`-o.f` on the cruiser).
    fn body(&mut self, i: usize, o: &LawOut);
    /// A notch wall on `i` (`-o.f` on the cruiser).
    fn notch(&mut self, i: usize, o: &LawOut);
    /// Gravity on particle `i`.
    fn gravity(&mut self, i: usize, o: &LawOut);
    /// Gravity on the cruiser.
    fn cruiser_gravity(&mut self, o: &LawOut);
}

/// Evaluate every law on the candidates, feeding `sink`. Order: gravity, pairs,
/// walls, cruiser (a fixed order, so a run is bit-reproducible).
pub fn accumulate<S: ForceSink>(sys: &System, cand: &Candidates, ctx: &LawContext, sink: &mut S) {
    let p = &sys.particles;
    let (x, y, vx, vy, d) = (&p.x[..], &p.y[..], &p.vx[..], &p.vy[..], &p.d[..]);
    let half = sys.sim_box.half();

    if ctx.g != 0.0 {
        for (i, (&m, &yi)) in p.m.iter().zip(y).enumerate() {
            sink.gravity(i, &contact_laws::gravity(m, yi, ctx.g, half));
        }
        if let Some(c) = &sys.cruiser {
            sink.cruiser_gravity(&contact_laws::gravity(c.mass, c.pos[1], ctx.g, half));
        }
    }

    for &[i, j] in &cand.pairs {
        let (i, j) = (i as usize, j as usize);
        let dij = 0.5 * (d[i] + d[j]);
        let o = contact_laws::pair(
            [x[i] - x[j], y[i] - y[j]],
            [vx[i] - vx[j], vy[i] - vy[j]],
            dij,
            ctx.eps,
            ctx.b,
        );
        if o.overlap > 0.0 {
            sink.pair(i, j, &o);
        }
    }

    for &(i, w) in &cand.walls {
        let i = i as usize;
        let h = sys.sim_box.distance(w, x[i], y[i]);
        let o = contact_laws::wall(
            h,
            w.inward_normal(),
            d[i],
            ctx.eps_wall,
            ctx.wall_energy_factor,
        );
        if o.overlap > 0.0 {
            sink.wall(i, &o);
        }
    }

    if let Some(c) = &sys.cruiser {
        cruiser_contacts(c, sys, cand, ctx, sink);
    }
}

/// Particle-cruiser contacts with MODEL.md's channel rule: a centre in the notch
/// channel feels the three notch walls, any other centre the circular body.
fn cruiser_contacts<S: ForceSink>(
    c: &Cruiser,
    sys: &System,
    cand: &Candidates,
    ctx: &LawContext,
    sink: &mut S,
) {
    let p = &sys.particles;
    let segs = c.notch_segments();
    for &i in &cand.cruiser {
        let i = i as usize;
        let pos = [p.x[i], p.y[i]];
        if c.in_channel(pos) {
            let v_ic = [p.vx[i] - c.vel[0], p.vy[i] - c.vel[1]];
            for s in &segs {
                let o = contact_laws::notch_wall(
                    s.offset_to(pos),
                    s.normal,
                    v_ic,
                    p.d[i],
                    ctx.eps_wall,
                    ctx.b_notch,
                    ctx.wall_energy_factor,
                );
                if o.overlap > 0.0 {
                    sink.notch(i, &o);
                }
            }
        } else {
            let o = contact_laws::cruiser_body(
                [pos[0] - c.pos[0], pos[1] - c.pos[1]],
                p.d[i],
                c.radius,
                c.heading,
                ctx.eps,
            );
            if o.overlap > 0.0 {
                sink.body(i, &o);
            }
        }
    }
}

/// The integrator's sink: total force per particle and on the cruiser, plus the
/// energy terms and the largest relative pair overlap when `E` is true.
pub struct SumSink<'a, const E: bool> {
    /// Particle force x.
    pub fx: &'a mut [f64],
    /// Particle force y.
    pub fy: &'a mut [f64],
    /// Total force on the cruiser.
    pub fc: [f64; 2],
    /// Energy terms (only when `E`).
    pub energies: Energies,
    /// Largest relative overlap `delta / d_ij` of a pair or `(d_i - 2h) / d_i` of a
    /// wall contact (only when `E`); 1 means a centre reached its partner or the wall.
    pub max_overlap: f64,
    /// Largest relative particle-cruiser overlap (body or notch; only when `E`).
    pub max_cruiser_overlap: f64,
    /// Number of particles touching the cruiser (body or notch; only when `E`).
    pub cruiser_contacts: usize,
}

impl<'a, const E: bool> SumSink<'a, E> {
    /// A sink writing into the given force arrays (which must be zeroed first).
    pub fn new(fx: &'a mut [f64], fy: &'a mut [f64]) -> Self {
        Self {
            fx,
            fy,
            fc: [0.0; 2],
            energies: Energies::default(),
            max_overlap: 0.0,
            max_cruiser_overlap: 0.0,
            cruiser_contacts: 0,
        }
    }
}

impl<const E: bool> ForceSink for SumSink<'_, E> {
    const ENERGY: bool = E;
    #[inline(always)]
    fn pair(&mut self, i: usize, j: usize, o: &LawOut) {
        self.fx[i] += o.f[0];
        self.fy[i] += o.f[1];
        self.fx[j] -= o.f[0];
        self.fy[j] -= o.f[1];
        if E {
            self.energies.pair += o.v;
            self.max_overlap = self.max_overlap.max(o.overlap / o.scale);
        }
    }
    #[inline(always)]
    fn wall(&mut self, i: usize, o: &LawOut) {
        self.fx[i] += o.f[0];
        self.fy[i] += o.f[1];
        if E {
            self.energies.wall += o.v;
            self.max_overlap = self.max_overlap.max(o.overlap / o.scale);
        }
    }
    #[inline(always)]
    fn body(&mut self, i: usize, o: &LawOut) {
        self.fx[i] += o.f[0];
        self.fy[i] += o.f[1];
        self.fc[0] -= o.f[0];
        self.fc[1] -= o.f[1];
        if E {
            self.energies.cruiser += o.v;
            self.max_cruiser_overlap = self.max_cruiser_overlap.max(o.overlap / o.scale);
            self.cruiser_contacts += 1;
        }
    }
    #[inline(always)]
    fn notch(&mut self, i: usize, o: &LawOut) {
        self.fx[i] += o.f[0];
        self.fy[i] += o.f[1];
        self.fc[0] -= o.f[0];
        self.fc[1] -= o.f[1];
        if E {
            self.energies.notch += o.v;
            self.max_cruiser_overlap = self.max_cruiser_overlap.max(o.overlap / o.scale);
            self.cruiser_contacts += 1;
        }
    }
    #[inline(always)]
    fn gravity(&mut self, i: usize, o: &LawOut) {
        self.fy[i] += o.f[1];
        if E {
            self.energies.gravity += o.v;
        }
    }
    #[inline(always)]
    fn cruiser_gravity(&mut self, o: &LawOut) {
        self.fc[1] += o.f[1];
        if E {
            self.energies.gravity += o.v;
        }
    }
}

/// Every force and energy term per particle, for the `forces` command and tests.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Breakdown {
    /// Particle-particle force (spring + dashpot) per particle.
    pub pair: Vec<[f64; 2]>,
    /// Box-wall force per particle.
    pub wall: Vec<[f64; 2]>,
    /// Cruiser body force per particle.
    pub body: Vec<[f64; 2]>,
    /// Notch-wall force per particle.
    pub notch: Vec<[f64; 2]>,
    /// Gravity per particle.
    pub gravity: Vec<[f64; 2]>,
    /// Potential energy per particle: half of each pair's, all of its wall, body,
    /// notch and gravity terms.
    pub energy: Vec<f64>,
    /// Total force on the cruiser.
    pub cruiser_force: [f64; 2],
    /// Energy totals.
    pub energies: Energies,
}

impl Breakdown {
    /// Zeroed breakdown for `n` particles.
    pub fn new(n: usize) -> Self {
        Self {
            pair: vec![[0.0; 2]; n],
            wall: vec![[0.0; 2]; n],
            body: vec![[0.0; 2]; n],
            notch: vec![[0.0; 2]; n],
            gravity: vec![[0.0; 2]; n],
            energy: vec![0.0; n],
            ..Default::default()
        }
    }

    /// Total force on particle `i`.
    pub fn total(&self, i: usize) -> [f64; 2] {
        let mut f = [0.0; 2];
        for t in [
            &self.pair,
            &self.wall,
            &self.body,
            &self.notch,
            &self.gravity,
        ] {
            f[0] += t[i][0];
            f[1] += t[i][1];
        }
        f
    }
}

fn add(a: &mut [f64; 2], f: [f64; 2], s: f64) {
    a[0] += s * f[0];
    a[1] += s * f[1];
}

impl ForceSink for Breakdown {
    const ENERGY: bool = true;
    fn pair(&mut self, i: usize, j: usize, o: &LawOut) {
        add(&mut self.pair[i], o.f, 1.0);
        add(&mut self.pair[j], o.f, -1.0);
        self.energy[i] += 0.5 * o.v;
        self.energy[j] += 0.5 * o.v;
        self.energies.pair += o.v;
    }
    fn wall(&mut self, i: usize, o: &LawOut) {
        add(&mut self.wall[i], o.f, 1.0);
        self.energy[i] += o.v;
        self.energies.wall += o.v;
    }
    fn body(&mut self, i: usize, o: &LawOut) {
        add(&mut self.body[i], o.f, 1.0);
        add(&mut self.cruiser_force, o.f, -1.0);
        self.energy[i] += o.v;
        self.energies.cruiser += o.v;
    }
    fn notch(&mut self, i: usize, o: &LawOut) {
        add(&mut self.notch[i], o.f, 1.0);
        add(&mut self.cruiser_force, o.f, -1.0);
        self.energy[i] += o.v;
        self.energies.notch += o.v;
    }
    fn gravity(&mut self, i: usize, o: &LawOut) {
        add(&mut self.gravity[i], o.f, 1.0);
        self.energy[i] += o.v;
        self.energies.gravity += o.v;
    }
    fn cruiser_gravity(&mut self, o: &LawOut) {
        add(&mut self.cruiser_force, o.f, 1.0);
        self.energies.gravity += o.v;
    }
}
