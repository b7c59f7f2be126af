//! The recording: one [`VehicleRow`] per vehicle for `trajectory.csv` (truth, then the named
//! [`ExtraColumns`]: controller mode, track, commands, docking outcome per station), and what the
//! [`Recorder`] is told — the scene once, then the vehicles' states and commands, the tracks'
//! uncertainty and age, and the formation errors.

use nalgebra::Vector3;
use shoal_control::TrackState;
use shoal_dynamics::DockingOutcome;
use shoal_world::vehicle::RPM;
use shoal_world::world::{Lights, World};

use super::brain::{Actuation, Kind};
use super::{Sim, SimError};
use crate::recorder::{
    CameraDescription, HullOutline, LightsDescription, Recorder, SceneDescription,
    StationDescription, VehicleDescription, VehicleSample,
};

/// One row of the trajectory: truth, then the [`ExtraColumns`].
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleRow {
    pub t: f64,
    pub vehicle: String,
    /// `x, y, z` (NED, m), `roll, pitch, yaw` (deg, ZYX), `u, v, w` (m/s), `p, q, r` (rad/s).
    pub truth: [f64; 12],
    /// The columns after the truth, by name (their header: [`Sim::extra_columns`]).
    pub extras: ExtraColumns,
}

/// The columns of a trajectory row after the truth; `None` (an empty cell) when not applicable.
/// Numbers are written in Rust's shortest round-trip form.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ExtraColumns {
    /// `phase`: the controller's mode (a docking phase, `formation`, `hold`, …).
    pub phase: Option<String>,
    /// `track_state`: the state of the first watched target's track.
    pub track_state: Option<TrackState>,
    /// `est_target_n`, `est_target_e`, `est_target_d`: that track's position of the target
    /// relative to the vehicle, NED axes, m.
    pub est_target_ned: Option<Vector3<f64>>,
    /// `est_distance_to_mouth`, `est_lateral`: the docking controller's estimated distance to
    /// the mouth and cross-track offset, m.
    pub est_distance_to_mouth: Option<f64>,
    pub est_lateral: Option<f64>,
    /// `est_age_s`: the track's staleness, s.
    pub est_age_s: Option<f64>,
    /// `propeller_rpm_cmd`, `rudder_deg_cmd`, `elevator_deg_cmd`: the torpedo command.
    pub propeller_rpm_cmd: Option<f64>,
    pub rudder_deg_cmd: Option<f64>,
    pub elevator_deg_cmd: Option<f64>,
    /// `propeller_rpm`: the propeller's actual rate.
    pub propeller_rpm: Option<f64>,
    /// `est_range_error_m`, `est_bearing_error_deg`: the formation controller's estimated errors.
    pub est_range_error_m: Option<f64>,
    pub est_bearing_error_deg: Option<f64>,
    /// `nav_x`, `nav_y`, `nav_z`, `nav_yaw_deg`: the vehicle's onboard navigation solution
    /// (dead-reckoned position, NED, m; AHRS heading, deg).
    pub nav_position: Option<Vector3<f64>>,
    pub nav_yaw_deg: Option<f64>,
    /// `dock_<station>`: the docking outcome at each station, in world order.
    pub dock: Vec<DockingOutcome>,
}

fn num(x: Option<f64>) -> String {
    x.map(|x| format!("{x}")).unwrap_or_default()
}

/// The commands a row reports, by name (the controller's demands in display units).
type NamedCommands<'a> = Vec<(&'a str, f64)>;

impl ExtraColumns {
    /// The named cells before the per-station ones, in column order: the one table the header
    /// and the values are both read from.
    fn fixed_cells(&self) -> [(&'static str, String); 18] {
        let est = |i: usize| num(self.est_target_ned.map(|p| p[i]));
        let nav = |i: usize| num(self.nav_position.map(|p| p[i]));
        [
            ("phase", self.phase.clone().unwrap_or_default()),
            (
                "track_state",
                self.track_state
                    .map(|s| format!("{s:?}"))
                    .unwrap_or_default(),
            ),
            ("est_target_n", est(0)),
            ("est_target_e", est(1)),
            ("est_target_d", est(2)),
            ("est_distance_to_mouth", num(self.est_distance_to_mouth)),
            ("est_lateral", num(self.est_lateral)),
            ("est_age_s", num(self.est_age_s)),
            ("propeller_rpm_cmd", num(self.propeller_rpm_cmd)),
            ("rudder_deg_cmd", num(self.rudder_deg_cmd)),
            ("elevator_deg_cmd", num(self.elevator_deg_cmd)),
            ("propeller_rpm", num(self.propeller_rpm)),
            ("est_range_error_m", num(self.est_range_error_m)),
            ("est_bearing_error_deg", num(self.est_bearing_error_deg)),
            ("nav_x", nav(0)),
            ("nav_y", nav(1)),
            ("nav_z", nav(2)),
            ("nav_yaw_deg", num(self.nav_yaw_deg)),
        ]
    }

    /// The cells in column order, as written to `trajectory.csv`.
    #[must_use]
    pub fn cells(&self) -> Vec<String> {
        self.fixed_cells()
            .into_iter()
            .map(|(_, v)| v)
            .chain(self.dock.iter().map(|o| format!("{o:?}")))
            .collect()
    }
}

/// The header of the [`ExtraColumns`] of a world (one `dock_<name>` per station).
pub(super) fn extra_columns(world: &World) -> Vec<String> {
    ExtraColumns::default()
        .fixed_cells()
        .iter()
        .map(|(name, _)| (*name).to_string())
        .chain(world.stations.iter().map(|s| format!("dock_{}", s.name)))
        .collect()
}

impl Sim<'_> {
    /// Names of the columns after the truth (the cells of [`ExtraColumns::cells`]).
    #[must_use]
    pub fn extra_columns(&self) -> &[String] {
        &self.extra_columns
    }

