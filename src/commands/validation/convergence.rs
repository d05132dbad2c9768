//! Section 2: error against run time for one ejection.
//!
//! The quantity the paper reports is the cruiser's displacement after an ejection's
//! relaxation, and the force and velocity time series of that ejection. Each
//! variant (time step, backend and detection mode, relaxation tolerance, check
//! interval) starts from the same prepared state (prepared once, saved with
//! [`crate::io::state_file`], reused), makes one ejection and relaxes it; its results are
//! compared with a converged reference (smallest `dt`, tightest tolerance), and its
//! wall time is measured.
//!
//! The dynamics are chaotic, so a displacement measured after hundreds of time
//! units differs between variants by chaotic divergence as well as by
//! discretisation error. The noise floor is measured directly: the paper's settings
//! from initial states perturbed by 1e-9 d_s.

use super::check::{fmt_num, Check, SectionResult, Settings};
use super::plot::{chart, pareto, Series};
use crate::engine::detection::{Backend, DetectionMode};
use crate::io::scenario::Scenario;
use crate::io::state_file;
use crate::model::system::System;
use crate::protocol::{self, ejection, relax};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use std::time::Instant;

/// Sampling interval of the compared time series (time units; a whole number of
/// steps for every `dt` studied).
pub const SAMPLE: f64 = 0.1;

/// One set of numerical settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    /// Which study it belongs to (`dt`, `backend`, `tolerance`, `interval`, `noise`, `reference`).
    pub group: &'static str,
    /// Label for tables.
    pub label: String,
    /// Backend.
    pub backend: Backend,
    /// Rapier detection mode.
    pub mode: DetectionMode,
    /// Verlet skin / rapier prediction distance.
    pub skin: f64,
    /// Time step.
    pub dt: f64,
    /// Relaxation tolerance on eta.
    pub tol: f64,
    /// Check interval Delta_t (time units).
    pub interval: f64,
    /// Perturb every particle of the initial state by this distance in a random
    /// direction (seed, size) before the ejection.
    pub perturb: Option<(u64, f64)>,
}

impl Variant {
    fn native(group: &'static str, label: String, dt: f64, tol: f64, interval: f64) -> Self {
        Self {
            group,
            label,
            backend: Backend::Native,
            mode: DetectionMode::Amortised,
            skin: 0.3,
            dt,
            tol,
            interval,
            perturb: None,
        }
    }
}

/// What one variant produced.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The settings.
    pub variant: Variant,
    /// Particles ejected.
    pub ejected: usize,
    /// Displacement along e after the relaxation (d_s).
    pub displacement: f64,
    /// Relaxation time (time units) and whether it converged.
    pub relax_time: f64,
    /// Converged before the time limit.
    pub converged: bool,
    /// Wall time of the relaxation (s).
    pub wall: f64,
    /// Total force along e, every [`SAMPLE`], over the window.
    pub force: Vec<f64>,
    /// Velocity along e, every [`SAMPLE`], over the window.
    pub velocity: Vec<f64>,
    /// A blow-up, if the run stopped.
    pub error: Option<String>,
}

/// Errors of an outcome against the reference.
#[derive(Debug, Clone, Copy)]
pub struct Errors {
    /// `|D - D_ref|` (d_s).
    pub displacement: f64,
    /// RMS force difference over the window / max |F_ref|.
    pub force: f64,
    /// RMS velocity difference over the window / max |v_ref|.
    pub velocity: f64,
}

fn rms_rel(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n == 0 {
        return f64::NAN;
    }
    let scale = b[..n].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let s: f64 = (0..n).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>() / n as f64;
    s.sqrt() / scale
}

impl Outcome {
    /// Errors against `r`.
    pub fn errors(&self, r: &Outcome) -> Errors {
        Errors {
            displacement: (self.displacement - r.displacement).abs(),
            force: rms_rel(&self.force, &r.force),
            velocity: rms_rel(&self.velocity, &r.velocity),
        }
    }
}

/// The study scene: `scenarios/small-horizontal.toml` (600 discs, R = 0.22 L)
/// built in code (so tests do not depend on the working directory); quick: 300 discs.
pub fn scene(quick: bool) -> Scenario {
    let mut sc = Scenario {
        name: if quick {
            "validate-quick".into()
        } else {
            "small-horizontal".into()
        },
        ..Default::default()
    };
    let n = if quick { 150 } else { 300 };
    sc.packing.n_small = n;
    sc.packing.n_large = n;
    sc.packing.packing_fraction = 0.8;
    sc.cruiser.radius_fraction = if quick { 0.25 } else { 0.22 };
    sc.cruiser.start = [-0.2, 0.0];
    sc.cruiser.heading = [1.0, 0.0];
    sc.protocol.check_interval = 100.0;
    sc.protocol.max_time = if quick { 3000.0 } else { 5000.0 };
    sc.protocol.settle_max_time = sc.protocol.max_time;
    sc.backend = Backend::Native;
    sc
}

