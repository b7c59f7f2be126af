//! Vehicle files (`worlds/vehicles/*.toml`): one vehicle's mass properties, added mass, damping,
//! hydrostatics, thrusters and fins, in SI units in the body frame (x forward, y starboard,
//! z down; angles in degrees in the file). [`load_vehicle`] reads and validates one and returns the
//! [`shoal_hydro::VehicleParams`] with the hull and the actuator names. Every problem is refused
//! with `file:line: key: message`.
//!
//! ```toml
//! name = "REMUS 100"
//! water_density = 1030.0          # kg/m³ the coefficients refer to
//!
//! [hull]                          # collision capsule and the nose point
//! length = 1.33
//! diameter = 0.191
//! center_x = -0.054               # hull middle relative to the body origin (default 0)
//!
//! [rigid_body]
//! mass = 30.5
//! cg = [0.0, 0.0, 0.0196]
//! inertia = [[0.177, 0, 0], [0, 3.45, 0], [0, 0, 3.45]]   # about the body origin
//! # inertia_diagonal = [0.177, 3.45, 3.45]                  # alternative
//!
//! [hydrostatics]
//! weight = 299.0                  # N (default mass · 9.80665)
//! buoyancy = 306.0                # N
//! cb = [0.0, 0.0, 0.0]
//!
//! [added_mass]                    # exactly one of:
//! matrix = [[...6 rows of 6...]]  # M_A = −[X_u̇ X_v̇ …], symmetric positive definite
//! # diagonal = [0.93, 35.5, 35.5, 0.0704, 4.88, 4.88]
//! # prolate_spheroid = true       # from the hull's length and diameter (Lamb's k-factors)
//!
//! [damping]                       # any of these add up:
//! linear = [13.7, 0, 33, 0, 0.8, 0]            # diagonal, N s/m, positive
//! quadratic = [141, 217, 190, 1.19, 0.47, 1.5] # diagonal, N s²/m², positive
//! # linear_matrix = [[...]], quadratic_matrix = [[...]]  (row i, column j: |ν_j| ν_j)
//! [damping.prestero]              # Prestero's coefficients, thesis signs (negative)
//! Xuu = -1.62
//!
//! [[thrusters]]
//! name = "propeller"
//! position = [-0.72, 0.0, 0.0]
//! direction = [1.0, 0.0, 0.0]
//! reference_rpm = 1500.0          # either a reference point ...
//! reference_thrust_n = 3.86
//! reference_torque_nm = -0.543
//! # thrust_coeff = 2e-4           # ... or k_T in N/(rad/s)² (and torque_coeff in N m/(rad/s)²)
//! max_rpm = 1700.0
//!
//! [[fins]]
//! name = "rudder_top"
//! group = "rudder"                # commands may address a group
//! position = [-0.638, 0.0, -0.1]
//! span_axis = [0.0, 0.0, 1.0]
//! area = 0.003
//! lift_slope = 3.12
//! max_deflection_deg = 13.6       # 0 for a fixed surface (stabiliser, body lift)
//! ```

use std::path::Path;

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use serde::Deserialize;
use shoal_hydro::{
    Damping, FinParams, Hydrostatics, PresteroDamping, RigidBodyParams, STANDARD_GRAVITY,
    ThrusterParams, VehicleModel, VehicleParams,
};

use crate::bounds::{
    self, MAX_ACTUATORS, MAX_HULL_SIZE_M, MAX_MASS_KG, MAX_RPM, MAX_TIME_CONSTANT_S,
};
use crate::diag::{SchemaError, SourceFile};
use crate::mounts::{
    CameraKeys, LightsKeys, RawCameraKeys, RawLightsKeys, camera_keys, lights_keys,
};

