//! The keys of a camera table and of a lights table, as a world's `[vehicles.camera]` /
//! `[vehicles.lights]` and a vehicle file's `[camera]` / `[lights]` write them. Every key is
//! optional in both: the vehicle file gives the vehicle's own mount (where its camera and its
//! light outlets are, which camera and which pattern it carries), the world the rest and
//! whatever it changes. Each key is checked where it is written, so an error names the file it is
//! in; [`CameraKeys::or`] and [`LightsKeys::or`] merge a world's table over the vehicle file's.
//!
//! ```toml
//! # worlds/vehicles/remus100.toml
//! [camera]                        # the nose camera (any key of [vehicles.camera])
//! width = 1920
//! height = 1080
//! fx = 1400.0
//! fy = 1400.0
//! cx = 960.0
//! cy = 540.0
//! position = [0.6, 0.0, 0.0]      # mount on the body, m (it looks forward along body x)
//! rate_hz = 10.0
//! latency_s = 0.1
//! [lights]                        # the tail lights (any key of [vehicles.lights] but enabled)
//! position = [-0.70, 0.0, 0.0]    # pattern centre on the body, m (beams across the hull)
//! preset = "paper"                # the VIOVG paper's four-beam pattern (Fig. 3a) …
//! side_m = 0.11                   # … outlets on a square of this side (default 0.11 m)
//! theta_deg = 30.0                # … beams of a crossing pair this far apart (default 30°)
//!
//! # a world
//! [[vehicles]]
//! camera = { fx = 1000.0, fy = 1000.0 }      # the vehicle file's camera, wider
//! lights = { wavelength_nm = 520.0 }         # the vehicle file's lights, in green
//! ```
//!
//! See docs/lights.md for the lights keys and the preset.

use nalgebra::{Point3, Vector3};
use serde::Deserialize;

use crate::bounds::{
    self, Loc, MAX_DIVERGENCE_MRAD, MAX_LASER_POWER_W, MAX_LASERS, MAX_LATENCY_S,
    MAX_PATTERN_SIZE_M, MAX_PHYSICS_RATE_HZ, MIN_CAMERA_RATE_HZ,
};
use crate::diag::{SchemaError, SourceFile};

/// A camera table as written (every key optional).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCameraKeys {
    name: Option<String>,
    width: Option<u32>,
    height: Option<u32>,
    fx: Option<f64>,
    fy: Option<f64>,
    cx: Option<f64>,
    cy: Option<f64>,
    distortion: Option<[f64; 5]>,
    /// Mount position on the body, m (the camera looks forward along body x).
    position: Option<[f64; 3]>,
    rate_hz: Option<f64>,
    latency_s: Option<f64>,
    noise: Option<bool>,
}

/// A lights table as written (every key optional).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawLightsKeys {
    wavelength_nm: Option<f64>,
    preset: Option<String>,
    side_m: Option<f64>,
    theta_deg: Option<f64>,
    power_w: Option<f64>,
    divergence_mrad: Option<f64>,
    lasers: Option<Vec<RawLaser>>,
    position: Option<[f64; 3]>,
    enabled: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLaser {
    origin: [f64; 3],
    direction: [f64; 3],
    power_w: Option<f64>,
    divergence_mrad: Option<f64>,
}

/// Camera keys, each checked (finite, in range) where it was written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CameraKeys {
    pub name: Option<String>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub fx: Option<f64>,
    pub fy: Option<f64>,
    pub cx: Option<f64>,
    pub cy: Option<f64>,
    pub distortion: Option<[f64; 5]>,
    pub position: Option<Vector3<f64>>,
    pub rate_hz: Option<f64>,
    pub latency_s: Option<f64>,
    pub noise: Option<bool>,
}

impl CameraKeys {
    /// These keys, with `defaults` filling the ones not given.
    #[must_use]
    pub fn or(&self, defaults: &CameraKeys) -> CameraKeys {
        CameraKeys {
            name: self.name.clone().or_else(|| defaults.name.clone()),
            width: self.width.or(defaults.width),
            height: self.height.or(defaults.height),
            fx: self.fx.or(defaults.fx),
            fy: self.fy.or(defaults.fy),
            cx: self.cx.or(defaults.cx),
            cy: self.cy.or(defaults.cy),
            distortion: self.distortion.or(defaults.distortion),
            position: self.position.or(defaults.position),
            rate_hz: self.rate_hz.or(defaults.rate_hz),
            latency_s: self.latency_s.or(defaults.latency_s),
            noise: self.noise.or(defaults.noise),
        }
    }
}

