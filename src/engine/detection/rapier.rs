//! Contact detection by the rapier engine (`rapier2d-f64` 0.36, `parry2d-f64` 0.31).
//!
//! Architecture rule: this backend only *detects*. The force laws, the integrator and
//! the state stay ours ([`crate::engine::forces`], [`crate::engine::simulation`], [`System`]); rapier
//! never integrates anything and its impulse solver never acts.
//!
//! The rapier world mirrors the [`System`]:
//! - each particle is a dynamic rigid body with one ball collider (diameter `d_i`,
//!   collider density 0, mass `m_i` and disc inertia `m_i d_i^2 / 8` set explicitly);
//! - the cruiser is ONE dynamic body (mass `m_C`, inertia `m_C R^2 / 2`, rotation
//!   locked unless built with `cruiser_rotates`) with a compound collider: sub-shape 0
//!   is the ball of radius `R`, sub-shapes `1..=k` are the indentation's `k` walls
//!   as segments in the order of [`crate::model::cruiser::Cruiser::notch_segments`]
//!   (the rectangle's bottom, side `+t`, side `-t`; a shaped indentation's walls
//!   `P_0 P_1, ..., P_{m-1} P_m`), in the body frame;
//! - the four box walls are fixed (parent-less) THICK cuboids, one box side `L` thick,
//!   their inner faces exactly on `x, y = +-L/2`. (A half-space has an infinite AABB and
//!   pairs with everything; a thin cuboid flips its normal once a centre passes its
//!   middle.)
//!
//! Modes ([`RapierMode`]):
//! - [`RapierMode::Amortised`] (default): detect with prediction distance `skin` and
//!   reuse the candidates until the two largest particle displacements sum past the
//!   skin, `|dx_1| + |dx_2| > skin`, or `|dx_C| + max|dx_i| > skin` (the rule of
//!   [`super::native`] with `2 max|dx_i|` tightened to the two largest: an ejected
//!   particle alone no longer halves the reuse interval), or
//!   [`Detector::invalidate`] was called, or the particle set changed.
//!   A detection runs **rapier's broad phase alone** ([`BroadPhaseBvh::update`]):
//!   the colliders are moved to the current positions (their poses overwritten;
//!   only the moved ones are handed over), the broad phase's BVH reports the pairs
//!   whose AABBs, grown by the prediction distance, started or stopped overlapping,
//!   and [`BroadPairs`] keeps them per particle and emits the candidates, sorted: a
//!   particle pair or a particle-cruiser pair (the compound collider's AABB) if the
//!   centres are within the radii plus the prediction distance, a wall if the
//!   centre is within the radius plus the prediction distance (relative margin
//!   1e-9). That is a superset of the contacts; the lists are sorted and a
//!   non-touching candidate adds nothing, so the forces are bit-identical to the
//!   manifold route. (Until issue 17 the pairs reached us through rapier's
//!   narrow phase and a `filter_contact_pair` hook; the narrow phase's pair
//!   bookkeeping cost four times the broad phase, and the hook route two sorts.)
//! - [`RapierMode::EveryStep`]: detect at every [`Detector::update`] with
//!   rapier's whole [`CollisionPipeline`] (broad phase + narrow phase with `dt = 0`;
//!   contact recycling disabled, so every manifold's `dist` is fresh) and a
//!   prediction distance of [`RapierDetector::EVERY_STEP_MARGIN`] (a rounding guard:
//!   rapier's `dist` and our overlap are computed by different arithmetic). Each
//!   detection copies the positions of `sys` into the bodies
//!   ([`RigidBody::set_translation`]: we never step dynamics, so the pose is simply
//!   overwritten). A [`PhysicsHooks`] implementation, [`ContactCollector`], sees
//!   every manifold in `modify_solver_contacts`, turns each one that has a solver
//!   contact (a point closer than the prediction distance) into a
//!   [`RapierContact`] and clears rapier's solver contacts. The contacts are
//!   collected through a `Mutex<Vec<_>>` (hooks take `&self` and must be `Sync`),
//!   then sorted and deduplicated into [`Candidates`] (the cruiser's sub-shape
//!   manifolds collapse into one candidate per particle: the shared force loop
//!   applies the channel rule itself). A diagnostic mode: it reports which
//!   sub-shape a particle touches ([`RapierDetector::raw_contacts`]).
//!
//! Facts of rapier 0.36.1 this relies on (read in its source):
//! - math types are glamx (`Vector = DVec2`, `Pose = DPose2`); build vectors with
//!   `Vector::new` (the prelude's `vector!` is nalgebra's);
//! - collider density defaults to 1 (set 0 here, masses given explicitly) and
//!   `contact_skin` to 0 (kept 0, set explicitly);
//! - `modify_solver_contacts` runs once per manifold (one per compound sub-shape whose
//!   AABB is near the particle, `subshape` = index in the compound's list), only for
//!   pairs passing `ActiveCollisionTypes` (default DYNAMIC_DYNAMIC | DYNAMIC_FIXED |
//!   DYNAMIC_KINEMATIC; a parent-less collider counts as fixed) and only with
//!   `ActiveHooks::MODIFY_SOLVER_CONTACTS` on one of the colliders;
//! - a solver contact is kept iff `dist < prediction` (`dt = 0` removes the
//!   velocity-based speculative term);
//! - the narrow phase SKIPS a pair when neither collider changed (nor belongs to an
//!   awake body, and the collision pipeline has no islands): a body whose position
//!   did not change must have its collider flagged, else its pairs never reach the
//!   hook (see `World::sync`);
//! - contact recycling (stale `dist`) is off in the collision pipeline (it passes a
//!   recycle distance of 0) and never applies to pairs with active hooks anyway;
//! - the broad phase ([`BroadPhaseBvh::update`], public, also driven without the
//!   pipeline) grows each collider's AABB by half the prediction distance
//!   (`Collider::compute_broad_phase_aabb`, `contact_skin` 0, no soft CCD), keeps
//!   fattened leaves (change-detection margin 0.04), re-examines only the leaves of
//!   the colliders it is handed, and reports `AddPair` / `DeletePair` events for
//!   the pairs whose leaves start or stop overlapping (it drops pairs the
//!   `ActiveCollisionTypes` exclude: fixed-fixed, i.e. wall-wall);
//! - a collider's pose may be set directly (`Collider::set_translation`, the
//!   POSITION change flag is what the broad phase looks at).
//!
//! The world is rebuilt from scratch when the particle count or the diameters (a
//! storage permutation), the cruiser's presence or geometry, or the box side change.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use rapier2d_f64::dynamics::{
    IntegrationParameters, IslandManager, MassProperties, RigidBody, RigidBodyBuilder,
    RigidBodyHandle, RigidBodySet,
};
use rapier2d_f64::geometry::{
    BroadPhaseBvh, BroadPhasePairEvent, ColliderBuilder, ColliderHandle, ColliderPair, ColliderSet,
    NarrowPhase, SharedShape, SolverFlags,
};
use rapier2d_f64::math::{Pose, Vector};
use rapier2d_f64::pipeline::{
    ActiveHooks, CollisionPipeline, ContactModificationContext, PairFilterContext, PhysicsHooks,
};

