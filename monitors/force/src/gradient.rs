//! `force.gradient`: posts an event when the force climbs faster than a slope.

use crate::signal::{Signal, SignalSpec};
use serde::Deserialize;
use sous_api::{
    BuildContext, BuildError, EventKind, KeyId, Monitor, MonitorContext, NodeError, Observation,
    Value, ValueType,
};
use sous_derive::NodeParams;

/// The registered name.
pub const NAME: &str = "force.gradient";
/// The one-line summary.
pub const SUMMARY: &str = "Post an event when one arm's force (an axis or its magnitude) climbs faster than a slope over a short window.";

/// The parameters of `force.gradient`.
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
    /// Threshold on the force's rate of change (N/s).
    #[param(min = 0.0, example = 100.0)]
    pub slope: f64,
    /// Event posted when the slope rises above the threshold.
    #[param(event, example = "hit_board")]
    pub event: String,
    /// Length of the window the slope is fitted over (s).
    #[param(default = 0.03, min = 0.002, max = 1.0)]
    pub window: f64,
    /// The force change itself must also be above this (N), so noise on a quiet signal never
    /// counts.
    #[param(default = 0.0, min = 0.0)]
    pub min_force: f64,
    /// Quiet time after an event (s) before the next can be posted.
    #[param(default = 0.2, min = 0.0)]
    pub holdoff: f64,
    /// Blackboard number where the fitted slope is published (N/s).
    #[param(key)]
    #[serde(default)]
    pub key: Option<String>,
}

/// A fixed ring of (t, value) samples: allocated once, when the monitor is built.
#[derive(Debug, Clone)]
struct Ring {
    t: Vec<f64>,
    v: Vec<f64>,
    head: usize,
    len: usize,
}

impl Ring {
    fn new(capacity: usize) -> Self {
        Ring {
            t: vec![0.0; capacity],
            v: vec![0.0; capacity],
            head: 0,
            len: 0,
        }
    }

    fn push(&mut self, t: f64, v: f64) {
        let cap = self.t.len();
        self.t[self.head] = t;
        self.v[self.head] = v;
        self.head = (self.head + 1) % cap;
        self.len = (self.len + 1).min(cap);
    }

    /// Least-squares slope of the samples no older than `window` before the newest, if there are two.
    fn slope(&self, window: f64) -> Option<f64> {
        let cap = self.t.len();
        let newest = self.t[(self.head + cap - 1) % cap];
        let (mut n, mut st, mut sv, mut stt, mut stv) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for k in 0..self.len {
            let i = (self.head + cap - 1 - k) % cap;
            let dt = self.t[i] - newest;
            if dt < -window - 1e-9 {
                break;
            }
            n += 1.0;
            st += dt;
            sv += self.v[i];
            stt += dt * dt;
            stv += dt * self.v[i];
        }
        let den = n * stt - st * st;
        (n >= 2.0 && den > 1e-15).then(|| (n * stv - st * sv) / den)
    }
}

/// The monitor.
#[derive(Debug)]
pub struct Gradient {
    signal: Signal,
    slope: f64,
    window: f64,
    min_force: f64,
    holdoff: f64,
    event: EventKind,
    key: Option<KeyId>,
    ring: Ring,
    last_event: f64,
    pending_event: Option<f64>,
    latest_slope: Option<f64>,
}

impl Gradient {
    /// A gradient monitor on `signal`; `rate` is the wrench rate (Hz), which sizes the window's buffer.
    #[allow(
        clippy::too_many_arguments,
        reason = "one value per parameter of the node"
    )]
    pub fn new(
        signal: SignalSpec,
        slope: f64,
        window: f64,
        min_force: f64,
        holdoff: f64,
        event: EventKind,
        key: Option<KeyId>,
        rate: f64,
    ) -> Self {
        let capacity = ((window * rate.max(1.0)).ceil() as usize + 2).clamp(4, 4096);
        Gradient {
            signal: Signal::new(signal),
            slope,
            window,
            min_force,
            holdoff,
            event,
            key,
            ring: Ring::new(capacity),
            last_event: f64::NEG_INFINITY,
            pending_event: None,
            latest_slope: None,
        }
    }
}

impl Monitor for Gradient {
    fn period(&self) -> f64 {
        0.001
    }

    fn observe(&mut self, obs: &Observation) -> Result<(), NodeError> {
        let Some((t, v)) = self.signal.sample(obs) else {
            return Ok(());
        };
        self.ring.push(t, v);
        let Some(s) = self.ring.slope(self.window) else {
            return Ok(());
        };
        self.latest_slope = Some(s);
        if s > self.slope && v > self.min_force && t - self.last_event >= self.holdoff {
            self.last_event = t;
            self.pending_event = Some(t);
        }
        Ok(())
    }

    fn update(&mut self, ctx: &mut MonitorContext<'_>) -> Result<(), NodeError> {
        if let Some(t) = self.pending_event.take() {
            ctx.blackboard.post_event(self.event, t, ctx.source);
        }
        if let (Some(key), Some(s)) = (self.key, self.latest_slope.take()) {
            ctx.blackboard
                .set(key, Value::Number(s))
                .map_err(|e| NodeError::new(e.to_string()))?;
        }
        Ok(())
    }
}

/// Builds the monitor from its parameters.
pub fn build(p: Params, ctx: &mut BuildContext<'_>) -> Result<Gradient, BuildError> {
    let signal = SignalSpec::from_params(&p.arm, &p.axis, &p.sign, p.baseline, ctx)?;
    for (name, v) in [
        ("slope", p.slope),
        ("window", p.window),
        ("min_force", p.min_force),
        ("holdoff", p.holdoff),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(BuildError::param(
                name,
                format!("`{name}` must be a finite number ≥ 0"),
            ));
        }
    }
    if p.window <= 0.0 {
        return Err(BuildError::param("window", "`window` must be positive"));
    }
    let key = match &p.key {
        Some(k) => Some(ctx.writes("key", k, ValueType::Number)?),
        None => None,
    };
    let event = ctx.event(&p.event);
    let rate = ctx.backend().wrench_rate;
    Ok(Gradient::new(
        signal,
        p.slope,
        p.window,
        p.min_force,
        p.holdoff,
        event,
        key,
        rate,
    ))
}
