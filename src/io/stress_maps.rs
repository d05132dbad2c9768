//! Stress maps: rows of panels (one per phase boundary, say), each a heatmap of a
//! scalar field with its own colour bar, or the force chains, with the cruiser
//! drawn in; written as SVG and as PNG.
//!
//! A figure is laid out once as primitives in pixel coordinates, then written:
//! - SVG by hand (like [`crate::io::render`]): a heatmap is an embedded PNG with
//!   one pixel per grid node (the viewer interpolates), so the file stays small
//!   and holds the computed values, not a resampling of them; lines, outlines
//!   and text are vectors;
//! - PNG through plotters' bitmap backend for lines and polygons, heatmaps
//!   resampled bilinearly per pixel, text from 8x8 glyphs ([`crate::io::bitmap_text`]).
//!
//! Colour scales run from `min(0, 0.5th percentile)` to the 99.5th percentile of
//! each panel's nodes (values beyond are drawn at the end colour): one extreme
//! node, an ejected particle deep in the cruiser's body, would otherwise flatten
//! the whole map. Force chains: every contact as a line along its branch vector
//! (centre to centre, or centre to the contact point on a wall or the cruiser),
//! width proportional to the force magnitude over the panel's mean magnitude.

use crate::analysis::stress::contacts::Contact;
use crate::analysis::stress::field::Grid;
use crate::analysis::stress::frame::Frame;
use crate::io::bitmap_text::{draw_text, text_width};
use crate::io::drawing::{
    draw_line, draw_polygon, svg_color, svg_number, svg_points, svg_stroke, xml_escape,
};
use crate::io::heatmap::{base64, encode_png, Raster, Rgb, Scale};
use crate::model::cruiser::Cruiser;
use crate::model::walls::SimBox;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

const INK: Rgb = (0, 0, 0);
const PAPER: Rgb = (255, 255, 255);
const CRUISER_FILL: Rgb = (200, 200, 200);
const CHAIN: Rgb = (20, 20, 20);

/// A force-chain segment in data coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain {
    /// One end (the partner's centre or the contact point).
    pub a: [f64; 2],
    /// Other end (the particle's centre).
    pub b: [f64; 2],
    /// Force magnitude.
    pub magnitude: f64,
}

/// One panel of a figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption above the panel.
    pub title: String,
    /// Shown data range `[xmin, xmax, ymin, ymax]`.
    pub extent: [f64; 4],
    /// Heatmap: the grid and its node values (`None`: no data).
    pub heat: Option<(Grid, Vec<Option<f64>>)>,
    /// Filled polygons (the cruiser), data coordinates.
    pub solids: Vec<Vec<[f64; 2]>>,
    /// Closed outlines (the box), data coordinates.
    pub outlines: Vec<Vec<[f64; 2]>>,
    /// Force chains.
    pub chains: Vec<Chain>,
}

/// A row of panels.
#[derive(Debug, Clone, PartialEq)]
pub struct MapFigure {
    /// Title line.
    pub title: String,
    /// Second line: frame, kernel, units, scale rule.
    pub note: String,
    /// Panels, left to right.
    pub panels: Vec<Panel>,
    /// Side of a panel in pixels.
    pub panel_px: u32,
}

/// A figure could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct MapError {
    /// The file.
    pub file: String,
    /// What went wrong.
    pub message: String,
}

/// The outline of `c` (disc minus notch) in `frame`.
pub fn cruiser_polygon(c: &Cruiser, frame: &Frame) -> Vec<[f64; 2]> {
    crate::io::render::cruiser_outline(c, 180)
        .into_iter()
        .map(|p| frame.point(p))
        .collect()
}

/// The box walls in `frame`.
pub fn box_polygon(b: &SimBox, frame: &Frame) -> Vec<[f64; 2]> {
    let h = b.half();
    [[-h, -h], [h, -h], [h, h], [-h, h]]
        .into_iter()
        .map(|p| frame.point(p))
        .collect()
}

/// The force chains of `contacts` in `frame`.
pub fn chains(contacts: &[Contact], frame: &Frame) -> Vec<Chain> {
    contacts
        .iter()
        .map(|c| Chain {
            a: frame.point(c.xo),
            b: frame.point(c.xi),
            magnitude: c.magnitude(),
        })
        .collect()
}

