//! Force monitors: per-axis wrench thresholds and the force-gradient contact detector, as the package
//! `sous.force`.
//!
//! Both watch one arm's wrench estimate (the robot's, at its own rate, about 100 Hz) and reduce it to
//! one signal: a world axis (`x`, `y`, `z`) or the force's magnitude (`norm`), taken relative to a
//! baseline averaged over the first `baseline` seconds of the run, while the arms are held still, so
//! the estimate's bias cancels. With `sign: "positive"` or `"negative"` only a push in that direction
//! counts (a knife coming down onto something feels a positive z force); `"any"` takes the size.
//!
//! * `force.threshold` posts its event each time the signal rises above `above`; it re-arms when the
//!   signal falls back below `rearm` times the threshold. This is the paper's directional force
//!   threshold for localising the board and the food.
//! * `force.gradient` fits a line to the signal over the last `window` seconds and posts its event when
//!   the slope rises above `slope` (N/s) with the signal itself above `min_force`: a stiff contact
//!   (the knife striking the board) makes the force climb much faster than cutting does. It is the
//!   force-gradient detector the paper uses next to changepoint detection to segment contact events.
//!
//! Either can also publish its signal as a blackboard number (`key`). Events land on the blackboard's
//! event log, where `Condition("event", (is: …))` finds them; the learned monitors post the same event
//! names, so a tree does not change when they replace these.

pub mod gradient;
mod signal;
pub mod threshold;

pub use signal::{Signal, SignalSpec};
use sous_api::{Package, RegisterError, Registrar};

/// The package id trees name in `requires`.
pub const PACKAGE_ID: &str = "sous.force";

/// The `sous.force` package: registers `force.threshold` and `force.gradient`.
#[derive(Debug, Clone, Copy, Default)]
pub struct ForcePackage;

impl Package for ForcePackage {
    fn id(&self) -> &str {
        PACKAGE_ID
    }

    fn version(&self) -> &str {
        env!("CARGO_PKG_VERSION")
    }

    fn register(&self, r: &mut dyn Registrar) -> Result<(), RegisterError> {
        r.monitor(threshold::NAME, threshold::SUMMARY, threshold::build)?;
        r.monitor(gradient::NAME, gradient::SUMMARY, gradient::build)
    }
}