/// A named pattern geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PatternPreset {
    /// The VIOVG paper's pattern (Fig. 3a): four outlets on the corners of a square, beams in its
    /// plane, the two beams of each crossing pair `theta` apart.
    Paper,
}

/// One laser written out: outlet, direction (any length) and optional radiometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserKeys {
    pub origin: Point3<f64>,
    pub direction: Vector3<f64>,
    pub power_w: Option<f64>,
    pub divergence_mrad: Option<f64>,
}

/// Lights keys, each checked where it was written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LightsKeys {
    pub wavelength_nm: Option<f64>,
    pub preset: Option<PatternPreset>,
    pub side_m: Option<f64>,
    pub theta_rad: Option<f64>,
    /// Default power and divergence of every laser (a laser's own value wins).
    pub power_w: Option<f64>,
    pub divergence_mrad: Option<f64>,
    pub lasers: Option<Vec<LaserKeys>>,
    pub position: Option<Vector3<f64>>,
    pub enabled: Option<bool>,
}

impl LightsKeys {
    /// These keys, with `defaults` filling the ones not given. A table with `lasers` replaces
    /// the defaults' geometry; otherwise `preset`, `side_m` and `theta_deg` are taken key by key
    /// (a preset replaces the defaults' lasers).
    #[must_use]
    pub fn or(&self, defaults: &LightsKeys) -> LightsKeys {
        let (preset, side_m, theta_rad, lasers) = if self.lasers.is_some() {
            (None, self.side_m, self.theta_rad, self.lasers.clone())
        } else {
            let preset = self.preset.or(defaults.preset);
            let lasers = if preset.is_some() {
                None
            } else {
                defaults.lasers.clone()
            };
            (
                preset,
                self.side_m.or(defaults.side_m),
                self.theta_rad.or(defaults.theta_rad),
                lasers,
            )
        };
        LightsKeys {
            wavelength_nm: self.wavelength_nm.or(defaults.wavelength_nm),
            preset,
            side_m,
            theta_rad,
            power_w: self.power_w.or(defaults.power_w),
            divergence_mrad: self.divergence_mrad.or(defaults.divergence_mrad),
            lasers,
            position: self.position.or(defaults.position),
            enabled: self.enabled.or(defaults.enabled),
        }
    }
}

/// A mount's `position` on its carrier (camera or lights), m: within 10 × the largest pattern.
fn mount_position(
    src: &SourceFile,
    at: &[&str],
    position: Option<[f64; 3]>,
) -> Result<Option<Vector3<f64>>, SchemaError> {
    position
        .map(|p| {
            let k = loc_path(at, "position");
            bounds::vector_within(src, &refs(&k), &p, MAX_PATTERN_SIZE_M * 10.0, "m")
                .map(|()| Vector3::from(p))
        })
        .transpose()
}

/// Check a camera table at `at` (per key: finite, positive where it must be, within the limits
/// of [`crate::bounds`]).
pub(crate) fn camera_keys(
    src: &SourceFile,
    at: &[&str],
    c: &RawCameraKeys,
) -> Result<CameraKeys, SchemaError> {
    let loc = Loc::new(src, at);
    let side = |k: &str, v: Option<u32>| -> Result<Option<u32>, SchemaError> {
        v.map(|v| {
            let p = loc_path(at, k);
            bounds::image_side(src, &refs(&p), v)
        })
        .transpose()
    };
    let focal = |k: &str, v: Option<f64>| {
        v.map(|v| loc.positive_at_most(&[k], v, 1e6, "px"))
            .transpose()
    };
    let centre =
        |k: &str, v: Option<f64>| v.map(|v| loc.within(&[k], v, -1e6, 1e6, "px")).transpose();
    if let Some(d) = c.distortion {
        for v in d {
            loc.finite(&["distortion"], v)?;
        }
    }
    let position = mount_position(src, at, c.position)?;
    Ok(CameraKeys {
        name: c.name.clone(),
        width: side("width", c.width)?,
        height: side("height", c.height)?,
        fx: focal("fx", c.fx)?,
        fy: focal("fy", c.fy)?,
        cx: centre("cx", c.cx)?,
        cy: centre("cy", c.cy)?,
        distortion: c.distortion,
        position,
        rate_hz: c
            .rate_hz
            .map(|v| {
                loc.within(
                    &["rate_hz"],
                    v,
                    MIN_CAMERA_RATE_HZ,
                    MAX_PHYSICS_RATE_HZ,
                    "Hz",
                )
            })
            .transpose()?,
        latency_s: c
            .latency_s
            .map(|v| loc.within(&["latency_s"], v, 0.0, MAX_LATENCY_S, "s"))
            .transpose()?,
        noise: c.noise,
    })
}

