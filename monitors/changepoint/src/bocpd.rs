//! Adams & MacKay's Algorithm 1 with a Normal-Gamma prior and a constant hazard.

use std::f64::consts::PI;

use crate::Error;
use crate::special::ln_gamma_half_ratio;

/// The Normal-Gamma prior over a segment's unknown mean μ and precision τ:
/// τ ~ Gamma(α0, rate β0), μ | τ ~ N(μ0, 1/(κ0 τ)).
///
/// Its predictive for the first sample of a segment is a Student-t with 2α0 degrees of freedom,
/// location μ0 and scale √(β0 (κ0 + 1) / (α0 κ0)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalGamma {
    /// Prior mean of a segment's mean (signal units).
    pub mu0: f64,
    /// Pseudo-observations behind μ0 (> 0): how strongly a new segment's mean is pulled to μ0.
    pub kappa0: f64,
    /// Shape of the precision's Gamma prior (> 0): half the pseudo-observations behind the variance.
    pub alpha0: f64,
    /// Rate of the precision's Gamma prior (> 0): β0/α0 is the prior guess of the variance.
    pub beta0: f64,
}

impl NormalGamma {
    /// Checks that every parameter is finite and κ0, α0, β0 are positive.
    pub fn validate(&self) -> Result<(), Error> {
        let invalid = |name, value, requirement| Error::InvalidPrior {
            name,
            value,
            requirement,
        };
        if !self.mu0.is_finite() {
            return Err(invalid("mu0", self.mu0, "it must be finite"));
        }
        for (name, value) in [
            ("kappa0", self.kappa0),
            ("alpha0", self.alpha0),
            ("beta0", self.beta0),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(invalid(name, value, "it must be finite and positive"));
            }
        }
        Ok(())
    }
}

/// A constant hazard: every sample starts a new segment with probability H = 1/λ, so segment
/// lengths are geometric with mean λ samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantHazard {
    /// Expected segment length in samples (finite, ≥ 1).
    pub lambda: f64,
}

impl ConstantHazard {
    /// Checks that λ is finite and at least 1.
    pub fn validate(&self) -> Result<(), Error> {
        if self.lambda.is_finite() && self.lambda >= 1.0 {
            Ok(())
        } else {
            Err(Error::InvalidHazard {
                lambda: self.lambda,
            })
        }
    }

    /// H = 1/λ.
    pub fn probability(&self) -> f64 {
        1.0 / self.lambda
    }
}

/// Below this the step's evidence (the posterior-weighted predictive, scaled by the largest
/// predictive) is recomputed in log space: far enough above f64's normal range that no term of the
/// sum has lost precision in a subnormal.
const FAST_PATH_MIN_EVIDENCE: f64 = 1e-250;

/// Online Bayesian changepoint detection: the run-length posterior R[·, t] = P(r_t | x₁..x_t).
///
/// Column 0 (before any observation) is the prior, r = 0 with probability 1. Each
/// [`update`](Self::update) adds one column: R[·, t] has t + 1 entries (run lengths 0..=t), or at
/// most `n + 1` with [`with_max_run_length(n)`](Self::with_max_run_length).
///
/// The posterior is kept in linear space and normalised every step, as Algorithm 1 does, so values
/// compare directly with the reference; the predictive is computed in log space and scaled by its
/// largest value before exponentiating, and an observation so unlikely under every run that even
/// that underflows is redone in log space. Long streams therefore neither underflow nor drift.
///
/// After construction with a bounded window, `update` allocates nothing; unbounded, the buffers grow
/// by one entry a step.
#[derive(Debug, Clone)]
pub struct Bocpd {
    prior: NormalGamma,
    hazard: f64,
    max_run_length: Option<usize>,
    /// R[r, t] for r = 0..len.
    posterior: Vec<f64>,
    /// Posterior mean of μ given the last r samples (the Normal-Gamma's μ_r), per run length.
    mu: Vec<f64>,
    /// The Normal-Gamma's β_r, per run length. κ_r = κ0 + r and α_r = α0 + r/2 depend on r
    /// alone, so they are not stored.
    beta: Vec<f64>,
    /// ln Γ(α_r + ½) − ln Γ(α_r) − ½ ln(2π (κ_r + 1)/κ_r): the part of the log predictive that
    /// depends on r only, computed once per run length.
    log_norm: Vec<f64>,
    /// Scratch: the log predictive of the current observation, per run length.
    log_pred: Vec<f64>,
    /// Next column and statistics, written while the current ones are read, then swapped in, so a
    /// rejected observation leaves the state untouched.
    next_posterior: Vec<f64>,
    next_mu: Vec<f64>,
    next_beta: Vec<f64>,
    observations: usize,
    merged_mass: f64,
}

