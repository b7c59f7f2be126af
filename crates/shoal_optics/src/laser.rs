//! The radiometry of vector lights (VIOVG paper, Fig. 1b and Fig. 3a): a [`Laser`] is a geometric
//! ray from `shoal_math` (outlet and direction) plus a wavelength, an optical power and a beam
//! divergence; a [`Pattern`] is a [`PatternGeometry`] plus per-laser radiometry and one wavelength.
//!
//! The beam is modelled as a Gaussian beam: its 1/e² radius grows from the waist radius `w0` at the
//! outlet as `w(s) = sqrt(w0² + (s·θ/2)²)`, `θ` the full-angle divergence, so the irradiance across
//! the beam is `P(s) · 2/(π w²) · exp(−2ρ²/w²)`, i.e. a 2D Gaussian of per-axis standard deviation
//! `σ = w/2`. Along the beam the power falls as Beer–Lambert, `P(s) = P0 e^(−c s)`.

use nalgebra::{Point3, Vector3};
use shoal_math::pattern::CrossingTolerance;
use shoal_math::{LaserRay, PatternError, PatternGeometry, WingLight};

/// Errors building lasers and patterns.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LaserError {
    #[error("pattern geometry: {0}")]
    Geometry(#[from] PatternError),
    #[error("wavelength {value} nm must be finite and within 200–2000 nm")]
    BadWavelength { value: f64 },
    #[error("laser {index}: power {value} W must be finite and ≥ 0")]
    BadPower { index: usize, value: f64 },
    #[error("laser {index}: divergence {value} mrad must be finite and ≥ 0")]
    BadDivergence { index: usize, value: f64 },
    #[error("laser {index}: waist radius {value} m must be finite and > 0")]
    BadWaist { index: usize, value: f64 },
    #[error(
        "{geometry} lasers in the geometry but {radiometry} radiometry entries; give one per laser"
    )]
    CountMismatch { geometry: usize, radiometry: usize },
}

/// Wavelength of the paper's prototype lasers, nm.
pub const PAPER_WAVELENGTH_NM: f64 = 450.0;

/// The radiometric part of one laser.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserRadiometry {
    /// Optical power at the outlet, W.
    pub power_w: f64,
    /// Full-angle divergence of the 1/e² diameter, mrad.
    pub divergence_mrad: f64,
    /// 1/e² radius of the beam at the outlet, m.
    pub waist_radius_m: f64,
}

impl Default for LaserRadiometry {
    /// A collimated laser diode module: 50 mW, 1 mrad, 1 mm waist radius.
    fn default() -> Self {
        Self {
            power_w: 0.05,
            divergence_mrad: 1.0,
            waist_radius_m: 0.001,
        }
    }
}

impl LaserRadiometry {
    fn validate(&self, index: usize) -> Result<(), LaserError> {
        if !(self.power_w.is_finite() && self.power_w >= 0.0) {
            return Err(LaserError::BadPower {
                index,
                value: self.power_w,
            });
        }
        if !(self.divergence_mrad.is_finite() && self.divergence_mrad >= 0.0) {
            return Err(LaserError::BadDivergence {
                index,
                value: self.divergence_mrad,
            });
        }
        if !(self.waist_radius_m.is_finite() && self.waist_radius_m > 0.0) {
            return Err(LaserError::BadWaist {
                index,
                value: self.waist_radius_m,
            });
        }
        Ok(())
    }
}

fn check_wavelength(value: f64) -> Result<(), LaserError> {
    if value.is_finite() && (200.0..=2000.0).contains(&value) {
        Ok(())
    } else {
        Err(LaserError::BadWavelength { value })
    }
}

/// One laser: a geometric ray plus its radiometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Laser {
    pub ray: LaserRay,
    pub wavelength_nm: f64,
    pub power_w: f64,
    pub divergence_mrad: f64,
    pub waist_radius_m: f64,
}

impl Laser {
    /// 1/e² radius of the beam at arc length `s ≥ 0`, m.
    #[must_use]
    pub fn radius_at(&self, s: f64) -> f64 {
        let half_angle = 0.5e-3 * self.divergence_mrad;
        (self.waist_radius_m * self.waist_radius_m + (s.max(0.0) * half_angle).powi(2)).sqrt()
    }

    /// Per-axis standard deviation of the Gaussian irradiance profile at `s`, m (`w/2`).
    #[must_use]
    pub fn sigma_at(&self, s: f64) -> f64 {
        0.5 * self.radius_at(s)
    }

    /// Power left in the beam after `s` metres of water of attenuation `c` (Beer–Lambert).
    #[must_use]
    pub fn power_at(&self, s: f64, attenuation_per_m: f64) -> f64 {
        self.power_w * (-attenuation_per_m * s.max(0.0)).exp()
    }

    /// The same laser in another frame (`b_from_a * self`).
    #[must_use]
    pub fn transformed(&self, b_from_a: &shoal_math::Pose) -> Self {
        Self {
            ray: self.ray.transformed(b_from_a),
            ..*self
        }
    }
}

/// A vector-light pattern: geometry, one wavelength, per-laser radiometry.
#[derive(Debug, Clone, PartialEq)]
pub struct Pattern {
    pub geometry: PatternGeometry,
    pub wavelength_nm: f64,
    /// One entry per laser of `geometry`, same order.
    pub radiometry: Vec<LaserRadiometry>,
}

