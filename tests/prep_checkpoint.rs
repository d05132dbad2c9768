//! Checkpointed preparation, in process: a settling resumed from any of its
//! checkpoints ends bit for bit where the uninterrupted settling ends, and so
//! does the checkpointed settling itself, on both backends, with friction, with
//! the force-balance criterion and with the cruiser held. The SIGKILL test
//! through the binary is `tools_prep_kill_resume.rs`.

use cruiser::engine::detection::Backend;
use cruiser::io::scenario::Scenario;
use cruiser::model::friction::FrictionModel;
use cruiser::protocol::{self, checkpoint, relax};
use std::path::Path;

/// The tiny tools scene, settling for 6000 steps whatever happens (a tolerance
/// no packing meets that fast), in one of the variants.
fn scene(backend: Backend, variant: &str) -> Scenario {
    let mut sc = Scenario::load(Path::new("tests/tools_data/tiny.toml")).unwrap();
    sc.backend = backend;
    sc.protocol.tolerance = 1e-14;
    sc.protocol.settle_max_time = 60.0;
    match variant {
        "plain" => {}
        "friction" => sc.model.friction = FrictionModel::uniform(0.3),
        "force_balance" => sc.protocol.force_balance_tolerance = Some(1e-6),
        "held" => sc.protocol.hold_cruiser_while_settling = true,
        v => panic!("unknown variant {v}"),
    }
    sc.validate().unwrap();
    sc
}

/// Run the settling of configuration 0 with checkpoints every `every` steps,
/// keeping every checkpoint's text; returns the final state and report.
fn checkpointed(
    sc: &Scenario,
    every: u64,
) -> (
    cruiser::model::system::System,
    relax::RelaxReport,
    Vec<String>,
) {
    let (mut sim, removed, fire) = protocol::place_and_unjam(sc, 0, &mut |_, _, _| {}).unwrap();
    let meta = checkpoint::PrepMeta {
        configuration: 0,
        scenario: protocol::fingerprint::fingerprint_hash(sc),
        removed,
        fire,
        elapsed_seconds: 0.0,
    };
    let mut texts = Vec::new();
    let mut save = |s: &cruiser::engine::simulation::Simulation, p: &relax::RelaxProgress| {
        texts.push(checkpoint::to_text(s, p, &meta));
        Ok(())
    };
    let rep = relax::relax_resumable(
        &mut sim,
        &protocol::settle_settings(sc),
        &mut |_, _| {},
        None,
        Some(relax::Checkpoints {
            every,
            save: &mut save,
        }),
    )
    .unwrap();
    (sim.sys, rep, texts)
}

/// Resume the settling from a checkpoint's text to its end.
fn resumed(sc: &Scenario, text: &str) -> (cruiser::model::system::System, relax::RelaxReport) {
    let ck = checkpoint::from_text(text, "mem").unwrap();
    let mut sim = protocol::simulation(sc, ck.at_reference()).unwrap();
    ck.apply(&mut sim).unwrap();
    let rep = relax::relax_resumable(
        &mut sim,
        &protocol::settle_settings(sc),
        &mut |_, _| {},
        Some(ck.progress),
        None,
    )
    .unwrap();
    (sim.sys, rep)
}

/// The uninterrupted, checkpoint-free settling (the path `prepare` takes).
fn plain(sc: &Scenario) -> (cruiser::model::system::System, relax::RelaxReport) {
    let (mut sim, _, _) = protocol::place_and_unjam(sc, 0, &mut |_, _, _| {}).unwrap();
    let rep = relax::relax(&mut sim, &protocol::settle_settings(sc), &mut |_, _| {}).unwrap();
    (sim.sys, rep)
}

fn check(backend: Backend, variant: &str) {
    let sc = scene(backend, variant);
    let (want, want_rep) = plain(&sc);
    assert!(
        !want_rep.converged && want_rep.steps == 6000,
        "{want_rep:?}"
    );
    // 700 does not divide the check interval (2000) nor the series stride (100).
    let (got, got_rep, texts) = checkpointed(&sc, 700);
    assert_eq!(texts.len(), 9, "checkpoints at 0, 700, ..., 5600");
    assert!(
        got == want,
        "{backend:?} {variant}: checkpointing changed the result"
    );
    assert_eq!(got_rep, want_rep);
    let csv = cruiser::io::state_file::to_csv(&want);
    for (k, text) in texts.iter().enumerate() {
        let (r, r_rep) = resumed(&sc, text);
        assert!(
            r == want,
            "{backend:?} {variant}: resumed from checkpoint {k} (step {}) the state differs",
            700 * k
        );
        assert_eq!(r_rep, want_rep, "{backend:?} {variant}, checkpoint {k}");
        assert_eq!(cruiser::io::state_file::to_csv(&r), csv);
    }
}

