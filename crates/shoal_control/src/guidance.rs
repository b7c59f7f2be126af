//! Path guidance for the leader: waypoint lists, lawnmower survey patterns and line-of-sight
//! path following.
//!
//! Line of sight (Fossen 2011, *Handbook of Marine Craft Hydrodynamics and Motion Control*,
//! §10.3.2, lookahead-based steering): for the straight segment from waypoint k to k+1 with
//! path-tangential angle `π_p`, the along-track and cross-track errors are
//! `[s, e] = R(π_p)ᵀ (p − p_k)` (e > 0: the vehicle is to starboard of the path), and the desired
//! course is `χ_d = π_p − atan(e / Δ)` with the lookahead distance Δ. Integral LOS (Børhaug,
//! Pavlov & Pettersen 2008; Fossen 2011 eq. 10.84) adds `σ y_int` inside the arctangent with
//! `ẏ_int = Δ e / (Δ² + (e + σ y_int)²)`, which removes the steady cross-track offset a constant
//! current causes when the autopilot tracks heading rather than course.
//! A waypoint is reached when the along-track distance left is under the acceptance radius.

use nalgebra::Vector3;
use shoal_math::wrap_pi;

use crate::{ControlError, check_positive, check_range};

/// A point of the mission in the navigation frame (NED), with an optional speed for the segment
/// that ends at it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    pub north: f64,
    pub east: f64,
    /// Depth, m (positive down).
    pub depth: f64,
    /// Speed on the segment towards this waypoint, m/s; `None`: the mission speed.
    pub speed: Option<f64>,
}

impl Waypoint {
    #[must_use]
    pub fn new(north: f64, east: f64, depth: f64) -> Self {
        Self {
            north,
            east,
            depth,
            speed: None,
        }
    }
}

/// A lawnmower (boustrophedon) survey: parallel legs joined by short cross legs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawnmowerParams {
    /// Start of the first leg, NED metres.
    pub start_north: f64,
    pub start_east: f64,
    /// Direction of the first leg, rad (0 = north, π/2 = east).
    pub heading: f64,
    /// Length of each leg, m.
    pub leg_length: f64,
    /// Distance between neighbouring legs, m.
    pub spacing: f64,
    /// Number of legs (≥ 1).
    pub legs: usize,
    /// Survey depth, m.
    pub depth: f64,
    /// Step to starboard of the first leg (true) or to port.
    pub starboard: bool,
}

/// The waypoints of a lawnmower: two per leg (its start and end), so the cross legs are the
/// segments between them.
pub fn lawnmower(p: &LawnmowerParams) -> Result<Vec<Waypoint>, ControlError> {
    check_positive("lawnmower.leg_length", p.leg_length)?;
    check_positive("lawnmower.spacing", p.spacing)?;
    check_range("lawnmower.depth", p.depth, 0.0, 11_000.0)?;
    for (w, v) in [
        ("lawnmower.start_north", p.start_north),
        ("lawnmower.start_east", p.start_east),
        ("lawnmower.heading", p.heading),
    ] {
        if !v.is_finite() {
            return Err(ControlError::NonFinite { what: w.into() });
        }
    }
    if p.legs == 0 {
        return Err(ControlError::Invalid {
            what: "lawnmower.legs".into(),
            message: "must be at least 1".into(),
        });
    }
    let along = Vector3::new(p.heading.cos(), p.heading.sin(), 0.0);
    let side_sign = if p.starboard { 1.0 } else { -1.0 };
    // Starboard of a heading ψ is ψ + 90°.
    let across = Vector3::new(-p.heading.sin(), p.heading.cos(), 0.0) * side_sign;
    let origin = Vector3::new(p.start_north, p.start_east, 0.0);
    let mut out = Vec::with_capacity(2 * p.legs);
    for leg in 0..p.legs {
        let base = origin + across * (leg as f64 * p.spacing);
        let (a, b) = if leg % 2 == 0 {
            (base, base + along * p.leg_length)
        } else {
            (base + along * p.leg_length, base)
        };
        for q in [a, b] {
            out.push(Waypoint::new(q.x, q.y, p.depth));
        }
    }
    Ok(out)
}

/// Parameters of [`LosGuidance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LosParams {
    /// Lookahead distance Δ, m (default 8 m ≈ 6 REMUS lengths: Fossen suggests 1.5–2.5 ship
    /// lengths for ships; a small AUV whose turn takes ~3 s needs more to converge without
    /// overshoot).
    pub lookahead: f64,
    /// Waypoint acceptance: switch when this close along the track, m (default 3 m).
    pub acceptance_radius: f64,
    /// Integral LOS gain σ (0 = plain LOS; default 0.5).
    pub integral_gain: f64,
    /// Bound on |σ y_int|, m (anti-windup; default 5 m).
    pub max_integral: f64,
    /// The integral only runs while |e| is below this, m (anti-windup after large errors and in
    /// turns; default 2 m, above the ~1 m offset a 0.2 m/s cross current causes at 1.5 m/s).
    pub integral_zone: f64,
}

