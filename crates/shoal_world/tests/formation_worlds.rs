//! The shipped formation worlds load, and the set-ups that cannot work are refused with the
//! file, line and key: a follower that cannot see its leader, two light sources of one watched
//! wavelength, a leader without a mission, a follower of nobody.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use shoal_world::SourceFile;
use shoal_world::roles::{FollowReference, MissionPath};
use shoal_world::world::{Role, World, parse_world};

fn load(name: &str, edit: impl Fn(String) -> String) -> Result<World, String> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../worlds/{name}"));
    let text = std::fs::read_to_string(&path).unwrap();
    parse_world(&SourceFile::from_text(path, edit(text))).map_err(|e| e.to_string())
}

#[test]
fn shipped_worlds_load_with_their_roles() {
    let w = load("formation_line3.toml", |t| t).unwrap();
    assert!(matches!(
        &w.vehicles[0].role,
        Role::Leader(m) if matches!(m.path, MissionPath::Lawnmower { legs: 2, .. })
    ));
    let Role::Follower(f2) = &w.vehicles[2].role else {
        panic!("f2 is a follower")
    };
    assert_eq!(f2.links[0].target, 1);
    assert_eq!(f2.reference, FollowReference::LineOfSight);
    let d = load("formation_diamond4.toml", |t| t).unwrap();
    let Role::Follower(tail) = &d.vehicles[3].role else {
        panic!("the tail is a follower")
    };
    assert_eq!(tail.links.len(), 2);
    assert!(matches!(tail.reference, FollowReference::Fixed(a) if a == 0.0));
    assert_eq!(tail.velocity_feedforward, Some(0.5));
    assert_eq!(tail.lookahead_m, Some(15.0));
    let g = load("degraded.toml", |t| t).unwrap();
    assert!((g.disturbances.frame_drop_probability - 0.2).abs() < 1e-12);
    assert_eq!(g.disturbances.occlusions.len(), 2);
    assert!((g.disturbances.water_at(&g.water, 100.0).attenuation_per_m - 0.40).abs() < 1e-12);
    load("docking_coastal.toml", |t| t).unwrap();
}

#[test]
fn impossible_formations_are_refused_with_their_place() {
    // f1 turned around: the leader's lights are behind its camera.
    let e = load("formation_line3.toml", |t| {
        t.replacen(
            "position = [-5.0, 0.0, 20.0]",
            "position = [-5.0, 0.0, 20.0]\nyaw_deg = 180.0",
            1,
        )
    })
    .unwrap_err();
    assert!(
        e.contains("formation_line3.toml:")
            && e.contains("`vehicles[1].follow[0].target`")
            && e.contains("not in the camera's view"),
        "{e}"
    );
    // f2 shines at the leader's wavelength, which f1 watches.
    let e = load("formation_line3.toml", |t| {
        t.replace("wavelength_nm = 635.0", "wavelength_nm = 450.0")
    })
    .unwrap_err();
    assert!(
        e.contains("`vehicles[1].role`") && e.contains("same wavelength"),
        "{e}"
    );
    // A leader without its mission.
    let e = load("formation_line3.toml", |t| {
        t.replace("[vehicles.mission]", "[vehicles.mision]")
    })
    .unwrap_err();
    assert!(e.contains("mision"), "{e}");
    let e = load("formation_line3.toml", |t| {
        t.replace(
            "[vehicles.mission]\nspeed_mps = 1.5",
            "[vehicles.mission]\nspeed_mps = -1.5",
        )
    })
    .unwrap_err();
    assert!(e.contains("`vehicles[0].mission.speed_mps`"), "{e}");
    // Following a vehicle that does not exist, or itself.
    let e = load("formation_line3.toml", |t| {
        t.replace("target = \"f1\"", "target = \"f9\"")
    })
    .unwrap_err();
    assert!(
        e.contains("`vehicles[2].follow[0].target`") && e.contains("no vehicle `f9`"),
        "{e}"
    );
    let e = load("formation_line3.toml", |t| {
        t.replace("target = \"f1\"", "target = \"f2\"")
    })
    .unwrap_err();
    assert!(e.contains("cannot follow itself"), "{e}");
    // Both a polar and a level offset.
    let e = load("formation_line3.toml", |t| {
        t.replacen(
            "bearing_deg = 180.0",
            "bearing_deg = 180.0\nalong_m = -5.0",
            1,
        )
    })
    .unwrap_err();
    assert!(
        e.contains("`vehicles[1].follow[0]`") && e.contains("not both"),
        "{e}"
    );
    // A line-of-sight reference for a slot off to the side.
    let e = load("formation_line3.toml", |t| {
        t.replacen("bearing_deg = 180.0", "bearing_deg = 150.0", 1)
            .replacen(
                "role = \"follower\"",
                "role = \"follower\"\nreference = \"line_of_sight\"",
                1,
            )
    })
    .unwrap_err();
    assert!(e.contains("`vehicles[1].reference`"), "{e}");
    // A feed-forward share outside 0 … 1.
    let e = load("formation_diamond4.toml", |t| {
        t.replace(
            "follow_velocity_feedforward = 0.5",
            "follow_velocity_feedforward = 1.5",
        )
    })
    .unwrap_err();
    assert!(
        e.contains("formation_diamond4.toml:")
            && e.contains("`vehicles[3].follow_velocity_feedforward`")
            && e.contains("0 … 1"),
        "{e}"
    );
    // Disturbances: an impossible drop probability and an unknown occluded vehicle.
    let e = load("degraded.toml", |t| {
        t.replace(
            "frame_drop_probability = 0.2",
            "frame_drop_probability = 1.5",
        )
    })
    .unwrap_err();
    assert!(e.contains("`disturbances.frame_drop_probability`"), "{e}");
    let e = load("degraded.toml", |t| {
        t.replacen("vehicles = [\"f1\"]", "vehicles = [\"g1\"]", 1)
    })
    .unwrap_err();
    assert!(
        e.contains("`disturbances.occlusions[0].vehicles`") && e.contains("no vehicle `g1`"),
        "{e}"
    );
    // A camera faster than the physics.
    let e = load("formation_line3.toml", |t| {
        assert!(t.contains("camera = { fx = 1400.0, fy = 1400.0 }"));
        t.replacen(
            "camera = { fx = 1400.0, fy = 1400.0 }",
            "camera = { fx = 1400.0, fy = 1400.0, rate_hz = 200.0 }",
            1,
        )
    })
    .unwrap_err();
    assert!(e.contains("above the physics rate"), "{e}");
}

