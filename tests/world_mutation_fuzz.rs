//! Mutation fuzz of the shipped files: every world (`worlds/*.toml`, `worlds/validation/`),
//! vehicle file and frame file, with one or two of its numbers replaced by 0, a negative, a huge
//! value, NaN, infinity or a value of the wrong type (seeded, a fixed number of mutants per file).
//! Each mutant is parsed and validated; it must give `Ok` or a one-line error located in the file
//! (`file:line: …`), never a panic, and within its time. The first closed-loop worlds that still
//! validate are also built into a `Sim` and stepped a few times: no panic, no hang (an error is a
//! fine answer there). The seed and the counts are fixed, so a failure names a reproducible
//! mutant.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use rand::{RngExt, SeedableRng, rngs::Xoshiro256PlusPlus};
use shoal_sim::{NullRecorder, Sim};
use shoal_world::SourceFile;
use shoal_world::frame::parse_frame;
use shoal_world::vehicle::parse_vehicle;
use shoal_world::world::parse_world;

/// Mutants per file (14 files).
const MUTANTS_PER_FILE: usize = 30;
/// Closed-loop mutants that validate and are then simulated, per world file.
const SIMULATED_PER_WORLD: usize = 2;
/// Physics steps of each simulated mutant.
const SIM_STEPS: u64 = 3;
const PARSE_TIMEOUT: Duration = Duration::from_secs(20);
const SIM_TIMEOUT: Duration = Duration::from_mins(1);

/// What a number may be replaced by.
const REPLACEMENTS: &[&str] = &[
    "0",
    "0.0",
    "-0.0",
    "-1",
    "-1.0e3",
    "1e-300",
    "1e300",
    "-1e300",
    "1e19",
    "18446744073709551615",
    "4000000000",
    "1000000000000",
    "65",
    "nan",
    "inf",
    "-inf",
    "\"x\"",
    "true",
    "[1.0]",
    "{}",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    World,
    Vehicle,
    Frame,
}

fn files() -> Vec<(PathBuf, Kind)> {
    let mut out = Vec::new();
    for (dir, kind) in [
        ("worlds", Kind::World),
        ("worlds/validation", Kind::World),
        ("worlds/vehicles", Kind::Vehicle),
        ("examples/frames", Kind::Frame),
        ("examples/frames/turbid", Kind::Frame),
    ] {
        let mut paths: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        paths.sort();
        out.extend(paths.into_iter().map(|p| (p, kind)));
    }
    out
}

/// Byte ranges of the numbers in a TOML text (values only: not in strings, comments or keys).
fn number_spans(text: &str) -> Vec<Range<usize>> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let mut in_string = false;
    while i < b.len() {
        let c = b[i];
        if in_string {
            if c == b'\\' {
                i += 2;
                continue;
            }
            if c == b'"' {
                in_string = false;
            }
            i += 1;
            continue;
        }
        let signed_digit = (c == b'-' || c == b'+') && b.get(i + 1).is_some_and(u8::is_ascii_digit);
        if c == b'"' {
            in_string = true;
            i += 1;
        } else if c == b'#' {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if (c.is_ascii_digit() || signed_digit) && starts_value(b, i) {
            let start = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_alphanumeric() || matches!(b[i], b'.' | b'_' | b'+' | b'-'))
            {
                i += 1;
            }
            out.push(start..i);
        } else {
            i += 1;
        }
    }
    out
}

/// Whether the previous non-blank character makes position `i` the start of a value.
fn starts_value(b: &[u8], i: usize) -> bool {
    b[..i]
        .iter()
        .rev()
        .find(|c| !c.is_ascii_whitespace())
        .is_some_and(|c| matches!(c, b'=' | b'[' | b',' | b'{'))
}

/// One mutant: `text` with one or two numbers replaced; a description for failure messages.
fn mutate(text: &str, spans: &[Range<usize>], rng: &mut Xoshiro256PlusPlus) -> (String, String) {
    let n = if rng.random::<f64>() < 0.7 { 1 } else { 2 };
    let mut chosen: Vec<(Range<usize>, &str)> = (0..n)
        .map(|_| {
            let s = spans[rng.random_range(0..spans.len())].clone();
            let r = REPLACEMENTS[rng.random_range(0..REPLACEMENTS.len())];
            (s, r)
        })
        .collect();
    chosen.sort_by_key(|(s, _)| std::cmp::Reverse(s.start));
    chosen.dedup_by_key(|(s, _)| s.start);
    let mut out = text.to_string();
    let mut what = Vec::new();
    for (s, r) in &chosen {
        let line = text[..s.start].matches('\n').count() + 1;
        what.push(format!("line {line}: `{}` → `{r}`", &text[s.clone()]));
        out.replace_range(s.clone(), r);
    }
    (out, what.join(", "))
}

