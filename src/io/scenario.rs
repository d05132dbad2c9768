//! Scenario files: TOML in, one validated [`Scenario`] out.
//!
//! A scene file lists only what it changes; everything omitted takes the paper's
//! default (MODEL.md). Unknown keys are errors, and so is any value outside its
//! range; every error names the file, the key, the value and what is allowed.
//! Lengths are in `d_s`, positions of the cruiser in units of the box side `L`.

use crate::engine::detection::{Backend, DetectionSpec};
use crate::model::cruiser::{Cruiser, Notch};
use crate::model::indentation::{Shape, ShapeKind, DEFAULT_ARC_SEGMENTS};
use crate::model::params::ModelParams;
use crate::model::range::{check_range, RangeError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The scenario-file format version this build reads.
pub const VERSION: u32 = 1;

/// A scenario could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    // The causes are shown in the message, so they are not `#[source]`s
    // (anyhow's `{:#}` would print them twice).
    #[error("{file}: cannot read: {cause}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// TOML syntax error, unknown key or wrong type (the message names the key).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// The parser's message, which names the key and the line.
        message: String,
    },
    /// A value out of its range.
    #[error("{file}: {range}")]
    Range {
        /// The file.
        file: PathBuf,
        /// Key, value and allowed range.
        range: RangeError,
    },
}

/// `[packing]`: the granular medium.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PackingSpec {
    /// Number of small discs before the cruiser is inserted. Paper: 2048.
    pub n_small: usize,
    /// Number of large discs before the cruiser is inserted. Paper: 2048.
    pub n_large: usize,
    /// Small diameter `d_s` (the length unit; must stay 1). Paper: 1.
    pub d_small: f64,
    /// Large diameter. Paper: 1.4.
    pub d_large: f64,
    /// Packing fraction `phi` that sets the box side. Paper: 0.833.
    pub packing_fraction: f64,
}

impl Default for PackingSpec {
    fn default() -> Self {
        Self {
            n_small: 2048,
            n_large: 2048,
            d_small: crate::model::units::D_SMALL,
            d_large: crate::model::units::D_LARGE,
            packing_fraction: 0.833,
        }
    }
}

impl PackingSpec {
    /// Box side `L` from `phi = pi/(4 L^2) (N_s d_s^2 + N_l d_l^2)`.
    pub fn box_side(&self) -> f64 {
        let sum_d2 =
            self.n_small as f64 * self.d_small.powi(2) + self.n_large as f64 * self.d_large.powi(2);
        crate::model::walls::SimBox::side_for_packing_fraction(sum_d2, self.packing_fraction)
    }
}

/// `[cruiser]`: the intruder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CruiserSpec {
    /// Whether the scene has a cruiser at all.
    pub enabled: bool,
    /// `R / L`. Paper: 0.1.
    pub radius_fraction: f64,
    /// Start point in units of `L` (horizontal `[-0.2, 0]`, upward `[0, -0.2]`,
    /// downward `[0, 0.2]`).
    pub start: [f64; 2],
    /// Heading `e` (normalised on load).
    pub heading: [f64; 2],
    /// Notch width across the heading (the mouth's, for every shape but
    /// `polygon`). Paper: `Delta = 2`.
    pub notch_width: f64,
    /// Notch depth along the heading, below the disc's front point (every shape
    /// but `polygon`). Paper: `Delta = 2`.
    pub notch_depth: f64,
    /// **(option, not in MODEL.md)** The indentation's shape
    /// ([`crate::model::indentation`]): `"rectangle"` (default; the paper's
    /// square at the default sizes, bit for bit), `"v"`, `"trapezoid"`,
    /// `"rounded"` or `"polygon"`.
    #[serde(skip_serializing_if = "is_default")]
    pub notch_shape: ShapeKind,
    /// `notch_shape = "trapezoid"` only (required): the bottom wall's width at
    /// `u = R - notch_depth`, `d_s`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub notch_bottom_width: Option<f64>,
    /// `notch_shape = "rounded"` only: walls of the half-ellipse polyline
    /// (default 16, 2 to 64).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub notch_arc_segments: Option<usize>,
    /// `notch_shape = "polygon"` only (required): the vertices `[u, w]` in `d_s`
    /// from the cruiser centre (`u` along the heading, `w` across it), from the
    /// `-t` mouth corner to the `+t` one, both on the rim (within 0.01, then moved
    /// onto it); then
    /// `notch_width` and `notch_depth` stay unset.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub notch_vertices: Option<Vec<[f64; 2]>>,
    /// **(choice)** Mass over `(2R)^2` (the full disc's area, notch ignored). Default 1.
    pub mass_factor: f64,
    /// Let the cruiser rotate under frictional torques (moment of inertia
    /// `m_C R^2 / 2`); its notch, pocket and shift then follow the current heading.
    /// Default false: the paper's translating cruiser.
    pub rotates: bool,
}

