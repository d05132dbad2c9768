//! Scenario parsing: every shipped scene loads, and every file of the bad-input
//! corpus (tests/bad_scenarios) fails with the error its `# expect:` line names.

use cruiser::scenario::Scenario;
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
        assert_eq!(s.model, cruiser::params::ModelParams::default(), "{name}");
        assert_eq!(
            s.packing,
            cruiser::scenario::PackingSpec::default(),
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
