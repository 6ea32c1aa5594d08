//! Range checks that name the scene field: each returns an [`Issue`] with the value and what
//! is allowed (the positive and non-negative checks are the workspace's shared ones).

use flexarm_control::check::Num;

use crate::scene::{FieldPath, Issue};

pub(crate) fn required<T>(value: Option<T>, field: FieldPath) -> Result<T, Issue> {
    value.ok_or_else(|| Issue::new(field, "is required here"))
}

/// The shared check ([`flexarm_control::check`]) as an issue naming the scene field.
fn shared(
    check: fn(&str, f64) -> Result<(), flexarm_control::check::InvalidParameter>,
    value: f64,
    field: FieldPath,
) -> Result<(), Issue> {
    check("value", value)
        .map_err(|e| Issue::new(field, format!("is {}; must be {}", Num(e.value), e.allowed)))
}

pub(crate) fn positive(value: f64, field: FieldPath) -> Result<(), Issue> {
    shared(flexarm_control::check::check_positive, value, field)
}

pub(crate) fn non_negative(value: f64, field: FieldPath) -> Result<(), Issue> {
    shared(flexarm_control::check::check_non_negative, value, field)
}

pub(crate) fn open_unit(value: f64, field: FieldPath) -> Result<(), Issue> {
    if value.is_finite() && value > 0.0 && value < 1.0 {
        Ok(())
    } else {
        Err(Issue::new(
            field,
            format!("is {}; must be in (0, 1)", Num(value)),
        ))
    }
}

pub(crate) fn in_range(
    value: f64,
    lo: f64,
    hi: f64,
    field: FieldPath,
    allowed: &str,
) -> Result<(), Issue> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Issue::new(
            field,
            format!("is {}; must be {allowed}", Num(value)),
        ))
    }
}

pub(crate) fn opt(
    value: Option<f64>,
    field: FieldPath,
    check: fn(f64, FieldPath) -> Result<(), Issue>,
) -> Result<(), Issue> {
    value.map_or(Ok(()), |v| check(v, field))
}

/// A delay must be ≥ 0 and a whole number of samples of `dt_s`: the workspace's one rule,
/// [`flexarm_control::samples::whole_samples`].
pub(crate) fn whole_samples(value: f64, dt_s: f64, field: FieldPath) -> Result<(), Issue> {
    flexarm_control::samples::whole_samples(value, dt_s)
        .map(|_| ())
        .map_err(|e| Issue::new(field, e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_samples_accepts_rounding_noise_only() {
        let f = || FieldPath::key("delay").then("input_s");
        assert!(whole_samples(0.1, 0.001, f()).is_ok());
        assert!(whole_samples(0.3, 0.001, f()).is_ok());
        assert!(whole_samples(0.0, 0.001, f()).is_ok());
        assert!(whole_samples(0.1005, 0.001, f()).is_err());
        assert!(whole_samples(-0.1, 0.001, f()).is_err());
    }

    #[test]
    fn ranges_name_the_value() {
        let f = || FieldPath::key("motor").then("damping");
        let err = open_unit(-0.0, f()).expect_err("not in (0, 1)");
        assert!(err.message.contains("(0, 1)"), "{}", err.message);
        assert!(positive(f64::NAN, f()).is_err());
        assert!(non_negative(0.0, f()).is_ok());
        assert!(required::<f64>(None, f()).is_err());
    }
}
