//! Jerlov's water types as inherent optical properties: the total absorption `a(λ)` and total
//! scattering `b(λ)` (pure water included) of the oceanic types I, IA, IB, II, III and the coastal
//! types 1C, 3C, 5C, 7C, 9C at 17 wavelengths from 300 to 700 nm, from Solonenko & Mobley (2015),
//! "Inherent optical properties of Jerlov water types", Applied Optics 54(17), 5392–5401,
//! doi:10.1364/AO.54.005392, Tables 4–8 (as transcribed, and checked against that paper's own
//! Eq. 3 and Eq. 8, in github.com/tishibashi-cpu/jerlov, tools/ and DATA.md). The rows of 3C at
//! 675–700 nm and of 5C at 600–700 nm are corrupted in the printed Table 7 (copies of the 300–400
//! nm rows); there `a` and `b` are the substitutes of Williamson & Hollins (2022), Applied Optics
//! 61(33), 9951, doi:10.1364/AO.470464 (their supplementary spreadsheet), and `K_d` is not given.
//!
//! Each row also carries the paper's modelled downwelling diffuse attenuation `K_d`, and each type
//! its Table 3 parameter η, so that the transcription can be checked against Eq. 3
//! (`K_d = (a/μ_d) √(1 + (b/a)((0.451 + 2.584 η) μ_d − (0.205 + 0.521 η)))`, μ_d = 0.98 oceanic,
//! 0.85 coastal) — see the tests.

/// Wavelengths of the table, nm.
pub const WAVELENGTHS_NM: [f64; 17] = [
    300.0, 310.0, 350.0, 375.0, 400.0, 425.0, 450.0, 475.0, 500.0, 525.0, 550.0, 575.0, 600.0,
    625.0, 650.0, 675.0, 700.0,
];

/// One Jerlov water type.
#[derive(Debug, Clone, PartialEq)]
pub struct JerlovType {
    /// `I`, `IA`, `IB`, `II`, `III`, `1C`, `3C`, `5C`, `7C` or `9C`.
    pub name: &'static str,
    pub oceanic: bool,
    /// Solonenko & Mobley's Table 3 η (share of molecular scattering).
    pub eta: f64,
    /// Per wavelength: `(a, b, K_d, substituted)`, m⁻¹; `K_d` is NaN where the row is substituted.
    pub rows: [(f64, f64, f64, bool); 17],
}

impl JerlovType {
    /// `(a, b)` at a wavelength, m⁻¹ (linear interpolation, clamped to 300–700 nm).
    #[must_use]
    pub fn absorption_scattering(&self, wavelength_nm: f64) -> (f64, f64) {
        let w = wavelength_nm.clamp(WAVELENGTHS_NM[0], WAVELENGTHS_NM[16]);
        let i = WAVELENGTHS_NM
            .partition_point(|&x| x <= w)
            .clamp(1, WAVELENGTHS_NM.len() - 1);
        let (w0, w1) = (WAVELENGTHS_NM[i - 1], WAVELENGTHS_NM[i]);
        let f = (w - w0) / (w1 - w0);
        let (r0, r1) = (self.rows[i - 1], self.rows[i]);
        (r0.0 + f * (r1.0 - r0.0), r0.1 + f * (r1.1 - r0.1))
    }
}

