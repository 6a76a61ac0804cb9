//! Everything stepped once per control period outside the physics engine: the longitudinal
//! controllers (coast, speed PI, the paper's EMS around `evsim-ems`), the steering system and
//! the drivers. Engine-free: these build and test without rapier or bevy.

pub mod braking;
pub mod controller;
pub mod driver;
pub mod ems_controller;
pub mod observation;
pub mod steering;
pub mod vectoring;

pub use controller::{Controller, ControllerConfig};
pub use observation::{MotorCommand, Observation};
