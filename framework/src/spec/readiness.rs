//! Which commands a checked world file can feed: `cl1 check` lists them, and each command
//! asks first, so a file that lacks a section is refused before any work with every missing
//! section named.

use super::experiment::Experiment;
use crate::error::{Error, Result};

/// A command that consumes a world file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Command {
    /// `cl1 render`: the world alone.
    Render,
    /// `cl1 plan`: needs a planner.
    Plan,
    /// `cl1 certify`: a metric, the learning settings, a truth to draw data from, a controller.
    Certify,
    /// `cl1 run`: what `certify` needs and a planner.
    Run,
}

impl Command {
    /// Every command, in the order `cl1 check` lists them.
    pub const ALL: [Command; 4] = [
        Command::Render,
        Command::Plan,
        Command::Certify,
        Command::Run,
    ];

    /// The command's name.
    pub fn as_str(self) -> &'static str {
        match self {
            Command::Render => "render",
            Command::Plan => "plan",
            Command::Certify => "certify",
            Command::Run => "run",
        }
    }
}

impl Experiment {
    /// The sections `command` needs that this world file lacks (empty: it can run).
    pub fn missing_for(&self, command: Command) -> Vec<&'static str> {
        let mut missing = Vec::new();
        let learns = matches!(command, Command::Certify | Command::Run);
        if learns {
            if self.metric.is_none() {
                missing.push("metric");
            }
            if self.learning.is_none() {
                missing.push("learning");
            }
            // Data are drawn from the truth for every positive batch and for a fit.
            let draws = self
                .learning
                .as_ref()
                .is_some_and(|l| l.batches.iter().any(|&n| n > 0) || l.fit.is_some());
            if draws && self.truth.is_none() {
                missing.push("truth");
            }
            if self.controller.is_none() {
                missing.push("controller");
            }
        }
        if matches!(command, Command::Plan | Command::Run) && self.planner.is_none() {
            missing.push("planner");
        }
        missing
    }

    /// Why `certify` and `run` would refuse this file's controller for its system even with
    /// every section present (the piecewise-constant law for a `B` that is not constant), as
    /// they say it; `None` when they would not.
    pub fn law_refusal(&self) -> Option<Error> {
        let c = self.controller.as_ref()?;
        let piecewise_constant = matches!(c.law, crate::l1::AdaptationLaw::PiecewiseConstant);
        crate::experiment::check_piecewise_constant_law(self, piecewise_constant).err()
    }

    /// `Ok` when `command` can run on this file; else bad input naming every missing section,
    /// or the law refusal of [`law_refusal`](Self::law_refusal).
    pub fn require(&self, command: Command) -> Result<()> {
        let missing = self.missing_for(command);
        if missing.is_empty()
            && matches!(command, Command::Certify | Command::Run)
            && let Some(refusal) = self.law_refusal()
        {
            return Err(refusal);
        }
        match missing.first() {
            None => Ok(()),
            Some(first) => Err(Error::setting(
                *first,
                format!(
                    "`cl1 {}` needs the section{} {} in {}",
                    command.as_str(),
                    if missing.len() > 1 { "s" } else { "" },
                    sections(&missing),
                    self.file.display()
                ),
            )),
        }
    }

    /// One line for `cl1 check`: the commands the file feeds, and what the others lack (or,
    /// for `certify` and `run` with every section present, why they would refuse it).
    pub fn readiness(&self) -> String {
        let refusal = self.law_refusal().map(|e| e.to_string());
        let refused =
            |c: Command| matches!(c, Command::Certify | Command::Run) && refusal.is_some();
        let (ready, not): (Vec<Command>, Vec<Command>) = Command::ALL
            .into_iter()
            .partition(|c| self.missing_for(*c).is_empty() && !refused(*c));
        let mut line = ready
            .iter()
            .map(|c| c.as_str())
            .collect::<Vec<_>>()
            .join(", ");
        for c in not {
            let missing = self.missing_for(c);
            let why = match (&refusal, missing.is_empty()) {
                (Some(r), true) => r.clone(),
                _ => format!("needs {}", sections(&missing)),
            };
            line.push_str(&format!("; not {} ({why})", c.as_str()));
        }
        line
    }
}

fn sections(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("[{n}]"))
        .collect::<Vec<_>>()
        .join(", ")
}
