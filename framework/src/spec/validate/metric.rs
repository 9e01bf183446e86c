//! `[metric]`: exactly one of `synthesize` (a positive rate `λ`, a condition cap ≥ 1) and
//! `file` (resolved relative to the world file, and present).

use std::path::Path;

use super::Context;
use super::ranges::Range;
use crate::ccm::MetricSource;
use crate::error::Result;
use crate::limits;
use crate::spec::MetricSection;

/// Checks `[metric]`.
pub(super) fn check_metric(ctx: &Context<'_>, ms: &MetricSection) -> Result<MetricSource> {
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
            Ok(MetricSource::File(resolved))
        }
        _ => Err(ctx.err("metric", "expected exactly one of `synthesize` and `file`")),
    }
}
