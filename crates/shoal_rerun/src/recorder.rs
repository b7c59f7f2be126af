//! [`RerunRecorder`]: writes what the simulation reports to a rerun recording stream. Data is sent
//! as it comes; `flush` (and `Drop`) make the file complete, so a run that stops early still leaves
//! a valid recording of everything up to that point.

use std::collections::HashMap;
use std::path::Path;

use image::RgbImage;
use nalgebra::Point2;
use rerun::RecordingStream;
use shoal_math::Pose;
use shoal_math::pattern::{CrossingTolerance, WingLightKind};
use shoal_sim::recorder::{
    CameraSample, EventKind, LightsDescription, Recorder, RecorderError, SceneDescription,
    VehicleSample,
};

use crate::colour::wavelength_to_srgb;

/// The timeline every sample is logged on (simulation time).
pub const SIM_TIMELINE: &str = "sim_time";

/// Could not open the rerun sink.
#[derive(Debug, thiserror::Error)]
pub enum RerunSinkError {
    #[error("cannot open rerun recording `{path}`: {message}")]
    File { path: String, message: String },
    #[error(
        "cannot spawn a rerun viewer ({message}); install the matching one with \
         `pip install rerun-sdk==0.36.3` or `cargo install rerun-cli --version 0.36.3 --locked`"
    )]
    Spawn { message: String },
    #[error("cannot connect to a rerun viewer at `{address}` ({message}); start one with `rerun`")]
    Connect { address: String, message: String },
}

/// A recording could not be decoded.
#[derive(Debug, thiserror::Error)]
#[error("cannot decode the rerun recording: {message}")]
pub struct RecorderReadError {
    pub message: String,
}

/// How camera images are stored in the recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageEncoding {
    /// Raw RGB8, lossless; rerun compresses it with LZ4 on its writer thread (the default: about
    /// half the recording cost of JPEG in the loop, files about twice as large).
    Raw,
    /// JPEG at this quality (1–100), encoded on the loop's thread: about half the file size.
    Jpeg { quality: u8 },
}

/// What to record and how finely.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RerunOptions {
    /// Camera images are downscaled by this integer factor (1 = full resolution), averaging
    /// each factor × factor block of pixels.
    pub image_downscale: u32,
    /// How images are stored.
    pub image_encoding: ImageEncoding,
    /// Log a camera's image (and its overlays) at most this often, seconds of simulation time;
    /// 0 logs every frame the camera takes.
    pub image_interval_s: f64,
    /// Trajectory strips are re-logged at most this often, seconds of simulation time.
    pub trajectory_interval_s: f64,
    /// At most this many points per trajectory strip (older points are decimated).
    pub trajectory_max_points: usize,
    /// Seabed grid (at the sea-floor depth when the world gives one, otherwise a depth reference
    /// `depth_grid_below_m` under the deepest vehicle or station at the start): least half
    /// extent and spacing, metres. The grid is centred on the scene and grows to cover it.
    pub seabed_half_extent_m: f64,
    pub seabed_spacing_m: f64,
    pub depth_grid_below_m: f64,
    /// Beams are drawn at most this long, metres. The scene gives the length at which the light
    /// falls to 1 % (about 30 m in c = 0.15 water), which would dwarf the vehicles in the view.
    pub max_beam_draw_m: f64,
}

impl Default for RerunOptions {
    fn default() -> Self {
        Self {
            image_downscale: 4,
            image_encoding: ImageEncoding::Raw,
            image_interval_s: 0.0,
            trajectory_interval_s: 1.0,
            trajectory_max_points: 2000,
            seabed_half_extent_m: 5.0,
            seabed_spacing_m: 1.0,
            depth_grid_below_m: 2.0,
            max_beam_draw_m: 3.0,
        }
    }
}

#[derive(Debug, Default)]
struct Track {
    truth: Vec<[f32; 3]>,
    estimate: Vec<[f32; 3]>,
    last_logged_t: Option<f64>,
}

