//! Golden image: a small noisy render of the paper's pattern (yawed 30°, 5 m, pool water, single
//! scattering: `multiple_scattering = false`) must keep the same bytes — the single-scattering
//! renderer is unchanged by the multiple-scattering model. The expected FNV-1a hash lives in `tests/golden/paper_yaw30_320x180.fnv64`
//! and is rewritten only on purpose, with `SHOAL_REGEN_GOLDEN=1 cargo test -p shoal_optics --test
//! golden`. (The hash depends on the platform's `exp`/`ln`; regenerate on a new libm.)
#![allow(clippy::unwrap_used)]

use shoal_math::pose::rotation_from_euler;
use shoal_math::{Camera, Intrinsics, Pose};
use shoal_optics::laser::Pattern;
use shoal_optics::water::Water;
use shoal_optics::{Scene, SensorParams, render};

fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

#[test]
fn golden_image_checksum() {
    let cam = Camera::pinhole(Intrinsics::centred(320, 180, 1000.0)).unwrap();
    let pose = Pose::from_parts(
        nalgebra::Translation3::new(0.05, -0.02, 5.0),
        rotation_from_euler(0.0, 30f64.to_radians(), 0.0),
    );
    let mut water = Water::pool();
    water.multiple_scattering = false;
    let scene = Scene {
        water,
        patterns: vec![(Pattern::paper(0.110, 30f64.to_radians()).unwrap(), pose)],
        hulls: vec![],
    };
    let img = render(&scene, &cam, &SensorParams::default(), 42);
    let got = format!("{:016x}", fnv1a64(img.as_raw()));
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden/paper_yaw30_320x180.fnv64");
    if std::env::var("SHOAL_REGEN_GOLDEN").as_deref() == Ok("1") {
        std::fs::write(&path, format!("{got}\n")).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|_| {
        panic!(
            "{} is missing; create it with SHOAL_REGEN_GOLDEN=1",
            path.display()
        )
    });
    assert_eq!(
        got,
        want.trim(),
        "the golden image changed; if on purpose, regenerate with SHOAL_REGEN_GOLDEN=1"
    );
}
