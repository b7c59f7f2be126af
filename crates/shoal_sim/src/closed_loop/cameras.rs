//! The cameras: which frames are due (and which of them the world drops), the region-of-interest
//! readout predicted from the vehicle's own tracks, the scene each camera sees (truth: the
//! station's and other vehicles' lights and hulls), rendering with `shoal_optics` and estimating
//! with `shoal_vision` (the VIOVG pipeline, default mode) in parallel, and booking each frame:
//! the recorder's overlay and error scalars, the statistics, and the estimates queued for the
//! filters after the camera's latency.

use std::time::Instant;

use nalgebra::{Point2, Translation3, UnitQuaternion};
use rayon::prelude::*;
use shoal_control::{PoseMeasurement, TrackState};
use shoal_math::{Camera, PatternGeometry, Pose, WindowMargins};
use shoal_optics::{HullSilhouette, RenderOptions, Roi, Scene};
use shoal_vision::precise::PreciseParams;
use shoal_vision::{Estimate, Target};
use shoal_world::world::{Lights, VehicleCamera};

use super::brain::{Kind, Pending, Watched};
use super::{Sim, SimError, mix};
use crate::recorder::{CameraSample, DetectionOverlay, Recorder};

/// Region-of-interest readout: tracks older than this read the full frame, s.
const ROI_MAX_STALENESS_S: f64 = 0.5;
/// The window covers the beams out to this multiple of the farthest wing-light's distance.
const ROI_BEAM_REACH: f64 = 1.5;
/// Margins of the window (fixed, a fraction of its size), and how it is refused: windows no
/// wider or taller than 16 px, or larger than 60 % of the frame, are read in full.
const ROI_MARGINS: WindowMargins = WindowMargins {
    fixed_px: 48.0,
    fraction: 0.25,
    min_side_px: 16.0,
    max_area_fraction: 0.6,
};
/// The window is also padded by this many position σ of the track.
const ROI_SIGMAS: f64 = 3.0;
/// Points this close to the lens (or behind it) mean: read the full frame, m.
const ROI_NEAR_M: f64 = 0.2;

/// Floor of the estimate's uncertainty handed to the filter: σ of each rotation-vector component
/// (rad) and of each translation component (a fraction of the range, with a minimum in m).
const ROTATION_SIGMA_FLOOR: f64 = 0.5 * std::f64::consts::PI / 180.0;
const TRANSLATION_SIGMA_FRACTION: f64 = 0.002;
const TRANSLATION_SIGMA_MIN: f64 = 0.005;

/// The estimator's verdict on one watched target in one frame.
struct WatchResult {
    /// Index of the watch in the vehicle's brain.
    watch: usize,
    estimate: Option<Estimate>,
    /// The true `camera_from_pattern` (recorder only).
    truth: Pose,
}

/// What one camera produced on one step.
pub(super) struct FrameResult {
    vehicle: usize,
    image: image::RgbImage,
    /// The region read out (`None`: the full frame).
    roi: Option<Roi>,
    results: Vec<WatchResult>,
    render_s: f64,
    estimate_s: f64,
}

/// One camera frame to render and estimate (built sequentially, run in parallel).
struct FrameJob<'w> {
    vehicle: usize,
    scene: Scene,
    camera: &'w VehicleCamera,
    /// Per watch: the watch index, the estimator's target and the truth.
    targets: Vec<(usize, Target, Pose)>,
    seed: u64,
    roi: Option<Roi>,
}

