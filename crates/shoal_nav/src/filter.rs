//! The vehicle's own dead-reckoning filter: sensor readings in, the navigation solution the
//! controllers get out. It sees [`SensorReadings`] only — no type in its signature can carry
//! the truth.
//!
//! Why a complementary dead-reckoning integrator and not a full INS EKF: the AHRS already
//! delivers an absolute attitude (gyrocompass or magnetometer), so given the attitude the
//! position is linear in the velocity readings, p(t) = p₀ + ∫ R(ψ, θ, φ) v_DVL dt (Paull et al.
//! 2014, §II, dead reckoning). The filter integrates that (trapezoidal rule), takes depth
//! from the pressure sensor, falls back to water track plus its last current estimate
//! (bottom − water track, low-passed) when bottom lock is lost, and fuses USBL fixes with a
//! scalar-covariance Kalman update of the horizontal position. With position the only state
//! the update is exact for an additive position error, so a fix that arrives `latency` late is
//! applied as the innovation against the position *at the fix's time* (kept in a short
//! history) and the correction shifts everything after it — the standard delayed-measurement
//! treatment for a linear state. Heading bias and DVL scale factor are not estimated: with
//! position-only fixes they are weakly observable and the classes' claimed drift is that of
//! the uncorrected dead reckoning.

use std::collections::VecDeque;

use nalgebra::{UnitQuaternion, Vector2, Vector3};

use crate::params::FilterParams;
use crate::sensors::{SensorReadings, gravity_ned};

/// The onboard navigation solution: the fields of `shoal_control::nav::Navigation` (same
/// names, same meaning) plus what the vehicle knows about its own uncertainty and events.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavSolution {
    /// Dead-reckoned position, NED, m; its `z` is the depth reading.
    pub position: Vector3<f64>,
    /// Depth from the pressure sensor, m (positive down).
    pub depth: f64,
    /// Attitude `nav_from_body` from the AHRS.
    pub attitude: UnitQuaternion<f64>,
    /// Velocity over ground in the body frame, m/s: DVL bottom track, or water track plus the
    /// current estimate without bottom lock.
    pub velocity_body: Vector3<f64>,
    /// Angular rates in the body frame, rad/s (gyros).
    pub angular_velocity_body: Vector3<f64>,
    /// Velocity through the water in the body frame, m/s (DVL water track).
    pub water_velocity_body: Option<Vector3<f64>>,
    /// The filter's own horizontal σ per axis, m.
    pub position_sigma_m: f64,
    /// Whether the DVL has bottom lock.
    pub bottom_lock: bool,
    /// The current the vehicle believes in (NED, m/s), from bottom minus water track.
    pub current_nav: Vector3<f64>,
    /// A contact sensed by the IMU at this instant (|a| above the threshold).
    pub contact: bool,
    /// The gravity-compensated acceleration magnitude the contact detector saw, m/s².
    pub acceleration_mps2: f64,
}

/// The dead-reckoning filter of one vehicle.
#[derive(Debug, Clone)]
pub struct DeadReckoning {
    params: FilterParams,
    contact_threshold_mps2: f64,
    position: Vector3<f64>,
    sigma_m: f64,
    last_t_s: Option<f64>,
    last_velocity_nav: Vector3<f64>,
    current_nav: Option<Vector3<f64>>,
    history: VecDeque<(f64, Vector2<f64>)>,
}

impl DeadReckoning {
    /// A filter starting at `start_position` (the vehicle's launch fix, NED, m).
    #[must_use]
    pub fn new(
        params: FilterParams,
        contact_threshold_mps2: f64,
        start_position: Vector3<f64>,
    ) -> Self {
        Self {
            params,
            contact_threshold_mps2,
            position: start_position,
            sigma_m: params.initial_sigma_m,
            last_t_s: None,
            last_velocity_nav: Vector3::zeros(),
            current_nav: None,
            history: VecDeque::new(),
        }
    }

