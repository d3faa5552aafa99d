//! Changepoints from the run-length posterior: where the MAP run length drops.

use crate::{Bocpd, Error};

/// When a drop of the MAP run length counts as a changepoint.
///
/// The defaults report every drop, as the golden reference does
/// (`ref_detected_changepoints_(MAP drop)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChangepointOptions {
    /// The MAP run length must fall by at least this many samples (≥ 1). For a while after a change
    /// the MAP hesitates between neighbouring start samples and steps back by one or two now and
    /// then; a real change sends it from the old run's length back to near zero. A few tens of
    /// samples (below the shortest segment of interest) keeps only the latter.
    pub min_drop: usize,
    /// The posterior probability that the previous MAP run has ended must be at least this
    /// (0..=1); see [`Changepoint::probability`].
    pub min_probability: f64,
}

impl Default for ChangepointOptions {
    fn default() -> Self {
        ChangepointOptions {
            min_drop: 1,
            min_probability: 0.0,
        }
    }
}

impl ChangepointOptions {
    /// Checks `min_drop ≥ 1` and `min_probability ∈ [0, 1]`.
    pub fn validate(&self) -> Result<(), Error> {
        if self.min_drop == 0 {
            return Err(Error::InvalidOption {
                name: "min_drop",
                value: 0.0,
                requirement: "it must be at least 1",
            });
        }
        if !(0.0..=1.0).contains(&self.min_probability) {
            return Err(Error::InvalidOption {
                name: "min_probability",
                value: self.min_probability,
                requirement: "it must lie in [0, 1]",
            });
        }
        Ok(())
    }
}

/// One detected changepoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Changepoint {
    /// The column at which the MAP run length dropped: after x₁..x_t, 1-based as in the reference.
    pub t: usize,
    /// 0-based index of the first observation of the new segment, `t − run_length`: the sample to
    /// put a label boundary on.
    pub start: usize,
    /// The MAP run length at `t`.
    pub run_length: usize,
    /// The MAP run length at `t − 1`.
    pub previous_run_length: usize,
    /// P(r_t ≤ previous_run_length | x₁..x_t): the posterior mass of every run that began after
    /// the previous MAP run did, i.e. the probability that that run has ended (with a window, and
    /// the previous run its folded "n or more", P(r_t < n)). P(r_t = 0) would not do: with a
    /// constant hazard it is H on every step.
    pub probability: f64,
}

/// An online changepoint detector: a [`Bocpd`] whose MAP run length is compared with the previous
/// step's after every observation.
#[derive(Debug, Clone)]
pub struct Detector {
    bocpd: Bocpd,
    options: ChangepointOptions,
}

impl Detector {
    /// A detector that continues from `bocpd`'s current state.
    pub fn new(bocpd: Bocpd, options: ChangepointOptions) -> Result<Self, Error> {
        options.validate()?;
        Ok(Detector { bocpd, options })
    }

    /// Applies one observation; `Some` when it makes a changepoint.
    pub fn push(&mut self, x: f64) -> Result<Option<Changepoint>, Error> {
        step(&mut self.bocpd, &self.options, x)
    }

    /// The underlying model.
    pub fn bocpd(&self) -> &Bocpd {
        &self.bocpd
    }

    /// Back to the prior.
    pub fn reset(&mut self) {
        self.bocpd.reset();
    }

    /// The model, for reuse.
    pub fn into_inner(self) -> Bocpd {
        self.bocpd
    }
}

/// Runs `signal` through `bocpd` (from its current state; [`Bocpd::reset`] first for a fresh
/// stream) and returns every changepoint that passes `options`.
///
/// `t` and `start` count from the model's first observation since its last reset, so for a fresh
/// model `start` indexes `signal`. On an error the model holds the samples before the bad one.
pub fn changepoints(
    bocpd: &mut Bocpd,
    signal: &[f64],
    options: &ChangepointOptions,
) -> Result<Vec<Changepoint>, Error> {
    options.validate()?;
    let mut found = Vec::new();
    for &x in signal {
        if let Some(cp) = step(bocpd, options, x)? {
            found.push(cp);
        }
    }
    Ok(found)
}

