//! Synthesis presets: the basis, box and SDP settings used for a system when the user gives
//! none (`cl1 metric synth`, `[metric] synthesize = …` in a world file), and loading or
//! synthesising the metric a world file asks for.
//!
//! | system | basis | box (non-position states) | λ | ε | samples |
//! |---|---|---|---|---|---|
//! | `dubins_car` | car trig in `(θ, v)` | `θ ∈ [−π, π]`, `v ∈ [0.5, 3]` | 1.0 | 0.05 | 13 × 13 |
//! | `planar_quadrotor` | degree-4 polynomial in `(φ, v_x)` | `|φ| ≤ π/3`, `|v_x| ≤ 2.5`, `|v_z| ≤ 1.5`, `|φ̇| ≤ π/2` | 0.8 | 5 | 9 × 9 × 2 × 2 |
//! | any other | degree-2 polynomial of its bounded unactuated states | its state bounds | 0.5 | 0.1 | 9 per basis coordinate, 3 otherwise |
//!
//! Both built-in boxes contain the planners' boxes (math.md §7) with room for the tube. The
//! quadrotor's `ε = 5` is large in absolute terms because C1's entries scale with `w̄·g`
//! (`w̄ ≈ 460`): relative to them it is a margin of about `10⁻³`, which is what keeps C1
//! negative between the samples (with `ε = 0.05` the dense check finds violations). Its
//! `v_z, φ̇` are sampled at the corners only: C1 is affine in each of them separately (the
//! only product is `v_z φ̇` in `∂_f W`), and an LMI that is affine in each coordinate of a
//! box holds on the box iff it holds at its corners.

use std::f64::consts::PI;

use nalgebra::{DMatrix, DVector};

use super::basis::Basis;
use super::metric::Metric;
use super::synthesis::{Synthesis, SynthesisSettings, SynthesisStatus, synthesize};
use crate::error::{Error, Result};
use crate::numerics::Bounds;
use crate::spec::{BasisKind, MetricSource, SynthesisSection};
use crate::system::ControlAffineSystem;

/// A basis, a box and SDP settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthesisPreset {
    /// The basis.
    pub basis: Basis,
    /// The synthesis box.
    pub domain: Bounds,
    /// SDP settings (their `points` follow the basis).
    pub settings: SynthesisSettings,
    /// Samples per coordinate the basis depends on.
    pub samples: usize,
    /// Samples per other bounded coordinate.
    pub other_samples: usize,
}

impl SynthesisPreset {
    /// The preset of `system` (see the table in the module doc).
    pub fn for_system(system: &dyn ControlAffineSystem) -> Result<Self> {
        let inf = f64::INFINITY;
        let (basis, domain, lambda, epsilon, samples, other, regularization) = match system.name() {
            "dubins_car" => (
                Basis::CarTrig {
                    heading: 2,
                    speed: 3,
                },
                Bounds::from_slices(&[-inf, -inf, -PI, 0.5], &[inf, inf, PI, 3.0])?,
                1.0,
                0.05,
                13,
                3,
                0.0,
            ),
            "planar_quadrotor" => (
                Basis::Polynomial {
                    coordinates: vec![2, 3],
                    degree: 4,
                },
                Bounds::from_slices(
                    &[-inf, -inf, -PI / 3.0, -2.5, -1.5, -PI / 2.0],
                    &[inf, inf, PI / 3.0, 2.5, 1.5, PI / 2.0],
                )?,
                0.8,
                5.0,
                9,
                2,
                0.01,
            ),
            _ => {
                let domain = system.state_bounds();
                let (n, m) = (system.state_dim(), system.input_dim());
                let mut b = DMatrix::zeros(n, m);
                system.b(&DVector::zeros(n), &mut b);
                let bounded =
                    |i: &usize| domain.lower[*i].is_finite() && domain.upper[*i].is_finite();
                let mut coords: Vec<usize> = (0..n)
                    .filter(bounded)
                    .filter(|&i| b.row(i).amax() == 0.0)
                    .collect();
                if coords.is_empty() {
                    coords = (0..n).filter(bounded).collect();
                }
                (
                    Basis::Polynomial {
                        coordinates: coords,
                        degree: 2,
                    },
                    domain,
                    0.5,
                    0.1,
                    9,
                    3,
                    0.0,
                )
            }
        };
        let points = SynthesisSettings::default_points(&basis, &domain, samples, other);
        Ok(Self {
            basis,
            domain,
            settings: SynthesisSettings {
                lambda,
                epsilon,
                condition_cap: None,
                points,
                max_iterations: 200,
                regularization,
            },
            samples,
            other_samples: other,
        })
    }

