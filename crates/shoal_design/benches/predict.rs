//! Speed of the design search's prediction: one candidate (the paper's layout, tilted 15°, at
//! 450 nm) over a 10-point envelope (4–20 m, face-on and 20° off) on one thread, with the
//! 1920 × 1080, f = 1400 px camera of `examples/design/clear_ocean.toml`. A search of N
//! candidates on two cores takes about N × this / 2 (plus the Monte Carlo check).
//! Run: `cargo bench -p shoal_design --bench predict`.
#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use shoal_design::candidate::candidates;
use shoal_design::predict::{PredictParams, predict};
use shoal_design::spec::{
    Carrier, DesignSpec, Envelope, EnvelopePoint, Objective, ObjectiveKind, OutletLimit, Search,
    Source,
};
use shoal_math::{Camera, Intrinsics};
use shoal_optics::{Exposure, SensorParams, Water};

fn spec() -> DesignSpec {
    let points = [4.0, 8.0, 12.0, 16.0, 20.0]
        .iter()
        .flat_map(|&range_m| {
            [0.0, 20.0].map(|attitude_deg| EnvelopePoint {
                range_m,
                bearing_deg: 0.0,
                attitude_deg,
                weight: 1.0,
            })
        })
        .collect();
    DesignSpec {
        water: Water::jerlov("I").unwrap(),
        camera: Camera::new(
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
        .unwrap(),
        sensor: SensorParams {
            exposure: Exposure::FullScaleRadiance(2.0e-4),
            ..SensorParams::default()
        },
        carrier: Carrier {
            outlets: OutletLimit::Square { max_side_m: 0.19 },
            lasers: 4,
            sources: vec![Source {
                wavelength_nm: 450.0,
                max_power_w: 0.1,
                divergence_mrad: 1.0,
            }],
            total_power_w: 0.2,
        },
        envelope: Envelope { points },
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
            frames: 1,
            seed: 1,
        },
    }
}

fn bench(c: &mut Criterion) {
    let s = spec();
    let candidate = candidates(&s.carrier, &s.search).remove(0);
    let params = PredictParams::default();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut g = c.benchmark_group("design");
    g.sample_size(10);
    g.bench_function(
        "predict one candidate over 10 envelope points, 1080p",
        |b| {
            b.iter(|| pool.install(|| predict(&s, &candidate, &params).unwrap()));
        },
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
