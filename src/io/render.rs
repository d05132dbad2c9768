//! Pictures of a configuration, like the paper's Fig. 1: small discs dark grey,
//! large discs light grey, the cruiser as its disc minus the notch rectangle,
//! particles whose centres are in the pocket highlighted, the box, and a gravity
//! arrow beside it.
//!
//! The picture is built once as a list of primitives in pixel coordinates
//! ([`Picture`]) and then written either as SVG (a small hand-written writer, so
//! radii and positions keep full precision) or as PNG (plotters' bitmap backend,
//! which rounds to whole pixels: render PNGs large enough, the default is 1200 px).

use crate::io::drawing::{
    draw_line, draw_polygon, pixel, plot_color, stroke_px, svg_color, svg_number, svg_points,
    svg_stroke, xml_escape,
};
use crate::model::system::System;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// A colour.
pub type Rgb = (u8, u8, u8);

/// Small discs.
pub const SMALL: Rgb = (85, 85, 85);
/// Large discs.
pub const LARGE: Rgb = (190, 190, 190);
/// Particles whose centre is in the pocket.
pub const POCKET: Rgb = (214, 39, 40);
/// The cruiser.
pub const CRUISER: Rgb = (70, 110, 175);
/// Outlines, box, arrow.
pub const INK: Rgb = (0, 0, 0);
/// Background.
pub const PAPER: Rgb = (255, 255, 255);

/// One drawing primitive in pixel coordinates (y down).
#[derive(Debug, Clone, PartialEq)]
pub enum Prim {
    /// A filled disc with an optional outline.
    Circle {
        /// Centre.
        c: [f64; 2],
        /// Radius.
        r: f64,
        /// Fill.
        fill: Rgb,
        /// Outline colour and width.
        stroke: Option<(Rgb, f64)>,
    },
    /// A closed polygon.
    Polygon {
        /// Corners.
        pts: Vec<[f64; 2]>,
        /// Fill, if any.
        fill: Option<Rgb>,
        /// Outline colour and width, if any.
        stroke: Option<(Rgb, f64)>,
    },
    /// An open polyline.
    Line {
        /// Points.
        pts: Vec<[f64; 2]>,
        /// Colour.
        color: Rgb,
        /// Width.
        width: f64,
    },
    /// A text label (SVG only; the bitmap backend is built without fonts).
    Text {
        /// Anchor (left baseline).
        at: [f64; 2],
        /// Font size in pixels.
        size: f64,
        /// The text.
        text: String,
    },
}

/// A picture: size and primitives in drawing order.
#[derive(Debug, Clone, PartialEq)]
pub struct Picture {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// What to draw, back to front.
    pub prims: Vec<Prim>,
}

/// Rendering options.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Picture width in pixels (the height follows).
    pub width: u32,
    /// Draw the gravity arrow.
    pub gravity_arrow: bool,
    /// A caption under the box (SVG only).
    pub caption: Option<String>,
    /// Particles (ids) drawn in `highlight_color` (a movie's ejected grains).
    pub highlight: Vec<u64>,
    /// The colour of the highlighted particles.
    pub highlight_color: Rgb,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            width: 800,
            gravity_arrow: true,
            caption: None,
            highlight: Vec::new(),
            highlight_color: POCKET,
        }
    }
}

/// A rendering could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The output name has no `.svg` or `.png` extension.
    #[error("{0}: unknown picture format (use a .svg or .png file name)")]
    Format(String),
    /// Writing failed.
    #[error("{file}: {message}")]
    Write {
        /// The file.
        file: String,
        /// The cause.
        message: String,
    },
}

