//! The docking station: a fixed funnel that narrows into a cradle tube closed by a back stop,
//! built from convex pieces (one thin convex slab per angular segment), and the rules that turn
//! contacts and the vehicle's nose position into a docking outcome.
//!
//! Station frame: origin at the back stop's face on the axis, +x along the axis out through the
//! mouth (a docking vehicle travels toward −x). The cradle tube spans 0 ≤ x ≤ `cradle_length`
//! with inner radius `throat_radius`; the cone widens from there to `mouth_radius` at
//! x = `cradle_length + funnel_length`; a flat rim (a flange of radial width `rim_width`) faces
//! the approaching vehicle at the mouth.
//!
//! Outcomes, for one vehicle and one station ([`DockingOutcome`]):
//! - **Captured**: the vehicle's nose is inside the cradle (0 − `wall_thickness` ≤ x ≤
//!   `cradle_length`, radial distance ≤ `throat_radius`) and the nose's speed relative to the
//!   station is below `capture_speed`. Once captured the outcome stays captured.
//! - **SlidIn**: not captured, but the nose has passed the mouth into the funnel or cradle after
//!   touching the cone (the funnel guided it).
//! - **RimHit**: the hull touched the rim and the nose has not entered the funnel.
//! - **Approaching**: none of the above.

use nalgebra::{Isometry3, Point3, Vector3};

/// Geometry and capture rule of a docking station. Lengths in m, speeds in m/s.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DockingStationParams {
    /// Pose of the station frame in the world (NED).
    pub world_from_station: Isometry3<f64>,
    /// Inner radius of the funnel mouth.
    pub mouth_radius: f64,
    /// Inner radius of the throat and the cradle tube.
    pub throat_radius: f64,
    /// Axial length of the cone.
    pub funnel_length: f64,
    /// Axial length of the cradle tube.
    pub cradle_length: f64,
    /// Thickness of every wall.
    pub wall_thickness: f64,
    /// Radial width of the flat rim at the mouth.
    pub rim_width: f64,
    /// Angular segments of the convex decomposition.
    pub segments: usize,
    /// Nose speed relative to the station below which a nose in the cradle counts as captured.
    pub capture_speed: f64,
}

impl DockingStationParams {
    /// A station sized for a vehicle of hull diameter `hull_diameter` at `world_from_station`:
    /// throat 30 % wider than the hull, mouth radius 0.5 m, 32° cone half-angle.
    #[must_use]
    pub fn for_hull(world_from_station: Isometry3<f64>, hull_diameter: f64) -> Self {
        let throat = 0.65 * hull_diameter;
        Self {
            world_from_station,
            mouth_radius: 0.5,
            throat_radius: throat,
            funnel_length: (0.5 - throat) / 32.0_f64.to_radians().tan(),
            cradle_length: 0.5,
            wall_thickness: 0.02,
            rim_width: 0.08,
            segments: 24,
            capture_speed: 0.25,
        }
    }

    /// x of the mouth plane in the station frame.
    #[must_use]
    pub fn mouth_x(&self) -> f64 {
        self.cradle_length + self.funnel_length
    }

    pub(crate) fn validate(&self) -> Result<(), String> {
        let n = [
            self.mouth_radius,
            self.throat_radius,
            self.funnel_length,
            self.cradle_length,
            self.wall_thickness,
            self.rim_width,
            self.capture_speed,
        ];
        if n.iter().any(|x| !x.is_finite() || *x <= 0.0) {
            return Err("every length and the capture speed must be positive and finite".into());
        }
        if self.mouth_radius <= self.throat_radius {
            return Err("the mouth must be wider than the throat".into());
        }
        if self.segments < 6 {
            return Err("use at least 6 segments".into());
        }
        Ok(())
    }

