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
//! Each detection copies the positions of `sys` into the bodies
//! ([`RigidBody::set_translation`]: we never step dynamics, so the pose is simply
//! overwritten), then runs rapier's [`CollisionPipeline`] (broad phase + narrow phase
//! with `dt = 0`; it runs with contact recycling disabled, so every manifold's `dist`
//! is fresh) with a prediction distance. A [`PhysicsHooks`] implementation,
//! [`ContactCollector`], sees every manifold in `modify_solver_contacts`, turns each
//! one that has a solver contact (a point closer than the prediction distance) into a
//! [`RapierContact`] and clears rapier's solver contacts. The contacts are collected
//! through a `Mutex<Vec<_>>` (hooks take `&self` and must be `Sync`), then sorted and
//! deduplicated into [`Candidates`] (the cruiser's sub-shape manifolds collapse into
//! one candidate per particle: the shared force loop applies the channel rule itself).
//!
//! Modes ([`RapierMode`]):
//! - [`RapierMode::EveryStep`]: detect at every [`Detector::update`] with a
//!   prediction distance of [`RapierDetector::EVERY_STEP_MARGIN`] (a rounding guard:
//!   rapier's `dist` and our overlap are computed by different arithmetic).
//! - [`RapierMode::Amortised`] (default): detect with prediction distance `skin` and
//!   reuse the candidates until the two largest particle displacements sum past the
//!   skin, `|dx_1| + |dx_2| > skin`, or `|dx_C| + max|dx_i| > skin` (the rule of
//!   [`super::native`] with `2 max|dx_i|` tightened to the two largest: an ejected
//!   particle alone no longer halves the reuse interval), or
//!   [`Detector::invalidate`] was called, or the particle set changed.
//!   This mode takes rapier's **broad-phase pairs** (AABBs grown by the prediction
//!   distance) through the `filter_contact_pair` hook, keeps a particle pair or a
//!   particle-cruiser pair if the centres are within the radii plus the prediction
//!   distance (relative margin 1e-9), and tells rapier to skip the manifolds. That
//!   is a superset of the manifold route's candidates; the lists are sorted and a
//!   non-touching candidate adds `+0.0`, so the forces are bit-identical to the
//!   manifold route, at about a third of its cost per detection (see
//!   [`ContactCollector`]). [`RapierMode::EveryStep`] keeps the manifold route.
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
//!   recycle distance of 0) and never applies to pairs with active hooks anyway.
//!
//! The world is rebuilt from scratch when the particle count or the diameters (a
//! storage permutation), the cruiser's presence or geometry, or the box side change.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use rapier2d_f64::dynamics::{
    IslandManager, MassProperties, RigidBody, RigidBodyBuilder, RigidBodyHandle, RigidBodySet,
};
use rapier2d_f64::geometry::{
    BroadPhaseBvh, Collider, ColliderBuilder, ColliderHandle, ColliderSet, NarrowPhase,
    SharedShape, SolverFlags,
};
use rapier2d_f64::math::{Pose, Vector};
use rapier2d_f64::pipeline::{
    ActiveHooks, CollisionPipeline, ContactModificationContext, PairFilterContext, PhysicsHooks,
};

use super::detector::{Detector, Moved};
use crate::engine::candidates::Candidates;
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

/// The [`PhysicsHooks`] that turns rapier's manifolds into [`RapierContact`]s and
/// clears rapier's solver contacts (so rapier's solver could never act on them).
///
/// In [`RapierMode::Amortised`] it works on rapier's broad-phase pairs instead
/// (`broad_phase_only`): `filter_contact_pair` sees every pair whose AABBs, grown
/// by the prediction distance, overlap, records it (particle pairs and
/// particle-cruiser pairs only if the centres are closer than the radii plus the
/// prediction distance, with a relative margin of 1e-9) and returns `None`, so
/// rapier computes no manifold. That is a superset of the manifold contacts: the
/// force loop evaluates every candidate exactly and a non-touching one adds
/// `+0.0`, and the lists are sorted, so the forces are bit-identical to the
/// manifold route, at a fraction of its cost. Cruiser candidates are then all
/// reported as [`CruiserPart::Body`].
#[derive(Debug, Default)]
pub struct ContactCollector {
    hits: Mutex<Vec<RapierContact>>,
    broad_phase_only: bool,
    prediction: f64,
}

