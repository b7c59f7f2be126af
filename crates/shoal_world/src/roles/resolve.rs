//! Resolving the roles of a world's vehicles ([`resolve_roles`]) once every vehicle and station
//! is known: who docks where, who leads, who follows whom, and the set-ups that cannot work.

use nalgebra::{Isometry3, Point3};

use super::{FollowerKeys, parse_formation, parse_mission};
use crate::diag::{SchemaError, SourceFile};
use crate::world::{Lights, RawVehicleEntry, Role, VehicleCamera, WorldStation, WorldVehicle};

/// Whether `lights` on a carrier at `world_from_carrier` are inside the camera's view from the
/// vehicle's starting pose; `Err((bearing_deg, half_fov_deg))` when not.
fn lights_in_view(
    v: &WorldVehicle,
    camera: &VehicleCamera,
    world_from_carrier: &Isometry3<f64>,
    lights: &Lights,
) -> Result<(), (f64, f64)> {
    let world_from_camera = v.world_from_body * camera.body_from_camera;
    let camera_from_pattern =
        world_from_camera.inverse() * world_from_carrier * lights.carrier_from_pattern;
    let p = camera_from_pattern * Point3::origin();
    let seen = p.z > 0.0
        && camera
            .camera
            .project(&p)
            .is_some_and(|px| camera.camera.contains(px));
    if seen {
        Ok(())
    } else {
        let bearing = p.x.atan2(p.z).to_degrees();
        let half = (f64::from(camera.camera.width()) / 2.0)
            .atan2(camera.camera.intrinsics.fx)
            .to_degrees();
        Err((bearing, half))
    }
}

/// Roles, and the set-ups that cannot work: a docking vehicle needs a camera and a station with
/// lights; a follower needs a camera and watched vehicles with lights; the watched lights must be
/// in view at the start (when switched on), and no other light source in the world may share a
/// watched pattern's wavelength (the estimator tells patterns apart by colour). `raw` are the
/// `[[vehicles]]` tables, in the order of `vehicles`.
pub(crate) fn resolve_roles(
    src: &SourceFile,
    raw: &[RawVehicleEntry],
    vehicles: &mut [WorldVehicle],
    stations: &[WorldStation],
) -> Result<(), SchemaError> {
    let names: Vec<String> = vehicles.iter().map(|v| v.name.clone()).collect();
    let name_refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut roles = Vec::with_capacity(vehicles.len());
    for (i, rv) in raw.iter().enumerate() {
        let idx = i.to_string();
        check_role_keys(src, &idx, rv)?;
        let v = &vehicles[i];
        let role = match rv.role.as_deref() {
            None => Role::OpenLoop,
            Some("docking") => docking_role(src, &idx, rv, v, stations)?,
            Some("leader") => {
                let Some(m) = &rv.mission else {
                    return Err(src.error_at(
                        &["vehicles", &idx, "role"],
                        "a leader needs a [vehicles.mission] table (waypoints or a lawnmower)",
                    ));
                };
                Role::Leader(parse_mission(src, &idx, m)?)
            }
            Some("follower") => follower_role(src, &idx, i, &name_refs, rv, vehicles)?,
            Some(other) => {
                return Err(src.error_at(
                    &["vehicles", &idx, "role"],
                    format!(
                        "`{other}` is not a role; give \"docking\", \"leader\" or \"follower\" (or leave it out: open loop)"
                    ),
                ));
            }
        };
        roles.push(role);
    }
    check_wavelengths(src, vehicles, stations, &roles)?;
    for (v, role) in vehicles.iter_mut().zip(roles) {
        v.role = role;
    }
    Ok(())
}

/// Keys that belong to another role than the one given.
fn check_role_keys(src: &SourceFile, idx: &str, rv: &RawVehicleEntry) -> Result<(), SchemaError> {
    let role_name = rv.role.as_deref();
    if rv.target.is_some() && role_name != Some("docking") {
        return Err(src.error_at(
            &["vehicles", idx, "target"],
            "`target` names a docking station and needs role = \"docking\" (followers use [[vehicles.follow]])",
        ));
    }
    if rv.mission.is_some() && role_name != Some("leader") {
        return Err(src.error_at(
            &["vehicles", idx, "mission"],
            "a mission needs role = \"leader\"",
        ));
    }
    if (!rv.follow.is_empty() || rv.reference.is_some()) && role_name != Some("follower") {
        return Err(src.error_at(
            &["vehicles", idx, "follow"],
            "[[vehicles.follow]] and `reference` need role = \"follower\"",
        ));
    }
    if rv.lost_track.is_some() && !matches!(role_name, Some("follower" | "docking")) {
        return Err(src.error_at(
            &["vehicles", idx, "lost_track"],
            "[vehicles.lost_track] is the behaviour of a vehicle that loses what it watches; it needs role = \"follower\" or \"docking\"",
        ));
    }
    Ok(())
}

fn needs_camera<'v>(
    src: &SourceFile,
    idx: &str,
    v: &'v WorldVehicle,
    what: &str,
) -> Result<&'v VehicleCamera, SchemaError> {
    v.camera.as_ref().ok_or_else(|| {
        src.error_at(
            &["vehicles", idx, "role"],
            format!("a {what} needs a [vehicles.camera] table (it acts on what it sees)"),
        )
    })
}