    /// Convex pieces in the station frame: (part, points of the convex hull), and the back stop
    /// as a box (half extents, centre).
    pub(crate) fn pieces(&self) -> Vec<(StationPart, Vec<Point3<f64>>)> {
        let t = self.wall_thickness;
        let n = self.segments;
        let x_throat = self.cradle_length;
        let x_mouth = self.mouth_x();
        let ring = |x: f64, r: f64, a: f64| Point3::new(x, r * a.cos(), r * a.sin());
        let mut out = Vec::with_capacity(3 * n + 1);
        for i in 0..n {
            let a0 = std::f64::consts::TAU * i as f64 / n as f64;
            let a1 = std::f64::consts::TAU * (i + 1) as f64 / n as f64;
            // Cradle tube slab.
            let rt = self.throat_radius;
            let mut tube = Vec::with_capacity(8);
            for &a in &[a0, a1] {
                for &(x, r) in &[(0.0, rt), (x_throat, rt), (0.0, rt + t), (x_throat, rt + t)] {
                    tube.push(ring(x, r / (0.5 * (a1 - a0)).cos(), a));
                }
            }
            out.push((StationPart::Cradle, tube));
            // Cone slab: inner surface from the throat to the mouth, thickness t outward.
            let mut cone = Vec::with_capacity(8);
            for &a in &[a0, a1] {
                for &(x, r) in &[
                    (x_throat, rt),
                    (x_mouth, self.mouth_radius),
                    (x_throat, rt + t),
                    (x_mouth, self.mouth_radius + t),
                ] {
                    cone.push(ring(x, r / (0.5 * (a1 - a0)).cos(), a));
                }
            }
            out.push((StationPart::Cone, cone));
            // Rim flange: annulus sector facing +x just in front of the mouth.
            let mut rim = Vec::with_capacity(8);
            let r0 = self.mouth_radius;
            let r1 = self.mouth_radius + self.rim_width;
            for &a in &[a0, a1] {
                for &(x, r) in &[
                    (x_mouth, r0),
                    (x_mouth + t, r0),
                    (x_mouth, r1),
                    (x_mouth + t, r1),
                ] {
                    rim.push(ring(x, r / (0.5 * (a1 - a0)).cos(), a));
                }
            }
            out.push((StationPart::Rim, rim));
        }
        // Back stop: a square plate behind the cradle.
        let h = self.throat_radius + t;
        let mut stop = Vec::with_capacity(8);
        for &x in &[-t, 0.0] {
            for &(y, z) in &[(-h, -h), (h, -h), (h, h), (-h, h)] {
                stop.push(Point3::new(x, y, z));
            }
        }
        out.push((StationPart::Cradle, stop));
        out
    }

    /// Is a point (station frame) inside the cradle's capture zone?
    #[must_use]
    pub fn in_cradle(&self, p_station: &Point3<f64>) -> bool {
        let radial = p_station.y.hypot(p_station.z);
        p_station.x >= -self.wall_thickness
            && p_station.x <= self.cradle_length
            && radial <= self.throat_radius
    }

    /// Is a point (station frame) inside the funnel or cradle (behind the mouth, within the
    /// cone's radius there)?
    #[must_use]
    pub fn inside(&self, p_station: &Point3<f64>) -> bool {
        let x = p_station.x;
        if x < -self.wall_thickness || x > self.mouth_x() {
            return false;
        }
        let radial = p_station.y.hypot(p_station.z);
        let r_allowed = if x <= self.cradle_length {
            self.throat_radius
        } else {
            self.throat_radius
                + (self.mouth_radius - self.throat_radius) * (x - self.cradle_length)
                    / self.funnel_length
        };
        radial <= r_allowed
    }

    /// Unit axis pointing out of the mouth, world frame.
    #[must_use]
    pub fn axis_world(&self) -> Vector3<f64> {
        self.world_from_station.rotation * Vector3::x()
    }
}

/// Which part of a station a contact touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum StationPart {
    /// The flat flange at the mouth.
    Rim,
    /// The funnel's cone.
    Cone,
    /// The cradle tube and its back stop.
    Cradle,
}

