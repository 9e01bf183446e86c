//! The crate's one error type.
//!
//! Real failures are [`Error`] values with fields carrying the numbers that failed. Numerical
//! outcomes that are not bugs (a planner hitting its iteration limit, a Cholesky factor that
//! needed jitter) are *status values* carried in results, never errors.

use std::path::PathBuf;

use crate::input_error::SpecError;

/// Every failure the `cl1` library reports.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A world file (or another user-supplied document) is malformed or inconsistent.
    #[error("{0}")]
    Spec(Box<SpecError>),
    /// Two objects that must agree in size do not.
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    Dimension {
        /// What was being checked.
        what: String,
        /// The size that was required.
        expected: usize,
        /// The size that was supplied.
        got: usize,
    },
    /// A setting is outside its valid range.
    #[error("invalid setting `{name}`: {reason}")]
    InvalidSetting {
        /// The setting's name as the user wrote it.
        name: String,
        /// What was expected, with the offending value.
        reason: String,
    },
    /// The simulated state left the finite numbers (the closed loop diverged).
    #[error("simulation diverged at t = {time:.6} s: state {state:?} is not finite")]
    NonFiniteState {
        /// Simulation time at which the non-finite state appeared.
        time: f64,
        /// The offending state.
        state: Vec<f64>,
    },
    /// A controller returned a non-finite input.
    #[error("controller returned a non-finite input {input:?} at t = {time:.6} s")]
    NonFiniteInput {
        /// Simulation time of the control call.
        time: f64,
        /// The offending input.
        input: Vec<f64>,
    },
    /// A trajectory is malformed (unsorted times, mismatched lengths, ...).
    #[error("invalid trajectory: {0}")]
    Trajectory(String),
    /// A matrix that must be positive definite is not, even after the largest jitter.
    #[error("{what} is not positive definite even with a diagonal jitter of {jitter:e}")]
    NotPositiveDefinite {
        /// Which matrix.
        what: String,
        /// The largest jitter tried.
        jitter: f64,
    },
    /// A request that cannot be met (e.g. no bandwidth or adaptation rate achieves the asked
    /// tube); the details give the numbers.
    #[error("infeasible {what}: {details}")]
    Infeasible {
        /// What could not be achieved.
        what: String,
        /// The numbers.
        details: String,
    },
    /// A computation produced a NaN or an infinity where a number was to be reported
    /// (a prediction, a gradient, a bound, a likelihood): never written out as a result.
    #[error("{what} is not finite {at}")]
    NonFinite {
        /// What became non-finite, with its value where known (`prediction `mean_0` = NaN`).
        what: String,
        /// Where: the input point, row or output.
        at: String,
    },
    /// A data file (CSV) is malformed.
    #[error("{}", csv_message(path, *row, column.as_deref(), message))]
    Data {
        /// The file.
        path: PathBuf,
        /// 1-based line of the file, when known (the header is line 1).
        row: Option<usize>,
        /// The column's name (or 1-based index), when known.
        column: Option<String>,
        /// What is wrong and what was expected.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// A data file (a metric JSON, a CSV of states) is malformed.
    #[error("{path}: {message}")]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the line or field where known.
        message: String,
    },
    /// A plugin library was refused, or a plugin component could not be built.
    #[error("plugin {plugin}: {failure}")]
    Plugin {
        /// The library (its path) or plugin label.
        plugin: String,
        /// What failed.
        failure: crate::plugin::PluginFailure,
    },
    /// The work was asked to stop (SIGINT, SIGTERM) before it finished; nothing was written.
    #[error("interrupted by signal {signal}; nothing was written")]
    Interrupted {
        /// The signal number (2 for SIGINT, 15 for SIGTERM).
        signal: i32,
    },
    /// A simulated run of an experiment failed: which mode and run, with the failure.
    #[error("mode `{mode}`, run {run} (seed {seed}): {source}")]
    InRun {
        /// The mode's name.
        mode: String,
        /// The run index (0-based, as in runs.csv).
        run: usize,
        /// The run's seed.
        seed: u64,
        /// What failed.
        #[source]
        source: Box<Error>,
    },
    /// A world file names plugin libraries that are not trusted (not pinned, not named by
    /// the user); none was opened (issue #20, [`crate::plugin::trust`]).
    #[error("{0}")]
    Untrusted(Box<crate::plugin::trust::UntrustedPlugin>),
    /// Drawing a figure failed.
    #[error("figure {path}: {message}")]
    Figure {
        /// The figure being written.
        path: PathBuf,
        /// What the plotting backend reported.
        message: String,
    },
}

impl Error {
    /// Whether the failure is the user's input (exit status 2 in the CLI) rather than a
    /// failure of the computation itself.
    pub fn is_bad_input(&self) -> bool {
        if let Error::InRun { source, .. } = self {
            return source.is_bad_input();
        }
        matches!(
            self,
            Error::Spec(_)
                | Error::InvalidSetting { .. }
                | Error::Dimension { .. }
                | Error::Io { .. }
                | Error::Data { .. }
                | Error::Infeasible { .. }
                | Error::BadFile { .. }
                | Error::Plugin { .. }
                | Error::Untrusted(_)
        )
    }

    /// An [`Error::InvalidSetting`] with the given name and reason.
    pub fn setting(name: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidSetting {
            name: name.into(),
            reason: reason.into(),
        }
    }

    /// An [`Error::BadFile`] for `path`.
    pub fn bad_file(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Error::BadFile {
            path: path.into(),
            message: message.into(),
        }
    }

    /// An [`Error::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

impl From<SpecError> for Error {
    fn from(e: SpecError) -> Self {
        Error::Spec(Box::new(e))
    }
}

impl From<crate::plugin::trust::UntrustedPlugin> for Error {
    fn from(e: crate::plugin::trust::UntrustedPlugin) -> Self {
        Error::Untrusted(Box::new(e))
    }
}

fn csv_message(
    path: &std::path::Path,
    row: Option<usize>,
    column: Option<&str>,
    message: &str,
) -> String {
    let mut s = path.display().to_string();
    if let Some(r) = row {
        s.push_str(&format!(":{r}"));
    }
    if let Some(c) = column {
        s.push_str(&format!(": column `{c}`"));
    }
    format!("{s}: {message}")
}

/// `Result` with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
