//! Low-level autopilots: turn a guidance [`Demand`] into an [`ControlCommand`].
//!
//! - [`TorpedoAutopilot`] (REMUS-100 class, one propeller, rudder and stern planes): the classic
//!   decoupled loops of Prestero (2001, ch. 5) and Fossen (2011, §12.1 and §13.3): speed by
//!   propeller-rate feed-forward plus PI; heading by PID on the wrapped error with the gyro yaw
//!   rate as derivative; depth as a cascade, depth PI → pitch demand → pitch PID → stern planes.
//! - [`FullyActuatedAutopilot`] (BlueROV2 Heavy class): a PD(+I on depth) wrench law in the NED
//!   frame rotated into the body frame, with damping feed-forward, then thrust allocation
//!   ([`crate::actuator::ThrusterAllocator`]).
//!
//! Fin sign conventions differ between models; [`TorpedoParams::rudder_yaw_sign`] and
//! [`TorpedoParams::elevator_pitch_sign`] say which yaw/pitch moment a positive deflection makes.

use nalgebra::{Vector3, Vector6};
use shoal_math::wrap_pi;

use crate::actuator::{ControlCommand, ThrusterAllocator, ThrusterConfig};
use crate::nav::Navigation;
use crate::pid::{Pid, PidParams};
use crate::{ControlError, check_positive};

/// What guidance asks of the autopilot for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Demand {
    /// Surge speed (m/s), heading (rad) and depth (m). Native for torpedo vehicles; a fully
    /// actuated vehicle holds zero sway.
    Course {
        speed: f64,
        heading: f64,
        depth: f64,
    },
    /// Go to a point: `position_error` = desired − own position in NED (its `z` is the depth
    /// error), `velocity` the desired NED velocity once there (feed-forward, e.g. the leader's),
    /// `heading` the heading to hold. Native for fully actuated vehicles; a torpedo vehicle turns
    /// it into a course towards the point.
    Station {
        position_error: Vector3<f64>,
        velocity: Vector3<f64>,
        heading: f64,
    },
    /// Turn at a constant yaw rate (rad/s, positive = to starboard) at `speed` and `depth`
    /// (the search behaviour).
    Turn {
        speed: f64,
        yaw_rate: f64,
        depth: f64,
    },
}

/// Parameters of a [`TorpedoAutopilot`]. Defaults: REMUS 100 (Prestero 2001: 1.51 m/s at
/// 1500 rpm, fins ±13.6°).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorpedoParams {
    /// Steady propeller rate per unit surge speed, rad/s per m/s (feed-forward).
    /// Default 1500 rpm / 1.51 m/s = 104.0.
    pub rate_per_speed: f64,
    /// Propeller rate limits, rad/s. Default ±178 (1700 rpm, the REMUS vehicle file's limit).
    pub min_propeller_rate: f64,
    pub max_propeller_rate: f64,
    /// Fin deflection limit (rudder and elevator), rad. Default 13.6°.
    pub max_fin: f64,
    /// Largest pitch the depth loop may ask for, rad. Default 20°.
    pub max_pitch: f64,
    /// Speed loop: surge error → propeller-rate correction (rad/s per m/s), added to the
    /// feed-forward; the propeller's limits bound it too, with anti-windup against them.
    /// Default PI 250 (rad/s)/(m/s), 50 (rad/s)/m, six times the former 40 / 8: with the soft
    /// loop (and its integral winding up while the propeller sat at its limit) the second
    /// follower of `formation_line3` amplified its predecessor's speed swings through turns
    /// (range-error RMS p95 0.84 m over 20 seeds; 0.14 m over 10 seeds with these gains).
    pub speed: PidParams,
    /// Heading loop: heading error → rudder (rad per rad; kd in s on the yaw rate).
    pub heading: PidParams,
    /// Yaw-rate loop for [`Demand::Turn`]: yaw-rate error (rad/s) → rudder (rad), PI.
    pub yaw_rate: PidParams,
    /// Depth loop: depth error (m) → pitch demand (rad).
    pub depth: PidParams,
    /// Pitch loop: pitch error → elevator (rad per rad; kd in s on the pitch rate).
    pub pitch: PidParams,
    /// Sign of the yaw moment N a positive rudder makes (+1: bow to starboard). Prestero's
    /// REMUS model (N_δr < 0) and shoal_hydro's fins with span axis +z aft: −1.
    pub rudder_yaw_sign: f64,
    /// Sign of the pitch moment M a positive elevator makes (+1: nose up). Prestero (M_δs < 0)
    /// and shoal_hydro's fins with span axis +y aft: −1.
    pub elevator_pitch_sign: f64,
    /// Gain turning a [`Demand::Station`] position error into a speed demand, 1/s. Default 0.3.
    pub station_gain: f64,
    /// Largest speed the autopilot itself asks for from a station demand, m/s. Default 2.0.
    pub max_speed: f64,
}

