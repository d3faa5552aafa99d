//! `force.threshold`: posts an event each time the force rises above a threshold.

use crate::signal::{Signal, SignalSpec};
use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, EventKind, Factory, KeyId, Literal, Monitor, MonitorContext,
    NodeError, NodeKind, NodeSpec, Observation, ParamSpec, ParamType, Value, ValueType,
};

/// The spec.
pub fn spec() -> NodeSpec {
    let mut params = SignalSpec::params();
    params.extend([
        ParamSpec::required(
            "above",
            ParamType::Number {
                min: Some(0.0),
                max: None,
            },
            "Threshold on the force change (N).",
        ),
        ParamSpec::required(
            "event",
            ParamType::Event,
            "Event posted at each rising crossing.",
        ),
        ParamSpec::optional(
            "rearm",
            ParamType::range(0.0, 1.0),
            Literal::Number(0.5),
            "Fraction of the threshold the force must fall below before the next crossing counts.",
        ),
        ParamSpec::omittable(
            "key",
            ParamType::Key,
            "Blackboard number where the force change is published (N).",
        ),
    ]);
    NodeSpec {
        name: "force.threshold".into(),
        kind: NodeKind::Monitor,
        summary: "Post an event when one arm's force (an axis or its magnitude, relative to the start) rises above a threshold.".into(),
        params,
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Params {
    arm: String,
    axis: String,
    sign: String,
    baseline: f64,
    above: f64,
    event: String,
    rearm: f64,
    #[serde(default)]
    key: Option<String>,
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

fn build(config: &str, ctx: &mut BuildContext<'_>) -> Result<Box<dyn Monitor>, BuildError> {
    let p: Params = ron::from_str(config)
        .map_err(|e| BuildError::new(format!("force.threshold parameters: {e}")))?;
    let signal = SignalSpec::from_params(&p.arm, &p.axis, &p.sign, p.baseline, ctx)?;
    if !(p.above.is_finite() && p.above > 0.0) {
        return Err(BuildError::param(
            "above",
            "`above` must be a positive number of newtons",
        ));
    }
    let key = match &p.key {
        Some(k) => Some(
            ctx.blackboard
                .declare(k, ValueType::Number)
                .map_err(|e| BuildError::param("key", e.to_string()))?,
        ),
        None => None,
    };
    let event = ctx.blackboard.event_kind(&p.event);
    Ok(Box::new(Threshold::new(
        signal, p.above, p.rearm, event, key,
    )))
}

/// The factory.
pub fn factory() -> (NodeSpec, Factory) {
    (spec(), Factory::Monitor(Box::new(build)))
}
