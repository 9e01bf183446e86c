//! Monte Carlo beyond one machine: the runs split into shards, the certify and plan stages
//! computed once and shipped to every shard, and the shards' runs merged into exactly what a
//! single run writes.
//!
//! * A [`Shard`] `K/N` owns the run indices `k` with `k mod N = K − 1`. A run's seed depends
//!   on its index only ([`super::run_seed`]), so a run is the same in every split.
//! * [`PlanFile`] (`plan.json`) holds the certify ⇄ plan stage's result — the certificates,
//!   the assumed plan bounds, the convergence and every mode's tubes and plan — with the
//!   world file's hash. A shard reads it instead of certifying and planning, so every shard
//!   tracks the same plans. The learn stage is recomputed where it is needed (it is a
//!   deterministic function of the world file; its GP models are not shipped).
//! * [`PartialRuns`] (`partial.json`) holds one shard's runs and kept traces, with the
//!   SHA-256 of its content ([`PartialRuns::content_digest`]): a partial whose content was
//!   edited or damaged after the shard wrote it is refused.
//! * A split has at most as many shards as runs per mode (`1 ≤ K ≤ N ≤ runs`), checked by
//!   [`run_shard`] and by [`PartialRuns::from_json`] before anything is sized by `N`.
//! * [`merge`] checks that the partials are one complete split of the same world and plan
//!   and assembles the [`super::ExperimentOutcome`] a single run gives, so its outputs are
//!   byte-identical (floats survive JSON exactly: serde_json's `float_roundtrip`).

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::stages::{Certified, Convergence, Learned, Planned, PlannedMode, Tracked};
use super::{
    ConvergenceRule, Experiment, ExperimentOutcome, Mode, ModeTube, Progress, RunOptions,
    RunResult, RunTrace, Silent, certify_and_plan, learn, track,
};
use crate::error::{Error, Result};
use crate::learned::LearnedModel;
use crate::plan::Plan;

/// The format tag of `plan.json`.
pub const PLAN_FORMAT: &str = "cl1-plan-1";
/// The format tag of `partial.json`.
/// `-2`: the file carries the SHA-256 of its content (`digest`).
pub const PARTIAL_FORMAT: &str = "cl1-partial-2";

/// Shard `index` (1-based) of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// `K`, in `1..=count`.
    pub index: usize,
    /// `N ≥ 1`.
    pub count: usize,
}

impl Shard {
    /// Shard `index` of `count`, checked (`1 ≤ index ≤ count`); errors name `--shard`.
    pub fn new(index: usize, count: usize) -> Result<Self> {
        Self::named(index, count, "--shard")
    }

    /// Shard `index` of `count`, checked (`1 ≤ index ≤ count`); errors name `field`.
    pub fn named(index: usize, count: usize, field: &str) -> Result<Self> {
        if count == 0 || index == 0 || index > count {
            return Err(Error::setting(
                field,
                format!("expected K/N with 1 ≤ K ≤ N, got {index}/{count}"),
            ));
        }
        Ok(Self { index, count })
    }

    /// Refuses a split into more shards than `runs` runs per mode (a shard would own no run;
    /// `N ≤ runs` also bounds everything sized by `N`); errors name `field`.
    pub fn check_runs(&self, runs: usize, field: &str) -> Result<()> {
        if self.count > runs {
            return Err(Error::setting(
                field,
                format!("a split of {runs} runs per mode has at most {runs} shards, got {self}"),
            ));
        }
        Ok(())
    }

    /// Whether run `k` (0-based) belongs to this shard.
    pub fn owns(&self, k: usize) -> bool {
        k % self.count == self.index - 1
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let bad = || Error::setting("--shard", format!("expected K/N (e.g. 2/8), got `{s}`"));
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k = k.trim().parse().map_err(|_| bad())?;
        let n = n.trim().parse().map_err(|_| bad())?;
        Shard::new(k, n)
    }
}

/// One mode entry of [`PlanFile`]: everything of a [`PlannedMode`] but its model, which is
/// rebuilt from the learn stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedEntry {
    /// The mode.
    pub mode: Mode,
    /// GP data points.
    pub data_size: usize,
    /// The tube the mode is monitored against.
    pub tube: ModeTube,
    /// The tube the plan was made with.
    pub plan_tube: ModeTube,
    /// The plan.
    pub plan: Plan,
}

