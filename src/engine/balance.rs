//! How a two-thread step cuts its work between the threads ([`Balance`]): each
//! thread's busy time in a fork-join, and the cut that evens them out.
//!
//! Any cut gives the same bits (the pair loop is split by owner, the
//! per-particle passes element-wise: [`crate::engine::split_order`]), so the
//! cut decides only the wall time. A fixed cut suits neither the work nor the
//! machine: thread 0 also sums the cruiser's contacts and the pass before's
//! tally, and on a shared host one core can run half as fast as the other for
//! seconds (thread 1's part of the pair loop took 39 us against thread 0's 28,
//! at the same cut, in one such minute: issue 17). So each fork-join times its
//! two halves, and the cut moves to where the last joins' busy times would
//! have been equal.

/// The busy times of a fork-join's two threads since the cut last moved, and
/// thread 0's share of the items (particles) that the cut gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Balance {
    /// Thread 0's fraction of the items.
    share: f64,
    /// Each thread's busy time over `joins` fork-joins ([`now`]'s units).
    busy: [u64; 2],
    joins: u64,
}

impl Default for Balance {
    fn default() -> Self {
        Self::new(0.5)
    }
}

impl Balance {
    /// Fork-joins timed before the cut may move (about 2-10 ms of steps at
    /// N = 4000: longer than a scheduler's tick, shorter than a busy spell).
    pub const MIN_JOINS: u64 = 64;
    /// Relative difference of the busy times, `|b0 - b1| / (b0 + b1)`, below
    /// which the cut stays (moving it costs a new split of the pair list).
    pub const TOLERANCE: f64 = 0.02;
    /// Thread 0's share stays within this range (past it one thread would do
    /// most of the work, and one thread does that better).
    pub const RANGE: [f64; 2] = [0.3, 0.7];

    /// A balance that gives thread 0 `share` of the items (clamped to
    /// [`Balance::RANGE`]).
    pub fn new(share: f64) -> Self {
        Self {
            share: share.clamp(Self::RANGE[0], Self::RANGE[1]),
            busy: [0, 0],
            joins: 0,
        }
    }

    /// Thread 0's share of the items.
    pub fn share(&self) -> f64 {
        self.share
    }

    /// Thread 0's items of `n`: the first `cut(n)`, a multiple of four (the
    /// per-particle passes run four lanes).
    pub fn cut(&self, n: usize) -> usize {
        ((self.share * n as f64) as usize).min(n) / 4 * 4
    }

    /// One fork-join's busy times, `[thread 0, thread 1]`.
    pub fn record(&mut self, busy: [u64; 2]) {
        self.busy[0] += busy[0];
        self.busy[1] += busy[1];
        self.joins += 1;
    }

    /// After [`Balance::MIN_JOINS`] fork-joins: move the share halfway to the
    /// one that would have made their busy times equal, if they differ by more
    /// than [`Balance::TOLERANCE`], and start timing afresh. Each thread's
    /// busy time is taken as its share over its speed (the work it does beyond
    /// its share, such as thread 0's cruiser contacts, is then met by the
    /// following moves; halfway, so that a noisy figure moves it less).
    /// Returns whether the share moved.
    pub fn rebalance(&mut self) -> bool {
        if self.joins < Self::MIN_JOINS {
            return false;
        }
        let [b0, b1] = [self.busy[0] as f64, self.busy[1] as f64];
        self.busy = [0, 0];
        self.joins = 0;
        if !(b0 > 0.0 && b1 > 0.0) || (b0 - b1).abs() <= Self::TOLERANCE * (b0 + b1) {
            return false;
        }
        let x = self.share;
        // Speeds `x / b0` and `(1 - x) / b1`: equal times at `s0 / (s0 + s1)`.
        let (s0, s1) = (x / b0, (1.0 - x) / b1);
        let even = s0 / (s0 + s1);
        let next = (x + 0.5 * (even - x)).clamp(Self::RANGE[0], Self::RANGE[1]);
        let moved = next != x;
        self.share = next;
        moved
    }
}

