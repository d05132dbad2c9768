//! Text in bitmap figures: the 8x8 glyphs of the `font8x8` crate, scaled by a
//! whole factor, drawn straight into an RGB buffer (plotters' bitmap backend is
//! built without fonts here). ASCII only; other characters draw as `?`.

/// Width in pixels of `text` at glyph scale `scale` (8 px per character and scale).
pub fn text_width(text: &str, scale: u32) -> u32 {
    8 * scale * text.chars().count() as u32
}

/// Draw `text` with its top-left corner at `(x, y)` into `buf` (RGB8, row-major,
/// `width x height`), clipped to the buffer.
pub fn draw_text(
    buf: &mut [u8],
    (width, height): (u32, u32),
    (x, y): (i64, i64),
    text: &str,
    scale: u32,
    color: (u8, u8, u8),
) {
    let s = scale.max(1) as i64;
    for (k, ch) in text.chars().enumerate() {
        let code = if ch.is_ascii() {
            ch as usize
        } else {
            '?' as usize
        };
        let glyph = font8x8::legacy::BASIC_LEGACY[code];
        let gx = x + 8 * s * k as i64;
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                // Bit 0 is the leftmost pixel.
                if bits >> col & 1 == 0 {
                    continue;
                }
                for dy in 0..s {
                    for dx in 0..s {
                        let px = gx + col as i64 * s + dx;
                        let py = y + row as i64 * s + dy;
                        if px < 0 || py < 0 || px >= width as i64 || py >= height as i64 {
                            continue;
                        }
                        let o = 3 * (py as usize * width as usize + px as usize);
                        buf[o] = color.0;
                        buf[o + 1] = color.1;
                        buf[o + 2] = color.2;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyphs_land_where_asked_and_clip() {
        let (w, h) = (40u32, 20u32);
        let mut buf = vec![255u8; (3 * w * h) as usize];
        draw_text(&mut buf, (w, h), (2, 3), "I-", 2, (0, 0, 0));
        let ink = |x: u32, y: u32| buf[(3 * (y * w + x)) as usize] == 0;
        let inked: Vec<(u32, u32)> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| ink(x, y))
            .collect();
        assert!(!inked.is_empty());
        // Everything inside the two glyph boxes (x 2..34, y 3..19).
        assert!(inked
            .iter()
            .all(|&(x, y)| (2..34).contains(&x) && (3..19).contains(&y)));
        // The dash sits in the second glyph only.
        assert!(inked.iter().any(|&(x, _)| x >= 18));
        assert_eq!(text_width("I-", 2), 32);
        // Off the buffer: no panic, nothing drawn.
        let mut small = vec![255u8; 3 * 4 * 4];
        draw_text(&mut small, (4, 4), (-100, -100), "abc", 3, (0, 0, 0));
        assert!(small.iter().all(|&b| b == 255));
    }
}