use super::detector::{Detector, Moved};
use crate::engine::candidates::Candidates;
use crate::engine::team::Team;
use crate::model::contact_laws;
use crate::model::cruiser::Notch;
use crate::model::indentation::Indentation;
use crate::model::system::System;
use crate::model::walls::Wall;

/// When the rapier detector runs a detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RapierMode {
    /// Detect at every update (prediction distance
    /// [`RapierDetector::EVERY_STEP_MARGIN`]). Rough cost on ~4000 discs: 4-10 ms
    /// per step, ~10-20x the native cell list (`tests/rapier_timing.rs`).
    EveryStep,
    /// Detect with a prediction distance `skin` (length) and reuse the candidates
    /// until some body moved more than half the skin (the native rebuild rule).
    Amortised {
        /// Prediction distance and Verlet skin.
        skin: f64,
    },
}

impl Default for RapierMode {
    fn default() -> Self {
        RapierMode::Amortised {
            skin: super::native::VerletList::DEFAULT_SKIN,
        }
    }
}

/// Which part of the cruiser's compound collider a manifold came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CruiserPart {
    /// Sub-shape 0: the ball of radius `R` (also covers the notch region).
    Body,
    /// Sub-shape `k + 1`: notch wall `k` of [`crate::model::cruiser::Cruiser::notch_segments`]
    /// (rectangle: 0 bottom, 1 side `+t`, 2 side `-t`; a shaped indentation: wall
    /// `P_k P_{k+1}`).
    NotchWall(u8),
}

/// One rapier manifold with a solver contact, translated into our terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RapierContact {
    /// Two particles (storage indices, ascending).
    Pair([u32; 2]),
    /// A particle and a box wall.
    Wall(u32, Wall),
    /// A particle and a sub-shape of the cruiser.
    Cruiser {
        /// Particle storage index.
        particle: u32,
        /// The cruiser sub-shape.
        part: CruiserPart,
    },
}

// Collider user data: kind in bits 32.., index in bits 0..32.
const KIND_PARTICLE: u128 = 0;
const KIND_WALL: u128 = 1;
const KIND_CRUISER: u128 = 2;

#[derive(Clone, Copy)]
enum Tag {
    Particle(u32),
    Wall(Wall),
    Cruiser,
}

fn encode(kind: u128, index: u32) -> u128 {
    (kind << 32) | index as u128
}

fn decode(ud: u128) -> Option<Tag> {
    let index = (ud & 0xffff_ffff) as u32;
    match ud >> 32 {
        KIND_PARTICLE => Some(Tag::Particle(index)),
        KIND_WALL => Some(Tag::Wall(Wall::from_index(index as u8))),
        KIND_CRUISER => Some(Tag::Cruiser),
        _ => None,
    }
}

/// The [`PhysicsHooks`] of [`RapierMode::EveryStep`]: turns rapier's manifolds into
/// [`RapierContact`]s and clears rapier's solver contacts (so rapier's solver could
/// never act on them). With `skip_manifolds` (the one pipeline step of a new
/// [`RapierMode::Amortised`] world, see [`RapierDetector::detect_broad_phase`]) it
/// stops every pair before its manifolds.
#[derive(Debug, Default)]
pub struct ContactCollector {
    hits: Mutex<Vec<RapierContact>>,
    skip_manifolds: bool,
}

impl PhysicsHooks for ContactCollector {
    fn filter_contact_pair(&self, _ctx: &PairFilterContext) -> Option<SolverFlags> {
        // Rapier's default: go on to the manifolds.
        (!self.skip_manifolds).then_some(SolverFlags::COMPUTE_RIGID_IMPULSES)
    }

    fn modify_solver_contacts(&self, ctx: &mut ContactModificationContext) {
        let t1 = decode(ctx.colliders[ctx.collider1].user_data);
        let t2 = decode(ctx.colliders[ctx.collider2].user_data);
        let Some(m) = ctx.rigid_mut() else {
            return;
        };
        // Rapier keeps a solver contact iff its distance is below the prediction
        // distance: exactly our candidate criterion.
        let near = !m.solver_contacts.is_empty();
        m.solver_contacts.clear();
        if !near {
            return;
        }
        let (sub1, sub2) = (m.manifold.subshape1, m.manifold.subshape2);
        let part = |sub: u32| {
            if sub == 0 {
                CruiserPart::Body
            } else {
                CruiserPart::NotchWall((sub - 1) as u8)
            }
        };
        let contact = match (t1, t2) {
            (Some(Tag::Particle(i)), Some(Tag::Particle(j))) => {
                RapierContact::Pair(if i < j { [i, j] } else { [j, i] })
            }
            (Some(Tag::Particle(i)), Some(Tag::Wall(w)))
            | (Some(Tag::Wall(w)), Some(Tag::Particle(i))) => RapierContact::Wall(i, w),
            (Some(Tag::Particle(i)), Some(Tag::Cruiser)) => RapierContact::Cruiser {
                particle: i,
                part: part(sub2),
            },
            (Some(Tag::Cruiser), Some(Tag::Particle(i))) => RapierContact::Cruiser {
                particle: i,
                part: part(sub1),
            },
            // Cruiser-wall: the model has no law for it (the health check stops
            // such a run); wall-wall pairs are fixed-fixed and never reach here.
            _ => return,
        };
        self.hits.lock().unwrap().push(contact);
    }
}

