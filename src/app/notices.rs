//! What the status line tells the user: the last notice (not an error),
//! what the solver is loading, and the errors, each with its "Dismiss".

/// Errors kept at once (the oldest goes first).
pub const MAX_ERRORS: usize = 8;

/// The editor's messages for the status line.
#[derive(Debug, Default)]
pub struct Notices {
    errors: Vec<String>,
    notice: Option<String>,
    loading: Option<String>,
}

impl Notices {
    /// Adds an error line; the same failure on every frame of a drag shows
    /// once, and at most [`MAX_ERRORS`] are kept.
    pub fn error(&mut self, message: impl Into<String>) {
        let message = message.into();
        if self.errors.last() == Some(&message) {
            return;
        }
        self.errors.push(message);
        if self.errors.len() > MAX_ERRORS {
            self.errors.remove(0);
        }
    }

    /// Replaces the notice (a message that is not an error).
    pub fn notice(&mut self, message: impl Into<String>) {
        self.notice = Some(message.into());
    }

    /// What the solver is loading (None: done).
    pub fn set_loading(&mut self, what: Option<String>) {
        self.loading = what;
    }

    /// Removes error `index` (its "Dismiss").
    pub fn dismiss(&mut self, index: usize) {
        if index < self.errors.len() {
            self.errors.remove(index);
        }
    }

    pub fn errors(&self) -> &[String] {
        &self.errors
    }

    pub fn last_notice(&self) -> Option<&str> {
        self.notice.as_deref()
    }

    pub fn loading(&self) -> Option<&str> {
        self.loading.as_deref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_errors_show_once_and_the_oldest_goes_first() {
        let mut notices = Notices::default();
        notices.error("a");
        notices.error("a");
        assert_eq!(notices.errors(), ["a"]);
        for k in 0..MAX_ERRORS {
            notices.error(format!("e{k}"));
        }
        assert_eq!(notices.errors().len(), MAX_ERRORS);
        assert_eq!(notices.errors()[0], "e0");
        notices.dismiss(0);
        notices.dismiss(100);
        assert_eq!(notices.errors()[0], "e1");
    }
}
