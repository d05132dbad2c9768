//! Two threads in step for the forks of one [`Simulation::run`](crate::engine::simulation::Simulation::run)
//! block ([`Team`]): a fork costs about a microsecond on two free cores, where a
//! rayon join wakes a sleeping worker (10-60 us measured on this 2-core VM, 3
//! forks a step of 40 us).

use std::any::Any;
use std::cell::UnsafeCell;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

const POSTED: u64 = 1;
const TAKEN: u64 = 2;
const DONE: u64 = 3;
const EXIT: u64 = u64::MAX;

/// A posted closure, type-erased: its data and the function that runs it.
type Erased = (*const (), unsafe fn(*const ()));

/// A calling thread and one helper spinning for its forks. [`Team::join`] runs
/// one closure here and posts the other; the helper takes it if it is there to
/// take it first, else the calling thread runs it too, so a helper that never
/// comes (no idle thread) or comes late costs nothing but the post. Whoever
/// runs a closure, both have finished when `join` returns, as with
/// `rayon::join`: the results do not depend on who ran what.
pub struct Team {
    /// `generation << 2 | state` of the posted closure, or `EXIT`.
    ticket: AtomicU64,
    /// The posted closure (type-erased) and its runner; written by the calling
    /// thread before it posts, read by the helper only after taking the ticket.
    job: UnsafeCell<Erased>,
    /// A panic of a closure the helper ran, for the calling thread to resume.
    panic: Mutex<Option<Box<dyn Any + Send>>>,
    /// The calling thread's generation counter.
    generation: AtomicU64,
}

// SAFETY: `job` is written only by the calling thread while no closure is posted
// and read by the helper only after it took the posted ticket (acquire), before
// it marks the closure done (release); the calling thread waits for that.
unsafe impl Sync for Team {}

impl Default for Team {
    fn default() -> Self {
        Self::new()
    }
}

/// A posted closure and its result, on the calling thread's stack.
struct StackJob<B, R> {
    f: UnsafeCell<Option<B>>,
    r: UnsafeCell<Option<R>>,
}

/// Run the [`StackJob`] at `p`.
///
/// # Safety
/// `p` points to a live `StackJob<B, R>` whose closure has not been taken.
unsafe fn run_job<B: FnOnce() -> R, R>(p: *const ()) {
    // SAFETY: the caller's contract.
    let job = unsafe { &*(p as *const StackJob<B, R>) };
    let f = unsafe { (*job.f.get()).take() }.expect("a posted closure runs once");
    let r = f();
    unsafe { *job.r.get() = Some(r) };
}

impl Team {
    /// A team with nothing posted.
    pub fn new() -> Self {
        Self {
            ticket: AtomicU64::new(0),
            job: UnsafeCell::new((std::ptr::null(), run_job::<fn(), ()>)),
            panic: Mutex::new(None),
            generation: AtomicU64::new(0),
        }
    }