/// Rapier's broad-phase pairs between [`RapierMode::Amortised`] detections, kept
/// from the broad phase's add/delete events (it reports only changes) in one
/// sorted list, so a detection emits sorted candidate lists without a sort.
///
/// The broad phase ([`BroadPhaseBvh`], a BVH over AABBs grown by half its
/// prediction distance `P` each, fattened by its change-detection margin) keeps
/// a superset of the pairs whose shapes are closer than `P` at the positions it
/// was handed (`origin_*`: per collider, the position it was last handed over
/// at). [`BroadPairs::covers`] says whether that still holds every pair closer
/// than the candidates' skin at the current positions; the emission then keeps
/// a particle pair or a particle-cruiser pair if the centres are within the
/// radii plus the skin (relative margin 1e-9), a particle-wall pair if the
/// centre is within the radius plus the skin of the wall. That is the candidate
/// rule of the native backend, a superset of the contacts, so the forces are
/// exact; the lists are sorted, so the touching candidates of a particle come in
/// the same order whatever the history of the broad phase, and a non-touching
/// one adds nothing: the forces are bit-identical to any other detection of this
/// backend, and the lists equal the rule applied to every pair
/// (`tests::amortised_candidates_are_the_skin_rule`).
#[derive(Default)]
struct BroadPairs {
    /// The particle pairs `[i, j]`, `i < j`, sorted (one flat list: a scan of it
    /// is the emission's inner loop).
    pairs: Vec<[u32; 2]>,
    /// Scratch: the particle pairs that appeared and vanished in one run of the
    /// broad phase (merged into `pairs` by [`BroadPairs::merge`]), the merge's
    /// output.
    added: Vec<[u32; 2]>,
    removed: Vec<[u32; 2]>,
    merged: Vec<[u32; 2]>,
    /// Scratch: the candidates the second thread emits from the second half
    /// of `pairs`.
    tail: Vec<[u32; 2]>,
    /// Per particle: bit `w` set while it forms a pair with box wall `w`.
    walls: Vec<u8>,
    /// Per particle: it forms a pair with the cruiser's compound collider.
    cruiser: Vec<bool>,
    /// The broad phase has not seen the colliders yet (a new world).
    fresh: bool,
    /// Particle and cruiser positions at the last run of the broad phase.
    origin_x: Vec<f64>,
    origin_y: Vec<f64>,
    origin_c: [f64; 2],
    /// Scratch: the colliders handed to the broad phase, its events.
    modified: Vec<ColliderHandle>,
    events: Vec<BroadPhasePairEvent>,
}

impl BroadPairs {
    /// The empty store of a new world with `n` particles.
    fn new(n: usize) -> Self {
        Self {
            walls: vec![0; n],
            cruiser: vec![false; n],
            fresh: true,
            ..Default::default()
        }
    }

    /// Record the positions of `sys` as those the broad phase was handed.
    fn set_origin(&mut self, sys: &System) {
        let p = &sys.particles;
        self.origin_x.clear();
        self.origin_x.extend_from_slice(&p.x);
        self.origin_y.clear();
        self.origin_y.extend_from_slice(&p.y);
        self.origin_c = sys.cruiser.as_ref().map_or([0.0; 2], |c| c.pos);
    }

    /// Whether the pairs still hold every pair of `sys` closer than its radii
    /// plus `P - slack`, where `P` is the broad phase's prediction distance: the
    /// two largest particle displacements from `origin_*` sum to at most
    /// `slack`, and the cruiser's plus the largest one too (a distance changes
    /// by at most the sum of the two displacements; a wall pair needs the
    /// largest one only). NaN positions never cover.
    fn covers(&self, sys: &System, slack: f64) -> bool {
        let p = &sys.particles;
        if self.origin_x.len() != p.len() {
            return false;
        }
        let m = Moved::of(&p.x, &p.y, &self.origin_x, &self.origin_y);
        let (max1, max2) = (m.m1.sqrt(), m.m2.sqrt());
        let dc = sys.cruiser.as_ref().map_or(0.0, |c| {
            ((c.pos[0] - self.origin_c[0]).powi(2) + (c.pos[1] - self.origin_c[1]).powi(2)).sqrt()
        });
        let finite = p.x.iter().chain(&p.y).all(|v| v.is_finite());
        finite && max1 + max2 <= slack && dc + max1 <= slack
    }

    /// Apply one broad-phase event (`add`: the pair appeared, else it is gone).
    fn apply(&mut self, colliders: &ColliderSet, pair: ColliderPair, add: bool) {
        let tag = |h: ColliderHandle| colliders.get(h).and_then(|c| decode(c.user_data));
        let (Some(a), Some(b)) = (tag(pair.collider1), tag(pair.collider2)) else {
            return;
        };
        match (a, b) {
            (Tag::Particle(i), Tag::Particle(j)) => {
                let ij = if i < j { [i, j] } else { [j, i] };
                if add {
                    self.added.push(ij);
                } else {
                    self.removed.push(ij);
                }
            }
            (Tag::Particle(i), Tag::Wall(w)) | (Tag::Wall(w), Tag::Particle(i)) => {
                let bit = 1u8 << (w as u8);
                let m = &mut self.walls[i as usize];
                *m = if add { *m | bit } else { *m & !bit };
            }
            (Tag::Particle(i), Tag::Cruiser) | (Tag::Cruiser, Tag::Particle(i)) => {
                self.cruiser[i as usize] = add;
            }
            // Cruiser-wall (no law; the health check stops such a run), wall-wall.
            _ => {}
        }
    }

    /// Merge the particle pairs [`BroadPairs::apply`] collected into `pairs`
    /// (sorted, no duplicates; a pair both removed and added stays).
    fn merge(&mut self) {
        if self.added.is_empty() && self.removed.is_empty() {
            return;
        }
        self.added.sort_unstable();
        self.added.dedup();
        self.removed.sort_unstable();
        self.removed.dedup();
        let (old, add, rem) = (&self.pairs, &self.added, &self.removed);
        let out = &mut self.merged;
        out.clear();
        out.reserve(old.len() + add.len());
        let (mut a, mut r) = (0, 0);
        for &q in old {
            while r < rem.len() && rem[r] < q {
                r += 1;
            }
            if r < rem.len() && rem[r] == q && add.binary_search(&q).is_err() {
                continue;
            }
            while a < add.len() && add[a] < q {
                out.push(add[a]);
                a += 1;
            }
            if a < add.len() && add[a] == q {
                a += 1;
            }
            out.push(q);
        }
        out.extend_from_slice(&add[a..]);
        std::mem::swap(&mut self.pairs, &mut self.merged);
        self.added.clear();
        self.removed.clear();
    }

