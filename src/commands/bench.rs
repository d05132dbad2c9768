//! `cruiser bench`: step throughput of every backend on the paper's relaxed packing,
//! an optional LAMMPS reference on the same state, and a scaling study.
//!
//! Every figure is wall-clock on a possibly shared machine, so the bench reports
//! *ratios measured in the same run* next to the absolute numbers: compare ratios,
//! not seconds, across machines or runs.
//!
//! - The state: the relaxed upward-scene packing (configuration 0 of
//!   `scenarios/upward.toml`, native backend), cached in [`BENCH_STATE`] because
//!   preparing it (FIRE + settling) takes minutes.
//! - Backends: native; rapier amortised; rapier every step (fewer steps: it is
//!   ~10x slower per step). Each backend integrates the same state for the same
//!   model; the timed phase follows a short warm-up (first detection, caches).
//! - `--lammps`: the same particles (cruiser as one more atom type without notch)
//!   in LAMMPS `pair_style granular hooke`, timed by LAMMPS' own "Loop time".
//! - `--scaling`: packings of 1e3..1e6 discs at phi = 0.833 (see [`jittered_lattice`](crate::model::lattice::jittered_lattice)).

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::engine::detection::detector::Detector;
use crate::engine::detection::native::VerletList;
use crate::engine::detection::rapier::{RapierDetector, RapierMode};
use crate::engine::detection::Backend;
use crate::engine::simulation::Simulation;
use crate::engine::step_threads::StepThreads;
use crate::io::scenario::Scenario;
use crate::model::lattice::jittered_lattice;
use crate::model::params::ModelParams;
use crate::model::system::System;

/// Where the prepared bench state is cached (relative to the crate root).
pub const BENCH_STATE: &str = "validation/bench_state.csv";

/// Where the start of the settling workload is cached: configuration 0 of
/// `scenarios/upward.toml` after FIRE, as the settling under gravity starts.
pub const SETTLING_STATE: &str = "validation/bench_settling_state.csv";

/// Steps of settling under gravity (native backend) before the settling
/// workload is timed: its first steps start from rest, and the packing falls and
/// bounces most between 4e3 and 2e4 steps (rebuilds every 130-250 steps, against
/// one in 3000 in the relaxed state).
pub const SETTLING_WARMUP: u64 = 4000;

/// One timed run.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchLine {
    /// Backend (`native`, `rapier`, `lammps`).
    pub backend: String,
    /// Detection mode (`verlet`, `amortised`, `every-step`, ...).
    pub detection: String,
    /// Number of particles (without the cruiser).
    pub particles: usize,
    /// Timed steps.
    pub steps: u64,
    /// Wall-clock seconds of the timed steps.
    pub seconds: f64,
    /// `particles * steps / seconds`.
    pub particle_steps_per_s: f64,
    /// CPU seconds of the timing thread ([`thread_cpu_seconds`]; equals `seconds` where
    /// unavailable). On a shared machine this, not the wall clock, is the cost.
    pub cpu_seconds: f64,
    /// Which state was timed (`relaxed`, `ejection`, `lattice`).
    pub workload: String,
    /// CPU seconds of each round, in round order ([`run_backends`]; empty
    /// elsewhere): a ratio of two lines per round, then its median, is steadier
    /// on a shared machine than the ratio of the best rounds.
    pub round_cpu: Vec<f64>,
}

impl BenchLine {
    /// A line from a [`Timing`].
    pub fn new(backend: &str, detection: &str, particles: usize, steps: u64, t: Timing) -> Self {
        Self {
            backend: backend.into(),
            detection: detection.into(),
            particles,
            steps,
            seconds: t.wall,
            particle_steps_per_s: particles as f64 * steps as f64 / t.wall,
            cpu_seconds: t.cpu,
            workload: String::new(),
            round_cpu: Vec::new(),
        }
    }

    /// The median over the rounds of `other`'s CPU time over this line's (the
    /// speedup of this line over `other`, paired round by round); `None`
    /// without rounds.
    pub fn median_round_speedup(&self, other: &BenchLine) -> Option<f64> {
        let mut r: Vec<f64> = self
            .round_cpu
            .iter()
            .zip(&other.round_cpu)
            .map(|(a, b)| b / a)
            .collect();
        if r.is_empty() {
            return None;
        }
        r.sort_by(f64::total_cmp);
        let m = r.len();
        Some(if m % 2 == 1 {
            r[m / 2]
        } else {
            0.5 * (r[m / 2 - 1] + r[m / 2])
        })
    }

    /// `particles * steps / cpu_seconds`.
    pub fn cpu_particle_steps_per_s(&self) -> f64 {
        self.particles as f64 * self.steps as f64 / self.cpu_seconds
    }

    /// The line as one JSON object.
    pub fn json(&self) -> String {
        serde_json::json!({
            "workload": self.workload,
            "backend": self.backend,
            "detection": self.detection,
            "particles": self.particles,
            "steps": self.steps,
            "seconds": self.seconds,
            "particle_steps_per_s": self.particle_steps_per_s,
            "cpu_seconds": self.cpu_seconds,
            "cpu_particle_steps_per_s": self.cpu_particle_steps_per_s(),
        })
        .to_string()
    }

    /// CPU microseconds per step.
    pub fn us_per_step(&self) -> f64 {
        1e6 * self.cpu_seconds / self.steps as f64
    }

    /// CPU nanoseconds per particle-step.
    pub fn ns_per_particle_step(&self) -> f64 {
        1e9 / self.cpu_particle_steps_per_s()
    }
}

/// Wall-clock and CPU time of a timed section.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timing {
    /// Wall-clock seconds.
    pub wall: f64,
    /// CPU seconds of the calling thread.
    pub cpu: f64,
}

/// CPU time of the calling thread in seconds (`CLOCK_THREAD_CPUTIME_ID`, exact to
/// the nanosecond; `/proc/thread-self/schedstat`, which is only brought up to date
/// at the scheduler's ticks, would be off by up to 4 ms per reading), `None`
/// where the clock is missing.
pub fn thread_cpu_seconds() -> Option<f64> {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid, writable timespec.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    (rc == 0).then_some(t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64)
}

