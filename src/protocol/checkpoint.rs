//! Checkpoints of the settling under gravity (protocol step 4): a killed
//! preparation resumes from the last one with a bit-identical result.
//!
//! What a bit-identical continuation needs, beyond the positions and velocities:
//! - the forces of the last step: they were computed with the half-step
//!   velocities (damping), so re-evaluating them at the full-step velocities of
//!   the checkpoint would change them;
//! - the contact candidates in their order (the force sums follow it). The native
//!   cell list orders them by the cells at its last rebuild, so the checkpoint
//!   stores the positions of that rebuild ([`Simulation::detection_reference`]);
//!   a detector built afresh there lists the same candidates and rebuilds at the
//!   same later steps (rapier sorts its lists, so it would not need this);
//! - the relaxation criterion's state ([`RelaxProgress`]) and the step count;
//! - frictional scenes: spins, tangential histories and the last torques.
//!
//! The file (`prepared/config_KKK.checkpoint`) is text, floats in Rust's
//! shortest round-trip form, particles in storage order (which the cell list's
//! order depends on), and ends with an `# end` line. It is written atomically.

use super::fire::FireReport;
use super::relax::RelaxProgress;
use crate::engine::simulation::Simulation;
use crate::model::cruiser::{Cruiser, Notch};
use crate::model::indentation::Shape;
use crate::model::particles::Particles;
use crate::model::system::System;
use crate::model::walls::SimBox;
use std::fmt::Write as _;
use std::path::Path;

/// First line of a checkpoint file.
pub const MAGIC: &str = "# cruiser-checkpoint 1";

/// A checkpoint could not be read (or does not belong here).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: line {line}: {message}")]
pub struct CheckpointError {
    /// The file.
    pub file: String,
    /// 1-based line (0: the file as a whole).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// Everything about the preparation that precedes the settling (so a resumed
/// preparation reports the same numbers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrepMeta {
    /// Configuration index.
    pub configuration: u32,
    /// [`crate::protocol::fingerprint::fingerprint_hash`] of the scenario.
    pub scenario: u64,
    /// Particles removed at cruiser insertion.
    pub removed: usize,
    /// The overlap removal.
    pub fire: FireReport,
    /// Wall-clock seconds spent on this preparation so far.
    pub elapsed_seconds: f64,
}

/// Friction state of a checkpoint (frictional scenes).
#[derive(Debug, Clone, PartialEq)]
pub struct FrictionPart {
    /// Spins and tangential histories ([`Simulation::friction_csv`]).
    pub text: String,
    /// Particle torques of the last force evaluation, storage order.
    pub torque: Vec<f64>,
    /// The cruiser's torque of the last force evaluation.
    pub cruiser_torque: f64,
    /// Tangential spring energy of the last force evaluation.
    pub spring_energy: f64,
}

/// Where the detector built its candidates (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct DetectorReference {
    /// Particle x at the build, storage order.
    pub x: Vec<f64>,
    /// Particle y at the build.
    pub y: Vec<f64>,
    /// Cruiser position at the build.
    pub cruiser: Option<[f64; 2]>,
}

/// A settling checkpoint, read back.
#[derive(Debug, Clone, PartialEq)]
pub struct SettleCheckpoint {
    /// The preparation before the settling.
    pub meta: PrepMeta,
    /// Where the relaxation stands.
    pub progress: RelaxProgress,
    /// [`Simulation::steps`] at the checkpoint.
    pub sim_steps: u64,
    /// The state, forces included, in storage order.
    pub system: System,
    /// Where the candidates were built (`None`: build them at the state).
    pub reference: Option<DetectorReference>,
    /// Frictional scenes only.
    pub friction: Option<FrictionPart>,
}

fn opt_f64(v: Option<f64>) -> String {
    v.map_or_else(|| "none".into(), |x| x.to_string())
}

