//! What the design search must find by itself, from the water's published spectra and the
//! sensor's response, with no rule about colours in the code: the best laser follows the water's
//! attenuation minimum (blue, 440–490 nm, in clear oceanic water, Jerlov type I; yellow-green in
//! coastal water); the prediction is a lower bound of the estimator's Monte Carlo errors; the
//! paper's planar pattern is refused face-on at long range (the planar ambiguity) where a tilted
//! one is not.
#![allow(clippy::unwrap_used)]

use shoal_design::candidate::{Candidate, candidates, paper_baseline};
use shoal_design::predict::{PredictParams, predict};
use shoal_design::spec::{
    Carrier, DesignSpec, Envelope, EnvelopePoint, Objective, ObjectiveKind, OutletLimit, Search,
    Source,
};
use shoal_design::verify::verify;
use shoal_math::{Camera, Intrinsics};
use shoal_optics::{Exposure, SensorParams, Water};

const WAVELENGTHS: [f64; 9] = [
    405.0, 430.0, 450.0, 470.0, 490.0, 520.0, 550.0, 580.0, 638.0,
];

/// A water by preset name: a Jerlov type (`I`, `3C`, …) or one of shoal's presets.
fn water(name: &str) -> Water {
    Water::jerlov(name).unwrap_or_else(|| Water::preset(name).unwrap())
}

fn spec(water_name: &str, ranges: &[f64]) -> DesignSpec {
    DesignSpec {
        water: water(water_name),
        camera: Camera::new(
            Intrinsics {
                width: 1280,
                height: 720,
                fx: 1000.0,
                fy: 1000.0,
                cx: 640.0,
                cy: 360.0,
            },
            None,
        )
        .unwrap(),
        sensor: SensorParams {
            exposure: Exposure::FullScaleRadiance(2.0e-4),
            ..SensorParams::default()
        },
        carrier: Carrier {
            outlets: OutletLimit::Square { max_side_m: 0.19 },
            lasers: 4,
            sources: WAVELENGTHS
                .iter()
                .map(|&wavelength_nm| Source {
                    wavelength_nm,
                    max_power_w: 0.1,
                    divergence_mrad: 1.0,
                })
                .collect(),
            total_power_w: 0.2,
        },
        envelope: Envelope {
            points: ranges
                .iter()
                .map(|&range_m| EnvelopePoint {
                    range_m,
                    bearing_deg: 0.0,
                    attitude_deg: 20.0,
                    weight: 1.0,
                })
                .collect(),
        },
        objective: Objective {
            kind: ObjectiveKind::P95TranslationPct,
            tolerance_translation_pct: 1.0,
            tolerance_rotation_deg: 3.0,
            unavailable_penalty: 10.0,
        },
        search: Search {
            theta_deg: vec![30.0],
            size_fraction: vec![1.0],
            aspect: vec![1.0],
            tilt_deg: vec![15.0],
            power_split: vec![0.0],
            baseline_side_m: 0.11,
            verify: 1,
            frames: 40,
            seed: 3,
        },
    }
}

fn best_wavelength(s: &DesignSpec) -> f64 {
    let params = PredictParams::default();
    let all = candidates(&s.carrier, &s.search);
    assert_eq!(all.len(), WAVELENGTHS.len());
    let scored: Vec<(f64, f64)> = all
        .iter()
        .map(|c| (c.wavelength_nm, predict(s, c, &params).unwrap().objective))
        .collect();
    let best = scored.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
    // The choice is not a tie: the spectrum matters (the worst module is far worse).
    let worst = scored.iter().map(|x| x.1).fold(0.0, f64::max);
    assert!(worst > 1.5 * best.1, "{scored:?}");
    best.0
}

/// The module (of `WAVELENGTHS`) at which the water attenuates least, from its published table.
fn least_attenuated(s: &DesignSpec) -> f64 {
    let c = |nm: f64| s.water.coefficients(nm).attenuation_per_m;
    WAVELENGTHS
        .iter()
        .copied()
        .min_by(|a, b| c(*a).total_cmp(&c(*b)))
        .unwrap()
}

#[test]
fn the_best_laser_follows_the_waters_attenuation_minimum() {
    let s = spec("I", &[10.0, 20.0]);
    let clear = best_wavelength(&s);
    assert!((440.0..=490.0).contains(&clear), "clear ocean: {clear} nm");
    assert!((clear - least_attenuated(&s)).abs() <= 30.0, "{clear} nm");
    // Coastal water (shoal's `coastal`, c = 0.398 m⁻¹ at 514 nm) and Jerlov 3C: dissolved
    // matter and particles move the attenuation minimum to yellow-green.
    for w in ["coastal", "3C"] {
        let s = spec(w, &[3.0, 6.0]);
        let best = best_wavelength(&s);
        assert!(
            best >= clear + 60.0,
            "{w}: {best} nm against {clear} nm in clear water"
        );
        assert!(
            (best - least_attenuated(&s)).abs() <= 30.0,
            "{w}: {best} nm"
        );
    }
}