/// Time `f` (wall and thread CPU).
pub fn timed<T>(f: impl FnOnce() -> T) -> (Timing, T) {
    let c0 = thread_cpu_seconds();
    let t = Instant::now();
    let out = f();
    let wall = t.elapsed().as_secs_f64();
    let cpu = match (c0, thread_cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => wall,
    };
    (Timing { wall, cpu }, out)
}

/// The bench state: read `path` if it exists, else prepare configuration 0 of
/// `scenarios/upward.toml` with the native backend and save it to `path`.
pub fn bench_state(path: &Path, scenario: &Path) -> anyhow::Result<System> {
    if path.exists() {
        return Ok(crate::io::state_file::read(path)?);
    }
    let mut sc = Scenario::load(scenario)?;
    sc.backend = Backend::Native;
    eprintln!(
        "bench: {} not found; preparing configuration 0 of {} (FIRE + settling, minutes)",
        path.display(),
        scenario.display()
    );
    let t = Instant::now();
    let mut last = 0.0;
    let (sys, rep) = crate::protocol::prepare(&sc, 0, &mut |stage, k, total| {
        let e = t.elapsed().as_secs_f64();
        if e - last > 10.0 {
            last = e;
            eprintln!("bench: {stage} {k}/{total} ({e:.0} s)");
        }
    })?;
    eprintln!(
        "bench: prepared in {:.0} s (FIRE {} steps, settling {} steps, converged {}); saving {}",
        t.elapsed().as_secs_f64(),
        rep.fire.steps,
        rep.relax.steps,
        rep.relax.converged,
        path.display()
    );
    save(&sys, path)?;
    Ok(sys)
}

fn save(sys: &System, path: &Path) -> anyhow::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    crate::io::state_file::write(sys, path)?;
    Ok(())
}

/// Steps 1-3 of [`crate::protocol::prepare`] for configuration `config` of `sc`
/// (placement, insertion, FIRE at g = 0 with the cruiser held), returning the
/// state as the settling under gravity starts from it (clock at 0, cruiser
/// held only if the scene holds it while settling): the same arithmetic, so
/// settling it with the scene's simulation gives `prepare`'s packing
/// (`tests::fire_state_then_settling_is_prepare`).
pub fn fire_state(sc: &Scenario, config: u32) -> anyhow::Result<System> {
    use crate::protocol::{fire, fire_simulation};
    let (mut sim, _) = fire_simulation(sc, config)?;
    fire::minimise(&mut sim, &sc.fire);
    let mut sys = sim.sys;
    sys.time = 0.0;
    if let Some(c) = &mut sys.cruiser {
        c.fixed = sc.protocol.hold_cruiser_while_settling;
    }
    Ok(sys)
}

/// The start of the settling workload: read `path` if it exists, else compute
/// [`fire_state`] of configuration 0 of `scenario` (native backend) and save it.
pub fn settling_state(path: &Path, scenario: &Path) -> anyhow::Result<System> {
    if path.exists() {
        return Ok(crate::io::state_file::read(path)?);
    }
    let mut sc = Scenario::load(scenario)?;
    sc.backend = Backend::Native;
    eprintln!(
        "bench: {} not found; FIRE of configuration 0 of {} (a minute)",
        path.display(),
        scenario.display()
    );
    let sys = fire_state(&sc, 0)?;
    save(&sys, path)?;
    Ok(sys)
}

/// Time `steps` steps of `sys` with `det` after `warmup` untimed steps, with the
/// steps' `threads` (on one, the CPU time of the calling thread is the whole
/// cost) and the pair kernel's skin `pair_skin` (`None`: the detector's
/// default) and, with `budget`, the energy budget kept.
#[allow(clippy::too_many_arguments)]
pub fn time_steps_on(
    sys: &System,
    model: &ModelParams,
    det: Box<dyn Detector>,
    warmup: u64,
    steps: u64,
    threads: StepThreads,
    pair_skin: Option<Option<f64>>,
    budget: bool,
) -> anyhow::Result<(Timing, Simulation)> {
    let mut sim = bench_simulation(sys, model, det, pair_skin, budget);
    sim.threads = threads;
    sim.run(warmup)?;
    let (t, r) = timed(|| sim.run(steps));
    r?;
    Ok((t, sim))
}

/// Options of [`run_backends`].
#[derive(Debug, Clone, PartialEq)]
pub struct BackendOptions {
    /// Timed steps of native and rapier amortised.
    pub steps: u64,
    /// Timed steps of rapier every-step.
    pub every_step_steps: u64,
    /// Verlet skin / rapier prediction distance.
    pub skin: f64,
    /// Native only (no rapier).
    pub native_only: bool,
    /// Timings per backend (interleaved); the least CPU time is kept.
    pub rounds: u32,
    /// The pair kernel's skin of every timed run (`bench --pair-skin`; `None`:
    /// each detector's default, `Some(None)`: every candidate pair).
    pub pair_skin: Option<Option<f64>>,
    /// Keep the energy budget ([`Simulation::tally`]) in every timed run, as a
    /// campaign does by default (`[output] energy_budget`).
    pub budget: bool,
}

/// Builds a backend's detector for a state.
type MakeDetector = Box<dyn Fn(&System) -> Box<dyn Detector>>;

/// One backend of [`run_backends`]: its names, state and detector.
struct Case {
    backend: &'static str,
    detection: String,
    sys: System,
    steps: u64,
    warm: u64,
    detector: MakeDetector,
    /// The pair kernel's skin, if not the run's ([`BackendOptions::pair_skin`]).
    pair_skin: Option<Option<f64>>,
}

