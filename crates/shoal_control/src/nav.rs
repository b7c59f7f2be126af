//! The vehicle's own onboard navigation solution, as its own sensors give it: depth sensor,
//! compass/AHRS attitude, DVL velocity over ground, gyro rates and a dead-reckoned horizontal
//! position. Never ground truth of another vehicle. Frames: NED navigation frame, body
//! forward-right-down (Fossen 2011, ch. 2); attitude is `nav_from_body`.

use nalgebra::{UnitQuaternion, Vector3};
use shoal_math::pose::{euler_from_rotation, rotation_from_euler};

/// One sample of the vehicle's own navigation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Navigation {
    /// Dead-reckoned position in the NED navigation frame, m (INS/DVL). Its `z` is not used for
    /// depth control: [`Navigation::depth`] is.
    pub position: Vector3<f64>,
    /// Depth from the pressure sensor, m (positive down).
    pub depth: f64,
    /// Attitude `nav_from_body` from the AHRS / compass.
    pub attitude: UnitQuaternion<f64>,
    /// Velocity over ground in the body frame `[u, v, w]`, m/s (DVL bottom lock).
    pub velocity_body: Vector3<f64>,
    /// Angular rates in the body frame `[p, q, r]`, rad/s (gyros).
    pub angular_velocity_body: Vector3<f64>,
    /// Velocity through the water in the body frame, m/s (DVL water track), when the vehicle
    /// measures it; with [`Navigation::velocity_body`] it gives the current.
    pub water_velocity_body: Option<Vector3<f64>>,
}

impl Navigation {
    /// A navigation sample from a NED position (its `z` is also the depth) and Euler angles
    /// (ZYX, radians).
    #[must_use]
    pub fn from_euler(
        position: Vector3<f64>,
        roll: f64,
        pitch: f64,
        yaw: f64,
        velocity_body: Vector3<f64>,
        angular_velocity_body: Vector3<f64>,
    ) -> Self {
        Self {
            position,
            depth: position.z,
            attitude: rotation_from_euler(roll, pitch, yaw),
            velocity_body,
            angular_velocity_body,
            water_velocity_body: None,
        }
    }

    /// `(roll, pitch, yaw)`, radians (ZYX).
    #[must_use]
    pub fn euler(&self) -> (f64, f64, f64) {
        euler_from_rotation(&self.attitude)
    }

    /// Heading ψ, radians.
    #[must_use]
    pub fn yaw(&self) -> f64 {
        self.euler().2
    }

    /// Pitch θ, radians (positive nose up).
    #[must_use]
    pub fn pitch(&self) -> f64 {
        self.euler().1
    }

    /// Velocity over ground in the NED frame, m/s.
    #[must_use]
    pub fn velocity_nav(&self) -> Vector3<f64> {
        self.attitude * self.velocity_body
    }

    /// The water current in the NED frame, m/s: velocity over ground minus velocity through the
    /// water (bottom track minus water track). `None` without a water track. Unlike the drift
    /// angle `atan2(v, u)` it does not include the vehicle's own sideslip in a turn.
    #[must_use]
    pub fn current_nav(&self) -> Option<Vector3<f64>> {
        self.water_velocity_body
            .map(|w| self.attitude * (self.velocity_body - w))
    }

    /// Surge speed `u`, m/s.
    #[must_use]
    pub fn surge(&self) -> f64 {
        self.velocity_body.x
    }

    /// All fields finite?
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.position.iter().all(|x| x.is_finite())
            && self.depth.is_finite()
            && self.attitude.coords.iter().all(|x| x.is_finite())
            && self.velocity_body.iter().all(|x| x.is_finite())
            && self.angular_velocity_body.iter().all(|x| x.is_finite())
            && self
                .water_velocity_body
                .is_none_or(|w| w.iter().all(|x| x.is_finite()))
    }
}

impl Default for Navigation {
    fn default() -> Self {
        Self {
            position: Vector3::zeros(),
            depth: 0.0,
            attitude: UnitQuaternion::identity(),
            velocity_body: Vector3::zeros(),
            angular_velocity_body: Vector3::zeros(),
            water_velocity_body: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// A vehicle heading east (yaw 90°) with surge 1 m/s moves east in NED.
    #[test]
    fn velocity_rotates_into_ned() {
        let n = Navigation::from_euler(
            Vector3::new(0.0, 0.0, 5.0),
            0.0,
            0.0,
            std::f64::consts::FRAC_PI_2,
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::zeros(),
        );
        assert_relative_eq!(
            n.velocity_nav(),
            Vector3::new(0.0, 1.0, 0.0),
            epsilon = 1e-12
        );
        assert_relative_eq!(n.yaw(), std::f64::consts::FRAC_PI_2, epsilon = 1e-12);
        assert!(n.is_finite());
    }

    /// Bottom track minus water track is the current, in NED; no water track, no current.
    #[test]
    fn current_from_bottom_and_water_track() {
        let mut n = Navigation::from_euler(
            Vector3::zeros(),
            0.0,
            0.0,
            -0.25,
            // Heading 0.25 rad west of north, 1 m/s through the water, a 0.25 m/s current east.
            Vector3::new(
                0.25f64.cos() + 0.25 * (-0.25f64).sin(),
                0.25 * 0.25f64.cos(),
                0.0,
            ) * 1.0,
            Vector3::zeros(),
        );
        assert!(n.current_nav().is_none());
        let over_ground = n.velocity_body;
        n.water_velocity_body = Some(Vector3::new(1.0, 0.0, 0.0));
        let c = n.current_nav().unwrap();
        let expected = n.attitude * over_ground - n.attitude * Vector3::x();
        assert_relative_eq!(c, expected, epsilon = 1e-12);
        assert!(n.is_finite());
        n.water_velocity_body = Some(Vector3::new(f64::NAN, 0.0, 0.0));
        assert!(!n.is_finite());
    }
}
