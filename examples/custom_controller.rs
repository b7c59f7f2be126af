//! Plug your own controller into the closed loop through the [`shoal_control::Controller`] trait.
//!
//! `PurePursuit` is a deliberately simple follower: it steers straight at the vehicle it
//! watches (line-of-sight heading), matches that vehicle's estimated speed plus a gain on the
//! range error, and holds its depth. Like the built-in `FormationFollower` it sees only its own
//! navigation and the filtered relative estimate of the watched vehicle
//! ([`ControlInput::track`], fed by the rendered camera view and the VIOVG estimator), never
//! truth; its command goes through the REMUS 100 autopilot ([`Autopilot::remus100`]).
//!
//! The example runs `worlds/formation_line3.toml`, cut to 30 s, twice: once as shipped, once with
//! follower `f1`'s controller replaced by `PurePursuit` (`Sim::set_controller`), and prints the
//! formation figures (truth, after a 10 s settling time) of both runs side by side.
//!
//! Run it with:
//!
//! ```text
//! cargo run --release -p shoal_sim --example custom_controller
//! ```

use std::path::PathBuf;

use shoal_control::{
    Autopilot, ControlError, ControlInput, ControlOutput, ControlStatus, Controller, Demand, Mode,
    StatusErrors, TrackState,
};
use shoal_math::wrap_pi;
use shoal_sim::{FormationMetrics, NullRecorder, Sim};
use shoal_world::world::{World, load_world};

/// A pure-pursuit follower: head for the watched vehicle, keep `range_m` to it.
struct PurePursuit {
    /// The watched vehicle's index in the world (the id its track carries).
    target: usize,
    range_m: f64,
    /// Extra speed per metre of range error, 1/s.
    range_gain: f64,
    min_speed: f64,
    max_speed: f64,
    /// Closer than this, only `min_speed` (never drive into the vehicle ahead), m.
    min_range_m: f64,
    /// A track older than this is not steered on, s.
    max_staleness_s: f64,
    autopilot: Autopilot,
}

impl PurePursuit {
    fn new(target: usize, range_m: f64) -> Result<Self, ControlError> {
        Ok(Self {
            target,
            range_m,
            range_gain: 0.4,
            min_speed: 0.5,
            max_speed: 2.0,
            min_range_m: 2.5,
            max_staleness_s: 1.0,
            autopilot: Autopilot::remus100()?,
        })
    }
}

impl Controller for PurePursuit {
    fn step(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let nav = input.nav;
        let mut errors = StatusErrors::default();
        let track = input
            .track(self.target)
            .filter(|t| t.state == TrackState::Tracking && t.staleness <= self.max_staleness_s);
        let (demand, mode) = if let Some(t) = track {
            // `t.position`: the watched vehicle relative to us, NED axes, m (estimated).
            let range = t.horizontal_range();
            let range_error = range - self.range_m;
            let target_speed = t.velocity.xy().norm();
            let speed = if range < self.min_range_m {
                self.min_speed
            } else {
                (target_speed + self.range_gain * range_error).clamp(self.min_speed, self.max_speed)
            };
            errors.range = Some(t.range());
            errors.range_error = Some(range_error);
            (
                Demand::Course {
                    speed,
                    heading: t.position.y.atan2(t.position.x),
                    depth: nav.depth + t.position.z,
                },
                Mode::Formation,
            )
        } else {
            // No usable estimate: hold depth and heading, slowly.
            (
                Demand::Course {
                    speed: self.min_speed,
                    heading: nav.yaw(),
                    depth: nav.depth,
                },
                Mode::Hold,
            )
        };
        if let Demand::Course { heading, depth, .. } = demand {
            errors.heading = Some(wrap_pi(heading - nav.yaw()));
            errors.depth = Some(depth - nav.depth);
        }
        ControlOutput {
            command: self.autopilot.command(&demand, nav, input.dt),
            status: ControlStatus {
                mode,
                demand,
                errors,
                notes: Vec::new(),
            },
        }
    }

    fn name(&self) -> &'static str {
        "pure_pursuit"
    }
}

fn run(world: &World, custom: bool) -> Result<Vec<FormationMetrics>, Box<dyn std::error::Error>> {
    let mut sim = Sim::new(world)?;
    if custom {
        let leader = world
            .vehicles
            .iter()
            .position(|v| v.name == "leader")
            .ok_or("no vehicle `leader`")?;
        sim.set_controller("f1", Box::new(PurePursuit::new(leader, 5.0)?))?;
    }
    while !sim.finished() {
        sim.step(&mut NullRecorder)?;
    }
    let s = sim.summary(None)?;
    println!(
        "{}: success {} ({})",
        if custom { "pure pursuit" } else { "built-in" },
        s.success,
        s.reasons.join("; ")
    );
    Ok(sim.formation_metrics())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/formation_line3.toml");
    let mut world = load_world(&path)?;
    world.simulation.duration_s = 30.0;
    if let Some(goal) = world.goal.as_mut() {
        goal.settle_s = 10.0;
    }
    let builtin = run(&world, false)?;
    let custom = run(&world, true)?;

    let fmt = |x: Option<f64>| x.map_or_else(|| "-".into(), |v| format!("{v:.3}"));
    println!(
        "\n{:<8} {:<13} {:>14} {:>14} {:>12} {:>14} {:>9}",
        "vehicle",
        "f1 controller",
        "range RMS (m)",
        "(in turns, m)",
        "max |e| (m)",
        "bearing (deg)",
        "poses"
    );
    for (label, metrics) in [("built-in", &builtin), ("pursuit", &custom)] {
        for m in metrics {
            let l = &m.links[0];
            println!(
                "{:<8} {:<13} {:>14} {:>14} {:>12} {:>14} {:>9}",
                m.vehicle,
                label,
                fmt(l.range_rms_straight_m),
                fmt(l.range_rms_turn_m),
                fmt(l.range_error_max_m),
                fmt(l.bearing_rms_straight_rad.map(f64::to_degrees)),
                format!("{}/{}", l.detections, l.frames),
            );
        }
    }
    Ok(())
}
