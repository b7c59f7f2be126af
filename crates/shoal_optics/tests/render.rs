//! Physical invariants of the renderer. Images are small
//! where the property does not need 1080p, to keep the dev-profile suite fast.
#![allow(clippy::unwrap_used, clippy::float_cmp)] // exact equality is what the ROI test checks

use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};
use shoal_math::pattern::CrossingTolerance;
use shoal_math::pose::rotation_from_euler;
use shoal_math::{Camera, Intrinsics, PatternGeometry, Pose};
use shoal_optics::laser::{LaserRadiometry, Pattern};
use shoal_optics::render::{RenderOptions, Roi};
use shoal_optics::sensor::{Exposure, SensorParams, Vignetting};
use shoal_optics::water::{Veiling, Water, henyey_greenstein};
use shoal_optics::{
    HullSilhouette, Scene, render, render_radiance, render_radiance_roi, render_roi,
};

fn camera(w: u32, h: u32, f: f64) -> Camera {
    Camera::pinhole(Intrinsics::centred(w, h, f)).unwrap()
}

/// A sensor with no blur and no vignetting, so radiance tests see the bare optics.
fn bare_sensor() -> SensorParams {
    SensorParams {
        defocus_sigma_px: 0.0,
        vignetting: Vignetting::None,
        noise: false,
        ..SensorParams::default()
    }
}

/// These tests check the single-scattering renderer against its closed forms: multiple
/// scattering (tested in `tests/reference.rs`) is off throughout.
fn dark_water(c: f64, b: f64, g: f64) -> Water {
    let mut w = Water::new(c, b, 450.0).unwrap();
    w.phase_g = g;
    w.multiple_scattering = false;
    w.veiling = Veiling {
        radiance_w_m2_sr: 0.0,
        ..Veiling::default()
    };
    w
}

/// A two-laser "pattern" whose first laser is the given beam and whose second is a zero-power
/// laser out of view.
fn single_beam(origin: Point3<f64>, dir: Vector3<f64>, radiometry: LaserRadiometry) -> Pattern {
    let g = PatternGeometry::new(&[
        (origin, dir),
        (Point3::new(0.0, 0.0, -100.0), Vector3::new(0.0, 0.0, -1.0)),
    ])
    .unwrap();
    let off = LaserRadiometry {
        power_w: 0.0,
        ..radiometry
    };
    Pattern::new(g, 450.0, vec![radiometry, off]).unwrap()
}

fn collimated() -> LaserRadiometry {
    LaserRadiometry {
        power_w: 0.05,
        divergence_mrad: 0.0,
        waist_radius_m: 0.001,
    }
}

fn scene_of(mut water: Water, pattern: Pattern) -> Scene {
    water.multiple_scattering = false;
    Scene {
        water,
        patterns: vec![(pattern, Pose::identity())],
        hulls: vec![],
    }
}

/// Sum of the blue-channel radiance down a column (integrates across a near-horizontal beam).
fn column_sum(img: &shoal_optics::RadianceImage, x: u32) -> f64 {
    (0..img.height).map(|y| img.get(x, y)[2]).sum()
}

/// Beer–Lambert along the beam: moving the outlet back by Δ along the same line (so every point of
/// the visible beam has travelled Δ further) scales its radiance by e^(−cΔ), within 1 %.
#[test]
fn radiance_along_a_beam_follows_beer_lambert() {
    let cam = camera(320, 120, 800.0);
    let c = 0.3;
    let water = dark_water(c, 0.1, 0.92);
    let dir = Vector3::new(1.0, 0.0, 0.2);
    let start = Point3::new(-0.5, 0.0, 3.0);
    let near = render_radiance(
        &scene_of(water, single_beam(start, dir, collimated())),
        &cam,
        &bare_sensor(),
    );
    let unit = dir.normalize();
    for delta in [0.5, 2.0, 5.0] {
        let far = render_radiance(
            &scene_of(water, single_beam(start - unit * delta, dir, collimated())),
            &cam,
            &bare_sensor(),
        );
        let expected = (-c * delta).exp();
        // Columns well inside the visible part of the `near` beam.
        for x in [200, 240, 280, 310] {
            let ratio = column_sum(&far, x) / column_sum(&near, x);
            assert!(
                (ratio / expected - 1.0).abs() < 0.01,
                "Δ = {delta}, column {x}: ratio {ratio}, e^(−cΔ) = {expected}"
            );
        }
    }
}

