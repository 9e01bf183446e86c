//! `cl1 check` on a world file whose plugin libraries are not all trusted (issue #20): it
//! validates everything that does not need those libraries, says which components it could
//! not validate, and never opens an untrusted library.
//!
//! The untrusted libraries are bound unopened and their components become stand-ins
//! ([`crate::plugin::standin`]) that answer validation's questions exactly (dimensions) or
//! permissively (a stand-in system has the start's dimension, unbounded states, and puts
//! every state at a free point of the world). The full validation then runs unchanged, so
//! every section is checked as it would be with the libraries, except what needs their
//! components: those are listed. The experiment built with stand-ins is dropped here, never
//! returned, so nothing can run a stand-in.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Point2;

use super::experiment::{Experiment, from_toml, read_source, validate_admitted};
use super::locate::Locator;
use super::schema::WorldFile;
use super::trust::{self, AdmittedEntry};
use super::validate;
use crate::error::{Error, Result};
use crate::plugin::library_file::LibraryFile;
use crate::plugin::standin::StandInShape;
use crate::plugin::trust::{PluginTrust, UntrustedPlugin};
use crate::plugin::{PluginComponent, PluginSet};
use crate::world::World;

/// What checking a world file found.
#[derive(Debug)]
pub enum WorldCheck {
    /// Every plugin library was trusted: the file validated completely.
    Complete(Box<Experiment>),
    /// Some libraries are not trusted (and were not opened): everything else validated.
    Partial(Box<PartialCheck>),
}

/// A component (or check) that could not be validated because its library was not opened.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unvalidated {
    /// The world-file field (`system`, `learning.kernel`, …).
    pub field: String,
    /// Why: the factory and plugin, or what it is checked against.
    pub reason: String,
}

/// One `[[plugins]]` entry, as `cl1 check` reports it.
#[derive(Debug, Clone)]
pub struct EntryReport {
    /// The entry, resolved and decided.
    pub entry: AdmittedEntry,
    /// What the host read of an untrusted library file (nothing of it ran).
    pub file: Option<LibraryFile>,
}

/// The validation of a world file without its untrusted plugin libraries.
#[derive(Debug, Clone)]
pub struct PartialCheck {
    /// The world file.
    pub file: PathBuf,
    /// The experiment's name.
    pub name: String,
    /// Every `[[plugins]]` entry.
    pub plugins: Vec<EntryReport>,
    /// What could not be validated.
    pub unvalidated: Vec<Unvalidated>,
    /// The refusal to open the untrusted libraries (what `run`, `plan`, `certify` say).
    pub refusal: UntrustedPlugin,
}

/// The plugin a component names, if its library was left unopened.
fn unopened<'a>(
    component: Option<&'a PluginComponent>,
    plugins: &PluginSet,
) -> Option<&'a PluginComponent> {
    component.filter(|p| plugins.unopened(&p.plugin).is_some())
}

/// The components of `file` that come from unopened libraries, and what needs the system.
fn unvalidated(file: &WorldFile, plugins: &PluginSet) -> Vec<Unvalidated> {
    let from = |p: &PluginComponent| format!("`{}` of the plugin `{}`", p.name, p.plugin);
    let mut out = Vec::new();
    let system = unopened(file.system.plugin_component(), plugins);
    if let Some(p) = system {
        out.push(Unvalidated {
            field: "system".into(),
            reason: from(p),
        });
        out.push(Unvalidated {
            field: "world.start".into(),
            reason: "against the system's state bounds and position (its length and values \
                     are checked)"
                .into(),
        });
    }
    if let Some(t) = &file.truth {
        match unopened(t.plugin_component(), plugins) {
            Some(p) => out.push(Unvalidated {
                field: "truth".into(),
                reason: from(p),
            }),
            None if system.is_some() => out.push(Unvalidated {
                field: "truth".into(),
                reason: "against the system".into(),
            }),
            None => {}
        }
    }
    if system.is_some()
        && let Some(m) = &file.metric
    {
        out.push(Unvalidated {
            field: "metric".into(),
            reason: if m.file.is_some() {
                "the metric file, against the system (its presence is checked)".into()
            } else {
                "the synthesis preset, against the system (λ and the cap are checked)".into()
            },
        });
    }
    out.extend(unvalidated_sections(file, plugins, system.is_some()));
    out
}

