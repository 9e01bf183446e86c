//! `cl1.GaussianProcess`: one exact GP per output column on NumPy arrays, with the
//! scikit-learn conventions (`fit(X, y)` returns the model; `predict(X, return_std,
//! return_grad)`), fitted and bounded as `cl1 learn` does (`cl1::gp`).

use cl1::gp::{
    BoundSettings, FitSettings, GpOutput, MultiOutputGp, SupremumMethod, UniformErrorBound,
    default_memory_limit, fit_hyperparameters, format_bytes, required_bytes,
};
use cl1::kernel::lengthscales_for;
use cl1::spec::kernel_by_name;
use cl1::{Bounds, Error, Kernel};
use nalgebra::{DMatrix, DVector};
use numpy::ndarray::{Array2, Array3};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLike2, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::json;

use crate::convert::{json_value, points_by_column};
use crate::errors::{IntoPyResult, bad_argument};

/// A Gaussian process regressor: one GP per output column, each with its own
/// hyperparameters (fitted by maximising the log marginal likelihood, as `cl1 learn --fit`),
/// and Theorem 3's uniform error bound over a box (`cl1 learn --bound`).
///
/// `GaussianProcess(kernel="squared_exponential", signal_std=1.0, lengthscales=None,
/// noise_std=0.01)`: a GP with the named kernel (`squared_exponential`, `k(x, x') = σ_f² exp(−½ Σ_i
/// (x_i − x'_i)²/ℓ_i²)`, or a kernel of a loaded plugin, e.g. `matern52`), signal std
/// `σ_f`, lengthscales `ℓ` (one, or one per input; default 1) and noise std `σ` (the
/// observation noise, added to the Gram matrix's diagonal as `σ²`). With
/// `fit(optimize=True)` these are the optimiser's starting point.
#[pyclass(module = "cl1", frozen)]
pub struct GaussianProcess {
    kernel: String,
    signal_std: f64,
    lengthscales: Option<Vec<f64>>,
    noise_std: f64,
    fitted: std::sync::Mutex<Option<std::sync::Arc<Fitted>>>,
}

struct Fitted {
    gp: MultiOutputGp,
    /// `y` was 1-D: predictions are 1-D too.
    single: bool,
    /// The hyperparameters were fitted on the same data (`fit(optimize=True)`): a bound on
    /// them is not covered by Theorem 3, and `uniform_bound` says so.
    optimized: bool,
}

fn positive(name: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(bad_argument(
            name,
            format!("expected a positive number, got {v}"),
        ))
    }
}

impl GaussianProcess {
    fn kernel_for(&self, d: usize) -> cl1::Result<Box<dyn Kernel>> {
        let mut params = serde_json::Map::new();
        params.insert("signal_std".into(), json!(self.signal_std));
        if let Some(l) = &self.lengthscales {
            params.insert("lengthscales".into(), json!(lengthscales_for(Some(l), d)?));
        }
        kernel_by_name(&self.kernel, &serde_json::Value::Object(params), d)
    }

    fn with_fitted<T>(&self, f: impl FnOnce(&Fitted) -> PyResult<T>) -> PyResult<T> {
        // The lock is released before `f` runs (which may release the GIL).
        let fitted = self
            .fitted
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone();
        match fitted.as_deref() {
            Some(fitted) => f(fitted),
            None => Err(crate::errors::Cl1Error::new_err(
                "this GaussianProcess is not fitted yet: call fit(X, y) first",
            )),
        }
    }
}

/// `X` (M × d) as a `d × M` matrix, checked against `d` when given.
fn inputs(x: &PyArrayLike2<'_, f64, AllowTypeChange>, d: Option<usize>) -> PyResult<DMatrix<f64>> {
    let a = x.as_array();
    if let Some(d) = d
        && a.ncols() != d
    {
        return Err(crate::errors::to_py(Error::Dimension {
            what: "X (one column per GP input)".into(),
            expected: d,
            got: a.ncols(),
        }));
    }
    if let Some(((r, c), v)) = a.indexed_iter().find(|(_, v)| !v.is_finite()) {
        return Err(bad_argument(
            "X",
            format!("X[{r}, {c}] = {v} is not a finite number"),
        ));
    }
    Ok(points_by_column(a))
}

