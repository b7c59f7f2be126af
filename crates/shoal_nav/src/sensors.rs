//! The navigation sensors of one vehicle, each a pure function of the physics truth, the time
//! and its own seeded noise stream: AHRS, DVL (bottom and water track), depth, gyros,
//! accelerometers and USBL fixes (the sensor classes of Paull et al. 2014, *IEEE J. Oceanic
//! Eng.* 39(1)). Each sensor samples at its own rate and holds its reading between samples, so
//! the noise does not depend on how often the caller steps. Biases and scale factors are drawn
//! once per run from the sensor's own stream; adding a sensor leaves the others' noise as it was.

use std::collections::VecDeque;

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand::rngs::Xoshiro256PlusPlus;
use rand_distr::{Distribution, StandardNormal};
use shoal_math::angle::wrap_pi;
use shoal_math::pose::{euler_from_rotation, rotation_from_euler};

use crate::params::{
    AhrsParams, DepthParams, DvlParams, GyroParams, ImuParams, InitialError, NavParams,
    STANDARD_GRAVITY_MPS2, UsblParams,
};

/// The physics truth of one vehicle at one instant: the only input of the sensors stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthSample {
    /// Pose, world (NED) from body (FRD).
    pub world_from_body: Isometry3<f64>,
    /// Velocity over ground in the body frame, m/s.
    pub velocity_body: Vector3<f64>,
    /// Velocity through the water in the body frame, m/s.
    pub water_velocity_body: Vector3<f64>,
    /// Angular rates in the body frame `[p, q, r]`, rad/s.
    pub angular_velocity_body: Vector3<f64>,
    /// Acceleration of the body origin relative to the (inertial) world, in the body frame,
    /// m/s², gravity not included.
    pub acceleration_body: Vector3<f64>,
    /// Height above the seabed, m; `None` when the world has no seabed (bottom lock always).
    pub altitude_m: Option<f64>,
}

/// The body acceleration a [`TruthSample`] needs, from the physics' velocities when the physics
/// does not report accelerations: the backward difference of the NED velocity between two
/// calls, rotated into the body frame (0 at the first call). A contact impulse that stops the
/// vehicle within one step shows as Δv/dt.
#[derive(Debug, Clone, Copy, Default)]
pub struct AccelerationFromVelocity {
    last: Option<(f64, Vector3<f64>)>,
}

impl AccelerationFromVelocity {
    /// The acceleration in the body frame at `t_s`, m/s².
    pub fn update(
        &mut self,
        t_s: f64,
        world_from_body: &Isometry3<f64>,
        velocity_body: &Vector3<f64>,
    ) -> Vector3<f64> {
        let v_ned = world_from_body.rotation * velocity_body;
        let a_ned = match self.last {
            Some((t0, v0)) if t_s > t0 => (v_ned - v0) / (t_s - t0),
            _ => Vector3::zeros(),
        };
        self.last = Some((t_s, v_ned));
        world_from_body.rotation.inverse() * a_ned
    }
}

/// Gravity in NED, m/s².
#[must_use]
pub fn gravity_ned() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, STANDARD_GRAVITY_MPS2)
}

