//! Vehicle model: compiled once from a URDF file and a parameter file, then immutable.
//! Also the engine-free PMSM drive (eqs. 10–11), battery models and the derating that keeps the
//! drives within their own and the battery's limits.

pub mod battery;
pub mod brake;
pub mod derate;
pub mod detect;
pub mod error;
pub mod mass;
pub mod mesh;
pub mod model;
pub mod motor;
pub mod overrides;
pub mod params;
pub mod suspension;
pub mod urdf;

pub use brake::{BrakeDistribution, BrakeParams, BrakeSystem};
pub use error::{FieldError, VehicleError};
pub use mass::MassProps;
pub use model::{
    AxleGeometry, AxleSuspension, JointKind, JointModel, LinkModel, LoadOptions, SteerJoint,
    SuspensionSummary, VehicleModel, WheelModel, default_params_path, read_urdf,
};
pub use overrides::{apply_toml_override, override_setting};
pub use params::{AeroParams, VehicleParams, WheelParams, toml_error_message};
pub use suspension::{AntiRollBar, SuspensionParams, WheelSuspension};
pub use urdf::{Urdf, UrdfJointType};
