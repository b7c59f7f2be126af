//! Closed-loop parts of a world file: the leader's mission, a follower's formation links, and
//! the disturbances the loop applies (dropped frames, occlusion windows, water that turns).
//!
//! ```toml
//! [[vehicles]]
//! name = "leader"
//! role = "leader"
//! [vehicles.mission]
//! speed_mps = 1.5
//! end = "continue"                # after the last waypoint: continue | loop | stop
//! max_heading_rate_deg_s = 5.7    # optional (default 5.73: 0.1 rad/s)
//! lookahead_m = 8.0               # optional LOS lookahead
//! waypoints = [[0.0, 0.0, 20.0], [120.0, 0.0, 20.0]]   # NED, m
//! # or a lawnmower instead of waypoints:
//! # [vehicles.mission.lawnmower]
//! # start = [0.0, 0.0]  heading_deg = 0.0  leg_length_m = 120.0  spacing_m = 40.0
//! # legs = 3  depth_m = 20.0  starboard = true
//!
//! [[vehicles]]
//! name = "f1"
//! role = "follower"
//! follow_lookahead_m = 5.0        # optional: cross-track lookahead (default 5 m)
//! follow_velocity_feedforward = 1.0  # optional: share of the slot's sideways velocity steered
//!                                 # along (0 … 1, default 1; not with line_of_sight)
//! reference = "line_of_sight"     # line_of_sight (slots directly behind) | course | heading
//!                                 # | fixed (with reference_heading_deg, NED)
//! [[vehicles.follow]]             # one per watched vehicle (a tail follower may watch two)
//! target = "leader"
//! range_m = 5.0                   # with bearing_deg (from the reference, + starboard, 180 = behind)
//! bearing_deg = 180.0
//! depth_offset_m = 0.0
//! # or along_m / across_m / down_m
//! weight = 1.0
//!
//! [vehicles.lost_track]           # optional, followers and docking vehicles: when the watched
//!                                 # lights are not seen (every key optional; defaults: shoal_control)
//! coast_s = 2.5                   # steer on the filter's prediction this long
//! lost_after_s = 3.0              # the filter calls the track lost (≥ coast_s; default 3 s,
//!                                 # or coast_s + 0.5 s when only coast_s is given)
//! search_after_s = 5.0            # hold heading, depth, slowed speed until then; then search
//! hold_speed_factor = 0.6         # hold speed, share of the last good speed
//! min_speed_mps = 0.5             # lowest hold speed (keeps the fins effective)
//! search_speed_mps = 0.8
//! search_yaw_rate_deg_s = 5.7
//!
//! [disturbances]
//! frame_drop_probability = 0.2    # each camera frame lost with this probability
//! [[disturbances.occlusions]]     # the watched lights are hidden (a silt cloud)
//! start_s = 60.0
//! end_s = 62.0
//! vehicles = ["f1"]               # whose cameras; default all
//! [disturbances.water_change]     # c ramps linearly to this value
//! start_s = 90.0
//! end_s = 100.0
//! attenuation_per_m = 0.40
//! ```

pub(crate) mod resolve;

use serde::Deserialize;
use shoal_optics::water::Water;

use crate::bounds::{
    self, MAX_DISTANCE_M, MAX_FOLLOW_LINKS, MAX_LAWNMOWER_LEGS, MAX_LIST, MAX_POSITION_M,
};
use crate::diag::{SchemaError, SourceFile, finite};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMission {
    speed_mps: f64,
    #[serde(default)]
    end: Option<String>,
    max_heading_rate_deg_s: Option<f64>,
    lookahead_m: Option<f64>,
    waypoints: Option<Vec<[f64; 3]>>,
    lawnmower: Option<RawLawnmower>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLawnmower {
    start: [f64; 2],
    #[serde(default)]
    heading_deg: f64,
    leg_length_m: f64,
    spacing_m: f64,
    legs: usize,
    depth_m: f64,
    #[serde(default = "yes")]
    starboard: bool,
}

/// `[vehicles.lost_track]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawLostTrack {
    fresh_s: Option<f64>,
    coast_s: Option<f64>,
    lost_after_s: Option<f64>,
    search_after_s: Option<f64>,
    hold_speed_factor: Option<f64>,
    min_speed_mps: Option<f64>,
    search_speed_mps: Option<f64>,
    search_yaw_rate_deg_s: Option<f64>,
}