/// The closed form against brute-force quadrature of the single-scattering integral
/// `∫ b p(ψ) E(x(l)) e^(−c(s + l)) dl` along one line of sight, crossing and oblique.
#[test]
fn closed_form_matches_quadrature() {
    let cam = camera(64, 64, 2000.0);
    let (c, b, g) = (0.2, 0.08, 0.9);
    let water = dark_water(c, b, g);
    // Passes 4 mm from the optical axis at z ≈ 2.5 m, 31° from the line of sight.
    let beam_o = Point3::new(-0.3, 0.004, 2.0);
    let dir = Vector3::new(0.3, 0.0, 0.5).normalize();
    let r = LaserRadiometry {
        power_w: 0.05,
        divergence_mrad: 20.0,
        waist_radius_m: 0.01,
    };
    let img = render_radiance(
        &scene_of(water, single_beam(beam_o, dir, r)),
        &cam,
        &bare_sensor(),
    );
    let laser = single_beam(beam_o, dir, r).lasers()[0];
    // The centre pixel's ray (0,0,1): brute force without the footprint (large σ ≫ footprint).
    let v = Vector3::new(0.0, 0.0, 1.0);
    let n = 400_000;
    let l_max = 30.0;
    let h = l_max / f64::from(n);
    let mut sum = 0.0;
    for i in 0..n {
        let l = (f64::from(i) + 0.5) * h;
        let x = v * l;
        let s = (x - beam_o.coords).dot(&dir);
        if s < 0.0 {
            continue;
        }
        let rho2 = (x - beam_o.coords - dir * s).norm_squared();
        let sigma = laser.sigma_at(s);
        let e = laser.power_at(s, c) / (2.0 * PI * sigma * sigma)
            * (-rho2 / (2.0 * sigma * sigma)).exp();
        sum += b * henyey_greenstein(g, -dir.dot(&v)) * e * (-c * l).exp() * h;
    }
    let got = img.get(32, 32)[2] / SensorParams::default().response.rgb(450.0)[2];
    assert!(
        (got / sum - 1.0).abs() < 0.01,
        "closed form {got} vs quadrature {sum}"
    );
}

/// Image brightness against range, beam side-on: the column-integrated radiance follows
/// `b p(90°) P e^(−c(s + r)) f / r`, so the line gets dimmer faster than e^(−2cr) alone.
#[test]
fn brightness_falls_with_range_as_the_model_says() {
    let f = 1000.0;
    let cam = camera(64, 200, f);
    let (c, b, g) = (0.15, 0.04, 0.92);
    let water = dark_water(c, b, g);
    let rgb_b = SensorParams::default().response.rgb(450.0)[2];
    for r in [2.0, 5.0, 10.0, 20.0, 40.0] {
        // Beam along +x at depth r starting 1 m left of the axis: s = 1 at the centre column.
        let p = single_beam(Point3::new(-1.0, 0.0, r), Vector3::x(), collimated());
        // A realistic 0.6 px defocus keeps the line ≥ 0.6 px wide, so the column sum is the
        // integral across the line (a narrower Gaussian would alias on the pixel grid).
        let sensor = SensorParams {
            defocus_sigma_px: 0.6,
            ..bare_sensor()
        };
        let img = render_radiance(&scene_of(water, p), &cam, &sensor);
        // Pixel centre x = 32 sits 0.5 px right of the axis; the ray there is ~perpendicular.
        let x_m = 0.5 / f * r;
        let s = 1.0 + x_m;
        let range = (r * r + x_m * x_m).sqrt();
        let model = b * henyey_greenstein(g, 0.0) * 0.05 * (-c * (s + range)).exp() * f / r;
        let got = column_sum(&img, 32) / rgb_b;
        assert!(
            (got / model - 1.0).abs() < 0.02,
            "range {r}: rendered {got}, model {model}"
        );
    }
}

fn paper_scene(mut water: Water, yaw_deg: f64, range: f64) -> Scene {
    water.multiple_scattering = false;
    let pattern = Pattern::paper(0.110, 30f64.to_radians()).unwrap();
    let pose = Pose::from_parts(
        nalgebra::Translation3::new(0.0, 0.0, range),
        rotation_from_euler(0.0, yaw_deg.to_radians(), 0.0),
    );
    Scene {
        water,
        patterns: vec![(pattern, pose)],
        hulls: vec![],
    }
}

