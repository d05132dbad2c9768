//! The law loop: every contact candidate evaluated with the laws of
//! [`crate::model::contact_laws`] from the exact current geometry, fed to a
//! [`ForceSink`]. This is the reference every faster path is tested against.

use crate::engine::candidates::Candidates;
use crate::model::contact_laws::{self, LawOut};
use crate::model::cruiser::{Cruiser, Segment, Segments};
use crate::model::indentation::Indentation;
use crate::model::params::{BodyStiffness, ModelParams, NotchRule};
use crate::model::system::System;

/// Potential-energy terms of MODEL.md plus kinetic energy.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energies {
    /// Kinetic energy of particles and cruiser.
    pub kinetic: f64,
    /// `V_pair`: particle-particle springs.
    pub pair: f64,
    /// `V_wall`: particle-box wall springs.
    pub wall: f64,
    /// `V_cruiser`: particle-cruiser body springs.
    pub cruiser: f64,
    /// `V_notch`: particle-notch wall springs.
    pub notch: f64,
    /// `V_G`: gravity, measured from the floor.
    pub gravity: f64,
    /// Tangential (friction) springs; 0 in frictionless scenes.
    pub tangential: f64,
}

impl Energies {
    /// All springs: `V_pair + V_wall + V_cruiser + V_notch` (+ tangential springs).
    pub fn elastic(&self) -> f64 {
        self.pair + self.wall + self.cruiser + self.notch + self.tangential
    }
    /// `V_tot = V_elastic + V_G`, the relaxation criterion's energy.
    pub fn potential(&self) -> f64 {
        self.elastic() + self.gravity
    }
    /// Kinetic plus potential.
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential()
    }
}

/// Per-step constants, computed once from the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawContext {
    /// `eps`.
    pub eps: f64,
    /// `eps_W`.
    pub eps_wall: f64,
    /// `b`.
    pub b: f64,
    /// `b_C`.
    pub b_notch: f64,
    /// `g` (0 means no gravity term at all).
    pub g: f64,
    /// `(sin, cos)` of a tilted gravity (`None`: along `-y`).
    pub tilt: Option<[f64; 2]>,
    /// Wall potential factor (1/4 or 1/2).
    pub wall_energy_factor: f64,
    /// The notch rule.
    pub notch_rule: NotchRule,
    /// The body spring's stiffness rule.
    pub body_stiffness: BodyStiffness,
}

impl LawContext {
    /// Constants of `model`.
    pub fn new(model: &ModelParams) -> Self {
        Self {
            eps: model.eps,
            eps_wall: model.eps_wall(),
            b: model.damping,
            b_notch: model.notch_damping(),
            g: model.gravity,
            tilt: model.gravity_tilt_sin_cos(),
            wall_energy_factor: model.wall_energy_factor(),
            notch_rule: model.notch_rule,
            body_stiffness: model.body_stiffness,
        }
    }
}

/// Receives every evaluated term. `ENERGY = false` lets the compiler drop the
/// energy bookkeeping from the integrator's loop.
pub trait ForceSink {
    /// Whether energies are wanted.
    const ENERGY: bool;
    /// A particle pair: `o.f` acts on `i`, `-o.f` on `j`.
    fn pair(&mut self, i: usize, j: usize, o: &LawOut);
    /// A box wall on `i`.
    fn wall(&mut self, i: usize, o: &LawOut);
    /// The cruiser body on `i` (`-o.f` on the cruiser).
    fn body(&mut self, i: usize, o: &LawOut);
    /// A notch wall on `i` (`-o.f` on the cruiser).
    fn notch(&mut self, i: usize, o: &LawOut);
    /// Gravity on particle `i`.
    fn gravity(&mut self, i: usize, o: &LawOut);
    /// Gravity on the cruiser.
    fn cruiser_gravity(&mut self, o: &LawOut);
    /// Whether the sink takes particle `i`'s wall terms (`false` skips their
    /// laws: a thread of a split pass takes only its own particles').
    #[inline(always)]
    fn wants_wall(&self, i: usize) -> bool {
        let _ = i;
        true
    }
    /// Whether the sink takes particle `i`'s cruiser terms.
    #[inline(always)]
    fn wants_cruiser(&self, i: usize) -> bool {
        let _ = i;
        true
    }
}

