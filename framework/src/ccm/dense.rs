//! Allocation-free small dense kernels for the control step: Cholesky `W = LLᵀ` of an `n × n`
//! metric and the solve `M v = W⁻¹ v` by forward and back substitution (math.md §9, "Cost per
//! control step": one factorisation per quadrature node).

use nalgebra::DMatrix;

/// Factors the symmetric positive definite `a` into its lower Cholesky factor, in place (the
/// strict upper triangle is left untouched and never read). Returns `false` when a pivot is
/// not positive (the matrix is not positive definite).
pub fn cholesky(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

/// Solves `LLᵀ y = v` in place, with `l` from [`cholesky`].
pub fn cholesky_solve(l: &DMatrix<f64>, v: &mut [f64]) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = v[i];
        for k in 0..i {
            s -= l[(i, k)] * v[k];
        }
        v[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = v[i];
        for k in i + 1..n {
            s -= l[(k, i)] * v[k];
        }
        v[i] = s / l[(i, i)];
    }
}

/// `dst += a · src` for matrices of equal shape.
pub fn add_scaled(dst: &mut DMatrix<f64>, a: f64, src: &DMatrix<f64>) {
    for (d, s) in dst.as_mut_slice().iter_mut().zip(src.as_slice()) {
        *d += a * s;
    }
}

/// `vᵀ A v` for a square `a`.
pub fn quadratic_form(a: &DMatrix<f64>, v: &[f64]) -> f64 {
    let n = a.nrows();
    let mut total = 0.0;
    for c in 0..n {
        let mut col = 0.0;
        for r in 0..n {
            col += a[(r, c)] * v[r];
        }
        total += col * v[c];
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    #[test]
    fn solve_inverts_a_random_spd_matrix() {
        let b = DMatrix::from_fn(5, 5, |i, j| ((i * 3 + j * 7) % 5) as f64 - 2.0);
        let a = &b * b.transpose() + DMatrix::identity(5, 5);
        let mut l = a.clone();
        assert!(cholesky(&mut l));
        let rhs = DVector::from_fn(5, |i, _| i as f64 - 1.5);
        let mut y = rhs.clone();
        cholesky_solve(&l, y.as_mut_slice());
        assert!((&a * &y - &rhs).amax() < 1e-12);
        assert!((quadratic_form(&a, rhs.as_slice()) - rhs.dot(&(&a * &rhs))).abs() < 1e-12);
        let mut bad = DMatrix::identity(2, 2);
        bad[(1, 1)] = -1.0;
        assert!(!cholesky(&mut bad));
    }
}