/// Overrides of a closed-loop vehicle's lost-track behaviour (`None`: the controller's default).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LostTrack {
    /// Staleness up to which the track counts as fresh, s.
    pub fresh_s: Option<f64>,
    /// Staleness up to which the controller steers on the filter's prediction, s.
    pub coast_s: Option<f64>,
    /// Time without an accepted estimate after which the filter calls the track lost, s.
    pub lost_after_s: Option<f64>,
    /// Blind time after which the vehicle searches, s.
    pub search_after_s: Option<f64>,
    /// Hold speed as a share of the last good speed.
    pub hold_speed_factor: Option<f64>,
    /// Lowest hold speed, m/s.
    pub min_speed_mps: Option<f64>,
    /// Search speed, m/s.
    pub search_speed_mps: Option<f64>,
    /// Search turn rate, rad/s.
    pub search_yaw_rate_rad_s: Option<f64>,
}

/// Check a `[vehicles.lost_track]` table: every value finite and in range, and the times that
/// are given in order (`fresh_s ≤ coast_s ≤ lost_after_s`, `coast_s ≤ search_after_s`).
pub(crate) fn parse_lost_track(
    src: &SourceFile,
    idx: &str,
    raw: &RawLostTrack,
) -> Result<LostTrack, SchemaError> {
    let at = |key: &'static str| ["vehicles", idx, "lost_track", key];
    let check = |key: &'static str, v: Option<f64>, lo: f64, hi: f64, what: &str| {
        if let Some(x) = v {
            finite(src, &at(key), x)?;
            if !(lo..=hi).contains(&x) {
                return Err(src.error_at(&at(key), format!("must lie in {lo} … {hi} ({what})")));
            }
        }
        Ok(v)
    };
    let lt = LostTrack {
        fresh_s: check("fresh_s", raw.fresh_s, 0.0, 1e4, "s")?,
        coast_s: check("coast_s", raw.coast_s, 0.0, 1e4, "s")?,
        lost_after_s: check("lost_after_s", raw.lost_after_s, 1e-3, 1e4, "s")?,
        search_after_s: check("search_after_s", raw.search_after_s, 0.0, 1e4, "s")?,
        hold_speed_factor: check(
            "hold_speed_factor",
            raw.hold_speed_factor,
            0.0,
            1.0,
            "a share of the last good speed",
        )?,
        min_speed_mps: check("min_speed_mps", raw.min_speed_mps, 0.0, 10.0, "m/s")?,
        search_speed_mps: check("search_speed_mps", raw.search_speed_mps, 0.0, 10.0, "m/s")?,
        search_yaw_rate_rad_s: check(
            "search_yaw_rate_deg_s",
            raw.search_yaw_rate_deg_s,
            0.0,
            114.0,
            "°/s",
        )?
        .map(f64::to_radians),
    };
    for (a, va, b, vb) in [
        ("fresh_s", lt.fresh_s, "coast_s", lt.coast_s),
        ("coast_s", lt.coast_s, "lost_after_s", lt.lost_after_s),
        ("coast_s", lt.coast_s, "search_after_s", lt.search_after_s),
    ] {
        if let (Some(x), Some(y)) = (va, vb)
            && x > y
        {
            return Err(src.error_at(
                &at(b),
                format!("{b} = {y} is shorter than {a} = {x}; make {b} at least {x}"),
            ));
        }
    }
    Ok(lt)
}

