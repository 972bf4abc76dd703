//! Progress bars on stderr (indicatif) and a line per finished step, both
//! only when stderr is a terminal (so a failing run prints one error line).

use crate::analysis::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

/// Bars for the analysis steps, one line per finished step.
pub struct Bars {
    bar: Option<ProgressBar>,
    step: String,
    started: Instant,
}

impl Default for Bars {
    fn default() -> Self {
        Bars {
            bar: None,
            step: String::new(),
            started: Instant::now(),
        }
    }
}

/// A bar (or spinner when `len` is unknown) drawing on stderr.
pub fn bar(step: &str, len: Option<u64>) -> ProgressBar {
    let b = match len {
        Some(n) => ProgressBar::with_draw_target(Some(n), ProgressDrawTarget::stderr()),
        None => ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr()),
    };
    let style = if len.is_some() {
        ProgressStyle::with_template("{msg:>38} [{bar:30}] {pos}/{len} {elapsed}")
            .map(|s| s.progress_chars("=> "))
    } else {
        ProgressStyle::with_template("{msg:>38} {spinner} {pos} {elapsed}")
    };
    if let Ok(s) = style {
        b.set_style(s);
    }
    b.set_message(step.to_string());
    b
}

impl Progress for Bars {
    fn start(&mut self, step: &str, len: Option<u64>) {
        self.bar = Some(bar(step, len));
        self.step = step.to_string();
        self.started = Instant::now();
    }
    fn advance(&mut self, n: u64) {
        if let Some(b) = &self.bar {
            b.inc(n);
        }
    }
    fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
        if std::io::stderr().is_terminal() {
            eprintln!(
                "  {:<38} {:>7.2} s",
                self.step,
                self.started.elapsed().as_secs_f64()
            );
        }
    }
}
