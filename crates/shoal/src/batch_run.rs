//! The pieces of `shoal batch` that run and store runs: one Monte Carlo run
//! ([`run_one`]: `World::randomized`, `Sim::new`, steps until finished, `Sim::summary`), its
//! line of `runs.jsonl` ([`RunRecord`]), the batch's identity in `batch.json` ([`Manifest`]) and
//! the shard arithmetic ([`Shard`]).

use std::collections::BTreeMap;
use std::io::{BufRead as _, Write as _};
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use anyhow::Context as _;
use serde::{Deserialize, Serialize};
use shoal_sim::{NullRecorder, Recorder, RunSummary, Sim};
use shoal_world::world::World;

/// One line of `runs.jsonl`. Every field but `wall_s` is a function of the world file and the
/// seed alone (the same bytes at any thread count, on any shard).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRecord {
    /// Index in the batch, 0-based.
    pub run: u64,
    /// `base_seed + run` (wrapping).
    pub seed: u64,
    /// The run met the world's goal.
    pub success: bool,
    /// Why, in words (`RunSummary::reason`).
    pub reason: String,
    /// The simulation error that stopped the run early, if any.
    pub error: Option<String>,
    /// The named headline figures (`RunSummary::metrics`; non-finite values are left out).
    pub metrics: BTreeMap<String, f64>,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// What `[monte_carlo]` drew for this run, by name (`World::randomized_with_draws`): the
    /// inputs to correlate the metrics with.
    #[serde(default)]
    pub varied: BTreeMap<String, f64>,
    /// Wall-clock time of this run, s (the only field that varies between identical runs).
    pub wall_s: f64,
}

/// `DIR/batch.json`: what a batch directory holds, so that `shoal batch merge` can refuse shards
/// of different batches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The world file as given on the command line.
    pub world: String,
    /// FNV-1a 64 of the world file's and its vehicle files' bytes, hex.
    pub world_hash: String,
    pub base_seed: u64,
    /// Runs in the whole batch (all shards).
    pub runs: u64,
    /// `"I/N"` for a shard, `"all"` for a whole batch, `"merged"` for a merge.
    pub shard: String,
    /// For a merge: the directories merged, in the order given.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sources: Vec<String>,
    /// The shoal version that wrote the directory.
    pub shoal_version: String,
}

pub const MANIFEST: &str = "batch.json";
pub const RUNS: &str = "runs.jsonl";

/// A slice of a batch: run `i` belongs to shard `index` of `count` when `i % count == index`.
/// 0-based, as `$SLURM_ARRAY_TASK_ID` (with `--array=0-15`) and `$JOB_COMPLETION_INDEX` are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// The whole batch.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// The run indices of this shard among `runs`.
    pub fn runs(self, runs: u64) -> impl Iterator<Item = u64> {
        (self.index..runs).step_by(self.count as usize)
    }

    /// `"I/N"`, or `"all"` for the whole batch.
    #[must_use]
    pub fn label(self) -> String {
        if self == Self::ALL {
            "all".into()
        } else {
            format!("{}/{}", self.index, self.count)
        }
    }
}

/// clap's parser for `--shard I/N`.
pub fn parse_shard(s: &str) -> Result<Shard, String> {
    let usage = "give I/N with 0 ≤ I < N, e.g. 3/16 (I is 0-based, as $SLURM_ARRAY_TASK_ID \
                 with --array=0-15 or $JOB_COMPLETION_INDEX)";
    let Some((i, n)) = s.split_once('/') else {
        return Err(format!("`{s}` is not I/N; {usage}"));
    };
    let parse = |x: &str| x.trim().parse::<u64>();
    let (Ok(index), Ok(count)) = (parse(i), parse(n)) else {
        return Err(format!("`{s}` is not two whole numbers; {usage}"));
    };
    if count == 0 {
        return Err(format!("`{s}`: there must be at least one shard; {usage}"));
    }
    if index >= count {
        return Err(format!(
            "`{s}`: shard index {index} is out of range for {count} shards (0-based: 0..={}); {usage}",
            count - 1
        ));
    }
    Ok(Shard { index, count })
}

