//! Everything stepped once per control period outside the physics engine: the steering system
//! and the drivers. Engine-free: these build and test without rapier or bevy.

pub mod driver;
pub mod steering;
