//! `[monte_carlo]` through the public API: a world with the table, the copies
//! `World::randomized` makes from it, and the located errors of a bad table.
#![allow(clippy::unwrap_used, clippy::expect_used)]
#![allow(clippy::float_cmp)] // exact: a zero spread must leave the value bit for bit

use std::path::PathBuf;

use shoal_hydro::Current;
use shoal_world::world::{World, parse_world};
use shoal_world::{SchemaError, SourceFile};

/// A one-vehicle open-loop world whose vehicle file is the shipped REMUS 100.
fn world_text(monte_carlo: &str) -> String {
    format!(
        "[simulation]\nduration_s = 1.0\nseed = 3\n\n\
         [[vehicles]]\nname = \"remus\"\nfile = \"vehicles/remus100.toml\"\n\
         position = [1.0, 2.0, 20.0]\nyaw_deg = 30.0\nvelocity = [1.0, 0.0, 0.0]\n\
         [vehicles.commands]\nthrusters_rpm = {{ propeller = 1000.0 }}\n\n{monte_carlo}"
    )
}

fn world_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../worlds/mc_test.toml")
}

fn load(monte_carlo: &str) -> Result<World, SchemaError> {
    parse_world(&SourceFile::from_text(
        world_path(),
        world_text(monte_carlo),
    ))
}

const TABLE: &str = "[monte_carlo]\n[[monte_carlo.vehicles]]\nname = \"remus\"\n\
    position_m = [0.5, 0.4, 0.2]\nyaw_deg = 5.0\nsurge_mps = 0.1\n\
    [monte_carlo.current]\nspeed_mps = [0.0, 0.25]\ndirection_deg = [80.0, 100.0]\n";

#[test]
fn without_a_table_only_the_seed_changes() {
    let w = load("").unwrap();
    assert!(w.monte_carlo.is_empty());
    let r = w.randomized(17);
    assert_eq!(r.simulation.seed, 17);
    assert_eq!(r.vehicles[0].world_from_body, w.vehicles[0].world_from_body);
    assert_eq!(r.vehicles[0].nu, w.vehicles[0].nu);
    assert_eq!(r.current, w.current);
}

#[test]
fn same_seed_same_world_and_seeds_differ() {
    let w = load(TABLE).unwrap();
    let a = w.randomized(5);
    let b = w.randomized(5);
    let c = w.randomized(6);
    assert_eq!(a.vehicles[0].world_from_body, b.vehicles[0].world_from_body);
    assert_eq!(a.vehicles[0].nu, b.vehicles[0].nu);
    assert_eq!(a.current, b.current);
    assert_ne!(a.vehicles[0].world_from_body, c.vehicles[0].world_from_body);
    assert_ne!(a.current, c.current);
    // The draws say what changed.
    let (a2, draws) = w.randomized_with_draws(5);
    assert_eq!(
        a2.vehicles[0].world_from_body,
        a.vehicles[0].world_from_body
    );
    let d = a.vehicles[0].world_from_body.translation.vector
        - w.vehicles[0].world_from_body.translation.vector;
    assert!((draws["remus.north_m"] - d.x).abs() < 1e-12);
    assert!((draws["remus.down_m"] - d.z).abs() < 1e-12);
    assert!((draws["remus.surge_mps"] - (a.vehicles[0].nu[0] - 1.0)).abs() < 1e-12);
    assert!(!draws.contains_key("remus.roll_deg"), "roll is not varied");
    let Current::Constant(v) = a.current else {
        panic!("not constant")
    };
    assert!((draws["current.speed_mps"] - v.xy().norm()).abs() < 1e-12);
    assert_eq!(draws.len(), 8, "{draws:?}");
    // The base world is untouched.
    assert_eq!(w.simulation.seed, 3);
}

