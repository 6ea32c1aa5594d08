//! Parameter checks shared by every flexarm crate: one typed error, one set of messages.
//!
//! ```text
//! check_positive("dt_s", 0.0)  ──▶ Err(InvalidParameter { name: "dt_s", value: 0, allowed: "finite and > 0" })
//!                                   └─▶ `?` into flexarm_control::Error / flexarm_plant::Error / flexarm_ident::Error
//! ```
//! Each crate's error enum has an `InvalidParameter { name, value, allowed }` variant with
//! the same message and a `From<InvalidParameter>` conversion, so these checks work with `?`
//! in every crate.

/// A parameter outside the range it is allowed to take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid parameter `{name}` = {value}: must be {allowed}")]
pub struct InvalidParameter {
    /// Name of the parameter (with its path and unit suffix, e.g. `delay.input_delay_s`).
    pub name: String,
    /// The value that was given.
    pub value: f64,
    /// The allowed range, in words (e.g. `> 0`, `in (0, 1)`).
    pub allowed: String,
}

impl InvalidParameter {
    /// `name` = `value` is not allowed; it must be `allowed`.
    pub fn new(name: impl Into<String>, value: f64, allowed: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            value,
            allowed: allowed.into(),
        }
    }
}

/// Checks that `value` is finite and strictly positive (`allowed`: "finite and > 0").
///
/// # Errors
/// [`InvalidParameter`] naming `name` otherwise.
pub fn check_positive(name: &str, value: f64) -> Result<(), InvalidParameter> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InvalidParameter::new(name, value, "finite and > 0"))
    }
}

/// Checks that `value` is finite and non-negative (`allowed`: "finite and >= 0").
///
/// # Errors
/// [`InvalidParameter`] naming `name` otherwise.
pub fn check_non_negative(name: &str, value: f64) -> Result<(), InvalidParameter> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(InvalidParameter::new(name, value, "finite and >= 0"))
    }
}

/// Gives a crate's error enum (with an `InvalidParameter { name, value, allowed }` variant)
/// the shorthand `Error::invalid(name, value, allowed)` and `From<InvalidParameter>`, so the
/// shared checks of this module work with `?` in every crate: one definition for the
/// workspace.
#[macro_export]
macro_rules! impl_invalid_parameter {
    ($error:ident) => {
        impl $error {
            /// Shorthand for the `InvalidParameter` variant.
            pub fn invalid(
                name: impl Into<String>,
                value: f64,
                allowed: impl Into<String>,
            ) -> Self {
                $crate::check::InvalidParameter::new(name, value, allowed).into()
            }
        }

        /// The shared parameter error becomes the `InvalidParameter` variant (same fields,
        /// same message).
        impl From<$crate::check::InvalidParameter> for $error {
            fn from(e: $crate::check::InvalidParameter) -> Self {
                Self::InvalidParameter {
                    name: e.name,
                    value: e.value,
                    allowed: e.allowed,
                }
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_parameter_and_the_range() {
        assert!(check_positive("dt_s", 1e-3).is_ok());
        let e = check_positive("dt_s", 0.0).expect_err("zero");
        assert_eq!(
            e.to_string(),
            "invalid parameter `dt_s` = 0: must be finite and > 0"
        );
        assert!(check_positive("dt_s", f64::NAN).is_err());
        assert!(check_non_negative("delay_s", 0.0).is_ok());
        let e = check_non_negative("delay_s", -1.0).expect_err("negative");
        assert_eq!(e.allowed, "finite and >= 0");
        assert!(check_non_negative("delay_s", f64::INFINITY).is_err());
    }
}
