//! Checks of what a resume would build on: a run directory or a prepared packing
//! that was truncated or edited by hand, or copied from another scenario, is
//! found before any work, with what is wrong and what to delete. Nothing is
//! deleted or rewritten here: the user decides, and a rerun after the deletion
//! redoes exactly what was removed (every ejection is deterministic).
//!
//! A run directory must hold `ejection_001.csv .. ejection_NNN.csv` without a
//! gap, each exactly as written (the header and one row for this run and this
//! `N`, with its final newline), and a `state_NNN.csv` (if any) that is a state
//! of the prepared packing (same box, the same particles by id and diameter,
//! the same cruiser). A missing or damaged `series_NNN.csv` only loses that
//! ejection's time series: it is a warning, the run goes on.

use super::run::SERIES_HEADER;
use crate::analysis::ensemble::{EjectionSummary, SUMMARY_HEADER};
use crate::io::scenario::Scenario;
use crate::io::state_file;
use crate::model::system::System;
use std::path::Path;

/// Numbered files `PREFIX_NNN.csv` in `dir`, sorted by number.
fn numbered(dir: &Path, prefix: &str) -> Vec<u32> {
    let mut v: Vec<u32> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(|e| {
            let n = e.ok()?.file_name().to_string_lossy().into_owned();
            n.strip_prefix(prefix)?.strip_suffix(".csv")?.parse().ok()
        })
        .collect();
    v.sort_unstable();
    v
}

/// The advice for damage first found at ejection `n` of the run in `dir`.
fn delete_from(dir: &Path, n: u32) -> String {
    format!(
        "delete {} and every later ejection_, series_, state_ and friction_ file of {} (or the whole directory); the rerun redoes those ejections from the last state kept, or from the prepared packing, and rewrites identical files",
        dir.join(format!("ejection_{n:03}.csv")).display(),
        dir.display()
    )
}

/// Whether `sys` is a state of the `prepared` packing: the same box, particles
/// (ids, diameters, masses) and cruiser geometry. Returns what differs.
pub fn same_packing(sys: &System, prepared: &System) -> Result<(), String> {
    if sys.sim_box.side != prepared.sim_box.side {
        return Err(format!(
            "box side {} instead of {}",
            sys.sim_box.side, prepared.sim_box.side
        ));
    }
    let (p, q) = (&sys.particles, &prepared.particles);
    if p.len() != q.len() {
        return Err(format!("{} particles instead of {}", p.len(), q.len()));
    }
    let (op, oq) = (p.order_by_id(), q.order_by_id());
    for (&i, &j) in op.iter().zip(&oq) {
        if p.id[i] != q.id[j] {
            return Err(format!("particle id {} is not in the packing", p.id[i]));
        }
        if p.d[i] != q.d[j] || p.m[i] != q.m[j] {
            return Err(format!(
                "particle id {} has diameter {} and mass {} instead of {} and {}",
                p.id[i], p.d[i], p.m[i], q.d[j], q.m[j]
            ));
        }
    }
    match (&sys.cruiser, &prepared.cruiser) {
        (None, None) => Ok(()),
        (Some(a), Some(b))
            if a.radius == b.radius
                && a.mass == b.mass
                && a.notch == b.notch
                && a.heading == b.heading =>
        {
            Ok(())
        }
        (Some(a), Some(b)) => Err(format!(
            "a cruiser of radius {}, mass {}, heading ({}, {}) instead of {}, {}, ({}, {})",
            a.radius,
            a.mass,
            a.heading[0],
            a.heading[1],
            b.radius,
            b.mass,
            b.heading[0],
            b.heading[1]
        )),
        (a, _) => Err(format!(
            "{} cruiser",
            if a.is_some() { "an unexpected" } else { "no" }
        )),
    }
}

