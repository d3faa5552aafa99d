//! CMA-ES, the (μ/μ_w, λ) evolution strategy with covariance matrix adaptation, written after Hansen's
//! tutorial ("The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772, its `purecma` reference code
//! and default constants). It works in the search's normalised coordinates (each parameter's bounds
//! mapped to 0..1), asks for λ candidates per generation and is told their values in the same order.
//!
//! All randomness comes from one ChaCha8 stream seeded by the caller, and the normal samples are drawn
//! with the Box–Muller transform in the order the candidates are listed, so a seed fixes every
//! candidate of every generation, whatever evaluates them and on how many threads.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The state of one CMA-ES run.
#[derive(Debug, Clone)]
pub struct Cmaes {
    n: usize,
    lambda: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    chi_n: f64,
    mean: DVector<f64>,
    sigma: f64,
    c: DMatrix<f64>,
    b: DMatrix<f64>,
    d: DVector<f64>,
    p_sigma: DVector<f64>,
    p_c: DVector<f64>,
    generation: u32,
    rng: ChaCha8Rng,
    /// The steps `B·D·z` of the latest candidates, in the order they were asked.
    steps: Vec<DVector<f64>>,
}

impl Cmaes {
    /// A run from `start` with step size `sigma` and `lambda` candidates per generation (at least 2);
    /// `seed` fixes every sample.
    pub fn new(start: &[f64], sigma: f64, lambda: usize, seed: u64) -> Cmaes {
        let n = start.len().max(1);
        let lambda = lambda.max(2);
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let nf = n as f64;
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu =
            (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Cmaes {
            n,
            lambda,
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
            mean: DVector::from_column_slice(start),
            sigma,
            c: DMatrix::identity(n, n),
            b: DMatrix::identity(n, n),
            d: DVector::from_element(n, 1.0),
            p_sigma: DVector::zeros(n),
            p_c: DVector::zeros(n),
            generation: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            steps: Vec::new(),
        }
    }

    /// Candidates per generation.
    pub fn lambda(&self) -> usize {
        self.lambda
    }

    /// The current step size.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// The current mean.
    pub fn mean(&self) -> Vec<f64> {
        self.mean.iter().copied().collect()
    }

    /// The largest standard deviation of the search distribution along a coordinate axis: the run
    /// has converged when it is far below the resolution of the parameters.
    pub fn spread(&self) -> f64 {
        self.sigma
            * (0..self.n)
                .map(|i| self.c[(i, i)].sqrt())
                .fold(0.0, f64::max)
    }

    /// The candidates of the next generation: `mean + σ·B·D·z`, `z` standard normal.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        self.steps.clear();
        let mut out = Vec::with_capacity(self.lambda);
        for _ in 0..self.lambda {
            let z = DVector::from_iterator(self.n, (0..self.n).map(|_| normal(&mut self.rng)));
            let y = &self.b * self.d.component_mul(&z);
            out.push((&self.mean + &y * self.sigma).iter().copied().collect());
            self.steps.push(y);
        }
        out
    }

