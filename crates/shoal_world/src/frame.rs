//! The frame file (the input of `shoal render` and `shoal estimate`): one camera, one
//! light pattern and, for rendering, the water, the sensor and the pose `camera_from_pattern`.
//!
//! ```toml
//! [camera]            # width height fx fy cx cy, optional distortion = [k1, k2, p1, p2, k3]
//! [pattern]           # wavelength_nm; [[pattern.lasers]] origin, direction, power_w?, divergence_mrad?, waist_radius_mm?
//! [water]             # optional: preset?, attenuation_per_m, scattering_per_m?, reference_nm?, phase_g?,
//!                     #   veiling_radiance?, veiling_wavelength_nm?, veiling_gradient?,
//!                     #   multiple_scattering? (true by default; false: single scattering only)
//! [sensor]            # optional: seed?, exposure? ("auto" or full-scale radiance), auto_target?,
//!                     #   full_well_electrons?, read_noise_electrons?, noise?, vignetting?, defocus_sigma_px?
//! [pose]              # optional: rotation (3×3 rows), translation (m): camera_from_pattern
//! [[others]]          # optional extension: more patterns, each with [others.pattern] and [others.pose]
//! [[hulls]]           # optional: semi_length_m, radius_m, albedo?, rotation, translation (camera_from_hull)
//! ```
//!
//! Every problem is reported as `file:line: \`key\`: what is wrong; what to do`.

use std::path::Path;

use nalgebra::{Matrix3, Point3, Vector3};
use serde::Deserialize;
use shoal_math::pose::pose_from_matrix;
use shoal_math::{Camera, Distortion, Intrinsics, PatternGeometry, Pose};
use shoal_optics::laser::{LaserRadiometry, Pattern};
use shoal_optics::sensor::{Exposure, SensorParams, Vignetting};
use shoal_optics::water::{DEFAULT_PHASE_G, DEFAULT_SCATTERING_ALBEDO, Veiling, Water};
use shoal_optics::{HullSilhouette, Scene};

use crate::bounds::{
    self, MAX_DEFOCUS_SIGMA_PX, MAX_DIVERGENCE_MRAD, MAX_FRAME_OBJECTS, MAX_LASER_POWER_W,
    MAX_LASERS,
};
use crate::diag::{SchemaError, SourceFile, finite};

/// The sensor table: parameters and the noise seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameSensor {
    pub params: SensorParams,
    /// Noise seed (default 1).
    pub seed: u64,
}

/// A further pattern in the frame (the `[[others]]` extension): its lights and its pose.
#[derive(Debug, Clone, PartialEq)]
pub struct OtherPattern {
    pub pattern: Pattern,
    pub camera_from_pattern: Pose,
}

/// A hull in the frame (`[[hulls]]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameHull {
    pub hull: HullSilhouette,
    pub camera_from_hull: Pose,
}

/// A validated frame file.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub camera: Camera,
    pub pattern: Pattern,
    pub water: Option<Water>,
    pub sensor: Option<FrameSensor>,
    /// `camera_from_pattern`.
    pub pose: Option<Pose>,
    pub others: Vec<OtherPattern>,
    pub hulls: Vec<FrameHull>,
}

impl Frame {
    /// The scene to render: the water, this frame's pattern at `[pose]`, the `[[others]]` and the
    /// `[[hulls]]`. Rendering needs `[water]` and `[pose]`; their absence is reported against
    /// `file` (the frame file's path).
    pub fn scene(&self, file: &Path) -> Result<Scene, SchemaError> {
        let missing = |key: &str, example: &str| SchemaError::Invalid {
            file: file.to_path_buf(),
            line: None,
            key: key.to_string(),
            message: format!("table missing; rendering needs it, e.g. {example}"),
        };
        let water = self
            .water
            .ok_or_else(|| missing("water", "[water] attenuation_per_m = 0.15"))?;
        let pose = self.pose.ok_or_else(|| {
            missing(
                "pose",
                "[pose] rotation = [[1,0,0],[0,1,0],[0,0,1]] translation = [0, 0, 10]",
            )
        })?;
        let mut patterns = vec![(self.pattern.clone(), pose)];
        patterns.extend(
            self.others
                .iter()
                .map(|o| (o.pattern.clone(), o.camera_from_pattern)),
        );
        Ok(Scene {
            water,
            patterns,
            hulls: self
                .hulls
                .iter()
                .map(|h| (h.hull, h.camera_from_hull))
                .collect(),
        })
    }
}

