//! The cruiser's indentation (its notch) of any shape: a polygon in the cruiser
//! frame, open at the mouth, whose walls are the notch-wall segments.
//!
//! Cruiser frame (MODEL.md): `u = (p - C).e` along the heading, `w = (p - C).t`.
//! A polygon `P_0 .. P_m` lists the walls from the mouth corner on the `-t` side
//! (`P_0`) to the one on the `+t` side (`P_m`); both corners lie on the rim
//! `u^2 + w^2 = R^2`, the chord `P_m P_0` (the mouth) closes the polygon. The
//! definitions (`validation/geometry/INDENTATION.md` derives them):
//! - **region** (the notch rule's channel): the open polygon's interior, united
//!   with the mouth's strip, the points on or past the mouth chord (along `+e`)
//!   with `w` strictly between the corners' `w`. For the `width x depth`
//!   rectangle this is MODEL.md's strip `|w| < width/2, u > R - depth`;
//! - **pocket**: the closure of the region cut at the disc's front tangent,
//!   `u <= R`: the closed polygon plus the closed strip up to `u = R`. For the
//!   rectangle, MODEL.md's `R - depth <= u <= R, |w| <= width/2`;
//! - **rim** (the continuous rule): the circle without the opening, the arc
//!   between the mouth corners through the heading.
//!
//! The paper's square and every rectangle keep their own code in
//! [`crate::model::cruiser`] (the arithmetic of before, bit for bit); this module
//! holds every other shape. [`Polygon::new`] with [`Shape::Rectangle`] builds the
//! same rectangle as a polygon, so tests can hold the general code against it.

use crate::model::range::RangeError;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Most wall segments an indentation may have (fixed so that a step's world
/// segments live on the stack: [`Segments`]).
pub const MAX_WALLS: usize = 64;

/// Segments of a `rounded` indentation when `cruiser.notch_arc_segments` is not given.
pub const DEFAULT_ARC_SEGMENTS: usize = 16;

/// **(choice)** How far (in `d_s`) a polygon's mouth corner may lie from the rim;
/// it is then moved onto the rim exactly (`u = sqrt(R^2 - w^2)`, `w` kept). A
/// hundredth of a grain: enough for corners computed with a rounded `R` (the
/// paper scene's `R = 0.1 L` is 7.5602), small against any contact.
pub const RIM_TOLERANCE: f64 = 1e-2;

/// **(choice)** A centre within this distance (`d_s`) of a wall belongs to the
/// closed pocket of a polygonal indentation.
const ON_WALL: f64 = 1e-12;

/// **(choice)** Consecutive walls that turn by less than this angle (degrees)
/// meet at a smooth joint and act as one wall, through the nearest point of the
/// chain (a polyline standing for a curve: summing the image-disc law of every
/// segment within reach would count one contact two or three times). At a
/// sharper corner, as at the square's, each wall acts on its own.
pub const SMOOTH_JOINT_DEGREES: f64 = 30.0;

/// A notch wall segment in world coordinates (or in the cruiser frame), with the
/// normal used when a centre lies exactly on it (pointing into the region).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// First end point.
    pub a: [f64; 2],
    /// Second end point.
    pub b: [f64; 2],
    /// **(choice)** Direction of the push when the centre is exactly on the segment.
    pub normal: [f64; 2],
}

impl Segment {
    /// All zeros (the filler of [`Segments`]).
    pub const ZERO: Segment = Segment {
        a: [0.0; 2],
        b: [0.0; 2],
        normal: [0.0; 2],
    };

    /// Vector from the closest point of the segment to `p`.
    #[inline]
    pub fn offset_to(&self, p: [f64; 2]) -> [f64; 2] {
        let ab = [self.b[0] - self.a[0], self.b[1] - self.a[1]];
        let ap = [p[0] - self.a[0], p[1] - self.a[1]];
        let l2 = ab[0] * ab[0] + ab[1] * ab[1];
        let s = ((ap[0] * ab[0] + ap[1] * ab[1]) / l2).clamp(0.0, 1.0);
        [ap[0] - s * ab[0], ap[1] - s * ab[1]]
    }
}

/// The walls of an indentation in world coordinates, in a fixed-capacity array
/// (no allocation in the force loop), with the smooth joints between
/// consecutive walls ([`SMOOTH_JOINT_DEGREES`]). Dereferences to a slice.
#[derive(Debug, Clone, Copy)]
pub struct Segments {
    len: usize,
    s: [Segment; MAX_WALLS],
    /// `joint[k]`: segment `k` continues smoothly into `k + 1` (one wall).
    joint: [bool; MAX_WALLS],
}

impl Segments {
    /// No segment.
    #[inline]
    pub fn new() -> Self {
        Self {
            len: 0,
            s: [Segment::ZERO; MAX_WALLS],
            joint: [false; MAX_WALLS],
        }
    }

    /// Append one segment (at most [`MAX_WALLS`], which construction guarantees)
    /// that meets the next at a corner.
    #[inline]
    pub fn push(&mut self, seg: Segment) {
        self.s[self.len] = seg;
        self.len += 1;
    }

