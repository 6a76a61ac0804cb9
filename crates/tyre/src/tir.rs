//! Reader for tyre property files (`.tir`, the TYDEX / MF-Tyre format that Adams, CarMaker,
//! Chrono and MATLAB read), for the magic-formula subset of [`MfCoefficients`].
//!
//! Format: `[SECTION]` headers, `KEY = value` lines (a number or a `'quoted string'`), comments
//! from `$` or `!` to the end of the line, and free-form data (such as `[SHAPE]`'s table) in
//! sections evsim does not read. Pure text in, coefficients out: the caller reads the file.

use std::collections::BTreeMap;

use crate::mf::{MfAligning, MfCoefficients, MfLateral, MfLongitudinal, MfRange, MfScaling};

/// Sections read by [`MfCoefficients::from_tir`]; any other is ignored with a note.
const READ_SECTIONS: &[&str] = &[
    "MDI_HEADER",
    "UNITS",
    "MODEL",
    "DIMENSION",
    "VERTICAL",
    "LONG_SLIP_RANGE",
    "SLIP_ANGLE_RANGE",
    "VERTICAL_FORCE_RANGE",
    "SCALING_COEFFICIENTS",
    "LONGITUDINAL_COEFFICIENTS",
    "LATERAL_COEFFICIENTS",
    "ALIGNING_COEFFICIENTS",
];

/// What is wrong with a `.tir` text: where (line, or section and key) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{place}: {reason}")]
pub struct TirError {
    /// `line N`, `[SECTION]` or `[SECTION] KEY`.
    pub place: String,
    /// Why it is refused.
    pub reason: String,
}

impl TirError {
    fn at_key(section: &str, key: &str, reason: impl Into<String>) -> Self {
        Self {
            place: format!("[{section}] {key}"),
            reason: reason.into(),
        }
    }
}

/// A value as written.
#[derive(Debug, Clone, PartialEq)]
enum TirValue {
    Number(f64),
    Text(String),
}

/// A parsed `.tir` file: every `KEY = value` of the sections evsim reads, and the names of
/// the sections it skipped.
#[derive(Debug, Clone, Default)]
pub(crate) struct TirFile {
    sections: BTreeMap<String, BTreeMap<String, TirValue>>,
    ignored: Vec<String>,
}

/// Cuts a line at its first `$` or `!` outside single quotes.
fn strip_comment(line: &str) -> &str {
    let mut quoted = false;
    for (i, c) in line.char_indices() {
        match c {
            '\'' => quoted = !quoted,
            '$' | '!' if !quoted => return &line[..i],
            _ => {}
        }
    }
    line
}

impl TirFile {
    pub(crate) fn parse(text: &str) -> Result<Self, TirError> {
        let mut file = Self::default();
        let mut current: Option<String> = None;
        for (index, raw) in text.lines().enumerate() {
            let place = || format!("line {}", index + 1);
            let line = strip_comment(raw).trim();
            if line.is_empty() {
                continue;
            }
            if let Some(name) = line.strip_prefix('[') {
                let name = name.strip_suffix(']').ok_or_else(|| TirError {
                    place: place(),
                    reason: format!("section header `{line}` lacks its `]`"),
                })?;
                let name = name.trim().to_ascii_uppercase();
                if READ_SECTIONS.contains(&name.as_str()) {
                    if file.sections.contains_key(&name) {
                        return Err(TirError {
                            place: place(),
                            reason: format!("section [{name}] appears twice"),
                        });
                    }
                    file.sections.insert(name.clone(), BTreeMap::new());
                    current = Some(name);
                } else {
                    file.ignored.push(name);
                    current = None;
                }
                continue;
            }
            // Data lines of an ignored section (or before the first header) are skipped.
            let Some(section) = &current else {
                continue;
            };
            let (key, value) = line.split_once('=').ok_or_else(|| TirError {
                place: place(),
                reason: format!("expected `KEY = value` in [{section}], found `{line}`"),
            })?;
            let key = key.trim().to_ascii_uppercase();
            let value = value.trim();
            let value = if let Some(quoted) = value.strip_prefix('\'') {
                let text = quoted.strip_suffix('\'').ok_or_else(|| TirError {
                    place: place(),
                    reason: format!("{key}: unterminated string {value}"),
                })?;
                TirValue::Text(text.trim().to_owned())
            } else {
                TirValue::Number(value.parse().map_err(|_| TirError {
                    place: place(),
                    reason: format!("{key} = `{value}` is neither a number nor a 'string'"),
                })?)
            };
            let entries = file.sections.entry(section.clone()).or_default();
            if entries.insert(key.clone(), value).is_some() {
                return Err(TirError {
                    place: place(),
                    reason: format!("[{section}] {key} is given twice"),
                });
            }
        }
        Ok(file)
    }

    fn value(&self, section: &str, key: &str) -> Option<&TirValue> {
        self.sections.get(section).and_then(|s| s.get(key))
    }

