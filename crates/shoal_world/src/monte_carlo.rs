//! `[monte_carlo]`: what `shoal batch` varies from run to run, within ranges the world file
//! sets — each vehicle's initial position, attitude and surge speed, and a constant current of
//! random speed and direction — and [`World::randomized`], which draws one such variation from a
//! seed. Run `i` of a batch with base seed `S` is exactly `World::randomized(S + i)`, i.e.
//! `shoal run WORLD --seed S+i --randomize`.
//!
//! ```toml
//! [monte_carlo]
//! [[monte_carlo.vehicles]]
//! name = "remus"                 # a vehicle of the world
//! position_m = [0.5, 0.5, 0.2]   # uniform ± per NED axis, m (default 0)
//! yaw_deg = 5.0                  # uniform ±, degrees (also roll_deg, pitch_deg; default 0)
//! surge_mps = 0.1                # uniform ± on the initial body u, m/s (default 0)
//! [monte_carlo.current]          # replaces the world's [current] with a constant current
//! speed_mps = [0.0, 0.25]        # uniform range of its horizontal speed, m/s
//! direction_deg = [80.0, 100.0]  # uniform range of where it flows to (from north toward east)
//! down_mps = [0.0, 0.0]          # optional uniform range of its down component, m/s
//! ```
//!
//! Draws come from a `Xoshiro256PlusPlus` seeded from the seed alone, in a fixed order (vehicle
//! tables in file order, then the current), and every value is always drawn — a zero spread just
//! multiplies it by zero — so the variation of one vehicle does not change when another key is
//! added or set to zero. The perturbations are uniform: AUV trials usually quote their initial
//! offsets as bounds, not as standard deviations.

use std::collections::BTreeMap;

use nalgebra::{UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use serde::Deserialize;
use shoal_hydro::Current;

use crate::diag::{SchemaError, SourceFile, finite};
use crate::world::{World, WorldVehicle};

/// Mixed into the seed so the batch's draws are not the sim's noise stream for the same seed.
const STREAM_KEY: u64 = 0x6d6f_6e74_655f_6361; // "monte_ca"

/// The raw `[monte_carlo]` table.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMonteCarlo {
    #[serde(default)]
    vehicles: Vec<RawVehicleSpread>,
    current: Option<RawCurrentRange>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVehicleSpread {
    name: String,
    position_m: Option<[f64; 3]>,
    roll_deg: Option<f64>,
    pitch_deg: Option<f64>,
    yaw_deg: Option<f64>,
    surge_mps: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCurrentRange {
    speed_mps: [f64; 2],
    direction_deg: [f64; 2],
    down_mps: Option<[f64; 2]>,
}

/// Half-widths of the uniform perturbations of one vehicle's initial state.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleSpread {
    /// Index into `World::vehicles`.
    pub vehicle: usize,
    /// ± per NED axis, m.
    pub position_m: Vector3<f64>,
    /// ± on the ZYX Euler angles, rad.
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub yaw_rad: f64,
    /// ± on the initial body surge velocity u, m/s.
    pub surge_mps: f64,
}

/// Ranges of a constant current (replacing the world's current in every randomised run).
#[derive(Debug, Clone, PartialEq)]
pub struct CurrentRange {
    /// Horizontal speed, m/s: `(low, high)`.
    pub speed_mps: (f64, f64),
    /// Direction it flows toward, rad from north toward east: `(low, high)`.
    pub direction_rad: (f64, f64),
    /// Down component, m/s: `(low, high)`.
    pub down_mps: (f64, f64),
}

/// What a batch varies (nothing by default).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MonteCarlo {
    pub vehicles: Vec<VehicleSpread>,
    pub current: Option<CurrentRange>,
}

impl MonteCarlo {
    /// Whether the table varies nothing (a batch then only changes the seed).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.vehicles.is_empty() && self.current.is_none()
    }
}