/// The cruiser's outline (disc minus notch) in world coordinates: the arc from the
/// `+t` mouth corner around the back to the `-t` one, then the indentation's
/// inner vertices (the rectangle's two bottom corners; any shape's polygon).
pub fn cruiser_outline(c: &crate::model::cruiser::Cruiser, arc_points: usize) -> Vec<[f64; 2]> {
    let r = c.radius;
    let e = c.heading;
    let t = c.tangent();
    let world = |u: f64, w: f64| {
        [
            c.pos[0] + u * e[0] + w * t[0],
            c.pos[1] + u * e[1] + w * t[1],
        ]
    };
    let (m0, m1) = c.mouth();
    let th0 = m1[1].atan2(m1[0]);
    let th1 = m0[1].atan2(m0[0]) + 2.0 * std::f64::consts::PI;
    let n = arc_points.max(8);
    let inner = c.inner_vertices();
    let mut pts = Vec::with_capacity(n + 1 + inner.len());
    for k in 0..=n {
        let th = th0 + (th1 - th0) * k as f64 / n as f64;
        pts.push(world(r * th.cos(), r * th.sin()));
    }
    if c.notch.width > 0.0 && c.notch.depth > 0.0 {
        pts.extend(inner.iter().map(|v| world(v[0], v[1])));
    }
    pts
}

/// Build the picture of `sys`.
pub fn picture(sys: &System, opt: &RenderOptions) -> Picture {
    let l = sys.sim_box.side;
    let half = 0.5 * l;
    let w = opt.width.max(100) as f64;
    // Box on the left, a strip on the right for the gravity arrow.
    let margin = 0.03 * w;
    let strip = if opt.gravity_arrow { 0.08 * w } else { 0.0 };
    let s = (w - 2.0 * margin - strip) / l;
    let caption_h = if opt.caption.is_some() { 0.05 * w } else { 0.0 };
    let height = (2.0 * margin + l * s + caption_h).ceil();
    let px = |p: [f64; 2]| [margin + (p[0] + half) * s, margin + (half - p[1]) * s];
    let mut prims = Vec::with_capacity(sys.particles.len() + 8);
    let p = &sys.particles;
    let (dmin, dmax) =
        p.d.iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &d| (a.min(d), b.max(d)));
    let split = 0.5 * (dmin + dmax);
    for i in p.order_by_id() {
        let pos = [p.x[i], p.y[i]];
        let pocket = sys.cruiser.as_ref().is_some_and(|c| c.in_pocket(pos));
        let fill = if !opt.highlight.is_empty() && opt.highlight.contains(&p.id[i]) {
            opt.highlight_color
        } else if pocket {
            POCKET
        } else if p.d[i] > split {
            LARGE
        } else {
            SMALL
        };
        prims.push(Prim::Circle {
            c: px(pos),
            r: 0.5 * p.d[i] * s,
            fill,
            stroke: Some((INK, (0.04 * s).clamp(0.3, 1.0))),
        });
    }
    if let Some(c) = &sys.cruiser {
        let pts = cruiser_outline(c, 180).into_iter().map(px).collect();
        prims.push(Prim::Polygon {
            pts,
            fill: Some(CRUISER),
            stroke: Some((INK, (0.12 * s).clamp(1.0, 3.0))),
        });
    }
    let corners = [[-half, -half], [half, -half], [half, half], [-half, half]];
    prims.push(Prim::Polygon {
        pts: corners.iter().map(|&q| px(q)).collect(),
        fill: None,
        stroke: Some((INK, (0.15 * s).clamp(1.0, 3.0))),
    });
    if opt.gravity_arrow {
        let x = margin + l * s + 0.5 * strip;
        let (y0, y1) = (margin + 0.3 * l * s, margin + 0.6 * l * s);
        let head = 0.25 * strip;
        prims.push(Prim::Line {
            pts: vec![[x, y0], [x, y1 - head]],
            color: INK,
            width: (0.05 * strip).max(1.5),
        });
        prims.push(Prim::Polygon {
            pts: vec![
                [x - 0.5 * head, y1 - head],
                [x + 0.5 * head, y1 - head],
                [x, y1],
            ],
            fill: Some(INK),
            stroke: None,
        });
        prims.push(Prim::Text {
            at: [x + 0.12 * strip, y0 + 0.4 * (y1 - y0)],
            size: 0.3 * strip,
            text: "g".into(),
        });
    }
    if let Some(cap) = &opt.caption {
        prims.push(Prim::Text {
            at: [margin, margin + l * s + 0.75 * caption_h],
            size: 0.5 * caption_h,
            text: cap.clone(),
        });
    }
    Picture {
        width: opt.width.max(100),
        height: height as u32,
        prims,
    }
}