    /// The candidates from the pairs at the current positions of `sys` for the
    /// skin `skin` (see the type's documentation), sorted. With a `team`, the
    /// second thread filters the second half of the pairs (the same list).
    fn emit(&mut self, sys: &System, skin: f64, cand: &mut Candidates, team: Option<&Team>) {
        cand.clear();
        let p = &sys.particles;
        let (x, y, d) = (&p.x[..], &p.y[..], &p.d[..]);
        // The arithmetic of the radii and reach is that of the collider shapes
        // (balls of radius `d / 2`, the cruiser's of radius `R`).
        let near = |dx: f64, dy: f64, radii: f64| {
            let reach = radii + skin;
            let reach = reach + 1e-9 * reach;
            dx * dx + dy * dy < reach * reach
        };
        let keep = |pairs: &[[u32; 2]], out: &mut Vec<[u32; 2]>| {
            for &[i, j] in pairs {
                let (i_, j_) = (i as usize, j as usize);
                if near(x[i_] - x[j_], y[i_] - y[j_], 0.5 * d[i_] + 0.5 * d[j_]) {
                    out.push([i, j]);
                }
            }
        };
        match team {
            Some(team) => {
                let (a, b) = self.pairs.split_at(self.pairs.len() / 2);
                let tail = &mut self.tail;
                tail.clear();
                team.join(|| keep(a, &mut cand.pairs), || keep(b, tail));
                cand.pairs.extend_from_slice(tail);
            }
            None => keep(&self.pairs, &mut cand.pairs),
        }
        for (i, &m) in self.walls.iter().enumerate() {
            if m == 0 {
                continue;
            }
            let reach = 0.5 * d[i] + skin;
            let reach = reach + 1e-9 * reach;
            for w in Wall::ALL {
                if m & (1 << (w as u8)) != 0 && sys.sim_box.distance(w, x[i], y[i]) < reach {
                    cand.walls.push((i as u32, w));
                }
            }
        }
        if let Some(c) = &sys.cruiser {
            for (i, &on) in self.cruiser.iter().enumerate() {
                if on && near(x[i] - c.pos[0], y[i] - c.pos[1], 0.5 * d[i] + c.radius) {
                    cand.cruiser.push(i as u32);
                }
            }
        }
    }
}

/// Counters of the verification mode (see [`RapierDetector::enable_verification`]).
#[derive(Debug, Default)]
pub struct VerifyStats {
    /// Updates checked against brute force.
    pub checks: AtomicU64,
    /// Actually-touching contacts missing from the candidates, summed over checks.
    pub misses: AtomicU64,
    /// Description of the first miss.
    pub first_miss: Mutex<Option<String>>,
}

impl VerifyStats {
    /// Number of checks so far.
    pub fn checks(&self) -> u64 {
        self.checks.load(Ordering::Relaxed)
    }
    /// Number of misses so far.
    pub fn misses(&self) -> u64 {
        self.misses.load(Ordering::Relaxed)
    }
}

/// Every contact that is actually active at the current positions of `sys` (by the
/// same arithmetic as [`crate::engine::forces::accumulate`]) but absent from `cand`, by brute
/// force, O(N^2). Descriptions such as `pair [3, 17] overlap 0.02`.
pub fn missing_contacts(sys: &System, cand: &Candidates) -> Vec<String> {
    let p = &sys.particles;
    let n = p.len();
    let mut pairs: Vec<[u32; 2]> = cand
        .pairs
        .iter()
        .map(|&[i, j]| if i < j { [i, j] } else { [j, i] })
        .collect();
    pairs.sort_unstable();
    let mut walls = cand.walls.clone();
    walls.sort_unstable();
    let mut cr = cand.cruiser.clone();
    cr.sort_unstable();
    let mut out = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let o = contact_laws::pair(
                [p.x[i] - p.x[j], p.y[i] - p.y[j]],
                [0.0; 2],
                0.5 * (p.d[i] + p.d[j]),
                1.0,
                0.0,
            );
            if o.overlap > 0.0 && pairs.binary_search(&[i as u32, j as u32]).is_err() {
                out.push(format!("pair [{i}, {j}] overlap {:e}", o.overlap));
            }
        }
        for w in Wall::ALL {
            let h = sys.sim_box.distance(w, p.x[i], p.y[i]);
            let o = contact_laws::wall(h, w.inward_normal(), p.d[i], 1.0, 0.25);
            if o.overlap > 0.0 && walls.binary_search(&(i as u32, w)).is_err() {
                out.push(format!("wall {i} {w:?} overlap {:e}", o.overlap));
            }
        }
        if let Some(c) = &sys.cruiser {
            let pos = [p.x[i], p.y[i]];
            let overlap = if c.in_channel(pos) {
                c.notch_segments()
                    .iter()
                    .map(|s| {
                        contact_laws::notch_wall(
                            s.offset_to(pos),
                            s.normal,
                            [0.0; 2],
                            p.d[i],
                            1.0,
                            0.0,
                            0.25,
                        )
                        .overlap
                    })
                    .fold(0.0, f64::max)
            } else {
                contact_laws::cruiser_body(
                    [pos[0] - c.pos[0], pos[1] - c.pos[1]],
                    p.d[i],
                    c.radius,
                    c.heading,
                    1.0,
                )
                .overlap
            };
            if overlap > 0.0 && cr.binary_search(&(i as u32)).is_err() {
                out.push(format!("cruiser {i} overlap {overlap:e}"));
            }
        }
    }
    out
}

/// What the rapier world was built for; any change forces a rebuild.
#[derive(Debug, Clone, PartialEq)]
struct WorldKey {
    side: f64,
    diameters: Vec<f64>,
    cruiser: Option<(f64, [f64; 2], Notch, Indentation)>,
}

impl WorldKey {
    fn of(sys: &System) -> Self {
        Self {
            side: sys.sim_box.side,
            diameters: sys.particles.d.clone(),
            cruiser: sys
                .cruiser
                .as_ref()
                .map(|c| (c.radius, c.heading, c.notch, c.indentation.clone())),
        }
    }
    fn matches(&self, sys: &System) -> bool {
        self.side == sys.sim_box.side
            && self.diameters == sys.particles.d
            && self.cruiser.as_ref().map(|k| (k.0, k.1, k.2, &k.3))
                == sys
                    .cruiser
                    .as_ref()
                    .map(|c| (c.radius, c.heading, c.notch, &c.indentation))
    }
}

/// The rapier-side mirror of a [`System`].
struct World {
    key: WorldKey,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    pipeline: CollisionPipeline,
    particles: Vec<(RigidBodyHandle, ColliderHandle)>,
    cruiser: Option<(RigidBodyHandle, ColliderHandle)>,
}