/// splitmix64 (Steele, Lea, Flood 2014): a decorrelated seed for each sensor stream. The sim
/// passes a seed already mixed per (world seed, vehicle); the stream index separates sensors.
#[must_use]
pub fn stream_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed
        .wrapping_add(stream.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(0x2545_F491_4F6C_DD1D);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Stream indices of the sensors (fixed: changing one changes that sensor's noise only).
mod stream {
    pub const AHRS: u64 = 1;
    pub const DVL: u64 = 2;
    pub const DEPTH: u64 = 3;
    pub const GYRO: u64 = 4;
    pub const IMU: u64 = 5;
    pub const USBL: u64 = 6;
}

fn rng_for(seed: u64, stream: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(stream_seed(seed, stream))
}

fn normal(rng: &mut Xoshiro256PlusPlus) -> f64 {
    StandardNormal.sample(rng)
}

fn normal3(rng: &mut Xoshiro256PlusPlus) -> Vector3<f64> {
    let x = normal(rng);
    let y = normal(rng);
    let z = normal(rng);
    Vector3::new(x, y, z)
}

/// σ of one reading of a white noise of density `density` sampled at `rate_hz` (0 when the
/// density is 0, also at an infinite rate).
fn sample_sigma(density: f64, rate_hz: f64) -> f64 {
    if density == 0.0 {
        0.0
    } else {
        density * rate_hz.sqrt()
    }
}

/// When a sensor sampling at `rate_hz` takes its next reading (∞: at every call).
#[derive(Debug, Clone, Copy)]
struct SampleClock {
    period_s: f64,
    next_s: f64,
}

impl SampleClock {
    fn new(rate_hz: f64) -> Self {
        Self {
            period_s: 1.0 / rate_hz,
            next_s: f64::NEG_INFINITY,
        }
    }

    /// Whether a reading is due at `t_s` (the first call always is); advances the schedule.
    fn due(&mut self, t_s: f64) -> bool {
        // Sample times are k·period from the first one; a tolerance of 1 ns absorbs the
        // rounding of a caller's t = n·dt.
        const TOLERANCE_S: f64 = 1e-9;
        if self.period_s == 0.0 || !self.next_s.is_finite() {
            self.next_s = t_s + self.period_s;
            return true;
        }
        if t_s + TOLERANCE_S < self.next_s {
            return false;
        }
        let missed = ((t_s + TOLERANCE_S - self.next_s) / self.period_s).floor() + 1.0;
        self.next_s += missed * self.period_s;
        true
    }
}

/// An attitude reading, radians (ZYX Euler angles).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AttitudeReading {
    pub roll: f64,
    pub pitch: f64,
    /// Heading, wrapped to (−π, π].
    pub yaw: f64,
}

impl AttitudeReading {
    /// `nav_from_body`.
    #[must_use]
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        rotation_from_euler(self.roll, self.pitch, self.yaw)
    }
}

/// AHRS: roll and pitch with white noise; heading with a bias (drawn once, plus the world's
/// initial heading bias), a random walk and white noise.
#[derive(Debug, Clone)]
pub struct Ahrs {
    params: AhrsParams,
    rng: Xoshiro256PlusPlus,
    clock: SampleClock,
    /// The heading bias of this run, rad.
    pub bias_rad: f64,
    walk_rad: f64,
    walk_t_s: Option<f64>,
    held: AttitudeReading,
}

impl Ahrs {
    #[must_use]
    pub fn new(params: AhrsParams, extra_heading_bias_rad: f64, seed: u64) -> Self {
        let mut rng = rng_for(seed, stream::AHRS);
        let bias_rad = extra_heading_bias_rad + params.heading_bias_sigma_rad * normal(&mut rng);
        Self {
            params,
            rng,
            clock: SampleClock::new(params.rate_hz),
            bias_rad,
            walk_rad: 0.0,
            walk_t_s: None,
            held: AttitudeReading::default(),
        }
    }

    /// The reading at `t_s` (held between samples).
    pub fn sample(&mut self, t_s: f64, world_from_body: &Isometry3<f64>) -> AttitudeReading {
        if self.clock.due(t_s) {
            let rng = &mut self.rng;
            if let Some(t0) = self.walk_t_s {
                self.walk_rad += self.params.heading_random_walk_rad_per_sqrt_s
                    * (t_s - t0).sqrt()
                    * normal(rng);
            }
            self.walk_t_s = Some(t_s);
            let (roll, pitch, yaw) = euler_from_rotation(&world_from_body.rotation);
            let rp = self.params.roll_pitch_sigma_rad;
            self.held = AttitudeReading {
                roll: roll + rp * normal(rng),
                pitch: pitch + rp * normal(rng),
                yaw: wrap_pi(
                    yaw + self.bias_rad
                        + self.walk_rad
                        + self.params.heading_sigma_rad * normal(rng),
                ),
            };
        }
        self.held
    }
}

