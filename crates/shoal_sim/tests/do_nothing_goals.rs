//! Negative controls for the shipped closed-loop worlds: every goal of a world must be one that
//! doing nothing fails. Each docking vehicle and each follower gets a controller that ignores
//! what its camera sees and holds the course, speed and depth it started with (the autopilot the
//! sim would give it, on a fixed demand); leaders keep flying their mission. The world then runs
//! at its full length, and every key of its `[goal]` table, and the implicit `captured` of a
//! docking world, must be judged not met. (The list of worlds below is every closed-loop world
//! in `worlds/`; `every_closed_loop_world_is_listed` keeps it so.)
//!
//! To keep the runs affordable in a debug build the cameras are read out at half resolution with
//! the same field of view (width, height, focal length and principal point halved): whether a
//! watched vehicle is in view, which is all the track-loss goals of a follower that ignores its
//! camera depend on, does not change.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use shoal_control::{
    Autopilot, ControlInput, ControlOutput, ControlStatus, Controller, Demand, Mode, StatusErrors,
};
use shoal_sim::{NullRecorder, Sim};
use shoal_world::SourceFile;
use shoal_world::world::{Role, World, parse_world};

/// Holds the first course, speed and depth its navigation reports.
struct HoldCourse {
    autopilot: Autopilot,
    demand: Option<Demand>,
}

impl Controller for HoldCourse {
    fn step(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let nav = input.nav;
        let demand = *self.demand.get_or_insert(Demand::Course {
            speed: nav.surge(),
            heading: nav.yaw(),
            depth: nav.depth,
        });
        ControlOutput {
            command: self.autopilot.command(&demand, nav, input.dt),
            status: ControlStatus {
                mode: Mode::Hold,
                demand,
                errors: StatusErrors::default(),
                notes: Vec::new(),
            },
        }
    }

    fn name(&self) -> &'static str {
        "hold_course"
    }
}

fn world(name: &str) -> World {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../worlds/{name}"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut w = parse_world(&SourceFile::from_text(path, text)).unwrap_or_else(|e| panic!("{e}"));
    for v in &mut w.vehicles {
        if let Some(c) = v.camera.as_mut() {
            let k = &mut c.camera.intrinsics;
            assert!(
                k.width % 2 == 0 && k.height % 2 == 0,
                "{name}: odd image size"
            );
            k.width /= 2;
            k.height /= 2;
            k.fx /= 2.0;
            k.fy /= 2.0;
            k.cx /= 2.0;
            k.cy /= 2.0;
        }
    }
    w
}

/// The goals of the world file's `[goal]` table: its keys that set a limit (not the settling
/// time or the step's timing, which only say when a figure is taken), the two amplification
/// bounds as the one band `amplification` (an upper bound alone is met by a follower that does
/// not move at all).
fn goal_keys(name: &str) -> Vec<String> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../worlds/{name}"));
    let text = std::fs::read_to_string(&path).unwrap();
    let doc: toml::Table = text.parse().unwrap();
    let Some(goal) = doc.get("goal").and_then(|g| g.as_table()) else {
        return Vec::new();
    };
    let mut keys: Vec<String> = goal
        .keys()
        .filter(|k| k.starts_with("max_") || k.starts_with("min_"))
        .map(|k| match k.as_str() {
            // One goal: the band a follower's response to the step must lie in.
            "max_amplification" | "min_amplification" => "amplification".to_string(),
            _ => k.clone(),
        })
        .collect();
    keys.sort();
    keys.dedup();
    keys
}

fn do_nothing_fails_every_goal(name: &str) {
    let w = world(name);
    let mut sim = Sim::new(&w).unwrap();
    let mut replaced = 0;
    for v in &w.vehicles {
        if matches!(v.role, Role::Docking { .. } | Role::Follower(_)) {
            let autopilot = if v.vehicle.params.fins.is_empty() {
                Autopilot::bluerov2_heavy()
            } else {
                Autopilot::remus100()
            }
            .unwrap();
            sim.set_controller(
                &v.name,
                Box::new(HoldCourse {
                    autopilot,
                    demand: None,
                }),
            )
            .unwrap();
            replaced += 1;
        }
    }
    assert!(replaced > 0, "{name}: no follower or docking vehicle");
    let mut error = None;
    while !sim.finished() {
        if let Err(e) = sim.step(&mut NullRecorder) {
            error = Some(e.to_string());
            break;
        }
    }
    let s = sim.summary(error).unwrap();
    assert!(
        !s.success,
        "{name}: doing nothing succeeded: {}",
        s.reason()
    );
    let mut keys = goal_keys(name);
    if w.vehicles
        .iter()
        .any(|v| matches!(v.role, Role::Docking { .. }))
    {
        keys.push("captured".into());
    }
    assert!(!keys.is_empty(), "{name} has no goal");
    for k in &keys {
        assert_eq!(
            s.goals.get(k),
            Some(&false),
            "{name}: goal `{k}` not failed by doing nothing (judged {:?}): {}",
            s.goals.get(k),
            s.reason()
        );
    }
    eprintln!("{name}: {}", s.reason());
}

#[test]
fn docking() {
    do_nothing_fails_every_goal("docking.toml");
}

#[test]
fn docking_coastal() {
    do_nothing_fails_every_goal("docking_coastal.toml");
}

#[test]
fn docking_lauv() {
    do_nothing_fails_every_goal("docking_lauv.toml");
}

#[test]
fn formation_line3() {
    do_nothing_fails_every_goal("formation_line3.toml");
}

#[test]
fn formation_diamond4() {
    do_nothing_fails_every_goal("formation_diamond4.toml");
}

#[test]
fn degraded() {
    do_nothing_fails_every_goal("degraded.toml");
}

#[test]
fn docking_turbid() {
    do_nothing_fails_every_goal("docking_turbid.toml");
}

#[test]
fn docking_drift() {
    do_nothing_fails_every_goal("docking_drift.toml");
}

/// Every world in `worlds/` with a follower or a docking vehicle has its test above.
#[test]
fn every_closed_loop_world_is_listed() {
    let listed = [
        "docking.toml",
        "docking_coastal.toml",
        "docking_lauv.toml",
        "docking_turbid.toml",
        "docking_drift.toml",
        "formation_line3.toml",
        "formation_diamond4.toml",
        "degraded.toml",
    ];
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds");
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let w = world(name);
        let closed = w
            .vehicles
            .iter()
            .any(|v| matches!(v.role, Role::Docking { .. } | Role::Follower(_)));
        assert_eq!(
            closed,
            listed.contains(&name),
            "{name}: closed loop {closed}, but listed {}",
            listed.contains(&name)
        );
    }
}