impl World {
    fn build(sys: &System, cruiser_rotates: bool) -> Self {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let p = &sys.particles;
        let hooks = ActiveHooks::MODIFY_SOLVER_CONTACTS | ActiveHooks::FILTER_CONTACT_PAIRS;

        let mut particles = Vec::with_capacity(p.len());
        for i in 0..p.len() {
            let (m, d) = (p.m[i], p.d[i]);
            let rb = RigidBodyBuilder::dynamic()
                .translation(Vector::new(p.x[i], p.y[i]))
                .additional_mass_properties(MassProperties::new(Vector::ZERO, m, m * d * d / 8.0))
                .user_data(i as u128)
                .build();
            let h = bodies.insert(rb);
            let co = ColliderBuilder::ball(0.5 * d)
                .density(0.0)
                .contact_skin(0.0)
                .active_hooks(hooks)
                .user_data(encode(KIND_PARTICLE, i as u32))
                .build();
            let ch = colliders.insert_with_parent(co, h, &mut bodies);
            particles.push((h, ch));
        }

        let cruiser = sys.cruiser.as_ref().map(|c| {
            let mut local = c.clone();
            local.pos = [0.0; 2];
            let mut shapes = vec![(Pose::IDENTITY, SharedShape::ball(c.radius))];
            for s in local.notch_segments() {
                shapes.push((
                    Pose::IDENTITY,
                    SharedShape::segment(Vector::new(s.a[0], s.a[1]), Vector::new(s.b[0], s.b[1])),
                ));
            }
            let mut rb = RigidBodyBuilder::dynamic()
                .translation(Vector::new(c.pos[0], c.pos[1]))
                .additional_mass_properties(MassProperties::new(
                    Vector::ZERO,
                    c.mass,
                    0.5 * c.mass * c.radius * c.radius,
                ))
                .user_data(encode(KIND_CRUISER, 0));
            if !cruiser_rotates {
                rb = rb.lock_rotations();
            }
            let h = bodies.insert(rb.build());
            let co = ColliderBuilder::compound(shapes)
                .density(0.0)
                .contact_skin(0.0)
                .active_hooks(hooks)
                .user_data(encode(KIND_CRUISER, 0))
                .build();
            let ch = colliders.insert_with_parent(co, h, &mut bodies);
            (h, ch)
        });

        // Thick walls: thickness L, inner faces exactly at +-L/2 (centre at +-L with
        // half-thickness L/2: both exact in floating point), long enough to cover the
        // corners.
        let l = sys.sim_box.side;
        let half = 0.5 * l;
        let long = half + l;
        for w in Wall::ALL {
            let (hx, hy, cx, cy) = match w {
                Wall::Left => (half, long, -l, 0.0),
                Wall::Right => (half, long, l, 0.0),
                Wall::Bottom => (long, half, 0.0, -l),
                Wall::Top => (long, half, 0.0, l),
            };
            let co = ColliderBuilder::cuboid(hx, hy)
                .translation(Vector::new(cx, cy))
                .density(0.0)
                .contact_skin(0.0)
                .active_hooks(hooks)
                .user_data(encode(KIND_WALL, w as u32))
                .build();
            colliders.insert(co);
        }

        Self {
            key: WorldKey::of(sys),
            bodies,
            colliders,
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            pipeline: CollisionPipeline::new(),
            particles,
            cruiser,
        }
    }

    /// Copy `sys`'s positions into the bodies. A body whose position did not change
    /// gets its collider flagged as moved anyway, so that every pair involving it is
    /// re-examined and reaches the hook (rapier skips pairs of unchanged colliders).
    fn sync(&mut self, sys: &System) {
        let p = &sys.particles;
        let mut place = |h: RigidBodyHandle, ch: ColliderHandle, x: f64, y: f64| {
            let t = Vector::new(x, y);
            let rb: &mut RigidBody = &mut self.bodies[h];
            if rb.translation() != t {
                rb.set_translation(t, false);
            } else {
                let co = &mut self.colliders[ch];
                let pose = *co.position();
                co.set_position(pose);
            }
        };
        for (i, &(h, ch)) in self.particles.iter().enumerate() {
            place(h, ch, p.x[i], p.y[i]);
        }
        if let (Some((h, ch)), Some(c)) = (self.cruiser, &sys.cruiser) {
            place(h, ch, c.pos[0], c.pos[1]);
        }
    }

    fn detect(&mut self, prediction: f64, hooks: &ContactCollector) {
        self.pipeline.step(
            prediction,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            hooks,
            &(),
        );
    }
}

/// Contact detection by rapier; see the module documentation.
pub struct RapierDetector {
    mode: RapierMode,
    cruiser_rotates: bool,
    world: World,
    hooks: ContactCollector,
    broad: BroadPairs,
    raw: Vec<RapierContact>,
    ref_x: Vec<f64>,
    ref_y: Vec<f64>,
    ref_c: [f64; 2],
    valid: bool,
    detections: u64,
    broad_phase_runs: u64,
    world_builds: u64,
    verify: Option<Arc<VerifyStats>>,
}

impl std::fmt::Debug for RapierDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierDetector")
            .field("mode", &self.mode)
            .field("cruiser_rotates", &self.cruiser_rotates)
            .field("particles", &self.world.particles.len())
            .field("detections", &self.detections)
            .field("broad_phase_runs", &self.broad_phase_runs)
            .field("world_builds", &self.world_builds)
            .finish()
    }
}

impl RapierDetector {
    /// Prediction distance of [`RapierMode::EveryStep`]: a guard against rounding
    /// between rapier's `dist` and our overlap (a candidate that is not touching adds
    /// nothing, so any positive margin is exact).
    pub const EVERY_STEP_MARGIN: f64 = 1e-9;

    /// The candidates' skin of [`RapierMode::Amortised`] when a scene sets none.
    /// Any skin gives bit-identical trajectories with this backend (sorted
    /// candidate lists, supersets of the contacts), but not the same energy
    /// budget to the last bit: the pair kernel sums the dashpots' power in four
    /// lanes by position in the candidate list, so another list (another skin)
    /// adds the same terms in another order. 0.6 is the skin every default run so
    /// far used (issue 8's tuning, when a detection cost 6-13 ms); since issue 17
    /// a detection costs about a native rebuild, and 0.3 would be faster near
    /// rest (fewer candidates), at the price of the budget's last bits.
    pub const TUNED_SKIN: f64 = 0.6;

    /// The skin of the preparation (overlap removal and settling) when a scene sets
    /// none ([`super::DetectionSpec::for_preparation`]). No energy budget is kept
    /// there, so a smaller skin changes no output bit; while the whole packing
    /// falls it pays (`cruiser bench`, settling workload, issue 17: rapier/native
    /// 0.93 at 0.3 against 0.89 at 0.6).
    pub const SETTLING_SKIN: f64 = 0.3;

    /// The broad phase's prediction distance of [`RapierMode::Amortised`], in
    /// skins (see `detect_broad_phase`): a larger one runs rapier's broad phase
    /// less often and gives it more pairs to keep (`cruiser bench`, issue 17:
    /// 4.5 rather than 3 lifts the settling workload, where the whole packing
    /// falls, from 0.84-0.86x native to 0.88-0.91x; 6 gains no more).
    pub const BROAD_PHASE_REACH: f64 = 4.5;

    /// The displacement, in skins, from which a collider is handed over to the
    /// broad phase when it runs ([`RapierMode::Amortised`], see
    /// `BroadPairs::covers`); at most `(BROAD_PHASE_REACH - 1) / 2`.
    pub const HANDOVER: f64 = 0.5;

    /// A detector mirroring `sys`, cruiser rotation locked.
    pub fn new(sys: &System, mode: RapierMode) -> Self {
        Self::with_cruiser_rotation(sys, mode, false)
    }

