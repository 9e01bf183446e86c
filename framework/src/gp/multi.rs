//! The multi-output GP of theory.md §1.4 and §2: one independent GP per component `h_i` of the
//! matched uncertainty, each seeing the same chosen state coordinates (e.g. the car's drag
//! GP sees only `v`). As a [`MatchedMean`] it supplies `ν(x)` and `∂ν/∂x` (zero columns for
//! the coordinates the GPs do not see) to the planner and the controller.

use nalgebra::{DMatrix, DVector};

use super::output::GpOutput;
use crate::error::{Error, Result};
use crate::kernel::Kernel;
use crate::learned::MatchedMean;

/// One GP per output of `h`, over the state coordinates `input_coordinates`; or, with
/// uncertainty directions `E` (`m × q`, orthonormal columns), one GP per component of `η`
/// in `h = Eη`, the mean being `ν = E μ_η`.
#[derive(Debug, Clone)]
pub struct MultiOutputGp {
    outputs: Vec<GpOutput>,
    input_coordinates: Vec<usize>,
    state_dim: usize,
    directions: Option<DMatrix<f64>>,
}

impl MultiOutputGp {
    /// Fits one GP per column of `targets` (`N × m`) on the selected coordinates of `states`
    /// (`n × N`), every output with a copy of `kernel` and the noise `σ`.
    pub fn fit(
        kernel: &dyn Kernel,
        noise_std: f64,
        input_coordinates: Vec<usize>,
        states: &DMatrix<f64>,
        targets: &DMatrix<f64>,
    ) -> Result<Self> {
        let kernels = (0..targets.ncols()).map(|_| kernel.box_clone()).collect();
        Self::fit_each(
            kernels,
            vec![noise_std; targets.ncols()],
            input_coordinates,
            states,
            targets,
        )
    }

    /// As [`MultiOutputGp::fit`] with a kernel and a noise per output.
    pub fn fit_each(
        kernels: Vec<Box<dyn Kernel>>,
        noise_stds: Vec<f64>,
        input_coordinates: Vec<usize>,
        states: &DMatrix<f64>,
        targets: &DMatrix<f64>,
    ) -> Result<Self> {
        let n = states.nrows();
        if let Some(&bad) = input_coordinates.iter().find(|&&i| i >= n) {
            return Err(Error::setting(
                "inputs",
                format!("state coordinate {bad} out of range for n = {n}"),
            ));
        }
        if targets.nrows() != states.ncols() {
            return Err(Error::Dimension {
                what: "GP targets (rows = data points)".into(),
                expected: states.ncols(),
                got: targets.nrows(),
            });
        }
        if kernels.len() != targets.ncols() || noise_stds.len() != targets.ncols() {
            return Err(Error::Dimension {
                what: "kernels and noises (one per output)".into(),
                expected: targets.ncols(),
                got: kernels.len(),
            });
        }
        let inputs = select_rows(states, &input_coordinates);
        let outputs = kernels
            .into_iter()
            .zip(noise_stds)
            .enumerate()
            .map(|(i, (k, s))| GpOutput::fit(k, s, inputs.clone(), targets.column(i).into_owned()))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            outputs,
            input_coordinates,
            state_dim: n,
            directions: None,
        })
    }

    /// Assembles already fitted outputs.
    pub fn from_outputs(
        outputs: Vec<GpOutput>,
        input_coordinates: Vec<usize>,
        state_dim: usize,
    ) -> Result<Self> {
        if let Some(o) = outputs
            .iter()
            .find(|o| o.input_dim() != input_coordinates.len())
        {
            return Err(Error::Dimension {
                what: "GP output input dimension".into(),
                expected: input_coordinates.len(),
                got: o.input_dim(),
            });
        }
        Ok(Self {
            outputs,
            input_coordinates,
            state_dim,
            directions: None,
        })
    }

    /// The GP models `η` with `h = Eη` (`E`: `m × q`, one column per output, orthonormal).
    pub fn with_directions(mut self, directions: DMatrix<f64>) -> Result<Self> {
        if directions.ncols() != self.outputs.len() {
            return Err(Error::Dimension {
                what: "uncertainty directions (one column per GP output)".into(),
                expected: self.outputs.len(),
                got: directions.ncols(),
            });
        }
        let gram = directions.transpose() * &directions;
        if (gram - DMatrix::identity(directions.ncols(), directions.ncols())).amax() > 1e-9 {
            return Err(Error::setting(
                "directions",
                "the uncertainty directions must be orthonormal",
            ));
        }
        self.directions = Some(directions);
        Ok(self)
    }

    /// `E`, if the GP models `η` in `h = Eη`.
    pub fn directions(&self) -> Option<&DMatrix<f64>> {
        self.directions.as_ref()
    }

    /// The outputs.
    pub fn outputs(&self) -> &[GpOutput] {
        &self.outputs
    }

    /// Mutable outputs (online updates).
    pub fn outputs_mut(&mut self) -> &mut [GpOutput] {
        &mut self.outputs
    }

    /// The state coordinates the GPs see.
    pub fn input_coordinates(&self) -> &[usize] {
        &self.input_coordinates
    }

    /// Number of data points.
    pub fn len(&self) -> usize {
        self.outputs.first().map_or(0, |o| o.len())
    }

    /// Whether the GPs have no data.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Adds data (`states` `n × P`, `targets` `P × m`) to every output (block update).
    pub fn add_points(&mut self, states: &DMatrix<f64>, targets: &DMatrix<f64>) -> Result<()> {
        let inputs = select_rows(states, &self.input_coordinates);
        for (i, o) in self.outputs.iter_mut().enumerate() {
            o.add_points(&inputs, &targets.column(i).into_owned())?;
        }
        Ok(())
    }

    /// Copies the GP inputs of state `x` into `z` (length `d`).
    fn gather(&self, x: &DVector<f64>, z: &mut [f64]) {
        for (k, &i) in self.input_coordinates.iter().enumerate() {
            z[k] = x[i];
        }
    }
}

