//! Import of packings made elsewhere: a LAMMPS data file written by
//! `cruiser::io::lammps::export` and a LAMMPS dump written by `cruiser::io::dump` both
//! import back to the identical state; the `import` command checks the box and the
//! particle sizes against the scene with errors that name what differs.

use cruiser::io::dump::{DumpOptions, TrajectoryWriter};
use cruiser::io::import::{import_file, ImportOptions};
use cruiser::io::lammps::{export, DumpSchedule};
use cruiser::io::scenario::Scenario;
use cruiser::io::state_file;
use cruiser::model::system::System;
use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

const BIN: &str = env!("CARGO_BIN_EXE_cruiser");
const TINY: &str = "tests/tools_data/tiny.toml";

fn scene() -> Scenario {
    Scenario::load(Path::new(TINY)).unwrap()
}

/// A settled tiny packing (moving: velocities are not zero), ids relabelled
/// 1..=n in id order (the LAMMPS export numbers atoms that way).
fn packing() -> &'static System {
    static S: OnceLock<System> = OnceLock::new();
    S.get_or_init(|| {
        let sc = scene();
        let (mut sys, _) = cruiser::protocol::prepare(&sc, 0, &mut |_, _, _| {}).unwrap();
        let order = sys.particles.order_by_id();
        for (k, &i) in order.iter().enumerate() {
            sys.particles.id[i] = k as u64 + 1;
        }
        // Some motion, so the Velocities section matters.
        let mut sim = cruiser::protocol::simulation(&sc, sys).unwrap();
        sim.run(50).unwrap();
        let mut sys = sim.sys;
        sys.time = 0.0;
        assert!(sys.particles.vx.iter().any(|&v| v != 0.0));
        sys
    })
}

#[test]
fn lammps_data_file_round_trip_is_identical() {
    let sys = packing();
    let sc = scene();
    let ex = export(sys, &sc.model, 10, DumpSchedule::Every(10)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("data.cruiser");
    std::fs::write(&p, &ex.data).unwrap();
    let back = import_file(&p, &sc, &ImportOptions::default()).unwrap();
    assert_eq!(state_file::to_csv(&back), state_file::to_csv(sys));
    assert_eq!(back.cruiser, {
        let mut c = sys.cruiser.clone().unwrap();
        c.force = [0.0; 2];
        Some(c)
    });
}

#[test]
fn lammps_dump_round_trip_is_identical() {
    let sc = scene();
    let mut sys = packing().clone();
    let step = 1234u64;
    sys.time = step as f64 * sc.model.dt;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.dump");
    let mut w = TrajectoryWriter::create(
        &p,
        sc.packing.d_small,
        sc.packing.d_large,
        DumpOptions {
            forces: true,
            flags: true,
        },
    )
    .unwrap();
    let mut early = sys.clone();
    early.particles.x[0] += 0.25; // a first frame that must not be the one imported
    w.write_frame(0, &early, &[]).unwrap();
    w.write_frame(step, &sys, &[]).unwrap();
    w.finish().unwrap();
    let back = import_file(&p, &sc, &ImportOptions::default()).unwrap();
    assert_eq!(state_file::to_csv(&back), state_file::to_csv(&sys));
}

#[test]
fn dump_with_diameter_column_and_no_velocities() {
    let sc = scene();
    let l = sc.packing.box_side();
    // A box from 0 to L (not centred), a diameter column and `ITEM: TIME`, as other
    // tools and `dump_modify time yes` write.
    let text = format!(
        "ITEM: TIME\n0.0\nITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff pp\n0 {l}\n0 {l}\n-0.5 0.5\nITEM: ATOMS id type diameter x y\n5 1 1 1.5 2.5\n9 2 1.4 3 4\n"
    );
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("other.dump");
    std::fs::write(&p, text).unwrap();
    let s = import_file(&p, &sc, &ImportOptions::default()).unwrap();
    assert_eq!(s.particles.id, [5, 9]);
    assert!((s.particles.x[0] - (1.5 - 0.5 * l)).abs() < 1e-12);
    assert_eq!(s.particles.vx, [0.0, 0.0]);
    assert_eq!(s.particles.m[1], 1.4 * 1.4);
    assert!(s.cruiser.is_none());
}

fn import_cmd(file: &Path, scenario: &str, out: &Path, extra: &[&str]) -> (bool, String) {
    let o = Command::new(BIN)
        .arg("import")
        .arg(file)
        .args(["--scenario", scenario, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn import_command_checks_box_and_sizes() {
    let sys = packing();
    let sc = scene();
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data.cruiser");
    let ex = export(sys, &sc.model, 10, DumpSchedule::Every(10)).unwrap();
    std::fs::write(&data, &ex.data).unwrap();
    let out = dir.path().join("state.csv");

    let (ok, err) = import_cmd(&data, TINY, &out, &[]);
    assert!(ok, "{err}");
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        state_file::to_csv(sys)
    );

    // The paper's scene has L = 75.6: the box differs.
    let (ok, err) = import_cmd(
        &data,
        "scenarios/upward.toml",
        &dir.path().join("x.csv"),
        &[],
    );
    assert!(!ok);
    assert!(
        err.contains("box side along x") && err.contains("75.6"),
        "{err}"
    );

    // One particle of another size.
    let mut odd = sys.clone();
    let k = odd.particles.order_by_id()[3];
    odd.particles.d[k] = 1.2;
    odd.particles.m[k] = 1.44;
    let ex = export(&odd, &sc.model, 10, DumpSchedule::Every(10)).unwrap();
    let data2 = dir.path().join("odd.data");
    std::fs::write(&data2, &ex.data).unwrap();
    let (ok, err) = import_cmd(&data2, TINY, &dir.path().join("y.csv"), &[]);
    assert!(!ok);
    assert!(
        err.contains("atom 4") && err.contains("diameter 1.2") && err.contains("--any-sizes"),
        "{err}"
    );
    let (ok, err) = import_cmd(&data2, TINY, &dir.path().join("y.csv"), &["--any-sizes"]);
    assert!(ok, "{err}");
    let y = state_file::read(&dir.path().join("y.csv")).unwrap();
    assert_eq!(state_file::to_csv(&y), state_file::to_csv(&odd));

    // A missing file and a garbage file give errors naming them.
    let (ok, err) = import_cmd(&dir.path().join("nope.data"), TINY, &out, &[]);
    assert!(!ok && err.contains("nope.data"), "{err}");
    let junk = dir.path().join("junk.data");
    std::fs::write(&junk, "hello\n1 atoms\nAtoms\n\n1 1 x 1 0 0 0\n").unwrap();
    let (ok, err) = import_cmd(&junk, TINY, &out, &[]);
    assert!(
        !ok && err.contains("junk.data") && err.contains("line 5"),
        "{err}"
    );
}
