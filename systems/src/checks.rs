//! Validation of scalar model parameters, reporting the parameter by its own name
//! ([`cl1::Error::setting`]) so that a world-file error points at the offending key.

use cl1::{Error, Result};

/// `value` must be a finite number.
pub(crate) fn finite(name: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::setting(
            name,
            format!("expected a finite number, got {value}"),
        ))
    }
}

/// `value` must be finite and strictly positive.
pub(crate) fn positive(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::setting(
            name,
            format!("expected a positive finite number, got {value}"),
        ))
    }
}

/// `value` must be finite and non-negative.
pub(crate) fn non_negative(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::setting(
            name,
            format!("expected a non-negative finite number, got {value}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_accepts_its_range_and_names_the_parameter_otherwise() {
        assert!(finite("a", -3.0).is_ok());
        assert!(positive("a", 1e-9).is_ok());
        assert!(non_negative("a", 0.0).is_ok());
        for (result, bad) in [
            (finite("a", f64::NAN), "NaN"),
            (finite("a", f64::INFINITY), "inf"),
            (positive("a", 0.0), "0"),
            (positive("a", f64::NAN), "NaN"),
            (non_negative("a", -1e-12), "-0.000000000001"),
            (non_negative("a", f64::INFINITY), "inf"),
        ] {
            match result {
                Err(Error::InvalidSetting { name, reason }) => {
                    assert_eq!(name, "a");
                    assert!(reason.contains(bad), "reason {reason:?} should quote {bad}");
                }
                other => panic!("expected InvalidSetting for {bad}, got {other:?}"),
            }
        }
    }
}
