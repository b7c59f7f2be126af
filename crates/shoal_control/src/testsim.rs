//! Tiny vehicle models for the unit tests only (not a hydrodynamic model): a torpedo vehicle with
//! unicycle kinematics in the horizontal plane, first-order speed and yaw-rate responses to
//! propeller and rudder, and a second-order pitch response with restoring, plus a holonomic
//! vehicle with mass, quadratic damping and yaw inertia driven by the thrust allocator's wrench.
//! Both are integrated with explicit Euler at the test's step. Their numbers are REMUS-100 /
//! BlueROV2-Heavy-like but deliberately differ from the autopilot's feed-forward.

use nalgebra::{UnitQuaternion, Vector3};
use shoal_math::wrap_pi;

use crate::actuator::{ControlCommand, ThrusterAllocator, ThrusterConfig};
use crate::nav::Navigation;

/// Torpedo-vehicle test model.
#[derive(Debug, Clone, Copy)]
pub struct Torpedo {
    pub pos: Vector3<f64>,
    pub yaw: f64,
    pub pitch: f64,
    pub u: f64,
    pub r: f64,
    pub q: f64,
    /// Water current, NED m/s.
    pub current: Vector3<f64>,
}

impl Torpedo {
    pub fn new(pos: Vector3<f64>, yaw: f64, u: f64) -> Self {
        Self {
            pos,
            yaw,
            pitch: 0.0,
            u,
            r: 0.0,
            q: 0.0,
            current: Vector3::zeros(),
        }
    }

    pub fn attitude(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_euler_angles(0.0, self.pitch, self.yaw)
    }

    /// Over-ground velocity, NED.
    pub fn velocity_nav(&self) -> Vector3<f64> {
        self.attitude() * Vector3::new(self.u, 0.0, 0.0) + self.current
    }

    /// What the vehicle's own sensors would report (perfect sensors).
    pub fn nav(&self) -> Navigation {
        let att = self.attitude();
        Navigation {
            position: self.pos,
            depth: self.pos.z,
            attitude: att,
            velocity_body: att.inverse() * self.velocity_nav(),
            angular_velocity_body: Vector3::new(0.0, self.q, self.r),
            water_velocity_body: Some(Vector3::new(self.u, 0.0, 0.0)),
        }
    }

    /// Advance by `dt` under `cmd` (Prestero-like signs: positive rudder turns to port, positive
    /// elevator pitches nose down).
    pub fn step(&mut self, cmd: &ControlCommand, dt: f64) {
        let ControlCommand::Torpedo {
            propeller_rate,
            rudder,
            elevator,
        } = *cmd
        else {
            panic!("torpedo model needs a torpedo command");
        };
        let u_ss = propeller_rate * 1.45 / (1500.0 * std::f64::consts::TAU / 60.0);
        let eff = (self.u / 1.5) * (self.u / 1.5).abs();
        let u_dot = (u_ss - self.u) / 3.0;
        let r_dot = (-1.2 * rudder * eff - self.r) / 1.0;
        let q_dot = (-0.8 * elevator * eff - 0.7 * self.pitch.sin() - self.q) / 1.0;
        let v = self.velocity_nav();
        self.pos += v * dt;
        self.yaw = wrap_pi(self.yaw + self.r * dt);
        self.pitch += self.q * dt;
        self.u += u_dot * dt;
        self.r += r_dot * dt;
        self.q += q_dot * dt;
    }
}

/// Holonomic (BlueROV2-Heavy-like) test model: roll and pitch stay level.
#[derive(Debug, Clone)]
pub struct Holonomic {
    pub pos: Vector3<f64>,
    pub yaw: f64,
    /// Body-frame velocity over water.
    pub v: Vector3<f64>,
    pub r: f64,
    pub current: Vector3<f64>,
    allocator: ThrusterAllocator,
}

impl Holonomic {
    pub fn new(pos: Vector3<f64>, yaw: f64) -> Self {
        Self {
            pos,
            yaw,
            v: Vector3::zeros(),
            r: 0.0,
            current: Vector3::zeros(),
            allocator: ThrusterAllocator::new(ThrusterConfig::bluerov2_heavy()).unwrap(),
        }
    }

    pub fn attitude(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_euler_angles(0.0, 0.0, self.yaw)
    }

    pub fn velocity_nav(&self) -> Vector3<f64> {
        self.attitude() * self.v + self.current
    }

    pub fn nav(&self) -> Navigation {
        let att = self.attitude();
        Navigation {
            position: self.pos,
            depth: self.pos.z,
            attitude: att,
            velocity_body: att.inverse() * self.velocity_nav(),
            angular_velocity_body: Vector3::new(0.0, 0.0, self.r),
            water_velocity_body: Some(self.v),
        }
    }

