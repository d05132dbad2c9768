//! The friction pass of a step: rotation and per-contact tangential history
//! (frictional scenes only; `None` at `mu = 0`).
//!
//! The law itself, and its parameters, are [`crate::model::friction`]. The
//! tangential forces are added on top of the frictionless force pass, in a second
//! pass over the same candidates with the same geometry.

use crate::engine::candidates::Candidates;
use crate::engine::forces::LawContext;
use crate::model::contact_history::History;
use crate::model::friction::{
    cundall_strack, stored_history_force, ContactCount, ContactCounts, Convention, FrictionModel,
    FrictionParams, NormalContact,
};
use crate::model::system::System;

/// Rotation and tangential history of a frictional scene.
///
/// Tangential forces are added on top of the frictionless force pass (which
/// computes the normal forces and energies unchanged), in a second pass over the
/// same candidates with the same geometry.
#[derive(Debug, Clone, Default)]
pub struct FrictionState {
    /// The parameters.
    pub model: FrictionModel,
    /// Particle angular velocities.
    pub omega: Vec<f64>,
    /// Particle torques from the last force evaluation.
    pub torque: Vec<f64>,
    inv_inertia: Vec<f64>,
    /// Cruiser angular velocity (stays 0 unless it rotates).
    pub cruiser_omega: f64,
    /// Torque on the cruiser from the last force evaluation.
    pub cruiser_torque: f64,
    cruiser_inv_inertia: f64,
    pairs: History,
    walls: History,
    /// Four slots per cruiser candidate: body, then the three notch walls.
    cruiser: History,
    /// Tangential spring energy `sum k_t |xi|^2 / 2` at the last evaluation.
    pub spring_energy: f64,
    /// Touching and sliding contacts at the last advancing evaluation (the last
    /// step's force pass).
    pub counts: ContactCounts,
}

impl FrictionState {
    /// State for `sys`: particles at rest, disc moment of inertia `m d^2 / 8`;
    /// the cruiser's `m_C R^2 / 2` when it rotates.
    pub fn new(model: FrictionModel, sys: &System) -> Self {
        let p = &sys.particles;
        let mut s = Self {
            model,
            omega: vec![0.0; p.len()],
            torque: vec![0.0; p.len()],
            inv_inertia: (0..p.len())
                .map(|i| 8.0 / (p.m[i] * p.d[i] * p.d[i]))
                .collect(),
            ..Default::default()
        };
        if let (Some(c), true) = (&sys.cruiser, model.cruiser_rotates) {
            s.cruiser_inv_inertia = 2.0 / (c.mass * c.radius * c.radius);
        }
        s
    }

    /// Follow a reorder of the particle storage (new slot `k` holds old `order[k]`).
    pub fn permute(&mut self, order: &[usize]) {
        for v in [&mut self.omega, &mut self.torque, &mut self.inv_inertia] {
            *v = order.iter().map(|&i| v[i]).collect();
        }
    }

    /// Particle moment of inertia.
    pub fn inertia(&self, i: usize) -> f64 {
        1.0 / self.inv_inertia[i]
    }

    /// Carry every contact's history to its slot in freshly rebuilt candidates.
    pub fn remap(&mut self, sys: &System, cand: &Candidates) {
        let id = &sys.particles.id;
        self.pairs.remap(
            cand.pairs
                .iter()
                .map(|&[i, j]| (id[i as usize], id[j as usize])),
        );
        self.walls.remap(
            cand.walls
                .iter()
                .map(|&(i, w)| History::wall_key(id[i as usize], w as u8)),
        );
        self.cruiser.remap(
            cand.cruiser.iter().flat_map(|&i| {
                (0..4u8).map(move |part| History::cruiser_key(id[i as usize], part))
            }),
        );
    }

    /// Half kick of the angular velocities.
    pub fn half_kick(&mut self, dt: f64) {
        let h = 0.5 * dt;
        for i in 0..self.omega.len() {
            self.omega[i] += h * self.torque[i] * self.inv_inertia[i];
        }
        self.cruiser_omega += h * self.cruiser_torque * self.cruiser_inv_inertia;
    }