impl Pattern {
    /// Validate and build a pattern.
    pub fn new(
        geometry: PatternGeometry,
        wavelength_nm: f64,
        radiometry: Vec<LaserRadiometry>,
    ) -> Result<Self, LaserError> {
        check_wavelength(wavelength_nm)?;
        if geometry.lasers.len() != radiometry.len() {
            return Err(LaserError::CountMismatch {
                geometry: geometry.lasers.len(),
                radiometry: radiometry.len(),
            });
        }
        for (index, r) in radiometry.iter().enumerate() {
            r.validate(index)?;
        }
        Ok(Self {
            geometry,
            wavelength_nm,
            radiometry,
        })
    }

    /// Every laser with the same radiometry.
    pub fn uniform(
        geometry: PatternGeometry,
        wavelength_nm: f64,
        radiometry: LaserRadiometry,
    ) -> Result<Self, LaserError> {
        let n = geometry.lasers.len();
        Self::new(geometry, wavelength_nm, vec![radiometry; n])
    }

    /// The paper's pattern (outlets on a square of side `side_m`, `theta_rad` between crossing
    /// beams, see [`PatternGeometry::paper`]) at 450 nm with the default radiometry.
    pub fn paper(side_m: f64, theta_rad: f64) -> Result<Self, LaserError> {
        Self::uniform(
            PatternGeometry::paper(side_m, theta_rad)?,
            PAPER_WAVELENGTH_NM,
            LaserRadiometry::default(),
        )
    }

    /// The same pattern with every laser at `power_w`.
    pub fn with_power(mut self, power_w: f64) -> Result<Self, LaserError> {
        for (index, r) in self.radiometry.iter_mut().enumerate() {
            r.power_w = power_w;
            r.validate(index)?;
        }
        Ok(self)
    }

    /// The same pattern at another wavelength.
    pub fn with_wavelength(mut self, wavelength_nm: f64) -> Result<Self, LaserError> {
        check_wavelength(wavelength_nm)?;
        self.wavelength_nm = wavelength_nm;
        Ok(self)
    }

    /// The lasers, in the pattern's frame.
    #[must_use]
    pub fn lasers(&self) -> Vec<Laser> {
        self.geometry
            .lasers
            .iter()
            .zip(&self.radiometry)
            .map(|(ray, r)| Laser {
                ray: *ray,
                wavelength_nm: self.wavelength_nm,
                power_w: r.power_w,
                divergence_mrad: r.divergence_mrad,
                waist_radius_m: r.waist_radius_m,
            })
            .collect()
    }

    /// The wing-light points (crossings of beam pairs), real and virtual, in the pattern frame.
    #[must_use]
    pub fn wing_lights(&self) -> Vec<WingLight> {
        self.geometry.wing_lights(CrossingTolerance::default())
    }
}

/// A laser from raw numbers, for tests and scenes built in code: outlet, direction (any length),
/// wavelength and radiometry.
pub fn laser(
    origin: Point3<f64>,
    direction: Vector3<f64>,
    wavelength_nm: f64,
    radiometry: LaserRadiometry,
) -> Result<Laser, LaserError> {
    check_wavelength(wavelength_nm)?;
    radiometry.validate(0)?;
    // A two-laser geometry validates the direction; only its first laser is kept.
    let g = PatternGeometry::new(&[(origin, direction), (origin, Vector3::x())])?;
    Ok(Laser {
        ray: g.lasers[0],
        wavelength_nm,
        power_w: radiometry.power_w,
        divergence_mrad: radiometry.divergence_mrad,
        waist_radius_m: radiometry.waist_radius_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use shoal_math::WingLightKind;

    #[test]
    fn paper_preset_is_450nm_with_two_real_points() {
        let p = Pattern::paper(0.110, 30f64.to_radians()).unwrap();
        assert_relative_eq!(p.wavelength_nm, 450.0);
        assert_eq!(p.lasers().len(), 4);
        let wl = p.wing_lights();
        assert_eq!(
            wl.iter().filter(|w| w.kind == WingLightKind::Real).count(),
            2
        );
        assert_eq!(
            wl.iter()
                .filter(|w| w.kind == WingLightKind::Virtual)
                .count(),
            2
        );
    }

    #[test]
    fn beam_grows_and_fades() {
        let l = Pattern::paper(0.11, 0.5).unwrap().lasers()[0];
        assert_relative_eq!(l.radius_at(0.0), 0.001);
        // Far field: w ≈ s θ/2 = 100 m · 0.5 mrad = 50 mm.
        assert_relative_eq!(l.radius_at(100.0), 0.05, max_relative = 1e-3);
        assert_relative_eq!(l.power_at(10.0, 0.15), 0.05 * (-1.5f64).exp());
    }

    #[test]
    fn bad_radiometry_is_refused() {
        let g = PatternGeometry::paper(0.11, 0.5).unwrap();
        let bad = LaserRadiometry {
            power_w: -1.0,
            ..LaserRadiometry::default()
        };
        assert!(matches!(
            Pattern::new(
                g.clone(),
                450.0,
                vec![LaserRadiometry::default(), bad, bad, bad]
            ),
            Err(LaserError::BadPower { index: 1, .. })
        ));
        assert!(matches!(
            Pattern::uniform(g.clone(), f64::NAN, LaserRadiometry::default()),
            Err(LaserError::BadWavelength { .. })
        ));
        assert!(matches!(
            Pattern::new(g, 450.0, vec![LaserRadiometry::default()]),
            Err(LaserError::CountMismatch { .. })
        ));
    }
}
