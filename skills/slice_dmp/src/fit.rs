//! Learning the weights from demonstrations by ridge regression.
//!
//! The forcing term is linear in the weights and in the features, so all demonstrations of an axis stack
//! into one least-squares problem: each sample contributes a row `[φ0·f(x), φ1·f(x)]` (layout `[j][k]`)
//! and the target `(ÿ/τ² − α(β(y0 − y) − ẏ/τ)) / (αβ)`, and `w = (AᵀA + λI)⁻¹ Aᵀb`.
//!
//! Demonstrations may differ in duration: each is fitted with its own `τ_i = 0.5 / T_i`, which removes the
//! timing variation (the DMP is invariant to time scaling), and the fitted DMP runs at the τ of the mean
//! duration. Each demonstration also carries its own φ1, measured from it ([`measure_phi`]), so that the
//! regression learns how the stroke changes with φ1.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::basis::Basis;
use crate::csv::Trajectory;
use crate::dmp::{
    AxisDmp, DEFAULT_ALPHA, DEFAULT_BETA, Dynamics, FORMAT_VERSION, FitInfo, Phi, SliceDmp,
};
use crate::error::Error;
use crate::rollout::rollout_axis_at;

/// How derivatives and the phase of a demonstration are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Scheme {
    /// Second-order central differences (one-sided at the ends, as numpy's `gradient`) on the sample
    /// times, and the exact phase `x = exp(−τ (t − t0))`. Handles uneven sampling, and is what makes a
    /// rollout at a finer dt reproduce the demonstration closely. The default.
    #[default]
    Central,
    /// Forward differences with the last value repeated, and the phase integrated by explicit Euler on
    /// the sample times. This is the discretisation of the golden reference data.
    Forward,
}

/// One demonstration of one axis, for [`fit_axis`].
#[derive(Debug, Clone, Copy)]
pub struct AxisDemo<'a> {
    /// Sample times, seconds, strictly increasing.
    pub t: &'a [f64],
    /// Positions at those times.
    pub y: &'a [f64],
    /// Features `[φ0, φ1, …]` of this demonstration; one weight row is fitted per feature.
    pub phi: &'a [f64],
    /// Phase rate of this demonstration, 1/s.
    pub tau: f64,
}

/// Settings of [`fit_axis`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisFit {
    /// Spring constant α.
    pub alpha: f64,
    /// Damper constant β.
    pub beta: f64,
    /// Ridge regularisation λ (≥ 0).
    pub lambda: f64,
    /// Derivative and phase scheme.
    pub scheme: Scheme,
}

