//! `force.threshold`: posts an event each time the force rises above a threshold.

use crate::signal::{Signal, SignalSpec};
use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, EventKind, KeyId, Monitor, MonitorContext, NodeError, Observation,
    Value, ValueType,
};
use sous_derive::NodeParams;

/// The registered name.
pub const NAME: &str = "force.threshold";
/// The one-line summary.
pub const SUMMARY: &str = "Post an event when one arm's force (an axis or its magnitude, relative to the start) rises above a threshold.";

/// The parameters of `force.threshold`.
#[derive(Debug, Deserialize, NodeParams)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// The arm whose wrench is watched.
    #[param(arm, default = "knife")]
    pub arm: String,
    /// World axis of the force, or `norm` for its magnitude.
    #[param(choice("x", "y", "z", "norm"), default = "z")]
    pub axis: String,
    /// Which push counts: its size (`any`), or only towards +axis or −axis.
    #[param(choice("any", "positive", "negative"), default = "any")]
    pub sign: String,
    /// Seconds at the start of the run over which the force is averaged as the zero (s).
    #[param(default = 0.05, min = 0.0, max = 10.0)]
    pub baseline: f64,
    /// Threshold on the force change (N).
    #[param(min = 0.0, example = 5.0)]
    pub above: f64,
    /// Event posted at each rising crossing.
    #[param(event, example = "contact_z")]
    pub event: String,
    /// Fraction of the threshold the force must fall below before the next crossing counts.
    #[param(default = 0.5, min = 0.0, max = 1.0)]
    pub rearm: f64,
    /// Blackboard number where the force change is published (N).
    #[param(key)]
    #[serde(default)]
    pub key: Option<String>,
}

/// The monitor.
#[derive(Debug)]
pub struct Threshold {
    signal: Signal,
    above: f64,
    rearm: f64,
    event: EventKind,
    key: Option<KeyId>,
    armed: bool,
    pending: Option<(f64, f64)>,
    crossed_at: Option<f64>,
}

impl Threshold {
    /// A threshold monitor on `signal` posting `event` above `above` N.
    pub fn new(
        signal: SignalSpec,
        above: f64,
        rearm: f64,
        event: EventKind,
        key: Option<KeyId>,
    ) -> Self {
        Threshold {
            signal: Signal::new(signal),
            above,
            rearm,
            event,
            key,
            armed: true,
            pending: None,
            crossed_at: None,
        }
    }
}

impl Monitor for Threshold {
    fn period(&self) -> f64 {
        // Every cycle: the check is a comparison, and a crossing is posted in the cycle its sample arrives.
        0.001
    }

    fn observe(&mut self, obs: &Observation) -> Result<(), NodeError> {
        if let Some((t, v)) = self.signal.sample(obs) {
            self.pending = Some((t, v));
            if self.armed && v > self.above {
                self.armed = false;
                self.crossed_at = Some(t);
            } else if !self.armed && v < self.rearm * self.above {
                self.armed = true;
            }
        }
        Ok(())
    }

    fn update(&mut self, ctx: &mut MonitorContext<'_>) -> Result<(), NodeError> {
        if let Some(t) = self.crossed_at.take() {
            ctx.blackboard.post_event(self.event, t, ctx.source);
        }
        if let (Some(key), Some((_, v))) = (self.key, self.pending.take()) {
            ctx.blackboard
                .set(key, Value::Number(v))
                .map_err(|e| NodeError::new(e.to_string()))?;
        }
        Ok(())
    }
}

/// Builds the monitor from its parameters.
pub fn build(p: Params, ctx: &mut BuildContext<'_>) -> Result<Threshold, BuildError> {
    let signal = SignalSpec::from_params(&p.arm, &p.axis, &p.sign, p.baseline, ctx)?;
    if !(p.above.is_finite() && p.above > 0.0) {
        return Err(BuildError::param(
            "above",
            "`above` must be a positive number of newtons",
        ));
    }
    let key = match &p.key {
        Some(k) => Some(ctx.writes("key", k, ValueType::Number)?),
        None => None,
    };
    let event = ctx.event(&p.event);
    Ok(Threshold::new(signal, p.above, p.rearm, event, key))
}