/// The checkpoint of `sim` as text.
pub fn to_text(sim: &Simulation, progress: &RelaxProgress, meta: &PrepMeta) -> String {
    let sys = &sim.sys;
    let p = &sys.particles;
    let reference = sim.detection_reference();
    let friction = sim.friction.as_ref();
    let mut s = String::with_capacity(200 * (p.len() + 8));
    let _ = writeln!(s, "{MAGIC}");
    let kv = |s: &mut String, k: &str, v: String| {
        let _ = writeln!(s, "{k} = {v}");
    };
    kv(&mut s, "stage", "settling".into());
    kv(&mut s, "configuration", meta.configuration.to_string());
    kv(&mut s, "scenario", format!("{:016x}", meta.scenario));
    kv(&mut s, "removed", meta.removed.to_string());
    kv(&mut s, "fire_steps", meta.fire.steps.to_string());
    kv(
        &mut s,
        "fire_max_overlap",
        meta.fire.max_overlap.to_string(),
    );
    kv(&mut s, "fire_energy", meta.fire.energy.to_string());
    kv(&mut s, "fire_converged", meta.fire.converged.to_string());
    kv(&mut s, "elapsed_seconds", meta.elapsed_seconds.to_string());
    kv(&mut s, "relax_steps", progress.steps.to_string());
    kv(&mut s, "relax_start_time", progress.start_time.to_string());
    kv(
        &mut s,
        "relax_previous_energy",
        opt_f64(progress.previous_energy),
    );
    kv(&mut s, "relax_eta", progress.eta.to_string());
    kv(
        &mut s,
        "relax_worst_imbalance",
        progress.worst_imbalance.to_string(),
    );
    kv(&mut s, "sim_steps", sim.steps.to_string());
    kv(&mut s, "time", sys.time.to_string());
    kv(&mut s, "box_side", sys.sim_box.side.to_string());
    kv(&mut s, "particles", p.len().to_string());
    kv(&mut s, "reference", reference.is_some().to_string());
    kv(&mut s, "friction", friction.is_some().to_string());
    if let Some(f) = friction {
        kv(
            &mut s,
            "friction_cruiser_torque",
            f.cruiser_torque.to_string(),
        );
        kv(
            &mut s,
            "friction_spring_energy",
            f.spring_energy.to_string(),
        );
    }
    match &sys.cruiser {
        None => kv(&mut s, "cruiser", "none".into()),
        Some(c) => {
            let shape = c.shape();
            if shape != Shape::Rectangle {
                kv(&mut s, "notch_shape", shape.to_text());
            }
            let r = reference.and_then(|r| r.cruiser).unwrap_or([f64::NAN; 2]);
            let v = [
                c.pos[0],
                c.pos[1],
                c.vel[0],
                c.vel[1],
                c.force[0],
                c.force[1],
                c.radius,
                c.mass,
                c.heading[0],
                c.heading[1],
                c.notch.width,
                c.notch.depth,
                r[0],
                r[1],
            ];
            let mut line: String = v.iter().map(|x| format!("{x},")).collect();
            line.push_str(if c.fixed { "true" } else { "false" });
            kv(&mut s, "cruiser", line);
        }
    }
    s.push_str(CRUISER_FIELDS_LINE);
    s.push('\n');
    s.push_str("[particles]\n");
    s.push_str(PARTICLE_HEADER);
    if friction.is_some() {
        s.push_str(",torque");
    }
    s.push('\n');
    for i in 0..p.len() {
        let (rx, ry) = reference.map_or((p.x[i], p.y[i]), |r| (r.x[i], r.y[i]));
        let _ = write!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            p.id[i], p.d[i], p.m[i], p.x[i], p.y[i], p.vx[i], p.vy[i], p.fx[i], p.fy[i], rx, ry
        );
        if let Some(f) = friction {
            let _ = write!(s, ",{}", f.torque[i]);
        }
        s.push('\n');
    }
    if let Some(text) = sim.friction_csv() {
        s.push_str("[friction-state]\n");
        s.push_str(&text);
        if !text.ends_with('\n') {
            s.push('\n');
        }
    }
    s.push_str("# end\n");
    s
}