    /// Append one segment; `smooth`: it continues smoothly into the next one.
    #[inline]
    pub fn push_joined(&mut self, seg: Segment, smooth: bool) {
        self.joint[self.len] = smooth;
        self.push(seg);
    }

    /// Whether segment `k` continues smoothly into segment `k + 1`.
    #[inline]
    pub fn joint(&self, k: usize) -> bool {
        self.joint[k]
    }

    /// For each wall (a chain of segments meeting at smooth joints counts as
    /// one): the segment nearest to `p` and the vector from its nearest point to
    /// `p` (the first segment on a tie). Without joints, every segment in order.
    #[inline]
    pub fn for_each_wall(&self, p: [f64; 2], mut f: impl FnMut(&Segment, [f64; 2])) {
        let mut k = 0;
        while k < self.len {
            let mut best = (k, self.s[k].offset_to(p));
            if self.joint[k] {
                let mut h2 = best.1[0] * best.1[0] + best.1[1] * best.1[1];
                while self.joint[k] && k + 1 < self.len {
                    k += 1;
                    let o = self.s[k].offset_to(p);
                    let q = o[0] * o[0] + o[1] * o[1];
                    if q < h2 {
                        (best, h2) = ((k, o), q);
                    }
                }
            }
            f(&self.s[best.0], best.1);
            k += 1;
        }
    }
}

impl Default for Segments {
    fn default() -> Self {
        Self::new()
    }
}

impl std::ops::Deref for Segments {
    type Target = [Segment];
    #[inline]
    fn deref(&self) -> &[Segment] {
        &self.s[..self.len]
    }
}

impl<'a> IntoIterator for &'a Segments {
    type Item = &'a Segment;
    type IntoIter = std::slice::Iter<'a, Segment>;
    fn into_iter(self) -> Self::IntoIter {
        self.s[..self.len].iter()
    }
}

impl IntoIterator for Segments {
    type Item = Segment;
    type IntoIter = std::iter::Take<std::array::IntoIter<Segment, MAX_WALLS>>;
    fn into_iter(self) -> Self::IntoIter {
        self.s.into_iter().take(self.len)
    }
}

/// The shape family, as the scenario key `cruiser.notch_shape` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// A `notch_width x notch_depth` rectangle; the default is the paper's 2 x 2
    /// square, computed exactly as before this module existed.
    #[default]
    Rectangle,
    /// A triangle: the mouth corners and the apex `(R - depth, 0)`.
    V,
    /// A trapezoid: mouth `notch_width`, bottom `notch_bottom_width` at `R - depth`.
    Trapezoid,
    /// A half ellipse through the mouth corners and `(R - depth, 0)`, as a
    /// polyline of `notch_arc_segments` walls (a half circle when the depth below
    /// the mouth chord equals `notch_width / 2`).
    Rounded,
    /// Any polygon: `notch_vertices`.
    Polygon,
}

impl ShapeKind {
    /// The name used in scenario and state files.
    pub fn name(self) -> &'static str {
        match self {
            ShapeKind::Rectangle => "rectangle",
            ShapeKind::V => "v",
            ShapeKind::Trapezoid => "trapezoid",
            ShapeKind::Rounded => "rounded",
            ShapeKind::Polygon => "polygon",
        }
    }
}

/// A shape and its own parameters (the mouth width and the depth are the
/// cruiser's [`crate::model::cruiser::Notch`], except for a polygon, whose
/// vertices say everything).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// The rectangle (see [`ShapeKind::Rectangle`]).
    Rectangle,
    /// The triangle (see [`ShapeKind::V`]).
    V,
    /// The trapezoid (see [`ShapeKind::Trapezoid`]).
    Trapezoid {
        /// Width of the bottom wall at `u = R - depth`, in `d_s`.
        bottom_width: f64,
    },
    /// The half ellipse (see [`ShapeKind::Rounded`]).
    Rounded {
        /// Number of wall segments of the polyline.
        segments: usize,
    },
    /// Any polygon: vertices `[u, w]` in `d_s` from the cruiser centre, from the
    /// `-t` mouth corner to the `+t` one, both corners on the rim.
    Polygon {
        /// The vertices `P_0 .. P_m`.
        vertices: Vec<[f64; 2]>,
    },
}

impl Shape {
    /// The family.
    pub fn kind(&self) -> ShapeKind {
        match self {
            Shape::Rectangle => ShapeKind::Rectangle,
            Shape::V => ShapeKind::V,
            Shape::Trapezoid { .. } => ShapeKind::Trapezoid,
            Shape::Rounded { .. } => ShapeKind::Rounded,
            Shape::Polygon { .. } => ShapeKind::Polygon,
        }
    }

    /// The shape as one line of text (`v`, `trapezoid 1.5`, `rounded 16`,
    /// `polygon u0 w0 u1 w1 ...`), floats in their shortest round-trip form.
    pub fn to_text(&self) -> String {
        match self {
            Shape::Rectangle | Shape::V => self.kind().name().to_string(),
            Shape::Trapezoid { bottom_width } => format!("trapezoid {bottom_width}"),
            Shape::Rounded { segments } => format!("rounded {segments}"),
            Shape::Polygon { vertices } => {
                let mut s = String::from("polygon");
                for v in vertices {
                    s.push_str(&format!(" {} {}", v[0], v[1]));
                }
                s
            }
        }
    }