impl FrameJob<'_> {
    /// Render the frame (the window only, if any) and estimate every target in it.
    fn run(self) -> FrameResult {
        let camera = self.camera;
        let t0 = Instant::now();
        let image = match self.roi {
            Some(r) => shoal_optics::render_roi(
                &self.scene,
                &camera.camera,
                &camera.sensor,
                self.seed,
                r,
                &RenderOptions::default(),
            ),
            None => shoal_optics::render(&self.scene, &camera.camera, &camera.sensor, self.seed),
        };
        let t1 = Instant::now();
        let params = match self.roi {
            Some(r) => PreciseParams::default().for_window(camera.camera.height(), r.height),
            None => PreciseParams::default(),
        };
        let results = self
            .targets
            .iter()
            .map(|(wi, tg, truth)| WatchResult {
                watch: *wi,
                estimate: shoal_vision::precise::estimate_with(&image, tg, &params).ok(),
                truth: *truth,
            })
            .collect();
        let t2 = Instant::now();
        FrameResult {
            vehicle: self.vehicle,
            image,
            roi: self.roi,
            results,
            render_s: (t1 - t0).as_secs_f64(),
            estimate_s: (t2 - t1).as_secs_f64(),
        }
    }
}

/// The estimator's covariance plus a floor. Workaround: shoal_vision's default-mode covariance
/// is overconfident in rotation (at 10 m it gives σ ≈ 0.02° about one axis while frame-to-frame
/// scatter is ≈ 0.3°), so the filter's χ² gate rejected every second frame as an outlier.
fn floored_covariance(
    covariance: Option<&nalgebra::Matrix6<f64>>,
    camera_from_pattern: &Pose,
) -> nalgebra::Matrix6<f64> {
    let range = camera_from_pattern.translation.vector.norm();
    let t = (TRANSLATION_SIGMA_FRACTION * range).max(TRANSLATION_SIGMA_MIN);
    let r = ROTATION_SIGMA_FLOOR;
    let floor = nalgebra::Matrix6::from_diagonal(&nalgebra::Vector6::new(
        r * r,
        r * r,
        r * r,
        t * t,
        t * t,
        t * t,
    ));
    covariance.copied().unwrap_or_else(nalgebra::Matrix6::zeros) + floor
}

/// Reprojected beams of an estimated pattern (overlay), pixels.
fn reprojected_beams(
    camera: &Camera,
    camera_from_pattern: &Pose,
    pattern: &PatternGeometry,
    length_m: f64,
) -> Vec<[Point2<f64>; 2]> {
    let mut out = Vec::new();
    for ray in &pattern.lasers {
        let a = camera_from_pattern * ray.origin;
        let b = camera_from_pattern * (ray.origin + ray.direction.into_inner() * length_m);
        // Clip to 5 cm in front of the lens.
        let (a, b) = match (a.z > 0.05, b.z > 0.05) {
            (true, true) => (a, b),
            (true, false) => (a, a + (b - a) * ((a.z - 0.05) / (a.z - b.z))),
            (false, true) => (b + (a - b) * ((b.z - 0.05) / (b.z - a.z)), b),
            (false, false) => continue,
        };
        if let (Some(pa), Some(pb)) = (camera.project(&a), camera.project(&b)) {
            out.push([pa, pb]);
        }
    }
    out
}

impl<'w> Sim<'w> {
    /// Render and estimate every camera due at this step (in parallel), in vehicle order.
    pub(super) fn take_frames(&mut self, t: f64) -> Result<Vec<FrameResult>, SimError> {
        let mut jobs = Vec::new();
        for k in 0..self.vehicles.len() {
            if let Some(job) = self.frame_job(k, t)? {
                jobs.push(job);
            }
        }
        Ok(jobs.into_par_iter().map(FrameJob::run).collect())
    }