    /// A number that must be there.
    pub(crate) fn number(&self, section: &str, key: &str) -> Result<f64, TirError> {
        match self.value(section, key) {
            Some(TirValue::Number(x)) => Ok(*x),
            Some(TirValue::Text(t)) => Err(TirError::at_key(
                section,
                key,
                format!("is the string '{t}', a number is needed"),
            )),
            None if self.sections.contains_key(section) => Err(TirError::at_key(
                section,
                key,
                "missing (evsim's magic-formula subset uses it)",
            )),
            None => Err(TirError::at_key(
                section,
                key,
                format!("missing: the file has no [{section}] section"),
            )),
        }
    }

    fn text(&self, section: &str, key: &str) -> Option<String> {
        match self.value(section, key)? {
            TirValue::Text(t) => Some(t.clone()),
            TirValue::Number(x) => Some(x.to_string()),
        }
    }

    /// The range `[section] min_key .. max_key`, if the section is there.
    fn range(
        &self,
        section: &str,
        min_key: &str,
        max_key: &str,
    ) -> Result<Option<MfRange>, TirError> {
        if !self.sections.contains_key(section) {
            return Ok(None);
        }
        Ok(Some(MfRange {
            min: self.number(section, min_key)?,
            max: self.number(section, max_key)?,
        }))
    }
}

/// `[UNITS]` must be SI: the coefficients of the subset are read without conversion.
fn check_units(file: &TirFile) -> Result<(), TirError> {
    let accepted: [(&str, &[&str]); 5] = [
        ("LENGTH", &["meter", "metre", "m"]),
        ("FORCE", &["newton", "n"]),
        ("ANGLE", &["radian", "radians", "rad"]),
        ("MASS", &["kg", "kilogram"]),
        ("TIME", &["second", "seconds", "sec", "s"]),
    ];
    if !file.sections.contains_key("UNITS") {
        return Err(TirError {
            place: "[UNITS]".into(),
            reason: "missing: the units must be stated (SI: meter, newton, radian, kg, second)"
                .into(),
        });
    }
    for (key, names) in accepted {
        let Some(unit) = file.text("UNITS", key) else {
            return Err(TirError::at_key(
                "UNITS",
                key,
                format!("missing: the unit must be stated (SI: {})", names[0]),
            ));
        };
        if !names.contains(&unit.to_ascii_lowercase().as_str()) {
            return Err(TirError::at_key(
                "UNITS",
                key,
                format!(
                    "'{unit}' is not supported: only SI units are read ({})",
                    names[0]
                ),
            ));
        }
    }
    Ok(())
}

/// `[MODEL]` must name the MF 5.2 / PAC2002 formula set that [`MfCoefficients`] evaluates.
fn check_model(file: &TirFile) -> Result<(), TirError> {
    let format = file.text("MODEL", "PROPERTY_FILE_FORMAT");
    let fittyp = file.value("MODEL", "FITTYP");
    let supported_format = format.as_deref().map(|f| {
        matches!(
            f.to_ascii_uppercase().as_str(),
            "PAC2002" | "MF_05" | "MF_52"
        )
    });
    let supported_fittyp = match fittyp {
        Some(TirValue::Number(x)) => Some(*x == 5.0 || *x == 6.0),
        Some(TirValue::Text(_)) => Some(false),
        None => None,
    };
    let why = "evsim evaluates the MF-Tyre 5.2 / PAC2002 equations only (FITTYP 5 or 6); MF 6.1 \
               and 6.2 (FITTYP 61, 62) add pressure and other terms it does not have";
    match (supported_format, supported_fittyp) {
        (None, None) => Err(TirError {
            place: "[MODEL]".into(),
            reason: "needs PROPERTY_FILE_FORMAT or FITTYP to say which formula set it is for"
                .into(),
        }),
        (_, Some(false)) => Err(TirError::at_key(
            "MODEL",
            "FITTYP",
            format!(
                "{}: {why}",
                file.text("MODEL", "FITTYP").unwrap_or_default()
            ),
        )),
        (Some(false), None) => Err(TirError::at_key(
            "MODEL",
            "PROPERTY_FILE_FORMAT",
            format!("'{}': {why}", format.unwrap_or_default()),
        )),
        _ => Ok(()),
    }
}