/// FNV-1a, 64 bit, over the world file and its vehicle files in order: a short content
/// fingerprint (not a cryptographic hash; written here because it is eight lines).
pub fn world_hash(world: &World) -> anyhow::Result<String> {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut files: Vec<PathBuf> = vec![world.path.clone()];
    files.extend(world.vehicles.iter().map(|v| v.file.clone()));
    for f in files {
        let bytes = std::fs::read(&f).with_context(|| format!("{}: cannot read", f.display()))?;
        for b in bytes.iter().chain(&[0xff]) {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    Ok(format!("{h:016x}"))
}

/// Run one Monte Carlo run of `world` with `seed` to its end. A failure to start, a step error,
/// a failure to summarise or a panic inside the simulation becomes a failed record carrying the
/// error; the batch goes on. `progress(steps)` is called as steps are done (with the remainder
/// at the end, so the calls add up to the planned steps even when the run stops early).
pub fn run_one(
    world: &World,
    run: u64,
    seed: u64,
    planned_steps: u64,
    progress: &(dyn Fn(u64) + Sync),
) -> RunRecord {
    run_one_with(world, run, seed, planned_steps, progress, &mut NullRecorder)
}

/// [`run_one`] reporting to `recorder` (tests use one that fails).
pub fn run_one_with(
    world: &World,
    run: u64,
    seed: u64,
    planned_steps: u64,
    progress: &(dyn Fn(u64) + Sync),
    recorder: &mut dyn Recorder,
) -> RunRecord {
    let started = Instant::now();
    let (randomized, varied) = world.randomized_with_draws(seed);
    let failed = |error: String, simulated_s: f64| RunRecord {
        run,
        seed,
        success: false,
        reason: format!("stopped: {error}"),
        error: Some(error),
        metrics: BTreeMap::new(),
        simulated_s,
        varied: varied.clone(),
        wall_s: started.elapsed().as_secs_f64(),
    };
    let reported = AtomicU64::new(0);
    let report = |n: u64| {
        reported.fetch_add(n, Ordering::Relaxed);
        progress(n);
    };
    let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| {
        simulate(&randomized, &report, recorder)
    }));
    progress(planned_steps.saturating_sub(reported.load(Ordering::Relaxed)));
    match outcome {
        Ok(Ok(s)) => RunRecord {
            run,
            seed,
            success: s.success,
            reason: s.reason(),
            error: s.error.clone(),
            metrics: s
                .metrics
                .into_iter()
                .filter(|(_, v)| v.is_finite())
                .collect(),
            simulated_s: s.simulated_s,
            varied: varied.clone(),
            wall_s: started.elapsed().as_secs_f64(),
        },
        Ok(Err((error, t))) => failed(error, t),
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(ToString::to_string)
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            failed(
                format!("the simulation panicked (a bug in shoal; please report it): {message}"),
                0.0,
            )
        }
    }
}

/// The run itself: its summary, or why it could not give one and when.
fn simulate(
    world: &World,
    progress: &dyn Fn(u64),
    recorder: &mut dyn Recorder,
) -> Result<RunSummary, (String, f64)> {
    const REPORT_EVERY: u64 = 25;
    let mut sim = Sim::new(world).map_err(|e| (format!("cannot start the run: {e}"), 0.0))?;
    let mut error = None;
    let mut reported = 0;
    while !sim.finished() {
        if let Err(e) = sim.step(recorder) {
            error = Some(format!("at t = {:.2} s: {e}", sim.time()));
            break;
        }
        let (step, _) = sim.progress();
        if step >= reported + REPORT_EVERY {
            progress(step - reported);
            reported = step;
        }
    }
    progress(sim.progress().0 - reported);
    sim.summary(error)
        .map_err(|e| (format!("cannot summarise the run: {e}"), sim.time()))
}

