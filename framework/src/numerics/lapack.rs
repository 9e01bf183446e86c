//! BLAS/LAPACK from the system's OpenBLAS: blocked dense factorisations for the GP (Cholesky
//! of the `N × N` Gram matrix) and the BLAS/LAPACK that Clarabel's PSD cones call.
//!
//! Debian's `libopenblas.so` exports both BLAS and LAPACK symbols (`dgemm_`, `dpotrf_`, …);
//! linking it here serves the `blas`/`lapack` extern declarations and Clarabel alike
//! (apt: `libopenblas-dev`).

#[link(name = "openblas")]
unsafe extern "C" {
    fn openblas_set_num_threads(threads: i32);
    fn openblas_get_num_threads() -> i32;
}

use std::sync::Once;

use nalgebra::DMatrix;

static THREADS: Once = Once::new();

/// OpenBLAS runs single-threaded in cl1 unless the user asks otherwise with
/// `OPENBLAS_NUM_THREADS` (or `OMP_NUM_THREADS`): parallelism comes from the callers (rayon
/// over restarts, batches and Monte Carlo runs), and OpenBLAS's own threads, spinning while
/// they wait for each other, slow a fit down many times on a busy machine. Called (once per
/// process; an atomic load afterwards) by every routine here and before Clarabel's SDP solves.
pub fn single_threaded_unless_asked() {
    THREADS.call_once(|| {
        let asked = ["OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"]
            .iter()
            .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()));
        if !asked {
            // SAFETY: a plain setter of OpenBLAS's thread count, called before any BLAS work of
            // this process that goes through cl1 (Once).
            unsafe { openblas_set_num_threads(1) };
        }
    });
}

/// OpenBLAS's current thread count.
pub fn blas_threads() -> usize {
    // SAFETY: a plain getter.
    let n = unsafe { openblas_get_num_threads() };
    n.max(1) as usize
}

/// In-place lower Cholesky factorisation `A = LLᵀ` of a symmetric matrix (LAPACK `dpotrf`,
/// blocked). Only the lower triangle is read; on success it holds `L` and the strict upper
/// triangle is zeroed. Returns `Err(k)` when the leading minor of order `k` is not positive
/// definite.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), usize> {
    single_threaded_unless_asked();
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

fn order(n: usize) -> i32 {
    i32::try_from(n).expect("matrix order fits in i32")
}

/// Solves `L X = B` in place (`B ← L⁻¹B`) for lower-triangular `L` (`n × n`) and `B`
/// (`n × k`), BLAS `dtrsm`.
pub fn solve_lower_in_place(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    triangular_solve(l, b, b'N');
}

/// Solves `Lᵀ X = B` in place (`B ← L⁻ᵀB`), BLAS `dtrsm`.
pub fn solve_lower_transpose_in_place(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    triangular_solve(l, b, b'T');
}

fn triangular_solve(l: &DMatrix<f64>, b: &mut DMatrix<f64>, trans: u8) {
    single_threaded_unless_asked();
    let n = l.nrows();
    assert!(
        l.ncols() == n && b.nrows() == n,
        "triangular solve: shapes {}x{} and {}x{}",
        n,
        l.ncols(),
        b.nrows(),
        b.ncols()
    );
    if n == 0 || b.ncols() == 0 {
        return;
    }
    let (n32, k32) = (order(n), order(b.ncols()));
    // SAFETY: `l` is a contiguous column-major n×n buffer (lda = n) and `b` an n×k one
    // (ldb = n), as dtrsm requires; dtrsm only reads `l` and overwrites `b`.
    unsafe {
        blas::dtrsm(
            b'L',
            b'L',
            trans,
            b'N',
            n32,
            k32,
            1.0,
            l.as_slice(),
            n32,
            b.as_mut_slice(),
            n32,
        )
    };
}

/// Solves `L x = b` in place for one vector (BLAS `dtrsv`).
pub fn solve_lower_vector_in_place(l: &DMatrix<f64>, x: &mut [f64]) {
    triangular_vector_solve(l, x, b'N');
}

