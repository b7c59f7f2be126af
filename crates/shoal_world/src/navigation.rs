//! `[vehicles.navigation]`: the vehicle's onboard navigation model (`shoal_nav`) — a class
//! whose defaults cite their sources, per-sensor overrides, the initial navigation error and
//! USBL fixes — and the world's `[seabed]` (the DVL's bottom lock depends on the altitude).
//! The three keys of the older white-noise model (`depth_sigma_m`, `heading_sigma_deg`,
//! `velocity_sigma_mps`) are refused with the key that replaces each.
//! Every error names the file, the line and the key (`crate::diag`).
//!
//! Units in files: degrees (`*_deg`, `*_deg_per_h`, `*_deg_per_sqrt_h`, as the INS datasheets
//! give them), everything else SI.

use nalgebra::Vector3;
use serde::Deserialize;
use shoal_nav::params::{HeadingReference, UsblParams, deg_per_hour};
use shoal_nav::{NavClass, NavParams};

use crate::diag::{SchemaError, SourceFile, finite};

/// The class used when a vehicle names none.
pub const DEFAULT_NAV_CLASS: NavClass = NavClass::MidGradeDvlIns;

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawNavigation {
    depth_sigma_m: Option<f64>,
    heading_sigma_deg: Option<f64>,
    velocity_sigma_mps: Option<f64>,
    class: Option<String>,
    heading_reference: Option<String>,
    initial_position_error_m: Option<[f64; 3]>,
    initial_heading_bias_deg: Option<f64>,
    ahrs: Option<RawAhrs>,
    dvl: Option<RawDvl>,
    depth: Option<RawDepth>,
    gyro: Option<RawGyro>,
    imu: Option<RawImu>,
    usbl: Option<RawUsbl>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAhrs {
    rate_hz: Option<f64>,
    roll_pitch_sigma_deg: Option<f64>,
    heading_sigma_deg: Option<f64>,
    heading_bias_sigma_deg: Option<f64>,
    heading_random_walk_deg_per_sqrt_h: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDvl {
    rate_hz: Option<f64>,
    scale_factor_sigma: Option<f64>,
    bias_sigma_mps: Option<f64>,
    bottom_sigma_mps: Option<f64>,
    water_sigma_mps: Option<f64>,
    max_altitude_m: Option<f64>,
    min_altitude_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDepth {
    rate_hz: Option<f64>,
    sigma_m: Option<f64>,
    bias_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGyro {
    rate_hz: Option<f64>,
    bias_sigma_deg_per_h: Option<f64>,
    noise_density_deg_per_sqrt_h: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawImu {
    rate_hz: Option<f64>,
    bias_sigma_mps2: Option<f64>,
    noise_density_mps2_per_sqrt_hz: Option<f64>,
    contact_threshold_mps2: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawUsbl {
    #[serde(default = "enabled")]
    enabled: bool,
    rate_hz: Option<f64>,
    latency_s: Option<f64>,
    sigma_floor_m: Option<f64>,
    sigma_range_fraction: Option<f64>,
    transceiver_position: Option<[f64; 3]>,
}

fn enabled() -> bool {
    true
}

/// `[seabed]`: a flat seabed at this depth (NED z, m). Without it the DVL always has bottom lock.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSeabed {
    depth_m: f64,
}

/// What a number must be.
#[derive(Clone, Copy)]
enum Bound {
    /// > 0 and finite.
    Positive,
    /// ≥ 0 and finite.
    NonNegative,
    /// Finite.
    Any,
}

/// Reads optional overrides of one `[vehicles.navigation.<table>]`, checking each against its
/// bound and reporting it at its own key.
struct Table<'a> {
    src: &'a SourceFile,
    idx: &'a str,
    section: &'a str,
}

impl Table<'_> {
    /// The override at `key`, checked against `bound` and against `max` (in `unit`), the
    /// largest value the model is meant for (`crate::bounds` style: a typo like 1e3 for 1e-3
    /// is refused, not run).
    fn get(
        &self,
        key: &str,
        value: Option<f64>,
        bound: Bound,
        max: f64,
        unit: &str,
    ) -> Result<Option<f64>, SchemaError> {
        let Some(x) = value else {
            return Ok(None);
        };
        let path = self.path(key);
        finite(self.src, &path, x)?;
        let bad = match bound {
            Bound::Positive => (x <= 0.0).then_some("must be > 0"),
            Bound::NonNegative => {
                (x < 0.0).then_some("must be ≥ 0 (a standard deviation or a time)")
            }
            Bound::Any => None,
        };
        if let Some(message) = bad {
            return Err(self.src.error_at(&path, message));
        }
        if x.abs() > max {
            return Err(self.src.error_at(
                &path,
                format!("{x} {unit} is beyond the limit of {max} {unit}; give a smaller value"),
            ));
        }
        Ok(Some(x))
    }

    fn path<'k>(&'k self, key: &'k str) -> Vec<&'k str> {
        let mut p = vec!["vehicles", self.idx, "navigation"];
        if !self.section.is_empty() {
            p.push(self.section);
        }
        p.push(key);
        p
    }
}

/// Set `*field` to the override, converted, when one is given.
fn set(field: &mut f64, value: Option<f64>, convert: impl Fn(f64) -> f64) {
    if let Some(x) = value {
        *field = convert(x);
    }
}

fn same(x: f64) -> f64 {
    x
}

/// `[vehicles.navigation]` of vehicle `idx`: the onboard navigation model.
pub(crate) fn parse_navigation(
    src: &SourceFile,
    idx: &str,
    raw: &RawNavigation,
) -> Result<NavParams, SchemaError> {
    let top = Table {
        src,
        idx,
        section: "",
    };
    for (k, x, instead) in [
        (
            "depth_sigma_m",
            raw.depth_sigma_m,
            "[vehicles.navigation.depth] sigma_m",
        ),
        (
            "heading_sigma_deg",
            raw.heading_sigma_deg,
            "[vehicles.navigation.ahrs] heading_sigma_deg",
        ),
        (
            "velocity_sigma_mps",
            raw.velocity_sigma_mps,
            "[vehicles.navigation.dvl] bottom_sigma_mps and water_sigma_mps",
        ),
    ] {
        if x.is_some() {
            return Err(src.error_at(
                &top.path(k),
                format!(
                    "the white-noise navigation keys were replaced by the onboard navigation model; use {instead} (or drop the key for the class default, docs/navigation.md)"
                ),
            ));
        }
    }

    let class = match &raw.class {
        None => DEFAULT_NAV_CLASS,
        Some(name) => NavClass::from_name(name).ok_or_else(|| {
            let names: Vec<&str> = NavClass::ALL.into_iter().map(NavClass::name).collect();
            src.error_at(
                &top.path("class"),
                format!(
                    "unknown navigation class `{name}`; use one of {}",
                    names.join(", ")
                ),
            )
        })?,
    };
    let mut p = NavParams::for_class(class);
    if let Some(name) = &raw.heading_reference {
        let reference = HeadingReference::from_name(name).ok_or_else(|| {
            src.error_at(
                &top.path("heading_reference"),
                format!("unknown heading reference `{name}`; use gyrocompass or magnetic"),
            )
        })?;
        if reference != p.ahrs.heading_reference {
            p.ahrs = match reference {
                HeadingReference::Gyrocompass => shoal_nav::params::AhrsParams::gyrocompass(
                    p.gyro.bias_sigma_rad_s,
                    shoal_nav::params::DEFAULT_LATITUDE_RAD,
                ),
                HeadingReference::Magnetic => shoal_nav::params::AhrsParams::magnetic(),
            };
        }
    }
    if let Some(e) = &raw.initial_position_error_m {
        for x in e {
            crate::bounds::within(
                src,
                &top.path("initial_position_error_m"),
                *x,
                -crate::bounds::MAX_DISTANCE_M,
                crate::bounds::MAX_DISTANCE_M,
                "m",
            )?;
        }
        p.initial_error.position_offset_m = Vector3::from(*e);
    }
    set(
        &mut p.initial_error.heading_bias_rad,
        top.get(
            "initial_heading_bias_deg",
            raw.initial_heading_bias_deg,
            Bound::Any,
            180.0,
            "°",
        )?,
        f64::to_radians,
    );

    if let Some(a) = &raw.ahrs {
        let t = Table {
            src,
            idx,
            section: "ahrs",
        };
        let q = &mut p.ahrs;
        set(
            &mut q.rate_hz,
            t.get(
                "rate_hz",
                a.rate_hz,
                Bound::Positive,
                crate::bounds::MAX_PHYSICS_RATE_HZ,
                "Hz",
            )?,
            same,
        );
        set(
            &mut q.roll_pitch_sigma_rad,
            t.get(
                "roll_pitch_sigma_deg",
                a.roll_pitch_sigma_deg,
                Bound::NonNegative,
                180.0,
                "°",
            )?,
            f64::to_radians,
        );
        set(
            &mut q.heading_sigma_rad,
            t.get(
                "heading_sigma_deg",
                a.heading_sigma_deg,
                Bound::NonNegative,
                180.0,
                "°",
            )?,
            f64::to_radians,
        );
        set(
            &mut q.heading_bias_sigma_rad,
            t.get(
                "heading_bias_sigma_deg",
                a.heading_bias_sigma_deg,
                Bound::NonNegative,
                180.0,
                "°",
            )?,
            f64::to_radians,
        );
        set(
            &mut q.heading_random_walk_rad_per_sqrt_s,
            t.get(
                "heading_random_walk_deg_per_sqrt_h",
                a.heading_random_walk_deg_per_sqrt_h,
                Bound::NonNegative,
                180.0,
                "°/√h",
            )?,
            // °/√h → rad/√s: √h = 60 √s.
            |x| x.to_radians() / 60.0,
        );
    }
    if let Some(d) = &raw.dvl {
        let t = Table {
            src,
            idx,
            section: "dvl",
        };
        let q = &mut p.dvl;
        set(
            &mut q.rate_hz,
            t.get(
                "rate_hz",
                d.rate_hz,
                Bound::Positive,
                crate::bounds::MAX_PHYSICS_RATE_HZ,
                "Hz",
            )?,
            same,
        );
        set(
            &mut q.scale_factor_sigma,
            t.get(
                "scale_factor_sigma",
                d.scale_factor_sigma,
                Bound::NonNegative,
                1.0,
                "",
            )?,
            same,
        );
        set(
            &mut q.bias_sigma_mps,
            t.get(
                "bias_sigma_mps",
                d.bias_sigma_mps,
                Bound::NonNegative,
                crate::bounds::MAX_SPEED_MPS,
                "m/s",
            )?,
            same,
        );
        set(
            &mut q.bottom_sigma_mps,
            t.get(
                "bottom_sigma_mps",
                d.bottom_sigma_mps,
                Bound::NonNegative,
                crate::bounds::MAX_SPEED_MPS,
                "m/s",
            )?,
            same,
        );
        set(
            &mut q.water_sigma_mps,
            t.get(
                "water_sigma_mps",
                d.water_sigma_mps,
                Bound::NonNegative,
                crate::bounds::MAX_SPEED_MPS,
                "m/s",
            )?,
            same,
        );
        set(
            &mut q.max_altitude_m,
            t.get(
                "max_altitude_m",
                d.max_altitude_m,
                Bound::Positive,
                crate::bounds::MAX_DISTANCE_M,
                "m",
            )?,
            same,
        );
        set(
            &mut q.min_altitude_m,
            t.get(
                "min_altitude_m",
                d.min_altitude_m,
                Bound::NonNegative,
                crate::bounds::MAX_DISTANCE_M,
                "m",
            )?,
            same,
        );
        if q.min_altitude_m >= q.max_altitude_m {
            return Err(src.error_at(
                &t.path("max_altitude_m"),
                format!(
                    "max_altitude_m ({}) must exceed min_altitude_m ({})",
                    q.max_altitude_m, q.min_altitude_m
                ),
            ));
        }
    }
    if let Some(d) = &raw.depth {
        let t = Table {
            src,
            idx,
            section: "depth",
        };
        let q = &mut p.depth;
        set(
            &mut q.rate_hz,
            t.get(
                "rate_hz",
                d.rate_hz,
                Bound::Positive,
                crate::bounds::MAX_PHYSICS_RATE_HZ,
                "Hz",
            )?,
            same,
        );
        set(
            &mut q.sigma_m,
            t.get("sigma_m", d.sigma_m, Bound::NonNegative, 1000.0, "m")?,
            same,
        );
        set(
            &mut q.bias_m,
            t.get("bias_m", d.bias_m, Bound::Any, 1000.0, "m")?,
            same,
        );
    }
    if let Some(g) = &raw.gyro {
        let t = Table {
            src,
            idx,
            section: "gyro",
        };
        let q = &mut p.gyro;
        set(
            &mut q.rate_hz,
            t.get(
                "rate_hz",
                g.rate_hz,
                Bound::Positive,
                crate::bounds::MAX_PHYSICS_RATE_HZ,
                "Hz",
            )?,
            same,
        );
        set(
            &mut q.bias_sigma_rad_s,
            t.get(
                "bias_sigma_deg_per_h",
                g.bias_sigma_deg_per_h,
                Bound::NonNegative,
                1e6,
                "°/h",
            )?,
            deg_per_hour,
        );
        set(
            &mut q.noise_density_rad_s_per_sqrt_hz,
            t.get(
                "noise_density_deg_per_sqrt_h",
                g.noise_density_deg_per_sqrt_h,
                Bound::NonNegative,
                1e4,
                "°/√h",
            )?,
            // °/√h = (°/h)·√h = (1/3600 °/s)·60 √s = 1/60 °/s/√Hz.
            |x| x.to_radians() / 60.0,
        );
    }
    if let Some(m) = &raw.imu {
        let t = Table {
            src,
            idx,
            section: "imu",
        };
        let q = &mut p.imu;
        set(
            &mut q.rate_hz,
            t.get(
                "rate_hz",
                m.rate_hz,
                Bound::Positive,
                crate::bounds::MAX_PHYSICS_RATE_HZ,
                "Hz",
            )?,
            same,
        );
        set(
            &mut q.bias_sigma_mps2,
            t.get(
                "bias_sigma_mps2",
                m.bias_sigma_mps2,
                Bound::NonNegative,
                100.0,
                "m/s²",
            )?,
            same,
        );
        set(
            &mut q.noise_density_mps2_per_sqrt_hz,
            t.get(
                "noise_density_mps2_per_sqrt_hz",
                m.noise_density_mps2_per_sqrt_hz,
                Bound::NonNegative,
                100.0,
                "m/s²/√Hz",
            )?,
            same,
        );
        set(
            &mut q.contact_threshold_mps2,
            t.get(
                "contact_threshold_mps2",
                m.contact_threshold_mps2,
                Bound::Positive,
                1000.0,
                "m/s²",
            )?,
            same,
        );
    }
    if let Some(u) = &raw.usbl {
        let t = Table {
            src,
            idx,
            section: "usbl",
        };
        if u.enabled {
            let mut q = p.usbl.unwrap_or_else(UsblParams::mid_range);
            set(
                &mut q.rate_hz,
                t.get(
                    "rate_hz",
                    u.rate_hz,
                    Bound::Positive,
                    crate::bounds::MAX_PHYSICS_RATE_HZ,
                    "Hz",
                )?,
                same,
            );
            set(
                &mut q.latency_s,
                t.get(
                    "latency_s",
                    u.latency_s,
                    Bound::NonNegative,
                    crate::bounds::MAX_LATENCY_S,
                    "s",
                )?,
                same,
            );
            set(
                &mut q.sigma_floor_m,
                t.get(
                    "sigma_floor_m",
                    u.sigma_floor_m,
                    Bound::NonNegative,
                    1e4,
                    "m",
                )?,
                same,
            );
            set(
                &mut q.sigma_range_fraction,
                t.get(
                    "sigma_range_fraction",
                    u.sigma_range_fraction,
                    Bound::NonNegative,
                    1.0,
                    "",
                )?,
                same,
            );
            if let Some(x) = &u.transceiver_position {
                for c in x {
                    crate::bounds::within(
                        src,
                        &t.path("transceiver_position"),
                        *c,
                        -crate::bounds::MAX_POSITION_M,
                        crate::bounds::MAX_POSITION_M,
                        "m",
                    )?;
                }
                q.transceiver_position = Vector3::from(*x);
            }
            p.usbl = Some(q);
        } else {
            p.usbl = None;
        }
    }
    // Every key was checked where it was read; this is the crate's own backstop.
    p.validate()
        .map_err(|e| src.error_at(&["vehicles", idx, "navigation"], e.to_string()))?;
    Ok(p)
}

/// `[seabed]`: its depth, m (> 0, finite), or `None` without the table.
pub(crate) fn parse_seabed(
    src: &SourceFile,
    raw: Option<&RawSeabed>,
) -> Result<Option<f64>, SchemaError> {
    let Some(s) = raw else {
        return Ok(None);
    };
    let d = finite(src, &["seabed", "depth_m"], s.depth_m)?;
    if d <= 0.0 || d > 11_000.0 {
        return Err(src.error_at(
            &["seabed", "depth_m"],
            "must be > 0 and at most 11000 m (the seabed's depth below the surface, m)",
        ));
    }
    Ok(Some(d))
}

#[cfg(test)]
mod tests {
    use crate::diag::{SchemaError, SourceFile};
    use crate::world::{World, parse_world};
    use shoal_nav::{HeadingReference, NavClass, NavParams};
    use std::path::PathBuf;

    const W: &str = r#"
[simulation]
duration_s = 10.0
[[vehicles]]
name = "remus"
file = "../vehicles/remus100.toml"
position = [0.0, 0.0, 20.0]
[vehicles.commands]
thrusters_rpm = { propeller = 1500.0 }
"#;

    fn parse(extra: &str) -> Result<World, SchemaError> {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/validation");
        parse_world(&SourceFile::from_text(
            dir.join("t.toml"),
            format!("{W}{extra}"),
        ))
    }

    fn err(extra: &str) -> String {
        parse(extra).unwrap_err().to_string()
    }

    /// No table: the default class, no initial error, no seabed.
    #[test]
    fn default_is_the_mid_grade_class() {
        let w = parse("").unwrap();
        let v = &w.vehicles[0];
        assert_eq!(v.navigation, NavParams::for_class(NavClass::MidGradeDvlIns));
        assert_eq!(w.seabed_depth_m, None);
    }

    /// Class, heading reference, initial error, overrides in file units, USBL.
    #[test]
    fn keys_are_read_in_file_units() {
        let w = parse(
            r#"[vehicles.navigation]
class = "magnetic_dvl"
heading_reference = "gyrocompass"
initial_position_error_m = [5.0, -1.0, 0.0]
initial_heading_bias_deg = 1.0
[vehicles.navigation.dvl]
max_altitude_m = 60.0
scale_factor_sigma = 0.002
[vehicles.navigation.gyro]
bias_sigma_deg_per_h = 1.0
noise_density_deg_per_sqrt_h = 0.06
[vehicles.navigation.usbl]
rate_hz = 1.0
latency_s = 2.0
transceiver_position = [10.0, 0.0, 0.0]
[seabed]
depth_m = 45.0
"#,
        )
        .unwrap();
        let p = &w.vehicles[0].navigation;
        assert_eq!(p.class, NavClass::MagneticDvl);
        assert_eq!(p.ahrs.heading_reference, HeadingReference::Gyrocompass);
        assert!((p.initial_error.position_offset_m.x - 5.0).abs() < 1e-15);
        assert!((p.initial_error.heading_bias_rad - 1f64.to_radians()).abs() < 1e-15);
        assert!((p.dvl.max_altitude_m - 60.0).abs() < 1e-15);
        assert!((p.dvl.scale_factor_sigma - 0.002).abs() < 1e-15);
        // 1 °/h = π/180/3600 rad/s.
        assert!((p.gyro.bias_sigma_rad_s - 1f64.to_radians() / 3600.0).abs() < 1e-18);
        // 0.06 °/√h = 0.001 °/√s.
        assert!((p.gyro.noise_density_rad_s_per_sqrt_hz - 0.001f64.to_radians()).abs() < 1e-15);
        let u = p.usbl.unwrap();
        assert!((u.rate_hz - 1.0).abs() < 1e-15 && (u.latency_s - 2.0).abs() < 1e-15);
        assert!((u.transceiver_position.x - 10.0).abs() < 1e-15);
        assert_eq!(w.seabed_depth_m, Some(45.0));
    }

    /// The ROV class has USBL fixes; `enabled = false` removes them.
    #[test]
    fn usbl_can_be_switched_off() {
        let w = parse("[vehicles.navigation]\nclass = \"rov\"\n").unwrap();
        assert!(w.vehicles[0].navigation.usbl.is_some());
        let w = parse(
            "[vehicles.navigation]\nclass = \"rov\"\n[vehicles.navigation.usbl]\nenabled = false\n",
        )
        .unwrap();
        assert!(w.vehicles[0].navigation.usbl.is_none());
    }

    /// Bad values: one line naming the file, the line, the key and the fix.
    #[test]
    fn errors_are_located() {
        let e = err("[vehicles.navigation]\nclass = \"submarine\"\n");
        assert!(
            e.contains("t.toml:11") && e.contains("vehicles[0].navigation.class"),
            "{e}"
        );
        assert!(e.contains("mid_grade_dvl_ins"), "{e}");
        let e = err("[vehicles.navigation.dvl]\nbottom_sigma_mps = -0.1\n");
        assert!(
            e.contains("t.toml:11")
                && e.contains("navigation.dvl.bottom_sigma_mps")
                && e.contains("≥ 0"),
            "{e}"
        );
        let e = err("[vehicles.navigation.dvl]\nmin_altitude_m = 40.0\n");
        assert!(
            e.contains("max_altitude_m") && e.contains("must exceed"),
            "{e}"
        );
        let e = err("[vehicles.navigation.ahrs]\nrate_hz = 0.0\n");
        assert!(
            e.contains("navigation.ahrs.rate_hz") && e.contains("> 0"),
            "{e}"
        );
        let e = err("[vehicles.navigation]\nheading_reference = \"sun\"\n");
        assert!(
            e.contains("heading_reference") && e.contains("magnetic"),
            "{e}"
        );
        let e = err("[vehicles.navigation.imu]\ncontact_g = 3.0\n");
        assert!(
            e.contains("contact_g") && e.contains("unknown field"),
            "{e}"
        );
        let e = err("[vehicles.navigation]\nheading_sigma_deg = 0.2\n");
        assert!(
            e.contains("navigation.heading_sigma_deg")
                && e.contains("[vehicles.navigation.ahrs] heading_sigma_deg"),
            "{e}"
        );
        let e = err("[vehicles.navigation.ahrs]\nrate_hz = 1e9\n");
        assert!(e.contains("ahrs.rate_hz") && e.contains("limit"), "{e}");
        let e = err("[seabed]\ndepth_m = -3.0\n");
        assert!(e.contains("seabed.depth_m") && e.contains("> 0"), "{e}");
        let e = err("[vehicles.navigation]\ninitial_heading_bias_deg = nan\n");
        assert!(
            e.contains("initial_heading_bias_deg") && e.contains("finite"),
            "{e}"
        );
    }
}
