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

/// Run `sim` until `eta < tolerance` or the step limit. `observe(sim, k)` is called
/// at step `k = 0` and every `stride` steps (it must not change the state).
pub fn relax(
    sim: &mut Simulation,
    s: &RelaxSettings,
    observe: &mut dyn FnMut(&mut Simulation, u64),
) -> Result<RelaxReport, BlowUp> {
    let mut crit = EtaCriterion::new(s.tolerance);
    crit.push(sim.energies().potential());
    let t0 = sim.sys.time;
    let mut eta = f64::INFINITY;
    let mut k = 0u64;
    // Largest imbalance seen in the current check interval.
    let mut worst = 0.0f64;
    let sampling = s.force_tolerance.is_some();
    observe(sim, 0);
    while k < s.max_steps {
        // Run to the next observation, check or sample, whichever comes first.
        let next_obs = (k / s.stride + 1) * s.stride;
        let next_chk = (k / s.steps_per_check + 1) * s.steps_per_check;
        let mut target = next_obs.min(next_chk).min(s.max_steps);
        if sampling {
            target = target.min((k / FORCE_SAMPLE + 1) * FORCE_SAMPLE);
        }
        sim.run(target - k)?;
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
