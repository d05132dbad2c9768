//! What a settling checkpoint costs (issue 18): writing one checkpoint of the
//! paper's relaxed packing (`validation/bench_state.csv`, 3967 discs, with
//! gravity, native backend) against 1000 steps of the same simulation, in one
//! run. With `output.checkpoint_stride = 100 000` the cost per stride is
//! `write / (100 x steps_1000)`.
//!
//! `cargo bench --bench checkpoint`.

use criterion::{criterion_group, criterion_main, Criterion};
use cruiser::engine::detection::native::VerletList;
use cruiser::engine::simulation::Simulation;
use cruiser::model::params::ModelParams;
use cruiser::protocol::checkpoint::{self, PrepMeta};
use cruiser::protocol::fire::FireReport;
use cruiser::protocol::relax::RelaxProgress;

fn checkpoint_cost(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(cruiser::commands::bench::BENCH_STATE);
    let sys = cruiser::io::state_file::read(&path)
        .unwrap_or_else(|_| cruiser::model::lattice::jittered_lattice(3967, 1));
    let model = ModelParams {
        gravity: 1e-3,
        ..ModelParams::default()
    };
    let mut sim = Simulation::new(
        sys,
        model,
        Box::new(VerletList::new(VerletList::DEFAULT_SKIN)),
    );
    let progress = RelaxProgress {
        steps: 0,
        start_time: 0.0,
        previous_energy: Some(1.0),
        eta: 1.0,
        worst_imbalance: 0.0,
    };
    let meta = PrepMeta {
        configuration: 0,
        scenario: 0,
        removed: 0,
        fire: FireReport {
            steps: 0,
            max_overlap: 0.0,
            energy: 0.0,
            converged: true,
        },
        elapsed_seconds: 0.0,
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("config_000.checkpoint");
    let mut g = c.benchmark_group("checkpoint");
    g.sample_size(20);
    g.bench_function("write_paper_packing", |b| {
        b.iter(|| checkpoint::write(&out, &sim, &progress, &meta).unwrap())
    });
    g.bench_function("steps_1000_paper_packing", |b| {
        b.iter(|| sim.run(1000).unwrap())
    });
    g.finish();
}

criterion_group!(benches, checkpoint_cost);
criterion_main!(benches);