/// Evaluate every law on the candidates, feeding `sink`. Order: gravity, pairs,
/// walls, cruiser (a fixed order, so a run is bit-reproducible).
pub fn accumulate<S: ForceSink>(sys: &System, cand: &Candidates, ctx: &LawContext, sink: &mut S) {
    let p = &sys.particles;
    let (x, y, vx, vy, d) = (&p.x[..], &p.y[..], &p.vx[..], &p.vy[..], &p.d[..]);
    let half = sys.sim_box.half();

    if ctx.g != 0.0 {
        match ctx.tilt {
            None => {
                for (i, (&m, &yi)) in p.m.iter().zip(y).enumerate() {
                    sink.gravity(i, &contact_laws::gravity(m, yi, ctx.g, half));
                }
                if let Some(c) = &sys.cruiser {
                    sink.cruiser_gravity(&contact_laws::gravity(c.mass, c.pos[1], ctx.g, half));
                }
            }
            Some(sc) => {
                for i in 0..p.len() {
                    let o = contact_laws::gravity_tilted(p.m[i], x[i], y[i], ctx.g, sc, half);
                    sink.gravity(i, &o);
                }
                if let Some(c) = &sys.cruiser {
                    let o =
                        contact_laws::gravity_tilted(c.mass, c.pos[0], c.pos[1], ctx.g, sc, half);
                    sink.cruiser_gravity(&o);
                }
            }
        }
    }

    for &[i, j] in &cand.pairs {
        let (i, j) = (i as usize, j as usize);
        let dij = 0.5 * (d[i] + d[j]);
        let o = contact_laws::pair(
            [x[i] - x[j], y[i] - y[j]],
            [vx[i] - vx[j], vy[i] - vy[j]],
            dij,
            ctx.eps,
            ctx.b,
        );
        if o.overlap > 0.0 {
            sink.pair(i, j, &o);
        }
    }

    walls_and_cruiser(sys, cand, ctx, sink);
}

/// The wall and cruiser terms of [`accumulate`] (the last two of its four stages).
pub(super) fn walls_and_cruiser<S: ForceSink>(
    sys: &System,
    cand: &Candidates,
    ctx: &LawContext,
    sink: &mut S,
) {
    let p = &sys.particles;
    let (x, y, d) = (&p.x[..], &p.y[..], &p.d[..]);
    for &(i, w) in &cand.walls {
        let i = i as usize;
        if !sink.wants_wall(i) {
            continue;
        }
        let h = sys.sim_box.distance(w, x[i], y[i]);
        let o = contact_laws::wall(
            h,
            w.inward_normal(),
            d[i],
            ctx.eps_wall,
            ctx.wall_energy_factor,
        );
        if o.overlap > 0.0 {
            sink.wall(i, &o);
        }
    }

    if let Some(c) = &sys.cruiser {
        cruiser_contacts(c, sys, cand, ctx, sink);
    }
}

/// Particle-cruiser contacts, by the scene's notch rule ([`NotchRule`]):
/// MODEL.md's channel partition (a centre in the notch channel feels the notch
/// walls, any other centre the circular body) or the continuous rule, for the
/// cruiser's indentation of any shape.
fn cruiser_contacts<S: ForceSink>(
    c: &Cruiser,
    sys: &System,
    cand: &Candidates,
    ctx: &LawContext,
    sink: &mut S,
) {
    if ctx.notch_rule == NotchRule::Channel && ctx.body_stiffness == BodyStiffness::PairMean {
        // MODEL.md's laws, written out: the loop every default run takes, with
        // the rectangle's own channel test and walls (the arithmetic of before).
        match &c.indentation {
            Indentation::Rectangle => {
                let segs = c.rectangle_segments();
                channel_partition(
                    c,
                    &segs,
                    |pos| c.in_rectangle_channel(pos),
                    sys,
                    cand,
                    ctx,
                    sink,
                );
            }
            Indentation::Polygon(_) => {
                let segs = c.notch_segments();
                channel_partition(c, &segs, |pos| c.in_channel(pos), sys, cand, ctx, sink);
            }
        }
        return;
    }
    let p = &sys.particles;
    let segs = c.notch_segments();
    for &i in &cand.cruiser {
        let i = i as usize;
        if !sink.wants_cruiser(i) {
            continue;
        }
        let pos = [p.x[i], p.y[i]];
        let region = cruiser_region(c, pos, ctx.notch_rule);
        cruiser_particle(
            c,
            &segs,
            i,
            pos,
            [p.vx[i], p.vy[i]],
            p.d[i],
            ctx,
            region,
            sink,
        );
    }
}

