//! A reader of ASAM OpenCRG road files in their ASCII forms (`#:LRFI`, 10 characters per value
//! and 8 per record; `#:LDFI`, 20 and 4), with a straight reference line along x: the
//! `$ROAD_CRG` block's `REFERENCE_LINE_INCREMENT` and
//! the long sections' lateral positions (`LONG_SECTION_V_RIGHT`, `_LEFT`, `_INCREMENT`; the
//! sections centred on the reference line when only the increment is given), one `D:` channel
//! per long section. The grid's x is u from the reference line's start (its first cross
//! section at x = 0, whatever its `REFERENCE_LINE_START_U`), its y is v (left positive); the
//! file's own `REFERENCE_LINE_START_X`/`_Y` are not used (`origin_m` places the grid).
//!
//! Not read, and refused with a message: the binary forms (KRBI, KDBI), curved reference lines
//! (a `reference line phi` channel, or a start or end heading other than 0), slope and banking
//! channels, `$ROAD_CRG_MODS`, `$ROAD_CRG_OPTS` and included files. Missing values (`*...`
//! placeholders) at the ends of a cross section take the nearest value of that cross section,
//! as OpenCRG's default border rule does; one between two values is an error.

use crate::profile::{HeightGrid, MAX_PROFILE_SAMPLES};