/// A [`Recorder`] that writes to rerun.
pub struct RerunRecorder {
    rec: RecordingStream,
    options: RerunOptions,
    tracks: HashMap<String, Track>,
    /// Size of each camera's full image, to scale overlays.
    camera_sizes: HashMap<(String, String), (u32, u32)>,
    /// Time of each camera's last logged image.
    last_image_t: HashMap<(String, String), f64>,
    /// The grid is drawn at the first vehicle sample, around the vehicles and these points
    /// (stations); `None` once drawn.
    pending_grid: Option<PendingGrid>,
}

/// What the seabed grid needs from the scene.
#[derive(Debug, Clone)]
struct PendingGrid {
    seabed_depth_m: Option<f64>,
    /// North, east, down of the stations.
    anchors: Vec<[f64; 3]>,
}

impl std::fmt::Debug for RerunRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RerunRecorder")
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

fn backend(err: impl std::fmt::Display) -> RecorderError {
    RecorderError::Backend {
        message: err.to_string(),
    }
}

fn f32x3(p: &nalgebra::Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

fn transform_of(pose: &Pose) -> rerun::Transform3D {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    rerun::Transform3D::from_translation_rotation(
        [t.x as f32, t.y as f32, t.z as f32],
        rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]),
    )
}

/// The builder every sink shares: the application id and the default layout.
fn builder(scene_name: &str) -> rerun::RecordingStreamBuilder {
    rerun::RecordingStreamBuilder::new("shoal").recording_name(scene_name)
}

