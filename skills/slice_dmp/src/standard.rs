//! The standard DMP of Ijspeert et al. (2013, eq. 2.1), as movement_primitives 0.9.1 implements it.
//!
//! sous slices with the paper's DMP ([`crate::SliceDmp`]); this module exists to check the shared
//! machinery (differentiation, Gaussian basis, ridge regression, integration) against an independent
//! library, and reproduces part A of the golden data to about 1e−14. It differs from the slicing DMP in
//! that the attractor is the goal `g`, there is no ψ0 and no object features, and time is a scale `T`
//! (the execution time) rather than a rate:
//!
//! ```text
//! ÿ = (α_y (β_y (g − y) − T ẏ) + f(z)) / T²
//! z(t) = exp(−α_z (t − t0) / T),  α_z = −ln 0.01
//! f(z) = z · Σ_i w_i ψ_i(z) / Σ_i ψ_i(z),  ψ_i(z) = exp(−h_i (z − c_i)²)
//! ```
//!
//! with centres at the phases of equally spaced times and widths such that neighbouring Gaussians overlap
//! at 0.8.

use nalgebra::{DMatrix, DVector};

use crate::error::Error;

/// How [`StandardDmp::open_loop`] integrates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Semi-implicit Euler with internal steps of `int_dt`, the last one shortened to land on each
    /// output time (movement_primitives' `euler`).
    Euler {
        /// Internal step, seconds.
        int_dt: f64,
    },
    /// Classic fourth-order Runge–Kutta, one step per output sample. As in movement_primitives'
    /// `rk4`, the forcing term is evaluated at the phases of `t`, `t + dt/2` and `t + dt`, `t` being
    /// the end of the step, so that the trajectories compare with that library's.
    Rk4,
}

/// A standard DMP fitted to one demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct StandardDmp {
    /// Spring constant α_y.
    pub alpha_y: f64,
    /// Damper constant β_y.
    pub beta_y: f64,
    /// Decay of the canonical system α_z.
    pub alpha_z: f64,
    /// Start time t0, seconds.
    pub start_t: f64,
    /// Execution time T, seconds.
    pub execution_time: f64,
    /// Gaussian centres in phase.
    pub centers: Vec<f64>,
    /// Gaussian widths.
    pub widths: Vec<f64>,
    /// Weights, one row per dimension.
    pub weights: Vec<Vec<f64>>,
    /// Start position per dimension.
    pub start_y: Vec<f64>,
    /// Goal position per dimension.
    pub goal_y: Vec<f64>,
}

/// numpy's `gradient` with unit spacing.
fn unit_gradient(y: &[f64]) -> Vec<f64> {
    let n = y.len();
    let mut d = vec![0.0; n];
    d[0] = y[1] - y[0];
    d[n - 1] = y[n - 1] - y[n - 2];
    for k in 1..n - 1 {
        d[k] = (y[k + 1] - y[k - 1]) / 2.0;
    }
    d
}

impl StandardDmp {
    /// Fits a DMP to one demonstration: times `t` and one position column per dimension, with
    /// `n_weights` Gaussians per dimension and ridge coefficient `regularization`. As the reference does,
    /// the final velocity and acceleration are taken as zero.
    pub fn imitate(
        t: &[f64],
        columns: &[&[f64]],
        n_weights: usize,
        regularization: f64,
    ) -> Result<Self, Error> {
        let n = t.len();
        if n < 3 || columns.iter().any(|c| c.len() != n) || columns.is_empty() {
            return Err(Error::Fit(
                "a demonstration needs at least 3 samples in every column".into(),
            ));
        }
        if n_weights < 2 || !(regularization.is_finite() && regularization >= 0.0) {
            return Err(Error::Fit(
                "needs at least 2 weights and a non-negative regularization".into(),
            ));
        }
        let (alpha_y, beta_y) = (25.0, 6.25);
        let alpha_z = -(0.01f64).ln();
        let start_t = t[0];
        let execution_time = t[n - 1] - t[0];
        if !(execution_time.is_finite() && execution_time > 0.0) {
            return Err(Error::Fit("time must increase".into()));
        }
        let mut dmp = StandardDmp {
            alpha_y,
            beta_y,
            alpha_z,
            start_t,
            execution_time,
            centers: Vec::with_capacity(n_weights),
            widths: vec![0.0; n_weights],
            weights: Vec::new(),
            start_y: columns.iter().map(|c| c[0]).collect(),
            goal_y: columns.iter().map(|c| c[n - 1]).collect(),
        };
        let step = execution_time / (n_weights - 1) as f64;
        let log_overlap = -(0.8f64).ln();
        dmp.centers.push(dmp.phase(start_t));
        for i in 1..n_weights {
            dmp.centers.push(dmp.phase(i as f64 * step));
            let d = dmp.centers[i] - dmp.centers[i - 1];
            dmp.widths[i - 1] = log_overlap / (d * d);
        }
        dmp.widths[n_weights - 1] = dmp.widths[n_weights - 2];

        // Design matrix X (n_weights × n) and normal matrix X Xᵀ + λI.
        let mut x = DMatrix::<f64>::zeros(n_weights, n);
        let mut act = vec![0.0; n_weights];
        for k in 0..n {
            let z = dmp.phase(t[k]);
            dmp.activations(z, &mut act);
            for (i, a) in act.iter().enumerate() {
                x[(i, k)] = z * a;
            }
        }
        let mut a = &x * x.transpose();
        for i in 0..n_weights {
            a[(i, i)] += regularization;
        }
        let lu = a.lu();
        let dt = unit_gradient(t);
        for (d, y) in columns.iter().enumerate() {
            let mut yd: Vec<f64> = unit_gradient(y)
                .iter()
                .zip(&dt)
                .map(|(g, h)| g / h)
                .collect();
            yd[n - 1] = 0.0;
            let mut ydd: Vec<f64> = unit_gradient(&yd)
                .iter()
                .zip(&dt)
                .map(|(g, h)| g / h)
                .collect();
            ydd[n - 1] = 0.0;
            let g = dmp.goal_y[d];
            let f = DVector::from_iterator(
                n,
                (0..n).map(|k| {
                    execution_time * execution_time * ydd[k]
                        - alpha_y * (beta_y * (g - y[k]) - yd[k] * execution_time)
                }),
            );
            let w = lu
                .solve(&(&x * f))
                .ok_or_else(|| Error::Fit("the regression is singular".into()))?;
            dmp.weights.push(w.iter().copied().collect());
        }
        Ok(dmp)
    }

