//! The VIOVG estimator (Optica 2022): from one camera image to the relative 6-DoF pose
//! `camera_from_pattern` of a vector-light pattern. Two modes:
//! - [`Mode::Paper`]: the paper's pipeline (Fig. 2), stage by stage, in [`paper`].
//! - [`Mode::Default`]: sub-pixel beam lines, a planar-aware solver and joint refinement, built to
//!   be as precise as the geometry allows and to survive real water, in [`precise`].
//!
//! The estimator never depends on the renderer: it works on any 8-bit RGB image.

pub mod paper;
pub mod precise;
pub mod types;

pub use types::{Estimate, EstimateError, ImageLine, Mode, Partial, Target};

/// Estimate the pose of `target`'s pattern in `image` with the chosen mode.
pub fn estimate(
    image: &image::RgbImage,
    target: &Target,
    mode: Mode,
) -> Result<Estimate, EstimateError> {
    match mode {
        Mode::Paper => paper::estimate(image, target),
        Mode::Default => precise::estimate(image, target),
    }
}