/// rpm → rad/s.
pub const RPM: f64 = std::f64::consts::TAU / 60.0;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVehicle {
    name: String,
    #[serde(default)]
    description: Option<String>,
    water_density: Option<f64>,
    hull: RawHull,
    rigid_body: RawRigid,
    hydrostatics: RawHydrostatics,
    added_mass: RawAddedMass,
    #[serde(default)]
    damping: RawDamping,
    #[serde(default)]
    thrusters: Vec<RawThruster>,
    #[serde(default)]
    fins: Vec<RawFin>,
    camera: Option<RawCameraKeys>,
    lights: Option<RawLightsKeys>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHull {
    length: f64,
    diameter: f64,
    #[serde(default)]
    center_x: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRigid {
    mass: f64,
    #[serde(default)]
    cg: [f64; 3],
    inertia: Option<[[f64; 3]; 3]>,
    inertia_diagonal: Option<[f64; 3]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHydrostatics {
    weight: Option<f64>,
    buoyancy: f64,
    #[serde(default)]
    cb: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAddedMass {
    matrix: Option<[[f64; 6]; 6]>,
    diagonal: Option<[f64; 6]>,
    #[serde(default)]
    prolate_spheroid: bool,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDamping {
    linear: Option<[f64; 6]>,
    quadratic: Option<[f64; 6]>,
    linear_matrix: Option<[[f64; 6]; 6]>,
    quadratic_matrix: Option<[[f64; 6]; 6]>,
    prestero: Option<RawPrestero>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPrestero {
    #[serde(default, rename = "Xuu")]
    xuu: f64,
    #[serde(default, rename = "Yvv")]
    yvv: f64,
    #[serde(default, rename = "Yrr")]
    yrr: f64,
    #[serde(default, rename = "Zww")]
    zww: f64,
    #[serde(default, rename = "Zqq")]
    zqq: f64,
    #[serde(default, rename = "Kpp")]
    kpp: f64,
    #[serde(default, rename = "Mww")]
    mww: f64,
    #[serde(default, rename = "Mqq")]
    mqq: f64,
    #[serde(default, rename = "Nvv")]
    nvv: f64,
    #[serde(default, rename = "Nrr")]
    nrr: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawThruster {
    name: String,
    position: [f64; 3],
    direction: Option<[f64; 3]>,
    thrust_coeff: Option<f64>,
    torque_coeff: Option<f64>,
    reference_rpm: Option<f64>,
    reference_thrust_n: Option<f64>,
    reference_torque_nm: Option<f64>,
    reverse_thrust_ratio: Option<f64>,
    max_rpm: f64,
    #[serde(default)]
    dead_band_rpm: f64,
    #[serde(default)]
    time_constant_s: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFin {
    name: String,
    group: Option<String>,
    position: [f64; 3],
    span_axis: [f64; 3],
    chord_axis: Option<[f64; 3]>,
    area: f64,
    lift_slope: f64,
    #[serde(default)]
    drag_cd0: f64,
    #[serde(default)]
    drag_alpha2: f64,
    #[serde(default)]
    max_deflection_deg: f64,
    max_rate_deg_s: Option<f64>,
}

/// The collision hull of a vehicle: a capsule along body x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HullGeometry {
    pub length: f64,
    pub diameter: f64,
    /// x of the hull's middle in the body frame.
    pub center_x: f64,
}

/// A loaded, validated vehicle file.
#[derive(Debug, Clone)]
pub struct VehicleFile {
    pub name: String,
    pub description: Option<String>,
    pub params: VehicleParams,
    pub hull: HullGeometry,
    /// Thruster names, in the order of `params.thrusters`.
    pub thruster_names: Vec<String>,
    /// Fin names and groups, in the order of `params.fins`.
    pub fin_names: Vec<(String, Option<String>)>,
    /// The vehicle's own camera (`[camera]`): what a world's `[vehicles.camera]` starts from.
    pub camera: CameraKeys,
    /// The vehicle's own light outlets (`[lights]`): what a world's `[vehicles.lights]` starts
    /// from.
    pub lights: LightsKeys,
}

impl VehicleFile {
    /// Indices of the fins named `key` or in group `key`.
    #[must_use]
    pub fn fins_matching(&self, key: &str) -> Vec<usize> {
        self.fin_names
            .iter()
            .enumerate()
            .filter(|(_, (n, g))| n == key || g.as_deref() == Some(key))
            .map(|(i, _)| i)
            .collect()
    }

    /// Index of the thruster named `key`.
    #[must_use]
    pub fn thruster_index(&self, key: &str) -> Option<usize> {
        self.thruster_names.iter().position(|n| n == key)
    }
}

/// Read and validate a vehicle file.
pub fn load_vehicle(path: &Path) -> Result<VehicleFile, SchemaError> {
    parse_vehicle(&SourceFile::read(path)?)
}

fn finite_all<'a>(
    src: &SourceFile,
    path: &[&str],
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(), SchemaError> {
    for v in values {
        crate::diag::finite(src, path, *v)?;
    }
    Ok(())
}

fn matrix6(rows: &[[f64; 6]; 6]) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| rows[i][j])
}

/// Parse and validate a vehicle file held in memory.
pub fn parse_vehicle(src: &SourceFile) -> Result<VehicleFile, SchemaError> {
    let raw: RawVehicle = src.parse()?;
    let rho = raw.water_density.unwrap_or(1025.0);
    crate::diag::finite(src, &["water_density"], rho)?;
    if rho <= 0.0 {
        return Err(src.error_at(&["water_density"], "must be positive (kg/m³)"));
    }
    // Hull.
    finite_all(
        src,
        &["hull"],
        [&raw.hull.length, &raw.hull.diameter, &raw.hull.center_x],
    )?;
    if raw.hull.diameter <= 0.0 {
        return Err(src.error_at(&["hull", "diameter"], "must be positive (m)"));
    }
    bounds::positive_at_most(
        src,
        &["hull", "diameter"],
        raw.hull.diameter,
        MAX_HULL_SIZE_M,
        "m",
    )?;
    bounds::positive_at_most(
        src,
        &["hull", "length"],
        raw.hull.length,
        MAX_HULL_SIZE_M,
        "m",
    )?;
    bounds::within(
        src,
        &["hull", "center_x"],
        raw.hull.center_x,
        -MAX_HULL_SIZE_M,
        MAX_HULL_SIZE_M,
        "m",
    )?;
    if raw.hull.length < raw.hull.diameter {
        return Err(src.error_at(&["hull", "length"], "must be at least the diameter (m)"));
    }
    let hull = HullGeometry {
        length: raw.hull.length,
        diameter: raw.hull.diameter,
        center_x: raw.hull.center_x,
    };
    // Rigid body.
    let rb = &raw.rigid_body;
    crate::diag::finite(src, &["rigid_body", "mass"], rb.mass)?;
    if rb.mass <= 0.0 {
        return Err(src.error_at(
            &["rigid_body", "mass"],
            format!("{} kg: the mass must be positive", rb.mass),
        ));
    }
    bounds::positive_at_most(src, &["rigid_body", "mass"], rb.mass, MAX_MASS_KG, "kg")?;
    finite_all(src, &["rigid_body", "cg"], &rb.cg)?;
    let inertia = match (rb.inertia, rb.inertia_diagonal) {
        (Some(m), None) => {
            finite_all(src, &["rigid_body", "inertia"], m.iter().flatten())?;
            Matrix3::from_fn(|i, j| m[i][j])
        }
        (None, Some(d)) => {
            finite_all(src, &["rigid_body", "inertia_diagonal"], &d)?;
            Matrix3::from_diagonal(&Vector3::from(d))
        }
        _ => {
            return Err(src.error_at(
                &["rigid_body"],
                "give exactly one of `inertia` (3×3, about the body origin) or `inertia_diagonal`",
            ));
        }
    };
    let inertia_key = if rb.inertia.is_some() {
        "inertia"
    } else {
        "inertia_diagonal"
    };
    let rigid = RigidBodyParams {
        mass: rb.mass,
        r_g: Vector3::from(rb.cg),
        inertia_origin: inertia,
    };
    if !shoal_hydro::is_symmetric_positive_definite(&rigid.inertia_cg()) {
        return Err(src.error_at(
            &["rigid_body", inertia_key],
            "the inertia (moved to the CG) is not symmetric positive definite; check signs and units (kg m²)",
        ));
    }
    // Hydrostatics.
    let hs = &raw.hydrostatics;
    let weight = hs.weight.unwrap_or(rb.mass * STANDARD_GRAVITY);
    crate::diag::finite(src, &["hydrostatics", "weight"], weight)?;
    crate::diag::finite(src, &["hydrostatics", "buoyancy"], hs.buoyancy)?;
    finite_all(src, &["hydrostatics", "cb"], &hs.cb)?;
    if weight <= 0.0 {
        return Err(src.error_at(&["hydrostatics", "weight"], "must be positive (N)"));
    }
    if hs.buoyancy < 0.0 {
        return Err(src.error_at(&["hydrostatics", "buoyancy"], "must not be negative (N)"));
    }
    let hydrostatics = Hydrostatics {
        weight,
        buoyancy: hs.buoyancy,
        r_g: rigid.r_g,
        r_b: Vector3::from(hs.cb),
    };
    // Added mass.
    let am = &raw.added_mass;
    let count = usize::from(am.matrix.is_some())
        + usize::from(am.diagonal.is_some())
        + usize::from(am.prolate_spheroid);
    if count != 1 {
        return Err(src.error_at(
            &["added_mass"],
            "give exactly one of `matrix`, `diagonal` or `prolate_spheroid = true`",
        ));
    }
    let added_mass = if let Some(m) = &am.matrix {
        finite_all(src, &["added_mass", "matrix"], m.iter().flatten())?;
        let m = matrix6(m);
        if !shoal_hydro::is_symmetric_positive_definite(&m) {
            return Err(src.error_at(
                &["added_mass", "matrix"],
                "M_A must be symmetric positive definite (positive numbers: M_A = −[X_u̇ …])",
            ));
        }
        m
    } else if let Some(d) = &am.diagonal {
        finite_all(src, &["added_mass", "diagonal"], d)?;
        if let Some(i) = d.iter().position(|x| *x <= 0.0) {
            return Err(src.error_at(
                &["added_mass", "diagonal"],
                format!(
                    "entry {i} is {}: added mass must be positive definite (M_A = −X_u̇ …)",
                    d[i]
                ),
            ));
        }
        Matrix6::from_diagonal(&Vector6::from(*d))
    } else {
        shoal_hydro::prolate_spheroid_added_mass(hull.length, hull.diameter, rho)
            .map_err(|e| src.error_at(&["added_mass", "prolate_spheroid"], e.to_string()))?
    };
    // Damping.
    let d = &raw.damping;
    let mut damping = Damping::zero();
    if let Some(l) = &d.linear {
        finite_all(src, &["damping", "linear"], l)?;
        damping.linear += Matrix6::from_diagonal(&Vector6::from(*l));
    }
    if let Some(q) = &d.quadratic {
        finite_all(src, &["damping", "quadratic"], q)?;
        damping.quadratic += Matrix6::from_diagonal(&Vector6::from(*q));
    }
    if let Some(l) = &d.linear_matrix {
        finite_all(src, &["damping", "linear_matrix"], l.iter().flatten())?;
        damping.linear += matrix6(l);
    }
    if let Some(q) = &d.quadratic_matrix {
        finite_all(src, &["damping", "quadratic_matrix"], q.iter().flatten())?;
        damping.quadratic += matrix6(q);
    }
    if let Some(p) = &d.prestero {
        let all = [
            p.xuu, p.yvv, p.yrr, p.zww, p.zqq, p.kpp, p.mww, p.mqq, p.nvv, p.nrr,
        ];
        finite_all(src, &["damping", "prestero"], &all)?;
        for (name, v) in [
            ("Xuu", p.xuu),
            ("Yvv", p.yvv),
            ("Zww", p.zww),
            ("Kpp", p.kpp),
            ("Mqq", p.mqq),
            ("Nrr", p.nrr),
        ] {
            if v > 0.0 {
                return Err(src.error_at(
                    &["damping", "prestero", name],
                    format!("{v}: Prestero's diagonal drag coefficients are negative (resistance)"),
                ));
            }
        }
        damping.quadratic += Damping::prestero(&PresteroDamping {
            Xuu: p.xuu,
            Yvv: p.yvv,
            Yrr: p.yrr,
            Zww: p.zww,
            Zqq: p.zqq,
            Kpp: p.kpp,
            Mww: p.mww,
            Mqq: p.mqq,
            Nvv: p.nvv,
            Nrr: p.nrr,
        })
        .quadratic;
    }
    damping
        .validate()
        .map_err(|e| src.error_at(&["damping"], e.to_string()))?;
    // Thrusters.
    bounds::count_at_most(
        src,
        &["thrusters"],
        raw.thrusters.len(),
        MAX_ACTUATORS,
        "thrusters",
    )?;
    bounds::count_at_most(src, &["fins"], raw.fins.len(), MAX_ACTUATORS, "fins")?;
    let mut thrusters = Vec::new();
    let mut thruster_names = Vec::new();
    for (i, t) in raw.thrusters.iter().enumerate() {
        let idx = i.to_string();
        if thruster_names.contains(&t.name) {
            return Err(src.error_at(
                &["thrusters", &idx, "name"],
                format!("`{}` is used twice; names must be unique", t.name),
            ));
        }
        finite_all(src, &["thrusters", &idx, "position"], &t.position)?;
        let Some(direction) = t.direction else {
            return Err(src.error_at(
                &["thrusters", &idx, "direction"],
                "missing: give the unit vector of positive thrust in the body frame",
            ));
        };
        finite_all(src, &["thrusters", &idx, "direction"], &direction)?;
        if Vector3::from(direction).norm() < 1e-9 {
            return Err(src.error_at(
                &["thrusters", &idx, "direction"],
                "has zero length; give the unit vector of positive thrust",
            ));
        }
        crate::diag::finite(src, &["thrusters", &idx, "max_rpm"], t.max_rpm)?;
        if t.max_rpm <= 0.0 {
            return Err(src.error_at(&["thrusters", &idx, "max_rpm"], "must be positive"));
        }
        bounds::positive_at_most(
            src,
            &["thrusters", &idx, "max_rpm"],
            t.max_rpm,
            MAX_RPM,
            "rpm",
        )?;
        bounds::within(
            src,
            &["thrusters", &idx, "time_constant_s"],
            t.time_constant_s,
            0.0,
            MAX_TIME_CONSTANT_S,
            "s",
        )?;
        crate::diag::finite(src, &["thrusters", &idx, "dead_band_rpm"], t.dead_band_rpm)?;
        crate::diag::finite(
            src,
            &["thrusters", &idx, "time_constant_s"],
            t.time_constant_s,
        )?;
        if t.dead_band_rpm < 0.0 {
            return Err(src.error_at(
                &["thrusters", &idx, "dead_band_rpm"],
                "must not be negative",
            ));
        }
        if t.time_constant_s < 0.0 {
            return Err(src.error_at(
                &["thrusters", &idx, "time_constant_s"],
                "must not be negative",
            ));
        }
        let (kt, kq) = match (t.thrust_coeff, t.reference_rpm) {
            (Some(kt), None) => {
                crate::diag::finite(src, &["thrusters", &idx, "thrust_coeff"], kt)?;
                let kq = t.torque_coeff.unwrap_or(0.0);
                crate::diag::finite(src, &["thrusters", &idx, "torque_coeff"], kq)?;
                if t.reference_thrust_n.is_some() || t.reference_torque_nm.is_some() {
                    return Err(src.error_at(
                        &["thrusters", &idx],
                        "mixes `thrust_coeff` with the reference form; use one",
                    ));
                }
                (kt, kq)
            }
            (None, Some(rpm)) => {
                crate::diag::finite(src, &["thrusters", &idx, "reference_rpm"], rpm)?;
                if rpm <= 0.0 {
                    return Err(
                        src.error_at(&["thrusters", &idx, "reference_rpm"], "must be positive")
                    );
                }
                let Some(thrust) = t.reference_thrust_n else {
                    return Err(src.error_at(
                        &["thrusters", &idx, "reference_thrust_n"],
                        "missing: the thrust at `reference_rpm` (N)",
                    ));
                };
                crate::diag::finite(src, &["thrusters", &idx, "reference_thrust_n"], thrust)?;
                let torque = t.reference_torque_nm.unwrap_or(0.0);
                crate::diag::finite(src, &["thrusters", &idx, "reference_torque_nm"], torque)?;
                if t.torque_coeff.is_some() {
                    return Err(src.error_at(
                        &["thrusters", &idx, "torque_coeff"],
                        "use `reference_torque_nm` with the reference form",
                    ));
                }
                let n = rpm * RPM;
                (thrust / (n * n), torque / (n * n))
            }
            _ => {
                return Err(src.error_at(
                    &["thrusters", &idx],
                    "give either `thrust_coeff` (N/(rad/s)²) or `reference_rpm` with `reference_thrust_n`",
                ));
            }
        };
        if kt < 0.0 {
            return Err(src.error_at(
                &["thrusters", &idx],
                "thrust must be positive at positive rate; flip `direction` instead",
            ));
        }
        let ratio = t.reverse_thrust_ratio.unwrap_or(1.0);
        crate::diag::finite(src, &["thrusters", &idx, "reverse_thrust_ratio"], ratio)?;
        if ratio < 0.0 {
            return Err(src.error_at(
                &["thrusters", &idx, "reverse_thrust_ratio"],
                "must not be negative",
            ));
        }
        let params = ThrusterParams {
            position: Vector3::from(t.position),
            direction: Vector3::from(direction),
            thrust_coeff: kt,
            thrust_coeff_reverse: kt * ratio,
            torque_coeff: kq,
            time_constant: t.time_constant_s,
            max_rate: t.max_rpm * RPM,
            dead_band: t.dead_band_rpm * RPM,
        }
        .validated()
        .map_err(|e| src.error_at(&["thrusters", &idx], e.to_string()))?;
        thrusters.push(params);
        thruster_names.push(t.name.clone());
    }
    // Fins.
    let mut fins = Vec::new();
    let mut fin_names: Vec<(String, Option<String>)> = Vec::new();
    for (i, f) in raw.fins.iter().enumerate() {
        let idx = i.to_string();
        if fin_names.iter().any(|(n, _)| *n == f.name) {
            return Err(src.error_at(
                &["fins", &idx, "name"],
                format!("`{}` is used twice; names must be unique", f.name),
            ));
        }
        finite_all(src, &["fins", &idx, "position"], &f.position)?;
        finite_all(src, &["fins", &idx, "span_axis"], &f.span_axis)?;
        let chord = f.chord_axis.unwrap_or([1.0, 0.0, 0.0]);
        finite_all(src, &["fins", &idx, "chord_axis"], &chord)?;
        for (k, v) in [
            ("area", f.area),
            ("lift_slope", f.lift_slope),
            ("drag_cd0", f.drag_cd0),
            ("drag_alpha2", f.drag_alpha2),
            ("max_deflection_deg", f.max_deflection_deg),
        ] {
            crate::diag::finite(src, &["fins", &idx, k], v)?;
            if v < 0.0 {
                return Err(src.error_at(&["fins", &idx, k], format!("{v}: must not be negative")));
            }
        }
        let rate = f.max_rate_deg_s.unwrap_or(f64::INFINITY);
        if rate.is_nan() || rate <= 0.0 {
            return Err(src.error_at(&["fins", &idx, "max_rate_deg_s"], "must be positive"));
        }
        let params = FinParams {
            position: Vector3::from(f.position),
            span_axis: Vector3::from(f.span_axis),
            chord_axis: Vector3::from(chord),
            area: f.area,
            lift_slope: f.lift_slope,
            drag_cd0: f.drag_cd0,
            drag_alpha2: f.drag_alpha2,
            max_deflection: f.max_deflection_deg.to_radians(),
            max_rate: rate.to_radians(),
        }
        .validated()
        .map_err(|e| src.error_at(&["fins", &idx, "span_axis"], e.to_string()))?;
        fins.push(params);
        fin_names.push((f.name.clone(), f.group.clone()));
    }
    let camera = raw
        .camera
        .as_ref()
        .map(|c| camera_keys(src, &["camera"], c))
        .transpose()?
        .unwrap_or_default();
    let lights = raw
        .lights
        .as_ref()
        .map(|l| lights_keys(src, &["lights"], l))
        .transpose()?
        .unwrap_or_default();
    let params = VehicleParams {
        rigid,
        added_mass,
        damping,
        hydrostatics,
        water_density: rho,
        thrusters,
        fins,
    };
    // Final check of the assembled model (M_RB + M_A positive definite, …).
    VehicleModel::new(params.clone()).map_err(|e| src.error_at(&[], e.to_string()))?;
    Ok(VehicleFile {
        name: raw.name,
        description: raw.description,
        params,
        hull,
        thruster_names,
        fin_names,
        camera,
        lights,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "test"
water_density = 1000.0
[hull]
length = 1.0
diameter = 0.2
[rigid_body]
mass = 20.0
cg = [0.0, 0.0, 0.01]
inertia_diagonal = [0.1, 1.5, 1.5]
[hydrostatics]
buoyancy = 196.0
[added_mass]
diagonal = [1.0, 20.0, 20.0, 0.01, 1.0, 1.0]
[damping]
quadratic = [2.0, 100.0, 100.0, 0.1, 10.0, 10.0]
[[thrusters]]
name = "prop"
position = [-0.5, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
reference_rpm = 1000.0
reference_thrust_n = 5.0
max_rpm = 1500.0
[[fins]]
name = "rudder"
position = [-0.45, 0.0, 0.0]
span_axis = [0.0, 0.0, 1.0]
area = 0.01
lift_slope = 3.0
max_deflection_deg = 20.0
"#;

    fn err(text: &str) -> String {
        parse_vehicle(&SourceFile::from_text("v.toml", text))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn good_file_loads() {
        let v = parse_vehicle(&SourceFile::from_text("v.toml", GOOD)).unwrap();
        assert_eq!(v.thruster_names, vec!["prop".to_string()]);
        let n = 1000.0 * RPM;
        assert!((v.params.thrusters[0].thrust_coeff * n * n - 5.0).abs() < 1e-12);
        assert_eq!(v.fins_matching("rudder"), vec![0]);
    }

    #[test]
    fn negative_mass_is_refused_with_its_line() {
        let e = err(&GOOD.replace("mass = 20.0", "mass = -20.0"));
        assert!(e.starts_with("v.toml:8: `rigid_body.mass`:"), "{e}");
    }

    #[test]
    fn bad_inertia_and_added_mass_are_refused() {
        let e = err(&GOOD.replace(
            "inertia_diagonal = [0.1, 1.5, 1.5]",
            "inertia_diagonal = [0.1, -1.5, 1.5]",
        ));
        assert!(
            e.contains("`rigid_body.inertia_diagonal`") && e.contains("positive definite"),
            "{e}"
        );
        let e = err(&GOOD.replace("diagonal = [1.0, 20.0", "diagonal = [-1.0, 20.0"));
        assert!(
            e.contains("`added_mass.diagonal`") && e.contains("positive definite"),
            "{e}"
        );
        let m = "matrix = [[1,0,0,0,0,0],[0,1,0,0,0,0],[0,0,1,0,0,0],[0,0,0,1,0,0],[0,0,0,0,1,2],[0,0,0,0,2,1]]";
        let e = err(&GOOD.replace("diagonal = [1.0, 20.0, 20.0, 0.01, 1.0, 1.0]", m));
        assert!(e.contains("`added_mass.matrix`"), "{e}");
    }

    #[test]
    fn nan_and_missing_direction_are_refused() {
        let e = err(&GOOD.replace("buoyancy = 196.0", "buoyancy = nan"));
        assert!(
            e.contains("`hydrostatics.buoyancy`") && e.contains("finite"),
            "{e}"
        );
        let e = err(&GOOD.replace("direction = [1.0, 0.0, 0.0]\n", ""));
        assert!(
            e.contains("`thrusters[0].direction`") && e.contains("missing"),
            "{e}"
        );
        let e = err(&GOOD.replace("direction = [1.0, 0.0, 0.0]", "direction = [0.0, 0.0, 0.0]"));
        assert!(
            e.contains("`thrusters[0].direction`") && e.contains("zero length"),
            "{e}"
        );
    }

    #[test]
    fn unknown_keys_are_refused() {
        let e = err(&GOOD.replace("[hull]", "[hull]\nlenght = 3.0"));
        assert!(e.contains("lenght"), "{e}");
    }
}