/// Forward scattering (g = 0.92): when the pattern is yawed, the wing whose beams point toward the
/// camera (negative camera-frame z component) is the brighter one.
#[test]
fn brighter_wing_points_toward_the_camera() {
    let cam = camera(480, 270, 1400.0);
    let scene = paper_scene(dark_water(0.398, 0.219, 0.92), 45.0, 6.0);
    let (pattern, pose) = &scene.patterns[0];
    let lasers = pattern.lasers();
    // Wing P1 = lasers 0, 1 (pattern −x); wing P2 = lasers 2, 3 (pattern +x).
    let dz = |i: usize| (pose.rotation * lasers[i].ray.direction.into_inner()).z;
    let p2_toward = dz(2) + dz(3) < dz(0) + dz(1);
    let img = render_radiance(&scene, &cam, &bare_sensor());
    // Which image half each wing lies in: project its wing-light point.
    let wl = pattern.geometry.wing_lights(CrossingTolerance::default());
    let p2 = wl.iter().find(|w| w.beams == (2, 3)).unwrap().point;
    let p2_px = cam.project(&(pose * p2)).unwrap();
    let half = |right: bool| -> f64 {
        let mut s = 0.0;
        for y in 0..img.height {
            for x in 0..img.width {
                if (x >= img.width / 2) == right {
                    s += img.total(x, y);
                }
            }
        }
        s
    };
    let p2_right = p2_px.x > f64::from(img.width) / 2.0;
    let (toward, away) = if p2_toward == p2_right {
        (half(true), half(false))
    } else {
        (half(false), half(true))
    };
    assert!(toward > 3.0 * away, "toward {toward}, away {away}");
}

/// Sub-pixel geometry: the ridge of each rendered beam (parabola through the log of the three
/// samples around the column maximum) lies within 0.1 px of the projected 3D beam.
#[test]
fn beam_centre_lines_match_projection() {
    let cam = camera(1920, 1080, 5600.0);
    let scene = paper_scene(dark_water(0.15, 0.04, 0.92), 20.0, 10.0);
    let sensor = SensorParams {
        defocus_sigma_px: 0.6,
        ..bare_sensor()
    };
    let (pattern, pose) = &scene.patterns[0];
    let roi = Roi {
        x0: 100,
        y0: 400,
        width: 600,
        height: 400,
    };
    let img = render_radiance_roi(&scene, &cam, &sensor, roi, &RenderOptions::default());
    let laser = pattern.lasers()[0].transformed(pose); // L1, heading left and slightly down
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for x in (150..650).step_by(50) {
        // Where does the projected beam cross this column? Intersect the plane through the camera
        // centre and the column's image line with the beam: bisection on s.
        let col = f64::from(x);
        let u_of = |s: f64| cam.project(&laser.ray.at(s)).unwrap();
        let (mut lo, mut hi) = (0.0, 3.0);
        if (u_of(lo).x - col) * (u_of(hi).x - col) > 0.0 {
            continue;
        }
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if (u_of(lo).x - col) * (u_of(mid).x - col) <= 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let v_true = u_of(0.5 * (lo + hi)).y;
        let xi = x - roi.x0;
        let column: Vec<f64> = (0..roi.height).map(|y| img.get(xi, y)[2]).collect();
        // The ridge of this beam near where it should be (other beams cross elsewhere).
        let guess = (v_true - f64::from(roi.y0)).round() as usize;
        let imax = (guess - 6..=guess + 6)
            .max_by(|&a, &b| column[a].total_cmp(&column[b]))
            .unwrap();
        let (a, b, c) = (
            column[imax - 1].ln(),
            column[imax].ln(),
            column[imax + 1].ln(),
        );
        let offset = 0.5 * (a - c) / (a - 2.0 * b + c);
        let v_fit = f64::from(roi.y0) + imax as f64 + offset;
        worst = worst.max((v_fit - v_true).abs());
        checked += 1;
    }
    assert!(checked >= 8, "only {checked} columns crossed the beam");
    assert!(worst < 0.1, "worst ridge offset {worst} px");
}

