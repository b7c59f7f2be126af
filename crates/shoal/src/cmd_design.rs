//! `shoal design SPEC.toml --out DIR`: search vector-light patterns and wavelengths for a water, a
//! camera and a range envelope (`shoal_design`), and write what a team fitting lights needs:
//! `designs.csv` (every candidate with its predicted figures, the verified ones with their Monte
//! Carlo figures), `best.toml` (a `[lights]` block for a world file and a `[pattern]` block for a
//! frame file), `summary.json`, and two plots (PNG and SVG): the errors against range of the best
//! designs and the paper's pattern, and the predicted objective over θ for each wavelength.
//! docs/design-spec.md describes the spec and the outputs.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use plotters::style::RGBColor;
use serde_json::{Value, json};
use shoal_design::search::Verified;
use shoal_design::{Candidate, DesignReport, DesignSpec, ObjectiveKind, Prediction, Progress};

use crate::cmd_sweep::sweep_plot::{Bound, Panel, Series};

/// Arguments of `shoal design`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The design spec (TOML): water, camera, sensor, carrier, envelope, objective, search.
    #[arg(value_name = "SPEC.toml")]
    pub spec: PathBuf,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// No progress bar (it is shown only on a terminal anyway).
    #[arg(long)]
    pub quiet: bool,
}

/// Matplotlib's tab10 without its red (the paper's colour here).
const COLOURS: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
const PAPER: RGBColor = RGBColor(214, 39, 40);

fn name_of(c: &Candidate) -> String {
    if c.is_paper() {
        "paper".to_string()
    } else {
        format!("#{}", c.id)
    }
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v}")).unwrap_or_default()
}

/// The envelope's distinct ranges, ascending.
fn distinct_ranges(spec: &DesignSpec) -> Vec<f64> {
    let mut r: Vec<f64> = spec.envelope.points.iter().map(|p| p.range_m).collect();
    r.sort_by(f64::total_cmp);
    r.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    r
}