    /// Turn a rotating cruiser's heading by `omega_C dt`.
    pub fn drift(&self, sys: &mut System, dt: f64) {
        if let Some(c) = &mut sys.cruiser {
            if self.cruiser_inv_inertia > 0.0 && self.cruiser_omega != 0.0 && !c.fixed {
                let (s, co) = (self.cruiser_omega * dt).sin_cos();
                let e = c.heading;
                c.heading = [co * e[0] - s * e[1], s * e[0] + co * e[1]];
            }
        }
    }

    /// Add the tangential forces (and torques) of every touching candidate to
    /// `fx, fy, fc`. `advance`: integrate the histories (once per time step);
    /// otherwise evaluate from them without changing them.
    #[allow(clippy::too_many_arguments)]
    pub fn add_tangential(
        &mut self,
        sys: &System,
        cand: &Candidates,
        ctx: &LawContext,
        dt: f64,
        advance: bool,
        fx: &mut [f64],
        fy: &mut [f64],
        fc: &mut [f64; 2],
    ) {
        let p = &sys.particles;
        let (x, y, vx, vy, d) = (&p.x, &p.y, &p.vx, &p.vy, &p.d);
        self.torque.iter_mut().for_each(|t| *t = 0.0);
        self.cruiser_torque = 0.0;
        let mut energy = 0.0;
        let model = self.model;
        let lammps = model.convention == Convention::Lammps;
        let omega = &self.omega;
        let torque = &mut self.torque;
        let mut counts = ContactCounts::default();
        // Apply one tangential evaluation: returns the force on i.
        let mut apply = |hist: &mut [f64; 2],
                         c: NormalContact,
                         v_t: [f64; 2],
                         fp: &FrictionParams,
                         count: &mut ContactCount|
         -> [f64; 2] {
            let t = if advance {
                cundall_strack(*hist, &c, v_t, dt, fp)
            } else {
                stored_history_force(*hist, &c, v_t, fp, lammps)
            };
            energy += 0.5 * fp.kt_ratio * c.k_n * (t.xi[0] * t.xi[0] + t.xi[1] * t.xi[1]);
            if advance {
                *hist = t.xi;
                count.touching += 1;
                count.sliding += usize::from(t.sliding);
            }
            t.f
        };
        let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
        let tangential = |v: [f64; 2], n: [f64; 2]| {
            let vn = v[0] * n[0] + v[1] * n[1];
            ([v[0] - vn * n[0], v[1] - vn * n[1]], vn)
        };

        if model.pair.mu > 0.0 {
            for (k, &[i, j]) in cand.pairs.iter().enumerate() {
                let (i, j) = (i as usize, j as usize);
                let dij = 0.5 * (d[i] + d[j]);
                let r = [x[i] - x[j], y[i] - y[j]];
                let rr = r[0].hypot(r[1]);
                let delta = dij - rr;
                if delta <= 0.0 {
                    self.pairs.xi[k] = [0.0; 2];
                    continue;
                }
                let n = if rr > 0.0 {
                    [r[0] / rr, r[1] / rr]
                } else {
                    [1.0, 0.0]
                };
                // Torque arms: centre to contact. Velocity arms: the same, or
                // LAMMPS's radii.
                let (ai, aj) = (0.5 * d[i] - 0.5 * delta, 0.5 * d[j] - 0.5 * delta);
                let (vi, vj) = if lammps {
                    (0.5 * d[i], 0.5 * d[j])
                } else {
                    (ai, aj)
                };
                let t_hat = [-n[1], n[0]];
                let w = vi * omega[i] + vj * omega[j];
                let v = [vx[i] - vx[j] - w * t_hat[0], vy[i] - vy[j] - w * t_hat[1]];
                let (v_t, vn) = tangential(v, n);
                let k_n = ctx.eps / (dij * dij);
                let f_n = (k_n * delta - ctx.b * vn).abs();
                let f = apply(
                    &mut self.pairs.xi[k],
                    NormalContact {
                        n,
                        k_n,
                        gamma_n: ctx.b,
                        f_n,
                    },
                    v_t,
                    &model.pair,
                    &mut counts.pair,
                );
                fx[i] += f[0];
                fy[i] += f[1];
                fx[j] -= f[0];
                fy[j] -= f[1];
                let tq = cross(n, f);
                torque[i] -= ai * tq;
                torque[j] -= aj * tq;
            }
        }

        if model.wall.mu > 0.0 {
            for (k, &(i, wall)) in cand.walls.iter().enumerate() {
                let i = i as usize;
                let h = sys.sim_box.distance(wall, x[i], y[i]);
                let delta = d[i] - 2.0 * h;
                if delta <= 0.0 {
                    self.walls.xi[k] = [0.0; 2];
                    continue;
                }
                let n = wall.inward_normal();
                // Lever arm (velocity and torque): centre to the wall, or LAMMPS's
                // radius.
                let a = if lammps { 0.5 * d[i] } else { h.max(0.0) };
                let t_hat = [-n[1], n[0]];
                let v = [
                    vx[i] - a * omega[i] * t_hat[0],
                    vy[i] - a * omega[i] * t_hat[1],
                ];
                let (v_t, _) = tangential(v, n);
                let k_n = 2.0 * ctx.eps_wall / (d[i] * d[i]);
                let f_n = ctx.eps_wall / (d[i] * d[i]) * delta;
                let f = apply(
                    &mut self.walls.xi[k],
                    NormalContact {
                        n,
                        k_n,
                        gamma_n: 0.0,
                        f_n,
                    },
                    v_t,
                    &model.wall,
                    &mut counts.wall,
                );
                fx[i] += f[0];
                fy[i] += f[1];
                torque[i] -= a * cross(n, f);
            }
        }

        if let Some(c) = &sys.cruiser {
            if model.cruiser.mu > 0.0 || model.notch.mu > 0.0 {
                let segs = c.notch_segments();
                let wc = self.cruiser_omega;
                for (k, &i) in cand.cruiser.iter().enumerate() {
                    let i = i as usize;
                    let pos = [x[i], y[i]];
                    let slots = &mut self.cruiser.xi[4 * k..4 * k + 4];
                    // The same channel rule as the normal force.
                    let in_channel = c.in_channel(pos);
                    // Body.
                    let r = [pos[0] - c.pos[0], pos[1] - c.pos[1]];
                    let rr = r[0].hypot(r[1]);
                    let dic = 0.5 * d[i] + c.radius;
                    let delta = dic - rr;
                    if in_channel || delta <= 0.0 || model.cruiser.mu == 0.0 {
                        slots[0] = [0.0; 2];
                    } else {
                        let n = if rr > 0.0 {
                            [r[0] / rr, r[1] / rr]
                        } else {
                            [-c.heading[0], -c.heading[1]]
                        };
                        let (ai, ac) = (0.5 * d[i] - 0.5 * delta, c.radius - 0.5 * delta);
                        let (vi, vc) = if lammps {
                            (0.5 * d[i], c.radius)
                        } else {
                            (ai, ac)
                        };
                        let t_hat = [-n[1], n[0]];
                        let w = vi * omega[i] + vc * wc;
                        let v = [
                            vx[i] - c.vel[0] - w * t_hat[0],
                            vy[i] - c.vel[1] - w * t_hat[1],
                        ];
                        let (v_t, _) = tangential(v, n);
                        let k_n = ctx.eps / (dic * dic);
                        let f = apply(
                            &mut slots[0],
                            NormalContact {
                                n,
                                k_n,
                                gamma_n: 0.0,
                                f_n: k_n * delta,
                            },
                            v_t,
                            &model.cruiser,
                            &mut counts.cruiser,
                        );
                        fx[i] += f[0];
                        fy[i] += f[1];
                        fc[0] -= f[0];
                        fc[1] -= f[1];
                        let tq = cross(n, f);
                        torque[i] -= ai * tq;
                        self.cruiser_torque -= ac * tq;
                    }
                    // Notch walls.
                    for (s_idx, seg) in segs.iter().enumerate() {
                        let slot = &mut slots[1 + s_idx];
                        let off = seg.offset_to(pos);
                        let h = off[0].hypot(off[1]);
                        let delta = d[i] - 2.0 * h;
                        if !in_channel || delta <= 0.0 || model.notch.mu == 0.0 {
                            *slot = [0.0; 2];
                            continue;
                        }
                        let n = if h > 0.0 {
                            [off[0] / h, off[1] / h]
                        } else {
                            seg.normal
                        };
                        let q = [pos[0] - off[0], pos[1] - off[1]];
                        let rc = [q[0] - c.pos[0], q[1] - c.pos[1]];
                        let t_hat = [-n[1], n[0]];
                        let vcp = [c.vel[0] - wc * rc[1], c.vel[1] + wc * rc[0]];
                        let v = [
                            vx[i] - vcp[0] - h * omega[i] * t_hat[0],
                            vy[i] - vcp[1] - h * omega[i] * t_hat[1],
                        ];
                        let (v_t, vn) = tangential(v, n);
                        let k_n = 2.0 * ctx.eps_wall / (d[i] * d[i]);
                        let f_n = (ctx.eps_wall / (d[i] * d[i]) * delta - ctx.b_notch * vn).abs();
                        let f = apply(
                            slot,
                            NormalContact {
                                n,
                                k_n,
                                gamma_n: ctx.b_notch,
                                f_n,
                            },
                            v_t,
                            &model.notch,
                            &mut counts.notch,
                        );
                        fx[i] += f[0];
                        fy[i] += f[1];
                        fc[0] -= f[0];
                        fc[1] -= f[1];
                        torque[i] -= h * cross(n, f);
                        self.cruiser_torque += cross(rc, [-f[0], -f[1]]);
                    }
                }
            }
        }
        self.spring_energy = energy;
        if advance {
            self.counts = counts;
        }
    }

