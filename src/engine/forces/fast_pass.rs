//! The integrator's force pass without energies: gravity, the pair kernel (AVX2
//! where the CPU has it, else portable), then walls and cruiser through the law
//! loop's own code, bit-identical to [`accumulate`] with a `SumSink<false>`.

#[cfg(target_arch = "x86_64")]
use super::avx2;
use super::law_loop::{accumulate, walls_and_cruiser, ForceSink, LawContext};
use super::pair_table::{pair_forces, PairTable, F2};
use super::sinks::SumSink;
use crate::engine::candidates::Candidates;
use crate::engine::team::Team;
use crate::model::contact_laws::LawOut;
use crate::model::system::System;

/// The integrator's force pass without energies: the same terms, the same order and
/// bit-identical sums as [`accumulate`] with a `SumSink<false>`, written for speed
/// (gravity fused with the zeroing, a branch-free, chunked pair kernel on the
/// precomputed [`PairTable`], compiled for AVX2 when the CPU has it). Overwrites
/// `fx`, `fy` and returns the force on the cruiser.
///
/// Bit-identity: a pair that does not touch adds `+0.0`, which leaves every sum
/// unchanged (a force sum starting from `+0.0` is never `-0.0` in round-to-nearest).
pub fn forces_only(
    sys: &System,
    cand: &Candidates,
    table: &mut PairTable,
    ctx: &LawContext,
    fx: &mut [f64],
    fy: &mut [f64],
) -> [f64; 2] {
    forces_only_prepared(
        sys, cand, table, ctx, fx, fy, false, false, false, false, None,
    )
    .fc
}

/// The pair power of the split pass `table` left pending
/// ([`PairTable::late_tally`]), summed now (on this thread), if there is one.
pub(crate) fn flush_tally(table: &mut PairTable) -> Option<f64> {
    let (buf, index) = table.tally_pending.take()?;
    table.tally_deferred = false;
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: only the AVX2 kernel leaves a pass pending.
        Some(unsafe { avx2::lane_sums(&table.tally_power[buf], &index) })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (buf, index);
        unreachable!("only the AVX2 kernel leaves a pass pending")
    }
}

/// What the fast pass returns besides the particle forces.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FastOut {
    /// Total force on the cruiser.
    pub fc: [f64; 2],
    /// The particle forces were left in the kernel's accumulators (`fx`, `fy`
    /// untouched; only on the AVX2 path, when asked).
    pub in_acc: bool,
    /// Power dissipated by the pair dashpots (when the tally was asked for, else
    /// 0; also 0 after a two-thread pass, whose power comes one pass late:
    /// [`PairTable::late_tally`]).
    pub power_pair: f64,
    /// Power dissipated by the notch dashpots (always summed: few contacts).
    pub power_notch: f64,
    /// With the watch: the largest relative overlaps, the law loop's
    /// [`SumSink::max_overlap`] (pairs and walls) and
    /// [`SumSink::max_cruiser_overlap`], to the bit (else zeros).
    pub worst: [f64; 2],
}