    /// The frame of vehicle `k`'s camera at this step, if one is due and not dropped: the scene
    /// it sees (truth), the readout window and the estimator's targets.
    fn frame_job(&mut self, k: usize, t: f64) -> Result<Option<FrameJob<'w>>, SimError> {
        let world = self.world;
        let Some(every) = self.vehicles[k].frame_every else {
            return Ok(None);
        };
        if !self.step.is_multiple_of(every) {
            return Ok(None);
        }
        let Some(camera) = &world.vehicles[k].camera else {
            return Ok(None);
        };
        // One draw per frame, taken or not, so the drop sequence is fixed by the seed.
        let draw: f64 = rand::RngExt::random(&mut self.vehicles[k].drop_rng);
        if draw < world.disturbances.frame_drop_probability {
            let sv = &mut self.vehicles[k];
            sv.frame_count += 1;
            sv.dropped_frames += 1;
            return Ok(None);
        }
        let world_from_camera = self.world_from_body(k)? * camera.body_from_camera;
        let camera_from_world = world_from_camera.inverse();
        let scene = self.scene_seen(k, t, &camera_from_world)?;
        let roi = self.readout_roi(k, camera);
        let roi_camera = roi.and_then(|r| {
            camera
                .camera
                .window(shoal_math::PixelWindow {
                    x0: r.x0,
                    y0: r.y0,
                    width: r.width,
                    height: r.height,
                })
                .ok()
        });
        let roi = roi.filter(|_| roi_camera.is_some());
        let est_camera = roi_camera.unwrap_or(camera.camera);
        let mut targets = Vec::new();
        if let Some(brain) = &self.vehicles[k].brain {
            for (wi, w) in brain.watches.iter().enumerate() {
                if let Some((world_from_carrier, l)) = self.watched_lights(w.target)? {
                    let mut tgt = Target::new(
                        est_camera,
                        l.pattern.geometry.clone(),
                        l.pattern.wavelength_nm,
                    );
                    tgt.spectral = camera.sensor.response;
                    let truth = camera_from_world * world_from_carrier * l.carrier_from_pattern;
                    targets.push((wi, tgt, truth));
                }
            }
        }
        let seed = mix(
            world.simulation.seed,
            2 + k as u64,
            self.vehicles[k].frame_count,
        );
        Ok(Some(FrameJob {
            vehicle: k,
            scene,
            camera,
            targets,
            seed,
            roi,
        }))
    }

    /// What vehicle `k`'s camera sees at `t` (truth): the water as the disturbances make it, the
    /// enabled lights of the stations and the other vehicles (none while occluded), and the
    /// other vehicles' hulls.
    fn scene_seen(&self, k: usize, t: f64, camera_from_world: &Pose) -> Result<Scene, SimError> {
        let world = self.world;
        let camera_from_world = *camera_from_world;
        let occluded = world.disturbances.occluded(k, t);
        let mut scene = Scene {
            water: world.disturbances.water_at(&world.water, t),
            patterns: Vec::new(),
            hulls: Vec::new(),
        };
        if !occluded {
            for s in &world.stations {
                if let Some(l) = s.lights.as_ref().filter(|l| l.enabled) {
                    scene.patterns.push((
                        l.pattern.clone(),
                        camera_from_world * s.world_from_station * l.carrier_from_pattern,
                    ));
                }
            }
        }
        for (j, other) in world.vehicles.iter().enumerate() {
            if j == k {
                continue;
            }
            let world_from_other = self.world_from_body(j)?;
            if !occluded && let Some(l) = other.lights.as_ref().filter(|l| l.enabled) {
                scene.patterns.push((
                    l.pattern.clone(),
                    camera_from_world * world_from_other * l.carrier_from_pattern,
                ));
            }
            let h = other.vehicle.hull;
            let hull = HullSilhouette::new(h.length / 2.0, h.diameter / 2.0, 0.3).map_err(|e| {
                SimError::Setup {
                    world: world.path.display().to_string(),
                    message: format!("vehicle `{}`: hull: {e}", other.name),
                }
            })?;
            scene.hulls.push((
                hull,
                camera_from_world
                    * world_from_other
                    * Pose::from_parts(
                        Translation3::new(h.center_x, 0.0, 0.0),
                        UnitQuaternion::identity(),
                    ),
            ));
        }
        Ok(scene)
    }

    /// The pose of what a watch looks at, and its pattern (truth: for rendering and metrics).
    fn watched_lights(&self, target: Watched) -> Result<Option<(Pose, &'w Lights)>, SimError> {
        let Some(lights) = self.lights_of(target) else {
            return Ok(None);
        };
        let world_from_carrier = match target {
            Watched::Station(s) => self.world.stations[s].world_from_station,
            Watched::Vehicle(j) => self.world_from_body(j)?,
        };
        Ok(Some((world_from_carrier, lights)))
    }

    /// Where to read the camera of vehicle `k` out: a window around every watched pattern as the
    /// vehicle's own tracks predict it (its filters and its navigation — never truth), or `None`
    /// for the full frame (no fresh track of every target, the last window missed, or the
    /// window would cover most of the frame). Machine-vision cameras offer such a readout; the
    /// estimator falls back to full frames to acquire.
    fn readout_roi(&self, k: usize, camera: &VehicleCamera) -> Option<Roi> {
        let sv = &self.vehicles[k];
        if !self.world.simulation.roi_readout || sv.roi_fallback {
            return None;
        }
        let b = sv.brain.as_ref()?;
        let nav = b.last_nav.as_ref()?;
        if b.watches.is_empty() {
            return None;
        }
        let cam = &camera.camera;
        let (mut x0, mut y0, mut x1, mut y1) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        let mut pad: f64 = 0.0;
        for w in &b.watches {
            let tr = w.track.as_ref()?;
            if tr.state != TrackState::Tracking || tr.staleness > ROI_MAX_STALENESS_S {
                return None;
            }
            // Only the pattern's design and mount are read here, not where the target is.
            let lights = self.lights_of(w.target)?;
            let body_from_target = Pose::from_parts(
                Translation3::from(tr.position_body),
                nav.attitude.inverse() * tr.nav_from_target,
            );
            let camera_from_pattern =
                camera.body_from_camera.inverse() * body_from_target * lights.carrier_from_pattern;
            let mut z_min = f64::INFINITY;
            for p in lights.pattern.geometry.outline_points(ROI_BEAM_REACH) {
                let q = camera_from_pattern * p;
                if q.z < ROI_NEAR_M {
                    return None;
                }
                z_min = z_min.min(q.z);
                let px = cam.project(&q)?;
                x0 = x0.min(px.x);
                y0 = y0.min(px.y);
                x1 = x1.max(px.x);
                y1 = y1.max(px.y);
            }
            pad = pad.max(ROI_SIGMAS * tr.position_sigma * cam.intrinsics.fx / z_min);
        }
        let w = cam.window_around(Point2::new(x0, y0), Point2::new(x1, y1), pad, &ROI_MARGINS)?;
        Some(Roi {
            x0: w.x0,
            y0: w.y0,
            width: w.width,
            height: w.height,
        })
    }

    /// Book one camera frame: recorder, statistics, estimates into the filters' queues.
    pub(super) fn book_frame(
        &mut self,
        t: f64,
        f: FrameResult,
        recorder: &mut dyn Recorder,
    ) -> Result<(), SimError> {
        let k = f.vehicle;
        self.timing.render_s += f.render_s;
        self.timing.estimate_s += f.estimate_s;
        self.vehicles[k].frame_count += 1;
        let v = &self.world.vehicles[k];
        let Some(camera) = &v.camera else {
            return Ok(());
        };
        if recorder.wants_images() {
            recorder.camera(
                t,
                &CameraSample {
                    vehicle: &v.name,
                    camera: &camera.name,
                    image: &f.image,
                    offset: f.roi.map_or((0, 0), |r| (r.x0, r.y0)),
                    detection: self.overlay(k, &camera.camera, &f),
                },
            )?;
        }
        self.record_estimate_errors(t, k, &f, recorder)?;
        let far = match self.vehicles[k].brain.as_ref().map(|b| &b.kind) {
            Some(Kind::Docking(d)) => {
                let (nose, _) = self.nose_in_station(k, d.station)?;
                let mouth_x = self.stations[d.station].1.mouth_x();
                nose.x - mouth_x > d.blind_distance
            }
            _ => false,
        };
        let latency = camera.latency_s;
        let missed = f.results.iter().any(|r| r.estimate.is_none());
        self.vehicles[k].roi_fallback = f.roi.is_some() && missed;
        if f.roi.is_some() {
            self.timing.roi_frames += 1;
        }
        self.timing.frames += 1;
        let Some(b) = self.vehicles[k].brain.as_mut() else {
            return Ok(());
        };
        let mut any = false;
        for r in f.results {
            let w = &mut b.watches[r.watch];
            w.frames += 1;
            if let Some(e) = r.estimate {
                any = true;
                w.detections += 1;
                w.detected(t);
                w.pending.push(Pending {
                    available_at: t + latency,
                    measurement: PoseMeasurement {
                        stamp: t,
                        camera_from_pattern: e.camera_from_pattern,
                        covariance: Some(floored_covariance(
                            e.covariance.as_ref(),
                            &e.camera_from_pattern,
                        )),
                    },
                });
            }
        }
        if let Kind::Docking(d) = &mut b.kind {
            d.frames_far += u32::from(far);
            d.detections_far += u32::from(far && any);
        }
        Ok(())
    }

    /// The detections of a frame drawn over it (full-frame pixels): lines, wing lights and the
    /// beams reprojected from each estimated pose; `None` without a pose.
    fn overlay(&self, k: usize, camera: &Camera, f: &FrameResult) -> Option<DetectionOverlay> {
        // Window coordinates to full-frame pixels.
        let (ox, oy) = f
            .roi
            .map_or((0.0, 0.0), |r| (f64::from(r.x0), f64::from(r.y0)));
        let shift = |p: Point2<f64>| Point2::new(p.x + ox, p.y + oy);
        let b = self.vehicles[k].brain.as_ref()?;
        let mut overlay: Option<DetectionOverlay> = None;
        for r in &f.results {
            let Some(e) = &r.estimate else { continue };
            let o = overlay.get_or_insert_with(|| DetectionOverlay {
                lines: Vec::new(),
                crossings: Vec::new(),
                wing_lights: Vec::new(),
                reprojected_beams: Vec::new(),
            });
            o.lines
                .extend(e.lines.iter().map(|l| [shift(l.a), shift(l.b)]));
            o.crossings
                .extend(e.wing_lights_px.iter().map(|p| shift(*p)));
            o.wing_lights
                .extend(e.wing_lights_px.iter().map(|p| shift(*p)));
            if let Some(l) = self.lights_of(b.watches[r.watch].target) {
                let range = e.camera_from_pattern.translation.vector.norm();
                o.reprojected_beams.extend(reprojected_beams(
                    camera,
                    &e.camera_from_pattern,
                    &l.pattern.geometry,
                    (2.0 * range).clamp(0.5, 5.0),
                ));
            }
        }
        overlay
    }

    /// The estimates' errors against truth (recorder only): translation, rotation, reprojection.
    fn record_estimate_errors(
        &self,
        t: f64,
        k: usize,
        f: &FrameResult,
        recorder: &mut dyn Recorder,
    ) -> Result<(), SimError> {
        let name = &self.world.vehicles[k].name;
        let several = f.results.len() > 1;
        for r in &f.results {
            let suffix = match (&self.vehicles[k].brain, several) {
                (Some(b), true) => format!("_{}", self.watched_name(b.watches[r.watch].target)),
                _ => String::new(),
            };
            if let Some(e) = &r.estimate {
                let truth = &r.truth;
                let dt = e.camera_from_pattern.translation.vector - truth.translation.vector;
                recorder.scalar(
                    t,
                    &format!("vehicles/{name}/estimate_translation_error_m{suffix}"),
                    dt.norm(),
                )?;
                recorder.scalar(
                    t,
                    &format!("vehicles/{name}/estimate_rotation_error_deg{suffix}"),
                    e.camera_from_pattern
                        .rotation
                        .angle_to(&truth.rotation)
                        .to_degrees(),
                )?;
                recorder.scalar(
                    t,
                    &format!("vehicles/{name}/reprojection_rms_px{suffix}"),
                    e.reprojection_rms_px,
                )?;
            }
        }
        Ok(())
    }
}