/// The data extent a grid covers (each node the centre of its cell).
pub fn grid_extent(g: &Grid) -> [f64; 4] {
    let hh = 0.5 * g.h;
    [
        g.x0 - hh,
        g.x0 + (g.nx as f64 - 0.5) * g.h,
        g.y0 - hh,
        g.y0 + (g.ny as f64 - 0.5) * g.h,
    ]
}

/// A number for a label: three significant digits.
pub fn label_number(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-2..1e3).contains(&a) {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.2e}")
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Anchor {
    Start,
    Middle,
}

#[derive(Debug, Clone, PartialEq)]
enum Prim {
    Heat {
        /// Pixel rectangle `[x, y, w, h]` of the grid's extent.
        rect: [f64; 4],
        /// Clip rectangle (the panel).
        clip: [f64; 4],
        raster: Raster,
        scale: Scale,
    },
    Bar {
        rect: [f64; 4],
        scale: Scale,
    },
    Poly {
        pts: Vec<[f64; 2]>,
        fill: Option<Rgb>,
        stroke: Option<(Rgb, f64)>,
    },
    Line {
        a: [f64; 2],
        b: [f64; 2],
        color: Rgb,
        width: f64,
    },
    Text {
        /// Top-left (Start) or top-centre (Middle) of the text box.
        at: [f64; 2],
        size: f64,
        text: String,
        anchor: Anchor,
    },
}

/// Liang-Barsky: the part of segment `a b` inside `r = [x, y, w, h]`.
fn clip_line(a: [f64; 2], b: [f64; 2], r: [f64; 4]) -> Option<([f64; 2], [f64; 2])> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d[0], a[0] - r[0]),
        (d[0], r[0] + r[2] - a[0]),
        (-d[1], a[1] - r[1]),
        (d[1], r[1] + r[3] - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then(|| {
        (
            [a[0] + t0 * d[0], a[1] + t0 * d[1]],
            [a[0] + t1 * d[0], a[1] + t1 * d[1]],
        )
    })
}

/// Sutherland-Hodgman: polygon `pts` clipped to `r = [x, y, w, h]`.
fn clip_polygon(pts: &[[f64; 2]], r: [f64; 4]) -> Vec<[f64; 2]> {
    let mut out = pts.to_vec();
    // Each edge: inside test and intersection along one axis.
    let edges: [(usize, f64, bool); 4] = [
        (0, r[0], true),
        (0, r[0] + r[2], false),
        (1, r[1], true),
        (1, r[1] + r[3], false),
    ];
    for (axis, v, keep_above) in edges {
        let inp = std::mem::take(&mut out);
        if inp.is_empty() {
            break;
        }
        let inside = |p: &[f64; 2]| {
            if keep_above {
                p[axis] >= v
            } else {
                p[axis] <= v
            }
        };
        for k in 0..inp.len() {
            let (p, q) = (inp[k], inp[(k + 1) % inp.len()]);
            let cross = || {
                let t = (v - p[axis]) / (q[axis] - p[axis]);
                [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]
            };
            match (inside(&p), inside(&q)) {
                (true, true) => out.push(q),
                (true, false) => out.push(cross()),
                (false, true) => {
                    out.push(cross());
                    out.push(q);
                }
                (false, false) => {}
            }
        }
    }
    out
}

/// Layout sizes (pixels).
struct Layout {
    margin: f64,
    title_h: f64,
    caption_h: f64,
    bar_gap: f64,
    bar_h: f64,
    label_h: f64,
}

const LAYOUT: Layout = Layout {
    margin: 16.0,
    title_h: 44.0,
    caption_h: 22.0,
    bar_gap: 8.0,
    bar_h: 12.0,
    label_h: 22.0,
};