/// Prepare the study scene once (cached in `work_dir`); picks the first
/// configuration whose pocket is not empty.
pub fn prepared(sc: &Scenario, s: &Settings) -> Result<System, String> {
    let path = s.work_dir.join(format!("prepared_{}.csv", sc.name));
    if let Ok(sys) = state_file::read(&path) {
        return Ok(sys);
    }
    for config in 0..6 {
        s.log(&format!("preparing {} configuration {config}", sc.name));
        let (sys, _) =
            protocol::prepare(sc, config, &mut |_, _, _| {}).map_err(|e| e.to_string())?;
        if !ejection::pocketed(&sys).is_empty() {
            std::fs::create_dir_all(&s.work_dir).map_err(|e| e.to_string())?;
            state_file::write(&sys, &path).map_err(|e| e.to_string())?;
            return Ok(sys);
        }
    }
    Err("no configuration with a particle in the pocket".into())
}

/// Run one variant: perturb (optionally), eject with shift `delta`, relax.
pub fn run_variant(
    base: &Scenario,
    prepared: &System,
    v: &Variant,
    delta: f64,
    window: f64,
) -> Outcome {
    let mut sc = base.clone();
    sc.model.dt = v.dt;
    sc.protocol.tolerance = v.tol;
    sc.protocol.check_interval = v.interval;
    sc.backend = v.backend;
    sc.detection.mode = v.mode;
    sc.detection.skin = Some(v.skin);
    let mut sys = prepared.clone();
    let c0 = sys.cruiser.clone().expect("cruiser");
    let (x0, e) = (c0.pos, c0.heading);
    if let Some((seed, size)) = v.perturb {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let p = &mut sys.particles;
        for i in 0..p.len() {
            let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            p.x[i] += size * a.cos();
            p.y[i] += size * a.sin();
        }
    }
    let ids = ejection::shift_pocketed(&mut sys, delta);
    let mut out = Outcome {
        variant: v.clone(),
        ejected: ids.len(),
        displacement: f64::NAN,
        relax_time: f64::NAN,
        converged: false,
        wall: f64::NAN,
        force: Vec::new(),
        velocity: Vec::new(),
        error: None,
    };
    let mut sim = match protocol::simulation(&sc, sys) {
        Ok(s) => s,
        Err(e) => {
            out.error = Some(e.to_string());
            return out;
        }
    };
    let mut rs = protocol::relax_settings(&sc);
    rs.stride = (SAMPLE / v.dt).round() as u64;
    let nwin = (window / SAMPLE).round() as u64;
    let (mut force, mut vel) = (Vec::new(), Vec::new());
    let t = Instant::now();
    let rep = relax::relax(&mut sim, &rs, &mut |s, k| {
        if k / rs.stride <= nwin {
            let c = s.sys.cruiser.as_ref().expect("cruiser");
            force.push(c.force[0] * e[0] + c.force[1] * e[1]);
            vel.push(c.vel[0] * e[0] + c.vel[1] * e[1]);
        }
    });
    out.wall = t.elapsed().as_secs_f64();
    out.force = force;
    out.velocity = vel;
    match rep {
        Ok(r) => {
            let c = sim.sys.cruiser.as_ref().expect("cruiser");
            out.displacement = (c.pos[0] - x0[0]) * e[0] + (c.pos[1] - x0[1]) * e[1];
            out.relax_time = r.time;
            out.converged = r.converged;
        }
        Err(b) => out.error = Some(b.to_string()),
    }
    out
}