/// Solves `Lᵀ x = b` in place for one vector (BLAS `dtrsv`).
pub fn solve_lower_transpose_vector_in_place(l: &DMatrix<f64>, x: &mut [f64]) {
    triangular_vector_solve(l, x, b'T');
}

fn triangular_vector_solve(l: &DMatrix<f64>, x: &mut [f64], trans: u8) {
    single_threaded_unless_asked();
    let n = l.nrows();
    assert!(
        l.ncols() == n && x.len() == n,
        "triangular solve: shapes {n}x{} and {}",
        l.ncols(),
        x.len()
    );
    if n == 0 {
        return;
    }
    let n32 = order(n);
    // SAFETY: `l` is a contiguous column-major n×n buffer (lda = n), `x` has n entries with
    // unit stride; dtrsv only reads `l` and overwrites `x`.
    unsafe { blas::dtrsv(b'L', trans, b'N', n32, l.as_slice(), n32, x, 1) };
}

/// `(LLᵀ)⁻¹` from the Cholesky factor `L` (LAPACK `dpotri`), symmetric.
pub fn cholesky_inverse(l: &DMatrix<f64>) -> DMatrix<f64> {
    single_threaded_unless_asked();
    let n = l.nrows();
    let mut inv = l.clone();
    if n == 0 {
        return inv;
    }
    let n32 = order(n);
    let mut info = 0i32;
    // SAFETY: `inv` is a contiguous column-major n×n buffer holding a lower Cholesky factor
    // with a positive diagonal, which dpotri overwrites with the lower triangle of the inverse.
    unsafe { lapack::dpotri(b'L', n32, inv.as_mut_slice(), n32, &mut info) };
    assert_eq!(info, 0, "dpotri on a valid Cholesky factor");
    for j in 1..n {
        for i in 0..j {
            inv[(i, j)] = inv[(j, i)];
        }
    }
    inv
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn openblas_is_single_threaded_unless_the_environment_asks() {
        let mut a = DMatrix::from_row_slice(2, 2, &[4.0, 1.0, 1.0, 3.0]);
        cholesky_in_place(&mut a).unwrap();
        let asked = std::env::var("OPENBLAS_NUM_THREADS")
            .ok()
            .or_else(|| std::env::var("OMP_NUM_THREADS").ok())
            .and_then(|v| v.parse::<usize>().ok());
        match asked {
            None => assert_eq!(blas_threads(), 1),
            // OpenBLAS caps a request at the cores it was built for.
            Some(n) => assert!(blas_threads() <= n.max(1)),
        }
    }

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

    #[test]
    fn triangular_solves_and_inverse_agree_with_dense_algebra() {
        let b = DMatrix::from_fn(5, 5, |i, j| {
            ((i * 3 + j * 5) % 7) as f64 - 3.0 + if i == j { 8.0 } else { 0.0 }
        });
        let a = &b * b.transpose();
        let mut l = a.clone();
        cholesky_in_place(&mut l).unwrap();
        let rhs = DMatrix::from_fn(5, 2, |i, j| (i + 2 * j) as f64 - 1.5);
        let mut x = rhs.clone();
        solve_lower_in_place(&l, &mut x);
        assert!((&l * &x - &rhs).amax() < 1e-12);
        let mut y = rhs.clone();
        solve_lower_transpose_in_place(&l, &mut y);
        assert!((l.transpose() * &y - &rhs).amax() < 1e-12);
        let mut v = rhs.column(0).iter().copied().collect::<Vec<_>>();
        solve_lower_vector_in_place(&l, &mut v);
        assert!((0..5).all(|i| (v[i] - x[(i, 0)]).abs() < 1e-12));
        let mut w = rhs.column(1).iter().copied().collect::<Vec<_>>();
        solve_lower_transpose_vector_in_place(&l, &mut w);
        assert!((0..5).all(|i| (w[i] - y[(i, 1)]).abs() < 1e-12));
        let inv = cholesky_inverse(&l);
        assert!((&inv * &a - DMatrix::identity(5, 5)).amax() < 1e-10);
    }
}
