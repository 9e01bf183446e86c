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

    /// `Ok` when `command` can run on this file; else bad input naming every missing section.
    pub fn require(&self, command: Command) -> Result<()> {
        let missing = self.missing_for(command);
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

    /// One line for `cl1 check`: the commands the file feeds, and what the others lack.
    pub fn readiness(&self) -> String {
        let (ready, not): (Vec<Command>, Vec<Command>) = Command::ALL
            .into_iter()
            .partition(|c| self.missing_for(*c).is_empty());
        let mut line = ready
            .iter()
            .map(|c| c.as_str())
            .collect::<Vec<_>>()
            .join(", ");
        for c in not {
            line.push_str(&format!(
                "; not {} (needs {})",
                c.as_str(),
                sections(&self.missing_for(c))
            ));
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