/// Check a prepared packing read back from `path` against the scenario.
pub fn check_prepared(
    sc: &Scenario,
    sys: &System,
    path: &Path,
    configuration: u32,
) -> Result<(), String> {
    let l = sc.packing.box_side();
    let n = sc.packing.n_small + sc.packing.n_large;
    let what = if sys.sim_box.side != l {
        Some(format!(
            "its box side is {}, the scenario's L is {l}",
            sys.sim_box.side
        ))
    } else if sys.particles.len() > n {
        Some(format!(
            "it holds {} particles, more than the scenario's {n}",
            sys.particles.len()
        ))
    } else if sys.cruiser.is_some() != sc.cruiser.enabled {
        Some(format!(
            "it {} a cruiser and the scenario {}",
            if sys.cruiser.is_some() {
                "has"
            } else {
                "has no"
            },
            if sc.cruiser.enabled {
                "has one"
            } else {
                "has none"
            }
        ))
    } else {
        None
    };
    match what {
        None => Ok(()),
        Some(w) => Err(format!(
            "{} is not a packing of this scenario ({w}): it was copied from another scenario or edited; delete it and the runs of configuration {configuration} (runs/c{configuration:03}_d*) to prepare it again",
            path.display()
        )),
    }
}

/// What [`check_run`] found that does not stop the run.
pub type Warnings = Vec<String>;

