//! FIRE that cannot remove every overlap (here: stopped after a few steps, as a
//! jammed packing would be) goes on to the settling and reports it, unless the
//! scene asks for the strict stop.

use cruiser::engine::detection::Backend;
use cruiser::io::scenario::Scenario;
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