/// `plan.json`: the certify ⇄ plan stage of one world file and seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanFile {
    /// [`PLAN_FORMAT`].
    pub format: String,
    /// The experiment's name.
    pub world: String,
    /// SHA-256 of the world file.
    pub world_hash: String,
    /// The master seed it was planned with.
    pub seed: u64,
    /// The mode list it was planned for.
    pub modes: Vec<Mode>,
    /// The certificates and the plan bounds they assume.
    pub certified: Certified,
    /// How the iteration ended.
    pub convergence: Convergence,
    /// Every mode entry.
    pub entries: Vec<PlannedEntry>,
}

impl PlanFile {
    /// The plan file of `planned`.
    pub fn of(experiment: &Experiment, planned: &Planned) -> Self {
        Self {
            format: PLAN_FORMAT.into(),
            world: experiment.name.clone(),
            world_hash: experiment.file_hash.clone(),
            seed: experiment.seed,
            modes: experiment.monte_carlo.modes.clone(),
            certified: planned.certified.clone(),
            convergence: planned.convergence.clone(),
            entries: planned
                .modes
                .iter()
                .map(|p| PlannedEntry {
                    mode: p.mode,
                    data_size: p.data_size,
                    tube: p.tube.clone(),
                    plan_tube: p.plan_tube.clone(),
                    plan: p.plan.clone(),
                })
                .collect(),
        }
    }

    /// The file's JSON text.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string(self).unwrap_or_default();
        s.push('\n');
        s
    }

    /// SHA-256 of the plan's content without the planners' wall-clock solve times: two plan
    /// files with the same digest make every run the same.
    pub fn digest(&self) -> String {
        let mut timeless = self.clone();
        for e in &mut timeless.entries {
            e.plan.stats.solve_time = 0.0;
        }
        crate::io::sha256_hex(timeless.to_json().as_bytes())
    }

    /// Reads a plan file's text (`name` names it in messages).
    pub fn from_json(text: &str, name: &str) -> Result<Self> {
        let file: Self = serde_json::from_str(text)
            .map_err(|e| Error::setting(name, format!("not a cl1 plan file: {e}")))?;
        if file.format != PLAN_FORMAT {
            return Err(Error::setting(
                name,
                format!("expected format `{PLAN_FORMAT}`, got `{}`", file.format),
            ));
        }
        Ok(file)
    }

    /// The planned stage for `experiment`, its models rebuilt from `learned`; refused when
    /// the plan was made for another world file, seed or mode list.
    pub fn into_planned(self, experiment: &Experiment, learned: &Learned) -> Result<Planned> {
        let mismatch = |what: &str, plan: String, now: String| {
            Error::setting(
                "--plan",
                format!("the plan was made for {what} {plan}, this run has {now}"),
            )
        };
        if self.world_hash != experiment.file_hash {
            return Err(mismatch(
                "a world file with sha256",
                short(&self.world_hash),
                short(&experiment.file_hash),
            ));
        }
        if self.seed != experiment.seed {
            return Err(mismatch(
                "seed",
                self.seed.to_string(),
                experiment.seed.to_string(),
            ));
        }
        if self.modes != experiment.monte_carlo.modes {
            return Err(mismatch(
                "modes",
                format!("{:?}", self.modes),
                format!("{:?}", experiment.monte_carlo.modes),
            ));
        }
        let nominal = LearnedModel::nominal(Arc::clone(&experiment.system));
        let modes = self
            .entries
            .into_iter()
            .map(|e| {
                let model = match e.mode {
                    Mode::Cl1Gp => {
                        let b = learned.batch(e.data_size).ok_or_else(|| {
                            Error::setting(
                                "--plan",
                                format!(
                                    "the plan has a batch N = {} this world does not learn",
                                    e.data_size
                                ),
                            )
                        })?;
                        LearnedModel::with_mean(Arc::clone(&experiment.system), b.gp.clone())
                    }
                    _ => nominal.clone(),
                };
                Ok(PlannedMode {
                    mode: e.mode,
                    data_size: e.data_size,
                    model,
                    tube: e.tube,
                    plan_tube: e.plan_tube,
                    plan: e.plan,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Planned {
            certified: self.certified,
            modes,
            convergence: self.convergence,
        })
    }
}

fn short(hash: &str) -> String {
    hash.chars().take(16).collect()
}

/// One run of a shard: its mode entry, its result and its trace if kept.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardRun {
    /// The mode entry's index in the plan.
    pub entry: usize,
    /// The result.
    pub result: RunResult,
    /// The trace, when the trace selection keeps it.
    pub trace: Option<RunTrace>,
}

/// `partial.json`: the runs of one shard.
///
/// Its JSON text is the content (every field but `digest`, serialized in declaration order)
/// followed by `digest`, the SHA-256 of that content's text ([`Self::content_digest`]):
/// [`Self::from_json`] recomputes it from the fields it read and refuses a file whose content
/// was edited or damaged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartialRuns {
    /// [`PARTIAL_FORMAT`].
    pub format: String,
    /// SHA-256 of the world file.
    pub world_hash: String,
    /// The tracked plan's [`PlanFile::digest`].
    pub plan_hash: String,
    /// The shard.
    pub shard: Shard,
    /// Runs per mode of the whole split.
    pub runs_per_mode: usize,
    /// The world file the shard ran (for `cl1 merge` to reopen; `None`: the embedded one).
    #[serde(default)]
    pub world_file: Option<std::path::PathBuf>,
    /// The shard's runs, by mode entry and run index.
    pub runs: Vec<ShardRun>,
    /// The [`Self::content_digest`] the file was written with (`to_json` writes the current
    /// one; empty for a partial not read from a file).
    #[serde(default, skip_serializing)]
    pub digest: String,
    /// What the partial was read from (the `name` of [`Self::from_json`]), for messages.
    #[serde(skip)]
    source: String,
}