/// Check the run directory `dir` of `(configuration, delta)` before resuming it
/// from `prepared`. `Err`: the run must not go on (what is wrong, what to
/// delete); `Ok`: warnings to show.
pub fn check_run(
    dir: &Path,
    configuration: u32,
    delta: f64,
    prepared: &System,
) -> Result<Warnings, String> {
    let mut warnings = Vec::new();
    if !dir.exists() {
        return Ok(warnings);
    }
    let ejections = numbered(dir, "ejection_");
    for (k, &n) in ejections.iter().enumerate() {
        let want = k as u32 + 1;
        if n != want {
            return Err(format!(
                "{} is missing while {} exists: {}",
                dir.join(format!("ejection_{want:03}.csv")).display(),
                dir.join(format!("ejection_{n:03}.csv")).display(),
                delete_from(dir, want)
            ));
        }
        let f = dir.join(format!("ejection_{n:03}.csv"));
        let text = std::fs::read_to_string(&f).map_err(|e| format!("{}: {e}", f.display()))?;
        let row = text.lines().nth(1).and_then(EjectionSummary::parse);
        let problem = match &row {
            None => Some("its summary row is cut or unreadable".to_string()),
            Some(r) if format!("{SUMMARY_HEADER}\n{}\n", r.csv_row()) != text => {
                Some("it is not as written (cut, or edited by hand)".into())
            }
            Some(r) if r.configuration != configuration || r.delta != delta || r.ejection != n => {
                Some(format!(
                    "its row is configuration {}, delta {}, ejection {} (from another run)",
                    r.configuration, r.delta, r.ejection
                ))
            }
            _ => None,
        };
        if let Some(p) = problem {
            return Err(format!("{}: {p}: {}", f.display(), delete_from(dir, n)));
        }
        let sf = dir.join(format!("series_{n:03}.csv"));
        let series_problem = match std::fs::read_to_string(&sf) {
            Err(_) => Some("is missing".to_string()),
            Ok(t) if !t.ends_with('\n') || t.lines().next() != Some(SERIES_HEADER) => {
                Some("is cut or edited".into())
            }
            Ok(t) => {
                let cols = SERIES_HEADER.split(',').count();
                t.lines()
                    .skip(1)
                    .position(|l| l.split(',').count() != cols)
                    .map(|k| format!("is damaged at line {}", k + 2))
            }
        };
        if let Some(p) = series_problem {
            warnings.push(format!(
                "warning: {} {p}: ejection {n} is recorded in {}, but its time series is lost (its figure cannot be drawn); the run goes on. To compute it again, {}",
                sf.display(),
                f.display(),
                delete_from(dir, n)
            ));
        }
    }
    for n in numbered(dir, "state_") {
        let f = dir.join(format!("state_{n:03}.csv"));
        let sys = state_file::read(&f).map_err(|e| {
            format!(
                "{e}: the state to resume from is damaged; {}",
                delete_from(dir, n)
            )
        })?;
        same_packing(&sys, prepared).map_err(|w| {
            format!(
                "{}: not a state of this run's prepared packing ({w}): it was copied from another scenario or configuration; {}",
                f.display(),
                delete_from(dir, n)
            )
        })?;
        // A state one past the last row is what a kill between writing the state
        // and the row leaves: the resume rewrites it.
    }
    Ok(warnings)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::cruiser::{Cruiser, Notch};

    fn packing() -> System {
        let mut s = crate::model::lattice::jittered_lattice(50, 1);
        s.cruiser = Some(Cruiser::new([0.0, 0.0], 4.0, [1.0, 0.0], Notch::default()));
        s
    }

    #[test]
    fn same_packing_names_what_differs() {
        let p = packing();
        let mut moved = p.clone();
        moved.particles.x[3] += 0.5;
        moved
            .particles
            .permute(&(0..p.particles.len()).rev().collect::<Vec<_>>());
        assert!(
            same_packing(&moved, &p).is_ok(),
            "moving and reordering keep the packing"
        );
        let mut other = p.clone();
        other.particles.d[4] = 1.23;
        let e = same_packing(&other, &p).unwrap_err();
        assert!(
            e.contains(&format!("id {}", p.particles.id[4])) && e.contains("1.23"),
            "{e}"
        );
        let mut other = p.clone();
        other.sim_box.side += 1.0;
        assert!(same_packing(&other, &p).unwrap_err().contains("box side"));
        let mut other = p.clone();
        other.particles.retain(|i| i != 0);
        assert!(same_packing(&other, &p)
            .unwrap_err()
            .contains("particles instead of"));
        let mut other = p.clone();
        other.cruiser.as_mut().unwrap().radius = 3.0;
        assert!(same_packing(&other, &p)
            .unwrap_err()
            .contains("cruiser of radius 3"));
    }

    #[test]
    fn a_damaged_run_directory_is_refused_with_advice() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let p = packing();
        let row = |n: u32| {
            let s = EjectionSummary {
                configuration: 0,
                delta: 2.0,
                ejection: n,
                ejected: 2,
                displacement: 0.25 * n as f64,
                step_displacement: 0.25,
                relax_time: 1000.0,
                relax_steps: 100_000,
                converged: true,
                eta: 1e-6,
                peak_velocity: 0.01,
                peak_time: 3.0,
                phase_i_end: 3.0,
                phase_i_end_contact: 40.0,
                phase_ii_end: 20.0,
                gained: [0.1, 0.1, 0.05],
            };
            format!("{SUMMARY_HEADER}\n{}\n", s.csv_row())
        };
        let series = format!("{SERIES_HEADER}\n{}\n", vec!["0"; 16].join(","));
        for n in 1..=2 {
            std::fs::write(dir.join(format!("ejection_{n:03}.csv")), row(n)).unwrap();
            std::fs::write(dir.join(format!("series_{n:03}.csv")), &series).unwrap();
        }
        state_file::write(&p, &dir.join("state_002.csv")).unwrap();
        assert_eq!(check_run(dir, 0, 2.0, &p).unwrap(), Vec::<String>::new());
        // Another run's directory.
        let e = check_run(dir, 0, 0.5, &p).unwrap_err();
        assert!(
            e.contains("ejection_001.csv")
                && e.contains("from another run")
                && e.contains("delete"),
            "{e}"
        );
        // A missing series: a warning only.
        std::fs::remove_file(dir.join("series_001.csv")).unwrap();
        let w = check_run(dir, 0, 2.0, &p).unwrap();
        assert!(
            w.len() == 1 && w[0].contains("series_001.csv is missing"),
            "{w:?}"
        );
        // A row cut in half.
        let cut = row(2)[..row(2).len() - 9].to_string();
        std::fs::write(dir.join("ejection_002.csv"), &cut).unwrap();
        let e = check_run(dir, 0, 2.0, &p).unwrap_err();
        assert!(
            e.contains("ejection_002.csv") && e.contains("delete"),
            "{e}"
        );
        std::fs::write(dir.join("ejection_002.csv"), row(2)).unwrap();
        // A state of another packing.
        let mut other = p.clone();
        other.sim_box.side *= 1.5;
        state_file::write(&other, &dir.join("state_002.csv")).unwrap();
        let e = check_run(dir, 0, 2.0, &p).unwrap_err();
        assert!(
            e.contains("state_002.csv") && e.contains("another scenario") && e.contains("box side"),
            "{e}"
        );
        // A gap.
        state_file::write(&p, &dir.join("state_002.csv")).unwrap();
        std::fs::remove_file(dir.join("ejection_001.csv")).unwrap();
        let e = check_run(dir, 0, 2.0, &p).unwrap_err();
        assert!(e.contains("ejection_001.csv is missing while"), "{e}");
        // Nothing was deleted by the checks.
        assert!(dir.join("ejection_002.csv").exists() && dir.join("state_002.csv").exists());
    }
}