    /// Read [`Shape::to_text`]'s form back (exactly).
    pub fn from_text(text: &str) -> Result<Shape, String> {
        let mut it = text.split_whitespace();
        let name = it.next().ok_or("empty shape")?;
        let nums: Vec<f64> = it
            .map(|t| {
                t.parse::<f64>()
                    .map_err(|_| format!("`{t}` is not a number"))
            })
            .collect::<Result<_, _>>()?;
        let want = |n: usize| {
            if nums.len() == n {
                Ok(())
            } else {
                Err(format!(
                    "`{name}` takes {n} number(s), found {}",
                    nums.len()
                ))
            }
        };
        match name {
            "rectangle" => want(0).map(|_| Shape::Rectangle),
            "v" => want(0).map(|_| Shape::V),
            "trapezoid" => want(1).map(|_| Shape::Trapezoid {
                bottom_width: nums[0],
            }),
            "rounded" => {
                want(1)?;
                let n = nums[0];
                if n.fract() != 0.0 || !(0.0..=MAX_WALLS as f64).contains(&n) {
                    return Err(format!("`rounded {n}`: a whole number of segments"));
                }
                Ok(Shape::Rounded {
                    segments: n as usize,
                })
            }
            "polygon" => {
                if !nums.len().is_multiple_of(2) {
                    return Err("`polygon` takes pairs u w".into());
                }
                Ok(Shape::Polygon {
                    vertices: nums.chunks(2).map(|c| [c[0], c[1]]).collect(),
                })
            }
            _ => Err(format!(
                "unknown shape `{name}` (rectangle, v, trapezoid, rounded, polygon)"
            )),
        }
    }
}

/// The cruiser's indentation.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Indentation {
    /// The rectangle of the cruiser's `notch` (the paper's square by default),
    /// with the arithmetic of MODEL.md's notch as before.
    #[default]
    Rectangle,
    /// Any other shape, as a polygon built for the cruiser's radius.
    Polygon(Arc<Polygon>),
}

/// A wall in the cruiser frame: `a`, `b` and the normal into the region, as `[u, w]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalWall {
    /// First end (`P_k`).
    pub a: [f64; 2],
    /// Second end (`P_{k+1}`).
    pub b: [f64; 2],
    /// Unit normal pointing into the region.
    pub normal: [f64; 2],
}

/// A polygonal indentation built and checked for one cruiser radius.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    shape: Shape,
    radius: f64,
    vertices: Vec<[f64; 2]>,
    walls: Vec<LocalWall>,
    /// `smooth[k]`: wall `k` meets wall `k + 1` at a smooth joint.
    smooth: Vec<bool>,
    /// Bounding box of the region's part inside `u <= R`: `[u_min, w_min, w_max]`.
    bounds: [f64; 3],
}

fn err(key: &str, value: String, allowed: &str) -> RangeError {
    RangeError {
        key: key.into(),
        value,
        allowed: allowed.into(),
    }
}

/// `a x b` for `[u, w]` vectors.
#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// Orientation of `c` against the line `a -> b`: +1 left, -1 right, 0 on it.
fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> i32 {
    let x = cross(sub(b, a), sub(c, a));
    (x > 0.0) as i32 - (x < 0.0) as i32
}

/// Whether `c` (collinear with `a b`) lies within the segment's box.
fn on_segment(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    c[0] >= a[0].min(b[0])
        && c[0] <= a[0].max(b[0])
        && c[1] >= a[1].min(b[1])
        && c[1] <= a[1].max(b[1])
}

/// Whether the closed segments `p1 p2` and `q1 q2` share a point.
fn segments_meet(p1: [f64; 2], p2: [f64; 2], q1: [f64; 2], q2: [f64; 2]) -> bool {
    let (o1, o2) = (orient(p1, p2, q1), orient(p1, p2, q2));
    let (o3, o4) = (orient(q1, q2, p1), orient(q1, q2, p2));
    if o1 != o2 && o3 != o4 && o1 * o2 <= 0 && o3 * o4 <= 0 {
        return true;
    }
    (o1 == 0 && on_segment(p1, p2, q1))
        || (o2 == 0 && on_segment(p1, p2, q2))
        || (o3 == 0 && on_segment(q1, q2, p1))
        || (o4 == 0 && on_segment(q1, q2, p2))
}

