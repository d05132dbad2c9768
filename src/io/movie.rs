//! Movies of an ejection: frames drawn like [`crate::io::render`] (the same
//! picture, with this ejection's grains in their own colour), a caption line
//! (time since the shift, the phase, the cruiser's velocity along its heading),
//! a time bar shaded by phase, optionally the force chains; written as an
//! animated GIF (the `gif` crate, a fixed palette) or, through `ffmpeg` when it
//! is on the PATH, as MP4.
//!
//! Frames are rasterised on all cores (plotters' bitmap backend, text with the
//! public-domain 8x8 font of `font8x8`: the bitmap backend has no fonts) and
//! LZW-compressed in parallel; only the final write is sequential.

use crate::io::render::{self, Prim, Rgb};
use crate::model::system::System;
use plotters::prelude::*;
use rayon::prelude::*;
use std::io::Write as _;
use std::path::Path;

/// This ejection's grains (shifted into the cruiser's rear).
pub const EJECTED: Rgb = (255, 150, 0);
/// Force chains.
pub const CHAIN: Rgb = (20, 20, 20);
/// Phase colours of the time bar, as in the series figures: I, II, III.
pub const PHASE: [Rgb; 3] = [(250, 200, 140), (160, 190, 240), (200, 200, 200)];

/// The fixed palette every frame is drawn in (the GIF's global palette).
const PALETTE: [Rgb; 12] = [
    render::PAPER,
    render::INK,
    render::SMALL,
    render::LARGE,
    render::POCKET,
    render::CRUISER,
    EJECTED,
    CHAIN,
    PHASE[0],
    PHASE[1],
    PHASE[2],
    (120, 120, 120),
];

/// One frame: the state and what the caption says.
#[derive(Debug, Clone)]
pub struct MovieFrame {
    /// The state to draw.
    pub sys: System,
    /// Time since the shift.
    pub t: f64,
    /// Cruiser velocity along its heading.
    pub velocity: f64,
    /// Force chains: segments (world coordinates) and their normal force.
    pub chains: Vec<([f64; 2], [f64; 2], f64)>,
}

/// Options of a movie.
#[derive(Debug, Clone)]
pub struct MovieOptions {
    /// Frame width in pixels.
    pub width: u32,
    /// Frames per second.
    pub fps: u32,
    /// Ids of this ejection's grains.
    pub ejected: Vec<u64>,
    /// End of phase I and of phase II (time since the shift), if known.
    pub phases: Option<[f64; 2]>,
    /// The time the bar spans (the last frame's time).
    pub t_end: f64,
    /// A title for the caption's first line.
    pub title: String,
}

/// Which phase `t` is in: 0, 1, 2 for I, II, III (I if unknown).
pub fn phase_of(t: f64, phases: Option<[f64; 2]>) -> usize {
    match phases {
        None => 0,
        Some([a, b]) => {
            if t < a {
                0
            } else if t < b {
                1
            } else {
                2
            }
        }
    }
}

/// The caption of a frame.
pub fn caption(f: &MovieFrame, o: &MovieOptions) -> String {
    let ph = if o.phases.is_some() {
        ["I", "II", "III"][phase_of(f.t, o.phases)]
    } else {
        "?"
    };
    format!("t = {:.2}  phase {ph:<3}  v_e = {:+.3e}", f.t, f.velocity)
}

/// Draw `text` into an RGB buffer at `(x, y)` (top left), `scale` pixels per font pixel.
fn text(buf: &mut [u8], (w, h): (u32, u32), (x, y): (u32, u32), scale: u32, s: &str, c: Rgb) {
    for (k, ch) in s.chars().enumerate() {
        let glyph = font8x8::legacy::BASIC_LEGACY[(ch as usize).min(127)];
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let px = x + (k as u32 * 8 + col) * scale + dx;
                        let py = y + row as u32 * scale + dy;
                        if px < w && py < h {
                            let i = 3 * (py * w + px) as usize;
                            buf[i..i + 3].copy_from_slice(&[c.0, c.1, c.2]);
                        }
                    }
                }
            }
        }
    }
}

/// Index of the cruiser's polygon among the picture's primitives.
fn cruiser_index(prims: &[Prim]) -> Option<usize> {
    prims
        .iter()
        .position(|q| matches!(q, Prim::Polygon { fill: Some(c), .. } if *c == render::CRUISER))
}

/// Font scale (pixels per font pixel) for a frame width.
fn font_scale(width: u32) -> u32 {
    (width / 600).max(1)
}

