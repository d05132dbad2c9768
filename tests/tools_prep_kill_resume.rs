//! Checkpointed preparation through the built binary: a preparation killed with
//! SIGKILL at random moments (seeded delays, at least 12 kills, some resumes of
//! resumes) and rerun gives a prepared packing and a summary byte-identical to an
//! uninterrupted run (the report too, but for its wall-clock column), most
//! resumes start from a checkpoint rather than from scratch, and no checkpoint is
//! ever left truncated. The in-process checks of every checkpoint, both backends
//! and friction are in `prep_checkpoint.rs`.

mod common_tools;

use common_tools::{kill_after, scenario_cmd, tiny_scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// The tiny tools scene with a long settling (2e5 steps: a tolerance it never
/// meets), a checkpoint every 5000 steps and one short ejection, so that nearly
/// all of a run is the preparation.
fn scene_file() -> &'static Path {
    static P: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    tiny_scene(&P, "tools_prep_kill.toml", |text| {
        text.replace("ejections = 4", "ejections = 1")
            .replace("tolerance = 1e-4", "tolerance = 1e-14")
            .replace("settle_max_time = 400.0", "settle_max_time = 2000.0")
            .replace("\nmax_time = 400.0", "\nmax_time = 40.0")
            + "\n[output]\ncheckpoint_stride = 5000\n"
    })
}

fn cmd(out: &Path) -> Command {
    scenario_cmd(scene_file(), out, "1")
}

/// The compared results: the prepared packing, its report without the
/// wall-clock column, and the summary.
fn results(out: &Path) -> Vec<(String, String)> {
    let read =
        |rel: &str| std::fs::read_to_string(out.join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
    let report: String = read("prepared/config_000.report.csv")
        .lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
        .collect();
    vec![
        ("config_000.csv".into(), read("prepared/config_000.csv")),
        ("report (no wall_seconds)".into(), report),
        ("summary.csv".into(), read("summary.csv")),
    ]
}

fn checkpoint(out: &Path) -> PathBuf {
    out.join("prepared/config_000.checkpoint")
}

/// A checkpoint left behind is whole, and none is left once the packing is saved.
fn assert_checkpoint_whole(out: &Path) {
    let c = checkpoint(out);
    if c.exists() {
        assert!(
            !out.join("prepared/config_000.csv").exists(),
            "a checkpoint left next to the finished packing"
        );
        cruiser::protocol::checkpoint::read(&c).unwrap_or_else(|e| panic!("{e}"));
    }
}

/// Run until it finishes or `delay` has passed, then SIGKILL it. Returns
/// whether it was killed, how long it ran and its stderr.
fn run_for(out: &Path, delay: Duration) -> (bool, Duration, String) {
    let log = out.with_extension("stderr");
    let (killed, took) = kill_after(cmd(out).stderr(std::fs::File::create(&log).unwrap()), delay);
    (killed, took, std::fs::read_to_string(&log).unwrap())
}

const RESUMED: &str = cruiser::protocol::campaign::RESUMED_MESSAGE;

#[test]
fn sigkill_during_preparation_resumes_from_the_checkpoint_identically() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("ref");
    // The uninterrupted reference, without any checkpoint (`checkpoint_stride
    // = 0` is the code path of the build before checkpoints).
    let plain = tmp.path().join("plain.toml");
    std::fs::write(
        &plain,
        std::fs::read_to_string(scene_file())
            .unwrap()
            .replace("checkpoint_stride = 5000", "checkpoint_stride = 0"),
    )
    .unwrap();
    let t = Instant::now();
    let o = scenario_cmd(&plain, &reference, "1").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let full = t.elapsed();
    let want = results(&reference);
    eprintln!("uninterrupted run: {:.2} s", full.as_secs_f64());

    let mut t_est = full;
    let mut rng = ChaCha8Rng::seed_from_u64(20261216);
    let (mut kills, mut chains, mut resumes, mut from_checkpoint) = (0, 0, 0, 0);
    let budget = Instant::now();
    while kills < 12 {
        assert!(
            budget.elapsed() < Duration::from_secs(240),
            "kill loop too slow: {kills} kills in {:?}",
            budget.elapsed()
        );
        chains += 1;
        let out = tmp.path().join(format!("chain{chains}"));
        // Up to three kills in a row on one directory (a resume of a resume).
        let mut killed_before = false;
        for attempt in 0..3 {
            let delay = t_est.mul_f64(rng.random_range(0.05..0.9));
            let (killed, took, log) = run_for(&out, delay);
            assert_checkpoint_whole(&out);
            if killed_before {
                resumes += 1;
                from_checkpoint += usize::from(log.contains(RESUMED));
            }
            if !killed {
                if attempt == 0 {
                    t_est = took;
                }
                break;
            }
            kills += 1;
            killed_before = true;
        }
        if killed_before {
            let (killed, _, log) = run_for(&out, Duration::from_secs(600));
            assert!(!killed);
            resumes += 1;
            from_checkpoint += usize::from(log.contains(RESUMED));
        }
        assert!(
            !checkpoint(&out).exists(),
            "chain {chains}: checkpoint left"
        );
        let got = results(&out);
        for ((name, w), (_, g)) in want.iter().zip(&got) {
            assert!(
                g == w,
                "chain {chains}: {name} differs from the uninterrupted run"
            );
        }
    }
    eprintln!(
        "{kills} kills in {chains} chains, {resumes} resumes, {from_checkpoint} from a checkpoint, {:.1} s",
        budget.elapsed().as_secs_f64()
    );
    // A kill lands in the settling most of the time (it is ~95 % of a run), and
    // a checkpoint is written at its start and every 5000 of its 2e5 steps.
    assert!(
        2 * from_checkpoint >= resumes,
        "only {from_checkpoint} of {resumes} resumes started from a checkpoint"
    );
}