    pub fn step(&mut self, cmd: &ControlCommand, dt: f64) {
        let ControlCommand::Thrusters { thrust, .. } = cmd else {
            panic!("holonomic model needs thruster commands");
        };
        let tau = self.allocator.wrench(thrust);
        let mass = Vector3::new(19.9, 20.6, 32.2);
        let d = Vector3::new(141.0, 217.0, 190.0);
        // A slightly positive net buoyancy (−2 N along z) the depth integral must hold.
        let f = Vector3::new(tau[0], tau[1], tau[2] - 2.0);
        let v_dot = Vector3::new(
            (f.x - d.x * self.v.x * self.v.x.abs() - 4.0 * self.v.x) / mass.x,
            (f.y - d.y * self.v.y * self.v.y.abs() - 4.0 * self.v.y) / mass.y,
            (f.z - d.z * self.v.z * self.v.z.abs() - 4.0 * self.v.z) / mass.z,
        );
        let r_dot = (tau[5] - 1.5 * self.r * self.r.abs() - 0.5 * self.r) / 0.6;
        self.pos += self.velocity_nav() * dt;
        self.yaw = wrap_pi(self.yaw + self.r * dt);
        self.v += v_dot * dt;
        self.r += r_dot * dt;
    }
}

/// Either test model.
#[derive(Debug, Clone)]
pub enum Vehicle {
    T(Torpedo),
    H(Holonomic),
}

impl Vehicle {
    pub fn nav(&self) -> Navigation {
        match self {
            Self::T(v) => v.nav(),
            Self::H(v) => v.nav(),
        }
    }
    pub fn step(&mut self, cmd: &ControlCommand, dt: f64) {
        match self {
            Self::T(v) => v.step(cmd, dt),
            Self::H(v) => v.step(cmd, dt),
        }
    }
    pub fn pos(&self) -> Vector3<f64> {
        match self {
            Self::T(v) => v.pos,
            Self::H(v) => v.pos,
        }
    }
    pub fn yaw(&self) -> f64 {
        match self {
            Self::T(v) => v.yaw,
            Self::H(v) => v.yaw,
        }
    }
    /// `world_from_body` (truth).
    pub fn pose(&self) -> shoal_math::Pose {
        let att = match self {
            Self::T(v) => v.attitude(),
            Self::H(v) => v.attitude(),
        };
        shoal_math::Pose::from_parts(nalgebra::Translation3::from(self.pos()), att)
    }
}

/// A simulated camera + estimator for the tests: every `every` steps, if the target's pattern is
/// inside the camera's cone (`half_fov`) and between `min_range` and `max_range`, and the test
/// does not occlude it, the true `camera_from_pattern` plus Gaussian noise is queued for delivery
/// `latency` steps later, stamped with its capture time.
pub struct Vision {
    pub geometry: crate::filter::FilterGeometry,
    pub every: usize,
    pub latency: usize,
    pub half_fov: f64,
    pub min_range: f64,
    pub max_range: f64,
    pub sigma: nalgebra::Vector6<f64>,
    rng: rand::rngs::Xoshiro256PlusPlus,
    queue: std::collections::VecDeque<(usize, crate::filter::PoseMeasurement)>,
}

impl Vision {
    pub fn new(geometry: crate::filter::FilterGeometry, seed: u64) -> Self {
        use rand::SeedableRng;
        Self {
            geometry,
            every: 2,
            latency: 2,
            half_fov: 30f64.to_radians(),
            min_range: 0.5,
            max_range: 30.0,
            sigma: crate::filter::tests::sigma6(),
            rng: rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed),
            queue: std::collections::VecDeque::new(),
        }
    }

    /// Capture at step `k` (time `t`) and return what is delivered at this step.
    pub fn step(
        &mut self,
        k: usize,
        t: f64,
        world_from_own: &shoal_math::Pose,
        world_from_target: &shoal_math::Pose,
        visible: bool,
    ) -> Vec<crate::filter::PoseMeasurement> {
        if visible && k.is_multiple_of(self.every) {
            let truth = crate::filter::tests::true_measurement(
                &self.geometry,
                world_from_own,
                world_from_target,
            );
            let v = truth.translation.vector;
            let angle = (v.x.hypot(v.y)).atan2(v.z);
            let range = v.norm();
            if v.z > 0.0
                && angle <= self.half_fov
                && (self.min_range..=self.max_range).contains(&range)
            {
                let m = crate::filter::PoseMeasurement {
                    stamp: t,
                    camera_from_pattern: crate::filter::tests::perturb(
                        &truth,
                        &self.sigma,
                        &mut self.rng,
                    ),
                    covariance: Some(nalgebra::Matrix6::from_diagonal(
                        &self.sigma.component_mul(&self.sigma),
                    )),
                };
                self.queue.push_back((k + self.latency, m));
            }
        }
        let mut out = Vec::new();
        while self.queue.front().is_some_and(|(due, _)| *due <= k) {
            if let Some((_, m)) = self.queue.pop_front() {
                out.push(m);
            }
        }
        out
    }
}