    /// The scene, as the recorder wants it.
    #[must_use]
    pub fn scene(&self) -> SceneDescription {
        let lights = |l: &Lights| LightsDescription {
            wavelength_nm: l.pattern.wavelength_nm,
            body_from_pattern: l.carrier_from_pattern,
            pattern: l.pattern.geometry.clone(),
            beam_length_m: (1e-2_f64.ln().abs() / self.world.water.attenuation_per_m).min(50.0),
        };
        SceneDescription {
            name: self
                .world
                .description
                .clone()
                .unwrap_or_else(|| self.world.path.display().to_string()),
            vehicles: self
                .world
                .vehicles
                .iter()
                .map(|v| VehicleDescription {
                    name: v.name.clone(),
                    hull: HullOutline {
                        length_m: v.vehicle.hull.length,
                        diameter_m: v.vehicle.hull.diameter,
                    },
                    lights: v.lights.as_ref().filter(|l| l.enabled).map(lights),
                    cameras: v
                        .camera
                        .iter()
                        .map(|c| CameraDescription {
                            name: c.name.clone(),
                            camera: c.camera,
                            body_from_camera: c.body_from_camera,
                            rate_hz: c.rate_hz,
                        })
                        .collect(),
                })
                .collect(),
            station: self
                .world
                .stations
                .first()
                .zip(self.stations.first())
                .map(|(s, (_, p))| StationDescription {
                    name: s.name.clone(),
                    world_from_station: s.world_from_station,
                    mouth_radius_m: p.mouth_radius,
                    length_m: p.mouth_x(),
                    lights: s.lights.as_ref().filter(|l| l.enabled).map(lights),
                }),
            seabed_depth_m: None,
        }
    }