/// A DVL reading: bottom track (`None` without bottom lock) and water track, body frame, m/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DvlReading {
    pub bottom_velocity_body: Option<Vector3<f64>>,
    pub water_velocity_body: Vector3<f64>,
}

/// DVL: v_meas = (1 + s) v + b + n for both tracks (one scale factor s: sound speed), bottom
/// lock only inside the altitude window.
#[derive(Debug, Clone)]
pub struct Dvl {
    params: DvlParams,
    rng: Xoshiro256PlusPlus,
    clock: SampleClock,
    /// This run's scale-factor error (a fraction).
    pub scale_factor: f64,
    /// This run's bias, m/s.
    pub bias_mps: Vector3<f64>,
    held: DvlReading,
}

impl Dvl {
    #[must_use]
    pub fn new(params: DvlParams, seed: u64) -> Self {
        let mut rng = rng_for(seed, stream::DVL);
        let scale_factor = params.scale_factor_sigma * normal(&mut rng);
        let bias_mps = normal3(&mut rng) * params.bias_sigma_mps;
        Self {
            params,
            rng,
            clock: SampleClock::new(params.rate_hz),
            scale_factor,
            bias_mps,
            held: DvlReading {
                bottom_velocity_body: None,
                water_velocity_body: Vector3::zeros(),
            },
        }
    }

    /// Whether the bottom is in range at this altitude (no seabed: always).
    #[must_use]
    pub fn bottom_lock(&self, altitude_m: Option<f64>) -> bool {
        altitude_m
            .is_none_or(|a| (self.params.min_altitude_m..=self.params.max_altitude_m).contains(&a))
    }

    pub fn sample(&mut self, t_s: f64, truth: &TruthSample) -> DvlReading {
        if self.clock.due(t_s) {
            let gain = 1.0 + self.scale_factor;
            // Both tracks are drawn every ping so the stream does not depend on bottom lock.
            let n_bottom = normal3(&mut self.rng) * self.params.bottom_sigma_mps;
            let n_water = normal3(&mut self.rng) * self.params.water_sigma_mps;
            let bottom = truth.velocity_body * gain + self.bias_mps + n_bottom;
            self.held = DvlReading {
                bottom_velocity_body: self.bottom_lock(truth.altitude_m).then_some(bottom),
                water_velocity_body: truth.water_velocity_body * gain + self.bias_mps + n_water,
            };
        }
        self.held
    }
}

/// Pressure depth: z + bias + white noise.
#[derive(Debug, Clone)]
pub struct DepthSensor {
    params: DepthParams,
    rng: Xoshiro256PlusPlus,
    clock: SampleClock,
    held: f64,
}

impl DepthSensor {
    #[must_use]
    pub fn new(params: DepthParams, seed: u64) -> Self {
        Self {
            params,
            rng: rng_for(seed, stream::DEPTH),
            clock: SampleClock::new(params.rate_hz),
            held: 0.0,
        }
    }

    pub fn sample(&mut self, t_s: f64, depth_m: f64) -> f64 {
        if self.clock.due(t_s) {
            self.held = depth_m + self.params.bias_m + self.params.sigma_m * normal(&mut self.rng);
        }
        self.held
    }
}

/// Rate gyros: ω + bias + white noise.
#[derive(Debug, Clone)]
pub struct Gyro {
    rng: Xoshiro256PlusPlus,
    clock: SampleClock,
    sigma: f64,
    /// This run's bias, rad/s.
    pub bias_rad_s: Vector3<f64>,
    held: Vector3<f64>,
}

impl Gyro {
    #[must_use]
    pub fn new(params: GyroParams, seed: u64) -> Self {
        let mut rng = rng_for(seed, stream::GYRO);
        let bias_rad_s = normal3(&mut rng) * params.bias_sigma_rad_s;
        Self {
            rng,
            clock: SampleClock::new(params.rate_hz),
            sigma: sample_sigma(params.noise_density_rad_s_per_sqrt_hz, params.rate_hz),
            bias_rad_s,
            held: Vector3::zeros(),
        }
    }