/// The notch walls as the force loop visits them: each wall's acting segment and
/// the offset from its nearest point to a centre.
trait Walls {
    /// Call `f` once per wall.
    fn each(&self, p: [f64; 2], f: impl FnMut(&Segment, [f64; 2]));
}

/// The rectangle's three walls, each on its own (MODEL.md).
impl Walls for [Segment; 3] {
    #[inline(always)]
    fn each(&self, p: [f64; 2], mut f: impl FnMut(&Segment, [f64; 2])) {
        for s in self {
            f(s, s.offset_to(p));
        }
    }
}

/// Any indentation's walls, a smooth chain acting through its nearest segment.
impl Walls for Segments {
    #[inline(always)]
    fn each(&self, p: [f64; 2], f: impl FnMut(&Segment, [f64; 2])) {
        self.for_each_wall(p, f);
    }
}

/// MODEL.md's channel partition with its own stiffness: a centre for which
/// `in_channel` holds feels the walls `segs`, any other the body spring.
#[inline(always)]
fn channel_partition<S: ForceSink>(
    c: &Cruiser,
    segs: &impl Walls,
    in_channel: impl Fn([f64; 2]) -> bool,
    sys: &System,
    cand: &Candidates,
    ctx: &LawContext,
    sink: &mut S,
) {
    let p = &sys.particles;
    for &i in &cand.cruiser {
        let i = i as usize;
        if !sink.wants_cruiser(i) {
            continue;
        }
        let pos = [p.x[i], p.y[i]];
        if in_channel(pos) {
            let v_ic = [p.vx[i] - c.vel[0], p.vy[i] - c.vel[1]];
            segs.each(pos, |s, offset| {
                let o = contact_laws::notch_wall(
                    offset,
                    s.normal,
                    v_ic,
                    p.d[i],
                    ctx.eps_wall,
                    ctx.b_notch,
                    ctx.wall_energy_factor,
                );
                if o.overlap > 0.0 {
                    sink.notch(i, &o);
                }
            });
        } else {
            let o = contact_laws::cruiser_body(
                [pos[0] - c.pos[0], pos[1] - c.pos[1]],
                p.d[i],
                c.radius,
                c.heading,
                ctx.eps,
            );
            if o.overlap > 0.0 {
                sink.body(i, &o);
            }
        }
    }
}

/// Which side of the notch rule's boundary a centre is on: in the channel
/// (MODEL.md's partition; for a shaped indentation its region), or outside the
/// body material (the continuous rule).
/// The laws a particle feels switch only when this changes.
#[inline]
pub fn cruiser_region(c: &Cruiser, pos: [f64; 2], rule: NotchRule) -> bool {
    match rule {
        NotchRule::Channel => c.in_channel(pos),
        NotchRule::Continuous => !c.in_body_material(pos),
    }
}

/// The body spring's stiffness for a disc of diameter `d`.
#[inline]
fn body_k(c: &Cruiser, d: f64, ctx: &LawContext) -> f64 {
    match ctx.body_stiffness {
        BodyStiffness::PairMean => {
            let dic = 0.5 * d + c.radius;
            ctx.eps / (dic * dic)
        }
        BodyStiffness::Grain => ctx.eps / (d * d),
    }
}