/// [`unvalidated`]'s part for the learning, controller, planner and experiment sections
/// (`system_unopened`: the system comes from an unopened library).
fn unvalidated_sections(
    file: &WorldFile,
    plugins: &PluginSet,
    system_unopened: bool,
) -> Vec<Unvalidated> {
    let from = |p: &PluginComponent| format!("`{}` of the plugin `{}`", p.name, p.plugin);
    let mut out = Vec::new();
    if let Some(l) = &file.learning {
        if system_unopened {
            out.push(Unvalidated {
                field: "learning.inputs".into(),
                reason: "against the system's state dimension (checked against the start's \
                         length)"
                    .into(),
            });
            if l.directions.is_some() {
                out.push(Unvalidated {
                    field: "learning.directions".into(),
                    reason: "against the system's input dimension (checked among themselves)"
                        .into(),
                });
            }
        }
        if let Some(p) = unopened(l.kernel.plugin_component(), plugins) {
            out.push(Unvalidated {
                field: "learning.kernel".into(),
                reason: from(p),
            });
        }
    }
    if let Some(c) = &file.controller
        && let Some(p) = unopened(c.l1.filter.plugin_component(), plugins)
    {
        out.push(Unvalidated {
            field: "controller.l1.filter".into(),
            reason: from(p),
        });
    }
    if let Some(p) = file
        .planner
        .as_ref()
        .and_then(|p| unopened(p.plugin_component(), plugins))
    {
        out.push(Unvalidated {
            field: "planner".into(),
            reason: format!("{} (and its own tube_radius)", from(p)),
        });
    }
    if system_unopened && !file.experiment.initial_error.is_empty() {
        out.push(Unvalidated {
            field: "experiment.initial_error".into(),
            reason: "its state names, against the system's".into(),
        });
    }
    out
}

/// A point inside the world's bounds and outside every obstacle: the goal, else the
/// centre, else a point of a 9 × 9 grid (a world without one fails validation anyway).
fn free_point(file: &WorldFile) -> Point2<f64> {
    let w = &file.world;
    let (lo, hi) = (w.bounds.min, w.bounds.max);
    let centre = Point2::new(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]));
    let Ok(world) = World::new(w.bounds, w.obstacles.clone()) else {
        return centre;
    };
    let free = |p: &Point2<f64>| world.bounds().contains(p, 0.0) && world.clearance(p) >= 0.0;
    let goal = match w.goal.position.as_slice() {
        [x, y] => Some(Point2::new(*x, *y)),
        _ => None,
    };
    let grid = (1..10).flat_map(|i| {
        (1..10).map(move |j| {
            Point2::new(
                lo[0] + (hi[0] - lo[0]) * f64::from(i) / 10.0,
                lo[1] + (hi[1] - lo[1]) * f64::from(j) / 10.0,
            )
        })
    });
    goal.into_iter()
        .chain(std::iter::once(centre))
        .chain(grid)
        .find(free)
        .unwrap_or(centre)
}

/// The stand-in system for `file`'s unopened system plugin `p`.
fn shape(file: &WorldFile, p: &PluginComponent) -> StandInShape {
    let n = file.world.start.len();
    let mut names: Vec<String> = file
        .experiment
        .initial_error
        .keys()
        .filter(|k| *k != "position")
        .take(n)
        .cloned()
        .collect();
    let mut i = 0;
    while names.len() < n {
        let name = format!("x{i}");
        if !names.contains(&name) {
            names.push(name);
        }
        i += 1;
    }
    let input_dim = file
        .learning
        .as_ref()
        .and_then(|l| l.directions.as_ref())
        .and_then(|d| d.first())
        .map_or(1, |row| row.len().max(1));
    StandInShape {
        label: format!("{} (plugin `{}`, not opened)", p.name, p.plugin),
        state_dim: n,
        input_dim,
        state_names: names,
        free_point: free_point(file),
    }
}

