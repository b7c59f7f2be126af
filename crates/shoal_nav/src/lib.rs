//! shoal_nav: what a vehicle knows about itself. The onboard navigation model of one vehicle —
//! AHRS (roll, pitch, heading with bias and random walk; gyrocompass or magnetic), DVL
//! (bottom track with scale factor, bias and noise; water track; bottom lock within an
//! altitude window), pressure depth, rate gyros, accelerometers (contact sensing), optional
//! USBL fixes (rate, latency, noise growing with range) — and the vehicle's own
//! dead-reckoning filter that turns the readings into the position and velocity its
//! controllers get (Paull et al. 2014, "AUV navigation and localization: a review", IEEE J.
//! Oceanic Eng. 39(1)). Also the docking station's latch sensor.
//!
//! Pure: no I/O, no clock (time is a parameter), noise from seeded `Xoshiro256PlusPlus`
//! streams, one per sensor. Truth enters only as a [`TruthSample`] handed to the sensors;
//! the [`DeadReckoning`] filter's only input is [`SensorReadings`].

pub mod filter;
pub mod latch;
pub mod model;
pub mod params;
pub mod sensors;

pub use filter::{DeadReckoning, NavSolution};
pub use latch::{LatchParams, LatchSensor};
pub use model::{NavOutput, OnboardNav};
pub use params::{HeadingReference, NavClass, NavParamError, NavParams};
pub use sensors::{AccelerationFromVelocity, SensorReadings, Sensors, TruthSample, stream_seed};
