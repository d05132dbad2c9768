//! Trajectory output of the protocol (`[output] trajectory_stride`): the
//! `trajectory_NNN.dump` files parse back as LAMMPS dumps whose every frame holds
//! exactly the state of an independent re-simulation at that step (atom count,
//! box, types, radii, positions, velocities, forces, pocket/ejected flags), and
//! switching the trajectory on changes no result.

use cruiser::io::dump::{read_frames, FLAG_EJECTED, TYPE_CRUISER, TYPE_LARGE, TYPE_SMALL};
use cruiser::io::scenario::Scenario;
use cruiser::model::system::System;
use cruiser::protocol::{self, ejection, layout, run};
use std::collections::HashMap;
use std::path::Path;

fn scene() -> Scenario {
    let mut sc = Scenario::load(Path::new("tests/tools_data/tiny.toml")).unwrap();
    sc.protocol.ejections = 2;
    sc
}

/// Compare one dump frame with the state, bit for bit.
fn assert_frame_is_state(
    f: &cruiser::io::dump::DumpFrame,
    sys: &System,
    ejected: &[u64],
    forces: bool,
) {
    let half = sys.sim_box.half();
    assert_eq!(f.bounds[0], [-half, half]);
    assert_eq!(f.bounds[1], [-half, half]);
    assert_eq!(f.boundary, ["ff", "ff", "pp"]);
    let p = &sys.particles;
    assert_eq!(f.rows.len(), p.len() + 1, "atom count at step {}", f.step);
    let c = |n: &str| f.column(n).unwrap_or_else(|| panic!("no column {n}"));
    let (ci, ct, cx, cy, cz, cr, cvx, cvy, cfl) = (
        c("id"),
        c("type"),
        c("x"),
        c("y"),
        c("z"),
        c("radius"),
        c("vx"),
        c("vy"),
        c("flag"),
    );
    let by_id: HashMap<u64, usize> = (0..p.len()).map(|i| (p.id[i], i)).collect();
    let max_id = *p.id.iter().max().unwrap();
    let mut seen_cruiser = false;
    for r in &f.rows {
        let id = r[ci] as u64;
        assert_eq!(r[cz], 0.0);
        if id == max_id + 1 {
            let cr_ = sys.cruiser.as_ref().unwrap();
            assert_eq!(r[ct] as u32, TYPE_CRUISER);
            assert_eq!(r[cx].to_bits(), cr_.pos[0].to_bits());
            assert_eq!(r[cy].to_bits(), cr_.pos[1].to_bits());
            assert_eq!(r[cvx].to_bits(), cr_.vel[0].to_bits());
            assert_eq!(r[cr], cr_.radius);
            if forces {
                assert_eq!(r[c("fx")].to_bits(), cr_.force[0].to_bits());
            }
            seen_cruiser = true;
            continue;
        }
        let i = by_id[&id];
        let want_type = if p.d[i] == 1.0 {
            TYPE_SMALL
        } else {
            TYPE_LARGE
        };
        assert_eq!(r[ct] as u32, want_type);
        assert_eq!(r[cr], 0.5 * p.d[i]);
        assert_eq!(r[cx].to_bits(), p.x[i].to_bits(), "x of {id} at {}", f.step);
        assert_eq!(r[cy].to_bits(), p.y[i].to_bits(), "y of {id} at {}", f.step);
        assert_eq!(r[cvx].to_bits(), p.vx[i].to_bits());
        assert_eq!(r[cvy].to_bits(), p.vy[i].to_bits());
        if forces {
            assert_eq!(r[c("fx")].to_bits(), p.fx[i].to_bits());
            assert_eq!(r[c("fy")].to_bits(), p.fy[i].to_bits());
        }
        let pocket = sys.cruiser.as_ref().unwrap().in_pocket([p.x[i], p.y[i]]);
        let want_flag = if ejected.contains(&id) {
            FLAG_EJECTED as f64
        } else if pocket {
            1.0
        } else {
            0.0
        };
        assert_eq!(r[cfl], want_flag, "flag of {id} at {}", f.step);
    }
    assert!(seen_cruiser);
}

#[test]
fn trajectory_frames_equal_the_state_and_change_nothing() {
    let mut sc = scene();
    let (prepared, _) = protocol::prepare(&sc, 0, &mut |_, _, _| {}).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let off = tmp.path().join("off");
    let rows_off = run::run(&sc, &prepared, 0, 2.0, &off, &mut |_, _| {}).unwrap();

    let stride = 250; // not a multiple of series_stride = 100: both must still be right
    sc.output.trajectory_stride = stride;
    sc.output.trajectory_forces = true;
    let on = tmp.path().join("on");
    let t = std::time::Instant::now();
    let rows_on = run::run(&sc, &prepared, 0, 2.0, &on, &mut |_, _| {}).unwrap();
    eprintln!("run with trajectory: {:.2} s", t.elapsed().as_secs_f64());
    assert_eq!(rows_on, rows_off, "the trajectory changed the results");
    let d_on = layout::run_dir(&on, 0, 2.0);
    let d_off = layout::run_dir(&off, 0, 2.0);
    for n in 1..=2 {
        let name = format!("series_{n:03}.csv");
        assert_eq!(
            std::fs::read(d_on.join(&name)).unwrap(),
            std::fs::read(d_off.join(&name)).unwrap(),
            "{name} changed"
        );
        assert!(!d_off.join(format!("trajectory_{n:03}.dump")).exists());
        assert!(!d_on
            .join(format!(".trajectory_{n:03}.dump.partial"))
            .exists());
    }
    assert!(d_on.join("before.svg").exists() && d_on.join("after.svg").exists());

    // Independent re-simulation of both ejections, frame by frame.
    let mut sys = prepared.clone();
    for n in 1..=2u32 {
        let path = d_on.join(format!("trajectory_{n:03}.dump"));
        let text = std::fs::read_to_string(&path).unwrap();
        let frames = read_frames(&text, &path.display().to_string()).unwrap();
        let relax_steps = rows_on[n as usize - 1].relax_steps;
        let steps: Vec<u64> = frames.iter().map(|f| f.step).collect();
        let want: Vec<u64> = (0..=relax_steps).step_by(stride as usize).collect();
        assert_eq!(steps, want, "ejection {n}: dumped steps");
        let ids = ejection::shift_pocketed(&mut sys, 2.0);
        assert_eq!(ids.len(), rows_on[n as usize - 1].ejected);
        let mut sim = protocol::simulation(&sc, sys).unwrap();
        for f in &frames {
            sim.run(f.step - sim.steps).unwrap();
            assert_frame_is_state(f, &sim.sys, &ids, true);
        }
        sim.run(relax_steps - sim.steps).unwrap();
        sys = sim.sys;
    }
    // The re-simulated end state is the run's final state.
    let fin = cruiser::io::state_file::read(&d_on.join("state_002.csv")).unwrap();
    assert_eq!(
        cruiser::io::state_file::to_csv(&fin),
        cruiser::io::state_file::to_csv(&sys)
    );
}

#[test]
fn trajectory_is_off_by_default() {
    let sc = Scenario::parse("version = 1\n", Path::new("x.toml")).unwrap();
    assert_eq!(sc.output.trajectory_stride, 0);
    assert!(!sc.output.trajectory_forces);
    let sc = Scenario::parse(
        "version = 1\n[output]\ntrajectory_stride = 10\ntrajectory_forces = true\n",
        Path::new("x.toml"),
    )
    .unwrap();
    assert_eq!(sc.output.trajectory_stride, 10);
}