/// Read and validate a frame file.
pub fn load_frame(path: &Path) -> Result<Frame, SchemaError> {
    parse_frame(&SourceFile::read(path)?)
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFrame {
    camera: RawCamera,
    pattern: RawPattern,
    water: Option<RawWater>,
    sensor: Option<RawSensor>,
    pose: Option<RawPose>,
    #[serde(default)]
    others: Vec<RawOther>,
    #[serde(default)]
    hulls: Vec<RawHull>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCamera {
    width: u32,
    height: u32,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    distortion: Option<[f64; 5]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPattern {
    wavelength_nm: f64,
    lasers: Vec<RawLaser>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLaser {
    origin: [f64; 3],
    direction: [f64; 3],
    power_w: Option<f64>,
    divergence_mrad: Option<f64>,
    waist_radius_mm: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawWater {
    preset: Option<String>,
    attenuation_per_m: Option<f64>,
    scattering_per_m: Option<f64>,
    reference_nm: Option<f64>,
    phase_g: Option<f64>,
    veiling_radiance: Option<f64>,
    veiling_wavelength_nm: Option<f64>,
    veiling_gradient: Option<f64>,
    multiple_scattering: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawExposure {
    Word(String),
    Number(f64),
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawVignetting {
    Word(String),
    Coefficients([f64; 3]),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSensor {
    seed: Option<u64>,
    exposure: Option<RawExposure>,
    auto_target: Option<f64>,
    full_well_electrons: Option<f64>,
    read_noise_electrons: Option<f64>,
    noise: Option<bool>,
    vignetting: Option<RawVignetting>,
    defocus_sigma_px: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPose {
    rotation: [[f64; 3]; 3],
    translation: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOther {
    pattern: RawPattern,
    pose: RawPose,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHull {
    semi_length_m: f64,
    radius_m: f64,
    albedo: Option<f64>,
    rotation: [[f64; 3]; 3],
    translation: [f64; 3],
}

/// Parse and validate a frame file held in memory.
pub fn parse_frame(src: &SourceFile) -> Result<Frame, SchemaError> {
    let raw: RawFrame = src.parse()?;
    let camera = camera(src, &raw.camera)?;
    let pattern = parse_pattern(src, &["pattern"], &raw.pattern)?;
    let water = raw
        .water
        .as_ref()
        .map(|w| water(src, w, pattern.wavelength_nm))
        .transpose()?;
    let sensor = raw.sensor.as_ref().map(|s| sensor(src, s)).transpose()?;
    let pose = raw
        .pose
        .as_ref()
        .map(|p| parse_pose(src, &["pose"], p))
        .transpose()?;
    bounds::count_at_most(
        src,
        &["others"],
        raw.others.len(),
        MAX_FRAME_OBJECTS,
        "[[others]] patterns",
    )?;
    bounds::count_at_most(
        src,
        &["hulls"],
        raw.hulls.len(),
        MAX_FRAME_OBJECTS,
        "[[hulls]]",
    )?;
    let mut others = Vec::with_capacity(raw.others.len());
    for (i, o) in raw.others.iter().enumerate() {
        let idx = i.to_string();
        others.push(OtherPattern {
            pattern: parse_pattern(src, &["others", &idx, "pattern"], &o.pattern)?,
            camera_from_pattern: parse_pose(src, &["others", &idx, "pose"], &o.pose)?,
        });
    }
    let mut hulls = Vec::with_capacity(raw.hulls.len());
    for (i, h) in raw.hulls.iter().enumerate() {
        let idx = i.to_string();
        hulls.push(hull(src, &idx, h)?);
    }
    Ok(Frame {
        camera,
        pattern,
        water,
        sensor,
        pose,
        others,
        hulls,
    })
}

fn positive(src: &SourceFile, path: &[&str], value: f64) -> Result<f64, SchemaError> {
    finite(src, path, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(src.error_at(path, format!("{value} must be > 0; give a positive value")))
    }
}

fn non_negative(src: &SourceFile, path: &[&str], value: f64) -> Result<f64, SchemaError> {
    finite(src, path, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(src.error_at(
            path,
            format!("{value} must be ≥ 0; give a non-negative value"),
        ))
    }
}

fn wavelength(src: &SourceFile, path: &[&str], value: f64) -> Result<f64, SchemaError> {
    finite(src, path, value)?;
    if (200.0..=2000.0).contains(&value) {
        Ok(value)
    } else {
        Err(src.error_at(
            path,
            format!("{value} nm is outside 200–2000 nm; give a wavelength in nanometres"),
        ))
    }
}

pub(crate) fn camera(src: &SourceFile, c: &RawCamera) -> Result<Camera, SchemaError> {
    for (key, v) in [("width", c.width), ("height", c.height)] {
        bounds::image_side(src, &["camera", key], v)?;
    }
    bounds::image_area(src, &["camera"], c.width, c.height)?;
    positive(src, &["camera", "fx"], c.fx)?;
    positive(src, &["camera", "fy"], c.fy)?;
    finite(src, &["camera", "cx"], c.cx)?;
    finite(src, &["camera", "cy"], c.cy)?;
    let distortion = match c.distortion {
        Some(d) => {
            for (i, v) in d.iter().enumerate() {
                finite(src, &["camera", "distortion", &i.to_string()], *v)?;
            }
            Some(Distortion::from_array(d))
        }
        None => None,
    };
    let intrinsics = Intrinsics {
        width: c.width,
        height: c.height,
        fx: c.fx,
        fy: c.fy,
        cx: c.cx,
        cy: c.cy,
    };
    Camera::new(intrinsics, distortion).map_err(|e| src.error_at(&["camera"], e.to_string()))
}

fn parse_pattern(src: &SourceFile, at: &[&str], p: &RawPattern) -> Result<Pattern, SchemaError> {
    let key = |rest: &[&str]| -> Vec<String> {
        at.iter()
            .chain(rest.iter())
            .map(|s| (*s).to_string())
            .collect()
    };
    let err = |rest: &[&str], msg: String| {
        let k = key(rest);
        let refs: Vec<&str> = k.iter().map(String::as_str).collect();
        src.error_at(&refs, msg)
    };
    let wl_key = key(&["wavelength_nm"]);
    let wl_refs: Vec<&str> = wl_key.iter().map(String::as_str).collect();
    let wavelength_nm = wavelength(src, &wl_refs, p.wavelength_nm)?;
    if p.lasers.len() < 2 {
        return Err(err(
            &["lasers"],
            format!(
                "{} laser(s) given; a pattern needs at least 2 [[…lasers]] tables",
                p.lasers.len()
            ),
        ));
    }
    if p.lasers.len() > MAX_LASERS {
        return Err(err(
            &["lasers"],
            format!(
                "{} lasers given; at most {MAX_LASERS} are allowed, remove some",
                p.lasers.len()
            ),
        ));
    }
    let mut rays = Vec::with_capacity(p.lasers.len());
    let mut radiometry = Vec::with_capacity(p.lasers.len());
    let defaults = LaserRadiometry::default();
    for (i, l) in p.lasers.iter().enumerate() {
        let idx = i.to_string();
        let check = |field: &str, v: f64| -> Result<f64, SchemaError> {
            let k = key(&["lasers", &idx, field]);
            let refs: Vec<&str> = k.iter().map(String::as_str).collect();
            finite(src, &refs, v)
        };
        for v in l.origin {
            check("origin", v)?;
        }
        for v in l.direction {
            check("direction", v)?;
        }
        let direction = Vector3::from(l.direction);
        if direction.norm() <= 1e-12 {
            return Err(err(
                &["lasers", &idx, "direction"],
                "the direction is zero; give a non-zero vector (it need not be unit length)"
                    .to_string(),
            ));
        }
        rays.push((Point3::from(l.origin), direction));
        let mut r = defaults;
        if let Some(v) = l.power_w {
            check("power_w", v)?;
            if v < 0.0 {
                return Err(err(
                    &["lasers", &idx, "power_w"],
                    format!("{v} W is negative; give a power ≥ 0"),
                ));
            }
            if v > MAX_LASER_POWER_W {
                return Err(err(
                    &["lasers", &idx, "power_w"],
                    format!(
                        "{v} W is above the limit of {MAX_LASER_POWER_W} W; give a smaller power"
                    ),
                ));
            }
            r.power_w = v;
        }
        if let Some(v) = l.divergence_mrad {
            check("divergence_mrad", v)?;
            if v < 0.0 {
                return Err(err(
                    &["lasers", &idx, "divergence_mrad"],
                    format!("{v} mrad is negative; give a divergence ≥ 0"),
                ));
            }
            if v > MAX_DIVERGENCE_MRAD {
                return Err(err(
                    &["lasers", &idx, "divergence_mrad"],
                    format!(
                        "{v} mrad is above the limit of {MAX_DIVERGENCE_MRAD} mrad; give a narrower beam"
                    ),
                ));
            }
            r.divergence_mrad = v;
        }
        if let Some(v) = l.waist_radius_mm {
            check("waist_radius_mm", v)?;
            if v <= 0.0 || v > 1000.0 {
                return Err(err(
                    &["lasers", &idx, "waist_radius_mm"],
                    format!(
                        "{v} mm is outside (0, 1000] mm; give the beam's 1/e² radius at the outlet"
                    ),
                ));
            }
            r.waist_radius_m = v * 1e-3;
        }
        radiometry.push(r);
    }
    let geometry = PatternGeometry::new(&rays).map_err(|e| err(&["lasers"], e.to_string()))?;
    Pattern::new(geometry, wavelength_nm, radiometry).map_err(|e| err(&[], e.to_string()))
}

pub(crate) fn water(src: &SourceFile, w: &RawWater, pattern_nm: f64) -> Result<Water, SchemaError> {
    let mut water = if let Some(name) = &w.preset {
        Water::preset(name).map_err(|e| src.error_at(&["water", "preset"], e.to_string()))?
    } else {
        let Some(c) = w.attenuation_per_m else {
            return Err(src.error_at(
                &["water", "attenuation_per_m"],
                "missing; give the beam attenuation c in m⁻¹ or a preset = \"pool\" | \
                 \"clear_ocean\" | \"coastal\" | \"turbid_harbour\"",
            ));
        };
        let mut water = Water::pool();
        water.attenuation_per_m = c;
        water.scattering_per_m = c * DEFAULT_SCATTERING_ALBEDO;
        water.reference_nm = pattern_nm;
        water.phase_g = DEFAULT_PHASE_G;
        water
    };
    if let Some(c) = w.attenuation_per_m {
        let c = non_negative(src, &["water", "attenuation_per_m"], c)?;
        // A preset with only `c` overridden keeps the preset's single-scattering albedo b/c.
        if w.preset.is_some() && water.attenuation_per_m > 0.0 {
            water.scattering_per_m *= c / water.attenuation_per_m;
        }
        water.attenuation_per_m = c;
    }
    if let Some(b) = w.scattering_per_m {
        water.scattering_per_m = non_negative(src, &["water", "scattering_per_m"], b)?;
    }
    if water.scattering_per_m > water.attenuation_per_m {
        return Err(src.error_at(
            &["water", "scattering_per_m"],
            format!(
                "scattering {} m⁻¹ exceeds attenuation {} m⁻¹; b must not exceed c = a + b",
                water.scattering_per_m, water.attenuation_per_m
            ),
        ));
    }
    if let Some(v) = w.reference_nm {
        water.reference_nm = wavelength(src, &["water", "reference_nm"], v)?;
    }
    if let Some(g) = w.phase_g {
        finite(src, &["water", "phase_g"], g)?;
        if !(g > -1.0 && g < 1.0) {
            return Err(src.error_at(
                &["water", "phase_g"],
                format!("{g} is outside (−1, 1); natural waters have g ≈ 0.92"),
            ));
        }
        water.phase_g = g;
    }
    let mut veiling = Veiling::default();
    if let Some(v) = w.veiling_radiance {
        veiling.radiance_w_m2_sr = non_negative(src, &["water", "veiling_radiance"], v)?;
    }
    if let Some(v) = w.veiling_wavelength_nm {
        veiling.wavelength_nm = wavelength(src, &["water", "veiling_wavelength_nm"], v)?;
    }
    if let Some(v) = w.veiling_gradient {
        veiling.vertical_gradient = finite(src, &["water", "veiling_gradient"], v)?;
    }
    water.veiling = veiling;
    // Multiple scattering is on unless the file turns it off (docs/turbid-water.md).
    water.multiple_scattering = w.multiple_scattering.unwrap_or(true);
    water
        .validate()
        .map_err(|e| src.error_at(&["water"], e.to_string()))?;
    Ok(water)
}

pub(crate) fn sensor(src: &SourceFile, s: &RawSensor) -> Result<FrameSensor, SchemaError> {
    let mut p = SensorParams::default();
    let target = match s.auto_target {
        Some(t) => {
            finite(src, &["sensor", "auto_target"], t)?;
            if !(t > 0.0 && t <= 1.0) {
                return Err(src.error_at(
                    &["sensor", "auto_target"],
                    format!("{t} is outside (0, 1]; give the fraction of full scale, e.g. 0.8"),
                ));
            }
            t
        }
        None => 0.8,
    };
    p.exposure = match &s.exposure {
        None => Exposure::Auto { target },
        Some(RawExposure::Word(w)) if w == "auto" => Exposure::Auto { target },
        Some(RawExposure::Word(w)) => {
            return Err(src.error_at(
                &["sensor", "exposure"],
                format!(
                    "\"{w}\" is not an exposure; give \"auto\" or the full-scale radiance in W m⁻² sr⁻¹"
                ),
            ));
        }
        Some(RawExposure::Number(v)) => {
            Exposure::FullScaleRadiance(positive(src, &["sensor", "exposure"], *v)?)
        }
    };
    if let Some(v) = s.full_well_electrons {
        p.full_well_electrons = positive(src, &["sensor", "full_well_electrons"], v)?;
    }
    if let Some(v) = s.read_noise_electrons {
        p.read_noise_electrons = non_negative(src, &["sensor", "read_noise_electrons"], v)?;
    }
    if let Some(v) = s.noise {
        p.noise = v;
    }
    if let Some(v) = &s.vignetting {
        p.vignetting = match v {
            RawVignetting::Word(w) if w == "none" => Vignetting::None,
            RawVignetting::Word(w) if w == "cos4" => Vignetting::Cos4,
            RawVignetting::Word(w) => {
                return Err(src.error_at(
                    &["sensor", "vignetting"],
                    format!(
                        "\"{w}\" is not a vignetting law; give \"none\", \"cos4\" or [k1, k2, k3]"
                    ),
                ));
            }
            RawVignetting::Coefficients(k) => {
                for (i, x) in k.iter().enumerate() {
                    finite(src, &["sensor", "vignetting", &i.to_string()], *x)?;
                }
                Vignetting::Polynomial(*k)
            }
        };
    }
    if let Some(v) = s.defocus_sigma_px {
        p.defocus_sigma_px = bounds::within(
            src,
            &["sensor", "defocus_sigma_px"],
            v,
            0.0,
            MAX_DEFOCUS_SIGMA_PX,
            "px",
        )?;
    }
    p.validate()
        .map_err(|e| src.error_at(&["sensor"], e.to_string()))?;
    Ok(FrameSensor {
        params: p,
        seed: s.seed.unwrap_or(1),
    })
}

fn pose_parts(
    src: &SourceFile,
    at: &[&str],
    rotation: &[[f64; 3]; 3],
    translation: &[f64; 3],
) -> Result<Pose, SchemaError> {
    let with = |rest: &[&str]| -> Vec<String> {
        at.iter()
            .chain(rest.iter())
            .map(|s| (*s).to_string())
            .collect()
    };
    for (i, row) in rotation.iter().enumerate() {
        for v in row {
            let k = with(&["rotation", &i.to_string()]);
            let refs: Vec<&str> = k.iter().map(String::as_str).collect();
            finite(src, &refs, *v)?;
        }
    }
    for v in translation {
        let k = with(&["translation"]);
        let refs: Vec<&str> = k.iter().map(String::as_str).collect();
        finite(src, &refs, *v)?;
    }
    let m = Matrix3::from_fn(|r, c| rotation[r][c]);
    let t = Vector3::from(*translation);
    pose_from_matrix(&m, &t).map_err(|e| {
        let k = with(&["rotation"]);
        let refs: Vec<&str> = k.iter().map(String::as_str).collect();
        src.error_at(&refs, e.to_string())
    })
}

fn parse_pose(src: &SourceFile, at: &[&str], p: &RawPose) -> Result<Pose, SchemaError> {
    pose_parts(src, at, &p.rotation, &p.translation)
}

fn hull(src: &SourceFile, idx: &str, h: &RawHull) -> Result<FrameHull, SchemaError> {
    let semi = bounds::positive_at_most(
        src,
        &["hulls", idx, "semi_length_m"],
        h.semi_length_m,
        bounds::MAX_HULL_SIZE_M,
        "m",
    )?;
    let radius = bounds::positive_at_most(
        src,
        &["hulls", idx, "radius_m"],
        h.radius_m,
        bounds::MAX_HULL_SIZE_M,
        "m",
    )?;
    let albedo = match h.albedo {
        Some(a) => {
            finite(src, &["hulls", idx, "albedo"], a)?;
            if !(0.0..=1.0).contains(&a) {
                return Err(src.error_at(
                    &["hulls", idx, "albedo"],
                    format!("{a} is outside [0, 1]; give a diffuse reflectance"),
                ));
            }
            a
        }
        None => 0.3,
    };
    let hull = HullSilhouette::new(semi, radius, albedo)
        .map_err(|e| src.error_at(&["hulls", idx], e.to_string()))?;
    let camera_from_hull = pose_parts(src, &["hulls", idx], &h.rotation, &h.translation)?;
    Ok(FrameHull {
        hull,
        camera_from_hull,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r"
[camera]
width = 640
height = 480
fx = 800.0
fy = 800.0
cx = 320.0
cy = 240.0

[pattern]
wavelength_nm = 450.0
[[pattern.lasers]]
origin = [-0.055, -0.055, 0.0]
direction = [-0.966, 0.259, 0.0]
[[pattern.lasers]]
origin = [-0.055, 0.055, 0.0]
direction = [-0.966, -0.259, 0.0]
power_w = 0.1

[water]
attenuation_per_m = 0.15

[sensor]
seed = 7

[pose]
rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
translation = [0.0, 0.0, 10.0]
";

    fn parse(text: &str) -> Result<Frame, SchemaError> {
        parse_frame(&SourceFile::from_text("f.toml", text))
    }

    fn err(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    #[test]
    fn good_frame_parses() {
        let f = parse(GOOD).unwrap();
        assert_eq!(f.camera.width(), 640);
        assert_eq!(f.pattern.lasers().len(), 2);
        assert!((f.pattern.radiometry[1].power_w - 0.1).abs() < 1e-15);
        let w = f.water.unwrap();
        assert!((w.coefficients(450.0).attenuation_per_m - 0.15).abs() < 1e-12);
        assert_eq!(f.sensor.unwrap().seed, 7);
        assert!((f.pose.unwrap().translation.vector.z - 10.0).abs() < 1e-15);
        // Only camera and pattern are required.
        let minimal = GOOD.split("[water]").next().unwrap();
        let f = parse(minimal).unwrap();
        assert!(f.water.is_none() && f.pose.is_none() && f.sensor.is_none());
    }

    #[test]
    fn missing_table() {
        let text = GOOD.replace("[camera]", "[camerax]");
        let e = err(&text);
        assert!(e.starts_with("f.toml:"), "{e}");
        assert!(e.contains("camera"), "{e}");
    }

    #[test]
    fn wrong_type() {
        let e = err(&GOOD.replace("width = 640", "width = \"wide\""));
        assert!(e.starts_with("f.toml:3:"), "{e}");
        assert!(e.contains("invalid type"), "{e}");
    }

    #[test]
    fn unknown_key() {
        let e = err(&GOOD.replace("[water]\n", "[water]\nturbidity = 3\n"));
        assert!(e.contains("`turbidity`"), "{e}");
        assert!(e.contains("unknown field"), "{e}");
        assert!(e.starts_with("f.toml:21:"), "{e}");
    }

    #[test]
    fn non_finite_number() {
        let e = err(&GOOD.replace("fx = 800.0", "fx = nan"));
        assert_eq!(
            e,
            "f.toml:5: `camera.fx`: NaN is not a finite number; give a real value"
        );
        let e = err(&GOOD.replace(
            "translation = [0.0, 0.0, 10.0]",
            "translation = [0.0, inf, 10.0]",
        ));
        assert!(e.starts_with("f.toml:28: `pose.translation`"), "{e}");
    }

    #[test]
    fn zero_direction() {
        let e = err(&GOOD.replace(
            "direction = [-0.966, -0.259, 0.0]",
            "direction = [0.0, 0.0, 0.0]",
        ));
        assert!(
            e.starts_with("f.toml:17: `pattern.lasers[1].direction`"),
            "{e}"
        );
        assert!(e.contains("zero"), "{e}");
    }

    #[test]
    fn non_rotation_pose() {
        let e = err(&GOOD.replace(
            "[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]",
            "[0.0, 1.0, 0.0], [0.0, 0.0, -1.0]",
        ));
        assert!(e.starts_with("f.toml:27: `pose.rotation`"), "{e}");
        assert!(e.contains("not a rotation"), "{e}");
    }

    #[test]
    fn zero_image_size() {
        let e = err(&GOOD.replace("height = 480", "height = 0"));
        assert!(e.starts_with("f.toml:4: `camera.height`"), "{e}");
        assert!(e.contains("zero"), "{e}");
    }

    #[test]
    fn negative_attenuation_and_bad_water() {
        let e = err(&GOOD.replace("attenuation_per_m = 0.15", "attenuation_per_m = -0.15"));
        assert!(e.starts_with("f.toml:21: `water.attenuation_per_m`"), "{e}");
        let e = err(&GOOD.replace(
            "attenuation_per_m = 0.15",
            "attenuation_per_m = 0.15\nscattering_per_m = 0.3",
        ));
        assert!(
            e.contains("`water.scattering_per_m`") && e.contains("exceeds"),
            "{e}"
        );
        let e = err(&GOOD.replace("attenuation_per_m = 0.15", "preset = \"bathtub\""));
        assert!(
            e.contains("`water.preset`") && e.contains("unknown water preset"),
            "{e}"
        );
        let e = err(&GOOD.replace("attenuation_per_m = 0.15", "phase_g = 0.9"));
        assert!(
            e.contains("`water.attenuation_per_m`") && e.contains("missing"),
            "{e}"
        );
    }

    #[test]
    fn bad_sensor_and_laser_values() {
        let e = err(&GOOD.replace("seed = 7", "exposure = \"bright\""));
        assert!(e.starts_with("f.toml:24: `sensor.exposure`"), "{e}");
        let e = err(&GOOD.replace("seed = 7", "exposure = -1.0"));
        assert!(e.contains("`sensor.exposure`") && e.contains("> 0"), "{e}");
        let e = err(&GOOD.replace("power_w = 0.1", "power_w = -0.1"));
        assert!(
            e.starts_with("f.toml:18: `pattern.lasers[1].power_w`"),
            "{e}"
        );
        let e = err(&GOOD.replace("wavelength_nm = 450.0", "wavelength_nm = 45.0"));
        assert!(e.starts_with("f.toml:11: `pattern.wavelength_nm`"), "{e}");
        let e = err(&GOOD.replace("seed = 7", "seed = -3"));
        assert!(e.starts_with("f.toml:24:"), "{e}");
    }

    #[test]
    fn others_and_hulls_extension() {
        let extra = r"
[[others]]
[others.pattern]
wavelength_nm = 520.0
[[others.pattern.lasers]]
origin = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
[[others.pattern.lasers]]
origin = [0.0, 0.1, 0.0]
direction = [1.0, 0.0, 0.0]
[others.pose]
rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
translation = [1.0, 0.0, 8.0]

[[hulls]]
semi_length_m = 0.665
radius_m = 0.0955
rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
translation = [0.0, 0.0, 10.5]
";
        let f = parse(&format!("{GOOD}{extra}")).unwrap();
        assert_eq!(f.others.len(), 1);
        assert!((f.others[0].pattern.wavelength_nm - 520.0).abs() < 1e-12);
        assert_eq!(f.hulls.len(), 1);
        let bad = extra.replace(
            "direction = [1.0, 0.0, 0.0]\n[[others",
            "direction = [0.0, 0.0, 0.0]\n[[others",
        );
        let e = err(&format!("{GOOD}{bad}"));
        assert!(e.contains("`others[0].pattern.lasers[0].direction`"), "{e}");
        let bad = extra.replace("radius_m = 0.0955", "radius_m = 0.0");
        let e = err(&format!("{GOOD}{bad}"));
        assert!(e.contains("`hulls[0].radius_m`"), "{e}");
    }

    #[test]
    fn scene_needs_water_and_pose() {
        let f = parse(GOOD).unwrap();
        let scene = f.scene(Path::new("f.toml")).unwrap();
        assert_eq!(scene.patterns.len(), 1);
        assert!((scene.patterns[0].1.translation.vector.z - 10.0).abs() < 1e-15);
        let no_pose = parse(GOOD.split("[pose]").next().unwrap()).unwrap();
        let e = no_pose.scene(Path::new("f.toml")).unwrap_err().to_string();
        assert!(e.starts_with("f.toml: `pose`: table missing"), "{e}");
    }

    #[test]
    fn io_error_names_the_file() {
        let e = load_frame(Path::new("/nonexistent/frame.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("/nonexistent/frame.toml: cannot read"), "{e}");
    }
}