impl TorpedoParams {
    /// REMUS 100 defaults (see the field docs).
    #[must_use]
    pub fn remus100() -> Self {
        let max_fin = 13.6_f64.to_radians();
        let max_rate = 1700.0 * std::f64::consts::TAU / 60.0;
        Self {
            rate_per_speed: 1500.0 * std::f64::consts::TAU / 60.0 / 1.51,
            min_propeller_rate: -max_rate,
            max_propeller_rate: max_rate,
            max_fin,
            max_pitch: 20.0_f64.to_radians(),
            speed: PidParams::new(250.0, 50.0, 0.0, 2.0 * max_rate),
            heading: PidParams::new(1.2, 0.02, 0.9, max_fin),
            yaw_rate: PidParams::new(1.5, 1.0, 0.0, max_fin),
            depth: PidParams::new(0.12, 0.005, 0.0, 20.0_f64.to_radians()),
            pitch: PidParams::new(1.5, 0.05, 1.0, max_fin),
            rudder_yaw_sign: -1.0,
            elevator_pitch_sign: -1.0,
            station_gain: 0.3,
            max_speed: 2.0,
        }
    }

    /// Check every number.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_positive("torpedo.rate_per_speed", self.rate_per_speed)?;
        check_positive("torpedo.max_fin", self.max_fin)?;
        check_positive("torpedo.max_pitch", self.max_pitch)?;
        check_positive("torpedo.station_gain", self.station_gain)?;
        check_positive("torpedo.max_speed", self.max_speed)?;
        check_positive(
            "torpedo.max_propeller_rate - min_propeller_rate",
            self.max_propeller_rate - self.min_propeller_rate,
        )?;
        self.yaw_rate.validate("torpedo.yaw_rate")?;
        self.speed.validate("torpedo.speed")?;
        self.heading.validate("torpedo.heading")?;
        self.depth.validate("torpedo.depth")?;
        self.pitch.validate("torpedo.pitch")?;
        for (w, s) in [
            ("torpedo.rudder_yaw_sign", self.rudder_yaw_sign),
            ("torpedo.elevator_pitch_sign", self.elevator_pitch_sign),
        ] {
            if (s.abs() - 1.0).abs() > 1e-12 {
                return Err(ControlError::OutOfRange {
                    what: w.into(),
                    value: s,
                    message: "must be +1 or -1".into(),
                });
            }
        }
        Ok(())
    }
}

impl Default for TorpedoParams {
    fn default() -> Self {
        Self::remus100()
    }
}

/// Speed, heading and depth loops of a torpedo vehicle. See the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct TorpedoAutopilot {
    pub params: TorpedoParams,
    speed: Pid,
    heading: Pid,
    yaw_rate: Pid,
    depth: Pid,
    pitch: Pid,
}