impl Polygon {
    /// The indentation `shape` of mouth width `width` and depth `depth` (below the
    /// disc's front point, `u = R - depth`) for a cruiser of radius `radius`;
    /// a polygon ignores `width` and `depth`. Errors name the scenario key.
    pub fn new(radius: f64, width: f64, depth: f64, shape: &Shape) -> Result<Self, RangeError> {
        let r = radius;
        if let Shape::Polygon { vertices } = shape {
            return Self::from_vertices(
                r,
                vertices.clone(),
                shape.clone(),
                "cruiser.notch_vertices",
            );
        }
        let name = shape.kind().name();
        if !(width.is_finite() && width > 0.0 && width < 2.0 * r) {
            return Err(err(
                "cruiser.notch_width",
                format!("{width}"),
                &format!(
                    "0 < notch_width < 2R = {} for notch_shape = \"{name}\"",
                    2.0 * r
                ),
            ));
        }
        let hw = 0.5 * width;
        let u1 = (r * r - 0.25 * width * width).sqrt();
        let u0 = r - depth;
        let min_depth = r - u1;
        let rect = matches!(shape, Shape::Rectangle);
        let deep_enough = if rect {
            depth >= min_depth
        } else {
            depth > min_depth
        };
        if !(depth.is_finite() && deep_enough && depth <= r) {
            return Err(err(
                "cruiser.notch_depth",
                format!("{depth}"),
                &format!(
                    "{min_depth} {} notch_depth <= R = {r} for notch_shape = \"{name}\" (the bottom behind the mouth chord, in the front half)",
                    if rect { "<=" } else { "<" }
                ),
            ));
        }
        let vertices = match shape {
            Shape::Rectangle => vec![[u1, -hw], [u0, -hw], [u0, hw], [u1, hw]],
            Shape::V => vec![[u1, -hw], [u0, 0.0], [u1, hw]],
            Shape::Trapezoid { bottom_width } => {
                let hb = 0.5 * bottom_width;
                let inside = u0 * u0 + hb * hb < r * r;
                if !(bottom_width.is_finite() && *bottom_width > 0.0 && inside) {
                    return Err(err(
                        "cruiser.notch_bottom_width",
                        format!("{bottom_width}"),
                        &format!(
                            "0 < notch_bottom_width < {} (the bottom corners inside the cruiser at u = R - depth = {u0})",
                            2.0 * (r * r - u0 * u0).max(0.0).sqrt()
                        ),
                    ));
                }
                vec![[u1, -hw], [u0, -hb], [u0, hb], [u1, hw]]
            }
            Shape::Rounded { segments } => {
                let n = *segments;
                if !(2..=MAX_WALLS).contains(&n) {
                    return Err(err(
                        "cruiser.notch_arc_segments",
                        n.to_string(),
                        &format!("2 <= notch_arc_segments <= {MAX_WALLS}"),
                    ));
                }
                // Half ellipse centred on the mouth chord: semi-axes u1 - u0 along
                // -e and hw across, vertices at equal parameter steps, mirrored so
                // the polyline is exactly symmetric and ends on the corners.
                let a = u1 - u0;
                let mut v = vec![[0.0; 2]; n + 1];
                for k in 0..=n / 2 {
                    let th = std::f64::consts::PI * k as f64 / n as f64;
                    let p = if k == 0 {
                        [u1, -hw]
                    } else if 2 * k == n {
                        [u0, 0.0]
                    } else {
                        [u1 - a * th.sin(), -hw * th.cos()]
                    };
                    v[k] = p;
                    v[n - k] = [p[0], -p[1]];
                }
                if n % 2 == 0 {
                    // The apex, which the mirror wrote as w = -0.
                    v[n / 2] = [u0, 0.0];
                }
                v
            }
            Shape::Polygon { .. } => unreachable!(),
        };
        let key = match shape {
            Shape::Trapezoid { .. } => "cruiser.notch_bottom_width",
            Shape::Rounded { .. } => "cruiser.notch_arc_segments",
            _ => "cruiser.notch_depth",
        };
        Self::from_vertices(r, vertices, shape.clone(), key)
    }