impl Default for CruiserSpec {
    fn default() -> Self {
        Self {
            enabled: true,
            radius_fraction: 0.1,
            start: [0.0, -0.2],
            heading: [0.0, 1.0],
            notch_width: 2.0,
            notch_depth: 2.0,
            notch_shape: ShapeKind::Rectangle,
            notch_bottom_width: None,
            notch_arc_segments: None,
            notch_vertices: None,
            mass_factor: 1.0,
            rotates: false,
        }
    }
}

impl CruiserSpec {
    /// The cruiser this spec places in a box of side `l` (a validated spec).
    pub fn build(&self, l: f64) -> Cruiser {
        self.try_build(l)
            .unwrap_or_else(|e| panic!("the cruiser of a validated scenario: {e}"))
    }

    /// The cruiser this spec places in a box of side `l`; a bad notch is an
    /// error naming its key.
    pub fn try_build(&self, l: f64) -> Result<Cruiser, RangeError> {
        let r = self.radius_fraction * l;
        let mut c = self.build_at([self.start[0] * l, self.start[1] * l], r)?;
        c.mass *= self.mass_factor;
        Ok(c)
    }

    /// A cruiser of this spec's heading and indentation at `pos` with radius `r`
    /// (mass `(2R)^2`, before `mass_factor`).
    pub fn build_at(&self, pos: [f64; 2], r: f64) -> Result<Cruiser, RangeError> {
        let notch = Notch {
            width: self.notch_width,
            depth: self.notch_depth,
        };
        Cruiser::with_shape(pos, r, self.heading, notch, &self.shape()?)
    }

    /// The indentation's shape from the `notch_*` keys; a key that the shape does
    /// not take, or a missing one, is an error naming it.
    pub fn shape(&self) -> Result<Shape, RangeError> {
        let kind = self.notch_shape;
        let name = kind.name();
        let not_for = |key: &str, value: String, only: &str| RangeError {
            key: format!("cruiser.{key}"),
            value,
            allowed: format!("only with notch_shape = \"{only}\" (here \"{name}\")"),
        };
        let required = |key: &str| RangeError {
            key: format!("cruiser.{key}"),
            value: "missing".into(),
            allowed: format!("required with notch_shape = \"{name}\""),
        };
        if let (Some(b), false) = (self.notch_bottom_width, kind == ShapeKind::Trapezoid) {
            return Err(not_for("notch_bottom_width", b.to_string(), "trapezoid"));
        }
        if let (Some(n), false) = (self.notch_arc_segments, kind == ShapeKind::Rounded) {
            return Err(not_for("notch_arc_segments", n.to_string(), "rounded"));
        }
        if let (Some(v), false) = (&self.notch_vertices, kind == ShapeKind::Polygon) {
            return Err(not_for("notch_vertices", format!("{v:?}"), "polygon"));
        }
        Ok(match kind {
            ShapeKind::Rectangle => Shape::Rectangle,
            ShapeKind::V => Shape::V,
            ShapeKind::Trapezoid => Shape::Trapezoid {
                bottom_width: self
                    .notch_bottom_width
                    .ok_or_else(|| required("notch_bottom_width"))?,
            },
            ShapeKind::Rounded => Shape::Rounded {
                segments: self.notch_arc_segments.unwrap_or(DEFAULT_ARC_SEGMENTS),
            },
            ShapeKind::Polygon => {
                let d = Notch::default();
                for (key, v, dv) in [
                    ("notch_width", self.notch_width, d.width),
                    ("notch_depth", self.notch_depth, d.depth),
                ] {
                    if v != dv {
                        return Err(RangeError {
                            key: format!("cruiser.{key}"),
                            value: v.to_string(),
                            allowed: "unset with notch_shape = \"polygon\" (notch_vertices give the shape)".into(),
                        });
                    }
                }
                Shape::Polygon {
                    vertices: self
                        .notch_vertices
                        .clone()
                        .ok_or_else(|| required("notch_vertices"))?,
                }
            }
        })
    }
}