/// The figure as primitives, and its size.
fn layout(fig: &MapFigure) -> (u32, u32, Vec<Prim>) {
    let l = &LAYOUT;
    let p = fig.panel_px.max(64) as f64;
    let n = fig.panels.len().max(1) as f64;
    let width = l.margin + n * (p + l.margin);
    let has_bar = fig.panels.iter().any(|q| q.heat.is_some());
    let bar_block = if has_bar {
        l.bar_gap + l.bar_h + l.label_h
    } else {
        l.bar_gap
    };
    let height = l.margin + l.title_h + l.caption_h + p + bar_block + l.margin;
    let mut prims = vec![
        Prim::Text {
            at: [l.margin, l.margin],
            size: 16.0,
            text: fig.title.clone(),
            anchor: Anchor::Start,
        },
        Prim::Text {
            at: [l.margin, l.margin + 22.0],
            size: 8.0,
            text: fig.note.clone(),
            anchor: Anchor::Start,
        },
    ];
    for (k, panel) in fig.panels.iter().enumerate() {
        let px0 = l.margin + k as f64 * (p + l.margin);
        let py0 = l.margin + l.title_h + l.caption_h;
        let rect = [px0, py0, p, p];
        let [x0, x1, y0, y1] = panel.extent;
        let s = p / (x1 - x0).max(y1 - y0);
        let (ox, oy) = (
            px0 + 0.5 * (p - s * (x1 - x0)),
            py0 + 0.5 * (p - s * (y1 - y0)),
        );
        let to_px = |q: [f64; 2]| [ox + (q[0] - x0) * s, oy + (y1 - q[1]) * s];
        prims.push(Prim::Text {
            at: [px0 + 0.5 * p, py0 - l.caption_h + 3.0],
            size: 16.0,
            text: panel.title.clone(),
            anchor: Anchor::Middle,
        });
        if let Some((g, values)) = &panel.heat {
            let e = grid_extent(g);
            let a = to_px([e[0], e[3]]);
            let b = to_px([e[1], e[2]]);
            let scale = Scale::robust(values.iter().flatten().copied());
            prims.push(Prim::Heat {
                rect: [a[0], a[1], b[0] - a[0], b[1] - a[1]],
                clip: rect,
                raster: Raster {
                    nx: g.nx,
                    ny: g.ny,
                    values: values.clone(),
                },
                scale,
            });
            let by = py0 + p + l.bar_gap;
            let bw = 0.8 * p;
            let bx = px0 + 0.1 * p;
            prims.push(Prim::Bar {
                rect: [bx, by, bw, l.bar_h],
                scale,
            });
            prims.push(Prim::Poly {
                pts: vec![
                    [bx, by],
                    [bx + bw, by],
                    [bx + bw, by + l.bar_h],
                    [bx, by + l.bar_h],
                ],
                fill: None,
                stroke: Some((INK, 1.0)),
            });
            for (t, v) in [
                (0.0, scale.lo),
                (0.5, 0.5 * (scale.lo + scale.hi)),
                (1.0, scale.hi),
            ] {
                let txt = label_number(v);
                let w = text_width(&txt, 1) as f64;
                let x = (bx + t * bw - 0.5 * w).clamp(px0, px0 + p - w);
                prims.push(Prim::Text {
                    at: [x, by + l.bar_h + 5.0],
                    size: 8.0,
                    text: txt,
                    anchor: Anchor::Start,
                });
            }
        }
        for poly in &panel.solids {
            let pts = clip_polygon(&poly.iter().map(|&q| to_px(q)).collect::<Vec<_>>(), rect);
            if pts.len() >= 3 {
                prims.push(Prim::Poly {
                    pts,
                    fill: Some(CRUISER_FILL),
                    stroke: Some((INK, 1.5)),
                });
            }
        }
        for poly in &panel.outlines {
            for i in 0..poly.len() {
                let (a, b) = (to_px(poly[i]), to_px(poly[(i + 1) % poly.len()]));
                if let Some((a, b)) = clip_line(a, b, rect) {
                    prims.push(Prim::Line {
                        a,
                        b,
                        color: INK,
                        width: 2.0,
                    });
                }
            }
        }
        if !panel.chains.is_empty() {
            let mean =
                panel.chains.iter().map(|c| c.magnitude).sum::<f64>() / panel.chains.len() as f64;
            let base = p / 300.0;
            let mut order: Vec<&Chain> = panel.chains.iter().collect();
            // Strong chains on top.
            order.sort_by(|a, b| a.magnitude.total_cmp(&b.magnitude));
            for c in order {
                let w = if mean > 0.0 {
                    (base * c.magnitude / mean).clamp(0.25, 8.0 * base)
                } else {
                    0.25
                };
                // Quarter pixels: the SVG writer joins equal widths into one path.
                let w = (4.0 * w).round() / 4.0;
                if let Some((a, b)) = clip_line(to_px(c.a), to_px(c.b), rect) {
                    prims.push(Prim::Line {
                        a,
                        b,
                        color: CHAIN,
                        width: w,
                    });
                }
            }
        }
        prims.push(Prim::Poly {
            pts: vec![
                [px0, py0],
                [px0 + p, py0],
                [px0 + p, py0 + p],
                [px0, py0 + p],
            ],
            fill: None,
            stroke: Some((INK, 1.0)),
        });
        if k == 0 {
            // Scale bar: 5 d_s (or 1 d_s on a small window).
            let len = if (x1 - x0) > 12.0 { 5.0 } else { 1.0 };
            let y = py0 + p - 10.0;
            prims.push(Prim::Line {
                a: [px0 + 10.0, y],
                b: [px0 + 10.0 + len * s, y],
                color: (255, 255, 255),
                width: 5.0,
            });
            prims.push(Prim::Line {
                a: [px0 + 10.0, y],
                b: [px0 + 10.0 + len * s, y],
                color: INK,
                width: 3.0,
            });
            prims.push(Prim::Text {
                at: [px0 + 14.0 + len * s, y - 4.0],
                size: 8.0,
                text: format!("{len} d_s"),
                anchor: Anchor::Start,
            });
        }
    }
    (width.ceil() as u32, height.ceil() as u32, prims)
}

