//! A vehicle's camera in a world (`[vehicles.camera]` over the vehicle file's `[camera]`): the
//! frame file's intrinsics plus the forward-looking mount on the body, the frame rate and the
//! modelled processing latency.

use nalgebra::Translation3;
use shoal_math::{Camera, Distortion, Intrinsics, Pose, forward_camera_rotation};
use shoal_optics::sensor::SensorParams;

use crate::bounds;
use crate::diag::{SchemaError, SourceFile};
use crate::mounts::CameraKeys;

/// A camera on a vehicle: intrinsics, mount, frame rate, modelled processing latency, sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleCamera {
    pub name: String,
    pub camera: Camera,
    /// Forward-looking mount (camera z = body x, camera x = body y, camera y = body z).
    pub body_from_camera: Pose,
    pub rate_hz: f64,
    /// Time from capture to the estimate reaching the controller, s.
    pub latency_s: f64,
    pub sensor: SensorParams,
}

/// Build a vehicle's camera from its merged keys (the world's over the vehicle file's, each
/// already checked where it was written); what is missing or does not fit together is reported
/// at `vehicles[idx].camera`. `defaults_file` names the vehicle file in messages.
pub(super) fn build_camera(
    src: &SourceFile,
    idx: &str,
    vehicle: &str,
    c: &CameraKeys,
    defaults_file: &str,
    physics_rate_hz: f64,
) -> Result<VehicleCamera, SchemaError> {
    let at = |k: &'static str| ["vehicles", idx, "camera", k];
    let missing = |k: &'static str| {
        src.error_at(
            &at(k),
            format!("missing; give `{k}` here or in the [camera] table of {defaults_file}"),
        )
    };
    let width = c.width.ok_or_else(|| missing("width"))?;
    let height = c.height.ok_or_else(|| missing("height"))?;
    let fx = c.fx.ok_or_else(|| missing("fx"))?;
    let fy = c.fy.ok_or_else(|| missing("fy"))?;
    let cx = c.cx.ok_or_else(|| missing("cx"))?;
    let cy = c.cy.ok_or_else(|| missing("cy"))?;
    let position = c.position.ok_or_else(|| missing("position"))?;
    let rate_hz = c.rate_hz.ok_or_else(|| missing("rate_hz"))?;
    let latency_s = c.latency_s.unwrap_or(0.0);
    bounds::image_area(src, &["vehicles", idx, "camera"], width, height)?;
    if rate_hz > physics_rate_hz + 1e-9 {
        return Err(src.error_at(
            &at("rate_hz"),
            format!(
                "{rate_hz} Hz is above the physics rate {physics_rate_hz} Hz; lower it or raise simulation.physics_rate_hz"
            ),
        ));
    }
    let ratio = physics_rate_hz / rate_hz;
    if (ratio - ratio.round()).abs() > 1e-6 {
        return Err(src.error_at(
            &at("rate_hz"),
            format!(
                "the physics rate {physics_rate_hz} Hz is not a whole multiple of {rate_hz} Hz; frames are taken on physics steps"
            ),
        ));
    }
    let camera = Camera::new(
        Intrinsics {
            width,
            height,
            fx,
            fy,
            cx,
            cy,
        },
        c.distortion.map(Distortion::from_array),
    )
    .map_err(|e| src.error_at(&["vehicles", idx, "camera"], e.to_string()))?;
    let sensor = SensorParams {
        noise: c.noise.unwrap_or(true),
        ..SensorParams::default()
    };
    Ok(VehicleCamera {
        name: c.name.clone().unwrap_or_else(|| format!("{vehicle}_nose")),
        camera,
        body_from_camera: Pose::from_parts(Translation3::from(position), forward_camera_rotation()),
        rate_hz,
        latency_s,
        sensor,
    })
}