    /// Take one set of readings (time increasing) and give the solution at their time.
    pub fn update(&mut self, r: &SensorReadings) -> NavSolution {
        let attitude = r.attitude.rotation();
        let dt = self.last_t_s.map_or(0.0, |t0| (r.t_s - t0).max(0.0));
        // Current estimate from bottom − water track while bottom lock holds.
        if let Some(bottom) = r.dvl.bottom_velocity_body {
            let measured = attitude * (bottom - r.dvl.water_velocity_body);
            self.current_nav = Some(match self.current_nav {
                None => measured,
                Some(c) => {
                    let alpha = if self.params.current_time_constant_s > 0.0 {
                        1.0 - (-dt / self.params.current_time_constant_s).exp()
                    } else {
                        1.0
                    };
                    c + (measured - c) * alpha
                }
            });
        }
        let current_nav = self.current_nav.unwrap_or_else(Vector3::zeros);
        let velocity_body = r
            .dvl
            .bottom_velocity_body
            .unwrap_or_else(|| r.dvl.water_velocity_body + attitude.inverse() * current_nav);
        let velocity_nav = attitude * velocity_body;
        if self.last_t_s.is_some() {
            let mean = (self.last_velocity_nav + velocity_nav) * 0.5;
            self.position.x += mean.x * dt;
            self.position.y += mean.y * dt;
            self.sigma_m += self.params.sigma_growth_per_m * mean.xy().norm() * dt;
        }
        self.position.z = r.depth_m;
        self.last_t_s = Some(r.t_s);
        self.last_velocity_nav = velocity_nav;
        self.history.push_back((r.t_s, self.position.xy()));
        while self
            .history
            .front()
            .is_some_and(|(t, _)| *t < r.t_s - self.params.history_s)
        {
            self.history.pop_front();
        }
        if let Some(fix) = &r.fix {
            self.fuse_fix(fix.measured_at_s, &fix.position.xy(), fix.sigma_m);
        }
        let gravity_body = attitude.inverse() * gravity_ned();
        let acceleration = r.specific_force_body + gravity_body;
        let acceleration_mps2 = acceleration.norm();
        NavSolution {
            position: self.position,
            depth: r.depth_m,
            attitude,
            velocity_body,
            angular_velocity_body: r.angular_rate_body,
            water_velocity_body: Some(r.dvl.water_velocity_body),
            position_sigma_m: self.sigma_m,
            bottom_lock: r.dvl.bottom_velocity_body.is_some(),
            current_nav,
            contact: acceleration_mps2 > self.contact_threshold_mps2,
            acceleration_mps2,
        }
    }

    /// The dead-reckoned horizontal position at `t_s`, from the history (linear between
    /// entries; the oldest entry before the history, the newest after it).
    fn position_at(&self, t_s: f64) -> Vector2<f64> {
        let mut before = None;
        for &(t, p) in &self.history {
            if t >= t_s {
                return match before {
                    Some((t0, p0)) if t > t0 => {
                        let w = (t_s - t0) / (t - t0);
                        p0 + (p - p0) * w
                    }
                    _ => p,
                };
            }
            before = Some((t, p));
        }
        before.map_or(self.position.xy(), |(_, p)| p)
    }

