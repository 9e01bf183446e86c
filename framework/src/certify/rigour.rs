//! What a certificate's rigour is: which constants are proven bounds and which are sampled,
//! as JSON entries, labels and one line for files and terminals.

use serde_json::{Value, json};

use super::certificate::TubeCertificate;
use super::constants::TubeConstants;
use super::directions::DirectionMethod;
use super::provenance::Method;

/// Every constant as `{"value", "method", "rigorous"}` (`reference_rate` is `null` when the
/// general form of `Δ_ẋ` is used).
pub fn constants_with_provenance(c: &TubeConstants) -> Value {
    let Value::Object(map) = serde_json::to_value(c).unwrap_or(Value::Null) else {
        return Value::Null;
    };
    let mut out = serde_json::Map::new();
    for (name, value) in map {
        if name == "provenance" || value.is_null() {
            continue;
        }
        let m = c.provenance.get(&name);
        out.insert(
            name,
            json!({ "value": value, "method": m.as_str(), "rigorous": m.rigorous() }),
        );
    }
    Value::Object(out)
}

/// [`sampled_constants`] as `"name (method)"` labels, as files and terminals show them.
pub fn sampled_labels(c: &TubeCertificate) -> Vec<String> {
    sampled_constants(c)
        .iter()
        .map(|(n, m)| format!("{n} ({})", m.as_str()))
        .collect()
}

/// One line on the rigour of certificates: "certificate: rigorous", or what is sampled
/// (each label once, sorted).
pub fn rigour_line<'a>(certificates: impl IntoIterator<Item = &'a TubeCertificate>) -> String {
    let mut sampled: Vec<String> = certificates.into_iter().flat_map(sampled_labels).collect();
    sampled.sort();
    sampled.dedup();
    if sampled.is_empty() {
        "certificate: rigorous".into()
    } else {
        format!("certificate: not rigorous; sampled: {}", sampled.join(", "))
    }
}

/// The constants of a certificate that are not proven bounds, with their methods.
pub fn sampled_constants(c: &TubeCertificate) -> Vec<(String, Method)> {
    let mut out = c.solution.constants.provenance.not_rigorous();
    if let Some(d) = &c.directions
        && d.method == DirectionMethod::SampledGrid
    {
        out.push(("directions".into(), Method::Sampled));
    }
    out
}
