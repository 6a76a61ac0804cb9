//! The scenario parser (with its overrides, friction map, path, driver and cycle readers) must
//! never panic: any input is a resolved scenario or an error. Input: scenario TOML; lines after
//! a NUL byte are `--set` overrides.
#![no_main]

use std::path::Path;

use evsim_sim::Scenario;
use evsim_sim::scenario::parse_cycle;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let (scenario, overrides) = text.split_once('\0').unwrap_or((&text, ""));
    let overrides: Vec<String> = overrides.lines().map(str::to_string).collect();
    let _ = Scenario::from_str_at(scenario, Path::new("/nonexistent/fuzz/s.toml"), &overrides);
    let _ = parse_cycle(scenario, Path::new("c.csv"));
});
