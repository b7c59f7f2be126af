//! Vehicle hulls as opaque bodies of revolution: a prolate ellipsoid of semi-length `a` along the
//! hull's x axis (forward) and radius `b` about it. Hulls hide the beams and the veiling light
//! behind them; a hull pixel shows the hull's own dim radiance (a grey diffuse body lit by the
//! ambient light, `albedo · L∞`) attenuated by the water in front of it, plus the path radiance
//! of that water: `L = L_hull e^(−c l) + L∞ (1 − e^(−c l))` (the standard underwater image
//! formation model, e.g. Jaffe 1990, without the beam's backscatter).

use nalgebra::{Point3, Vector3};

/// Errors in hull parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HullError {
    #[error("{name} = {value} must be finite and > 0")]
    NotPositive { name: &'static str, value: f64 },
    #[error("albedo = {value} must lie in [0, 1]")]
    BadAlbedo { value: f64 },
}

/// An ellipsoidal hull in its own frame (x forward along the axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HullSilhouette {
    /// Half the length along x, m.
    pub semi_length_m: f64,
    /// Radius of the circular cross-section, m.
    pub radius_m: f64,
    /// Diffuse reflectance under the ambient light.
    pub albedo: f64,
}

impl HullSilhouette {
    pub fn new(semi_length_m: f64, radius_m: f64, albedo: f64) -> Result<Self, HullError> {
        let h = Self {
            semi_length_m,
            radius_m,
            albedo,
        };
        h.validate()?;
        Ok(h)
    }

    /// A REMUS 100-sized hull (Prestero 2001: L 1.33 m, d 0.191 m), albedo 0.3.
    #[must_use]
    pub fn remus100() -> Self {
        Self {
            semi_length_m: 0.665,
            radius_m: 0.0955,
            albedo: 0.3,
        }
    }

    pub fn validate(&self) -> Result<(), HullError> {
        for (name, value) in [
            ("semi_length_m", self.semi_length_m),
            ("radius_m", self.radius_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(HullError::NotPositive { name, value });
            }
        }
        if !(self.albedo.is_finite() && (0.0..=1.0).contains(&self.albedo)) {
            return Err(HullError::BadAlbedo { value: self.albedo });
        }
        Ok(())
    }

    /// First hit distance `t > 0` of the ray `origin + t·dir` (hull frame), if any.
    #[must_use]
    pub fn intersect(&self, origin: &Point3<f64>, dir: &Vector3<f64>) -> Option<f64> {
        // Scale to the unit sphere: x/a, y/b, z/b.
        let s = Vector3::new(
            1.0 / self.semi_length_m,
            1.0 / self.radius_m,
            1.0 / self.radius_m,
        );
        let o = origin.coords.component_mul(&s);
        let d = dir.component_mul(&s);
        let a = d.norm_squared();
        let b = o.dot(&d);
        let c = o.norm_squared() - 1.0;
        let disc = b * b - a * c;
        if disc < 0.0 || a <= 0.0 {
            return None;
        }
        let sq = disc.sqrt();
        let t0 = (-b - sq) / a;
        let t1 = (-b + sq) / a;
        if t0 > 0.0 {
            Some(t0)
        } else if t1 > 0.0 {
            Some(t1)
        } else {
            None
        }
    }

    /// Radius of the smallest sphere about the hull's centre that holds it, m.
    #[must_use]
    pub fn bounding_radius(&self) -> f64 {
        self.semi_length_m.max(self.radius_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn ray_hits_the_nose_first() {
        let h = HullSilhouette::remus100();
        let t = h
            .intersect(&Point3::new(-5.0, 0.0, 0.0), &Vector3::new(1.0, 0.0, 0.0))
            .unwrap();
        assert_relative_eq!(t, 5.0 - 0.665, epsilon = 1e-12);
        let t = h
            .intersect(&Point3::new(0.0, 0.0, -2.0), &Vector3::new(0.0, 0.0, 2.0))
            .unwrap();
        assert_relative_eq!(t, (2.0 - 0.0955) / 2.0, epsilon = 1e-12);
        assert!(
            h.intersect(&Point3::new(0.0, 0.0, -2.0), &Vector3::new(0.0, 0.0, -1.0))
                .is_none()
        );
        assert!(HullSilhouette::new(1.0, 0.0, 0.3).is_err());
    }
}
