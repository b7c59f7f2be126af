//! Build a closed-loop world in code, run it with [`shoal_sim::Sim`] and read the results —
//! without the `shoal` CLI.
//!
//! It loads `worlds/formation_line3.toml` (a leader on a lawnmower, two followers in a 5 m chain,
//! each steering only on what its nose camera sees), then changes it in code: a 30 s run instead
//! of 180 s, figures counted from t = 10 s, murkier water (c = 0.25 m⁻¹ instead of 0.15) and the
//! second follower starting 1 m to starboard of its slot. It steps the loop, keeps a trajectory
//! row every 5 s and prints the verdict and the formation figures (computed from truth after the
//! fact; the controllers never see truth). A leg counts as straight 10 s after the watched
//! vehicle last turned; the leader spends its first seconds crabbing into the 0.2 m/s current,
//! so a run much shorter than 30 s has only "turn" samples.
//!
//! Run it with:
//!
//! ```text
//! cargo run --release -p shoal_sim --example build_world_in_code
//! ```
//!
//! Edits made in code are not checked the way `load_world` checks a file (a follower that cannot
//! see its leader, say); to have them checked, edit the TOML text instead and parse it with
//! `shoal_world::world::parse_world(&SourceFile::from_text(path, text))`.

use std::path::PathBuf;

use shoal_optics::water::DEFAULT_SCATTERING_ALBEDO;
use shoal_sim::{NullRecorder, Sim};
use shoal_world::world::load_world;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/formation_line3.toml");
    let mut world = load_world(&path)?;

    // Change the world in code.
    world.simulation.duration_s = 30.0;
    if let Some(goal) = world.goal.as_mut() {
        goal.settle_s = 10.0; // the figures count from t = 10 s
    }
    world.water.attenuation_per_m = 0.25;
    world.water.scattering_per_m = DEFAULT_SCATTERING_ALBEDO * 0.25;
    world.water.validate()?;
    let f2 = world
        .vehicles
        .iter_mut()
        .find(|v| v.name == "f2")
        .ok_or("formation_line3.toml has no vehicle `f2`")?;
    f2.world_from_body.translation.vector.y += 1.0; // NED: +y is east, to starboard here

    // Run it. `NullRecorder` discards what the loop reports; `shoal_rerun` or your own
    // `shoal_sim::Recorder` can keep it.
    let mut sim = Sim::new(&world)?;
    let mut recorder = NullRecorder;
    let every = (5.0 * world.simulation.physics_rate_hz).round() as u64;
    println!("   t  vehicle      x (m)    y (m)    z (m)  yaw (deg)");
    while !sim.finished() {
        let (step, _) = sim.progress();
        if step.is_multiple_of(every) {
            for row in sim.record(&mut recorder)? {
                let [x, y, z, _, _, yaw, ..] = row.truth;
                println!(
                    "{:4.1}  {:<8} {x:8.2} {y:8.2} {z:8.2} {yaw:10.1}",
                    row.t, row.vehicle
                );
            }
        }
        sim.step(&mut recorder)?;
    }

    // Read the results.
    let summary = sim.summary(None)?;
    println!(
        "\nsimulated {:.1} s; success: {}",
        summary.simulated_s, summary.success
    );
    for reason in &summary.reasons {
        println!("  - {reason}");
    }
    println!("headline metrics:");
    for (name, value) in &summary.metrics {
        println!("  {name:<28} {value:.3}");
    }
    for m in sim.formation_metrics() {
        for link in &m.links {
            println!(
                "{} watching {}: {}/{} frames with a pose, range RMS {} m (straight) {} m (turns), \
                 bearing RMS {} deg, longest gap {:.2} s",
                m.vehicle,
                link.target,
                link.detections,
                link.frames,
                fmt(link.range_rms_straight_m),
                fmt(link.range_rms_turn_m),
                fmt(link.bearing_rms_straight_rad.map(f64::to_degrees)),
                link.longest_gap_s,
            );
        }
    }
    if let Some((d, t, a, b)) = sim.min_separation() {
        println!("closest approach: {d:.2} m between {a} and {b} at t = {t:.1} s");
    }
    let timing = sim.timing();
    println!(
        "wall time {:.1} s (render {:.1}, estimate {:.1}, physics {:.1}), {} frames",
        timing.total_s, timing.render_s, timing.estimate_s, timing.physics_s, timing.frames
    );
    Ok(())
}

fn fmt(x: Option<f64>) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.3}"))
}
