//! The open-loop run behind `shoal run`: build the rapier world from a [`World`], hold each
//! vehicle's command schedule, step at the physics rate, record the truth every
//! `record_interval_s` to `trajectory.csv`, and summarise the figures a vehicle check needs
//! (steady speed, roll and pitch offsets, turning diameter, depth change, docking outcomes) in
//! `summary.json`.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use nalgebra::Vector3;
use shoal_dynamics::{Dynamics, StationId, VehicleId};
use shoal_world::vehicle::RPM;
use shoal_world::world::World;

/// What the run produced.
#[derive(Debug)]
pub struct Outcome {
    pub success: bool,
    /// A few lines for stdout.
    pub report: String,
    /// The divergence, if the run stopped early.
    pub error: Option<String>,
}

/// One recorded sample of one vehicle (for the summary figures).
#[derive(Debug, Clone, Copy)]
struct Sample {
    t: f64,
    position: Vector3<f64>,
    speed: f64,
    surge: f64,
    roll: f64,
    pitch: f64,
    yaw: f64,
}

/// Columns after the truth: per actuator, commanded and actual, union over the vehicles.
fn extra_columns(world: &World) -> Vec<String> {
    let mut cols: Vec<String> = Vec::new();
    let mut push = |c: String| {
        if !cols.contains(&c) {
            cols.push(c);
        }
    };
    for v in &world.vehicles {
        for t in &v.vehicle.thruster_names {
            push(format!("{t}_rpm_cmd"));
            push(format!("{t}_rpm"));
        }
        for (f, _) in &v.vehicle.fin_names {
            let movable = v
                .vehicle
                .fins_matching(f)
                .first()
                .is_some_and(|&i| v.vehicle.params.fins[i].max_deflection > 0.0);
            if movable {
                push(format!("{f}_deg_cmd"));
                push(format!("{f}_deg"));
            }
        }
    }
    for s in &world.stations {
        push(format!("dock_{}", s.name));
    }
    cols
}

/// The rapier world of a world file, shared with the closed loop (`shoal_sim::build_dynamics`).
fn build(world: &World) -> anyhow::Result<(Dynamics, Vec<VehicleId>, Vec<StationId>)> {
    let (dynamics, ids, stations) =
        shoal_sim::build_dynamics(world).with_context(|| world.path.display().to_string())?;
    Ok((
        dynamics,
        ids,
        stations.into_iter().map(|(id, _)| id).collect(),
    ))
}

/// Write `out/summary.json` (pretty JSON, newline-terminated); returns its path.
pub fn write_summary(
    out: &Path,
    summary: &serde_json::Value,
) -> anyhow::Result<std::path::PathBuf> {
    let summary_path = out.join("summary.json");
    std::fs::write(&summary_path, serde_json::to_string_pretty(summary)? + "\n")
        .with_context(|| format!("{}: cannot write the file", summary_path.display()))?;
    Ok(summary_path)
}

fn fmt_num(x: f64) -> String {
    // Shortest representation that round-trips: deterministic and exact.
    format!("{x}")
}

