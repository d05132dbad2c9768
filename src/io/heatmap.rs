//! Heatmap rasters: a colour map, a scalar grid turned into RGB pixels, PNG
//! encoding, and base64 for PNGs embedded in SVG files.

/// A colour.
pub type Rgb = (u8, u8, u8);

/// Colour of a node without data (outside the box in every snapshot).
pub const NO_DATA: Rgb = (215, 215, 215);

/// Viridis at 0, 0.1, ..., 1 (matplotlib's values, rounded to 8 bits):
/// perceptually uniform, readable in grey and by colour-blind readers.
const VIRIDIS: [Rgb; 11] = [
    (68, 1, 84),
    (72, 36, 117),
    (65, 68, 135),
    (53, 95, 141),
    (42, 120, 142),
    (33, 145, 140),
    (34, 168, 132),
    (68, 191, 112),
    (122, 209, 81),
    (189, 223, 38),
    (253, 231, 37),
];

/// Viridis at `t` in `[0, 1]` (clamped), linear between the stops.
pub fn viridis(t: f64) -> Rgb {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let k = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    let mix = |p: u8, q: u8| (p as f64 + f * (q as f64 - p as f64)).round() as u8;
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A colour scale: `lo` maps to the bottom of the map, `hi` to the top, values
/// beyond are clamped (the colour bar says so).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    /// Value at the bottom.
    pub lo: f64,
    /// Value at the top.
    pub hi: f64,
}

impl Scale {
    /// `lo = min(0, 0.5th percentile)`, `hi = 99.5th percentile` of the finite
    /// values: a handful of extreme nodes (an ejected particle deep in the
    /// cruiser's body) would otherwise flatten the rest of the map.
    pub fn robust(values: impl Iterator<Item = f64>) -> Self {
        let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Self { lo: 0.0, hi: 1.0 };
        }
        v.sort_by(f64::total_cmp);
        let q = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        let lo = q(0.005).min(0.0);
        let mut hi = q(0.995);
        if hi <= lo {
            hi = lo + lo.abs().max(1e-12);
        }
        Self { lo, hi }
    }

    /// Colour of `v`.
    pub fn color(&self, v: f64) -> Rgb {
        viridis((v - self.lo) / (self.hi - self.lo))
    }
}

/// Node values of a `nx x ny` grid (row-major, row 0 at the bottom), `None`
/// where there is no data.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    /// Nodes along x.
    pub nx: usize,
    /// Nodes along y.
    pub ny: usize,
    /// Values.
    pub values: Vec<Option<f64>>,
}

impl Raster {
    /// One RGB pixel per node, top row first (image order).
    pub fn node_pixels(&self, scale: &Scale) -> Vec<u8> {
        let mut out = Vec::with_capacity(3 * self.nx * self.ny);
        for row in (0..self.ny).rev() {
            for col in 0..self.nx {
                let c = self.values[row * self.nx + col].map_or(NO_DATA, |v| scale.color(v));
                out.extend_from_slice(&[c.0, c.1, c.2]);
            }
        }
        out
    }

    /// The value at fractional node coordinates `(fx, fy)` by bilinear
    /// interpolation; `None` if any of the four nodes has no data.
    pub fn bilinear(&self, fx: f64, fy: f64) -> Option<f64> {
        let fx = fx.clamp(0.0, (self.nx - 1) as f64);
        let fy = fy.clamp(0.0, (self.ny - 1) as f64);
        let (i0, j0) = (
            (fx.floor() as usize).min(self.nx.saturating_sub(2)),
            (fy.floor() as usize).min(self.ny.saturating_sub(2)),
        );
        let (i1, j1) = ((i0 + 1).min(self.nx - 1), (j0 + 1).min(self.ny - 1));
        let (tx, ty) = (fx - i0 as f64, fy - j0 as f64);
        let v = |i: usize, j: usize| self.values[j * self.nx + i];
        let (a, b, c, d) = (v(i0, j0)?, v(i1, j0)?, v(i0, j1)?, v(i1, j1)?);
        Some((1.0 - ty) * ((1.0 - tx) * a + tx * b) + ty * ((1.0 - tx) * c + tx * d))
    }
}

/// Encode RGB8 pixels (`width x height`, top row first) as a PNG.
pub fn encode_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(rgb).map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for ch in bytes.chunks(3) {
        let b = [ch[0], *ch.get(1).unwrap_or(&0), *ch.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= ch.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    #[test]
    fn scale_ends_and_clamping() {
        let s = Scale { lo: 0.0, hi: 2.0 };
        assert_eq!(s.color(0.0), VIRIDIS[0]);
        assert_eq!(s.color(2.0), VIRIDIS[10]);
        assert_eq!(s.color(9.0), VIRIDIS[10]);
        assert_eq!(s.color(-1.0), VIRIDIS[0]);
        assert_eq!(s.color(1.0), VIRIDIS[5]);
        // Robust ends: one outlier among 1000 values does not set the top.
        let v = (0..1000).map(|k| if k == 7 { 1e6 } else { k as f64 / 1000.0 });
        let r = Scale::robust(v);
        assert_eq!(r.lo, 0.0);
        assert!(r.hi < 1.0 && r.hi > 0.98, "{r:?}");
        let flat = Scale::robust([3.0; 5].into_iter());
        assert!(flat.hi > flat.lo);
    }

    #[test]
    fn bilinear_is_exact_on_a_plane_and_respects_missing_nodes() {
        let (nx, ny) = (4, 3);
        let values = (0..nx * ny)
            .map(|k| Some(2.0 * (k % nx) as f64 - 0.5 * (k / nx) as f64))
            .collect();
        let mut r = Raster { nx, ny, values };
        let v = r.bilinear(1.3, 0.6).unwrap();
        assert!((v - (2.6 - 0.3)).abs() < 1e-14);
        r.values[nx + 1] = None;
        assert_eq!(r.bilinear(1.3, 0.6), None);
        assert!(r.bilinear(2.5, 1.5).is_some());
        // Image order: the top row (iy = ny - 1) comes first.
        let px = r.node_pixels(&Scale { lo: -1.0, hi: 6.0 });
        assert_eq!(px.len(), 3 * nx * ny);
        assert_eq!(&px[0..3], &{
            let c = Scale { lo: -1.0, hi: 6.0 }.color(-1.0);
            [c.0, c.1, c.2]
        });
    }

    #[test]
    fn png_round_trips_through_the_decoder() {
        let rgb: Vec<u8> = (0..2 * 3 * 3).map(|k| (k * 13) as u8).collect();
        let bytes = encode_png(&rgb, 3, 2).unwrap();
        let dec = png::Decoder::new(&bytes[..]);
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (3, 2));
        assert_eq!(&buf[..info.buffer_size()], &rgb[..]);
    }
}
