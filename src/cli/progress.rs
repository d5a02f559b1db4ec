//! A progress bar on stderr (indicatif, with the `progress` feature); without
//! the feature the same calls draw nothing and messages print as lines.

/// A bar with a label (`"fitting"`, `"evaluating"`, ...), hidden until the
/// first `set_position`/`inc` when made with [`Progress::hidden_until_used`].
pub struct Progress {
    #[cfg(feature = "progress")]
    bar: indicatif::ProgressBar,
    #[cfg(feature = "progress")]
    shown: bool,
}

impl Progress {
    /// A visible bar over `len` steps.
    pub fn new(label: &str, len: u64) -> Self {
        let mut p = Self::hidden_until_used(label, len);
        p.show();
        p
    }

    /// A bar that stays hidden until it first moves (the space build shows
    /// one only when the cache misses).
    #[cfg_attr(not(feature = "progress"), allow(unused_variables))]
    pub fn hidden_until_used(label: &str, len: u64) -> Self {
        #[cfg(feature = "progress")]
        {
            let bar = indicatif::ProgressBar::new(len);
            let template = format!("{label} {{bar:30}} {{pos}}/{{len}} {{msg}}");
            if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
                bar.set_style(style);
            }
            bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
            Self { bar, shown: false }
        }
        #[cfg(not(feature = "progress"))]
        Self {}
    }

    fn show(&mut self) {
        #[cfg(feature = "progress")]
        if !self.shown {
            self.bar
                .set_draw_target(indicatif::ProgressDrawTarget::stderr());
            self.shown = true;
        }
    }

    /// Moves to `done` of `total`, working on `message`.
    #[cfg_attr(not(feature = "progress"), allow(unused_variables))]
    pub fn set(&mut self, done: u64, total: u64, message: &str) {
        self.show();
        #[cfg(feature = "progress")]
        {
            self.bar.set_length(total);
            self.bar.set_position(done);
            self.bar.set_message(message.to_string());
        }
    }

    /// The item now being worked on.
    #[cfg_attr(not(feature = "progress"), allow(unused_variables))]
    pub fn set_message(&self, message: &str) {
        #[cfg(feature = "progress")]
        self.bar.set_message(message.to_string());
    }

    /// One more step done.
    pub fn inc(&self) {
        #[cfg(feature = "progress")]
        self.bar.inc(1);
    }

    /// Prints a line on stderr without tearing the bar.
    pub fn println(&self, line: &str) {
        #[cfg(feature = "progress")]
        self.bar.suspend(|| eprintln!("{line}"));
        #[cfg(not(feature = "progress"))]
        eprintln!("{line}");
    }

    /// Removes the bar.
    pub fn finish(&self) {
        #[cfg(feature = "progress")]
        self.bar.finish_and_clear();
    }
}