impl PartialRuns {
    /// The partial of `shard` from what it tracked.
    pub fn of(experiment: &Experiment, plan: &PlanFile, shard: Shard, tracked: &Tracked) -> Self {
        let mut runs = Vec::new();
        for (entry, (results, traces)) in tracked.runs.iter().zip(&tracked.traces).enumerate() {
            for r in results {
                let trace = traces
                    .iter()
                    .find(|(k, _)| *k == r.index)
                    .map(|(_, t)| t.clone());
                runs.push(ShardRun {
                    entry,
                    result: r.clone(),
                    trace,
                });
            }
        }
        Self {
            format: PARTIAL_FORMAT.into(),
            world_hash: experiment.file_hash.clone(),
            plan_hash: plan.digest(),
            shard,
            runs_per_mode: experiment.monte_carlo.runs,
            world_file: None,
            runs,
            digest: String::new(),
            source: format!("shard {shard}"),
        }
    }

    /// The canonical text of the content: every field but `digest`, as serde_json writes
    /// them (floats exactly: a partial read back gives the same text).
    fn content_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// SHA-256 (hex) of the content's canonical text: every field but `digest`.
    pub fn content_digest(&self) -> String {
        crate::io::sha256_hex(self.content_json().as_bytes())
    }

    /// What the partial was read from (its file), or `shard K/N` for one made in memory.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The file's JSON text: the content with its digest as the last field.
    pub fn to_json(&self) -> String {
        let mut s = self.content_json();
        let digest = crate::io::sha256_hex(s.as_bytes());
        // The content is a JSON object (`{…}`): its digest goes in before the closing brace.
        debug_assert!(s.ends_with('}'));
        s.pop();
        s.push_str(",\"digest\":\"");
        s.push_str(&digest);
        s.push_str("\"}\n");
        s
    }

    /// Reads a partial's text (`name`, its file, names it in messages): refuses another
    /// format, a run count, shard count or index out of `1 ≤ K ≤ N ≤ runs_per_mode`, and a
    /// content that does not have its digest.
    pub fn from_json(text: &str, name: &str) -> Result<Self> {
        let mut p: Self = serde_json::from_str(text)
            .map_err(|e| Error::setting(name, format!("not a cl1 partial result: {e}")))?;
        p.source = name.to_string();
        if p.format != PARTIAL_FORMAT {
            return Err(Error::setting(
                name,
                format!("expected format `{PARTIAL_FORMAT}`, got `{}`", p.format),
            ));
        }
        p.check_fields()?;
        if p.digest.is_empty() {
            return Err(Error::bad_file(
                name,
                "digest: missing (the sha256 of the content a shard writes); run the shard again",
            ));
        }
        let content = p.content_digest();
        if p.digest != content {
            return Err(Error::bad_file(
                name,
                format!(
                    "digest: the content's sha256 is {}, the file says `{}`: the partial was edited or damaged after its shard wrote it; run the shard again",
                    short(&content),
                    short(&p.digest)
                ),
            ));
        }
        Ok(p)
    }

