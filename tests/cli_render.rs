//! `shoal render` end to end: every shipped frame file renders to a PNG of the camera's size with
//! visible beams on a darker background, and malformed frame files fail with one clear line
//! naming the file, the line and the key, and a non-zero exit code.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn shoal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shoal_cli_render_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn shipped_frames_render_to_png() {
    for name in ["paper_10m", "yawed45_coastal", "two_patterns"] {
        let out = tmp(&format!("{name}.png"));
        let config = repo().join(format!("examples/frames/{name}.toml"));
        let status = shoal()
            .args(["render", "--config"])
            .arg(&config)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            status.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&status.stderr)
        );
        let img = image::open(&out).unwrap().to_rgb8();
        assert_eq!((img.width(), img.height()), (1920, 1080), "{name}");
        // Beams: a few pixels near 80 % of full scale in some channel; background far darker.
        let max = img
            .pixels()
            .map(|p| *p.0.iter().max().unwrap())
            .max()
            .unwrap();
        assert!(max >= 190, "{name}: brightest channel {max}");
        let mut levels: Vec<u8> = img.pixels().map(|p| *p.0.iter().max().unwrap()).collect();
        levels.sort_unstable();
        let median = levels[levels.len() / 2];
        assert!(median < 60, "{name}: median {median}");
    }
}

fn write_frame(name: &str, text: &str) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn fails_with(config: &Path, expect: &[&str]) {
    let out = tmp("never.png");
    let o = shoal()
        .args(["render", "--config"])
        .arg(config)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    for e in expect {
        assert!(err.contains(e), "missing {e:?} in {err}");
    }
}

#[test]
fn bad_frames_fail_cleanly() {
    let good = std::fs::read_to_string(repo().join("examples/frames/paper_10m.toml")).unwrap();
    let bad = write_frame(
        "unknown.toml",
        &good.replace("[water]\n", "[water]\nmurk = 1\n"),
    );
    fails_with(&bad, &["unknown.toml:", "`murk`", "unknown field"]);
    let bad = write_frame(
        "zero_dir.toml",
        &good.replacen(
            "direction = [-0.9659258, 0.2588190, 0.0]",
            "direction = [0.0, 0.0, 0.0]",
            1,
        ),
    );
    fails_with(
        &bad,
        &["zero_dir.toml:", "`pattern.lasers[0].direction`", "zero"],
    );
    let bad = write_frame("no_pose.toml", good.split("[pose]").next().unwrap());
    fails_with(&bad, &["no_pose.toml", "`pose`", "missing"]);
    let missing = tmp("does_not_exist.toml");
    fails_with(&missing, &["does_not_exist.toml", "cannot read"]);
}
