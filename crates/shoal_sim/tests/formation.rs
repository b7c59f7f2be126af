//! The closed loop on `worlds/formation_line3.toml`: followers hold a chain on what their nose
//! cameras see of the vehicle ahead (rendered, estimated), never on its truth. Short runs of the
//! shipped world; the full-length figures come from `shoal run` / `shoal batch`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use shoal_sim::{NullRecorder, Sim};
use shoal_world::SourceFile;
use shoal_world::world::{World, parse_world};

fn world(name: &str, edit: impl Fn(String) -> String) -> World {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../worlds/{name}"));
    let text = std::fs::read_to_string(&path).unwrap();
    parse_world(&SourceFile::from_text(path, edit(text))).unwrap_or_else(|e| panic!("{e}"))
}

fn run(world: &World) -> Sim<'_> {
    let mut sim = Sim::new(world).unwrap();
    while !sim.finished() {
        sim.step(&mut NullRecorder).unwrap();
    }
    sim
}

fn short(seconds: f64) -> impl Fn(String) -> String {
    move |t: String| {
        t.replace("duration_s = 180.0", &format!("duration_s = {seconds:.1}"))
            .replace("settle_s = 20.0", "settle_s = 8.0")
    }
}

/// The first 25 s of the line formation (the first straight leg, in a 0.2 m/s cross current):
/// both followers see the vehicle ahead on nearly every frame, hold the 5 m range to within
/// 0.5 m RMS once settled, and never close within a hull length of anyone.
#[test]
fn line_of_three_holds_the_chain_on_vision() {
    let w = world("formation_line3.toml", short(25.0));
    let sim = run(&w);
    let f = sim.formation_metrics();
    assert_eq!(f.len(), 2);
    for m in &f {
        let l = &m.links[0];
        assert!(l.frames >= 240, "{m:?}");
        assert!(
            f64::from(l.detections) >= 0.9 * f64::from(l.frames),
            "{m:?}"
        );
        let rms = l
            .range_rms_straight_m
            .or(l.range_rms_turn_m)
            .expect("samples after settling");
        assert!(rms < 0.5, "{}: range RMS {rms} m", m.vehicle);
        assert!(l.longest_gap_s < 1.0, "{m:?}");
    }
    let (d, ..) = sim.min_separation().unwrap();
    assert!(d > 1.33, "closest approach {d} m");
    let s = sim.summary(None).unwrap();
    assert!(
        s.metrics.contains_key("range_rms_straight_m")
            || s.metrics.contains_key("range_rms_turn_m")
    );
}

/// Negative control: the leader's lights switched off. The first follower never gets a pose of
/// the leader, falls into its lost-track behaviour and drops far behind (it does not hold the
/// 5 m slot): vision, not truth, closes the loop.
#[test]
fn leader_lights_off_breaks_the_formation() {
    let w = world("formation_line3.toml", |t| {
        let t = short(25.0)(t);
        // The leader's lights are the first [vehicles.lights] table in the file.
        t.replacen(
            "wavelength_nm = 450.0",
            "wavelength_nm = 450.0\nenabled = false",
            1,
        )
    });
    let sim = run(&w);
    let f = sim.formation_metrics();
    let f1 = f.iter().find(|m| m.vehicle == "f1").unwrap();
    assert_eq!(f1.links[0].detections, 0, "{f1:?}");
    assert!(f1.safe_mode_s > 15.0, "{f1:?}");
    assert!(
        f1.links[0].range_error_max_m.unwrap() > 3.0,
        "the follower kept the slot without seeing the leader: {f1:?}"
    );
    let s = sim.summary(None).unwrap();
    assert!(!s.success);
}
