//! The paper's pipeline (VIOVG, Optica 2022, Fig. 2), one module per stage.
//! Being assembled: the geometric stages are in place.

pub mod crossings;
pub mod grey;
pub mod p3p;
pub mod registration;

use crate::types::{Estimate, EstimateError, Target};

/// Run the paper's pipeline.
pub fn estimate(_image: &image::RgbImage, _target: &Target) -> Result<Estimate, EstimateError> {
    Err(EstimateError::NoBeams {
        detail: "paper mode's image stages are not built yet".into(),
    })
}
