//! Shared helpers for the tests that drive the built binary (tests/tools_*.rs,
//! tests/stress_command.rs): the tiny tools scene edited and written once per
//! process, the `scenario` command on a scene, a run killed after a delay, and
//! the files of an output directory with their bytes.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The built binary.
pub const BIN: &str = env!("CARGO_BIN_EXE_cruiser");
/// The tiny tools scene (one configuration, delta 2, four ejections).
pub const TINY: &str = "tests/tools_data/tiny.toml";

/// [`TINY`] edited by `edit`, written as `name` in the test scratch directory
/// once per process (`cell` holds its path).
pub fn tiny_scene(
    cell: &'static OnceLock<PathBuf>,
    name: &str,
    edit: impl FnOnce(String) -> String,
) -> &'static Path {
    cell.get_or_init(|| {
        let p = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
        std::fs::write(&p, edit(std::fs::read_to_string(TINY).unwrap())).unwrap();
        p
    })
}

/// The tiny scene's text made a small campaign: two configurations, deltas 0.5
/// and 2, two ejections each (eight in all).
pub fn two_by_two(text: String) -> String {
    text.replace("deltas = [2.0]", "deltas = [0.5, 2.0]")
        .replace("ejections = 4", "ejections = 2")
        .replace("configurations = 1", "configurations = 2")
}

/// `cruiser scenario SCENE --output OUT --quiet --threads N`, stdout discarded,
/// stderr piped.
pub fn scenario_cmd(scene: &Path, out: &Path, threads: &str) -> Command {
    let mut c = Command::new(BIN);
    c.arg("scenario")
        .arg(scene)
        .arg("--output")
        .arg(out)
        .args(["--quiet", "--threads", threads])
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// Spawn `cmd` and SIGKILL it once `delay` has passed, unless it finished
/// before (successfully: a failure of its own fails the test). Returns whether
/// it was killed and how long it ran.
pub fn kill_after(cmd: &mut Command, delay: Duration) -> (bool, Duration) {
    let t = Instant::now();
    let mut child = cmd.spawn().unwrap();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            assert!(st.success(), "run failed on its own: {st}");
            return (false, t.elapsed());
        }
        if t.elapsed() >= delay {
            child.kill().ok(); // SIGKILL on Unix
            child.wait().unwrap();
            return (true, t.elapsed());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Every file under `root`, sorted; a directory that is not there (a run
/// killed before it made it) has none.
pub fn files_under(root: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

/// The file name of `p`.
pub fn name(p: &Path) -> String {
    p.file_name().unwrap().to_string_lossy().into_owned()
}

/// Each of `files` (under `root`) by its path relative to `root`, with its bytes.
pub fn with_bytes(
    root: &Path,
    files: impl IntoIterator<Item = PathBuf>,
) -> BTreeMap<String, Vec<u8>> {
    files
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (p.strip_prefix(root).unwrap().display().to_string(), bytes)
        })
        .collect()
}