    /// A polygon from its vertices (see the module docs); errors name `key`. The
    /// mouth corners are moved onto the rim if within [`RIM_TOLERANCE`].
    pub fn from_vertices(
        radius: f64,
        mut vertices: Vec<[f64; 2]>,
        shape: Shape,
        key: &str,
    ) -> Result<Self, RangeError> {
        let r = radius;
        let given = format!("{vertices:?}");
        let show = |_: &[[f64; 2]]| given.clone();
        let n = vertices.len();
        if !(3..=MAX_WALLS + 1).contains(&n) {
            return Err(err(
                key,
                show(&vertices),
                &format!("3 to {} vertices (2 to {MAX_WALLS} walls)", MAX_WALLS + 1),
            ));
        }
        if vertices.iter().flatten().any(|x| !x.is_finite()) {
            return Err(err(key, show(&vertices), "finite coordinates"));
        }
        for k in [0, n - 1] {
            let [u, w] = vertices[k];
            let off = u.hypot(w) - r;
            if off.abs() > RIM_TOLERANCE || u < 0.0 {
                return Err(err(
                    key,
                    show(&vertices),
                    &format!(
                        "mouth corners on the rim: the first and last vertex on the circle u^2 + w^2 = R^2 (R = {r}) within {RIM_TOLERANCE}, in the front half u >= 0; vertex {k} = [{u}, {w}] is {off:.3e} off it (the mouth is not on the rim)"
                    ),
                ));
            }
            vertices[k] = [(r * r - w * w).max(0.0).sqrt(), w];
        }
        let (m0, m1) = (vertices[0], vertices[n - 1]);
        if m0[1] >= m1[1] {
            return Err(err(
                key,
                show(&vertices),
                "vertices listed from the -t mouth corner (smaller w) to the +t one",
            ));
        }
        let chord = sub(m1, m0);
        for (k, &p) in vertices.iter().enumerate().take(n - 1).skip(1) {
            if p[0] < 0.0 {
                return Err(err(
                    key,
                    show(&vertices),
                    &format!(
                        "every vertex in the front half u >= 0 (vertex {k} has u = {})",
                        p[0]
                    ),
                ));
            }
            if p[0].hypot(p[1]) >= r {
                return Err(err(
                    key,
                    show(&vertices),
                    &format!(
                        "inner vertices strictly inside the cruiser (not wider than it): vertex {k} = {p:?} is {} from the centre, R = {r}",
                        p[0].hypot(p[1])
                    ),
                ));
            }
            // Behind the mouth: on the centre's side of the chord line.
            if cross(chord, sub(p, m0)) <= 0.0 {
                return Err(err(
                    key,
                    show(&vertices),
                    &format!("inner vertices strictly behind the mouth chord (vertex {k} = {p:?} is on or past it)"),
                ));
            }
        }
        // A simple polygon: walls plus the mouth chord, no two edges meeting except
        // neighbours at their shared vertex (and those not folding back).
        let edge = |k: usize| (vertices[k], vertices[(k + 1) % n]);
        for k in 0..n {
            let (a, b) = edge(k);
            if a == b {
                return Err(err(
                    key,
                    show(&vertices),
                    &format!("distinct consecutive vertices (vertex {k} repeats)"),
                ));
            }
        }
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = edge(i);
                let (c, d) = edge(j);
                let adjacent = j == i + 1 || (i == 0 && j == n - 1);
                let meet = if adjacent {
                    // Sharing one vertex: bad only if collinear and overlapping.
                    let (p, q, s) = if j == i + 1 { (a, b, d) } else { (b, a, c) };
                    let d1 = sub(q, p);
                    let d2 = sub(s, p);
                    cross(d1, d2) == 0.0 && d1[0] * d2[0] + d1[1] * d2[1] > 0.0
                } else {
                    segments_meet(a, b, c, d)
                };
                if meet {
                    return Err(err(
                        key,
                        show(&vertices),
                        &format!("a simple polygon, not self-intersecting (edge {i} meets edge {j}; edge {} is the mouth chord)", n - 1),
                    ));
                }
            }
        }
        // Walls with the normal into the interior (right of the direction of travel
        // for a clockwise polygon in the (u, w) plane).
        let area2: f64 = (0..n).map(|k| cross(edge(k).0, edge(k).1)).sum();
        let walls = (0..n - 1)
            .map(|k| {
                let (a, b) = edge(k);
                let d = sub(b, a);
                let l = d[0].hypot(d[1]);
                let normal = if area2 < 0.0 {
                    [d[1] / l, -d[0] / l]
                } else {
                    [-d[1] / l, d[0] / l]
                };
                LocalWall { a, b, normal }
            })
            .collect();
        let cos_joint = SMOOTH_JOINT_DEGREES.to_radians().cos();
        let smooth = (0..n - 1)
            .map(|k| {
                let (a, b) = edge(k);
                let (_, c) = edge(k + 1);
                let (d1, d2) = (sub(b, a), sub(c, b));
                let cos =
                    (d1[0] * d2[0] + d1[1] * d2[1]) / (d1[0].hypot(d1[1]) * d2[0].hypot(d2[1]));
                k + 2 < n && cos > cos_joint
            })
            .collect();
        let u_min = vertices.iter().map(|v| v[0]).fold(f64::INFINITY, f64::min);
        let w_min = vertices.iter().map(|v| v[1]).fold(f64::INFINITY, f64::min);
        let w_max = vertices
            .iter()
            .map(|v| v[1])
            .fold(f64::NEG_INFINITY, f64::max);
        Ok(Self {
            shape,
            radius: r,
            vertices,
            walls,
            smooth,
            bounds: [u_min, w_min, w_max],
        })
    }

    /// The shape it was built from.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// The cruiser radius it was built for.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The vertices `P_0 .. P_m` as `[u, w]` (mouth corners on the rim).
    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.vertices
    }

    /// The walls `P_k P_{k+1}` in the cruiser frame.
    pub fn walls(&self) -> &[LocalWall] {
        &self.walls
    }

    /// Whether wall `k` meets wall `k + 1` at a smooth joint (they act as one).
    pub fn smooth_joint(&self, k: usize) -> bool {
        self.smooth[k]
    }

    /// The mouth corners `(P_0, P_m)`.
    #[inline]
    pub fn mouth(&self) -> ([f64; 2], [f64; 2]) {
        (self.vertices[0], self.vertices[self.vertices.len() - 1])
    }

    /// The mouth's extent across the heading, `w(P_m) - w(P_0)`.
    pub fn width(&self) -> f64 {
        let (a, b) = self.mouth();
        b[1] - a[1]
    }

    /// The depth below the disc's front point, `R - min u`.
    pub fn depth(&self) -> f64 {
        self.radius - self.bounds[0]
    }

    /// Area of the polygon closed by the mouth chord, `d_s^2`.
    pub fn area(&self) -> f64 {
        let n = self.vertices.len();
        let a2: f64 = (0..n)
            .map(|k| cross(self.vertices[k], self.vertices[(k + 1) % n]))
            .sum();
        0.5 * a2.abs()
    }

    /// On or past the mouth chord's line (the side away from the centre).
    #[inline]
    fn past_mouth(&self, p: [f64; 2]) -> bool {
        let (a, b) = self.mouth();
        cross(sub(b, a), sub(p, a)) <= 0.0
    }

    /// Strictly inside the closed polygon (crossing number; a point exactly on a
    /// wall goes either way, which only a set of measure zero sees).
    fn inside(&self, p: [f64; 2]) -> bool {
        let v = &self.vertices;
        let n = v.len();
        let mut inside = false;
        let mut j = n - 1;
        for i in 0..n {
            let (a, b) = (v[i], v[j]);
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let u = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if p[0] < u {
                    inside = !inside;
                }
            }
            j = i;
        }
        inside
    }

    /// In the region (the notch rule's channel), `p = [u, w]`.
    #[inline]
    pub fn in_region(&self, p: [f64; 2]) -> bool {
        let [u_min, w_min, w_max] = self.bounds;
        if p[0] <= u_min || p[1] <= w_min || p[1] >= w_max {
            return false;
        }
        let (a, b) = self.mouth();
        (p[1] > a[1] && p[1] < b[1] && self.past_mouth(p)) || self.inside(p)
    }

    /// In the pocket (closed, up to the front tangent `u = R`), `p = [u, w]`.
    pub fn in_pocket(&self, p: [f64; 2]) -> bool {
        let [u_min, w_min, w_max] = self.bounds;
        let tol = ON_WALL;
        if p[0] < u_min - tol || p[0] > self.radius || p[1] < w_min - tol || p[1] > w_max + tol {
            return false;
        }
        let (a, b) = self.mouth();
        if p[1] >= a[1] && p[1] <= b[1] && self.past_mouth(p) {
            return true;
        }
        self.inside(p)
            || self.walls.iter().any(|s| {
                let seg = Segment {
                    a: s.a,
                    b: s.b,
                    normal: s.normal,
                };
                let o = seg.offset_to(p);
                o[0] * o[0] + o[1] * o[1] <= tol * tol
            })
    }

    /// The vector from the nearest point of the rim to `p = [u, w]` and the
    /// outward radial direction, both `[u, w]`: a point whose direction lies in
    /// the opening's sector is nearest to the nearer mouth corner, any other to its
    /// radial projection (at the centre the radial direction is `-e`).
    pub fn rim_offset(&self, p: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let [u, w] = p;
        let r = u.hypot(w);
        let radial = if r > 0.0 { [u / r, w / r] } else { [-1.0, 0.0] };
        let (m0, m1) = self.mouth();
        if cross(m0, p) > 0.0 && cross(p, m1) > 0.0 {
            let (d0, d1) = (sub(p, m0), sub(p, m1));
            let q = if d0[0] * d0[0] + d0[1] * d0[1] < d1[0] * d1[0] + d1[1] * d1[1] {
                d0
            } else {
                d1
            };
            (q, radial)
        } else {
            let s = r - self.radius;
            ([s * radial[0], s * radial[1]], radial)
        }
    }

    /// Corners of the pocket, `[u, w]`: the vertices and the strip's ends at
    /// `u = R`. The pocket is inside their convex hull.
    pub fn pocket_corners(&self) -> Vec<[f64; 2]> {
        let (a, b) = self.mouth();
        let mut v = self.vertices.clone();
        v.push([self.radius, a[1]]);
        v.push([self.radius, b[1]]);
        v
    }
}