    /// The phase at time `t`.
    pub fn phase(&self, t: f64) -> f64 {
        (-self.alpha_z * (t - self.start_t) / self.execution_time).exp()
    }

    fn activations(&self, z: f64, out: &mut [f64]) {
        let mut sum = 0.0;
        for ((o, c), h) in out.iter_mut().zip(&self.centers).zip(&self.widths) {
            *o = (-h * (z - c) * (z - c)).exp();
            sum += *o;
        }
        for o in out.iter_mut() {
            *o /= sum;
        }
    }

    fn forcing(&self, z: f64, act: &mut [f64], out: &mut [f64]) {
        self.activations(z, act);
        for (o, w) in out.iter_mut().zip(&self.weights) {
            *o = z * w.iter().zip(act.iter()).map(|(a, b)| a * b).sum::<f64>();
        }
    }

    fn acc(&self, d: usize, y: f64, yd: f64, f: f64) -> f64 {
        let et = self.execution_time;
        (self.alpha_y * (self.beta_y * (self.goal_y[d] - y) - et * yd) + f) / (et * et)
    }

    /// Runs the DMP without feedback from the start at rest, sampling every `dt` from t0 to t0 + T.
    /// Returns the sample times and one position row per sample.
    pub fn open_loop(&self, dt: f64, integrator: Integrator) -> (Vec<f64>, Vec<Vec<f64>>) {
        let dims = self.weights.len();
        // numpy's arange(t0, t0 + T + dt, dt).
        let n = ((self.execution_time + dt) / dt).ceil() as usize;
        let times: Vec<f64> = (0..n).map(|i| self.start_t + i as f64 * dt).collect();
        let mut y = self.start_y.clone();
        let mut yd = vec![0.0; dims];
        let mut act = vec![0.0; self.centers.len()];
        let mut f = vec![0.0; dims];
        let mut out = Vec::with_capacity(n);
        out.push(y.clone());
        for i in 1..n {
            let (last, t) = (times[i - 1], times[i]);
            match integrator {
                Integrator::Euler { int_dt } => {
                    let mut ct = last;
                    while ct < t {
                        let h = if t - ct < int_dt { t - ct } else { int_dt };
                        ct += h;
                        self.forcing(self.phase(ct), &mut act, &mut f);
                        for d in 0..dims {
                            let ydd = self.acc(d, y[d], yd[d], f[d]);
                            yd[d] += h * ydd;
                            y[d] += h * yd[d];
                        }
                    }
                }
                Integrator::Rk4 => {
                    let h = t - last;
                    let half = 0.5 * h;
                    let mut fs = [vec![0.0; dims], vec![0.0; dims], vec![0.0; dims]];
                    for (slot, tt) in fs.iter_mut().zip([t, t + half, t + h]) {
                        self.forcing(self.phase(tt), &mut act, slot);
                    }
                    for d in 0..dims {
                        let (y0, v0) = (y[d], yd[d]);
                        let k0 = self.acc(d, y0, v0, fs[0][d]);
                        let c1 = v0 + half * k0;
                        let k1 = self.acc(d, y0 + half * v0, c1, fs[1][d]);
                        let c2 = v0 + half * k1;
                        let k2 = self.acc(d, y0 + half * c1, c2, fs[1][d]);
                        let c3 = v0 + h * k2;
                        let k3 = self.acc(d, y0 + h * c2, c3, fs[2][d]);
                        y[d] = y0 + h * (v0 + h / 6.0 * (k0 + k1 + k2));
                        yd[d] = v0 + h / 6.0 * (k0 + 2.0 * k1 + 2.0 * k2 + k3);
                    }
                }
            }
            out.push(y.clone());
        }
        (times, out)
    }
}