    /// Replaces the basis (and recomputes the sample points).
    pub fn with_basis(mut self, basis: Basis) -> Self {
        self.settings.points = SynthesisSettings::default_points(
            &basis,
            &self.domain,
            self.samples,
            self.other_samples,
        );
        self.basis = basis;
        self
    }

    /// Replaces the box (and recomputes the sample points).
    pub fn with_domain(mut self, domain: Bounds) -> Self {
        self.settings.points = SynthesisSettings::default_points(
            &self.basis,
            &domain,
            self.samples,
            self.other_samples,
        );
        self.domain = domain;
        self
    }

    /// Replaces the number of samples per basis coordinate.
    pub fn with_samples(mut self, samples: usize) -> Self {
        self.samples = samples;
        self.settings.points = SynthesisSettings::default_points(
            &self.basis,
            &self.domain,
            samples,
            self.other_samples,
        );
        self
    }

    /// The preset adjusted to a world file's `[metric.synthesize]`: its `λ`, and its basis kind
    /// over the preset's coordinates (a polynomial of the section's degree).
    pub fn for_section(
        system: &dyn ControlAffineSystem,
        section: &SynthesisSection,
    ) -> Result<Self> {
        let preset = Self::for_system(system)?;
        let coords = match &preset.basis {
            Basis::Polynomial { coordinates, .. } => coordinates.clone(),
            other => other.coordinates(),
        };
        let basis = match section.basis {
            BasisKind::Constant => Basis::Constant,
            BasisKind::Polynomial => Basis::Polynomial {
                coordinates: coords,
                degree: section.degree,
            },
            BasisKind::CarTrig => match coords.as_slice() {
                [h, v] => Basis::CarTrig {
                    heading: *h,
                    speed: *v,
                },
                _ => {
                    return Err(Error::setting(
                        "metric.synthesize.basis",
                        format!(
                            "`car_trig` needs a heading and a speed coordinate; `{}` has no such preset",
                            system.name()
                        ),
                    ));
                }
            },
        };
        let mut preset = preset.with_basis(basis);
        preset.settings.lambda = section.lambda;
        if let Some(cap) = section.condition_cap {
            preset.settings.condition_cap = Some(cap);
        }
        Ok(preset)
    }

    /// Runs the SDP.
    pub fn synthesize(&self, system: &dyn ControlAffineSystem) -> Result<Synthesis> {
        synthesize(system, &self.basis, &self.domain, &self.settings)
    }
}

/// The metric a world file asks for: loaded from its file (which must be for this system),
/// or synthesised with [`SynthesisPreset::for_section`]. An SDP that does not solve is an
/// error here, naming its status: a world cannot run without a metric.
pub fn metric_for_world(
    system: &dyn ControlAffineSystem,
    source: &MetricSource,
) -> Result<(Metric, Option<Synthesis>)> {
    match source {
        MetricSource::File(path) => {
            let (metric, _) = Metric::load(path)?;
            if metric.system_name() != system.name() || metric.state_dim() != system.state_dim() {
                return Err(Error::bad_file(
                    path,
                    format!(
                        "the metric is for `{}` ({} states), not for `{}`",
                        metric.system_name(),
                        metric.state_dim(),
                        system.name()
                    ),
                ));
            }
            Ok((metric, None))
        }
        MetricSource::Synthesize(section) => {
            let s = SynthesisPreset::for_section(system, section)?.synthesize(system)?;
            match (s.status, s.metric.clone()) {
                (SynthesisStatus::Solved, Some(m)) => Ok((m, Some(s))),
                _ => Err(Error::setting(
                    "metric.synthesize",
                    format!(
                        "the SDP did not solve at λ = {}: {:?} ({})",
                        section.lambda, s.status, s.solver_status
                    ),
                )),
            }
        }
    }
}
