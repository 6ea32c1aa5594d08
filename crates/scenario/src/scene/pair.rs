//! `[lo, hi]` fields read as exactly two numbers: serde's fixed-size arrays stop after the
//! second element and toml then drops the rest silently (`band_rad_s = [0.5, 400, 500]` was
//! read as `[0.5, 400]`), so a third element is refused by name instead.

use serde::de::{self, Deserialize, Deserializer};

/// Deserialises an optional `[lo, hi]` pair, refusing any other length.
///
/// # Errors
/// A deserialisation error naming the length found.
pub fn option_pair<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    match Option::<Vec<f64>>::deserialize(d)? {
        None => Ok(None),
        Some(v) => match v.as_slice() {
            [lo, hi] => Ok(Some([*lo, *hi])),
            _ => Err(de::Error::invalid_length(
                v.len(),
                &"an array of exactly two numbers [low, high]",
            )),
        },
    }
}

/// Schema transform of the pair fields: `serde(default)` (needed by `deserialize_with` so
/// an absent pair is `None`) would otherwise show as `"default": null`, which no scene can
/// write; the plan's defaults come from the reference table.
pub fn no_null_default(schema: &mut schemars::Schema) {
    if schema
        .get("default")
        .is_some_and(serde_json::Value::is_null)
    {
        schema.remove("default");
    }
}

#[cfg(test)]
mod tests {
    #[derive(serde::Deserialize)]
    struct T {
        #[serde(default, deserialize_with = "super::option_pair")]
        band: Option<[f64; 2]>,
    }

    #[test]
    fn two_numbers_only() {
        let ok: T = toml::from_str("band = [0.5, 400.0]").expect("a pair");
        assert_eq!(ok.band, Some([0.5, 400.0]));
        let none: T = toml::from_str("").expect("absent");
        assert_eq!(none.band, None);
        for bad in ["band = [0.5, 400.0, 500.0]", "band = [1.0]", "band = []"] {
            let e = toml::from_str::<T>(bad).err().expect("refused");
            assert!(e.to_string().contains("exactly two numbers"), "{bad}: {e}");
        }
    }
}