/// The variants of the study.
pub fn variants(quick: bool) -> (Variant, Vec<Variant>) {
    let paper = |group, label: &str| Variant::native(group, label.into(), 0.01, 1e-5, 100.0);
    if quick {
        let reference = Variant::native(
            "reference",
            "reference dt=0.0025".into(),
            0.0025,
            1e-5,
            100.0,
        );
        let mut v = vec![
            Variant::native("dt", "dt=0.02".into(), 0.02, 1e-5, 100.0),
            paper("dt", "dt=0.01 (paper)"),
            Variant::native("dt", "dt=0.005".into(), 0.005, 1e-5, 100.0),
        ];
        for (seed, size) in [(1, 1e-9), (2, 1e-6)] {
            let mut n = paper("noise", &format!("dt=0.01 perturbed {size:e}"));
            n.perturb = Some((seed, size));
            v.push(n);
        }
        return (reference, v);
    }
    let reference = Variant::native(
        "reference",
        "reference: dt=0.00125, tol=1e-7".into(),
        0.00125,
        1e-7,
        100.0,
    );
    let mut v = Vec::new();
    for dt in [0.02, 0.01, 0.005, 0.0025, 0.00125] {
        let l = if dt == 0.01 {
            "native dt=0.01 (paper)".to_string()
        } else {
            format!("native dt={dt}")
        };
        v.push(Variant::native("dt", l, dt, 1e-5, 100.0));
    }
    let mut every = paper("backend", "rapier every step");
    every.backend = Backend::Rapier;
    every.mode = DetectionMode::EveryStep;
    v.push(every);
    for skin in [0.1, 0.3, 0.6] {
        let mut a = paper("backend", &format!("rapier amortised skin={skin}"));
        a.backend = Backend::Rapier;
        a.skin = skin;
        v.push(a);
    }
    for skin in [0.1, 0.6] {
        let mut a = paper("backend", &format!("native skin={skin}"));
        a.skin = skin;
        v.push(a);
    }
    for tol in [1e-3, 1e-4, 1e-6, 1e-7] {
        v.push(Variant::native(
            "tolerance",
            format!("tol={tol:e}"),
            0.01,
            tol,
            100.0,
        ));
    }
    for iv in [25.0, 50.0, 200.0, 400.0] {
        v.push(Variant::native(
            "interval",
            format!("Delta_t={iv}"),
            0.01,
            1e-5,
            iv,
        ));
    }
    for (seed, size) in [
        (1, 1e-9),
        (2, 1e-9),
        (3, 1e-6),
        (4, 1e-6),
        (5, 1e-3),
        (6, 1e-3),
    ] {
        let mut n = paper(
            "noise",
            &format!("paper settings perturbed {size:e} #{seed}"),
        );
        n.perturb = Some((seed, size));
        v.push(n);
    }
    (reference, v)
}

/// Run section 2.
pub fn run(s: &Settings) -> SectionResult {
    let mut r = SectionResult::default();
    let sc = scene(s.quick);
    let delta = 0.5;
    let window = if s.quick { 20.0 } else { 30.0 };
    let prep = match prepared(&sc, s) {
        Ok(p) => p,
        Err(e) => {
            r.checks.push(Check::failed(2, "convergence.prepare", &e));
            return r;
        }
    };
    let (refv, vars) = variants(s.quick);
    s.log(&format!("reference: {}", refv.label));
    let reference = run_variant(&sc, &prep, &refv, delta, window);
    s.log(&format!(
        "  wall {:.1} s, D = {:.4}",
        reference.wall, reference.displacement
    ));
    let mut outs = Vec::new();
    for v in &vars {
        s.log(&format!("variant {}", v.label));
        let o = run_variant(&sc, &prep, v, delta, window);
        s.log(&format!(
            "  wall {:.1} s, D = {:.4}, converged {}, {:?}",
            o.wall, o.displacement, o.converged, o.error
        ));
        outs.push(o);
    }
    report(&mut r, s, &sc, &prep, &reference, &outs, delta, window);
    if !s.quick {
        scale_study(&mut r, s, delta, window);
    }
    if let Ok(text) = std::fs::read_to_string(ENSEMBLE_STUDY) {
        r.markdown.push_str(&ensemble_section(&text));
    }
    r
}

/// The ensemble-level stopping-rule study's summary (written by
/// `validation/paper/sensitivity/stopping.py` from committed campaigns).
pub const ENSEMBLE_STUDY: &str = "validation/paper/sensitivity/stopping.csv";

/// The ensemble-level study as a report subsection: one row per rule of the CSV.
pub fn ensemble_section(csv_text: &str) -> String {
    let mut md = String::from(
        "### Ensemble level: cheaper stopping rules on the paper campaign\n\n\
         Each rule reran the paper's horizontal campaign (10 configurations x delta 0.5, 2, 3.5 \
         x N = 1..20); its errors on the reported quantities (D(20), mean n and the phase gains \
         per delta, the paired delta differences) are in standard errors of MODEL.md's committed \
         campaign, the bias (rule minus MODEL.md, paired over the same packings) in its own \
         standard error. Details, the noise floor and the Pareto plot: `validation/PERFORMANCE.md`; \
         `validation/paper/sensitivity/stopping.py` writes this table.\n\n\
         | rule | relaxation steps / MODEL.md's | worst error (reference SE) | on | worst bias (own SE) | runs | same packings |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for line in csv_text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() == 7 {
            let _ = writeln!(md, "| {} |", f.join(" | "));
        }
    }
    md.push('\n');
    md
}

/// The 1500-disc scene with the paper's cruiser size (R = 0.162 L = 7.56).
pub fn scene_large() -> Scenario {
    let mut sc = scene(false);
    sc.name = "scale-1500".into();
    sc.packing.n_small = 750;
    sc.packing.n_large = 750;
    sc.cruiser.radius_fraction = 0.162;
    sc
}