/// `[vehicles.lost_track]`: read into the vehicle; out-of-range values, times out of order and
/// the table on a vehicle that watches nothing are refused with their key.
#[test]
fn lost_track_table_is_read_and_checked() {
    let table = |body: &str| {
        let body = body.to_owned();
        move |t: String| {
            t.replacen(
                "[[vehicles.follow]]\ntarget = \"leader\"",
                &format!("{body}\n[[vehicles.follow]]\ntarget = \"leader\""),
                1,
            )
        }
    };
    let w = load(
        "formation_line3.toml",
        table("[vehicles.lost_track]\ncoast_s = 3.5\nlost_after_s = 4.0\nsearch_yaw_rate_deg_s = 10.0"),
    )
    .unwrap();
    let lt = w.vehicles[1].lost_track;
    assert_eq!((lt.coast_s, lt.lost_after_s), (Some(3.5), Some(4.0)));
    assert!((lt.search_yaw_rate_rad_s.unwrap() - 10f64.to_radians()).abs() < 1e-12);
    assert_eq!(lt.search_after_s, None);
    assert_eq!(
        w.vehicles[2].lost_track,
        shoal_world::roles::LostTrack::default()
    );

    let e = load(
        "formation_line3.toml",
        table("[vehicles.lost_track]\nhold_speed_factor = 1.5"),
    )
    .unwrap_err();
    assert!(
        e.contains("`vehicles[1].lost_track.hold_speed_factor`") && e.contains("0 … 1"),
        "{e}"
    );
    let e = load(
        "formation_line3.toml",
        table("[vehicles.lost_track]\ncoast_s = 6.0\nsearch_after_s = 5.0"),
    )
    .unwrap_err();
    assert!(
        e.contains("`vehicles[1].lost_track.search_after_s`") && e.contains("at least 6"),
        "{e}"
    );
    let e = load(
        "formation_line3.toml",
        table("[vehicles.lost_track]\ncoast = 2.0"),
    )
    .unwrap_err();
    assert!(e.contains("coast"), "{e}");
    let e = load("formation_line3.toml", |t| {
        t.replacen(
            "[vehicles.mission]",
            "[vehicles.lost_track]\ncoast_s = 2.0\n[vehicles.mission]",
            1,
        )
    })
    .unwrap_err();
    assert!(
        e.contains("`vehicles[0].lost_track`") && e.contains("role = \"follower\""),
        "{e}"
    );
}
