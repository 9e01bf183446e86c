//! `cl1.Metric`: a control contraction metric `W(x)` (`cl1::ccm::Metric`), synthesised by
//! the SDP of theory.md §4.3 (`cl1 metric synth`) or loaded from its JSON file, evaluated
//! on NumPy arrays (`cl1 metric eval`) and verified (`cl1 metric verify`).

use std::path::PathBuf;
use std::sync::Arc;

use cl1::Error;
use cl1::ccm::{SynthesisPreset, SynthesisStatus, VerifySettings, metric_for_world, verify};
use cl1::spec::{system_by_name, system_of_metric};
use cl1::system::ControlAffineSystem;
use nalgebra::DVector;
use numpy::ndarray::{Array3, Array4};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::convert::{json_value, serialized};
use crate::errors::{Cl1Error, IntoPyResult, bad_argument, to_py};
use crate::world::World;

/// The most grid points `verify` checks (as `cl1 metric verify`).
const MAX_VERIFY_POINTS: f64 = 1e7;

/// A contraction metric `W(x)` of a system, with the synthesis record it was made with.
#[pyclass(module = "cl1", frozen)]
pub struct Metric {
    metric: cl1::Metric,
    system: Arc<dyn ControlAffineSystem>,
    /// The synthesis record (`metric.json`'s `synthesis`), when known.
    synthesis: Option<serde_json::Value>,
}