fn yes() -> bool {
    true
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFollow {
    pub(crate) target: String,
    range_m: Option<f64>,
    bearing_deg: Option<f64>,
    depth_offset_m: Option<f64>,
    along_m: Option<f64>,
    across_m: Option<f64>,
    down_m: Option<f64>,
    #[serde(default = "one")]
    weight: f64,
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawDisturbances {
    #[serde(default)]
    frame_drop_probability: f64,
    #[serde(default)]
    occlusions: Vec<RawOcclusion>,
    water_change: Option<RawWaterChange>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOcclusion {
    start_s: f64,
    end_s: f64,
    #[serde(default)]
    vehicles: Vec<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWaterChange {
    start_s: f64,
    end_s: f64,
    attenuation_per_m: f64,
}

/// What the leader does after its last waypoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissionEnd {
    Continue,
    Loop,
    Stop,
}

/// The leader's path.
#[derive(Debug, Clone, PartialEq)]
pub enum MissionPath {
    /// NED waypoints, m.
    Waypoints(Vec<[f64; 3]>),
    /// A lawnmower survey (expanded by the controller crate).
    Lawnmower {
        start_north: f64,
        start_east: f64,
        heading_rad: f64,
        leg_length_m: f64,
        spacing_m: f64,
        legs: usize,
        depth_m: f64,
        starboard: bool,
    },
}

/// A leader's mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    pub path: MissionPath,
    pub speed_mps: f64,
    pub end: MissionEnd,
    pub max_heading_rate_rad_s: Option<f64>,
    pub lookahead_m: Option<f64>,
}

/// The slot of a follower relative to one watched vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FollowOffset {
    /// Horizontal range, bearing from the reference direction (+ starboard, π = behind) and a
    /// depth difference (+: follower deeper).
    RangeBearing {
        range_m: f64,
        bearing_rad: f64,
        depth_offset_m: f64,
    },
    /// Along (+ ahead), across (+ starboard) the reference direction, and down, m.
    Level {
        along_m: f64,
        across_m: f64,
        down_m: f64,
    },
}

impl FollowOffset {
    /// Commanded horizontal range and bearing (rad, from the reference direction).
    #[must_use]
    pub fn range_bearing(&self) -> (f64, f64) {
        match *self {
            Self::RangeBearing {
                range_m,
                bearing_rad,
                ..
            } => (range_m, bearing_rad),
            Self::Level {
                along_m, across_m, ..
            } => (along_m.hypot(across_m), across_m.atan2(along_m)),
        }
    }

    /// Whether the slot is directly behind the watched vehicle.
    #[must_use]
    pub fn directly_behind(&self) -> bool {
        let (_, b) = self.range_bearing();
        (b.abs() - std::f64::consts::PI).abs() < 1e-9
    }
}

/// One watched vehicle of a follower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowLink {
    /// Index of the watched vehicle in [`crate::world::World::vehicles`].
    pub target: usize,
    pub offset: FollowOffset,
    pub weight: f64,
}

/// Which direction the offsets are measured from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FollowReference {
    /// The line of sight to the watched vehicle (slots directly behind only).
    LineOfSight,
    /// The watched vehicle's estimated course over ground.
    Course,
    /// The watched vehicle's estimated heading.
    Heading,
    /// A fixed NED direction, rad (a formation frame aligned with a survey line: a lateral
    /// move of the leader shifts the slots without turning them).
    Fixed(f64),
}

/// A follower's formation.
#[derive(Debug, Clone, PartialEq)]
pub struct Formation {
    pub links: Vec<FollowLink>,
    pub reference: FollowReference,
    /// Lookahead of the cross-track correction, m (`None`: the controller's default, 5 m).
    pub lookahead_m: Option<f64>,
    /// Share of the slot's sideways velocity steered along (`None`: the default, 1).
    pub velocity_feedforward: Option<f64>,
}

/// A window in which the lights watched by some cameras are hidden.
#[derive(Debug, Clone, PartialEq)]
pub struct Occlusion {
    pub start_s: f64,
    pub end_s: f64,
    /// Vehicles whose cameras are affected (indices); empty: every camera.
    pub vehicles: Vec<usize>,
}

/// Water whose attenuation ramps linearly from the world's value to another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaterChange {
    pub start_s: f64,
    pub end_s: f64,
    pub attenuation_per_m: f64,
}

/// Disturbances applied by the loop.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Disturbances {
    pub frame_drop_probability: f64,
    pub occlusions: Vec<Occlusion>,
    pub water_change: Option<WaterChange>,
}

impl Disturbances {
    /// Whether vehicle `k`'s camera is occluded at `t`.
    #[must_use]
    pub fn occluded(&self, k: usize, t: f64) -> bool {
        self.occlusions.iter().any(|o| {
            t >= o.start_s && t < o.end_s && (o.vehicles.is_empty() || o.vehicles.contains(&k))
        })
    }