/// `[fire]`: FIRE minimisation for overlap removal (LAMMPS defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FireSpec {
    /// Steps with `P > 0` before the time step may grow.
    pub n_delay: u32,
    /// Time-step growth factor.
    pub f_inc: f64,
    /// Time-step shrink factor on `P <= 0`.
    pub f_dec: f64,
    /// Initial mixing parameter `alpha_0`.
    pub alpha0: f64,
    /// Mixing decay factor.
    pub f_alpha: f64,
    /// `dt_max / dt`.
    pub dt_max_factor: f64,
    /// Stop when no relative overlap (`delta / d_ij`, walls and cruiser alike) exceeds this.
    pub overlap_tolerance: f64,
    /// Give up after this many FIRE steps (reported).
    pub max_steps: u64,
    /// **(choice)** What to do when the overlaps cannot all be removed within
    /// `max_steps`: MODEL.md assumes the packing is below jamming, but with the
    /// cruiser inserted some configurations jam (measured: horizontal scene,
    /// configuration 0, largest relative overlap 1.7e-2 after 2e5 FIRE steps).
    /// `false` (default): go on to the settling under gravity, which compacts
    /// the packing anyway, and report `fire_converged = false`; `true`: stop
    /// with an error.
    pub stop_if_unconverged: bool,
}

impl Default for FireSpec {
    fn default() -> Self {
        Self {
            n_delay: 5,
            f_inc: 1.1,
            f_dec: 0.5,
            alpha0: 0.1,
            f_alpha: 0.99,
            dt_max_factor: 10.0,
            overlap_tolerance: 1e-6,
            max_steps: 200_000,
            stop_if_unconverged: false,
        }
    }
}

/// Where a shifted grain lands (`protocol.shift_landing`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ShiftLanding {
    /// MODEL.md: every pocketed grain moves by exactly `-(R + delta) e`, whether or
    /// not another grain is already there (default).
    #[default]
    Fixed,
    /// **(option, not in MODEL.md)** A grain that would land overlapping another
    /// grain moves on along `-e` to the first spot where it overlaps none (the
    /// grains are shifted one after the other). In the paper-size scenes the
    /// packing's weight presses grains 1-3 d_s deep into the soft body, and at
    /// `delta = 3.5` the fixed shift lands on them, adding stiff pair energy.
    /// The search is bounded: the landing centre must stay inside the body (so the
    /// body spring ejects it) and clear of every wall
    /// ([`crate::protocol::ejection::landing_limit`]); with no free spot before
    /// either bound the grain keeps the fixed landing. (The first version walked
    /// past both and landed grains in the walls: validation/paper/SENSITIVITY.md.)
    FirstFree,
    /// **(option, not in MODEL.md)** A grain that would land overlapping another
    /// grain turns about the cruiser's centre, at the distance of its fixed landing
    /// point, to the nearest angle where it overlaps none, its centre in the body's
    /// rear half and clear of every wall; with no such angle it keeps the fixed
    /// landing. The body spring depends only on that distance, so the body stores
    /// exactly what the fixed shift stores and only the landing on grains is
    /// removed. Built because `first_free` finds no free spot along `-e` at
    /// `delta = 3.5`, where the landing term lives (the soft body's rear is
    /// crowded with sunk-in grains up to its rim,
    /// [`crate::protocol::ejection::arc_free`]).
    Arc,
}