    /// Report the vehicles' states to the recorder and return one row per vehicle.
    pub fn record(&self, recorder: &mut dyn Recorder) -> Result<Vec<VehicleRow>, SimError> {
        let t = self.time();
        let mut rows = Vec::with_capacity(self.vehicles.len());
        let mut commands: Vec<Vec<(&str, f64)>> = Vec::new();
        let mut poses = Vec::new();
        let mut onboard = Vec::new();
        for k in 0..self.vehicles.len() {
            let (row, cmds) = self.row(k, t)?;
            let s = self.dynamics.vehicle_state(self.vehicles[k].id)?;
            commands.push(cmds);
            poses.push((s.world_from_body, s.nu));
            onboard.push(
                self.onboard_navigation(k)
                    .map(|n| shoal_math::Pose::from_parts(n.position.into(), n.attitude)),
            );
            rows.push(row);
            let d = self.vehicles[k].sensors.drift;
            if self.vehicles[k].sensors.last.is_some() {
                recorder.scalar(
                    t,
                    &format!("vehicles/{}/nav_drift_m", self.world.vehicles[k].name),
                    d.final_m,
                )?;
            }
        }
        let samples: Vec<VehicleSample<'_>> = self
            .world
            .vehicles
            .iter()
            .zip(&poses)
            .zip(&commands)
            .zip(&onboard)
            .map(|(((v, (pose, nu)), cmds), nav)| VehicleSample {
                name: &v.name,
                world_from_body: *pose,
                velocity: [nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]],
                estimated_world_from_body: *nav,
                commands: cmds,
            })
            .collect();
        recorder.vehicles(t, &samples)?;
        self.record_tracks(t, recorder)?;
        if let Some((d, ..)) = self.min_separation {
            recorder.scalar(t, "run/min_separation_m", d)?;
        }
        Ok(rows)
    }

    /// Vehicle `k`'s trajectory row at `t`, and its commands by name for the recorder.
    fn row(&self, k: usize, t: f64) -> Result<(VehicleRow, NamedCommands<'_>), SimError> {
        let sv = &self.vehicles[k];
        let v = &self.world.vehicles[k];
        let s = self.dynamics.vehicle_state(sv.id)?;
        let p = s.world_from_body.translation.vector;
        let (roll, pitch, yaw) = s.world_from_body.rotation.euler_angles();
        let mut truth = [0.0; 12];
        truth[..6].copy_from_slice(&[
            p.x,
            p.y,
            p.z,
            roll.to_degrees(),
            pitch.to_degrees(),
            yaw.to_degrees(),
        ]);
        for i in 0..6 {
            truth[6 + i] = s.nu[i];
        }
        let mut x = ExtraColumns::default();
        if let Some(n) = self.onboard_navigation(k) {
            x.nav_position = Some(n.position);
            x.nav_yaw_deg = Some(n.yaw().to_degrees());
        }
        let mut cmds = Vec::new();
        if let Some(b) = &sv.brain {
            if let Some(st) = &b.status {
                x.phase = Some(st.mode.as_str().to_string());
                x.est_distance_to_mouth = st.errors.distance_to_mouth;
                x.est_lateral = st.errors.cross_track;
                x.est_range_error_m = st.errors.range_error;
                x.est_bearing_error_deg = st.errors.bearing_error.map(f64::to_degrees);
            }
            if let Some(tr) = b.watches.first().and_then(|w| w.track.as_ref()) {
                x.track_state = Some(tr.state);
                x.est_target_ned = Some(tr.position);
                x.est_age_s = Some(tr.staleness);
            }
            match (&b.actuation, &b.command) {
                (
                    Actuation::Torpedo { propeller, .. },
                    Some(shoal_control::ControlCommand::Torpedo {
                        propeller_rate,
                        rudder,
                        elevator,
                    }),
                ) => {
                    x.propeller_rpm_cmd = Some(propeller_rate / RPM);
                    x.rudder_deg_cmd = Some(rudder.to_degrees());
                    x.elevator_deg_cmd = Some(elevator.to_degrees());
                    x.propeller_rpm = Some(s.actuators.thruster_rates[*propeller] / RPM);
                    cmds = vec![
                        ("propeller_rpm", propeller_rate / RPM),
                        ("rudder_deg", rudder.to_degrees()),
                        ("elevator_deg", elevator.to_degrees()),
                    ];
                }
                (_, Some(shoal_control::ControlCommand::Thrusters { thrust, .. })) => {
                    cmds = v
                        .vehicle
                        .thruster_names
                        .iter()
                        .zip(thrust)
                        .map(|(n, f)| (n.as_str(), *f))
                        .collect();
                }
                _ => {}
            }
        } else if let Some(i) = v.vehicle.thruster_index("propeller") {
            x.propeller_rpm_cmd = Some(v.commands.at(t).thruster_rates[i] / RPM);
            x.propeller_rpm = Some(s.actuators.thruster_rates[i] / RPM);
        }
        for (sid, _) in &self.stations {
            x.dock
                .push(self.dynamics.docking_status(sv.id, *sid)?.outcome);
        }
        let row = VehicleRow {
            t,
            vehicle: v.name.clone(),
            truth,
            extras: x,
        };
        Ok((row, cmds))
    }

    /// Each track's position σ and age, and each link's formation errors, to the recorder.
    fn record_tracks(&self, t: f64, recorder: &mut dyn Recorder) -> Result<(), SimError> {
        for (k, sv) in self.vehicles.iter().enumerate() {
            let Some(b) = &sv.brain else { continue };
            let name = &self.world.vehicles[k].name;
            let several = b.watches.len() > 1;
            for w in &b.watches {
                let Some(tr) = &w.track else { continue };
                let suffix = if several {
                    format!("_{}", self.watched_name(w.target))
                } else {
                    String::new()
                };
                recorder.scalar(
                    t,
                    &format!("vehicles/{name}/track_position_sigma_m{suffix}"),
                    tr.position_sigma,
                )?;
                recorder.scalar(
                    t,
                    &format!("vehicles/{name}/track_age_s{suffix}"),
                    tr.staleness,
                )?;
            }
            if let (Kind::Follower(accums), shoal_world::world::Role::Follower(f)) =
                (&b.kind, &self.world.vehicles[k].role)
            {
                for (acc, link) in accums.iter().zip(&f.links) {
                    let Some((e_r, e_b)) = acc.last else { continue };
                    let suffix = if f.links.len() > 1 {
                        format!("_{}", self.world.vehicles[link.target].name)
                    } else {
                        String::new()
                    };
                    recorder.scalar(
                        t,
                        &format!("vehicles/{name}/formation_range_error_m{suffix}"),
                        e_r,
                    )?;
                    recorder.scalar(
                        t,
                        &format!("vehicles/{name}/formation_bearing_error_deg{suffix}"),
                        e_b.to_degrees(),
                    )?;
                }
            }
        }
        Ok(())
    }
}