impl Default for LosParams {
    fn default() -> Self {
        Self {
            lookahead: 8.0,
            acceptance_radius: 3.0,
            integral_gain: 0.5,
            max_integral: 5.0,
            integral_zone: 2.0,
        }
    }
}

impl LosParams {
    pub fn validate(&self) -> Result<(), ControlError> {
        check_positive("los.lookahead", self.lookahead)?;
        check_range("los.acceptance_radius", self.acceptance_radius, 0.0, 1e6)?;
        check_range("los.integral_gain", self.integral_gain, 0.0, 100.0)?;
        check_range("los.max_integral", self.max_integral, 0.0, 1e6)?;
        check_positive("los.integral_zone", self.integral_zone)
    }
}

/// One LOS answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LosOutput {
    /// Desired heading (course), rad.
    pub heading: f64,
    /// Desired depth (interpolated along the segment), m.
    pub depth: f64,
    /// Speed of the current segment, if the waypoint gives one.
    pub speed: Option<f64>,
    /// Cross-track error e (positive: vehicle to starboard of the path), m.
    pub cross_track: f64,
    /// Along-track distance still to go on the segment, m.
    pub along_track_to_go: f64,
    /// Index of the waypoint the vehicle is heading for.
    pub target_waypoint: usize,
    /// The last waypoint has been reached (guidance then follows the last segment's extension).
    pub finished: bool,
}

/// Waypoint-to-waypoint (integral) line-of-sight guidance.
#[derive(Debug, Clone, PartialEq)]
pub struct LosGuidance {
    pub params: LosParams,
    waypoints: Vec<Waypoint>,
    /// Index of the segment's end waypoint.
    target: usize,
    finished: bool,
    y_int: f64,
}

impl LosGuidance {
    /// Guidance along `waypoints` (at least two; the vehicle starts on the first segment).
    pub fn new(waypoints: Vec<Waypoint>, params: LosParams) -> Result<Self, ControlError> {
        params.validate()?;
        if waypoints.len() < 2 {
            return Err(ControlError::Invalid {
                what: "mission.waypoints".into(),
                message: format!("{} given; give at least two", waypoints.len()),
            });
        }
        for (i, w) in waypoints.iter().enumerate() {
            if !(w.north.is_finite() && w.east.is_finite() && w.depth.is_finite()) {
                return Err(ControlError::NonFinite {
                    what: format!("mission.waypoints[{i}]"),
                });
            }
            if let Some(s) = w.speed {
                check_positive(&format!("mission.waypoints[{i}].speed"), s)?;
            }
            if i > 0 {
                let a = &waypoints[i - 1];
                if (w.north - a.north).hypot(w.east - a.east) < 1e-6 {
                    return Err(ControlError::Invalid {
                        what: format!("mission.waypoints[{i}]"),
                        message: "repeats the previous waypoint horizontally; remove it".into(),
                    });
                }
            }
        }
        Ok(Self {
            params,
            waypoints,
            target: 1,
            finished: false,
            y_int: 0.0,
        })
    }

    /// The waypoints.
    #[must_use]
    pub fn waypoints(&self) -> &[Waypoint] {
        &self.waypoints
    }

    /// Restart from the first segment.
    pub fn restart(&mut self) {
        self.target = 1;
        self.finished = false;
        self.y_int = 0.0;
    }

    fn segment_frame(&self) -> (Waypoint, Waypoint, f64, f64) {
        let a = self.waypoints[self.target - 1];
        let b = self.waypoints[self.target];
        let pi_p = (b.east - a.east).atan2(b.north - a.north);
        let len = (b.north - a.north).hypot(b.east - a.east);
        (a, b, pi_p, len)
    }