/// Frame size for `opt.width` and a box like `sys`'s: the picture plus the caption.
fn frame_size(sys: &System, o: &MovieOptions) -> (u32, u32, u32) {
    let pic = render::picture(sys, &render_options(o));
    let scale = font_scale(o.width);
    let caption_h = 2 * 10 * scale + 12 * scale;
    // Even sizes: ffmpeg's yuv420p needs them.
    let w = pic.width & !1;
    let h = (pic.height + caption_h + 1) & !1;
    (w, h, pic.height)
}

fn render_options(o: &MovieOptions) -> render::RenderOptions {
    render::RenderOptions {
        width: o.width,
        gravity_arrow: true,
        caption: None,
        highlight: o.ejected.clone(),
        highlight_color: EJECTED,
    }
}

/// Rasterise one frame to RGB (`width x height x 3`).
pub fn rasterise(f: &MovieFrame, o: &MovieOptions) -> Result<(u32, u32, Vec<u8>), String> {
    let (w, h, pic_h) = frame_size(&f.sys, o);
    let mut pic = render::picture(&f.sys, &render_options(o));
    pic.width = w;
    pic.height = h;
    if !f.chains.is_empty() {
        // The same map from world to pixels as the picture's.
        let l = f.sys.sim_box.side;
        let half = 0.5 * l;
        let ww = o.width.max(100) as f64;
        let margin = 0.03 * ww;
        let s = (ww - 2.0 * margin - 0.08 * ww) / l;
        let px = |p: [f64; 2]| [margin + (p[0] + half) * s, margin + (half - p[1]) * s];
        let fmax = f.chains.iter().map(|c| c.2).fold(0.0, f64::max);
        // Drawn over the discs, under the cruiser.
        let at = cruiser_index(&pic.prims).unwrap_or(pic.prims.len());
        let mut lines: Vec<Prim> = f
            .chains
            .iter()
            .filter(|c| c.2 > 0.15 * fmax)
            .map(|&(a, b, fc)| Prim::Line {
                pts: vec![px(a), px(b)],
                color: CHAIN,
                width: (3.0 * fc / fmax).max(1.0),
            })
            .collect();
        let tail = pic.prims.split_off(at);
        pic.prims.append(&mut lines);
        pic.prims.extend(tail);
    }
    // This ejection's grains were shifted into the cruiser's rear: draw them
    // over the cruiser, or they would not be seen.
    if let Some(ci) = cruiser_index(&pic.prims) {
        let head: Vec<Prim> = pic.prims.drain(..ci).collect();
        let (ej, rest): (Vec<Prim>, Vec<Prim>) = head
            .into_iter()
            .partition(|q| matches!(q, Prim::Circle { fill, .. } if *fill == EJECTED));
        let n = rest.len();
        pic.prims.splice(0..0, rest);
        // After the cruiser polygon, now at index n.
        pic.prims.splice(n + 1..n + 1, ej);
    }
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        render::draw(&pic, &root)?;
        // The time bar under the picture, shaded by phase, with a cursor.
        let bar_y = pic_h as i32 + 2;
        let bar_h = font_scale(o.width) as i32 * 6;
        let x0 = (0.03 * o.width as f64) as i32;
        let x1 = w as i32 - x0;
        let tx = |t: f64| x0 + ((t / o.t_end.max(1e-12)).clamp(0.0, 1.0) * (x1 - x0) as f64) as i32;
        let bounds = match o.phases {
            Some([a, b]) => [0.0, a, b, o.t_end],
            None => [0.0, o.t_end, o.t_end, o.t_end],
        };
        let e = |x: DrawingAreaErrorKind<_>| x.to_string();
        for k in 0..3 {
            let c = PHASE[k];
            root.draw(&Rectangle::new(
                [(tx(bounds[k]), bar_y), (tx(bounds[k + 1]), bar_y + bar_h)],
                RGBColor(c.0, c.1, c.2).filled(),
            ))
            .map_err(e)?;
        }
        let cx = tx(f.t);
        root.draw(&Rectangle::new(
            [(cx - 1, bar_y - 2), (cx + 1, bar_y + bar_h + 2)],
            BLACK.filled(),
        ))
        .map_err(e)?;
        root.present().map_err(e)?;
    }
    let scale = font_scale(o.width);
    let y = pic_h + 4 + 6 * scale + 4;
    text(
        &mut buf,
        (w, h),
        ((0.03 * o.width as f64) as u32, y),
        scale,
        &caption(f, o),
        render::INK,
    );
    text(
        &mut buf,
        (w, h),
        ((0.03 * o.width as f64) as u32, y + 10 * scale),
        scale,
        &o.title,
        (120, 120, 120),
    );
    Ok((w, h, buf))
}

