//! How many threads one system's step may use ([`StepThreads`]).
//!
//! A step over enough particles ([`PairTable::PARALLEL_MIN`]) can run on two
//! threads of the rayon pool it runs in, bit-identical to one (the drift pass
//! element-wise, the pair loop split by owner, [`crate::engine::forces`]). That
//! pays only where a thread would otherwise idle: a campaign that runs several
//! systems at once keeps each on one thread, and gives the spare threads to a
//! lone one (the preparation of one configuration, the last run) through a
//! [`JobShare`].

use crate::engine::forces::PairTable;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// How many threads a [`Simulation`](crate::engine::simulation::Simulation)'s
/// step may use.
#[derive(Debug, Clone, Default)]
pub enum StepThreads {
    /// One.
    One,
    /// Two, whatever they cost (for measurements and tests).
    Two,
    /// Two when the rayon pool the step runs in has two or more threads and
    /// they pay (the default; see [`Simulation::run`](crate::engine::simulation::Simulation::run)).
    #[default]
    Pool,
    /// Two while the pool has an idle thread for it: every job of the share
    /// has started and fewer run than the pool has threads.
    Shared(Arc<JobShare>),
}

impl StepThreads {
    /// Whether a step over `n` particles may run on two threads now (asked at
    /// each block of [`Simulation::run`](crate::engine::simulation::Simulation::run)).
    pub fn two(&self, n: usize) -> bool {
        match self {
            StepThreads::One => false,
            StepThreads::Two => true,
            StepThreads::Pool => PairTable::parallel(n),
            StepThreads::Shared(s) => PairTable::parallel(n) && s.spare_thread(),
        }
    }

    /// Two threads whether they pay or not ([`StepThreads::Two`]).
    pub fn forced(&self) -> bool {
        matches!(self, StepThreads::Two)
    }
}

/// The jobs a campaign runs on one rayon pool: how many have not started and how
/// many run.
#[derive(Debug, Default)]
pub struct JobShare {
    waiting: AtomicUsize,
    running: AtomicUsize,
    /// Cores the jobs share (the pool may hold more threads than that).
    cores: usize,
}

impl JobShare {
    /// A share of `jobs` jobs, none started, on `cores` cores, whatever the
    /// pool's threads: a campaign starts the jobs of its last round together,
    /// more than it has cores ([`crate::protocol::campaign`]), and a job may
    /// take a second thread only while fewer than `cores` run.
    pub fn on_cores(jobs: usize, cores: usize) -> Arc<Self> {
        Arc::new(Self {
            waiting: AtomicUsize::new(jobs),
            running: AtomicUsize::new(0),
            cores,
        })
    }

    /// Mark one job running until the returned guard is dropped.
    pub fn start(self: &Arc<Self>) -> JobGuard {
        // Saturating: a job started beyond the count (a retry) just runs.
        let _ = self
            .waiting
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |w| w.checked_sub(1));
        self.running.fetch_add(1, Ordering::SeqCst);
        JobGuard(self.clone())
    }

    /// Whether the pool (the current one) has a thread no job uses, on a core
    /// no job uses: no job waits (a waiting job would take it, and a thread
    /// waiting in a step's fork must not start one) and fewer run than the
    /// pool's threads and the share's cores.
    pub fn spare_thread(&self) -> bool {
        self.waiting.load(Ordering::SeqCst) == 0
            && self.running.load(Ordering::SeqCst) < rayon::current_num_threads().min(self.cores)
    }
}

/// A running job of a [`JobShare`] (see [`JobShare::start`]).
#[derive(Debug)]
pub struct JobGuard(Arc<JobShare>);

impl Drop for JobGuard {
    fn drop(&mut self) {
        self.0.running.fetch_sub(1, Ordering::SeqCst);
    }
}

/// The measured choice between one thread and two for
/// [`Simulation::run`](crate::engine::simulation::Simulation::run)'s blocks: the
/// wall time per step of each, an average over the blocks timed so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Probe {
    one: Option<f64>,
    two: Option<f64>,
    blocks: u64,
    /// Blocks between two tries of the slower choice, doubled after each try
    /// that leaves the choice as it was.
    interval: u64,
    /// The block of the next try.
    next: u64,
    /// The faster choice at the last block (`true`: two threads).
    best: Option<bool>,
}

impl Probe {
    /// Blocks between two tries of the slower choice right after the faster
    /// one changed.
    pub const EXPLORE: u64 = 16;
    /// At most this many blocks between two tries: on a loaded machine two
    /// threads can take three times as long, so each try costs about two
    /// blocks and the tries together about 0.4 % (`cruiser bench --threads`).
    pub const MAX_EXPLORE: u64 = 512;
    /// Blocks shorter than this many steps are not timed (too noisy).
    pub const MIN_STEPS: u64 = 20;