/// Write one record as a JSON line.
pub fn write_record(out: &mut impl std::io::Write, r: &RunRecord) -> anyhow::Result<()> {
    serde_json::to_writer(&mut *out, r)?;
    out.write_all(b"\n")?;
    Ok(())
}

/// Write all records, in the order given, to `path` (through a temporary file renamed over it,
/// so a reader never sees half a file).
pub fn write_runs(path: &Path, records: &[RunRecord]) -> anyhow::Result<()> {
    let tmp = path.with_extension("jsonl.tmp");
    let file = std::fs::File::create(&tmp)
        .with_context(|| format!("{}: cannot create the file", tmp.display()))?;
    let mut w = std::io::BufWriter::new(file);
    for r in records {
        write_record(&mut w, r).with_context(|| tmp.display().to_string())?;
    }
    w.flush().with_context(|| tmp.display().to_string())?;
    drop(w);
    std::fs::rename(&tmp, path)
        .with_context(|| format!("{}: cannot replace the file", path.display()))?;
    Ok(())
}

/// Read `runs.jsonl`: every line a [`RunRecord`], errors located by line. A last line cut short
/// (a batch killed while writing) is skipped with a warning.
pub fn read_runs(path: &Path) -> anyhow::Result<Vec<RunRecord>> {
    let file = std::fs::File::open(path)
        .with_context(|| format!("{}: cannot read the file", path.display()))?;
    let lines: Vec<String> = std::io::BufReader::new(file)
        .lines()
        .collect::<Result<_, _>>()
        .with_context(|| format!("{}: cannot read the file", path.display()))?;
    let mut out = Vec::with_capacity(lines.len());
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<RunRecord>(line) {
            Ok(r) => out.push(r),
            Err(e) if i + 1 == lines.len() && e.is_eof() => {
                eprintln!(
                    "shoal: warning: {}:{}: the last line is cut short (a killed batch?); skipped",
                    path.display(),
                    i + 1
                );
            }
            Err(e) => anyhow::bail!(
                "{}:{}: not a run record ({e}); the file must hold the JSON lines `shoal batch` writes",
                path.display(),
                i + 1
            ),
        }
    }
    Ok(out)
}

/// Read `DIR/batch.json`.
pub fn read_manifest(dir: &Path) -> anyhow::Result<Manifest> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{}: cannot read the file; is {} the --out directory of a `shoal batch`?",
            path.display(),
            dir.display()
        )
    })?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a batch manifest", path.display()))
}

