//! The basis of the forcing term: a minimum-jerk ramp ψ0 plus K normalised Gaussians in the phase.

use serde::{Deserialize, Serialize};

use crate::error::Error;

/// The fifth-order minimum-jerk polynomial `10s³ − 15s⁴ + 6s⁵`, rising from 0 at `s = 0` to 1 at `s = 1`
/// with zero velocity and acceleration at both ends. `s` is clamped to `[0, 1]`.
pub fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (s * (6.0 * s - 15.0) + 10.0)
}

/// The forcing-term basis of one axis: ψ0 followed by `K` Gaussian bases.
///
/// For a phase `x ∈ (0, 1]` the feature vector is `[ψ0(x), g_1(x), …, g_K(x)]` with
///
/// ```text
/// ψ_k(x) = exp(−h_k (x − c_k)²)
/// g_k(x) = ψ_k(x) · x / (Σ_k' ψ_k'(x) + eps)
/// ψ0(x)  = min_jerk(min(−2 ln x, 1))
/// ```
///
/// The argument `−2 ln x` makes ψ0 complete its ramp when `x = e^−0.5`, which is where the phase is at the
/// end of a stroke (`τ = 0.5 / duration`). This is the authors' franka-interface convention.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Basis {
    /// Centres `c_k` of the Gaussians in phase.
    pub centers: Vec<f64>,
    /// Widths `h_k` (inverse squared length) of the Gaussians.
    pub widths: Vec<f64>,
    /// Regulariser of the normalisation, so that the features stay finite far from every centre.
    pub eps: f64,
}

impl Basis {
    /// The authors' default basis of `k` Gaussians (`k ≥ 2`): centres `c_i = exp(−i·0.5/(k−1))` from 1 down
    /// to `e^−0.5`, widths `h_i = 0.5 / (0.65 (c_{i+1} − c_i)²)`, the last width equal to the previous one,
    /// and `eps = 1e−8`.
    pub fn kroemer(k: usize) -> Result<Self, Error> {
        let (min, max) = crate::dmp::limits::GAUSSIANS;
        if !(min..=max).contains(&k) {
            return Err(Error::Invalid(format!(
                "a basis needs {min} to {max} Gaussians, got {k}"
            )));
        }
        let centers: Vec<f64> = (0..k)
            .map(|i| (-(i as f64) * 0.5 / (k as f64 - 1.0)).exp())
            .collect();
        let mut widths = vec![0.0; k];
        for i in 0..k - 1 {
            let d = centers[i + 1] - centers[i];
            widths[i] = 0.5 / (0.65 * d * d);
        }
        widths[k - 1] = widths[k - 2];
        Ok(Self {
            centers,
            widths,
            eps: 1e-8,
        })
    }

    /// The number of Gaussians `K`.
    pub fn gaussians(&self) -> usize {
        self.centers.len()
    }

    /// The length of a feature vector, `K + 1` (ψ0 first).
    pub fn len(&self) -> usize {
        self.centers.len() + 1
    }

    /// True when the basis has no Gaussian (never the case for a validated basis).
    pub fn is_empty(&self) -> bool {
        self.centers.is_empty()
    }

    /// Writes `[ψ0(x), g_1(x), …, g_K(x)]` into `out` (which must have length [`Basis::len`]); no allocation.
    pub fn eval(&self, x: f64, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.len());
        let mut sum = 0.0;
        for ((o, &c), &h) in out[1..].iter_mut().zip(&self.centers).zip(&self.widths) {
            let d = x - c;
            let psi = (-h * d * d).exp();
            *o = psi;
            sum += psi;
        }
        let scale = x / (sum + self.eps);
        for o in &mut out[1..] {
            *o *= scale;
        }
        // x ≤ 0 only occurs if a caller integrates the phase with τ·dt ≥ 1; the ramp is then complete.
        let s = if x > 0.0 {
            (-2.0 * x.ln()).min(1.0)
        } else {
            1.0
        };
        out[0] = min_jerk(s);
    }

    /// Checks that the basis is usable: at least two Gaussians, matching lengths, finite values,
    /// positive widths and a non-negative `eps`.
    pub fn validate(&self) -> Result<(), Error> {
        use crate::dmp::limits::{GAUSSIANS, MAX_EPS, MAX_WIDTH};
        if !(GAUSSIANS.0..=GAUSSIANS.1).contains(&self.centers.len()) {
            return Err(Error::Invalid(format!(
                "basis: needs {} to {} Gaussians, found {}",
                GAUSSIANS.0,
                GAUSSIANS.1,
                self.centers.len()
            )));
        }
        if self.widths.len() != self.centers.len() {
            return Err(Error::Invalid(format!(
                "basis: {} centers but {} widths",
                self.centers.len(),
                self.widths.len()
            )));
        }
        if let Some(c) = self
            .centers
            .iter()
            .find(|c| !(c.is_finite() && (0.0..=1.0).contains(*c)))
        {
            return Err(Error::Invalid(format!(
                "basis: center {c} is not a phase within 0..=1"
            )));
        }
        if let Some(h) = self
            .widths
            .iter()
            .find(|h| !(h.is_finite() && **h > 0.0 && **h <= MAX_WIDTH))
        {
            return Err(Error::Invalid(format!(
                "basis: width {h} is not a positive number of at most {MAX_WIDTH}"
            )));
        }
        if !(self.eps.is_finite() && self.eps >= 0.0 && self.eps <= MAX_EPS) {
            return Err(Error::Invalid(format!(
                "basis: eps {} must be a number within 0..={MAX_EPS}",
                self.eps
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_jerk_ramps_from_zero_to_one() {
        assert_eq!(min_jerk(0.0), 0.0);
        assert!((min_jerk(1.0) - 1.0).abs() < 1e-15);
        assert!((min_jerk(0.5) - 0.5).abs() < 1e-15);
        assert_eq!(min_jerk(2.0), min_jerk(1.0));
    }

    #[test]
    fn psi0_completes_at_end_of_stroke_phase() -> Result<(), Error> {
        let b = Basis::kroemer(19)?;
        let mut f = vec![0.0; b.len()];
        b.eval(1.0, &mut f);
        assert_eq!(f[0], 0.0);
        b.eval((-0.5f64).exp(), &mut f);
        assert!((f[0] - 1.0).abs() < 1e-12);
        // The normalised Gaussians sum to x (up to eps).
        let x = 0.8;
        b.eval(x, &mut f);
        let s: f64 = f[1..].iter().sum();
        assert!((s - x).abs() < 1e-6);
        Ok(())
    }
}