fn spread(
    src: &SourceFile,
    path: &[&str],
    value: Option<f64>,
    max: f64,
) -> Result<f64, SchemaError> {
    let Some(v) = value else { return Ok(0.0) };
    finite(src, path, v)?;
    if v < 0.0 {
        return Err(src.error_at(
            path,
            "must be ≥ 0 (a half-width: the value varies by ± this)",
        ));
    }
    if v > max {
        return Err(src.error_at(path, format!("must be at most {max}")));
    }
    Ok(v)
}

fn range(src: &SourceFile, path: &[&str], r: [f64; 2]) -> Result<(f64, f64), SchemaError> {
    for x in r {
        finite(src, path, x)?;
    }
    if r[0] > r[1] {
        return Err(src.error_at(
            path,
            format!(
                "[{}, {}] is not a range; give [low, high] with low ≤ high",
                r[0], r[1]
            ),
        ));
    }
    Ok((r[0], r[1]))
}

/// Validate `[monte_carlo]` against the world's vehicles.
pub fn parse(
    src: &SourceFile,
    raw: Option<&RawMonteCarlo>,
    vehicles: &[WorldVehicle],
) -> Result<MonteCarlo, SchemaError> {
    let Some(raw) = raw else {
        return Ok(MonteCarlo::default());
    };
    let mut out = MonteCarlo::default();
    for (i, v) in raw.vehicles.iter().enumerate() {
        let idx = i.to_string();
        let at = |key: &'static str| -> Vec<&str> {
            let mut p = vec!["monte_carlo", "vehicles", idx.as_str()];
            p.push(key);
            p
        };
        let Some(vehicle) = vehicles.iter().position(|w| w.name == v.name) else {
            let names: Vec<&str> = vehicles.iter().map(|w| w.name.as_str()).collect();
            return Err(src.error_at(
                &at("name"),
                format!(
                    "no vehicle is called `{}`; the world's vehicles are {}",
                    v.name,
                    names.join(", ")
                ),
            ));
        };
        if out.vehicles.iter().any(|s| s.vehicle == vehicle) {
            return Err(src.error_at(
                &at("name"),
                format!(
                    "`{}` has two [[monte_carlo.vehicles]] tables; merge them",
                    v.name
                ),
            ));
        }
        let position = v.position_m.unwrap_or([0.0; 3]);
        let mut position_m = Vector3::zeros();
        for (k, x) in position.iter().enumerate() {
            position_m[k] = spread(src, &at("position_m"), Some(*x), f64::INFINITY)?;
        }
        out.vehicles.push(VehicleSpread {
            vehicle,
            position_m,
            roll_rad: spread(src, &at("roll_deg"), v.roll_deg, 180.0)?.to_radians(),
            pitch_rad: spread(src, &at("pitch_deg"), v.pitch_deg, 89.0)?.to_radians(),
            yaw_rad: spread(src, &at("yaw_deg"), v.yaw_deg, 180.0)?.to_radians(),
            surge_mps: spread(src, &at("surge_mps"), v.surge_mps, f64::INFINITY)?,
        });
    }
    if let Some(c) = &raw.current {
        let speed = range(src, &["monte_carlo", "current", "speed_mps"], c.speed_mps)?;
        if speed.0 < 0.0 {
            return Err(src.error_at(
                &["monte_carlo", "current", "speed_mps"],
                "speeds must be ≥ 0 (set the direction with direction_deg)",
            ));
        }
        let direction = range(
            src,
            &["monte_carlo", "current", "direction_deg"],
            c.direction_deg,
        )?;
        if direction.1 - direction.0 > 360.0 {
            return Err(src.error_at(
                &["monte_carlo", "current", "direction_deg"],
                "spans more than 360°; [0, 360] already covers every direction",
            ));
        }
        let down = match c.down_mps {
            Some(r) => range(src, &["monte_carlo", "current", "down_mps"], r)?,
            None => (0.0, 0.0),
        };
        out.current = Some(CurrentRange {
            speed_mps: speed,
            direction_rad: (direction.0.to_radians(), direction.1.to_radians()),
            down_mps: down,
        });
    }
    Ok(out)
}

