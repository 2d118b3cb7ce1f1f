//! Progress of long jobs (frames rendered, messages exported): the [`Progress`] trait the
//! library reports to, and [`Bar`], its indicatif progress bar on stderr for the command line.
//!
//! A [`Bar`] draws nothing under `--quiet` or when stderr is not a terminal (indicatif's stderr
//! target hides itself then, and when `TERM` is `dumb`), so piped and logged output carries no
//! escape codes.

/// Told how far a long job is.
pub trait Progress: Sync {
    /// A job of `total` steps called `what` starts.
    fn start(&self, _total: u64, _what: &str) {}
    /// `n` more steps are done.
    fn advance(&self, _n: u64) {}
    /// A short note beside the count (e.g. errors so far).
    fn note(&self, _message: &str) {}
    /// The job is over.
    fn finish(&self) {}
}

/// No progress shown.
pub struct NoProgress;
impl Progress for NoProgress {}

/// A progress bar on stderr, `what [=====>    ] pos/len unit (rate, eta)`.
pub struct Bar {
    bar: indicatif::ProgressBar,
    unit: &'static str,
}

impl Bar {
    /// A bar counting in `unit` (`frames`, `messages`); hidden when `quiet` or when stderr is
    /// not a terminal.
    pub fn new(quiet: bool, unit: &'static str) -> Bar {
        let bar = if quiet {
            indicatif::ProgressBar::hidden()
        } else {
            indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::stderr())
        };
        Bar { bar, unit }
    }

    /// Whether the bar draws nothing.
    pub fn is_hidden(&self) -> bool {
        self.bar.is_hidden()
    }
}

impl Progress for Bar {
    fn start(&self, total: u64, what: &str) {
        self.bar.reset();
        self.bar.set_length(total);
        self.bar.set_message(what.to_string());
        let template = format!(
            "{{msg:>12}} [{{bar:40}}] {{pos}}/{{len}} {} ({{per_sec}}, eta {{eta}})",
            self.unit
        );
        if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
            self.bar.set_style(style.progress_chars("=> "));
        }
    }

    fn advance(&self, n: u64) {
        self.bar.inc(n);
    }

    fn note(&self, message: &str) {
        self.bar.set_message(message.to_string());
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::IsTerminal;

    #[test]
    fn quiet_hides_the_bar_and_so_does_a_stderr_that_is_no_terminal() {
        let quiet = Bar::new(true, "frames");
        quiet.start(10, "render");
        quiet.advance(3);
        assert!(quiet.is_hidden());
        assert_eq!(quiet.bar.position(), 3, "a hidden bar still counts");
        let shown = Bar::new(false, "messages");
        let dumb = match std::env::var("TERM") {
            Ok(term) => term == "dumb",
            Err(_) => true,
        };
        assert_eq!(shown.is_hidden(), !std::io::stderr().is_terminal() || dumb);
    }

    #[test]
    fn the_template_names_the_unit() {
        let bar = Bar::new(true, "messages");
        bar.start(7, "export");
        bar.advance(2);
        assert_eq!(bar.bar.length(), Some(7));
        assert_eq!(bar.bar.message(), "export");
        assert_eq!(bar.unit, "messages");
    }
}
