//! One vehicle's onboard navigation: the sensors stage ([`Sensors`]: truth in, readings out)
//! followed by the vehicle's own filter ([`DeadReckoning`]: readings in, solution out). The
//! truth enters only through [`OnboardNav::step`]'s `TruthSample` and reaches the solution only
//! through the readings.

use crate::filter::{DeadReckoning, NavSolution};
use crate::params::{NavParamError, NavParams};
use crate::sensors::{SensorReadings, Sensors, TruthSample};

/// What one step of the onboard navigation gives: the readings (for logs and tests) and the
/// solution the controllers get.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavOutput {
    pub readings: SensorReadings,
    pub solution: NavSolution,
}

/// Sensors and filter of one vehicle.
#[derive(Debug, Clone)]
pub struct OnboardNav {
    params: NavParams,
    sensors: Sensors,
    filter: DeadReckoning,
}

impl OnboardNav {
    /// Start at the launch: the filter starts at the true position plus the initial position
    /// error (the vehicle's launch fix); `seed` is this vehicle's navigation seed.
    pub fn start(
        params: NavParams,
        seed: u64,
        launch: &TruthSample,
    ) -> Result<Self, NavParamError> {
        params.validate()?;
        let start =
            launch.world_from_body.translation.vector + params.initial_error.position_offset_m;
        Ok(Self {
            params,
            sensors: Sensors::new(&params, seed),
            filter: DeadReckoning::new(params.filter, params.imu.contact_threshold_mps2, start),
        })
    }

    #[must_use]
    pub fn params(&self) -> &NavParams {
        &self.params
    }

    /// The sensors (their drawn biases, for reports).
    #[must_use]
    pub fn sensors(&self) -> &Sensors {
        &self.sensors
    }

    /// Sample the sensors at `t_s` (non-decreasing) and update the filter.
    pub fn step(&mut self, t_s: f64, truth: &TruthSample) -> NavOutput {
        let readings = self.sensors.sample(t_s, truth);
        let solution = self.filter.update(&readings);
        NavOutput { readings, solution }
    }
}
