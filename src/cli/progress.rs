//! Progress on stderr once a run has taken more than a second of wall time: a bar on a
//! terminal; where stderr is a file or a pipe (CI, Slurm, `2> log`), a plain line every 10 %
//! or every 30 s, whichever comes first, with the time left estimated.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Progress through a run's simulated time.
pub struct Progress {
    started: Instant,
    duration: f64,
    bar: Option<ProgressBar>,
    enabled: bool,
    waited: bool,
    /// Plain lines instead of a bar (stderr is not a terminal).
    plain: bool,
    /// The last plain line: its tenth of the run and when it was written.
    last_line: (u64, Instant),
    last_permille: u64,
    calls: u64,
    /// A plain line was written (the end then gets one too).
    wrote: bool,
    what: &'static str,
}

/// Wall seconds between two plain lines at most.
const LINE_EVERY: Duration = Duration::from_secs(30);

impl Progress {
    /// For a run of `duration` simulated seconds; nothing is shown unless `enabled`.
    pub fn new(duration: f64, enabled: bool) -> Self {
        Self::named("run", duration, enabled)
    }

    /// The same, its plain lines starting with `what` ("run", "render").
    pub fn named(what: &'static str, duration: f64, enabled: bool) -> Self {
        let now = Instant::now();
        Self {
            started: now,
            duration,
            bar: None,
            enabled,
            waited: false,
            plain: !std::io::stderr().is_terminal(),
            last_line: (0, now),
            last_permille: 0,
            calls: 0,
            wrote: false,
            what,
        }
    }

    /// The run reached simulated time `t`.
    pub fn update(&mut self, t: f64) {
        if !self.enabled {
            return;
        }
        let frac = (t / self.duration).clamp(0.0, 1.0);
        if self.plain {
            // Called every step: the clock is read when the permille moves, or every 4096th call
            // (a run slower than 0.1 % in 30 s still says so).
            let permille = (frac * 1000.0) as u64;
            self.calls = self.calls.wrapping_add(1);
            if permille == self.last_permille && !self.calls.is_multiple_of(4096) {
                return;
            }
            self.last_permille = permille;
            let (tenth, now) = (permille / 100, Instant::now());
            let due = tenth > self.last_line.0 || now.duration_since(self.last_line.1) >= LINE_EVERY;
            // Nothing for a run done within a second.
            if due && now.duration_since(self.started) >= Duration::from_secs(1) {
                self.last_line = (tenth, now);
                self.wrote = true;
                self.line(t, frac, now);
            }
            return;
        }
        // Only the first second reads the clock, and the bar is redrawn only when its permille
        // changes.
        if self.bar.is_none() && !self.waited && self.started.elapsed() > Duration::from_secs(1) {
            self.waited = true;
            let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr());
            if let Ok(style) =
                ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {msg} (~{eta} left)")
            {
                bar.set_style(style);
            }
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            let pos = (frac * 1000.0) as u64;
            if pos != bar.position() {
                bar.set_position(pos);
                bar.set_message(format!("t = {t:.2} / {:.0} s", self.duration));
            }
        }
    }

    /// One plain progress line: simulated time, share, wall time and the time left.
    fn line(&self, t: f64, frac: f64, now: Instant) {
        let wall = now.duration_since(self.started).as_secs_f64();
        let left = if frac > 0.0 { wall * (1.0 - frac) / frac } else { f64::NAN };
        let left = if left.is_finite() { format!("~{} left", clock(left)) } else { "time left unknown".into() };
        let _ = writeln!(
            std::io::stderr(),
            "{}: t = {t:.1} / {:.1} s simulated ({:.0} %), {} elapsed, {left}",
            self.what,
            self.duration,
            100.0 * frac,
            clock(wall)
        );
    }

    /// Clears the bar; after plain lines, one last line for where it ended.
    pub fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
        if self.plain && self.wrote {
            self.wrote = false;
            let wall = clock(self.started.elapsed().as_secs_f64());
            let _ = writeln!(std::io::stderr(), "{}: ended after {wall} of wall time", self.what);
        }
    }
}

/// `s` seconds as `1h02m03s`, `2m03s` or `3s`.
fn clock(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match (s / 3600, s / 60 % 60, s % 60) {
        (0, 0, s) => format!("{s}s"),
        (0, m, s) => format!("{m}m{s:02}s"),
        (h, m, s) => format!("{h}h{m:02}m{s:02}s"),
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

#[cfg(test)]
mod tests {
    #[test]
    fn wall_times_read_as_a_clock() {
        assert_eq!(super::clock(3.4), "3s");
        assert_eq!(super::clock(123.0), "2m03s");
        assert_eq!(super::clock(3723.0), "1h02m03s");
    }
}
