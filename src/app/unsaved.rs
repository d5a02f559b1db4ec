//! The unsaved-changes flow: an action that would replace the work (open
//! another image or session, close the window) waits while the user is
//! asked; "Save session" saves first (to the session's file, or to one a
//! dialog asks for) and does the action only once the save succeeded,
//! "Discard changes" does it, "Cancel" drops it. A save that fails or whose
//! dialog is cancelled asks again, so no answer loses the work or the
//! action without the user saying so.
//!
//! ```text
//! Idle --request(unsaved)--> Asking(a) --Discard--> Idle, does a
//!                               |  ^ \---Cancel---> Idle, drops a
//!                          Save |  | save failed / cancelled
//!                               v  |
//!                            Saving(a) --saved--> Idle, does a
//! (doing Close ends in Closing: the window may close)
//! ```

use std::path::PathBuf;

use super::session::Session;
use crate::landmarks::Landmarks;

/// An action that replaces the work.
pub enum PendingAction {
    /// Show this image with these landmarks (None: the template, then the
    /// detected landmarks).
    OpenImage {
        path: PathBuf,
        image: image::RgbaImage,
        landmarks: Option<Landmarks>,
    },
    /// Continue this session, read from `session_path` (None: an autosave,
    /// which Save does not write over).
    LoadSession {
        session: Session,
        image: image::RgbaImage,
        session_path: Option<PathBuf>,
    },
    /// Close the window.
    Close,
}

/// The user's answer to "Unsaved changes".
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnsavedAnswer {
    /// Save the session, then do the action.
    Save,
    /// Do the action; the changes are lost.
    Discard,
    /// Do nothing: the work and the window stay.
    Cancel,
}

/// What the editor does after an answer.
pub enum AfterAnswer {
    Nothing,
    /// Save the session (to its file, or ask for one), then report the
    /// outcome with [`UnsavedChanges::save_finished`].
    Save,
    Perform(PendingAction),
}

enum FlowState {
    Idle,
    /// The prompt is shown for this action.
    Asking(PendingAction),
    /// The session is being saved (its dialog may be open); the action
    /// follows a successful save.
    Saving(PendingAction),
    /// The user agreed to close: the window may close.
    Closing,
}

/// The flow's state and the action waiting on the answer.
pub struct UnsavedChanges {
    state: FlowState,
}

impl Default for UnsavedChanges {
    fn default() -> Self {
        Self {
            state: FlowState::Idle,
        }
    }
}

impl UnsavedChanges {
    /// The user asked for `action`: returned to do at once when nothing is
    /// unsaved, else kept while the user is asked (replacing an action
    /// already waiting).
    pub fn request(&mut self, action: PendingAction, has_unsaved: bool) -> Option<PendingAction> {
        if has_unsaved {
            self.state = FlowState::Asking(action);
            None
        } else {
            Some(self.release(action))
        }
    }

    /// Whether the prompt is shown.
    pub fn is_asking(&self) -> bool {
        matches!(self.state, FlowState::Asking(_))
    }

    /// Whether an action waits (on the answer or on the save).
    pub fn is_waiting(&self) -> bool {
        matches!(self.state, FlowState::Asking(_) | FlowState::Saving(_))
    }

    /// Whether a session save for the flow is under way.
    pub fn is_saving(&self) -> bool {
        matches!(self.state, FlowState::Saving(_))
    }

    /// Whether the user agreed to close the window.
    pub fn close_allowed(&self) -> bool {
        matches!(self.state, FlowState::Closing)
    }

    /// The user answered the prompt (ignored when none is shown).
    pub fn answer(&mut self, answer: UnsavedAnswer) -> AfterAnswer {
        let action = match std::mem::replace(&mut self.state, FlowState::Idle) {
            FlowState::Asking(action) => action,
            other => {
                self.state = other;
                return AfterAnswer::Nothing;
            }
        };
        match answer {
            UnsavedAnswer::Save => {
                self.state = FlowState::Saving(action);
                AfterAnswer::Save
            }
            UnsavedAnswer::Discard => AfterAnswer::Perform(self.release(action)),
            UnsavedAnswer::Cancel => AfterAnswer::Nothing,
        }
    }

    /// A session save ended: when the answer asked for it, the action to do
    /// now (saved) or the user asked again (failed or cancelled); any other
    /// save changes nothing here.
    pub fn save_finished(&mut self, saved: bool) -> Option<PendingAction> {
        match std::mem::replace(&mut self.state, FlowState::Idle) {
            FlowState::Saving(action) if saved => Some(self.release(action)),
            FlowState::Saving(action) => {
                self.state = FlowState::Asking(action);
                None
            }
            other => {
                self.state = other;
                None
            }
        }
    }

