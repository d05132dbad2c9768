//! A NaN or infinite value injected into any numeric field of a state file is
//! refused on load, with a message naming the file, the particle (or cruiser) id
//! and the field; the same for the `# time` and `# box_side` header lines.

use cruiser::io::state_file;
use cruiser::model::cruiser::{Cruiser, Notch};
use cruiser::model::particles::Particles;
use cruiser::model::system::System;
use cruiser::model::walls::SimBox;

const COLS: [&str; 13] = [
    "kind",
    "id",
    "diameter",
    "mass",
    "x",
    "y",
    "vx",
    "vy",
    "heading_x",
    "heading_y",
    "notch_width",
    "notch_depth",
    "fixed",
];

fn sample() -> System {
    let mut p = Particles::default();
    p.push(11, 1.0, 1.0, [0.5, -2.0], [0.01, -0.02]);
    p.push(12, 1.4, 1.96, [3.0, 4.0], [0.0, 0.3]);
    let c = Cruiser::new([-1.0, -6.0], 3.0, [0.0, 1.0], Notch::default());
    System {
        sim_box: SimBox::new(20.0),
        particles: p,
        cruiser: Some(c),
        time: 1.5,
    }
}

/// Replace field `col` of the row starting with `kind,id,` by `bad`.
fn inject(text: &str, kind: &str, id: u64, col: usize, bad: &str) -> String {
    let prefix = format!("{kind},{id},");
    let mut hit = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            if l.starts_with(&prefix) {
                hit = true;
                let mut f: Vec<&str> = l.split(',').collect();
                f[col] = bad;
                f.join(",")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(hit, "no row {prefix}");
    out.join("\n") + "\n"
}

#[test]
fn every_field_refuses_nan_and_inf() {
    let text = state_file::to_csv(&sample());
    let mut checked = 0;
    for bad in ["NaN", "nan", "inf", "-inf", "infinity", "-Infinity"] {
        // Particle rows: diameter .. vy; the cruiser also heading and notch.
        for (kind, id, cols) in [("particle", 12u64, 2..8), ("cruiser", 0u64, 2..12)] {
            for col in cols {
                let t = inject(&text, kind, id, col, bad);
                let e = state_file::from_csv(&t, "inj.csv")
                    .expect_err(&format!("{kind} {id} {} = {bad} was accepted", COLS[col]))
                    .to_string();
                assert!(
                    e.contains("inj.csv")
                        && e.contains(&format!("{kind} id {id}"))
                        && e.contains(&format!("`{}`", COLS[col]))
                        && e.contains("not finite"),
                    "{kind} {id} field {} = {bad}: message `{e}` does not name them",
                    COLS[col]
                );
                checked += 1;
            }
        }
        for key in ["time", "box_side"] {
            let t = text
                .lines()
                .map(|l| {
                    if l.starts_with(&format!("# {key} =")) {
                        format!("# {key} = {bad}")
                    } else {
                        l.to_string()
                    }
                })
                .collect::<Vec<_>>()
                .join("\n");
            let e = state_file::from_csv(&t, "inj.csv")
                .expect_err(&format!("{key} = {bad} accepted"))
                .to_string();
            assert!(e.contains(key) && e.contains("not finite"), "{key}: {e}");
            checked += 1;
        }
    }
    assert_eq!(checked, 6 * (6 + 10 + 2));
    // The untouched file still loads.
    state_file::from_csv(&text, "ok.csv").unwrap();
}

#[test]
fn injected_file_on_disk_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("state.csv");
    state_file::write(&sample(), &p).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, inject(&text, "particle", 11, 4, "NaN")).unwrap();
    let e = state_file::read(&p).unwrap_err().to_string();
    assert!(
        e.contains("state.csv") && e.contains("particle id 11") && e.contains("`x`"),
        "{e}"
    );
}
