//! Progress bars (indicatif) for the libraries' progress reports ([`pcdp_run::Progress`]).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use pcdp_run::{Progress, ProgressSink};

/// An indicatif bar as a [`ProgressSink`]: `begin` sets its length.
struct Bar(ProgressBar);

impl ProgressSink for Bar {
    fn begin(&self, total: u64) {
        self.0.set_length(total);
    }

    fn advance(&self, n: u64) {
        self.0.inc(n);
    }

    fn end(&self) {
        self.0.finish_and_clear();
    }
}

/// The bar of `pcdp demos` on standard error: episodes written, rate and ETA.
pub fn demos_bar() -> Progress {
    let b = ProgressBar::new(0);
    b.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:32}] {pos}/{len} episodes  {rate}  ETA {eta}",
        )
        .expect("valid template")
        .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = write!(w, "{:.1} episodes/s", s.per_sec());
        })
        .progress_chars("=> "),
    );
    Progress::to(Bar(b))
}

/// The bar of `pcdp eval` on standard error: episodes finished and ETA.
pub fn eval_bar() -> Progress {
    let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template(
        "{elapsed_precise} [{wide_bar}] {pos}/{len} episodes, ETA {eta_precise}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    Progress::to(Bar(bar))
}