/// `[protocol]`: preparation, ejections and relaxation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProtocolSpec {
    /// Shift parameters `delta` (a pocketed particle moves by `-(R + delta) e`).
    pub deltas: Vec<f64>,
    /// Ejections per run (`N = 1..ejections`).
    pub ejections: u32,
    /// Independent configurations (packings).
    pub configurations: u32,
    /// **(choice)** Energy check interval `Delta_t` in time units (1000 = 1e5 steps).
    pub check_interval: f64,
    /// **(option, not in MODEL.md)** The check interval of the relaxations after
    /// an ejection only, in time units; absent (default): `check_interval`, as
    /// MODEL.md says. The settling under gravity keeps `check_interval`, so a
    /// campaign with a shorter relaxation interval starts from the same packings
    /// and its differences from MODEL.md's campaign are the stopping rule's alone
    /// (the error-against-run-time study, `validation/PERFORMANCE.md`; `--fast`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relax_check_interval: Option<f64>,
    /// Relaxation tolerance on `eta = |V(t) - V(t - Delta_t)| / |V(t - Delta_t)|`.
    pub tolerance: f64,
    /// **(choice, not in MODEL.md)** Longest relaxation after an ejection (time
    /// units); reaching it is reported as not converged and the run goes on. A
    /// safeguard, not physics: in the paper campaign every converged relaxation
    /// took 2000-6000 time units, so 20 000 leaves a margin of 3.3x. It was 50 000
    /// first, and the one run caught in a limit cycle at the notch mouth then spent
    /// 40 % of its scene's steps at the limit.
    pub max_time: f64,
    /// **(choice, not in MODEL.md)** Longest settling under gravity (step 4), time
    /// units; a settling that reaches it is reported as not converged. A fresh
    /// packing settles for longer than a relaxation (6000-14 000 time units in
    /// the paper campaign), so it has its own limit.
    pub settle_max_time: f64,
    /// **(option, not in MODEL.md)** Also require static force balance before a
    /// relaxation counts as converged: the net external force on the system
    /// (walls plus gravity, `|sum F| / W` with `W` the total weight), sampled every
    /// 10 steps, must stay below this value over a whole check interval. Absent
    /// (default): MODEL.md's `eta` criterion alone. The `eta` criterion can stop
    /// while a slowly damped collective oscillation on the undamped walls is left
    /// (a 1e-3 floor-force balance is reached 3000-5000 time units later).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_balance_tolerance: Option<f64>,
    /// **(option, not in MODEL.md)** Hold the cruiser at its start point while the
    /// packing settles under gravity (step 4), releasing it for the ejections.
    /// Default `false`: MODEL.md's step 4 with the cruiser free. The cruiser is
    /// denser than the loose FIRE packing and sinks while it compacts: 12-17 d_s
    /// in the paper-size scenes, down to the floor in some upward configurations,
    /// which the paper does not report.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub hold_cruiser_while_settling: bool,
    /// **(option, not in MODEL.md)** Where a shifted grain lands; see
    /// [`ShiftLanding`]. Default `"fixed"`, MODEL.md's shift.
    #[serde(skip_serializing_if = "is_default")]
    pub shift_landing: ShiftLanding,
}

/// Whether a value is its type's default (omitted from the effective scenario,
/// so the files of runs made before the key existed still match).
fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

impl Default for ProtocolSpec {
    fn default() -> Self {
        Self {
            deltas: vec![0.5, 2.0, 3.5],
            ejections: 20,
            configurations: 10,
            check_interval: 1000.0,
            relax_check_interval: None,
            tolerance: 1e-5,
            max_time: 20_000.0,
            settle_max_time: 50_000.0,
            force_balance_tolerance: None,
            hold_cruiser_while_settling: false,
            shift_landing: ShiftLanding::Fixed,
        }
    }
}

/// `[run]`: health checks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSpec {
    /// Health-check interval in steps.
    pub check_every: u64,
    /// Relative overlap (`delta / d_ij`) above which a run is stopped as blown up.
    pub max_overlap: f64,
}

impl Default for RunSpec {
    fn default() -> Self {
        Self {
            check_every: crate::engine::simulation::Simulation::DEFAULT_CHECK_EVERY,
            max_overlap: crate::engine::simulation::Simulation::DEFAULT_MAX_OVERLAP,
        }
    }
}