/// All ten types, clearest first.
pub const JERLOV_TYPES: [JerlovType; 10] = [
    JerlovType {
        name: "I",
        oceanic: true,
        eta: 0.93,
        rows: [
            (0.163, 0.0208, 0.186, false),
            (0.134, 0.0181, 0.154, false),
            (0.048, 0.0108, 0.059, false),
            (0.03, 0.00811, 0.038, false),
            (0.022, 0.0062, 0.028, false),
            (0.017, 0.00482, 0.022, false),
            (0.018, 0.00381, 0.022, false),
            (0.019, 0.00306, 0.021, false),
            (0.026, 0.00249, 0.029, false),
            (0.046, 0.00205, 0.049, false),
            (0.062, 0.0017, 0.065, false),
            (0.082, 0.00143, 0.085, false),
            (0.228, 0.00122, 0.233, false),
            (0.295, 0.00104, 0.302, false),
            (0.334, 0.000_899, 0.341, false),
            (0.434, 0.000_782, 0.444, false),
            (0.582, 0.000_685, 0.595, false),
        ],
    },
    JerlovType {
        name: "IA",
        oceanic: true,
        eta: 0.44,
        rows: [
            (0.221, 0.0255, 0.241, false),
            (0.181, 0.0226, 0.199, false),
            (0.0673, 0.0145, 0.0776, false),
            (0.0413, 0.0114, 0.049, false),
            (0.0295, 0.0092, 0.0356, false),
            (0.0225, 0.00755, 0.0274, false),
            (0.0221, 0.00631, 0.0264, false),
            (0.0216, 0.00536, 0.0253, false),
            (0.0282, 0.00461, 0.0316, false),
            (0.0468, 0.00402, 0.0503, false),
            (0.0622, 0.00354, 0.0658, false),
            (0.0821, 0.00315, 0.0858, false),
            (0.228, 0.00283, 0.234, false),
            (0.295, 0.00256, 0.303, false),
            (0.334, 0.00234, 0.342, false),
            (0.435, 0.00214, 0.445, false),
            (0.582, 0.00198, 0.595, false),
        ],
    },
    JerlovType {
        name: "IB",
        oceanic: true,
        eta: 0.06,
        rows: [
            (0.273, 0.125, 0.301, false),
            (0.221, 0.118, 0.246, false),
            (0.081, 0.0968, 0.0986, false),
            (0.0481, 0.0872, 0.0629, false),
            (0.0331, 0.0795, 0.046, false),
            (0.0246, 0.0732, 0.036, false),
            (0.0235, 0.068, 0.0342, false),
            (0.0225, 0.0635, 0.0325, false),
            (0.0287, 0.0597, 0.0386, false),
            (0.0469, 0.0565, 0.0572, false),
            (0.0623, 0.0536, 0.0726, false),
            (0.0822, 0.0511, 0.0926, false),
            (0.2278, 0.0488, 0.241, false),
            (0.296, 0.0468, 0.31, false),
            (0.334, 0.045, 0.349, false),
            (0.435, 0.0434, 0.452, false),
            (0.582, 0.042, 0.602, false),
        ],
    },
    JerlovType {
        name: "II",
        oceanic: true,
        eta: 0.007,
        rows: [
            (0.343, 1.014, 0.464, false),
            (0.273, 0.957, 0.384, false),
            (0.095, 0.776, 0.171, false),
            (0.054, 0.689, 0.114, false),
            (0.0355, 0.616, 0.0846, false),
            (0.0257, 0.555, 0.0671, false),
            (0.0241, 0.504, 0.062, false),
            (0.0228, 0.459, 0.0579, false),
            (0.0288, 0.421, 0.0641, false),
            (0.0469, 0.387, 0.0845, false),
            (0.0622, 0.358, 0.0999, false),
            (0.0821, 0.332, 0.12, false),
            (0.228, 0.309, 0.27, false),
            (0.296, 0.288, 0.337, false),
            (0.334, 0.27, 0.375, false),
            (0.436, 0.253, 0.476, false),
            (0.582, 0.238, 0.624, false),
        ],
    },
    JerlovType {
        name: "III",
        oceanic: true,
        eta: 0.003,
        rows: [
            (0.568, 2.76, 0.86, false),
            (0.452, 2.61, 0.719, false),
            (0.164, 2.12, 0.343, false),
            (0.094, 1.88, 0.234, false),
            (0.0615, 1.69, 0.175, false),
            (0.0449, 1.52, 0.14, false),
            (0.0388, 1.38, 0.124, false),
            (0.0335, 1.26, 0.11, false),
            (0.0358, 1.152, 0.109, false),
            (0.0507, 1.06, 0.129, false),
            (0.0646, 0.98, 0.144, false),
            (0.0838, 0.908, 0.164, false),
            (0.229, 0.845, 0.324, false),
            (0.297, 0.788, 0.39, false),
            (0.336, 0.737, 0.426, false),
            (0.439, 0.692, 0.528, false),
            (0.583, 0.65, 0.672, false),
        ],
    },
    JerlovType {
        name: "1C",
        oceanic: false,
        eta: 0.005,
        rows: [
            (2.686, 1.037, 3.294, false),
            (2.083, 0.979, 2.576, false),
            (0.721, 0.793, 0.947, false),
            (0.386, 0.704, 0.539, false),
            (0.227, 0.63, 0.34, false),
            (0.147, 0.567, 0.236, false),
            (0.105, 0.514, 0.179, false),
            (0.077, 0.469, 0.139, false),
            (0.064, 0.429, 0.12, false),
            (0.068, 0.395, 0.121, false),
            (0.076, 0.365, 0.129, false),
            (0.092, 0.338, 0.146, false),
            (0.236, 0.314, 0.317, false),
            (0.304, 0.293, 0.395, false),
            (0.344, 0.274, 0.439, false),
            (0.455, 0.257, 0.568, false),
            (0.586, 0.242, 0.721, false),
        ],
    },
    JerlovType {
        name: "3C",
        oceanic: false,
        eta: 0.003,
        rows: [
            (4.733, 3.0, 5.934, false),
            (3.668, 2.83, 4.659, false),
            (1.287, 2.3, 1.781, false),
            (0.685, 2.04, 1.032, false),
            (0.388, 1.83, 0.648, false),
            (0.236, 1.65, 0.439, false),
            (0.154, 1.5, 0.319, false),
            (0.105, 1.36, 0.24, false),
            (0.081, 1.25, 0.197, false),
            (0.078, 1.15, 0.187, false),
            (0.082, 1.06, 0.187, false),
            (0.095, 0.985, 0.201, false),
            (0.239, 0.916, 0.38, false),
            (0.307, 0.855, 0.456, false),
            (0.346, 0.8, 0.498, false),
            (0.477, 0.745, f64::NAN, true),
            (0.592, 0.69, f64::NAN, true),
        ],
    },
    JerlovType {
        name: "5C",
        oceanic: false,
        eta: 0.001,
        rows: [
            (5.36, 3.73, 6.75, false),
            (4.34, 3.53, 5.53, false),
            (1.78, 2.87, 2.42, false),
            (1.05, 2.55, 1.52, false),
            (0.66, 2.28, 1.02, false),
            (0.437, 2.06, 0.729, false),
            (0.297, 1.87, 0.535, false),
            (0.204, 1.71, 0.401, false),
            (0.151, 1.56, 0.319, false),
            (0.127, 1.44, 0.277, false),
            (0.117, 1.33, 0.255, false),
            (0.119, 1.23, 0.252, false),
            (0.259, 1.147, f64::NAN, true),
            (0.327, 1.07, f64::NAN, true),
            (0.367, 1.002, f64::NAN, true),
            (0.499, 0.94, f64::NAN, true),
            (0.598, 0.883, f64::NAN, true),
        ],
    },
    JerlovType {
        name: "7C",
        oceanic: false,
        eta: 0.0005,
        rows: [
            (5.11, 6.56, 6.67, false),
            (4.4, 6.2, 5.8, false),
            (2.17, 5.04, 3.05, false),
            (1.45, 4.49, 2.13, false),
            (1.03, 4.02, 1.59, false),
            (0.753, 3.63, 1.21, false),
            (0.542, 3.3, 0.924, false),
            (0.388, 3.01, 0.71, false),
            (0.29, 2.76, 0.56, false),
            (0.233, 2.54, 0.47, false),
            (0.195, 2.35, 0.409, false),
            (0.175, 2.18, 0.371, false),
            (0.301, 2.03, 0.527, false),
            (0.367, 1.89, 0.6, false),
            (0.403, 1.77, 0.635, false),
            (0.559, 1.66, 0.815, false),
            (0.621, 1.56, 0.874, false),
        ],
    },
    JerlovType {
        name: "9C",
        oceanic: false,
        eta: 0.0005,
        rows: [
            (5.466, 8.76, 7.44, false),
            (4.9, 8.28, 6.72, false),
            (2.856, 6.73, 4.11, false),
            (2.103, 5.99, 3.13, false),
            (1.613, 5.36, 2.48, false),
            (1.242, 4.84, 1.97, false),
            (0.943, 4.39, 1.56, false),
            (0.709, 4.01, 1.24, false),
            (0.543, 3.67, 1.0, false),
            (0.43, 3.38, 0.826, false),
            (0.348, 3.12, 0.696, false),
            (0.291, 2.89, 0.603, false),
            (0.39, 2.69, 0.72, false),
            (0.436, 2.51, 0.763, false),
            (0.456, 2.35, 0.775, false),
            (0.604, 2.2, 0.945, false),
            (0.651, 2.07, 0.99, false),
        ],
    },
];