impl RerunRecorder {
    /// Record to an `.rrd` file.
    pub fn to_file(
        path: &Path,
        scene_name: &str,
        options: RerunOptions,
    ) -> Result<Self, RerunSinkError> {
        let rec = builder(scene_name)
            .save(path)
            .map_err(|e| RerunSinkError::File {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
        Ok(Self::with_stream(rec, options))
    }

    /// Spawn a viewer (`rerun` on the PATH) and stream to it.
    pub fn spawn(scene_name: &str, options: RerunOptions) -> Result<Self, RerunSinkError> {
        let rec = builder(scene_name)
            .spawn()
            .map_err(|e| RerunSinkError::Spawn {
                message: e.to_string(),
            })?;
        Ok(Self::with_stream(rec, options))
    }

    /// Stream to a running viewer at a gRPC address such as
    /// `rerun+http://127.0.0.1:9876/proxy`.
    pub fn connect(
        address: &str,
        scene_name: &str,
        options: RerunOptions,
    ) -> Result<Self, RerunSinkError> {
        let rec = builder(scene_name)
            .connect_grpc_opts(address.to_string())
            .map_err(|e| RerunSinkError::Connect {
                address: address.to_string(),
                message: e.to_string(),
            })?;
        Ok(Self::with_stream(rec, options))
    }

    /// Record into memory; returns the recorder and the storage to read the bytes from.
    pub fn memory(
        scene_name: &str,
        options: RerunOptions,
    ) -> Result<(Self, rerun::sink::MemorySinkStorage), RerunSinkError> {
        let (rec, storage) = builder(scene_name)
            .memory()
            .map_err(|e| RerunSinkError::File {
                path: "<memory>".into(),
                message: e.to_string(),
            })?;
        Ok((Self::with_stream(rec, options), storage))
    }

    fn with_stream(rec: RecordingStream, mut options: RerunOptions) -> Self {
        options.image_downscale = options.image_downscale.max(1);
        Self {
            rec,
            options,
            tracks: HashMap::new(),
            camera_sizes: HashMap::new(),
            last_image_t: HashMap::new(),
            pending_grid: None,
        }
    }

    fn set_time(&self, t: f64) {
        self.rec.set_duration_secs(SIM_TIMELINE, t);
    }

    fn log_lights(&self, base: &str, lights: &LightsDescription) -> Result<(), RecorderError> {
        let path = format!("{base}/lights");
        self.rec
            .log_static(path.as_str(), &transform_of(&lights.body_from_pattern))
            .map_err(backend)?;
        let colour = wavelength_to_srgb(lights.wavelength_nm);
        let strips: Vec<Vec<[f32; 3]>> = lights
            .pattern
            .lasers
            .iter()
            .map(|l| {
                let length = lights.beam_length_m.min(self.options.max_beam_draw_m);
                vec![f32x3(&l.origin), f32x3(&l.at(length))]
            })
            .collect();
        self.rec
            .log_static(
                format!("{path}/beams"),
                &rerun::LineStrips3D::new(strips)
                    .with_colors([rerun::Color::from_rgb(colour[0], colour[1], colour[2])])
                    .with_radii([0.006_f32]),
            )
            .map_err(backend)?;
        let wing = lights.pattern.wing_lights(CrossingTolerance::default());
        let points: Vec<[f32; 3]> = wing.iter().map(|w| f32x3(&w.point)).collect();
        let colours: Vec<rerun::Color> = wing
            .iter()
            .map(|w| match w.kind {
                WingLightKind::Real => rerun::Color::from_rgb(255, 255, 255),
                WingLightKind::Virtual => rerun::Color::from_rgb(128, 128, 128),
            })
            .collect();
        self.rec
            .log_static(
                format!("{path}/wing_lights"),
                &rerun::Points3D::new(points)
                    .with_colors(colours)
                    .with_radii([0.01_f32]),
            )
            .map_err(backend)?;
        Ok(())
    }

    /// The grid around `points` (north, east, down): at the sea floor if known, else a depth
    /// reference under the deepest point.
    fn log_seabed(&self, grid: &PendingGrid, points: &[[f64; 3]]) -> Result<(), RecorderError> {
        let step = self.options.seabed_spacing_m.max(0.1);
        let n = points.len().max(1) as f64;
        let centre = [
            points.iter().map(|p| p[0]).sum::<f64>() / n,
            points.iter().map(|p| p[1]).sum::<f64>() / n,
        ];
        let spread = points
            .iter()
            .map(|p| (p[0] - centre[0]).abs().max((p[1] - centre[1]).abs()))
            .fold(0.0, f64::max);
        let half =
            (self.options.seabed_half_extent_m.max(spread + 2.0 * step) / step).ceil() * step;
        let (cx, cy) = (
            (centre[0] / step).round() * step,
            (centre[1] / step).round() * step,
        );
        let (depth, path, label) = if let Some(d) = grid.seabed_depth_m {
            (d, "world/seabed", format!("sea floor {d:.0} m"))
        } else {
            let deepest = points.iter().map(|p| p[2]).fold(0.0, f64::max);
            let d = deepest + self.options.depth_grid_below_m;
            (d, "world/depth_grid", format!("depth {d:.0} m"))
        };
        let k = (2.0 * half / step).round() as i64;
        let z = depth as f32;
        let (x0, x1, y0, y1) = (
            (cx - half) as f32,
            (cx + half) as f32,
            (cy - half) as f32,
            (cy + half) as f32,
        );
        let mut strips = Vec::new();
        for i in 0..=k {
            let c = i as f64 * step - half;
            strips.push(vec![[(cx + c) as f32, y0, z], [(cx + c) as f32, y1, z]]);
            strips.push(vec![[x0, (cy + c) as f32, z], [x1, (cy + c) as f32, z]]);
        }
        self.rec
            .log_static(
                path,
                &rerun::LineStrips3D::new(strips)
                    .with_colors([rerun::Color::from_rgb(90, 80, 60)])
                    .with_radii([0.01_f32]),
            )
            .map_err(backend)?;
        self.rec
            .log_static(
                format!("{path}/label"),
                &rerun::Points3D::new([[x0, y0, z]])
                    .with_labels([label])
                    .with_radii([0.05_f32]),
            )
            .map_err(backend)
    }

    /// The default layout: the 3D world (with the event log under it) beside the camera views
    /// and the plots, grouped by unit so that each plot has one scale; the time cursor follows
    /// the newest data (a finished file opens on its last moment).
    fn blueprint(scene: &SceneDescription) -> rerun::blueprint::Blueprint {
        use rerun::blueprint::components::{PanelState, PlayState};
        use rerun::blueprint::{
            Blueprint, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel, Spatial2DView,
            Spatial3DView, Tabs, TextLogView, TimePanel, TimeSeriesView, Vertical,
        };
        let cameras: Vec<ContainerLike> = scene
            .vehicles
            .iter()
            .flat_map(|v| {
                v.cameras.iter().map(move |c| {
                    let title = if c.name.starts_with(&v.name) {
                        c.name.clone()
                    } else {
                        format!("{} {}", v.name, c.name)
                    };
                    Spatial2DView::new(title)
                        .with_origin(format!("world/vehicles/{}/{}", v.name, c.name))
                        .into()
                })
            })
            .collect();
        let per_vehicle = |names: &[&str]| -> Vec<String> {
            scene
                .vehicles
                .iter()
                .flat_map(|v| {
                    names
                        .iter()
                        .map(move |n| format!("+ $origin/vehicles/{}/{n}", v.name))
                })
                .collect()
        };
        let metres = per_vehicle(&[
            "estimate_translation_error_m",
            "docking_lateral_error_m",
            "track_position_sigma_m",
            "formation_range_error_m",
        ]);
        let degrees = per_vehicle(&[
            "estimate_rotation_error_deg",
            "docking_heading_error_deg",
            "formation_bearing_error_deg",
        ]);
        let fins: Vec<String> = scene
            .vehicles
            .iter()
            .flat_map(|v| {
                [
                    format!("+ $origin/{}/commands/**", v.name),
                    format!("- $origin/{}/commands/propeller_rpm", v.name),
                ]
            })
            .collect();
        let plots = Tabs::new([
            TimeSeriesView::new("errors [m]")
                .with_origin("plots")
                .with_contents(metres)
                .into(),
            TimeSeriesView::new("errors [°]")
                .with_origin("plots")
                .with_contents(degrees)
                .into(),
            TimeSeriesView::new("fin commands [°]")
                .with_origin("plots")
                .with_contents(fins)
                .into(),
            TimeSeriesView::new("all plots").with_origin("plots").into(),
        ]);
        let left = Vertical::new([
            Spatial3DView::new("world").with_origin("world").into(),
            TextLogView::new("events").with_origin("events").into(),
        ])
        .with_row_shares([0.8, 0.2]);
        let right = Vertical::new([Tabs::new(cameras).into(), plots.into()]);
        Blueprint::new(Horizontal::new([left.into(), right.into()]).with_column_shares([0.5, 0.5]))
            .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
            .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
            .with_time_panel(
                TimePanel::new()
                    .with_timeline(SIM_TIMELINE)
                    .with_play_state(PlayState::Following),
            )
    }

    fn log_trajectory(
        &self,
        name: &str,
        kind: &str,
        points: &[[f32; 3]],
        colour: [u8; 3],
    ) -> Result<(), RecorderError> {
        if points.len() < 2 {
            return Ok(());
        }
        let max = self.options.trajectory_max_points.max(2);
        let stride = points.len().div_ceil(max);
        let mut strip: Vec<[f32; 3]> = points.iter().step_by(stride).copied().collect();
        if let Some(last) = points.last()
            && strip.last() != Some(last)
        {
            strip.push(*last);
        }
        self.rec
            .log(
                format!("world/trajectories/{name}/{kind}"),
                &rerun::LineStrips3D::new([strip])
                    .with_colors([rerun::Color::from_rgb(colour[0], colour[1], colour[2])])
                    .with_radii([0.02_f32]),
            )
            .map_err(backend)
    }
}

/// A window read out of a `full` = (width, height) frame at `offset`, downscaled by `factor`
/// and placed on a dark frame of the full frame's downscaled size (the viewer's pinhole is the
/// full frame's); `None` when `image` is already the full frame at factor 1. Only the window is
/// downscaled, so a region-of-interest readout also makes recording cheap.
fn place(image: &RgbImage, offset: (u32, u32), full: (u32, u32), factor: u32) -> Option<RgbImage> {
    let f = factor.max(1);
    let whole = offset == (0, 0) && image.dimensions() == full;
    if whole {
        return downscale(image, f);
    }
    let small = downscale(image, f);
    let window = small.as_ref().unwrap_or(image);
    let mut canvas = RgbImage::new((full.0 / f).max(1), (full.1 / f).max(1));
    image::imageops::replace(
        &mut canvas,
        window,
        i64::from(offset.0 / f),
        i64::from(offset.1 / f),
    );
    Some(canvas)
}

/// The image downscaled by `factor`, each output pixel the rounded mean of a `factor` × `factor`
/// block (a remainder of fewer than `factor` columns or rows is dropped), or `None` when the factor
/// is 1. Written by hand: on the raw bytes with integer sums it is several times cheaper than
/// `image::imageops::thumbnail`'s generic per-pixel path (measured by benches/recording_cost.rs),
/// and recording must stay a small share of the loop.
fn downscale(image: &RgbImage, factor: u32) -> Option<RgbImage> {
    if factor <= 1 {
        return None;
    }
    let f = factor as usize;
    let (w, h) = (image.width() as usize / f, image.height() as usize / f);
    if w == 0 || h == 0 {
        return Some(image::imageops::thumbnail(
            image,
            (image.width() / factor).max(1),
            (image.height() / factor).max(1),
        ));
    }
    let src = image.as_raw();
    let stride = image.width() as usize * 3;
    let area = (f * f) as u32;
    let mut out = vec![0_u8; w * h * 3];
    // Column sums of `f` rows (a straight loop the compiler vectorises), then sums of `f`
    // neighbouring pixels in that row of sums.
    let mut acc = vec![0_u32; stride];
    for (oy, out_row) in out.chunks_exact_mut(w * 3).enumerate() {
        acc.fill(0);
        for row in src[oy * f * stride..(oy * f + f) * stride].chunks_exact(stride) {
            for (a, &v) in acc.iter_mut().zip(row) {
                *a += u32::from(v);
            }
        }
        for (o, block) in out_row.chunks_exact_mut(3).zip(acc.chunks_exact(3 * f)) {
            let mut sum = [0_u32; 3];
            for px in block.chunks_exact(3) {
                sum[0] += px[0];
                sum[1] += px[1];
                sum[2] += px[2];
            }
            for (o, s) in o.iter_mut().zip(sum) {
                *o = ((s + area / 2) / area) as u8;
            }
        }
    }
    RgbImage::from_raw(w as u32, h as u32, out)
}

/// OpenCV pixel (centre of the top-left pixel at 0,0) to rerun image coordinates (its corner at
/// 0,0), scaled.
fn to_view(p: &Point2<f64>, scale: f64) -> [f32; 2] {
    [((p.x + 0.5) / scale) as f32, ((p.y + 0.5) / scale) as f32]
}

impl Recorder for RerunRecorder {
    fn scene(&mut self, scene: &SceneDescription) -> Result<(), RecorderError> {
        Self::blueprint(scene)
            .send(
                &self.rec,
                rerun::blueprint::BlueprintActivation {
                    make_active: true,
                    make_default: true,
                },
            )
            .map_err(backend)?;
        self.rec
            .log_static("world", &rerun::ViewCoordinates::FRD())
            .map_err(backend)?;
        self.pending_grid = Some(PendingGrid {
            seabed_depth_m: scene.seabed_depth_m,
            anchors: scene
                .station
                .iter()
                .map(|st| {
                    let t = st.world_from_station.translation.vector;
                    [t.x, t.y, t.z]
                })
                .collect(),
        });
        let scale = f64::from(self.options.image_downscale);
        for v in &scene.vehicles {
            let base = format!("world/vehicles/{}", v.name);
            let half = [
                (v.hull.length_m / 2.0) as f32,
                (v.hull.diameter_m / 2.0) as f32,
                (v.hull.diameter_m / 2.0) as f32,
            ];
            self.rec
                .log_static(
                    format!("{base}/hull"),
                    &rerun::Ellipsoids3D::from_half_sizes([half])
                        .with_colors([rerun::Color::from_rgb(230, 190, 40)])
                        .with_fill_mode(rerun::FillMode::Solid),
                )
                .map_err(backend)?;
            if let Some(lights) = &v.lights {
                self.log_lights(&base, lights)?;
            }
            for c in &v.cameras {
                let path = format!("{base}/{}", c.name);
                self.rec
                    .log_static(path.as_str(), &transform_of(&c.body_from_camera))
                    .map_err(backend)?;
                let k = c.camera.intrinsics;
                let (w, h) = (
                    (k.width / self.options.image_downscale).max(1),
                    (k.height / self.options.image_downscale).max(1),
                );
                let pinhole = rerun::Pinhole::from_focal_length_and_resolution(
                    [(k.fx / scale) as f32, (k.fy / scale) as f32],
                    [w as f32, h as f32],
                )
                .with_principal_point([
                    ((k.cx + 0.5) / scale) as f32,
                    ((k.cy + 0.5) / scale) as f32,
                ])
                .with_image_plane_distance(1.0_f32);
                self.rec
                    .log_static(path.as_str(), &pinhole)
                    .map_err(backend)?;
                self.camera_sizes
                    .insert((v.name.clone(), c.name.clone()), (k.width, k.height));
            }
        }
        if let Some(st) = &scene.station {
            let base = "world/station";
            self.rec
                .log_static(base, &transform_of(&st.world_from_station))
                .map_err(backend)?;
            // The funnel as rings from the mouth (radius R at x = 0) to the throat (R/4 at x = L).
            let mut strips = Vec::new();
            for ring in 0..=4 {
                let f = f64::from(ring) / 4.0;
                let x = f * st.length_m;
                let r = st.mouth_radius_m * (1.0 - 0.75 * f);
                let strip: Vec<[f32; 3]> = (0..=32)
                    .map(|i| {
                        let a = f64::from(i) / 32.0 * std::f64::consts::TAU;
                        [x as f32, (r * a.cos()) as f32, (r * a.sin()) as f32]
                    })
                    .collect();
                strips.push(strip);
            }
            self.rec
                .log_static(
                    format!("{base}/funnel"),
                    &rerun::LineStrips3D::new(strips)
                        .with_colors([rerun::Color::from_rgb(200, 200, 200)]),
                )
                .map_err(backend)?;
            if let Some(lights) = &st.lights {
                self.log_lights(base, lights)?;
            }
        }
        Ok(())
    }

    fn vehicles(&mut self, t: f64, samples: &[VehicleSample<'_>]) -> Result<(), RecorderError> {
        self.set_time(t);
        if let Some(grid) = self.pending_grid.take() {
            let mut points = grid.anchors.clone();
            points.extend(samples.iter().map(|s| {
                let p = s.world_from_body.translation.vector;
                [p.x, p.y, p.z]
            }));
            self.log_seabed(&grid, &points)?;
        }
        for s in samples {
            self.rec
                .log(
                    format!("world/vehicles/{}", s.name),
                    &transform_of(&s.world_from_body),
                )
                .map_err(backend)?;
            for (name, value) in s.commands {
                self.rec
                    .log(
                        format!("plots/{}/commands/{name}", s.name),
                        &rerun::Scalars::single(*value),
                    )
                    .map_err(backend)?;
            }
            let track = self.tracks.entry(s.name.to_string()).or_default();
            let p = s.world_from_body.translation.vector;
            track.truth.push([p.x as f32, p.y as f32, p.z as f32]);
            if let Some(est) = &s.estimated_world_from_body {
                let e = est.translation.vector;
                track.estimate.push([e.x as f32, e.y as f32, e.z as f32]);
            }
            let due = track
                .last_logged_t
                .is_none_or(|last| t - last >= self.options.trajectory_interval_s);
            if due {
                track.last_logged_t = Some(t);
                let (truth, estimate) = (track.truth.clone(), track.estimate.clone());
                self.log_trajectory(s.name, "truth", &truth, [240, 240, 240])?;
                self.log_trajectory(s.name, "onboard", &estimate, [255, 120, 40])?;
            }
        }
        Ok(())
    }

    fn camera(&mut self, t: f64, sample: &CameraSample<'_>) -> Result<(), RecorderError> {
        self.set_time(t);
        let key = (sample.vehicle.to_string(), sample.camera.to_string());
        let Some(&(full_w, full_h)) = self.camera_sizes.get(&key) else {
            return Err(RecorderError::Protocol {
                message: format!(
                    "camera `{}` of `{}` is not in the scene",
                    sample.camera, sample.vehicle
                ),
            });
        };
        if self.options.image_interval_s > 0.0 {
            // Half a physics step of slack, so an interval equal to the camera period keeps all.
            let due = self
                .last_image_t
                .get(&key)
                .is_none_or(|last| t - last >= self.options.image_interval_s * (1.0 - 1e-6));
            if !due {
                return Ok(());
            }
            self.last_image_t.insert(key, t);
        }
        let small = place(
            sample.image,
            sample.offset,
            (full_w, full_h),
            self.options.image_downscale,
        );
        let image = small.as_ref().unwrap_or(sample.image);
        // The effective scale from full-resolution pixels to the logged image.
        let scale = f64::from(full_w) / f64::from(image.width());
        let base = format!("world/vehicles/{}/{}/image", sample.vehicle, sample.camera);
        let (w, h) = image.dimensions();
        match self.options.image_encoding {
            ImageEncoding::Raw => {
                let raw = small.unwrap_or_else(|| sample.image.clone()).into_raw();
                self.rec
                    .log(base.as_str(), &rerun::Image::from_rgb24(raw, [w, h]))
                    .map_err(backend)?;
            }
            ImageEncoding::Jpeg { quality } => {
                let mut jpeg = Vec::with_capacity((w * h) as usize / 4);
                image::codecs::jpeg::JpegEncoder::new_with_quality(
                    &mut jpeg,
                    quality.clamp(1, 100),
                )
                .encode_image(image)
                .map_err(backend)?;
                self.rec
                    .log(
                        base.as_str(),
                        &rerun::EncodedImage::new(jpeg)
                            .with_media_type(rerun::components::MediaType::JPEG),
                    )
                    .map_err(backend)?;
            }
        }
        let overlay = format!("{base}/overlay");
        match &sample.detection {
            None => {
                self.rec
                    .log(overlay.as_str(), &rerun::Clear::recursive())
                    .map_err(backend)?;
            }
            Some(d) => {
                let segs = |s: &[[Point2<f64>; 2]]| -> Vec<Vec<[f32; 2]>> {
                    s.iter()
                        .map(|[a, b]| vec![to_view(a, scale), to_view(b, scale)])
                        .collect()
                };
                let pts = |p: &[Point2<f64>]| -> Vec<[f32; 2]> {
                    p.iter().map(|q| to_view(q, scale)).collect()
                };
                self.rec
                    .log(
                        format!("{overlay}/detected_lines"),
                        &rerun::LineStrips2D::new(segs(&d.lines))
                            .with_colors([rerun::Color::from_rgb(0, 255, 0)]),
                    )
                    .map_err(backend)?;
                self.rec
                    .log(
                        format!("{overlay}/reprojected"),
                        &rerun::LineStrips2D::new(segs(&d.reprojected_beams))
                            .with_colors([rerun::Color::from_rgb(255, 0, 255)]),
                    )
                    .map_err(backend)?;
                self.rec
                    .log(
                        format!("{overlay}/crossings"),
                        &rerun::Points2D::new(pts(&d.crossings))
                            .with_colors([rerun::Color::from_rgb(255, 255, 0)]),
                    )
                    .map_err(backend)?;
                self.rec
                    .log(
                        format!("{overlay}/wing_lights"),
                        &rerun::Points2D::new(pts(&d.wing_lights))
                            .with_colors([rerun::Color::from_rgb(255, 0, 0)])
                            .with_radii([3.0_f32]),
                    )
                    .map_err(backend)?;
            }
        }
        Ok(())
    }

    fn scalar(&mut self, t: f64, path: &str, value: f64) -> Result<(), RecorderError> {
        self.set_time(t);
        self.rec
            .log(format!("plots/{path}"), &rerun::Scalars::single(value))
            .map_err(backend)
    }

    fn event(
        &mut self,
        t: f64,
        source: &str,
        kind: EventKind,
        message: &str,
    ) -> Result<(), RecorderError> {
        self.set_time(t);
        let level = if kind.is_warning() {
            rerun::TextLogLevel::WARN
        } else {
            rerun::TextLogLevel::INFO
        };
        let text = if message.is_empty() {
            format!("[{source}] {}", kind.name())
        } else {
            format!("[{source}] {}: {message}", kind.name())
        };
        self.rec
            .log("events", &rerun::TextLog::new(text).with_level(level))
            .map_err(backend)
    }

    fn flush(&mut self) -> Result<(), RecorderError> {
        self.rec.flush_blocking().map_err(backend)
    }
}

impl Drop for RerunRecorder {
    fn drop(&mut self) {
        // Best effort: a recording stopped by an error or a signal still ends complete.
        let _ = self.rec.flush_blocking();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A readout window lands on the dark full frame at its offset, downscaled with it.
    #[test]
    fn a_window_is_placed_where_it_was_read_out() {
        let window = RgbImage::from_pixel(8, 8, image::Rgb([200, 100, 50]));
        let small = place(&window, (8, 4), (32, 16), 4).unwrap();
        assert_eq!(small.dimensions(), (8, 4));
        for y in 0..4 {
            for x in 0..8 {
                let inside = (2..4).contains(&x) && (1..3).contains(&y);
                let want = if inside { [200, 100, 50] } else { [0, 0, 0] };
                assert_eq!(small.get_pixel(x, y).0, want, "({x}, {y})");
            }
        }
        let full = RgbImage::new(32, 16);
        assert!(place(&full, (0, 0), (32, 16), 1).is_none());
    }

    /// Downscaling by 4 averages each 4×4 block: a picture of 4×4 blocks of constant colour
    /// becomes one pixel per block with that colour; factor 1 leaves the image as it is; a block
    /// of 0s and 255s averages to the rounded mean; an image smaller than the factor gives 1×1.
    #[test]
    fn downscale_averages_blocks() {
        let colour = |bx: u32, by: u32| image::Rgb([(bx * 40) as u8, (by * 60) as u8, 200]);
        let big = RgbImage::from_fn(16, 8, |x, y| colour(x / 4, y / 4));
        let small = downscale(&big, 4).unwrap_or_else(|| big.clone());
        assert_eq!(small.dimensions(), (4, 2));
        for (x, y, p) in small.enumerate_pixels() {
            assert_eq!(*p, colour(x, y), "({x}, {y})");
        }
        assert!(downscale(&big, 1).is_none());
        // 6 of 16 pixels at 255: mean 95.6 → 96 (rounded, not truncated).
        let mixed = RgbImage::from_fn(4, 4, |x, y| {
            let v = if y * 4 + x < 6 { 255 } else { 0 };
            image::Rgb([v, 0, 255 - v])
        });
        let one = downscale(&mixed, 4).unwrap();
        assert_eq!(one.dimensions(), (1, 1));
        assert_eq!(one.get_pixel(0, 0).0, [96, 0, 159]);
        assert_eq!(downscale(&mixed, 8).unwrap().dimensions(), (1, 1));
    }
}
