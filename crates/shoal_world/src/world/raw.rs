//! The world file as written: serde structs mirroring the TOML tables, before any check. Every
//! table refuses unknown keys, so a misspelt key is an error naming it. [`super::parse_world`]
//! turns these into the validated model.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::mounts::{RawCameraKeys, RawLightsKeys};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawWorld {
    #[serde(default)]
    pub(crate) description: Option<String>,
    pub(crate) simulation: RawSimulation,
    pub(crate) current: Option<RawCurrent>,
    #[serde(default)]
    pub(crate) vehicles: Vec<RawVehicleEntry>,
    #[serde(default)]
    pub(crate) docking_stations: Vec<RawStation>,
    pub(crate) goal: Option<RawGoal>,
    pub(crate) water: Option<RawWater>,
    pub(crate) monte_carlo: Option<crate::monte_carlo::RawMonteCarlo>,
    pub(crate) disturbances: Option<crate::roles::RawDisturbances>,
    pub(crate) seabed: Option<crate::navigation::RawSeabed>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawWater {
    pub(crate) preset: Option<String>,
    pub(crate) attenuation_per_m: Option<f64>,
    pub(crate) scattering_per_m: Option<f64>,
    pub(crate) phase_g: Option<f64>,
    pub(crate) multiple_scattering: Option<bool>,
}

pub(crate) use crate::navigation::RawNavigation;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSimulation {
    pub(crate) duration_s: f64,
    pub(crate) physics_rate_hz: Option<f64>,
    pub(crate) substeps: Option<u32>,
    #[serde(default)]
    pub(crate) seed: u64,
    pub(crate) record_interval_s: Option<f64>,
    pub(crate) roi_readout: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCurrent {
    pub(crate) velocity: Option<[f64; 3]>,
    pub(crate) profile: Option<Vec<RawProfileSample>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawProfileSample {
    pub(crate) depth: f64,
    pub(crate) velocity: [f64; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawVehicleEntry {
    pub(crate) name: String,
    pub(crate) file: String,
    pub(crate) position: [f64; 3],
    #[serde(default)]
    pub(crate) roll_deg: f64,
    #[serde(default)]
    pub(crate) pitch_deg: f64,
    #[serde(default)]
    pub(crate) yaw_deg: f64,
    #[serde(default)]
    pub(crate) velocity: [f64; 3],
    #[serde(default)]
    pub(crate) angular_velocity_deg_s: [f64; 3],
    #[serde(default)]
    pub(crate) trim_neutral: bool,
    #[serde(default)]
    pub(crate) commands: RawCommands,
    pub(crate) role: Option<String>,
    pub(crate) target: Option<String>,
    pub(crate) transit_standoff_m: Option<f64>,
    pub(crate) mission: Option<crate::roles::RawMission>,
    #[serde(default)]
    pub(crate) follow: Vec<crate::roles::RawFollow>,
    pub(crate) reference: Option<String>,
    pub(crate) reference_heading_deg: Option<f64>,
    pub(crate) follow_lookahead_m: Option<f64>,
    pub(crate) follow_velocity_feedforward: Option<f64>,
    pub(crate) camera: Option<RawCameraKeys>,
    pub(crate) lights: Option<RawLightsKeys>,
    #[serde(default)]
    pub(crate) navigation: RawNavigation,
    pub(crate) lost_track: Option<crate::roles::RawLostTrack>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCommands {
    #[serde(default)]
    pub(crate) thrusters_rpm: BTreeMap<String, f64>,
    #[serde(default)]
    pub(crate) fins_deg: BTreeMap<String, f64>,
    #[serde(default)]
    pub(crate) steps: Vec<RawStep>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawStep {
    pub(crate) t: f64,
    #[serde(default)]
    pub(crate) thrusters_rpm: BTreeMap<String, f64>,
    #[serde(default)]
    pub(crate) fins_deg: BTreeMap<String, f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawStation {
    pub(crate) name: String,
    pub(crate) position: [f64; 3],
    #[serde(default)]
    pub(crate) roll_deg: f64,
    #[serde(default)]
    pub(crate) pitch_deg: f64,
    #[serde(default)]
    pub(crate) yaw_deg: f64,
    pub(crate) hull_diameter: Option<f64>,
    pub(crate) mouth_radius: Option<f64>,
    pub(crate) throat_radius: Option<f64>,
    pub(crate) funnel_length: Option<f64>,
    pub(crate) cradle_length: Option<f64>,
    pub(crate) capture_speed_mps: Option<f64>,
    pub(crate) lights: Option<RawLightsKeys>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGoal {
    pub(crate) steady_speed_mps: Option<f64>,
    pub(crate) speed_tolerance: Option<f64>,
    pub(crate) steady_window_s: Option<f64>,
    pub(crate) max_lateral_error_m: Option<f64>,
    pub(crate) max_heading_error_deg: Option<f64>,
    pub(crate) max_range_rms_m: Option<f64>,
    pub(crate) max_bearing_rms_deg: Option<f64>,
    pub(crate) max_range_rms_turn_m: Option<f64>,
    pub(crate) max_track_loss_s: Option<f64>,
    pub(crate) min_separation_m: Option<f64>,
    pub(crate) settle_s: Option<f64>,
    pub(crate) max_amplification: Option<f64>,
    pub(crate) min_amplification: Option<f64>,
    pub(crate) max_step_slot_rms_m: Option<f64>,
    pub(crate) lateral_step_start_s: Option<f64>,
    pub(crate) lateral_step_direction_deg: Option<f64>,
    pub(crate) max_reacquisition_s: Option<f64>,
    pub(crate) max_rim_strike_speed_mps: Option<f64>,
}
