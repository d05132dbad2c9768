//! `cruiser movie` and `cruiser report` on the committed small scene (one
//! configuration, delta 3.5, one ejection) and the report on a committed paper
//! campaign directory (summaries only):
//! - the re-simulated ejection of a movie is the recorded one, bit for bit (run
//!   to the recorded relaxation's end it gives the run's `state_001.csv`);
//! - the GIF decodes with the frames asked for, from a run directory and from a
//!   trajectory dump; a later ejection without a dump, or MP4 without ffmpeg,
//!   is refused with what to do;
//! - the HTML page parses (scraper), every link resolves, every figure of
//!   `plots/` is inline, its per-delta numbers are `ensemble.csv`'s, and a
//!   directory without run directories says so instead of failing.

use cruiser::analysis::ensemble::EjectionSummary;
use cruiser::io::scenario::Scenario;
use cruiser::io::state_file;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cruiser");

/// The small scene, one configuration, delta 3.5, one ejection, once.
fn small() -> &'static Path {
    static P: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    P.get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("movie_small");
        let _ = std::fs::remove_dir_all(&out);
        let o = Command::new(BIN)
            .args([
                "scenario",
                "scenarios/small-horizontal.toml",
                "--configurations",
                "1",
            ])
            .args(["--deltas", "3.5", "--ejections", "1", "--quiet", "--output"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    })
}

fn gif_frames(p: &Path) -> (u16, u16, usize) {
    let mut dec = gif::DecodeOptions::new();
    dec.set_color_output(gif::ColorOutput::Indexed);
    let mut r = dec.read_info(std::fs::File::open(p).unwrap()).unwrap();
    let (w, h) = (r.width(), r.height());
    let mut n = 0;
    while r.read_next_frame().unwrap().is_some() {
        n += 1;
    }
    (w, h, n)
}

/// `cruiser movie INPUT OUT FLAGS...`: whether it succeeded, and its stderr.
fn movie(input: &Path, out: &Path, flags: &[&str]) -> (bool, String) {
    let o = Command::new(BIN)
        .arg("movie")
        .arg(input)
        .arg(out)
        .args(flags)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn the_replayed_ejection_is_the_recorded_one() {
    let out = small();
    let sc = Scenario::load(&out.join("scenario.toml")).unwrap();
    let run = out.join("runs/c000_d3.5");
    let row = std::fs::read_to_string(run.join("ejection_001.csv")).unwrap();
    let row = EjectionSummary::parse(row.lines().nth(1).unwrap()).unwrap();
    let prepared = state_file::read(&out.join("prepared/config_000.csv")).unwrap();
    let (ids, shots) = cruiser::protocol::replay::first_ejection(
        &sc,
        &prepared,
        None,
        3.5,
        row.relax_steps,
        row.relax_steps,
        false,
    )
    .unwrap();
    assert_eq!(ids.len(), row.ejected);
    let mut last = shots.last().unwrap().sys.clone();
    assert_eq!(shots.len(), 2, "snapshots at 0 and at the end");
    let want = state_file::read(&run.join("state_001.csv")).unwrap();
    last.time = want.time;
    assert_eq!(state_file::to_csv(&last), state_file::to_csv(&want));
}

#[test]
fn a_movie_from_a_run_directory_and_its_refusals() {
    let out = small();
    let tmp = tempfile::tempdir().unwrap();
    let gif = tmp.path().join("m.gif");
    let run = out.join("runs/c000_d3.5");
    let (ok, err) = movie(
        &run,
        &gif,
        &["--frames", "40", "--width", "400", "--forces"],
    );
    assert!(ok, "{err}");
    assert!(
        err.contains("re-simulated") && err.contains("phases I to"),
        "{err}"
    );
    let (w, h, n) = gif_frames(&gif);
    // At most the frames asked for, from t = 0 at a whole-step stride.
    assert!((36..=40).contains(&n), "{n} frames for --frames 40");
    assert!(w == 400 && h > 300, "{w} x {h}");
    let (ok, err) = movie(&run, &gif, &["--ejection", "2"]);
    assert!(
        !ok && err.contains("trajectory_stride > 0") && err.contains("--ejection 1"),
        "{err}"
    );
    if !cruiser::io::movie::ffmpeg_available() {
        let mp4 = tmp.path().join("m.mp4");
        let (ok, err) = movie(&run, &mp4, &["--frames", "5"]);
        assert!(
            !ok && err.contains("ffmpeg") && err.contains(".gif"),
            "{err}"
        );
    }
}

#[test]
fn a_movie_from_a_trajectory_dump() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("traj.toml");
    std::fs::write(
        &scene,
        std::fs::read_to_string("tests/tools_data/tiny.toml")
            .unwrap()
            .replace("ejections = 4", "ejections = 1")
            + "\n[output]\ntrajectory_stride = 100\n",
    )
    .unwrap();
    let out = tmp.path().join("out");
    let o = Command::new(BIN)
        .arg("scenario")
        .arg(&scene)
        .arg("--output")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dump = out.join("runs/c000_d2/trajectory_001.dump");
    let frames_in_dump = std::fs::read_to_string(&dump)
        .unwrap()
        .matches("ITEM: TIMESTEP")
        .count();
    let gif = tmp.path().join("d.gif");
    let (ok, err) = movie(&dump, &gif, &["--frames", "1000"]);
    assert!(ok, "{err}");
    assert_eq!(gif_frames(&gif).2, frames_in_dump);
    // Through the run directory, the dump is preferred (and cut at --until).
    let (ok, err) = movie(&out.join("runs/c000_d2"), &gif, &["--until", "10"]);
    assert!(
        ok && err.contains("from ") && err.contains("trajectory_001.dump"),
        "{err}"
    );
    assert_eq!(
        gif_frames(&gif).2,
        11,
        "t = 0, 1, ..., 10 (every 100 steps of dt 0.01)"
    );
}

