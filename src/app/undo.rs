//! Undo and redo of whole states (the 68 landmarks are small, so every edit
//! keeps the state before it).

/// The states before each edit, and those undone.
#[derive(Clone, Debug)]
pub struct UndoStack<T> {
    undo: Vec<(String, T)>,
    redo: Vec<(String, T)>,
    limit: usize,
}

impl<T: Clone> UndoStack<T> {
    /// Keeps at most `limit` edits.
    pub fn new(limit: usize) -> Self {
        Self {
            undo: Vec::new(),
            redo: Vec::new(),
            limit: limit.max(1),
        }
    }

    /// Records an edit called `label`; `before` is the state it changed.
    /// Clears the redo history.
    pub fn record(&mut self, label: impl Into<String>, before: T) {
        self.undo.push((label.into(), before));
        if self.undo.len() > self.limit {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    /// Undoes the last edit: returns the state to go back to; `current` is
    /// kept for redo.
    pub fn undo(&mut self, current: T) -> Option<T> {
        let (label, before) = self.undo.pop()?;
        self.redo.push((label, current));
        Some(before)
    }

    /// Redoes the last undone edit.
    pub fn redo(&mut self, current: T) -> Option<T> {
        let (label, after) = self.redo.pop()?;
        self.undo.push((label, current));
        Some(after)
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// The name of the edit [`Self::undo`] would undo.
    pub fn undo_label(&self) -> Option<&str> {
        self.undo.last().map(|(l, _)| l.as_str())
    }

    pub fn clear(&mut self) {
        self.undo.clear();
        self.redo.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undo_and_redo_walk_the_history_and_a_new_edit_clears_redo() {
        let mut stack = UndoStack::new(10);
        let mut state = 0;
        stack.record("a", state);
        state = 1;
        stack.record("b", state);
        state = 2;
        state = stack.undo(state).unwrap();
        assert_eq!(state, 1);
        state = stack.undo(state).unwrap();
        assert_eq!(state, 0);
        assert!(stack.undo(state).is_none());
        state = stack.redo(state).unwrap();
        assert_eq!(state, 1);
        stack.record("c", state);
        assert!(!stack.can_redo());
        assert_eq!(stack.undo_label(), Some("c"));
    }

    #[test]
    fn the_limit_drops_the_oldest_edit() {
        let mut stack = UndoStack::new(2);
        for i in 0..5 {
            stack.record(format!("{i}"), i);
        }
        assert_eq!(stack.undo(9), Some(4));
        assert_eq!(stack.undo(4), Some(3));
        assert_eq!(stack.undo(3), None);
    }
}
