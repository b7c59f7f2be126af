//! The docking station's latch sensor and the docking link that tells the vehicle: the station
//! reports `latched` when the nose has been held in the cradle for a debounce time (a limit
//! switch on the latch; docking stations that latch the vehicle: Stokey et al., "Enabling
//! technologies for REMUS docking", IEEE J. Oceanic Eng. 26(4), 2001), and the vehicle learns each change of state after
//! the link's latency. What "held" means physically is decided by the sim's sensors stage
//! from the physics (the nose inside the cradle and the latch closed); nothing else of the
//! truth passes.

use std::collections::VecDeque;

/// Latch sensor and docking-link timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatchParams {
    /// The nose must be held this long before the switch reports it, s (contact bounce).
    pub debounce_s: f64,
    /// Time for a state change to reach the vehicle over the docking link, s.
    pub link_latency_s: f64,
}

impl Default for LatchParams {
    /// 0.2 s of debounce (a mechanical limit switch settles in tens of ms; a nose bouncing in
    /// the cradle for a few hundred); 0.5 s of link latency: one short acoustic-modem packet
    /// at metres of range, where the sound's travel time (ms) is negligible.
    fn default() -> Self {
        Self {
            debounce_s: 0.2,
            link_latency_s: 0.5,
        }
    }
}

/// The station's latch switch and what the vehicle knows of it.
#[derive(Debug, Clone)]
pub struct LatchSensor {
    params: LatchParams,
    held_since_s: Option<f64>,
    station_reports: bool,
    in_flight: VecDeque<(f64, bool)>,
    vehicle_knows: bool,
}

impl LatchSensor {
    #[must_use]
    pub fn new(params: LatchParams) -> Self {
        Self {
            params,
            held_since_s: None,
            station_reports: false,
            in_flight: VecDeque::new(),
            vehicle_knows: false,
        }
    }

    /// Whether the station's switch reports `latched` now.
    #[must_use]
    pub fn station_reports(&self) -> bool {
        self.station_reports
    }

    /// Step at `t_s` with whether the nose is physically held; returns whether the vehicle
    /// believes it is latched.
    pub fn step(&mut self, t_s: f64, nose_held: bool) -> bool {
        self.held_since_s = if nose_held {
            Some(self.held_since_s.unwrap_or(t_s))
        } else {
            None
        };
        let reports = self
            .held_since_s
            .is_some_and(|t0| t_s - t0 + 1e-9 >= self.params.debounce_s);
        if reports != self.station_reports {
            self.station_reports = reports;
            self.in_flight
                .push_back((t_s + self.params.link_latency_s, reports));
        }
        while let Some(&(at, state)) = self.in_flight.front() {
            if at > t_s + 1e-9 {
                break;
            }
            self.vehicle_knows = state;
            self.in_flight.pop_front();
        }
        self.vehicle_knows
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Held from t = 1 s: the switch reports at 1.2 s, the vehicle knows at 1.7 s; a bounce
    /// shorter than the debounce is never reported; a release is learnt after the latency.
    #[test]
    fn debounce_and_link_latency() {
        let mut l = LatchSensor::new(LatchParams::default());
        let mut first_known = None;
        let mut first_reported = None;
        for k in 0..400 {
            let t = f64::from(k) * 0.01;
            // A 0.1 s bounce at 0.5 s, held from 1.0 s to 3.0 s.
            let held = (0.5..0.6).contains(&t) || (1.0..3.0).contains(&t);
            let knows = l.step(t, held);
            if l.station_reports() && first_reported.is_none() {
                first_reported = Some(t);
            }
            if knows && first_known.is_none() {
                first_known = Some(t);
            }
            if t < 1.0 {
                assert!(!knows && !l.station_reports(), "bounce reported at {t}");
            }
            if (3.0 + 0.5 + 0.01..4.0).contains(&t) {
                assert!(!knows, "release not learnt at {t}");
            }
        }
        assert!((first_reported.unwrap() - 1.2).abs() < 1e-9);
        assert!((first_known.unwrap() - 1.7).abs() < 1e-9);
    }
}