/// Native, native on storage sorted by cell, rapier amortised (at the scenario
/// default skin of the workload, `rapier_skin`, and at `o.skin` if it differs) and rapier every-step on `sys`,
/// in that order, `warm` untimed steps first. Each is timed `o.rounds` times,
/// the rounds interleaved (so a burst of load hits every backend alike), and
/// the line keeps the round with the least CPU time.
pub fn run_backends(
    sys: &System,
    model: &ModelParams,
    o: &BackendOptions,
    warm: u64,
    rapier_skin: f64,
) -> anyhow::Result<Vec<BenchLine>> {
    let n = sys.particles.len();
    let skin = o.skin;
    let mut cases = vec![Case {
        backend: "native",
        detection: "verlet".into(),
        sys: sys.clone(),
        steps: o.steps,
        warm,
        detector: Box::new(move |_| Box::new(VerletList::new(skin))),
        pair_skin: None,
    }];
    let mut sorted = Simulation::new(sys.clone(), model.clone(), Box::new(VerletList::new(skin)));
    sorted.sort_by_cell();
    cases.push(Case {
        backend: "native",
        detection: "verlet-sorted".into(),
        sys: sorted.sys,
        steps: o.steps,
        warm,
        detector: Box::new(move |_| Box::new(VerletList::new(skin))),
        pair_skin: None,
    });
    // The kernel on the kept pairs, which native's tight list does not use by
    // default: what they would give it, in this run.
    cases.push(Case {
        backend: "native",
        detection: "verlet-kept".into(),
        sys: sys.clone(),
        steps: o.steps,
        warm,
        detector: Box::new(move |_| Box::new(VerletList::new(skin))),
        pair_skin: Some(Some(crate::engine::detection::detector::KEPT_PAIR_SKIN)),
    });
    if !o.native_only {
        // The scenario default first (what a campaign runs), then `--skin` if it differs.
        let tuned = rapier_skin;
        let mut skins = vec![(tuned, "amortised".to_string(), None)];
        if skin != tuned {
            skins.push((skin, format!("amortised-{skin}"), None));
        }
        skins.push((tuned, "amortised-all-pairs".to_string(), Some(None)));
        for (sk, label, pair_skin) in skins {
            cases.push(Case {
                backend: "rapier",
                detection: label,
                sys: sys.clone(),
                steps: o.steps,
                warm,
                detector: Box::new(move |s| {
                    Box::new(RapierDetector::new(s, RapierMode::Amortised { skin: sk }))
                }),
                pair_skin,
            });
        }
        if o.every_step_steps > 0 {
            cases.push(Case {
                backend: "rapier",
                detection: "every-step".into(),
                sys: sys.clone(),
                steps: o.every_step_steps,
                warm: warm.min(5),
                detector: Box::new(|s| Box::new(RapierDetector::new(s, RapierMode::EveryStep))),
                pair_skin: None,
            });
        }
    }
    let mut best: Vec<Option<Timing>> = vec![None; cases.len()];
    let mut rounds: Vec<Vec<f64>> = vec![Vec::new(); cases.len()];
    for round in 0..o.rounds.max(1) {
        for ((c, b), r) in cases.iter().zip(&mut best).zip(&mut rounds) {
            let (t, mut sim) = time_steps_on(
                &c.sys,
                model,
                (c.detector)(&c.sys),
                c.warm,
                c.steps,
                StepThreads::One,
                c.pair_skin.or(o.pair_skin),
                o.budget,
            )?;
            if round == 0 {
                let (kept, filters) = sim.kept_pairs();
                let cd = sim.candidates();
                eprintln!(
                    "bench: {} {}: {} candidate pairs ({:.2} per particle), {} wall, {} cruiser candidates, {} detections in {} steps; the kernel's last pass {} pairs, {} filters",
                    c.backend,
                    c.detection,
                    cd.pairs.len(),
                    cd.pairs.len() as f64 / n as f64,
                    cd.walls.len(),
                    cd.cruiser.len(),
                    sim.detections(),
                    sim.steps,
                    kept,
                    filters
                );
            }
            if b.is_none_or(|b| t.cpu < b.cpu) {
                *b = Some(t);
            }
            r.push(t.cpu);
        }
    }
    Ok(cases
        .iter()
        .zip(best)
        .zip(rounds)
        .map(|((c, t), r)| {
            let mut l = BenchLine::new(c.backend, &c.detection, n, c.steps, t.unwrap_or_default());
            l.round_cpu = r;
            l
        })
        .collect())
}

/// CPU microseconds per call of the integrator's force pass
/// ([`crate::engine::forces::forces_only`]) and of the reference loop
/// ([`crate::engine::forces::accumulate`] with a `SumSink<false>`) on the fixed state `sys`
/// (candidates from a native Verlet list), best of 5 rounds of `reps` calls.
pub fn kernel_us(sys: &System, model: &ModelParams, reps: u32) -> (f64, f64) {
    use crate::engine::candidates::Candidates;
    use crate::engine::forces::{accumulate, forces_only, LawContext, PairTable, SumSink};
    let n = sys.particles.len();
    let mut cand = Candidates::default();
    VerletList::new(VerletList::DEFAULT_SKIN).update(sys, &mut cand);
    let ctx = LawContext::new(model);
    let mut t = PairTable::default();
    t.build(&cand, &sys.particles.d, ctx.eps);
    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
    let mut best = (f64::INFINITY, f64::INFINITY);
    for _ in 0..5 {
        let (a, _) = timed(|| {
            for _ in 0..reps {
                std::hint::black_box(forces_only(sys, &cand, &mut t, &ctx, &mut fx, &mut fy));
            }
        });
        let (b, _) = timed(|| {
            for _ in 0..reps {
                fx.fill(0.0);
                fy.fill(0.0);
                let mut sink = SumSink::<false>::new(&mut fx, &mut fy);
                accumulate(sys, &cand, &ctx, &mut sink);
                std::hint::black_box(sink.fc);
            }
        });
        best.0 = best.0.min(a.cpu);
        best.1 = best.1.min(b.cpu);
    }
    (1e6 * best.0 / reps as f64, 1e6 * best.1 / reps as f64)
}

/// One workload's two-thread figure: wall seconds of the same steps on one
/// thread and on two ([`StepThreads::Two`], a 2-thread pool), best of `rounds`
/// (interleaved), and whether the two gave the same bits.
#[derive(Debug, Clone, PartialEq)]
pub struct ThreadLine {
    /// Workload name.
    pub workload: String,
    /// Backend.
    pub backend: String,
    /// Particles.
    pub particles: usize,
    /// Timed steps.
    pub steps: u64,
    /// Wall seconds on one thread.
    pub wall_1: f64,
    /// Wall seconds on two.
    pub wall_2: f64,
    /// Wall seconds with the measured choice ([`StepThreads::Pool`], what a
    /// lone campaign job gets).
    pub wall_probe: f64,
    /// Wall seconds of the timed steps of two independent one-thread copies
    /// run at once (two campaign jobs), both set up before either starts:
    /// `2 wall_1 / wall_pair` is the speedup the machine offers two threads that
    /// never wait for each other.
    pub wall_pair: f64,
    /// Per round: the one-thread wall over the two-thread wall of the runs
    /// just after it (a noisy machine moves both alike within a round).
    pub round_speedups: Vec<f64>,
    /// The final states of the runs are bit-identical.
    pub identical: bool,
}