/// Fits the weights of one axis from demonstrations that all carry the same number of features.
pub fn fit_axis(
    demos: &[AxisDemo<'_>],
    basis: &Basis,
    settings: &AxisFit,
) -> Result<AxisDmp, Error> {
    basis.validate()?;
    let Some(first) = demos.first() else {
        return Err(Error::Fit("no demonstrations".into()));
    };
    let m = first.phi.len();
    if m == 0 {
        return Err(Error::Fit(
            "a demonstration needs at least one feature".into(),
        ));
    }
    if !(settings.lambda.is_finite() && settings.lambda >= 0.0) {
        return Err(Error::Fit(format!(
            "lambda must be a non-negative number, got {}",
            settings.lambda
        )));
    }
    let nb = basis.len();
    let p = m * nb;
    let mut ata = vec![0.0; p * p];
    let mut atb = vec![0.0; p];
    let mut f = vec![0.0; nb];
    let mut row = vec![0.0; p];
    let ab = settings.alpha * settings.beta;
    for (i, d) in demos.iter().enumerate() {
        if d.phi.len() != m {
            return Err(Error::Fit(format!(
                "demonstration {i} has {} features, the first has {m}",
                d.phi.len()
            )));
        }
        if d.t.len() != d.y.len() || d.t.len() < 3 {
            return Err(Error::Fit(format!(
                "demonstration {i}: needs at least 3 samples with one time each"
            )));
        }
        if !(d.tau.is_finite() && d.tau > 0.0) {
            return Err(Error::Fit(format!(
                "demonstration {i}: tau must be positive, got {}",
                d.tau
            )));
        }
        let (yd, ydd) = derivatives(d.t, d.y, settings.scheme);
        let phase = phase(d.t, d.tau, settings.scheme);
        let tau = d.tau;
        let y0 = d.y[0];
        for k in 0..d.y.len() {
            basis.eval(phase[k], &mut f);
            for (j, &pj) in d.phi.iter().enumerate() {
                for (r, &fk) in row[j * nb..(j + 1) * nb].iter_mut().zip(&f) {
                    *r = pj * fk;
                }
            }
            let target = (ydd[k] / (tau * tau)
                - settings.alpha * (settings.beta * (y0 - d.y[k]) - yd[k] / tau))
                / ab;
            for a in 0..p {
                let ra = row[a];
                if ra == 0.0 {
                    continue;
                }
                atb[a] += ra * target;
                for (dst, &rb) in ata[a * p..(a + 1) * p].iter_mut().zip(&row) {
                    *dst += ra * rb;
                }
            }
        }
    }
    for a in 0..p {
        ata[a * p + a] += settings.lambda;
    }
    let w = solve_spd(p, ata, atb)?;
    Ok(AxisDmp {
        weights: w.chunks(nb).map(<[f64]>::to_vec).collect(),
    })
}

/// Solves the normal equations; Cholesky first, LU when rounding leaves them numerically indefinite.
fn solve_spd(p: usize, ata: Vec<f64>, atb: Vec<f64>) -> Result<Vec<f64>, Error> {
    let a = DMatrix::from_row_slice(p, p, &ata);
    let b = DVector::from_vec(atb);
    let w = match a.clone().cholesky() {
        Some(ch) => ch.solve(&b),
        None => a.lu().solve(&b).ok_or_else(|| {
            Error::Fit("the regression is singular; use a positive lambda".into())
        })?,
    };
    if w.iter().any(|v| !v.is_finite()) {
        return Err(Error::Fit(
            "the regression is singular; use a positive lambda".into(),
        ));
    }
    Ok(w.iter().copied().collect())
}

/// First and second time derivatives of `y` by `scheme`.
pub fn derivatives(t: &[f64], y: &[f64], scheme: Scheme) -> (Vec<f64>, Vec<f64>) {
    match scheme {
        Scheme::Forward => {
            let yd = forward_diff(t, y);
            let ydd = forward_diff(t, &yd);
            (yd, ydd)
        }
        Scheme::Central => {
            let yd = gradient(t, y);
            let ydd = gradient(t, &yd);
            (yd, ydd)
        }
    }
}

fn forward_diff(t: &[f64], y: &[f64]) -> Vec<f64> {
    let n = y.len();
    let mut d = vec![0.0; n];
    for k in 0..n - 1 {
        d[k] = (y[k + 1] - y[k]) / (t[k + 1] - t[k]);
    }
    d[n - 1] = d[n - 2];
    d
}

/// numpy's `gradient` on uneven samples: second order inside, first order at the ends.
fn gradient(t: &[f64], y: &[f64]) -> Vec<f64> {
    let n = y.len();
    let mut d = vec![0.0; n];
    d[0] = (y[1] - y[0]) / (t[1] - t[0]);
    d[n - 1] = (y[n - 1] - y[n - 2]) / (t[n - 1] - t[n - 2]);
    for k in 1..n - 1 {
        let hl = t[k] - t[k - 1];
        let hr = t[k + 1] - t[k];
        d[k] = (hl * hl * y[k + 1] - hr * hr * y[k - 1] + (hr * hr - hl * hl) * y[k])
            / (hl * hr * (hl + hr));
    }
    d
}

/// The phase at each sample time by `scheme`.
pub fn phase(t: &[f64], tau: f64, scheme: Scheme) -> Vec<f64> {
    match scheme {
        Scheme::Central => t.iter().map(|&ti| (-tau * (ti - t[0])).exp()).collect(),
        Scheme::Forward => {
            let mut x = Vec::with_capacity(t.len());
            let mut xi = 1.0;
            x.push(xi);
            for w in t.windows(2) {
                xi -= xi * tau * (w[1] - w[0]);
                x.push(xi);
            }
            x
        }
    }
}

/// The features a demonstration was made at: φ1ˣ is half the peak-to-peak X excursion and φ1ᶻ the drop in
/// Z from the first to the last sample, both in centimetres.
pub fn measure_phi(demo: &Trajectory) -> Phi {
    let (lo, hi) = demo
        .x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let z_drop = match (demo.z.first(), demo.z.last()) {
        (Some(a), Some(b)) => a - b,
        _ => 0.0,
    };
    Phi {
        x: 100.0 * (hi - lo) / 2.0,
        z: 100.0 * z_drop,
    }
}

/// Settings of [`fit_slice_dmp`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Number of Gaussian bases K (ψ0 comes on top).
    pub gaussians: usize,
    /// Ridge regularisation λ.
    pub lambda: f64,
    /// Derivative and phase scheme.
    pub scheme: Scheme,
    /// Spring constant α.
    pub alpha: f64,
    /// Damper constant β.
    pub beta: f64,
    /// Integration step of the reproduction check, seconds.
    pub check_dt: f64,
}