/// `[output]`: where results go.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Output directory (relative to the working directory). Empty: `output/<name>`.
    pub dir: String,
    /// Time-series stride in steps.
    pub series_stride: u64,
    /// **(choice)** How the end of phase I is found; see [`crate::analysis::phases`].
    pub phase_rule: crate::analysis::phases::PhaseRule,
    /// Trajectory (LAMMPS text dump, `runs/.../trajectory_NNN.dump` per ejection)
    /// stride in steps; 0 (the default) writes none. See `src/dump.rs`.
    pub trajectory_stride: u64,
    /// Add the `fx fy` columns to the trajectory.
    pub trajectory_forces: bool,
    /// Write the energy budget of every ejection (`runs/.../energy_NNN.csv`;
    /// `energy.csv` and `energy_by_delta.csv` in the summary): the shift energy by
    /// term and where it goes (see `analysis::budget`). Default true; it sums the
    /// dashpots' power at every step, which costs a few per cent.
    #[serde(skip_serializing_if = "is_true")]
    pub energy_budget: bool,
    /// Steps between two checkpoints of the settling under gravity
    /// (`prepared/config_KKK.checkpoint`; a killed preparation resumes from
    /// the last one, bit for bit); 0: none. Default [`CHECKPOINT_STRIDE`]. Not
    /// written to the effective scenario at its default (so it stays as before).
    #[serde(skip_serializing_if = "is_default_checkpoint_stride")]
    pub checkpoint_stride: u64,
}

/// Default `output.checkpoint_stride`: 1e5 steps (a checkpoint of the paper's
/// packing costs far less than 1 % of the 1e5 steps between two).
pub const CHECKPOINT_STRIDE: u64 = 100_000;

/// Smallest non-zero `output.checkpoint_stride`.
pub const MIN_CHECKPOINT_STRIDE: u64 = 100;

fn is_default_checkpoint_stride(v: &u64) -> bool {
    *v == CHECKPOINT_STRIDE
}

fn is_true(v: &bool) -> bool {
    *v
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            dir: String::new(),
            series_stride: 100,
            phase_rule: crate::analysis::phases::PhaseRule::Force,
            trajectory_stride: 0,
            trajectory_forces: false,
            energy_budget: true,
            checkpoint_stride: CHECKPOINT_STRIDE,
        }
    }
}

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// File format version; must be [`VERSION`].
    pub version: u32,
    /// Scene name (used for the default output directory).
    #[serde(default)]
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Master seed: configuration `k` uses a stream derived from it.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Contact-detection backend.
    #[serde(default)]
    pub backend: Backend,
    /// Contact-detection settings.
    #[serde(default)]
    pub detection: DetectionSpec,
    /// The physical model.
    #[serde(default)]
    pub model: ModelParams,
    /// The granular medium.
    #[serde(default)]
    pub packing: PackingSpec,
    /// The cruiser.
    #[serde(default)]
    pub cruiser: CruiserSpec,
    /// FIRE overlap removal.
    #[serde(default)]
    pub fire: FireSpec,
    /// The protocol.
    #[serde(default)]
    pub protocol: ProtocolSpec,
    /// Health checks.
    #[serde(default)]
    pub run: RunSpec,
    /// Outputs.
    #[serde(default)]
    pub output: OutputSpec,
}

fn default_seed() -> u64 {
    1
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            version: VERSION,
            name: "default".into(),
            description: String::new(),
            seed: default_seed(),
            backend: Backend::default(),
            detection: DetectionSpec::default(),
            model: ModelParams::default(),
            packing: PackingSpec::default(),
            cruiser: CruiserSpec::default(),
            fire: FireSpec::default(),
            protocol: ProtocolSpec::default(),
            run: RunSpec::default(),
            output: OutputSpec::default(),
        }
    }
}