    /// Rotational kinetic energy of particles and cruiser.
    pub fn rotational_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.omega.len() {
            e += 0.5 * self.omega[i] * self.omega[i] / self.inv_inertia[i];
        }
        if self.cruiser_inv_inertia > 0.0 {
            e += 0.5 * self.cruiser_omega * self.cruiser_omega / self.cruiser_inv_inertia;
        }
        e
    }
}

impl FrictionState {
    /// The spins and tangential histories as CSV (`kind,a,b,x,y`), keyed by ids,
    /// so a run can carry them across ejections and resume from disk with the
    /// same result. Floats round-trip bit for bit.
    pub fn to_csv(&self, sys: &System) -> String {
        use std::fmt::Write as _;
        let mut s = String::from("# friction-state 1\nkind,a,b,x,y\n");
        for (i, w) in self.omega.iter().enumerate() {
            let _ = writeln!(s, "omega,{},0,{w},0", sys.particles.id[i]);
        }
        let _ = writeln!(s, "cruiser_omega,0,0,{},0", self.cruiser_omega);
        for (kind, h) in [
            ("pair", &self.pairs),
            ("wall", &self.walls),
            ("cruiser", &self.cruiser),
        ] {
            for (k, xi) in h.keys.iter().zip(&h.xi) {
                if xi[0] != 0.0 || xi[1] != 0.0 {
                    let _ = writeln!(s, "{kind},{},{},{},{}", k.0, k.1, xi[0], xi[1]);
                }
            }
        }
        s
    }

