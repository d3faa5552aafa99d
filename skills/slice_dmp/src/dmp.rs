//! The parameterised DMP of Kroemer and Sukhatme, in the authors' franka-interface convention.
//!
//! Per axis, with phase `x` (`ẋ = −τx`, `x(0) = 1`), features `φ = [φ0, φ1]` and the basis of
//! [`Basis`]:
//!
//! ```text
//! ÿ = τ² [ α (β (y0 − y) − ẏ/τ) + α β Σ_j φ_j Σ_k w_jk g_k(x) ]
//! ```
//!
//! `τ` is a rate in 1/s (larger is faster) and a stroke lasts `0.5 / τ` seconds, the time the phase takes
//! to reach `e^−0.5` where ψ0 completes. The attractor is the stroke's start `y0`, so a stroke can begin
//! anywhere and strokes chain without constraints. Integration is the authors' semi-implicit Euler:
//! features are evaluated at the current phase, then `ẏ += ÿ dt`, `y += ẏ dt`, `x −= x τ dt`.

use serde::{Deserialize, Serialize};

use crate::basis::Basis;
use crate::error::Error;

/// The spring constant α of the authors' DMPs.
pub const DEFAULT_ALPHA: f64 = 25.0;
/// The damper constant β of the authors' DMPs (α/4, critically damped).
pub const DEFAULT_BETA: f64 = 6.25;
/// The version of the DMP file format written by this crate.
pub const FORMAT_VERSION: u32 = 1;

/// The documented range of every number of a DMP file and of a rollout (`docs/inputs.md` gives the
/// reasons), as `(min, max)`, inclusive.
pub mod limits {
    /// Spring constant α and damper constant β (the authors use 25 and 6.25).
    pub const GAIN: (f64, f64) = (1e-3, 1000.0);
    /// Phase rate τ (1/s): strokes of 0.05 s to 60 s (`0.5 / τ`).
    pub const TAU: (f64, f64) = (0.5 / 60.0, 10.0);
    /// Stroke duration (s), the same range as τ.
    pub const DURATION: (f64, f64) = (0.05, 60.0);
    /// Gaussians of a basis: enough for any stroke shape; the fit's cost grows with their square.
    pub const GAUSSIANS: (usize, usize) = (2, 100);
    /// Largest width `h` of a Gaussian.
    pub const MAX_WIDTH: f64 = 1e9;
    /// Largest normalisation regulariser `eps`.
    pub const MAX_EPS: f64 = 1.0;
    /// Largest weight magnitude (the shipped stroke's are below 0.1).
    pub const MAX_WEIGHT: f64 = 1e6;
    /// Largest feature magnitude |φ1| (cm): half a 20 cm knife edge; negative mirrors the stroke.
    pub const PHI_CM: f64 = 10.0;
    /// Largest start coordinate (m, knife frame).
    pub const MAX_START: f64 = 10.0;
    /// Integration step (s): 100 kHz to 10 Hz.
    pub const DT: (f64, f64) = (1e-5, 0.1);
    /// Most samples a rollout produces (32 MB of trajectory; 2000 s at 1 kHz).
    pub const MAX_ROLLOUT_SAMPLES: u64 = 2_000_000;
}

/// Spring, damper and time constants of a DMP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics {
    /// Spring constant α.
    pub alpha: f64,
    /// Damper constant β.
    pub beta: f64,
    /// Phase rate τ in 1/s.
    pub tau: f64,
}

impl Dynamics {
    /// One semi-implicit Euler step of one axis, given the forcing value `Σ_j φ_j Σ_k w_jk g_k(x)` at the
    /// current phase.
    #[inline]
    pub fn step(&self, state: &mut AxisState, forcing: f64, dt: f64) {
        let tau = self.tau;
        let ydd = tau
            * tau
            * (self.alpha * (self.beta * (state.y0 - state.y) - state.yd / tau)
                + self.alpha * self.beta * forcing);
        state.yd += ydd * dt;
        state.y += state.yd * dt;
    }

    /// One explicit Euler step of the canonical system `ẋ = −τx`.
    #[inline]
    pub fn step_phase(&self, x: f64, dt: f64) -> f64 {
        x - x * self.tau * dt
    }
}

/// The integration state of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisState {
    /// The attractor: where the stroke started.
    pub y0: f64,
    /// Position.
    pub y: f64,
    /// Velocity.
    pub yd: f64,
}

/// The weights of one axis, `weights[j][k]` for feature `j` (φ0 first) and basis function `k` (ψ0 first).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisDmp {
    /// One row of `K + 1` weights per feature.
    pub weights: Vec<Vec<f64>>,
}

impl AxisDmp {
    /// The forcing value `Σ_j φ_j Σ_k w_jk f_k` for basis values `f` and features `φ`.
    #[inline]
    pub fn forcing(&self, basis_values: &[f64], phi: &[f64]) -> f64 {
        self.weights
            .iter()
            .zip(phi)
            .map(|(row, p)| {
                p * row
                    .iter()
                    .zip(basis_values)
                    .map(|(w, f)| w * f)
                    .sum::<f64>()
            })
            .sum()
    }