#[pymethods]
impl GaussianProcess {
    #[new]
    #[pyo3(signature = (kernel = "squared_exponential".to_string(), signal_std = 1.0, lengthscales = None, noise_std = 0.01))]
    fn new(
        kernel: String,
        signal_std: f64,
        lengthscales: Option<Vec<f64>>,
        noise_std: f64,
    ) -> PyResult<Self> {
        positive("signal_std", signal_std)?;
        positive("noise_std", noise_std)?;
        if let Some(l) = &lengthscales {
            if l.is_empty() {
                return Err(bad_argument(
                    "lengthscales",
                    "expected at least one lengthscale",
                ));
            }
            for v in l {
                positive("lengthscales", *v)?;
            }
        }
        Ok(GaussianProcess {
            kernel,
            signal_std,
            lengthscales,
            noise_std,
            fitted: std::sync::Mutex::new(None),
        })
    }

    /// Conditions the GP on `X` (N × d) and `y` (N,) or (N, m): one GP per column of `y`.
    /// With `optimize`, each output's hyperparameters (σ_f, ℓ and σ) maximise the log
    /// marginal likelihood by L-BFGS from `restarts` starts (the data-driven one, the given
    /// hyperparameters, then Latin-hypercube samples seeded by `seed + column`), as
    /// `cl1 learn --fit`; otherwise the given hyperparameters are kept. Fitted hyperparameters
    /// depend on these data, so a later `uniform_bound` is no longer Theorem 3's (which takes
    /// them as known): its dict says `hyperparameters_from_same_data: True`. Data whose Gram
    /// matrices would need more than half the physical memory are refused (`cl1.BadInput`)
    /// before any allocation. Returns the GP itself. The GIL is released while fitting.
    #[pyo3(signature = (x, y, optimize = true, restarts = 3, seed = 0))]
    fn fit<'py>(
        slf: Bound<'py, Self>,
        x: PyArrayLike2<'py, f64, AllowTypeChange>,
        y: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
        optimize: bool,
        restarts: usize,
        seed: u64,
    ) -> PyResult<Bound<'py, Self>> {
        let py = slf.py();
        let this = slf.get();
        let xm = inputs(&x, None)?;
        let (d, n) = xm.shape();
        let (single, ym) = targets(&y, n)?;
        if optimize && restarts == 0 {
            return Err(bad_argument("restarts", "expected at least one start"));
        }
        let m = ym.ncols();
        memory_allows(n, m, optimize)?;
        let kernel = this.kernel_for(d).py()?;
        let noise = this.noise_std;
        let gp = py
            .detach(|| {
                let outputs = (0..m)
                    .map(|i| {
                        let yi: DVector<f64> = ym.column(i).into_owned();
                        if optimize {
                            let settings = FitSettings {
                                restarts,
                                seed: seed.wrapping_add(i as u64),
                                ..FitSettings::default()
                            };
                            fit_hyperparameters(kernel.as_ref(), noise, &xm, &yi, &settings)
                                .map(|(gp, _)| gp)
                        } else {
                            GpOutput::fit(kernel.box_clone(), noise, xm.clone(), yi)
                        }
                    })
                    .collect::<cl1::Result<Vec<_>>>()?;
                MultiOutputGp::from_outputs(outputs, (0..d).collect(), d)
            })
            .py()?;
        *this.fitted.lock().unwrap_or_else(|p| p.into_inner()) =
            Some(std::sync::Arc::new(Fitted {
                gp,
                single,
                optimized: optimize,
            }));
        Ok(slf)
    }

    /// The posterior at the rows of `X` (M × d): the mean, or `(mean, std)`, or
    /// `(mean, std, grad)` with `return_grad` (std is then computed too). `mean` and `std`
    /// are (M,) for a 1-D `y`, else (M, m); `std` is the latent function's (without the
    /// observation noise, as scikit-learn's with `alpha`); `grad` is the mean's gradient,
    /// (M, d) or (M, m, d).
    #[pyo3(signature = (x, return_std = false, return_grad = false))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        x: PyArrayLike2<'py, f64, AllowTypeChange>,
        return_std: bool,
        return_grad: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.with_fitted(|f| {
            let d = f.gp.input_coordinates().len();
            let xm = inputs(&x, Some(d))?;
            let outputs = f.gp.outputs();
            let (mpts, m) = (xm.ncols(), outputs.len());
            let want_std = return_std || return_grad;
            let (mean, std, grad) = py.detach(|| {
                let mut mean = Array2::<f64>::zeros((mpts, m));
                let mut std = Array2::<f64>::zeros((mpts, m));
                let mut grad = Array3::<f64>::zeros((mpts, m, d));
                let mut g = vec![0.0; d];
                for k in 0..mpts {
                    let z: Vec<f64> = xm.column(k).iter().copied().collect();
                    for (i, o) in outputs.iter().enumerate() {
                        if return_grad {
                            mean[(k, i)] = o.mean_and_gradient(&z, &mut g);
                            for j in 0..d {
                                grad[(k, i, j)] = g[j];
                            }
                        } else {
                            mean[(k, i)] = o.mean(&z);
                        }
                        if want_std {
                            std[(k, i)] = o.variance(&z).sqrt();
                        }
                    }
                }
                (mean, std, grad)
            });
            let shape = |a: Array2<f64>| -> Bound<'py, PyAny> {
                if f.single {
                    a.column(0).to_owned().into_pyarray(py).into_any()
                } else {
                    a.into_pyarray(py).into_any()
                }
            };
            let mean = shape(mean);
            if !want_std {
                return Ok(mean);
            }
            let std = shape(std);
            if !return_grad {
                return Ok((mean, std).into_pyobject(py)?.into_any());
            }
            let grad = if f.single {
                grad.index_axis(numpy::ndarray::Axis(1), 0)
                    .to_owned()
                    .into_pyarray(py)
                    .into_any()
            } else {
                grad.into_pyarray(py).into_any()
            };
            Ok((mean, std, grad).into_pyobject(py)?.into_any())
        })
    }

    /// Theorem 3's uniform error bound over `box` (one `(lo, hi)` pair per GP input, e.g.
    /// an array of shape (d, 2)), as `cl1 learn --bound --box .. --delta ..` computes it. It
    /// holds with probability ≥ 1 − `delta` under the GP model: the target a draw from the
    /// GP prior with the hyperparameters known beforehand (the paper's Assumption 4), not a
    /// frequency over fixed targets.
    ///
    /// `method` says how the suprema of the posterior standard deviations over the box are
    /// taken:
    ///
    /// * `grid` (rigorous: a proven upper bound) — the grid maximum plus a modulus of
    ///   continuity between nodes; `points` nodes per axis, default about 20 000 nodes in all;
    /// * `branch_and_bound` (rigorous, within 1 % of the supremum) — proven cell bounds;
    ///   `points` cells at most, default 200 000;
    /// * `sampled` (not rigorous: a lower estimate of the supremum, × 1.02) — the maximum of
    ///   `points` uniform samples (default 10 000, seeded by `seed`) refined by local ascent;
    /// * `prior` (rigorous, data-free) — the prior's standard deviations, `σ_f` and `σ_f/ℓ_j`.
    ///
    /// `lipschitz` is a known Lipschitz constant of the target (otherwise Theorem 3.2's
    /// probabilistic one). Returns the `B.json` dict `cl1 learn --bound-out` writes: `value`
    /// (Δ_(h−ν)), `gradient` (Δ_∂(h−ν)), `method`, `rigorous` (the suprema are proven,
    /// given the hyperparameters — no more), `hyperparameters_from_same_data` (True after
    /// `fit(optimize=True)`: the hyperparameters were fitted on the data the bound is
    /// conditioned on, which Theorem 3 does not cover, so the bound is then not Theorem 3's
    /// even when `rigorous` is True), `probability` (what 1 − `delta` is over), `delta`,
    /// `tau`, `box` and per output its suprema and constants.
    #[pyo3(signature = (r#box, delta = 0.01, lipschitz = None, method = "grid", points = None, seed = 0))]
    #[allow(clippy::too_many_arguments)]
    fn uniform_bound<'py>(
        &self,
        py: Python<'py>,
        r#box: PyArrayLike2<'py, f64, AllowTypeChange>,
        delta: f64,
        lipschitz: Option<f64>,
        method: &str,
        points: Option<usize>,
        seed: u64,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.with_fitted(|f| {
            let d = f.gp.input_coordinates().len();
            let b = r#box.as_array();
            if b.dim() != (d, 2) {
                return Err(bad_argument(
                    "box",
                    format!(
                        "expected {d} intervals (lo, hi), one per GP input (shape ({d}, 2)), got shape {:?}",
                        b.shape()
                    ),
                ));
            }
            let (mut lo, mut hi) = (Vec::new(), Vec::new());
            for i in 0..d {
                let (a, c) = (b[(i, 0)], b[(i, 1)]);
                if !(a.is_finite() && c.is_finite() && a < c) {
                    return Err(bad_argument(
                        "box",
                        format!("interval {} ({a}, {c}): expected finite lo < hi", i + 1),
                    ));
                }
                lo.push(a);
                hi.push(c);
            }
            let domain = Bounds::from_slices(&lo, &hi).py()?;
            let mut settings = BoundSettings::with_delta(delta);
            settings.lipschitz = lipschitz;
            settings.validate().py()?;
            let method = match method {
                "grid" => SupremumMethod::Grid {
                    points_per_axis: points
                        .unwrap_or_else(|| (20_000f64.powf(1.0 / d as f64).floor() as usize).max(2)),
                },
                "sampled" => SupremumMethod::Sampled {
                    samples: points.unwrap_or(10_000),
                    seed,
                },
                "prior" => SupremumMethod::Prior,
                "branch_and_bound" => SupremumMethod::BranchAndBound {
                    rel_tol: 0.01,
                    max_cells: points.unwrap_or(200_000),
                },
                other => {
                    return Err(bad_argument(
                        "method",
                        format!(
                            "expected grid, branch_and_bound, sampled or prior, got `{other}`"
                        ),
                    ));
                }
            };
            let report = py
                .detach(|| {
                    let bound = UniformErrorBound::new(&f.gp, domain, settings)?;
                    let report = bound.supremum(&method)?;
                    report.check_finite()?;
                    Ok(report)
                })
                .py()?;
            json_value(py, &report.to_json(f.optimized))
        })
    }

    /// The fitted hyperparameters, one dict per output: `kernel`, `signal_std`,
    /// `lengthscales`, `noise_std`, `log_marginal_likelihood`, `data_points`, `jitter` (as
    /// `cl1 learn --hyper-out` writes them).
    #[getter]
    fn hyperparameters_<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.with_fitted(|f| {
            f.gp.outputs()
                .iter()
                .map(|o| {
                    let theta = o.kernel().log_hyperparameters();
                    let d = PyDict::new(py);
                    d.set_item("kernel", o.kernel().name())?;
                    d.set_item("signal_std", theta[0].exp())?;
                    d.set_item(
                        "lengthscales",
                        theta.iter().skip(1).map(|t| t.exp()).collect::<Vec<_>>(),
                    )?;
                    d.set_item("noise_std", o.noise_std())?;
                    d.set_item("log_marginal_likelihood", o.log_marginal_likelihood())?;
                    d.set_item("data_points", o.len())?;
                    d.set_item("jitter", o.status().jitter)?;
                    Ok(d)
                })
                .collect()
        })
    }

    /// The log marginal likelihood of each output (a float for a 1-D `y`).
    #[getter]
    fn log_marginal_likelihood_<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.with_fitted(|f| {
            let v: Vec<f64> =
                f.gp.outputs()
                    .iter()
                    .map(|o| o.log_marginal_likelihood())
                    .collect();
            if f.single {
                Ok(v[0].into_pyobject(py)?.into_any())
            } else {
                Ok(v.into_pyobject(py)?.into_any())
            }
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "GaussianProcess(kernel={:?}, signal_std={}, lengthscales={:?}, noise_std={})",
            self.kernel, self.signal_std, self.lengthscales, self.noise_std
        )
    }
}

