//! Central finite differences: the default Jacobians of user systems, and the oracle every
//! analytic derivative in the crate is tested against.
//!
//! `∂g/∂x_j ≈ (g(x + h_j e_j) − g(x − h_j e_j)) / (2 h_j)` with `h_j = ε^{1/3} max(1, |x_j|)`,
//! the step that balances truncation (`O(h²)`) against round-off (`O(ε/h)`).

use nalgebra::{DMatrix, DVector};

/// Relative step of the central difference: the cube root of machine epsilon.
pub const CENTRAL_STEP: f64 = 6.055_454_452_393_343e-6;

/// Writes the `rows × x.len()` Jacobian of `g` at `x` into `out`, where `g(x, y)` writes a
/// vector of length `rows` into `y`. Allocates two work vectors; not for hot loops.
pub fn central_jacobian(
    rows: usize,
    x: &DVector<f64>,
    out: &mut DMatrix<f64>,
    mut g: impl FnMut(&DVector<f64>, &mut DVector<f64>),
) {
    let n = x.len();
    out.resize_mut(rows, n, 0.0);
    let mut xp = x.clone();
    let mut yp = DVector::zeros(rows);
    let mut ym = DVector::zeros(rows);
    for j in 0..n {
        let h = CENTRAL_STEP * x[j].abs().max(1.0);
        xp[j] = x[j] + h;
        g(&xp, &mut yp);
        xp[j] = x[j] - h;
        g(&xp, &mut ym);
        xp[j] = x[j];
        for i in 0..rows {
            out[(i, j)] = (yp[i] - ym[i]) / (2.0 * h);
        }
    }
}

/// Central-difference derivative of a matrix-valued `g` along coordinate `k` of `x`:
/// `∂G/∂x_k`, with `G` of shape `rows × cols`.
pub fn central_matrix_derivative(
    rows: usize,
    cols: usize,
    x: &DVector<f64>,
    k: usize,
    out: &mut DMatrix<f64>,
    mut g: impl FnMut(&DVector<f64>, &mut DMatrix<f64>),
) {
    out.resize_mut(rows, cols, 0.0);
    let mut xp = x.clone();
    let mut gp = DMatrix::zeros(rows, cols);
    let mut gm = DMatrix::zeros(rows, cols);
    let h = CENTRAL_STEP * x[k].abs().max(1.0);
    xp[k] = x[k] + h;
    g(&xp, &mut gp);
    xp[k] = x[k] - h;
    g(&xp, &mut gm);
    *out = (gp - gm) / (2.0 * h);
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn jacobian_of_a_polynomial_map_matches_the_analytic_one() {
        // g(x) = (x0² x1, sin x1 + x0), J = [[2 x0 x1, x0²], [1, cos x1]].
        let x = DVector::from_vec(vec![1.3, -0.7]);
        let mut j = DMatrix::zeros(0, 0);
        central_jacobian(2, &x, &mut j, |x, y| {
            y[0] = x[0] * x[0] * x[1];
            y[1] = x[1].sin() + x[0];
        });
        let exact = DMatrix::from_row_slice(2, 2, &[2.0 * 1.3 * -0.7, 1.69, 1.0, (-0.7f64).cos()]);
        assert_relative_eq!(j, exact, epsilon = 1e-8);
    }
}