    /// Whether the next block runs on two threads: two until timed, then one
    /// until timed, then the faster, the other tried again after
    /// [`Probe::EXPLORE`] blocks, then after twice as many while the choice
    /// stays, up to [`Probe::MAX_EXPLORE`].
    pub fn choose(&mut self) -> bool {
        self.blocks += 1;
        let (Some(a), Some(b)) = (self.one, self.two) else {
            return self.two.is_none();
        };
        let best = b < a;
        if self.best != Some(best) {
            self.best = Some(best);
            self.interval = Self::EXPLORE;
            self.next = self.blocks + self.interval;
        }
        if self.blocks < self.next {
            return best;
        }
        self.interval = (2 * self.interval).min(Self::MAX_EXPLORE);
        self.next = self.blocks + self.interval;
        !best
    }

    /// A block of `steps` steps on two threads (`two`) or one took `seconds`.
    pub fn record(&mut self, two: bool, seconds: f64, steps: u64) {
        if steps < Self::MIN_STEPS {
            return;
        }
        let x = seconds / steps as f64;
        // A try of the slower choice replaces its (old) figure; the chosen one
        // is averaged over its blocks.
        let tried = self.best.is_some_and(|b| b != two);
        let e = if two { &mut self.two } else { &mut self.one };
        *e = Some(match *e {
            Some(e) if !tried => 0.75 * e + 0.25 * x,
            _ => x,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// How many of `blocks` blocks a probe runs on two threads when a step
    /// costs `one` seconds on one thread and `two` on two.
    fn blocks_on_two(p: &mut Probe, blocks: u64, one: f64, two: f64) -> u64 {
        (0..blocks)
            .filter(|_| {
                let t = p.choose();
                p.record(t, 100.0 * if t { two } else { one }, 100);
                t
            })
            .count() as u64
    }

    #[test]
    fn the_probe_keeps_the_faster_choice_and_rarely_tries_the_other() {
        // Two threads three times slower (a loaded machine): after the first
        // block on each, two only for the tries, which back off to every
        // `MAX_EXPLORE` blocks.
        let mut p = Probe::default();
        let n = blocks_on_two(&mut p, 10_000, 1.0, 3.0);
        let tries = 10_000 / Probe::MAX_EXPLORE + 6;
        assert!(n >= 2 && n <= 1 + tries, "{n} blocks on two threads");
        // Conditions change (the machine is quiet now): two is chosen within
        // the current interval of tries, and then kept.
        let n = blocks_on_two(&mut p, 2 * Probe::MAX_EXPLORE, 1.0, 0.6);
        assert!(n >= Probe::MAX_EXPLORE, "{n}");
        let n = blocks_on_two(&mut p, 1000, 1.0, 0.6);
        assert!(n >= 1000 - 1000 / Probe::EXPLORE, "{n}");
        // Too short to time: a block of 5 steps changes nothing.
        let before = p.clone();
        p.record(true, 1e9, 5);
        assert_eq!(p.two, before.two);
    }

    #[test]
    fn a_lone_job_gets_the_spare_thread() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            let n = PairTable::PARALLEL_MIN;
            let share = JobShare::on_cores(3, 2);
            let t = StepThreads::Shared(share.clone());
            let a = share.start();
            let b = share.start();
            // Two running, one waiting.
            assert!(!t.two(n));
            drop(a);
            // One running but one waiting: the waiting job takes the thread.
            assert!(!t.two(n));
            let c = share.start();
            assert!(!t.two(n));
            drop(b);
            // Alone.
            assert!(t.two(n));
            assert!(!t.two(n - 1), "too small to pay");
            drop(c);
            assert!(StepThreads::Pool.two(n) && !StepThreads::One.two(n));
            assert!(StepThreads::Two.two(1) && StepThreads::Two.forced());
        });
        // More threads than cores (a campaign's last round): a second thread
        // only once fewer jobs run than there are cores.
        let three = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        three.install(|| {
            let n = PairTable::PARALLEL_MIN;
            let share = JobShare::on_cores(3, 2);
            let t = StepThreads::Shared(share.clone());
            let jobs: Vec<_> = (0..3).map(|_| share.start()).collect();
            assert!(!t.two(n));
            let mut jobs = jobs.into_iter();
            drop(jobs.next());
            assert!(
                !t.two(n),
                "two jobs on two cores: none spare, though a thread is"
            );
            drop(jobs.next());
            assert!(t.two(n), "alone on two cores");
        });
        // A one-thread pool never splits.
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        one.install(|| assert!(!StepThreads::Pool.two(PairTable::PARALLEL_MIN)));
    }
}