/// `y` as an N × m matrix (one column per output), and whether it was 1-D: refused unless it
/// has one row per row of `X`, at least one column and only finite values.
fn targets(
    y: &PyArrayLikeDyn<'_, f64, AllowTypeChange>,
    n: usize,
) -> PyResult<(bool, DMatrix<f64>)> {
    let ya = y.as_array();
    let (single, ym) = match ya.ndim() {
        1 => (
            true,
            DMatrix::from_iterator(ya.len(), 1, ya.iter().copied()),
        ),
        2 => {
            let (r, c) = (y.shape()[0], y.shape()[1]);
            (false, DMatrix::from_fn(r, c, |i, j| ya[[i, j]]))
        }
        k => {
            return Err(bad_argument(
                "y",
                format!("expected a 1-D or 2-D array, got {k} dimensions"),
            ));
        }
    };
    if ym.nrows() != n {
        return Err(crate::errors::to_py(Error::Dimension {
            what: "y (one row per row of X)".into(),
            expected: n,
            got: ym.nrows(),
        }));
    }
    if ym.ncols() == 0 {
        return Err(bad_argument("y", "expected at least one output column"));
    }
    if let Some(v) = ym.iter().find(|v| !v.is_finite()) {
        return Err(bad_argument("y", format!("{v} is not a finite number")));
    }
    Ok((single, ym))
}

/// Refuses (`cl1.BadInput`) `n` rows whose Gram matrices for `m` outputs would need more
/// than the memory limit, before anything is allocated.
fn memory_allows(n: usize, m: usize, optimize: bool) -> PyResult<()> {
    let (limit, origin) = default_memory_limit();
    let need = required_bytes(n, m, optimize);
    if need > limit {
        return Err(bad_argument(
            "X",
            format!(
                "{n} rows need {} for the exact GP, more than the limit of {} ({origin}); use fewer rows",
                format_bytes(need),
                format_bytes(limit)
            ),
        ));
    }
    Ok(())
}