/// [`forces_only`]; `rows_ready`: the kernel's rows and accumulators were filled
/// from the current state by [`kick_drift_pass`] (which said so). `keep_in_acc`:
/// leave the particle forces in the kernel's accumulators (`fx`, `fy` untouched),
/// for the next [`kick_drift_pass`] to read ([`FastOut::in_acc`] says whether that
/// happened: only on the AVX2 path). `tally`: also sum the power the pair dashpots
/// dissipate (the energy budget; a separate kernel instantiation, so without it
/// the pass computes nothing extra). With a `team` the pair loop and the
/// unpacking run on two threads (AVX2 path; [`PairTable::split_for_two`],
/// bit-identical to one thread, the tally too). `watch` (a minimiser's pass,
/// without `tally` and the kept pairs: the whole list): also the largest
/// relative overlaps ([`FastOut::worst`]), which a minimiser stops on.
#[allow(clippy::too_many_arguments)]
pub(crate) fn forces_only_prepared(
    sys: &System,
    cand: &Candidates,
    table: &mut PairTable,
    ctx: &LawContext,
    fx: &mut [f64],
    fy: &mut [f64],
    rows_ready: bool,
    keep_in_acc: bool,
    tally: bool,
    watch: bool,
    team: Option<&Team>,
) -> FastOut {
    let p = &sys.particles;
    let n = p.len();
    assert!(table.fits(cand, n, ctx.eps), "pair table out of date");
    assert!(fx.len() == n && fy.len() == n);
    assert!(p.vx.len() == n && p.vy.len() == n && p.y.len() == n && p.m.len() == n);
    let g = ctx.g;
    let mut fc = [0.0; 2];
    if g != 0.0 {
        if let Some(c) = &sys.cruiser {
            match ctx.tilt {
                None => fc[1] += -c.mass * g,
                Some([sn, cs]) => {
                    let mg = c.mass * g;
                    fc[0] += mg * sn;
                    fc[1] += -(mg * cs);
                }
            }
        }
    }
    #[cfg(target_arch = "x86_64")]
    {
        // The AVX2 kernel knows gravity along -y only; a tilted gravity (an
        // option for tests and inclines) takes the portable path.
        if ctx.tilt.is_none() && std::arch::is_x86_feature_detected!("avx2") {
            if team.is_some() && table.two.is_none() {
                table.split_for_two(cand, &p.x, &p.y, team);
            }
            // The walls and the cruiser into the accumulators, after the pairs:
            // each component sees the operations of `SumSink`, in the same
            // order. On two threads each thread adds its own particles' terms
            // (a line written by the other core costs more than the laws), and
            // thread 0 also sums the cruiser's force over the whole list, in
            // its order.
            let tail = |mine: Option<(i64, &[i64])>, acc: &mut [F2]| {
                let cruiser = !matches!(mine, Some((me, _)) if me != 0);
                if watch {
                    AccSink::<true>::new(acc, mine, cruiser, fc).tail(sys, cand, ctx)
                } else {
                    AccSink::<false>::new(acc, mine, cruiser, fc).tail(sys, cand, ctx)
                }
            };
            let (power_pair, out) =
                avx2::pair_forces(cand, table, p, ctx, rows_ready, tally, watch, team, &tail);
            if !keep_in_acc {
                avx2::unpack_all(table, fx, fy, team);
            }
            return FastOut {
                fc: out.fc,
                in_acc: keep_in_acc,
                power_pair,
                power_notch: out.power_notch,
                worst: out.worst,
            };
        }
    }
    if watch {
        // The portable kernel has no watch: the law loop, whose sink measures
        // the overlaps (the same forces, bit for bit).
        fx.fill(0.0);
        fy.fill(0.0);
        let mut sink = SumSink::<true>::new(fx, fy);
        accumulate(sys, cand, ctx, &mut sink);
        return FastOut {
            fc: sink.fc,
            in_acc: false,
            power_pair: if tally { sink.power_pair } else { 0.0 },
            power_notch: sink.power_notch,
            worst: [sink.max_overlap, sink.max_cruiser_overlap],
        };
    }
    fx.fill(0.0);
    if let (true, Some([s, c])) = (g != 0.0, ctx.tilt) {
        // Tilted gravity: the terms of `contact_laws::gravity_tilted`.
        for i in 0..n {
            let mg = p.m[i] * g;
            fx[i] = 0.0 + mg * s;
            fy[i] = 0.0 + -(mg * c);
        }
    } else if g != 0.0 {
        // `0.0 + (-m g)`: exactly the zeroed array plus the gravity term.
        for (f, &m) in fy.iter_mut().zip(&p.m) {
            *f = 0.0 + -m * g;
        }
    } else {
        fy.fill(0.0);
    }
    // The portable kernel runs the whole list.
    table.kept_armed = false;
    table.kept_filter = None;
    let power_pair = pair_forces(cand, table, p, ctx.b, fx, fy, tally);
    let mut sink = SumSink::<false>::new(fx, fy);
    sink.fc = fc;
    walls_and_cruiser(sys, cand, ctx, &mut sink);
    FastOut {
        fc: sink.fc,
        in_acc: false,
        power_pair,
        power_notch: sink.power_notch,
        worst: [0.0; 2],
    }
}

