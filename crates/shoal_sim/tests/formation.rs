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
        // The leader's lights are the first lights table in the file.
        t.replacen(
            "wavelength_nm = 450.0",
            "wavelength_nm = 450.0, enabled = false",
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

/// `worlds/degraded.toml`, first 30 s, with the occlusion of f1's view moved to 10–17 s (7 s:
/// longer than the supervisor's 5 s search delay). While blind f1 leaves formation mode for its
/// safe behaviour (never still "in formation" past the delay), nobody closes within a hull
/// length, and the first pose after the window comes within 1 s of its end (with 20 % of the
/// frames dropped and 150 ms latency). The same seed gives the same figures twice.
#[test]
fn degraded_blind_follower_turns_safe_and_reacquires() {
    let edit = |t: String| {
        short(30.0)(t)
            .replace(
                "start_s = 40.0\nend_s = 42.0",
                "start_s = 10.0\nend_s = 17.0",
            )
            .replace(
                "start_s = 110.0\nend_s = 112.0",
                "start_s = 25.0\nend_s = 26.0",
            )
    };
    let w = world("degraded.toml", edit);
    let sim = run(&w);
    let f = sim.formation_metrics();
    let f1 = f.iter().find(|m| m.vehicle == "f1").unwrap();
    assert!(f1.dropped_frames > 20, "{f1:?}");
    assert!(f1.safe_mode_s > 3.0, "{f1:?}");
    assert!(
        f1.modes.iter().any(|m| m == "search"),
        "blind for 7 s but never searched: {:?}",
        f1.modes
    );
    assert!(f1.blind_unsafe_s == 0.0, "{f1:?}");
    let reacq = f1.links[0].reacquisition_s[0].expect("re-acquired");
    assert!(reacq <= 1.0, "re-acquired {reacq} s after the occlusion");
    assert!(f1.links[0].longest_gap_s >= 7.0, "{f1:?}");
    let (d, ..) = sim.min_separation().unwrap();
    assert!(d > 1.33, "closest approach {d} m");
    let again = run(&w);
    assert_eq!(again.formation_metrics(), f);
}

/// `worlds/degraded.toml`, first 20 s, with f1's 2 s occlusion moved to 10–12 s. By default f1
/// coasts through it on the filter's prediction (no hold, the first pose after the window
/// resumes the track at once) and keeps its slot; with `[vehicles.lost_track] coast_s = 0.5` it
/// holds at a slowed speed for over a second and falls behind the slot.
#[test]
fn brief_occlusion_is_coasted_unless_the_world_says_otherwise() {
    let edit = |lost: &'static str| {
        move |t: String| {
            short(20.0)(t)
                .replace(
                    "start_s = 40.0\nend_s = 42.0",
                    "start_s = 10.0\nend_s = 12.0",
                )
                .replace(
                    "start_s = 110.0\nend_s = 112.0",
                    "start_s = 18.0\nend_s = 19.0",
                )
                .replacen(
                    "[[vehicles.follow]]\ntarget = \"leader\"",
                    &format!("{lost}\n[[vehicles.follow]]\ntarget = \"leader\""),
                    1,
                )
        }
    };
    let f1 = |w: &World| {
        run(w)
            .formation_metrics()
            .into_iter()
            .find(|m| m.vehicle == "f1")
            .unwrap()
    };
    let coasted = f1(&world("degraded.toml", edit("")));
    let held = f1(&world(
        "degraded.toml",
        edit("[vehicles.lost_track]\ncoast_s = 0.5"),
    ));
    let reacq = coasted.links[0].reacquisition_s[0].expect("re-acquired");
    assert!(reacq <= 0.5, "re-acquired {reacq} s after the occlusion");
    assert!(coasted.links[0].longest_gap_s >= 2.0, "{coasted:?}");
    assert!(
        held.safe_mode_s > coasted.safe_mode_s + 1.0,
        "hold {} s, coast {} s",
        held.safe_mode_s,
        coasted.safe_mode_s
    );
    let err = |m: &shoal_sim::FormationMetrics| m.links[0].range_error_max_m.unwrap();
    assert!(err(&coasted) < 0.25, "{coasted:?}");
    assert!(
        err(&held) > err(&coasted) + 0.1,
        "held {held:?}, coasted {coasted:?}"
    );
}

/// `worlds/formation_diamond4.toml`, first 20 s (before the leader's step): the wings hold their
/// slots beside and behind the leader, and the tail holds the slot it averages from both wings'
/// tracks.
#[test]
fn diamond_holds_its_slots() {
    let w = world("formation_diamond4.toml", |t| {
        t.replace("duration_s = 80.0", "duration_s = 20.0")
            .replace("settle_s = 20.0", "settle_s = 10.0")
            .replace("lateral_step_start_s = 22.0", "lateral_step_start_s = 19.0")
    });
    let sim = run(&w);
    let f = sim.formation_metrics();
    assert_eq!(f.len(), 3);
    for m in &f {
        for l in &m.links {
            assert!(
                l.range_error_max_m.unwrap() < 1.0,
                "{} → {}: {l:?}",
                m.vehicle,
                l.target
            );
            assert!(f64::from(l.detections) > 0.8 * f64::from(l.frames), "{l:?}");
        }
    }
}
