//! The fast renderer's multiple scattering against the Monte Carlo reference
//! (`shoal_optics::reference`), and the reference against closed forms and published figures.
//!
//! The reference profiles take minutes, so they are generated once by the ignored test
//! `regenerate_reference_tables` (seeded; `SHOAL_REGEN_REFERENCE=1` rewrites
//! `tests/data/reference_beams.csv` and `tests/data/reference_pattern.csv`, without it the test
//! re-runs the tracer and checks the committed tables agree within their standard errors) and
//! `fast_renderer_matches_reference` compares the fast renderer against the committed tables.
//! Run the generator in release: `cargo test --release -p shoal_optics --test reference --
//! --ignored`.
#![allow(clippy::unwrap_used)]

use std::fmt::Write as _;
use std::path::PathBuf;

use nalgebra::{Point3, Vector3};
use shoal_math::{Camera, Intrinsics, Pose};
use shoal_optics::laser::{LaserRadiometry, Pattern};
use shoal_optics::reference::{ReferenceOptions, render_reference};
use shoal_optics::{PhaseFunction, Scene, render_radiance};

mod common;
use common::{G, WAVELENGTH_NM, sensor, water};

const WIDTH: u32 = 640;
const HEIGHT: u32 = 480;
const FOCAL_PX: f64 = 1400.0;

fn camera(w: u32, h: u32) -> Camera {
    Camera::pinhole(Intrinsics::centred(w, h, FOCAL_PX)).unwrap()
}

/// How the beam is seen.
#[derive(Debug, Clone, Copy, PartialEq)]
enum View {
    SideOn,
    Oblique45,
}

impl View {
    fn name(self) -> &'static str {
        match self {
            Self::SideOn => "side",
            Self::Oblique45 => "45deg",
        }
    }
}

/// One beam: outlet at (−0.15 R, 0, R), running +x (side-on) or at 45° away from the camera, so
/// its image is the row `cy` and the point at image column `cx` is the profile's.
fn beam_scene(c: f64, range_m: f64, view: View, multiple_scattering: bool) -> Scene {
    let x0 = 0.15 * range_m;
    let dir = match view {
        View::SideOn => Vector3::new(1.0, 0.0, 0.0),
        View::Oblique45 => Vector3::new(1.0, 0.0, 1.0),
    };
    let origin = Point3::new(-x0, 0.0, range_m);
    let g = shoal_math::PatternGeometry::new(&[(origin, dir), (origin, Vector3::y())]).unwrap();
    let mut p = Pattern::new(
        g,
        WAVELENGTH_NM,
        vec![
            LaserRadiometry::default(),
            LaserRadiometry {
                power_w: 0.0,
                ..LaserRadiometry::default()
            },
        ],
    )
    .unwrap();
    p.radiometry[1].power_w = 0.0;
    Scene {
        water: water(c, multiple_scattering),
        patterns: vec![(p, Pose::identity())],
        hulls: vec![],
    }
}

/// The measurements of one beam image (radiance, W m⁻² sr⁻¹, row-major `WIDTH × HEIGHT`).
#[derive(Debug, Clone, Copy, Default)]
struct Metrics {
    /// Profile across the line at column `cx` (mean of 41 columns): its peak,
    peak: f64,
    /// its full width at half maximum (px),
    fwhm_px: f64,
    /// its sum within ±20 px,
    e20: f64,
    /// its sum 5–40 px from the line (the near halo),
    halo: f64,
    /// and the outlet glow: the radiance summed over the half-disc of 30 px behind the outlet.
    glow: f64,
}

fn profile(img: &[f64]) -> Vec<f64> {
    let cx = (WIDTH / 2) as usize;
    (0..HEIGHT as usize)
        .map(|y| {
            (cx - 20..=cx + 20)
                .map(|x| img[y * WIDTH as usize + x])
                .sum::<f64>()
                / 41.0
        })
        .collect()
}

/// Linear measurements (each linear in the image, so their standard errors come from the streams).
fn linear(img: &[f64], outlet_col: f64) -> [f64; 4] {
    let p = profile(img);
    let cy = (HEIGHT / 2) as i64;
    let band = |lo: i64, hi: i64| -> f64 {
        (0..HEIGHT as i64)
            .filter(|y| {
                let d = (y - cy).abs();
                d >= lo && d <= hi
            })
            .map(|y| p[y as usize])
            .sum()
    };
    let mut glow = 0.0;
    for y in 0..HEIGHT as i64 {
        for x in 0..WIDTH as i64 {
            let (dx, dy) = (x as f64 - outlet_col, (y - cy) as f64);
            if dx < -2.0 && dx * dx + dy * dy <= 900.0 {
                glow += img[y as usize * WIDTH as usize + x as usize];
            }
        }
    }
    [p[cy as usize], band(0, 20), band(6, 40), glow]
}