    pub fn sample(&mut self, t_s: f64, omega_body: &Vector3<f64>) -> Vector3<f64> {
        if self.clock.due(t_s) {
            self.held = omega_body + self.bias_rad_s + normal3(&mut self.rng) * self.sigma;
        }
        self.held
    }
}

/// Accelerometers: the specific force f = a − g (body frame) + bias + white noise. At rest and
/// level they read (0, 0, −g) in FRD.
#[derive(Debug, Clone)]
pub struct Accelerometer {
    rng: Xoshiro256PlusPlus,
    clock: SampleClock,
    sigma: f64,
    /// This run's bias, m/s².
    pub bias_mps2: Vector3<f64>,
    held: Vector3<f64>,
}

impl Accelerometer {
    #[must_use]
    pub fn new(params: ImuParams, seed: u64) -> Self {
        let mut rng = rng_for(seed, stream::IMU);
        let bias_mps2 = normal3(&mut rng) * params.bias_sigma_mps2;
        Self {
            rng,
            clock: SampleClock::new(params.rate_hz),
            sigma: sample_sigma(params.noise_density_mps2_per_sqrt_hz, params.rate_hz),
            bias_mps2,
            held: Vector3::zeros(),
        }
    }

    pub fn sample(&mut self, t_s: f64, truth: &TruthSample) -> Vector3<f64> {
        if self.clock.due(t_s) {
            let g_body = truth.world_from_body.rotation.inverse() * gravity_ned();
            self.held = truth.acceleration_body - g_body
                + self.bias_mps2
                + normal3(&mut self.rng) * self.sigma;
        }
        self.held
    }
}

/// One USBL position fix as the vehicle receives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionFix {
    /// When the acoustic fix was taken, s.
    pub measured_at_s: f64,
    /// When it reached the vehicle, s.
    pub delivered_at_s: f64,
    /// Measured position, world NED, m.
    pub position: Vector3<f64>,
    /// Its σ per axis, m (the USBL's own figure for this range).
    pub sigma_m: f64,
}

/// USBL: fixes at a rate, each with noise σ = floor + fraction · slant range, delivered after
/// a latency.
#[derive(Debug, Clone)]
pub struct Usbl {
    params: UsblParams,
    rng: Xoshiro256PlusPlus,
    clock: SampleClock,
    pending: VecDeque<PositionFix>,
}

impl Usbl {
    #[must_use]
    pub fn new(params: UsblParams, seed: u64) -> Self {
        Self {
            params,
            rng: rng_for(seed, stream::USBL),
            clock: SampleClock::new(params.rate_hz),
            pending: VecDeque::new(),
        }
    }

    /// σ per axis of a fix at this position, m.
    #[must_use]
    pub fn sigma_at(&self, position: &Vector3<f64>) -> f64 {
        let range = (position - self.params.transceiver_position).norm();
        self.params.sigma_floor_m + self.params.sigma_range_fraction * range
    }

    /// Take a fix if one is due, and hand over the oldest fix that has arrived by `t_s`.
    pub fn sample(&mut self, t_s: f64, position: &Vector3<f64>) -> Option<PositionFix> {
        if self.clock.due(t_s) {
            let sigma_m = self.sigma_at(position);
            self.pending.push_back(PositionFix {
                measured_at_s: t_s,
                delivered_at_s: t_s + self.params.latency_s,
                position: position + normal3(&mut self.rng) * sigma_m,
                sigma_m,
            });
        }
        if self
            .pending
            .front()
            .is_some_and(|f| f.delivered_at_s <= t_s + 1e-9)
        {
            self.pending.pop_front()
        } else {
            None
        }
    }
}