impl TorpedoAutopilot {
    pub fn new(params: TorpedoParams) -> Result<Self, ControlError> {
        params.validate()?;
        Ok(Self {
            params,
            speed: Pid::new(params.speed),
            heading: Pid::new(params.heading),
            yaw_rate: Pid::new(params.yaw_rate),
            depth: Pid::new(params.depth),
            pitch: Pid::new(params.pitch),
        })
    }

    /// Forget integrators.
    pub fn reset(&mut self) {
        self.speed.reset();
        self.heading.reset();
        self.yaw_rate.reset();
        self.depth.reset();
        self.pitch.reset();
    }

    /// Turn a demand into (speed, heading-or-rate, depth) for a torpedo vehicle.
    fn course_of(&self, demand: &Demand, nav: &Navigation) -> (f64, Steering, f64) {
        match *demand {
            Demand::Course {
                speed,
                heading,
                depth,
            } => (speed, Steering::Heading(heading), depth),
            Demand::Turn {
                speed,
                yaw_rate,
                depth,
            } => (speed, Steering::Rate(yaw_rate), depth),
            Demand::Station {
                position_error,
                velocity,
                heading,
            } => {
                let p = &self.params;
                let horiz = Vector3::new(position_error.x, position_error.y, 0.0);
                let v_des = Vector3::new(velocity.x, velocity.y, 0.0) + horiz * p.station_gain;
                let v_des = if v_des.norm() > p.max_speed {
                    v_des * (p.max_speed / v_des.norm())
                } else {
                    v_des
                };
                // Point at the desired velocity when it means something, else hold the heading.
                let psi = if v_des.norm() > 0.05 {
                    v_des.y.atan2(v_des.x)
                } else {
                    heading
                };
                let speed = (v_des.x * psi.cos() + v_des.y * psi.sin()).max(0.0);
                (speed, Steering::Heading(psi), nav.depth + position_error.z)
            }
        }
    }

