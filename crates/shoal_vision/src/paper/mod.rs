//! The paper's pipeline (VIOVG, Fig. 2). Being built: see the issue tracker.

use crate::types::{Estimate, EstimateError, Target};

/// Run the paper's pipeline.
pub fn estimate(_image: &image::RgbImage, _target: &Target) -> Result<Estimate, EstimateError> {
    Err(EstimateError::NoBeams {
        detail: "paper mode is not built yet".into(),
    })
}