    /// As [`RapierDetector::new`]; `cruiser_rotates` leaves the cruiser body's
    /// rotation unlocked in the rapier world (for later frictional studies; our
    /// model never turns it, so this does not change detection today).
    pub fn with_cruiser_rotation(sys: &System, mode: RapierMode, cruiser_rotates: bool) -> Self {
        if let RapierMode::Amortised { skin } = mode {
            assert!(
                skin.is_finite() && skin > 0.0,
                "rapier skin must be positive, got {skin}"
            );
        }
        Self {
            mode,
            cruiser_rotates,
            world: World::build(sys, cruiser_rotates),
            hooks: ContactCollector::default(),
            broad: BroadPairs::new(sys.particles.len()),
            raw: Vec::new(),
            ref_x: Vec::new(),
            ref_y: Vec::new(),
            ref_c: [0.0; 2],
            valid: false,
            detections: 0,
            broad_phase_runs: 0,
            world_builds: 1,
            verify: None,
        }
    }

    /// The mode.
    pub fn mode(&self) -> RapierMode {
        self.mode
    }

    /// Check every update against brute force ([`missing_contacts`], O(N^2)); the
    /// returned handle counts checks and misses.
    pub fn enable_verification(&mut self) -> Arc<VerifyStats> {
        self.verify.get_or_insert_with(Default::default).clone()
    }

    /// The contacts of the last [`RapierMode::EveryStep`] detection, one per rapier
    /// manifold with a solver contact (the cruiser may appear once per sub-shape),
    /// sorted; empty in [`RapierMode::Amortised`], which computes no manifold.
    pub fn raw_contacts(&self) -> &[RapierContact] {
        &self.raw
    }

    /// How many times the rapier world was built (1 + rebuilds for particle-set changes).
    pub fn world_builds(&self) -> u64 {
        self.world_builds
    }

    /// How many times rapier's broad phase ran ([`RapierMode::Amortised`]; each of
    /// [`Detector::detections`] either runs it or only filters its last pairs).
    pub fn broad_phase_runs(&self) -> u64 {
        self.broad_phase_runs
    }

    fn needs_detection(&self, sys: &System) -> bool {
        let skin = match self.mode {
            RapierMode::EveryStep => return true,
            RapierMode::Amortised { skin } => skin,
        };
        let p = &sys.particles;
        if !self.valid || self.ref_x.len() != p.len() {
            return true;
        }
        // The two largest squared displacements: a pair's distance changed by at
        // most `|dx_i| + |dx_j| <= max1 + max2`, so the candidates stay a superset
        // while `max1 + max2 <= skin` (a box wall needs `max1 <= skin`, implied).
        // Tighter than `2 max1` when one body runs ahead (an ejected particle),
        // and exact for this backend: its candidate lists are sorted, so when it
        // re-detects changes no force bit.
        let moved = Moved::of(&p.x, &p.y, &self.ref_x, &self.ref_y);
        self.moved_too_far(sys, skin, moved)
    }

    /// The reuse rule from the displacement summary.
    fn moved_too_far(&self, sys: &System, skin: f64, moved: Moved) -> bool {
        let (max1, max2) = (moved.m1.sqrt(), moved.m2.sqrt());
        if max1 + max2 > skin {
            return true;
        }
        if let Some(c) = &sys.cruiser {
            let dc =
                ((c.pos[0] - self.ref_c[0]).powi(2) + (c.pos[1] - self.ref_c[1]).powi(2)).sqrt();
            if dc + max1 > skin {
                return true;
            }
        }
        false
    }

    /// The optional miss check of every update (see `verify`).
    fn verify(&self, sys: &System, cand: &Candidates) {
        if let Some(v) = &self.verify {
            let missing = missing_contacts(sys, cand);
            v.checks.fetch_add(1, Ordering::Relaxed);
            if !missing.is_empty() {
                v.misses.fetch_add(missing.len() as u64, Ordering::Relaxed);
                let mut first = v.first_miss.lock().unwrap();
                if first.is_none() {
                    *first = Some(format!(
                        "t = {}, detections = {}: {}",
                        sys.time, self.detections, missing[0]
                    ));
                }
            }
        }
    }

    /// [`RapierMode::Amortised`]'s detection: rapier's broad phase (only when its
    /// pairs no longer cover the skin), then the candidates from its pairs.
    ///
    /// Two levels, as a Verlet list over a coarser one: the broad phase runs with
    /// the prediction distance `P = BROAD_PHASE_REACH * skin` at positions `x0`;
    /// its pairs then hold every pair closer than its radii plus `skin` at any
    /// later positions `x` with `|dx_1| + |dx_2| <= P - skin` (the two largest
    /// displacements from `x0`; `|dx_C| + |dx_1|` for the cruiser), since a
    /// distance changes by at most the sum of the two displacements. While that
    /// holds, a refresh of the candidates is only a filter of those pairs at the
    /// current positions ([`BroadPairs::emit`]); past it, rapier's broad phase
    /// runs again. The colliders are moved to the positions of `sys` (their poses
    /// simply overwritten: no body is ever integrated, and without the narrow
    /// phase nothing reads the bodies; only the colliders that moved are handed
    /// over), the broad phase reports the pairs that appeared or vanished, and
    /// [`BroadPairs`] keeps them. Rapier's narrow phase would only have passed
    /// each pair through a hook (this mode computes no manifold), at several
    /// times the cost of the broad phase (issue 17's profile).
    fn detect_broad_phase(
        &mut self,
        sys: &System,
        skin: f64,
        cand: &mut Candidates,
        team: Option<&Team>,
    ) {
        let reach = Self::BROAD_PHASE_REACH * skin;
        let w = &mut self.world;
        let b = &mut self.broad;
        let p = &sys.particles;
        if b.fresh {
            // A new world: one step of the whole pipeline (no manifolds) enters
            // every collider into the broad phase and clears the colliders' change
            // flags, which only a pipeline can do (left set, they make the broad
            // phase re-insert every leaf at every update); its pairs are then in
            // the narrow phase's graph, which is not used again.
            w.sync(sys);
            self.hooks.skip_manifolds = true;
            w.detect(reach, &self.hooks);
            self.hooks.skip_manifolds = false;
            for pair in w.narrow_phase.contact_pairs() {
                let cp = ColliderPair::new(pair.collider1, pair.collider2);
                b.apply(&w.colliders, cp, true);
            }
            b.merge();
            b.fresh = false;
            b.set_origin(sys);
            self.broad_phase_runs += 1;
        } else if !b.covers(sys, reach - skin) {
            // Only the colliders that moved more than `handover` from where the
            // broad phase last saw them are handed over (see `BroadPairs::covers`).
            let h2 = (Self::HANDOVER * skin).powi(2);
            b.modified.clear();
            for (i, &(_, ch)) in w.particles.iter().enumerate() {
                let (x, y) = (p.x[i], p.y[i]);
                let (dx, dy) = (x - b.origin_x[i], y - b.origin_y[i]);
                // NaN (a blown-up particle) is handed over too.
                if (dx * dx + dy * dy).partial_cmp(&h2) != Some(std::cmp::Ordering::Less) {
                    w.colliders[ch].set_translation(Vector::new(x, y));
                    b.modified.push(ch);
                    b.origin_x[i] = x;
                    b.origin_y[i] = y;
                }
            }
            if let (Some((_, ch)), Some(c)) = (w.cruiser, &sys.cruiser) {
                let (dx, dy) = (c.pos[0] - b.origin_c[0], c.pos[1] - b.origin_c[1]);
                if (dx * dx + dy * dy).partial_cmp(&h2) != Some(std::cmp::Ordering::Less) {
                    w.colliders[ch].set_translation(Vector::new(c.pos[0], c.pos[1]));
                    b.modified.push(ch);
                    b.origin_c = c.pos;
                }
            }
            let params = IntegrationParameters {
                normalized_prediction_distance: reach,
                dt: 0.0,
                ..Default::default()
            };
            w.broad_phase.update(
                &params,
                &w.colliders,
                &w.bodies,
                &b.modified,
                &[],
                &mut b.events,
            );
            let mut events = std::mem::take(&mut b.events);
            for e in events.drain(..) {
                match e {
                    BroadPhasePairEvent::AddPair(pair) => b.apply(&w.colliders, pair, true),
                    BroadPhasePairEvent::DeletePair(pair) => b.apply(&w.colliders, pair, false),
                }
            }
            b.events = events;
            b.merge();
            self.broad_phase_runs += 1;
        }
        b.emit(sys, skin, cand, team);
        self.raw.clear();
    }