/// How a docking attempt stands (see the module documentation for the definitions).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum DockingOutcome {
    Approaching,
    RimHit,
    SlidIn,
    Captured,
}

/// The record of one vehicle's attempt at one station.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[allow(clippy::struct_excessive_bools)] // independent facts about one attempt, not a state machine
pub struct DockingStatus {
    pub outcome: DockingOutcome,
    pub touched_rim: bool,
    pub touched_cone: bool,
    pub touched_cradle: bool,
    /// The nose has been inside the funnel or cradle.
    pub nose_entered: bool,
    /// Simulation time of capture, s.
    pub captured_at: Option<f64>,
}

impl Default for DockingStatus {
    fn default() -> Self {
        Self {
            outcome: DockingOutcome::Approaching,
            touched_rim: false,
            touched_cone: false,
            touched_cradle: false,
            nose_entered: false,
            captured_at: None,
        }
    }
}

impl DockingStatus {
    /// Record a contact with a part.
    pub(crate) fn touch(&mut self, part: StationPart) {
        match part {
            StationPart::Rim => self.touched_rim = true,
            StationPart::Cone => self.touched_cone = true,
            StationPart::Cradle => self.touched_cradle = true,
        }
    }

    /// Update the outcome from the nose position (station frame) and its relative speed.
    pub(crate) fn update(
        &mut self,
        station: &DockingStationParams,
        nose: &Point3<f64>,
        nose_speed: f64,
        t: f64,
    ) {
        if self.outcome == DockingOutcome::Captured {
            return;
        }
        if station.inside(nose) {
            self.nose_entered = true;
        }
        self.outcome = if station.in_cradle(nose) && nose_speed < station.capture_speed {
            self.captured_at = Some(t);
            DockingOutcome::Captured
        } else if self.nose_entered && self.touched_cone {
            DockingOutcome::SlidIn
        } else if self.touched_rim && !self.nose_entered {
            DockingOutcome::RimHit
        } else {
            DockingOutcome::Approaching
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zones() {
        let s = DockingStationParams::for_hull(Isometry3::identity(), 0.191);
        s.validate().unwrap();
        assert!(s.in_cradle(&Point3::new(0.1, 0.0, 0.05)));
        assert!(!s.in_cradle(&Point3::new(0.1, 0.0, 0.2)));
        assert!(s.inside(&Point3::new(s.mouth_x() - 0.01, 0.45, 0.0)));
        assert!(!s.inside(&Point3::new(s.mouth_x() + 0.01, 0.0, 0.0)));
        assert_eq!(s.pieces().len(), 3 * s.segments + 1);
    }

    #[test]
    fn outcome_rules() {
        let s = DockingStationParams::for_hull(Isometry3::identity(), 0.191);
        let mut st = DockingStatus::default();
        st.update(&s, &Point3::new(3.0, 0.0, 0.0), 0.5, 0.0);
        assert_eq!(st.outcome, DockingOutcome::Approaching);
        st.touch(StationPart::Rim);
        st.update(&s, &Point3::new(s.mouth_x() + 0.1, 0.5, 0.0), 0.5, 0.1);
        assert_eq!(st.outcome, DockingOutcome::RimHit);
        let mut st = DockingStatus::default();
        st.touch(StationPart::Cone);
        st.update(&s, &Point3::new(0.8, 0.1, 0.0), 0.4, 1.0);
        assert_eq!(st.outcome, DockingOutcome::SlidIn);
        st.update(&s, &Point3::new(0.05, 0.0, 0.0), 0.4, 2.0);
        assert_eq!(
            st.outcome,
            DockingOutcome::SlidIn,
            "too fast to be captured"
        );
        st.update(&s, &Point3::new(0.02, 0.0, 0.0), 0.05, 3.0);
        assert_eq!(st.outcome, DockingOutcome::Captured);
        assert_eq!(st.captured_at, Some(3.0));
    }
}
