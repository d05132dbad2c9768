//! The state-file reader never panics and names the file and the line of every
//! error: property tests over valid state files (random systems written by
//! `state_file::to_csv`) edited line by line (`tests/common_fuzz`), and over
//! random bytes. A file that loads must hold a sane state (finite numbers,
//! positive sizes, unique ids, a positive box) that writes back to the same
//! text.
//!
//! The settling checkpoints (`protocol::checkpoint`) get the same treatment.
//!
//! The default suite runs 2,000 cases per property; the ignored `*_100k` tests
//! run 100,000 (`cargo test --release --test tools_fuzz_state -- --ignored`).

mod common_fuzz;

use common_fuzz::{
    apply, assert_error_starts, assert_sane_particles, edit, fuzz_sizes, random_bytes, run,
};
use cruiser::io::state_file;
use cruiser::model::cruiser::{Cruiser, Notch};
use cruiser::model::particles::Particles;
use cruiser::model::system::System;
use cruiser::model::walls::SimBox;
use proptest::prelude::*;

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -50.0f64..50.0,
        Just(0.0),
        Just(1.0 / 3.0),
        any::<f64>().prop_filter("finite", |v| v.is_finite())
    ]
}

fn system() -> impl Strategy<Value = System> {
    (
        prop::collection::vec(
            (
                prop_oneof![Just(1.0), Just(1.4), 0.1f64..3.0],
                finite(),
                finite(),
                finite(),
                finite(),
            ),
            0..8,
        ),
        prop::option::of((finite(), finite(), 3.0f64..8.0, -1.0f64..1.0, any::<bool>())),
        1.0f64..100.0,
        finite(),
    )
        .prop_map(|(discs, cruiser, side, time)| {
            let mut p = Particles::default();
            for (k, (d, x, y, vx, vy)) in discs.into_iter().enumerate() {
                p.push(3 * k as u64 + 1, d, d * d, [x, y], [vx, vy]);
            }
            let cruiser = cruiser.map(|(x, y, r, a, fixed)| {
                let mut c = Cruiser::new([x, y], r, [a.cos(), a.sin()], Notch::default());
                c.fixed = fixed;
                c
            });
            System {
                sim_box: SimBox::new(side),
                particles: p,
                cruiser,
                time,
            }
        })
}

fn check(text: &str) {
    match state_file::from_csv(text, "fuzz.csv") {
        Ok(sys) => {
            let p = &sys.particles;
            assert!(sys.sim_box.side > 0.0 && sys.sim_box.side.is_finite());
            assert!(sys.time.is_finite());
            assert_sane_particles(p, "loaded", text);
            if let Some(c) = &sys.cruiser {
                assert!(c
                    .pos
                    .iter()
                    .chain(&c.vel)
                    .chain(&c.heading)
                    .all(|v| v.is_finite()));
                assert!(c.radius > 0.0 && c.mass > 0.0);
            }
            // What loads writes back to a file that loads to the same text.
            let out = state_file::to_csv(&sys);
            let back = state_file::from_csv(&out, "back.csv").expect("written state reloads");
            assert_eq!(state_file::to_csv(&back), out);
        }
        Err(e) => {
            assert_error_starts(
                &e.to_string(),
                "fuzz.csv: line ",
                "error without file and line",
            );
        }
    }
}

fn edited(cases: u32) {
    let strat = (system(), prop::collection::vec(edit(), 0..6));
    run(cases, strat, |(sys, edits)| {
        check(&apply(&state_file::to_csv(&sys), &edits));
    });
}

fn bytes(cases: u32) {
    let prefixes = prop_oneof![
        Just(""),
        Just("# cruiser-state 1\n# box_side = 10\n"),
        Just("# box_side = 10\nkind,id,diameter,mass,x,y,vx,vy,heading_x,heading_y,notch_width,notch_depth,fixed\n"),
    ];
    random_bytes(cases, 300, prefixes, check);
}

#[test]
fn valid_files_round_trip() {
    run(500, system(), |sys| {
        let text = state_file::to_csv(&sys);
        let back = state_file::from_csv(&text, "v.csv").unwrap();
        assert_eq!(state_file::to_csv(&back), text);
    });
}

fuzz_sizes!(edited: edited_files_never_panic_2k, edited_files_never_panic_100k);
fuzz_sizes!(bytes: random_bytes_never_panic_2k, random_bytes_never_panic_100k);

/// A checkpoint of a short settling of the tiny scene (text), once.
fn checkpoint_text() -> &'static str {
    static T: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        use cruiser::protocol::{self, checkpoint, relax};
        let mut sc = cruiser::io::scenario::Scenario::load(std::path::Path::new(
            "tests/tools_data/tiny.toml",
        ))
        .unwrap();
        sc.packing.n_small = 20;
        sc.packing.n_large = 20;
        sc.cruiser.enabled = false;
        let (mut sim, removed, fire) =
            protocol::place_and_unjam(&sc, 0, &mut |_, _, _| {}).unwrap();
        sim.run(300).unwrap();
        let p = relax::RelaxProgress {
            steps: 300,
            start_time: 0.0,
            previous_energy: Some(1.5),
            eta: f64::INFINITY,
            worst_imbalance: 0.0,
        };
        let meta = checkpoint::PrepMeta {
            configuration: 0,
            scenario: 7,
            removed,
            fire,
            elapsed_seconds: 1.0,
        };
        checkpoint::to_text(&sim, &p, &meta)
    })
}

fn checkpoints(cases: u32) {
    use cruiser::protocol::checkpoint;
    let base = checkpoint_text();
    checkpoint::from_text(base, "c").expect("the base checkpoint reads");
    run(cases, prop::collection::vec(edit(), 1..6), |edits| {
        let text = apply(base, &edits);
        match checkpoint::from_text(&text, "fuzz.ckpt") {
            Ok(ck) => {
                let p = &ck.system.particles;
                assert!(p.x.iter().chain(&p.vx).chain(&p.fx).all(|v| v.is_finite()));
                assert!(p.d.iter().chain(&p.m).all(|&v| v > 0.0));
                assert!(ck.system.sim_box.side > 0.0);
            }
            Err(e) => {
                assert_error_starts(
                    &e.to_string(),
                    "fuzz.ckpt: line ",
                    "error without file and line",
                );
            }
        }
    });
}

fuzz_sizes!(checkpoints: edited_checkpoints_never_panic_2k, edited_checkpoints_never_panic_100k);