/// The field names of the `cruiser = ...` line (a comment, for readers).
const CRUISER_FIELDS_LINE: &str = "# cruiser fields: x,y,vx,vy,fx,fy,radius,mass,heading_x,heading_y,notch_width,notch_depth,reference_x,reference_y,fixed";

/// Column names of the particle rows.
pub const PARTICLE_HEADER: &str = "id,diameter,mass,x,y,vx,vy,fx,fy,reference_x,reference_y";

/// Write the checkpoint of `sim` to `path`, atomically.
pub fn write(
    path: &Path,
    sim: &Simulation,
    progress: &RelaxProgress,
    meta: &PrepMeta,
) -> std::io::Result<()> {
    crate::io::output::atomic_write(path, to_text(sim, progress, meta).as_bytes())
}

/// Read a checkpoint file.
pub fn read(path: &Path) -> Result<SettleCheckpoint, CheckpointError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| CheckpointError {
        file: file.clone(),
        line: 0,
        message: e.to_string(),
    })?;
    from_text(&text, &file)
}

/// Parse checkpoint text; `file` names it in errors.
pub fn from_text(text: &str, file: &str) -> Result<SettleCheckpoint, CheckpointError> {
    let err = |line: usize, message: String| CheckpointError {
        file: file.to_string(),
        line,
        message,
    };
    let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l));
    match lines.next() {
        Some((_, l)) if l.trim_end() == MAGIC => {}
        _ => return Err(err(1, format!("not a checkpoint (expected `{MAGIC}`)"))),
    }
    if text.lines().last().map(str::trim) != Some("# end") {
        return Err(err(
            text.lines().count(),
            "the last line is not `# end`: the file is truncated".into(),
        ));
    }
    let mut kv: Vec<(usize, String, String)> = Vec::new();
    let mut header_end = None;
    for (ln, l) in lines.by_ref() {
        let t = l.trim();
        if t == "[particles]" {
            header_end = Some(ln);
            break;
        }
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let (k, v) = t
            .split_once('=')
            .ok_or_else(|| err(ln, format!("expected `key = value`, found `{t}`")))?;
        kv.push((ln, k.trim().to_string(), v.trim().to_string()));
    }
    let header_end =
        header_end.ok_or_else(|| err(0, "no `[particles]` section (truncated?)".into()))?;
    const KEYS: [&str; 24] = [
        "stage",
        "configuration",
        "scenario",
        "removed",
        "fire_steps",
        "fire_max_overlap",
        "fire_energy",
        "fire_converged",
        "elapsed_seconds",
        "relax_steps",
        "relax_start_time",
        "relax_previous_energy",
        "relax_eta",
        "relax_worst_imbalance",
        "sim_steps",
        "time",
        "box_side",
        "particles",
        "reference",
        "friction",
        "friction_cruiser_torque",
        "friction_spring_energy",
        "notch_shape",
        "cruiser",
    ];
    for (ln, k, _) in &kv {
        if !KEYS.contains(&k.as_str()) {
            return Err(err(*ln, format!("unknown key `{k}`")));
        }
        if kv.iter().filter(|(_, k2, _)| k2 == k).count() > 1 {
            return Err(err(*ln, format!("key `{k}` given twice")));
        }
    }
    let get = |k: &str| -> Result<(usize, &str), CheckpointError> {
        kv.iter()
            .find(|(_, k2, _)| k2 == k)
            .map(|(ln, _, v)| (*ln, v.as_str()))
            .ok_or_else(|| err(header_end, format!("missing key `{k}` before [particles]")))
    };
    fn parse<T: std::str::FromStr>(
        err: &dyn Fn(usize, String) -> CheckpointError,
        (ln, v): (usize, &str),
        k: &str,
        what: &str,
    ) -> Result<T, CheckpointError> {
        v.parse()
            .map_err(|_| err(ln, format!("`{k}` = `{v}` is not {what}")))
    }
    let int = |k: &str| -> Result<u64, CheckpointError> {
        parse(&err, get(k)?, k, "a non-negative integer")
    };
    let boolean =
        |k: &str| -> Result<bool, CheckpointError> { parse(&err, get(k)?, k, "`true` or `false`") };
    // Finite unless `allow_inf` (an `eta` not yet computed is infinite).
    let num = |k: &str, allow_inf: bool| -> Result<f64, CheckpointError> {
        let (ln, v) = get(k)?;
        let x: f64 = parse(&err, (ln, v), k, "a number")?;
        if x.is_nan() || (x.is_infinite() && !allow_inf) {
            return Err(err(ln, format!("`{k}` = {x} is not finite")));
        }
        Ok(x)
    };
    let (ln, stage) = get("stage")?;
    if stage != "settling" {
        return Err(err(
            ln,
            format!("stage `{stage}`: this build resumes only `settling`"),
        ));
    }
    let (ln, sc) = get("scenario")?;
    let scenario = u64::from_str_radix(sc, 16)
        .map_err(|_| err(ln, format!("`scenario` = `{sc}` is not a hexadecimal hash")))?;
    let configuration = u32::try_from(int("configuration")?).map_err(|_| {
        err(
            get("configuration").unwrap().0,
            "configuration too large".into(),
        )
    })?;
    let meta = PrepMeta {
        configuration,
        scenario,
        removed: int("removed")? as usize,
        fire: FireReport {
            steps: int("fire_steps")?,
            max_overlap: num("fire_max_overlap", false)?,
            energy: num("fire_energy", false)?,
            converged: boolean("fire_converged")?,
        },
        elapsed_seconds: num("elapsed_seconds", false)?,
    };
    let previous_energy = match get("relax_previous_energy")? {
        (_, "none") => None,
        _ => Some(num("relax_previous_energy", false)?),
    };
    let progress = RelaxProgress {
        steps: int("relax_steps")?,
        start_time: num("relax_start_time", false)?,
        previous_energy,
        eta: num("relax_eta", true)?,
        worst_imbalance: num("relax_worst_imbalance", true)?,
    };
    let sim_steps = int("sim_steps")?;
    let time = num("time", false)?;
    let side = num("box_side", false)?;
    if side <= 0.0 {
        return Err(err(
            get("box_side")?.0,
            format!("box_side must be positive, found {side}"),
        ));
    }
    let n = int("particles")? as usize;
    let has_ref = boolean("reference")?;
    let has_friction = boolean("friction")?;
    let (cruiser_torque, spring_energy) = if has_friction {
        (
            num("friction_cruiser_torque", false)?,
            num("friction_spring_energy", false)?,
        )
    } else {
        (0.0, 0.0)
    };
    let (cln, cv) = get("cruiser")?;
    let (cruiser, cruiser_ref) = if cv == "none" {
        (None, None)
    } else {
        let f: Vec<&str> = cv.split(',').map(str::trim).collect();
        if f.len() != 15 {
            return Err(err(
                cln,
                format!("`cruiser` needs 15 fields, found {}", f.len()),
            ));
        }
        let mut v = [0.0f64; 14];
        for (k, x) in v.iter_mut().enumerate() {
            *x = f[k].parse().map_err(|_| {
                err(
                    cln,
                    format!("cruiser field {} = `{}` is not a number", k + 1, f[k]),
                )
            })?;
            // The reference is NaN when the detector keeps none.
            if !(x.is_finite() || k >= 12 && x.is_nan() && !has_ref) {
                return Err(err(
                    cln,
                    format!("cruiser field {} is not finite ({x})", k + 1),
                ));
            }
        }
        let fixed: bool = f[14].parse().map_err(|_| {
            err(
                cln,
                format!("cruiser `fixed` = `{}` is not true/false", f[14]),
            )
        })?;
        let notch = Notch {
            width: v[10],
            depth: v[11],
        };
        if v[6] <= 0.0 || v[7] <= 0.0 {
            return Err(err(cln, "cruiser radius and mass must be positive".into()));
        }
        // The indentation's shape, when it is not the rectangle.
        let shape = match kv.iter().find(|(_, k, _)| k == "notch_shape") {
            None => Shape::Rectangle,
            Some((ln, _, v)) => {
                Shape::from_text(v).map_err(|e| err(*ln, format!("notch_shape: {e}")))?
            }
        };
        let mut c = Cruiser::with_shape([v[0], v[1]], v[6], [v[8], v[9]], notch, &shape)
            .map_err(|e| err(cln, e.to_string()))?;
        // The stored state exactly, not re-derived (a polygon's sizes are derived:
        // they must agree with the stored columns).
        if (c.notch.width - notch.width).abs() > 1e-9 || (c.notch.depth - notch.depth).abs() > 1e-9
        {
            return Err(err(
                cln,
                "notch_width, notch_depth differ from the notch_shape polygon's".into(),
            ));
        }
        c.vel = [v[2], v[3]];
        c.force = [v[4], v[5]];
        c.mass = v[7];
        c.heading = [v[8], v[9]];
        c.fixed = fixed;
        (Some(c), has_ref.then_some([v[12], v[13]]))
    };

    let mut want_header = PARTICLE_HEADER.to_string();
    if has_friction {
        want_header.push_str(",torque");
    }
    let cols = want_header.split(',').count();
    let mut particles = Particles::default();
    let (mut rx, mut ry, mut torque) = (Vec::new(), Vec::new(), Vec::new());
    let mut header_seen = false;
    let mut friction_text: Option<String> = None;
    let mut ended = false;
    for (ln, l) in lines.by_ref() {
        let t = l.trim();
        if t == "# end" {
            ended = true;
            break;
        }
        if t == "[friction-state]" {
            if !has_friction {
                return Err(err(ln, "a friction state, but `friction = false`".into()));
            }
            let mut ft = String::new();
            for (ln2, l2) in lines.by_ref() {
                if l2.trim() == "# end" {
                    ended = true;
                    break;
                }
                let _ = ln2;
                ft.push_str(l2);
                ft.push('\n');
            }
            friction_text = Some(ft);
            break;
        }
        if t.is_empty() {
            continue;
        }
        if !header_seen {
            if t != want_header {
                return Err(err(ln, format!("expected the header `{want_header}`")));
            }
            header_seen = true;
            continue;
        }
        let f: Vec<&str> = t.split(',').collect();
        if f.len() != cols {
            return Err(err(
                ln,
                format!("expected {cols} fields, found {}", f.len()),
            ));
        }
        let id: u64 = f[0]
            .parse()
            .map_err(|_| err(ln, format!("bad particle id `{}`", f[0])))?;
        let names: Vec<&str> = want_header.split(',').collect();
        let mut v = [0.0f64; 11];
        for k in 1..cols {
            let x: f64 = f[k].parse().map_err(|_| {
                err(
                    ln,
                    format!(
                        "particle id {id}: `{}` = `{}` is not a number",
                        names[k], f[k]
                    ),
                )
            })?;
            if !x.is_finite() {
                return Err(err(
                    ln,
                    format!("particle id {id}: `{}` is not finite ({x})", names[k]),
                ));
            }
            if k < 11 {
                v[k] = x;
            } else {
                torque.push(x);
            }
        }
        if v[1] <= 0.0 || v[2] <= 0.0 {
            return Err(err(
                ln,
                format!("particle id {id}: diameter and mass must be positive"),
            ));
        }
        particles.push(id, v[1], v[2], [v[3], v[4]], [v[5], v[6]]);
        let i = particles.len() - 1;
        particles.fx[i] = v[7];
        particles.fy[i] = v[8];
        rx.push(v[9]);
        ry.push(v[10]);
    }
    if !ended {
        return Err(err(0, "no `# end` line: the file is truncated".into()));
    }
    if particles.len() != n {
        return Err(err(
            0,
            format!("`particles = {n}` but {} particle rows", particles.len()),
        ));
    }
    let friction = match (has_friction, friction_text) {
        (false, _) => None,
        (true, None) => return Err(err(0, "`friction = true` but no [friction-state]".into())),
        (true, Some(text)) => Some(FrictionPart {
            text,
            torque,
            cruiser_torque,
            spring_energy,
        }),
    };
    Ok(SettleCheckpoint {
        meta,
        progress,
        sim_steps,
        system: System {
            sim_box: SimBox::new(side),
            particles,
            cruiser,
            time,
        },
        reference: has_ref.then_some(DetectorReference {
            x: rx,
            y: ry,
            cruiser: cruiser_ref,
        }),
        friction,
    })
}