    /// The water at `t`: `base` with its attenuation (and scattering, in proportion) ramped.
    #[must_use]
    pub fn water_at(&self, base: &Water, t: f64) -> Water {
        let Some(w) = self.water_change else {
            return *base;
        };
        let a = if t <= w.start_s {
            0.0
        } else if t >= w.end_s || w.end_s <= w.start_s {
            1.0
        } else {
            (t - w.start_s) / (w.end_s - w.start_s)
        };
        let c = base.attenuation_per_m + a * (w.attenuation_per_m - base.attenuation_per_m);
        let mut out = *base;
        if base.attenuation_per_m > 0.0 {
            out.scattering_per_m = base.scattering_per_m * c / base.attenuation_per_m;
        }
        out.attenuation_per_m = c;
        out
    }
}

pub(crate) fn parse_mission(
    src: &SourceFile,
    idx: &str,
    m: &RawMission,
) -> Result<Mission, SchemaError> {
    let at = |k: &'static str| ["vehicles", idx, "mission", k];
    finite(src, &at("speed_mps"), m.speed_mps)?;
    if m.speed_mps <= 0.0 || m.speed_mps > 10.0 {
        return Err(src.error_at(&at("speed_mps"), "must be in (0, 10] m/s"));
    }
    let end = match m.end.as_deref() {
        None | Some("continue") => MissionEnd::Continue,
        Some("loop") => MissionEnd::Loop,
        Some("stop") => MissionEnd::Stop,
        Some(other) => {
            return Err(src.error_at(
                &at("end"),
                format!("`{other}` is not a mission end; give \"continue\", \"loop\" or \"stop\""),
            ));
        }
    };
    for (k, v) in [
        ("max_heading_rate_deg_s", m.max_heading_rate_deg_s),
        ("lookahead_m", m.lookahead_m),
    ] {
        if let Some(v) = v {
            finite(src, &at(k), v)?;
            if v <= 0.0 {
                return Err(src.error_at(&at(k), "must be positive"));
            }
        }
    }
    if let Some(v) = m.max_heading_rate_deg_s {
        bounds::positive_at_most(src, &at("max_heading_rate_deg_s"), v, 360.0, "°/s")?;
    }
    if let Some(v) = m.lookahead_m {
        bounds::positive_at_most(src, &at("lookahead_m"), v, MAX_DISTANCE_M, "m")?;
    }
    let path = match (&m.waypoints, &m.lawnmower) {
        (Some(w), None) => {
            if w.len() < 2 {
                return Err(src.error_at(&at("waypoints"), "give at least two waypoints"));
            }
            bounds::count_at_most(src, &at("waypoints"), w.len(), MAX_LIST, "waypoints")?;
            for p in w {
                bounds::vector_within(src, &at("waypoints"), p, MAX_POSITION_M, "m")?;
            }
            MissionPath::Waypoints(w.clone())
        }
        (None, Some(l)) => {
            let lat = |k: &'static str| ["vehicles", idx, "mission", "lawnmower", k];
            for (k, v) in [
                ("start", l.start[0]),
                ("start", l.start[1]),
                ("heading_deg", l.heading_deg),
                ("leg_length_m", l.leg_length_m),
                ("spacing_m", l.spacing_m),
                ("depth_m", l.depth_m),
            ] {
                finite(src, &lat(k), v)?;
            }
            for (k, v) in [("leg_length_m", l.leg_length_m), ("spacing_m", l.spacing_m)] {
                if v <= 0.0 {
                    return Err(src.error_at(&lat(k), "must be positive (m)"));
                }
            }
            if l.legs == 0 {
                return Err(src.error_at(&lat("legs"), "must be at least 1"));
            }
            if l.legs > MAX_LAWNMOWER_LEGS {
                return Err(src.error_at(
                    &lat("legs"),
                    format!(
                        "{} legs are above the limit of {MAX_LAWNMOWER_LEGS}; survey fewer legs (or split the survey into missions)",
                        l.legs
                    ),
                ));
            }
            for (k, v) in [("leg_length_m", l.leg_length_m), ("spacing_m", l.spacing_m)] {
                bounds::positive_at_most(src, &lat(k), v, MAX_DISTANCE_M, "m")?;
            }
            for (k, v) in [
                ("start", l.start[0]),
                ("start", l.start[1]),
                ("depth_m", l.depth_m),
            ] {
                bounds::within(src, &lat(k), v, -MAX_POSITION_M, MAX_POSITION_M, "m")?;
            }
            bounds::within(
                src,
                &lat("heading_deg"),
                l.heading_deg,
                -3600.0,
                3600.0,
                "°",
            )?;
            MissionPath::Lawnmower {
                start_north: l.start[0],
                start_east: l.start[1],
                heading_rad: l.heading_deg.to_radians(),
                leg_length_m: l.leg_length_m,
                spacing_m: l.spacing_m,
                legs: l.legs,
                depth_m: l.depth_m,
                starboard: l.starboard,
            }
        }
        _ => {
            return Err(src.error_at(
                &["vehicles", idx, "mission"],
                "give exactly one of `waypoints` or `[vehicles.mission.lawnmower]`",
            ));
        }
    };
    Ok(Mission {
        path,
        speed_mps: m.speed_mps,
        end,
        max_heading_rate_rad_s: m.max_heading_rate_deg_s.map(f64::to_radians),
        lookahead_m: m.lookahead_m,
    })
}

