//! The LAMMPS importer (data files and text dumps) never panics and names the
//! file, and the line of every format error: property tests over valid files
//! (random packings of a small scene, written by `cruiser::io::lammps::export`
//! and `cruiser::io::dump`) edited line by line (`tests/common_fuzz`), and over
//! random bytes. A file that imports must give a sane state: finite numbers,
//! positive sizes, unique ids, centres inside the scene's box.
//!
//! The default suite runs 2,000 cases per property; the ignored `*_100k` tests
//! run 100,000 (`cargo test --release --test tools_fuzz_import -- --ignored`).

mod common_fuzz;

use common_fuzz::{
    apply, assert_error_starts, assert_sane_particles, edit, fuzz_sizes, random_bytes, run,
};
use cruiser::io::dump::{pocket_flags, DumpOptions, TrajectoryWriter};
use cruiser::io::import::{is_dump, read_data, read_dump, to_system, ImportError, ImportOptions};
use cruiser::io::lammps::{export, DumpSchedule};
use cruiser::io::scenario::Scenario;
use cruiser::model::system::System;
use proptest::prelude::*;
use std::path::Path;

/// A small scene: 16 + 16 discs, with or without the cruiser.
fn scene(cruiser: bool) -> Scenario {
    let mut sc = Scenario::load(Path::new("tests/tools_data/tiny.toml")).unwrap();
    sc.packing.n_small = 16;
    sc.packing.n_large = 16;
    sc.cruiser.enabled = cruiser;
    sc.cruiser.radius_fraction = 0.2;
    sc.cruiser.notch_width = 0.8;
    sc.cruiser.notch_depth = 0.8;
    // A shift this small cruiser can take (the pocket must land in its rear half).
    sc.protocol.deltas = vec![0.2];
    sc.validate().unwrap();
    sc
}

fn packing(sc: &Scenario, seed: u64) -> System {
    let mut rng = cruiser::protocol::config_rng(seed, 0);
    let mut sys = cruiser::protocol::placement::random_packing(&sc.packing, &mut rng);
    if sc.cruiser.enabled {
        let c = sc.cruiser.build(sys.sim_box.side);
        cruiser::protocol::placement::insert_cruiser(&mut sys, c);
    }
    // Ids 1..=n in storage order, as the export numbers atoms; some motion.
    for i in 0..sys.particles.len() {
        sys.particles.id[i] = i as u64 + 1;
        sys.particles.vx[i] = 0.01 * (i as f64 - 5.0);
    }
    sys
}

/// A valid file of a random packing: a data file or a dump.
fn base(sc: &Scenario, seed: u64, dump: bool) -> String {
    let sys = packing(sc, seed);
    if !dump {
        return export(&sys, &sc.model, 10, DumpSchedule::Every(10))
            .unwrap()
            .data;
    }
    let mut w = TrajectoryWriter::new(
        Vec::new(),
        Path::new("mem.dump"),
        sc.packing.d_small,
        sc.packing.d_large,
        DumpOptions {
            forces: seed.is_multiple_of(2),
            flags: true,
        },
    );
    w.write_frame(seed % 1000, &sys, &pocket_flags(&sys, &[]))
        .unwrap();
    String::from_utf8(w.finish().unwrap()).unwrap()
}

fn check(sc: &Scenario, text: &str, any_sizes: bool) {
    let file = "fuzz.lmp";
    let read = if is_dump(text) {
        read_dump(text, file)
    } else {
        read_data(text, file)
    };
    let opt = ImportOptions {
        any_sizes,
        ..ImportOptions::default()
    };
    let res = read.and_then(|pk| to_system(&pk, sc, &opt, file));
    match res {
        Ok(sys) => {
            let p = &sys.particles;
            let half = 0.5 * sys.sim_box.side;
            assert!(!p.is_empty());
            assert_sane_particles(p, "imported", text);
            for i in 0..p.len() {
                assert!(p.x[i].abs() <= half && p.y[i].abs() <= half, "{text}");
            }
            if let Some(c) = &sys.cruiser {
                assert!(c.pos.iter().chain(&c.vel).all(|v| v.is_finite()));
            }
            assert!(sys.time.is_finite());
        }
        Err(e) => {
            let m = e.to_string();
            assert_error_starts(&m, "fuzz.lmp: ", "error does not name the file");
            if matches!(e, ImportError::Format { .. }) {
                assert_error_starts(&m, "fuzz.lmp: line ", "format error without a line");
            }
        }
    }
}

fn edited(cases: u32) {
    let scenes = [scene(false), scene(true)];
    let strat = (
        any::<bool>(),
        any::<bool>(),
        0u64..50,
        prop::collection::vec(edit(), 0..6),
        prop::bool::weighted(0.1),
    );
    run(
        cases,
        strat,
        |(with_cruiser, dump, seed, edits, any_sizes)| {
            let sc = &scenes[usize::from(with_cruiser)];
            check(sc, &apply(&base(sc, seed, dump), &edits), any_sizes);
        },
    );
}

fn bytes(cases: u32) {
    let sc = scene(true);
    let prefixes = prop_oneof![
        Just(""),
        Just("ITEM: TIMESTEP\n"),
        Just("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n"),
        Just("LAMMPS data file\n\n2 atoms\n"),
        Just("LAMMPS data file\n\n1 atoms\n1 atom types\n0 10 xlo xhi\n0 10 ylo yhi\n\nAtoms # sphere\n\n"),
    ];
    random_bytes(cases, 300, prefixes, |text| check(&sc, text, false));
}

#[test]
fn valid_files_import() {
    for with_cruiser in [false, true] {
        let sc = scene(with_cruiser);
        for dump in [false, true] {
            for seed in 0..5 {
                let text = base(&sc, seed, dump);
                let read = if dump {
                    read_dump(&text, "v")
                } else {
                    read_data(&text, "v")
                };
                let sys = to_system(&read.unwrap(), &sc, &ImportOptions::default(), "v").unwrap();
                assert_eq!(sys.cruiser.is_some(), with_cruiser);
                assert_eq!(sys.particles.len(), packing(&sc, seed).particles.len());
            }
        }
    }
}

fuzz_sizes!(edited: edited_files_never_panic_2k, edited_files_never_panic_100k);
fuzz_sizes!(bytes: random_bytes_never_panic_2k, random_bytes_never_panic_100k);