    fn validate(&self, name: &str, features: usize, basis_len: usize) -> Result<(), Error> {
        if self.weights.len() != features {
            return Err(Error::Invalid(format!(
                "{name}: expected {features} weight rows (one per feature phi_0..phi_{}), found {}",
                features - 1,
                self.weights.len()
            )));
        }
        for (j, row) in self.weights.iter().enumerate() {
            if row.len() != basis_len {
                return Err(Error::Invalid(format!(
                    "{name}: weight row {j} has {} weights, the basis has {basis_len} (psi_0 + {} Gaussians)",
                    row.len(),
                    basis_len - 1
                )));
            }
            if let Some(w) = row
                .iter()
                .find(|w| !(w.is_finite() && w.abs() <= limits::MAX_WEIGHT))
            {
                return Err(Error::Invalid(format!(
                    "{name}: weight row {j} holds a weight ({w}) that is not a finite number within ±{}",
                    limits::MAX_WEIGHT
                )));
            }
        }
        Ok(())
    }
}

/// The object features φ1 of the two adapted axes (φ0 = 1 is implied).
///
/// Units follow the paper and the demonstrations: `x` is the lateral amplitude of the back-and-forth motion
/// in centimetres (half its peak-to-peak excursion), `z` the downward height displacement of one stroke in
/// centimetres. `(0, 0)` is a stroke that does not move (the paper's label for foods that cannot be cut);
/// `(0, z)` moves straight down.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phi {
    /// φ1ˣ: lateral amplitude, cm.
    pub x: f64,
    /// φ1ᶻ: height displacement per stroke, cm.
    pub z: f64,
}

impl Phi {
    /// Refuses NaN and infinite features, and features beyond ±[`limits::PHI_CM`].
    pub fn validate(&self) -> Result<(), Error> {
        let ok = |v: f64| v.is_finite() && v.abs() <= limits::PHI_CM;
        if !(ok(self.x) && ok(self.z)) {
            return Err(Error::Invalid(format!(
                "phi must be finite and within ±{} cm, got phi_x = {}, phi_z = {}",
                limits::PHI_CM,
                self.x,
                self.z
            )));
        }
        Ok(())
    }
}

/// How a DMP file was fitted: kept in the file so that it documents its own provenance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitInfo {
    /// Number of demonstrations.
    pub demos: usize,
    /// Ridge regularisation λ.
    pub lambda: f64,
    /// Numerical scheme used for derivatives and phase.
    pub scheme: crate::fit::Scheme,
    /// Mean over demonstrations of the X reproduction RMSE, metres.
    pub rmse_x: f64,
    /// Mean over demonstrations of the Z reproduction RMSE, metres.
    pub rmse_z: f64,
}

/// The slicing DMP: one linear system for X (lateral) and one for Z (vertical); Y is held.
///
/// This is the content of a `*.dmp.ron` file (see the crate README for the format).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SliceDmp {
    /// File format version, [`FORMAT_VERSION`].
    pub format: u32,
    /// Spring constant α.
    pub alpha: f64,
    /// Damper constant β.
    pub beta: f64,
    /// Phase rate τ in 1/s; one stroke lasts `0.5 / τ` seconds.
    pub tau: f64,
    /// The basis shared by both axes.
    pub basis: Basis,
    /// The lateral (back-and-forth) axis.
    pub x: AxisDmp,
    /// The vertical axis.
    pub z: AxisDmp,
    /// The features the demonstrations were fitted at (their mean): the default of a rollout.
    pub phi: Phi,
    /// Mean start position of the demonstrations, metres, knife frame: where a plain rollout starts.
    pub start: [f64; 3],
    /// How the file was fitted, when it was.
    #[serde(default)]
    pub fit: Option<FitInfo>,
}

impl SliceDmp {
    /// The spring, damper and time constants.
    pub fn dynamics(&self) -> Dynamics {
        Dynamics {
            alpha: self.alpha,
            beta: self.beta,
            tau: self.tau,
        }
    }

    /// The duration of one stroke, `0.5 / τ` seconds.
    pub fn duration(&self) -> f64 {
        0.5 / self.tau
    }

    /// Checks everything a rollout relies on; the messages name the offending field.
    pub fn validate(&self) -> Result<(), Error> {
        if self.format != FORMAT_VERSION {
            return Err(Error::Invalid(format!(
                "format {} is not supported (this build reads format {FORMAT_VERSION})",
                self.format
            )));
        }
        for (name, v, (lo, hi)) in [
            ("alpha", self.alpha, limits::GAIN),
            ("beta", self.beta, limits::GAIN),
            ("tau", self.tau, limits::TAU),
        ] {
            sous_api::input::check_range(name, v, lo, hi, "").map_err(Error::Invalid)?;
        }
        self.basis.validate()?;
        self.x.validate("x", 2, self.basis.len())?;
        self.z.validate("z", 2, self.basis.len())?;
        self.phi.validate()?;
        if let Some(f) = &self.fit
            && !(f.lambda.is_finite()
                && f.lambda >= 0.0
                && f.rmse_x.is_finite()
                && f.rmse_z.is_finite())
        {
            return Err(Error::Invalid(
                "fit: lambda, rmse_x and rmse_z must be finite numbers".into(),
            ));
        }
        if self
            .start
            .iter()
            .any(|v| !(v.is_finite() && v.abs() <= limits::MAX_START))
        {
            return Err(Error::Invalid(format!(
                "start must be finite and within ±{} m, got {:?}",
                limits::MAX_START,
                self.start
            )));
        }
        Ok(())
    }
}
