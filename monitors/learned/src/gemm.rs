//! The three matrix products of the trainer and the Rust forward pass, on `matrixmultiply::sgemm`.
//!
//! `matrixmultiply` is single-threaded here (its `threading` feature is off), and for one machine its
//! kernel and the order of its sums are fixed by the shapes alone, so the same inputs give the same
//! bits: the ground of the trainer's determinism. The unsafe call is confined to [`sgemm`], which
//! checks every index the product will touch before making it.

/// A row-major matrix view for the products: `rows × cols`, `data.len() >= rows * cols`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct View<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
}

/// `c = a · bᵀ + beta · c` with `a` `m × k`, `b` `n × k`, `c` `m × n` (a dense layer's forward
/// product: inputs times the `[out, in]` weight, transposed).
pub(crate) fn a_bt(a: View<'_>, b: View<'_>, beta: f32, c: &mut [f32]) {
    assert_eq!(a.cols, b.cols, "inner dimensions differ");
    let (m, k, n) = (a.rows, a.cols, b.rows);
    sgemm(m, k, n, (a.data, k, 1), (b.data, 1, k), beta, (c, n, 1));
}

/// `c = aᵀ · b + beta · c` with `a` `k × m`, `b` `k × n`, `c` `m × n` (a weight gradient: the
/// output deltas, transposed, times the layer's inputs, summed over the batch).
pub(crate) fn at_b(a: View<'_>, b: View<'_>, beta: f32, c: &mut [f32]) {
    assert_eq!(a.rows, b.rows, "inner dimensions differ");
    let (m, k, n) = (a.cols, a.rows, b.cols);
    sgemm(m, k, n, (a.data, 1, m), (b.data, n, 1), beta, (c, n, 1));
}

/// `c = a · b + beta · c` with `a` `m × k`, `b` `k × n`, `c` `m × n` (the gradient that flows back
/// through a layer: the output deltas times the `[out, in]` weight).
pub(crate) fn a_b(a: View<'_>, b: View<'_>, beta: f32, c: &mut [f32]) {
    assert_eq!(a.cols, b.rows, "inner dimensions differ");
    let (m, k, n) = (a.rows, a.cols, b.cols);
    sgemm(m, k, n, (a.data, k, 1), (b.data, n, 1), beta, (c, n, 1));
}

/// The last index a strided `rows × cols` matrix touches, plus one (0 for an empty one).
fn extent(rows: usize, cols: usize, rs: usize, cs: usize) -> usize {
    if rows == 0 || cols == 0 {
        0
    } else {
        (rows - 1) * rs + (cols - 1) * cs + 1
    }
}

/// `C ← A·B + β·C` over strided slices `(data, row stride, column stride)`. Panics (a bug of this
/// crate, never of a user's input: every caller sizes its buffers from the network's own shapes) if
/// a slice is shorter than its matrix.
fn sgemm(
    m: usize,
    k: usize,
    n: usize,
    a: (&[f32], usize, usize),
    b: (&[f32], usize, usize),
    beta: f32,
    c: (&mut [f32], usize, usize),
) {
    assert!(
        extent(m, k, a.1, a.2) <= a.0.len(),
        "A is shorter than its shape"
    );
    assert!(
        extent(k, n, b.1, b.2) <= b.0.len(),
        "B is shorter than its shape"
    );
    assert!(
        extent(m, n, c.1, c.2) <= c.0.len(),
        "C is shorter than its shape"
    );
    if m == 0 || n == 0 {
        return;
    }
    // The strides are below the slice lengths, so they fit an isize.
    let s = |x: usize| x as isize;
    #[expect(
        unsafe_code,
        reason = "matrixmultiply's only interface is a raw-pointer GEMM; the bounds are checked above"
    )]
    // SAFETY: the asserts above prove that every element A, B and C the product reads or writes
    // (index (i, j) at i·rs + j·cs, below the extent) lies inside its slice; C is borrowed mutably and
    // so aliases neither A nor B, and its strides (n, 1) with n ≥ 1 never map two elements to one
    // place. With k == 0 sgemm only scales C by β, which it may read since it is initialised.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.0.as_ptr(),
            s(a.1),
            s(a.2),
            b.0.as_ptr(),
            s(b.1),
            s(b.2),
            beta,
            c.0.as_mut_ptr(),
            s(c.1),
            s(c.2),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(
        m: usize,
        k: usize,
        n: usize,
        a: impl Fn(usize, usize) -> f32,
        b: impl Fn(usize, usize) -> f32,
    ) -> Vec<f32> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|p| a(i, p) * b(p, j)).sum();
            }
        }
        c
    }

    #[test]
    fn the_three_products_match_a_naive_product() {
        let (m, k, n) = (5, 7, 3);
        let x: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let w: Vec<f32> = (0..n * k).map(|i| (i as f32 * 0.11).cos()).collect();
        let mut c = vec![0.0; m * n];
        a_bt(
            View {
                data: &x,
                rows: m,
                cols: k,
            },
            View {
                data: &w,
                rows: n,
                cols: k,
            },
            0.0,
            &mut c,
        );
        let want = naive(m, k, n, |i, p| x[i * k + p], |p, j| w[j * k + p]);
        for (g, w) in c.iter().zip(&want) {
            assert!((g - w).abs() < 1e-5);
        }
        // xᵀ · y with x m × k as k' × m' = 5 × 7, y 5 × 3 → 7 × 3
        let y: Vec<f32> = (0..m * n).map(|i| i as f32 * 0.5 - 2.0).collect();
        let mut d = vec![0.0; k * n];
        at_b(
            View {
                data: &x,
                rows: m,
                cols: k,
            },
            View {
                data: &y,
                rows: m,
                cols: n,
            },
            0.0,
            &mut d,
        );
        let want = naive(k, m, n, |i, p| x[p * k + i], |p, j| y[p * n + j]);
        for (g, w) in d.iter().zip(&want) {
            assert!((g - w).abs() < 1e-4);
        }
        // y · wᵀ-shaped: y 5 × 3 times w as 3 × 7
        let mut e = vec![1.0; m * k];
        a_b(
            View {
                data: &y,
                rows: m,
                cols: n,
            },
            View {
                data: &w,
                rows: n,
                cols: k,
            },
            1.0,
            &mut e,
        );
        let want = naive(m, n, k, |i, p| y[i * n + p], |p, j| w[p * k + j]);
        for (g, w) in e.iter().zip(&want) {
            assert!((g - (w + 1.0)).abs() < 1e-4);
        }
    }
}
