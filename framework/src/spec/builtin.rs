//! The built-in components linked into this binary, by kind: what typetag registered for
//! each world-file component trait.

use super::{FilterSpec, KernelSpec, PlannerSpec, SystemSpec, UncertaintySpec};
use crate::plugin::ComponentKind;

/// The names typetag knows for one component trait, read from its "unknown variant" message
/// (typetag keeps no public list); `plugin` (the dispatch to plugin libraries) is left out.
fn typetag_names(message: &str) -> Vec<String> {
    let Some((_, expected)) = message.split_once("expected") else {
        return Vec::new();
    };
    expected
        .split('`')
        .skip(1)
        .step_by(2)
        .filter(|n| *n != "plugin")
        .map(str::to_string)
        .collect()
}

/// Every built-in (typetag-registered) component linked into this binary, by kind.
pub fn builtin_components() -> Vec<(ComponentKind, String)> {
    const PROBE: &str = "\u{1}cl1-probe";
    fn names<T: ?Sized>(parse: fn(serde_json::Value) -> serde_json::Result<Box<T>>) -> Vec<String> {
        match parse(serde_json::json!({ "type": PROBE })) {
            Ok(_) => Vec::new(),
            Err(e) => typetag_names(&e.to_string()),
        }
    }
    let per_kind = [
        (
            ComponentKind::System,
            names::<dyn SystemSpec>(serde_json::from_value),
        ),
        (
            ComponentKind::Uncertainty,
            names::<dyn UncertaintySpec>(serde_json::from_value),
        ),
        (
            ComponentKind::Kernel,
            names::<dyn KernelSpec>(serde_json::from_value),
        ),
        (
            ComponentKind::Planner,
            names::<dyn PlannerSpec>(serde_json::from_value),
        ),
        (
            ComponentKind::Filter,
            names::<dyn FilterSpec>(serde_json::from_value),
        ),
    ];
    per_kind
        .into_iter()
        .flat_map(|(k, ns)| ns.into_iter().map(move |n| (k, n)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typetag_names_are_read_from_the_unknown_variant_message() {
        let m = "unknown variant `x`, expected one of `altro`, `bit_star`, `plugin`";
        assert_eq!(typetag_names(m), vec!["altro", "bit_star"]);
        assert_eq!(
            typetag_names("unknown variant `x`, expected `first_order`"),
            vec!["first_order"]
        );
        assert!(typetag_names("something else").is_empty());
    }

    #[test]
    fn the_framework_builtins_are_listed() {
        let all = builtin_components();
        for (kind, name) in [
            (ComponentKind::Kernel, "squared_exponential"),
            (ComponentKind::Filter, "first_order"),
            (ComponentKind::Planner, "altro"),
            (ComponentKind::Planner, "bit_star"),
        ] {
            assert!(
                all.iter().any(|(k, n)| *k == kind && n == name),
                "{kind} {name} in {all:?}"
            );
        }
        assert!(!all.iter().any(|(_, n)| n == "plugin"));
    }
}