/// A timestamp for busy times: the time-stamp counter on x86-64 (a few
/// nanoseconds a read, and only differences on one thread are used), else
/// nanoseconds of a monotonic clock.
#[inline]
pub fn now() -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: `rdtsc` has no preconditions on x86-64.
        unsafe { std::arch::x86_64::_rdtsc() }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        use std::sync::OnceLock;
        use std::time::Instant;
        static START: OnceLock<Instant> = OnceLock::new();
        START.get_or_init(Instant::now).elapsed().as_nanos() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Busy times of a join where thread 0 runs `share` of the items at speed
    /// `s0` plus a fixed `extra`, thread 1 the rest at speed `s1`.
    fn join(share: f64, s0: f64, s1: f64, extra: f64) -> [u64; 2] {
        [
            (1e6 * (share / s0 + extra)) as u64,
            (1e6 * ((1.0 - share) / s1)) as u64,
        ]
    }

    fn imbalance(b: [u64; 2]) -> f64 {
        let (b0, b1) = (b[0] as f64, b[1] as f64);
        (b0 - b1).abs() / (b0 + b1)
    }

    #[test]
    fn the_cut_moves_to_even_busy_times_and_then_stays() {
        // Thread 1 at 60 % of thread 0's speed, thread 0 with a fixed extra
        // (the cruiser, the tally): from an even cut to within the tolerance.
        for (s1, extra) in [(0.6, 0.0), (0.6, 0.1), (1.0, 0.05), (1.3, 0.2)] {
            let mut b = Balance::default();
            let mut rounds = 0;
            loop {
                let busy = join(b.share(), 1.0, s1, extra);
                for _ in 0..Balance::MIN_JOINS {
                    b.record(busy);
                }
                if !b.rebalance() {
                    assert!(
                        imbalance(busy) <= Balance::TOLERANCE,
                        "stayed at {} with {:?} (s1 {s1}, extra {extra})",
                        b.share(),
                        busy
                    );
                    break;
                }
                rounds += 1;
                assert!(rounds < 20, "no convergence: {} (s1 {s1})", b.share());
            }
            // Once even, further joins at the same speeds leave it.
            let share = b.share();
            for _ in 0..Balance::MIN_JOINS {
                b.record(join(share, 1.0, s1, extra));
            }
            assert!(!b.rebalance());
            assert_eq!(b.share(), share);
        }
    }

    #[test]
    fn too_few_joins_or_even_times_leave_the_cut() {
        let mut b = Balance::new(0.45);
        for _ in 0..Balance::MIN_JOINS - 1 {
            b.record([300, 100]);
        }
        assert!(!b.rebalance(), "too few joins to move");
        b.record([300, 100]);
        assert!(b.rebalance());
        assert!(b.share() < 0.45, "thread 0 slower: it gets less");
        // Within the tolerance: no move, and the counts restart.
        let mut b = Balance::new(0.5);
        for _ in 0..Balance::MIN_JOINS {
            b.record([1010, 1000]);
        }
        assert!(!b.rebalance());
        assert_eq!((b.share(), b.joins, b.busy), (0.5, 0, [0, 0]));
        // A thread that took no time (nothing timed) moves nothing.
        for _ in 0..Balance::MIN_JOINS {
            b.record([1000, 0]);
        }
        assert!(!b.rebalance());
    }

    #[test]
    fn the_share_stays_in_range_and_the_cut_is_a_multiple_of_four() {
        let mut b = Balance::new(0.5);
        for _ in 0..10 {
            for _ in 0..Balance::MIN_JOINS {
                b.record([1, 1000]);
            }
            b.rebalance();
        }
        assert_eq!(b.share(), Balance::RANGE[1]);
        assert_eq!(Balance::new(0.0).share(), Balance::RANGE[0]);
        for n in [0, 1, 5, 4001, 4000] {
            let c = b.cut(n);
            assert!(c <= n && c.is_multiple_of(4), "cut {c} of {n}");
        }
        assert_eq!(Balance::new(0.5).cut(4000), 2000);
        assert_eq!(Balance::new(0.45).cut(4001), 1800);
        // The clock moves forward.
        let t = now();
        assert!(now() >= t);
    }
}
