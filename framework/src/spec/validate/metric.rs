//! `[metric]`: exactly one of `synthesize` (a positive rate `λ`, a condition cap ≥ 1, a basis
//! the system's preset can build) and `file` (resolved relative to the world file, and loaded
//! as `run` loads it: a well-formed metric for this system, positive definite wherever it is
//! sampled).

use std::path::Path;

use nalgebra::DVector;

use super::Context;
use super::ranges::Range;
use crate::ccm::{Metric, MetricSource, SynthesisPreset, metric_for_world};
use crate::error::{Error, Result};
use crate::limits::{self, num};
use crate::spec::MetricSection;
use crate::system::ControlAffineSystem;

/// The most states at which a metric file's `W(x)` is sampled for definiteness.
const MAX_SAMPLES: usize = 1024;

/// Checks `[metric]` for `system` (the file is loaded and the preset built unless the system
/// is the stand-in of an unopened plugin library, which has neither).
pub(super) fn check_metric(
    ctx: &Context<'_>,
    ms: &MetricSection,
    system: &dyn ControlAffineSystem,
) -> Result<MetricSource> {
    let real_system = !ctx.plugins.is_stand_in(system);
    match (&ms.synthesize, &ms.file) {
        (Some(s), None) => {
            Range::PositiveAtMost("contraction rate", limits::MAX_MAGNITUDE)
                .check(s.lambda)
                .map_err(|m| ctx.err("metric.synthesize.lambda", m))?;
            if let Some(c) = s.condition_cap {
                Range::AtLeast("condition number", 1.0)
                    .check(c)
                    .map_err(|m| ctx.err("metric.synthesize.condition_cap", m))?;
            }
            if real_system {
                SynthesisPreset::for_section(system, s).map_err(|e| match e {
                    Error::InvalidSetting { name, reason } if name.starts_with("metric.") => {
                        ctx.err(&name, reason)
                    }
                    other => ctx.within("metric.synthesize", other),
                })?;
            }
            Ok(MetricSource::Synthesize(s.clone()))
        }
        (None, Some(f)) => {
            let resolved = ctx.path.parent().unwrap_or(Path::new(".")).join(f);
            if !resolved.is_file() {
                return Err(ctx.err(
                    "metric.file",
                    format!("no metric file at {}", resolved.display()),
                ));
            }
            let source = MetricSource::File(resolved);
            if real_system {
                check_metric_file(ctx, &source, f, system)?;
            }
            Ok(source)
        }
        _ => Err(ctx.err("metric", "expected exactly one of `synthesize` and `file`")),
    }
}

/// Loads the metric file as `run` does (format, fields, system and dimension) and samples
/// `W(x)` for definiteness over its box; every refusal is at `metric.file`.
/// `written` is the path as the world file writes it (what the messages name: the world file's
/// own location anchors it).
fn check_metric_file(
    ctx: &Context<'_>,
    source: &MetricSource,
    written: &Path,
    system: &dyn ControlAffineSystem,
) -> Result<()> {
    let path = written;
    let (metric, _) = metric_for_world(system, source).map_err(|e| {
        let why = match e {
            Error::BadFile { message, .. } => message,
            other => other.to_string(),
        };
        ctx.err(
            "metric.file",
            format!("the metric file {} cannot be used: {why}", path.display()),
        )
    })?;
    if let Some(x) = indefinite_sample(&metric, system) {
        return Err(ctx.err(
            "metric.file",
            format!(
                "the metric file {} is not a metric: W(x) is not positive definite at x = [{}]",
                path.display(),
                x.iter().map(|v| num(*v)).collect::<Vec<_>>().join(", ")
            ),
        ));
    }
    Ok(())
}

/// The first sampled state at which `W(x)` is not positive definite, if any: a grid of five
/// values per coordinate `W` depends on over the metric's box (the system's state bounds where
/// the box is open; `W` is clamped to the box beyond it), or [`MAX_SAMPLES`] scattered states
/// when that grid is larger. The other coordinates sit at the middle of their bounds (or 0).
/// Passing is necessary, not sufficient: `cl1 metric verify` checks a metric rigorously.
fn indefinite_sample(metric: &Metric, system: &dyn ControlAffineSystem) -> Option<Vec<f64>> {
    let n = metric.state_dim();
    let (domain, bounds) = (metric.domain(), system.state_bounds());
    let range = |i: usize| -> (f64, f64) {
        let pick = |a: f64, b: f64| if a.is_finite() { a } else { b };
        let (lo, hi) = (
            pick(domain.lower[i], bounds.lower.get(i).copied().unwrap_or(0.0)),
            pick(domain.upper[i], bounds.upper.get(i).copied().unwrap_or(0.0)),
        );
        match (lo.is_finite(), hi.is_finite()) {
            (true, true) if lo <= hi => (lo, hi),
            (true, _) => (lo, lo),
            (false, true) => (hi, hi),
            (false, false) => (0.0, 0.0),
        }
    };
    let mut x = DVector::from_iterator(
        n,
        (0..n).map(|i| {
            let (lo, hi) = range(i);
            0.5 * (lo + hi)
        }),
    );
    let coords = metric.coordinates().to_vec();
    let levels = 5usize;
    let grid = u32::try_from(coords.len())
        .ok()
        .and_then(|k| levels.checked_pow(k))
        .filter(|&g| g <= MAX_SAMPLES);
    let samples = grid.unwrap_or(MAX_SAMPLES);
    // A fixed sequence (no seed to choose): the same file gets the same verdict every time.
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for s in 0..samples {
        let mut rest = s;
        for &i in &coords {
            let (lo, hi) = range(i);
            let t = if grid.is_some() {
                let level = rest % levels;
                rest /= levels;
                level as f64 / (levels - 1) as f64
            } else {
                uniform()
            };
            x[i] = lo + (hi - lo) * t;
        }
        if metric.w(&x).cholesky().is_none() {
            return Some(x.iter().copied().collect());
        }
    }
    None
}
