//! Vector lights on a carrier (`[vehicles.lights]` over the vehicle file's `[lights]`, or
//! `[docking_stations.lights]`): the frame file's `[pattern]`, written out laser by laser or
//! named as a preset, plus the mount on the carrier and a switch (docs/lights.md).

use nalgebra::{Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use shoal_math::{PatternGeometry, Pose};
use shoal_optics::laser::{LaserRadiometry, Pattern};

use crate::diag::{SchemaError, SourceFile};
use crate::mounts::{LightsKeys, PatternPreset};

/// The paper preset's defaults: outlets on a 0.11 m square, crossing beams 30° apart (the VIOVG
/// paper's Fig. 3a pattern, 450 nm in the paper; the colour is the world's).
pub const PAPER_SIDE_M: f64 = 0.11;
pub const PAPER_THETA_DEG: f64 = 30.0;

/// Vector lights on a carrier (a vehicle body or a station frame).
#[derive(Debug, Clone, PartialEq)]
pub struct Lights {
    pub pattern: Pattern,
    /// `carrier_from_pattern`: for a vehicle the pattern's z is body x (seen by a camera behind);
    /// for a station the pattern's z is station −x (facing a vehicle arriving along +x).
    pub carrier_from_pattern: Pose,
    /// `false`: the lights are switched off (nothing is rendered; the negative control).
    pub enabled: bool,
}

/// `station_from_pattern` rotation of station lights facing out of the mouth: pattern z = station
/// −x, pattern x = station −y, pattern y = station z (a level vehicle arriving along +x sees it
/// face-on with `camera_from_pattern` rotation identity).
#[must_use]
pub fn station_lights_rotation() -> UnitQuaternion<f64> {
    let m = Matrix3::new(0.0, 0.0, -1.0, -1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

/// The rays of the paper's pattern (Fig. 3a; [`PatternGeometry::paper`] numbers them L1..L4):
/// outlets at (∓a, ∓a), (∓a, ±a) with a = side/2, beams in the pattern plane at ±θ/2 to its x
/// axis. Each direction component is rounded to 8 decimals, the precision world files have
/// always written them at (0.96592583, 0.25881905 for θ = 30°), so a preset and the lasers it
/// replaces are the same numbers bit for bit; the beams are within 1e-8 rad of exact.
#[must_use]
pub fn paper_rays(side_m: f64, theta_rad: f64) -> [(Point3<f64>, Vector3<f64>); 4] {
    let round8 = |x: f64| (x * 1e8).round() / 1e8;
    let a = side_m / 2.0;
    let (s, c) = (theta_rad / 2.0).sin_cos();
    let (s, c) = (round8(s), round8(c));
    [
        (Point3::new(-a, -a, 0.0), Vector3::new(-c, s, 0.0)),
        (Point3::new(-a, a, 0.0), Vector3::new(-c, -s, 0.0)),
        (Point3::new(a, a, 0.0), Vector3::new(c, -s, 0.0)),
        (Point3::new(a, -a, 0.0), Vector3::new(c, s, 0.0)),
    ]
}

/// Build lights from merged keys (the world's over the vehicle file's, each already checked
/// where it was written); what is missing or does not fit together is reported at `at`.
/// `defaults` names where defaults could have come from, for messages.
pub(super) fn build_lights(
    src: &SourceFile,
    at: &[&str],
    l: &LightsKeys,
    defaults: &str,
    rotation: UnitQuaternion<f64>,
) -> Result<Lights, SchemaError> {
    let err = |rest: &str, msg: String| {
        let mut k: Vec<&str> = at.to_vec();
        k.push(rest);
        src.error_at(&k, msg)
    };
    let Some(wavelength_nm) = l.wavelength_nm else {
        return Err(err(
            "wavelength_nm",
            format!("missing; give the lights' colour in nm here{defaults}"),
        ));
    };
    let Some(position) = l.position else {
        return Err(err(
            "position",
            format!("missing; give the pattern centre on the carrier (m) here{defaults}"),
        ));
    };
    let radiometry = |power_w: Option<f64>, divergence_mrad: Option<f64>| {
        let mut r = LaserRadiometry::default();
        if let Some(p) = power_w.or(l.power_w) {
            r.power_w = p;
        }
        if let Some(d) = divergence_mrad.or(l.divergence_mrad) {
            r.divergence_mrad = d;
        }
        r
    };
    let (rays, radiometry): (Vec<_>, Vec<_>) = match (&l.lasers, l.preset) {
        (Some(lasers), _) => {
            if l.side_m.is_some() || l.theta_rad.is_some() {
                return Err(err(
                    "side_m",
                    "`side_m` and `theta_deg` size a `preset`; these lights give [[…lasers]]"
                        .to_string(),
                ));
            }
            lasers
                .iter()
                .map(|k| {
                    (
                        (k.origin, k.direction),
                        radiometry(k.power_w, k.divergence_mrad),
                    )
                })
                .unzip()
        }
        (None, Some(PatternPreset::Paper)) => paper_rays(
            l.side_m.unwrap_or(PAPER_SIDE_M),
            l.theta_rad.unwrap_or_else(|| PAPER_THETA_DEG.to_radians()),
        )
        .into_iter()
        .map(|ray| (ray, radiometry(None, None)))
        .unzip(),
        (None, None) => {
            let what = if l.side_m.is_some() || l.theta_rad.is_some() {
                "`side_m` and `theta_deg` size a preset, but none is given"
            } else {
                "no pattern"
            };
            return Err(err(
                "preset",
                format!("{what}; give `preset = \"paper\"` or [[…lasers]] here{defaults}"),
            ));
        }
    };
    let geometry = PatternGeometry::new(&rays).map_err(|e| err("lasers", e.to_string()))?;
    let pattern = Pattern::new(geometry, wavelength_nm, radiometry)
        .map_err(|e| src.error_at(at, e.to_string()))?;
    Ok(Lights {
        pattern,
        carrier_from_pattern: Pose::from_parts(Translation3::from(position), rotation),
        enabled: l.enabled.unwrap_or(true),
    })
}