impl ThreadLine {
    /// The median of [`ThreadLine::round_speedups`].
    pub fn median_speedup(&self) -> f64 {
        let mut v = self.round_speedups.clone();
        v.sort_by(f64::total_cmp);
        match v.len() {
            0 => f64::NAN,
            n if n % 2 == 1 => v[n / 2],
            n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
        }
    }
}

/// [`ThreadLine`]s of `sys` for the native backend and rapier (at the workload's
/// default skin `rapier_skin`) unless `native_only`.
pub fn thread_lines(
    workload: &str,
    sys: &System,
    model: &ModelParams,
    o: &BackendOptions,
    warm: u64,
    rapier_skin: f64,
) -> anyhow::Result<Vec<ThreadLine>> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build()?;
    let mut out = Vec::new();
    let mut backends = vec!["native"];
    if !o.native_only {
        backends.push("rapier");
    }
    for be in backends {
        let det = |s: &System| -> Box<dyn Detector> {
            if be == "native" {
                Box::new(VerletList::new(o.skin))
            } else {
                Box::new(RapierDetector::new(
                    s,
                    RapierMode::Amortised { skin: rapier_skin },
                ))
            }
        };
        let (mut w1, mut w2, mut wp, mut wpair) =
            (f64::INFINITY, f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut identical = true;
        let mut round_speedups = Vec::new();
        let same = |a: &Simulation, b: &Simulation| {
            let (p, q) = (&a.sys.particles, &b.sys.particles);
            let eq =
                |u: &[f64], v: &[f64]| u.iter().zip(v).all(|(u, v)| u.to_bits() == v.to_bits());
            // With the budget, its sums too (the two-thread tally keeps one thread's bits).
            let tally = |s: &Simulation| {
                s.tally
                    .map(|t| [t.pair, t.notch, t.cruiser_work, t.partition].map(f64::to_bits))
            };
            eq(&p.x, &q.x)
                && eq(&p.y, &q.y)
                && eq(&p.vx, &q.vx)
                && eq(&p.vy, &q.vy)
                && tally(a) == tally(b)
        };
        let on = |t: StepThreads| {
            pool.install(|| {
                time_steps_on(
                    sys,
                    model,
                    det(sys),
                    warm,
                    o.steps,
                    t,
                    o.pair_skin,
                    o.budget,
                )
            })
        };
        for _ in 0..o.rounds.max(1) {
            let (a, sa) = on(StepThreads::One)?;
            let (b, sb) = on(StepThreads::Two)?;
            let (c, sc) = on(StepThreads::Pool)?;
            // Both copies set up and warmed before either clock starts (a
            // rapier world takes a while to build, which is no step).
            let start = std::sync::Barrier::new(2);
            let copy = || {
                pool.install(|| -> anyhow::Result<_> {
                    let mut sim = bench_simulation(sys, model, det(sys), o.pair_skin, o.budget);
                    sim.threads = StepThreads::One;
                    sim.run(warm)?;
                    start.wait();
                    let t0 = std::time::Instant::now();
                    sim.run(o.steps)?;
                    Ok((t0, std::time::Instant::now(), sim))
                })
            };
            let (x, y) = std::thread::scope(|sc| {
                let h = sc.spawn(copy);
                let x = copy();
                (x, h.join().expect("bench thread"))
            });
            let ((x0, x1, x), (y0, y1, y)) = (x?, y?);
            wpair = wpair.min((x1.max(y1) - x0.min(y0)).as_secs_f64());
            round_speedups.push(a.wall / b.wall);
            w1 = w1.min(a.wall);
            w2 = w2.min(b.wall);
            wp = wp.min(c.wall);
            identical &= same(&sa, &sb) && same(&sa, &sc) && same(&sa, &x) && same(&sa, &y);
        }
        out.push(ThreadLine {
            workload: workload.into(),
            backend: be.into(),
            particles: sys.particles.len(),
            steps: o.steps,
            wall_1: w1,
            wall_2: w2,
            wall_probe: wp,
            wall_pair: wpair,
            round_speedups,
            identical,
        });
    }
    Ok(out)
}

/// Whether an executable called `name` is on `PATH`.
pub fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// Options of the `bench` command.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    /// One JSON object per line instead of a table.
    pub json: bool,
    /// Also time LAMMPS (if `lmp` is on PATH).
    pub lammps: bool,
    /// Timed steps (native, rapier amortised, LAMMPS).
    pub steps: u64,
    /// Timed steps of rapier every-step (0: skip it).
    pub every_step_steps: u64,
    /// Use a lattice packing of this many discs instead of the paper state.
    pub particles: Option<usize>,
    /// Run the scaling study instead.
    pub scaling: bool,
    /// Largest N of the scaling study.
    pub scaling_max: usize,
    /// Bench-state file.
    pub state: PathBuf,
    /// Start of the settling workload ([`SETTLING_STATE`]).
    pub settling_state: PathBuf,
    /// Verlet skin.
    pub skin: f64,
    /// Native only.
    pub native_only: bool,
    /// Repetitions of the force-pass micro-benchmark (0 skips it).
    pub kernel_reps: u32,
    /// Timings per backend and workload, interleaved; the least CPU time is kept.
    pub rounds: u32,
    /// Also time every workload on two threads against one (wall clock).
    pub threads: bool,
    /// `[detection] pair_skin` of every timed run (`None`: the default).
    pub pair_skin: Option<f64>,
    /// Keep the energy budget in every timed run (a campaign's default).
    pub budget: bool,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            json: false,
            lammps: false,
            steps: 2000,
            every_step_steps: 100,
            particles: None,
            scaling: false,
            scaling_max: 1_000_000,
            state: PathBuf::from(BENCH_STATE),
            settling_state: PathBuf::from(SETTLING_STATE),
            skin: VerletList::DEFAULT_SKIN,
            native_only: false,
            kernel_reps: 500,
            rounds: 3,
            threads: false,
            pair_skin: None,
            budget: false,
        }
    }
}