/// A follower's keys in its `[[vehicles]]` table.
pub(crate) struct FollowerKeys<'a> {
    pub(crate) follow: &'a [RawFollow],
    pub(crate) reference: Option<&'a str>,
    pub(crate) reference_heading_deg: Option<f64>,
    pub(crate) lookahead_m: Option<f64>,
    pub(crate) velocity_feedforward: Option<f64>,
}

/// Parse a follower's links; `names` are the vehicles' names in world order, `me` its index.
pub(crate) fn parse_formation(
    src: &SourceFile,
    idx: &str,
    me: usize,
    names: &[&str],
    keys: &FollowerKeys<'_>,
) -> Result<Formation, SchemaError> {
    let FollowerKeys {
        follow,
        reference,
        reference_heading_deg,
        lookahead_m,
        velocity_feedforward,
    } = *keys;
    if let Some(k) = velocity_feedforward {
        finite(src, &["vehicles", idx, "follow_velocity_feedforward"], k)?;
        if !(0.0..=1.0).contains(&k) {
            return Err(src.error_at(
                &["vehicles", idx, "follow_velocity_feedforward"],
                "must lie in 0 … 1 (a share of the slot's sideways velocity)",
            ));
        }
    }
    if let Some(l) = lookahead_m {
        finite(src, &["vehicles", idx, "follow_lookahead_m"], l)?;
        if l <= 0.0 {
            return Err(src.error_at(
                &["vehicles", idx, "follow_lookahead_m"],
                "must be positive (m)",
            ));
        }
        bounds::positive_at_most(
            src,
            &["vehicles", idx, "follow_lookahead_m"],
            l,
            MAX_DISTANCE_M,
            "m",
        )?;
    }
    if follow.is_empty() {
        return Err(src.error_at(
            &["vehicles", idx, "role"],
            "a follower needs at least one [[vehicles.follow]] table (which vehicle, what offset)",
        ));
    }
    bounds::count_at_most(
        src,
        &["vehicles", idx, "follow"],
        follow.len(),
        MAX_FOLLOW_LINKS,
        "[[vehicles.follow]] links",
    )?;
    let mut links = Vec::new();
    for (j, f) in follow.iter().enumerate() {
        let jdx = j.to_string();
        let at = |k: &'static str| ["vehicles", idx, "follow", jdx.as_str(), k];
        let Some(target) = names.iter().position(|n| *n == f.target) else {
            return Err(src.error_at(
                &at("target"),
                format!("no vehicle `{}`; vehicles are {names:?}", f.target),
            ));
        };
        if target == me {
            return Err(src.error_at(&at("target"), "a vehicle cannot follow itself"));
        }
        if links.iter().any(|l: &FollowLink| l.target == target) {
            return Err(src.error_at(&at("target"), format!("`{}` is followed twice", f.target)));
        }
        let polar = f.range_m.is_some() || f.bearing_deg.is_some() || f.depth_offset_m.is_some();
        let level = f.along_m.is_some() || f.across_m.is_some() || f.down_m.is_some();
        let offset = match (polar, level) {
            (true, false) => {
                let Some(range) = f.range_m else {
                    return Err(src.error_at(&at("range_m"), "missing (m)"));
                };
                finite(src, &at("range_m"), range)?;
                if range <= 0.0 {
                    return Err(src.error_at(&at("range_m"), "must be positive (m)"));
                }
                bounds::positive_at_most(src, &at("range_m"), range, MAX_DISTANCE_M, "m")?;
                let bearing = f.bearing_deg.unwrap_or(180.0);
                bounds::within(src, &at("bearing_deg"), bearing, -3600.0, 3600.0, "°")?;
                let depth = f.depth_offset_m.unwrap_or(0.0);
                bounds::within(
                    src,
                    &at("depth_offset_m"),
                    depth,
                    -MAX_DISTANCE_M,
                    MAX_DISTANCE_M,
                    "m",
                )?;
                FollowOffset::RangeBearing {
                    range_m: range,
                    bearing_rad: bearing.to_radians(),
                    depth_offset_m: depth,
                }
            }
            (false, true) => {
                let along = f.along_m.unwrap_or(0.0);
                let across = f.across_m.unwrap_or(0.0);
                let down = f.down_m.unwrap_or(0.0);
                for (k, v) in [("along_m", along), ("across_m", across), ("down_m", down)] {
                    bounds::within(src, &at(k), v, -MAX_DISTANCE_M, MAX_DISTANCE_M, "m")?;
                }
                if along.hypot(across) <= 0.0 {
                    return Err(src.error_at(
                        &at("along_m"),
                        "the slot must be away from the watched vehicle",
                    ));
                }
                FollowOffset::Level {
                    along_m: along,
                    across_m: across,
                    down_m: down,
                }
            }
            _ => {
                return Err(src.error_at(
                    &["vehicles", idx, "follow", jdx.as_str()],
                    "give `range_m` (with `bearing_deg`, `depth_offset_m`) or `along_m`/`across_m`/`down_m`, not both",
                ));
            }
        };
        finite(src, &at("weight"), f.weight)?;
        if f.weight <= 0.0 {
            return Err(src.error_at(&at("weight"), "must be positive"));
        }
        bounds::positive_at_most(src, &at("weight"), f.weight, 1e6, "")?;
        links.push(FollowLink {
            target,
            offset,
            weight: f.weight,
        });
    }
    let all_behind = links.iter().all(|l| l.offset.directly_behind());
    let reference = match reference {
        None if all_behind => FollowReference::LineOfSight,
        None | Some("course") => FollowReference::Course,
        Some("line_of_sight") => {
            if !all_behind {
                return Err(src.error_at(
                    &["vehicles", idx, "reference"],
                    "the line-of-sight reference needs every slot directly behind (bearing 180°); use \"course\" or \"heading\"",
                ));
            }
            FollowReference::LineOfSight
        }
        Some("heading") => FollowReference::Heading,
        Some("fixed") => {
            let Some(h) = reference_heading_deg else {
                return Err(src.error_at(
                    &["vehicles", idx, "reference"],
                    "a fixed reference needs `reference_heading_deg` (NED, 0 = north)",
                ));
            };
            finite(src, &["vehicles", idx, "reference_heading_deg"], h)?;
            FollowReference::Fixed(h.to_radians())
        }
        Some(other) => {
            return Err(src.error_at(
                &["vehicles", idx, "reference"],
                format!("`{other}` is not a reference; give \"line_of_sight\", \"course\", \"heading\" or \"fixed\""),
            ));
        }
    };
    Ok(Formation {
        links,
        reference,
        lookahead_m,
        velocity_feedforward,
    })
}

