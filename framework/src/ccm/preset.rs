//! Synthesis presets: the basis, box and SDP settings used for a system when the user gives
//! none (`cl1 metric synth`, `[metric] synthesize = …` in a world file), and loading or
//! synthesising the metric a world file asks for.
//!
//! A system declares its own preset ([`ControlAffineSystem::synthesis_preset`]: the built-in
//! car and quadrotor, the pendulum plugin); any other gets the generic one — a degree-2
//! polynomial of its bounded unactuated states over its state bounds, `λ = 0.5`, `ε = 0.1`, 9
//! samples per basis coordinate and 3 per other bounded one — and every command that uses it
//! says so ([`PresetSource::Generic`]). No code branches on a system's name.

use nalgebra::{DMatrix, DVector};

use super::basis::Basis;
use super::metric::Metric;
use super::synthesis::{Synthesis, SynthesisSettings, SynthesisStatus, synthesize};
use super::{BasisKind, MetricSource, SynthesisRequest};
use crate::error::{Error, Result};
use crate::numerics::Bounds;
use crate::system::ControlAffineSystem;

/// Where a preset came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum PresetSource {
    /// The system declared it.
    System,
    /// The system declares none: the generic preset.
    Generic,
}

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
    /// Declared by the system, or the generic one.
    pub source: PresetSource,
}

/// What a system declares as its preset ([`SynthesisPreset::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PresetChoice {
    /// The basis.
    pub basis: Basis,
    /// The synthesis box (unbounded position coordinates stay infinite).
    pub domain: Bounds,
    /// The contraction rate λ.
    pub lambda: f64,
    /// The C1 margin ε.
    pub epsilon: f64,
    /// Samples per basis coordinate.
    pub samples: usize,
    /// Samples per other bounded coordinate.
    pub other_samples: usize,
    /// The SDP's regularisation weight.
    pub regularization: f64,
}

impl SynthesisPreset {
    /// A system's declared preset; the sample points follow its basis and box.
    pub fn new(choice: PresetChoice) -> Result<Self> {
        Self::from_choice(choice, PresetSource::System)
    }

    fn from_choice(c: PresetChoice, source: PresetSource) -> Result<Self> {
        for (name, v) in [("lambda", c.lambda), ("epsilon", c.epsilon)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::setting(
                    name,
                    format!("a preset needs a positive {name}, got {v}"),
                ));
            }
        }
        if let Some(&i) = c.basis.coordinates().iter().find(|&&i| i >= c.domain.dim()) {
            return Err(Error::Dimension {
                what: "a preset basis coordinate against its box".into(),
                expected: c.domain.dim(),
                got: i + 1,
            });
        }
        let points =
            SynthesisSettings::default_points(&c.basis, &c.domain, c.samples, c.other_samples);
        Ok(Self {
            basis: c.basis,
            domain: c.domain,
            settings: SynthesisSettings {
                lambda: c.lambda,
                epsilon: c.epsilon,
                condition_cap: None,
                points,
                max_iterations: 200,
                regularization: c.regularization,
            },
            samples: c.samples,
            other_samples: c.other_samples,
            source,
        })
    }

    /// The preset of `system`: its own, else the generic one (see the module doc).
    pub fn for_system(system: &dyn ControlAffineSystem) -> Result<Self> {
        match system.synthesis_preset() {
            Some(preset) => preset,
            None => Self::generic(system),
        }
    }

    /// The generic preset: a degree-2 polynomial of the bounded unactuated states (all
    /// bounded states when every one is actuated) over the state bounds.
    pub fn generic(system: &dyn ControlAffineSystem) -> Result<Self> {
        let domain = system.state_bounds();
        let (n, m) = (system.state_dim(), system.input_dim());
        let mut b = DMatrix::zeros(n, m);
        system.b(&DVector::zeros(n), &mut b);
        let bounded = |i: &usize| domain.lower[*i].is_finite() && domain.upper[*i].is_finite();
        let mut coords: Vec<usize> = (0..n)
            .filter(bounded)
            .filter(|&i| b.row(i).amax() == 0.0)
            .collect();
        if coords.is_empty() {
            coords = (0..n).filter(bounded).collect();
        }
        Self::from_choice(
            PresetChoice {
                basis: Basis::Polynomial {
                    coordinates: coords,
                    degree: 2,
                },
                domain,
                lambda: 0.5,
                epsilon: 0.1,
                samples: 9,
                other_samples: 3,
                regularization: 0.0,
            },
            PresetSource::Generic,
        )
    }

    /// One line for a command's output: where the preset came from.
    pub fn describe(&self, system: &dyn ControlAffineSystem) -> String {
        match self.source {
            PresetSource::System => format!("the preset `{}` declares", system.name()),
            PresetSource::Generic => format!(
                "the generic preset (`{}` declares none: implement \
                 ControlAffineSystem::synthesis_preset to choose the basis, box and λ)",
                system.name()
            ),
        }
    }

    /// Replaces the basis (and recomputes the sample points).
    #[must_use = "a builder returns the changed value"]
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
    #[must_use = "a builder returns the changed value"]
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
    #[must_use = "a builder returns the changed value"]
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
        section: &SynthesisRequest,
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
