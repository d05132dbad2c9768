//! What the law loop feeds: the integrator's sums ([`SumSink`]) and the
//! per-particle diagnostic breakdown ([`Breakdown`]).

use super::law_loop::{Energies, ForceSink};
use crate::model::contact_laws::LawOut;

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
    /// Power dissipated by the pair dashpots (always summed: the energy budget).
    pub power_pair: f64,
    /// Power dissipated by the notch dashpots (always summed).
    pub power_notch: f64,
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
            power_pair: 0.0,
            power_notch: 0.0,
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
        self.power_pair += o.power;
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
        self.power_notch += o.power;
        if E {
            self.energies.notch += o.v;
            self.max_cruiser_overlap = self.max_cruiser_overlap.max(o.overlap / o.scale);
            self.cruiser_contacts += 1;
        }
    }
    #[inline(always)]
    fn gravity(&mut self, i: usize, o: &LawOut) {
        // `o.f[0]` is an exact 0.0 unless gravity is tilted.
        self.fx[i] += o.f[0];
        self.fy[i] += o.f[1];
        if E {
            self.energies.gravity += o.v;
        }
    }
    #[inline(always)]
    fn cruiser_gravity(&mut self, o: &LawOut) {
        self.fc[0] += o.f[0];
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