    /// Updates the distribution from the values of the latest candidates, in the order `ask` gave
    /// them (lower is better; ties keep that order).
    pub fn tell(&mut self, values: &[f64]) {
        let mut order: Vec<usize> = (0..self.steps.len().min(values.len())).collect();
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]).then(a.cmp(&b)));
        let mut y_w = DVector::zeros(self.n);
        for (w, &i) in self.weights.iter().zip(&order) {
            y_w += &self.steps[i] * *w;
        }
        self.mean += &y_w * self.sigma;
        // C^(-1/2)·y_w = B·D⁻¹·Bᵀ·y_w.
        let inv_sqrt_y = &self.b * (self.b.transpose() * &y_w).component_div(&self.d);
        self.p_sigma = &self.p_sigma * (1.0 - self.c_sigma)
            + inv_sqrt_y * (self.c_sigma * (2.0 - self.c_sigma) * self.mu_eff).sqrt();
        self.generation += 1;
        let norm = self.p_sigma.norm();
        let decay = 1.0 - (1.0 - self.c_sigma).powi(2 * self.generation as i32);
        let h_sigma = norm / decay.sqrt() / self.chi_n < 1.4 + 2.0 / (self.n as f64 + 1.0);
        let h = if h_sigma { 1.0 } else { 0.0 };
        self.p_c = &self.p_c * (1.0 - self.c_c)
            + &y_w * (h * (self.c_c * (2.0 - self.c_c) * self.mu_eff).sqrt());
        let mut rank_mu = DMatrix::zeros(self.n, self.n);
        for (w, &i) in self.weights.iter().zip(&order) {
            let y = &self.steps[i];
            rank_mu += y * y.transpose() * *w;
        }
        let keep = 1.0 - self.c_1 - self.c_mu + (1.0 - h) * self.c_1 * self.c_c * (2.0 - self.c_c);
        self.c = &self.c * keep + &self.p_c * self.p_c.transpose() * self.c_1 + rank_mu * self.c_mu;
        self.sigma *= ((self.c_sigma / self.d_sigma) * (norm / self.chi_n - 1.0)).exp();
        self.decompose();
    }

    /// `C = B·D²·Bᵀ`, with C made exactly symmetric first and eigenvalues kept positive.
    fn decompose(&mut self) {
        let sym = (&self.c + self.c.transpose()) * 0.5;
        let eigen = SymmetricEigen::new(sym.clone());
        self.c = sym;
        self.b = eigen.eigenvectors;
        self.d = eigen.eigenvalues.map(|v| v.max(1e-20).sqrt());
    }
}

/// A standard normal sample (Box–Muller; the second value of the pair is dropped so that each sample
/// takes exactly two uniforms from the stream).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    // 1 - u is in (0, 1], so the logarithm is finite.
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(f: impl Fn(&[f64]) -> f64, start: &[f64], generations: u32) -> (Vec<f64>, f64) {
        let mut es = Cmaes::new(start, 0.3, 8, 7);
        let mut best = (start.to_vec(), f(start));
        for _ in 0..generations {
            let xs = es.ask();
            let values: Vec<f64> = xs.iter().map(|x| f(x)).collect();
            for (x, v) in xs.iter().zip(&values) {
                if *v < best.1 {
                    best = (x.clone(), *v);
                }
            }
            es.tell(&values);
        }
        best
    }

    #[test]
    fn finds_the_minimum_of_a_shifted_ill_conditioned_quadratic() {
        // A valley 100 times steeper across than along, turned by 45°: CMA-ES must learn the
        // covariance to follow it.
        let f = |x: &[f64]| {
            let (a, b) = (x[0] - 0.7, x[1] - 0.2);
            let (u, v) = ((a + b) / 2f64.sqrt(), (a - b) / 2f64.sqrt());
            u * u + 100.0 * v * v
        };
        let (x, v) = run(f, &[0.1, 0.9], 120);
        assert!(v < 1e-10, "{x:?} {v}");
        assert!(
            (x[0] - 0.7).abs() < 1e-5 && (x[1] - 0.2).abs() < 1e-5,
            "{x:?}"
        );
    }

    #[test]
    fn a_seed_fixes_every_candidate() {
        let mut a = Cmaes::new(&[0.5, 0.5], 0.2, 6, 3);
        let mut b = Cmaes::new(&[0.5, 0.5], 0.2, 6, 3);
        let mut c = Cmaes::new(&[0.5, 0.5], 0.2, 6, 4);
        for _ in 0..5 {
            let (xa, xb, xc) = (a.ask(), b.ask(), c.ask());
            assert_eq!(xa, xb);
            assert_ne!(xa, xc);
            let values: Vec<f64> = xa.iter().map(|x| x[0] * x[0] + x[1]).collect();
            a.tell(&values);
            b.tell(&values);
            c.tell(&values);
        }
        assert_eq!(a.mean(), b.mean());
    }
}