    /// One control step.
    pub fn command(&mut self, demand: &Demand, nav: &Navigation, dt: f64) -> ControlCommand {
        let (speed_d, steering, depth_d) = self.course_of(demand, nav);
        let p = self.params;
        let u = nav.surge();
        // Speed: feed-forward rate plus PI correction.
        // The PI correction is limited to what the propeller has left around the feed-forward,
        // so its integral does not wind up while the propeller sits at its limit.
        let ff = speed_d * p.rate_per_speed;
        let correction = self.speed.update_within(
            speed_d,
            u,
            p.min_propeller_rate - ff,
            p.max_propeller_rate - ff,
            dt,
        );
        let rate = (correction + ff).clamp(p.min_propeller_rate, p.max_propeller_rate);
        // Fins reverse their effect when the vehicle goes astern.
        let flow_sign = if u < -0.05 { -1.0 } else { 1.0 };
        let (_, pitch, yaw) = nav.euler();
        let r = nav.angular_velocity_body.z;
        let q = nav.angular_velocity_body.y;
        let n_demand = match steering {
            Steering::Heading(psi_d) => {
                self.heading
                    .update_with_rate(wrap_pi(psi_d - yaw), r, 0.0, dt)
            }
            Steering::Rate(r_d) => self.yaw_rate.update_with_rate(r_d - r, 0.0, 0.0, dt),
        };
        let rudder = (p.rudder_yaw_sign * flow_sign * n_demand).clamp(-p.max_fin, p.max_fin);
        // Depth cascade: too shallow (depth < demand) → nose down (negative pitch).
        let theta_d =
            (-self.depth.update(depth_d, nav.depth, 0.0, dt)).clamp(-p.max_pitch, p.max_pitch);
        let m_demand = self
            .pitch
            .update_with_rate(wrap_pi(theta_d - pitch), q, 0.0, dt);
        let elevator = (p.elevator_pitch_sign * flow_sign * m_demand).clamp(-p.max_fin, p.max_fin);
        ControlCommand::Torpedo {
            propeller_rate: rate,
            rudder,
            elevator,
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Steering {
    Heading(f64),
    Rate(f64),
}

/// Parameters of a [`FullyActuatedAutopilot`]. Defaults: BlueROV2 Heavy (von Benzon et al. 2022:
/// 13.5 kg; added mass X_u̇ 6.36, Y_v̇ 7.12, Z_ẇ 18.69 kg; quadratic damping 141, 217, 190 N s²/m²).
#[derive(Debug, Clone, PartialEq)]
pub struct FullyActuatedParams {
    /// The thrusters and their limits.
    pub thrusters: ThrusterConfig,
    /// Position gains (N/m) along NED x, y, z.
    pub kp_position: Vector3<f64>,
    /// Velocity gains (N per m/s) along NED x, y, z.
    pub kd_velocity: Vector3<f64>,
    /// Integral gain on the depth error (N per m·s), for the net buoyancy.
    pub ki_depth: f64,
    /// Limit of the depth integral's force, N.
    pub max_depth_integral_force: f64,
    /// Quadratic damping feed-forward per body axis (N s²/m²): `X = d u|u|` at the demanded
    /// velocity.
    pub damping_quadratic: Vector3<f64>,
    /// Yaw gains: N·m per rad and N·m per rad/s.
    pub kp_yaw: f64,
    pub kd_yaw: f64,
    /// Roll and pitch levelling gains: N·m per rad and N·m per rad/s.
    pub kp_level: f64,
    pub kd_level: f64,
    /// Largest force demand, N, and moment demand, N·m (before allocation).
    pub max_force: f64,
    pub max_moment: f64,
    /// Largest speed a [`Demand::Station`] may ask for, m/s.
    pub max_speed: f64,
}

impl FullyActuatedParams {
    /// BlueROV2 Heavy defaults.
    #[must_use]
    pub fn bluerov2_heavy() -> Self {
        Self {
            thrusters: ThrusterConfig::bluerov2_heavy(),
            kp_position: Vector3::new(30.0, 30.0, 50.0),
            kd_velocity: Vector3::new(50.0, 50.0, 80.0),
            ki_depth: 5.0,
            max_depth_integral_force: 30.0,
            damping_quadratic: Vector3::new(141.0, 217.0, 190.0),
            kp_yaw: 8.0,
            kd_yaw: 4.0,
            kp_level: 5.0,
            kd_level: 2.0,
            max_force: 150.0,
            max_moment: 20.0,
            max_speed: 1.0,
        }
    }

    pub fn validate(&self) -> Result<(), ControlError> {
        for (w, v) in [
            ("fully_actuated.kp_position", self.kp_position),
            ("fully_actuated.kd_velocity", self.kd_velocity),
            ("fully_actuated.damping_quadratic", self.damping_quadratic),
        ] {
            for (i, x) in v.iter().enumerate() {
                crate::check_range(&format!("{w}[{i}]"), *x, 0.0, f64::MAX)?;
            }
        }
        for (w, x) in [
            ("fully_actuated.ki_depth", self.ki_depth),
            (
                "fully_actuated.max_depth_integral_force",
                self.max_depth_integral_force,
            ),
            ("fully_actuated.kp_yaw", self.kp_yaw),
            ("fully_actuated.kd_yaw", self.kd_yaw),
            ("fully_actuated.kp_level", self.kp_level),
            ("fully_actuated.kd_level", self.kd_level),
        ] {
            crate::check_range(w, x, 0.0, f64::MAX)?;
        }
        check_positive("fully_actuated.max_force", self.max_force)?;
        check_positive("fully_actuated.max_moment", self.max_moment)?;
        check_positive("fully_actuated.max_speed", self.max_speed)
    }
}

impl Default for FullyActuatedParams {
    fn default() -> Self {
        Self::bluerov2_heavy()
    }
}

/// Wrench controller plus thrust allocation for a fully actuated vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct FullyActuatedAutopilot {
    pub params: FullyActuatedParams,
    allocator: ThrusterAllocator,
    depth_integral: f64,
    last_wrench: Vector6<f64>,
}

impl FullyActuatedAutopilot {
    pub fn new(params: FullyActuatedParams) -> Result<Self, ControlError> {
        params.validate()?;
        let allocator = ThrusterAllocator::new(params.thrusters.clone())?;
        Ok(Self {
            params,
            allocator,
            depth_integral: 0.0,
            last_wrench: Vector6::zeros(),
        })
    }

    pub fn reset(&mut self) {
        self.depth_integral = 0.0;
    }

    /// The allocator (for its thruster matrix and achieved wrench).
    #[must_use]
    pub fn allocator(&self) -> &ThrusterAllocator {
        &self.allocator
    }

    /// The body-frame wrench demanded at the last step (before allocation).
    #[must_use]
    pub fn last_wrench(&self) -> Vector6<f64> {
        self.last_wrench
    }

    /// The body-frame wrench demand `[X, Y, Z, K, M, N]` for a demand.
    pub fn wrench(&mut self, demand: &Demand, nav: &Navigation, dt: f64) -> Vector6<f64> {
        let depth_error = match *demand {
            Demand::Station { position_error, .. } => position_error.z,
            Demand::Course { depth, .. } | Demand::Turn { depth, .. } => depth - nav.depth,
        };
        let f_integral = self.depth_integral_force(depth_error, dt);
        let p = &self.params;
        let (roll, pitch, yaw) = nav.euler();
        let body_from_nav = nav.attitude.inverse();
        let v_nav = nav.velocity_nav();
        let w = nav.angular_velocity_body;
        let quad = |d: f64, v: f64| d * v * v.abs();
        let (force_body, heading_d, yaw_rate_d) = match *demand {
            Demand::Station {
                position_error,
                velocity,
                heading,
            } => {
                let mut v_des = velocity
                    + Vector3::new(
                        p.kp_position.x / p.kd_velocity.x.max(1e-9) * position_error.x,
                        p.kp_position.y / p.kd_velocity.y.max(1e-9) * position_error.y,
                        p.kp_position.z / p.kd_velocity.z.max(1e-9) * position_error.z,
                    );
                if v_des.norm() > p.max_speed {
                    v_des *= p.max_speed / v_des.norm();
                }
                // Velocity loop in NED: kd (v_des − v); equals the PD law kp e + kd(v_ff − v)
                // while the speed limit is not active.
                let mut f_nav = p.kd_velocity.component_mul(&(v_des - v_nav));
                f_nav.z += f_integral;
                let v_des_body = body_from_nav * v_des;
                let ff = Vector3::new(
                    quad(p.damping_quadratic.x, v_des_body.x),
                    quad(p.damping_quadratic.y, v_des_body.y),
                    quad(p.damping_quadratic.z, v_des_body.z),
                );
                (body_from_nav * f_nav + ff, Some(heading), 0.0)
            }
            Demand::Course {
                speed,
                heading,
                depth,
            } => (
                course_force(p, speed, depth, f_integral, nav),
                Some(heading),
                0.0,
            ),
            Demand::Turn {
                speed,
                yaw_rate,
                depth,
            } => (
                course_force(p, speed, depth, f_integral, nav),
                None,
                yaw_rate,
            ),
        };
        let n = match heading_d {
            Some(psi) => p.kp_yaw * wrap_pi(psi - yaw) - p.kd_yaw * w.z,
            None => p.kd_yaw * (yaw_rate_d - w.z),
        };
        let k = -p.kp_level * roll - p.kd_level * w.x;
        let m = -p.kp_level * pitch - p.kd_level * w.y;
        let mut f = force_body;
        if f.norm() > p.max_force {
            f *= p.max_force / f.norm();
        }
        let moment = Vector3::new(k, m, n).map(|x| x.clamp(-p.max_moment, p.max_moment));
        let tau = Vector6::new(f.x, f.y, f.z, moment.x, moment.y, moment.z);
        self.last_wrench = tau;
        tau
    }

    fn depth_integral_force(&mut self, depth_error: f64, dt: f64) -> f64 {
        let p = &self.params;
        if p.ki_depth > 0.0 && dt > 0.0 && depth_error.is_finite() {
            self.depth_integral += depth_error * dt;
            let lim = p.max_depth_integral_force / p.ki_depth;
            self.depth_integral = self.depth_integral.clamp(-lim, lim);
        }
        p.ki_depth * self.depth_integral
    }

    /// One control step: the wrench law then allocation.
    pub fn command(&mut self, demand: &Demand, nav: &Navigation, dt: f64) -> ControlCommand {
        let tau = self.wrench(demand, nav, dt);
        self.allocator.command(&tau)
    }
}

/// Body-frame force for a course demand on a fully actuated vehicle: surge-speed loop with
/// damping feed-forward, zero sway, PD(+I) depth in NED rotated into the body.
fn course_force(
    p: &FullyActuatedParams,
    speed: f64,
    depth: f64,
    f_integral: f64,
    nav: &Navigation,
) -> Vector3<f64> {
    let v = nav.velocity_body;
    let depth_error = depth - nav.depth;
    let w_nav = nav.velocity_nav().z;
    let fz_nav = p.kp_position.z * depth_error - p.kd_velocity.z * w_nav + f_integral;
    let body_from_nav = nav.attitude.inverse();
    let heave = body_from_nav * Vector3::new(0.0, 0.0, fz_nav);
    Vector3::new(
        p.kd_velocity.x * (speed - v.x) + p.damping_quadratic.x * speed * speed.abs(),
        -p.kd_velocity.y * v.y,
        0.0,
    ) + heave
}

/// The autopilot of one vehicle, whichever kind it is.
#[derive(Debug, Clone, PartialEq)]
pub enum Autopilot {
    Torpedo(Box<TorpedoAutopilot>),
    FullyActuated(Box<FullyActuatedAutopilot>),
}

impl Autopilot {
    /// A REMUS-100 torpedo autopilot with default gains.
    pub fn remus100() -> Result<Self, ControlError> {
        Ok(Self::Torpedo(Box::new(TorpedoAutopilot::new(
            TorpedoParams::remus100(),
        )?)))
    }

    /// A BlueROV2 Heavy autopilot with default gains.
    pub fn bluerov2_heavy() -> Result<Self, ControlError> {
        Ok(Self::FullyActuated(Box::new(FullyActuatedAutopilot::new(
            FullyActuatedParams::bluerov2_heavy(),
        )?)))
    }

    /// One control step.
    pub fn command(&mut self, demand: &Demand, nav: &Navigation, dt: f64) -> ControlCommand {
        match self {
            Self::Torpedo(a) => a.command(demand, nav, dt),
            Self::FullyActuated(a) => a.command(demand, nav, dt),
        }
    }

    /// Forget integrators.
    pub fn reset(&mut self) {
        match self {
            Self::Torpedo(a) => a.reset(),
            Self::FullyActuated(a) => a.reset(),
        }
    }

    /// Can this vehicle move sideways and hover (fully actuated)?
    #[must_use]
    pub fn is_holonomic(&self) -> bool {
        matches!(self, Self::FullyActuated(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testsim::{Holonomic, Torpedo};
    use std::f64::consts::FRAC_PI_2;

    /// The torpedo loops on the test model: from 1.0 m/s, heading 0 and depth 2 m, a demand of
    /// 1.5 m/s, heading 90° and depth 6 m is reached within 60 s (speed to 0.03 m/s, heading to
    /// 1°, depth to 0.1 m), fins never exceed ±13.6° and the pitch never exceeds the 20° limit by
    /// more than a little overshoot.
    #[test]
    fn torpedo_reaches_speed_heading_depth() {
        let mut ap = TorpedoAutopilot::new(TorpedoParams::remus100()).unwrap();
        let mut v = Torpedo::new(Vector3::new(0.0, 0.0, 2.0), 0.0, 1.0);
        let demand = Demand::Course {
            speed: 1.5,
            heading: FRAC_PI_2,
            depth: 6.0,
        };
        let dt = 0.05;
        let max_fin = 13.6_f64.to_radians();
        let mut max_pitch: f64 = 0.0;
        for _ in 0..1200 {
            let cmd = ap.command(&demand, &v.nav(), dt);
            if let ControlCommand::Torpedo {
                rudder, elevator, ..
            } = cmd
            {
                assert!(rudder.abs() <= max_fin + 1e-12 && elevator.abs() <= max_fin + 1e-12);
            }
            v.step(&cmd, dt);
            max_pitch = max_pitch.max(v.pitch.abs());
        }
        assert!((v.u - 1.5).abs() < 0.03, "u = {}", v.u);
        assert!(
            wrap_pi(v.yaw - FRAC_PI_2).abs() < 1f64.to_radians(),
            "yaw = {}",
            v.yaw
        );
        assert!((v.pos.z - 6.0).abs() < 0.1, "z = {}", v.pos.z);
        assert!(max_pitch < 24f64.to_radians(), "pitch {max_pitch}");
    }

    /// A torpedo vehicle given a yaw-rate demand turns at that rate (within 10 %).
    #[test]
    fn torpedo_turns_at_demanded_rate() {
        let mut ap = TorpedoAutopilot::new(TorpedoParams::remus100()).unwrap();
        let mut v = Torpedo::new(Vector3::new(0.0, 0.0, 5.0), 0.0, 1.0);
        let demand = Demand::Turn {
            speed: 1.0,
            yaw_rate: 0.1,
            depth: 5.0,
        };
        for _ in 0..600 {
            let cmd = ap.command(&demand, &v.nav(), 0.05);
            v.step(&cmd, 0.05);
        }
        assert!((v.r - 0.1).abs() < 0.01, "r = {}", v.r);
    }

    /// The fully actuated autopilot station-keeps the holonomic model: from rest 3 m away and
    /// 1 m too shallow, with −2 N net buoyancy, it comes within 5 cm of the point and 1° of the
    /// heading, and every thrust stays inside the T200 limits (−40.2 … 51.5 N).
    #[test]
    fn fully_actuated_station_keeping() {
        let mut ap = FullyActuatedAutopilot::new(FullyActuatedParams::bluerov2_heavy()).unwrap();
        let mut v = Holonomic::new(Vector3::new(0.0, 0.0, 4.0), 0.3);
        let target = Vector3::new(2.0, -2.0, 5.0);
        for _ in 0..1200 {
            let nav = v.nav();
            let demand = Demand::Station {
                position_error: target - nav.position,
                velocity: Vector3::zeros(),
                heading: 1.0,
            };
            let cmd = ap.command(&demand, &nav, 0.05);
            if let ControlCommand::Thrusters { thrust, .. } = &cmd {
                assert!(
                    thrust
                        .iter()
                        .all(|t| (-40.2 - 1e-9..=51.5 + 1e-9).contains(t))
                );
            }
            v.step(&cmd, 0.05);
        }
        assert!((v.pos - target).norm() < 0.05, "pos {}", v.pos);
        assert!(wrap_pi(v.yaw - 1.0).abs() < 1f64.to_radians());
    }

    /// Invalid parameters are refused with the parameter's name.
    #[test]
    fn params_are_validated() {
        let mut p = TorpedoParams::remus100();
        p.rudder_yaw_sign = 0.5;
        assert!(
            TorpedoAutopilot::new(p)
                .unwrap_err()
                .to_string()
                .contains("rudder_yaw_sign")
        );
        let mut f = FullyActuatedParams::bluerov2_heavy();
        f.kp_position.y = f64::NAN;
        assert!(FullyActuatedAutopilot::new(f).is_err());
    }
}
