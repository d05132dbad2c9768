//! The stress of one state, all of it: contacts, per-particle stress, the
//! cruiser's surface load, and the coarse-grained field in the lab frame (the
//! whole box) and in the cruiser frame (a window around it).

use super::cells::{radical_cells, CellSpec, Cells};
use super::contacts::{collect_state, Contact, StressError};
use super::field::{coarse_grain, Grid, StressField};
use super::frame::Frame;
use super::kernel::Lucy;
use super::particle::{particle_stresses, ParticleStress};
use super::surface_load::{surface_load, LoadSpec, SurfaceLoad};
use super::tensor::Tensor2;
use super::virial::total_virial;
use crate::model::params::ModelParams;
use crate::model::system::System;

/// Every setting of the stress tools.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StressSpec {
    /// Cells of the per-particle stress.
    pub cells: CellSpec,
    /// Bins of the surface load.
    pub load: LoadSpec,
    /// Lucy cutoff `c` of the fields (length).
    pub cutoff: f64,
    /// Grid spacing of the fields (length).
    pub spacing: f64,
    /// Half side of the cruiser-frame window, in cruiser radii.
    pub window: f64,
}

impl Default for StressSpec {
    fn default() -> Self {
        Self {
            cells: CellSpec::default(),
            load: LoadSpec::default(),
            cutoff: 3.0,
            spacing: 0.3,
            window: 2.5,
        }
    }
}

impl StressSpec {
    /// Check the settings; errors name the command-line option.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v > lo && v <= hi {
                Ok(())
            } else {
                Err(format!(
                    "{name} = {v} is out of range: allowed ({lo}, {hi}]"
                ))
            }
        };
        pos("--cutoff", self.cutoff, 0.0, 100.0)?;
        pos("--spacing", self.spacing, 0.0, self.cutoff)?;
        pos("--window", self.window, 0.0, 100.0)?;
        pos("--pixel", self.cells.pixel, 0.0, 1.0)?;
        if !(self.cells.cap.is_finite() && self.cells.cap >= 0.0 && self.cells.cap <= 10.0) {
            return Err(format!(
                "--cap = {} is out of range: allowed [0, 10]",
                self.cells.cap
            ));
        }
        Ok(())
    }

    /// The kernel.
    pub fn kernel(&self) -> Lucy {
        Lucy::new(self.cutoff)
    }

    /// The cruiser-frame grid for a cruiser of radius `r`.
    pub fn cruiser_grid(&self, r: f64) -> Grid {
        Grid::centred(self.window * r, self.spacing)
    }
}

/// The stress of one state.
#[derive(Debug, Clone, PartialEq)]
pub struct SnapshotStress {
    /// Every contact.
    pub contacts: Vec<Contact>,
    /// The cells.
    pub cells: Cells,
    /// Per particle, storage order.
    pub particles: Vec<ParticleStress>,
    /// Total virial.
    pub virial: Tensor2,
    /// The cruiser's surface load (if the scene has a cruiser).
    pub load: Option<SurfaceLoad>,
    /// Field over the whole box plus one cutoff, lab frame (if asked for).
    pub lab: Option<StressField>,
    /// Field in the cruiser-frame window (if the scene has a cruiser).
    pub cruiser: Option<StressField>,
    /// Kinetic part `sum m |v|^2` over the trace of the contact virial: the size
    /// of the streaming stress the contact stress leaves out.
    pub kinetic_ratio: f64,
}

/// The stress of `sys` under `model`; `lab`: also the whole-box field.
pub fn analyse(
    sys: &System,
    model: &ModelParams,
    spec: &StressSpec,
    lab: bool,
) -> Result<SnapshotStress, StressError> {
    let contacts = collect_state(sys, model)?;
    let cells = radical_cells(sys, &spec.cells);
    let particles = particle_stresses(sys, &contacts, &cells);
    let virial = total_virial(&contacts);
    let kernel = spec.kernel();
    let load = sys
        .cruiser
        .as_ref()
        .map(|c| surface_load(c, &contacts, &spec.load));
    let lab = lab.then(|| {
        coarse_grain(
            &contacts,
            &Frame::lab(),
            &kernel,
            Grid::box_with_margin(&sys.sim_box, spec.cutoff, spec.spacing),
            &sys.sim_box,
        )
    });
    let cruiser = sys.cruiser.as_ref().map(|c| {
        coarse_grain(
            &contacts,
            &Frame::cruiser(c),
            &kernel,
            spec.cruiser_grid(c.radius),
            &sys.sim_box,
        )
    });
    let p = &sys.particles;
    let two_k: f64 = (0..p.len())
        .map(|i| p.m[i] * (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i]))
        .sum();
    let tr = virial.xx + virial.yy;
    Ok(SnapshotStress {
        contacts,
        cells,
        particles,
        virial,
        load,
        lab,
        cruiser,
        kinetic_ratio: if tr > 0.0 { two_k / tr } else { 0.0 },
    })
}
