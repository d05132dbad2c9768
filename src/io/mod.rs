//! Input and output: every file format of the program.
//!
//! - [`scenario`]: scenario files (TOML) into the engine's and protocol's parameters
//! - [`state_file`]: state files (CSV, bit-exact round trip)
//! - [`lammps`]: LAMMPS data files and inputs, running `lmp`, reading its dumps,
//!   and the cross-check of our engine against it
//! - [`dump`], [`import`]: trajectory dumps (LAMMPS text format), import of LAMMPS
//!   data files and dumps
//! - [`render`], [`plots`]: pictures of a configuration, figures of a campaign
//! - [`movie`]: movies of an ejection (GIF, MP4 through `ffmpeg`)
//! - [`output`]: atomic file writes
//! - [`stress_maps`], [`stress_csv`], [`load_plot`]: stress maps (heatmaps with
//!   colour bars, force chains), stress tables, the cruiser's surface load;
//!   [`heatmap`] and [`bitmap_text`] are their colour maps, PNG encoding and glyphs
//! - [`drawing`]: the SVG spelling and plotters primitives pictures and maps share

pub mod bitmap_text;
pub mod drawing;
pub mod dump;
pub mod heatmap;
pub mod import;
pub mod lammps;
pub mod load_plot;
pub mod movie;
pub mod output;
pub mod plots;
pub mod render;
pub mod scenario;
pub mod state_file;
pub mod stress_csv;
pub mod stress_maps;