/// Check a lights table at `at`.
pub(crate) fn lights_keys(
    src: &SourceFile,
    at: &[&str],
    l: &RawLightsKeys,
) -> Result<LightsKeys, SchemaError> {
    let loc = Loc::new(src, at);
    let wavelength_nm = l
        .wavelength_nm
        .map(|v| {
            loc.finite(&["wavelength_nm"], v)?;
            if (200.0..=2000.0).contains(&v) {
                Ok(v)
            } else {
                Err(loc.err(&["wavelength_nm"], "outside 200–2000 nm; give nanometres"))
            }
        })
        .transpose()?;
    let preset = match l.preset.as_deref() {
        None => None,
        Some("paper") => Some(PatternPreset::Paper),
        Some(other) => {
            return Err(loc.err(
                &["preset"],
                format!("`{other}` is not a pattern preset; give \"paper\" (or [[…lasers]])"),
            ));
        }
    };
    if l.lasers.is_some() && (l.preset.is_some() || l.side_m.is_some() || l.theta_deg.is_some()) {
        return Err(loc.err(
            &["lasers"],
            "give either [[…lasers]] or a `preset` (with `side_m`, `theta_deg`), not both",
        ));
    }
    let side_m = l
        .side_m
        .map(|v| loc.positive_at_most(&["side_m"], v, MAX_PATTERN_SIZE_M, "m"))
        .transpose()?;
    let theta_rad = l
        .theta_deg
        .map(|v| {
            loc.finite(&["theta_deg"], v)?;
            if v > 0.0 && v < 180.0 {
                Ok(v.to_radians())
            } else {
                Err(loc.err(
                    &["theta_deg"],
                    format!("{v}° is outside (0, 180)°; give the angle between the two beams of a crossing pair"),
                ))
            }
        })
        .transpose()?;
    let power = |rest: &[&str], v: Option<f64>| {
        v.map(|v| loc.within(rest, v, 0.0, MAX_LASER_POWER_W, "W"))
            .transpose()
    };
    let divergence = |rest: &[&str], v: Option<f64>| {
        v.map(|v| loc.within(rest, v, 0.0, MAX_DIVERGENCE_MRAD, "mrad"))
            .transpose()
    };
    let lasers = match &l.lasers {
        None => None,
        Some(lasers) => {
            if lasers.len() < 2 {
                return Err(loc.err(&["lasers"], "a pattern needs at least 2 [[…lasers]] tables"));
            }
            let k = loc_path(at, "lasers");
            bounds::count_at_most(src, &refs(&k), lasers.len(), MAX_LASERS, "lasers")?;
            let mut out = Vec::with_capacity(lasers.len());
            for (i, laser) in lasers.iter().enumerate() {
                let idx = i.to_string();
                for v in laser.origin.iter().chain(&laser.direction) {
                    loc.finite(&["lasers", &idx], *v)?;
                }
                if laser.origin.iter().any(|x| x.abs() > MAX_PATTERN_SIZE_M) {
                    return Err(loc.err(
                        &["lasers", &idx, "origin"],
                        format!("an outlet beyond ±{MAX_PATTERN_SIZE_M} m of the pattern centre; give metres"),
                    ));
                }
                let direction = Vector3::from(laser.direction);
                if direction.norm() <= 1e-12 {
                    return Err(loc.err(
                        &["lasers", &idx, "direction"],
                        "the direction is zero; give a non-zero vector (it need not be unit length)",
                    ));
                }
                out.push(LaserKeys {
                    origin: Point3::from(laser.origin),
                    direction,
                    power_w: power(&["lasers", &idx, "power_w"], laser.power_w)?,
                    divergence_mrad: divergence(
                        &["lasers", &idx, "divergence_mrad"],
                        laser.divergence_mrad,
                    )?,
                });
            }
            Some(out)
        }
    };
    let position = mount_position(src, at, l.position)?;
    Ok(LightsKeys {
        wavelength_nm,
        preset,
        side_m,
        theta_rad,
        power_w: power(&["power_w"], l.power_w)?,
        divergence_mrad: divergence(&["divergence_mrad"], l.divergence_mrad)?,
        lasers,
        position,
        enabled: l.enabled,
    })
}

fn loc_path(at: &[&str], key: &str) -> Vec<String> {
    at.iter()
        .map(|s| (*s).to_string())
        .chain(std::iter::once(key.to_string()))
        .collect()
}

fn refs(p: &[String]) -> Vec<&str> {
    p.iter().map(String::as_str).collect()
}
