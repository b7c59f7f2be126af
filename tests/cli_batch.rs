//! End-to-end checks of `shoal batch` and `shoal batch merge` on a short docking world (the
//! shipped `worlds/docking.toml`, started 3 m from the mouth with a half-size camera and 6 s of
//! simulated time, plus a `[monte_carlo]` table), so the whole file runs in well under a minute.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use std::fmt::Write as _;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shoal_cli_batch_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn replace(text: &str, from: &str, to: &str) -> String {
    assert!(
        text.contains(from),
        "worlds/docking.toml no longer has `{from}`"
    );
    text.replacen(from, to, 1)
}

const MONTE_CARLO: &str = "\n[monte_carlo]\n[[monte_carlo.vehicles]]\nname = \"remus\"\n\
    position_m = [0.3, 0.2, 0.1]\nyaw_deg = 3.0\nsurge_mps = 0.1\n\
    [monte_carlo.current]\nspeed_mps = [0.0, 0.1]\ndirection_deg = [60.0, 120.0]\n";

/// The short docking world with `extra` appended, written into `dir`.
fn short_world(dir: &Path, extra: &str) -> PathBuf {
    let mut t = std::fs::read_to_string(root().join("worlds/docking.toml")).unwrap();
    let vehicle = root().join("worlds/vehicles/remus100.toml");
    for (from, to) in [
        ("duration_s = 40.0", "duration_s = 6.0".to_string()),
        (
            "file = \"vehicles/remus100.toml\"",
            format!("file = {:?}", vehicle.display().to_string()),
        ),
        (
            "position = [-11.7125, 1.0, 20.0]",
            "position = [-4.7125, 0.2, 20.0]".into(),
        ),
        ("yaw_deg = -20.0", "yaw_deg = -3.0".into()),
        (
            "camera = { fx = 1400.0, fy = 1400.0 }",
            "camera = { width = 960, height = 540, fx = 700.0, fy = 700.0, cx = 480.0, cy = 270.0 }"
                .into(),
        ),
    ] {
        t = replace(&t, from, &to);
    }
    // The shipped world's own `[monte_carlo]` table (it runs up to the station) gives way to
    // this test's.
    if let Some(a) = t.find("[monte_carlo]")
        && let Some(b) = t[a..].find("[[docking_stations]]")
    {
        t.replace_range(a..a + b, "");
    }
    t.push_str(extra);
    let path = dir.join("short_docking.toml");
    std::fs::write(&path, t).unwrap();
    path
}

fn shoal(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args(args)
        .output()
        .expect("run shoal")
}

fn batch(world: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut a: Vec<&std::ffi::OsStr> = vec!["batch".as_ref(), world.as_os_str()];
    a.extend(["--runs", "4", "--out"].map(std::ffi::OsStr::new));
    a.push(out.as_os_str());
    a.extend(extra.iter().map(std::ffi::OsStr::new));
    shoal(&a)
}

fn ok(o: &Output) -> String {
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    stdout
}

