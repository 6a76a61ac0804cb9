//! `key=value` overrides of TOML files (`evsim run --set`, a scenario's `vehicle_overrides`):
//! parameter sweeps without copies of the files.

/// The last of `overrides` that sets `field` (a dotted path, possibly with `[i]` indices) or a
/// table or list that holds it: the one to blame for a bad value there.
pub fn override_setting<'a>(overrides: &'a [String], field: &str) -> Option<&'a str> {
    overrides.iter().rev().map(String::as_str).find(|a| {
        let key = a.split('=').next().unwrap_or("").trim();
        !key.is_empty()
            && field
                .strip_prefix(key)
                .is_some_and(|rest| rest.is_empty() || rest.starts_with(['.', '[']))
    })
}

/// Sets `a.b.c = value` in a TOML table; `value` is read as TOML, or as a string if it is not.
/// Returns the reason when the assignment cannot be applied.
pub fn apply_toml_override(table: &mut toml::Table, assignment: &str) -> Result<(), String> {
    let (key, raw) = assignment
        .split_once('=')
        .ok_or_else(|| "expected key=value".to_string())?;
    let value = toml::from_str::<toml::Table>(&format!("v = {}", raw.trim()))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.trim().to_string()));
    let mut parts: Vec<&str> = key.trim().split('.').collect();
    let last = parts
        .pop()
        .filter(|k| !k.is_empty())
        .ok_or_else(|| "empty key".to_string())?;
    let mut node = table;
    for part in parts {
        node = node
            .entry(part)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("`{part}` is not a table"))?;
    }
    node.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_override_that_sets_a_field_is_found() {
        let o = vec![
            "friction.mu = 0.3".to_string(),
            "friction.windows = []".to_string(),
        ];
        assert_eq!(
            override_setting(&o, "friction.mu"),
            Some("friction.mu = 0.3")
        );
        assert_eq!(
            override_setting(&o, "friction.windows[2].mu"),
            Some("friction.windows = []")
        );
        assert_eq!(override_setting(&o, "friction.must"), None);
        assert_eq!(override_setting(&o, "duration_s"), None);
    }

    #[test]
    fn overrides_set_nested_values() {
        let mut t: toml::Table = match toml::from_str("a = 1\n[b]\nc = 2\n") {
            Ok(t) => t,
            Err(e) => panic!("{e}"),
        };
        for a in ["a=3", "b.c=0.5", "b.d=\"x\"", "e.f=word"] {
            if let Err(e) = apply_toml_override(&mut t, a) {
                panic!("{e}");
            }
        }
        assert_eq!(t["a"].as_integer(), Some(3));
        assert_eq!(t["b"]["c"].as_float(), Some(0.5));
        assert_eq!(t["b"]["d"].as_str(), Some("x"));
        assert_eq!(t["e"]["f"].as_str(), Some("word"));
        assert!(apply_toml_override(&mut t, "a.x=1").is_err());
        assert!(apply_toml_override(&mut t, "novalue").is_err());
    }
}