/// A second, smaller study on 1500 discs: dt and the chaotic noise floor, to show
/// how the conclusions of the 600-disc study change with the system size.
fn scale_study(r: &mut SectionResult, s: &Settings, delta: f64, window: f64) {
    let sc = scene_large();
    let md = &mut r.markdown;
    let prep = match prepared(&sc, s) {
        Ok(p) => p,
        Err(e) => {
            r.checks
                .push(Check::failed(2, "convergence.scale.prepare", &e));
            return;
        }
    };
    let refv = Variant::native(
        "reference",
        "reference: dt=0.00125, tol=1e-7".into(),
        0.00125,
        1e-7,
        100.0,
    );
    let mut vars = Vec::new();
    for dt in [0.02, 0.01, 0.005, 0.0025] {
        vars.push(Variant::native(
            "dt",
            format!("native dt={dt}"),
            dt,
            1e-5,
            100.0,
        ));
    }
    for (seed, size) in [
        (1, 1e-9),
        (2, 1e-9),
        (3, 1e-6),
        (4, 1e-6),
        (5, 1e-3),
        (6, 1e-3),
    ] {
        let mut n = Variant::native(
            "noise",
            format!("dt=0.01 perturbed {size:e} #{seed}"),
            0.01,
            1e-5,
            100.0,
        );
        n.perturb = Some((seed, size));
        vars.push(n);
    }
    s.log("scale study: reference");
    let reference = run_variant(&sc, &prep, &refv, delta, window);
    let mut outs = Vec::new();
    for v in &vars {
        s.log(&format!("scale study: {}", v.label));
        outs.push(run_variant(&sc, &prep, v, delta, window));
    }
    let c = prep.cruiser.as_ref().expect("cruiser");
    let _ = writeln!(
        md,
        "### Scale check: 1500 discs, the paper's cruiser size
"
    );
    let _ = writeln!(md, "`{}`: {} + {} discs, phi = 0.8, L = {:.2}, R = {:.2} (the paper's 7.56; m_C = {:.0}), {} discs after insertion; same protocol, delta = {delta}, {} particle(s) ejected. Reference `{}`: D_ref = {:.4}, {:.0} time units, converged: {}, wall {:.0} s.\n",
        sc.name, sc.packing.n_small, sc.packing.n_large, prep.sim_box.side, c.radius, c.mass, prep.particles.len(),
        reference.ejected, reference.variant.label, reference.displacement, reference.relax_time, reference.converged, reference.wall);
    let same_tol = outs
        .iter()
        .find(|o| o.variant.dt == 0.0025 && o.variant.perturb.is_none())
        .map_or(f64::NAN, |o| o.displacement);
    let _ = writeln!(md, "| variant | D (d_s) | relax time | conv. | wall (s) | err D | D - D(dt=0.0025, same tol) | err F series | err v series |\n|---|---|---|---|---|---|---|---|---|");
    let mut csv = String::from("label,dt,perturb,displacement,relax_time,converged,wall_s,err_displacement,err_force,err_velocity\n");
    for o in &outs {
        let e = o.errors(&reference);
        let _ = writeln!(
            md,
            "| {} | {:.4} | {:.0} | {} | {:.1} | {} | {:+.4} | {} | {} |",
            o.variant.label,
            o.displacement,
            o.relax_time,
            if o.converged { "yes" } else { "no" },
            o.wall,
            fmt_num(e.displacement),
            o.displacement - same_tol,
            fmt_num(e.force),
            fmt_num(e.velocity)
        );
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{:.3},{},{},{}",
            o.variant.label,
            o.variant.dt,
            o.variant
                .perturb
                .map(|p| format!("{:e}", p.1))
                .unwrap_or_default(),
            o.displacement,
            o.relax_time,
            o.converged,
            o.wall,
            e.displacement,
            e.force,
            e.velocity
        );
    }
    let _ =
        crate::io::output::atomic_write(&s.out_dir.join("convergence_scale.csv"), csv.as_bytes());
    let ds: Vec<f64> = outs
        .iter()
        .filter(|o| o.variant.dt == 0.01)
        .map(|o| o.displacement)
        .collect();
    let spread =
        ds.iter().cloned().fold(f64::MIN, f64::max) - ds.iter().cloned().fold(f64::MAX, f64::min);
    let paper = outs
        .iter()
        .find(|o| o.variant.dt == 0.01 && o.variant.perturb.is_none());
    if let Some(p) = paper {
        let e = p.errors(&reference);
        let _ = writeln!(md, "\nAt 1500 discs the chaotic spread of D at the paper's settings is {} d_s (D ~ {:.3}); the paper settings' errors are {} d_s in D and {} in the force series. Wall time per relaxation at dt = 0.01: {:.1} s. `err D` is against the tol = 1e-7 reference, so for the tol = 1e-5 rows it includes the phase-III creep that the tighter tolerance allows{}; the column against dt = 0.0025 at the same tolerance isolates the time step. The noise floor depends on the configuration: a 1e-9 perturbation moves D by up to {} d_s here; compare the 1e-9 rows of the 600-disc study above (a grain rearrangement that happens or not).\n",
            fmt_num(spread), p.displacement, fmt_num(e.displacement), fmt_num(e.force), p.wall,
            if reference.converged { String::new() } else { format!(" (the reference itself did not converge: it ran to protocol.max_time = {:.0})", sc.protocol.max_time) },
            fmt_num(outs.iter().filter(|o| o.variant.perturb.is_some_and(|x| x.1 == 1e-9)).map(|o| (o.displacement - p.displacement).abs()).fold(0.0, f64::max)));
        r.checks.push(Check::at_most(
            2,
            "convergence.scale.paper_force_series_err",
            e.force,
            0.05,
            "1500-disc scene: RMS force-series error at dt = 0.01, relative to the peak force",
        ));
        r.checks.push(Check::holds(
            2,
            "convergence.scale.all_finish",
            reference.error.is_none() && outs.iter().all(|o| o.error.is_none()),
            "1500-disc scene: every variant relaxes without a blow-up",
        ));
    }
}