/// Map an RGB buffer to palette indices (exact colours are the rule; anything
/// else, e.g. a blended edge, goes to the nearest palette colour).
pub fn to_indices(rgb: &[u8]) -> Vec<u8> {
    let mut last: ([u8; 3], u8) = ([255, 255, 255], 0);
    rgb.chunks_exact(3)
        .map(|p| {
            let c = [p[0], p[1], p[2]];
            if c == last.0 {
                return last.1;
            }
            let k = PALETTE
                .iter()
                .enumerate()
                .min_by_key(|(_, q)| {
                    let d = |a: u8, b: u8| (a as i32 - b as i32).pow(2);
                    d(c[0], q.0) + d(c[1], q.1) + d(c[2], q.2)
                })
                .map(|(k, _)| k as u8)
                .unwrap_or(0);
            last = (c, k);
            k
        })
        .collect()
}

/// A movie could not be written.
#[derive(Debug, thiserror::Error)]
pub enum MovieError {
    /// Drawing or encoding failed.
    #[error("{file}: {message}")]
    Write {
        /// The file.
        file: String,
        /// The cause.
        message: String,
    },
}

/// Write `frames` as a GIF (`.gif`) or, with `ffmpeg`, an MP4 (`.mp4`).
pub fn write_movie(path: &Path, frames: &[MovieFrame], o: &MovieOptions) -> Result<(), MovieError> {
    let werr = |message: String| MovieError::Write {
        file: path.display().to_string(),
        message,
    };
    if frames.is_empty() {
        return Err(werr("no frames to write".into()));
    }
    let ext = path
        .extension()
        .map(|x| x.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| werr(e.to_string()))?;
    }
    match ext.as_str() {
        "gif" => write_gif(path, frames, o).map_err(werr),
        "mp4" => write_mp4(path, frames, o).map_err(werr),
        _ => Err(werr(
            "unknown movie format (use a .gif or .mp4 file name)".into(),
        )),
    }
}

fn write_gif(path: &Path, frames: &[MovieFrame], o: &MovieOptions) -> Result<(), String> {
    let palette: Vec<u8> = PALETTE.iter().flat_map(|c| [c.0, c.1, c.2]).collect();
    // Rasterise and compress in parallel, in chunks (bounded memory).
    let delay = (100.0 / o.fps.max(1) as f64).round().max(2.0) as u16;
    let tmp = path.with_extension("gif.tmp");
    let file = std::fs::File::create(&tmp).map_err(|e| e.to_string())?;
    let mut enc: Option<gif::Encoder<std::io::BufWriter<std::fs::File>>> = None;
    let mut file = Some(std::io::BufWriter::new(file));
    for chunk in frames.chunks(64) {
        let encoded: Vec<Result<(u16, u16, gif::Frame<'static>), String>> = chunk
            .par_iter()
            .map(|f| {
                let (w, h, rgb) = rasterise(f, o)?;
                let mut fr =
                    gif::Frame::from_indexed_pixels(w as u16, h as u16, to_indices(&rgb), None);
                fr.delay = delay;
                fr.make_lzw_pre_encoded();
                Ok((w as u16, h as u16, fr))
            })
            .collect();
        for r in encoded {
            let (w, h, fr) = r?;
            if enc.is_none() {
                let mut e = gif::Encoder::new(file.take().expect("file"), w, h, &palette)
                    .map_err(|e| e.to_string())?;
                e.set_repeat(gif::Repeat::Infinite)
                    .map_err(|e| e.to_string())?;
                enc = Some(e);
            }
            enc.as_mut()
                .expect("encoder")
                .write_lzw_pre_encoded_frame(&fr)
                .map_err(|e| e.to_string())?;
        }
    }
    let mut w = enc
        .expect("at least one frame")
        .into_inner()
        .map_err(|e| e.to_string())?;
    w.flush().map_err(|e| e.to_string())?;
    drop(w);
    std::fs::rename(&tmp, path).map_err(|e| e.to_string())
}

/// Whether `ffmpeg` is on the PATH.
pub fn ffmpeg_available() -> bool {
    std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("ffmpeg").is_file()))
}

