//! A PID controller for the autopilot loops (speed, heading, depth, pitch): derivative on the
//! measurement (no derivative kick on set-point steps), optional first-order filter on that
//! derivative, output limits, and anti-windup by conditional integration (the integrator is
//! frozen while the output is saturated in the direction the error pushes) plus a clamp of the
//! integral term to the output range (Åström & Murray, *Feedback Systems*, 2008, §10.4).

use crate::{ControlError, check_positive};

/// Gains and limits of a [`Pid`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidParams {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain, per second.
    pub ki: f64,
    /// Derivative gain, seconds (acts on the measurement, with a minus sign).
    pub kd: f64,
    /// Lower output limit.
    pub output_min: f64,
    /// Upper output limit.
    pub output_max: f64,
    /// Time constant of the first-order filter on the finite-difference derivative, s
    /// (0 = no filter). Not used when the caller gives a measured rate.
    pub derivative_filter_s: f64,
}

impl PidParams {
    /// A PID with symmetric output limits `±limit`, no derivative filter.
    #[must_use]
    pub fn new(kp: f64, ki: f64, kd: f64, limit: f64) -> Self {
        Self {
            kp,
            ki,
            kd,
            output_min: -limit,
            output_max: limit,
            derivative_filter_s: 0.0,
        }
    }

    /// Check gains are finite and non-negative and the limits ordered.
    pub fn validate(&self, what: &str) -> Result<(), ControlError> {
        for (name, v) in [
            ("kp", self.kp),
            ("ki", self.ki),
            ("kd", self.kd),
            ("derivative_filter_s", self.derivative_filter_s),
        ] {
            crate::check_range(&format!("{what}.{name}"), v, 0.0, f64::MAX)?;
        }
        if !self.output_min.is_finite() || !self.output_max.is_finite() {
            return Err(ControlError::NonFinite {
                what: format!("{what}.output_min/output_max"),
            });
        }
        check_positive(
            &format!("{what}.output_max - output_min"),
            self.output_max - self.output_min,
        )
    }
}

/// A PID controller's state. See the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct Pid {
    /// The gains and limits.
    pub params: PidParams,
    integral: f64,
    last_measurement: Option<f64>,
    filtered_rate: f64,
}

impl Pid {
    /// A PID at rest (zero integral).
    #[must_use]
    pub fn new(params: PidParams) -> Self {
        Self {
            params,
            integral: 0.0,
            last_measurement: None,
            filtered_rate: 0.0,
        }
    }