#[allow(clippy::too_many_arguments)]
fn report(
    r: &mut SectionResult,
    s: &Settings,
    sc: &Scenario,
    prep: &System,
    reference: &Outcome,
    outs: &[Outcome],
    delta: f64,
    window: f64,
) {
    let errs: Vec<Errors> = outs.iter().map(|o| o.errors(reference)).collect();
    let noise: Vec<usize> = (0..outs.len())
        .filter(|&k| outs[k].variant.group == "noise")
        .collect();
    let paper = outs.iter().position(|o| {
        o.variant.dt == 0.01 && o.variant.group == "dt" && o.variant.perturb.is_none()
    });
    // Noise floor: spread of D over the perturbed runs and the unperturbed one.
    let mut ds: Vec<f64> = noise.iter().map(|&k| outs[k].displacement).collect();
    if let Some(p) = paper {
        ds.push(outs[p].displacement);
    }
    let spread =
        ds.iter().cloned().fold(f64::MIN, f64::max) - ds.iter().cloned().fold(f64::MAX, f64::min);
    let noise_force = noise
        .iter()
        .map(|&k| {
            paper
                .map(|p| rms_rel(&outs[k].force, &outs[p].force))
                .unwrap_or(f64::NAN)
        })
        .fold(0.0, f64::max);

    // CSV of every variant.
    let mut csv = String::from("group,label,backend,mode,skin,dt,tol,check_interval,perturb,ejected,displacement,relax_time,converged,wall_s,err_displacement,err_force,err_velocity,error\n");
    let mut row = |o: &Outcome, e: Option<&Errors>| {
        let v = &o.variant;
        let _ = writeln!(
            csv,
            "{},{},{:?},{:?},{},{},{:e},{},{},{},{},{},{},{:.3},{},{},{},{}",
            v.group,
            v.label.replace(',', ";"),
            v.backend,
            v.mode,
            v.skin,
            v.dt,
            v.tol,
            v.interval,
            v.perturb.map(|x| format!("{:e}", x.1)).unwrap_or_default(),
            o.ejected,
            o.displacement,
            o.relax_time,
            o.converged,
            o.wall,
            e.map_or(0.0, |e| e.displacement),
            e.map_or(0.0, |e| e.force),
            e.map_or(0.0, |e| e.velocity),
            o.error.clone().unwrap_or_default().replace(',', ";")
        );
    };
    row(reference, None);
    for (o, e) in outs.iter().zip(&errs) {
        row(o, Some(e));
    }
    let _ = crate::io::output::atomic_write(&s.out_dir.join("convergence.csv"), csv.as_bytes());

    // Checks.
    let all_ok = reference.error.is_none()
        && outs
            .iter()
            .all(|o| o.error.is_none() && o.displacement.is_finite());
    r.checks.push(Check::holds(
        2,
        "convergence.all_variants_finish",
        all_ok,
        "every variant (dt up to 0.02) relaxes without a blow-up and with finite results",
    ));
    if !s.quick {
        r.checks.push(Check::holds(
            2,
            "convergence.reference_converged",
            reference.converged,
            "the reference relaxation met its tolerance before protocol.max_time",
        ));
    }
    // Fitted order of the force-series error over the dt variants (the reference's dt excluded).
    let pts: Vec<(f64, f64)> = outs
        .iter()
        .zip(&errs)
        .filter(|(o, e)| {
            o.variant.group == "dt" && o.variant.dt > reference.variant.dt && e.force > 0.0
        })
        .map(|(o, e)| (o.variant.dt.ln(), e.force.ln()))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    r.checks.push(Check::at_least(2, "convergence.force_series_order", slope, 0.5,
        &format!("least-squares slope of ln(force-series error) against ln dt over the dt variants (t < {window}): the series converge; first order expected (dashpot switching), with scatter from contact events")));
    let p13 = outs
        .iter()
        .zip(&errs)
        .filter(|(o, _)| o.variant.perturb.is_some_and(|p| p.1 >= 1e-6))
        .map(|(_, e)| e.force)
        .fold(0.0, f64::max);
    if let Some(p) = paper {
        if !s.quick {
            let big = outs
                .iter()
                .filter(|o| o.variant.perturb.is_some_and(|x| x.1 == 1e-3))
                .map(|o| rms_rel(&o.force, &outs[p].force))
                .fold(0.0, f64::max);
            r.checks.push(Check::at_most(2, "convergence.paper_force_err_over_1e-3_perturbation", errs[p].force / big, 1.0,
                "force-series error at dt = 0.01 / the series change made by moving every grain by 1e-3 d_s: the dt error is below any physical uncertainty of the state"));
        }
    }
    let _ = p13;
    if let Some(p) = paper {
        r.checks.push(Check::at_most(
            2,
            "convergence.paper_force_series_err",
            errs[p].force,
            0.05,
            &format!(
                "RMS force-series error at dt = 0.01 over t < {window}, relative to the peak force"
            ),
        ));
        let floor = spread.max(1e-3);
        if !s.quick {
            r.checks.push(Check::at_most(2, "convergence.paper_displacement_err_over_noise", errs[p].displacement / floor, 3.0,
            "|D(paper settings) - D_ref| / (spread of D over 1e-9..1e-3 perturbations of the initial state): is the dt error above the chaotic noise?"));
        }
    }

    // Markdown.
    let md = &mut r.markdown;
    let c = prep.cruiser.as_ref().expect("cruiser");
    let _ = writeln!(md, "**Scene (reduced, said plainly):** `{}` ({} small + {} large discs at phi = {}, box L = {:.2}, \
        cruiser R = {:.2} = {} L, heading +x, {} discs after insertion), not the paper's 4096 discs. One prepared state \
        (FIRE + settling, saved to `{}` and reused by every variant), one ejection with delta = {delta} ({} particle(s) ejected), \
        relaxed until eta < tol over Delta_t. Time series sampled every {SAMPLE} over the first {window} time units (phases I-II). \
        The reference is `{}` ({:.0} time units of relaxation, converged: {}, D_ref = {:.4} d_s, wall {:.0} s).\n",
        sc.name, sc.packing.n_small, sc.packing.n_large, sc.packing.packing_fraction, prep.sim_box.side, c.radius,
        sc.cruiser.radius_fraction, prep.particles.len(), s.work_dir.join(format!("prepared_{}.csv", sc.name)).display(),
        reference.ejected, reference.variant.label, reference.relax_time, reference.converged, reference.displacement, reference.wall);
    let _ = writeln!(md, "| group | variant | D (d_s) | relax time | conv. | wall (s) | err D | err F series | err v series |\n|---|---|---|---|---|---|---|---|---|");
    for (o, e) in outs.iter().zip(&errs) {
        let _ = writeln!(
            md,
            "| {} | {} | {:.4} | {:.0} | {} | {:.1} | {} | {} | {} |{}",
            o.variant.group,
            o.variant.label,
            o.displacement,
            o.relax_time,
            if o.converged { "yes" } else { "no" },
            o.wall,
            fmt_num(e.displacement),
            fmt_num(e.force),
            fmt_num(e.velocity),
            o.error
                .as_ref()
                .map(|x| format!(" stopped: {x}"))
                .unwrap_or_default()
        );
    }
    let _ = writeln!(md, "\n`err D` = |D - D_ref| in d_s (for tol = 1e-5 rows this includes the extra phase-III creep the reference's tol = 1e-7 allows: compare `native dt=0.00125`, which differs from the reference only in tolerance); `err F/v series` = RMS difference over t < {window} divided by the reference's peak |F| or |v|. All rows in `convergence.csv`.\n");
    let mut by_size = String::new();
    for size in [1e-9, 1e-6, 1e-3] {
        let sel: Vec<&Outcome> = outs
            .iter()
            .filter(|o| o.variant.perturb.is_some_and(|x| x.1 == size))
            .collect();
        if sel.is_empty() {
            continue;
        }
        let dd = sel
            .iter()
            .map(|o| paper.map_or(f64::NAN, |p| (o.displacement - outs[p].displacement).abs()))
            .fold(0.0, f64::max);
        let df = sel
            .iter()
            .map(|o| paper.map_or(f64::NAN, |p| rms_rel(&o.force, &outs[p].force)))
            .fold(0.0, f64::max);
        let _ = write!(
            by_size,
            "{size:e}: |dD| up to {} d_s, force series {}; ",
            fmt_num(dd),
            fmt_num(df)
        );
    }
    let _ = writeln!(md, "**Noise floor (chaos).** The paper settings from states perturbed by 1e-9 to 1e-3 d_s (the `noise` rows) \
        give displacements spread over {} d_s (by perturbation size against the unperturbed run: {by_size}the largest force-series change {}). \
        The phase I-II series barely notice a tiny perturbation, but D after a relaxation of hundreds of time units can: \
        a perturbation far below any physical accuracy decides whether some grain rearrangement near the cruiser happens, \
        and differences grow between contact events (LAMMPS comparison: e-folding time ~19 to ~35 time units, section 1). \
        A displacement error at or below this spread is not a discretisation error but the choice of one realisation: the \
        displacement of a single ejection is only meaningful as an ensemble statistic over configurations.\n",
        fmt_num(spread), fmt_num(noise_force));

    // Plot: error vs wall time, Pareto front.
    let groups = ["dt", "backend", "tolerance", "interval", "noise"];
    let mk = |f: &dyn Fn(&Errors) -> f64| -> Vec<Series> {
        let mut v: Vec<Series> = groups
            .iter()
            .map(|g| {
                Series::points(
                    g,
                    outs.iter()
                        .zip(&errs)
                        .filter(|(o, _)| o.variant.group == *g)
                        .map(|(o, e)| (o.wall, f(e)))
                        .collect(),
                )
            })
            .collect();
        let all: Vec<(f64, f64)> = outs
            .iter()
            .zip(&errs)
            .filter(|(o, _)| o.variant.group != "noise")
            .map(|(o, e)| (o.wall, f(e)))
            .collect();
        v.push(Series::line("Pareto front", pareto(&all)));
        v
    };
    let mut sd = mk(&|e| e.displacement);
    if spread.is_finite() && spread > 0.0 {
        let (lo, hi) = outs
            .iter()
            .map(|o| o.wall)
            .fold((f64::MAX, f64::MIN), |a, w| (a.0.min(w), a.1.max(w)));
        sd.push(Series::line(
            "noise floor (spread over 1e-9..1e-3 perturbations)",
            vec![(lo, spread), (hi, spread)],
        ));
    }
    let _ = chart(
        &s.out_dir.join("convergence_displacement.svg"),
        "displacement after one ejection: error vs run time",
        "wall time of the relaxation (s)",
        "|D - D_ref| (d_s)",
        &sd,
        true,
        true,
    );
    let _ = chart(
        &s.out_dir.join("convergence_force.svg"),
        &format!("force time series (t < {window}): error vs run time"),
        "wall time of the relaxation (s)",
        "RMS |F - F_ref| / max |F_ref|",
        &mk(&|e| e.force),
        true,
        true,
    );
    let _ = writeln!(md, "![displacement error vs run time](convergence_displacement.svg)\n\n![force series error vs run time](convergence_force.svg)\n");
    // Series overlay.
    let tser = |o: &Outcome, f: &dyn Fn(&Outcome) -> &Vec<f64>| -> Vec<(f64, f64)> {
        f(o).iter()
            .enumerate()
            .map(|(k, x)| (k as f64 * SAMPLE, *x))
            .collect()
    };
    type Pick = fn(&Outcome) -> &Vec<f64>;
    let overlays: [(Pick, &str, &str, &str); 2] = [
        (
            |o| &o.force,
            "convergence_series.svg",
            "total force on the cruiser along e after the ejection",
            "F_e",
        ),
        (
            |o| &o.velocity,
            "convergence_velocity.svg",
            "cruiser velocity along e after the ejection",
            "v_e",
        ),
    ];
    for (pick, file, title, ylabel) in overlays {
        let mut ov = vec![Series::line("reference", tser(reference, &pick))];
        for o in outs
            .iter()
            .filter(|o| o.variant.group == "dt" && [0.02, 0.01].contains(&o.variant.dt))
        {
            ov.push(Series::line(&o.variant.label, tser(o, &pick)));
        }
        let _ = chart(
            &s.out_dir.join(file),
            title,
            "t since the ejection",
            ylabel,
            &ov,
            false,
            false,
        );
    }
    let mut dv = Vec::new();
    for o in outs
        .iter()
        .filter(|o| o.variant.group == "dt" && o.variant.dt > reference.variant.dt)
    {
        let pts = o
            .force
            .iter()
            .zip(&reference.force)
            .enumerate()
            .map(|(k, (a, b))| (k as f64 * SAMPLE, (a - b).abs().max(1e-16)))
            .collect();
        dv.push(Series::line(&o.variant.label, pts));
    }
    for o in outs
        .iter()
        .filter(|o| o.variant.perturb.is_some_and(|p| p.1 >= 1e-3))
        .take(1)
    {
        let pts = o
            .force
            .iter()
            .zip(&reference.force)
            .enumerate()
            .map(|(k, (a, b))| (k as f64 * SAMPLE, (a - b).abs().max(1e-16)))
            .collect();
        dv.push(Series::line(&o.variant.label, pts));
    }
    let _ = chart(
        &s.out_dir.join("convergence_series_error.svg"),
        "|F_e - F_e,ref| after the ejection",
        "t since the ejection",
        "|F - F_ref|",
        &dv,
        false,
        true,
    );
    let _ = writeln!(md, "![force series](convergence_series.svg)\n\n![force series difference](convergence_series_error.svg)\n\n![velocity series](convergence_velocity.svg)\n");

    // Recommendation, from the numbers.
    let front: Vec<(f64, f64)> = pareto(
        &outs
            .iter()
            .zip(&errs)
            .filter(|(o, _)| o.variant.group != "noise")
            .map(|(o, e)| (o.wall, e.force))
            .collect::<Vec<_>>(),
    );
    let on_front = |o: &Outcome, e: &Errors| front.iter().any(|p| p.0 == o.wall && p.1 == e.force);
    let _ = writeln!(md, "**Recommendation (generated from the table above).**\n");
    let _ = writeln!(
        md,
        "- Pareto front of the force-series error against wall time: {}.",
        outs.iter()
            .zip(&errs)
            .filter(|(o, e)| on_front(o, e))
            .map(|(o, e)| format!(
                "{} ({} in {:.1} s)",
                o.variant.label,
                fmt_num(e.force),
                o.wall
            ))
            .collect::<Vec<_>>()
            .join("; ")
    );
    if let Some(p) = paper {
        let _ = writeln!(md, "- The paper's settings (dt = 0.01, tol = 1e-5, Delta_t = 100 here for Delta_t = 1000 in the paper scene) give a force-series error of {} and a displacement error of {} d_s against a chaotic spread of {} d_s, in {:.1} s.",
            fmt_num(errs[p].force), fmt_num(errs[p].displacement), fmt_num(spread), outs[p].wall);
    }
    for (o, e) in outs
        .iter()
        .zip(&errs)
        .filter(|(o, _)| o.variant.group == "dt")
    {
        let _ = writeln!(
            md,
            "  - dt = {}: force-series error {}, velocity-series error {}, {:.1} s.",
            o.variant.dt,
            fmt_num(e.force),
            fmt_num(e.velocity),
            o.wall
        );
    }
    let _ = writeln!(md, "- The backends give the same trajectory up to round-off (section 4), so among them only the cost differs: compare the wall times of the `backend` rows; their error differences are chaos seeded by round-off.");
    let _ = writeln!(md, "- Tolerance and Delta_t change *when* the relaxation stops, not how each step is integrated: their error shows in D (the creep of phase III), not in the phase I-II series (identical columns). A variant whose |D - D_ref| is below the noise floor is as good as the reference for a single ejection; only ensemble averages over configurations can resolve smaller differences.\n");
    let _ = writeln!(md, "**Scaling to the paper scene.** Per step the cost is proportional to N (cell list, ~{} discs here vs 4096), and the \
        relaxation time grows with the system (the paper's Delta_t = 1000 against 100 here). The discretisation error per contact depends only on \
        omega_0 dt and zeta (the same laws, masses and stiffnesses), so the dt conclusions carry over unchanged (the 1500-disc check below, with the paper's cruiser size, confirms the series errors). The chaotic spread of D depends on the configuration (see the 1500-disc check), so the paper scene's must be measured, by ensembles, not extrapolated. The tolerance and Delta_t rows carry over in relative terms only: \
        with ~7x more discs the potential is ~7x larger, so a given eta corresponds to a ~7x larger absolute energy change.\n", prep.particles.len());
}

#[cfg(test)]
mod ensemble_tests {
    use super::*;

    #[test]
    fn the_ensemble_section_has_one_row_per_rule() {
        let csv = "rule,relax_steps_fraction,worst_error_se,worst_error_quantity,worst_bias_se,runs,paired_packings\n\
                   stop_dt100,0.2620,4.090,paired D(2.0) - D(3.5),2.140,30,yes\n\
                   dt10,0.0950,5.700,D(20) delta 3.5,3.250,30,no\n\
                   a short line\n";
        let md = ensemble_section(csv);
        assert!(
            md.contains(
                "| stop_dt100 | 0.2620 | 4.090 | paired D(2.0) - D(3.5) | 2.140 | 30 | yes |"
            ),
            "{md}"
        );
        assert!(
            md.contains("| dt10 | 0.0950 | 5.700 | D(20) delta 3.5 | 3.250 | 30 | no |"),
            "{md}"
        );
        assert_eq!(md.matches("\n| ").count(), 3, "{md}");
    }
}
