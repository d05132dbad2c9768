//! Scenario parsing: every shipped scene loads, and every file of the bad-input
//! corpus (tests/bad_scenarios) fails with the error its `# expect:` line names.

use cruiser::io::scenario::Scenario;
use std::path::Path;

#[test]
fn shipped_scenarios_load() {
    let mut n = 0;
    for e in std::fs::read_dir("scenarios").unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            Scenario::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
    }
    assert!(
        n >= 4,
        "expected the three paper scenes and a small one, found {n}"
    );
}

/// The committed studies' scenes (the sensitivity variants of the delta-ordering
/// study, the indentation sweep's geometries) load too, so a campaign queued for
/// hours never stops at its first line on a renamed key.
#[test]
fn study_scenarios_load() {
    for (dir, at_least) in [
        ("validation/paper/sensitivity", 8),
        ("validation/geometry/scenes", 12),
    ] {
        let mut n = 0;
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                Scenario::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                n += 1;
            }
        }
        assert!(n >= at_least, "{dir}: {n} scenes, expected >= {at_least}");
    }
}

#[test]
fn paper_scenes_have_the_papers_setup() {
    for (name, start, heading) in [
        ("horizontal", [-0.2, 0.0], [1.0, 0.0]),
        ("upward", [0.0, -0.2], [0.0, 1.0]),
        ("downward", [0.0, 0.2], [0.0, -1.0]),
    ] {
        let s = Scenario::load(&Path::new("scenarios").join(format!("{name}.toml"))).unwrap();
        assert_eq!(s.cruiser.start, start, "{name}");
        assert_eq!(s.cruiser.heading, heading, "{name}");
        assert_eq!(s.protocol.deltas, vec![0.5, 2.0, 3.5], "{name}");
        // The default run is cut to fit a 2-core machine; `--paper` restores N = 1..20.
        assert!(s.protocol.ejections >= 10, "{name}");
        assert_eq!(
            s.model,
            cruiser::model::params::ModelParams::default(),
            "{name}"
        );
        assert_eq!(
            s.packing,
            cruiser::io::scenario::PackingSpec::default(),
            "{name}"
        );
    }
}

#[test]
fn bad_scenario_corpus_gives_the_expected_errors() {
    let dir = Path::new("tests/bad_scenarios");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        let expect = text
            .lines()
            .find_map(|l| l.strip_prefix("# expect:"))
            .unwrap_or_else(|| panic!("{}: no `# expect:` line", p.display()));
        let err = match Scenario::load(&p) {
            Ok(_) => panic!("{} loaded but should fail with: {expect}", p.display()),
            // As the CLI prints it (anyhow's `{:#}` adds the source chain).
            Err(e) => format!("{:#}", anyhow::Error::new(e)),
        };
        // The cause is said once, not repeated by the error chain.
        let first = err.split(": ").nth(1).unwrap_or_default().to_string();
        assert_eq!(
            err.matches(&*first).count(),
            1,
            "{}: the message repeats itself: {err}",
            p.display()
        );
        assert!(
            err.contains(&*p.to_string_lossy()),
            "{}: error does not name the file: {err}",
            p.display()
        );
        for part in expect.split('|').map(str::trim) {
            assert!(
                err.contains(part),
                "{}: expected `{part}` in error:\n{err}",
                p.display()
            );
        }
        n += 1;
    }
    assert!(n >= 20, "corpus too small: {n}");
}

#[test]
fn paper_time_limits_clear_every_converged_relaxation_of_the_campaign() {
    // The limits are safeguards: `protocol.max_time` must not cut a relaxation
    // the paper campaign saw converge, nor `protocol.settle_max_time` a settling.
    // Both stay at least 3x above the longest one measured (the committed
    // summaries and preparation reports of validation/paper/full).
    const MARGIN: f64 = 3.0;
    let col = |header: &str, name: &str| header.split(',').position(|h| h == name).unwrap();
    for name in ["horizontal", "upward", "downward"] {
        let s = Scenario::load(&Path::new("scenarios").join(format!("{name}.toml"))).unwrap();
        let relax_limit = (s.protocol.max_time / s.model.dt).round();
        let settle_limit = (s.protocol.settle_max_time / s.model.dt).round();
        let dir = Path::new("validation/paper/full").join(name);
        let text = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
        let mut lines = text.lines();
        let header = lines.next().unwrap();
        let (steps, conv) = (col(header, "relax_steps"), col(header, "converged"));
        let mut longest = 0.0f64;
        let mut rows = 0;
        for l in lines {
            let f: Vec<&str> = l.split(',').collect();
            if f[conv] == "true" {
                longest = longest.max(f[steps].parse().unwrap());
                rows += 1;
            }
        }
        assert!(rows >= 400, "{name}: {rows} converged rows");
        assert!(
            MARGIN * longest <= relax_limit,
            "{name}: longest converged relaxation {longest} steps, limit {relax_limit}"
        );
        let mut settled = 0;
        for e in std::fs::read_dir(dir.join("prepared")).unwrap() {
            let p = e.unwrap().path();
            if !p.to_string_lossy().ends_with(".report.csv") {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            let mut lines = text.lines();
            let header = lines.next().unwrap();
            let f: Vec<&str> = lines.next().unwrap().split(',').collect();
            assert_eq!(f[col(header, "relax_converged")], "true", "{name}");
            let steps: f64 = f[col(header, "relax_steps")].parse().unwrap();
            assert!(
                MARGIN * steps <= settle_limit,
                "{name}: settling took {steps} steps, limit {settle_limit}"
            );
            settled += 1;
        }
        assert!(settled >= 8, "{name}: {settled} preparation reports");
    }
}