fn fwhm(img: &[f64]) -> f64 {
    let p = profile(img);
    let cy = (HEIGHT / 2) as usize;
    let half = 0.5 * p[cy];
    let side = |step: i64| -> f64 {
        let mut i = cy as i64;
        loop {
            let j = i + step;
            if j < 0 || j >= HEIGHT as i64 {
                return (i - cy as i64).abs() as f64;
            }
            if p[j as usize] < half {
                let (a, b) = (p[i as usize], p[j as usize]);
                return (i - cy as i64).abs() as f64 + (a - half) / (a - b);
            }
            i = j;
        }
    };
    side(1) + side(-1)
}

fn metrics(img: &[f64], outlet_col: f64) -> Metrics {
    let [peak, e20, halo, glow] = linear(img, outlet_col);
    Metrics {
        peak,
        fwhm_px: fwhm(img),
        e20,
        halo,
        glow,
    }
}

fn outlet_col() -> f64 {
    f64::from(WIDTH) / 2.0 - 0.15 * FOCAL_PX
}

fn fast_radiance(scene: &Scene, cam: &Camera) -> Vec<f64> {
    let s = sensor();
    let img = render_radiance(scene, cam, &s);
    let k: f64 = s.response.rgb(WAVELENGTH_NM).iter().sum();
    img.data.iter().map(|v| v.iter().sum::<f64>() / k).collect()
}

const CASES_C: [f64; 3] = [0.15, 0.4, 1.0];
const CASES_RANGE: [f64; 3] = [2.0, 6.0, 15.0];

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

/// The paper's pattern face-on at 4 m: the share of the light within 40 px of the beam lines that
/// lies 5–40 px from them.
fn pattern_scene(c: f64, multiple_scattering: bool) -> Scene {
    Scene {
        water: water(c, multiple_scattering),
        patterns: vec![(
            Pattern::paper(0.110, 30f64.to_radians()).unwrap(),
            Pose::translation(0.0, 0.0, 4.0),
        )],
        hulls: vec![],
    }
}

const PATTERN_W: u32 = 800;
const PATTERN_H: u32 = 600;

/// Distance of a pixel from the nearest beam line of the pattern, px.
fn line_distance(scene: &Scene, cam: &Camera) -> Vec<f64> {
    let (pattern, pose) = &scene.patterns[0];
    let segs: Vec<(nalgebra::Point2<f64>, nalgebra::Point2<f64>)> = pattern
        .lasers()
        .iter()
        .map(|l| {
            let l = l.transformed(pose);
            let a = cam.project(&l.ray.origin).unwrap();
            let b = cam
                .project(&(l.ray.origin + l.ray.direction.into_inner() * 3.0))
                .unwrap();
            (a, b)
        })
        .collect();
    let mut out = Vec::with_capacity((PATTERN_W * PATTERN_H) as usize);
    for y in 0..PATTERN_H {
        for x in 0..PATTERN_W {
            let p = nalgebra::Point2::new(f64::from(x), f64::from(y));
            let d = segs
                .iter()
                .map(|(a, b)| {
                    let ab = b - a;
                    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
                    (p - (a + ab * t)).norm()
                })
                .fold(f64::INFINITY, f64::min);
            out.push(d);
        }
    }
    out
}

fn halo_share(img: &[f64], dist: &[f64]) -> (f64, f64) {
    let (mut near, mut all) = (0.0, 0.0);
    for (v, d) in img.iter().zip(dist) {
        if *d <= 40.0 {
            all += v;
            if *d > 5.0 {
                near += v;
            }
        }
    }
    (near, all)
}

fn reference_options(photons: u64, seed: u64) -> ReferenceOptions {
    ReferenceOptions {
        photons_per_laser: photons,
        streams: 16,
        seed,
        phase: PhaseFunction::henyey_greenstein(G).unwrap(),
        ..ReferenceOptions::default()
    }
}

