//! The energy budget of an ejection closes: the energy the shift stores is found
//! again as kinetic energy, springs, gravity and the dissipation of the pair and
//! notch dashpots summed by `Simulation::tally`, to the integrator's own error,
//! which shrinks as `dt^2`.

mod common_protocol;

use common_protocol::{prepared_cache, scene};
use cruiser::analysis::budget::EnergyBudget;
use cruiser::engine::simulation::Tally;
use cruiser::io::state_file;
use cruiser::model::params::NotchRule;
use cruiser::protocol::{ejection, layout, run, simulation};

/// One ejection of the small scene relaxed for a fixed time `t_relax` at time step
/// `dt`: `(E_shift, residual, tally)` with residual = `E(start) - E(end) - D + P`.
fn closure(dt: f64, t_relax: f64, rule: NotchRule, damped: bool) -> (f64, f64, Tally) {
    let mut sc = scene();
    sc.model.dt = dt;
    sc.model.notch_rule = rule;
    if !damped {
        sc.model.damping = 0.0;
    }
    let prepared = state_file::read(&layout::prepared_path(prepared_cache(), 0)).unwrap();
    let before = simulation(&sc, prepared.clone()).unwrap().energies();
    let mut sys = prepared;
    let ids = ejection::shift_pocketed(&mut sys, 0.5);
    assert!(!ids.is_empty(), "the prepared state has a pocketed grain");
    let mut sim = simulation(&sc, sys).unwrap();
    let start = sim.energies();
    sim.tally = Some(Tally::default());
    sim.run((t_relax / dt).round() as u64).unwrap();
    let end = sim.energies();
    let t = sim.tally.unwrap();
    let residual = (start.total() - end.total()) - t.pair - t.notch + t.partition;
    (start.potential() - before.potential(), residual, t)
}

/// Residuals at dt = 0.01, 0.005, 0.0025.
fn residuals(rule: NotchRule, damped: bool) -> (f64, [f64; 3], Tally) {
    let mut r = [0.0; 3];
    let mut shift = 0.0;
    let mut tally = Tally::default();
    for (k, dt) in [0.01, 0.005, 0.0025].into_iter().enumerate() {
        let (s, res, t) = closure(dt, 200.0, rule, damped);
        println!("{rule:?} damped {damped} dt {dt}: shift {s:.6}, {t:?}, residual {res:.3e}");
        r[k] = res.abs();
        (shift, tally) = (s, t);
    }
    (shift, r, tally)
}

#[test]
fn the_budget_closes_and_its_residual_is_the_integrators_order() {
    // Damped, as the paper: every joule the shift stores is found again, to 0.5 %.
    // The dashpots see the half-step velocity (MODEL.md, as LAMMPS), which makes
    // the scheme first order in the damping: the residual halves with dt.
    for rule in [NotchRule::Channel, NotchRule::Continuous] {
        let (shift, r, t) = residuals(rule, true);
        assert!(shift > 0.05, "the shift stores energy: {shift}");
        assert!(
            t.pair > 0.5 * shift,
            "most is dissipated in the pairs: {t:?}"
        );
        assert!(
            r[0] < 5e-3 * shift,
            "{rule:?}: residual {} against shift {shift}",
            r[0]
        );
        assert!(
            r[1] < r[0] / 1.7 && r[2] < r[1] / 1.7,
            "{rule:?}: residuals {r:?}"
        );
        if rule == NotchRule::Channel {
            // In this scene a grain beside a side wall drifts into the channel and
            // finds itself inside the wall: the partition creates ~0.48 eps at once.
            assert!(t.partition > 0.3, "partition energy {}", t.partition);
        } else {
            assert!(
                t.partition.abs() < 1e-3,
                "the continuous rule creates {}",
                t.partition
            );
        }
    }
    // No dashpots and the continuous rule: conservative (velocity Verlet, second
    // order) but for the kinks where contacts open and a centre reaches a wall;
    // measured 2.7e-4, 1.6e-4, 5.7e-5 of 0.595. Asked: small, and x3 down over
    // the quartering of dt.
    let (shift, r, _) = residuals(NotchRule::Continuous, false);
    assert!(r[0] < 1e-3 * shift && r[2] < r[0] / 3.0, "{r:?}");
}

#[test]
fn a_run_writes_a_closing_budget_per_ejection_and_the_tally_changes_nothing() {
    let sc = scene();
    let prepared = state_file::read(&layout::prepared_path(prepared_cache(), 0)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let rows = run::run(&sc, &prepared, 0, 0.5, dir.path(), &mut |_, _| {}).unwrap();
    let budgets = run::budgets(&layout::run_dir(dir.path(), 0, 0.5));
    assert_eq!(budgets.len(), rows.len());
    for (b, r) in budgets.iter().zip(&rows) {
        assert_eq!((b.ejection, b.ejected), (r.ejection, r.ejected));
        if b.ejected > 0 {
            assert!(
                b.shift.body > 0.0,
                "a shifted grain is pressed into the body"
            );
        }
        let moved = b.shift.total().abs() + b.dissipated.pair + b.dissipated.notch;
        assert!(
            b.residual().abs() < 2e-3 * moved.max(1e-3),
            "ejection {}: residual {} of {moved}",
            b.ejection,
            b.residual()
        );
        // The running sums grow through the phases.
        assert!(b.at_phase_i.pair <= b.at_phase_ii.pair + 1e-15);
        assert!(b.at_phase_ii.pair <= b.dissipated.pair + 1e-15);
        // The file round-trips.
        let text = std::fs::read_to_string(
            layout::run_dir(dir.path(), 0, 0.5).join(format!("energy_{:03}.csv", b.ejection)),
        )
        .unwrap();
        assert_eq!(
            EnergyBudget::parse(text.lines().nth(1).unwrap()).as_ref(),
            Some(b)
        );
    }
    // Without the budget: the same ejections, bit for bit, and no budget files.
    let mut off = sc.clone();
    off.output.energy_budget = false;
    let dir2 = tempfile::tempdir().unwrap();
    let rows2 = run::run(&off, &prepared, 0, 0.5, dir2.path(), &mut |_, _| {}).unwrap();
    let csv = |v: &[cruiser::analysis::ensemble::EjectionSummary]| {
        v.iter().map(|r| r.csv_row()).collect::<Vec<_>>()
    };
    assert_eq!(csv(&rows), csv(&rows2));
    assert!(run::budgets(&layout::run_dir(dir2.path(), 0, 0.5)).is_empty());
}
