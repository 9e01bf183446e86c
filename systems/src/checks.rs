//! Validation of scalar model parameters, reporting the parameter by its own name
//! ([`cl1::Error::setting`]) so that a world-file error points at the offending key.

use cl1::{Error, Result};

use cl1::limits::{MAX_MAGNITUDE, num};

/// `value` must be a finite number of magnitude at most [`MAX_MAGNITUDE`].
pub(crate) fn finite(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value.abs() <= MAX_MAGNITUDE {
        Ok(())
    } else {
        Err(Error::setting(
            name,
            format!(
                "expected a finite number of magnitude ≤ {}, got {}",
                num(MAX_MAGNITUDE),
                num(value)
            ),
        ))
    }
}

/// `value` must be strictly positive and at most [`MAX_MAGNITUDE`].
pub(crate) fn positive(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 && value <= MAX_MAGNITUDE {
        Ok(())
    } else {
        Err(Error::setting(
            name,
            format!(
                "expected a positive number ≤ {}, got {}",
                num(MAX_MAGNITUDE),
                num(value)
            ),
        ))
    }
}

/// `value` must be non-negative and at most [`MAX_MAGNITUDE`].
pub(crate) fn non_negative(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && (0.0..=MAX_MAGNITUDE).contains(&value) {
        Ok(())
    } else {
        Err(Error::setting(
            name,
            format!(
                "expected a non-negative number ≤ {}, got {}",
                num(MAX_MAGNITUDE),
                num(value)
            ),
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
            (non_negative("a", -1e-12), "-1e-12"),
            (finite("a", 1e308), "1e308"),
            (positive("a", 1e13), "1e13"),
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