fn print_line(l: &BenchLine, json: bool, extra: &[(&str, f64)]) {
    if json {
        let mut v: serde_json::Value = serde_json::from_str(&l.json()).unwrap();
        for (k, x) in extra {
            v[*k] = serde_json::json!(x);
        }
        println!("{v}");
    } else {
        let mut s = format!(
            "{:<8} {:<7} {:<13} N = {:>7} {:>6} steps  wall {:>7.3} s  cpu {:>7.3} s  {:>9.1} cpu-us/step  {:>10.3e} particle-steps/cpu-s",
            l.workload,
            l.backend,
            l.detection,
            l.particles,
            l.steps,
            l.seconds,
            l.cpu_seconds,
            l.us_per_step(),
            l.cpu_particle_steps_per_s()
        );
        for (k, x) in extra {
            s.push_str(&format!("  {k} {x:.3}"));
        }
        println!("{s}");
    }
}

/// LAMMPS input for `sys`: a data file (atom_style sphere; types 1 small, 2
/// large, 3 the cruiser as a plain disc without notch) and an input script with
/// MODEL.md's laws as in `/work/shared/lammps/bidisperse-gravity.in`: `pair_style
/// granular` hooke with `k_n = eps / d_ij^2` per type pair and velocity damping `b`
/// between particles (none against the cruiser), box walls as undamped
/// `wall/gran` hooke with `k = 4 eps / d_i^2`, gravity, `nve/sphere disc`, skin 0.3.
pub fn lammps_input(sys: &System, model: &ModelParams, steps: u64) -> (String, String) {
    use std::fmt::Write as _;
    let p = &sys.particles;
    let h = sys.sim_box.half();
    let mut types: Vec<f64> = Vec::new();
    for &d in &p.d {
        if !types.contains(&d) {
            types.push(d);
        }
    }
    types.sort_by(f64::total_cmp);
    let nt = types.len() + usize::from(sys.cruiser.is_some());
    let mut data = String::new();
    let _ = writeln!(data, "cruiser bench state (t = {})\n", sys.time);
    let _ = writeln!(
        data,
        "{} atoms\n{} atom types\n",
        p.len() + usize::from(sys.cruiser.is_some()),
        nt
    );
    let _ = writeln!(
        data,
        "{} {} xlo xhi\n{} {} ylo yhi\n-0.5 0.5 zlo zhi\n",
        -h, h, -h, h
    );
    let _ = writeln!(data, "Atoms # sphere\n");
    // Mass = d^2: density is set per type below (density/disc 4/pi).
    let ty = |d: f64| types.iter().position(|&t| t == d).unwrap() + 1;
    for i in 0..p.len() {
        let _ = writeln!(
            data,
            "{} {} {} 1 {} {} 0",
            i + 1,
            ty(p.d[i]),
            p.d[i],
            p.x[i],
            p.y[i]
        );
    }
    if let Some(c) = &sys.cruiser {
        let _ = writeln!(
            data,
            "{} {} {} 1 {} {} 0",
            p.len() + 1,
            nt,
            2.0 * c.radius,
            c.pos[0],
            c.pos[1]
        );
    }
    let _ = writeln!(data, "\nVelocities\n");
    for i in 0..p.len() {
        let _ = writeln!(data, "{} {} {} 0 0 0 0", i + 1, p.vx[i], p.vy[i]);
    }
    if let Some(c) = &sys.cruiser {
        let _ = writeln!(data, "{} {} {} 0 0 0 0", p.len() + 1, c.vel[0], c.vel[1]);
    }
    let mut diam: Vec<(f64, bool)> = types.iter().map(|&d| (d, false)).collect();
    if let Some(c) = &sys.cruiser {
        diam.push((2.0 * c.radius, true));
    }
    let mut inp = String::new();
    let _ = writeln!(
        inp,
        "units lj\ndimension 2\natom_style sphere\nboundary f f p\ncomm_modify vel yes"
    );
    let _ = writeln!(inp, "read_data bench.data");
    for (k, (d, cr)) in diam.iter().enumerate() {
        // Mass d^2 (the cruiser: (2R)^2 = m_C as in the state).
        let _ = writeln!(
            inp,
            "set type {} density/disc {}",
            k + 1,
            4.0 / std::f64::consts::PI
        );
        let _ = writeln!(inp, "group t{} type {}", k + 1, k + 1);
        if !cr {
            let kw = 4.0 * model.eps / (d * d) * model.eps_wall() / (2.0 * model.eps);
            let _ = writeln!(inp, "fix w{}x t{} wall/gran granular hooke {kw} 0.0 tangential linear_nohistory 0.0 0.0 damping velocity xplane {} {}", k + 1, k + 1, -h, h);
            let _ = writeln!(inp, "fix w{}y t{} wall/gran granular hooke {kw} 0.0 tangential linear_nohistory 0.0 0.0 damping velocity yplane {} {}", k + 1, k + 1, -h, h);
        }
    }
    let _ = writeln!(inp, "pair_style granular");
    for a in 0..diam.len() {
        for b in a..diam.len() {
            let dij = 0.5 * (diam[a].0 + diam[b].0);
            let kn = model.eps / (dij * dij);
            let damp = if diam[a].1 || diam[b].1 {
                0.0
            } else {
                model.damping
            };
            let _ = writeln!(inp, "pair_coeff {} {} hooke {kn} {damp} tangential linear_nohistory 0.0 0.0 damping velocity", a + 1, b + 1);
        }
    }
    let _ = writeln!(
        inp,
        "neighbor {} multi\nneigh_modify delay 0 every 1 check yes",
        VerletList::DEFAULT_SKIN
    );
    let _ = writeln!(inp, "fix g all gravity {} vector 0 -1 0", model.gravity);
    let _ = writeln!(inp, "fix nve all nve/sphere disc\nfix e2d all enforce2d");
    let _ = writeln!(inp, "timestep {}\nthermo {}", model.dt, steps.max(1));
    let _ = writeln!(inp, "run 50\nrun {steps}");
    (data, inp)
}