    /// One guidance step at the vehicle's own navigated position.
    pub fn update(&mut self, position: &Vector3<f64>, dt: f64) -> LosOutput {
        // Switch segments (possibly several in one step).
        loop {
            let (a, _, pi_p, len) = self.segment_frame();
            let s = (position.x - a.north) * pi_p.cos() + (position.y - a.east) * pi_p.sin();
            if len - s > self.params.acceptance_radius {
                break;
            }
            if self.target + 1 < self.waypoints.len() {
                self.target += 1;
                self.y_int = 0.0;
            } else {
                self.finished = true;
                break;
            }
        }
        let (a, b, pi_p, len) = self.segment_frame();
        let dx = position.x - a.north;
        let dy = position.y - a.east;
        let s = dx * pi_p.cos() + dy * pi_p.sin();
        let e = -dx * pi_p.sin() + dy * pi_p.cos();
        let p = &self.params;
        let delta = p.lookahead;
        let sigma = p.integral_gain;
        if sigma > 0.0 && dt > 0.0 && e.abs() < p.integral_zone {
            let arg = e + sigma * self.y_int;
            self.y_int += dt * delta * e / (delta * delta + arg * arg);
            let lim = p.max_integral / sigma;
            self.y_int = self.y_int.clamp(-lim, lim);
        }
        let heading = wrap_pi(pi_p - ((e + sigma * self.y_int) / delta).atan());
        let frac = (s / len).clamp(0.0, 1.0);
        LosOutput {
            heading,
            depth: a.depth + frac * (b.depth - a.depth),
            speed: b.speed,
            cross_track: e,
            along_track_to_go: len - s,
            target_waypoint: self.target,
            finished: self.finished,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuator::ControlCommand;
    use crate::autopilot::{Demand, TorpedoAutopilot, TorpedoParams};
    use crate::testsim::Torpedo;
    use approx::assert_relative_eq;

    fn fly(
        guidance: &mut LosGuidance,
        vehicle: &mut Torpedo,
        seconds: f64,
        mut each: impl FnMut(&LosOutput, &Torpedo),
    ) {
        let mut ap = TorpedoAutopilot::new(TorpedoParams::remus100()).unwrap();
        let dt = 0.05;
        for _ in 0..(seconds / dt) as usize {
            let nav = vehicle.nav();
            let out = guidance.update(&nav.position, dt);
            let cmd: ControlCommand = ap.command(
                &Demand::Course {
                    speed: 1.5,
                    heading: out.heading,
                    depth: out.depth,
                },
                &nav,
                dt,
            );
            vehicle.step(&cmd, dt);
            each(&out, vehicle);
        }
    }

    /// A lawnmower has 2 waypoints per leg, legs of the given length alternating direction, and
    /// steps the given spacing to the chosen side (starboard of a north leg is east).
    #[test]
    fn lawnmower_geometry() {
        let w = lawnmower(&LawnmowerParams {
            start_north: 10.0,
            start_east: 0.0,
            heading: 0.0,
            leg_length: 100.0,
            spacing: 20.0,
            legs: 3,
            depth: 5.0,
            starboard: true,
        })
        .unwrap();
        assert_eq!(w.len(), 6);
        assert_relative_eq!(w[1].north, 110.0);
        assert_relative_eq!(w[2].east, 20.0);
        assert_relative_eq!(w[2].north, 110.0);
        assert_relative_eq!(w[3].north, 10.0);
        assert_relative_eq!(w[5].north, 110.0);
        assert_relative_eq!(w[5].east, 40.0, epsilon = 1e-9);
        assert!(w.iter().all(|p| (p.depth - 5.0).abs() < 1e-12));
        let bad = LawnmowerParams {
            legs: 0,
            ..LawnmowerParams {
                start_north: 0.0,
                start_east: 0.0,
                heading: 0.0,
                leg_length: 1.0,
                spacing: 1.0,
                legs: 1,
                depth: 1.0,
                starboard: false,
            }
        };
        assert!(lawnmower(&bad).unwrap_err().to_string().contains("legs"));
    }

    /// The LOS law's sign: a vehicle to starboard of a northbound path (e > 0) is told to steer
    /// to port of north, by atan(e/Δ) (Δ = 6 m here).
    #[test]
    fn los_law_sign() {
        let mut g = LosGuidance::new(
            vec![Waypoint::new(0.0, 0.0, 5.0), Waypoint::new(100.0, 0.0, 5.0)],
            LosParams {
                integral_gain: 0.0,
                lookahead: 6.0,
                ..LosParams::default()
            },
        )
        .unwrap();
        let out = g.update(&Vector3::new(10.0, 6.0, 5.0), 0.1);
        assert_relative_eq!(out.cross_track, 6.0, epsilon = 1e-12);
        assert_relative_eq!(out.heading, -(1.0_f64).atan(), epsilon = 1e-12);
        assert_relative_eq!(out.along_track_to_go, 90.0, epsilon = 1e-12);
    }

    /// LOS with the torpedo autopilot on the kinematic model converges to a straight path: from
    /// 10 m off the line and heading 45° away from it, plain LOS brings the cross-track error
    /// under 0.1 m after 60 s and integral LOS (σ = 0.5) after 90 s; neither overshoots the line by more than 1 m.
    #[test]
    fn converges_to_straight_path() {
        for (sigma, settle) in [(0.0, 60.0), (0.5, 90.0)] {
            let mut g = LosGuidance::new(
                vec![Waypoint::new(0.0, 0.0, 5.0), Waypoint::new(500.0, 0.0, 5.0)],
                LosParams {
                    integral_gain: sigma,
                    ..LosParams::default()
                },
            )
            .unwrap();
            let mut v = Torpedo::new(Vector3::new(0.0, 10.0, 5.0), 45f64.to_radians(), 1.5);
            let mut t = 0.0;
            let mut min_e = f64::MAX;
            let mut worst_late: f64 = 0.0;
            fly(&mut g, &mut v, 150.0, |out, _| {
                t += 0.05;
                min_e = min_e.min(out.cross_track);
                if t > settle {
                    worst_late = worst_late.max(out.cross_track.abs());
                }
            });
            eprintln!(
                "σ {sigma}: overshoot {min_e:.3} m, worst after {settle} s {worst_late:.3} m"
            );
            assert!(worst_late < 0.1, "σ {sigma}: {worst_late}");
            assert!(min_e > -1.0, "σ {sigma}: overshoot {min_e}");
        }
    }

    /// In a 0.2 m/s cross current, plain LOS steering the heading settles with a steady
    /// cross-track offset, while integral LOS drives it to < 0.15 m.
    #[test]
    fn integral_los_removes_current_offset() {
        let run = |sigma: f64| {
            let mut g = LosGuidance::new(
                vec![
                    Waypoint::new(0.0, 0.0, 5.0),
                    Waypoint::new(1000.0, 0.0, 5.0),
                ],
                LosParams {
                    integral_gain: sigma,
                    ..LosParams::default()
                },
            )
            .unwrap();
            let mut v = Torpedo::new(Vector3::new(0.0, 0.0, 5.0), 0.0, 1.5);
            v.current = Vector3::new(0.0, 0.2, 0.0);
            let mut last = 0.0;
            fly(&mut g, &mut v, 300.0, |out, _| last = out.cross_track);
            last
        };
        let plain = run(0.0);
        let ilos = run(0.5);
        assert!(plain.abs() > 0.5, "plain LOS offset {plain}");
        assert!(ilos.abs() < 0.15, "ILOS offset {ilos}");
    }

    /// Following a lawnmower (3 legs of 80 m, 20 m apart): every waypoint is reached in order,
    /// the mission finishes, and on the straight part of each leg (more than 25 m after its
    /// start) the cross-track error stays under 0.5 m.
    #[test]
    fn follows_lawnmower() {
        let wps = lawnmower(&LawnmowerParams {
            start_north: 0.0,
            start_east: 0.0,
            heading: 0.0,
            leg_length: 80.0,
            spacing: 20.0,
            legs: 3,
            depth: 4.0,
            starboard: true,
        })
        .unwrap();
        let mut g = LosGuidance::new(wps.clone(), LosParams::default()).unwrap();
        let mut v = Torpedo::new(Vector3::new(-5.0, 0.0, 4.0), 0.0, 1.5);
        let mut reached = Vec::new();
        let mut finished = false;
        let mut worst: f64 = 0.0;
        fly(&mut g, &mut v, 260.0, |out, veh| {
            if reached.last() != Some(&out.target_waypoint) {
                reached.push(out.target_waypoint);
            }
            finished |= out.finished;
            let leg_wp = out.target_waypoint;
            // Legs are the segments ending at odd waypoints.
            let seg_len = 80.0;
            if leg_wp % 2 == 1 && seg_len - out.along_track_to_go > 25.0 && !out.finished {
                worst = worst.max(out.cross_track.abs());
                assert!(
                    out.cross_track.abs() < 0.5,
                    "leg to wp {leg_wp}: e {} at {:?}",
                    out.cross_track,
                    veh.pos
                );
            }
        });
        eprintln!("lawnmower worst cross-track on legs {worst:.3} m");
        assert_eq!(reached, vec![1, 2, 3, 4, 5]);
        assert!(finished);
    }

    /// Bad missions are refused with the offending index.
    #[test]
    fn bad_missions() {
        assert!(
            LosGuidance::new(vec![Waypoint::new(0.0, 0.0, 1.0)], LosParams::default()).is_err()
        );
        let e = LosGuidance::new(
            vec![Waypoint::new(0.0, 0.0, 1.0), Waypoint::new(0.0, 0.0, 2.0)],
            LosParams::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("waypoints[1]"));
    }
}
