//! The scene reference table: for every field of the scene format, its allowed range (as the
//! plan checks it: [`crate::plan`]), its default when the plan fills one in, its unit when the
//! field name does not carry it, and an example. The field names, types, descriptions (the
//! doc comments) and serde defaults come from the scene structs themselves (schemars); this
//! table adds what only the plan knows. Its ranges are tested against the plan: a value just
//! outside each range must be refused by `ScenePlan::new` naming that very field
//! (`tests/scene_schema.rs`), and every field of the format must have an entry here.
//!
//! Paths: `section.field`, with `[]` for an array of tables (`controller[].a`,
//! `arm.segment[].mass_kg`).

/// The range a number must lie in, as far as one field alone decides it (conditions on other
/// fields are in [`FieldRef::note`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// Any value of the type.
    Any,
    /// `> 0`.
    Positive,
    /// `≥ 0`.
    NonNegative,
    /// `(0, 1)`.
    OpenUnit,
    /// `[0, 1)`.
    UnitFromZero,
    /// `≥ min`.
    AtLeast(f64),
    /// `[min, max]`.
    Between(f64, f64),
    /// `(0, max]`.
    PositiveAtMost(f64),
    /// Every item of the array `> 0`.
    PositiveItems,
}

impl Range {
    /// As text: `> 0`, `[1, 1000]`, …, or `None` for [`Range::Any`].
    #[must_use]
    pub fn text(self) -> Option<String> {
        let n = |x: f64| {
            if x.abs() >= 1e5 {
                format!("{x:e}")
            } else {
                format!("{x}")
            }
        };
        Some(match self {
            Self::Any => return None,
            Self::Positive => "> 0".into(),
            Self::NonNegative => "≥ 0".into(),
            Self::OpenUnit => "(0, 1)".into(),
            Self::UnitFromZero => "[0, 1)".into(),
            Self::AtLeast(min) => format!("≥ {}", n(min)),
            Self::Between(lo, hi) => format!("[{}, {}]", n(lo), n(hi)),
            Self::PositiveAtMost(hi) => format!("(0, {}]", n(hi)),
            Self::PositiveItems => "each > 0".into(),
        })
    }

    /// The JSON Schema keywords of the range (draft 7).
    #[must_use]
    pub fn keywords(self) -> Vec<(&'static str, f64)> {
        match self {
            Self::Any | Self::PositiveItems => Vec::new(),
            Self::Positive => vec![("exclusiveMinimum", 0.0)],
            Self::NonNegative => vec![("minimum", 0.0)],
            Self::OpenUnit => vec![("exclusiveMinimum", 0.0), ("exclusiveMaximum", 1.0)],
            Self::UnitFromZero => vec![("minimum", 0.0), ("exclusiveMaximum", 1.0)],
            Self::AtLeast(min) => vec![("minimum", min)],
            Self::Between(lo, hi) => vec![("minimum", lo), ("maximum", hi)],
            Self::PositiveAtMost(hi) => vec![("exclusiveMinimum", 0.0), ("maximum", hi)],
        }
    }

    /// Values just outside the range (the plan must refuse each), for the tests.
    #[must_use]
    pub fn outside(self) -> Vec<f64> {
        match self {
            Self::Any => Vec::new(),
            Self::Positive | Self::PositiveItems => vec![0.0, -1.0],
            Self::NonNegative => vec![-0.5],
            Self::OpenUnit => vec![0.0, 1.0],
            Self::UnitFromZero => vec![-0.1, 1.0],
            Self::AtLeast(min) => vec![min - 1.0],
            Self::Between(lo, hi) => vec![lo - 1.0, hi + 1.0],
            Self::PositiveAtMost(hi) => vec![0.0, hi * 2.0],
        }
    }
}

/// A default the plan fills in when the field is absent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FieldDefault {
    /// None beyond serde's (shown from the schema), or the field is required.
    Serde,
    /// A number (also written into the JSON Schema's `default`).
    Number(f64),
    /// A rule in words (e.g. `length_m/2`).
    Text(&'static str),
}

/// One row of the reference table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldRef {
    /// The field's path (see the module docs).
    pub path: &'static str,
    /// The unit when the field name does not end in one (see [`super::unit_of`]).
    pub unit: Option<&'static str>,
    /// The range of the value alone.
    pub range: Range,
    /// Conditions involving other fields, or when the field applies.
    pub note: &'static str,
    /// The default the plan fills in.
    pub default: FieldDefault,
    /// An example value, as TOML.
    pub example: &'static str,
}

const fn f(
    path: &'static str,
    range: Range,
    default: FieldDefault,
    note: &'static str,
    example: &'static str,
) -> FieldRef {
    FieldRef {
        path,
        unit: None,
        range,
        note,
        default,
        example,
    }
}

const fn with_unit(unit: &'static str, r: FieldRef) -> FieldRef {
    FieldRef {
        unit: Some(unit),
        ..r
    }
}

mod table;

pub use table::all;

/// The entry of `path`, if the table has one.
#[must_use]
pub fn find(path: &str) -> Option<&'static FieldRef> {
    all().find(|f| f.path == path)
}