    /// `action` is about to be done.
    fn release(&mut self, action: PendingAction) -> PendingAction {
        self.state = match action {
            PendingAction::Close => FlowState::Closing,
            _ => FlowState::Idle,
        };
        action
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn open_other_file() -> PendingAction {
        PendingAction::OpenImage {
            path: PathBuf::from("other.png"),
            image: image::RgbaImage::new(3, 2),
            landmarks: None,
        }
    }

    fn opens_other_file(action: Option<PendingAction>) -> bool {
        matches!(action, Some(PendingAction::OpenImage { path, image, .. })
            if path == Path::new("other.png") && image.dimensions() == (3, 2))
    }

    fn performed(after: AfterAnswer) -> Option<PendingAction> {
        match after {
            AfterAnswer::Perform(action) => Some(action),
            _ => None,
        }
    }

    /// Asks about `action` with unsaved changes: nothing is done yet.
    fn asking(action: PendingAction) -> UnsavedChanges {
        let mut flow = UnsavedChanges::default();
        assert!(flow.request(action, true).is_none(), "done without asking");
        assert!(flow.is_asking() && flow.is_waiting() && !flow.close_allowed());
        flow
    }

    #[test]
    fn nothing_unsaved_does_the_action_at_once() {
        let mut flow = UnsavedChanges::default();
        assert!(opens_other_file(flow.request(open_other_file(), false)));
        assert!(!flow.is_waiting() && !flow.close_allowed());
        assert!(matches!(
            flow.request(PendingAction::Close, false),
            Some(PendingAction::Close)
        ));
        assert!(flow.close_allowed());
    }

    #[test]
    fn discard_does_the_action_and_cancel_drops_it() {
        let mut flow = asking(open_other_file());
        assert!(opens_other_file(performed(
            flow.answer(UnsavedAnswer::Discard)
        )));
        assert!(!flow.is_waiting() && !flow.close_allowed());

        let mut flow = asking(PendingAction::Close);
        assert!(matches!(
            performed(flow.answer(UnsavedAnswer::Discard)),
            Some(PendingAction::Close)
        ));
        assert!(flow.close_allowed());

        for action in [open_other_file(), PendingAction::Close] {
            let mut flow = asking(action);
            assert!(matches!(
                flow.answer(UnsavedAnswer::Cancel),
                AfterAnswer::Nothing
            ));
            assert!(!flow.is_waiting() && !flow.close_allowed());
            // Nothing is left over for a later save or answer to do.
            assert!(flow.save_finished(true).is_none());
            assert!(matches!(
                flow.answer(UnsavedAnswer::Discard),
                AfterAnswer::Nothing
            ));
        }
    }

    #[test]
    fn save_does_the_action_only_after_the_save_and_a_failed_save_asks_again() {
        // Opening another file: saved, then the file opens.
        let mut flow = asking(open_other_file());
        assert!(matches!(
            flow.answer(UnsavedAnswer::Save),
            AfterAnswer::Save
        ));
        assert!(flow.is_saving() && !flow.is_asking());
        assert!(opens_other_file(flow.save_finished(true)));
        assert!(!flow.is_waiting());

        // The save failed (or its dialog was cancelled): asked again, with
        // the same file; Discard then still opens it.
        let mut flow = asking(open_other_file());
        flow.answer(UnsavedAnswer::Save);
        assert!(flow.save_finished(false).is_none());
        assert!(flow.is_asking());
        assert!(opens_other_file(performed(
            flow.answer(UnsavedAnswer::Discard)
        )));

        // Closing: the window closes only after the save.
        let mut flow = asking(PendingAction::Close);
        flow.answer(UnsavedAnswer::Save);
        assert!(!flow.close_allowed());
        assert!(flow.save_finished(false).is_none());
        assert!(!flow.close_allowed() && flow.is_asking());
        flow.answer(UnsavedAnswer::Save);
        assert!(matches!(
            flow.save_finished(true),
            Some(PendingAction::Close)
        ));
        assert!(flow.close_allowed());
    }

    #[test]
    fn a_save_the_answer_did_not_ask_for_leaves_the_question_open() {
        // A Save As from the menu that ends while the prompt is shown.
        let mut flow = asking(PendingAction::Close);
        assert!(flow.save_finished(true).is_none());
        assert!(flow.is_asking() && !flow.close_allowed());
        // A save of the work after the user agreed to close.
        flow.answer(UnsavedAnswer::Discard);
        assert!(flow.save_finished(false).is_none());
        assert!(flow.close_allowed());
    }

    #[test]
    fn a_newer_request_replaces_the_waiting_one() {
        let mut flow = asking(PendingAction::Close);
        assert!(flow.request(open_other_file(), true).is_none());
        assert!(opens_other_file(performed(
            flow.answer(UnsavedAnswer::Discard)
        )));
        assert!(!flow.close_allowed());
    }
}
