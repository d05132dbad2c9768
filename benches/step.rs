//! Criterion benchmarks of the step kernel on the paper's relaxed packing
//! (`validation/bench_state.csv`, see `cruiser bench`):
//! - `force_pass/fast`: the integrator's force pass (`forces::forces_only`);
//! - `force_pass/reference`: the generic loop (`forces::accumulate`, `SumSink<false>`);
//! - `step/native`, `step/native_sorted`: one full velocity-Verlet step;
//! - `rebuild/one_thread`, `rebuild/two_threads`: a native Verlet rebuild, its
//!   pair search alone or split over a two-thread `Team` (the same list).
//!
//! `cargo bench --bench step`. On a shared machine compare within one run.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use cruiser::engine::candidates::Candidates;
use cruiser::engine::detection::detector::{Detector, Moved};
use cruiser::engine::detection::native::VerletList;
use cruiser::engine::forces::{accumulate, forces_only, LawContext, PairTable, SumSink};
use cruiser::engine::simulation::Simulation;
use cruiser::engine::team::Team;
use cruiser::model::params::ModelParams;
use cruiser::model::system::System;

fn state() -> System {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(cruiser::commands::bench::BENCH_STATE);
    match cruiser::io::state_file::read(&path) {
        Ok(s) => s,
        // Without the cached state: a jittered lattice of the same size.
        Err(_) => cruiser::model::lattice::jittered_lattice(3967, 1),
    }
}

fn force_pass(c: &mut Criterion) {
    let sys = state();
    let model = ModelParams::default();
    let n = sys.particles.len();
    let mut cand = Candidates::default();
    VerletList::new(VerletList::DEFAULT_SKIN).update(&sys, &mut cand);
    let ctx = LawContext::new(&model);
    let mut t = PairTable::default();
    t.build(&cand, &sys.particles.d, ctx.eps);
    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
    let mut g = c.benchmark_group("force_pass");
    g.bench_function("fast", |b| {
        b.iter(|| black_box(forces_only(&sys, &cand, &mut t, &ctx, &mut fx, &mut fy)))
    });
    g.bench_function("reference", |b| {
        b.iter(|| {
            fx.fill(0.0);
            fy.fill(0.0);
            let mut sink = SumSink::<false>::new(&mut fx, &mut fy);
            accumulate(&sys, &cand, &ctx, &mut sink);
            black_box(sink.fc)
        })
    });
    g.finish();
}

fn step(c: &mut Criterion) {
    let sys = state();
    let model = ModelParams::default();
    let mut g = c.benchmark_group("step");
    let mut sim = Simulation::new(
        sys.clone(),
        model.clone(),
        Box::new(VerletList::new(VerletList::DEFAULT_SKIN)),
    );
    g.bench_function("native", |b| b.iter(|| sim.step()));
    let mut sorted = Simulation::new(
        sys,
        model,
        Box::new(VerletList::new(VerletList::DEFAULT_SKIN)),
    );
    sorted.sort_by_cell();
    g.bench_function("native_sorted", |b| b.iter(|| sorted.step()));
    g.finish();
}

fn rebuild(c: &mut Criterion) {
    let sys = state();
    let mut det = VerletList::new(VerletList::DEFAULT_SKIN);
    let mut cand = Candidates::default();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a two-thread pool");
    let mut g = c.benchmark_group("rebuild");
    for (name, two) in [("one_thread", false), ("two_threads", true)] {
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                pool.install(|| {
                    Team::with_helper(|team| {
                        let team = two.then_some(team);
                        let t0 = std::time::Instant::now();
                        for _ in 0..iters {
                            det.invalidate();
                            black_box(det.update_moved_on(&sys, &mut cand, Moved::default(), team));
                        }
                        t0.elapsed()
                    })
                })
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3));
    targets = force_pass, step, rebuild
}
criterion_main!(benches);