    /// Refuses `runs_per_mode = 0` and a shard out of `1 ≤ index ≤ count ≤ runs_per_mode`,
    /// naming the field and [`Self::source`].
    fn check_fields(&self) -> Result<()> {
        let bad = |field: &str, message: String| {
            Error::bad_file(&self.source, format!("{field}: {message}"))
        };
        let Shard { index, count } = self.shard;
        if self.runs_per_mode == 0 {
            return Err(bad(
                "runs_per_mode",
                "expected at least one run, got 0".into(),
            ));
        }
        if count == 0 || count > self.runs_per_mode {
            return Err(bad(
                "shard.count",
                format!(
                    "expected 1 ≤ count ≤ runs_per_mode = {}, got {count}",
                    self.runs_per_mode
                ),
            ));
        }
        if index == 0 || index > count {
            return Err(bad(
                "shard.index",
                format!("expected 1 ≤ index ≤ count = {count}, got {index}"),
            ));
        }
        Ok(())
    }
}

/// Learns, certifies and plans `experiment` once: the plan file its shards track.
pub fn prepare_plan(experiment: &Experiment, progress: &dyn Progress) -> Result<PlanFile> {
    let mut timings = Vec::new();
    let learned = learn(experiment, progress, &mut timings)?;
    let planned = certify_and_plan(
        experiment,
        &learned,
        ConvergenceRule::default(),
        progress,
        &mut timings,
    )?;
    Ok(PlanFile::of(experiment, &planned))
}