/// SVG coordinates to a thousandth of a pixel.
const PER_PX: f64 = 1000.0;

fn f(v: f64) -> String {
    svg_number(v, PER_PX)
}

/// The picture as SVG text.
pub fn to_svg(pic: &Picture) -> String {
    let mut s = String::with_capacity(96 * pic.prims.len() + 256);
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">"#,
        w = pic.width,
        h = pic.height
    );
    let _ = writeln!(
        s,
        r#"<rect width="100%" height="100%" fill="{}"/>"#,
        svg_color(PAPER)
    );
    let stroke = |st: &Option<(Rgb, f64)>| svg_stroke(*st, PER_PX);
    let pts = |p: &[[f64; 2]]| svg_points(p, PER_PX);
    for pr in &pic.prims {
        match pr {
            Prim::Circle {
                c,
                r,
                fill,
                stroke: st,
            } => {
                let _ = writeln!(
                    s,
                    r#"<circle cx="{}" cy="{}" r="{}" fill="{}"{}/>"#,
                    f(c[0]),
                    f(c[1]),
                    f(*r),
                    svg_color(*fill),
                    stroke(st)
                );
            }
            Prim::Polygon {
                pts: p,
                fill,
                stroke: st,
            } => {
                let fill = fill.map_or("none".to_string(), svg_color);
                let _ = writeln!(
                    s,
                    r#"<polygon points="{}" fill="{fill}"{} stroke-linejoin="miter"/>"#,
                    pts(p),
                    stroke(st)
                );
            }
            Prim::Line {
                pts: p,
                color,
                width,
            } => {
                let _ = writeln!(
                    s,
                    r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{}"/>"#,
                    pts(p),
                    svg_color(*color),
                    f(*width)
                );
            }
            Prim::Text { at, size, text } => {
                let _ = writeln!(
                    s,
                    r#"<text x="{}" y="{}" font-family="sans-serif" font-size="{}" font-style="italic">{}</text>"#,
                    f(at[0]),
                    f(at[1]),
                    f(*size),
                    xml_escape(text)
                );
            }
        }
    }
    s.push_str("</svg>\n");
    s
}

/// Draw the picture on any plotters backend (text is skipped: no fonts).
pub fn draw<DB: DrawingBackend>(
    pic: &Picture,
    root: &DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&plot_color(PAPER)).map_err(e)?;
    for pr in &pic.prims {
        match pr {
            Prim::Circle { c, r, fill, stroke } => {
                let rr = r.round().max(1.0) as i32;
                root.draw(&Circle::new(pixel(*c), rr, plot_color(*fill).filled()))
                    .map_err(e)?;
                if let Some((sc, w)) = stroke {
                    if *w >= 0.5 && rr >= 3 {
                        root.draw(&Circle::new(
                            pixel(*c),
                            rr,
                            plot_color(*sc).stroke_width(stroke_px(*w)),
                        ))
                        .map_err(e)?;
                    }
                }
            }
            Prim::Polygon { pts, fill, stroke } => draw_polygon(root, pts, *fill, *stroke)?,
            Prim::Line {
                pts,
                color: c,
                width,
            } => draw_line(root, pts, *c, *width)?,
            Prim::Text { .. } => {}
        }
    }
    root.present().map_err(e)
}

