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

/// Longest controller or case name (characters).
pub const MAX_NAME_CHARS: usize = 64;

/// A controller or case name: 1 to [`MAX_NAME_CHARS`] characters from `A–Z a–z 0–9 _ - .`,
/// not starting with `.` or `-`. Names become MCAP topics (`/loop/<controller>/<case>`),
/// frame ids and table cells, so a `/`, a control character or a terminal escape in one
/// would merge two runs' channels or reach the user's terminal raw; the refusal quotes the
/// name escaped and cut to 40 characters.
pub(crate) fn name(value: &str, field: FieldPath) -> Result<(), Issue> {
    if value.trim().is_empty() {
        return Err(Issue::new(field, "must not be empty"));
    }
    let shown = || {
        let cut: String = value.chars().take(40).collect();
        let more = if value.chars().count() > 40 {
            "…"
        } else {
            ""
        };
        format!("\"{}\"{more}", cut.escape_default())
    };
    let chars = value.chars().count();
    if chars > MAX_NAME_CHARS {
        return Err(Issue::new(
            field,
            format!(
                "{} is {chars} characters long; the limit is {MAX_NAME_CHARS}",
                shown()
            ),
        ));
    }
    let allowed = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
    if !value.chars().all(allowed) || value.starts_with(['.', '-']) {
        return Err(Issue::new(
            field,
            format!(
                "{} is not a name: use letters, digits, `_`, `-` and `.` (not first), \
                 at most {MAX_NAME_CHARS} characters",
                shown()
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod name_tests {
    use super::name;
    use crate::scene::FieldPath;

    #[test]
    fn names_are_short_plain_words() {
        let f = || FieldPath::key("case").index(0).then("name");
        for ok in ["step", "sine_disturbance", "pi-2", "v1.2", "A9"] {
            assert!(name(ok, f()).is_ok(), "{ok}");
        }
        let long = "x".repeat(65);
        for bad in [
            "",
            " ",
            "a/b",
            "..",
            ".hidden",
            "-flag",
            "a b",
            "tab\t",
            "nul\0",
            "\u{1b}]0;t\u{7}",
            "é",
            &long,
        ] {
            let e = name(bad, f()).expect_err(bad);
            let text = e.to_string();
            assert!(!text.contains('\u{1b}') && !text.contains('\0'), "{text:?}");
        }
        assert!(name(&"y".repeat(64), f()).is_ok());
    }
}
