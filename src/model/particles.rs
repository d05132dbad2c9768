//! The granular particles: frictionless discs, stored as a structure of arrays.
//!
//! Flat `Vec<f64>` per field keeps the hot loops cache-friendly and vectorisable.
//! `id` is the particle's permanent label: storage order may change (sorting for
//! locality, removal), ids never do, and outputs are written in id order.

/// All particles, one array per field.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// Permanent label.
    pub id: Vec<u64>,
    /// Diameter `d_i`.
    pub d: Vec<f64>,
    /// Mass `m_i`.
    pub m: Vec<f64>,
    /// `1 / m_i`, cached for the integrator.
    pub inv_m: Vec<f64>,
    /// Position x.
    pub x: Vec<f64>,
    /// Position y.
    pub y: Vec<f64>,
    /// Velocity x.
    pub vx: Vec<f64>,
    /// Velocity y.
    pub vy: Vec<f64>,
    /// Force x from the last evaluation.
    pub fx: Vec<f64>,
    /// Force y from the last evaluation.
    pub fy: Vec<f64>,
}

impl Particles {
    /// Number of particles.
    #[inline]
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// No particles at all.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Append one particle at rest.
    pub fn push(&mut self, id: u64, d: f64, m: f64, pos: [f64; 2], vel: [f64; 2]) {
        self.id.push(id);
        self.d.push(d);
        self.m.push(m);
        self.inv_m.push(1.0 / m);
        self.x.push(pos[0]);
        self.y.push(pos[1]);
        self.vx.push(vel[0]);
        self.vy.push(vel[1]);
        self.fx.push(0.0);
        self.fy.push(0.0);
    }

    /// Keep only the particles for which `keep(index)` is true, preserving order.
    pub fn retain(&mut self, keep: impl Fn(usize) -> bool) {
        let idx: Vec<usize> = (0..self.len()).filter(|&i| keep(i)).collect();
        self.permute(&idx);
    }

    /// Reorder (or subset) storage: new slot `k` holds old particle `order[k]`.
    pub fn permute(&mut self, order: &[usize]) {
        fn take<T: Copy>(v: &mut Vec<T>, order: &[usize]) {
            *v = order.iter().map(|&i| v[i]).collect();
        }
        take(&mut self.id, order);
        take(&mut self.d, order);
        take(&mut self.m, order);
        take(&mut self.inv_m, order);
        take(&mut self.x, order);
        take(&mut self.y, order);
        take(&mut self.vx, order);
        take(&mut self.vy, order);
        take(&mut self.fx, order);
        take(&mut self.fy, order);
    }

    /// Storage indices sorted by id (the output order).
    pub fn order_by_id(&self) -> Vec<usize> {
        let mut o: Vec<usize> = (0..self.len()).collect();
        o.sort_by_key(|&i| self.id[i]);
        o
    }

    /// Largest diameter (0 if empty).
    pub fn max_diameter(&self) -> f64 {
        self.d.iter().copied().fold(0.0, f64::max)
    }

    /// Total kinetic energy `sum m v^2 / 2`.
    pub fn kinetic_energy(&self) -> f64 {
        let mut k = 0.0;
        for i in 0..self.len() {
            k += 0.5 * self.m[i] * (self.vx[i] * self.vx[i] + self.vy[i] * self.vy[i]);
        }
        k
    }
}