/// Write `DIR/batch.json`.
pub fn write_manifest(dir: &Path, m: &Manifest) -> anyhow::Result<()> {
    let path = dir.join(MANIFEST);
    let text = serde_json::to_string_pretty(m)?;
    std::fs::write(&path, text + "\n")
        .with_context(|| format!("{}: cannot write the file", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_sim::RecorderError;

    #[test]
    fn shards_partition_the_runs() {
        let mut all: Vec<u64> = Vec::new();
        for i in 0..4 {
            let s = parse_shard(&format!("{i}/4")).unwrap();
            all.extend(s.runs(10));
        }
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        assert_eq!(
            parse_shard("1/4").unwrap().runs(10).collect::<Vec<_>>(),
            [1, 5, 9]
        );
        assert_eq!(Shard::ALL.runs(3).collect::<Vec<_>>(), [0, 1, 2]);
        assert_eq!(
            parse_shard("3/2").unwrap_err().split(';').next().unwrap(),
            "`3/2`: shard index 3 is out of range for 2 shards (0-based: 0..=1)"
        );
        assert!(parse_shard("1/0").is_err());
        assert!(parse_shard("2").is_err());
        assert!(parse_shard("a/2").is_err());
        assert!(parse_shard("-1/2").is_err());
    }

    #[test]
    fn records_round_trip_and_a_cut_line_is_skipped() {
        let dir = std::env::temp_dir().join(format!("shoal_batch_rec_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut metrics = BTreeMap::new();
        metrics.insert("x".into(), 0.1 + 0.2);
        let r = RunRecord {
            run: 3,
            seed: 4,
            success: true,
            reason: "ok".into(),
            error: None,
            metrics,
            simulated_s: 1.5,
            varied: BTreeMap::new(),
            wall_s: 0.25,
        };
        let path = dir.join(RUNS);
        write_runs(&path, &[r.clone(), r.clone()]).unwrap();
        assert_eq!(read_runs(&path).unwrap(), vec![r.clone(), r.clone()]);
        let mut text = std::fs::read_to_string(&path).unwrap();
        text.push_str("{\"run\": 5, \"se");
        std::fs::write(&path, text).unwrap();
        assert_eq!(read_runs(&path).unwrap().len(), 2);
        std::fs::write(&path, "{\"run\": 1}\n{}\n").unwrap();
        let err = read_runs(&path).unwrap_err().to_string();
        assert!(err.contains("runs.jsonl:1: not a run record"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Refuses (or panics on) camera frame number `fail_at`, counting from 0.
    struct Failing {
        frames: usize,
        fail_at: usize,
        panic: bool,
    }

    impl Recorder for Failing {
        fn scene(&mut self, _: &shoal_sim::SceneDescription) -> Result<(), RecorderError> {
            Ok(())
        }
        fn vehicles(
            &mut self,
            _: f64,
            _: &[shoal_sim::VehicleSample<'_>],
        ) -> Result<(), RecorderError> {
            Ok(())
        }
        fn camera(&mut self, _: f64, _: &shoal_sim::CameraSample<'_>) -> Result<(), RecorderError> {
            if self.frames == self.fail_at {
                assert!(!self.panic, "recorder panics on purpose (test)");
                return Err(RecorderError::Backend {
                    message: "refused on purpose (test)".into(),
                });
            }
            self.frames += 1;
            Ok(())
        }
        fn scalar(&mut self, _: f64, _: &str, _: f64) -> Result<(), RecorderError> {
            Ok(())
        }
        fn event(
            &mut self,
            _: f64,
            _: &str,
            _: shoal_sim::EventKind,
            _: &str,
        ) -> Result<(), RecorderError> {
            Ok(())
        }
        fn flush(&mut self) -> Result<(), RecorderError> {
            Ok(())
        }
    }

    /// A step error and a panic inside a run each become a failed record with the error in
    /// words (the batch goes on), and the progress calls still add up to the planned steps.
    #[test]
    fn a_failing_run_becomes_a_failed_record() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let world = shoal_world::world::load_world(&root.join("worlds/docking.toml")).unwrap();
        let planned = 4000;
        for panic in [false, true] {
            let done = AtomicU64::new(0);
            let progress = |n: u64| {
                done.fetch_add(n, Ordering::Relaxed);
            };
            let mut recorder = Failing {
                frames: 0,
                fail_at: 2,
                panic,
            };
            let r = run_one_with(&world, 7, 8, planned, &progress, &mut recorder);
            assert_eq!((r.run, r.seed, r.success), (7, 8, false));
            let error = r.error.clone().unwrap();
            assert!(r.reason.starts_with("stopped: "), "{}", r.reason);
            if panic {
                assert!(
                    error.contains("panicked") && error.contains("on purpose (test)"),
                    "{error}"
                );
            } else {
                assert!(error.contains("refused on purpose (test)"), "{error}");
                assert!(error.starts_with("at t = 0.2"), "{error}");
                assert!((0.19..0.22).contains(&r.simulated_s), "{}", r.simulated_s);
            }
            assert_eq!(done.load(Ordering::Relaxed), planned);
        }
    }
}
