//! A progress bar that appears only on a terminal and only for work longer than about
//! a second.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Set when several inputs are coded at once (`encode` of a folder): their bars would
/// overwrite each other, so none is drawn.
static QUIET: AtomicBool = AtomicBool::new(false);

/// Draws no bar from now on.
pub fn quiet() {
    QUIET.store(true, Ordering::Relaxed);
}

/// Counts work done; draws a bar on stderr once the work has taken a second.
pub struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: bool,
    enabled: bool,
}

impl Progress {
    /// Progress over `total` units named `what` (e.g. "encoding frames").
    pub fn new(what: &str, total: u64) -> Self {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
        if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({eta} left)")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(what.to_string());
        Progress {
            bar,
            start: Instant::now(),
            shown: false,
            enabled: std::io::stderr().is_terminal() && !QUIET.load(Ordering::Relaxed),
        }
    }

    /// Records that `done` units are complete.
    pub fn set(&mut self, done: u64) {
        if self.enabled && !self.shown && self.start.elapsed() > Duration::from_secs(1) {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        self.bar.set_position(done);
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}
