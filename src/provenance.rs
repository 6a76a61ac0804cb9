//! What a run was: the fully resolved scenario (`scenario.resolved.toml`) and the provenance in
//! its `summary.json` (input files with content hashes, overrides, evsim's version and commit),
//! which also tell a sweep whether a finished run's inputs are unchanged.

use std::path::{Path, PathBuf};

use evsim_control::driver::DriverConfig;
use evsim_sim::output::SeriesFormat;
use evsim_sim::scenario::ResolvedScenario;
use serde::{Deserialize, Serialize};

use crate::AppError;

/// The git commit evsim was built from (`-dirty` if the tree had uncommitted changes when the
/// build script last ran), or `unknown` outside a git checkout.
pub const GIT_COMMIT: &str = env!("EVSIM_GIT_COMMIT");

/// The file a run folder keeps its resolved scenario in.
pub const RESOLVED_SCENARIO: &str = "scenario.resolved.toml";

/// FNV-1a, 64 bit: a small stable content hash (not cryptographic; it tells changed inputs
/// apart), as 16 hex digits.
pub fn fnv1a64(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// A run named by what differs from its scenario file: `test2 (controller.strategy="s1a")`,
/// or the scenario's `name` alone without overrides.
pub fn run_name(name: &str, overrides: &[String]) -> String {
    // The time-series format changes the output, not the run.
    let differs: Vec<&str> = overrides
        .iter()
        .map(String::as_str)
        .filter(|o| {
            o.split_once('=')
                .is_none_or(|(k, _)| k.trim() != crate::runner::FORMAT_KEY)
        })
        .collect();
    if differs.is_empty() {
        name.to_string()
    } else {
        format!("{name} ({})", differs.join(", "))
    }
}

/// One input file of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputFile {
    /// What it is: `scenario`, `vehicle`, `params`, `cycle`, `path_points`, `steer_schedule`.
    pub role: String,
    /// Its path as the run resolved it.
    pub path: PathBuf,
    /// FNV-1a 64 of its bytes.
    pub fnv1a64: String,
}

/// The `provenance` object of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// The scenario file given.
    pub scenario_file: PathBuf,
    /// The `key=value` overrides applied to it, in order (`--set`, sweep values).
    pub overrides: Vec<String>,
    /// The files the run read, with their hashes (empty if the scenario did not load).
    pub files: Vec<InputFile>,
    /// evsim's version (`CARGO_PKG_VERSION`).
    pub evsim_version: String,
    /// The git commit evsim was built from ([`GIT_COMMIT`]).
    pub git_commit: String,
    /// FNV-1a 64 of the resolved scenario (without its comment line, and its `log_format` left
    /// out: the format of the output is not an input), evsim's version and commit, and the
    /// files' hashes: equal inputs give equal values (absent if the scenario did not load).
    pub inputs_fnv1a64: Option<String>,
}

impl Provenance {
    /// The provenance of a run of `file` with `overrides`; `resolved` is the loaded scenario,
    /// if it loaded.
    pub fn of(
        file: &Path,
        overrides: &[String],
        resolved: Option<&ResolvedScenario>,
    ) -> Result<Self, AppError> {
        let mut files = Vec::new();
        let mut inputs_fnv1a64 = None;
        if let Some(r) = resolved {
            for (role, path) in input_files(r) {
                let bytes = std::fs::read(&path).map_err(AppError::io(&path))?;
                files.push(InputFile {
                    role: role.to_string(),
                    fnv1a64: fnv1a64(&bytes),
                    path,
                });
            }
            // The resolved scenario without its header line (the path as typed, which may be
            // relative) and with the default format (the output's form is not an input); the
            // code that runs it is one.
            let mut as_default = r.clone();
            as_default.scenario.log_format = SeriesFormat::default();
            let mut all = format!(
                "{}\nevsim {} {GIT_COMMIT}",
                resolved_body(&as_default)?,
                env!("CARGO_PKG_VERSION")
            );
            for f in &files {
                all.push_str(&format!("\n{} {}", f.role, f.fnv1a64));
            }
            inputs_fnv1a64 = Some(fnv1a64(all.as_bytes()));
        }
        Ok(Self {
            scenario_file: file.to_path_buf(),
            overrides: overrides.to_vec(),
            files,
            evsim_version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit: GIT_COMMIT.to_string(),
            inputs_fnv1a64,
        })
    }
}

/// The files a resolved scenario reads, by role.
fn input_files(r: &ResolvedScenario) -> Vec<(&'static str, PathBuf)> {
    let dir = r.file.parent().unwrap_or(Path::new("."));
    let mut files = vec![
        ("scenario", r.file.clone()),
        ("vehicle", r.urdf.clone()),
        ("params", params_path(r)),
    ];
    if let Some(cycle) = cycle_file(r) {
        files.push(("cycle", cycle));
    }
    if let Some(p) = r
        .scenario
        .path
        .as_ref()
        .and_then(|p| p.points_file.as_ref())
    {
        files.push(("path_points", dir.join(p)));
    }
    if let Some(DriverConfig::OpenLoop { file, .. }) = &r.scenario.driver {
        files.push(("steer_schedule", dir.join(file)));
    }
    if let Some(h) = r
        .scenario
        .road
        .as_ref()
        .and_then(|r| r.heightfield.as_ref())
    {
        files.push(("heightfield", dir.join(&h.file)));
    }
    files
}

