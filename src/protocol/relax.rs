//! Protocol step 4: relaxation to convergence under the damped dynamics.
//!
//! Every `Delta_t` (a whole number of steps) the total potential
//! `V = V_elastic + V_G` is compared with its value one interval earlier:
//! `eta = |V(t) - V(t - Delta_t)| / |V(t - Delta_t)|`; the relaxation stops at the
//! first `eta < tolerance`, or at the time limit (reported as not converged).
//!
//! Optional (not in MODEL.md): with a force-balance tolerance, a check only
//! counts as converged if also the net external force `|sum F| / W` stayed below
//! it at every sample (each [`FORCE_SAMPLE`] steps) of the interval just ended.

use crate::engine::simulation::{BlowUp, Simulation};

/// The `eta` criterion on a series of potential energies, one per interval.
#[derive(Debug, Clone, PartialEq)]
pub struct EtaCriterion {
    /// Stop when `eta < tolerance`.
    pub tolerance: f64,
    prev: Option<f64>,
}

impl EtaCriterion {
    /// A fresh criterion (no previous value).
    pub fn new(tolerance: f64) -> Self {
        Self {
            tolerance,
            prev: None,
        }
    }

    /// Feed the next `V`; returns `eta` from the second value on.
    /// `0/0` counts as `eta = 0` (nothing changes); `x/0` as infinite.
    pub fn push(&mut self, v: f64) -> Option<f64> {
        let eta = self.prev.map(|p| {
            let diff = (v - p).abs();
            if diff == 0.0 {
                0.0
            } else {
                diff / p.abs()
            }
        });
        self.prev = Some(v);
        eta
    }

    /// Whether `eta` meets the tolerance.
    pub fn met(&self, eta: f64) -> bool {
        eta < self.tolerance
    }

    /// The last value fed (what the next `eta` is computed against).
    pub fn previous(&self) -> Option<f64> {
        self.prev
    }

    /// A criterion that continues from `previous` (a checkpoint's).
    pub fn resumed(tolerance: f64, previous: Option<f64>) -> Self {
        Self {
            tolerance,
            prev: previous,
        }
    }
}

/// How a relaxation ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelaxReport {
    /// Steps taken.
    pub steps: u64,
    /// Time taken.
    pub time: f64,
    /// Whether `eta < tolerance` was reached before the limit.
    pub converged: bool,
    /// The last `eta` (infinite if none was computed).
    pub eta: f64,
    /// Net external force over the weight, `|sum F| / W`, at the stop (NaN when
    /// the scene has no gravity).
    pub imbalance: f64,
}

/// Steps between force-balance samples when that criterion is on.
pub const FORCE_SAMPLE: u64 = 10;

/// Relaxation settings in steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelaxSettings {
    /// Steps per energy check (`Delta_t / dt`).
    pub steps_per_check: u64,
    /// Tolerance on `eta`.
    pub tolerance: f64,
    /// Step limit.
    pub max_steps: u64,
    /// Observer stride in steps.
    pub stride: u64,
    /// Optional force-balance tolerance on `|sum F| / W` (see the module doc).
    pub force_tolerance: Option<f64>,
}

/// Where a relaxation stands between two steps: with the simulation's state, all
/// a checkpoint needs to continue it exactly (the criterion's last energy, the
/// step count, the worst imbalance of the interval under way).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelaxProgress {
    /// Steps taken since the relaxation started.
    pub steps: u64,
    /// Simulated time at the start of the relaxation.
    pub start_time: f64,
    /// The potential energy at the last check (the criterion's previous value).
    pub previous_energy: Option<f64>,
    /// The last `eta` (infinite if none was computed yet).
    pub eta: f64,
    /// Largest force imbalance sampled in the check interval under way.
    pub worst_imbalance: f64,
}

/// Why a checkpointed relaxation stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RelaxStop {
    /// The dynamics blew up.
    #[error("{0}")]
    BlowUp(BlowUp),
    /// Saving a checkpoint failed (or the saver asked to stop).
    #[error("checkpoint: {0}")]
    Checkpoint(String),
}

/// Checkpoints of a relaxation: `save(sim, progress)` is called every `every`
/// steps (`every > 0`) between two steps, where the run can be continued from.
pub struct Checkpoints<'a> {
    /// Steps between two checkpoints.
    pub every: u64,
    /// Writes one; an error stops the relaxation.
    pub save: &'a mut dyn FnMut(&Simulation, &RelaxProgress) -> Result<(), String>,
}

/// Run `sim` until `eta < tolerance` or the step limit. `observe(sim, k)` is called
/// at step `k = 0` and every `stride` steps (it must not change the state).
pub fn relax(
    sim: &mut Simulation,
    s: &RelaxSettings,
    observe: &mut dyn FnMut(&mut Simulation, u64),
) -> Result<RelaxReport, BlowUp> {
    relax_resumable(sim, s, observe, None, None).map_err(|e| match e {
        RelaxStop::BlowUp(b) => b,
        RelaxStop::Checkpoint(_) => unreachable!("no checkpoints were asked for"),
    })
}