/// Seen exactly end-on (a beam aimed at the lens), the pixel integrates the whole beam:
/// `L ≈ b p(0) P0 e^(−c·L) L/(2π σ σ_e)`, bracketed between the values for σ_e = σ and for the
/// widest pixel footprint; and it is far brighter than the same beam seen side-on.
#[test]
fn end_on_beam_integrates_its_length() {
    let f = 5600.0;
    let cam = camera(32, 32, f); // principal point on pixel (16, 16)
    let (c, b, g) = (0.15, 0.04, 0.92);
    let water = dark_water(c, b, g);
    let len = 5.0;
    let p = single_beam(Point3::new(0.0, 0.0, len), -Vector3::z(), collimated());
    let img = render_radiance(&scene_of(water, p), &cam, &bare_sensor());
    let got = img.get(16, 16)[2] / SensorParams::default().response.rgb(450.0)[2];
    let sigma = 0.0005;
    let base = b * henyey_greenstein(g, 1.0) * 0.05 * (-c * len).exp() * len / (2.0 * PI * sigma);
    let widest = (sigma * sigma + (len / f).powi(2) / 12.0).sqrt();
    assert!(got <= base / sigma * 1.0001, "{got} vs {}", base / sigma);
    // The integral starts at the entrance window, 1 mm from the lens.
    let lower = base / widest * (len - 1e-3) / len;
    assert!(got >= lower * 0.9999, "{got} vs {lower}");
    // The end-on spot is the brightest pixel, falling off around it (rays beside it cross the
    // beam only near the lens).
    let (p0, p2, p6) = (img.total(16, 16), img.total(18, 16), img.total(22, 16));
    assert!(p0 > 1.5 * p2 && p2 > 3.0 * p6, "{p0} {p2} {p6}");
    // Side-on at the same range, the same beam is orders of magnitude dimmer.
    let side = single_beam(Point3::new(-1.0, 0.0, len), Vector3::x(), collimated());
    let img_side = render_radiance(&scene_of(water, side), &cam, &bare_sensor());
    assert!(img.total(16, 16) > 1e3 * img_side.total(16, 16));
}

/// A beam that starts behind the camera contributes only in front of the camera plane: it renders
/// exactly like the same beam started at its crossing of the plane with the power it has left.
#[test]
fn beam_behind_camera_is_clipped_at_the_camera_plane() {
    let cam = camera(160, 120, 300.0);
    let c = 0.2;
    let water = dark_water(c, 0.05, 0.92);
    let dir = Vector3::new(0.3, 0.1, 1.0).normalize();
    let behind = Point3::new(-0.6, -0.2, -2.0);
    let s_cross = 2.0 / dir.z;
    let at_plane = behind + dir * s_cross;
    let r0 = collimated();
    let r1 = LaserRadiometry {
        power_w: r0.power_w * (-c * s_cross).exp(),
        ..r0
    };
    let a = render_radiance(
        &scene_of(water, single_beam(behind, dir, r0)),
        &cam,
        &bare_sensor(),
    );
    let b = render_radiance(
        &scene_of(water, single_beam(at_plane, dir, r1)),
        &cam,
        &bare_sensor(),
    );
    let (sa, sb): (f64, f64) = (
        a.data.iter().map(|p| p[2]).sum(),
        b.data.iter().map(|p| p[2]).sum(),
    );
    assert!(sa > 0.0);
    assert!((sa / sb - 1.0).abs() < 1e-3, "{sa} vs {sb}");
    // A beam wholly behind the camera, pointing away, contributes nothing.
    let away = single_beam(behind, -dir, r0);
    let z = render_radiance(&scene_of(water, away), &cam, &bare_sensor());
    assert!(z.data.iter().all(|p| p[2] == 0.0));
}

/// A beam leaving the frame is rendered up to the border with the brightness the model gives
/// there (no early cut), and a region of interest reproduces the full image exactly.
#[test]
fn beam_leaving_the_frame_and_roi() {
    let cam = camera(200, 100, 400.0);
    let water = dark_water(0.15, 0.04, 0.92);
    let scene = scene_of(
        water,
        single_beam(Point3::new(0.0, 0.0, 4.0), Vector3::x(), collimated()),
    );
    let full = render_radiance(&scene, &cam, &bare_sensor());
    // Row 50 (y = 0.5 px below the axis); the beam runs to the right edge.
    let at = |x: u32| column_sum(&full, x);
    assert!(at(199) > 0.0);
    // Smooth all the way to the edge: the last columns follow the trend of the previous ones.
    let (a, b, c) = (at(190), at(195), at(199));
    assert!(a > b && b > c, "{a} {b} {c}");
    assert!((c / b) > 0.9 && (c / b) < 1.0);
    // Nothing left of the outlet (x < 100).
    assert!(at(90) < 1e-6 * at(110));
    let roi = Roi {
        x0: 150,
        y0: 30,
        width: 50,
        height: 40,
    };
    let part = render_radiance_roi(&scene, &cam, &bare_sensor(), roi, &RenderOptions::default());
    for y in 0..roi.height {
        for x in 0..roi.width {
            assert_eq!(part.get(x, y), full.get(x + roi.x0, y + roi.y0));
        }
    }
}