/// The cruiser's terms on particle `i` (centre `pos`, velocity `vel`, diameter
/// `d`) in the given `region` of the notch rule ([`cruiser_region`]).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn cruiser_particle<S: ForceSink>(
    c: &Cruiser,
    segs: &Segments,
    i: usize,
    pos: [f64; 2],
    vel: [f64; 2],
    d: f64,
    ctx: &LawContext,
    region: bool,
    sink: &mut S,
) {
    let walls = |sink: &mut S| {
        let v_ic = [vel[0] - c.vel[0], vel[1] - c.vel[1]];
        segs.for_each_wall(pos, |s, offset| {
            let o = contact_laws::notch_wall(
                offset,
                s.normal,
                v_ic,
                d,
                ctx.eps_wall,
                ctx.b_notch,
                ctx.wall_energy_factor,
            );
            if o.overlap > 0.0 {
                sink.notch(i, &o);
            }
        });
    };
    let ric = [pos[0] - c.pos[0], pos[1] - c.pos[1]];
    match ctx.notch_rule {
        NotchRule::Channel => {
            if region {
                walls(sink);
            } else {
                let o = match ctx.body_stiffness {
                    // MODEL.md's law, arithmetic unchanged.
                    BodyStiffness::PairMean => {
                        contact_laws::cruiser_body(ric, d, c.radius, c.heading, ctx.eps)
                    }
                    BodyStiffness::Grain => {
                        contact_laws::cruiser_body_k(ric, d, c.radius, c.heading, body_k(c, d, ctx))
                    }
                };
                if o.overlap > 0.0 {
                    sink.body(i, &o);
                }
            }
        }
        NotchRule::Continuous => {
            walls(sink);
            let k = body_k(c, d, ctx);
            let o = if region {
                let (offset, radial) = c.rim_offset(pos);
                contact_laws::cruiser_rim(offset, radial, d, k, 0.5 * d + c.radius)
            } else {
                contact_laws::cruiser_body_k(ric, d, c.radius, c.heading, k)
            };
            if o.overlap > 0.0 {
                sink.body(i, &o);
            }
        }
    }
}

/// The cruiser's potential energy on one particle in a given region of the notch
/// rule: what the energy budget compares when a centre changes region.
pub fn cruiser_energy(c: &Cruiser, pos: [f64; 2], d: f64, ctx: &LawContext, region: bool) -> f64 {
    struct Energy(f64);
    impl ForceSink for Energy {
        const ENERGY: bool = true;
        fn pair(&mut self, _: usize, _: usize, _: &LawOut) {}
        fn wall(&mut self, _: usize, _: &LawOut) {}
        fn body(&mut self, _: usize, o: &LawOut) {
            self.0 += o.v;
        }
        fn notch(&mut self, _: usize, o: &LawOut) {
            self.0 += o.v;
        }
        fn gravity(&mut self, _: usize, _: &LawOut) {}
        fn cruiser_gravity(&mut self, _: &LawOut) {}
    }
    let mut e = Energy(0.0);
    let segs = c.notch_segments();
    cruiser_particle(c, &segs, 0, pos, c.vel, d, ctx, region, &mut e);
    e.0
}

/// The cruiser's force (body and notch springs and dashpots) on one particle of
/// diameter `d` at `pos` moving at `vel`, in a given region of the notch rule:
/// the force that goes with [`cruiser_energy`].
pub fn cruiser_force(
    c: &Cruiser,
    pos: [f64; 2],
    vel: [f64; 2],
    d: f64,
    ctx: &LawContext,
    region: bool,
) -> [f64; 2] {
    struct Force([f64; 2]);
    impl ForceSink for Force {
        const ENERGY: bool = false;
        fn pair(&mut self, _: usize, _: usize, _: &LawOut) {}
        fn wall(&mut self, _: usize, _: &LawOut) {}
        fn body(&mut self, _: usize, o: &LawOut) {
            self.0[0] += o.f[0];
            self.0[1] += o.f[1];
        }
        fn notch(&mut self, i: usize, o: &LawOut) {
            self.body(i, o)
        }
        fn gravity(&mut self, _: usize, _: &LawOut) {}
        fn cruiser_gravity(&mut self, _: &LawOut) {}
    }
    let mut f = Force([0.0; 2]);
    let segs = c.notch_segments();
    cruiser_particle(c, &segs, 0, pos, vel, d, ctx, region, &mut f);
    f.0
}
