//! The searched parameters: each with bounds and a resolution, mapped to the unit interval for the
//! optimiser and back.

use serde::{Deserialize, Serialize};

/// One searched parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dim {
    /// Its name (`phi_x`).
    pub name: String,
    /// Smallest value searched.
    pub lo: f64,
    /// Largest value searched.
    pub hi: f64,
    /// Decimal places kept: a candidate is rounded to them before it is tried, so that the value
    /// written to a file is exactly the one that was measured.
    pub decimals: u32,
}

impl Dim {
    /// The value at `y` of the unit interval, clamped into the bounds and rounded.
    pub fn value(&self, y: f64) -> f64 {
        let x = self.lo + y.clamp(0.0, 1.0) * (self.hi - self.lo);
        let scale = 10f64.powi(self.decimals as i32);
        // Dividing an integer by the power of ten gives the double nearest the decimal, which prints
        // as that decimal.
        ((x * scale).round() / scale).clamp(self.lo, self.hi)
    }

    /// Where `x` lies in the unit interval (clamped).
    pub fn unit(&self, x: f64) -> f64 {
        if self.hi > self.lo {
            ((x - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// The value as an integer number of its resolution steps: the key under which a tried value
    /// is remembered.
    pub fn steps(&self, x: f64) -> i64 {
        (x * 10f64.powi(self.decimals as i32)).round() as i64
    }
}

/// The values at `y` (one per dimension), and the squared distance by which `y` lies outside the unit
/// box: the optimiser is penalised by it, so that it comes back inside rather than piling up on
/// the bounds.
pub fn values(dims: &[Dim], y: &[f64]) -> (Vec<f64>, f64) {
    let x = dims.iter().zip(y).map(|(d, &y)| d.value(y)).collect();
    let outside = y.iter().map(|&y| (y - y.clamp(0.0, 1.0)).powi(2)).sum();
    (x, outside)
}

/// Point `index` (from 1) of the Halton sequence in `dims` dimensions: well-spread, deterministic
/// start points for restarts beyond those the caller names.
pub fn halton(index: u64, dims: usize) -> Vec<f64> {
    const PRIMES: [u64; 8] = [2, 3, 5, 7, 11, 13, 17, 19];
    (0..dims)
        .map(|d| {
            let base = PRIMES[d % PRIMES.len()];
            let (mut f, mut r, mut i) = (1.0, 0.0, index);
            while i > 0 {
                f /= base as f64;
                r += f * (i % base) as f64;
                i /= base;
            }
            r
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_are_clamped_rounded_and_exact_decimals() {
        let d = Dim {
            name: "phi_x".into(),
            lo: 0.0,
            hi: 6.0,
            decimals: 3,
        };
        assert_eq!(d.value(-0.5), 0.0);
        assert_eq!(d.value(1.5), 6.0);
        let v = d.value(0.2057);
        assert_eq!(v, 1.234);
        assert_eq!(v.to_string(), "1.234");
        assert_eq!(d.steps(v), 1234);
        let (_, outside) = values(&[d.clone(), d], &[1.5, 0.5]);
        assert!((outside - 0.25).abs() < 1e-12);
    }

    #[test]
    fn halton_points_are_the_known_ones() {
        assert_eq!(halton(1, 2), vec![0.5, 1.0 / 3.0]);
        assert_eq!(halton(2, 2), vec![0.25, 2.0 / 3.0]);
        assert_eq!(halton(3, 2), vec![0.75, 1.0 / 9.0]);
    }
}