#[test]
fn resumed_settling_is_bit_identical_native() {
    check(Backend::Native, "plain");
}

#[test]
fn resumed_settling_is_bit_identical_rapier() {
    check(Backend::Rapier, "plain");
}

#[test]
fn resumed_settling_is_bit_identical_with_friction() {
    check(Backend::Native, "friction");
}

#[test]
fn resumed_settling_is_bit_identical_with_force_balance_and_held_cruiser() {
    check(Backend::Native, "force_balance");
    check(Backend::Native, "held");
}

#[test]
fn a_checkpoint_of_another_scenario_or_configuration_is_refused() {
    let sc = scene(Backend::Native, "plain");
    let (_, _, texts) = checkpointed(&sc, 3000);
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("config_000.checkpoint");
    std::fs::write(&path, &texts[1]).unwrap();
    let told = std::cell::Cell::new(None);
    let on_resume = |k: u64| told.set(Some(k));
    let ck = protocol::PrepCheckpoints {
        path: &path,
        every: 3000,
        on_resume: &on_resume,
    };
    // Configuration 1 finds configuration 0's checkpoint.
    let e = protocol::prepare_resumable(&sc, 1, Some(ck), &mut |_, _, _| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("configuration 0, not 1")
            && e.contains("delete it")
            && e.contains(&path.display().to_string()),
        "{e}"
    );
    let mut other = sc.clone();
    other.model.damping = 0.25;
    let e = protocol::prepare_resumable(&other, 0, Some(ck), &mut |_, _, _| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("different scenario") && e.contains("delete it"),
        "{e}"
    );
    // The right scene resumes from it and reports where.
    let (sys, rep) = protocol::prepare_resumable(&sc, 0, Some(ck), &mut |_, _, _| {}).unwrap();
    assert_eq!(rep.resumed.map(|r| r.0), Some(3000));
    assert_eq!(told.get(), Some(3000));
    let (want, _) = protocol::prepare(&sc, 0, &mut |_, _, _| {}).unwrap();
    assert!(sys == want);
}

/// A shaped cruiser (issue 16) survives a checkpoint: its indentation is written
/// and read back, so the resumed settling is the uninterrupted one.
#[test]
fn a_shaped_cruiser_round_trips_through_a_checkpoint() {
    use cruiser::model::cruiser::{Cruiser, Notch};
    use cruiser::model::indentation::Shape;
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("validation/work/prepared_small-horizontal.csv"),
    )
    .unwrap();
    let mut sys = cruiser::io::state_file::from_csv(&text, "prepared").unwrap();
    let c = sys.cruiser.take().unwrap();
    let v = Cruiser::with_shape(
        c.pos,
        c.radius,
        c.heading,
        Notch {
            width: 3.0,
            depth: 2.0,
        },
        &Shape::V,
    )
    .unwrap();
    sys.cruiser = Some(v.clone());
    let sc = cruiser::io::scenario::Scenario::default();
    let sim = cruiser::protocol::simulation(&sc, sys).unwrap();
    let progress = cruiser::protocol::relax::RelaxProgress {
        steps: 100,
        start_time: 0.0,
        previous_energy: None,
        eta: f64::INFINITY,
        worst_imbalance: 0.0,
    };
    let meta = cruiser::protocol::checkpoint::PrepMeta {
        configuration: 0,
        scenario: 7,
        removed: 3,
        fire: cruiser::protocol::fire::FireReport {
            steps: 1,
            max_overlap: 0.0,
            energy: 0.0,
            converged: true,
        },
        elapsed_seconds: 1.0,
    };
    let back = cruiser::protocol::checkpoint::from_text(
        &cruiser::protocol::checkpoint::to_text(&sim, &progress, &meta),
        "c",
    )
    .unwrap();
    assert_eq!(back.system.cruiser.as_ref().unwrap().shape(), Shape::V);
    assert_eq!(back.system.cruiser, sim.sys.cruiser);
}
