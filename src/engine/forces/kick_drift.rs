//! The fused half kick + drift pass of the optimised step
//! ([`crate::engine::fused_step`]): `v += (h / m) F`, `x += dt v`, fused with the
//! detector's displacement summary and (on AVX2 CPUs) the pair kernel's rows.

#[cfg(target_arch = "x86_64")]
use super::avx2;
use super::pair_table::PairTable;
#[cfg(target_arch = "x86_64")]
use super::pair_table::{Row, F2};
use crate::engine::detection::detector::Moved;
use crate::engine::team::Team;
use crate::model::particles::Particles;

/// The integrator's half kick and drift, `v += (h / m) F` then `x += dt v`,
/// particle by particle with the arithmetic of `Simulation::kick_drift`, fused
/// with what the step needs next from the particles:
/// - with `refs` (a detector's [`Detector::reference`](crate::engine::detection::detector::Detector::reference)),
///   the [`Moved`] summary of the new positions, for
///   [`Detector::update_moved_on`](crate::engine::detection::detector::Detector::update_moved_on);
/// - on AVX2 CPUs, the pair kernel's rows and gravity-initialised accumulators in
///   `table`: the returned flag says they are ready for
///   [`forces_only_prepared`] (as long as the particles are not touched again);
///   and the [`Moved`] summary against the table's kept pairs' reference, if it
///   has one ([`PairTable::kept_reference`], for [`PairTable::arm_kept`]).
///
/// `pending`: first the previous step's closing half kick `v += (h / m) F` (the
/// forces have not changed since), i.e. `v = (v + s F) + s F`. `forces_in_acc`:
/// the forces are in the kernel's accumulators (see [`forces_only_prepared`]),
/// not in `p.fx`, `p.fy` (after a two-thread pass, in the accumulators of each
/// particle's owner). With a `team` the pass runs on two threads (element-wise,
/// so the same bits).
#[allow(clippy::too_many_arguments)]
pub(crate) fn kick_drift_pass(
    p: &mut Particles,
    h: f64,
    dt: f64,
    g: f64,
    pending: bool,
    forces_in_acc: bool,
    table: &mut PairTable,
    refs: Option<(&[f64], &[f64])>,
    team: Option<&Team>,
) -> (bool, Option<Moved>, Option<Moved>) {
    let n = p.len();
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            table.rows.resize(n, Row::default());
            table.acc.resize(n, F2::default());
            // The kept pairs' reference too, if the kernel keeps some.
            let kept_ref = table
                .kept_reference()
                .is_some()
                .then(|| (&table.kept.ref_x[..], &table.kept.ref_y[..]));
            let split = match (forces_in_acc && table.split_forces, &table.two) {
                (true, Some(s)) => Some((&table.acc1[..n], &s.owner[..n])),
                _ => None,
            };
            // Where the pair loop's owners split the storage, if they do (each
            // thread then writes the rows it reads next).
            let cut = table.first1().unwrap_or(n / 8 * 4);
            let n_ = n;
            let d = avx2::Drift {
                x: &mut p.x[..n_],
                y: &mut p.y[..n_],
                vx: &mut p.vx[..n_],
                vy: &mut p.vy[..n_],
                fx: &p.fx[..n_],
                fy: &p.fy[..n_],
                inv_m: &p.inv_m[..n_],
                m: &p.m[..n_],
                rows: &mut table.rows[..],
                acc: &mut table.acc[..],
                split,
                refs: [
                    refs.map(|(rx, ry)| (&rx[..n_], &ry[..n_])),
                    kept_ref.map(|(rx, ry)| (&rx[..n_], &ry[..n_])),
                ],
            };
            // SAFETY (both calls): the CPU supports AVX2 (checked just above).
            let run = |d: avx2::Drift| unsafe {
                match (pending, forces_in_acc) {
                    (true, true) => avx2::kick_drift::<true, true>(d, h, dt, g),
                    (true, false) => avx2::kick_drift::<true, false>(d, h, dt, g),
                    (false, true) => avx2::kick_drift::<false, true>(d, h, dt, g),
                    (false, false) => avx2::kick_drift::<false, false>(d, h, dt, g),
                }
            };
            let moved = if let Some(team) = team {
                // Element-wise, and the two largest displacements of the whole are
                // the two largest of the two halves': the same bits as one thread.
                let (d0, d1) = d.split_at(cut);
                let (a, b) = team.join(|| run(d0), || run(d1));
                let both = |a: Option<Moved>, b: Option<Moved>| {
                    a.zip(b).map(|(mut a, b)| {
                        a.insert(b.m1);
                        a.insert(b.m2);
                        a
                    })
                };
                [both(a[0], b[0]), both(a[1], b[1])]
            } else {
                run(d)
            };
            // The accumulators now hold gravity only: no forces of a split pass.
            table.split_forces = false;
            return (true, moved[0], moved[1]);
        }
    }
    assert!(
        !forces_in_acc,
        "forces kept in the accumulators without AVX2"
    );
    (false, kick_drift_scalar(p, h, dt, pending, refs), None)
}

/// The portable [`kick_drift_pass`] (no rows): the reference arithmetic.
pub(super) fn kick_drift_scalar(
    p: &mut Particles,
    h: f64,
    dt: f64,
    pending: bool,
    refs: Option<(&[f64], &[f64])>,
) -> Option<Moved> {
    let n = p.len();
    let (x, y, vx, vy) = (&mut p.x[..n], &mut p.y[..n], &mut p.vx[..n], &mut p.vy[..n]);
    let (fx, fy, inv_m) = (&p.fx[..n], &p.fy[..n], &p.inv_m[..n]);
    for i in 0..n {
        let s = h * inv_m[i];
        let (mut u, mut w) = (vx[i], vy[i]);
        if pending {
            (u, w) = (u + s * fx[i], w + s * fy[i]);
        }
        let (u, w) = (u + s * fx[i], w + s * fy[i]);
        vx[i] = u;
        vy[i] = w;
        x[i] += dt * u;
        y[i] += dt * w;
    }
    refs.map(|(rx, ry)| Moved::of(x, y, rx, ry))
}