    /// [`RapierMode::EveryStep`]'s detection: rapier's whole collision pipeline,
    /// its manifolds turned into contacts by [`ContactCollector`].
    fn detect_manifolds(&mut self, sys: &System, cand: &mut Candidates) {
        self.world.sync(sys);
        self.world.detect(Self::EVERY_STEP_MARGIN, &self.hooks);

        self.raw.clear();
        self.raw.append(&mut self.hooks.hits.lock().unwrap());
        self.raw.sort_unstable();
        self.raw.dedup();

        cand.clear();
        for c in &self.raw {
            match *c {
                RapierContact::Pair(ij) => cand.pairs.push(ij),
                RapierContact::Wall(i, w) => cand.walls.push((i, w)),
                RapierContact::Cruiser { particle, .. } => cand.cruiser.push(particle),
            }
        }
        // `raw` is sorted, so each list is sorted; the cruiser list repeats a particle
        // once per sub-shape it is near.
        cand.cruiser.dedup();
        if sys.cruiser.is_none() {
            cand.cruiser.clear();
        }
    }

    /// With a `team`, the candidates' filter runs on two threads.
    fn detect(&mut self, sys: &System, cand: &mut Candidates, team: Option<&Team>) {
        if !self.world.key.matches(sys) {
            self.world = World::build(sys, self.cruiser_rotates);
            self.world_builds += 1;
            self.broad = BroadPairs::new(sys.particles.len());
        }
        match self.mode {
            RapierMode::Amortised { skin } => self.detect_broad_phase(sys, skin, cand, team),
            RapierMode::EveryStep => self.detect_manifolds(sys, cand),
        }

        let p = &sys.particles;
        self.ref_x.clear();
        self.ref_x.extend_from_slice(&p.x);
        self.ref_y.clear();
        self.ref_y.extend_from_slice(&p.y);
        if let Some(c) = &sys.cruiser {
            self.ref_c = c.pos;
        }
        self.valid = true;
        self.detections += 1;
    }
}

impl Detector for RapierDetector {
    fn update(&mut self, sys: &System, cand: &mut Candidates) -> bool {
        let rebuilt = if self.needs_detection(sys) {
            self.detect(sys, cand, None);
            true
        } else {
            false
        };
        self.verify(sys, cand);
        rebuilt
    }

    fn reference(&self, n: usize) -> Option<(&[f64], &[f64])> {
        let amortised = matches!(self.mode, RapierMode::Amortised { .. });
        (amortised && self.valid && self.ref_x.len() == n)
            .then_some((&self.ref_x[..], &self.ref_y[..]))
    }

    fn needs_update(&self, sys: &System, moved: Moved) -> bool {
        // Every update runs the optional miss check on the particles.
        match self.mode {
            RapierMode::Amortised { skin }
                if self.valid
                    && self.ref_x.len() == sys.particles.len()
                    && self.verify.is_none() =>
            {
                self.moved_too_far(sys, skin, moved)
            }
            _ => true,
        }
    }

    fn update_moved_on(
        &mut self,
        sys: &System,
        cand: &mut Candidates,
        moved: Moved,
        team: Option<&Team>,
    ) -> bool {
        let again = match self.mode {
            RapierMode::Amortised { skin }
                if self.valid && self.ref_x.len() == sys.particles.len() =>
            {
                self.moved_too_far(sys, skin, moved)
            }
            _ => return self.update(sys, cand),
        };
        if again {
            self.detect(sys, cand, team);
        }
        self.verify(sys, cand);
        again
    }

    fn invalidate(&mut self) {
        self.valid = false;
    }

    fn cruiser_reference(&self) -> Option<[f64; 2]> {
        let amortised = matches!(self.mode, RapierMode::Amortised { .. });
        (amortised && self.valid).then_some(self.ref_c)
    }

    fn kept_pair_skin(&self) -> Option<f64> {
        // Amortised, the list holds every pair within the prediction distance
        // (0.6 relaxing: 12 352 pairs on the bench packing, 9 883 touching, 10 164
        // within 0.05 of touching); the kept pairs gain 3-8 % a step (issue 17).
        // Every step, it holds the touching pairs only.
        match self.mode {
            RapierMode::Amortised { .. } => Some(super::detector::KEPT_PAIR_SKIN),
            RapierMode::EveryStep => None,
        }
    }

    fn name(&self) -> String {
        match self.mode {
            RapierMode::EveryStep => "rapier-every-step".into(),
            RapierMode::Amortised { .. } => "rapier-amortised".into(),
        }
    }