/// Everything the vehicle's own filter receives at one instant: sensor readings, no truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorReadings {
    pub t_s: f64,
    pub attitude: AttitudeReading,
    pub dvl: DvlReading,
    pub depth_m: f64,
    pub angular_rate_body: Vector3<f64>,
    pub specific_force_body: Vector3<f64>,
    /// A USBL fix that arrived at this instant.
    pub fix: Option<PositionFix>,
}

/// The sensors stage of one vehicle: truth in, readings out.
#[derive(Debug, Clone)]
pub struct Sensors {
    pub ahrs: Ahrs,
    pub dvl: Dvl,
    pub depth: DepthSensor,
    pub gyro: Gyro,
    pub accelerometer: Accelerometer,
    pub usbl: Option<Usbl>,
}

impl Sensors {
    /// The sensors of a vehicle with these parameters; `seed` already distinguishes the vehicle
    /// (e.g. the sim's `mix(world seed, NAV_STREAM, vehicle index)`).
    #[must_use]
    pub fn new(params: &NavParams, seed: u64) -> Self {
        let InitialError {
            heading_bias_rad, ..
        } = params.initial_error;
        Self {
            ahrs: Ahrs::new(params.ahrs, heading_bias_rad, seed),
            dvl: Dvl::new(params.dvl, seed),
            depth: DepthSensor::new(params.depth, seed),
            gyro: Gyro::new(params.gyro, seed),
            accelerometer: Accelerometer::new(params.imu, seed),
            usbl: params.usbl.map(|u| Usbl::new(u, seed)),
        }
    }

