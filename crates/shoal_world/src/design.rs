//! The design spec file of `shoal design` (docs/design-spec.md): `[water]`, `[camera]` and
//! `[sensor]` as in a frame file (the sensor's exposure must be a number), `[carrier]` with its
//! `[[carrier.sources]]`, `[envelope]`, `[objective]` and `[search]`. Every problem is a located
//! `file:line: key: message`.

use std::path::Path;

use serde::Deserialize;
use shoal_design::{
    Carrier, DesignSpec, Envelope, EnvelopePoint, Objective, ObjectiveKind, OutletLimit, Search,
    Source,
};
use shoal_optics::Exposure;

use crate::bounds;
use crate::diag::{SchemaError, SourceFile, finite};
use crate::frame::{RawCamera, RawSensor, RawWater, camera, sensor, water};

/// Most candidates a search may hold (the grid's product).
pub const MAX_CANDIDATES: usize = 20_000;
/// Most envelope points (ranges × bearings × attitudes).
pub const MAX_ENVELOPE_POINTS: usize = 400;
/// Most Monte Carlo frames per envelope point, and designs to verify.
pub const MAX_FRAMES: usize = 1000;
pub const MAX_VERIFY: usize = 20;
/// The wavelength a spec's `attenuation_per_m` is given at when it names no preset or
/// `reference_nm`, nm.
pub const DEFAULT_REFERENCE_NM: f64 = 525.0;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    description: Option<String>,
    water: RawWater,
    camera: RawCamera,
    sensor: RawSensor,
    carrier: RawCarrier,
    envelope: RawEnvelope,
    objective: Option<RawObjective>,
    search: Option<RawSearch>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCarrier {
    max_outlet_spacing_m: Option<f64>,
    rim_radius_m: Option<f64>,
    lasers: Option<usize>,
    total_power_w: f64,
    sources: Vec<RawSource>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSource {
    wavelength_nm: f64,
    max_power_w: f64,
    divergence_mrad: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEnvelope {
    ranges_m: Vec<f64>,
    range_weights: Option<Vec<f64>>,
    bearings_deg: Option<Vec<f64>>,
    attitudes_deg: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObjective {
    kind: Option<String>,
    tolerance_translation_pct: Option<f64>,
    tolerance_rotation_deg: Option<f64>,
    unavailable_penalty: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSearch {
    theta_deg: Option<Vec<f64>>,
    size_fraction: Option<Vec<f64>>,
    aspect: Option<Vec<f64>>,
    tilt_deg: Option<Vec<f64>>,
    power_split: Option<Vec<f64>>,
    baseline_side_m: Option<f64>,
    verify: Option<usize>,
    frames: Option<usize>,
    seed: Option<u64>,
}

/// Read and validate a design spec file.
pub fn load_design_spec(path: &Path) -> Result<DesignSpec, SchemaError> {
    parse_design_spec(&SourceFile::read(path)?)
}

fn in_range(
    src: &SourceFile,
    path: &[&str],
    v: f64,
    lo: f64,
    hi: f64,
    what: &str,
) -> Result<f64, SchemaError> {
    finite(src, path, v)?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(src.error_at(path, format!("{v} is outside {lo} … {hi}; give {what}")))
    }
}

fn list(
    src: &SourceFile,
    path: &[&str],
    values: Vec<f64>,
    lo: f64,
    hi: f64,
    what: &str,
) -> Result<Vec<f64>, SchemaError> {
    if values.is_empty() {
        return Err(src.error_at(path, format!("the list is empty; give at least one {what}")));
    }
    bounds::count_at_most(src, path, values.len(), 100, "values")?;
    for v in &values {
        in_range(src, path, *v, lo, hi, what)?;
    }
    Ok(values)
}

/// Parse and validate a design spec.
pub fn parse_design_spec(src: &SourceFile) -> Result<DesignSpec, SchemaError> {
    let raw: RawSpec = src.parse()?;
    let _ = raw.description;
    let camera = camera(src, &raw.camera)?;
    let water = water(src, &raw.water, DEFAULT_REFERENCE_NM)?;
    let sensor = sensor(src, &raw.sensor)?.params;
    if !matches!(sensor.exposure, Exposure::FullScaleRadiance(_)) {
        return Err(src.error_at(
            &["sensor", "exposure"],
            "a design compares powers and wavelengths, so the exposure must be fixed: give the full-scale radiance in W m⁻² sr⁻¹ (e.g. exposure = 0.02), not \"auto\"",
        ));
    }
    // Carrier.
    let c = &raw.carrier;
    let outlets = match (c.max_outlet_spacing_m, c.rim_radius_m) {
        (Some(s), None) => OutletLimit::Square {
            max_side_m: in_range(
                src,
                &["carrier", "max_outlet_spacing_m"],
                s,
                0.01,
                10.0,
                "the largest outlet spacing in metres",
            )?,
        },
        (None, Some(r)) => OutletLimit::Rim {
            radius_m: in_range(
                src,
                &["carrier", "rim_radius_m"],
                r,
                0.01,
                10.0,
                "the rim's radius in metres",
            )?,
        },
        _ => {
            return Err(src.error_at(
                &["carrier"],
                "give exactly one of max_outlet_spacing_m (outlets within a square, e.g. a hull's diameter) and rim_radius_m (outlets on a docking rim)",
            ));
        }
    };
    let lasers = c.lasers.unwrap_or(4);
    if lasers != 4 {
        return Err(src.error_at(
            &["carrier", "lasers"],
            format!("{lasers} lasers: the estimator registers four-beam patterns; give 4"),
        ));
    }
    let total_power_w = in_range(
        src,
        &["carrier", "total_power_w"],
        c.total_power_w,
        1e-4,
        100.0,
        "the pattern's total optical power in watts",
    )?;
    if c.sources.is_empty() {
        return Err(src.error_at(
            &["carrier", "sources"],
            "no laser modules; give at least one [[carrier.sources]] with wavelength_nm and max_power_w",
        ));
    }
    bounds::count_at_most(src, &["carrier", "sources"], c.sources.len(), 32, "sources")?;
    let mut sources = Vec::new();
    for (i, s) in c.sources.iter().enumerate() {
        let idx = i.to_string();
        let at = |k: &'static str| ["carrier", "sources", idx.as_str(), k];
        sources.push(Source {
            wavelength_nm: in_range(
                src,
                &at("wavelength_nm"),
                s.wavelength_nm,
                380.0,
                780.0,
                "a visible wavelength in nanometres (the sensor's response is visible light)",
            )?,
            max_power_w: in_range(
                src,
                &at("max_power_w"),
                s.max_power_w,
                1e-5,
                25.0,
                "one laser's largest power in watts",
            )?,
            divergence_mrad: in_range(
                src,
                &at("divergence_mrad"),
                s.divergence_mrad.unwrap_or(1.0),
                0.0,
                100.0,
                "the full divergence in mrad",
            )?,
        });
    }
    // Envelope.
    let e = raw.envelope;
    let ranges = list(
        src,
        &["envelope", "ranges_m"],
        e.ranges_m,
        0.5,
        200.0,
        "range in metres",
    )?;
    let weights = match e.range_weights {
        None => vec![1.0; ranges.len()],
        Some(w) => {
            if w.len() != ranges.len() {
                return Err(src.error_at(
                    &["envelope", "range_weights"],
                    format!(
                        "{} weights for {} ranges; give one weight per range",
                        w.len(),
                        ranges.len()
                    ),
                ));
            }
            list(
                src,
                &["envelope", "range_weights"],
                w,
                0.0,
                1e6,
                "non-negative weight",
            )?
        }
    };
    let bearings = list(
        src,
        &["envelope", "bearings_deg"],
        e.bearings_deg.unwrap_or_else(|| vec![0.0]),
        -80.0,
        80.0,
        "bearing in degrees",
    )?;
    let attitudes = list(
        src,
        &["envelope", "attitudes_deg"],
        e.attitudes_deg.unwrap_or_else(|| vec![0.0]),
        -80.0,
        80.0,
        "attitude in degrees",
    )?;
    let mut points = Vec::new();
    for (r, w) in ranges.iter().zip(&weights) {
        for b in &bearings {
            for a in &attitudes {
                points.push(EnvelopePoint {
                    range_m: *r,
                    bearing_deg: *b,
                    attitude_deg: *a,
                    weight: *w,
                });
            }
        }
    }
    bounds::count_at_most(
        src,
        &["envelope"],
        points.len(),
        MAX_ENVELOPE_POINTS,
        "envelope points (ranges × bearings × attitudes)",
    )?;
    if points.iter().all(|p| p.weight <= 0.0) {
        return Err(src.error_at(
            &["envelope", "range_weights"],
            "every weight is 0; give at least one positive weight",
        ));
    }
    // Objective.
    let o = raw.objective.unwrap_or(RawObjective {
        kind: None,
        tolerance_translation_pct: None,
        tolerance_rotation_deg: None,
        unavailable_penalty: None,
    });
    let kind = match o.kind.as_deref().unwrap_or("p95_translation_pct") {
        "p95_translation_pct" => ObjectiveKind::P95TranslationPct,
        "p95_rotation_deg" => ObjectiveKind::P95RotationDeg,
        "max_range_m" => ObjectiveKind::MaxRange,
        other => {
            return Err(src.error_at(
                &["objective", "kind"],
                format!("\"{other}\" is not an objective; give \"p95_translation_pct\", \"p95_rotation_deg\" or \"max_range_m\""),
            ));
        }
    };
    let objective = Objective {
        kind,
        tolerance_translation_pct: in_range(
            src,
            &["objective", "tolerance_translation_pct"],
            o.tolerance_translation_pct.unwrap_or(1.0),
            1e-3,
            100.0,
            "a percentage of the range",
        )?,
        tolerance_rotation_deg: in_range(
            src,
            &["objective", "tolerance_rotation_deg"],
            o.tolerance_rotation_deg.unwrap_or(3.0),
            1e-3,
            90.0,
            "degrees",
        )?,
        unavailable_penalty: in_range(
            src,
            &["objective", "unavailable_penalty"],
            o.unavailable_penalty.unwrap_or(10.0),
            1e-3,
            1e6,
            "the objective's value at a point without a pose",
        )?,
    };
    // Search grid.
    let s = raw.search.unwrap_or(RawSearch {
        theta_deg: None,
        size_fraction: None,
        aspect: None,
        tilt_deg: None,
        power_split: None,
        baseline_side_m: None,
        verify: None,
        frames: None,
        seed: None,
    });
    let search = Search {
        theta_deg: list(
            src,
            &["search", "theta_deg"],
            s.theta_deg
                .unwrap_or_else(|| vec![10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 60.0]),
            2.0,
            170.0,
            "crossing angle in degrees",
        )?,
        size_fraction: list(
            src,
            &["search", "size_fraction"],
            s.size_fraction.unwrap_or_else(|| vec![0.5, 0.75, 1.0]),
            0.05,
            1.0,
            "fraction of the carrier's outlet extent",
        )?,
        aspect: list(
            src,
            &["search", "aspect"],
            s.aspect.unwrap_or_else(|| vec![0.5, 1.0, 2.0]),
            0.1,
            10.0,
            "aspect ratio (across over along the wing-light axis)",
        )?,
        tilt_deg: list(
            src,
            &["search", "tilt_deg"],
            s.tilt_deg.unwrap_or_else(|| vec![0.0, 15.0]),
            0.0,
            60.0,
            "tilt in degrees",
        )?,
        power_split: list(
            src,
            &["search", "power_split"],
            s.power_split.unwrap_or_else(|| vec![0.0, 0.3]),
            0.0,
            0.9,
            "power split in [0, 0.9]",
        )?,
        baseline_side_m: in_range(
            src,
            &["search", "baseline_side_m"],
            s.baseline_side_m.unwrap_or(0.11),
            0.01,
            10.0,
            "the paper pattern's square side in metres",
        )?,
        verify: s.verify.unwrap_or(3).min(MAX_VERIFY),
        frames: s.frames.unwrap_or(20),
        seed: s.seed.unwrap_or(1),
    };
    if search.frames == 0 || search.frames > MAX_FRAMES {
        return Err(src.error_at(
            &["search", "frames"],
            format!("{} frames: give 1 … {MAX_FRAMES}", search.frames),
        ));
    }
    let n = carrier_grid(&search, sources.len());
    bounds::count_at_most(
        src,
        &["search"],
        n,
        MAX_CANDIDATES,
        "candidates (the product of the search lists and the sources)",
    )?;
    Ok(DesignSpec {
        water,
        camera,
        sensor,
        carrier: Carrier {
            outlets,
            lasers,
            sources,
            total_power_w,
        },
        envelope: Envelope { points },
        objective,
        search,
    })
}

fn carrier_grid(s: &Search, sources: usize) -> usize {
    sources
        * s.theta_deg.len()
        * s.size_fraction.len()
        * s.aspect.len()
        * s.tilt_deg.len()
        * s.power_split.len()
}
