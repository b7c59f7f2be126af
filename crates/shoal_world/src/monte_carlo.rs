//! `[monte_carlo]`: what `shoal batch` varies from run to run, within ranges the world file
//! sets — each vehicle's initial position, attitude and surge speed, and a constant current of
//! random speed and direction — and [`MonteCarlo::draw`], which draws one such variation from a
//! seed (`crate::world::World::randomized` applies it). Run `i` of a batch with base seed `S` is
//! exactly `World::randomized(S + i)`, i.e. `shoal run WORLD --seed S+i --randomize`.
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

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use serde::Deserialize;

use crate::bounds::MAX_SPEED_MPS;
use crate::diag::{SchemaError, SourceFile, finite};

/// Widest spread of a start position, m.
const MAX_SPREAD_M: f64 = 1000.0;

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

/// Validate `[monte_carlo]` against the world's vehicle names (in world order).
pub fn parse(
    src: &SourceFile,
    raw: Option<&RawMonteCarlo>,
    names: &[&str],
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
        let Some(vehicle) = names.iter().position(|w| *w == v.name) else {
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
            position_m[k] = spread(src, &at("position_m"), Some(*x), MAX_SPREAD_M)?;
        }
        out.vehicles.push(VehicleSpread {
            vehicle,
            position_m,
            roll_rad: spread(src, &at("roll_deg"), v.roll_deg, 180.0)?.to_radians(),
            pitch_rad: spread(src, &at("pitch_deg"), v.pitch_deg, 89.0)?.to_radians(),
            yaw_rad: spread(src, &at("yaw_deg"), v.yaw_deg, 180.0)?.to_radians(),
            surge_mps: spread(src, &at("surge_mps"), v.surge_mps, MAX_SPEED_MPS)?,
        });
    }
    if let Some(c) = &raw.current {
        let speed = range(src, &["monte_carlo", "current", "speed_mps"], c.speed_mps)?;
        if speed.1 > MAX_SPEED_MPS {
            return Err(src.error_at(
                &["monte_carlo", "current", "speed_mps"],
                format!(
                    "{} m/s is above the limit of {MAX_SPEED_MPS} m/s; give a slower current",
                    speed.1
                ),
            ));
        }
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
            Some(r) => {
                let d = range(src, &["monte_carlo", "current", "down_mps"], r)?;
                if d.0.abs().max(d.1.abs()) > MAX_SPEED_MPS {
                    return Err(src.error_at(
                        &["monte_carlo", "current", "down_mps"],
                        format!("beyond the limit of ±{MAX_SPEED_MPS} m/s; give a slower current"),
                    ));
                }
                d
            }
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

/// What one draw perturbs on one vehicle (zeros where the spread is zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleDraw {
    /// Index into `World::vehicles`.
    pub vehicle: usize,
    /// Offset of the initial position, NED, m.
    pub position_m: Vector3<f64>,
    /// Added to the ZYX Euler angles, rad.
    pub roll_rad: f64,
    pub pitch_rad: f64,
    pub yaw_rad: f64,
    /// Added to the initial body surge velocity u, m/s.
    pub surge_mps: f64,
}

/// The constant current of one draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentDraw {
    pub speed_mps: f64,
    /// Where it flows to, rad from north toward east.
    pub direction_rad: f64,
    pub down_mps: f64,
}

impl CurrentDraw {
    /// The current's NED velocity, m/s.
    #[must_use]
    pub fn velocity(&self) -> Vector3<f64> {
        Vector3::new(
            self.speed_mps * self.direction_rad.cos(),
            self.speed_mps * self.direction_rad.sin(),
            self.down_mps,
        )
    }
}

/// One Monte Carlo variation: what [`MonteCarlo::draw`] drew for a seed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Draws {
    /// One entry per `[[monte_carlo.vehicles]]` table, in file order.
    pub vehicles: Vec<VehicleDraw>,
    pub current: Option<CurrentDraw>,
}

impl MonteCarlo {
    /// The variation for `seed`. Deterministic: the same table and seed give the same draws on
    /// any machine and at any thread count.
    #[must_use]
    pub fn draw(&self, seed: u64) -> Draws {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ STREAM_KEY);
        let mut out = Draws::default();
        for s in &self.vehicles {
            let position_m = Vector3::new(
                symmetric(&mut rng, s.position_m.x),
                symmetric(&mut rng, s.position_m.y),
                symmetric(&mut rng, s.position_m.z),
            );
            let roll_rad = symmetric(&mut rng, s.roll_rad);
            let pitch_rad = symmetric(&mut rng, s.pitch_rad);
            let yaw_rad = symmetric(&mut rng, s.yaw_rad);
            let surge_mps = symmetric(&mut rng, s.surge_mps);
            out.vehicles.push(VehicleDraw {
                vehicle: s.vehicle,
                position_m,
                roll_rad,
                pitch_rad,
                yaw_rad,
                surge_mps,
            });
        }
        if let Some(c) = &self.current {
            let speed_mps = between(&mut rng, c.speed_mps);
            let direction_rad = between(&mut rng, c.direction_rad);
            let down_mps = between(&mut rng, c.down_mps);
            out.current = Some(CurrentDraw {
                speed_mps,
                direction_rad,
                down_mps,
            });
        }
        out
    }

    /// The draws by name, for the keys the table varies: `VEHICLE.north_m`, `.east_m`, `.down_m`
    /// (offsets), `.roll_deg`, `.pitch_deg`, `.yaw_deg` (added to the Euler angles), `.surge_mps`
    /// (added to u); `current.speed_mps`, `current.direction_deg`, `current.down_mps` (the
    /// current itself). `names` are the world's vehicle names in world order.
    #[must_use]
    pub fn named(&self, draws: &Draws, names: &[&str]) -> BTreeMap<String, f64> {
        let mut out = BTreeMap::new();
        for (s, d) in self.vehicles.iter().zip(&draws.vehicles) {
            let Some(name) = names.get(s.vehicle) else {
                continue;
            };
            for (key, spread, value) in [
                ("north_m", s.position_m.x, d.position_m.x),
                ("east_m", s.position_m.y, d.position_m.y),
                ("down_m", s.position_m.z, d.position_m.z),
                ("roll_deg", s.roll_rad, d.roll_rad.to_degrees()),
                ("pitch_deg", s.pitch_rad, d.pitch_rad.to_degrees()),
                ("yaw_deg", s.yaw_rad, d.yaw_rad.to_degrees()),
                ("surge_mps", s.surge_mps, d.surge_mps),
            ] {
                if spread > 0.0 {
                    out.insert(format!("{name}.{key}"), value);
                }
            }
        }
        if let Some(c) = &draws.current {
            out.insert("current.speed_mps".into(), c.speed_mps);
            out.insert("current.direction_deg".into(), c.direction_rad.to_degrees());
            out.insert("current.down_mps".into(), c.down_mps);
        }
        out
    }
}