    /// All readings at `t_s`.
    pub fn sample(&mut self, t_s: f64, truth: &TruthSample) -> SensorReadings {
        let p = truth.world_from_body.translation.vector;
        SensorReadings {
            t_s,
            attitude: self.ahrs.sample(t_s, &truth.world_from_body),
            dvl: self.dvl.sample(t_s, truth),
            depth_m: self.depth.sample(t_s, p.z),
            angular_rate_body: self.gyro.sample(t_s, &truth.angular_velocity_body),
            specific_force_body: self.accelerometer.sample(t_s, truth),
            fix: self.usbl.as_mut().and_then(|u| u.sample(t_s, &p)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{NavClass, deg_per_hour};
    use nalgebra::Translation3;

    fn mean_std(xs: &[f64]) -> (f64, f64) {
        let n = xs.len() as f64;
        let m = xs.iter().sum::<f64>() / n;
        let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
        (m, v.sqrt())
    }

    fn level_truth(yaw: f64) -> TruthSample {
        TruthSample {
            world_from_body: Isometry3::from_parts(
                Translation3::new(10.0, 20.0, 5.0),
                rotation_from_euler(0.0, 0.0, yaw),
            ),
            velocity_body: Vector3::new(1.5, 0.0, 0.0),
            water_velocity_body: Vector3::new(1.4, 0.1, 0.0),
            angular_velocity_body: Vector3::new(0.0, 0.0, 0.02),
            acceleration_body: Vector3::zeros(),
            altitude_m: Some(10.0),
        }
    }

    /// The differentiated acceleration of a steady turn is the centripetal V·r toward the
    /// inside (body +y for a right turn), to the order of the step.
    #[test]
    fn acceleration_from_velocity_in_a_turn() {
        let (v, r, dt) = (1.5, 0.05, 0.01);
        let mut d = AccelerationFromVelocity::default();
        let mut a = Vector3::zeros();
        for k in 0..=100 {
            let t = f64::from(k) * dt;
            let pose = Isometry3::from_parts(
                Translation3::identity(),
                rotation_from_euler(0.0, 0.0, r * t),
            );
            a = d.update(t, &pose, &Vector3::new(v, 0.0, 0.0));
        }
        // Backward difference: the chord of the velocity circle, |Δv|/dt = 2 V sin(rdt/2)/dt,
        // pointing half a step behind the body's current y axis.
        assert!((a.norm() - 2.0 * v * (r * dt / 2.0).sin() / dt).abs() < 1e-9);
        assert!((a.y - v * r).abs() < 1e-4 && a.x.abs() < 1e-4, "{a}");
    }

    /// A reading is taken at the first call and then every period, held in between, whatever
    /// the caller's step.
    #[test]
    fn sample_clock_holds_between_samples() {
        let mut c = SampleClock::new(5.0);
        let dues: Vec<bool> = (0..=10).map(|k| c.due(f64::from(k) * 0.1)).collect();
        assert_eq!(
            dues,
            [
                true, false, true, false, true, false, true, false, true, false, true
            ]
        );
        let mut c = SampleClock::new(f64::INFINITY);
        assert!((0..5).all(|k| c.due(f64::from(k) * 0.01)));
    }

    /// Heading random walk: with no bias and no white noise, Var(ψ_err(t)) = σ_rw² t (a Wiener
    /// process), checked over 4000 seeds at t = 100 s; the mean is 0.
    #[test]
    fn heading_random_walk_variance_grows_linearly() {
        let mut p = AhrsParams::magnetic();
        p.heading_bias_sigma_rad = 0.0;
        p.heading_sigma_rad = 0.0;
        p.heading_random_walk_rad_per_sqrt_s = 0.002;
        p.rate_hz = 1.0;
        let truth = level_truth(0.3);
        let mut errs_50 = Vec::new();
        let mut errs_100 = Vec::new();
        for seed in 0..4000 {
            let mut a = Ahrs::new(p, 0.0, seed);
            for k in 0..=100 {
                let r = a.sample(f64::from(k), &truth.world_from_body);
                if k == 50 {
                    errs_50.push(r.yaw - 0.3);
                }
                if k == 100 {
                    errs_100.push(r.yaw - 0.3);
                }
            }
        }
        for (errs, t) in [(&errs_50, 50.0), (&errs_100, 100.0)] {
            let (m, s) = mean_std(errs);
            let expected = 0.002 * f64::sqrt(t);
            // σ of a sample σ from 4000 draws: σ/√(2·4000) ≈ 1.1 %; allow 5 %.
            assert!(
                (s / expected - 1.0).abs() < 0.05,
                "t {t}: σ {s} vs {expected}"
            );
            assert!(m.abs() < 4.0 * expected / 4000f64.sqrt(), "mean {m}");
        }
    }

    /// Heading bias: constant within a run, N(initial bias, σ_b²) across runs; white noise on
    /// roll, pitch and heading with the stated σ.
    #[test]
    fn ahrs_bias_and_white_noise_statistics() {
        let p = AhrsParams::magnetic();
        let truth = level_truth(-2.0);
        let extra = 0.5_f64.to_radians();
        let mut biases = Vec::new();
        for seed in 0..3000 {
            let a = Ahrs::new(p, extra, seed);
            biases.push(a.bias_rad);
        }
        let (m, s) = mean_std(&biases);
        assert!((m - extra).abs() < 4.0 * p.heading_bias_sigma_rad / 3000f64.sqrt());
        assert!((s / p.heading_bias_sigma_rad - 1.0).abs() < 0.05, "{s}");
        // Within one run: white noise around truth + bias.
        let mut a = Ahrs::new(p, 0.0, 7);
        let (mut roll, mut yaw) = (Vec::new(), Vec::new());
        for k in 0..5000 {
            let r = a.sample(f64::from(k) / p.rate_hz, &truth.world_from_body);
            roll.push(r.roll);
            yaw.push(wrap_pi(r.yaw - (-2.0) - a.bias_rad));
        }
        let (mr, sr) = mean_std(&roll);
        assert!(mr.abs() < 4.0 * p.roll_pitch_sigma_rad / 5000f64.sqrt());
        assert!((sr / p.roll_pitch_sigma_rad - 1.0).abs() < 0.05);
        let (my, sy) = mean_std(&yaw);
        assert!(my.abs() < 4.0 * p.heading_sigma_rad / 5000f64.sqrt());
        assert!((sy / p.heading_sigma_rad - 1.0).abs() < 0.05);
    }

    /// DVL: across runs the scale factor has σ_s and the bias σ_b; within a run the reading's
    /// mean is (1 + s) v + b and its σ the white noise; bottom lock only inside the altitude
    /// window, always without a seabed.
    #[test]
    fn dvl_scale_bias_noise_and_bottom_lock() {
        let mut p = DvlParams::rdi_1200khz();
        p.scale_factor_sigma = 0.01;
        let (scales, biases): (Vec<f64>, Vec<f64>) = (0..3000)
            .map(|seed| {
                let d = Dvl::new(p, seed);
                (d.scale_factor, d.bias_mps.y)
            })
            .unzip();
        let (_, ss) = mean_std(&scales);
        let (_, sb) = mean_std(&biases);
        assert!((ss / p.scale_factor_sigma - 1.0).abs() < 0.05, "{ss}");
        assert!((sb / p.bias_sigma_mps - 1.0).abs() < 0.05, "{sb}");

        let truth = level_truth(0.0);
        let mut d = Dvl::new(p, 11);
        let mut u = Vec::new();
        let mut uw = Vec::new();
        for k in 0..5000 {
            let r = d.sample(f64::from(k) / p.rate_hz, &truth);
            u.push(r.bottom_velocity_body.unwrap().x);
            uw.push(r.water_velocity_body.x);
        }
        let (mu, su) = mean_std(&u);
        let expected = 1.5 * (1.0 + d.scale_factor) + d.bias_mps.x;
        assert!((mu - expected).abs() < 4.0 * p.bottom_sigma_mps / 5000f64.sqrt());
        assert!((su / p.bottom_sigma_mps - 1.0).abs() < 0.05);
        let (muw, suw) = mean_std(&uw);
        let expected_w = 1.4 * (1.0 + d.scale_factor) + d.bias_mps.x;
        assert!((muw - expected_w).abs() < 4.0 * p.water_sigma_mps / 5000f64.sqrt());
        assert!((suw / p.water_sigma_mps - 1.0).abs() < 0.05);

        assert!(d.bottom_lock(None));
        assert!(d.bottom_lock(Some(29.0)));
        assert!(!d.bottom_lock(Some(31.0)));
        assert!(!d.bottom_lock(Some(0.2)));
        let mut high = truth;
        high.altitude_m = Some(40.0);
        let mut d = Dvl::new(p, 11);
        let r = d.sample(0.0, &high);
        assert!(r.bottom_velocity_body.is_none());
        assert!(r.water_velocity_body.x > 1.0);
    }

    /// Depth: mean z + bias, σ as given.
    #[test]
    fn depth_bias_and_noise() {
        let mut p = DepthParams::digiquartz_100m();
        p.bias_m = 0.05;
        let mut s = DepthSensor::new(p, 3);
        let xs: Vec<f64> = (0..5000)
            .map(|k| s.sample(f64::from(k) / p.rate_hz, 12.0))
            .collect();
        let (m, sd) = mean_std(&xs);
        assert!((m - 12.05).abs() < 4.0 * p.sigma_m / 5000f64.sqrt());
        assert!((sd / p.sigma_m - 1.0).abs() < 0.05);
    }

    /// Gyro: within a run mean ω + b, σ = density·√rate; across runs the bias has σ_b.
    #[test]
    fn gyro_bias_and_noise_density() {
        let p = GyroParams::mems();
        let omega = Vector3::new(0.01, -0.02, 0.05);
        let mut g = Gyro::new(p, 5);
        let xs: Vec<f64> = (0..20_000)
            .map(|k| g.sample(f64::from(k) / p.rate_hz, &omega).z)
            .collect();
        let (m, s) = mean_std(&xs);
        let sigma = p.noise_density_rad_s_per_sqrt_hz * p.rate_hz.sqrt();
        assert!((m - omega.z - g.bias_rad_s.z).abs() < 4.0 * sigma / 20_000f64.sqrt());
        assert!((s / sigma - 1.0).abs() < 0.03);
        let biases: Vec<f64> = (0..3000)
            .map(|seed| Gyro::new(p, seed).bias_rad_s.x)
            .collect();
        let (_, sb) = mean_std(&biases);
        assert!((sb / deg_per_hour(10.0) - 1.0).abs() < 0.05);
    }

    /// Accelerometer at rest, level: (0, 0, −g) + bias; pitched up 30°: gravity rotates into the
    /// body x axis as g·sin θ (nose up: f_x = +g sin θ).
    #[test]
    fn accelerometer_reads_specific_force() {
        let mut p = ImuParams::navigation_grade();
        p.bias_sigma_mps2 = 0.0;
        p.noise_density_mps2_per_sqrt_hz = 0.0;
        let mut a = Accelerometer::new(p, 1);
        let mut truth = level_truth(1.0);
        let f = a.sample(0.0, &truth);
        assert!((f - Vector3::new(0.0, 0.0, -STANDARD_GRAVITY_MPS2)).norm() < 1e-12);
        truth.world_from_body.rotation = rotation_from_euler(0.0, 30f64.to_radians(), 1.0);
        let f = a.sample(1.0, &truth);
        assert!((f.x - STANDARD_GRAVITY_MPS2 * 0.5).abs() < 1e-12, "{f}");
    }

    /// USBL: a fix every 1/rate, delivered `latency` later, with σ = floor + fraction · range.
    #[test]
    fn usbl_rate_latency_and_range_noise() {
        let mut p = UsblParams::mid_range();
        p.rate_hz = 1.0;
        p.latency_s = 1.5;
        let at = Vector3::new(300.0, 400.0, 0.0); // 500 m from the transceiver
        let mut u = Usbl::new(p, 9);
        let mut fixes = Vec::new();
        for k in 0..=40_000 {
            let t = f64::from(k) * 0.1;
            if let Some(f) = u.sample(t, &at) {
                assert!((f.delivered_at_s - f.measured_at_s - 1.5).abs() < 1e-9);
                assert!((t - f.delivered_at_s).abs() < 0.1 + 1e-9);
                fixes.push(f);
            }
        }
        // Fixes measured at 0, 1, 2, … s; the last ones are still in flight.
        assert_eq!(fixes.len(), 3999);
        assert!((fixes[1].measured_at_s - fixes[0].measured_at_s - 1.0).abs() < 1e-9);
        let expected_sigma = 0.1 + 0.005 * 500.0;
        assert!((fixes[0].sigma_m - expected_sigma).abs() < 1e-12);
        let xs: Vec<f64> = fixes.iter().map(|f| f.position.x - at.x).collect();
        let (m, s) = mean_std(&xs);
        assert!(m.abs() < 4.0 * expected_sigma / 3999f64.sqrt());
        assert!((s / expected_sigma - 1.0).abs() < 0.05, "{s}");
    }

    /// Same seed, same readings; another seed, others; one sensor's stream does not depend on
    /// whether another sensor exists (USBL on or off leaves the AHRS readings as they were).
    #[test]
    fn streams_are_seeded_and_independent() {
        let mut with = NavParams::for_class(NavClass::MidGradeDvlIns);
        with.usbl = Some(UsblParams::mid_range());
        let without = NavParams::for_class(NavClass::MidGradeDvlIns);
        let truth = level_truth(0.7);
        let run = |p: &NavParams, seed| {
            let mut s = Sensors::new(p, seed);
            (0..50)
                .map(|k| s.sample(f64::from(k) * 0.05, &truth))
                .collect::<Vec<_>>()
        };
        let a = run(&with, 1);
        let b = run(&with, 1);
        let c = run(&without, 1);
        let d = run(&with, 2);
        assert_eq!(a, b);
        assert!(
            a.iter()
                .zip(&c)
                .all(|(x, y)| x.attitude == y.attitude && x.dvl == y.dvl)
        );
        assert_ne!(a[10].attitude, d[10].attitude);
    }
}