/// Run LAMMPS (`lmp`) on `sys` for `steps` steps; `Ok(None)` if `lmp` is not on
/// PATH. The timing is LAMMPS' own "Loop time" of the second run (wall) and its
/// reported CPU use.
pub fn run_lammps(
    sys: &System,
    model: &ModelParams,
    steps: u64,
) -> anyhow::Result<Option<BenchLine>> {
    let Some(lmp) = on_path("lmp") else {
        return Ok(None);
    };
    let dir = std::env::temp_dir().join(format!("cruiser-bench-lammps-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let (data, inp) = lammps_input(sys, model, steps);
    std::fs::write(dir.join("bench.data"), data)?;
    std::fs::write(dir.join("bench.in"), inp)?;
    let out = std::process::Command::new(lmp)
        .args(["-in", "bench.in", "-log", "none"])
        .env("OMP_NUM_THREADS", "1")
        .current_dir(&dir)
        .output()?;
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    if !out.status.success() {
        anyhow::bail!("lmp failed (input in {}):\n{}", dir.display(), text);
    }
    // The last "Loop time of T on 1 procs for S steps" and "C% CPU use".
    let loop_line = text
        .lines()
        .rfind(|l| l.starts_with("Loop time of"))
        .ok_or_else(|| anyhow::anyhow!("no Loop time in LAMMPS output"))?;
    let wall: f64 = loop_line
        .split_whitespace()
        .nth(3)
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| anyhow::anyhow!("cannot parse `{loop_line}`"))?;
    let cpu_pct: f64 = text
        .lines()
        .rfind(|l| l.contains("% CPU use"))
        .and_then(|l| l.split('%').next()?.trim().parse().ok())
        .unwrap_or(100.0);
    let _ = std::fs::remove_dir_all(&dir);
    let n = sys.particles.len();
    Ok(Some(BenchLine::new(
        "lammps",
        "granular-hooke",
        n,
        steps,
        Timing {
            wall,
            cpu: wall * cpu_pct / 100.0,
        },
    )))
}

/// Resident memory of this process in bytes (Linux `/proc/self/status`).
pub fn rss_bytes() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// One row of the scaling study.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalingRow {
    /// Particles.
    pub n: usize,
    /// Timed steps.
    pub steps: u64,
    /// CPU nanoseconds per particle-step, one thread.
    pub ns_per_particle_step: f64,
    /// Wall seconds, one thread.
    pub wall_1: f64,
    /// Wall seconds, two threads (pair loop split), if measured.
    pub wall_2: Option<f64>,
    /// Resident-memory growth per particle (bytes), one thread.
    pub bytes_per_particle: f64,
    /// Candidate pairs per particle.
    pub pairs_per_particle: f64,
    /// Full detections during the timed steps.
    pub detections: u64,
}

fn scaling_run(
    n: usize,
    threads: usize,
    model: &ModelParams,
) -> anyhow::Result<(Timing, u64, f64, f64, u64)> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    pool.install(|| {
        let rss0 = rss_bytes().unwrap_or(0.0);
        let sys = jittered_lattice(n, 1);
        let mut sim = Simulation::new(
            sys,
            model.clone(),
            Box::new(VerletList::new(VerletList::DEFAULT_SKIN)),
        );
        sim.sort_by_cell();
        sim.threads = if threads > 1 {
            StepThreads::Two
        } else {
            StepThreads::One
        };
        // The lattice's first steps are a (small) expansion: warm up past them.
        sim.run(5)?;
        let d0 = sim.detections();
        let steps = (4e7 / n as f64).clamp(20.0, 20_000.0) as u64;
        let (t, r) = timed(|| sim.run(steps));
        r?;
        let rss = rss_bytes().unwrap_or(0.0) - rss0;
        let ppp = sim.candidates().pairs.len() as f64 / n as f64;
        Ok((t, steps, rss / n as f64, ppp, sim.detections() - d0))
    })
}

/// The scaling study: N = 1e3, 1e4, ... up to `max` (see [`jittered_lattice`](crate::model::lattice::jittered_lattice)).
pub fn scaling(max: usize, model: &ModelParams) -> anyhow::Result<Vec<ScalingRow>> {
    let mut rows = Vec::new();
    let mut n = 1000;
    while n <= max {
        let (t, steps, bytes, ppp, det) = scaling_run(n, 1, model)?;
        let wall_2 = if n >= 10 * crate::engine::forces::PairTable::PARALLEL_MIN {
            Some(scaling_run(n, 2, model)?.0.wall)
        } else {
            None
        };
        rows.push(ScalingRow {
            n,
            steps,
            ns_per_particle_step: 1e9 * t.cpu / (n as f64 * steps as f64),
            wall_1: t.wall,
            wall_2,
            bytes_per_particle: bytes,
            pairs_per_particle: ppp,
            detections: det,
        });
        n *= 10;
    }
    Ok(rows)
}

/// A bench simulation of `sys` with `det`; `pair_skin`: the pair kernel's skin
/// (`None`: the detector's default); `budget`: keep the energy budget.
fn bench_simulation(
    sys: &System,
    model: &ModelParams,
    det: Box<dyn Detector>,
    pair_skin: Option<Option<f64>>,
    budget: bool,
) -> Simulation {
    let mut sim = Simulation::new(sys.clone(), model.clone(), det);
    if let Some(s) = pair_skin {
        sim.pair_skin = s;
    }
    if budget {
        sim.tally = Some(crate::engine::simulation::Tally::default());
    }
    sim
}