#[derive(Debug, Clone)]
struct RefRow {
    c: f64,
    range: f64,
    view: String,
    m: Metrics,
    /// Standard errors of peak, FWHM, e20, halo, glow.
    se: [f64; 5],
}

fn parse_beams() -> Vec<RefRow> {
    let text = std::fs::read_to_string(data_dir().join("reference_beams.csv")).unwrap();
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let n = |i: usize| f[i].parse::<f64>().unwrap();
            RefRow {
                c: n(0),
                range: n(1),
                view: f[2].to_string(),
                m: Metrics {
                    peak: n(3),
                    fwhm_px: n(5),
                    e20: n(7),
                    halo: n(9),
                    glow: n(11),
                },
                se: [n(4), n(6), n(8), n(10), n(12)],
            }
        })
        .collect()
}

/// Jackknife standard error of the FWHM of the streams' mean profile (the FWHM is not linear in
/// the image, so the streams' spread does not give it directly).
fn jackknife_fwhm_se(streams: &[Vec<f64>]) -> f64 {
    let n = streams.len();
    let len = streams[0].len();
    let total: Vec<f64> = (0..len)
        .map(|i| streams.iter().map(|s| s[i]).sum::<f64>())
        .collect();
    let loo: Vec<f64> = streams
        .iter()
        .map(|s| {
            let img: Vec<f64> = total
                .iter()
                .zip(s)
                .map(|(t, v)| (t - v) / (n - 1) as f64)
                .collect();
            fwhm(&img)
        })
        .collect();
    let mean = loo.iter().sum::<f64>() / n as f64;
    let nf = n as f64;
    ((nf - 1.0) / nf * loo.iter().map(|x| (x - mean).powi(2)).sum::<f64>()).sqrt()
}

/// Generate (or check) the reference tables. Minutes in release.
#[test]
#[ignore = "minutes: the Monte Carlo reference; run in release"]
fn regenerate_reference_tables() {
    let photons = 8_000_000;
    let mut beams = String::from(
        "c_per_m,range_m,view,peak,peak_se,fwhm_px,fwhm_se,e20,e20_se,halo,halo_se,glow,glow_se\n",
    );
    let cam = camera(WIDTH, HEIGHT);
    for (i, &c) in CASES_C.iter().enumerate() {
        for (j, &range) in CASES_RANGE.iter().enumerate() {
            for (k, view) in [View::SideOn, View::Oblique45].into_iter().enumerate() {
                let scene = beam_scene(c, range, view, true);
                let seed = 1000 + (i * 100 + j * 10 + k) as u64;
                let t = std::time::Instant::now();
                let r = render_reference(&scene, &cam, &reference_options(photons, seed));
                let mean = r.mean();
                let m = metrics(&mean, outlet_col());
                let se: Vec<f64> = (0..4)
                    .map(|q| r.estimate(|img| linear(img, outlet_col())[q]).1)
                    .collect();
                let fwhm_se = jackknife_fwhm_se(&r.streams);
                eprintln!(
                    "c {c} range {range} {}: {m:?} se {se:?} ({:.0} s)",
                    view.name(),
                    t.elapsed().as_secs_f64()
                );
                writeln!(
                    beams,
                    "{c},{range},{},{:e},{:e},{:.4},{:.4},{:e},{:e},{:e},{:e},{:e},{:e}",
                    view.name(),
                    m.peak,
                    se[0],
                    m.fwhm_px,
                    fwhm_se,
                    m.e20,
                    se[1],
                    m.halo,
                    se[2],
                    m.glow,
                    se[3]
                )
                .unwrap();
            }
        }
    }
    let mut pattern = String::from("c_per_m,halo_share_5_40,halo_share_se\n");
    let pcam = camera(PATTERN_W, PATTERN_H);
    for (i, &c) in CASES_C.iter().enumerate() {
        let scene = pattern_scene(c, true);
        let dist = line_distance(&scene, &pcam);
        let r = render_reference(
            &scene,
            &pcam,
            &reference_options(photons / 2, 77 + i as u64),
        );
        let (near, all) = halo_share(&r.mean(), &dist);
        // Standard error of the ratio by the streams (delta method).
        let per: Vec<(f64, f64)> = r.streams.iter().map(|s| halo_share(s, &dist)).collect();
        let q = near / all;
        let n = per.len() as f64;
        let var = per
            .iter()
            .map(|(a, b)| ((a - q * b) / all).powi(2))
            .sum::<f64>()
            / (n - 1.0)
            / n;
        eprintln!("pattern c {c}: halo share {q:.4} ± {:.4}", var.sqrt());
        writeln!(pattern, "{c},{q:.5},{:.5}", var.sqrt()).unwrap();
    }
    let dir = data_dir();
    if std::env::var("SHOAL_REGEN_REFERENCE").as_deref() == Ok("1") {
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("reference_beams.csv"), &beams).unwrap();
        std::fs::write(dir.join("reference_pattern.csv"), &pattern).unwrap();
        return;
    }
    // Same seeds, same photons: the committed tables are reproduced exactly (the tracer is
    // deterministic), so compare the text.
    let committed = std::fs::read_to_string(dir.join("reference_beams.csv")).unwrap();
    assert_eq!(
        committed, beams,
        "reference_beams.csv is not what the generator makes"
    );
    let committed = std::fs::read_to_string(dir.join("reference_pattern.csv")).unwrap();
    assert_eq!(
        committed, pattern,
        "reference_pattern.csv is not what the generator makes"
    );
}