/// The run records of `dir` with their wall times removed.
fn runs(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("runs.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            assert!(v["wall_s"].as_f64().unwrap() > 0.0);
            v.as_object_mut().unwrap().remove("wall_s");
            v
        })
        .collect()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Determinism of a batch: the same world and base seed give the same records (every field but
/// the wall time) with one thread, with two, and as two shards merged; the runs really differ
/// from each other (the `[monte_carlo]` variations act); the aggregate's counts and percentiles
/// are those of the records; and run i is exactly `shoal run --seed S+i --randomize`.
#[test]
fn batch_is_identical_at_any_thread_count_and_sharding() {
    let dir = temp("det");
    let world = short_world(&dir, MONTE_CARLO);
    let one = dir.join("one");
    let two = dir.join("two");
    let (s0, s1, merged) = (dir.join("s0"), dir.join("s1"), dir.join("merged"));
    let stdout = ok(&batch(&world, &one, &["--threads", "1"]));
    assert!(stdout.contains("4 run(s) (shard all)"), "{stdout}");
    ok(&batch(&world, &two, &["--threads", "2"]));
    ok(&batch(&world, &s0, &["--threads", "1", "--shard", "0/2"]));
    ok(&batch(&world, &s1, &["--threads", "1", "--shard", "1/2"]));
    let shard0 = runs(&s0);
    assert_eq!(
        shard0
            .iter()
            .map(|r| r["run"].as_u64().unwrap())
            .collect::<Vec<_>>(),
        [0, 2]
    );
    let m = shoal(&[
        "batch".as_ref(),
        "merge".as_ref(),
        s1.as_os_str(),
        s0.as_os_str(),
        "--out".as_ref(),
        merged.as_os_str(),
    ]);
    ok(&m);

    let reference = runs(&one);
    assert_eq!(reference.len(), 4);
    for (i, r) in reference.iter().enumerate() {
        assert_eq!(r["run"], i as u64);
        assert_eq!(r["seed"], 1 + i as u64, "base seed = the world's seed 1");
    }
    assert_eq!(runs(&two), reference, "one thread vs two");
    assert_eq!(runs(&merged), reference, "whole batch vs two shards merged");
    // The variations act: no two runs end with the same lateral error.
    let mut lateral: Vec<f64> = reference
        .iter()
        .map(|r| r["metrics"]["lateral_error_at_mouth_m"].as_f64().unwrap())
        .collect();
    lateral.sort_by(f64::total_cmp);
    // Each record says what was drawn, inside the table's ranges.
    for r in &reference {
        let v = &r["varied"];
        assert!(v["remus.yaw_deg"].as_f64().unwrap().abs() <= 3.0, "{v}");
        assert!(v["remus.east_m"].as_f64().unwrap().abs() <= 0.2, "{v}");
        assert!(
            (0.0..=0.1).contains(&v["current.speed_mps"].as_f64().unwrap()),
            "{v}"
        );
        assert!(v.get("remus.roll_deg").is_none(), "roll is not varied: {v}");
    }
    assert_ne!(reference[0]["varied"], reference[1]["varied"]);
    assert!(lateral.windows(2).all(|w| w[0] < w[1]), "{lateral:?}");

    let a = json(&one.join("aggregate.json"));
    let b = json(&merged.join("aggregate.json"));
    for key in [
        "runs",
        "successes",
        "errors",
        "success_rate",
        "success_rate_ci95",
        "metrics",
    ] {
        assert_eq!(a[key], b[key], "{key}");
    }
    let successes = reference.iter().filter(|r| r["success"] == true).count();
    assert_eq!(a["runs"], 4);
    assert_eq!(a["successes"], successes as u64);
    let ci = a["success_rate_ci95"].as_array().unwrap();
    let rate = successes as f64 / 4.0;
    assert!(ci[0].as_f64().unwrap() <= rate && rate <= ci[1].as_f64().unwrap());
    assert!(
        ci[1].as_f64().unwrap() - ci[0].as_f64().unwrap() > 0.3,
        "4 runs say little"
    );
    let lat = &a["metrics"]["lateral_error_at_mouth_m"];
    assert_eq!(lat["count"], 4);
    assert_eq!(lat["min"].as_f64().unwrap(), lateral[0]);
    assert_eq!(lat["max"].as_f64().unwrap(), lateral[3]);
    let median = f64::midpoint(lateral[1], lateral[2]);
    assert!((lat["p50"].as_f64().unwrap() - median).abs() < 1e-15);
    assert_eq!(json(&merged.join("batch.json"))["shard"], "merged");
    let png = std::fs::read(merged.join("batch.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
    let svg = std::fs::read_to_string(merged.join("batch.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("lateral_error_at_mouth_m"));

    // Run 2 is `shoal run --seed 3 --randomize`.
    let single = dir.join("single");
    let o = shoal(&[
        "run".as_ref(),
        world.as_os_str(),
        "--seed".as_ref(),
        "3".as_ref(),
        "--randomize".as_ref(),
        "--out".as_ref(),
        single.as_os_str(),
    ]);
    let code = o.status.code();
    assert!(code == Some(0) || code == Some(1), "{o:?}");
    let s = json(&single.join("summary.json"));
    assert_eq!(s["metrics"], reference[2]["metrics"]);
    assert_eq!(s["success"], reference[2]["success"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Write a fake shard directory: a manifest and the given runs (seed = 1 + run).
fn fake_shard(dir: &Path, hash: &str, runs: &[u64]) {
    std::fs::create_dir_all(dir).unwrap();
    let manifest = serde_json::json!({
        "world": "w.toml", "world_hash": hash, "base_seed": 1, "runs": 4, "shard": "x/2",
        "shoal_version": "0.1.0",
    });
    std::fs::write(dir.join("batch.json"), manifest.to_string()).unwrap();
    let mut text = String::new();
    for r in runs {
        let line = serde_json::json!({
            "run": r, "seed": 1 + r, "success": r % 2 == 0, "reason": "", "error": null,
            "metrics": { "x_m": *r as f64 }, "simulated_s": 1.0, "wall_s": 0.5,
        });
        writeln!(text, "{line}").unwrap();
    }
    std::fs::write(dir.join("runs.jsonl"), text).unwrap();
}

fn merge(dirs: &[&Path], out: &Path) -> Output {
    let mut a: Vec<&std::ffi::OsStr> = vec!["batch".as_ref(), "merge".as_ref()];
    a.extend(dirs.iter().map(|d| d.as_os_str()));
    a.push("--out".as_ref());
    a.push(out.as_os_str());
    shoal(&a)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `merge` refuses a run present in two directories and directories of different batches (exit
/// 2, one line naming both files); a merge with runs missing still writes the aggregate, lists
/// them, and exits 1.
#[test]
fn merge_refuses_duplicates_and_other_batches() {
    let dir = temp("merge");
    let (a, b, c, d) = (dir.join("a"), dir.join("b"), dir.join("c"), dir.join("d"));
    fake_shard(&a, "00000000000000aa", &[0, 2]);
    fake_shard(&b, "00000000000000aa", &[1, 2]);
    fake_shard(&c, "00000000000000bb", &[1, 3]);
    fake_shard(&d, "00000000000000aa", &[1, 3]);
    let out = dir.join("out");

    let o = merge(&[&a, &b], &out);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("run 2 is in both") && e.contains("a/runs.jsonl") && e.contains("b/runs.jsonl"),
        "{e}"
    );
    assert_eq!(e.trim().lines().count(), 1, "{e}");

    let o = merge(&[&a, &c], &out);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("not shards of one batch") && e.contains("world or vehicle files differ"),
        "{e}"
    );

    let o = merge(&[&a, &a], &out);
    assert_eq!(o.status.code(), Some(2), "the same directory twice");

    let o = merge(&[&d], &out);
    assert_eq!(o.status.code(), Some(1), "runs 0 and 2 are missing");
    let agg = json(&out.join("aggregate.json"));
    assert_eq!(agg["missing_runs"], serde_json::json!([0, 2]));
    assert_eq!(agg["runs"], 2);
    assert_eq!(agg["successes"], 0);

    let o = merge(&[&a, &d], &out);
    assert!(o.status.success(), "{}", stderr(&o));
    let agg = json(&out.join("aggregate.json"));
    assert_eq!(agg["runs"], 4);
    assert_eq!(agg["successes"], 2);
    assert_eq!(agg["metrics"]["x_m"]["p50"], 1.5);
    let lines = std::fs::read_to_string(out.join("runs.jsonl")).unwrap();
    let order: Vec<u64> = lines
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["run"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert_eq!(order, [0, 1, 2, 3]);

    // A record whose seed is not base_seed + run does not belong to the batch.
    std::fs::write(
        d.join("runs.jsonl"),
        std::fs::read_to_string(d.join("runs.jsonl"))
            .unwrap()
            .replace("\"seed\":2", "\"seed\":9"),
    )
    .unwrap();
    let o = merge(&[&d], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("has seed 9"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Bad input exits 2 with one line that says what to fix: a shard index out of range, a
/// `[monte_carlo]` table naming no vehicle (file, line and key), an open-loop world.
#[test]
fn bad_input_is_refused() {
    let dir = temp("bad");
    let world = short_world(&dir, MONTE_CARLO);
    let out = dir.join("out");
    let o = batch(&world, &out, &["--shard", "2/2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("out of range for 2 shards (0-based"),
        "{}",
        stderr(&o)
    );

    let bad = short_world(
        &dir,
        "\n[monte_carlo]\n[[monte_carlo.vehicles]]\nname = \"alvin\"\n",
    );
    let o = batch(&bad, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    let line = std::fs::read_to_string(&bad)
        .unwrap()
        .lines()
        .position(|l| l == "name = \"alvin\"")
        .unwrap()
        + 1;
    assert!(
        e.contains(&format!("short_docking.toml:{line}: `monte_carlo.vehicles[0].name`: no vehicle is called `alvin`")),
        "{e}"
    );
    assert_eq!(e.trim().lines().count(), 1, "{e}");

    let open_loop = root().join("worlds/validation/remus100_surge.toml");
    let o = batch(&open_loop, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("closed-loop worlds"), "{}", stderr(&o));
    assert!(
        !out.join("runs.jsonl").exists(),
        "nothing is written for bad input"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