/// Run the world and write `out/trajectory.csv` and `out/summary.json`.
pub fn run(world: &World, out: &Path, progress: bool) -> anyhow::Result<Outcome> {
    let (mut dynamics, ids, station_ids) = build(world)?;
    let csv_path = out.join("trajectory.csv");
    let file = std::fs::File::create(&csv_path)
        .with_context(|| format!("{}: cannot create the file", csv_path.display()))?;
    let mut csv = std::io::BufWriter::new(file);
    let extras = extra_columns(world);
    let mut header = String::from("t,vehicle,x,y,z,roll_deg,pitch_deg,yaw_deg,u,v,w,p,q,r");
    for c in &extras {
        header.push(',');
        header.push_str(c);
    }
    writeln!(csv, "{header}").with_context(|| csv_path.display().to_string())?;

    let rate = world.simulation.physics_rate_hz;
    let total_steps = (world.simulation.duration_s * rate).round() as u64;
    let record_every = ((world.simulation.record_interval_s * rate).round() as u64).max(1);
    let bar = if progress {
        let bar = indicatif::ProgressBar::new(total_steps);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{bar:40} {percent:>3}% sim {msg} eta {eta}")
        {
            bar.set_style(style);
        }
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut samples: Vec<Vec<Sample>> = vec![Vec::new(); ids.len()];
    let mut error = None;
    let started = Instant::now();
    let mut step = 0_u64;
    let record = |dynamics: &Dynamics,
                  samples: &mut Vec<Vec<Sample>>,
                  csv: &mut std::io::BufWriter<std::fs::File>,
                  step: u64|
     -> anyhow::Result<()> {
        let t = step as f64 / rate;
        for (k, (id, v)) in ids.iter().zip(&world.vehicles).enumerate() {
            let s = dynamics.vehicle_state(*id)?;
            let p = s.world_from_body.translation.vector;
            let (roll, pitch, yaw) = s.world_from_body.rotation.euler_angles();
            let mut row = format!("{},{}", fmt_num(t), v.name);
            for x in [
                p.x,
                p.y,
                p.z,
                roll.to_degrees(),
                pitch.to_degrees(),
                yaw.to_degrees(),
            ] {
                let _ = write!(row, ",{}", fmt_num(x));
            }
            for x in s.nu.iter() {
                let _ = write!(row, ",{}", fmt_num(*x));
            }
            let cmd = v.commands.at(t);
            for c in &extras {
                row.push(',');
                if let Some(name) = c.strip_suffix("_rpm_cmd") {
                    if let Some(i) = v.vehicle.thruster_index(name) {
                        row.push_str(&fmt_num(cmd.thruster_rates[i] / RPM));
                    }
                } else if let Some(name) = c.strip_suffix("_rpm") {
                    if let Some(i) = v.vehicle.thruster_index(name) {
                        row.push_str(&fmt_num(s.actuators.thruster_rates[i] / RPM));
                    }
                } else if let Some(name) = c.strip_suffix("_deg_cmd") {
                    if let Some(&i) = v.vehicle.fins_matching(name).first() {
                        row.push_str(&fmt_num(cmd.fin_angles[i].to_degrees()));
                    }
                } else if let Some(name) = c.strip_suffix("_deg") {
                    if let Some(&i) = v.vehicle.fins_matching(name).first() {
                        row.push_str(&fmt_num(s.actuators.fin_angles[i].to_degrees()));
                    }
                } else if let Some(station) = c.strip_prefix("dock_")
                    && let Some(si) = world.stations.iter().position(|st| st.name == station)
                {
                    let status = dynamics.docking_status(*id, station_ids[si])?;
                    let _ = write!(row, "{:?}", status.outcome);
                }
            }
            writeln!(csv, "{row}").with_context(|| csv_path.display().to_string())?;
            let lin = Vector3::new(s.nu[0], s.nu[1], s.nu[2]);
            samples[k].push(Sample {
                t,
                position: p,
                speed: lin.norm(),
                surge: s.nu[0],
                roll,
                pitch,
                yaw,
            });
        }
        Ok(())
    };
    record(&dynamics, &mut samples, &mut csv, 0)?;
    while step < total_steps {
        let t = step as f64 / rate;
        for (id, v) in ids.iter().zip(&world.vehicles) {
            dynamics.set_command(*id, v.commands.at(t).clone())?;
        }
        if let Err(e) = dynamics.step() {
            error = Some(format!("{}: {e}", world.path.display()));
            break;
        }
        step += 1;
        if step.is_multiple_of(record_every) || step == total_steps {
            record(&dynamics, &mut samples, &mut csv, step)?;
        }
        if step.is_multiple_of(100) {
            bar.set_position(step);
            bar.set_message(format!("{:.0} s", step as f64 / rate));
        }
    }
    bar.finish_and_clear();
    csv.flush()
        .with_context(|| csv_path.display().to_string())?;
    let wall = started.elapsed().as_secs_f64();
    let simulated = step as f64 / rate;
    let rtf = if wall > 0.0 {
        simulated / wall
    } else {
        f64::INFINITY
    };

    // Figures.
    let window = world
        .goal
        .as_ref()
        .map_or(30.0_f64.min(world.simulation.duration_s), |g| {
            g.steady_window_s
        });
    let mut vehicles_json = Vec::new();
    let mut report = String::new();
    let mut goal_ok = true;
    let mut reasons = Vec::new();
    for (k, (id, v)) in ids.iter().zip(&world.vehicles).enumerate() {
        let s = &samples[k];
        let t_end = s.last().map_or(0.0, |x| x.t);
        let tail: Vec<&Sample> = s.iter().filter(|x| x.t >= t_end - window - 1e-9).collect();
        let n = tail.len().max(1) as f64;
        let mean = |f: &dyn Fn(&Sample) -> f64| tail.iter().map(|x| f(x)).sum::<f64>() / n;
        let steady_speed = mean(&|x| x.speed);
        let steady_surge = mean(&|x| x.surge);
        let mean_roll = mean(&|x| x.roll).to_degrees();
        let mean_pitch = mean(&|x| x.pitch).to_degrees();
        let diameter = turning_diameter(s);
        let first = s.first().map_or(Vector3::zeros(), |x| x.position);
        let last = s.last().map_or(Vector3::zeros(), |x| x.position);
        let mut docking = serde_json::Map::new();
        for (si, st) in world.stations.iter().enumerate() {
            let status = dynamics.docking_status(*id, station_ids[si])?;
            docking.insert(st.name.clone(), serde_json::to_value(status)?);
        }
        vehicles_json.push(serde_json::json!({
            "name": v.name,
            "vehicle_file": v.file.display().to_string(),
            "final_speed_mps": s.last().map_or(0.0, |x| x.speed),
            "steady_window_s": window,
            "steady_speed_mps": steady_speed,
            "steady_surge_mps": steady_surge,
            "mean_roll_deg": mean_roll,
            "mean_pitch_deg": mean_pitch,
            "turning_diameter_m": diameter,
            "depth_change_m": last.z - first.z,
            "final_position_ned": [last.x, last.y, last.z],
            "docking": docking,
        }));
        let _ = write!(
            report,
            "{}: speed {steady_speed:.3} m/s (surge {steady_surge:.3}) over the last {window} s, roll {mean_roll:.1}°, pitch {mean_pitch:.1}°, depth change {:.2} m",
            v.name,
            last.z - first.z
        );
        if let Some(d) = diameter {
            let _ = write!(report, ", turning diameter {d:.1} m");
        }
        for (si, st) in world.stations.iter().enumerate() {
            let status = dynamics.docking_status(*id, station_ids[si])?;
            let _ = write!(report, ", {}: {:?}", st.name, status.outcome);
            if let Some(t) = status.captured_at {
                let _ = write!(report, " at {t:.2} s");
            }
        }
        report.push('\n');
        if let Some(goal) = &world.goal
            && let Some(target) = goal.steady_speed_mps
        {
            let off = (steady_speed - target) / target;
            if off.abs() <= goal.speed_tolerance {
                reasons.push(format!(
                    "{}: steady speed {steady_speed:.3} m/s is within {:.0} % of {target} m/s ({:+.1} %)",
                    v.name,
                    goal.speed_tolerance * 100.0,
                    off * 100.0
                ));
            } else {
                goal_ok = false;
                reasons.push(format!(
                    "{}: steady speed {steady_speed:.3} m/s misses {target} m/s by {:+.1} % (tolerance {:.0} %)",
                    v.name,
                    off * 100.0,
                    goal.speed_tolerance * 100.0
                ));
            }
        }
    }
    let success = error.is_none() && goal_ok;
    let reason = if let Some(e) = &error {
        format!("diverged: {e}")
    } else if reasons.is_empty() {
        format!("ran {simulated} s open loop without divergence (no goal stated)")
    } else {
        reasons.join("; ")
    };
    let summary = serde_json::json!({
        "success": success,
        "reason": reason,
        "world": world.path.display().to_string(),
        "seed": world.simulation.seed,
        "duration_s": world.simulation.duration_s,
        "simulated_s": simulated,
        "physics_rate_hz": rate,
        "substeps": world.simulation.substeps,
        "wall_time_s": wall,
        "real_time_factor": rtf,
        "vehicles": vehicles_json,
    });
    let summary_path = write_summary(out, &summary)?;
    let _ = write!(
        report,
        "{}: {reason}\nwrote {} and {} ({simulated} s simulated in {wall:.2} s, {rtf:.0}× real time)",
        if success { "ok" } else { "FAILED" },
        csv_path.display(),
        summary_path.display()
    );
    Ok(Outcome {
        success,
        report,
        error,
    })
}

/// Diameter of the last full turn: the horizontal positions recorded while the heading swept its
/// last 360° lie on the turning circle; its centre is their centroid (uniform in time on a steady
/// circle) and the diameter twice their mean distance from it. `None` when the vehicle has not
/// turned a full circle.
fn turning_diameter(samples: &[Sample]) -> Option<f64> {
    if samples.len() < 3 {
        return None;
    }
    // Unwrapped heading.
    let mut heading = Vec::with_capacity(samples.len());
    let mut acc = samples[0].yaw;
    heading.push(acc);
    for w in samples.windows(2) {
        let mut d = w[1].yaw - w[0].yaw;
        while d > std::f64::consts::PI {
            d -= std::f64::consts::TAU;
        }
        while d < -std::f64::consts::PI {
            d += std::f64::consts::TAU;
        }
        acc += d;
        heading.push(acc);
    }
    let end = *heading.last()?;
    let start = heading
        .iter()
        .rposition(|h| (end - h).abs() >= std::f64::consts::TAU)?;
    let pts: Vec<(f64, f64)> = samples[start..]
        .iter()
        .map(|s| (s.position.x, s.position.y))
        .collect();
    let n = pts.len() as f64;
    let cx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let cy = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let r = pts.iter().map(|p| (p.0 - cx).hypot(p.1 - cy)).sum::<f64>() / n;
    Some(2.0 * r)
}