/// SVG coordinates to a hundredth of a pixel.
const PER_PX: f64 = 100.0;

fn num(v: f64) -> String {
    svg_number(v, PER_PX)
}

/// The figure as SVG text.
pub fn to_svg(fig: &MapFigure) -> Result<String, String> {
    let (w, h, prims) = layout(fig);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" width="{w}" height="{h}" viewBox="0 0 {w} {h}">"#
    );
    let _ = writeln!(
        s,
        r#"<rect width="100%" height="100%" fill="{}"/>"#,
        svg_color(PAPER)
    );
    let mut clip_id = 0;
    // Consecutive lines of one colour and width go into one path.
    let mut path: Option<(Rgb, f64, String)> = None;
    let flush = |s: &mut String, path: &mut Option<(Rgb, f64, String)>| {
        if let Some((c, w, d)) = path.take() {
            let _ = writeln!(
                s,
                r#"<path d="{d}" stroke="{}" stroke-width="{}" stroke-linecap="round" fill="none"/>"#,
                svg_color(c),
                num(w)
            );
        }
    };
    for pr in &prims {
        if let Prim::Line { a, b, color, width } = pr {
            let seg = format!("M{} {}L{} {}", num(a[0]), num(a[1]), num(b[0]), num(b[1]));
            match &mut path {
                Some((c, w, d)) if c == color && w == width => d.push_str(&seg),
                _ => {
                    flush(&mut s, &mut path);
                    path = Some((*color, *width, seg));
                }
            }
            continue;
        }
        flush(&mut s, &mut path);
        match pr {
            Prim::Heat {
                rect,
                clip,
                raster,
                scale,
            } => {
                let png = encode_png(
                    &raster.node_pixels(scale),
                    raster.nx as u32,
                    raster.ny as u32,
                )?;
                clip_id += 1;
                let _ = writeln!(
                    s,
                    r#"<clipPath id="c{clip_id}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath>"#,
                    num(clip[0]),
                    num(clip[1]),
                    num(clip[2]),
                    num(clip[3])
                );
                let _ = writeln!(
                    s,
                    r#"<image clip-path="url(#c{clip_id})" x="{}" y="{}" width="{}" height="{}" preserveAspectRatio="none" xlink:href="data:image/png;base64,{}"/>"#,
                    num(rect[0]),
                    num(rect[1]),
                    num(rect[2]),
                    num(rect[3]),
                    base64(&png)
                );
            }
            Prim::Bar { rect, scale } => {
                let n = 128usize;
                let raster = Raster {
                    nx: n,
                    ny: 1,
                    values: (0..n)
                        .map(|k| Some(scale.lo + (scale.hi - scale.lo) * k as f64 / (n - 1) as f64))
                        .collect(),
                };
                let png = encode_png(&raster.node_pixels(scale), n as u32, 1)?;
                let _ = writeln!(
                    s,
                    r#"<image x="{}" y="{}" width="{}" height="{}" preserveAspectRatio="none" xlink:href="data:image/png;base64,{}"/>"#,
                    num(rect[0]),
                    num(rect[1]),
                    num(rect[2]),
                    num(rect[3]),
                    base64(&png)
                );
            }
            Prim::Poly { pts, fill, stroke } => {
                let _ = writeln!(
                    s,
                    r#"<polygon points="{}" fill="{}"{}/>"#,
                    svg_points(pts, PER_PX),
                    fill.map_or("none".to_string(), svg_color),
                    svg_stroke(*stroke, PER_PX)
                );
            }
            Prim::Line { .. } => {}
            Prim::Text {
                at,
                size,
                text,
                anchor,
            } => {
                let (x, a) = match anchor {
                    Anchor::Start => (at[0], "start"),
                    Anchor::Middle => (at[0], "middle"),
                };
                let _ = writeln!(
                    s,
                    r#"<text x="{}" y="{}" font-family="sans-serif" font-size="{}" text-anchor="{a}">{}</text>"#,
                    num(x),
                    num(at[1] + 0.85 * size.max(10.0)),
                    num(size.max(10.0)),
                    xml_escape(text)
                );
            }
        }
    }
    flush(&mut s, &mut path);
    s.push_str("</svg>\n");
    Ok(s)
}

