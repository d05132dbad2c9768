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
}

impl JobShare {
    /// A share of `jobs` jobs, none started.
    pub fn new(jobs: usize) -> Arc<Self> {
        Arc::new(Self {
            waiting: AtomicUsize::new(jobs),
            running: AtomicUsize::new(0),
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

    /// Whether the pool (the current one) has a thread no job uses: no job
    /// waits (a waiting job would take it, and a thread waiting in a step's
    /// fork must not start one) and fewer run than the pool's threads.
    pub fn spare_thread(&self) -> bool {
        self.waiting.load(Ordering::SeqCst) == 0
            && self.running.load(Ordering::SeqCst) < rayon::current_num_threads()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lone_job_gets_the_spare_thread() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            let n = PairTable::PARALLEL_MIN;
            let share = JobShare::new(3);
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
        // A one-thread pool never splits.
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        one.install(|| assert!(!StepThreads::Pool.two(PairTable::PARALLEL_MIN)));
    }
}
