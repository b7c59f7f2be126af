//! Speed of the default mode on one thread on the independent image families of
//! `tests/image_families.rs` (made by `tests/families`, not by shoal's renderer), at 1080p
//! (f = 5600 px): the paper's protocol drawn with anti-aliased 3-px lines, one drawn frame per
//! cross-profile, and one frame of each physical degradation. Each benchmark cycles over a few
//! frames of its family (answered or refused: a refusal costs time too), and before it the
//! median over the frames of each frame's fastest of ten runs is printed. Target: ≤ 10 ms
//! median per frame. Run: `cargo bench -p shoal_vision --bench families`.
#![allow(clippy::unwrap_used, missing_docs)]

#[path = "../tests/families/mod.rs"]
mod families;

use criterion::{Criterion, criterion_group, criterion_main};
use families::{Degradation, PAPER_CAM, Profile};
use image::RgbImage;
use shoal_vision::Target;
use shoal_vision::precise::{PreciseParams, estimate_with};

/// Frames per benchmark.
const FRAMES: usize = 6;

fn run(c: &mut Criterion, name: &str, frames: &[(RgbImage, Target)]) {
    let params = PreciseParams {
        position_only: true,
        ..PreciseParams::default()
    };
    let ok = frames
        .iter()
        .filter(|(img, t)| estimate_with(img, t, &params).is_ok())
        .count();
    // The median over the frames of each frame's fastest of ten runs (criterion's figure
    // below is the mean over the frames, which a slow refusal can dominate).
    let mut per_frame: Vec<f64> = frames
        .iter()
        .map(|(img, t)| {
            (0..10)
                .map(|_| {
                    let start = std::time::Instant::now();
                    let _ = std::hint::black_box(estimate_with(img, t, &params));
                    start.elapsed().as_secs_f64() * 1e3
                })
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    per_frame.sort_by(f64::total_cmp);
    let n = per_frame.len();
    let median = if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        per_frame[n / 2]
    } else {
        0.5 * (per_frame[n / 2 - 1] + per_frame[n / 2])
    };
    eprintln!(
        "{name}: {ok} of {} frames answered; median per frame {median:.2} ms (frames {})",
        frames.len(),
        per_frame
            .iter()
            .map(|t| format!("{t:.1}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut i = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            let (img, t) = &frames[i % frames.len()];
            i += 1;
            estimate_with(std::hint::black_box(img), t, &params)
        });
    });
}

fn bench(c: &mut Criterion) {
    let cam = PAPER_CAM;
    let lasers = families::paper_lasers(0.11, 30.0);
    for profile in Profile::ALL {
        let frames: Vec<(RgbImage, Target)> = (0..FRAMES)
            .map(|k| {
                let beta = 10.0 * k as f64;
                let truth = families::pose(
                    &cam,
                    6.0 + 2.0 * k as f64,
                    beta,
                    0.0,
                    0.0,
                    cam.cx(),
                    cam.cy(),
                );
                let img = families::drawn_frame(&cam, &truth, &lasers, 0.6, profile, 3.0, 255.0);
                (img, families::target(&cam, 30.0))
            })
            .collect();
        run(c, &format!("drawn {profile:?} 3 px, 1080p"), &frames);
    }
    for deg in Degradation::ALL {
        let frames: Vec<(RgbImage, Target)> = (0..FRAMES)
            .map(|k| {
                let f = families::physical_frame_on(k, 900, deg, Some(cam));
                (f.image, families::target(&cam, 30.0))
            })
            .collect();
        run(c, &format!("physical {}, 1080p", deg.name()), &frames);
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
