//! Averages over snapshots (ejections, configurations) of cruiser-frame fields
//! and of the cruiser's surface load.
//!
//! A node's mean is over the snapshots in which it was inside the box
//! ([`super::field::StressField::inside`]), so a wall that comes into the window
//! in some configurations does not dilute the others; each node keeps its count.
//! The maps show the invariants of the mean tensor (the pressure is linear, so it
//! is also the mean pressure; the shear is that of the mean stress, not the mean
//! of the snapshots' shears). The pressure's standard error over snapshots is
//! kept per node.

use super::field::{Grid, StressField};
use super::surface_load::LoadBin;
use super::tensor::Tensor2;

/// Running sums of fields on one grid.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldMean {
    /// The common grid.
    pub grid: Grid,
    sum: Vec<Tensor2>,
    sum_p: Vec<f64>,
    sum_p2: Vec<f64>,
    count: Vec<u32>,
    /// Snapshots added.
    pub snapshots: u32,
}

/// A mean field.
#[derive(Debug, Clone, PartialEq)]
pub struct MeanField {
    /// The grid.
    pub grid: Grid,
    /// Mean stress per node (zero where `count` is 0).
    pub sigma: Vec<Tensor2>,
    /// Snapshots in which the node was inside the box.
    pub count: Vec<u32>,
    /// Standard error of the mean pressure (needs a count of 2 or more).
    pub pressure_se: Vec<Option<f64>>,
}

impl FieldMean {
    /// Empty sums on `grid`.
    pub fn new(grid: Grid) -> Self {
        let n = grid.len();
        Self {
            grid,
            sum: vec![Tensor2::ZERO; n],
            sum_p: vec![0.0; n],
            sum_p2: vec![0.0; n],
            count: vec![0; n],
            snapshots: 0,
        }
    }

    /// Add a field computed on the same grid.
    pub fn add(&mut self, f: &StressField) -> Result<(), String> {
        if f.grid != self.grid {
            return Err(format!(
                "a field on grid {:?} cannot be averaged with fields on {:?}",
                f.grid, self.grid
            ));
        }
        for k in 0..self.sum.len() {
            if f.inside[k] {
                let s = &f.sigma[k];
                self.sum[k].add_scaled(s, 1.0);
                let p = s.pressure();
                self.sum_p[k] += p;
                self.sum_p2[k] += p * p;
                self.count[k] += 1;
            }
        }
        self.snapshots += 1;
        Ok(())
    }

    /// The means.
    pub fn mean(&self) -> MeanField {
        let n = self.sum.len();
        let mut sigma = vec![Tensor2::ZERO; n];
        let mut se = vec![None; n];
        for k in 0..n {
            let c = self.count[k];
            if c == 0 {
                continue;
            }
            let cf = c as f64;
            sigma[k] = self.sum[k].scaled(1.0 / cf);
            if c >= 2 {
                let m = self.sum_p[k] / cf;
                let var = ((self.sum_p2[k] - cf * m * m) / (cf - 1.0)).max(0.0);
                se[k] = Some((var / cf).sqrt());
            }
        }
        MeanField {
            grid: self.grid,
            sigma,
            count: self.count.clone(),
            pressure_se: se,
        }
    }
}

/// Running sums of surface loads with one bin layout.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadMean {
    sum: Vec<LoadBin>,
    /// Snapshots added.
    pub snapshots: u32,
}

impl LoadMean {
    /// Empty sums with the layout of `bins` (their values are ignored).
    pub fn new(bins: &[LoadBin]) -> Self {
        let sum = bins
            .iter()
            .map(|b| LoadBin {
                contacts: 0,
                force: [0.0; 2],
                normal: 0.0,
                tangential: 0.0,
                ..*b
            })
            .collect();
        Self { sum, snapshots: 0 }
    }

    /// Add one snapshot's bins (same layout).
    pub fn add(&mut self, bins: &[LoadBin]) -> Result<(), String> {
        // Bin ends come from the segment ends in world coordinates: equal to
        // rounding for the same geometry anywhere in the box.
        let near = |x: f64, y: f64| (x - y).abs() <= 1e-9 * (1.0 + x.abs());
        if bins.len() != self.sum.len()
            || bins
                .iter()
                .zip(&self.sum)
                .any(|(a, b)| a.part != b.part || !near(a.lo, b.lo) || !near(a.length, b.length))
        {
            return Err("surface loads with different bins cannot be averaged".into());
        }
        for (s, b) in self.sum.iter_mut().zip(bins) {
            s.contacts += b.contacts;
            s.force[0] += b.force[0];
            s.force[1] += b.force[1];
            s.normal += b.normal;
            s.tangential += b.tangential;
        }
        self.snapshots += 1;
        Ok(())
    }

    /// Mean bins; `contacts` is the total over the snapshots.
    pub fn mean(&self) -> Vec<LoadBin> {
        let k = 1.0 / f64::from(self.snapshots.max(1));
        self.sum
            .iter()
            .map(|s| LoadBin {
                force: [s.force[0] * k, s.force[1] * k],
                normal: s.normal * k,
                tangential: s.tangential * k,
                ..*s
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::stress::frame::Frame;
    use crate::analysis::stress::kernel::Lucy;

    fn field(grid: Grid, p: &[f64], inside: &[bool]) -> StressField {
        StressField {
            grid,
            frame: Frame::lab(),
            kernel: Lucy::new(1.0),
            sigma: p
                .iter()
                .map(|&v| Tensor2 {
                    xx: v,
                    xy: 0.0,
                    yx: 0.0,
                    yy: v,
                })
                .collect(),
            inside: inside.to_vec(),
        }
    }

    #[test]
    fn mean_counts_only_nodes_inside_the_box() {
        let g = Grid::covering([0.0, 0.0], [1.0, 0.0], 1.0);
        assert_eq!(g.len(), 2);
        let mut m = FieldMean::new(g);
        m.add(&field(g, &[1.0, 5.0], &[true, true])).unwrap();
        m.add(&field(g, &[3.0, 7.0], &[true, false])).unwrap();
        m.add(&field(g, &[2.0, 9.0], &[true, false])).unwrap();
        let r = m.mean();
        assert_eq!(r.count, vec![3, 1]);
        assert_eq!(r.sigma[0].pressure(), 2.0);
        assert_eq!(r.sigma[1].pressure(), 5.0);
        // Sample std of (1, 3, 2) is 1: SE = 1/sqrt(3).
        assert!((r.pressure_se[0].unwrap() - 1.0 / 3f64.sqrt()).abs() < 1e-15);
        assert_eq!(r.pressure_se[1], None);
        let other = Grid::covering([0.0, 0.0], [2.0, 0.0], 1.0);
        assert!(m.add(&field(other, &[0.0; 3], &[true; 3])).is_err());
    }
}