/// Uniform on `[-half, half]` from one draw (`half = 0` gives exactly 0).
fn symmetric(rng: &mut Xoshiro256PlusPlus, half: f64) -> f64 {
    let u: f64 = rng.random();
    half * (2.0 * u - 1.0)
}

/// Uniform on `[lo, hi]` from one draw (`lo = hi` gives exactly `lo`).
fn between(rng: &mut Xoshiro256PlusPlus, (lo, hi): (f64, f64)) -> f64 {
    let u: f64 = rng.random();
    lo + (hi - lo) * u
}

impl World {
    /// A copy of the world for one Monte Carlo run: `simulation.seed = seed` and the variations
    /// of `[monte_carlo]` drawn from that seed (none without the table). Deterministic: the same
    /// world and seed give the same copy on any machine and at any thread count.
    #[must_use]
    pub fn randomized(&self, seed: u64) -> World {
        self.randomized_with_draws(seed).0
    }

    /// [`World::randomized`] and what was drawn, by name, for the keys the table varies:
    /// `VEHICLE.north_m`, `.east_m`, `.down_m` (offsets), `.roll_deg`, `.pitch_deg`, `.yaw_deg`
    /// (added to the Euler angles), `.surge_mps` (added to u); `current.speed_mps`,
    /// `current.direction_deg`, `current.down_mps` (the current itself).
    #[must_use]
    pub fn randomized_with_draws(&self, seed: u64) -> (World, BTreeMap<String, f64>) {
        let mut w = self.clone();
        let mut draws = BTreeMap::new();
        w.simulation.seed = seed;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ STREAM_KEY);
        for s in &self.monte_carlo.vehicles {
            let dp = Vector3::new(
                symmetric(&mut rng, s.position_m.x),
                symmetric(&mut rng, s.position_m.y),
                symmetric(&mut rng, s.position_m.z),
            );
            let d_roll = symmetric(&mut rng, s.roll_rad);
            let d_pitch = symmetric(&mut rng, s.pitch_rad);
            let d_yaw = symmetric(&mut rng, s.yaw_rad);
            let d_surge = symmetric(&mut rng, s.surge_mps);
            let Some(v) = w.vehicles.get_mut(s.vehicle) else {
                continue;
            };
            for (key, spread, value) in [
                ("north_m", s.position_m.x, dp.x),
                ("east_m", s.position_m.y, dp.y),
                ("down_m", s.position_m.z, dp.z),
                ("roll_deg", s.roll_rad, d_roll.to_degrees()),
                ("pitch_deg", s.pitch_rad, d_pitch.to_degrees()),
                ("yaw_deg", s.yaw_rad, d_yaw.to_degrees()),
                ("surge_mps", s.surge_mps, d_surge),
            ] {
                if spread > 0.0 {
                    draws.insert(format!("{}.{key}", v.name), value);
                }
            }
            v.world_from_body.translation.vector += dp;
            if d_roll != 0.0 || d_pitch != 0.0 || d_yaw != 0.0 {
                let (roll, pitch, yaw) = v.world_from_body.rotation.euler_angles();
                v.world_from_body.rotation =
                    UnitQuaternion::from_euler_angles(roll + d_roll, pitch + d_pitch, yaw + d_yaw);
            }
            v.nu[0] += d_surge;
        }
        if let Some(c) = &self.monte_carlo.current {
            let speed = between(&mut rng, c.speed_mps);
            let direction = between(&mut rng, c.direction_rad);
            let down = between(&mut rng, c.down_mps);
            draws.insert("current.speed_mps".into(), speed);
            draws.insert("current.direction_deg".into(), direction.to_degrees());
            draws.insert("current.down_mps".into(), down);
            w.current = Current::Constant(Vector3::new(
                speed * direction.cos(),
                speed * direction.sin(),
                down,
            ));
        }
        (w, draws)
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact: a zero spread must leave the value bit for bit
mod tests {
    use super::*;
    use crate::world::parse_world;
    use std::path::PathBuf;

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
}