impl Bocpd {
    /// A detector with the exact, unbounded run-length posterior.
    pub fn new(prior: NormalGamma, hazard: ConstantHazard) -> Result<Self, Error> {
        prior.validate()?;
        hazard.validate()?;
        let mut bocpd = Bocpd {
            prior,
            hazard: hazard.probability(),
            max_run_length: None,
            posterior: Vec::new(),
            mu: Vec::new(),
            beta: Vec::new(),
            log_norm: Vec::new(),
            log_pred: Vec::new(),
            next_posterior: Vec::new(),
            next_mu: Vec::new(),
            next_beta: Vec::new(),
            observations: 0,
            merged_mass: 0.0,
        };
        bocpd.reset();
        Ok(bocpd)
    }

    /// Bounds the run length to `max` (≥ 1), so each step costs O(max) instead of O(t); resets the
    /// detector.
    ///
    /// Run length `max` then stands for "`max` or more": the mass of runs that would grow past it is
    /// folded into it, and it predicts from the statistics of the last `max` samples, a sliding
    /// window. Folding rather than dropping matters: with the mass dropped, a segment longer than
    /// the window has no hypothesis left that explains it, the posterior wanders among short runs,
    /// and the MAP run length drops every few samples. Folded, the MAP settles at `max` and falls
    /// only at a change. Choose `max` above the segment lengths whose posterior should be exact;
    /// [`merged_mass`](Self::merged_mass) shows how much is folded.
    pub fn with_max_run_length(mut self, max: usize) -> Result<Self, Error> {
        if max == 0 {
            return Err(Error::InvalidMaxRunLength { max });
        }
        self.max_run_length = Some(max);
        // All buffers are sized once here (max + 1 run lengths, + 1 for the column being built), so
        // a bounded update never allocates.
        let cap = max + 2;
        for v in [
            &mut self.posterior,
            &mut self.mu,
            &mut self.beta,
            &mut self.log_pred,
            &mut self.next_posterior,
            &mut self.next_mu,
            &mut self.next_beta,
        ] {
            v.reserve(cap.saturating_sub(v.len()));
        }
        self.extend_log_norm(max + 1);
        self.reset();
        Ok(self)
    }

    /// Back to the prior (column 0); parameters and window are kept.
    pub fn reset(&mut self) {
        self.posterior.clear();
        self.posterior.push(1.0);
        self.mu.clear();
        self.mu.push(self.prior.mu0);
        self.beta.clear();
        self.beta.push(self.prior.beta0);
        self.observations = 0;
        self.merged_mass = 0.0;
    }

    /// The prior.
    pub fn prior(&self) -> NormalGamma {
        self.prior
    }

    /// The hazard H = 1/λ.
    pub fn hazard(&self) -> f64 {
        self.hazard
    }

    /// The run-length bound, if any.
    pub fn max_run_length(&self) -> Option<usize> {
        self.max_run_length
    }

    /// Observations applied since construction or the last reset (the column index t).
    pub fn observations(&self) -> usize {
        self.observations
    }

    /// The current column R[·, t]: entry r is P(r_t = r | x₁..x_t).
    pub fn posterior(&self) -> &[f64] {
        &self.posterior
    }

    /// argmax_r R[r, t]; the smallest such r on a tie (as `numpy.argmax`).
    pub fn map_run_length(&self) -> usize {
        let mut best = 0;
        for (r, &p) in self.posterior.iter().enumerate() {
            if p > self.posterior[best] {
                best = r;
            }
        }
        best
    }

    /// P(r_t = 0 | x₁..x_t).
    ///
    /// With a constant hazard this is H on every step after the first (the changepoint mass and the
    /// evidence share the factor Σ_r R·π), with or without a window. It is
    /// the quantity Algorithm 1 defines, not a changepoint alarm: the evidence for a change shows as
    /// mass moving to short run lengths, which [`crate::Detector`] reads.
    pub fn p_changepoint(&self) -> f64 {
        self.posterior[0]
    }

