//! The landmarks being edited: moves (with the symmetry switch), selection,
//! undo / redo, reset to the automatic placement, and the edit revision that
//! tells the solver and "unsaved changes" apart.

use std::collections::BTreeSet;

use crate::landmarks::{LANDMARK_COUNT, Landmarks, mirror_partner};

use super::undo::UndoStack;

/// Landmarks on the midline that define the face's symmetry axis (nose
/// bridge top, chin).
const AXIS_TOP: usize = 27;
const AXIS_BOTTOM: usize = 8;

pub struct LandmarkEditor {
    landmarks: Landmarks,
    /// Where the points were placed automatically (template or file), for
    /// "reset".
    automatic: Landmarks,
    pub selection: BTreeSet<usize>,
    history: UndoStack<Vec<[f64; 2]>>,
    /// The state before the drag in progress.
    drag_before: Option<Vec<[f64; 2]>>,
    revision: u64,
    saved_revision: u64,
}

impl LandmarkEditor {
    pub fn new(landmarks: Landmarks) -> Self {
        Self {
            automatic: landmarks.clone(),
            landmarks,
            selection: BTreeSet::new(),
            history: UndoStack::new(500),
            drag_before: None,
            revision: 0,
            saved_revision: 0,
        }
    }

    /// Starts over with new landmarks (a new image): no history, unmodified.
    pub fn replace(&mut self, landmarks: Landmarks) {
        self.automatic = landmarks.clone();
        self.landmarks = landmarks;
        self.selection.clear();
        self.history.clear();
        self.drag_before = None;
        self.revision += 1;
        self.saved_revision = self.revision;
    }

    pub fn landmarks(&self) -> &Landmarks {
        &self.landmarks
    }

    pub fn automatic(&self) -> &Landmarks {
        &self.automatic
    }

    pub fn point(&self, k: usize) -> [f64; 2] {
        self.landmarks.points[k]
    }

    /// Increments on every change of the points.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Changed since the last [`Self::mark_saved`].
    pub fn is_modified(&self) -> bool {
        self.revision != self.saved_revision
    }

    pub fn mark_saved(&mut self) {
        self.saved_revision = self.revision;
    }

    pub fn is_dragging(&self) -> bool {
        self.drag_before.is_some()
    }

    /// Opens one undoable edit that the following [`Self::drag_by`] calls
    /// make up.
    pub fn begin_drag(&mut self) {
        if self.drag_before.is_none() {
            self.drag_before = Some(self.landmarks.points.clone());
        }
    }

    /// Moves `indices` by `delta_in_image` (pixels); with `symmetric` (the
    /// symmetry switch, [`super::session::EditorSettings::symmetry`]) each
    /// point's mirror partner, when not moved itself, moves by the delta
    /// mirrored about the face's axis.
    pub fn drag_by(
        &mut self,
        indices: &BTreeSet<usize>,
        delta_in_image: [f64; 2],
        symmetric: bool,
    ) {
        if indices.is_empty() || (delta_in_image[0] == 0.0 && delta_in_image[1] == 0.0) {
            return;
        }
        let mirrored = self.mirror_delta(delta_in_image);
        let mut moves: Vec<(usize, [f64; 2])> = Vec::new();
        for &k in indices.iter().filter(|&&k| k < LANDMARK_COUNT) {
            moves.push((k, delta_in_image));
            if let Some(partner) = mirror_partner(k)
                && symmetric
                && partner != k
                && !indices.contains(&partner)
            {
                moves.push((partner, mirrored));
            }
        }
        for (k, d) in moves {
            let p = &mut self.landmarks.points[k];
            p[0] += d[0];
            p[1] += d[1];
        }
        self.revision += 1;
    }

    /// Closes the drag: one undo step if anything moved.
    pub fn end_drag(&mut self) {
        if let Some(before) = self.drag_before.take()
            && before != self.landmarks.points
        {
            self.history.record("move landmarks", before);
        }
    }

    /// Moves the points as one undoable edit ([`Self::drag_by`]).
    pub fn move_points(
        &mut self,
        indices: &BTreeSet<usize>,
        delta_in_image: [f64; 2],
        symmetric: bool,
    ) {
        self.begin_drag();
        self.drag_by(indices, delta_in_image, symmetric);
        self.end_drag();
    }

    /// Replaces all points as one undoable edit (a loaded file, the template
    /// in a face box).
    pub fn set_all(&mut self, label: &str, landmarks: Landmarks) {
        self.end_drag();
        if landmarks.points == self.landmarks.points {
            return;
        }
        let before = std::mem::replace(&mut self.landmarks.points, landmarks.points);
        self.history.record(label, before);
        self.revision += 1;
    }

