//! A progress bar on stderr once a run has taken more than a second of wall time.

use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Progress through a run's simulated time.
pub struct Progress {
    started: Instant,
    duration: f64,
    bar: Option<ProgressBar>,
    enabled: bool,
    waited: bool,
}

impl Progress {
    /// For a run of `duration` simulated seconds; nothing is shown unless `enabled`.
    pub fn new(duration: f64, enabled: bool) -> Self {
        Self { started: Instant::now(), duration, bar: None, enabled, waited: false }
    }

    /// The run reached simulated time `t`.
    pub fn update(&mut self, t: f64) {
        if !self.enabled {
            return;
        }
        // Called every step: only the first second reads the clock, and the bar is redrawn only
        // when its permille changes.
        if self.bar.is_none() && !self.waited && self.started.elapsed() > Duration::from_secs(1) {
            self.waited = true;
            let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr());
            if let Ok(style) = ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {msg}") {
                bar.set_style(style);
            }
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            let pos = (t / self.duration * 1000.0).clamp(0.0, 1000.0) as u64;
            if pos != bar.position() {
                bar.set_position(pos);
                bar.set_message(format!("t = {t:.2} / {:.0} s", self.duration));
            }
        }
    }

    /// Clears the bar.
    pub fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

/// A bar over a count of runs (a sweep), hidden when `quiet`.
pub fn runs_bar(n: usize, quiet: bool) -> ProgressBar {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} runs  {elapsed} elapsed, ~{eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}