    /// The share of the current column that came from runs longer than the window and was folded into
    /// r = n (0 when unbounded). Close to 1 − H once a segment outlasts the window.
    pub fn merged_mass(&self) -> f64 {
        self.merged_mass
    }

    /// Applies observation x_{t+1} and returns the new column R[·, t + 1].
    ///
    /// A non-finite `x` is refused with [`Error::NonFiniteObservation`], and one so far out that the
    /// statistics would overflow with [`Error::Overflow`]; either way the state is unchanged.
    pub fn update(&mut self, x: f64) -> Result<&[f64], Error> {
        let index = self.observations;
        if !x.is_finite() {
            return Err(Error::NonFiniteObservation { index, value: x });
        }
        let n = self.posterior.len();
        self.extend_log_norm(n);
        let max_log_pred = self.compute_log_pred(x);
        if !max_log_pred.is_finite() {
            return Err(Error::Overflow { index, value: x });
        }
        // Growth moves run r to r + 1; with a window of n, runs reaching n + 1 fold into r = n.
        let cap = self.max_run_length.map_or(n, |max| n.min(max));
        let (evidence, merged) = self.grow(max_log_pred, cap);
        let usable = evidence.is_finite() && evidence > 0.0;
        if !(usable && self.update_statistics(x, cap)) {
            return Err(Error::Overflow { index, value: x });
        }
        // R[0] ∝ H Σ_r R π and R[r + 1] ∝ (1 − H) R π, so the column sums to the evidence Σ_r R π:
        // R[0] is exactly H, and the rest is divided by the evidence before scaling, which keeps
        // every intermediate in range whatever H.
        let h = self.hazard;
        let growth = 1.0 - h;
        self.next_posterior[0] = h;
        for p in &mut self.next_posterior[1..] {
            *p = *p / evidence * growth;
        }
        self.merged_mass = growth * merged / evidence;
        std::mem::swap(&mut self.posterior, &mut self.next_posterior);
        std::mem::swap(&mut self.mu, &mut self.next_mu);
        std::mem::swap(&mut self.beta, &mut self.next_beta);
        self.observations += 1;
        Ok(&self.posterior)
    }

    /// Makes `log_norm` cover run lengths 0..n.
    fn extend_log_norm(&mut self, n: usize) {
        let NormalGamma { kappa0, alpha0, .. } = self.prior;
        for r in self.log_norm.len()..n {
            let kappa = kappa0 + r as f64;
            let alpha = alpha0 + 0.5 * r as f64;
            // ½ ln(2π (κ + 1)/κ), with (κ + 1)/κ taken as 1 + 1/κ so large κ keeps its digits.
            let scale = 0.5 * ((2.0 * PI).ln() + (1.0 / kappa).ln_1p());
            self.log_norm.push(ln_gamma_half_ratio(alpha) - scale);
        }
    }

    /// The Student-t log predictive of `x` for every run length, into `log_pred`; returns its
    /// maximum (−∞ when the observation overflows every run's statistics).
    ///
    /// StudentT(x; ν = 2α, loc μ, scale² = β(κ + 1)/(ακ)) has log density
    /// ln Γ(α + ½) − ln Γ(α) − ½ ln(2π β (κ + 1)/κ) − (α + ½) ln(1 + q), with
    /// q = (x − μ)²/(ν scale²) = κ (x − μ)² / (2β(κ + 1)). Writing it in α, β, κ directly avoids
    /// forming ν·scale² and dividing it back out, and `ln_1p` keeps q ≪ 1 (the common case: x near
    /// the run's mean) exact.
    fn compute_log_pred(&mut self, x: f64) -> f64 {
        let NormalGamma { kappa0, alpha0, .. } = self.prior;
        let n = self.posterior.len();
        self.log_pred.clear();
        let mut max = f64::NEG_INFINITY;
        for r in 0..n {
            let kappa = kappa0 + r as f64;
            let alpha = alpha0 + 0.5 * r as f64;
            let beta = self.beta[r];
            let d = x - self.mu[r];
            let q = kappa * d * d / (2.0 * beta * (kappa + 1.0));
            let lp = self.log_norm[r] - 0.5 * beta.ln() - (alpha + 0.5) * q.ln_1p();
            // Never NaN: x and μ are finite and β is positive and finite, so q ∈ [0, +∞].
            max = max.max(lp);
            self.log_pred.push(lp);
        }
        max
    }

