//! `shoal run` refuses inputs beyond the bounds of `shoal_world::bounds` at once, with exit 2 and a
//! one-line `file:line: key: message`, instead of aborting on a failed allocation or running
//! forever: a 4-gigapixel-wide camera (in the world and in a vehicle file), a lawnmower of 10¹²
//! legs, a physics rate of 2⁶⁴ − 1 Hz. Each run is given 30 s before it counts as a hang (they
//! take well under a second: only the files are read).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shoal_cli_bounded_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A shipped world with one edit, written into `dir`, its vehicle file given by absolute path
/// (or `vehicle`, when the case edits the vehicle file).
fn world(dir: &Path, name: &str, from: &str, to: &str, vehicle: Option<&Path>) -> PathBuf {
    let text = std::fs::read_to_string(root().join("worlds").join(name)).unwrap();
    assert!(text.contains(from), "worlds/{name} no longer has `{from}`");
    let remus = root().join("worlds/vehicles/remus100.toml");
    let text = text.replacen(from, to, 1).replace(
        "file = \"vehicles/remus100.toml\"",
        &format!(
            "file = {:?}",
            vehicle.unwrap_or(&remus).display().to_string()
        ),
    );
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Run `shoal run WORLD --out DIR`; exit code, stderr and how long it took. Killed after 30 s.
fn run(world: &Path, out: &Path) -> (Option<i32>, String, Duration) {
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_shoal"))
        .arg("run")
        .arg(world)
        .arg("--out")
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut stderr = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
            return (status.code(), stderr, start.elapsed());
        }
        if start.elapsed() > Duration::from_secs(30) {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("`shoal run {}` still running after 30 s", world.display());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Exit 2, one line on stderr, naming the world (or vehicle) file, the line of `key` and `key`.
fn assert_refused(
    file: &Path,
    line: usize,
    key: &str,
    message: &str,
    got: &(Option<i32>, String, Duration),
) {
    let (code, stderr, took) = got;
    assert_eq!(*code, Some(2), "{stderr}");
    assert_eq!(
        stderr.trim_end().lines().count(),
        1,
        "not one line: {stderr}"
    );
    let located = format!("{}:{line}: `{key}`: ", file.display());
    assert!(stderr.contains(&located), "wanted `{located}`: {stderr}");
    assert!(stderr.contains(message), "wanted `{message}`: {stderr}");
    eprintln!("refused in {took:?}: {}", stderr.trim_end());
}

fn line_of(path: &Path, needle: &str) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("{} has no `{needle}`", path.display()))
        + 1
}

#[test]
fn huge_camera_in_the_world_is_refused() {
    let dir = temp("camera");
    let w = world(
        &dir,
        "docking.toml",
        "camera = { fx = 1400.0, fy = 1400.0 }",
        "camera = { fx = 1400.0, fy = 1400.0, width = 4000000000 }",
        None,
    );
    let got = run(&w, &dir.join("out"));
    let line = line_of(&w, "width = 4000000000");
    assert_refused(
        &w,
        line,
        "vehicles[0].camera.width",
        "limit of 8192 px",
        &got,
    );
}

#[test]
fn huge_camera_in_a_vehicle_file_is_refused() {
    let dir = temp("vehicle_camera");
    let remus = std::fs::read_to_string(root().join("worlds/vehicles/remus100.toml")).unwrap();
    assert!(remus.contains("width = 1920"));
    let vehicle = dir.join("remus_wide.toml");
    std::fs::write(
        &vehicle,
        remus.replacen("width = 1920", "width = 4000000000", 1),
    )
    .unwrap();
    let w = world(&dir, "docking.toml", "seed = 1", "seed = 1", Some(&vehicle));
    let got = run(&w, &dir.join("out"));
    let line = line_of(&vehicle, "width = 4000000000");
    assert_refused(&vehicle, line, "camera.width", "limit of 8192 px", &got);
}

#[test]
fn trillion_leg_lawnmower_is_refused() {
    let dir = temp("legs");
    let w = world(
        &dir,
        "formation_line3.toml",
        "legs = 2",
        "legs = 1000000000000",
        None,
    );
    let got = run(&w, &dir.join("out"));
    let line = line_of(&w, "legs = 1000000000000");
    assert_refused(
        &w,
        line,
        "vehicles[0].mission.lawnmower.legs",
        "above the limit of 10000",
        &got,
    );
}

#[test]
fn endless_physics_rate_is_refused() {
    let dir = temp("rate");
    let w = world(
        &dir,
        "docking.toml",
        "physics_rate_hz = 100.0",
        "physics_rate_hz = 18446744073709551615",
        None,
    );
    let got = run(&w, &dir.join("out"));
    let line = line_of(&w, "physics_rate_hz = 18446744073709551615");
    assert_refused(
        &w,
        line,
        "simulation.physics_rate_hz",
        "outside 1 … 10000 Hz",
        &got,
    );
}
