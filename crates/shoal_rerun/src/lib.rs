//! The only crate of shoal that knows rerun: a [`shoal_sim::Recorder`] that writes a run as a
//! rerun recording (an `.rrd` file, a spawned viewer, or a stream to a running viewer), and a small
//! reader used by tests and tools to check what a recording holds.
//!
//! Layout of a recording (entity paths; the world is NED, logged with `ViewCoordinates::FRD`,
//! i.e. x north = forward, y east = right, z down; cameras use rerun's default RDF = OpenCV):
//! - `world/seabed` — a grid at the sea-floor depth, or `world/depth_grid` a little under the
//!   deepest vehicle or station when the world gives no sea floor (a depth reference); both labelled
//! - `world/vehicles/<name>` — `Transform3D` world_from_body at each step; children `hull`
//!   (ellipsoid), `lights/beams` (coloured by wavelength), `lights/wing_lights` (real and virtual),
//!   and one child per camera with its `Pinhole` and `image` (raw RGB by default or JPEG,
//!   downscaled, see [`RerunOptions`]) with the overlays `image/overlay/detected_lines`, `…/crossings`,
//!   `…/wing_lights` and `…/reprojected`
//! - `world/station` — the docking station, its funnel and lights
//! - `world/trajectories/<name>/truth` and `…/onboard` — line strips of the truth and of the
//!   vehicle's onboard navigation solution (its dead reckoning); the drift between them is the
//!   plot `plots/vehicles/<name>/nav_drift_m`
//! - `plots/<path>` — every scalar (`Scalars`) on the `sim_time` timeline
//! - `events` — a text log of track losses, safe mode, aborts, retries, captures, rim contacts
//!
//! The default blueprint puts the 3D world and the event log beside the camera views and the
//! plots (tabs by unit: metres, degrees, fin commands, all), on the `sim_time` timeline.

mod colour;
mod reader;
mod recorder;

pub use colour::wavelength_to_srgb;
pub use reader::{RecordingSummary, read_rrd};
pub use recorder::{
    ImageEncoding, RecorderReadError, RerunOptions, RerunRecorder, RerunSinkError, SIM_TIMELINE,
};
