//! Contact candidates: what a detector hands to the force loop.

use crate::model::walls::Wall;

/// Contact candidates produced by a detector.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Candidates {
    /// Particle pairs `(i, j)`, storage indices, each pair once.
    pub pairs: Vec<[u32; 2]>,
    /// Particle-wall candidates: storage index and wall.
    pub walls: Vec<(u32, Wall)>,
    /// Particles that may touch the cruiser (body or notch), each once.
    pub cruiser: Vec<u32>,
}

impl Candidates {
    /// Empty all lists, keeping their capacity.
    pub fn clear(&mut self) {
        self.pairs.clear();
        self.walls.clear();
        self.cruiser.clear();
    }
}