/// Write the picture of `sys` to `path`, SVG or PNG by the extension. SVG is
/// written atomically; PNG through plotters (which writes the file at the end).
pub fn render_to_file(sys: &System, path: &Path, opt: &RenderOptions) -> Result<(), RenderError> {
    let ext = path
        .extension()
        .map(|x| x.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let werr = |message: String| RenderError::Write {
        file: path.display().to_string(),
        message,
    };
    match ext.as_str() {
        "svg" => {
            let pic = picture(sys, opt);
            crate::io::output::atomic_write(path, to_svg(&pic).as_bytes())
                .map_err(|e| werr(e.to_string()))
        }
        "png" => {
            let pic = picture(sys, opt);
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| werr(e.to_string()))?;
            }
            let root = BitMapBackend::new(path, (pic.width, pic.height)).into_drawing_area();
            draw(&pic, &root).map_err(werr)
        }
        _ => Err(RenderError::Format(path.display().to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::cruiser::{Cruiser, Notch};
    use crate::model::particles::Particles;
    use crate::model::walls::SimBox;

    #[test]
    fn outline_is_disc_minus_notch() {
        let c = Cruiser::new([1.0, 2.0], 5.0, [0.0, 1.0], Notch::default());
        let o = cruiser_outline(&c, 64);
        // Arc points on the circle, the last two at the notch bottom.
        for q in &o[..o.len() - 2] {
            let r = (q[0] - 1.0).hypot(q[1] - 2.0);
            assert!((r - 5.0).abs() < 1e-12);
        }
        let n = o.len();
        assert!((o[n - 1][1] - 5.0).abs() < 1e-12 && (o[n - 2][1] - 5.0).abs() < 1e-12);
        // No outline point inside the notch rectangle's open interior.
        assert!(o
            .iter()
            .all(|q| !(q[1] > 5.0 && (q[0] - 1.0).abs() < 0.999)));
    }

    #[test]
    fn outline_follows_every_shape() {
        use crate::model::indentation::Shape;
        for shape in [
            Shape::V,
            Shape::Trapezoid { bottom_width: 1.0 },
            Shape::Rounded { segments: 12 },
        ] {
            let c =
                Cruiser::with_shape([1.0, 2.0], 5.0, [0.0, 1.0], Notch::default(), &shape).unwrap();
            let o = cruiser_outline(&c, 64);
            let inner = c.inner_vertices();
            assert_eq!(o.len(), 65 + inner.len());
            // The arc ends on the mouth corners, the polygon follows.
            let (m0, m1) = c.mouth();
            let close = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-12;
            assert!(close(o[0], c.world(m1[0], m1[1])) && close(o[64], c.world(m0[0], m0[1])));
            for (k, v) in inner.iter().enumerate() {
                assert!(close(o[65 + k], c.world(v[0], v[1])));
            }
        }
    }

    #[test]
    fn svg_has_every_particle_and_the_cruiser() {
        let mut p = Particles::default();
        p.push(1, 1.0, 1.0, [0.0, 9.0], [0.0; 2]);
        p.push(2, 1.4, 1.96, [3.0, 0.0], [0.0; 2]);
        p.push(3, 1.0, 1.0, [0.0, 5.0 - 0.5], [0.0; 2]); // in the pocket
        let sys = System {
            sim_box: SimBox::new(20.0),
            particles: p,
            cruiser: Some(Cruiser::new([0.0, 0.0], 5.0, [0.0, 1.0], Notch::default())),
            time: 0.0,
        };
        let svg = to_svg(&picture(&sys, &RenderOptions::default()));
        assert_eq!(svg.matches("<circle").count(), 3);
        assert_eq!(svg.matches(&svg_color(POCKET)).count(), 1);
        assert_eq!(svg.matches(&svg_color(SMALL)).count(), 1);
        assert_eq!(svg.matches(&svg_color(LARGE)).count(), 1);
        assert!(svg.contains(&svg_color(CRUISER)));
        assert!(svg.trim_end().ends_with("</svg>"));
    }
}
