//! The `[[case]]` and `[[expect]]` rows.

use crate::schema::fields::FieldDefault::{Serde, Text};
use crate::schema::fields::Range::{Any, NonNegative, Positive};
use crate::schema::fields::{FieldRef, f, with_unit};

/// Every field of the `[[case]]` and `[[expect]]` tables.
pub(super) const CASE_EXPECT: &[FieldRef] = &[
    // [[case]]
    f(
        "case[].name",
        Any,
        Serde,
        "unique; 1–64 of A–Z a–z 0–9 _ - . (not first)",
        "\"step\"",
    ),
    f("case[].kind", Any, Serde, "", "\"sine_disturbance\""),
    with_unit(
        "rad/s (step) or N·m (disturbance)",
        f(
            "case[].amplitude",
            Any,
            Serde,
            "finite, |amplitude| ≤ 1.797e302",
            "1.0",
        ),
    ),
    f(
        "case[].start_s",
        NonNegative,
        Serde,
        "< the case's duration",
        "1.0",
    ),
    f(
        "case[].freq_rad_s",
        Positive,
        Serde,
        "`kind = \"sine_disturbance\"` only (required there)",
        "1.5",
    ),
    f(
        "case[].duration_s",
        Positive,
        Text("`sim.duration_s`"),
        "> `sim.dt_s`",
        "20.0",
    ),
    // [[expect]]
    f(
        "expect[].controller",
        Any,
        Text("every controller"),
        "a `[[controller]]` name",
        "\"proposed\"",
    ),
    f(
        "expect[].case",
        Any,
        Text("every case"),
        "a `[[case]]` name",
        "\"step\"",
    ),
    f("expect[].stable", Any, Serde, "", "true"),
    f(
        "expect[].settling_time_max_s",
        Positive,
        Serde,
        "step cases",
        "7.7",
    ),
    with_unit(
        "%",
        f(
            "expect[].overshoot_max_pct",
            NonNegative,
            Serde,
            "step cases",
            "5.0",
        ),
    ),
    with_unit(
        "rad/s",
        f(
            "expect[].peak_max",
            Positive,
            Serde,
            "disturbance cases",
            "12.0",
        ),
    ),
    with_unit(
        "rad/s",
        f("expect[].residual_max", Positive, Serde, "", "0.001"),
    ),
    f(
        "expect[].residual_ratio_max",
        Positive,
        Serde,
        "with `relative_to`",
        "0.01",
    ),
    f(
        "expect[].relative_to",
        Any,
        Serde,
        "a `[[controller]]` name; with `residual_ratio_max`",
        "\"baseline\"",
    ),
    f(
        "expect[].faster_than",
        Any,
        Serde,
        "a `[[controller]]` name; step cases",
        "\"baseline\"",
    ),
];