/// [`SumSink<false>`] on the AVX2 kernel's `[fx, fy]` accumulators, for the
/// walls and the cruiser. With `mine = (me, owner)` (a thread of a split pass)
/// only the particles with `owner[i] == me`; `cruiser`: also sum the cruiser's
/// force and the notch's power over every cruiser candidate. With `W` (the
/// watch) also the largest relative overlaps, as [`SumSink`] takes them.
struct AccSink<'a, const W: bool> {
    acc: &'a mut [F2],
    mine: Option<(i64, &'a [i64])>,
    cruiser: bool,
    fc: [f64; 2],
    power_notch: f64,
    worst: [f64; 2],
}

impl<'a, const W: bool> AccSink<'a, W> {
    fn new(acc: &'a mut [F2], mine: Option<(i64, &'a [i64])>, cruiser: bool, fc: [f64; 2]) -> Self {
        Self {
            acc,
            mine,
            cruiser,
            fc,
            power_notch: 0.0,
            worst: [0.0; 2],
        }
    }

    /// The walls and the cruiser into the accumulators.
    fn tail(mut self, sys: &System, cand: &Candidates, ctx: &LawContext) -> avx2::TailOut {
        walls_and_cruiser(sys, cand, ctx, &mut self);
        avx2::TailOut {
            fc: self.fc,
            power_notch: self.power_notch,
            worst: self.worst,
        }
    }
}

impl<const W: bool> AccSink<'_, W> {
    /// Whether particle `i`'s terms go into these accumulators.
    #[inline(always)]
    fn owns(&self, i: usize) -> bool {
        match self.mine {
            None => true,
            Some((me, owner)) => owner[i] == me,
        }
    }

    #[inline(always)]
    fn add(&mut self, i: usize, o: &LawOut) {
        if self.owns(i) {
            let a = &mut self.acc[i];
            a.0[0] += o.f[0];
            a.0[1] += o.f[1];
        }
    }
}

impl<const W: bool> ForceSink for AccSink<'_, W> {
    const ENERGY: bool = false;
    #[inline(always)]
    fn pair(&mut self, i: usize, j: usize, o: &LawOut) {
        if self.owns(i) {
            let a = &mut self.acc[i];
            a.0[0] += o.f[0];
            a.0[1] += o.f[1];
        }
        if self.owns(j) {
            let b = &mut self.acc[j];
            b.0[0] -= o.f[0];
            b.0[1] -= o.f[1];
        }
    }
    #[inline(always)]
    fn wall(&mut self, i: usize, o: &LawOut) {
        self.add(i, o);
        if W {
            self.worst[0] = self.worst[0].max(o.overlap / o.scale);
        }
    }
    #[inline(always)]
    fn body(&mut self, i: usize, o: &LawOut) {
        self.add(i, o);
        if W {
            self.worst[1] = self.worst[1].max(o.overlap / o.scale);
        }
        if self.cruiser {
            self.fc[0] -= o.f[0];
            self.fc[1] -= o.f[1];
        }
    }
    #[inline(always)]
    fn notch(&mut self, i: usize, o: &LawOut) {
        self.body(i, o);
        if self.cruiser {
            self.power_notch += o.power;
        }
    }
    #[inline(always)]
    fn gravity(&mut self, i: usize, o: &LawOut) {
        if self.owns(i) {
            self.acc[i].0[1] += o.f[1];
        }
    }
    #[inline(always)]
    fn cruiser_gravity(&mut self, o: &LawOut) {
        if self.cruiser {
            self.fc[1] += o.f[1];
        }
    }
    #[inline(always)]
    fn wants_wall(&self, i: usize) -> bool {
        self.owns(i)
    }
    #[inline(always)]
    fn wants_cruiser(&self, i: usize) -> bool {
        self.cruiser || self.owns(i)
    }
}