/// The rows `rows` of `m`.
pub(crate) fn select_rows(m: &DMatrix<f64>, rows: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), m.ncols(), |r, c| m[(rows[r], c)])
}

/// Stack space for GP inputs on the hot path (larger inputs fall back to the heap).
const STACK: usize = 16;

impl MultiOutputGp {
    /// Calls `f(z, g)` with `z` the GP inputs of `x` and `g` a gradient buffer, both on the
    /// stack for up to 16 inputs (no allocation on the control path).
    fn with_inputs<R>(&self, x: &DVector<f64>, f: impl FnOnce(&[f64], &mut [f64]) -> R) -> R {
        let d = self.input_coordinates.len();
        let (mut zs, mut gs) = ([0.0; STACK], [0.0; STACK]);
        let (mut zh, mut gh) = (Vec::new(), Vec::new());
        let (z, g): (&mut [f64], &mut [f64]) = if d <= STACK {
            (&mut zs[..d], &mut gs[..d])
        } else {
            zh.resize(d, 0.0);
            gh.resize(d, 0.0);
            (&mut zh, &mut gh)
        };
        self.gather(x, z);
        f(z, g)
    }
}

impl MatchedMean for MultiOutputGp {
    fn state_dim(&self) -> usize {
        self.state_dim
    }

    fn input_dim(&self) -> usize {
        self.directions
            .as_ref()
            .map_or(self.outputs.len(), |e| e.nrows())
    }

    fn mean(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        self.with_inputs(x, |z, g| match &self.directions {
            None => {
                for (i, o) in self.outputs.iter().enumerate() {
                    out[i] = o.mean_and_gradient(z, g);
                }
            }
            // ν = Σ_i E_{:,i} μ_i
            Some(e) => {
                out.fill(0.0);
                for (i, o) in self.outputs.iter().enumerate() {
                    let mu = o.mean_and_gradient(z, g);
                    for r in 0..e.nrows() {
                        out[r] += e[(r, i)] * mu;
                    }
                }
            }
        });
    }

    fn mean_jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.fill(0.0);
        self.with_inputs(x, |z, g| {
            for (i, o) in self.outputs.iter().enumerate() {
                o.mean_and_gradient(z, g);
                match &self.directions {
                    None => {
                        for (k, &j) in self.input_coordinates.iter().enumerate() {
                            out[(i, j)] = g[k];
                        }
                    }
                    Some(e) => {
                        for r in 0..e.nrows() {
                            for (k, &j) in self.input_coordinates.iter().enumerate() {
                                out[(r, j)] += e[(r, i)] * g[k];
                            }
                        }
                    }
                }
            }
        });
    }
}