/// A hull between the camera and a beam hides the beam; the hull pixel shows the hull's own dim
/// radiance. A beam in front of the hull stays visible.
#[test]
fn hull_occludes_beams_and_veiling_light() {
    let cam = camera(160, 120, 300.0);
    let mut water = dark_water(0.15, 0.04, 0.92);
    water.veiling.radiance_w_m2_sr = 1e-4;
    let beam_far = single_beam(Point3::new(-2.0, 0.0, 8.0), Vector3::x(), collimated());
    let hull = HullSilhouette::new(0.665, 0.0955, 0.3).unwrap();
    let mut scene = scene_of(water, beam_far.clone());
    let clear = render_radiance(&scene, &cam, &bare_sensor());
    scene.hulls.push((hull, Pose::translation(0.0, 0.0, 4.0)));
    let hidden = render_radiance(&scene, &cam, &bare_sensor());
    let (x, y) = (80, 60);
    assert!(
        clear.total(x, y) > 2.0 * clear.total(x, 20),
        "beam visible without the hull"
    );
    // With the hull: the beam pixel shows exactly the hull's radiance, as with no beam at all.
    let mut hull_only = scene.clone();
    hull_only.patterns.clear();
    let bare = render_radiance(&hull_only, &cam, &bare_sensor());
    assert!((hidden.total(x, y) - bare.total(x, y)).abs() < 1e-12 * bare.total(x, y));
    let veil = clear.total(5, 5);
    assert!(
        hidden.total(x, y) < veil,
        "a dark hull is dimmer than the open water"
    );
    // A beam between the camera and the hull is still seen.
    let mut front = scene_of(
        water,
        single_beam(Point3::new(-2.0, 0.0, 2.0), Vector3::x(), collimated()),
    );
    front.hulls.push((hull, Pose::translation(0.0, 0.0, 4.0)));
    let seen = render_radiance(&front, &cam, &bare_sensor());
    assert!(seen.total(x, y) > 2.0 * hidden.total(x, y));
}

/// Patterns of different wavelengths land in different sensor channels.
#[test]
fn two_wavelengths_in_one_frame() {
    let cam = camera(320, 180, 900.0);
    let water = dark_water(0.15, 0.04, 0.92);
    let blue = Pattern::paper(0.11, 0.5).unwrap();
    let red = Pattern::paper(0.11, 0.5)
        .unwrap()
        .with_wavelength(638.0)
        .unwrap();
    let scene = Scene {
        water,
        patterns: vec![
            (blue, Pose::translation(0.0, -0.3, 5.0)),
            (red, Pose::translation(0.0, 0.3, 5.0)),
        ],
        hulls: vec![],
    };
    let img = render_radiance(&scene, &cam, &bare_sensor());
    // Rows through each pattern's outlets (y = ∓0.3·900/5 = ∓54 px from the centre).
    let row = |y: u32| -> [f64; 3] {
        (0..img.width).fold([0.0; 3], |acc, x| {
            let p = img.get(x, y);
            [acc[0] + p[0], acc[1] + p[1], acc[2] + p[2]]
        })
    };
    let top = row(90 - 54);
    let bottom = row(90 + 54);
    assert!(top[2] > 5.0 * top[0], "450 nm is blue: {top:?}");
    assert!(bottom[0] > 5.0 * bottom[2], "638 nm is red: {bottom:?}");
}