/// A type by name (`IB`, `5c`, …; case-insensitive).
#[must_use]
pub fn jerlov_type(name: &str) -> Option<&'static JerlovType> {
    JERLOV_TYPES
        .iter()
        .find(|t| t.name.eq_ignore_ascii_case(name))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Solonenko & Mobley's Eq. 3 reproduces their own K_d column from the a and b here: a check
    /// of the transcription (an error in a or b shows as a K_d mismatch).
    #[test]
    fn eq3_reproduces_the_tabulated_diffuse_attenuation() {
        let mut worst: f64 = 0.0;
        let mut n = 0;
        for t in &JERLOV_TYPES {
            let mu: f64 = if t.oceanic { 0.98 } else { 0.85 };
            for &(a, b, kd, substituted) in &t.rows {
                if substituted {
                    continue;
                }
                let model = (a / mu)
                    * (1.0 + (b / a) * ((0.451 + 2.584 * t.eta) * mu - (0.205 + 0.521 * t.eta)))
                        .sqrt();
                worst = worst.max((model - kd).abs() / kd);
                n += 1;
            }
        }
        assert!(n > 150);
        assert!(worst < 0.08, "worst relative K_d mismatch {worst}");
    }

    #[test]
    fn types_grow_more_turbid_and_coastal_ones_absorb_blue() {
        let c = |n: &str, w: f64| {
            let (a, b) = jerlov_type(n).unwrap().absorption_scattering(w);
            a + b
        };
        for pair in ["I", "IA", "IB", "II", "III"].windows(2) {
            assert!(c(pair[1], 500.0) > c(pair[0], 500.0), "{pair:?}");
        }
        for pair in ["1C", "3C", "5C", "7C", "9C"].windows(2) {
            assert!(c(pair[1], 500.0) > c(pair[0], 500.0), "{pair:?}");
        }
        // Coastal water (dissolved matter): blue absorbed more than green.
        let t = jerlov_type("5c").unwrap();
        assert!(t.absorption_scattering(450.0).0 > t.absorption_scattering(525.0).0);
        // Interpolation hits the table at its nodes.
        let (a, b) = t.absorption_scattering(450.0);
        assert!((a - 0.297).abs() < 1e-12 && (b - 1.87).abs() < 1e-12);
        assert!(jerlov_type("XC").is_none());
    }
}
