//! The progress bar of a measurement of `hart::measure` (its `Progress`): the steps done, and
//! the name of the one running.

use indicatif::{ProgressBar, ProgressStyle};

pub struct Bar {
    bar: ProgressBar,
    /// A step has started: the next one finishes it.
    started: bool,
}

impl Bar {
    pub fn new() -> Bar {
        let bar = ProgressBar::new(0);
        bar.set_style(ProgressStyle::with_template("{bar:30} {pos}/{len} {msg} [{elapsed} < {eta}]").unwrap());
        Bar { bar, started: false }
    }
}

impl hart::measure::Progress for Bar {
    fn begin(&mut self, steps: u64) {
        self.bar.set_length(steps);
    }

    fn step(&mut self, what: &str) {
        if std::mem::replace(&mut self.started, true) {
            self.bar.inc(1);
        }
        self.bar.set_message(what.to_string());
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}