    /// Kalman update of the horizontal position with a fix taken at `measured_at_s`.
    fn fuse_fix(&mut self, measured_at_s: f64, fix: &Vector2<f64>, fix_sigma_m: f64) {
        let p_var = self.sigma_m * self.sigma_m;
        let r_var = fix_sigma_m * fix_sigma_m;
        if p_var + r_var <= 0.0 {
            return;
        }
        let gain = p_var / (p_var + r_var);
        let correction = (fix - self.position_at(measured_at_s)) * gain;
        self.position.x += correction.x;
        self.position.y += correction.y;
        for (t, p) in &mut self.history {
            if *t >= measured_at_s {
                *p += correction;
            }
        }
        self.sigma_m = (p_var * (1.0 - gain)).sqrt();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{NavClass, NavParams};
    use crate::sensors::{AttitudeReading, DvlReading, PositionFix};

    fn readings(t_s: f64, yaw: f64, u: f64) -> SensorReadings {
        SensorReadings {
            t_s,
            attitude: AttitudeReading {
                roll: 0.0,
                pitch: 0.0,
                yaw,
            },
            dvl: DvlReading {
                bottom_velocity_body: Some(Vector3::new(u, 0.0, 0.0)),
                water_velocity_body: Vector3::new(u, 0.0, 0.0),
            },
            depth_m: 4.0,
            angular_rate_body: Vector3::zeros(),
            specific_force_body: -gravity_ned(),
            fix: None,
        }
    }

    fn filter() -> DeadReckoning {
        let p = NavParams::for_class(NavClass::MidGradeDvlIns);
        DeadReckoning::new(p.filter, p.imu.contact_threshold_mps2, Vector3::zeros())
    }

    /// A heading bias b on a straight leg of length L gives a cross-track error L·sin b and an
    /// along-track error L(1 − cos b): |error| = 2 L sin(b/2). Heading north with a 1° bias,
    /// 1.5 m/s for 600 s.
    #[test]
    fn heading_bias_error_closed_form() {
        let b = 1f64.to_radians();
        let mut f = filter();
        let mut last = None;
        for k in 0..=6000 {
            last = Some(f.update(&readings(f64::from(k) * 0.1, b, 1.5)));
        }
        let s = last.unwrap();
        let l = 900.0;
        assert!((s.position.x - l * b.cos()).abs() < 1e-9);
        assert!((s.position.y - l * b.sin()).abs() < 1e-9);
        let err = (s.position.xy() - Vector2::new(l, 0.0)).norm();
        assert!((err - 2.0 * l * (b / 2.0).sin()).abs() < 1e-9);
        assert!((s.depth - 4.0).abs() < 1e-15 && (s.position.z - 4.0).abs() < 1e-15);
        assert!(!s.contact);
    }

    /// A fix that arrives late is compared with the position at its own time. Start 5 m off,
    /// drive east at 2 m/s, one exact fix taken at t = 10 s and delivered at t = 12 s: with
    /// P ≫ R the error is removed, not replaced by the 4 m the vehicle moved during the latency.
    #[test]
    fn latent_fix_is_applied_at_its_own_time() {
        let p = NavParams::for_class(NavClass::MidGradeDvlIns);
        let mut params = p.filter;
        params.initial_sigma_m = 1000.0;
        let mut f = DeadReckoning::new(params, 1.5, Vector3::new(5.0, 0.0, 0.0));
        let yaw_east = std::f64::consts::FRAC_PI_2;
        let mut last = None;
        for k in 0..=120 {
            let t = f64::from(k) * 0.1;
            let mut r = readings(t, yaw_east, 2.0);
            if k == 120 {
                // Truth at 10 s: (0, 20).
                r.fix = Some(PositionFix {
                    measured_at_s: 10.0,
                    delivered_at_s: 12.0,
                    position: Vector3::new(0.0, 20.0, 4.0),
                    sigma_m: 1e-3,
                });
            }
            last = Some(f.update(&r));
        }
        let s = last.unwrap();
        // Truth at 12 s: (0, 24).
        assert!(
            (s.position.xy() - Vector2::new(0.0, 24.0)).norm() < 1e-3,
            "{}",
            s.position
        );
        assert!(s.position_sigma_m < 2e-3);
    }

    /// Without bottom lock the velocity is water track plus the current learnt while it held.
    #[test]
    fn water_track_plus_current_without_bottom_lock() {
        let mut f = filter();
        // Heading north, 1.5 m/s over ground, 1.3 through the water: a 0.2 m/s current north.
        for k in 0..=3000 {
            let mut r = readings(f64::from(k) * 0.1, 0.0, 1.5);
            r.dvl.water_velocity_body = Vector3::new(1.3, 0.0, 0.0);
            f.update(&r);
        }
        let mut r = readings(300.1, 0.0, 0.0);
        r.dvl.bottom_velocity_body = None;
        r.dvl.water_velocity_body = Vector3::new(1.3, 0.0, 0.0);
        let s = f.update(&r);
        assert!(!s.bottom_lock);
        assert!((s.current_nav.x - 0.2).abs() < 1e-9);
        assert!((s.velocity_body.x - 1.5).abs() < 1e-9);
    }

    /// The IMU senses a contact when the gravity-compensated acceleration exceeds the threshold.
    #[test]
    fn contact_from_a_deceleration_spike() {
        let mut f = filter();
        let mut r = readings(0.0, 0.3, 1.0);
        assert!(!f.update(&r).contact);
        r.t_s = 0.01;
        r.specific_force_body = -gravity_ned() + Vector3::new(-2.0, 0.0, 0.0);
        let s = f.update(&r);
        assert!(s.contact);
        assert!((s.acceleration_mps2 - 2.0).abs() < 1e-12);
    }
}