impl PhysicsHooks for ContactCollector {
    fn filter_contact_pair(&self, ctx: &PairFilterContext) -> Option<SolverFlags> {
        if !self.broad_phase_only {
            // Rapier's default: go on to the manifolds.
            return Some(SolverFlags::COMPUTE_RIGID_IMPULSES);
        }
        let (c1, c2) = (&ctx.colliders[ctx.collider1], &ctx.colliders[ctx.collider2]);
        let near = |a: &Collider, b: &Collider, radii: f64| {
            let reach = radii + self.prediction;
            let reach = reach + 1e-9 * reach;
            (a.translation() - b.translation()).length_squared() < reach * reach
        };
        let ball = |c: &Collider| c.shape().as_ball().map_or(0.0, |b| b.radius);
        let contact = match (decode(c1.user_data), decode(c2.user_data)) {
            (Some(Tag::Particle(i)), Some(Tag::Particle(j))) => near(c1, c2, ball(c1) + ball(c2))
                .then_some(RapierContact::Pair(if i < j { [i, j] } else { [j, i] })),
            (Some(Tag::Particle(i)), Some(Tag::Wall(w)))
            | (Some(Tag::Wall(w)), Some(Tag::Particle(i))) => Some(RapierContact::Wall(i, w)),
            (Some(Tag::Particle(i)), Some(Tag::Cruiser))
            | (Some(Tag::Cruiser), Some(Tag::Particle(i))) => {
                let (pc, cc) = if matches!(decode(c1.user_data), Some(Tag::Cruiser)) {
                    (c2, c1)
                } else {
                    (c1, c2)
                };
                // Sub-shape 0 of the compound is the body ball; the indentation's
                // walls lie inside it.
                let r = cc
                    .shape()
                    .as_compound()
                    .and_then(|k| k.shapes().first())
                    .and_then(|(_, s)| s.as_ball())
                    .map_or(f64::INFINITY, |b| b.radius);
                near(pc, cc, ball(pc) + r).then_some(RapierContact::Cruiser {
                    particle: i,
                    part: CruiserPart::Body,
                })
            }
            _ => None,
        };
        if let Some(c) = contact {
            self.hits.lock().unwrap().push(c);
        }
        None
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
    raw: Vec<RapierContact>,
    ref_x: Vec<f64>,
    ref_y: Vec<f64>,
    ref_c: [f64; 2],
    valid: bool,
    detections: u64,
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
            .field("world_builds", &self.world_builds)
            .finish()
    }
}

impl RapierDetector {
    /// Prediction distance of [`RapierMode::EveryStep`]: a guard against rounding
    /// between rapier's `dist` and our overlap (a candidate that is not touching adds
    /// nothing, so any positive margin is exact).
    pub const EVERY_STEP_MARGIN: f64 = 1e-9;

    /// Skin (prediction distance) at which [`RapierMode::Amortised`] is fastest on
    /// the paper's packing after an ejection (`cruiser bench`): rapier's cost is per
    /// detection and grows slowly with the prediction distance, so it wants about
    /// twice the native optimum ([`super::native::VerletList::DEFAULT_SKIN`]). Any
    /// skin gives bit-identical trajectories with this backend (sorted candidate
    /// lists, supersets of the contacts).
    pub const TUNED_SKIN: f64 = 0.6;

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
            raw: Vec::new(),
            ref_x: Vec::new(),
            ref_y: Vec::new(),
            ref_c: [0.0; 2],
            valid: false,
            detections: 0,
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

    /// The contacts of the last detection, one per rapier manifold with a solver
    /// contact (the cruiser may appear once per sub-shape), sorted.
    pub fn raw_contacts(&self) -> &[RapierContact] {
        &self.raw
    }

    /// How many times the rapier world was built (1 + rebuilds for particle-set changes).
    pub fn world_builds(&self) -> u64 {
        self.world_builds
    }

    fn prediction(&self) -> f64 {
        match self.mode {
            RapierMode::EveryStep => Self::EVERY_STEP_MARGIN,
            RapierMode::Amortised { skin } => skin,
        }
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

    fn detect(&mut self, sys: &System, cand: &mut Candidates) {
        if !self.world.key.matches(sys) {
            self.world = World::build(sys, self.cruiser_rotates);
            self.world_builds += 1;
        }
        self.world.sync(sys);
        let prediction = self.prediction();
        self.hooks.broad_phase_only = matches!(self.mode, RapierMode::Amortised { .. });
        self.hooks.prediction = prediction;
        self.world.detect(prediction, &self.hooks);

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
            self.detect(sys, cand);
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

    fn update_moved(&mut self, sys: &System, cand: &mut Candidates, moved: Moved) -> bool {
        let again = match self.mode {
            RapierMode::Amortised { skin }
                if self.valid && self.ref_x.len() == sys.particles.len() =>
            {
                self.moved_too_far(sys, skin, moved)
            }
            _ => return self.update(sys, cand),
        };
        if again {
            self.detect(sys, cand);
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
