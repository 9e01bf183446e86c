//! `[simulation]` and `[controller]`: the plant step, the noise and the extra time; the
//! control rate (its period a multiple of the plant step), the predictor pole, the law and
//! its adaptation rate, and the filter.

use super::Context;
use super::ranges::Range;
use crate::error::{Error, Result};
use crate::experiment::SimulationSettings;
use crate::l1::{AdaptationLaw, ControllerSettings};
use crate::limits;
use crate::sim::SimSettings;
use crate::spec::ControllerSection;

/// Checks `[simulation]`.
pub(super) fn check_simulation(ctx: &Context<'_>, sim: &SimulationSettings) -> Result<()> {
    Range::NonNegative("time")
        .check(sim.extra_time)
        .map_err(|m| ctx.err("simulation.extra_time", m))?;
    Range::Positive("duration in seconds")
        .check(sim.plant_step)
        .map_err(|m| ctx.err("simulation.plant_step", m))?;
    Range::Closed("a standard deviation", 0.0, limits::MAX_MAGNITUDE)
        .check(sim.measurement_noise_std)
        .map_err(|m| ctx.err("simulation.measurement_noise_std", m))?;
    Ok(())
}

/// Checks `[controller]` against the simulation's plant step.
pub(super) fn check_controller(
    ctx: &Context<'_>,
    c: &ControllerSection,
    sim: &SimulationSettings,
) -> Result<ControllerSettings> {
    Range::Positive("rate in Hz")
        .check(c.rate_hz)
        .map_err(|m| ctx.err("controller.rate_hz", m))?;
    let settings = SimSettings {
        plant_step: sim.plant_step,
        control_period: 1.0 / c.rate_hz,
        duration: 1.0,
        seed: 0,
        measurement_noise_std: sim.measurement_noise_std,
        saturate_inputs: sim.saturate_inputs,
    };
    settings.validate().map_err(|e| match e {
        Error::InvalidSetting { name, reason } if name == "control_period" => {
            ctx.err("controller.rate_hz", format!("1/rate_hz {reason}"))
        }
        Error::InvalidSetting { name, reason } => ctx.err(&format!("simulation.{name}"), reason),
        other => other,
    })?;
    // A pole below 1e-6 (or above the ceiling) makes the predictor's e^{−a_s T_s}
    // indistinguishable from 1 (or 0) and its gain non-finite.
    Range::Closed("a predictor pole", 1e-6, limits::MAX_MAGNITUDE)
        .check(c.l1.a_s)
        .map_err(|m| ctx.err("controller.l1.a_s", m))?;
    match (c.l1.law, c.l1.adaptation_rate) {
        (AdaptationLaw::Projection, None) => {
            return Err(ctx.err(
                "controller.l1.adaptation_rate",
                "law = \"projection\" needs an adaptation rate Γ > 0",
            ));
        }
        (_, Some(g)) => Range::PositiveAtMost("rate", limits::MAX_MAGNITUDE)
            .check(g)
            .map_err(|m| ctx.err("controller.l1.adaptation_rate", m))?,
        _ => {}
    }
    let filter = crate::spec::build_filter(c.l1.filter.as_ref(), ctx.plugins)
        .map_err(|e| ctx.within("controller.l1.filter", e))?;
    Ok(ControllerSettings {
        rate_hz: c.rate_hz,
        control_period: 1.0 / c.rate_hz,
        law: c.l1.law,
        a_s: c.l1.a_s,
        adaptation_rate: c.l1.adaptation_rate,
        filter,
    })
}