/// The largest shift `delta` that keeps the pocket (given by its corners
/// `[u, w]`) inside the disc of radius `r` once moved by `-(R + delta) e`:
/// `min (u - R + sqrt(R^2 - w^2))` over the corners.
pub fn max_shift_delta(r: f64, pocket_corners: &[[f64; 2]]) -> f64 {
    pocket_corners
        .iter()
        .map(|&[u, w]| u - r + (r * r - w * w).max(0.0).sqrt())
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 7.56;

    #[test]
    fn named_shapes_have_their_vertices() {
        let u1 = (R * R - 1.0f64).sqrt();
        let v = Polygon::new(R, 2.0, 2.0, &Shape::V).unwrap();
        assert_eq!(v.vertices(), &[[u1, -1.0], [R - 2.0, 0.0], [u1, 1.0]]);
        assert_eq!(v.walls().len(), 2);
        assert!((v.area() - 0.5 * 2.0 * (u1 - (R - 2.0))).abs() < 1e-12);
        let t = Polygon::new(R, 2.0, 2.0, &Shape::Trapezoid { bottom_width: 1.0 }).unwrap();
        assert_eq!(t.vertices()[1], [R - 2.0, -0.5]);
        assert!((t.area() - 0.5 * (2.0 + 1.0) * (u1 - (R - 2.0))).abs() < 1e-12);
        for n in [2, 3, 16, 17, 64] {
            let c = Polygon::new(R, 2.0, 2.0, &Shape::Rounded { segments: n }).unwrap();
            assert_eq!(c.walls().len(), n);
            let vs = c.vertices();
            assert_eq!(vs[0], [u1, -1.0]);
            assert_eq!(vs[n], [u1, 1.0]);
            // On the half ellipse ((u1 - u)/a)^2 + w^2 = 1, mirror-symmetric.
            let a = u1 - (R - 2.0);
            for (k, p) in vs.iter().enumerate() {
                assert!((((u1 - p[0]) / a).powi(2) + p[1] * p[1] - 1.0).abs() < 1e-12);
                assert_eq!(p[0], vs[n - k][0]);
                assert_eq!(p[1], -vs[n - k][1]);
            }
        }
        // A fine half ellipse has the area pi a b / 2 (the inscribed polyline is less).
        let c = Polygon::new(R, 2.0, 2.0, &Shape::Rounded { segments: 64 }).unwrap();
        let a = u1 - (R - 2.0);
        let exact = 0.5 * std::f64::consts::PI * a * 1.0;
        assert!(
            c.area() < exact && c.area() > exact * (1.0 - 2e-3),
            "{}",
            c.area()
        );
    }

    #[test]
    fn walls_have_inward_unit_normals() {
        for shape in [
            Shape::Rectangle,
            Shape::V,
            Shape::Trapezoid { bottom_width: 3.0 },
            Shape::Rounded { segments: 9 },
        ] {
            let p = Polygon::new(R, 2.4, 2.5, &shape).unwrap();
            for s in p.walls() {
                let m = [0.5 * (s.a[0] + s.b[0]), 0.5 * (s.a[1] + s.b[1])];
                assert!((s.normal[0].hypot(s.normal[1]) - 1.0).abs() < 1e-15);
                let probe = [m[0] + 1e-6 * s.normal[0], m[1] + 1e-6 * s.normal[1]];
                let out = [m[0] - 1e-6 * s.normal[0], m[1] - 1e-6 * s.normal[1]];
                assert!(p.in_region(probe) && !p.in_region(out), "{shape:?} {s:?}");
            }
        }
    }

    #[test]
    fn the_rectangle_polygon_has_modelmds_channel_and_pocket() {
        let p = Polygon::new(R, 2.0, 2.0, &Shape::Rectangle).unwrap();
        for (u, w, channel, pocket) in [
            (6.5, 0.0, true, true),
            (7.55, 0.999, true, true),
            (9.0, 0.99, true, false),
            (9.0, 1.001, false, false),
            (5.55, 0.0, false, false),
            (5.56, 0.5, false, true),
            (7.56, 1.0, false, true),
            (7.57, 0.0, true, false),
            (6.5, 1.01, false, false),
            (-6.5, 0.0, false, false),
        ] {
            assert_eq!(p.in_region([u, w]), channel, "channel at ({u}, {w})");
            assert_eq!(p.in_pocket([u, w]), pocket, "pocket at ({u}, {w})");
        }
    }

    #[test]
    fn bad_polygons_are_refused_naming_the_problem() {
        let u1 = (R * R - 1.0f64).sqrt();
        let k = "cruiser.notch_vertices";
        let bad = |v: Vec<[f64; 2]>| {
            Polygon::from_vertices(R, v.clone(), Shape::Polygon { vertices: v }, k)
                .unwrap_err()
                .to_string()
        };
        assert!(bad(vec![[u1, -1.0], [u1, 1.0]]).contains("3 to"));
        assert!(bad(vec![[7.0, -1.0], [5.0, 0.0], [u1, 1.0]]).contains("mouth is not on the rim"));
        assert!(bad(vec![[u1, 1.0], [5.0, 0.0], [u1, -1.0]]).contains("-t mouth corner"));
        // A bow tie: the walls cross.
        let e = bad(vec![[u1, -1.0], [5.0, 0.5], [5.0, -0.5], [u1, 1.0]]);
        assert!(e.contains("self-intersecting") && e.contains(k), "{e}");
        // Wider than the cruiser.
        assert!(bad(vec![[u1, -1.0], [3.0, 7.0], [u1, 1.0]]).contains("not wider"));
        // Past the mouth.
        assert!(bad(vec![[u1, -1.0], [7.5, 0.0], [u1, 1.0]]).contains("behind the mouth"));
        assert!(bad(vec![[u1, -1.0], [-0.5, 0.0], [u1, 1.0]]).contains("front half"));
        assert!(bad(vec![[u1, -1.0], [5.0, 0.0], [5.0, 0.0], [u1, 1.0]]).contains("repeats"));
        // A mouth corner 1e-3 off the rim is moved onto it.
        let ok = Polygon::from_vertices(
            R,
            vec![[u1 + 1e-3, -1.0], [5.0, 0.0], [u1, 1.0]],
            Shape::V,
            k,
        )
        .unwrap();
        assert_eq!(ok.vertices()[0], [u1, -1.0]);
    }

    #[test]
    fn named_shape_errors_name_their_key() {
        let e = Polygon::new(R, 2.0, 0.01, &Shape::V).unwrap_err();
        assert_eq!(e.key, "cruiser.notch_depth");
        let e = Polygon::new(R, 16.0, 2.0, &Shape::V).unwrap_err();
        assert_eq!(e.key, "cruiser.notch_width");
        let e = Polygon::new(R, 2.0, 6.0, &Shape::Trapezoid { bottom_width: 14.9 }).unwrap_err();
        assert_eq!(e.key, "cruiser.notch_bottom_width");
        let e = Polygon::new(R, 2.0, 2.0, &Shape::Rounded { segments: 1 }).unwrap_err();
        assert_eq!(e.key, "cruiser.notch_arc_segments");
    }

    #[test]
    fn shape_text_round_trips() {
        for s in [
            Shape::Rectangle,
            Shape::V,
            Shape::Trapezoid {
                bottom_width: 1.0 / 3.0,
            },
            Shape::Rounded { segments: 16 },
            Shape::Polygon {
                vertices: vec![[7.49, -1.0], [0.1 + 0.2, 1e-300], [7.49, 1.0]],
            },
        ] {
            assert_eq!(Shape::from_text(&s.to_text()).unwrap(), s);
        }
        assert!(Shape::from_text("hexagon").is_err());
        assert!(Shape::from_text("trapezoid").is_err());
        assert!(Shape::from_text("rounded 2.5").is_err());
    }

    #[test]
    fn the_shift_limit_is_where_a_corner_reaches_the_rim() {
        // The square at R = 7.56: (u0 - R - delta)^2 + 1 = R^2 at delta = u1 - 2.
        let u1 = (R * R - 1.0f64).sqrt();
        let corners = [[R - 2.0, -1.0], [R - 2.0, 1.0], [R, -1.0], [R, 1.0]];
        assert!((max_shift_delta(R, &corners) - (u1 - 2.0)).abs() < 1e-12);
    }

    #[test]
    fn only_a_polylines_gentle_joints_are_smooth() {
        let joints = |p: &Polygon| (0..p.walls().len()).filter(|&k| p.smooth_joint(k)).count();
        for shape in [
            Shape::Rectangle,
            Shape::V,
            Shape::Trapezoid { bottom_width: 1.0 },
        ] {
            assert_eq!(
                joints(&Polygon::new(R, 2.0, 2.0, &shape).unwrap()),
                0,
                "{shape:?}"
            );
        }
        // A half ellipse of 16 walls turns by about 180/16 degrees at each joint.
        let c = Polygon::new(R, 3.0, 2.5, &Shape::Rounded { segments: 16 }).unwrap();
        assert_eq!(joints(&c), 15);
        assert!(!c.smooth_joint(15));
        // Four walls: 45-degree turns are corners.
        let c = Polygon::new(R, 3.0, 2.5, &Shape::Rounded { segments: 4 }).unwrap();
        assert_eq!(joints(&c), 0);
    }

    #[test]
    fn a_smooth_chain_acts_through_its_nearest_segment_only() {
        let seg = |a: [f64; 2], b: [f64; 2]| Segment {
            a,
            b,
            normal: [0.0, 1.0],
        };
        // Three collinear pieces of the line y = 0, and a separate wall x = 3.
        let mut s = Segments::new();
        s.push_joined(seg([-3.0, 0.0], [-1.0, 0.0]), true);
        s.push_joined(seg([-1.0, 0.0], [1.0, 0.0]), true);
        s.push_joined(seg([1.0, 0.0], [3.0, 0.0]), false);
        s.push(seg([3.0, 0.0], [3.0, 2.0]));
        let mut hits = Vec::new();
        s.for_each_wall([0.9, 0.4], |w, o| hits.push((w.a, o)));
        assert_eq!(
            hits,
            vec![([-1.0, 0.0], [0.0, 0.4]), ([3.0, 0.0], [-2.1, 0.0])]
        );
        // Without joints every segment is a wall of its own.
        let mut t = Segments::new();
        for w in s.iter() {
            t.push(*w);
        }
        let mut n = 0;
        t.for_each_wall([0.9, 0.4], |_, _| n += 1);
        assert_eq!(n, 4);
    }

    #[test]
    fn segments_behave_as_a_slice() {
        let mut s = Segments::new();
        assert!(s.is_empty());
        let seg = Segment {
            a: [0.0, 0.0],
            b: [1.0, 0.0],
            normal: [0.0, 1.0],
        };
        s.push(seg);
        s.push(seg);
        assert_eq!(s.len(), 2);
        assert_eq!((&s).into_iter().count(), 2);
        assert_eq!(s.into_iter().count(), 2);
        assert_eq!(seg.offset_to([0.5, 2.0]), [0.0, 2.0]);
        assert_eq!(seg.offset_to([3.0, 0.0]), [2.0, 0.0]);
    }
}