/// The last-N mean displacement per delta of `ensemble.csv`.
fn ensemble_last(dir: &Path) -> Vec<(String, String)> {
    let t = std::fs::read_to_string(dir.join("ensemble.csv")).unwrap();
    let mut last: Vec<(String, u32, String)> = Vec::new();
    for l in t.lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        let (d, n, count, mean) = (f[0], f[1].parse::<u32>().unwrap(), f[2], f[3]);
        if count == "0" {
            continue;
        }
        match last.iter_mut().find(|x| x.0 == d) {
            Some(x) if n > x.1 => *x = (d.to_string(), n, mean.to_string()),
            Some(_) => {}
            None => last.push((d.to_string(), n, mean.to_string())),
        }
    }
    last.into_iter().map(|(d, _, m)| (d, m)).collect()
}

fn check_page(dir: &Path) -> String {
    let o = Command::new(BIN).arg("report").arg(dir).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let doc = scraper::Html::parse_document(&html);
    assert!(doc.errors.is_empty(), "HTML parse errors: {:?}", doc.errors);
    let sel = |s: &str| scraper::Selector::parse(s).unwrap();
    // Self-contained: no scripts, no external resources.
    assert_eq!(doc.select(&sel("script")).count(), 0);
    for a in doc.select(&sel("a")) {
        let href = a.value().attr("href").unwrap();
        assert!(!href.contains("://"), "external link {href}");
        assert!(dir.join(href).exists(), "link {href} does not resolve");
    }
    let plots = std::fs::read_dir(dir.join("plots"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "svg")
        })
        .count();
    assert!(plots > 0);
    assert_eq!(
        doc.select(&sel("figure svg")).count(),
        plots,
        "every figure inline"
    );
    // The table's numbers are ensemble.csv's (last N per delta).
    let rows: Vec<Vec<String>> = doc
        .select(&sel("table#per-delta tr"))
        .skip(1)
        .map(|tr| {
            tr.select(&sel("td"))
                .map(|td| td.text().collect())
                .collect()
        })
        .collect();
    for (d, mean) in ensemble_last(dir) {
        let r = rows
            .iter()
            .find(|r| r[0] == d)
            .unwrap_or_else(|| panic!("no row for delta {d}"));
        assert_eq!(r[3], mean, "delta {d}: mean displacement");
    }
    html
}

/// `cp -r from to`.
fn copy_dir(from: &Path, to: &Path) {
    let o = Command::new("cp")
        .arg("-r")
        .arg(from)
        .arg(to)
        .output()
        .unwrap();
    assert!(o.status.success());
}

#[test]
fn the_report_of_the_small_scene() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("small");
    copy_dir(small(), &dir);
    let html = check_page(&dir);
    assert!(
        html.contains("runs/c000_d3.5/series_001.csv"),
        "links to the series"
    );
    assert!(html.contains("Nothing: every output of a campaign is here."));
}

#[test]
fn the_report_of_a_committed_paper_campaign_says_what_is_missing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("upward");
    copy_dir(Path::new("validation/paper/full/upward"), &dir);
    let html = check_page(&dir);
    assert!(
        html.contains("runs/: no run directories"),
        "the page says what is missing"
    );
    // Its two failed preparations are listed.
    assert_eq!(html.matches(".failed.txt</a>").count(), 2);
}
