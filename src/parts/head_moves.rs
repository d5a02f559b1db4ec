//! Moves of single head vertices made after the fit, for what the fitted
//! camera must see through the openings (the lips behind a drawn grin's
//! teeth, the lids closed to a drawn squint). The parts are placed on the
//! head before them; the viewport and every export apply the same moves.

use glam::DVec3;

/// Head vertices and their moves (cm, the fitted camera's world frame).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HeadMoves {
    pub moves: Vec<(u32, DVec3)>,
}

impl HeadMoves {
    /// Moves the vertices of `head` (shape 11248, cm).
    pub fn apply(&self, head: &mut [DVec3]) {
        for &(v, by) in &self.moves {
            if let Some(p) = head.get_mut(v as usize) {
                *p += by;
            }
        }
    }

    /// These moves followed by `other`'s.
    pub fn extend(&mut self, other: HeadMoves) {
        self.moves.extend(other.moves);
    }

    pub fn is_empty(&self) -> bool {
        self.moves.is_empty()
    }
}
