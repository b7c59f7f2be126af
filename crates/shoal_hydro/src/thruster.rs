//! Thrusters and propellers (Fossen 2011, §9.2 in its simplest, quadratic form): a rotor turning
//! at rate n (rad/s) gives thrust T = k_T n|n| along its direction and a reaction torque
//! Q = k_Q n|n| about it. The rotor follows its command through first-order dynamics
//! (time constant τ_n, integrated exactly over a step), after a dead band and a rate saturation.
//! The thrust map is static (no advance-ratio dependence): vehicle files state the thrust at a
//! given rate, as the REMUS trial does (3.86 N at 1500 rpm, Prestero 2001).

use crate::{HydroError, Vector3, Vector6};

/// One thruster or propeller on the body.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ThrusterParams {
    /// Where the thrust acts, body frame, m.
    pub position: Vector3,
    /// Unit direction of positive thrust, body frame.
    pub direction: Vector3,
    /// k_T for n ≥ 0, N/(rad/s)².
    pub thrust_coeff: f64,
    /// k_T for n < 0 (many propellers are weaker astern), N/(rad/s)².
    pub thrust_coeff_reverse: f64,
    /// k_Q: reaction torque on the vehicle about `direction`, N m/(rad/s)² (signed).
    pub torque_coeff: f64,
    /// Rotor time constant τ_n, s (0: the rotor follows its command at once).
    pub time_constant: f64,
    /// |n| saturation, rad/s.
    pub max_rate: f64,
    /// Commands with |n| below this give n = 0, rad/s.
    pub dead_band: f64,
}

impl ThrusterParams {
    /// Check the parameters; the direction is normalised.
    pub fn validated(mut self) -> Result<Self, HydroError> {
        let numbers = [
            self.thrust_coeff,
            self.thrust_coeff_reverse,
            self.torque_coeff,
            self.time_constant,
            self.max_rate,
            self.dead_band,
        ];
        if numbers
            .iter()
            .chain(self.position.iter())
            .chain(self.direction.iter())
            .any(|x| !x.is_finite())
        {
            return Err(HydroError::NonFinite {
                what: "thruster".into(),
            });
        }
        let norm = self.direction.norm();
        if norm < 1e-9 {
            return Err(HydroError::Invalid {
                what: "thruster direction".into(),
                message: "has zero length; give the unit vector of positive thrust".into(),
            });
        }
        self.direction /= norm;
        if self.time_constant < 0.0 || self.max_rate <= 0.0 || self.dead_band < 0.0 {
            return Err(HydroError::Invalid {
                what: "thruster".into(),
                message: "time constant and dead band must be ≥ 0 and the maximum rate > 0".into(),
            });
        }
        Ok(self)
    }

    /// The rate the rotor is driven toward: dead band, then saturation.
    #[must_use]
    #[inline]
    pub fn effective_command(&self, command: f64) -> f64 {
        if !command.is_finite() || command.abs() < self.dead_band {
            0.0
        } else {
            command.clamp(-self.max_rate, self.max_rate)
        }
    }

    /// Rotor rate after `dt` seconds from `rate` under `command` (exact first-order step).
    #[must_use]
    #[inline]
    pub fn step_rate(&self, rate: f64, command: f64, dt: f64) -> f64 {
        let target = self.effective_command(command);
        if self.time_constant <= 0.0 {
            return target;
        }
        target + (rate - target) * (-dt / self.time_constant).exp()
    }

    /// Thrust (N) at rotor rate `rate` (rad/s).
    #[must_use]
    #[inline]
    pub fn thrust(&self, rate: f64) -> f64 {
        let k = if rate >= 0.0 {
            self.thrust_coeff
        } else {
            self.thrust_coeff_reverse
        };
        k * rate * rate.abs()
    }

    /// Force and moment on the body at rotor rate `rate`: `[T d; r × T d + Q d]`.
    #[must_use]
    #[inline]
    pub fn wrench(&self, rate: f64) -> Vector6 {
        let f = self.direction * self.thrust(rate);
        let q = self.direction * (self.torque_coeff * rate * rate.abs());
        crate::join(&f, &(self.position.cross(&f) + q))
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values: zero and clamps are exact by construction
mod tests {
    use super::*;

    fn remus_prop() -> ThrusterParams {
        let n = 1500.0 * std::f64::consts::TAU / 60.0;
        ThrusterParams {
            position: Vector3::new(-0.65, 0.0, 0.0),
            direction: Vector3::new(2.0, 0.0, 0.0),
            thrust_coeff: 3.86 / (n * n),
            thrust_coeff_reverse: 3.86 / (n * n),
            torque_coeff: -0.543 / (n * n),
            time_constant: 0.2,
            max_rate: n * 1.1,
            dead_band: 1.0,
        }
        .validated()
        .unwrap()
    }

    #[test]
    fn thrust_and_torque_at_trial_rate() {
        let p = remus_prop();
        let n = 1500.0 * std::f64::consts::TAU / 60.0;
        let w = p.wrench(n);
        assert!((w[0] - 3.86).abs() < 1e-12);
        assert!((w[3] + 0.543).abs() < 1e-12);
        assert!(
            w[4].abs() < 1e-12 && w[5].abs() < 1e-12,
            "thrust on the axis makes no moment"
        );
        assert!(p.wrench(-n)[0] < 0.0);
    }

    #[test]
    fn rotor_dynamics_limits_and_dead_band() {
        let p = remus_prop();
        assert_eq!(p.effective_command(0.5), 0.0);
        assert_eq!(p.effective_command(1e6), p.max_rate);
        assert_eq!(p.effective_command(-1e6), -p.max_rate);
        // After one time constant the rotor has covered 1 − 1/e of the way, whatever the step.
        let mut rate = 0.0;
        for _ in 0..100 {
            rate = p.step_rate(rate, 100.0, 0.002);
        }
        assert!((rate - 100.0 * (1.0 - (-1.0_f64).exp())).abs() < 1e-9);
    }

    #[test]
    fn zero_direction_is_refused() {
        let mut p = remus_prop();
        p.direction = Vector3::zeros();
        assert!(p.validated().is_err());
    }
}