/// Reads an OpenCRG file's text into a grid (x = u − start, y = v). Errors name the line.
pub fn read_crg(text: &str) -> Result<HeightGrid, String> {
    let lines: Vec<&str> = text.lines().collect();
    let separator = lines
        .iter()
        .position(|l| l.starts_with("$$$$"))
        .ok_or("no `$$$$` line before the data: not an OpenCRG file")?;
    let mut block = String::new();
    let mut keys: Vec<(String, f64, usize)> = Vec::new();
    let mut format = None;
    let mut channels: Vec<(String, usize)> = Vec::new();
    for (i, raw) in lines[..separator].iter().enumerate() {
        let n = i + 1;
        if raw.starts_with('*') {
            continue;
        }
        let line = raw.split('!').next().unwrap_or("").trim();
        if let Some(name) = line.strip_prefix('$') {
            let name = name.trim().to_ascii_uppercase();
            if !name.is_empty() && !name.starts_with('!') {
                block = name;
                if matches!(
                    block.as_str(),
                    "ROAD_CRG_MODS" | "ROAD_CRG_OPTS" | "ROAD_CRG_FILE"
                ) {
                    return Err(format!(
                        "line {n}: the ${block} block is not supported (evsim reads plain straight grids)"
                    ));
                }
            }
            continue;
        }
        match block.as_str() {
            "ROAD_CRG" if line.contains('=') => {
                let (k, v) = line.split_once('=').unwrap_or((line, ""));
                let value: f64 = v
                    .trim()
                    .parse()
                    .map_err(|_| format!("line {n}: `{}` is not a number", v.trim()))?;
                keys.push((k.trim().to_ascii_uppercase(), value, n));
            }
            "KD_DEFINITION" => {
                if let Some(f) = line.strip_prefix("#:") {
                    format = Some((f.trim().to_ascii_uppercase(), n));
                } else if let Some(d) = line.strip_prefix("D:") {
                    channels.push((d.trim().to_ascii_lowercase(), n));
                }
            }
            _ => {}
        }
    }
    let key = |name: &str| {
        keys.iter()
            .find(|(k, _, _)| k == name)
            .map(|(_, v, n)| (*v, *n))
    };
    let (width, per_record) = match format {
        Some((f, _)) if f == "LRFI" => (10, 8),
        Some((f, _)) if f == "LDFI" => (20, 4),
        Some((f, n)) => {
            return Err(format!(
                "line {n}: data format `{f}` is not read (only the ASCII LRFI and LDFI; convert binary files with OpenCRG's tools)"
            ));
        }
        None => return Err("no `#:` data format in $KD_DEFINITION".into()),
    };
    for (name, n) in &channels {
        if name.starts_with("reference line") || name.contains("banking") || name.contains("slope")
        {
            return Err(format!(
                "line {n}: channel `D:{name}` is not supported: evsim reads straight, unbanked grids of long sections only"
            ));
        }
    }
    for name in ["REFERENCE_LINE_START_PHI", "REFERENCE_LINE_END_PHI"] {
        if let Some((phi, n)) = key(name)
            && phi != 0.0
        {
            return Err(format!(
                "line {n}: {name} = {phi}: curved or turned reference lines are not supported"
            ));
        }
    }
    let nv = channels.len();
    if nv < 2 {
        return Err(format!(
            "{nv} long section channel(s) (`D:`): a grid needs at least two"
        ));
    }
    let (du, du_line) = key("REFERENCE_LINE_INCREMENT").ok_or("no REFERENCE_LINE_INCREMENT")?;
    if !(du.is_finite() && du > 0.0) {
        return Err(format!(
            "line {du_line}: REFERENCE_LINE_INCREMENT = {du}: must be > 0"
        ));
    }
    // The long sections' positions: from the right edge (or the left one) and the increment,
    // or between the two edges, or centred on the reference line by the increment alone; keys
    // that disagree are refused.
    let span = (nv - 1) as f64;
    let right = key("LONG_SECTION_V_RIGHT");
    let left = key("LONG_SECTION_V_LEFT");
    let increment = key("LONG_SECTION_V_INCREMENT");
    if let Some((d, n)) = increment
        && !(d.is_finite() && d > 0.0)
    {
        return Err(format!(
            "line {n}: LONG_SECTION_V_INCREMENT = {d}: must be > 0"
        ));
    }
    let (v_right, dv) = match (right, left, increment) {
        (Some((r, _)), Some((l, n)), inc) => {
            if !(l.is_finite() && r.is_finite() && l > r) {
                return Err(format!(
                    "line {n}: LONG_SECTION_V_LEFT = {l} must exceed LONG_SECTION_V_RIGHT = {r}"
                ));
            }
            let d = (l - r) / span;
            if let Some((given, m)) = inc
                && (given / d - 1.0).abs() > 1e-6
            {
                return Err(format!(
                    "line {m}: LONG_SECTION_V_INCREMENT = {given} disagrees with the {nv} long sections from {r} to {l} m ({d} m apart)"
                ));
            }
            (r, d)
        }
        (Some((r, _)), None, Some((d, _))) => (r, d),
        (None, Some((l, _)), Some((d, _))) => (l - d * span, d),
        (None, None, Some((d, _))) => (-d * span / 2.0, d),
        _ => {
            return Err(
                "the long sections' positions are not given (LONG_SECTION_V_RIGHT and _LEFT, or _INCREMENT)"
                    .into(),
            );
        }
    };
    // The data: each cross section starts on a new record and wraps after `per_record` values.
    let records_per_row = nv.div_ceil(per_record);
    let data: Vec<(usize, &str)> = lines[separator + 1..]
        .iter()
        .enumerate()
        .map(|(i, l)| (separator + i + 2, *l))
        .filter(|(_, l)| !l.trim().is_empty())
        .collect();
    if data.is_empty() || !data.len().is_multiple_of(records_per_row) {
        return Err(format!(
            "{} data records: not a whole number of cross sections of {nv} values ({records_per_row} record(s) each)",
            data.len()
        ));
    }
    let nu = data.len() / records_per_row;
    if nu < 2 || nu * nv > MAX_PROFILE_SAMPLES {
        return Err(format!(
            "{nu} cross sections of {nv}: need 2 to {MAX_PROFILE_SAMPLES} values"
        ));
    }
    let mut z = vec![0.0; nu * nv];
    for (iu, row) in data.chunks(records_per_row).enumerate() {
        let mut values: Vec<Option<f64>> = Vec::with_capacity(nv);
        for (n, record) in row {
            let chars: Vec<char> = record.chars().collect();
            for field in chars.chunks(width) {
                let field: String = field.iter().collect();
                let t = field.trim();
                if t.is_empty() {
                    continue;
                }
                if t.starts_with('*') {
                    values.push(None);
                    continue;
                }
                let v: f64 = t
                    .parse()
                    .map_err(|_| format!("line {n}: `{t}` is not a number"))?;
                if !v.is_finite() {
                    return Err(format!("line {n}: `{t}` is not finite"));
                }
                values.push(Some(v));
            }
            if values.len() > nv {
                return Err(format!(
                    "line {n}: more values in the cross section than the {nv} long sections declared"
                ));
            }
        }
        let n = row[0].0;
        if values.len() != nv {
            return Err(format!(
                "line {n}: {} values in the cross section, {nv} long sections declared",
                values.len()
            ));
        }
        // Missing values at the borders take the nearest value; inside, an error.
        let first = values.iter().position(Option::is_some);
        let last = values.iter().rposition(Option::is_some);
        let (Some(first), Some(last)) = (first, last) else {
            return Err(format!("line {n}: a cross section without a single value"));
        };
        if values[first..=last].iter().any(Option::is_none) {
            return Err(format!(
                "line {n}: a missing value between two values (only the borders of a cross section may be missing)"
            ));
        }
        for (iv, v) in values.iter().enumerate() {
            let filled = v.unwrap_or(if iv < first {
                values[first].unwrap_or(0.0)
            } else {
                values[last].unwrap_or(0.0)
            });
            z[iv * nu + iu] = filled;
        }
    }
    HeightGrid::new((0.0, v_right), (du, dv), (nu, nv), z)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> String {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../models/roads/handmade_straight.crg");
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    }

    #[test]
    fn reads_asams_straight_sample() {
        let g = read_crg(&sample()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(g.size(), (23, 7));
        // Long sections 0.5 m apart from v = −1.5 m; cross sections 1 m apart.
        assert_eq!((g.height_m(0.0, -1.5), g.height_m(22.0, 1.5)), (0.0, 0.0));
        assert!((g.height_m(1.0, -0.25) - 0.0111111 / 2.0).abs() < 1e-12);
        // Row u = 1 m: 0.0111111 on the reference line (v = 0) only.
        assert!((g.height_m(1.0, 0.0) - 0.0111111).abs() < 1e-12);
        assert_eq!(g.height_m(1.0, 0.5), 0.0);
        // u = 15 m: ... -0.0111111-0.0333333 at v = 1.0, 1.5 (fields that touch).
        assert!((g.height_m(15.0, 1.5) + 0.0333333).abs() < 1e-12);
        // u = 7 m: its border values are missing and take their neighbours'.
        assert!((g.height_m(7.0, -1.5) - 0.0111111).abs() < 1e-12);
        assert!((g.height_m(7.0, 1.5) - 0.0222222).abs() < 1e-12);
    }

    #[test]
    fn places_the_long_sections_from_the_right_edge_and_the_increment() {
        let text = sample().replacen("LONG_SECTION_V_LEFT      = 1.50", "", 1);
        let text = text.replacen(
            "LONG_SECTION_V_RIGHT     =-1.50",
            "LONG_SECTION_V_RIGHT     =-3.00",
            1,
        );
        let g = read_crg(&text).unwrap_or_else(|e| panic!("{e}"));
        // Seven sections 0.5 m apart from v = −3: the reference line's (4th) at v = −1.5.
        assert!((g.height_m(1.0, -1.5) - 0.0111111).abs() < 1e-12);
        assert_eq!(g.height_m(1.0, 0.0), 0.0);
    }

    #[test]
    fn refuses_what_it_cannot_read_with_the_line() {
        let text = sample();
        for (from, to, says) in [
            ("#:LRFI", "#:KRBI", "KRBI"),
            (
                "REFERENCE_LINE_END_PHI   = 0.0",
                "REFERENCE_LINE_END_PHI   = 0.1",
                "curved",
            ),
            (
                " 0.0111111 0.0000000 0.0000000 0.0111111 0.0000000 0.0000000 0.0111111\n 0.0000000 0.0000000 0.0111111 0.0222222",
                " 0.0111111 0.0000000 *missing* 0.0111111 0.0000000 0.0000000 0.0111111\n 0.0000000 0.0000000 0.0111111 0.0222222",
                "between two values",
            ),
            ("$$$$$$$$10", "$$$10", "$$$$"),
            (
                " 0.0000000 0.0000000 0.0000000 0.0000000 0.0000000 0.0000000 0.0000000\n 0.0000000 0.0000000 0.0000000 0.0111111",
                " 0.0000000 0.0000000 0.0000000 0.0000000 0.0000000 0.0000000 0.0000000 0.0000000\n 0.0000000 0.0000000 0.0000000 0.0111111",
                "more values",
            ),
            (
                "LONG_SECTION_V_INCREMENT = 0.50",
                "LONG_SECTION_V_INCREMENT = 0.40",
                "disagrees",
            ),
        ] {
            assert!(text.contains(from), "{from}");
            match read_crg(&text.replacen(from, to, 1)) {
                Err(e) => assert!(e.contains(says), "{e}"),
                Ok(_) => panic!("accepted with {to}"),
            }
        }
    }
}
