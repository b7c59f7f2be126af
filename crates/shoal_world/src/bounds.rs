//! Upper bounds on every size, count, rate and duration a frame, vehicle or world file may ask
//! for, and the located checks that enforce them. A file that asks for more is refused with
//! `file:line: key: message` naming the limit, before anything is allocated or simulated (a
//! 4-gigapixel camera, a trillion-leg lawnmower or a physics rate of 10¹⁹ Hz would otherwise
//! abort the process or run forever). The limits are far beyond any real vehicle, camera or
//! mission; each says what it protects.

use crate::diag::{SchemaError, SourceFile, finite};

/// Longest simulated run, s (one day).
pub const MAX_DURATION_S: f64 = 86_400.0;
/// Physics rate range, Hz (a rigid-body step of at most 1 s, at least 0.1 ms).
pub const MIN_PHYSICS_RATE_HZ: f64 = 1.0;
pub const MAX_PHYSICS_RATE_HZ: f64 = 10_000.0;
/// Most rapier substeps per physics step.
pub const MAX_SUBSTEPS: u32 = 100;
/// Most physics substeps in one run (`duration_s · physics_rate_hz · substeps`).
pub const MAX_TOTAL_SUBSTEPS: f64 = 1e9;
/// Most recorded rows per vehicle (`duration_s / record_interval_s`).
pub const MAX_RECORDED_ROWS: f64 = 1e7;
/// Longest side of a camera image, px, and the most pixels in one (an 8192 × 4096 sensor).
pub const MAX_IMAGE_SIDE_PX: u32 = 8192;
pub const MAX_IMAGE_PIXELS: u64 = 1 << 25;
/// Slowest camera frame rate, Hz (a frame every 100 s).
pub const MIN_CAMERA_RATE_HZ: f64 = 0.01;
/// Longest modelled capture-to-controller latency, s.
pub const MAX_LATENCY_S: f64 = 10.0;
/// Most lasers in one pattern (the estimator pairs every two of them).
pub const MAX_LASERS: usize = 16;
/// Largest pattern (side of the paper preset's square, or any outlet's distance), m.
pub const MAX_PATTERN_SIZE_M: f64 = 10.0;
/// Strongest laser, W, and widest divergence, mrad.
pub const MAX_LASER_POWER_W: f64 = 100.0;
pub const MAX_DIVERGENCE_MRAD: f64 = 1000.0;
/// Most vehicles and docking stations in one world.
pub const MAX_VEHICLES: usize = 64;
pub const MAX_STATIONS: usize = 16;
/// Most entries of a list that the loop walks (command steps, current samples, waypoints,
/// occlusion windows).
pub const MAX_LIST: usize = 100_000;
/// Most lawnmower legs (each becomes two waypoints).
pub const MAX_LAWNMOWER_LEGS: usize = 10_000;
/// Longest distance in a mission or a formation (legs, spacing, ranges, lookaheads), m.
pub const MAX_DISTANCE_M: f64 = 100_000.0;
/// Farthest any position may lie from the origin, m (beyond, f64 metres lose millimetres).
pub const MAX_POSITION_M: f64 = 1e6;
/// Fastest speed or current, m/s.
pub const MAX_SPEED_MPS: f64 = 50.0;
/// Fastest initial turn rate, °/s.
pub const MAX_TURN_RATE_DEG_S: f64 = 3600.0;
/// Most links of one follower.
pub const MAX_FOLLOW_LINKS: usize = 8;
/// Largest docking-station dimension, m.
pub const MAX_STATION_SIZE_M: f64 = 100.0;
/// Largest vehicle dimension (hull length, diameter), m.
pub const MAX_HULL_SIZE_M: f64 = 100.0;
/// Heaviest vehicle, kg.
pub const MAX_MASS_KG: f64 = 1e7;
/// Most thrusters and fins of one vehicle.
pub const MAX_ACTUATORS: usize = 64;
/// Fastest thruster, rpm, and slowest thruster lag, s.
pub const MAX_RPM: f64 = 100_000.0;
pub const MAX_TIME_CONSTANT_S: f64 = 100.0;
/// Most further patterns and hulls in a frame file.
pub const MAX_FRAME_OBJECTS: usize = 64;
/// Widest defocus blur, px (the kernel grows with it).
pub const MAX_DEFOCUS_SIGMA_PX: f64 = 100.0;

/// A table's key path, for located checks of the keys inside it.
pub(crate) struct Loc<'a> {
    pub(crate) src: &'a SourceFile,
    pub(crate) at: Vec<String>,
}

impl<'a> Loc<'a> {
    pub(crate) fn new(src: &'a SourceFile, at: &[&str]) -> Self {
        Self {
            src,
            at: at.iter().map(|s| (*s).to_string()).collect(),
        }
    }

