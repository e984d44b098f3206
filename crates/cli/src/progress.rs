//! Progress of long commands (cycle-branch, cycle-map, figures, pack --portable) on stderr:
//! an indicatif bar when stderr is a terminal and `--quiet` is not given, nothing otherwise,
//! so that piped or redirected output (CSV, JSON, logs) stays exactly what the command
//! writes. Warnings are not progress: [`Ui::warn`] prints them whatever `--quiet` says.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// How a command talks to the person running it, besides its output.
#[derive(Clone, Copy, Debug)]
pub struct Ui {
    /// Draw progress bars (stderr is a terminal and no `--quiet`).
    pub progress: bool,
}

impl Ui {
    pub fn new(quiet: bool) -> Self {
        Ui { progress: !quiet && std::io::stderr().is_terminal() }
    }

    /// A bar of `total` steps, labelled `what` (hidden unless [`Ui::progress`]).
    pub fn bar(&self, total: u64, what: &str) -> Progress {
        if !self.progress {
            return Progress(ProgressBar::hidden());
        }
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        let style = ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})").unwrap_or_else(|_| ProgressStyle::default_bar());
        bar.set_style(style.progress_chars("=> "));
        bar.set_prefix(what.to_string());
        Progress(bar)
    }

    /// A spinner for work of unknown length (hidden unless [`Ui::progress`]).
    pub fn spinner(&self, what: &str) -> Progress {
        if !self.progress {
            return Progress(ProgressBar::hidden());
        }
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
        bar.set_style(ProgressStyle::with_template("{spinner} {prefix} {msg} ({elapsed})").unwrap_or_else(|_| ProgressStyle::default_spinner()));
        bar.set_prefix(what.to_string());
        bar.enable_steady_tick(std::time::Duration::from_millis(200));
        Progress(bar)
    }

    /// A warning on stderr: a result that is not all that was asked for.
    pub fn warn(&self, message: &str) {
        eprintln!("warning: {message}");
    }
}

/// A progress bar; cleared from the terminal when dropped.
pub struct Progress(ProgressBar);

impl Progress {
    pub fn set(&self, position: u64, message: impl Into<String>) {
        self.0.set_position(position);
        self.0.set_message(message.into());
    }

    pub fn message(&self, message: impl Into<String>) {
        self.0.set_message(message.into());
    }

    /// Lets `run` print to stderr without the bar drawing over its lines.
    pub fn suspend<R>(&self, run: impl FnOnce() -> R) -> R {
        self.0.suspend(run)
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}
