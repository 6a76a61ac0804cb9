//! Road geometry for lateral studies, engine-free: reference paths (lines, circular arcs and
//! clothoids, or smoothed x–y points) with arc length, projection of a point onto the path, and
//! planar regions for friction maps, and the reader of two-column CSV files.

pub mod crg;
pub mod path;
pub mod profile;
pub mod region;
pub mod spectrum;
pub mod table;

pub use path::{Path, PathConfig, PathSample, Projection, SegmentConfig, wrap_angle};
pub use region::Region;
