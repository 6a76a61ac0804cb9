//! Simulation of a [`evsim_vehicle::VehicleModel`] on rapier3d-f64: the physics scene, scenario
//! files, controllers, the per-step loop, output files and the headless bevy runner.

pub mod app;
pub mod error;
pub mod output;
pub mod scenario;
pub mod sim;
pub mod world;

pub use error::SimError;
pub use scenario::{ResolvedScenario, Scenario};
pub use sim::Simulation;