/// The `bench` command.
pub fn run(o: &BenchOptions) -> anyhow::Result<()> {
    let model = ModelParams::default();
    if let Some(s) = o.pair_skin {
        anyhow::ensure!(
            s.is_finite() && (0.0..=10.0).contains(&s),
            "--pair-skin {s}: allowed 0 <= pair_skin <= 10"
        );
    }
    // `--pair-skin 0`: every candidate pair.
    let pair_skin = o.pair_skin.map(|s| (s > 0.0).then_some(s));
    if o.scaling {
        let rows = scaling(o.scaling_max, &model)?;
        let base = rows
            .iter()
            .find(|r| r.n == 10_000)
            .map_or(rows[0].ns_per_particle_step, |r| r.ns_per_particle_step);
        for r in &rows {
            let speedup = r.wall_2.map(|w2| r.wall_1 / w2);
            if o.json {
                println!(
                    "{}",
                    serde_json::json!({
                        "backend": "native",
                        "detection": "verlet-sorted",
                        "particles": r.n,
                        "steps": r.steps,
                        "cpu_ns_per_particle_step": r.ns_per_particle_step,
                        "ratio_to_1e4": r.ns_per_particle_step / base,
                        "bytes_per_particle": r.bytes_per_particle,
                        "pairs_per_particle": r.pairs_per_particle,
                        "detections": r.detections,
                        "wall_1_thread": r.wall_1,
                        "wall_2_threads": r.wall_2,
                        "speedup_2_threads": speedup,
                    })
                );
            } else {
                println!(
                    "N = {:>8}  {:>6} steps  {:>6.1} cpu-ns/particle-step  x{:.2} of N=1e4  {:>6.0} B/particle  {:.2} pairs/particle  {} detections  2-thread speedup {}",
                    r.n,
                    r.steps,
                    r.ns_per_particle_step,
                    r.ns_per_particle_step / base,
                    r.bytes_per_particle,
                    r.pairs_per_particle,
                    r.detections,
                    speedup.map_or("-".into(), |s| format!("{s:.2}"))
                );
            }
        }
        return Ok(());
    }
    let sys = match o.particles {
        Some(n) => jittered_lattice(n, 1),
        None => bench_state(&o.state, Path::new("scenarios/upward.toml"))?,
    };
    if o.kernel_reps > 0 {
        let (fast, reference) = kernel_us(&sys, &model, o.kernel_reps);
        eprintln!(
            "bench: force pass on the fixed state: {fast:.1} us (fast kernel) vs {reference:.1} us (reference loop), ratio {:.2}",
            reference / fast
        );
    }
    if o.budget {
        eprintln!("bench: the energy budget is kept in every timed run");
    }
    let bo = BackendOptions {
        steps: o.steps,
        every_step_steps: o.every_step_steps,
        skin: o.skin,
        native_only: o.native_only,
        rounds: o.rounds,
        pair_skin,
        budget: o.budget,
    };
    // Three workloads: the relaxed packing (the long tail of every relaxation, few
    // rebuilds), the first steps after an ejection (delta = 0.5, the strongest
    // kick: fast particles, frequent rebuilds) and the settling under gravity of
    // the preparation (the whole packing falls and bounces).
    let mut workloads = vec![("relaxed", sys.clone(), 50)];
    if sys.cruiser.is_some() {
        let mut kicked = sys.clone();
        let ids = crate::protocol::ejection::shift_pocketed(&mut kicked, 0.5);
        eprintln!("bench: ejection workload: {} particles shifted", ids.len());
        workloads.push(("ejection", kicked, 0));
    }
    if o.particles.is_none() {
        let start = settling_state(&o.settling_state, Path::new("scenarios/upward.toml"))?;
        let mut sim = Simulation::new(
            start,
            model.clone(),
            Box::new(VerletList::new(VerletList::DEFAULT_SKIN)),
        );
        sim.run(SETTLING_WARMUP)?;
        eprintln!(
            "bench: settling workload: {SETTLING_WARMUP} steps of settling done ({} rebuilds)",
            sim.detections()
        );
        workloads.push(("settling", sim.sys, 0));
    }
    let mut all = Vec::new();
    for (name, s, warm) in &workloads {
        // Rapier's default skin where the protocol runs that workload: the
        // preparation's while settling, the relaxations' otherwise.
        let spec = crate::engine::detection::DetectionSpec::default();
        let rapier_skin = if *name == "settling" {
            spec.for_preparation(crate::engine::detection::Backend::Rapier)
                .skin
        } else {
            spec.skin
        }
        .unwrap_or(RapierDetector::TUNED_SKIN);
        let mut lines = run_backends(s, &model, &bo, *warm, rapier_skin)?;
        for l in &mut lines {
            l.workload = name.to_string();
        }
        let native = lines[0].cpu_particle_steps_per_s();
        for l in &lines {
            let mut extra = vec![("ratio_to_native", l.cpu_particle_steps_per_s() / native)];
            if let Some(r) = l.median_round_speedup(&lines[0]) {
                extra.push(("ratio_to_native_median_round", r));
            }
            // The kept pairs' gain, on the line that has them: against the same
            // backend on every candidate pair (`-all-pairs`), or the line itself
            // against its base (`-kept`).
            let all_pairs = format!("{}-all-pairs", l.detection);
            let base = l.detection.strip_suffix("-kept");
            let whole = lines.iter().find(|w| {
                w.backend == l.backend
                    && (w.detection == all_pairs || Some(w.detection.as_str()) == base)
            });
            if let Some(r) = whole.and_then(|w| l.median_round_speedup(w)) {
                extra.push(("speedup_kept_pairs_median_round", r));
            }
            print_line(l, o.json, &extra);
        }
        all.extend(lines);
        if o.lammps {
            match run_lammps(s, &model, o.steps)? {
                None => eprintln!("bench: lmp not found on PATH: LAMMPS skipped"),
                Some(mut l) => {
                    l.workload = name.to_string();
                    let lr = l.cpu_particle_steps_per_s();
                    print_line(&l, o.json, &[("ratio_to_native", lr / native)]);
                    for b in all.iter().filter(|b| b.workload == *name) {
                        let r = b.cpu_particle_steps_per_s() / lr;
                        if o.json {
                            println!(
                                "{}",
                                serde_json::json!({"workload": name, "backend": b.backend, "detection": b.detection, "ratio_to_lammps": r})
                            );
                        } else {
                            println!(
                                "{name:<8} {:<7} {:<13} ratio to LAMMPS {r:.3}",
                                b.backend, b.detection
                            );
                        }
                    }
                }
            }
        }
        if o.threads {
            for l in thread_lines(name, s, &model, &bo, *warm, rapier_skin)? {
                let speedup = l.wall_1 / l.wall_2;
                if o.json {
                    println!(
                        "{}",
                        serde_json::json!({
                            "workload": l.workload,
                            "backend": l.backend,
                            "particles": l.particles,
                            "steps": l.steps,
                            "wall_1_thread": l.wall_1,
                            "wall_2_threads": l.wall_2,
                            "speedup_2_threads": speedup,
                            "speedup_2_threads_median_round": l.median_speedup(),
                            "round_speedups_2_threads": l.round_speedups,
                            "wall_probe": l.wall_probe,
                            "speedup_probe": l.wall_1 / l.wall_probe,
                            "wall_two_copies_at_once": l.wall_pair,
                            "speedup_two_copies": 2.0 * l.wall_1 / l.wall_pair,
                            "bit_identical": l.identical,
                            "energy_budget": o.budget,
                        })
                    );
                } else {
                    println!(
                        "{:<8} {:<7} two threads     N = {:>7} {:>6} steps  wall {:>7.3} s on one, {:>7.3} s on two: speedup {speedup:.2} (median round {:.2} of {}); measured choice {:.2}; two copies at once {:.2} (bit-identical: {})",
                        l.workload, l.backend, l.particles, l.steps, l.wall_1, l.wall_2,
                        l.median_speedup(), l.round_speedups.len(),
                        l.wall_1 / l.wall_probe, 2.0 * l.wall_1 / l.wall_pair, l.identical
                    );
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_lines_time_every_choice_and_check_the_bits() {
        // Above `PairTable::PARALLEL_MIN`, so the two-thread path runs; moving
        // particles, so the runs re-detect. Timings are not asserted (a unit
        // test is no benchmark), only that each is a time and that every run
        // ended in the same bits.
        let mut sys = jittered_lattice(2500, 5);
        for (i, v) in sys.particles.vx.iter_mut().enumerate() {
            *v = if i % 3 == 0 { 1.5 } else { -0.5 };
        }
        let o = BackendOptions {
            steps: 40,
            every_step_steps: 0,
            skin: 0.3,
            native_only: false,
            rounds: 2,
            pair_skin: None,
            budget: true,
        };
        let lines = thread_lines(
            "test",
            &sys,
            &ModelParams::default(),
            &o,
            2,
            RapierDetector::TUNED_SKIN,
        )
        .unwrap();
        assert_eq!(lines.len(), 2);
        for l in &lines {
            assert!(l.identical, "{}: the runs differ", l.backend);
            for w in [l.wall_1, l.wall_2, l.wall_probe, l.wall_pair] {
                assert!(w.is_finite() && w > 0.0, "{l:?}");
            }
            // One paired ratio per round; the median of two is their mean.
            let r = &l.round_speedups;
            assert_eq!(r.len(), 2, "{l:?}");
            assert!(r.iter().all(|x| x.is_finite() && *x > 0.0));
            assert_eq!(l.median_speedup(), 0.5 * (r[0] + r[1]));
            assert_eq!((l.particles, l.steps), (sys.particles.len(), 40));
        }
    }

    #[test]
    fn fire_state_then_settling_is_prepare() {
        // The settling workload's start: `prepare`'s own steps 1-3, so settling
        // it as `prepare` does gives `prepare`'s packing, bit for bit.
        let mut sc = Scenario::load(Path::new("scenarios/small-horizontal.toml")).unwrap();
        sc.backend = Backend::Native;
        sc.protocol.settle_max_time = 200.0;
        let (want, _) = crate::protocol::prepare(&sc, 1, &mut |_, _, _| {}).unwrap();
        let start = fire_state(&sc, 1).unwrap();
        assert_eq!(start.time, 0.0);
        assert!(!start.cruiser.as_ref().unwrap().fixed);
        let mut sim = crate::protocol::simulation(&sc, start).unwrap();
        let rs = crate::protocol::settle_settings(&sc);
        crate::protocol::relax::relax(&mut sim, &rs, &mut |_, _| {}).unwrap();
        let (p, q) = (&sim.sys.particles, &want.particles);
        assert_eq!(p.len(), q.len());
        for i in 0..p.len() {
            assert_eq!(p.id[i], q.id[i]);
            for (a, b) in [(p.x[i], q.x[i]), (p.y[i], q.y[i]), (p.vx[i], q.vx[i])] {
                assert_eq!(a.to_bits(), b.to_bits(), "particle {i}");
            }
        }
        let (c, d) = (sim.sys.cruiser.unwrap(), want.cruiser.unwrap());
        assert_eq!(c.pos, d.pos);
    }

    #[test]
    fn median_round_speedup_pairs_the_rounds() {
        let line = |r: &[f64]| {
            let mut l = BenchLine::new("native", "verlet", 10, 1, Timing::default());
            l.round_cpu = r.to_vec();
            l
        };
        // Per round 2/1, 2/2, 9/3: the median 2, where the best rounds say 2/1.
        let (a, b) = (line(&[1.0, 2.0, 3.0]), line(&[2.0, 2.0, 9.0]));
        assert_eq!(a.median_round_speedup(&b), Some(2.0));
        assert_eq!(b.median_round_speedup(&a), Some(0.5));
        // An even count: the mean of the middle two (1/2 and 3/2).
        let (c, d) = (line(&[2.0, 1.0, 1.0, 1.0]), line(&[1.0, 1.5, 4.0, 5.0]));
        assert_eq!(c.median_round_speedup(&d), Some(0.5 * (1.5 + 4.0)));
        assert_eq!(line(&[]).median_round_speedup(&a), None);
    }

    #[test]
    fn thread_cpu_time_counts_this_thread_only() {
        let t0 = thread_cpu_seconds().unwrap();
        // Busy work: at least a few milliseconds of CPU.
        let mut x = 1.0f64;
        for k in 0..3_000_000u64 {
            x = (x * 1.000_000_1 + k as f64).sqrt();
        }
        std::hint::black_box(x);
        let busy = thread_cpu_seconds().unwrap() - t0;
        // Sleeping costs no CPU.
        let t1 = thread_cpu_seconds().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(30));
        let idle = thread_cpu_seconds().unwrap() - t1;
        assert!(busy > 1e-3, "busy {busy}");
        assert!(idle < 5e-3, "idle {idle}");
        // Nanosecond resolution, not the scheduler's tick: two readings in a row
        // differ by far less than a tick (4 ms).
        let (a, b) = (thread_cpu_seconds().unwrap(), thread_cpu_seconds().unwrap());
        assert!((0.0..1e-3).contains(&(b - a)), "{a} {b}");
    }
}
