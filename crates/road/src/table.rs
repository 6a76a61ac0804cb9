//! Numeric CSV files (`time_s,speed_mps` cycles, `time_s,steer_rad` steering, `x_m,y_m`
//! points, `x_m,y_m,z_m` heightfields): one reader, so every such file accepts and rejects the
//! same things.

/// One data row: its line number in the file (1-based) and its two values.
pub type Row = (usize, f64, f64);

/// Reads a CSV whose first non-blank line is exactly the header `a,b` (spaces around the
/// names allowed; a UTF-8 byte-order mark skipped) followed by rows of two finite numbers;
/// blank lines are ignored. Errors say ``line N: what: `row` ``.
pub fn parse_pairs(text: &str, names: [&str; 2]) -> Result<Vec<Row>, String> {
    Ok(parse_rows(text, names)?
        .into_iter()
        .map(|(n, [x, y])| (n, x, y))
        .collect())
}

/// As [`parse_pairs`] for `N` columns named `names`: each row's line number and values.
pub fn parse_rows<const N: usize>(
    text: &str,
    names: [&str; N],
) -> Result<Vec<(usize, [f64; N])>, String> {
    let header = names.join(",");
    let mut lines = text
        .trim_start_matches('\u{feff}')
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty());
    match lines.next() {
        Some((_, l)) if l.replace(' ', "") == header => {}
        Some((n, l)) => return Err(format!("line {n}: header must be `{header}`, found `{l}`")),
        None => {
            return Err(format!(
                "line 1: header must be `{header}`: the file is empty"
            ));
        }
    }
    let count = match N {
        2 => "two".to_string(),
        3 => "three".to_string(),
        n => n.to_string(),
    };
    let rows: Vec<(usize, [f64; N])> = lines
        .map(|(n, row)| {
            let fields: Vec<&str> = row.split(',').map(str::trim).collect();
            if fields.len() != N {
                return Err(format!(
                    "line {n}: expected {count} fields {header}, found {}: `{row}`",
                    fields.len()
                ));
            }
            let mut values = [0.0; N];
            for ((v, text), name) in values.iter_mut().zip(&fields).zip(names) {
                *v = match text.parse::<f64>() {
                    Ok(v) if v.is_finite() => v,
                    _ => return Err(format!("line {n}: {name} is not a finite number: `{row}`")),
                };
            }
            Ok((n, values))
        })
        .collect::<Result<_, _>>()?;
    if rows.is_empty() {
        return Err(format!("no rows after the header `{header}`"));
    }
    Ok(rows)
}

/// Requires the first column to increase strictly from row to row.
pub fn check_increasing(rows: &[Row], name: &str) -> Result<(), String> {
    match rows.windows(2).find(|w| w[1].1 <= w[0].1) {
        Some(w) => Err(format!(
            "line {}: {name} must increase strictly ({} after {})",
            w[1].0, w[1].1, w[0].1
        )),
        None => Ok(()),
    }
}

/// The piecewise-linear function through the points (`xs[i]`, `ys[i]`), `xs` increasing, at
/// `x`: linear between points, the first value before them, the last after them (0 for no
/// points). Steering schedules and the brake pedal read their tables with it.
pub fn interp_held(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let i = xs.partition_point(|&t| t <= x);
    match (i.checked_sub(1), xs.get(i)) {
        (Some(j), Some(&x1)) => {
            let (x0, y0, y1) = (xs[j], ys[j], ys[i]);
            y0 + (y1 - y0) * (x - x0) / (x1 - x0)
        }
        (Some(j), None) => ys[j],
        (None, _) => ys.first().copied().unwrap_or(0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_linear_between_points_and_held_outside() {
        let (xs, ys) = ([0.0, 1.0, 3.0], [2.0, 4.0, 0.0]);
        assert_eq!(interp_held(&xs, &ys, -1.0), 2.0);
        assert_eq!(interp_held(&xs, &ys, 0.5), 3.0);
        assert_eq!(interp_held(&xs, &ys, 2.0), 2.0);
        assert_eq!(interp_held(&xs, &ys, 5.0), 0.0);
        assert_eq!(interp_held(&[], &[], 1.0), 0.0);
    }

    #[test]
    fn rows_parse_and_errors_locate_the_line() {
        let rows = parse_pairs("\u{feff}t_s, v\n\n0, 1.5\n2,3\n", ["t_s", "v"]);
        assert_eq!(rows, Ok(vec![(3, 0.0, 1.5), (4, 2.0, 3.0)]));
        let err = |text: &str| parse_pairs(text, ["a", "b"]).err().unwrap_or_default();
        assert!(err("").contains("line 1") && err("").contains("empty"));
        assert!(err("x,y\n1,2\n").contains("header must be `a,b`"));
        assert!(err("a,b\n").contains("no rows"));
        assert!(err("a,b\n1,2\n3\n").starts_with("line 3: expected two fields"));
        assert!(err("a,b\n1,nan\n").starts_with("line 2: b is not a finite number"));
        assert!(err("a,b\n1,2,3\n").contains("found 3"));
        let rows = [(2, 0.0, 0.0), (3, 1.0, 0.0), (5, 1.0, 0.0)];
        assert!(check_increasing(&rows, "a").is_err_and(|e| e.starts_with("line 5")));
        assert!(check_increasing(&rows[..2], "a").is_ok());
    }

    proptest::proptest! {
        /// Any rows of finite numbers written out read back exactly (shortest round-trip
        /// formatting), blank lines and spaces around fields allowed.
        #[test]
        fn written_rows_read_back(rows in proptest::collection::vec((-1e9..1e9_f64, -1e9..1e9_f64), 1..50)) {
            let mut text = String::from("a, b\n");
            for (x, y) in &rows {
                text.push_str(&format!("{x} ,{y}\n\n"));
            }
            let parsed = parse_pairs(&text, ["a", "b"]);
            proptest::prop_assert!(parsed.is_ok(), "{parsed:?}");
            let back: Vec<(f64, f64)> = parsed.unwrap_or_default().iter().map(|r| (r.1, r.2)).collect();
            proptest::prop_assert_eq!(back, rows);
        }

        /// Arbitrary text is a table or an error, never a panic.
        #[test]
        fn any_text_is_parsed_or_refused(text in "\\PC{0,200}") {
            let _ = parse_pairs(&text, ["a", "b"]);
        }
    }
}
