//! The built-in planners as world-file components: `[planner] type = "altro"` and
//! `type = "bit_star"`, each the problem settings, `end_at_rest`, the `tube` it plans with
//! and the planner's own options.

use std::fmt;

use serde::de::{self, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::PlannerSpec;
use crate::error::{Error, Result};
use crate::plan::altro::{AltroPlanner, AltroSettings};
use crate::plan::bit_star::{BitStarPlanner, BitStarSettings};
use crate::plan::{Planner, ProblemSettings, TubeShape};

/// `[planner] type = "altro"`: the problem settings and the solver's options.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AltroSpec {
    /// Fixed duration of the plan (s).
    pub horizon: f64,
    /// Knot spacing (s).
    pub time_step: f64,
    /// Wall-clock budget (s, default 5).
    #[serde(default = "default_altro_budget")]
    pub time_budget: f64,
    /// Tube radius until a certificate gives one (m, default 0.25).
    #[serde(default = "default_tube")]
    pub tube_radius: f64,
    /// Which of a certificate's tubes to plan with: `"decaying"` (default) or `"uniform"`
    /// (theory.md §8.3).
    #[serde(default, skip_serializing_if = "TubeSetting::is_default")]
    pub tube: TubeSetting,
    /// End at rest (default false): the last knot an equilibrium of the planner's model
    /// under the input held after the end (theory.md §8.4).
    #[serde(default, skip_serializing_if = "Flag::is_unset")]
    pub end_at_rest: Flag,
    /// Solver options (Altro.jl defaults).
    #[serde(default)]
    pub solver: AltroSettings,
}

fn default_altro_budget() -> f64 {
    5.0
}

fn default_tube() -> f64 {
    0.25
}

/// The smallest wall-clock budget a planner may be given (s): below a millisecond no solver
/// finishes its first iteration, and the plan that fails is then blamed on the certificate.
pub const MIN_TIME_BUDGET: f64 = 1e-3;

/// The fewest knot intervals an ALTRO plan may have over its horizon: fewer cannot follow the
/// dynamics or keep clear of obstacles between the knots, and the plan that fails is then
/// blamed on the certificate.
pub const MIN_ALTRO_INTERVALS: f64 = 10.0;

/// Refuses a budget below [`MIN_TIME_BUDGET`] (the finite and positive ones: the settings'
/// own check names the others).
fn check_budget(time_budget: f64) -> Result<()> {
    if time_budget.is_finite() && time_budget > 0.0 && time_budget < MIN_TIME_BUDGET {
        return Err(Error::setting(
            "time_budget",
            format!(
                "expected at least {} s of wall clock, got {}",
                crate::limits::num(MIN_TIME_BUDGET),
                crate::limits::num(time_budget)
            ),
        ));
    }
    Ok(())
}

#[typetag::serde(name = "altro")]
impl PlannerSpec for AltroSpec {
    fn build(&self) -> Result<Box<dyn Planner>> {
        check_budget(self.time_budget)?;
        let intervals = self.horizon / self.time_step;
        if intervals.is_finite() && intervals > 0.0 && intervals < MIN_ALTRO_INTERVALS {
            let num = crate::limits::num;
            return Err(Error::setting(
                "time_step",
                format!(
                    "expected at least {} knot intervals over the horizon of {} s (a step ≤ {} s), \
                     got {} s ({} interval{})",
                    MIN_ALTRO_INTERVALS,
                    num(self.horizon),
                    num(self.horizon / MIN_ALTRO_INTERVALS),
                    num(self.time_step),
                    num(intervals),
                    if intervals == 1.0 { "" } else { "s" }
                ),
            ));
        }
        let planner = AltroPlanner::new(self.solver.clone())
            .map_err(|e| prefix("solver", e))?
            .with_problem_settings(ProblemSettings {
                horizon: self.horizon,
                time_step: self.time_step,
                time_budget: self.time_budget,
                tube_radius: self.tube_radius,
            })?
            .with_end_at_rest(self.end_at_rest.get("end_at_rest")?)
            .with_tube_shape(self.tube.get("tube")?);
        Ok(Box::new(planner))
    }
}

/// `[planner] type = "bit_star"`: the problem settings and BIT*'s options.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BitStarSpec {
    /// Knot spacing of the steered edges (s).
    pub time_step: f64,
    /// Wall-clock budget (s, default 30).
    #[serde(default = "default_bit_star_budget")]
    pub time_budget: f64,
    /// Tube radius until a certificate gives one (m, default 0.25).
    #[serde(default = "default_tube")]
    pub tube_radius: f64,
    /// Which of a certificate's tubes to plan with: `"decaying"` (default) or `"uniform"`
    /// (theory.md §8.3).
    #[serde(default, skip_serializing_if = "TubeSetting::is_default")]
    pub tube: TubeSetting,
    /// End at rest (default false): the edge into the goal ends at an equilibrium of the
    /// planner's model under the input held after the end (theory.md §8.4).
    #[serde(default, skip_serializing_if = "Flag::is_unset")]
    pub end_at_rest: Flag,
    /// BIT*'s options.
    #[serde(default)]
    pub search: BitStarSettings,
}

fn default_bit_star_budget() -> f64 {
    30.0
}

#[typetag::serde(name = "bit_star")]
impl PlannerSpec for BitStarSpec {
    fn build(&self) -> Result<Box<dyn Planner>> {
        check_budget(self.time_budget)?;
        let planner = BitStarPlanner::new(self.search.clone())
            .map_err(|e| prefix("search", e))?
            .with_problem_settings(ProblemSettings {
                // BIT* has no fixed horizon (each edge has its own duration); the field is
                // filled with the budget so that the settings validate, and is not used.
                horizon: self.time_budget.max(self.time_step),
                time_step: self.time_step,
                time_budget: self.time_budget,
                tube_radius: self.tube_radius,
            })?
            .with_end_at_rest(self.end_at_rest.get("end_at_rest")?)
            .with_tube_shape(self.tube.get("tube")?);
        Ok(Box::new(planner))
    }
}