fn write_mp4(path: &Path, frames: &[MovieFrame], o: &MovieOptions) -> Result<(), String> {
    if !ffmpeg_available() {
        return Err(
            "MP4 needs `ffmpeg` on the PATH (Debian package ffmpeg); write a .gif instead".into(),
        );
    }
    let (w, h, _) = frame_size(&frames[0].sys, o);
    let mut child = std::process::Command::new("ffmpeg")
        .args([
            "-y",
            "-loglevel",
            "error",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-s",
        ])
        .arg(format!("{w}x{h}"))
        .args([
            "-r",
            &o.fps.max(1).to_string(),
            "-i",
            "-",
            "-pix_fmt",
            "yuv420p",
            "-vcodec",
            "libx264",
        ])
        .arg(path)
        .stdin(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| format!("ffmpeg: {e}"))?;
    let mut stdin = child.stdin.take().expect("piped");
    for chunk in frames.chunks(64) {
        let rgb: Vec<Result<Vec<u8>, String>> = chunk
            .par_iter()
            .map(|f| rasterise(f, o).map(|r| r.2))
            .collect();
        for r in rgb {
            stdin.write_all(&r?).map_err(|e| format!("ffmpeg: {e}"))?;
        }
    }
    drop(stdin);
    let st = child.wait().map_err(|e| e.to_string())?;
    if !st.success() {
        return Err(format!("ffmpeg failed: {st}"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::cruiser::{Cruiser, Notch};
    use crate::model::particles::Particles;
    use crate::model::walls::SimBox;

    fn frame(t: f64) -> MovieFrame {
        let mut p = Particles::default();
        p.push(1, 1.0, 1.0, [-5.0, 5.0], [0.0; 2]);
        p.push(2, 1.4, 1.96, [5.0, 5.0], [0.0; 2]);
        p.push(3, 1.0, 1.0, [-2.0, 0.0], [0.0; 2]); // ejected (inside the rear)
        MovieFrame {
            sys: System {
                sim_box: SimBox::new(20.0),
                particles: p,
                cruiser: Some(Cruiser::new([0.0, 0.0], 4.0, [1.0, 0.0], Notch::default())),
                time: t,
            },
            t,
            velocity: 1e-3,
            chains: vec![],
        }
    }

    fn options() -> MovieOptions {
        MovieOptions {
            width: 300,
            fps: 20,
            ejected: vec![3],
            phases: Some([1.0, 3.0]),
            t_end: 5.0,
            title: "test".into(),
        }
    }

    #[test]
    fn phases_and_caption() {
        let o = options();
        assert_eq!(phase_of(0.5, o.phases), 0);
        assert_eq!(phase_of(2.0, o.phases), 1);
        assert_eq!(phase_of(3.0, o.phases), 2);
        assert_eq!(phase_of(9.0, None), 0);
        let c = caption(&frame(2.0), &o);
        assert!(
            c.contains("t = 2.00") && c.contains("phase II ") && c.contains("+1.000e-3"),
            "{c}"
        );
    }

    #[test]
    fn a_frame_shows_the_ejected_grain_the_cruiser_and_the_caption() {
        let o = options();
        let (w, h, rgb) = rasterise(&frame(2.0), &o).unwrap();
        assert_eq!(rgb.len(), (w * h * 3) as usize);
        assert!(w % 2 == 0 && h % 2 == 0);
        let count = |c: Rgb| {
            rgb.chunks_exact(3)
                .filter(|p| p == &[c.0, c.1, c.2])
                .count()
        };
        assert!(
            count(EJECTED) > 10,
            "the ejected grain is drawn in its colour"
        );
        assert!(count(render::CRUISER) > 100);
        assert!(count(PHASE[1]) > 10, "the time bar shows phase II");
        // Every pixel maps into the palette.
        let idx = to_indices(&rgb);
        assert!(idx.iter().all(|&k| (k as usize) < PALETTE.len()));
    }

    #[test]
    fn gif_round_trip_has_every_frame() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("m.gif");
        let frames: Vec<MovieFrame> = (0..5).map(|k| frame(k as f64)).collect();
        write_movie(&p, &frames, &options()).unwrap();
        let mut dec = gif::DecodeOptions::new();
        dec.set_color_output(gif::ColorOutput::Indexed);
        let mut r = dec.read_info(std::fs::File::open(&p).unwrap()).unwrap();
        let mut n = 0;
        while let Some(f) = r.read_next_frame().unwrap() {
            assert_eq!(f.delay, 5);
            n += 1;
        }
        assert_eq!(n, 5);
        let e = write_movie(&tmp.path().join("m.avi"), &frames, &options()).unwrap_err();
        assert!(e.to_string().contains("unknown movie format"));
    }
}
