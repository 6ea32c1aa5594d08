//! Parameter checks shared by every flexarm crate: one typed error, one set of messages.
//!
//! ```text
//! check_positive("dt_s", 0.0)  ──▶ Err(InvalidParameter { name: "dt_s", value: 0, allowed: "finite and > 0" })
//!                                   └─▶ `?` into flexarm_control::Error / flexarm_plant::Error / flexarm_ident::Error
//! ```
//! Each crate's error enum has an `InvalidParameter { name, value, allowed }` variant with
//! the same message and a `From<InvalidParameter>` conversion, so these checks work with `?`
//! in every crate.

/// A number as messages show it: Rust's shortest round-trip form, in scientific notation
/// outside `1e-4 ≤ |v| < 1e16` (`Display` alone writes 1e-300 with 300 digits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v == 0.0 || !v.is_finite() || (1e-4..1e16).contains(&v.abs()) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

/// A parameter outside the range it is allowed to take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid parameter `{name}` = {}: must be {allowed}", Num(*value))]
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

    #[test]
    fn numbers_in_messages_are_short() {
        use super::Num;
        for (v, text) in [
            (0.0, "0"),
            (-0.0, "-0"),
            (1.5, "1.5"),
            (1e-4, "0.0001"),
            (35.250968444262064, "35.250968444262064"),
            (1e-300, "1e-300"),
            (-2.5e-7, "-2.5e-7"),
            (1e16, "1e16"),
            (4294967296.0, "4294967296"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(Num(v).to_string(), text);
        }
        let e = super::InvalidParameter::new("x", 1e-300, "> 1");
        assert_eq!(e.to_string(), "invalid parameter `x` = 1e-300: must be > 1");
    }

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