/// Same seed, same bytes, at 1 and 2 threads; another seed gives other noise.
#[test]
fn deterministic_across_thread_counts() {
    let cam = camera(400, 240, 1200.0);
    let scene = paper_scene(Water::pool(), 30.0, 5.0);
    let sensor = SensorParams::default();
    let run = |threads: usize, seed: u64| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render(&scene, &cam, &sensor, seed))
    };
    let a = run(1, 9);
    let b = run(2, 9);
    assert_eq!(a.as_raw(), b.as_raw());
    let c = run(2, 10);
    assert_ne!(a.as_raw(), c.as_raw());
    // A region of interest with a fixed exposure reproduces the full frame's pixels and noise.
    let fixed = SensorParams {
        exposure: Exposure::FullScaleRadiance(2e-3),
        ..sensor
    };
    let full = render(&scene, &cam, &fixed, 4);
    let roi = Roi {
        x0: 37,
        y0: 50,
        width: 150,
        height: 60,
    };
    let part = render_roi(&scene, &cam, &fixed, 4, roi, &RenderOptions::default());
    for y in 0..roi.height {
        for x in 0..roi.width {
            assert_eq!(part.get_pixel(x, y), full.get_pixel(x + roi.x0, y + roi.y0));
        }
    }
}

/// Noise has the statistics of the sensor model: on a uniform background of μ DN the pixel
/// variance is μ/K + (read/K)² (K electrons per DN), the mean is μ.
#[test]
fn noise_statistics_match_the_sensor_model() {
    let cam = camera(256, 256, 1000.0);
    let mut water = Water::pool();
    water.veiling.radiance_w_m2_sr = 1e-4;
    let scene = Scene {
        water,
        patterns: vec![],
        hulls: vec![],
    };
    let rgb = SensorParams::default()
        .response
        .rgb(water.veiling.wavelength_nm);
    let sensor = SensorParams {
        exposure: Exposure::FullScaleRadiance(1e-4 * rgb[1] * 255.0 / 60.0), // green at 60 DN
        vignetting: Vignetting::None,
        ..SensorParams::default()
    };
    let img = render(&scene, &cam, &sensor, 5);
    let g: Vec<f64> = img.pixels().map(|p| f64::from(p[1])).collect();
    let n = g.len() as f64;
    let mean = g.iter().sum::<f64>() / n;
    let var = g.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    let k = sensor.full_well_electrons / 255.0;
    let expected = 60.0 / k + (sensor.read_noise_electrons / k).powi(2) + 1.0 / 12.0;
    assert!((mean - 60.0).abs() < 0.05, "mean {mean}");
    assert!(
        (var / expected - 1.0).abs() < 0.05,
        "variance {var} vs {expected}"
    );
}

/// With lens distortion (barrel, k1 = −0.2) the beam's ridge follows the distorted projection of
/// the 3D beam — a curve — within 0.1 px.
#[test]
fn distorted_camera_bends_the_beam() {
    let d = shoal_math::Distortion::from_array([-0.2, 0.0, 0.0, 0.0, 0.0]);
    let cam = Camera::new(Intrinsics::centred(640, 480, 500.0), Some(d)).unwrap();
    let water = dark_water(0.15, 0.04, 0.92);
    let origin = Point3::new(-2.0, 0.9, 3.0);
    let sensor = SensorParams {
        defocus_sigma_px: 0.7,
        ..bare_sensor()
    };
    let img = render_radiance(
        &scene_of(water, single_beam(origin, Vector3::x(), collimated())),
        &cam,
        &sensor,
    );
    let mut worst: f64 = 0.0;
    let mut bends: Vec<f64> = Vec::new();
    for x in (40..600).step_by(80) {
        let col = f64::from(x);
        let px = |s: f64| cam.project(&(origin + Vector3::x() * s)).unwrap();
        let (mut lo, mut hi) = (0.0, 4.0);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if (px(lo).x - col) * (px(mid).x - col) <= 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let v_true = px(0.5 * (lo + hi)).y;
        bends.push(v_true);
        let guess = v_true.round() as u32;
        let imax = (guess - 5..=guess + 5)
            .max_by(|&a, &b| img.get(x, a)[2].total_cmp(&img.get(x, b)[2]))
            .unwrap();
        let (a, b, c) = (
            img.get(x, imax - 1)[2].ln(),
            img.get(x, imax)[2].ln(),
            img.get(x, imax + 1)[2].ln(),
        );
        let v_fit = f64::from(imax) + 0.5 * (a - c) / (a - 2.0 * b + c);
        worst = worst.max((v_fit - v_true).abs());
    }
    // The projection really is curved (barrel distortion pulls the ends toward the centre).
    let spread = bends.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - bends.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        spread > 5.0,
        "projected beam is nearly straight: {spread} px"
    );
    assert!(worst < 0.1, "worst ridge offset {worst} px");
}

