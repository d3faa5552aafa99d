//! The signal both monitors watch: one arm's force along an axis or in magnitude, relative to a
//! baseline averaged at the start of the run, sampled once per new wrench estimate.

use sous_api::{BuildContext, BuildError, Observation};

/// Which part of the force the signal is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// A world axis: 0, 1, 2 for x, y, z.
    Component(usize),
    /// The magnitude of the force change.
    Norm,
}

/// Which direction of push counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sign {
    /// Either: the size of the change.
    Any,
    /// Only a change towards +axis.
    Positive,
    /// Only a change towards −axis.
    Negative,
}

/// What the signal is, from the monitor's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalSpec {
    /// The arm's index.
    pub arm: usize,
    /// The axis.
    pub axis: Axis,
    /// The sign.
    pub sign: Sign,
    /// Seconds at the start of the run over which the baseline is averaged.
    pub baseline: f64,
}

impl SignalSpec {
    /// Reads the parameters every force monitor shares (`arm`, `axis`, `sign`, `baseline`: fields of
    /// each monitor's parameter struct), already validated against its schema.
    pub fn from_params(
        arm: &str,
        axis: &str,
        sign: &str,
        baseline: f64,
        ctx: &BuildContext<'_>,
    ) -> Result<Self, BuildError> {
        let arm = ctx.arm("arm", arm)?;
        let axis = match axis {
            "x" => Axis::Component(0),
            "y" => Axis::Component(1),
            "z" => Axis::Component(2),
            "norm" => Axis::Norm,
            other => {
                return Err(BuildError::param(
                    "axis",
                    format!("unknown axis `{other}`: x, y, z or norm"),
                ));
            }
        };
        let sign = match sign {
            "any" => Sign::Any,
            "positive" => Sign::Positive,
            "negative" => Sign::Negative,
            other => {
                return Err(BuildError::param(
                    "sign",
                    format!("unknown sign `{other}`: any, positive or negative"),
                ));
            }
        };
        if !(baseline.is_finite() && baseline >= 0.0) {
            return Err(BuildError::param(
                "baseline",
                "`baseline` must be a number of seconds ≥ 0",
            ));
        }
        Ok(SignalSpec {
            arm,
            axis,
            sign,
            baseline,
        })
    }
}

/// The signal's state: the baseline being averaged, and the latest wrench sample taken.
#[derive(Debug, Clone)]
pub struct Signal {
    spec: SignalSpec,
    t_first: Option<f64>,
    sum: [f64; 3],
    n: u32,
    zero: Option<[f64; 3]>,
    last_sample_t: f64,
}

impl Signal {
    /// A signal of `spec`.
    pub fn new(spec: SignalSpec) -> Self {
        Signal {
            spec,
            t_first: None,
            sum: [0.0; 3],
            n: 0,
            zero: None,
            last_sample_t: f64::NEG_INFINITY,
        }
    }

    /// Whether the baseline has been taken.
    pub fn ready(&self) -> bool {
        self.zero.is_some()
    }

    /// Takes the observation's wrench if it is a new sample: returns `(t, value)` once the baseline is
    /// known, `None` while it is being averaged or when the sample is not new.
    pub fn sample(&mut self, obs: &Observation) -> Option<(f64, f64)> {
        let arm = obs.arms.get(self.spec.arm)?;
        if arm.wrench_t <= self.last_sample_t || !arm.wrench.is_finite() {
            return None;
        }
        self.last_sample_t = arm.wrench_t;
        let f = [arm.wrench.force.x, arm.wrench.force.y, arm.wrench.force.z];
        let Some(zero) = self.zero else {
            let t0 = *self.t_first.get_or_insert(arm.wrench_t);
            if arm.wrench_t - t0 <= self.spec.baseline + 1e-9 {
                for (s, v) in self.sum.iter_mut().zip(f) {
                    *s += v;
                }
                self.n += 1;
                return None;
            }
            let n = f64::from(self.n.max(1));
            let zero = if self.n == 0 {
                f
            } else {
                self.sum.map(|s| s / n)
            };
            self.zero = Some(zero);
            return Some((arm.wrench_t, self.value(f, zero)));
        };
        Some((arm.wrench_t, self.value(f, zero)))
    }

    fn value(&self, f: [f64; 3], zero: [f64; 3]) -> f64 {
        let d = [f[0] - zero[0], f[1] - zero[1], f[2] - zero[2]];
        match self.spec.axis {
            Axis::Norm => (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(),
            Axis::Component(i) => {
                let v = d[i];
                match self.spec.sign {
                    Sign::Any => v.abs(),
                    Sign::Positive => v,
                    Sign::Negative => -v,
                }
            }
        }
    }
}