    /// Writes e_r = R[r] π_r / max π into `next_posterior[r + 1]`, folding runs at or past `cap`
    /// into slot `cap`, and returns (Σ_r e_r, the folded part). When the sum is too small to trust,
    /// e_r is recomputed as exp(ln R[r] + ln π_r − max), whose largest term is 1.
    fn grow(&mut self, max_log_pred: f64, cap: usize) -> (f64, f64) {
        self.next_posterior.clear();
        self.next_posterior.resize(cap + 1, 0.0);
        let (mut total, mut merged) = (0.0, 0.0);
        for (r, (&p, &lp)) in self.posterior.iter().zip(&self.log_pred).enumerate() {
            let e = p * (lp - max_log_pred).exp();
            total += e;
            if r < cap {
                self.next_posterior[r + 1] = e;
            } else {
                self.next_posterior[cap] += e;
                merged += e;
            }
        }
        if total >= FAST_PATH_MIN_EVIDENCE {
            return (total, merged);
        }
        let mut max = f64::NEG_INFINITY;
        for (lp, &p) in self.log_pred.iter_mut().zip(&self.posterior) {
            *lp += p.ln();
            max = max.max(*lp);
        }
        // `max` is −∞ only if every run with mass gives x a zero density, which `update` refuses.
        self.next_posterior.fill(0.0);
        (total, merged) = (0.0, 0.0);
        for (r, &w) in self.log_pred.iter().enumerate() {
            let e = (w - max).exp();
            total += e;
            if r < cap {
                self.next_posterior[r + 1] = e;
            } else {
                self.next_posterior[cap] += e;
                merged += e;
            }
        }
        (total, merged)
    }