/// A docking vehicle: its station exists, has lights, and they are in view at the start.
fn docking_role(
    src: &SourceFile,
    idx: &str,
    rv: &RawVehicleEntry,
    v: &WorldVehicle,
    stations: &[WorldStation],
) -> Result<Role, SchemaError> {
    let Some(target) = &rv.target else {
        return Err(src.error_at(
            &["vehicles", idx, "role"],
            "a docking vehicle needs `target = \"<station name>\"`",
        ));
    };
    let Some(si) = stations.iter().position(|s| &s.name == target) else {
        let names: Vec<&str> = stations.iter().map(|s| s.name.as_str()).collect();
        return Err(src.error_at(
            &["vehicles", idx, "target"],
            format!("no docking station `{target}`; stations are {names:?}"),
        ));
    };
    let camera = needs_camera(src, idx, v, "docking vehicle")?;
    let Some(lights) = &stations[si].lights else {
        return Err(src.error_at(
            &["docking_stations", &si.to_string()],
            format!(
                "station `{target}` has no [docking_stations.lights] for `{}` to dock on",
                v.name
            ),
        ));
    };
    let transit_standoff_m = rv
        .transit_standoff_m
        .map(|d| {
            crate::bounds::positive_at_most(
                src,
                &["vehicles", idx, "transit_standoff_m"],
                d,
                crate::bounds::MAX_DISTANCE_M,
                "m",
            )
        })
        .transpose()?;
    if lights.enabled
        && transit_standoff_m.is_none()
        && let Err((bearing, half)) =
            lights_in_view(v, camera, &stations[si].world_from_station, lights)
    {
        return Err(src.error_at(
                &["vehicles", idx, "camera"],
                format!(
                    "the lights of station `{target}` are not in view at the start (bearing {bearing:.1}°, the camera sees ±{half:.1}° across); widen the camera (smaller fx), point the vehicle at the station, or give `transit_standoff_m` to fly to the station's axis first"
                ),
            ));
    }
    Ok(Role::Docking {
        station: si,
        transit_standoff_m,
    })
}

/// A follower: its links, a camera, and the watched vehicles' lights in view at the start.
fn follower_role(
    src: &SourceFile,
    idx: &str,
    i: usize,
    name_refs: &[&str],
    rv: &RawVehicleEntry,
    vehicles: &[WorldVehicle],
) -> Result<Role, SchemaError> {
    let v = &vehicles[i];
    let formation = parse_formation(
        src,
        idx,
        i,
        name_refs,
        &FollowerKeys {
            follow: &rv.follow,
            reference: rv.reference.as_deref(),
            reference_heading_deg: rv.reference_heading_deg,
            lookahead_m: rv.follow_lookahead_m,
            velocity_feedforward: rv.follow_velocity_feedforward,
        },
    )?;
    let camera = needs_camera(src, idx, v, "follower")?;
    for (j, link) in formation.links.iter().enumerate() {
        let jdx = j.to_string();
        let watched = &vehicles[link.target];
        let Some(lights) = &watched.lights else {
            return Err(src.error_at(
                &["vehicles", idx, "follow", &jdx, "target"],
                format!(
                    "`{}` has no [vehicles.lights] for `{}` to follow; give it lights",
                    watched.name, v.name
                ),
            ));
        };
        if lights.enabled
            && let Err((bearing, half)) =
                lights_in_view(v, camera, &watched.world_from_body, lights)
        {
            return Err(src.error_at(
                    &["vehicles", idx, "follow", &jdx, "target"],
                    format!(
                        "the lights of `{}` are not in the camera's view of `{}` at the start (bearing {bearing:.1}°, the camera sees ±{half:.1}° across); move the follower behind it or widen the camera (smaller fx)",
                        watched.name, v.name
                    ),
                ));
        }
    }
    Ok(Role::Follower(formation))
}

/// Watched wavelengths must be unique among the world's light sources.
fn check_wavelengths(
    src: &SourceFile,
    vehicles: &[WorldVehicle],
    stations: &[WorldStation],
    roles: &[Role],
) -> Result<(), SchemaError> {
    let mut sources: Vec<(String, f64)> = Vec::new();
    for v in vehicles {
        if let Some(l) = &v.lights {
            sources.push((format!("vehicle `{}`", v.name), l.pattern.wavelength_nm));
        }
    }
    for s in stations {
        if let Some(l) = &s.lights {
            sources.push((format!("station `{}`", s.name), l.pattern.wavelength_nm));
        }
    }
    for (i, role) in roles.iter().enumerate() {
        let idx = i.to_string();
        let watched: Vec<(String, f64)> = match role {
            Role::Docking { station, .. } => stations[*station]
                .lights
                .iter()
                .map(|l| {
                    (
                        format!("station `{}`", stations[*station].name),
                        l.pattern.wavelength_nm,
                    )
                })
                .collect(),
            Role::Follower(f) => f
                .links
                .iter()
                .filter_map(|l| {
                    vehicles[l.target].lights.as_ref().map(|lt| {
                        (
                            format!("vehicle `{}`", vehicles[l.target].name),
                            lt.pattern.wavelength_nm,
                        )
                    })
                })
                .collect(),
            Role::OpenLoop | Role::Leader(_) => Vec::new(),
        };
        for (who, nm) in &watched {
            if let Some((other, _)) = sources
                .iter()
                .find(|(o, w)| o != who && (w - nm).abs() < 1.0)
            {
                return Err(src.error_at(
                    &["vehicles", &idx, "role"],
                    format!(
                        "`{}` watches the {nm} nm lights of {who}, but {other} shines at the same wavelength; give each watched pattern its own wavelength",
                        vehicles[i].name
                    ),
                ));
            }
        }
    }
    Ok(())
}
