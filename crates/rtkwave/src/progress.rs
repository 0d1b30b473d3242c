//! A progress bar for long runs: drawn on stderr (indicatif) only when stderr is a terminal, nothing
//! otherwise (pipes, files, CI logs stay clean). The library never decides to draw: the binary creates the
//! bar with [`Progress::stderr_if_terminal`], library callers and tests pass [`Progress::hidden`].
//!
//! One [`Progress`] can be shared by the threads of a run (`&Progress` is `Sync`): every call is an atomic
//! counter update, and indicatif redraws at most 20 times a second.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// A progress counter, drawn or not.
#[derive(Debug, Clone)]
pub struct Progress {
    bar: Option<ProgressBar>,
}

impl Progress {
    /// Counts nothing and draws nothing.
    pub fn hidden() -> Self {
        Progress { bar: None }
    }

    /// A bar of `total` steps labelled `label`, drawn on stderr if stderr is a terminal; hidden otherwise.
    pub fn stderr_if_terminal(total: u64, label: &str) -> Self {
        if !std::io::stderr().is_terminal() {
            return Progress::hidden();
        }
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        let style = ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} epochs ({eta} left)")
            .map(|s| s.progress_chars("=> "))
            .unwrap_or_else(|_| ProgressStyle::default_bar());
        bar.set_style(style);
        bar.set_message(label.to_string());
        Progress { bar: Some(bar) }
    }

    /// Whether anything is drawn.
    pub fn is_visible(&self) -> bool {
        self.bar.is_some()
    }

    /// Advances by `n` steps.
    pub fn inc(&self, n: u64) {
        if let Some(b) = &self.bar {
            b.inc(n);
        }
    }

    /// Changes the label.
    pub fn set_label(&self, label: &str) {
        if let Some(b) = &self.bar {
            b.set_message(label.to_string());
        }
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hidden_counts_nothing_and_is_shareable() {
        let p = Progress::hidden();
        assert!(!p.is_visible());
        std::thread::scope(|s| {
            s.spawn(|| p.inc(3));
            s.spawn(|| p.inc(4));
        });
        p.finish();
        // Under `cargo test` stderr is captured (not a terminal): nothing may be drawn.
        if !std::io::stderr().is_terminal() {
            assert!(!Progress::stderr_if_terminal(10, "x").is_visible());
        }
    }
}