/// Run `f` on a thread; its result, or a failure if it panics or outlives `timeout`.
fn bounded<T: Send + 'static>(
    timeout: Duration,
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let _ = tx.send(r);
    });
    match rx.recv_timeout(timeout) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(p)) => Err(format!(
            "panicked: {}",
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_string()))
                .unwrap_or_default()
        )),
        Err(_) => Err(format!("still running after {timeout:?}")),
    }
}

/// Parse and validate; `Ok(Some(world))` for a world that validates.
fn check(
    kind: Kind,
    path: &Path,
    text: String,
) -> Result<Option<shoal_world::world::World>, String> {
    let src = SourceFile::from_text(path, text);
    match kind {
        Kind::World => parse_world(&src).map(Some),
        Kind::Vehicle => parse_vehicle(&src).map(|_| None),
        Kind::Frame => parse_frame(&src).map(|_| None),
    }
    .map_err(|e| e.to_string())
}

/// A located one-line error: `PATH:LINE: …`.
fn located(path: &Path, err: &str) -> bool {
    let prefix = format!("{}:", path.display());
    !err.contains('\n')
        && err.strip_prefix(&prefix).is_some_and(|rest| {
            rest.split(':')
                .next()
                .is_some_and(|l| !l.is_empty() && l.bytes().all(|c| c.is_ascii_digit()))
        })
}

#[test]
fn mutated_files_give_ok_or_a_located_error() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x5eed_f022);
    let (mut total, mut ok, mut refused, mut simulated, mut sim_errors) = (0, 0, 0, 0, 0);
    let mut failures = Vec::new();
    for (path, kind) in files() {
        let text = std::fs::read_to_string(&path).unwrap();
        let spans = number_spans(&text);
        assert!(spans.len() > 5, "{}: no numbers found", path.display());
        let mut simulated_here = 0;
        for _ in 0..MUTANTS_PER_FILE {
            total += 1;
            let (mutant, what) = mutate(&text, &spans, &mut rng);
            let p = path.clone();
            let name = format!("{} ({what})", path.display());
            match bounded(PARSE_TIMEOUT, move || check(kind, &p, mutant)) {
                Err(e) => failures.push(format!("{name}: {e}")),
                Ok(Err(e)) if located(&path, &e) => refused += 1,
                Ok(Err(e)) => failures.push(format!("{name}: not a located one-line error: {e}")),
                Ok(Ok(world)) => {
                    ok += 1;
                    let Some(world) = world else { continue };
                    if !world.closed_loop() || simulated_here >= SIMULATED_PER_WORLD {
                        continue;
                    }
                    simulated_here += 1;
                    simulated += 1;
                    let r = bounded(SIM_TIMEOUT, move || -> Result<(), String> {
                        let mut sim = Sim::new(&world).map_err(|e| e.to_string())?;
                        let mut rec = NullRecorder;
                        for _ in 0..SIM_STEPS {
                            if sim.finished() {
                                break;
                            }
                            sim.step(&mut rec).map_err(|e| e.to_string())?;
                        }
                        Ok(())
                    });
                    match r {
                        Err(e) => failures.push(format!("{name}: simulation {e}")),
                        Ok(Err(e)) => {
                            sim_errors += 1;
                            eprintln!("{name}: simulation refused: {e}");
                        }
                        Ok(Ok(())) => {}
                    }
                }
            }
        }
    }
    eprintln!(
        "{total} mutants: {ok} valid, {refused} refused with a located error, {simulated} simulated ({sim_errors} of them stopped with an error)"
    );
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert!(
        refused > total / 4 && ok > total / 20,
        "the mutations are not biting: {ok} valid, {refused} refused"
    );
    assert!(simulated > 0);
}

#[test]
fn number_spans_find_values_only() {
    let t = "a = 1.5 # 2\nb = [3, -4e2]\nname = \"x9\"\n[[t1]]\nc = { d = 5 }\n";
    let found: Vec<&str> = number_spans(t).into_iter().map(|r| &t[r]).collect();
    assert_eq!(found, ["1.5", "3", "-4e2", "5"]);
}