impl Default for FitOptions {
    /// The authors' settings: 19 Gaussians + ψ0, α = 25, β = α/4; λ = 1e−3, central differences, and
    /// the reproduction checked at the 1 kHz control rate.
    fn default() -> Self {
        Self {
            gaussians: 19,
            lambda: 1e-3,
            scheme: Scheme::Central,
            alpha: DEFAULT_ALPHA,
            beta: DEFAULT_BETA,
            check_dt: 0.001,
        }
    }
}

/// How well the fitted DMP reproduces one demonstration, rolled out at that demonstration's own φ and
/// duration from its first sample at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemoFit {
    /// Duration of the demonstration, seconds.
    pub duration: f64,
    /// Its measured features.
    pub phi: Phi,
    /// RMSE of X over its samples, metres.
    pub rmse_x: f64,
    /// RMSE of Z over its samples, metres.
    pub rmse_z: f64,
}

/// The outcome of [`fit_slice_dmp`].
#[derive(Debug, Clone, PartialEq)]
pub struct Fitted {
    /// The fitted DMP.
    pub dmp: SliceDmp,
    /// One entry per demonstration, in the order given.
    pub demos: Vec<DemoFit>,
    /// Caveats a user should read (features that barely vary across demonstrations).
    pub warnings: Vec<String>,
}

