//! What the figures call a system's coordinates: axis labels `name [unit]` from
//! [`ControlAffineSystem::state_names`] and [`ControlAffineSystem::state_units`], and how a
//! tube is described — `ρ` always as the bound on the state-space norm `‖x − x_d‖` (whose
//! coordinates mix units, so it has none), and `ρ_position` as a *position* tube with a length
//! unit only when both position coordinates share that unit.

use crate::system::ControlAffineSystem;

/// `name [unit]`, or `name` alone when the unit is empty. A leading `p_` (the built-in
/// systems' position prefix, `p_x`) is dropped: `p_x`, `m` gives `x [m]`.
pub fn coordinate_label(name: &str, unit: &str) -> String {
    let name = name.strip_prefix("p_").unwrap_or(name);
    if unit.is_empty() {
        name.to_string()
    } else {
        format!("{name} [{unit}]")
    }
}

/// The labels of a system's two position coordinates (the plane the world is drawn in).
#[derive(Debug, Clone, PartialEq)]
pub struct PositionLabels {
    axes: [String; 2],
    names: [String; 2],
    unit: String,
}

impl PositionLabels {
    /// The labels of `system`'s [`ControlAffineSystem::position_coordinates`]; a missing
    /// name or unit (a list shorter than the state) is `x_i` and no unit.
    pub fn of(system: &dyn ControlAffineSystem) -> Self {
        let (names, units) = (system.state_names(), system.state_units());
        let name = |i: usize| names.get(i).cloned().unwrap_or_else(|| format!("x_{i}"));
        let unit = |i: usize| units.get(i).cloned().unwrap_or_default();
        let [i, j] = system.position_coordinates();
        let shared = if unit(i) == unit(j) {
            unit(i)
        } else {
            String::new()
        };
        Self {
            axes: [
                coordinate_label(&name(i), &unit(i)),
                coordinate_label(&name(j), &unit(j)),
            ],
            names: [name(i), name(j)],
            unit: shared,
        }
    }

    /// Plane coordinates without names or units (`x`, `y`): what a figure shows when it is
    /// not told whose world it draws.
    pub fn unnamed() -> Self {
        Self {
            axes: ["x".into(), "y".into()],
            names: ["x".into(), "y".into()],
            unit: String::new(),
        }
    }

    /// The two axis labels.
    pub fn axes(&self) -> [&str; 2] {
        [&self.axes[0], &self.axes[1]]
    }

    /// The unit both position coordinates share, if they share one (empty otherwise).
    pub fn unit(&self) -> &str {
        &self.unit
    }

    /// A length in the plane with three decimals and the shared unit (`0.246 m`), or without
    /// one when the coordinates do not share a unit.
    pub fn length(&self, value: f64) -> String {
        if self.unit.is_empty() {
            format!("{value:.3}")
        } else {
            format!("{value:.3} {}", self.unit)
        }
    }

    /// The tube `ρ_position` around the plan: `position tube 0.246 m` when both coordinates
    /// share a unit, `(theta, omega) tube 0.246` when they do not.
    pub fn tube(&self, rho_position: f64) -> String {
        if self.unit.is_empty() {
            format!(
                "({}, {}) tube {}",
                self.names[0],
                self.names[1],
                self.length(rho_position)
            )
        } else {
            format!("position tube {}", self.length(rho_position))
        }
    }

    /// A decaying tube from `start` to `end`: `position tube 0.246 → 0.009 m`, or
    /// `(theta, omega) tube 0.246 → 0.009` when the coordinates do not share a unit.
    pub fn decaying_tube(&self, start: f64, end: f64) -> String {
        let range = if self.unit.is_empty() {
            format!("{start:.3} → {end:.3}")
        } else {
            format!("{start:.3} → {end:.3} {}", self.unit)
        };
        if self.unit.is_empty() {
            format!("({}, {}) tube {range}", self.names[0], self.names[1])
        } else {
            format!("position tube {range}")
        }
    }
}

/// `ρ = 0.460 on ‖x − x_d‖`: the certified (or nominal) bound on the state-space norm of the
/// tracking error, without a unit (the state's coordinates mix them).
pub fn state_tube(rho: f64) -> String {
    format!("ρ = {rho:.3} on ‖x − x_d‖")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_name_the_coordinate_and_its_unit() {
        assert_eq!(coordinate_label("p_x", "m"), "x [m]");
        assert_eq!(coordinate_label("theta", "rad"), "theta [rad]");
        assert_eq!(coordinate_label("x_0", ""), "x_0");
        assert_eq!(state_tube(0.46), "ρ = 0.460 on ‖x − x_d‖");
        let plane = PositionLabels::unnamed();
        assert_eq!(plane.axes(), ["x", "y"]);
        assert_eq!(plane.tube(0.25), "(x, y) tube 0.250");
        assert_eq!(
            plane.decaying_tube(0.25, 0.0094),
            "(x, y) tube 0.250 → 0.009"
        );
    }
}