    fn path(&self, rest: &[&str]) -> Vec<String> {
        self.at
            .iter()
            .cloned()
            .chain(rest.iter().map(|s| (*s).to_string()))
            .collect()
    }

    /// An error at `rest` inside the table.
    pub(crate) fn err(&self, rest: &[&str], message: impl Into<String>) -> SchemaError {
        let k = self.path(rest);
        let r: Vec<&str> = k.iter().map(String::as_str).collect();
        self.src.error_at(&r, message)
    }

    pub(crate) fn finite(&self, rest: &[&str], v: f64) -> Result<f64, SchemaError> {
        let k = self.path(rest);
        let r: Vec<&str> = k.iter().map(String::as_str).collect();
        finite(self.src, &r, v)
    }

    /// Finite and within `lo ..= hi` (`unit` names the unit in the message).
    pub(crate) fn within(
        &self,
        rest: &[&str],
        v: f64,
        lo: f64,
        hi: f64,
        unit: &str,
    ) -> Result<f64, SchemaError> {
        within(self.src, &self.path_refs(rest), v, lo, hi, unit)
    }

    /// Finite, positive and at most `hi`.
    pub(crate) fn positive_at_most(
        &self,
        rest: &[&str],
        v: f64,
        hi: f64,
        unit: &str,
    ) -> Result<f64, SchemaError> {
        positive_at_most(self.src, &self.path_refs(rest), v, hi, unit)
    }

    fn path_refs<'b>(&'b self, rest: &[&'b str]) -> Vec<&'b str> {
        self.at
            .iter()
            .map(String::as_str)
            .chain(rest.iter().copied())
            .collect()
    }
}

/// Finite and within `lo ..= hi`.
pub(crate) fn within(
    src: &SourceFile,
    path: &[&str],
    v: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<f64, SchemaError> {
    finite(src, path, v)?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(src.error_at(
            path,
            format!("{v} {unit} is outside {lo} … {hi} {unit}; give a value in that range"),
        ))
    }
}

/// Finite, positive and at most `hi`.
pub(crate) fn positive_at_most(
    src: &SourceFile,
    path: &[&str],
    v: f64,
    hi: f64,
    unit: &str,
) -> Result<f64, SchemaError> {
    finite(src, path, v)?;
    if v <= 0.0 {
        Err(src.error_at(path, format!("{v} {unit} must be positive")))
    } else if v > hi {
        Err(src.error_at(
            path,
            format!("{v} {unit} is above the limit of {hi} {unit}; give at most {hi}"),
        ))
    } else {
        Ok(v)
    }
}

/// At most `max` entries in a list (`what` names them).
pub(crate) fn count_at_most(
    src: &SourceFile,
    path: &[&str],
    n: usize,
    max: usize,
    what: &str,
) -> Result<(), SchemaError> {
    if n > max {
        Err(src.error_at(
            path,
            format!("{n} {what} given; at most {max} are allowed, remove some"),
        ))
    } else {
        Ok(())
    }
}

/// Every component finite and within ±`max` (a position or a velocity).
pub(crate) fn vector_within(
    src: &SourceFile,
    path: &[&str],
    v: &[f64],
    max: f64,
    unit: &str,
) -> Result<(), SchemaError> {
    for x in v {
        finite(src, path, *x)?;
        if x.abs() > max {
            return Err(src.error_at(
                path,
                format!("{x} {unit} is beyond the limit of ±{max} {unit}; give a smaller value"),
            ));
        }
    }
    Ok(())
}

/// One side of a camera image: at least 1 px, at most [`MAX_IMAGE_SIDE_PX`].
pub(crate) fn image_side(src: &SourceFile, path: &[&str], v: u32) -> Result<u32, SchemaError> {
    if v == 0 {
        Err(src.error_at(path, "image size is zero; give width and height ≥ 1 pixel"))
    } else if v > MAX_IMAGE_SIDE_PX {
        Err(src.error_at(
            path,
            format!(
                "{v} px is above the limit of {MAX_IMAGE_SIDE_PX} px per side; give at most {MAX_IMAGE_SIDE_PX} (a 4K sensor is 3840 × 2160)"
            ),
        ))
    } else {
        Ok(v)
    }
}

/// A whole camera image: at most [`MAX_IMAGE_PIXELS`].
pub(crate) fn image_area(
    src: &SourceFile,
    path: &[&str],
    width: u32,
    height: u32,
) -> Result<(), SchemaError> {
    let pixels = u64::from(width) * u64::from(height);
    if pixels > MAX_IMAGE_PIXELS {
        Err(src.error_at(
            path,
            format!(
                "{width} × {height} = {pixels} px is above the limit of {MAX_IMAGE_PIXELS} px per image; make the image smaller"
            ),
        ))
    } else {
        Ok(())
    }
}