    /// Restore what [`FrictionState::to_csv`] wrote onto the current particles
    /// (matched by id) and candidates (matched by contact key).
    pub fn load_csv(&mut self, text: &str, sys: &System, cand: &Candidates) -> Result<(), String> {
        let slot: std::collections::HashMap<u64, usize> = sys
            .particles
            .id
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, i))
            .collect();
        let mut saved: [History; 3] = Default::default();
        for (ln, line) in text.lines().enumerate() {
            if line.starts_with('#') || line.starts_with("kind,") || line.trim().is_empty() {
                continue;
            }
            let f: Vec<&str> = line.split(',').collect();
            let bad = || format!("friction state line {}: `{line}`", ln + 1);
            if f.len() != 5 {
                return Err(bad());
            }
            let a: u64 = f[1].parse().map_err(|_| bad())?;
            let b: u64 = f[2].parse().map_err(|_| bad())?;
            let x: f64 = f[3].parse().map_err(|_| bad())?;
            let y: f64 = f[4].parse().map_err(|_| bad())?;
            if !(x.is_finite() && y.is_finite()) {
                return Err(bad());
            }
            match f[0] {
                "omega" => {
                    if let Some(&i) = slot.get(&a) {
                        self.omega[i] = x;
                    }
                }
                "cruiser_omega" => self.cruiser_omega = x,
                "pair" | "wall" | "cruiser" => {
                    let h = &mut saved[match f[0] {
                        "pair" => 0,
                        "wall" => 1,
                        _ => 2,
                    }];
                    h.keys.push((a, b));
                    h.xi.push([x, y]);
                }
                _ => return Err(bad()),
            }
        }
        let [p, w, c] = saved;
        self.pairs = p;
        self.walls = w;
        self.cruiser = c;
        self.remap(sys, cand);
        Ok(())
    }
}
