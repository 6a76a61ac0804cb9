//! `evsim bench`: the speed of a full run against the bare rapier step of the same scene.

use std::path::Path;
use std::time::Instant;

use evsim_sim::app::run_headless;
use evsim_sim::output::TimeSeriesWriter;
use evsim_sim::world::VehicleWorld;
use evsim_sim::{Scenario, Simulation};
use serde::Serialize;

use crate::AppError;

/// What `evsim bench` measures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    /// Scenario name.
    pub scenario: String,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Control steps.
    pub steps: u64,
    /// Wall time of the full run (physics, tyres, motors, EMS, bevy, logging), s.
    pub wall_s: f64,
    /// Simulated time / wall time.
    pub real_time_factor: f64,
    /// Wall time per control step of the full run, µs.
    pub us_per_step: f64,
    /// CPU time of the full run on its thread per control step, µs (Linux `schedstat`; absent
    /// elsewhere): unlike the wall time, it does not count waiting for a core another process
    /// holds, so it compares runs on a shared machine.
    pub cpu_us_per_step: Option<f64>,
    /// rapier bodies in the scene (links on rigid joints are merged into their parent).
    pub bodies: usize,
    /// rapier joints in the scene.
    pub joints: usize,
    /// Wall time per step of the bare rapier scene (same bodies, joints, integration
    /// parameters; no tyre, motor, EMS, bevy or logging work), µs.
    pub bare_rapier_us_per_step: f64,
    /// `us_per_step / bare_rapier_us_per_step`.
    pub overhead_ratio: f64,
    /// The same bare scene with every body's external force reset through rapier's API each
    /// step, as applying any force requires: rapier then rebuilds its joint assembly every
    /// step, a cost of the engine that no forced scene avoids, µs.
    pub bare_rapier_forced_us_per_step: f64,
    /// `us_per_step / bare_rapier_forced_us_per_step`.
    pub overhead_vs_forced_ratio: f64,
    /// Peak resident memory of this process, MB (Linux `VmHWM`; absent elsewhere).
    pub peak_rss_mb: Option<f64>,
}

/// Peak resident set size of this process, MB, from `/proc/self/status`.
fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// CPU time this thread has run, s, from `/proc/thread-self/schedstat` (ns on the CPU first).
fn thread_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = stat.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Runs `scenario` with its logging into `out`, then the bare rapier scene for as many steps.
pub fn bench(scenario: &Path, overrides: &[String], out: &Path) -> Result<BenchReport, AppError> {
    let s = Scenario::load(scenario, overrides)?;
    let sim = Simulation::new(&s)?;
    std::fs::create_dir_all(out).map_err(AppError::io(out))?;
    let every = (s.scenario.log_every_s / s.scenario.control_period_s).round() as u64;
    let log = TimeSeriesWriter::create(out, s.scenario.log_format, &sim, every)?;
    let model = sim.model().clone();
    let (started, cpu_started_s) = (Instant::now(), thread_cpu_s());
    let sim = run_headless(sim, Some(log), u64::MAX, |_| {})?;
    if let Some(e) = sim.divergence() {
        return Err(e.into());
    }
    let wall_s = started.elapsed().as_secs_f64();
    let cpu_s = cpu_started_s.and_then(|t0| Some(thread_cpu_s()? - t0));
    let steps = sim.state().steps;

    let sc = &s.scenario;
    let bare_steps = steps * u64::from(sc.physics.substeps.max(1));
    let bare = |touch_bodies: bool| {
        let mut world = VehicleWorld::new(
            &model,
            sc.control_period_s,
            sc.physics,
            sc.initial_speed_mps,
        );
        let started = Instant::now();
        for _ in 0..bare_steps {
            world.step_bare(touch_bodies);
        }
        (
            started.elapsed().as_secs_f64(),
            world.body_and_joint_counts(),
        )
    };
    let (bare_s, (bodies, joints)) = bare(false);
    let (forced_s, _) = bare(true);
    let per = |total: f64| 1e6 * total / steps.max(1) as f64;
    Ok(BenchReport {
        scenario: s.name,
        simulated_s: sim.state().t_s,
        steps,
        wall_s,
        real_time_factor: sim.state().t_s / wall_s,
        us_per_step: per(wall_s),
        cpu_us_per_step: cpu_s.map(per),
        bodies,
        joints,
        bare_rapier_us_per_step: per(bare_s),
        overhead_ratio: wall_s / bare_s,
        bare_rapier_forced_us_per_step: per(forced_s),
        overhead_vs_forced_ratio: wall_s / forced_s,
        peak_rss_mb: peak_rss_mb(),
    })
}