impl Experiment {
    /// Checks the world file at `path` (`cl1 check`): with every plugin library trusted, as
    /// [`Experiment::load_trusting`]; otherwise everything that does not need the untrusted
    /// libraries, which are never opened (the trusted ones are).
    pub fn inspect(path: impl AsRef<Path>, trust: &PluginTrust) -> Result<WorldCheck> {
        let path = path.as_ref();
        let src = read_source(path)?;
        let locator = Locator::new(&src);
        let file: WorldFile =
            toml::from_str(&src).map_err(|e| from_toml(&e, &src, path, &locator))?;
        let admitted = trust::admit(
            path,
            &locator,
            &file.plugins,
            trust,
            file.limits.max_plugin_bytes,
        )?;
        let Some(refusal) = trust::refusal(path, &locator, &admitted) else {
            return validate_admitted(&src, path, &locator, file, &admitted)
                .map(|e| WorldCheck::Complete(Box::new(e)));
        };
        let mut plugins = trust::bind(path, &locator, &admitted)?;
        if let Some(p) = unopened(file.system.plugin_component(), &plugins) {
            if file.world.start.is_empty() {
                let pos = locator.position_of("world.start");
                return Err(crate::input_error::SpecError {
                    file: path.to_path_buf(),
                    line: pos.map(|p| p.0),
                    column: pos.map(|p| p.1),
                    field: Some("world.start".into()),
                    message: "expected the initial state, one value per state coordinate".into(),
                }
                .into());
            }
            plugins.set_stand_in_system(shape(&file, p));
        }
        let unvalidated = unvalidated(&file, &plugins);
        let name = file.name.clone();
        let ctx = validate::Context {
            path,
            locator: &locator,
            plugins: &plugins,
        };
        // Validated with stand-ins, then dropped: nothing can run them.
        drop(validate::check(file, &ctx, String::new())?);
        let mut reports = Vec::with_capacity(admitted.len());
        for entry in admitted {
            let file = match entry.grant {
                Some(_) => None,
                None => Some(
                    LibraryFile::read_limited(&entry.library, entry.max_bytes)
                        .map_err(|e| Error::io(&entry.library, e))?,
                ),
            };
            reports.push(EntryReport { entry, file });
        }
        Ok(WorldCheck::Partial(Box::new(PartialCheck {
            file: path.to_path_buf(),
            name,
            plugins: reports,
            unvalidated,
            refusal,
        })))
    }
}

impl PartialCheck {
    /// What was checked, library by library, and what was not (several lines).
    pub fn report(&self) -> String {
        let mut s = String::new();
        let row = |s: &mut String, k: &str, v: &str| {
            let _ = writeln!(s, "{k:<12}{v}");
        };
        row(&mut s, "world file", &self.file.display().to_string());
        row(&mut s, "experiment", &self.name);
        for r in &self.plugins {
            let e = &r.entry;
            let key = format!("plugins[{}]", e.index);
            match (&r.file, e.grant) {
                (_, Some(grant)) => row(
                    &mut s,
                    &key,
                    &format!(
                        "`{}`: {}, trusted ({grant}), opened",
                        e.name,
                        e.library.display()
                    ),
                ),
                (Some(f), None) => {
                    row(
                        &mut s,
                        &key,
                        &format!(
                            "`{}`: {}, {} bytes, sha256 {}: NOT TRUSTED, not opened",
                            e.name,
                            f.path.display(),
                            f.size,
                            f.sha256
                        ),
                    );
                    row(&mut s, "", &format!("declares {}", f.declaration_line()));
                }
                (None, None) => row(&mut s, &key, &format!("`{}`: not trusted", e.name)),
            }
        }
        let _ = writeln!(
            s,
            "validated   every section against the schema, and every check that does not need \
             the untrusted libraries"
        );
        if self.unvalidated.is_empty() {
            let _ = writeln!(
                s,
                "not validated: nothing (no component comes from an untrusted library)"
            );
            return s;
        }
        let _ = writeln!(s, "not validated (their plugin library is not trusted):");
        let width = self
            .unvalidated
            .iter()
            .map(|u| u.field.len())
            .max()
            .unwrap_or(0);
        for u in &self.unvalidated {
            let _ = writeln!(s, "  {:<width$}  {}", u.field, u.reason);
        }
        s
    }
}