    /// Forget the integral and the derivative memory.
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.last_measurement = None;
        self.filtered_rate = 0.0;
    }

    /// The integral term's current contribution `ki ∫e dt`.
    #[must_use]
    pub fn integral_term(&self) -> f64 {
        self.params.ki * self.integral
    }

    /// One step on `error = setpoint − measurement`, with the derivative estimated by finite
    /// differences of `measurement` (filtered by `derivative_filter_s`). `feedforward` is added
    /// before saturation. `dt ≤ 0` gives the output without advancing the state.
    pub fn update(&mut self, setpoint: f64, measurement: f64, feedforward: f64, dt: f64) -> f64 {
        let rate = self.measured_rate(measurement, dt);
        self.update_with_rate(setpoint - measurement, rate, feedforward, dt)
    }

    /// The filtered finite-difference rate of `measurement`; advances the derivative memory
    /// when `dt > 0`.
    fn measured_rate(&mut self, measurement: f64, dt: f64) -> f64 {
        let rate = match self.last_measurement {
            Some(prev) if dt > 0.0 => {
                let raw = (measurement - prev) / dt;
                let tf = self.params.derivative_filter_s;
                let alpha = if tf > 0.0 { dt / (tf + dt) } else { 1.0 };
                self.filtered_rate += alpha * (raw - self.filtered_rate);
                self.filtered_rate
            }
            _ => self.filtered_rate,
        };
        if dt > 0.0 {
            self.last_measurement = Some(measurement);
        }
        rate
    }

    /// [`Pid::update`] with the output further limited to `[lo, hi]` for this step, e.g. the
    /// actuator's range minus a feed-forward the caller adds outside. The anti-windup sees the
    /// narrower limit, so the integral does not wind up while the actuator, not this output,
    /// is saturated.
    pub fn update_within(
        &mut self,
        setpoint: f64,
        measurement: f64,
        lo: f64,
        hi: f64,
        dt: f64,
    ) -> f64 {
        let lo = lo.max(self.params.output_min);
        let hi = hi.min(self.params.output_max).max(lo);
        let rate = self.measured_rate(measurement, dt);
        self.step(setpoint - measurement, rate, 0.0, dt, lo, hi)
    }

    /// One step on an error the caller computed (e.g. a wrapped heading error) with the measured
    /// rate of the controlled variable (e.g. the gyro yaw rate): `u = kp e + ki ∫e − kd ẏ + ff`.
    pub fn update_with_rate(
        &mut self,
        error: f64,
        measurement_rate: f64,
        feedforward: f64,
        dt: f64,
    ) -> f64 {
        let (lo, hi) = (self.params.output_min, self.params.output_max);
        self.step(error, measurement_rate, feedforward, dt, lo, hi)
    }

    /// The PID step with output limits `[lo, hi]`, which the anti-windup and the integral's
    /// clamp use too.
    fn step(
        &mut self,
        error: f64,
        measurement_rate: f64,
        feedforward: f64,
        dt: f64,
        lo: f64,
        hi: f64,
    ) -> f64 {
        let p = &self.params;
        if !error.is_finite() || !measurement_rate.is_finite() || !feedforward.is_finite() {
            // Never propagate NaN into the actuators: hold the integral, command the safe mid.
            return (0.0_f64).clamp(lo, hi);
        }
        let unsat_without_i = p.kp * error - p.kd * measurement_rate + feedforward;
        let unsat = unsat_without_i + p.ki * self.integral;
        let saturated_high = unsat > hi;
        let saturated_low = unsat < lo;
        // Conditional integration: freeze while saturated in the direction the error pushes.
        let winding = (saturated_high && error > 0.0) || (saturated_low && error < 0.0);
        if dt > 0.0 && p.ki > 0.0 && !winding {
            self.integral += error * dt;
            // Clamp: the integral term alone never exceeds the output range.
            let i_max = hi.max(0.0) / p.ki;
            let i_min = lo.min(0.0) / p.ki;
            self.integral = self.integral.clamp(i_min, i_max);
        }
        (unsat_without_i + p.ki * self.integral).clamp(lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// A first-order plant ẏ = (−y + u)/τ under PI control reaches its set point (no steady-state
    /// error thanks to the integrator) and the output stays inside its limits.
    #[test]
    fn pi_removes_steady_state_error() {
        let mut pid = Pid::new(PidParams::new(2.0, 1.0, 0.0, 5.0));
        let (mut y, dt, tau, disturbance) = (0.0, 0.01, 1.0, -0.5);
        for _ in 0..3000 {
            let u = pid.update(1.0, y, 0.0, dt);
            assert!((-5.0..=5.0).contains(&u));
            y += dt * (-y + u + disturbance) / tau;
        }
        assert_relative_eq!(y, 1.0, epsilon = 1e-3);
    }

    /// Anti-windup: while the actuator is saturated for a long time, the integral does not wind
    /// up, so when the set point comes back into reach the overshoot is small. Without the
    /// anti-windup logic (a naive integrator) the same scenario overshoots far more.
    #[test]
    fn anti_windup_limits_overshoot() {
        fn run(anti_windup: bool) -> f64 {
            let params = PidParams::new(1.0, 0.5, 0.0, 1.0);
            let mut pid = Pid::new(params);
            let mut naive_i = 0.0;
            let (mut y, dt, sp) = (0.0, 0.01, 0.5);
            let mut max_y: f64 = f64::MIN;
            for k in 0..6000 {
                // A disturbance the saturated actuator cannot reject for 20 s, then none.
                let d = if k < 2000 { -2.0 } else { 0.0 };
                let u = if anti_windup {
                    pid.update(sp, y, 0.0, dt)
                } else {
                    let e = sp - y;
                    naive_i += e * dt;
                    (params.kp * e + params.ki * naive_i).clamp(-1.0, 1.0)
                };
                y += dt * (-y + u + d);
                if k > 2000 {
                    max_y = max_y.max(y);
                }
            }
            max_y
        }
        let with = run(true);
        let without = run(false);
        assert!(with < 0.8, "peak with anti-windup: {with} (set point 0.5)");
        assert!(
            without > with + 0.1,
            "naive {without} vs anti-windup {with}"
        );
    }

    /// A feed-forward added outside the PID: when the actuator (not the PID's own output) is
    /// at its limit, `update_within` stops the integral winding up, so the actuator leaves its
    /// limit as soon as the set point comes back into reach. Plain `update` with the same
    /// feed-forward outside keeps the actuator pinned for seconds after that.
    #[test]
    fn update_within_respects_an_outer_actuator_limit() {
        fn seconds_pinned_after_release(within: bool) -> f64 {
            // Correction ±1 around a feed-forward of 1; the actuator saturates at 1.2.
            let mut pid = Pid::new(PidParams::new(2.0, 1.0, 0.0, 1.0));
            let (ff, act_max, dt) = (1.0, 1.2, 0.01);
            let (mut y, mut pinned) = (1.0, 0.0);
            for k in 0..6000 {
                // Unreachable set point for 30 s, then one the plant can hold.
                let sp = if k < 3000 { 1.3 } else { 1.0 };
                let c = if within {
                    pid.update_within(sp, y, -10.0 - ff, act_max - ff, dt)
                } else {
                    pid.update(sp, y, 0.0, dt)
                };
                let u = (c + ff).min(act_max);
                if k >= 3000 && u >= act_max - 1e-12 {
                    pinned += dt;
                }
                y += dt * (-y + u);
            }
            pinned
        }
        let within = seconds_pinned_after_release(true);
        let plain = seconds_pinned_after_release(false);
        assert!(
            within < 0.05,
            "pinned {within} s after release with update_within"
        );
        assert!(plain > within + 0.3, "plain {plain} s vs within {within} s");
    }

    /// Derivative on measurement: a set-point step gives no derivative kick (only the kp step),
    /// while a moving measurement is damped by −kd ẏ.
    #[test]
    fn derivative_acts_on_measurement_only() {
        let mut pid = Pid::new(PidParams::new(1.0, 0.0, 10.0, 100.0));
        let _ = pid.update(0.0, 0.0, 0.0, 0.1);
        let u = pid.update(1.0, 0.0, 0.0, 0.1);
        assert_relative_eq!(u, 1.0, epsilon = 1e-12);
        let u2 = pid.update(1.0, 0.1, 0.0, 0.1);
        // kp·0.9 − kd·(0.1/0.1) = 0.9 − 10.
        assert_relative_eq!(u2, 0.9 - 10.0, epsilon = 1e-9);
    }

    /// Non-finite inputs never reach the output; invalid parameters are refused with their name.
    #[test]
    fn nan_and_bad_params() {
        let mut pid = Pid::new(PidParams::new(1.0, 1.0, 0.0, 1.0));
        assert!(pid.update_with_rate(f64::NAN, 0.0, 0.0, 0.1).is_finite());
        let mut bad = PidParams::new(1.0, 0.0, 0.0, 1.0);
        bad.output_max = -2.0;
        assert!(
            bad.validate("heading")
                .unwrap_err()
                .to_string()
                .contains("heading")
        );
        bad = PidParams::new(-1.0, 0.0, 0.0, 1.0);
        assert!(bad.validate("heading").is_err());
    }
}