    /// The helper's side: take and run posted closures until [`Team::finish`].
    /// Spins between forks (yielding now and then, for a loaded machine).
    pub fn help(&self) {
        let mut spins = 0u32;
        loop {
            let t = self.ticket.load(Ordering::Acquire);
            if t == EXIT {
                return;
            }
            if t & 3 == POSTED
                && self
                    .ticket
                    .compare_exchange(t, t - POSTED + TAKEN, Ordering::AcqRel, Ordering::Acquire)
                    .is_ok()
            {
                // SAFETY: taking the ticket makes the job ours (see `Sync`).
                let (p, run) = unsafe { *self.job.get() };
                if let Err(e) = catch_unwind(AssertUnwindSafe(|| unsafe { run(p) })) {
                    *self.panic.lock().unwrap_or_else(|e| e.into_inner()) = Some(e);
                }
                self.ticket.store(t - POSTED + DONE, Ordering::Release);
                spins = 0;
                continue;
            }
            spins += 1;
            if spins.is_multiple_of(4096) {
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
        }
    }

    /// End the helper's loop (the calling thread, after its last fork).
    pub fn finish(&self) {
        self.ticket.store(EXIT, Ordering::Release);
    }

    /// Run `f`, which forks through the team it is given, with a helper from the
    /// rayon pool (if one is idle to take it); the helper's loop ends when `f`
    /// returns or panics (else `rayon::join` would wait for it forever).
    pub fn with_helper<R: Send>(f: impl FnOnce(&Team) -> R + Send) -> R {
        /// Ends the helper's loop when dropped, on a panic too.
        struct End<'a>(&'a Team);
        impl Drop for End<'_> {
            fn drop(&mut self) {
                self.0.finish();
            }
        }
        let team = Team::new();
        let (r, ()) = rayon::join(
            || {
                let _end = End(&team);
                f(&team)
            },
            || team.help(),
        );
        r
    }

    /// `a` and `b`: on the two threads of `team` if there is one, else one
    /// after the other on this thread.
    pub fn both<A: FnOnce(), B: FnOnce() + Send>(team: Option<&Team>, a: A, b: B) {
        match team {
            Some(team) => {
                team.join(a, b);
            }
            None => {
                a();
                b();
            }
        }
    }

    /// Run `a` on this thread and `b` on the helper if it takes it first, else
    /// here after `a`; both have finished on return. Only the thread that calls
    /// [`Team::finish`] may call it.
    pub fn join<A, B, RA, RB>(&self, a: A, b: B) -> (RA, RB)
    where
        A: FnOnce() -> RA,
        B: FnOnce() -> RB + Send,
        RB: Send,
    {
        let job = StackJob {
            f: UnsafeCell::new(Some(b)),
            r: UnsafeCell::new(None),
        };
        let g = self.generation.fetch_add(1, Ordering::Relaxed) + 1;
        let posted = g << 2 | POSTED;
        // SAFETY: nothing is posted (the previous fork finished), so the helper
        // does not read `job`.
        unsafe {
            *self.job.get() = (
                &job as *const StackJob<B, RB> as *const (),
                run_job::<B, RB>,
            )
        };
        self.ticket.store(posted, Ordering::Release);
        let ra = catch_unwind(AssertUnwindSafe(a));
        let done = g << 2 | DONE;
        if self
            .ticket
            .compare_exchange(posted, done, Ordering::AcqRel, Ordering::Acquire)
            .is_ok()
        {
            // Not taken: run it here.
            // SAFETY: the job is live and untaken.
            unsafe { run_job::<B, RB>(&job as *const StackJob<B, RB> as *const ()) };
        } else {
            while self.ticket.load(Ordering::Acquire) != done {
                std::hint::spin_loop();
            }
            if let Some(e) = self.panic.lock().unwrap_or_else(|e| e.into_inner()).take() {
                resume_unwind(e);
            }
        }
        let ra = ra.unwrap_or_else(|e| resume_unwind(e));
        (ra, job.r.into_inner().expect("the posted closure ran"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_halves_run_with_or_without_a_helper() {
        // No helper: the calling thread runs everything.
        let t = Team::new();
        let mut v = vec![0u64; 8];
        for k in 0..100u64 {
            let (a, b) = v.split_at_mut(4);
            let (x, y) = t.join(
                || a.iter_mut().for_each(|e| *e += k),
                || {
                    b.iter_mut().for_each(|e| *e += 2 * k);
                    k
                },
            );
            assert_eq!((x, y), ((), k));
        }
        t.finish();
        assert_eq!(v, [4950, 4950, 4950, 4950, 9900, 9900, 9900, 9900]);
        // A helper thread: the same results.
        let t = Team::new();
        let mut v = vec![0u64; 8];
        std::thread::scope(|s| {
            s.spawn(|| t.help());
            for k in 0..10_000u64 {
                let (a, b) = v.split_at_mut(4);
                t.join(
                    || a.iter_mut().for_each(|e| *e += k),
                    || b.iter_mut().for_each(|e| *e += 2 * k),
                );
            }
            t.finish();
        });
        let s: u64 = (0..10_000u64).sum();
        assert_eq!(v, [s, s, s, s, 2 * s, 2 * s, 2 * s, 2 * s]);
    }

    #[test]
    fn a_panic_outside_a_fork_ends_the_helper() {
        // On a two-thread pool the helper is taken by the idle worker and spins;
        // a panic of the calling side must still end it (no hang) and propagate.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let r = pool.install(|| {
            catch_unwind(AssertUnwindSafe(|| {
                Team::with_helper(|t| {
                    let (a, b) = t.join(|| 1, || 2);
                    assert_eq!(a + b, 3);
                    std::thread::sleep(std::time::Duration::from_millis(5));
                    panic!("between forks");
                })
            }))
        });
        assert!(r.is_err());
        // And a normal run returns its value.
        let v = pool.install(|| Team::with_helper(|t| t.join(|| 20, || 22)));
        assert_eq!(v, (20, 22));
    }

    #[test]
    fn a_panic_of_the_helper_reaches_the_caller() {
        let t = Team::new();
        let r = std::thread::scope(|s| {
            s.spawn(|| t.help());
            // Give the helper the chance to take it (either way it must panic here).
            let r = catch_unwind(AssertUnwindSafe(|| {
                t.join(
                    || std::thread::sleep(std::time::Duration::from_millis(5)),
                    || panic!("half b"),
                )
            }));
            t.finish();
            r
        });
        assert!(r.is_err());
    }
}
