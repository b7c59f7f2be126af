//! shoal's file formats: TOML frame files (one camera, one pattern, water, sensor, pose), vehicle
//! files and world files, their validation and their presets. Every error names the file, the
//! line and the key, and says what to change (see [`diag`]).

pub mod bounds;
pub mod design;
pub mod diag;
pub mod frame;
pub mod monte_carlo;
pub mod mounts;
pub mod navigation;
pub mod roles;
pub mod vehicle;
pub mod world;

pub use diag::{SchemaError, SourceFile};