/// Robustness: random poses (including patterns straddling or behind the camera, hulls around
/// the camera) and a distorted camera always give finite, non-negative radiance and never panic.
#[test]
fn random_scenes_render_finite() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(11);
    let mut u = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
    let d = shoal_math::Distortion::from_array([-0.1, 0.01, 0.001, -0.001, 0.0]);
    let cams = [
        camera(96, 64, 120.0),
        Camera::new(Intrinsics::centred(96, 64, 120.0), Some(d)).unwrap(),
    ];
    for i in 0..40 {
        let pose = Pose::from_parts(
            nalgebra::Translation3::new(2.0 * u(), 2.0 * u(), 3.0 * u() + 1.0),
            rotation_from_euler(3.0 * u(), 3.0 * u(), 3.0 * u()),
        );
        let hull_pose = Pose::from_parts(
            nalgebra::Translation3::new(u(), u(), 2.0 * u()),
            rotation_from_euler(3.0 * u(), 3.0 * u(), 3.0 * u()),
        );
        let scene = Scene {
            water: Water::coastal(),
            patterns: vec![(Pattern::paper(0.11, 0.5).unwrap(), pose)],
            hulls: vec![(HullSilhouette::remus100(), hull_pose)],
        };
        let cam = &cams[i % 2];
        let img = render_radiance(&scene, cam, &SensorParams::default());
        assert!(
            img.data
                .iter()
                .flatten()
                .all(|v| v.is_finite() && *v >= 0.0),
            "scene {i}"
        );
        let rgb = render(&scene, cam, &SensorParams::default(), i as u64);
        assert_eq!(rgb.dimensions(), (96, 64));
    }
    // A camera inside a hull sees only the hull.
    let inside = Scene {
        water: Water::pool(),
        patterns: vec![(
            Pattern::paper(0.11, 0.5).unwrap(),
            Pose::translation(0.0, 0.0, 3.0),
        )],
        hulls: vec![(HullSilhouette::remus100(), Pose::identity())],
    };
    let img = render_radiance(&inside, &cams[0], &bare_sensor());
    let first = img.total(0, 0);
    assert!(
        img.data
            .iter()
            .all(|p| (p.iter().sum::<f64>() - first).abs() < 0.05 * first)
    );
}

/// The hull's outline is blurred by the defocus PSF (a pixel just outside the sharp outline is
/// darkened), and a region of interest cutting the hull reproduces the full image.
#[test]
fn hull_outline_is_blurred_and_roi_consistent() {
    let cam = camera(160, 120, 300.0);
    let mut water = dark_water(0.15, 0.04, 0.92);
    water.veiling.radiance_w_m2_sr = 1e-4;
    let hull = HullSilhouette::new(0.665, 0.0955, 0.1).unwrap();
    let scene = Scene {
        water,
        patterns: vec![],
        hulls: vec![(hull, Pose::translation(0.0, 0.0, 4.0))],
    };
    let sharp = render_radiance(&scene, &cam, &bare_sensor());
    let soft_sensor = SensorParams {
        defocus_sigma_px: 1.5,
        ..bare_sensor()
    };
    let soft = render_radiance(&scene, &cam, &soft_sensor);
    // Column 80, walking down from the centre: find the last hull pixel of the sharp image.
    let open = sharp.total(80, 2);
    let edge = (60..120)
        .find(|&y| (sharp.total(80, y) - open).abs() < 1e-12 * open)
        .unwrap();
    assert!(
        sharp.total(80, edge - 1) < 0.95 * open,
        "hull pixel above the edge"
    );
    assert!(
        soft.total(80, edge) < 0.98 * open,
        "blur darkens the first open-water pixel"
    );
    assert!(
        soft.total(80, edge - 1) > sharp.total(80, edge - 1),
        "and lightens the last hull pixel"
    );
    let roi = Roi {
        x0: 70,
        y0: edge - 4,
        width: 30,
        height: 9,
    };
    let part = render_radiance_roi(&scene, &cam, &soft_sensor, roi, &RenderOptions::default());
    for y in 0..roi.height {
        for x in 0..roi.width {
            assert_eq!(part.get(x, y), soft.get(x + roi.x0, y + roi.y0));
        }
    }
}