    /// Sets the automatic placement (what reset returns to).
    pub fn set_automatic(&mut self, landmarks: Landmarks) {
        self.automatic = landmarks;
    }

    /// Back to the automatic placement (undoable).
    pub fn reset_to_automatic(&mut self) {
        let automatic = self.automatic.clone();
        self.set_all("reset landmarks", automatic);
    }

    pub fn undo(&mut self) -> bool {
        self.end_drag();
        match self.history.undo(self.landmarks.points.clone()) {
            Some(points) => {
                self.landmarks.points = points;
                self.revision += 1;
                true
            }
            None => false,
        }
    }

    pub fn redo(&mut self) -> bool {
        self.end_drag();
        match self.history.redo(self.landmarks.points.clone()) {
            Some(points) => {
                self.landmarks.points = points;
                self.revision += 1;
                true
            }
            None => false,
        }
    }

    pub fn can_undo(&self) -> bool {
        self.history.can_undo()
    }

    pub fn can_redo(&self) -> bool {
        self.history.can_redo()
    }

    /// `delta` reflected about the face's symmetry axis (from the top of the
    /// nose bridge to the chin; vertical if they coincide).
    pub fn mirror_delta(&self, delta: [f64; 2]) -> [f64; 2] {
        let a = self.landmarks.points[AXIS_TOP];
        let b = self.landmarks.points[AXIS_BOTTOM];
        let (mut ax, mut ay) = (b[0] - a[0], b[1] - a[1]);
        let len = (ax * ax + ay * ay).sqrt();
        if len < 1e-9 {
            (ax, ay) = (0.0, 1.0);
        } else {
            (ax, ay) = (ax / len, ay / len);
        }
        let along = delta[0] * ax + delta[1] * ay;
        [2.0 * along * ax - delta[0], 2.0 * along * ay - delta[1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn upright_face() -> Landmarks {
        let mut points = vec![[100.0, 100.0]; LANDMARK_COUNT];
        points[AXIS_TOP] = [100.0, 50.0];
        points[AXIS_BOTTOM] = [100.0, 150.0];
        Landmarks { points }
    }

    #[test]
    fn symmetry_moves_the_partner_mirrored_and_undo_restores_both() {
        let mut editor = LandmarkEditor::new(upright_face());
        let before = editor.landmarks().clone();
        editor.move_points(&BTreeSet::from([36]), [5.0, -3.0], true);
        assert_eq!(editor.point(36), [105.0, 97.0]);
        assert_eq!(editor.point(45), [95.0, 97.0]);
        assert!(editor.is_modified());
        assert!(editor.undo());
        assert_eq!(editor.landmarks(), &before);
        assert!(editor.redo());
        assert_eq!(editor.point(45), [95.0, 97.0]);
    }

    #[test]
    fn a_drag_is_one_undo_step_and_midline_points_move_plainly() {
        let mut editor = LandmarkEditor::new(upright_face());
        editor.begin_drag();
        for _ in 0..10 {
            editor.drag_by(&BTreeSet::from([30]), [1.0, 0.5], true);
        }
        editor.end_drag();
        assert_eq!(editor.point(30), [110.0, 105.0]);
        assert!(editor.undo());
        assert_eq!(editor.point(30), [100.0, 100.0]);
        assert!(!editor.can_undo());
    }

    #[test]
    fn selected_partners_move_together_and_reset_returns_to_the_automatic_placement() {
        let mut editor = LandmarkEditor::new(upright_face());
        editor.move_points(&BTreeSet::from([0, 16]), [2.0, 0.0], true);
        assert_eq!(editor.point(0), [102.0, 100.0]);
        assert_eq!(editor.point(16), [102.0, 100.0]);
        editor.reset_to_automatic();
        assert_eq!(editor.landmarks(), editor.automatic());
        assert!(editor.undo());
        assert_eq!(editor.point(0), [102.0, 100.0]);
    }

    #[test]
    fn mirroring_follows_a_tilted_axis() {
        let mut face = upright_face();
        face.points[AXIS_TOP] = [50.0, 50.0];
        face.points[AXIS_BOTTOM] = [150.0, 150.0];
        let editor = LandmarkEditor::new(face);
        let d = editor.mirror_delta([1.0, 0.0]);
        assert!(
            (d[0] - 0.0).abs() < 1e-12 && (d[1] - 1.0).abs() < 1e-12,
            "{d:?}"
        );
    }
}