/// One observation: update, then compare the MAP run length with the one before.
fn step(
    bocpd: &mut Bocpd,
    options: &ChangepointOptions,
    x: f64,
) -> Result<Option<Changepoint>, Error> {
    let previous = bocpd.map_run_length();
    bocpd.update(x)?;
    let current = bocpd.map_run_length();
    if current >= previous || previous - current < options.min_drop {
        return Ok(None);
    }
    // The old run's continuation sits at previous + 1, or, when the old run was a window's folded
    // "n or more" run, in that same slot: sum the run lengths below it.
    let continuation = if bocpd.max_run_length() == Some(previous) {
        previous
    } else {
        previous + 1
    };
    let posterior = bocpd.posterior();
    let probability: f64 = posterior[..continuation.min(posterior.len())].iter().sum();
    if probability < options.min_probability {
        return Ok(None);
    }
    let t = bocpd.observations();
    Ok(Some(Changepoint {
        t,
        start: t - current,
        run_length: current,
        previous_run_length: previous,
        probability,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ConstantHazard, NormalGamma};

    fn model() -> Bocpd {
        let prior = NormalGamma {
            mu0: 0.0,
            kappa0: 1.0,
            alpha0: 1.0,
            beta0: 1.0,
        };
        Bocpd::new(prior, ConstantHazard { lambda: 100.0 }).unwrap()
    }

    /// A deterministic signal: a 0 → 5 mean step at sample 60, small alternating wiggle.
    fn step_signal() -> Vec<f64> {
        (0..120)
            .map(|i| {
                let wiggle = 0.2 * ((i * 7 % 11) as f64 / 11.0 - 0.5);
                if i < 60 { wiggle } else { 5.0 + wiggle }
            })
            .collect()
    }

    #[test]
    fn a_mean_step_gives_one_changepoint_at_its_first_sample() {
        let mut b = model();
        let cps = changepoints(&mut b, &step_signal(), &ChangepointOptions::default()).unwrap();
        assert_eq!(cps.len(), 1, "{cps:?}");
        assert_eq!(cps[0].start, 60);
        assert_eq!(cps[0].t, 60 + cps[0].run_length);
        assert!(cps[0].probability > 0.99, "{cps:?}");
        assert_eq!(b.observations(), 120);
    }

    #[test]
    fn min_probability_and_min_drop_filter() {
        let strict = ChangepointOptions {
            min_drop: 1,
            min_probability: 1.0,
        };
        let mut b = model();
        let cps = changepoints(&mut b, &step_signal(), &strict).unwrap();
        assert!(cps.is_empty() || cps[0].probability >= 1.0);
        let big_drop = ChangepointOptions {
            min_drop: 100,
            min_probability: 0.0,
        };
        b.reset();
        assert!(
            changepoints(&mut b, &step_signal(), &big_drop)
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn invalid_options_are_rejected() {
        for (options, name) in [
            (
                ChangepointOptions {
                    min_drop: 0,
                    min_probability: 0.0,
                },
                "min_drop",
            ),
            (
                ChangepointOptions {
                    min_drop: 1,
                    min_probability: f64::NAN,
                },
                "min_probability",
            ),
            (
                ChangepointOptions {
                    min_drop: 1,
                    min_probability: 1.5,
                },
                "min_probability",
            ),
        ] {
            let err = Detector::new(model(), options).unwrap_err();
            assert!(
                matches!(err, Error::InvalidOption { name: n, .. } if n == name),
                "{err}"
            );
        }
    }

    #[test]
    fn an_error_midway_keeps_the_samples_before_it() {
        let mut b = model();
        let err = changepoints(
            &mut b,
            &[0.0, 1.0, f64::NAN, 2.0],
            &ChangepointOptions::default(),
        )
        .unwrap_err();
        assert!(matches!(err, Error::NonFiniteObservation { index: 2, .. }));
        assert_eq!(b.observations(), 2);
    }
}
