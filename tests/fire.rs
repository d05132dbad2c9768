//! FIRE that cannot remove every overlap (here: stopped after a few steps, as a
//! jammed packing would be) goes on to the settling and reports it, unless the
//! scene asks for the strict stop; and FIRE on the fast pass takes the steps of
//! the law-loop minimiser, bit for bit.

use cruiser::engine::detection::Backend;
use cruiser::engine::simulation::Simulation;
use cruiser::engine::step_threads::StepThreads;
use cruiser::io::scenario::Scenario;
use cruiser::model::friction::FrictionModel;
use cruiser::protocol::fire::{minimise, reference};
use cruiser::protocol::fire_simulation;
use std::path::Path;

fn scene(stop: bool) -> Scenario {
    let mut sc = Scenario::load(Path::new("scenarios/small-horizontal.toml")).unwrap();
    sc.backend = Backend::Native;
    sc.fire.max_steps = 20;
    sc.fire.stop_if_unconverged = stop;
    sc.protocol.check_interval = 50.0;
    sc
}

#[test]
fn unconverged_fire_continues_and_is_reported_or_stops_when_asked() {
    let (_, rep) = cruiser::protocol::prepare(&scene(false), 0, &mut |_, _, _| {}).unwrap();
    assert!(!rep.fire.converged && rep.fire.steps == 20);
    assert!(rep.fire.max_overlap > 1e-6);
    assert!(rep.relax.steps > 0, "the settling under gravity still ran");
    let err = cruiser::protocol::prepare(&scene(true), 0, &mut |_, _, _| {}).unwrap_err();
    assert!(
        err.to_string()
            .contains("did not converge in 20 FIRE steps"),
        "{err}"
    );
}

/// The preparation's FIRE simulation of configuration 0 (random packing,
/// cruiser held, g = 0, no damping), stepping on `threads`.
fn fire_sim(sc: &Scenario, threads: StepThreads) -> Simulation {
    let (mut sim, _) = fire_simulation(sc, 0).unwrap();
    sim.threads = threads;
    sim
}

fn bits(s: &Simulation) -> Vec<u64> {
    let p = &s.sys.particles;
    let c = s.sys.cruiser.as_ref().unwrap();
    [&p.x, &p.y, &p.vx, &p.vy, &p.fx, &p.fy]
        .iter()
        .flat_map(|a| a.iter())
        .chain(&c.force)
        .map(|x| x.to_bits())
        .collect()
}

#[test]
fn minimise_is_the_reference_bit_for_bit() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| {
        let base = Scenario::load(Path::new("scenarios/small-horizontal.toml")).unwrap();
        let mut frictional = base.clone();
        frictional.model.friction = FrictionModel::uniform(0.3);
        let mut native = base.clone();
        native.backend = Backend::Native;
        for (name, mut sc) in [
            ("rapier", base),
            ("native", native),
            ("friction", frictional),
        ] {
            // To convergence, then cut short (unconverged, as a jammed
            // packing would leave it).
            for cap in [None, Some(777)] {
                if let Some(cap) = cap {
                    sc.fire.max_steps = cap;
                }
                let mut r = fire_sim(&sc, StepThreads::One);
                let want = reference(&mut r, &sc.fire);
                assert_eq!(want.converged, cap.is_none(), "{name}: {want:?}");
                assert!(want.steps > 500, "{name}: FIRE should take many steps");
                for threads in [StepThreads::One, StepThreads::Two, StepThreads::Pool] {
                    let label = format!("{name}, {threads:?}, cap {cap:?}");
                    let mut s = fire_sim(&sc, threads);
                    let got = minimise(&mut s, &sc.fire);
                    assert_eq!(got, want, "{label}");
                    assert!(bits(&s) == bits(&r), "{label}: the states differ");
                    assert_eq!(s.stats, r.stats, "{label}");
                }
            }
        }
    });
}
