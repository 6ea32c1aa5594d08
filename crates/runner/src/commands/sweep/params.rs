//! Editing a scene's value tree: a dotted parameter path set to a number.

use anyhow::{Result, bail};

/// Sets `path` (dotted; an array element by its `name` — `controller`, `case` — or by its
/// index from 0 — `arm.segment.1.mass_kg`, `band_rad_s.0`) in a scene
/// value tree; returns the value written (rounded for an integer field).
///
/// # Errors
/// A key before the last that does not exist (naming what exists), or one that is not a table
/// or an array, or a last key whose present value is not a number.
pub fn set_param(root: &mut toml::Table, path: &str, value: f64) -> Result<f64> {
    let keys: Vec<&str> = path.split('.').collect();
    let Some((last, parents)) = keys.split_last() else {
        bail!("`{path}`: empty parameter path");
    };
    let mut table: &mut toml::Table = root;
    let mut k = 0;
    while k < parents.len() {
        let key = parents[k];
        let here = keys[..k].join(".");
        let known = |t: &toml::Table| t.keys().cloned().collect::<Vec<_>>().join(", ");
        if !table.contains_key(key) {
            let at = if here.is_empty() {
                "the scene".into()
            } else {
                format!("`{here}`")
            };
            bail!("`{path}`: {at} has no `{key}` (it has: {})", known(table));
        }
        let Some(next) = table.get_mut(key) else {
            bail!("`{path}`: no `{key}`");
        };
        match next {
            toml::Value::Table(t) => {
                table = t;
                k += 1;
            }
            toml::Value::Array(items) => {
                let Some(sel) = keys.get(k + 1) else {
                    bail!("`{path}`: `{key}` is an array; name an element");
                };
                // An element by its `name` (controllers, cases), else by its index (the
                // unnamed `[[arm.segment]]`, `[[arm.mode]]`, … and plain arrays).
                let by_name = items
                    .iter()
                    .position(|v| v.get("name").and_then(toml::Value::as_str) == Some(*sel));
                let pos =
                    by_name.or_else(|| sel.parse::<usize>().ok().filter(|&i| i < items.len()));
                let Some(pos) = pos else {
                    let names: Vec<String> = items
                        .iter()
                        .enumerate()
                        .map(|(i, v)| {
                            v.get("name")
                                .and_then(toml::Value::as_str)
                                .map_or_else(|| i.to_string(), str::to_string)
                        })
                        .collect();
                    bail!(
                        "`{path}`: `{key}` has no element `{sel}` (it has: {})",
                        names.join(", ")
                    );
                };
                if k + 1 == parents.len() {
                    // The element itself is the value (an array of numbers).
                    return set_leaf(&mut items[pos], path, value);
                }
                match &mut items[pos] {
                    toml::Value::Table(t) => {
                        table = t;
                        k += 2;
                    }
                    _ => bail!("`{path}`: `{key}.{sel}` is not a table"),
                }
            }
            _ => bail!("`{path}`: `{key}` is a value, not a table"),
        }
    }
    match table.get_mut(*last) {
        Some(v) => set_leaf(v, path, value),
        None => {
            table.insert((*last).to_string(), toml::Value::Float(value));
            Ok(value)
        }
    }
}

fn set_leaf(slot: &mut toml::Value, path: &str, value: f64) -> Result<f64> {
    match slot {
        toml::Value::Integer(_) => {
            let r = value.round();
            *slot = toml::Value::Integer(r as i64);
            Ok(r)
        }
        toml::Value::Float(_) => {
            *slot = toml::Value::Float(value);
            Ok(value)
        }
        other => bail!(
            "`{path}`: is a {} in the scene, not a number",
            other.type_str()
        ),
    }
}

/// Sets `sim.duration_s` and every case's `duration_s` (where the case has one).
///
/// # Errors
/// As [`set_param`].
pub fn set_duration(tree: &mut toml::Table, duration_s: f64) -> Result<()> {
    set_param(tree, "sim.duration_s", duration_s)?;
    if let Some(toml::Value::Array(cases)) = tree.get_mut("case") {
        for c in cases.iter_mut() {
            if let toml::Value::Table(t) = c
                && t.contains_key("duration_s")
            {
                t.insert("duration_s".into(), toml::Value::Float(duration_s));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_param_walks_tables_named_elements_and_indices() {
        let mut t: toml::Table = r#"
[arm]
gain = 20.0
segments = 1
[identification]
band_rad_s = [0.5, 400.0]
[[controller]]
name = "p"
a = 1.0
[[controller]]
name = "b"
"#
        .parse()
        .expect("toml");
        assert_eq!(set_param(&mut t, "arm.gain", 12.5).expect("gain"), 12.5);
        assert_eq!(
            set_param(&mut t, "arm.segments", 2.6).expect("segments"),
            3.0
        );
        set_param(&mut t, "controller.b.gain_hat", 7.0).expect("new key");
        set_param(&mut t, "identification.band_rad_s.1", 300.0).expect("index");
        assert_eq!(t["arm"]["gain"].as_float(), Some(12.5));
        assert_eq!(t["arm"]["segments"].as_integer(), Some(3));
        assert_eq!(t["controller"][1]["gain_hat"].as_float(), Some(7.0));
        assert_eq!(t["identification"]["band_rad_s"][1].as_float(), Some(300.0));
        let e = set_param(&mut t, "controller.x.a", 1.0).expect_err("no element");
        assert!(e.to_string().contains("no element `x`"), "{e}");
        let e = set_param(&mut t, "motor.damping", 1.0).expect_err("no table");
        assert!(e.to_string().contains("no `motor`"), "{e}");
        assert!(set_param(&mut t, "controller.p.name", 1.0).is_err());
    }

    /// Unnamed arrays of tables (`[[arm.segment]]`) are addressed by index; a name wins
    /// over an index, and an index past the end is refused listing the elements.
    #[test]
    fn unnamed_tables_are_addressed_by_index() {
        let mut t: toml::Table = r#"
[arm]
hub_inertia_kg_m2 = 0.0047
[[arm.segment]]
mass_kg = 0.076
[[arm.segment]]
mass_kg = 0.338
[[controller]]
name = "1"
a = 1.0
[[controller]]
name = "p"
a = 2.0
"#
        .parse()
        .expect("toml");
        set_param(&mut t, "arm.segment.1.mass_kg", 0.5).expect("index");
        assert_eq!(t["arm"]["segment"][1]["mass_kg"].as_float(), Some(0.5));
        assert_eq!(t["arm"]["segment"][0]["mass_kg"].as_float(), Some(0.076));
        set_param(&mut t, "controller.1.a", 3.0).expect("by name");
        assert_eq!(t["controller"][0]["a"].as_float(), Some(3.0));
        assert_eq!(t["controller"][1]["a"].as_float(), Some(2.0));
        set_param(&mut t, "controller.p.a", 4.0).expect("by name");
        assert_eq!(t["controller"][1]["a"].as_float(), Some(4.0));
        let e = set_param(&mut t, "arm.segment.2.mass_kg", 1.0).expect_err("past the end");
        assert!(
            e.to_string().contains("no element `2` (it has: 0, 1)"),
            "{e}"
        );
    }
}