impl MfCoefficients {
    /// Reads the coefficients of the subset from the text of a `.tir` file. Returns them with
    /// one note per ignored section. A coefficient the subset uses but the file lacks is an
    /// error naming its section and key; so are non-SI `[UNITS]` and a formula set other than
    /// MF 5.2 / PAC2002.
    pub fn from_tir(text: &str) -> Result<(Self, Vec<String>), TirError> {
        let file = TirFile::parse(text)?;
        check_units(&file)?;
        check_model(&file)?;
        let coefficients = Self {
            fnomin_n: file.number("VERTICAL", "FNOMIN")?,
            unloaded_radius_m: file.number("DIMENSION", "UNLOADED_RADIUS")?,
            slip_ratio_range: file.range("LONG_SLIP_RANGE", "KPUMIN", "KPUMAX")?,
            slip_angle_range_rad: file.range("SLIP_ANGLE_RANGE", "ALPMIN", "ALPMAX")?,
            load_range_n: file.range("VERTICAL_FORCE_RANGE", "FZMIN", "FZMAX")?,
            scaling: MfScaling::from_tir(&file)?,
            longitudinal: MfLongitudinal::from_tir(&file)?,
            lateral: MfLateral::from_tir(&file)?,
            aligning: MfAligning::from_tir(&file)?,
        };
        let mut notes: Vec<String> = file
            .ignored
            .iter()
            .map(|s| format!("section [{s}] ignored (not part of evsim's magic-formula subset)"))
            .collect();
        if let Some(TirValue::Number(mode)) = file.value("MODEL", "USE_MODE")
            && *mode < 0.0
        {
            notes.push(format!(
                "[MODEL] USE_MODE = {mode}: a negative mode asks for mirrored characteristics, which evsim does not apply (the file is read as given)"
            ));
        }
        Ok((coefficients, notes))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comments_quotes_and_spacing() {
        let text = "$ header comment\r\n[UNITS]\r\nLENGTH ='meter' $ trailing\r\n\
                    [MODEL]\nFITTYP=6 ! comment\n  [shape]\n{radial width}\n 1.0 0.0\n\
                    [VERTICAL]\nFNOMIN   =  3.8e3   $ N\nNAME = 'a $ b'\n";
        let f = TirFile::parse(text).unwrap();
        assert_eq!(f.text("UNITS", "LENGTH").as_deref(), Some("meter"));
        assert_eq!(f.number("MODEL", "FITTYP"), Ok(6.0));
        assert_eq!(f.number("VERTICAL", "FNOMIN"), Ok(3800.0));
        assert_eq!(f.text("VERTICAL", "NAME").as_deref(), Some("a $ b"));
        assert_eq!(f.ignored, vec!["SHAPE".to_string()]);
    }

    #[test]
    fn errors_name_the_place() {
        let f = TirFile::parse("[VERTICAL]\nFNOMIN = 1\n").unwrap();
        assert_eq!(
            f.number("VERTICAL", "PKY1").unwrap_err().to_string(),
            "[VERTICAL] PKY1: missing (evsim's magic-formula subset uses it)"
        );
        assert!(
            f.number("LATERAL_COEFFICIENTS", "PKY1")
                .unwrap_err()
                .to_string()
                .contains("no [LATERAL_COEFFICIENTS] section")
        );
        let bad = TirFile::parse("[VERTICAL]\nFNOMIN = abc\n").unwrap_err();
        assert_eq!(bad.place, "line 2");
        let twice = TirFile::parse("[VERTICAL]\nFNOMIN = 1\nFNOMIN = 2\n").unwrap_err();
        assert!(twice.reason.contains("twice"), "{twice}");
        assert!(TirFile::parse("[VERTICAL\n").is_err());
        assert!(TirFile::parse("[VERTICAL]\nFNOMIN\n").is_err());
    }

    #[test]
    fn units_and_model_are_checked() {
        let model = "[MODEL]\nPROPERTY_FILE_FORMAT = 'PAC2002'\n";
        let f = TirFile::parse(&format!("[UNITS]\nLENGTH = 'mm'\n{model}")).unwrap();
        let e = check_units(&f).unwrap_err();
        assert_eq!(e.place, "[UNITS] LENGTH");
        // Every unit SI but the one under test, so that each error is that unit's.
        let si = |angle: &str| {
            format!(
                "[UNITS]\nLENGTH = 'meter'\nFORCE = 'newton'\n{angle}MASS = 'kg'\nTIME = 'second'\n{model}"
            )
        };
        assert_eq!(
            check_units(&TirFile::parse(&si("ANGLE = 'radian'\n")).unwrap()),
            Ok(())
        );
        let e = check_units(&TirFile::parse(&si("ANGLE = 'deg'\n")).unwrap()).unwrap_err();
        assert_eq!(e.place, "[UNITS] ANGLE");
        assert!(e.reason.contains("'deg' is not supported"), "{e}");
        let e = check_units(&TirFile::parse(&si("")).unwrap()).unwrap_err();
        assert_eq!(e.place, "[UNITS] ANGLE");
        assert!(e.reason.contains("missing"), "{e}");
        assert!(check_units(&TirFile::parse(model).unwrap()).is_err());
        assert_eq!(check_model(&TirFile::parse(model).unwrap()), Ok(()));
        let f = TirFile::parse("[MODEL]\nFITTYP = 61\n").unwrap();
        assert!(check_model(&f).unwrap_err().reason.contains("MF 6.1"));
        let f = TirFile::parse("[MODEL]\nPROPERTY_FILE_FORMAT = 'MF_61'\n").unwrap();
        assert_eq!(
            check_model(&f).unwrap_err().place,
            "[MODEL] PROPERTY_FILE_FORMAT"
        );
        assert!(check_model(&TirFile::parse("[MODEL]\nUSE_MODE = 4\n").unwrap()).is_err());
    }
}
