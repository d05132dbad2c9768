//! Per-particle stress: the particle's virial share over its cell's area,
//! `sigma_i = W_i / A_i` ([`super::virial`], [`super::cells`]), compressive
//! positive.

use super::cells::Cells;
use super::contacts::Contact;
use super::tensor::Tensor2;
use super::virial::particle_virials;
use crate::model::system::System;

/// The stress of one particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleStress {
    /// The area divided by: the radical cell, or the disc's area if the cell is empty.
    pub area: f64,
    /// Whether `area` is the cell (false: the disc's area, see [`super::cells`]).
    pub from_cell: bool,
    /// Virial share `W_i`.
    pub virial: Tensor2,
    /// `sigma_i = W_i / area`.
    pub sigma: Tensor2,
    /// Number of contacts.
    pub contacts: u32,
}

/// The stress of every particle of `sys` (storage order), from its contacts and
/// its cells ([`super::cells::radical_cells`] of the same state).
pub fn particle_stresses(sys: &System, contacts: &[Contact], cells: &Cells) -> Vec<ParticleStress> {
    let n = sys.particles.len();
    let (w, z) = particle_virials(n, contacts);
    (0..n)
        .map(|i| {
            let from_cell = cells.area[i] > 0.0;
            let a = 0.5 * sys.particles.d[i];
            let area = if from_cell {
                cells.area[i]
            } else {
                std::f64::consts::PI * a * a
            };
            ParticleStress {
                area,
                from_cell,
                virial: w[i],
                sigma: w[i].scaled(1.0 / area),
                contacts: z[i],
            }
        })
        .collect()
}
