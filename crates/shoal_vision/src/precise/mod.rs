//! shoal's default estimator mode. Being built: see the issue tracker.

use crate::types::{Estimate, EstimateError, Target};

/// Run the default pipeline.
pub fn estimate(_image: &image::RgbImage, _target: &Target) -> Result<Estimate, EstimateError> {
    Err(EstimateError::NoBeams {
        detail: "default mode is not built yet".into(),
    })
}