/// [`relax`], optionally continued from `from` (a checkpoint restored into `sim`:
/// step 0 is then not observed again) and writing `checkpoints`. The chunks of
/// [`Simulation::run`] only split at the checkpoints, which changes no bit, so the
/// result is that of one uninterrupted [`relax`].
pub fn relax_resumable(
    sim: &mut Simulation,
    s: &RelaxSettings,
    observe: &mut dyn FnMut(&mut Simulation, u64),
    from: Option<RelaxProgress>,
    mut checkpoints: Option<Checkpoints>,
) -> Result<RelaxReport, RelaxStop> {
    let (mut crit, t0, mut eta, mut k, mut worst) = match from {
        None => {
            let mut crit = EtaCriterion::new(s.tolerance);
            crit.push(sim.energies().potential());
            let t0 = sim.sys.time;
            observe(sim, 0);
            (crit, t0, f64::INFINITY, 0u64, 0.0f64)
        }
        Some(p) => (
            EtaCriterion::resumed(s.tolerance, p.previous_energy),
            p.start_time,
            p.eta,
            p.steps,
            p.worst_imbalance,
        ),
    };
    let sampling = s.force_tolerance.is_some();
    let every = checkpoints.as_ref().map_or(0, |c| c.every);
    // A fresh relaxation is checkpointed at its start too (what came before it,
    // e.g. the overlap removal, is then never redone).
    if let (None, Some(c)) = (from, &mut checkpoints) {
        let p = RelaxProgress {
            steps: 0,
            start_time: t0,
            previous_energy: crit.previous(),
            eta,
            worst_imbalance: worst,
        };
        (c.save)(sim, &p).map_err(RelaxStop::Checkpoint)?;
    }
    while k < s.max_steps {
        // Run to the next observation, check, sample or checkpoint, whichever
        // comes first.
        let next_obs = (k / s.stride + 1) * s.stride;
        let next_chk = (k / s.steps_per_check + 1) * s.steps_per_check;
        let mut target = next_obs.min(next_chk).min(s.max_steps);
        if sampling {
            target = target.min((k / FORCE_SAMPLE + 1) * FORCE_SAMPLE);
        }
        if let Some(q) = k.checked_div(every) {
            target = target.min((q + 1) * every);
        }
        sim.run(target - k).map_err(RelaxStop::BlowUp)?;
        k = target;
        if sampling && k.is_multiple_of(FORCE_SAMPLE) {
            worst = worst.max(sim.force_imbalance());
        }
        if k.is_multiple_of(s.stride) {
            observe(sim, k);
        }
        if k.is_multiple_of(s.steps_per_check) {
            if let Some(e) = crit.push(sim.energies().potential()) {
                eta = e;
                let balanced = s.force_tolerance.is_none_or(|tol| worst < tol);
                if crit.met(e) && balanced {
                    return Ok(RelaxReport {
                        steps: k,
                        time: sim.sys.time - t0,
                        converged: true,
                        eta,
                        imbalance: sim.force_imbalance(),
                    });
                }
            }
            worst = 0.0;
        }
        if let Some(c) = &mut checkpoints {
            if k.is_multiple_of(c.every) && k < s.max_steps {
                let p = RelaxProgress {
                    steps: k,
                    start_time: t0,
                    previous_energy: crit.previous(),
                    eta,
                    worst_imbalance: worst,
                };
                (c.save)(sim, &p).map_err(RelaxStop::Checkpoint)?;
            }
        }
    }
    Ok(RelaxReport {
        steps: k,
        time: sim.sys.time - t0,
        converged: false,
        eta,
        imbalance: sim.force_imbalance(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eta_stops_where_the_definition_says() {
        // V_k = 100 (1 + 0.5^k): eta_k = |V_k - V_{k-1}| / V_{k-1}.
        let series: Vec<f64> = (0..40).map(|k| 100.0 * (1.0 + 0.5f64.powi(k))).collect();
        let tol = 1e-5;
        let mut expected = None;
        for k in 1..series.len() {
            if ((series[k] - series[k - 1]) / series[k - 1]).abs() < tol {
                expected = Some(k);
                break;
            }
        }
        let mut c = EtaCriterion::new(tol);
        let mut got = None;
        for (k, v) in series.iter().enumerate() {
            if let Some(e) = c.push(*v) {
                if c.met(e) {
                    got = Some(k);
                    break;
                }
            }
        }
        assert!(expected.is_some());
        assert_eq!(got, expected);
        // A first value alone never converges.
        assert_eq!(EtaCriterion::new(1.0).push(5.0), None);
        // Constant series: eta = 0 even at V = 0.
        let mut c = EtaCriterion::new(1e-5);
        c.push(0.0);
        assert_eq!(c.push(0.0), Some(0.0));
    }
}