impl Scenario {
    /// Read and validate a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|cause| ScenarioError::Io {
            file: path.to_path_buf(),
            cause,
        })?;
        let mut s = Self::parse(&text, path)?;
        if s.name.is_empty() {
            s.name = path
                .file_stem()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario".into());
        }
        Ok(s)
    }

    /// Parse and validate scenario text; `file` is only used in messages.
    pub fn parse(text: &str, file: &Path) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            file: file.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        s.validate().map_err(|range| ScenarioError::Range {
            file: file.to_path_buf(),
            range,
        })?;
        Ok(s)
    }

    /// Check every value against its range.
    pub fn validate(&self) -> Result<(), RangeError> {
        let range_err = |key: &str, value: String, allowed: &str| RangeError {
            key: key.into(),
            value,
            allowed: allowed.into(),
        };
        if self.version != VERSION {
            return Err(range_err(
                "version",
                self.version.to_string(),
                &format!("exactly {VERSION}"),
            ));
        }
        self.model.validate("model.")?;
        check_range(
            "detection.skin",
            self.detection.skin.unwrap_or(1.0),
            0.0,
            true,
            10.0,
            false,
        )?;
        check_range(
            "detection.pair_skin",
            self.detection.pair_skin.unwrap_or(0.0),
            0.0,
            false,
            10.0,
            false,
        )?;

        let p = &self.packing;
        if p.n_small + p.n_large == 0 || p.n_small + p.n_large > 50_000_000 {
            return Err(range_err(
                "packing.n_small + packing.n_large",
                (p.n_small + p.n_large).to_string(),
                "1 <= n_small + n_large <= 50000000",
            ));
        }
        check_range("packing.d_small", p.d_small, 0.01, false, 100.0, false)?;
        check_range("packing.d_large", p.d_large, 0.01, false, 100.0, false)?;
        check_range(
            "packing.packing_fraction",
            p.packing_fraction,
            0.0,
            true,
            0.9069,
            false,
        )?;

        // Checked even when the cruiser is disabled: a file never holds a bad value.
        let c = &self.cruiser;
        {
            check_range(
                "cruiser.radius_fraction",
                c.radius_fraction,
                0.0,
                true,
                0.5,
                true,
            )?;
            for (k, v) in [
                ("cruiser.start[0]", c.start[0]),
                ("cruiser.start[1]", c.start[1]),
            ] {
                check_range(k, v, -0.5, false, 0.5, false)?;
            }
            let hn = c.heading[0].hypot(c.heading[1]);
            if !(hn.is_finite() && hn > 1e-12) {
                return Err(range_err(
                    "cruiser.heading",
                    format!("{:?}", c.heading),
                    "a finite non-zero vector",
                ));
            }
            check_range("cruiser.mass_factor", c.mass_factor, 0.0, true, 1e6, false)?;
            let l = p.box_side();
            let r = c.radius_fraction * l;
            c.build_at([0.0; 2], r)?;
            let half = 0.5 * l;
            let reach = (c.start[0].abs().max(c.start[1].abs())) * l + r;
            if reach >= half {
                return Err(range_err(
                    "cruiser.start",
                    format!("{:?}", c.start),
                    &format!("|start| + radius_fraction < 0.5 (the cruiser must start inside the box; here it reaches {:.3} L)", reach / l),
                ));
            }
        }

        let f = &self.fire;
        check_range("fire.f_inc", f.f_inc, 1.0, false, 10.0, false)?;
        check_range("fire.f_dec", f.f_dec, 0.0, true, 1.0, true)?;
        check_range("fire.alpha0", f.alpha0, 0.0, false, 1.0, true)?;
        check_range("fire.f_alpha", f.f_alpha, 0.0, true, 1.0, false)?;
        check_range(
            "fire.dt_max_factor",
            f.dt_max_factor,
            1.0,
            false,
            1000.0,
            false,
        )?;
        check_range(
            "fire.overlap_tolerance",
            f.overlap_tolerance,
            0.0,
            true,
            1.0,
            false,
        )?;
        if f.max_steps == 0 {
            return Err(range_err("fire.max_steps", "0".into(), "max_steps >= 1"));
        }

        let pr = &self.protocol;
        if pr.deltas.is_empty() {
            return Err(range_err(
                "protocol.deltas",
                "[]".into(),
                "at least one value",
            ));
        }
        for d in &pr.deltas {
            check_range("protocol.deltas", *d, -100.0, false, 100.0, false)?;
        }
        if c.enabled {
            let cr = c.try_build(p.box_side())?;
            for d in &pr.deltas {
                cr.validate_shift("protocol.deltas", *d)?;
            }
            let fr = &self.model.friction;
            if (fr.cruiser.mu > 0.0 || fr.notch.mu > 0.0)
                && (cr.wall_count() > 3 || cr.smooth_joints() > 0)
            {
                return Err(range_err(
                    "cruiser.notch_shape",
                    format!(
                        "\"{}\" with {} walls, {} smooth joints",
                        c.notch_shape.name(),
                        cr.wall_count(),
                        cr.smooth_joints()
                    ),
                    "at most 3 notch walls meeting at corners with cruiser or notch friction (model.friction.cruiser.mu or model.friction.notch.mu > 0): the tangential histories hold 3 wall slots per grain, one per wall",
                ));
            }
        }
        if pr.configurations == 0 {
            return Err(range_err(
                "protocol.configurations",
                "0".into(),
                "configurations >= 1",
            ));
        }
        check_range(
            "protocol.check_interval",
            pr.check_interval,
            self.model.dt,
            false,
            1e7,
            false,
        )?;
        if let Some(t) = pr.relax_check_interval {
            check_range(
                "protocol.relax_check_interval",
                t,
                self.model.dt,
                false,
                1e7,
                false,
            )?;
        }
        check_range("protocol.tolerance", pr.tolerance, 0.0, true, 1.0, true)?;
        // A relaxation runs at least one of its own check intervals.
        check_range(
            "protocol.max_time",
            pr.max_time,
            pr.relax_check_interval.unwrap_or(pr.check_interval),
            false,
            1e9,
            false,
        )?;
        check_range(
            "protocol.settle_max_time",
            pr.settle_max_time,
            pr.check_interval,
            false,
            1e9,
            false,
        )?;
        if let Some(t) = pr.force_balance_tolerance {
            check_range("protocol.force_balance_tolerance", t, 0.0, true, 1.0, true)?;
            if self.model.gravity <= 0.0 {
                return Err(range_err(
                    "protocol.force_balance_tolerance",
                    format!("{t} with model.gravity = {}", self.model.gravity),
                    "only with model.gravity > 0 (it is relative to the weight)",
                ));
            }
        }

        if self.run.check_every == 0 {
            return Err(range_err("run.check_every", "0".into(), "check_every >= 1"));
        }
        check_range(
            "run.max_overlap",
            self.run.max_overlap,
            0.0,
            true,
            1e3,
            false,
        )?;
        if self.output.series_stride == 0 {
            return Err(range_err(
                "output.series_stride",
                "0".into(),
                "series_stride >= 1",
            ));
        }
        let cs = self.output.checkpoint_stride;
        if cs != 0 && cs < MIN_CHECKPOINT_STRIDE {
            return Err(range_err(
                "output.checkpoint_stride",
                cs.to_string(),
                &format!("0 (no checkpoints) or >= {MIN_CHECKPOINT_STRIDE} steps"),
            ));
        }
        Ok(())
    }

    /// Resolve a scenario argument: an existing path, else `scenarios/<name>`.
    pub fn resolve(arg: &str) -> PathBuf {
        let p = PathBuf::from(arg);
        if p.exists() {
            return p;
        }
        let in_dir = Path::new("scenarios").join(arg);
        if in_dir.exists() {
            return in_dir;
        }
        let with_ext = Path::new("scenarios").join(format!("{arg}.toml"));
        if with_ext.exists() {
            return with_ext;
        }
        p
    }

    /// Steps per energy check of the settling, `Delta_t / dt`, rounded.
    pub fn steps_per_check(&self) -> u64 {
        self.steps_of(self.protocol.check_interval)
    }

    /// Steps per energy check of a relaxation after an ejection
    /// (`relax_check_interval`, else `check_interval`).
    pub fn relax_steps_per_check(&self) -> u64 {
        self.steps_of(
            self.protocol
                .relax_check_interval
                .unwrap_or(self.protocol.check_interval),
        )
    }

    /// A time interval in whole steps (at least one).
    fn steps_of(&self, interval: f64) -> u64 {
        (interval / self.model.dt).round().max(1.0) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimal_file_takes_paper_defaults() {
        let s = Scenario::parse("version = 1\n", Path::new("x.toml")).unwrap();
        assert_eq!(s.model, ModelParams::default());
        assert_eq!(s.protocol.deltas, vec![0.5, 2.0, 3.5]);
        assert!((s.packing.box_side() - 75.60).abs() < 0.01);
        assert_eq!(s.steps_per_check(), 100_000);
    }

    #[test]
    fn unknown_key_is_named() {
        let e = Scenario::parse("version = 1\n[model]\ndtt = 0.1\n", Path::new("bad.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.toml") && e.contains("dtt"), "{e}");
    }
}