/// Runs one shard of `experiment`: learns, takes `plan` (or certifies and plans itself when
/// `None`), tracks the runs of `options.shard` and returns the plan it tracked with the
/// shard's runs.
pub fn run_shard(
    experiment: &Experiment,
    plan: Option<PlanFile>,
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<(PlanFile, PartialRuns)> {
    let shard = options
        .shard
        .ok_or_else(|| Error::setting("shard", "expected a shard K/N to run"))?;
    Shard::named(shard.index, shard.count, "shard")?
        .check_runs(experiment.monte_carlo.runs, "shard")?;
    let mut timings = Vec::new();
    let learned = learn(experiment, progress, &mut timings)?;
    let plan = match plan {
        Some(p) => p,
        None => {
            let planned = certify_and_plan(
                experiment,
                &learned,
                options.convergence,
                progress,
                &mut timings,
            )?;
            PlanFile::of(experiment, &planned)
        }
    };
    let planned = plan.clone().into_planned(experiment, &learned)?;
    let tracked = track(
        experiment,
        &learned,
        &planned,
        options,
        progress,
        &mut timings,
    )?;
    let partial = PartialRuns::of(experiment, &plan, shard, &tracked);
    Ok((plan, partial))
}

/// Merges `partials` of `experiment` tracked with `plan`: relearns (deterministically) and
/// [`merge`]s. `experiment`'s seed, modes and runs are taken from the plan and partials; the
/// split is checked, and the runs per mode against [`Experiment::limits`], before learning.
pub fn merge_shards(
    experiment: &mut Experiment,
    plan: PlanFile,
    partials: Vec<PartialRuns>,
) -> Result<ExperimentOutcome> {
    let runs = check_split(experiment, &plan, &partials)?;
    experiment.seed = plan.seed;
    experiment.monte_carlo.modes = plan.modes.clone();
    experiment.monte_carlo.runs = runs;
    if let Some((field, reason)) = experiment.work_estimate().first_excess(&experiment.limits) {
        return Err(match field {
            "experiment.runs" => {
                Error::bad_file(partials[0].source(), format!("runs_per_mode: {reason}"))
            }
            other => Error::setting(other, reason),
        });
    }
    let learned = learn(experiment, &Silent, &mut Vec::new())?;
    merge(experiment, learned, plan, partials)
}

/// The runs per mode of a complete split: every shard `1..=N` exactly once, all of the same
/// world, plan and run count. Nothing is sized by the shard count `N` (a partial's fields are
/// checked, but a partial built in memory need not have been): the shards are sorted by index,
/// and a split is complete when their indices are `1, 2, …, N`.
fn check_split(
    experiment: &Experiment,
    plan: &PlanFile,
    partials: &[PartialRuns],
) -> Result<usize> {
    let plan_hash = plan.digest();
    let first = partials
        .first()
        .ok_or_else(|| Error::setting("merge", "expected at least one partial result"))?;
    let (count, runs) = (first.shard.count, first.runs_per_mode);
    for p in partials {
        p.check_fields()?;
        let what = format!("{}: shard {}", p.source(), p.shard);
        if p.world_hash != experiment.file_hash || p.plan_hash != plan_hash {
            return Err(Error::setting(
                "merge",
                format!("{what} was run on another world file or plan"),
            ));
        }
        if p.shard.count != count || p.runs_per_mode != runs {
            return Err(Error::setting(
                "merge",
                format!(
                    "{what} of {} runs does not belong to the split into {count} shards of {runs} runs",
                    p.runs_per_mode
                ),
            ));
        }
    }
    let mut by_index: Vec<&PartialRuns> = partials.iter().collect();
    by_index.sort_by_key(|p| p.shard.index);
    for pair in by_index.windows(2) {
        if pair[0].shard.index == pair[1].shard.index {
            return Err(Error::setting(
                "merge",
                format!(
                    "shard {} is given twice ({} and {})",
                    pair[1].shard,
                    pair[0].source(),
                    pair[1].source()
                ),
            ));
        }
    }
    // Distinct indices in 1..=count, sorted: the first index k with by_index[k - 1] ≠ k is
    // missing, or count itself when all the given ones are 1, 2, ….
    let given = by_index.iter().map(|p| p.shard.index);
    if let Some(k) = (1..=count)
        .zip(given.chain(std::iter::repeat(0)))
        .find_map(|(want, got)| (want != got).then_some(want))
    {
        return Err(Error::setting(
            "merge",
            format!("shard {k}/{count} is missing"),
        ));
    }
    Ok(runs)
}

/// Merges the partials of one complete split into the outcome a single run of `experiment`
/// with `plan` gives: every shard `1..=N` exactly once, the same world, plan and run count,
/// and every run of every solved mode present once.
pub fn merge(
    experiment: &Experiment,
    learned: Learned,
    plan: PlanFile,
    partials: Vec<PartialRuns>,
) -> Result<ExperimentOutcome> {
    let runs = check_split(experiment, &plan, &partials)?;
    let planned = plan.into_planned(experiment, &learned)?;
    let entries = planned.modes.len();
    let mut per_mode: Vec<Vec<RunResult>> = vec![Vec::new(); entries];
    let mut traces: Vec<Vec<(usize, RunTrace)>> = vec![Vec::new(); entries];
    for run in partials.into_iter().flat_map(|p| p.runs) {
        if run.entry >= entries {
            return Err(Error::setting(
                "merge",
                format!("a run names mode entry {} of {entries}", run.entry),
            ));
        }
        if let Some(t) = run.trace {
            traces[run.entry].push((run.result.index, t));
        }
        per_mode[run.entry].push(run.result);
    }
    for (i, (results, kept)) in per_mode.iter_mut().zip(&mut traces).enumerate() {
        results.sort_by_key(|r| r.index);
        kept.sort_by_key(|(k, _)| *k);
        let solved = planned.modes[i].plan.status.is_solved();
        let expected = if solved { runs } else { 0 };
        let complete =
            results.len() == expected && results.iter().enumerate().all(|(k, r)| r.index == k);
        if !complete {
            return Err(Error::setting(
                "merge",
                format!(
                    "mode entry {} has {} runs, expected runs 0..{expected} once each",
                    planned.modes[i].mode.as_str(),
                    results.len()
                ),
            ));
        }
    }
    let modes = super::stages::mode_runs(experiment, &learned, &planned)?;
    let tracked = Tracked {
        modes,
        runs: per_mode,
        traces,
    };
    Ok(ExperimentOutcome::assemble(
        experiment,
        learned,
        planned,
        tracked,
        Vec::new(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_run_belongs_to_exactly_one_shard() {
        for n in 1..6 {
            for k in 0..40 {
                let owners = (1..=n)
                    .filter(|&i| Shard::new(i, n).unwrap().owns(k))
                    .count();
                assert_eq!(owners, 1, "run {k} of {n} shards");
            }
        }
    }

    #[test]
    fn a_split_has_at_most_as_many_shards_as_runs() {
        let huge = "1/18446744073709551615".parse::<Shard>().unwrap();
        for (shard, runs) in [(huge, 4), (Shard::new(1, 1_000_000_000_000).unwrap(), 4)] {
            let e = shard.check_runs(runs, "--shard").unwrap_err();
            assert!(e.is_bad_input() && e.to_string().contains("--shard"), "{e}");
        }
        let e = Shard::new(3, 5)
            .unwrap()
            .check_runs(4, "shard")
            .unwrap_err();
        assert!(e.to_string().contains("at most 4 shards"), "{e}");
        Shard::new(4, 4).unwrap().check_runs(4, "--shard").unwrap();
        let e = Shard::named(0, 2, "shard").unwrap_err();
        assert!(e.to_string().contains("`shard`"), "{e}");
    }

    /// A partial of shard `index`/`count` of `runs` runs per mode, with no runs, as a file.
    fn partial_text(index: usize, count: usize, runs: usize) -> String {
        PartialRuns {
            format: PARTIAL_FORMAT.into(),
            world_hash: "w".into(),
            plan_hash: "p".into(),
            shard: Shard { index, count },
            runs_per_mode: runs,
            world_file: Some("worlds/x.toml".into()),
            runs: Vec::new(),
            digest: String::new(),
            source: String::new(),
        }
        .to_json()
    }

    fn refusal(text: &str) -> String {
        let e = PartialRuns::from_json(text, "d/partial.json").unwrap_err();
        assert!(e.is_bad_input(), "{e}");
        let m = e.to_string();
        assert!(m.contains("d/partial.json") && !m.contains('\n'), "{m}");
        m
    }

    #[test]
    fn a_partial_reads_back_with_its_digest_whatever_the_key_order() {
        let text = partial_text(2, 3, 5);
        let p = PartialRuns::from_json(&text, "d/partial.json").unwrap();
        assert_eq!(p.digest, p.content_digest());
        assert_eq!(p.source(), "d/partial.json");
        assert_eq!(p.to_json(), text, "written back byte for byte");
        // serde_json::Value sorts the keys: the same content, the same digest.
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        PartialRuns::from_json(&v.to_string(), "d/partial.json").unwrap();
    }

    #[test]
    fn shard_fields_out_of_range_are_refused_by_name() {
        for (text, field) in [
            (partial_text(0, 2, 4), "shard.index"),
            (partial_text(3, 2, 4), "shard.index"),
            (partial_text(1, 0, 4), "shard.count"),
            (partial_text(1, 5, 4), "shard.count"),
            (partial_text(1, 1_000_000_000_000_000_000, 4), "shard.count"),
            (partial_text(1, usize::MAX, 4), "shard.count"),
            (partial_text(1, 1, 0), "runs_per_mode"),
        ] {
            let m = refusal(&text);
            assert!(m.contains(field), "{field}: {m}");
        }
        let float = partial_text(1, 2, 4).replace("\"count\":2", "\"count\":1e18");
        assert!(refusal(&float).contains("not a cl1 partial result"));
    }

    #[test]
    fn an_edited_partial_is_refused_by_its_digest() {
        let text = partial_text(1, 2, 4);
        for (from, to) in [
            ("\"plan_hash\":\"p\"", "\"plan_hash\":\"q\""),
            ("\"runs_per_mode\":4", "\"runs_per_mode\":3"),
            ("\"worlds/x.toml\"", "\"worlds/y.toml\""),
        ] {
            let edited = text.replace(from, to);
            assert_ne!(edited, text);
            assert!(refusal(&edited).contains("digest"), "{to}");
        }
        // No digest at all (a partial of the first format, or one cut off).
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let mut v = v.as_object().unwrap().clone();
        v.remove("digest");
        let without = serde_json::Value::Object(v).to_string();
        assert!(refusal(&without).contains("digest"));
    }

    #[test]
    fn shards_are_written_k_slash_n() {
        assert_eq!("2/8".parse::<Shard>().unwrap(), Shard::new(2, 8).unwrap());
        assert_eq!(Shard::new(3, 4).unwrap().to_string(), "3/4");
        for bad in ["0/4", "5/4", "1/0", "3", "a/b", "1/2/3"] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(
                e.is_bad_input() && e.to_string().contains("--shard"),
                "{bad}: {e}"
            );
        }
    }
}
