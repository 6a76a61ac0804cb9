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
/// A part may index an existing list element from 1, as evsim's messages number them
/// (`friction.windows[1].mu = 0.05` is the first window's; an index past the end is refused,
/// not appended). Returns the reason when the assignment cannot be applied.
pub fn apply_toml_override(table: &mut toml::Table, assignment: &str) -> Result<(), String> {
    let (key, raw) = assignment
        .split_once('=')
        .ok_or_else(|| "expected key=value".to_string())?;
    let value = toml::from_str::<toml::Table>(&format!("v = {}", raw.trim()))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.trim().to_string()));
    let key = key.trim();
    let mut parts = key.split('.').map(|p| parse_part(p, key)).peekable();
    let mut node = table;
    let mut path = String::new();
    while let Some(part) = parts.next() {
        let (name, indices) = part?;
        let last = parts.peek().is_none();
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(name);
        if last && indices.is_empty() {
            node.insert(name.to_string(), value);
            return Ok(());
        }
        let mut slot = if indices.is_empty() {
            node.entry(name)
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        } else {
            node.get_mut(name)
                .ok_or_else(|| format!("`{path}` does not exist, so it has no element to set"))?
        };
        for (k, &i) in indices.iter().enumerate() {
            let list = slot
                .as_array_mut()
                .ok_or_else(|| format!("`{path}` is not a list"))?;
            let len = list.len();
            slot = i
                .checked_sub(1)
                .and_then(|k| list.get_mut(k))
                .ok_or_else(|| {
                    format!("`{path}` has {len} elements, [1] to [{len}]: [{i}] is not one")
                })?;
            path.push_str(&format!("[{i}]"));
            if last && k + 1 == indices.len() {
                *slot = value;
                return Ok(());
            }
        }
        node = slot
            .as_table_mut()
            .ok_or_else(|| format!("`{path}` is not a table"))?;
    }
    Err("empty key".to_string())
}

/// One dotted part of `key`: a name and its `[i]` indices, in order.
fn parse_part<'a>(part: &'a str, key: &str) -> Result<(&'a str, Vec<usize>), String> {
    let bad = || format!("`{key}`: `{part}` is not a name or a name[index]");
    let (name, mut rest) = part.split_once('[').map_or((part, ""), |(n, r)| (n, r));
    if name.is_empty() || name.contains(']') {
        return Err(if part.is_empty() {
            "empty key".to_string()
        } else {
            bad()
        });
    }
    let mut indices = Vec::new();
    while !rest.is_empty() {
        let (index, after) = rest.split_once(']').ok_or_else(bad)?;
        indices.push(index.parse().map_err(|_| bad())?);
        rest = match after.strip_prefix('[') {
            Some(r) => r,
            None if after.is_empty() => "",
            None => return Err(bad()),
        };
    }
    Ok((name, indices))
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
        assert!(apply_toml_override(&mut t, "=1").is_err());
        assert!(apply_toml_override(&mut t, "b..c=1").is_err());
    }

    #[test]
    fn overrides_set_elements_of_lists() {
        let text = "m = [[1, 2], [3]]\n[[w]]\nmu = 0.1\n[[w]]\nmu = 0.2\n";
        let mut t: toml::Table = match toml::from_str(text) {
            Ok(t) => t,
            Err(e) => panic!("{e}"),
        };
        // Indices from 1, as evsim's messages number list elements.
        for a in [
            "w[2].mu = 0.05",
            "w[1].end_s = 63",
            "m[1][2] = 7",
            "m[2] = [4, 5]",
        ] {
            if let Err(e) = apply_toml_override(&mut t, a) {
                panic!("{a}: {e}");
            }
        }
        assert_eq!(t["w"][0]["mu"].as_float(), Some(0.1));
        assert_eq!(t["w"][0]["end_s"].as_integer(), Some(63));
        assert_eq!(t["w"][1]["mu"].as_float(), Some(0.05));
        assert_eq!(t["m"][0][1].as_integer(), Some(7));
        assert_eq!(t["m"][1][1].as_integer(), Some(5));
        let err = |a: &str| {
            apply_toml_override(&mut t.clone(), a)
                .err()
                .unwrap_or_default()
        };
        assert!(
            err("w[3].mu = 1").contains("`w` has 2 elements, [1] to [2]: [3] is not one"),
            "{}",
            err("w[3].mu = 1")
        );
        assert!(err("w[0].mu = 1").contains("[0] is not one"));
        assert!(err("x[1] = 1").contains("`x` does not exist"));
        assert!(err("w[1].mu[1] = 1").contains("`w[1].mu` is not a list"));
        assert!(err("m[1][1].a = 1").contains("`m[1][1]` is not a table"));
        for bad in [
            "w[a].mu = 1",
            "w[1.mu = 1",
            "w[1]x.mu = 1",
            "w]1[.mu = 1",
            "w[-1].mu = 1",
        ] {
            assert!(
                err(bad).contains("is not a name or a name[index]"),
                "{bad}: {}",
                err(bad)
            );
        }
    }
}