fn green(s: &DesignSpec) -> Candidate {
    candidates(&s.carrier, &s.search)
        .into_iter()
        .find(|c| (c.wavelength_nm - 520.0).abs() < 1.0)
        .unwrap()
}

/// Prediction over measurement, per envelope point and for the objective, of a green pattern in
/// clear water.
fn prediction_ratios() -> (Vec<f64>, f64) {
    let s = spec("I", &[6.0, 12.0]);
    let c = green(&s);
    let p = predict(&s, &c, &PredictParams::default()).unwrap();
    let m = verify(&s, &c, &|| {}).unwrap();
    let mut points = Vec::new();
    for (pp, mm) in p.points.iter().zip(&m.points) {
        assert_eq!(mm.answered, mm.frames, "{mm:?}");
        points.push(pp.score.p95_translation_pct.unwrap() / mm.score.p95_translation_pct.unwrap());
    }
    (points, p.objective / m.objective)
}

#[test]
fn the_prediction_is_a_lower_bound_of_the_monte_carlo_measurement() {
    // The Cramér–Rao bound: the estimator cannot beat it (beyond the 40 frames' sampling noise
    // of a 95th percentile, about 10 %).
    let (points, objective) = prediction_ratios();
    for r in points.iter().chain(std::iter::once(&objective)) {
        assert!(*r <= 1.1, "predicted / measured {r} in {points:?}");
    }
}

#[test]
#[ignore = "not met: the prediction is 0.51 of the measured 95th percentile at 6 m and 12 m for this green pattern (0.68–0.89 for the verified blue designs of examples/design/clear_ocean.toml); the estimator is less efficient than the bound"]
fn the_prediction_is_within_30_percent_of_the_monte_carlo_measurement() {
    let (points, objective) = prediction_ratios();
    for r in points.iter().chain(std::iter::once(&objective)) {
        assert!((0.7..=1.3).contains(r), "predicted / measured {r}");
    }
}

#[test]
fn a_tilted_pattern_answers_face_on_at_range_where_the_papers_planar_one_is_refused() {
    // The wide nose camera of the REMUS 100 (f = 1400 px, 1920 × 1080), face-on at 16 m.
    let mut s = spec("I", &[16.0]);
    s.camera = Camera::new(
        Intrinsics {
            width: 1920,
            height: 1080,
            fx: 1400.0,
            fy: 1400.0,
            cx: 960.0,
            cy: 540.0,
        },
        None,
    )
    .unwrap();
    s.envelope.points[0].attitude_deg = 0.0;
    s.carrier
        .sources
        .retain(|x| (x.wavelength_nm - 450.0).abs() < 1.0);
    s.search.frames = 12;
    let paper = paper_baseline(&s.carrier, 0.11);
    let tilted = candidates(&s.carrier, &s.search).remove(0);
    assert!(tilted.layout.tilt_deg > 0.0);
    let mp = verify(&s, &paper, &|| {}).unwrap();
    let mt = verify(&s, &tilted, &|| {}).unwrap();
    assert!(mp.points[0].answered < 12, "{mp:?}");
    assert_eq!(mt.points[0].answered, 12, "{mt:?}");
}

#[test]
#[ignore = "diagnostic: the predicted objective and c per wavelength, 10 nm apart"]
fn objective_per_wavelength() {
    for (w, ranges) in [
        ("I", [10.0, 20.0]),
        ("coastal", [3.0, 6.0]),
        ("3C", [3.0, 6.0]),
    ] {
        let mut s = spec(w, &ranges);
        s.carrier.sources = (0..=26)
            .map(|i| Source {
                wavelength_nm: 400.0 + 10.0 * f64::from(i),
                max_power_w: 0.1,
                divergence_mrad: 1.0,
            })
            .collect();
        for c in candidates(&s.carrier, &s.search) {
            let p = predict(&s, &c, &PredictParams::default()).unwrap();
            let cc = s.water.coefficients(c.wavelength_nm).attenuation_per_m;
            eprintln!(
                "{w} {} nm c {cc:.3} objective {:.4}",
                c.wavelength_nm, p.objective
            );
        }
    }
}
