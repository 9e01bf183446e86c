//! BLAS/LAPACK from the system's OpenBLAS: blocked dense factorisations for the GP (Cholesky
//! of the `N × N` Gram matrix) and the BLAS/LAPACK that Clarabel's PSD cones call.
//!
//! Debian's `libopenblas.so` exports both BLAS and LAPACK symbols (`dgemm_`, `dpotrf_`, …);
//! linking it here serves the `blas`/`lapack` extern declarations and Clarabel alike
//! (apt: `libopenblas-dev`).

#[link(name = "openblas")]
unsafe extern "C" {}

use nalgebra::DMatrix;

/// In-place lower Cholesky factorisation `A = LLᵀ` of a symmetric matrix (LAPACK `dpotrf`,
/// blocked). Only the lower triangle is read; on success it holds `L` and the strict upper
/// triangle is zeroed. Returns `Err(k)` when the leading minor of order `k` is not positive
/// definite.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), usize> {
    let n = a.nrows();
    assert_eq!(n, a.ncols(), "cholesky_in_place needs a square matrix");
    if n == 0 {
        return Ok(());
    }
    let mut info = 0i32;
    let n32 = i32::try_from(n).expect("matrix order fits in i32");
    // SAFETY: `a` is a contiguous column-major n×n buffer with leading dimension n, which is
    // exactly what dpotrf reads and writes; `info` is a valid out-pointer.
    unsafe { lapack::dpotrf(b'L', n32, a.as_mut_slice(), n32, &mut info) };
    if info != 0 {
        return Err(info.unsigned_abs() as usize);
    }
    for j in 1..n {
        for i in 0..j {
            a[(i, j)] = 0.0;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_matches_nalgebra_and_reports_indefinite_minors() {
        let b = DMatrix::from_fn(6, 6, |i, j| {
            ((i * 7 + j * 3) % 5) as f64 - 2.0 + if i == j { 6.0 } else { 0.0 }
        });
        let a = &b * b.transpose();
        let mut l = a.clone();
        cholesky_in_place(&mut l).unwrap();
        let reference = a.clone().cholesky().unwrap().l();
        assert!((&l - reference).amax() < 1e-10);
        assert!((&l * l.transpose() - &a).amax() < 1e-9);
        let mut bad = DMatrix::identity(3, 3);
        bad[(1, 1)] = -1.0;
        assert_eq!(cholesky_in_place(&mut bad), Err(2));
    }
}