    fn detections(&self) -> u64 {
        self.detections
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::cruiser::Cruiser;
    use crate::model::lattice::jittered_lattice;
    use rand::{Rng, SeedableRng};
    use std::collections::BTreeSet;

    #[test]
    fn merge_keeps_the_pair_set_sorted() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut b = BroadPairs::new(50);
        let mut model = BTreeSet::new();
        for round in 0..200 {
            let mut touched = BTreeSet::new();
            for _ in 0..rng.random_range(0..40) {
                let i = rng.random_range(0..50u32);
                let j = rng.random_range(0..50u32);
                let ij = [i.min(j), i.max(j)];
                // As the broad phase reports them within one run: a pair at most
                // once, a new pair added, a known one may vanish; some redundant
                // additions of known pairs too.
                if i == j || !touched.insert(ij) {
                    continue;
                }
                if model.contains(&ij) && rng.random_bool(0.5) {
                    b.removed.push(ij);
                    model.remove(&ij);
                } else {
                    b.added.push(ij);
                    model.insert(ij);
                }
            }
            b.merge();
            let want: Vec<[u32; 2]> = model.iter().copied().collect();
            assert_eq!(b.pairs, want, "round {round}");
        }
        assert!(b.pairs.len() > 100, "the test should fill the set");
    }

    /// The candidate rule of [`BroadPairs::emit`] applied to every pair, wall and
    /// the cruiser (brute force).
    fn rule(sys: &System, skin: f64) -> Candidates {
        let p = &sys.particles;
        let mut c = Candidates::default();
        let within = |dx: f64, dy: f64, radii: f64| {
            let reach = radii + skin;
            let reach = reach + 1e-9 * reach;
            dx * dx + dy * dy < reach * reach
        };
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                if within(
                    p.x[i] - p.x[j],
                    p.y[i] - p.y[j],
                    0.5 * p.d[i] + 0.5 * p.d[j],
                ) {
                    c.pairs.push([i as u32, j as u32]);
                }
            }
        }
        for i in 0..p.len() {
            let reach = 0.5 * p.d[i] + skin;
            for w in Wall::ALL {
                if sys.sim_box.distance(w, p.x[i], p.y[i]) < reach + 1e-9 * reach {
                    c.walls.push((i as u32, w));
                }
            }
        }
        if let Some(cr) = &sys.cruiser {
            for i in 0..p.len() {
                let (dx, dy) = (p.x[i] - cr.pos[0], p.y[i] - cr.pos[1]);
                if within(dx, dy, 0.5 * p.d[i] + cr.radius) {
                    c.cruiser.push(i as u32);
                }
            }
        }
        c
    }

    #[test]
    fn amortised_candidates_are_the_skin_rule() {
        skin_rule_holds(None);
        // Refreshed through the integrator's call, the filter on two threads.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| Team::with_helper(|team| skin_rule_holds(Some(team))));
    }

    fn skin_rule_holds(team: Option<&Team>) {
        // A packing that flows (every body moves, as in the settling), a few
        // fast particles (as after an ejection), a moving cruiser, and particles
        // moved by hand: every refresh, whether rapier's broad phase ran or only
        // its pairs were filtered, must give exactly the rule's lists.
        let mut sys = jittered_lattice(900, 7);
        let c = Cruiser::new([-3.0, 1.0], 4.0, [1.0, 0.0], Notch::default());
        let p = &sys.particles;
        let keep: Vec<bool> = (0..p.len())
            .map(|i| (p.x[i] - c.pos[0]).hypot(p.y[i] - c.pos[1]) > 4.0)
            .collect();
        sys.particles.retain(|i| keep[i]);
        sys.cruiser = Some(c);
        let skin = 0.3;
        let mut det = RapierDetector::new(&sys, RapierMode::Amortised { skin });
        let mut cand = Candidates::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let n = sys.particles.len();
        let mut refreshes = 0;
        for step in 0..1500 {
            let p = &mut sys.particles;
            for i in 0..n {
                // A slow flow downwards, jitter, and every 50th particle fast.
                let fast = if i % 50 == 0 { 0.02 } else { 0.0 };
                p.x[i] += fast + 0.002 * (rng.random::<f64>() - 0.5);
                p.y[i] += -0.001 + 0.002 * (rng.random::<f64>() - 0.5);
            }
            let cr = sys.cruiser.as_mut().unwrap();
            cr.pos[0] += 0.001;
            if step == 700 {
                // Moved by hand: ten particles jump across the box.
                for i in 0..10 {
                    sys.particles.x[i * 37] = -sys.particles.x[i * 37];
                }
                det.invalidate();
            }
            let p = &sys.particles;
            let moved = det
                .reference(n)
                .map(|(rx, ry)| Moved::of(&p.x, &p.y, rx, ry));
            let refreshed = match (team, moved) {
                (Some(team), Some(m)) => det.update_moved_on(&sys, &mut cand, m, Some(team)),
                _ => det.update(&sys, &mut cand),
            };
            if refreshed {
                refreshes += 1;
                assert_eq!(cand, rule(&sys, skin), "step {step}");
            }
        }
        let runs = det.broad_phase_runs();
        assert!(refreshes > 20, "{refreshes} refreshes");
        assert!(
            runs > 3 && runs < refreshes,
            "{runs} broad-phase runs in {refreshes} refreshes: both paths must be taken"
        );
        assert_eq!(det.world_builds(), 1);
    }

    #[test]
    fn head_on_pairs_are_caught_in_time() {
        // Where the rule is tight: pairs of particles closing head-on, each the
        // other's partner in `|dx_1| + |dx_2|`, in a sparse box (the broad phase's
        // AABBs hold no extra pairs nearby to hide a late run).
        let skin = 0.3;
        let mut sys = jittered_lattice(64, 2);
        let n = sys.particles.len();
        for i in 0..n {
            sys.particles.x[i] *= 3.0;
            sys.particles.y[i] *= 3.0;
        }
        sys.sim_box = crate::model::walls::SimBox::new(3.0 * sys.sim_box.side);
        let speed = 0.011;
        let mut det = RapierDetector::new(&sys, RapierMode::Amortised { skin });
        let mut cand = Candidates::default();
        let (mut refreshes, mut touching) = (0, 0);
        for step in 0..4000 {
            let p = &mut sys.particles;
            for k in 0..n / 2 {
                // Particle 2k runs at 2k + 1 along x and back, 2k + 1 at 2k.
                let (a, b) = (2 * k, 2 * k + 1);
                let dir = if (step / 900) % 2 == 0 { 1.0 } else { -1.0 };
                let s = (p.x[b] - p.x[a]).signum();
                p.x[a] += dir * s * speed;
                p.x[b] -= dir * s * speed;
                p.y[b] += 0.3 * (p.y[a] - p.y[b]);
            }
            if det.update(&sys, &mut cand) {
                refreshes += 1;
                assert_eq!(cand, rule(&sys, skin), "step {step}");
            }
            touching += cand.pairs.len();
        }
        assert!(refreshes > 50 && touching > 0, "{refreshes} refreshes");
        assert!(det.broad_phase_runs() > 10);
    }
}
