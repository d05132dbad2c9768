//! A small, fast version of the paper's campaign (issue 6): the small horizontal
//! scene, 3 configurations x deltas {0.5, 3.5} x 3 ejections. It asserts only what
//! held by a wide margin in every run we made at this size:
//! - phase II (coasting after the velocity peak) gives the largest displacement
//!   gain in most ejections (measured at paper size: 95-97 %);
//! - phase III gives ground back in most ejections ("half a step back");
//! - the mean net displacement after three ejections is forward.
//!
//! The delta ordering of the displacement is NOT asserted: at this size it is
//! inside the configuration spread, and at paper size the horizontal scene
//! orders it the reverse of the paper's (delta 3.5 ahead of 0.5 by 3.6 standard
//! errors, `validation/paper/REPRODUCTION.md`), so the example assertion
//! would test a claim our model does not reproduce.

use cruiser::engine::detection::Backend;
use cruiser::io::scenario::Scenario;
use cruiser::protocol::campaign::{self, CampaignOptions};
use std::path::Path;

#[test]
fn small_campaign_shows_the_papers_phases_and_forward_motion() {
    let mut sc = Scenario::load(Path::new("scenarios/small-horizontal.toml")).unwrap();
    sc.backend = Backend::Native;
    sc.protocol.configurations = 3;
    sc.protocol.deltas = vec![0.5, 3.5];
    sc.protocol.ejections = 3;
    sc.protocol.check_interval = 50.0;
    let dir = tempfile::tempdir().unwrap();
    let opt = CampaignOptions {
        out: dir.path().to_path_buf(),
        threads: 0,
        shard: None,
        progress: false,
    };
    let outcome = campaign::run_campaign(&sc, &opt).unwrap();
    assert!(outcome.failures.is_empty(), "{:?}", outcome.failures);
    let rows = outcome.rows;
    assert_eq!(rows.len(), 3 * 2 * 3);
    let with_n: Vec<_> = rows.iter().filter(|r| r.ejected > 0).collect();
    assert!(
        with_n.len() >= rows.len() / 2,
        "too few ejections had pocketed particles"
    );
    let ii_largest = with_n
        .iter()
        .filter(|r| r.gained[1] >= r.gained[0].max(r.gained[2]))
        .count() as f64
        / with_n.len() as f64;
    let iii_back = with_n.iter().filter(|r| r.gained[2] < 0.0).count() as f64 / with_n.len() as f64;
    let last: Vec<f64> = rows
        .iter()
        .filter(|r| r.ejection == 3)
        .map(|r| r.displacement)
        .collect();
    let mean_last = last.iter().sum::<f64>() / last.len() as f64;
    eprintln!(
        "phase II largest in {:.0}% , phase III back in {:.0}%, mean D(N=3) = {mean_last:.3}",
        100.0 * ii_largest,
        100.0 * iii_back
    );
    for r in &rows {
        assert!(r.phase_i_end <= r.phase_ii_end && r.phase_ii_end <= r.relax_time + 1e-9);
    }
    assert!(ii_largest >= 0.6, "phase II largest in only {ii_largest}");
    assert!(
        iii_back >= 0.6,
        "phase III gave ground back in only {iii_back}"
    );
    assert!(
        mean_last > 0.2,
        "mean displacement after 3 ejections {mean_last}"
    );
}