pub(crate) fn parse_disturbances(
    src: &SourceFile,
    raw: Option<&RawDisturbances>,
    names: &[&str],
    duration_s: f64,
    base_water: &Water,
) -> Result<Disturbances, SchemaError> {
    let Some(d) = raw else {
        return Ok(Disturbances::default());
    };
    let p = finite(
        src,
        &["disturbances", "frame_drop_probability"],
        d.frame_drop_probability,
    )?;
    if !(0.0..1.0).contains(&p) {
        return Err(src.error_at(
            &["disturbances", "frame_drop_probability"],
            "must be in [0, 1)",
        ));
    }
    bounds::count_at_most(
        src,
        &["disturbances", "occlusions"],
        d.occlusions.len(),
        MAX_LIST,
        "occlusion windows",
    )?;
    let mut occlusions = Vec::new();
    for (i, o) in d.occlusions.iter().enumerate() {
        let idx = i.to_string();
        let at = |k: &'static str| ["disturbances", "occlusions", idx.as_str(), k];
        finite(src, &at("start_s"), o.start_s)?;
        finite(src, &at("end_s"), o.end_s)?;
        if o.start_s < 0.0 || o.end_s <= o.start_s {
            return Err(src.error_at(&at("end_s"), "need 0 ≤ start_s < end_s"));
        }
        if o.start_s >= duration_s {
            return Err(src.error_at(
                &at("start_s"),
                format!("starts after the run ends ({duration_s} s)"),
            ));
        }
        bounds::count_at_most(src, &at("vehicles"), o.vehicles.len(), MAX_LIST, "vehicles")?;
        let mut vehicles = Vec::new();
        for v in &o.vehicles {
            let Some(k) = names.iter().position(|n| n == v) else {
                return Err(src.error_at(
                    &at("vehicles"),
                    format!("no vehicle `{v}`; vehicles are {names:?}"),
                ));
            };
            vehicles.push(k);
        }
        occlusions.push(Occlusion {
            start_s: o.start_s,
            end_s: o.end_s,
            vehicles,
        });
    }
    let water_change = match &d.water_change {
        None => None,
        Some(w) => {
            let at = |k: &'static str| ["disturbances", "water_change", k];
            finite(src, &at("start_s"), w.start_s)?;
            finite(src, &at("end_s"), w.end_s)?;
            finite(src, &at("attenuation_per_m"), w.attenuation_per_m)?;
            if w.start_s < 0.0 || w.end_s < w.start_s {
                return Err(src.error_at(&at("end_s"), "need 0 ≤ start_s ≤ end_s"));
            }
            if w.attenuation_per_m <= 0.0 || w.attenuation_per_m > 5.0 {
                return Err(src.error_at(&at("attenuation_per_m"), "must be in (0, 5] m⁻¹"));
            }
            let change = WaterChange {
                start_s: w.start_s,
                end_s: w.end_s,
                attenuation_per_m: w.attenuation_per_m,
            };
            let probe = Disturbances {
                water_change: Some(change),
                ..Disturbances::default()
            };
            probe
                .water_at(base_water, w.end_s)
                .validate()
                .map_err(|e| src.error_at(&at("attenuation_per_m"), e.to_string()))?;
            Some(change)
        }
    };
    Ok(Disturbances {
        frame_drop_probability: p,
        occlusions,
        water_change,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn water_ramps_linearly_and_scales_scattering() {
        let base = Water::pool();
        let d = Disturbances {
            water_change: Some(WaterChange {
                start_s: 10.0,
                end_s: 20.0,
                attenuation_per_m: 0.40,
            }),
            ..Disturbances::default()
        };
        assert!((d.water_at(&base, 0.0).attenuation_per_m - base.attenuation_per_m).abs() < 1e-12);
        let mid = d.water_at(&base, 15.0);
        let expect = base.attenuation_per_m + 0.5 * (0.40 - base.attenuation_per_m);
        assert!((mid.attenuation_per_m - expect).abs() < 1e-12);
        let ratio = mid.scattering_per_m / mid.attenuation_per_m;
        assert!((ratio - base.scattering_per_m / base.attenuation_per_m).abs() < 1e-12);
        assert!((d.water_at(&base, 30.0).attenuation_per_m - 0.40).abs() < 1e-12);
    }

    #[test]
    fn occlusion_windows_select_vehicles_and_times() {
        let d = Disturbances {
            occlusions: vec![Occlusion {
                start_s: 5.0,
                end_s: 7.0,
                vehicles: vec![1],
            }],
            ..Disturbances::default()
        };
        assert!(d.occluded(1, 5.0) && d.occluded(1, 6.9));
        assert!(!d.occluded(1, 7.0) && !d.occluded(1, 4.9) && !d.occluded(0, 6.0));
    }

    #[test]
    fn level_offsets_give_range_and_bearing() {
        let o = FollowOffset::Level {
            along_m: -3.0,
            across_m: 4.0,
            down_m: 0.0,
        };
        let (r, b) = o.range_bearing();
        assert!((r - 5.0).abs() < 1e-12);
        assert!((b - 4.0_f64.atan2(-3.0)).abs() < 1e-12);
        assert!(!o.directly_behind());
        let behind = FollowOffset::RangeBearing {
            range_m: 5.0,
            bearing_rad: std::f64::consts::PI,
            depth_offset_m: 0.0,
        };
        assert!(behind.directly_behind());
    }
}