#[pymethods]
impl Metric {
    /// Synthesises a metric by the SDP (`cl1 metric synth --system NAME`). `system` is a
    /// registered system's name (a built-in, or one of a loaded plugin), synthesised with
    /// its preset basis and box and the given contraction rate `lambda_`, C1 margin
    /// `epsilon`, samples per basis coordinate `samples` and condition-number cap; or a
    /// `World`, whose `[metric]` section says how (its file, or its synthesis settings; the
    /// other arguments must then be left out). An SDP that does not solve raises
    /// `cl1.Cl1Error` naming its status. The GIL is released while it runs.
    #[staticmethod]
    #[pyo3(signature = (system, lambda_ = None, epsilon = None, samples = None, condition_cap = None))]
    fn synthesize(
        py: Python<'_>,
        system: &Bound<'_, PyAny>,
        lambda_: Option<f64>,
        epsilon: Option<f64>,
        samples: Option<usize>,
        condition_cap: Option<f64>,
    ) -> PyResult<Self> {
        if let Ok(world) = system.cast::<World>() {
            if lambda_.is_some()
                || epsilon.is_some()
                || samples.is_some()
                || condition_cap.is_some()
            {
                return Err(bad_argument(
                    "system",
                    "a World's [metric] section sets the synthesis: leave lambda_, epsilon, samples and condition_cap out",
                ));
            }
            return Self::of_world(py, world.get());
        }
        let name: String = system
            .extract()
            .map_err(|_| bad_argument("system", "expected a system name (str) or a cl1.World"))?;
        for (arg, v) in [
            ("lambda_", lambda_),
            ("epsilon", epsilon),
            ("condition_cap", condition_cap),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return Err(bad_argument(
                    arg,
                    format!("expected a positive number, got {v}"),
                ));
            }
        }
        let result = py.detach(|| -> cl1::Result<_> {
            let system = system_by_name(&name)?;
            let mut preset = SynthesisPreset::for_system(system.as_ref())?;
            if let Some(n) = samples {
                preset = preset.with_samples(n);
            }
            if let Some(l) = lambda_ {
                preset.settings.lambda = l;
            }
            if let Some(e) = epsilon {
                preset.settings.epsilon = e;
            }
            preset.settings.condition_cap = condition_cap;
            let s = preset.synthesize(system.as_ref())?;
            Ok((s, system))
        });
        let (s, system) = result.py()?;
        match (s.status, s.metric.clone()) {
            (SynthesisStatus::Solved, Some(metric)) => Ok(Metric {
                metric,
                system,
                synthesis: Some(s.record()),
            }),
            _ => Err(Cl1Error::new_err(format!(
                "no metric: the SDP did not solve at λ = {}: {:?} ({})",
                s.settings.lambda, s.status, s.solver_status
            ))),
        }
    }

    /// Reads a metric file (`cl1 metric synth --out`, `worlds/metrics/*.json`). A
    /// malformed file, or one naming an unknown system, raises `cl1.BadInput`.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let (metric, file, system) = py
            .detach(|| {
                let (metric, file) = cl1::Metric::load(&path)?;
                let system = system_of_metric(&metric, &path)?;
                Ok((metric, file, system))
            })
            .py()?;
        Ok(Metric {
            metric,
            system,
            synthesis: file.synthesis,
        })
    }

    /// Writes the metric file (atomically), with its synthesis record.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| self.metric.save(&path, self.synthesis.clone()))
            .py()
    }

    /// `W(x)` and `∂W/∂x` at the rows of `states` (M × n): returns `(W, dW)` with `W` of
    /// shape (M, n, n) and `dW` of shape (M, n, n, n), `dW[s, k] = ∂W/∂x_k` at state `s`
    /// (the columns `W_r_c` and `dW_r_c_dx_k` of `cl1 metric eval`). A single state (n,)
    /// gives (n, n) and (n, n, n).
    fn eval<'py>(
        &self,
        py: Python<'py>,
        states: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let n = self.metric.state_dim();
        let a = states.as_array();
        let single = a.ndim() == 1;
        let shape = states.shape().to_vec();
        let ok = match shape.as_slice() {
            [k] => *k == n,
            [_, k] => *k == n,
            _ => false,
        };
        if !ok {
            return Err(to_py(Error::setting(
                "states",
                format!("expected an array of shape (M, {n}) or ({n},), got {shape:?}"),
            )));
        }
        if let Some(v) = a.iter().find(|v| !v.is_finite()) {
            return Err(bad_argument(
                "states",
                format!("{v} is not a finite number"),
            ));
        }
        let rows: Vec<DVector<f64>> = if single {
            vec![DVector::from_iterator(n, a.iter().copied())]
        } else {
            (0..shape[0])
                .map(|s| DVector::from_fn(n, |j, _| a[[s, j]]))
                .collect()
        };
        let (w, dw) = py.detach(|| {
            let mut w = Array3::<f64>::zeros((rows.len(), n, n));
            let mut dw = Array4::<f64>::zeros((rows.len(), n, n, n));
            for (s, x) in rows.iter().enumerate() {
                let wx = self.metric.w(x);
                for r in 0..n {
                    for c in 0..n {
                        w[(s, r, c)] = wx[(r, c)];
                    }
                }
                for (k, d) in self.metric.dw_dx(x).iter().enumerate() {
                    for r in 0..n {
                        for c in 0..n {
                            dw[(s, k, r, c)] = d[(r, c)];
                        }
                    }
                }
            }
            (w, dw)
        });
        if single {
            let w = w.index_axis_move(numpy::ndarray::Axis(0), 0);
            let dw = dw.index_axis_move(numpy::ndarray::Axis(0), 0);
            Ok((
                w.into_pyarray(py).into_any(),
                dw.into_pyarray(py).into_any(),
            ))
        } else {
            Ok((
                w.into_pyarray(py).into_any(),
                dw.into_pyarray(py).into_any(),
            ))
        }
    }

    /// Verifies the metric (`cl1 metric verify`): the CCM conditions on a grid of `samples`
    /// points per bounded coordinate (default: 4× denser than the synthesis, else 21) plus
    /// `random` random states, and the stored bounds of `W` by branch and bound, within
    /// `time_budget` seconds. Returns the verification as a dict: `passed`, `failures`,
    /// `states`, `worst_c1`, `killing_residual`, `w_min`, `w_max`, `stored_bounds`,
    /// `conditions_passed`, `rigorous`, `notes`, … The GIL is released while it runs.
    #[pyo3(signature = (samples = None, random = 2000, time_budget = 600.0))]
    fn verify<'py>(
        &self,
        py: Python<'py>,
        samples: Option<usize>,
        random: usize,
        time_budget: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        if !(time_budget.is_finite()
            && time_budget > 0.0
            && time_budget <= cl1::limits::MAX_TIME_BUDGET)
        {
            return Err(bad_argument(
                "time_budget",
                format!(
                    "expected seconds in (0, {}], got {}",
                    cl1::limits::num(cl1::limits::MAX_TIME_BUDGET),
                    cl1::limits::num(time_budget)
                ),
            ));
        }
        let settings =
            VerifySettings::for_metric(&self.metric, self.synthesis.as_ref(), samples, random)
                .with_time_budget(time_budget);
        let grid: f64 = settings.points.iter().map(|&p| p as f64).product();
        if !cl1::limits::within(grid, MAX_VERIFY_POINTS) {
            return Err(bad_argument(
                "samples",
                format!(
                    "{} grid points ({:?} per axis); the limit is {}",
                    cl1::limits::num(grid),
                    settings.points,
                    cl1::limits::num(MAX_VERIFY_POINTS)
                ),
            ));
        }
        let report = py
            .detach(|| verify(self.system.as_ref(), &self.metric, &settings))
            .py()?;
        serialized(py, &report)
    }

    /// The system's name.
    #[getter]
    fn system_name(&self) -> String {
        self.metric.system_name().to_string()
    }

    /// The state dimension `n`.
    #[getter]
    fn state_dim(&self) -> usize {
        self.metric.state_dim()
    }

    /// The contraction rate `λ`.
    #[getter]
    fn contraction_rate(&self) -> f64 {
        self.metric.lambda()
    }

    /// The stored bounds `(w̲, w̄)` of the eigenvalues of `W`.
    #[getter]
    fn w_bounds(&self) -> (f64, f64) {
        self.metric.w_bounds()
    }

    /// `α̲` (the lower bound of `M = W⁻¹`).
    #[getter]
    fn alpha_lower(&self) -> f64 {
        self.metric.alpha_lower()
    }

    /// `ᾱ` (the upper bound of `M = W⁻¹`).
    #[getter]
    fn alpha_upper(&self) -> f64 {
        self.metric.alpha_upper()
    }

    /// The synthesis record (a dict), when known.
    #[getter]
    fn synthesis<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.synthesis
            .as_ref()
            .map(|s| json_value(py, s))
            .transpose()
    }

    fn __repr__(&self) -> String {
        let (lo, hi) = self.metric.w_bounds();
        format!(
            "Metric(system={:?}, n={}, lambda={}, w_bounds=({lo:e}, {hi:e}))",
            self.metric.system_name(),
            self.metric.state_dim(),
            self.metric.lambda()
        )
    }
}

impl Metric {
    /// The metric a world's `[metric]` section names (its file, or its synthesis), GIL
    /// released.
    fn of_world(py: Python<'_>, world: &World) -> PyResult<Self> {
        let (metric, synthesis, system) = py
            .detach(|| {
                let e = world.lock();
                let source = e.metric.as_ref().ok_or_else(|| {
                    Error::setting(
                        "metric",
                        format!("{} has no [metric] section", e.file.display()),
                    )
                })?;
                let (metric, synthesis) = metric_for_world(e.system.as_ref(), source)?;
                Ok((metric, synthesis.map(|s| s.record()), Arc::clone(&e.system)))
            })
            .py()?;
        Ok(Metric {
            metric,
            system,
            synthesis,
        })
    }
}