#[test]
fn draws_stay_in_their_ranges_and_fill_them() {
    let w = load(TABLE).unwrap();
    let base = &w.vehicles[0];
    let (_, _, yaw0) = base.world_from_body.rotation.euler_angles();
    let mut max_dx = [0.0f64; 3];
    let (mut min_speed, mut max_speed) = (f64::INFINITY, 0.0f64);
    let mut max_dyaw = 0.0f64;
    for seed in 0..400 {
        let r = w.randomized(seed);
        let v = &r.vehicles[0];
        let d = v.world_from_body.translation.vector - base.world_from_body.translation.vector;
        for k in 0..3 {
            assert!(d[k].abs() <= [0.5, 0.4, 0.2][k] + 1e-12, "{d}");
            max_dx[k] = max_dx[k].max(d[k].abs());
        }
        let (roll, pitch, yaw) = v.world_from_body.rotation.euler_angles();
        assert!(roll.abs() < 1e-12 && pitch.abs() < 1e-12);
        let dyaw = (yaw - yaw0).to_degrees();
        assert!(dyaw.abs() <= 5.0 + 1e-9, "{dyaw}");
        max_dyaw = max_dyaw.max(dyaw.abs());
        let du = v.nu[0] - base.nu[0];
        assert!(du.abs() <= 0.1 + 1e-12);
        assert_eq!(v.nu[1], base.nu[1]);
        let Current::Constant(c) = r.current else {
            panic!("current not constant: {:?}", r.current)
        };
        let speed = c.xy().norm();
        let dir = c.y.atan2(c.x).to_degrees();
        assert!((0.0..=0.25 + 1e-12).contains(&speed));
        if speed > 1e-6 {
            assert!((80.0 - 1e-9..=100.0 + 1e-9).contains(&dir), "{dir}");
        }
        assert_eq!(c.z, 0.0);
        min_speed = min_speed.min(speed);
        max_speed = max_speed.max(speed);
    }
    // 400 uniform draws come within a few per cent of each end.
    for k in 0..3 {
        assert!(max_dx[k] > 0.9 * [0.5, 0.4, 0.2][k], "{max_dx:?}");
    }
    assert!(max_dyaw > 4.5 && min_speed < 0.02 && max_speed > 0.23);
}

#[test]
fn errors_name_the_line_and_the_key() {
    let cases = [
        (
            "[monte_carlo]\n[[monte_carlo.vehicles]]\nname = \"alvin\"\n",
            "monte_carlo.vehicles[0].name",
            "no vehicle is called `alvin`",
        ),
        (
            "[monte_carlo]\n[[monte_carlo.vehicles]]\nname = \"remus\"\nyaw_deg = -2.0\n",
            "monte_carlo.vehicles[0].yaw_deg",
            "must be ≥ 0",
        ),
        (
            "[monte_carlo]\n[[monte_carlo.vehicles]]\nname = \"remus\"\nposition_m = [0.1, nan, 0.0]\n",
            "monte_carlo.vehicles[0].position_m",
            "not a finite number",
        ),
        (
            "[monte_carlo.current]\nspeed_mps = [0.3, 0.1]\ndirection_deg = [0.0, 10.0]\n",
            "monte_carlo.current.speed_mps",
            "low ≤ high",
        ),
        (
            "[monte_carlo.current]\nspeed_mps = [-0.1, 0.1]\ndirection_deg = [0.0, 10.0]\n",
            "monte_carlo.current.speed_mps",
            "≥ 0",
        ),
        (
            "[monte_carlo.current]\nspeed_mps = [0.0, 0.1]\ndirection_deg = [0.0, 400.0]\n",
            "monte_carlo.current.direction_deg",
            "360",
        ),
        (
            "[monte_carlo]\n[[monte_carlo.vehicles]]\nname = \"remus\"\n\
             [[monte_carlo.vehicles]]\nname = \"remus\"\n",
            "monte_carlo.vehicles[1].name",
            "two [[monte_carlo.vehicles]] tables",
        ),
        (
            "[monte_carlo]\n[[monte_carlo.vehicles]]\nname = \"remus\"\nheave_mps = 1.0\n",
            "heave_mps",
            "unknown field",
        ),
    ];
    let base_lines = world_text("").lines().count();
    for (table, key, message) in cases {
        let err = load(table).unwrap_err().to_string();
        assert!(err.contains(&format!("`{key}`")), "{err}");
        assert!(err.contains(message), "{err}");
        // The line is inside the [monte_carlo] table, after the rest of the world.
        let line: usize = err
            .split(':')
            .nth(1)
            .and_then(|l| l.parse().ok())
            .unwrap_or_else(|| panic!("no line in {err}"));
        assert!(line > base_lines, "{err}");
    }
}
