//! Shared helpers for the protocol-layer tests (tests/protocol.rs): a small scene
//! derived from `scenarios/small-horizontal.toml`, a per-process cache of prepared
//! configurations (the campaign's own `prepared/` files), a reference campaign, and
//! file helpers for comparing output directories byte for byte.
#![allow(dead_code)]

use cruiser::analysis::ensemble::EjectionSummary;
use cruiser::io::scenario::Scenario;
use cruiser::protocol::campaign::{self, CampaignOptions, Shard};
use cruiser::protocol::ProtocolError;
use indicatif::ProgressBar;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Configurations prepared once per test process.
pub const CACHED_CONFIGS: u32 = 4;

/// The crate root.
pub fn crate_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `scenarios/small-horizontal.toml` as shipped.
pub fn small_horizontal() -> Scenario {
    Scenario::load(&crate_root().join("scenarios/small-horizontal.toml"))
        .expect("scenarios/small-horizontal.toml loads")
}

/// The test scene: small-horizontal (600 discs at phi = 0.8, R = 0.22 L, heading
/// +x) with a shorter energy-check interval (50 time units = 5000 steps), one
/// configuration, deltas 0.5 and 3.5, 3 ejections.
pub fn scene() -> Scenario {
    let mut sc = small_horizontal();
    sc.name = "protocol-test".into();
    sc.protocol.check_interval = 50.0;
    sc.protocol.max_time = 5000.0;
    sc.protocol.settle_max_time = 5000.0;
    sc.protocol.configurations = 1;
    sc.protocol.deltas = vec![0.5, 3.5];
    sc.protocol.ejections = 3;
    sc.validate().expect("test scene is valid");
    sc
}

/// Root of this process's scratch files (wiped when the process first asks).
fn scratch_root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        let p = Path::new(env!("CARGO_TARGET_TMPDIR")).join("protocol-tests");
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("scratch dir");
        p
    })
}

/// A directory holding `prepared/config_KKK.csv` (and `.report.csv`) for
/// configurations `0..CACHED_CONFIGS` of [`scene`], prepared once per process
/// (two threads) by the campaign's own [`campaign::prepared`].
pub fn prepared_cache() -> &'static Path {
    static CACHE: OnceLock<PathBuf> = OnceLock::new();
    CACHE.get_or_init(|| {
        let dir = scratch_root().join("prepared-cache");
        let sc = scene();
        let next = std::sync::atomic::AtomicU32::new(0);
        std::thread::scope(|s| {
            for _ in 0..2 {
                s.spawn(|| loop {
                    let c = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    if c >= CACHED_CONFIGS {
                        break;
                    }
                    campaign::prepared(&sc, c, &dir, &ProgressBar::hidden())
                        .expect("preparation succeeds");
                });
            }
        });
        dir
    })
}

/// A fresh temporary output directory holding a copy of the prepared cache.
pub fn dir_with_cache() -> tempfile::TempDir {
    let t = tempfile::tempdir().expect("tempdir");
    copy_tree(
        &prepared_cache().join("prepared"),
        &t.path().join("prepared"),
    );
    t
}

/// Recursive copy.
pub fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for e in std::fs::read_dir(from).expect("read_dir") {
        let e = e.expect("entry");
        let dst = to.join(e.file_name());
        if e.file_type().expect("type").is_dir() {
            copy_tree(&e.path(), &dst);
        } else {
            std::fs::copy(e.path(), dst).expect("copy");
        }
    }
}

/// Run a campaign of `sc` in `out` (no progress bars); its rows. Any failed
/// configuration or run fails the test.
pub fn run(
    sc: &Scenario,
    out: &Path,
    threads: usize,
    shard: Option<Shard>,
) -> Result<Vec<EjectionSummary>, ProtocolError> {
    let outcome = campaign::run_campaign(
        sc,
        &CampaignOptions {
            out: out.to_path_buf(),
            threads,
            shard,
            progress: false,
        },
    )?;
    assert!(outcome.failures.is_empty(), "{:?}", outcome.failures);
    Ok(outcome.rows)
}

/// The reference campaign: [`scene`] run to completion with 2 threads, in a
/// directory that starts with a copy of the prepared cache. Computed once.
pub fn reference() -> &'static Path {
    static REF: OnceLock<PathBuf> = OnceLock::new();
    REF.get_or_init(|| {
        let dir = scratch_root().join("reference");
        copy_tree(&prepared_cache().join("prepared"), &dir.join("prepared"));
        let sc = scene();
        run(&sc, &dir, 2, None).expect("reference campaign");
        aggregate_files(&sc, &dir);
        dir
    })
}

/// Aggregate `out` and write `summary.csv` and `ensemble.csv` there.
pub fn aggregate_files(sc: &Scenario, out: &Path) -> campaign::Aggregate {
    let agg = campaign::aggregate(sc, out);
    campaign::write_aggregate(&agg, out).expect("write aggregate");
    agg
}

/// Every file under `dir/sub`, by relative path, with its text.
pub fn files(dir: &Path, sub: &str) -> BTreeMap<String, String> {
    fn walk(base: &Path, d: &Path, out: &mut BTreeMap<String, String>) {
        let Ok(rd) = std::fs::read_dir(d) else { return };
        for e in rd {
            let e = e.expect("entry");
            let p = e.path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                let rel = p.strip_prefix(base).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read_to_string(&p).expect("read"));
            }
        }
    }
    let mut m = BTreeMap::new();
    walk(dir, &dir.join(sub), &mut m);
    m
}

/// Text of `dir/name`.
pub fn text(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Assert two file maps are identical, naming the first difference.
pub fn assert_same_files(a: &BTreeMap<String, String>, b: &BTreeMap<String, String>, what: &str) {
    let ka: Vec<&String> = a.keys().collect();
    let kb: Vec<&String> = b.keys().collect();
    assert_eq!(ka, kb, "{what}: different file sets");
    for (k, va) in a {
        assert!(va == &b[k], "{what}: {k} differs");
    }
}

/// A prepared configuration's report (`prepared/config_KKK.report.csv`) as
/// column -> value.
pub fn prep_report(dir: &Path, c: u32) -> BTreeMap<String, String> {
    let t = text(dir, &format!("prepared/config_{c:03}.report.csv"));
    let mut l = t.lines();
    let h: Vec<&str> = l.next().unwrap().split(',').collect();
    let v: Vec<&str> = l.next().unwrap().split(',').collect();
    h.iter()
        .zip(v)
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect()
}
