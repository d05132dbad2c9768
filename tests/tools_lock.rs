//! Output locking, through the built binary:
//! - two processes on one output directory with overlapping shards (all runs,
//!   and shard 1/2) finish with every ejection computed once, by one of them,
//!   and files identical to a single-process run;
//! - a run claimed by another process is skipped with a message naming the lock,
//!   nothing is written into it, and a later rerun completes it;
//! - a preparation claimed by another process is waited for, with a message.

mod common_tools;

use common_tools::{files_under, name, scenario_cmd, tiny_scene, two_by_two, with_bytes};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

/// The tiny tools scene with two configurations, two deltas, two ejections.
fn scene_file() -> &'static Path {
    static P: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    tiny_scene(&P, "tools_lock.toml", two_by_two)
}

fn cmd(out: &Path, extra: &[&str]) -> Command {
    let mut c = scenario_cmd(scene_file(), out, "1");
    c.args(extra);
    c
}

fn ok(o: Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "run failed: {err}");
    err
}

/// Result files: summaries, every ejection and series file, prepared packings.
fn results(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let compared = files_under(root).into_iter().filter(|p| {
        let n = name(p);
        let prepared_state =
            n.starts_with("config_") && n.ends_with(".csv") && !n.contains("report");
        n == "summary.csv"
            || n == "ensemble.csv"
            || prepared_state
            || (n.starts_with("ejection_") || n.starts_with("series_")) && n.ends_with(".csv")
    });
    with_bytes(root, compared)
}

/// `(configuration, delta) -> new ejections` from a process's messages
/// (`config C delta D: N ejections (K new), ...`).
fn new_ejections(log: &str) -> BTreeMap<(u32, String), usize> {
    let mut m = BTreeMap::new();
    for l in log.lines() {
        let Some(rest) = l.strip_prefix("config ") else {
            continue;
        };
        let Some((c, rest)) = rest.split_once(" delta ") else {
            continue;
        };
        let Some((d, rest)) = rest.split_once(": ") else {
            continue;
        };
        let Some(k) = rest
            .split_once(" new)")
            .and_then(|(a, _)| a.rsplit_once('(').map(|(_, k)| k.to_string()))
        else {
            continue;
        };
        m.insert((c.parse().unwrap(), d.to_string()), k.parse().unwrap());
    }
    m
}

#[test]
fn overlapping_shards_in_two_processes_do_every_run_once() {
    let tmp = tempfile::tempdir().unwrap();
    let single = tmp.path().join("single");
    let log = ok(cmd(&single, &[]).output().unwrap());
    let want = results(&single);
    assert_eq!(new_ejections(&log).values().sum::<usize>(), 8, "{log}");
    assert_eq!(want.keys().filter(|k| k.contains("ejection_")).count(), 8);

    let mut contended = 0;
    for round in 0..3 {
        let out = tmp.path().join(format!("shared{round}"));
        let a = cmd(&out, &[]).spawn().unwrap();
        let b = cmd(&out, &["--shard", "1/2"]).spawn().unwrap();
        let (la, lb) = (
            ok(a.wait_with_output().unwrap()),
            ok(b.wait_with_output().unwrap()),
        );
        let (na, nb) = (new_ejections(&la), new_ejections(&lb));
        contended += [&la, &lb]
            .iter()
            .map(|l| l.matches("being prepared by").count() + l.matches("skipping config").count())
            .sum::<usize>();
        // Every ejection computed exactly once, each run by one process.
        let total: usize = na.values().chain(nb.values()).sum();
        assert_eq!(total, 8, "round {round}:\nA: {la}\nB: {lb}");
        for (run, k) in &na {
            assert!(
                *k == 0 || nb.get(run).is_none_or(|&kb| kb == 0),
                "round {round}: run {run:?} computed by both:\nA: {la}\nB: {lb}"
            );
        }
        // B only ran its shard (runs 1 and 3: delta 2 of both configurations).
        assert!(nb.keys().all(|(_, d)| d == "2"), "{lb}");
        let got = results(&out);
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            want.keys().collect::<Vec<_>>()
        );
        for (k, v) in &want {
            assert!(
                got[k] == *v,
                "round {round}: {k} differs from the single-process run"
            );
        }
    }
    // Both start by preparing configuration 0: one of them must have waited.
    eprintln!("{contended} waits or skips in 3 rounds");
    assert!(contended >= 3, "the two processes never met a lock");
}

#[test]
fn a_claimed_run_is_skipped_and_a_claimed_preparation_waited_for() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    // This test process claims the preparation of configuration 1 and the run
    // c000_d0.5, as another campaign process would.
    let prep = out.join(".locks").join("config_001.lock");
    let run = out.join(".locks").join("run_c000_d0.5.lock");
    let prep_claim = cruiser::protocol::lock::try_claim(&prep).unwrap().unwrap();
    let run_claim = cruiser::protocol::lock::try_claim(&run).unwrap().unwrap();
    let child = cmd(&out, &[]).spawn().unwrap();
    // The binary prepares configuration 0 meanwhile, then waits for 1.
    std::thread::sleep(Duration::from_secs(3));
    assert!(
        !out.join("prepared").join("config_001.csv").exists(),
        "configuration 1 was prepared while claimed"
    );
    drop(prep_claim);
    let log = ok(child.wait_with_output().unwrap());
    assert!(
        log.contains("config 1: being prepared by pid") && log.contains(".locks/config_001.lock"),
        "{log}"
    );
    assert!(
        log.contains("skipping config 0 delta 0.5: claimed by pid")
            && log.contains("run_c000_d0.5.lock"),
        "{log}"
    );
    // Nothing written into the claimed run; the summary lists it as incomplete.
    assert!(
        !out.join("runs").join("c000_d0.5").exists(),
        "the claimed run was written into"
    );
    assert!(
        log.contains("config 0 delta 0.5: 0 of 2 ejections"),
        "{log}"
    );
    // Once released, a rerun does it, and the result is the single-process one.
    drop(run_claim);
    let log = ok(cmd(&out, &[]).output().unwrap());
    assert!(
        log.contains("config 0 delta 0.5: 2 ejections (2 new)"),
        "{log}"
    );
    let single = tmp.path().join("single");
    ok(cmd(&single, &[]).output().unwrap());
    assert_eq!(results(&out), results(&single));
}
