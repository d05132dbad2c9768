//! What the pictures ([`crate::io::render`]) and the stress maps
//! ([`crate::io::stress_maps`]) draw alike: colours, numbers, points, outlines
//! and text as their hand-written SVG spells them, and polygons and lines on a
//! plotters backend (rounded to whole pixels).

use crate::io::heatmap::Rgb;
use plotters::prelude::*;

/// `#rrggbb`.
pub fn svg_color(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// `v` rounded to `1 / per_px` of a pixel: a fraction of a pixel is plenty and
/// keeps files small.
pub fn svg_number(v: f64, per_px: f64) -> String {
    let r = (v * per_px).round() / per_px;
    format!("{r}")
}

/// `s` with the characters XML reserves in text escaped.
pub fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// An SVG `points` list: `x,y x,y ...`.
pub fn svg_points(pts: &[[f64; 2]], per_px: f64) -> String {
    pts.iter()
        .map(|q| format!("{},{}", svg_number(q[0], per_px), svg_number(q[1], per_px)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The ` stroke="..." stroke-width="..."` attributes of an outline, or nothing.
pub fn svg_stroke(stroke: Option<(Rgb, f64)>, per_px: f64) -> String {
    match stroke {
        Some((c, w)) => format!(
            r#" stroke="{}" stroke-width="{}""#,
            svg_color(c),
            svg_number(w, per_px)
        ),
        None => String::new(),
    }
}

/// A point in whole pixels.
pub fn pixel(p: [f64; 2]) -> (i32, i32) {
    (p[0].round() as i32, p[1].round() as i32)
}

/// The plotters colour.
pub fn plot_color(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

/// A line width in whole pixels, at least one.
pub fn stroke_px(width: f64) -> u32 {
    width.round().max(1.0) as u32
}

/// A closed polygon, filled and/or outlined, on `root`.
pub fn draw_polygon<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    pts: &[[f64; 2]],
    fill: Option<Rgb>,
    stroke: Option<(Rgb, f64)>,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let ip: Vec<(i32, i32)> = pts.iter().map(|&q| pixel(q)).collect();
    if let Some(fc) = fill {
        root.draw(&Polygon::new(ip.clone(), plot_color(fc).filled()))
            .map_err(e)?;
    }
    if let Some((sc, w)) = stroke {
        let mut closed = ip.clone();
        closed.push(ip[0]);
        root.draw(&PathElement::new(
            closed,
            plot_color(sc).stroke_width(stroke_px(w)),
        ))
        .map_err(e)?;
    }
    Ok(())
}

/// An open polyline on `root`.
pub fn draw_line<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    pts: &[[f64; 2]],
    color: Rgb,
    width: f64,
) -> Result<(), String> {
    root.draw(&PathElement::new(
        pts.iter().map(|&q| pixel(q)).collect::<Vec<_>>(),
        plot_color(color).stroke_width(stroke_px(width)),
    ))
    .map_err(|x| x.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svg_spelling() {
        assert_eq!(svg_color((0, 127, 255)), "#007fff");
        assert_eq!(svg_number(1.23456, 1000.0), "1.235");
        assert_eq!(svg_number(1.23456, 100.0), "1.23");
        assert_eq!(svg_number(40.0, 100.0), "40");
        assert_eq!(xml_escape("a<b & c>d"), "a&lt;b &amp; c&gt;d");
        assert_eq!(svg_points(&[[1.0, 2.0049], [3.5, 4.0]], 100.0), "1,2 3.5,4");
        assert_eq!(
            svg_stroke(Some(((1, 2, 3), 1.5)), 100.0),
            r##" stroke="#010203" stroke-width="1.5""##
        );
        assert_eq!(svg_stroke(None, 100.0), "");
        assert_eq!(pixel([2.5, -0.4]), (3, 0));
        assert_eq!((stroke_px(0.2), stroke_px(2.6)), (1, 3));
    }

    /// The pixel at `(x, y)` of an RGB buffer of width `w`.
    fn at(buf: &[u8], w: usize, x: usize, y: usize) -> Rgb {
        let o = 3 * (y * w + x);
        (buf[o], buf[o + 1], buf[o + 2])
    }

    #[test]
    fn polygons_are_filled_and_outlined_and_lines_drawn() {
        let (w, h) = (40usize, 40usize);
        let mut buf = vec![255u8; 3 * w * h];
        let (fill, ink, red) = ((10, 200, 10), (0, 0, 0), (200, 0, 0));
        {
            let root =
                BitMapBackend::with_buffer(&mut buf, (w as u32, h as u32)).into_drawing_area();
            let square = [[5.0, 5.0], [25.0, 5.0], [25.0, 25.0], [5.0, 25.0]];
            draw_polygon(&root, &square, Some(fill), Some((ink, 1.0))).unwrap();
            // An outline alone leaves the inside as it was.
            let open = [[28.0, 28.0], [38.0, 28.0], [38.0, 38.0], [28.0, 38.0]];
            draw_polygon(&root, &open, None, Some((ink, 1.0))).unwrap();
            draw_line(&root, &[[2.0, 32.0], [20.0, 32.0]], red, 1.0).unwrap();
            root.present().unwrap();
        }
        assert_eq!(at(&buf, w, 15, 15), fill);
        assert_eq!(at(&buf, w, 5, 15), ink);
        assert_eq!(at(&buf, w, 15, 25), ink);
        assert_eq!(at(&buf, w, 33, 33), (255, 255, 255));
        assert_eq!(at(&buf, w, 28, 33), ink);
        assert_eq!(at(&buf, w, 10, 32), red);
        assert_eq!(at(&buf, w, 10, 34), (255, 255, 255));
        assert_eq!(at(&buf, w, 2, 2), (255, 255, 255));
    }
}