/// The parameter file a run uses (the URDF's sibling unless the scenario names one).
fn params_path(r: &ResolvedScenario) -> PathBuf {
    r.params
        .clone()
        .unwrap_or_else(|| evsim_vehicle::default_params_path(&r.urdf))
}

/// The cycle CSV a scenario reads, if its cycle is a file rather than a built-in name.
fn cycle_file(r: &ResolvedScenario) -> Option<PathBuf> {
    let dir = r.file.parent().unwrap_or(Path::new("."));
    let path = dir.join(r.scenario.reference.cycle.as_ref()?);
    path.is_file().then_some(path)
}

/// An absolute form of `path` with `.` and `..` removed lexically (unchanged if the working
/// directory is unknown).
fn absolute(path: &Path) -> PathBuf {
    use std::path::Component;
    let Ok(abs) = std::path::absolute(path) else {
        return path.to_path_buf();
    };
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

/// The scenario as it ran (after overrides and sweep values), as TOML that `evsim run` takes
/// from any folder, under a comment line that says what it came from.
pub fn resolved_toml(r: &ResolvedScenario) -> Result<String, AppError> {
    Ok(format!(
        "# {} as run by evsim {} ({GIT_COMMIT}), every default and override written out.\n{}",
        r.file.display(),
        env!("CARGO_PKG_VERSION"),
        resolved_body(r)?
    ))
}

/// [`resolved_toml`] without its comment: the name made explicit and every path absolute.
fn resolved_body(r: &ResolvedScenario) -> Result<String, AppError> {
    let dir = r.file.parent().unwrap_or(Path::new("."));
    let mut s = r.scenario.clone();
    s.name = Some(r.name.clone());
    s.vehicle = absolute(&r.urdf);
    s.params = Some(absolute(&params_path(r)));
    s.package_path = r.package_paths.iter().map(|p| absolute(p)).collect();
    if let Some(cycle) = cycle_file(r) {
        s.reference.cycle = Some(absolute(&cycle).to_string_lossy().into_owned());
    }
    if let Some(p) = s.path.as_mut().and_then(|p| p.points_file.as_mut()) {
        *p = absolute(&dir.join(&*p));
    }
    if let Some(DriverConfig::OpenLoop { file, .. }) = s.driver.as_mut() {
        *file = absolute(&dir.join(&*file));
    }
    toml::to_string(&s)
        .map_err(|e| AppError::Internal(format!("{}: resolved scenario: {e}", r.file.display())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use evsim_sim::Scenario;

    #[test]
    fn fnv1a64_matches_the_reference_values() {
        // The published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), "cbf29ce484222325");
        assert_eq!(fnv1a64(b"a"), "af63dc4c8601ec8c");
        assert_eq!(fnv1a64(b"foobar"), "85944171f73967e8");
    }

    /// Every shipped scenario's resolved TOML loads back to the same scenario from elsewhere.
    #[test]
    fn resolved_scenarios_round_trip() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut files = Vec::new();
        for dir in [
            "scenarios",
            "scenarios/lateral",
            "scenarios/iwm",
            "scenarios/own",
        ] {
            for entry in std::fs::read_dir(root.join(dir))
                .into_iter()
                .flatten()
                .flatten()
            {
                let p = entry.path();
                if p.extension().is_some_and(|e| e == "toml") && !p.ends_with("paper.toml") {
                    files.push(p);
                }
            }
        }
        assert!(files.len() >= 4, "{files:?}");
        let elsewhere = std::env::temp_dir().join("evsim-resolved-elsewhere.toml");
        for file in files {
            let Ok(r) = Scenario::load(&file, &["friction.mu=0.5".to_string()]) else {
                continue;
            };
            let text = resolved_toml(&r).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
            let back = Scenario::from_str_at(&text, &elsewhere, &[])
                .unwrap_or_else(|e| panic!("{}: {e}\n{text}", file.display()));
            assert_eq!(back.name, r.name);
            assert_eq!(back.friction, r.friction, "{}", file.display());
            assert_eq!(back.duration_s, r.duration_s);
            assert_eq!(back.scenario.controller, r.scenario.controller);
            assert_eq!(back.urdf, absolute(&r.urdf));
            // The text is stable: resolving it again gives it again (below its header line).
            let body = |t: &str| t.split_once('\n').map(|(_, b)| b.to_string());
            let again = resolved_toml(&back).unwrap_or_default();
            assert_eq!(body(&again), body(&text), "{}", file.display());
        }
    }
}