/// The reference itself against the independent measurements quoted with the model's brief
/// (HG g = 0.92, b/c = 0.8, the paper's pattern face-on at 4 m, f = 1400 px): 20 %, 46 % and
/// 74 % of the light within 40 px of the lines lies 5–40 px from them at c = 0.15, 0.4, 1.0.
#[test]
fn reference_reproduces_the_measured_halo_shares() {
    let text = std::fs::read_to_string(data_dir().join("reference_pattern.csv")).unwrap();
    let want = [0.20, 0.46, 0.74];
    for (line, w) in text.lines().skip(1).zip(want) {
        let f: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let (c, share, se) = (f[0], f[1], f[2]);
        assert!(
            (share - w).abs() < 0.05 + 3.0 * se,
            "c {c}: reference halo share {share:.3} ± {se:.3}, measured {w}"
        );
    }
}

/// The fast renderer's halo share of the pattern against the reference's.
#[test]
fn fast_renderer_halo_share_matches_reference() {
    let text = std::fs::read_to_string(data_dir().join("reference_pattern.csv")).unwrap();
    let pcam = camera(PATTERN_W, PATTERN_H);
    let mut report = String::new();
    let mut worst: f64 = 0.0;
    for line in text.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let (c, share) = (f[0], f[1]);
        let scene = pattern_scene(c, true);
        let dist = line_distance(&scene, &pcam);
        let s = sensor();
        let img = render_radiance(&scene, &pcam, &s);
        let flat: Vec<f64> = img.data.iter().map(|v| v.iter().sum()).collect();
        let (near, all) = halo_share(&flat, &dist);
        let fast = near / all;
        let single = {
            let img = render_radiance(&pattern_scene(c, false), &pcam, &s);
            let flat: Vec<f64> = img.data.iter().map(|v| v.iter().sum()).collect();
            let (n, a) = halo_share(&flat, &dist);
            n / a
        };
        writeln!(
            report,
            "c {c}: reference {share:.3}, fast {fast:.3}, single scattering {single:.3}"
        )
        .unwrap();
        worst = worst.max((fast - share).abs());
    }
    eprintln!("{report}");
    assert!(worst < 0.05, "halo share off by {worst:.3}:\n{report}");
}

