//! Progress of long work, on a terminal and in a log.
//!
//! On a terminal, an indicatif bar redrawn in place. When stderr is not a
//! terminal (nohup, Slurm, a pipe), a bar would print nothing until the
//! end, and carriage returns would litter the log; instead a plain line
//! goes to stderr at a steady interval: what is done out of what, the
//! rate, and the time left. The interval is 30 s, or
//! `WASHBOARD_PROGRESS_S` seconds when that is set (0 prints every
//! update).

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// The interval between plain progress lines when stderr is not a terminal.
const DEFAULT_LOG_INTERVAL_S: f64 = 30.0;

/// Whether stderr is a terminal (where a bar or a live line redraws).
pub fn stderr_is_terminal() -> bool {
    std::io::stderr().is_terminal()
}

/// The interval between plain progress lines.
pub fn log_interval() -> Duration {
    let s = std::env::var("WASHBOARD_PROGRESS_S")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s >= 0.0)
        .unwrap_or(DEFAULT_LOG_INTERVAL_S);
    Duration::from_secs_f64(s)
}

/// A progress report over `total` units of `unit` (passes, steps, figures).
pub struct Progress {
    bar: ProgressBar,
    log: Option<Mutex<LogLine>>,
}

struct LogLine {
    what: String,
    unit: String,
    /// Positions count `scale` per unit (a pass split in thousandths).
    scale: f64,
    total: u64,
    position: u64,
    message: String,
    started: Instant,
    start_position: u64,
    last_line: Option<Instant>,
    interval: Duration,
}

impl Progress {
    /// A bar on a terminal with the indicatif `template`; plain lines
    /// naming `what` otherwise; nothing at all when `quiet`.
    pub fn new(what: &str, unit: &str, total: u64, template: &str, quiet: bool) -> Progress {
        Self::scaled(what, unit, total, 1.0, template, quiet)
    }

    /// As [`Progress::new`], with `scale` positions per unit in the plain
    /// lines (a bar that moves in fractions of a pass).
    pub fn scaled(
        what: &str,
        unit: &str,
        total: u64,
        scale: f64,
        template: &str,
        quiet: bool,
    ) -> Progress {
        if quiet {
            return Progress {
                bar: ProgressBar::hidden(),
                log: None,
            };
        }
        if stderr_is_terminal() {
            let bar = ProgressBar::new(total).with_style(
                ProgressStyle::with_template(template)
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            return Progress { bar, log: None };
        }
        Progress {
            bar: ProgressBar::hidden(),
            log: Some(Mutex::new(LogLine {
                what: what.to_string(),
                unit: unit.to_string(),
                scale,
                total,
                position: 0,
                message: String::new(),
                started: Instant::now(),
                start_position: 0,
                last_line: None,
                interval: log_interval(),
            })),
        }
    }

    /// Sets where the work starts (a resumed run): the rate and the time
    /// left count from here.
    pub fn start_at(&self, position: u64) {
        self.bar.set_position(position);
        self.bar.reset_eta();
        if let Some(log) = &self.log
            && let Ok(mut l) = log.lock()
        {
            l.position = position;
            l.start_position = position;
            l.started = Instant::now();
        }
    }

    pub fn set_length(&self, total: u64) {
        self.bar.set_length(total);
        self.with_log(|l| l.total = total);
    }

    pub fn set_position(&self, position: u64) {
        self.bar.set_position(position);
        self.with_log(|l| l.position = position);
    }

    pub fn inc(&self, by: u64) {
        self.bar.inc(by);
        self.with_log(|l| l.position += by);
    }

    pub fn set_message(&self, message: String) {
        if let Some(log) = &self.log
            && let Ok(mut l) = log.lock()
        {
            l.message = message;
            l.maybe_print(false);
        } else {
            self.bar.set_message(message);
        }
    }

    /// Removes the bar; in a log, a last line with the final position.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
        if let Some(log) = &self.log
            && let Ok(mut l) = log.lock()
            && l.last_line.is_some()
        {
            l.maybe_print(true);
        }
    }

    fn with_log(&self, f: impl FnOnce(&mut LogLine)) {
        if let Some(log) = &self.log
            && let Ok(mut l) = log.lock()
        {
            f(&mut l);
            l.maybe_print(false);
        }
    }
}

impl LogLine {
    fn maybe_print(&mut self, force: bool) {
        let now = Instant::now();
        let due = match self.last_line {
            None => now.duration_since(self.started) >= self.interval,
            Some(t) => now.duration_since(t) >= self.interval,
        };
        if !(due || force) {
            return;
        }
        self.last_line = Some(now);
        eprintln!(
            "{}",
            self.line(now.duration_since(self.started).as_secs_f64())
        );
    }

    fn line(&self, elapsed_s: f64) -> String {
        let done = self.position as f64 / self.scale;
        let total = self.total as f64 / self.scale;
        let rate = (self.position.saturating_sub(self.start_position)) as f64
            / self.scale
            / elapsed_s.max(1e-9);
        let left = (total - done).max(0.0);
        let eta = if rate > 0.0 {
            format_duration(left / rate)
        } else {
            "unknown".to_string()
        };
        let pct = if total > 0.0 {
            100.0 * done / total
        } else {
            0.0
        };
        let count = if self.scale == 1.0 {
            format!("{done:.0}/{total:.0}")
        } else {
            format!("{done:.1}/{total:.0}")
        };
        let mut s = format!(
            "{}: {count} {} ({pct:.0} %), {} {}/s, ETA {eta}",
            self.what,
            self.unit,
            format_rate(rate),
            self.unit
        );
        if !self.message.is_empty() {
            s.push_str(" | ");
            s.push_str(&self.message);
        }
        s
    }
}

fn format_rate(rate: f64) -> String {
    if rate >= 100.0 {
        format!("{rate:.0}")
    } else if rate >= 1.0 {
        format!("{rate:.2}")
    } else {
        format!("{rate:.3}")
    }
}

/// `1h 02m`, `3m 07s`, `12s`.
pub fn format_duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match (s / 3600, (s % 3600) / 60, s % 60) {
        (0, 0, sec) => format!("{sec}s"),
        (0, m, sec) => format!("{m}m {sec:02}s"),
        (h, m, _) => format!("{h}h {m:02}m"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(position: u64, total: u64, scale: f64, elapsed_s: f64) -> String {
        LogLine {
            what: "run".into(),
            unit: "passes".into(),
            scale,
            total,
            position,
            message: "m".into(),
            started: Instant::now(),
            start_position: 0,
            last_line: None,
            interval: Duration::ZERO,
        }
        .line(elapsed_s)
    }

    #[test]
    fn the_plain_line_says_done_total_rate_and_time_left() {
        assert_eq!(
            line(10, 40, 1.0, 20.0),
            "run: 10/40 passes (25 %), 0.500 passes/s, ETA 1m 00s | m"
        );
        // Thousandths of a pass.
        assert_eq!(
            line(2500, 10_000, 1000.0, 5.0),
            "run: 2.5/10 passes (25 %), 0.500 passes/s, ETA 15s | m"
        );
        assert!(line(0, 10, 1.0, 3.0).contains("ETA unknown"));
    }

    #[test]
    fn durations_read_as_hours_minutes_seconds() {
        assert_eq!(format_duration(7.4), "7s");
        assert_eq!(format_duration(187.0), "3m 07s");
        assert_eq!(format_duration(3720.0), "1h 02m");
    }
}
