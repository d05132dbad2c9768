//! The square box: walls at `x, y = +-L/2`, centred on the origin.

/// One of the four box walls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Wall {
    /// `x = -L/2`, inward normal `+x`.
    Left = 0,
    /// `x = +L/2`, inward normal `-x`.
    Right = 1,
    /// `y = -L/2` (the floor), inward normal `+y`.
    Bottom = 2,
    /// `y = +L/2`, inward normal `-y`.
    Top = 3,
}

impl Wall {
    /// All four walls, in index order.
    pub const ALL: [Wall; 4] = [Wall::Left, Wall::Right, Wall::Bottom, Wall::Top];

    /// Unit normal pointing into the box.
    #[inline]
    pub fn inward_normal(self) -> [f64; 2] {
        match self {
            Wall::Left => [1.0, 0.0],
            Wall::Right => [-1.0, 0.0],
            Wall::Bottom => [0.0, 1.0],
            Wall::Top => [0.0, -1.0],
        }
    }

    /// From an index 0..4 (the order of [`Wall::ALL`]).
    #[inline]
    pub fn from_index(i: u8) -> Wall {
        Wall::ALL[(i & 3) as usize]
    }
}

/// The square container of side `L`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimBox {
    /// Side length `L`.
    pub side: f64,
}

impl SimBox {
    /// Box of side `L`.
    pub fn new(side: f64) -> Self {
        Self { side }
    }

    /// Half side `L/2`.
    #[inline]
    pub fn half(&self) -> f64 {
        0.5 * self.side
    }

    /// Signed distance `h` from a point to a wall, positive inside the box.
    ///
    /// **(choice)** A centre past the wall has `h < 0`, so the image law still pushes
    /// it back in (a plain image disc would push it further out).
    #[inline]
    pub fn distance(&self, wall: Wall, x: f64, y: f64) -> f64 {
        let h = self.half();
        match wall {
            Wall::Left => x + h,
            Wall::Right => h - x,
            Wall::Bottom => y + h,
            Wall::Top => h - y,
        }
    }

    /// Box side from the packing fraction `phi = pi/(4 L^2) * sum d_i^2`.
    pub fn side_for_packing_fraction(sum_d2: f64, phi: f64) -> f64 {
        (std::f64::consts::PI * sum_d2 / (4.0 * phi)).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_box_side() {
        let l = SimBox::side_for_packing_fraction(2048.0 * (1.0 + 1.96), 0.833);
        assert!((l - 75.60).abs() < 0.01, "{l}");
    }

    #[test]
    fn distances_are_signed_inward() {
        let b = SimBox::new(10.0);
        assert_eq!(b.distance(Wall::Left, -4.0, 0.0), 1.0);
        assert_eq!(b.distance(Wall::Right, 6.0, 0.0), -1.0);
        assert_eq!(b.distance(Wall::Bottom, 0.0, -5.0), 0.0);
        assert_eq!(b.distance(Wall::Top, 0.0, 3.0), 2.0);
    }
}