    /// The Normal-Gamma update by x of the statistics of runs 0..cap, into `next_mu`/`next_beta` at
    /// 1..=cap, with the prior prepended for r = 0. False when a β overflowed. (With a window the
    /// longest run's own statistics are dropped: the folded bucket predicts from its last n samples.)
    ///
    /// μ' = μ + (x − μ)/(κ + 1) is (κμ + x)/(κ + 1) without the product κμ;
    /// β' = β + κ (x − μ)² / (2(κ + 1)).
    fn update_statistics(&mut self, x: f64, cap: usize) -> bool {
        let kappa0 = self.prior.kappa0;
        self.next_mu.clear();
        self.next_mu.push(self.prior.mu0);
        self.next_beta.clear();
        self.next_beta.push(self.prior.beta0);
        let mut finite = true;
        for (r, (&mu, &beta)) in self.mu.iter().zip(&self.beta).take(cap).enumerate() {
            let kappa = kappa0 + r as f64;
            let d = x - mu;
            let b = beta + kappa * d * d / (2.0 * (kappa + 1.0));
            finite &= b.is_finite();
            self.next_mu.push(mu + d / (kappa + 1.0));
            self.next_beta.push(b);
        }
        finite
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prior() -> NormalGamma {
        NormalGamma {
            mu0: 0.0,
            kappa0: 1.0,
            alpha0: 1.0,
            beta0: 1.0,
        }
    }

    /// Student-t density written the textbook way, for comparison with the rearranged log form.
    fn student_t_pdf(x: f64, nu: f64, loc: f64, scale: f64) -> f64 {
        use crate::special::ln_gamma;
        let z = (x - loc) / scale;
        (ln_gamma((nu + 1.0) / 2.0)
            - ln_gamma(nu / 2.0)
            - 0.5 * (nu * PI).ln()
            - scale.ln()
            - (nu + 1.0) / 2.0 * (z * z / nu).ln_1p())
        .exp()
    }

    #[test]
    fn first_step_is_the_prior_predictive_split_by_the_hazard() {
        let mut b = Bocpd::new(prior(), ConstantHazard { lambda: 4.0 }).unwrap();
        assert_eq!(b.posterior(), &[1.0]);
        assert_eq!(b.map_run_length(), 0);
        let col = b.update(0.7).unwrap().to_vec();
        // One run (r = 0) before x₁: its predictive cancels in the normalisation.
        assert_eq!(col.len(), 2);
        assert!((col[0] - 0.25).abs() < 1e-15 && (col[1] - 0.75).abs() < 1e-15);
        assert_eq!(b.map_run_length(), 1);
    }

    #[test]
    fn second_step_matches_a_hand_computed_column() {
        let h = 0.1;
        let mut b = Bocpd::new(prior(), ConstantHazard { lambda: 1.0 / h }).unwrap();
        let (x1, x2) = (0.3, 2.5);
        b.update(x1).unwrap();
        let col = b.update(x2).unwrap().to_vec();
        // Run 0: the prior (ν = 2, loc 0, scale √2). Run 1: after x₁, κ = 2, α = 1.5,
        // μ = x₁/2, β = 1 + x₁²/4, scale² = β·3/(1.5·2).
        let p0 = student_t_pdf(x2, 2.0, 0.0, 2f64.sqrt());
        let beta1 = 1.0 + x1 * x1 / 4.0;
        let p1 = student_t_pdf(x2, 3.0, x1 / 2.0, (beta1 * 3.0 / 3.0).sqrt());
        let prev = [h, 1.0 - h];
        let growth = [prev[0] * p0 * (1.0 - h), prev[1] * p1 * (1.0 - h)];
        let cp = h * (prev[0] * p0 + prev[1] * p1);
        let z = cp + growth[0] + growth[1];
        let want = [cp / z, growth[0] / z, growth[1] / z];
        for (g, w) in col.iter().zip(want) {
            assert!((g - w).abs() < 1e-15, "{col:?} vs {want:?}");
        }
    }

    #[test]
    fn window_bounds_the_column_and_folds_the_long_runs() {
        let mut b = Bocpd::new(prior(), ConstantHazard { lambda: 50.0 })
            .unwrap()
            .with_max_run_length(3)
            .unwrap();
        let mut lens = Vec::new();
        for k in 0..6 {
            lens.push(b.update(f64::from(k) * 0.1).unwrap().len());
        }
        assert_eq!(lens, [2, 3, 4, 4, 4, 4]);
        // A steady ramp outlasts the window: most of the mass is the folded "3 or more".
        assert!(
            b.merged_mass() > 0.5 && b.merged_mass() < 1.0,
            "{}",
            b.merged_mass()
        );
        assert_eq!(b.map_run_length(), 3);
        assert_eq!(b.p_changepoint(), 1.0 / 50.0);
        let sum: f64 = b.posterior().iter().sum();
        assert!((sum - 1.0).abs() < 1e-15);
        assert_eq!(
            Bocpd::new(prior(), ConstantHazard { lambda: 50.0 })
                .unwrap()
                .with_max_run_length(0)
                .unwrap_err(),
            Error::InvalidMaxRunLength { max: 0 }
        );
    }

    /// Capacities only change when a `Vec` reallocates, so unchanged capacities after many updates
    /// mean a bounded detector never allocated.
    #[test]
    fn a_bounded_update_never_reallocates() {
        let mut b = Bocpd::new(prior(), ConstantHazard { lambda: 30.0 })
            .unwrap()
            .with_max_run_length(64)
            .unwrap();
        let capacities = |b: &Bocpd| {
            [
                &b.posterior,
                &b.mu,
                &b.beta,
                &b.log_norm,
                &b.log_pred,
                &b.next_posterior,
                &b.next_mu,
                &b.next_beta,
            ]
            .map(|v| v.capacity())
        };
        let before = capacities(&b);
        for k in 0..1000 {
            b.update(f64::from(k % 97) * 0.05).unwrap();
        }
        assert_eq!(b.posterior().len(), 65);
        assert_eq!(capacities(&b), before);
    }

    #[test]
    fn reset_returns_to_the_prior() {
        let mut b = Bocpd::new(prior(), ConstantHazard { lambda: 10.0 }).unwrap();
        let first: Vec<f64> = [0.1, 0.2, 5.0]
            .iter()
            .map(|&x| b.update(x).unwrap().to_vec())
            .last()
            .unwrap();
        b.reset();
        assert_eq!((b.posterior(), b.observations()), (&[1.0][..], 0));
        let again = [0.1, 0.2, 5.0]
            .iter()
            .map(|&x| b.update(x).unwrap().to_vec())
            .last()
            .unwrap();
        assert_eq!(first, again);
    }

    #[test]
    fn lambda_one_starts_a_run_every_sample() {
        let mut b = Bocpd::new(prior(), ConstantHazard { lambda: 1.0 }).unwrap();
        for x in [0.0, 3.0, -2.0] {
            let col = b.update(x).unwrap();
            assert_eq!(col[0], 1.0);
            assert!(col[1..].iter().all(|&p| p == 0.0));
        }
    }
}