/// The worst (largest) value per distinct range, `None` where any point of that range has none.
fn worst_per_range(
    spec: &DesignSpec,
    values: impl Iterator<Item = Option<f64>>,
) -> Vec<(f64, Option<f64>)> {
    let mut out: Vec<(f64, Option<f64>)> = Vec::new();
    for (p, v) in spec.envelope.points.iter().zip(values) {
        match out.iter_mut().find(|(r, _)| (r - p.range_m).abs() < 1e-9) {
            Some((_, w)) => {
                *w = match (*w, v) {
                    (Some(a), Some(b)) => Some(a.max(b)),
                    _ => None,
                };
            }
            None => out.push((p.range_m, v)),
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

fn candidate_json(c: &Candidate, spec: &DesignSpec) -> Value {
    let lasers: Vec<Value> = c
        .layout
        .lasers()
        .iter()
        .zip(&c.powers_w)
        .map(|((o, d), p)| json!({"origin": [o.x, o.y, o.z], "direction": [d.x, d.y, d.z], "power_w": p}))
        .collect();
    json!({
        "id": if c.is_paper() { Value::Null } else { json!(c.id) },
        "wavelength_nm": c.wavelength_nm,
        "theta_deg": c.layout.theta_deg,
        "outlets": {
            "half_x_m": c.layout.half_x_m,
            "half_y_m": c.layout.half_y_m,
            "tilt_deg": c.layout.tilt_deg,
        },
        "power_split": c.power_split,
        "total_power_w": c.total_power_w(),
        "divergence_mrad": c.divergence_mrad,
        "attenuation_per_m": spec.water.coefficients(c.wavelength_nm).attenuation_per_m,
        "lasers": lasers,
    })
}

fn verified_json(v: &Verified, spec: &DesignSpec) -> Value {
    let points: Vec<Value> = spec
        .envelope
        .points
        .iter()
        .zip(&v.prediction.points)
        .zip(&v.verification.points)
        .map(|((e, p), m)| {
            json!({
                "range_m": e.range_m,
                "bearing_deg": e.bearing_deg,
                "attitude_deg": e.attitude_deg,
                "predicted_p95_translation_pct": p.score.p95_translation_pct,
                "predicted_p95_rotation_deg": p.score.p95_rotation_deg,
                "measured_p95_translation_pct": m.score.p95_translation_pct,
                "measured_p95_rotation_deg": m.score.p95_rotation_deg,
                "measured_availability": m.score.availability,
            })
        })
        .collect();
    let mut out = candidate_json(&v.candidate, spec);
    if let Some(map) = out.as_object_mut() {
        map.insert("objective".into(), json!(v.verification.objective));
        map.insert("predicted_objective".into(), json!(v.prediction.objective));
        map.insert(
            "prediction_over_measurement".into(),
            json!(v.prediction.objective / v.verification.objective),
        );
        map.insert("points".into(), json!(points));
    }
    out
}

fn write_csv(path: &Path, spec: &DesignSpec, r: &DesignReport) -> anyhow::Result<()> {
    let mut s = String::from(
        "id,rank,wavelength_nm,theta_deg,half_x_m,half_y_m,tilt_deg,power_split,total_power_w,predicted_objective,predicted_availability,measured_objective",
    );
    for range in distinct_ranges(spec) {
        let _ = write!(
            s,
            ",predicted_p95_translation_pct_{range}m,predicted_p95_rotation_deg_{range}m"
        );
    }
    s.push('\n');
    let mut rank = vec![0; r.candidates.len()];
    for (k, &i) in r.ranking.iter().enumerate() {
        rank[i] = k + 1;
    }
    let row =
        |s: &mut String, c: &Candidate, p: &Prediction, rank: String, measured: Option<f64>| {
            let avail = p.points.iter().map(|q| q.score.availability).sum::<f64>()
                / p.points.len().max(1) as f64;
            let _ = write!(
                s,
                "{},{rank},{},{},{},{},{},{},{},{},{avail},{}",
                name_of(c),
                c.wavelength_nm,
                c.layout.theta_deg,
                c.layout.half_x_m,
                c.layout.half_y_m,
                c.layout.tilt_deg,
                c.power_split,
                c.total_power_w(),
                p.objective,
                opt(measured)
            );
            let t = worst_per_range(spec, p.points.iter().map(|q| q.score.p95_translation_pct));
            let rot = worst_per_range(spec, p.points.iter().map(|q| q.score.p95_rotation_deg));
            for ((_, a), (_, b)) in t.iter().zip(&rot) {
                let _ = write!(s, ",{},{}", opt(*a), opt(*b));
            }
            s.push('\n');
        };
    row(
        &mut s,
        &r.paper.candidate,
        &r.paper.prediction,
        String::new(),
        Some(r.paper.verification.objective),
    );
    for (i, (c, p)) in r.candidates.iter().zip(&r.predictions).enumerate() {
        let measured = r
            .verified
            .iter()
            .find(|v| v.candidate.id == c.id)
            .map(|v| v.verification.objective);
        row(&mut s, c, p, rank[i].to_string(), measured);
    }
    std::fs::write(path, s).with_context(|| format!("{}: cannot write the file", path.display()))
}

fn best_toml(spec_path: &Path, v: &Verified, spec: &DesignSpec) -> String {
    let c = &v.candidate;
    let mut s = format!(
        "# The best design of `shoal design {}` (measured objective {} = {:.4}).\n\
         # [lights]: paste into a world file as a vehicle's `lights` or a docking station's\n\
         # `[docking_stations.lights]` (set `position` to the pattern's centre on the carrier);\n\
         # [pattern]: the same lasers for a frame file.\n\n",
        spec_path.display(),
        spec.objective.kind.as_str(),
        v.verification.objective
    );
    for (table, extra) in [("lights", "position = [0.0, 0.0, 0.0]\n"), ("pattern", "")] {
        let _ = write!(
            s,
            "[{table}]\nwavelength_nm = {:?}\n{extra}",
            c.wavelength_nm
        );
        for ((o, d), p) in c.layout.lasers().iter().zip(&c.powers_w) {
            let _ = write!(
                s,
                "[[{table}.lasers]]\norigin = [{:?}, {:?}, {:?}]\ndirection = [{:?}, {:?}, {:?}]\npower_w = {p:?}\ndivergence_mrad = {:?}\n",
                o.x, o.y, o.z, d.x, d.y, d.z, c.divergence_mrad
            );
        }
        s.push('\n');
    }
    s
}

fn plots(out: &Path, spec: &DesignSpec, r: &DesignReport) -> anyhow::Result<Vec<PathBuf>> {
    let ranges = distinct_ranges(spec);
    let (lo, hi) = (
        ranges.first().copied().unwrap_or(0.0),
        ranges.last().copied().unwrap_or(0.0),
    );
    let pad = ((hi - lo) * 0.05).max(0.5);
    let mut designs: Vec<(&Verified, RGBColor)> = r
        .verified
        .iter()
        .zip(COLOURS.iter().cycle())
        .map(|(v, c)| (v, *c))
        .collect();
    designs.push((&r.paper, PAPER));
    let mut panels = Vec::new();
    for (what, unit, tol, pick) in [
        (
            "translation",
            "% of range",
            spec.objective.tolerance_translation_pct,
            0,
        ),
        (
            "rotation",
            "degrees",
            spec.objective.tolerance_rotation_deg,
            1,
        ),
    ] {
        let mut series = Vec::new();
        for (v, colour) in &designs {
            let get = |s: &shoal_design::PointScore| {
                if pick == 0 {
                    s.p95_translation_pct
                } else {
                    s.p95_rotation_deg
                }
            };
            let label = format!(
                "{} {} nm θ {}°",
                name_of(&v.candidate),
                v.candidate.wavelength_nm,
                v.candidate.layout.theta_deg
            );
            series.push(Series {
                name: format!("{label} measured"),
                colour: *colour,
                points: worst_per_range(spec, v.verification.points.iter().map(|p| get(&p.score))),
            });
            let light = RGBColor(colour.0 / 2 + 127, colour.1 / 2 + 127, colour.2 / 2 + 127);
            series.push(Series {
                name: format!("{label} predicted"),
                colour: light,
                points: worst_per_range(spec, v.prediction.points.iter().map(|p| get(&p.score))),
            });
        }
        panels.push(Panel {
            title: format!("95th-percentile {what} error (worst over bearings and attitudes)"),
            x_label: "range, m".into(),
            y_label: format!("{what} error, {unit}"),
            x_range: (lo - pad, hi + pad),
            decades: (-4, 2),
            series,
            bounds: vec![Bound {
                value: tol,
                x_from: lo - pad,
                x_to: hi + pad,
                label: format!("tolerance {tol}"),
            }],
        });
    }
    let p1 = out.join("error_vs_range.png");
    crate::cmd_sweep::sweep_plot::render(&panels, 760, 560)?.save(&p1)?;
    // The predicted objective over θ, one series per wavelength (best over the other parameters).
    let mut series = Vec::new();
    let mut thetas: Vec<f64> = r.candidates.iter().map(|c| c.layout.theta_deg).collect();
    thetas.sort_by(f64::total_cmp);
    thetas.dedup();
    for (si, src) in spec.carrier.sources.iter().enumerate() {
        let mut points = Vec::new();
        for &t in &thetas {
            let best = r
                .candidates
                .iter()
                .zip(&r.predictions)
                .filter(|(c, _)| c.source == si && (c.layout.theta_deg - t).abs() < 1e-9)
                .map(|(_, p)| p.objective)
                .reduce(|a, b| if spec.objective.better(a, b) { a } else { b });
            let ok = best.filter(|v| match spec.objective.kind {
                ObjectiveKind::MaxRange => *v > 0.0,
                _ => *v < spec.objective.unavailable_penalty,
            });
            points.push((t, ok));
        }
        series.push(Series {
            name: format!("{} nm", src.wavelength_nm),
            colour: COLOURS[si % COLOURS.len()],
            points,
        });
    }
    let (tmin, tmax) = (
        thetas.first().copied().unwrap_or(0.0),
        thetas.last().copied().unwrap_or(90.0),
    );
    let panel = Panel {
        title: format!(
            "predicted {} over θ, per wavelength (best layout)",
            spec.objective.kind.as_str()
        ),
        x_label: "θ, degrees".into(),
        y_label: spec.objective.kind.as_str().into(),
        x_range: (tmin - 2.0, tmax + 2.0),
        decades: (-3, 3),
        series,
        bounds: Vec::new(),
    };
    let p2 = out.join("objective_theta_wavelength.png");
    crate::cmd_sweep::sweep_plot::render(&[panel], 900, 560)?.save(&p2)?;
    Ok(vec![p1, p2])
}

/// The improvement on the objective over only the envelope points where both designs have a
/// measured 95th percentile (so that the penalty of unanswered points does not drive it).
fn both_answer(spec: &DesignSpec, best: &Verified, paper: &Verified) -> Option<f64> {
    let keep: Vec<usize> = (0..spec.envelope.points.len())
        .filter(|&i| {
            let ok = |v: &Verified| {
                let s = v.verification.points[i].score;
                s.p95_translation_pct.is_some() && s.p95_rotation_deg.is_some()
            };
            ok(best) && ok(paper)
        })
        .collect();
    if keep.is_empty() {
        return None;
    }
    let env = shoal_design::Envelope {
        points: keep.iter().map(|&i| spec.envelope.points[i]).collect(),
    };
    let scores = |v: &Verified| -> Vec<shoal_design::PointScore> {
        keep.iter()
            .map(|&i| v.verification.points[i].score)
            .collect()
    };
    let b = spec.objective.evaluate(&env, &scores(best));
    let p = spec.objective.evaluate(&env, &scores(paper));
    Some(spec.objective.improvement(b, p))
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let spec = shoal_world::design::load_design_spec(&args.spec)?;
    std::fs::create_dir_all(&args.out).with_context(|| {
        format!(
            "{}: cannot create the output directory (give a writable path)",
            args.out.display()
        )
    })?;
    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let bar = indicatif::ProgressBar::new(1);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{msg:12} {bar:40} {pos}/{len} eta {eta}")
        {
            bar.set_style(style);
        }
        bar
    };
    let report = shoal_design::run_design(&spec, &|p| match p {
        Progress::Predicting { done, total } => {
            bar.set_message("predicting");
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
        Progress::Verifying { done, total } => {
            bar.set_message("verifying");
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
    })
    .map_err(|e| anyhow::anyhow!("{}: {e}", args.spec.display()))?;
    bar.finish_and_clear();
    write_csv(&args.out.join("designs.csv"), &spec, &report)?;
    let best = report.best();
    let toml_path = args.out.join("best.toml");
    std::fs::write(&toml_path, best_toml(&args.spec, best, &spec))
        .with_context(|| format!("{}: cannot write the file", toml_path.display()))?;
    let ratios: Vec<Value> = report
        .verified
        .iter()
        .chain(std::iter::once(&report.paper))
        .map(|v| {
            json!({
                "design": name_of(&v.candidate),
                "predicted": v.prediction.objective,
                "measured": v.verification.objective,
                "prediction_over_measurement": v.prediction.objective / v.verification.objective,
            })
        })
        .collect();
    let summary = json!({
        "spec": args.spec.display().to_string(),
        "objective": spec.objective.kind.as_str(),
        "candidates": report.candidates.len(),
        "envelope_points": spec.envelope.points.len(),
        "frames_per_point": spec.search.frames,
        "best": verified_json(best, &spec),
        "paper_pattern": verified_json(&report.paper, &spec),
        "verified": report.verified.iter().map(|v| verified_json(v, &spec)).collect::<Vec<_>>(),
        "best_is_paper": report.best_is_paper(),
        "improvement": report.improvement,
        "improvement_where_both_answer": both_answer(&spec, best, &report.paper),
        "prediction_check": ratios,
    });
    let summary_path = args.out.join("summary.json");
    std::fs::write(
        &summary_path,
        serde_json::to_string_pretty(&summary)? + "\n",
    )
    .with_context(|| format!("{}: cannot write the file", summary_path.display()))?;
    let figures = plots(&args.out, &spec, &report)?;
    let b = &best.candidate;
    if report.best_is_paper() {
        println!(
            "no verified candidate beats the paper's pattern on {} ({:.4} measured); best.toml holds the paper's pattern",
            spec.objective.kind.as_str(),
            report.paper.verification.objective
        );
    }
    println!(
        "best: {} nm, θ = {}°, outlets ±{:.3} × ±{:.3} m, tilt {}°, split {}: {} = {:.4} measured ({:.4} predicted); the paper's pattern {:.4}: {:.2}× better",
        b.wavelength_nm,
        b.layout.theta_deg,
        b.layout.half_x_m,
        b.layout.half_y_m,
        b.layout.tilt_deg,
        b.power_split,
        spec.objective.kind.as_str(),
        best.verification.objective,
        best.prediction.objective,
        report.paper.verification.objective,
        report.improvement
    );
    println!(
        "wrote {}, {}, {} and {}",
        args.out.join("designs.csv").display(),
        toml_path.display(),
        summary_path.display(),
        figures
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(ExitCode::SUCCESS)
}