/// The figure as PNG bytes.
pub fn to_png(fig: &MapFigure) -> Result<Vec<u8>, String> {
    let (w, h, prims) = layout(fig);
    let mut buf = vec![255u8; 3 * w as usize * h as usize];
    let put = |buf: &mut [u8], x: i64, y: i64, c: Rgb| {
        if x >= 0 && y >= 0 && x < w as i64 && y < h as i64 {
            let o = 3 * (y as usize * w as usize + x as usize);
            buf[o] = c.0;
            buf[o + 1] = c.1;
            buf[o + 2] = c.2;
        }
    };
    // Rasters first (bottom layer), straight into the buffer.
    for pr in &prims {
        match pr {
            Prim::Heat {
                rect,
                clip,
                raster,
                scale,
            } => {
                let xa = rect[0].max(clip[0]).floor() as i64;
                let xb = (rect[0] + rect[2]).min(clip[0] + clip[2]).ceil() as i64;
                let ya = rect[1].max(clip[1]).floor() as i64;
                let yb = (rect[1] + rect[3]).min(clip[1] + clip[3]).ceil() as i64;
                for py in ya..yb {
                    // Node coordinates: the rect spans nodes -0.5 .. n - 0.5.
                    let fy =
                        (rect[1] + rect[3] - (py as f64 + 0.5)) / rect[3] * raster.ny as f64 - 0.5;
                    for px in xa..xb {
                        let fx = (px as f64 + 0.5 - rect[0]) / rect[2] * raster.nx as f64 - 0.5;
                        let c = raster
                            .bilinear(fx, fy)
                            .map_or(crate::io::heatmap::NO_DATA, |v| scale.color(v));
                        put(&mut buf, px, py, c);
                    }
                }
            }
            Prim::Bar { rect, scale } => {
                for px in rect[0].round() as i64..(rect[0] + rect[2]).round() as i64 {
                    let t = (px as f64 + 0.5 - rect[0]) / rect[2];
                    let c = scale.color(scale.lo + t * (scale.hi - scale.lo));
                    for py in rect[1].round() as i64..(rect[1] + rect[3]).round() as i64 {
                        put(&mut buf, px, py, c);
                    }
                }
            }
            _ => {}
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let e = |x: DrawingAreaErrorKind<_>| x.to_string();
        for pr in &prims {
            match pr {
                Prim::Poly { pts, fill, stroke } => draw_polygon(&root, pts, *fill, *stroke)?,
                Prim::Line { a, b, color, width } => draw_line(&root, &[*a, *b], *color, *width)?,
                _ => {}
            }
        }
        root.present().map_err(e)?;
    }
    for pr in &prims {
        if let Prim::Text {
            at,
            size,
            text,
            anchor,
        } = pr
        {
            let scale = (size / 8.0).round().max(1.0) as u32;
            let tw = text_width(text, scale) as f64;
            let x = match anchor {
                Anchor::Start => at[0],
                Anchor::Middle => at[0] - 0.5 * tw,
            };
            draw_text(
                &mut buf,
                (w, h),
                (x.round() as i64, at[1].round() as i64),
                text,
                scale,
                INK,
            );
        }
    }
    encode_png(&buf, w, h)
}

/// Write `fig` as `stem.svg` and `stem.png` (atomically).
pub fn write_both(fig: &MapFigure, stem: &Path) -> Result<(), MapError> {
    for ext in ["svg", "png"] {
        let path = stem.with_extension(ext);
        let err = |message: String| MapError {
            file: path.display().to_string(),
            message,
        };
        let bytes = if ext == "svg" {
            to_svg(fig).map_err(err)?.into_bytes()
        } else {
            to_png(fig).map_err(err)?
        };
        crate::io::output::atomic_write(&path, &bytes).map_err(|e| err(e.to_string()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_keeps_what_is_inside() {
        let r = [0.0, 0.0, 10.0, 10.0];
        let (a, b) = clip_line([-5.0, 5.0], [15.0, 5.0], r).unwrap();
        assert_eq!((a, b), ([0.0, 5.0], [10.0, 5.0]));
        assert!(clip_line([-5.0, -5.0], [-1.0, 20.0], r).is_none());
        assert_eq!(
            clip_line([1.0, 1.0], [2.0, 3.0], r),
            Some(([1.0, 1.0], [2.0, 3.0]))
        );
        // A square sticking out on the right: its clipped area is the overlap.
        let sq = [[5.0, 2.0], [15.0, 2.0], [15.0, 8.0], [5.0, 8.0]];
        let c = clip_polygon(&sq, r);
        let area: f64 = (0..c.len())
            .map(|k| {
                let (p, q) = (c[k], c[(k + 1) % c.len()]);
                0.5 * (p[0] * q[1] - q[0] * p[1])
            })
            .sum();
        assert!((area.abs() - 30.0).abs() < 1e-12, "{c:?}");
    }

    #[test]
    fn labels_have_three_significant_digits() {
        assert_eq!(label_number(0.0), "0");
        assert_eq!(label_number(0.012345), "0.0123");
        assert_eq!(label_number(1.23456), "1.23");
        assert_eq!(label_number(123.456), "123");
        assert_eq!(label_number(2.5e-4), "2.50e-4");
        assert_eq!(label_number(-0.5), "-0.500");
    }

    fn figure() -> MapFigure {
        let g = Grid::centred(3.0, 0.5);
        let values: Vec<Option<f64>> = (0..g.len())
            .map(|k| (k % 5 != 0).then_some(k as f64 * 0.01))
            .collect();
        let panel = Panel {
            title: "end of phase I".into(),
            extent: grid_extent(&g),
            heat: Some((g, values)),
            solids: vec![vec![[-1.0, -1.0], [1.0, -1.0], [0.0, 5.0]]],
            outlines: vec![vec![
                [-10.0, -2.0],
                [10.0, -2.0],
                [10.0, 10.0],
                [-10.0, 10.0],
            ]],
            chains: vec![Chain {
                a: [-2.0, 0.0],
                b: [2.0, 0.5],
                magnitude: 1.0,
            }],
        };
        MapFigure {
            title: "pressure <test> & more".into(),
            note: "note".into(),
            panels: vec![
                panel.clone(),
                Panel {
                    heat: None,
                    ..panel
                },
            ],
            panel_px: 120,
        }
    }

    #[test]
    fn svg_and_png_hold_the_figure() {
        let fig = figure();
        let svg = to_svg(&fig).unwrap();
        assert_eq!(
            svg.matches("<image").count(),
            2,
            "one heatmap and its colour bar"
        );
        assert!(svg.contains("pressure &lt;test&gt; &amp; more"));
        // The chain and the box edges are drawn as paths.
        assert!(svg.contains("<path d=\"M"));
        assert!(svg.trim_end().ends_with("</svg>"));
        let png = to_png(&fig).unwrap();
        let mut r = png::Decoder::new(&png[..]).read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut buf).unwrap();
        let (w, h, _) = layout(&fig);
        assert_eq!((info.width, info.height), (w, h));
        // Some pixels carry heatmap colours (not grey, not white).
        let coloured = buf
            .chunks(3)
            .filter(|c| !(c[0] == c[1] && c[1] == c[2]))
            .count();
        assert!(coloured > 1000, "{coloured}");
    }
}