/// Fits the slicing DMP (X and Z; Y held) from demonstrations in the knife frame.
pub fn fit_slice_dmp(demos: &[Trajectory], opts: &FitOptions) -> Result<Fitted, Error> {
    if demos.is_empty() {
        return Err(Error::Fit("no demonstrations".into()));
    }
    if !(opts.check_dt.is_finite() && opts.check_dt > 0.0) {
        return Err(Error::Fit(format!(
            "check_dt must be positive, got {}",
            opts.check_dt
        )));
    }
    let basis = Basis::kroemer(opts.gaussians)?;
    let mut infos = Vec::with_capacity(demos.len());
    for (i, d) in demos.iter().enumerate() {
        d.validate()
            .map_err(|e| Error::Fit(format!("demonstration {i}: {e}")))?;
        let duration = d.t[d.t.len() - 1] - d.t[0];
        infos.push((duration, measure_phi(d)));
    }
    let settings = AxisFit {
        alpha: opts.alpha,
        beta: opts.beta,
        lambda: opts.lambda,
        scheme: opts.scheme,
    };
    let phis_x: Vec<[f64; 2]> = infos.iter().map(|(_, p)| [1.0, p.x]).collect();
    let phis_z: Vec<[f64; 2]> = infos.iter().map(|(_, p)| [1.0, p.z]).collect();
    let x_demos: Vec<AxisDemo<'_>> = demos
        .iter()
        .zip(&phis_x)
        .zip(&infos)
        .map(|((d, phi), (duration, _))| AxisDemo {
            t: &d.t,
            y: &d.x,
            phi,
            tau: 0.5 / duration,
        })
        .collect();
    let z_demos: Vec<AxisDemo<'_>> = demos
        .iter()
        .zip(&phis_z)
        .zip(&infos)
        .map(|((d, phi), (duration, _))| AxisDemo {
            t: &d.t,
            y: &d.z,
            phi,
            tau: 0.5 / duration,
        })
        .collect();
    let x = fit_axis(&x_demos, &basis, &settings)?;
    let z = fit_axis(&z_demos, &basis, &settings)?;

    let n = demos.len() as f64;
    let mean_duration = infos.iter().map(|(d, _)| d).sum::<f64>() / n;
    let phi = Phi {
        x: infos.iter().map(|(_, p)| p.x).sum::<f64>() / n,
        z: infos.iter().map(|(_, p)| p.z).sum::<f64>() / n,
    };
    let mut start = [0.0; 3];
    for d in demos {
        start[0] += d.x[0] / n;
        start[1] += d.y[0] / n;
        start[2] += d.z[0] / n;
    }

    let mut fits = Vec::with_capacity(demos.len());
    for (i, d) in demos.iter().enumerate() {
        let (duration, p) = infos[i];
        let dynamics = Dynamics {
            alpha: opts.alpha,
            beta: opts.beta,
            tau: 0.5 / duration,
        };
        let rx = rollout_axis_at(
            &x,
            &basis,
            &dynamics,
            &[1.0, p.x],
            d.x[0],
            &d.t,
            opts.check_dt,
        );
        let rz = rollout_axis_at(
            &z,
            &basis,
            &dynamics,
            &[1.0, p.z],
            d.z[0],
            &d.t,
            opts.check_dt,
        );
        fits.push(DemoFit {
            duration,
            phi: p,
            rmse_x: rmse(&rx, &d.x),
            rmse_z: rmse(&rz, &d.z),
        });
    }
    let mut warnings = Vec::new();
    for (name, values) in [
        ("phi_x", infos.iter().map(|(_, p)| p.x).collect::<Vec<_>>()),
        ("phi_z", infos.iter().map(|(_, p)| p.z).collect::<Vec<_>>()),
    ] {
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mean = values.iter().sum::<f64>() / n;
        if hi - lo <= 0.05 * mean.abs().max(1e-9) {
            warnings.push(format!(
                "{name} barely varies across the demonstrations ({lo:.3}..{hi:.3} cm): the fit cannot \
                 separate the bias phi_0 from phi_1, so a rollout at another {name} is extrapolation"
            ));
        }
    }
    let dmp = SliceDmp {
        format: FORMAT_VERSION,
        alpha: opts.alpha,
        beta: opts.beta,
        tau: 0.5 / mean_duration,
        basis,
        x,
        z,
        phi,
        start,
        fit: Some(FitInfo {
            demos: demos.len(),
            lambda: opts.lambda,
            scheme: opts.scheme,
            rmse_x: fits.iter().map(|f| f.rmse_x).sum::<f64>() / n,
            rmse_z: fits.iter().map(|f| f.rmse_z).sum::<f64>() / n,
        }),
    };
    dmp.validate()?;
    Ok(Fitted {
        dmp,
        demos: fits,
        warnings,
    })
}

/// Root mean square of the element-wise difference of two equally long series.
pub fn rmse(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n == 0 {
        return 0.0;
    }
    let s: f64 = a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum();
    (s / n as f64).sqrt()
}