impl SettleCheckpoint {
    /// The state with the positions where the detector built its candidates:
    /// build the simulation from this, then [`SettleCheckpoint::apply`].
    pub fn at_reference(&self) -> System {
        let mut s = self.system.clone();
        if let Some(r) = &self.reference {
            s.particles.x.clone_from(&r.x);
            s.particles.y.clone_from(&r.y);
            if let (Some(c), Some(rc)) = (&mut s.cruiser, r.cruiser) {
                c.pos = rc;
            }
        }
        s
    }

    /// Put the checkpoint's state into `sim` (built from
    /// [`SettleCheckpoint::at_reference`] with the scene's model and backend):
    /// positions, velocities, forces, clock, step count and friction state.
    pub fn apply(&self, sim: &mut Simulation) -> Result<(), String> {
        let n = self.system.particles.len();
        if sim.sys.particles.len() != n {
            return Err(format!(
                "the simulation has {} particles, the checkpoint {n}",
                sim.sys.particles.len()
            ));
        }
        sim.sys = self.system.clone();
        sim.steps = self.sim_steps;
        if let Some(f) = &self.friction {
            // Spins and histories first (this re-evaluates the forces at the
            // full-step velocities), then the stored forces and torques over them.
            sim.restore_friction(&f.text)?;
            sim.sys.particles.fx.clone_from(&self.system.particles.fx);
            sim.sys.particles.fy.clone_from(&self.system.particles.fy);
            if let (Some(c), Some(c0)) = (&mut sim.sys.cruiser, &self.system.cruiser) {
                c.force = c0.force;
            }
            let fs = sim
                .friction
                .as_mut()
                .ok_or("the checkpoint has a friction state, the scene is frictionless")?;
            if f.torque.len() != n {
                return Err(format!("{} torques for {n} particles", f.torque.len()));
            }
            fs.torque.clone_from(&f.torque);
            fs.cruiser_torque = f.cruiser_torque;
            fs.spring_energy = f.spring_energy;
        } else if sim.friction.is_some() {
            return Err("the scene is frictional, the checkpoint has no friction state".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::detection::native::VerletList;
    use crate::model::params::ModelParams;

    fn sim_after(steps: u64) -> Simulation {
        let mut sys = crate::model::lattice::jittered_lattice(400, 9);
        sys.cruiser = Some(Cruiser::new([0.0, 0.0], 3.0, [0.6, 0.8], Notch::default()));
        let p = &sys.particles;
        let keep: Vec<bool> = (0..p.len())
            .map(|i| p.x[i].hypot(p.y[i]) > 3.0 + p.d[i])
            .collect();
        sys.particles.retain(|i| keep[i]);
        for (i, v) in sys.particles.vx.iter_mut().enumerate() {
            *v = 0.05 * ((i % 7) as f64 - 3.0);
        }
        let model = ModelParams {
            gravity: 1e-3,
            ..ModelParams::default()
        };
        let mut s = Simulation::new(sys, model, Box::new(VerletList::new(0.3)));
        s.run(steps).unwrap();
        s
    }

    fn meta() -> PrepMeta {
        PrepMeta {
            configuration: 3,
            scenario: 0xdead_beef_0123_4567,
            removed: 12,
            fire: FireReport {
                steps: 77,
                max_overlap: 1.0 / 3.0,
                energy: 1e-17,
                converged: false,
            },
            elapsed_seconds: 2.5,
        }
    }

    fn progress() -> RelaxProgress {
        RelaxProgress {
            steps: 300,
            start_time: 0.1 + 0.2,
            previous_energy: Some(std::f64::consts::E),
            eta: f64::INFINITY,
            worst_imbalance: 0.0,
        }
    }

    #[test]
    fn text_round_trip_is_bit_identical_in_storage_order() {
        let sim = sim_after(300);
        let text = to_text(&sim, &progress(), &meta());
        let ck = from_text(&text, "mem").unwrap();
        assert_eq!(ck.meta, meta());
        assert_eq!(ck.progress.steps, 300);
        assert_eq!(ck.progress.start_time.to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(ck.progress.previous_energy, Some(std::f64::consts::E));
        assert!(ck.progress.eta.is_infinite());
        assert_eq!(ck.sim_steps, sim.steps);
        // `System` equality compares every field bit for bit (no NaN here),
        // forces included, in storage order.
        assert_eq!(ck.system, sim.sys);
        let d = sim.detection_reference().unwrap();
        let r = ck.reference.unwrap();
        assert_eq!(
            (r.x.as_slice(), r.y.as_slice(), r.cruiser),
            (d.x, d.y, d.cruiser)
        );
        assert!(ck.friction.is_none());
    }

    #[test]
    fn a_restored_simulation_continues_bit_for_bit() {
        let mut a = sim_after(300);
        let ck = from_text(&to_text(&a, &progress(), &meta()), "mem").unwrap();
        let model = a.model.clone();
        let mut b = Simulation::new(ck.at_reference(), model, Box::new(VerletList::new(0.3)));
        ck.apply(&mut b).unwrap();
        assert_eq!(b.candidates(), a.candidates());
        let d0 = a.detections();
        a.run(1500).unwrap();
        b.run(1500).unwrap();
        assert!(a.detections() > d0 + 2, "the run should rebuild");
        assert_eq!(a.sys, b.sys);
        assert_eq!(a.steps, b.steps);
    }

    #[test]
    fn restoring_at_the_current_positions_instead_is_not_bit_identical() {
        // The control: what the stored reference and forces buy. Without them
        // (a fresh simulation from the state) the run drifts off in the last bits.
        let mut a = sim_after(300);
        let mut b = Simulation::new(
            a.sys.clone(),
            a.model.clone(),
            Box::new(VerletList::new(0.3)),
        );
        a.run(1500).unwrap();
        b.run(1500).unwrap();
        assert_ne!(a.sys, b.sys);
    }

    #[test]
    fn damaged_files_are_refused_naming_the_line() {
        let sim = sim_after(10);
        let text = to_text(&sim, &progress(), &meta());
        let cut = &text[..text.len() / 2];
        let e = from_text(cut, "c.csv").unwrap_err().to_string();
        assert!(e.contains("c.csv") && e.contains("truncated"), "{e}");
        let e = from_text(&text.replace("removed = 12", "removed = twelve"), "c.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 5") && e.contains("removed"), "{e}");
        let e = from_text(&text.replace("stage = settling", "stage = fire"), "c.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("stage"), "{e}");
        // The first particle row's id made unreadable.
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let h = lines.iter().position(|l| l == PARTICLE_HEADER).unwrap();
        lines[h + 1] = format!("x{}", lines[h + 1]);
        let e = from_text(&lines.join("\n"), "c.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bad particle id") && e.contains(&format!("line {}", h + 2)),
            "{e}"
        );
        let e = from_text("hello", "c.csv").unwrap_err().to_string();
        assert!(e.contains("not a checkpoint"), "{e}");
    }
}
