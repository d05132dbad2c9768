//! Command-line interface: a thin layer over the `cruiser` library.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use cruiser::commands;
use cruiser::io::scenario::Scenario;
use cruiser::io::state_file;
use std::path::PathBuf;

/// Simulator of a self-propelled cruiser in 2D granular media under gravity
/// (G.-J. J. Gao's model). Reduced units: d_s = m_s = eps = 1.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene end to end: prepare packings, eject, relax, write CSVs, plots and
    /// a summary. Rerunning the same command resumes an interrupted run.
    Scenario(commands::scenario::ScenarioArgs),
    /// Aggregate whatever runs (or shards) are in an output directory; say which are missing.
    Summarize {
        /// Output directory of a `scenario` run (holds scenario.toml).
        dir: PathBuf,
    },
    /// Write every particle's force and energy terms and the cruiser's total force (CSV).
    Forces {
        /// State file (CSV, as written by the simulator).
        state: PathBuf,
        /// Take the model parameters from this scenario (default: the paper's).
        #[arg(long)]
        scenario: Option<String>,
        /// Output CSV (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Integrate plain dynamics from a state and write the final state.
    Simulate {
        /// State file to start from.
        state: PathBuf,
        /// Number of steps.
        #[arg(long)]
        steps: u64,
        /// Take the model and backend from this scenario (default: the paper's).
        #[arg(long)]
        scenario: Option<String>,
        /// Final state file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw a state as a picture like the paper's Fig. 1 (SVG or PNG by extension):
    /// small discs dark grey, large light grey, the notched cruiser, pocket
    /// particles red, the box and a gravity arrow.
    Render {
        /// State file (CSV).
        state: PathBuf,
        /// Output picture, `.svg` or `.png`.
        out: PathBuf,
        /// Width in pixels (default 800 for SVG, 1200 for PNG).
        #[arg(long)]
        width: Option<u32>,
    },
    /// One ejection as a movie (GIF, or MP4 with ffmpeg): from a trajectory dump, or
    /// ejection 1 of a run directory re-simulated from its prepared packing.
    Movie(commands::movie::MovieArgs),
    /// One self-contained HTML page of a campaign (DIR/report.html): scenario, table,
    /// figures, failures, links to the CSVs, and what is missing.
    Report {
        /// Output directory of a campaign.
        dir: PathBuf,
    },
    /// Import a packing from a LAMMPS data file (atom_style sphere) or a LAMMPS text
    /// dump (radius or diameter column), checked against a scenario, as a state file.
    Import {
        /// LAMMPS data file or text dump (told apart by content; a dump's last frame is used).
        file: PathBuf,
        /// The scene the packing must fit (box side L, particle sizes, cruiser).
        #[arg(long)]
        scenario: String,
        /// State file to write.
        #[arg(long)]
        out: PathBuf,
        /// Accept particle diameters other than the scene's d_small and d_large.
        #[arg(long)]
        any_sizes: bool,
        /// Relative tolerance on the box side against the scene's L.
        #[arg(long, default_value_t = 1e-6)]
        box_tolerance: f64,
    },
    /// Time the step on the paper's relaxed packing with every backend (and LAMMPS),
    /// or the scaling study. Prints ratios measured in the same run.
    Bench {
        /// One JSON object per line.
        #[arg(long)]
        json: bool,
        /// Also time LAMMPS on the same state (needs `lmp` on PATH).
        #[arg(long)]
        lammps: bool,
        /// Timed steps of native, rapier amortised and LAMMPS.
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Timed steps of rapier every-step (0 skips it).
        #[arg(long, default_value_t = 100)]
        every_step_steps: u64,
        /// Bench a jittered-lattice packing of N discs instead of the paper state.
        #[arg(long)]
        particles: Option<usize>,
        /// Scaling study: N = 1e3, 1e4, 1e5, 1e6 discs, cost per particle-step and memory.
        #[arg(long)]
        scaling: bool,
        /// Largest N of the scaling study.
        #[arg(long, default_value_t = 1_000_000)]
        scaling_max: usize,
        /// Native backend only.
        #[arg(long)]
        native_only: bool,
        /// Verlet skin / rapier prediction distance.
        #[arg(long, default_value_t = cruiser::engine::detection::native::VerletList::DEFAULT_SKIN)]
        skin: f64,
        /// Repetitions of the force-pass micro-benchmark (0 skips it).
        #[arg(long, default_value_t = 500)]
        kernel_reps: u32,
        /// Prepared bench state (prepared and saved there if missing).
        #[arg(long, default_value = cruiser::commands::bench::BENCH_STATE)]
        state: PathBuf,
        /// Timings per backend and workload, interleaved; the least CPU time is kept.
        #[arg(long, default_value_t = 3)]
        rounds: u32,
        /// Also time every workload on two threads against one (wall clock, bit-identical).
        #[arg(long)]
        threads: bool,
        /// Start of the settling workload (the state after FIRE; computed and saved there if missing).
        #[arg(long, default_value = cruiser::commands::bench::SETTLING_STATE)]
        settling_state: PathBuf,
        /// The pair kernel's skin of every timed run ([detection] pair_skin; 0: every
        /// candidate pair; default: the tuned one).
        #[arg(long)]
        pair_skin: Option<f64>,
        /// Keep the energy budget in every timed run, as a campaign does by default
        /// ([output] energy_budget).
        #[arg(long)]
        budget: bool,
    },
    /// Stress around the cruiser: per-particle stress, its surface load, coarse-grained
    /// fields (lab and cruiser frame) and force chains at the phase boundaries of one
    /// re-simulated ejection per starting state (before the shift, just after, end of
    /// phase I, end of phase II, relaxed), averaged per delta; maps as SVG and PNG.
    /// Rerunning resumes (finished ejections are kept under OUT/snapshots).
    Stress {
        /// A state file, or an output directory of `cruiser scenario` (one ejection
        /// from every run's latest state and/or prepared configuration).
        input: PathBuf,
        /// Scenario of a state file (default: the scenario.toml of the output
        /// directory it lies in, else the paper's).
        #[arg(long)]
        scenario: Option<String>,
        /// Deltas to eject with (comma separated; default: the scenario's).
        #[arg(long, value_delimiter = ',')]
        deltas: Option<Vec<f64>>,
        /// Starting states of an output directory: latest, prepared or both.
        #[arg(long, default_value = "latest", value_parser = commands::stress::Source::parse)]
        from: commands::stress::Source,
        /// Output directory (default: DIR/stress, or STATE.stress beside a state file).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Analyse the state as it is (no ejection).
        #[arg(long)]
        state_only: bool,
        /// Lucy kernel cutoff of the fields, in d_s (standard deviation 0.30 x cutoff).
        #[arg(long, default_value_t = 3.0)]
        cutoff: f64,
        /// Grid spacing of the fields, in d_s (default: cutoff / 10).
        #[arg(long)]
        spacing: Option<f64>,
        /// Half side of the cruiser-frame window, in cruiser radii.
        #[arg(long, default_value_t = 2.5)]
        window: f64,
        /// Pixel side of the raster that measures the per-particle cells, in d_s.
        #[arg(long, default_value_t = 0.025)]
        pixel: f64,
        /// A cell reaches at most this far beyond its disc, in d_s.
        #[arg(long, default_value_t = 0.5)]
        cap: f64,
        /// Worker threads (default: all cores).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// No progress lines.
        #[arg(long)]
        quiet: bool,
    },
    /// Run the validation checks (LAMMPS, error vs run time, stability, backend and
    /// analytic agreement), print a table and write validation/REPORT.md.
    Validate {
        /// Quick variants only (what CI runs).
        #[arg(long)]
        quick: bool,
        /// Also print one JSON object per check and line.
        #[arg(long)]
        json: bool,
        /// Run one section only: 1/lammps, 2/convergence, 3/stability, 4/agreement.
        #[arg(long)]
        only: Option<String>,
        /// Output directory of the report and figures (default: validation/ for the
        /// full run, output/validation-quick or output/validation-partial with
        /// --quick or --only, which never write over a full report).
        #[arg(long, visible_alias = "output")]
        out: Option<PathBuf>,
    },
}

fn load_scenario(arg: Option<&str>) -> Result<Scenario> {
    match arg {
        None => Ok(Scenario::default()),
        Some(a) => Ok(Scenario::load(&Scenario::resolve(a))?),
    }
}

fn main() {
    if let Err(e) = real_main() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn real_main() -> Result<()> {
    match Cli::parse().command {
        Command::Scenario(args) => commands::scenario::run(args)?,
        Command::Summarize { dir } => {
            let sc = Scenario::load(&dir.join("scenario.toml")).with_context(|| {
                format!(
                    "{} does not look like a scenario output directory",
                    dir.display()
                )
            })?;
            let text = commands::summarize::summarize(&sc, &dir)?;
            print!("{text}");
        }
        Command::Forces {
            state,
            scenario,
            out,
        } => {
            let sc = load_scenario(scenario.as_deref())?;
            let sys = state_file::read(&state)?;
            let text = commands::forces::forces_csv(&sc, &sys)?;
            match out {
                Some(p) => cruiser::io::output::atomic_write(&p, text.as_bytes())
                    .with_context(|| p.display().to_string())?,
                None => print!("{text}"),
            }
        }
        Command::Simulate {
            state,
            steps,
            scenario,
            out,
        } => {
            let sc = load_scenario(scenario.as_deref())?;
            let sys = state_file::read(&state)?;
            let mut sim = cruiser::protocol::simulation(&sc, sys)?;
            let t = std::time::Instant::now();
            let res = sim.run(steps);
            state_file::write(&sim.sys, &out)?;
            if let Err(e) = res {
                bail!(
                    "{e} (the state at the stop was written to {})",
                    out.display()
                );
            }
            eprintln!(
                "{} steps of {} particles in {:.2} s ({:.3e} particle-steps/s), backend {}; final state {}",
                steps,
                sim.sys.particles.len(),
                t.elapsed().as_secs_f64(),
                steps as f64 * sim.sys.particles.len() as f64 / t.elapsed().as_secs_f64(),
                sim.backend_name(),
                out.display()
            );
        }
        Command::Movie(args) => {
            let said = commands::movie::run(&args)?;
            eprintln!("{said}");
        }
        Command::Report { dir } => {
            let p = commands::report::write(&dir)?;
            eprintln!("report written to {}", p.display());
        }
        Command::Render { state, out, width } => {
            let sys = state_file::read(&state)?;
            let png = out
                .extension()
                .is_some_and(|x| x.eq_ignore_ascii_case("png"));
            let opt = cruiser::io::render::RenderOptions {
                width: width.unwrap_or(if png { 1200 } else { 800 }),
                ..Default::default()
            };
            cruiser::io::render::render_to_file(&sys, &out, &opt)?;
            eprintln!(
                "{}: {} particles{} drawn to {}",
                state.display(),
                sys.particles.len(),
                if sys.cruiser.is_some() {
                    " and the cruiser"
                } else {
                    ""
                },
                out.display()
            );
        }
        Command::Import {
            file,
            scenario,
            out,
            any_sizes,
            box_tolerance,
        } => {
            let sc = load_scenario(Some(&scenario))?;
            let opt = cruiser::io::import::ImportOptions {
                any_sizes,
                box_tolerance,
            };
            let sys = cruiser::io::import::import_file(&file, &sc, &opt)?;
            state_file::write(&sys, &out)?;
            eprintln!(
                "{}: {} particles, {}; box side {}; state written to {}",
                file.display(),
                sys.particles.len(),
                if sys.cruiser.is_some() {
                    "with the cruiser"
                } else {
                    "NO cruiser (no atom has the scene's cruiser diameter 2R)"
                },
                sys.sim_box.side,
                out.display()
            );
        }
        Command::Bench {
            json,
            lammps,
            steps,
            every_step_steps,
            particles,
            scaling,
            scaling_max,
            native_only,
            skin,
            kernel_reps,
            state,
            settling_state,
            rounds,
            threads,
            pair_skin,
            budget,
        } => {
            cruiser::commands::bench::run(&cruiser::commands::bench::BenchOptions {
                json,
                lammps,
                steps,
                every_step_steps,
                particles,
                scaling,
                scaling_max,
                state,
                native_only,
                skin,
                kernel_reps,
                settling_state,
                rounds,
                threads,
                pair_skin,
                budget,
            })?;
        }
        Command::Stress {
            input,
            scenario,
            deltas,
            from,
            out,
            state_only,
            cutoff,
            spacing,
            window,
            pixel,
            cap,
            threads,
            quiet,
        } => {
            use cruiser::analysis::stress::snapshot::StressSpec;
            let mut spec = StressSpec {
                cutoff,
                spacing: spacing.unwrap_or(cutoff / 10.0),
                window,
                ..StressSpec::default()
            };
            spec.cells.pixel = pixel;
            spec.cells.cap = cap;
            let text = commands::stress::run(&commands::stress::StressArgs {
                input,
                scenario,
                deltas,
                from,
                out,
                state_only,
                spec,
                threads,
                quiet,
            })?;
            print!("{text}");
        }
        Command::Validate {
            quick,
            json,
            only,
            out,
        } => {
            use cruiser::commands::validation;
            let sections: Vec<u8> = match only {
                Some(o) => vec![validation::parse_section(&o).with_context(|| {
                    format!("unknown section `{o}`: expected 1-4 or lammps, convergence, stability, agreement")
                })?],
                None => validation::SECTIONS.iter().map(|s| s.0).collect(),
            };
            let partial = sections.len() < validation::SECTIONS.len();
            let out = validation::report_dir(out.as_deref(), quick, partial)
                .map_err(anyhow::Error::msg)?;
            let settings = validation::check::Settings {
                quick,
                work_dir: out.join("work"),
                out_dir: out,
                verbose: true,
            };
            let mut results = Vec::new();
            for n in sections {
                let r = validation::run_section(n, &settings);
                if json {
                    for c in &r.checks {
                        println!("{}", c.json());
                    }
                }
                results.push((n, r));
            }
            let table = validation::table(&results);
            if json {
                eprint!("{table}");
            } else {
                print!("{table}");
            }
            let path = validation::write_report(&results, &settings)?;
            let failed: Vec<String> = results
                .iter()
                .flat_map(|r| r.1.checks.iter())
                .filter(|c| !c.passed)
                .map(|c| c.name.clone())
                .collect();
            eprintln!("report written to {}", path.display());
            if !failed.is_empty() {
                bail!("{} check(s) failed: {}", failed.len(), failed.join(", "));
            }
        }
    }
    Ok(())
}