/// A boolean setting as written: `true`, `false`, or any other value, which
/// [`Flag::get`] refuses naming its field. (serde's own "invalid type" error inside a
/// `type`-tagged table carries the table's position, not the key's; refused here, the error
/// goes through the world-file layer, which names the key's line and column.)
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Flag {
    /// A boolean.
    Value(bool),
    /// Anything else, described (`a string "yes"`, `an integer 1`, …).
    Invalid(String),
}

impl Default for Flag {
    fn default() -> Self {
        Flag::Value(false)
    }
}

impl Flag {
    /// The boolean, or an [`Error::InvalidSetting`] at `field` for any other value.
    pub fn get(&self, field: &str) -> Result<bool> {
        match self {
            Flag::Value(b) => Ok(*b),
            Flag::Invalid(what) => Err(Error::setting(
                field,
                format!("expected `true` or `false`, got {what}"),
            )),
        }
    }

    /// Whether it is the default `false` (not written back when serialised).
    pub fn is_unset(&self) -> bool {
        *self == Flag::Value(false)
    }
}

impl From<bool> for Flag {
    fn from(b: bool) -> Self {
        Flag::Value(b)
    }
}

impl Serialize for Flag {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Flag::Value(b) => s.serialize_bool(*b),
            Flag::Invalid(what) => s.serialize_str(what),
        }
    }
}

impl<'de> Deserialize<'de> for Flag {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        d.deserialize_any(FlagVisitor)
    }
}

struct FlagVisitor;

impl<'de> Visitor<'de> for FlagVisitor {
    type Value = Flag;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("true or false")
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> std::result::Result<Flag, E> {
        Ok(Flag::Value(v))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<Flag, E> {
        Ok(Flag::Invalid(format!("a string {v:?}")))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<Flag, E> {
        Ok(Flag::Invalid(format!("an integer {v}")))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<Flag, E> {
        Ok(Flag::Invalid(format!("an integer {v}")))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<Flag, E> {
        Ok(Flag::Invalid(format!("a number {v}")))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Flag, A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(Flag::Invalid("an array".into()))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<Flag, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(Flag::Invalid("a table (or a date)".into()))
    }
}

/// `tube = "decaying" | "uniform"` as written: a shape, or any other value, which
/// [`TubeSetting::get`] refuses naming its field (as [`Flag`] does, so that the world-file
/// layer names the key's line and column).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TubeSetting {
    /// A shape.
    Value(TubeShape),
    /// Anything else, described (`a string "narrow"`, `an integer 1`, …).
    Invalid(String),
}

impl Default for TubeSetting {
    fn default() -> Self {
        TubeSetting::Value(TubeShape::default())
    }
}

impl TubeSetting {
    /// The shape, or an [`Error::InvalidSetting`] at `field` naming the accepted values.
    pub fn get(&self, field: &str) -> Result<TubeShape> {
        match self {
            TubeSetting::Value(s) => Ok(*s),
            TubeSetting::Invalid(what) => Err(TubeShape::refusal(field, what)),
        }
    }

    /// Whether it is the default (not written back when serialised).
    pub fn is_default(&self) -> bool {
        *self == TubeSetting::default()
    }
}

impl Serialize for TubeSetting {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            TubeSetting::Value(shape) => s.serialize_str(shape.as_str()),
            TubeSetting::Invalid(what) => s.serialize_str(what),
        }
    }
}

impl<'de> Deserialize<'de> for TubeSetting {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        d.deserialize_any(TubeVisitor)
    }
}

/// A string is looked up among the shapes; every other value is described as [`Flag`]
/// describes it.
struct TubeVisitor;

/// The refusal of a value that is no string, as [`FlagVisitor`] described it.
fn not_a_string(f: Flag) -> TubeSetting {
    match f {
        Flag::Value(b) => TubeSetting::Invalid(format!("a boolean {b}")),
        Flag::Invalid(what) => TubeSetting::Invalid(what),
    }
}

impl<'de> Visitor<'de> for TubeVisitor {
    type Value = TubeSetting;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("\"decaying\" or \"uniform\"")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<TubeSetting, E> {
        Ok(v.parse().map_or_else(
            |_| TubeSetting::Invalid(format!("a string {v:?}")),
            TubeSetting::Value,
        ))
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> std::result::Result<TubeSetting, E> {
        FlagVisitor.visit_bool(v).map(not_a_string)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<TubeSetting, E> {
        FlagVisitor.visit_i64(v).map(not_a_string)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<TubeSetting, E> {
        FlagVisitor.visit_u64(v).map(not_a_string)
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<TubeSetting, E> {
        FlagVisitor.visit_f64(v).map(not_a_string)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> std::result::Result<TubeSetting, A::Error> {
        FlagVisitor.visit_seq(seq).map(not_a_string)
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> std::result::Result<TubeSetting, A::Error> {
        FlagVisitor.visit_map(map).map(not_a_string)
    }
}

/// An [`crate::Error::InvalidSetting`] re-anchored under `section`.
fn prefix(section: &str, e: crate::Error) -> crate::Error {
    match e {
        crate::Error::InvalidSetting { name, reason } => {
            crate::Error::setting(format!("{section}.{name}"), reason)
        }
        other => other,
    }
}