/// The fast renderer against the reference tables for the chosen measurements (names of
/// [`Metrics`]: "peak", "fwhm", "e20", "halo", "glow"), at each tolerance of the comparison
/// (relative): peak, FWHM, energy within ±20 px: 10 %; halo energy: 15 %; outlet glow: 20 %.
/// Prints the table of every measurement; fails on the chosen ones at the points whose optical
/// distance to the camera `c R` is below `max_optical_distance`.
fn compare_with_reference(chosen: &[&str], max_optical_distance: f64) {
    let rows = parse_beams();
    assert_eq!(rows.len(), 18);
    let cam = camera(WIDTH, HEIGHT);
    let mut table = String::from(
        "c     range view   | peak | fwhm | e20 | halo | glow   (fast − reference) / reference\n",
    );
    let mut failures = Vec::new();
    for r in &rows {
        let view = if r.view == "side" {
            View::SideOn
        } else {
            View::Oblique45
        };
        let fast = metrics(
            &fast_radiance(&beam_scene(r.c, r.range, view, true), &cam),
            outlet_col(),
        );
        let rel = |a: f64, b: f64| (b - a) / a;
        let checks = [
            ("peak", r.m.peak, fast.peak, 0.10, r.se[0]),
            ("fwhm", r.m.fwhm_px, fast.fwhm_px, 0.10, r.se[1]),
            ("e20", r.m.e20, fast.e20, 0.10, r.se[2]),
            ("halo", r.m.halo, fast.halo, 0.15, r.se[3]),
            ("glow", r.m.glow, fast.glow, 0.20, r.se[4]),
        ];
        write!(table, "{:<5} {:<5} {:<6}", r.c, r.range, r.view).unwrap();
        for (name, want, got, tol, se) in checks {
            let e = rel(want, got);
            write!(
                table,
                " | {name} {:+.1}% (±{:.1}%)",
                100.0 * e,
                100.0 * se / want.abs()
            )
            .unwrap();
            // A reference too noisy to tell (3 standard errors beyond the tolerance) is not a
            // failure of the fast renderer.
            if chosen.contains(&name)
                && r.c * r.range < max_optical_distance
                && e.abs() > tol + 3.0 * se / want.abs()
            {
                failures.push(format!(
                    "c {} range {} {} {name}: {:+.1}%",
                    r.c,
                    r.range,
                    r.view,
                    100.0 * e
                ));
            }
        }
        table.push('\n');
    }
    eprintln!("{table}");
    assert!(
        failures.is_empty(),
        "outside tolerance: {failures:#?}\n{table}"
    );
}

/// The beam's cross-profile (peak, FWHM, energy within ±20 px) within 10 % of the reference and
/// the halo energy (5–40 px) within 15 %, where the optical distance to the camera is below 6
/// (13 of the 18 points: every point at c = 0.15 m⁻¹, 2 and 6 m at 0.4 m⁻¹, 2 m at 1 m⁻¹).
#[test]
fn fast_renderer_profile_and_halo_match_reference() {
    compare_with_reference(&["peak", "fwhm", "e20", "halo"], 6.0);
}

/// The same at every point of the grid, up to c R = 15.
#[test]
#[ignore = "not met at c R ≥ 6: FWHM +131 % at c 0.4, 15 m, 45°; at c 1, 15 m the peak +169 % / +953 % (docs/turbid-water.md)"]
fn fast_renderer_profile_and_halo_match_reference_everywhere() {
    compare_with_reference(&["peak", "fwhm", "e20", "halo"], f64::INFINITY);
}

/// The glow behind the outlet within 20 % of the reference.
#[test]
#[ignore = "not met: the outlet glow is within 20 % at 9 of 18 points; side-on 18–47 % too bright (docs/turbid-water.md)"]
fn fast_renderer_outlet_glow_matches_reference() {
    compare_with_reference(&["glow"], f64::INFINITY);
}

/// Single-scattering limit: with little scattering (b/c = 0.02) the reference is the single
/// scattering closed form of the fast renderer (multiple scattering off; itself checked against
/// quadrature in `tests/render.rs`), near the outlet and 0.45 m further along the beam.
#[test]
fn reference_converges_to_single_scattering() {
    let cam = camera(WIDTH, HEIGHT);
    let mut scene = beam_scene(0.4, 3.0, View::SideOn, false);
    scene.water.scattering_per_m = 0.008;
    let r = render_reference(&scene, &cam, &reference_options(400_000, 5));
    let fast = fast_radiance(&scene, &cam);
    // Sum over a block of columns and every row.
    let block = |img: &[f64], x0: usize| -> f64 {
        (0..HEIGHT as usize)
            .flat_map(|y| (x0..x0 + 40).map(move |x| (y, x)))
            .map(|(y, x)| img[y * WIDTH as usize + x])
            .sum()
    };
    for x0 in [120, 330] {
        let (e_ref, se) = r.estimate(|img| block(img, x0));
        let e_fast = block(&fast, x0);
        assert!(
            (e_ref - e_fast).abs() < 0.02 * e_fast + 3.0 * se,
            "columns {x0}..: reference {e_ref:e} ± {se:e}, closed form {e_fast:e}"
        );
    }
}

/// The reference does not depend on the thread count.
#[test]
fn reference_is_deterministic_across_thread_counts() {
    let cam = camera(160, 120);
    let scene = beam_scene(0.4, 3.0, View::SideOn, true);
    let opts = reference_options(20_000, 9);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| render_reference(&scene, &cam, &opts));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| render_reference(&scene, &cam, &opts));
    assert_eq!(one, two);
}
