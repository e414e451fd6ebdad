//! `freefloat run`: one scenario on the chosen plants. The outputs (report, MCAP log, plots)
//! are written first, as one transaction, and the summary is printed last, so neither an
//! interrupt nor a closed standard output leaves a partial set.

use super::args::RunArgs;
use super::common::{
    commit, install_interrupt, interrupted, load, output_set, print, progress_bar, width, wrap,
    Interrupted,
};
use super::Outcome;
use anyhow::{bail, Context, Result};
use freefloat::analysis::agreement::{shortfall, Cause, Shortfall};
use freefloat::analysis::{analysed_job, PlantAnalysis};
use freefloat::output::files::{write_new, OutputSet};
use freefloat::output::mcap::{write_job_log, DisplayOffsets, LogMeta};
use freefloat::output::plots::{plot_names, write_plots};
use freefloat::output::report::Report;
use freefloat::plant::Role;
use freefloat::run::{Job, Mode, Stop};
use freefloat::scenario::{Scenario, MAX_SUBSTEPS};
use std::fmt::Write as _;
use std::path::PathBuf;

/// `freefloat run`: the scenario read, its outputs staged, the job run and analysed, the
/// outputs written and committed, the notes judged, the summary printed.
pub fn run(args: RunArgs) -> Result<Outcome> {
    let spec = args.scenario.as_deref().unwrap_or("ror");
    let sc = scenario(spec, &args)?;
    let mode = if args.job.replay {
        Mode::Replay
    } else {
        Mode::ClosedLoop
    };
    // Every output is staged before anything runs, so a destination that cannot take its file
    // (an input of the run, a device, a folder, a folder that cannot be made) is refused now.
    install_interrupt();
    let outputs = Outputs::stage(&sc, &args)?;
    let ran = simulate(&sc, &args, mode)?;
    let written = outputs.write(&sc, &args, &ran)?;
    let notes = notes(&sc, spec, &args.overrides.set, &ran);
    if args.json {
        let summary = Summary::of(&sc, mode, &ran, written.files, &notes);
        print(&(serde_json::to_string(&summary)? + "\n"))?;
    } else if !args.quiet {
        print(&table(&sc, &args, &ran, &written, &notes)?)?;
    }
    Ok(Outcome::Success)
}

/// The scenario `spec` with `--set` and `--substeps` applied.
fn scenario(spec: &str, args: &RunArgs) -> Result<Scenario> {
    let mut sc = load(spec, &args.overrides.set)?;
    if let Some(m) = args.substeps {
        if !(1..=MAX_SUBSTEPS).contains(&m) {
            bail!("--substeps {m}: must be 1..={MAX_SUBSTEPS} substeps per sample");
        }
        sc.plants.engine.substeps = m;
        sc.plants.engine.auto_substeps = false;
    }
    Ok(sc)
}

/// The run's outputs, staged in one set: the report, the log (unless `--no-log`) and the
/// plots (unless `--no-plots`), each as (staged path, final path).
struct Outputs {
    files: OutputSet,
    report: (PathBuf, PathBuf),
    log: Option<(PathBuf, PathBuf)>,
    plots: Vec<(PathBuf, PathBuf)>,
}

impl Outputs {
    fn stage(sc: &Scenario, args: &RunArgs) -> Result<Outputs> {
        let out = &args.out_dir.out;
        let mut files = output_set(sc);
        let json_path = out.join(format!("{}.report.json", sc.name));
        let report = (files.stage(&json_path, "--out")?, json_path);
        let log = match args.no_log {
            true => None,
            false => {
                let (path, flag) = match &args.log {
                    Some(p) => (p.clone(), "--log"),
                    None => (out.join(format!("{}.mcap", sc.name)), "--out"),
                };
                Some((files.stage(&path, flag)?, path))
            }
        };
        let mut plots = Vec::new();
        if !args.job.no_plots {
            for f in plot_names(&sc.name) {
                let path = out.join(f);
                plots.push((files.stage(&path, "--out")?, path));
            }
        }
        Ok(Outputs {
            files,
            report,
            log,
            plots,
        })
    }

    /// Writes every output to its staged path and commits the set.
    fn write(self, sc: &Scenario, args: &RunArgs, ran: &Ran) -> Result<Written> {
        let report_text = serde_json::to_string_pretty(&ran.report.to_json())?;
        write_new(&self.report.0, report_text.as_bytes())?;
        let mut log = None;
        if let Some((staged, path)) = &self.log {
            let meta = LogMeta {
                scenario: sc.name.clone(),
                scenario_toml: sc.source.clone(),
                version: env!("CARGO_PKG_VERSION").to_string(),
                git_revision: super::common::REVISION.to_string(),
                settings: ran.report.settings.clone(),
                display: if args.overlay {
                    DisplayOffsets::Overlay
                } else {
                    DisplayOffsets::Stacked
                },
            };
            let started = std::time::Instant::now();
            write_job_log(
                staged,
                &sc.system,
                &ran.job.trajectories,
                &ran.analyses,
                &meta,
                &report_text,
                interrupted,
            )?;
            let mb = std::fs::metadata(staged)
                .map(|m| m.len() as f64 / 1e6)
                .unwrap_or(0.0);
            log = Some((path.clone(), mb, started.elapsed().as_secs_f64()));
        }
        if !self.plots.is_empty() {
            if interrupted() {
                return Err(Interrupted.into());
            }
            let staged = [
                self.plots[0].0.clone(),
                self.plots[1].0.clone(),
                self.plots[2].0.clone(),
            ];
            write_plots(&staged, &sc.name, sc.control.space, &ran.job.trajectories)?;
        }
        if interrupted() {
            return Err(Interrupted.into());
        }
        let files = commit(self.files)?;
        Ok(Written {
            files,
            report: self.report.1,
            log,
            plots: self.plots.into_iter().map(|(_, path)| path).collect(),
        })
    }
}

/// What a run left: every file, and the report, the log (with its size \[MB\] and the
/// seconds it took) and the plots by kind.
struct Written {
    files: Vec<PathBuf>,
    report: PathBuf,
    log: Option<(PathBuf, f64, f64)>,
    plots: Vec<PathBuf>,
}

/// A job that ran, analysed and reported.
struct Ran {
    job: Job,
    analyses: Vec<PlantAnalysis>,
    report: Report,
    /// The wall time of the whole simulation, the pilots of `substeps = "auto"` included \[s\].
    wall_time: f64,
}

/// Runs the job (each engine sized first where its settings say `"auto"`), with a progress
/// bar, and analyses it.
fn simulate(sc: &Scenario, args: &RunArgs, mode: Mode) -> Result<Ran> {
    let engines = &args.engines.engine.0;
    let n = sc.samples();
    let steps = if mode == Mode::Replay && !engines.is_empty() {
        2 * (n + 1)
    } else {
        n + 1
    };
    let bar = progress_bar(
        steps,
        &format!(
            "{} ({})",
            sc.name,
            if args.job.replay {
                "replay"
            } else {
                "closed loop"
            }
        ),
        args.quiet || args.json,
    );
    let started = std::time::Instant::now();
    let stop = Stop::when(interrupted);
    let a = analysed_job(sc, engines, mode, interrupted, |k, p| {
        bar.inc(1);
        stop(k, p)
    });
    bar.finish_and_clear();
    let a = a.with_context(|| format!("running scenario '{}'", sc.name))?;
    let wall_time = started.elapsed().as_secs_f64();
    let report = Report::of_analysed(sc, &a);
    Ok(Ran {
        job: a.job,
        analyses: a.analyses,
        report,
        wall_time,
    })
}

/// The note on every engine whose agreement figures miss the scenario's target, in the words
/// that fit why ([`shortfall`]).
fn notes(sc: &Scenario, spec: &str, set: &[String], ran: &Ran) -> Vec<String> {
    let reference = &ran.analyses[0].figures;
    ran.job
        .trajectories
        .iter()
        .zip(&ran.analyses)
        .zip(&ran.job.settings)
        .filter(|((t, _), _)| t.plant.role == Role::Engine)
        .filter_map(|((t, a), settings)| {
            let sizing = ran.report.sizing.iter().find(|s| s.plant == t.name());
            let s = shortfall(&a.figures, reference, sc.agreement_target, sizing)?;
            let substeps = (t.plant.substeps)(settings);
            Some(note(sc, spec, set, t.name(), substeps, &s))
        })
        .collect()
}

/// A shortfall in words, with what to do about it: for a plant that does not model the
/// system, its solver's setting; else `"auto"` and the `converge` command that shows the
/// orders.
fn note(
    sc: &Scenario,
    spec: &str,
    set: &[String],
    plant: &str,
    substeps: usize,
    s: &Shortfall,
) -> String {
    let target = s.target;
    let list = s
        .short
        .iter()
        .map(|(id, v)| format!("{} {v:.2e}", id.name()))
        .collect::<Vec<_>>()
        .join(", ");
    let same_set = if set.is_empty() {
        ""
    } else {
        " (with the same --set)"
    };
    let converge = format!(
        "`freefloat converge {spec} --engine {plant} --substeps {substeps},{}`{same_set}",
        2 * substeps
    );
    match &s.cause {
        Cause::DoesNotModel {
            probed,
            divergence_deg,
            tracking_deg,
        } => format!(
            "{plant} does not model this system: its probed Jacobian columns are up to \
             {:.0}% off J* (a model error, not a step error), its object runs up to \
             {divergence_deg:.2e} deg off the reference's course and its final attitude error \
             is {tracking_deg:.2e} deg from the reference's; {list} against the {target:e} \
             target at {substeps} substeps. Its joints are PGS-solved velocity motors: more PGS \
             iterations (--set engine.pgs_iterations={}, now {}) bring it closer; the \
             multibody models the same system exactly",
            probed * 100.0,
            (4 * sc.plants.engine.pgs_iterations).min(1000),
            sc.plants.engine.pgs_iterations
        ),
        Cause::SizingDidNotHold { substeps, why } => format!(
            "{plant}: sized to {substeps} substeps for the {target:e} target ({why}), but the \
             run has {list}: the pilots' fit did not hold; {converge} shows the orders"
        ),
        Cause::GivenCount => format!(
            "{plant}: {list} above the {target:e} agreement target at {substeps} substeps; \
             substeps = \"auto\" sizes the step to the target, and {converge} says how many \
             this system needs"
        ),
    }
}

/// A headline figure in the `--json` summary.
#[derive(serde::Serialize)]
struct Headline {
    value: f64,
    unit: &'static str,
}

/// Pairs serialized as a JSON object, in their order (a plant's figures in registry order).
struct InOrder<K, V>(Vec<(K, V)>);

impl<K: serde::Serialize, V: serde::Serialize> serde::Serialize for InOrder<K, V> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_map(self.0.iter().map(|(k, v)| (k, v)))
    }
}

/// The `--json` summary: one object.
#[derive(serde::Serialize)]
struct Summary {
    scenario: String,
    mode: &'static str,
    samples: usize,
    plants: Vec<String>,
    wall_time_s: f64,
    files: Vec<PathBuf>,
    /// Every plant's headline figures, by plant and figure name.
    headline: InOrder<String, InOrder<&'static str, Headline>>,
    notes: Vec<String>,
}

impl Summary {
    fn of(sc: &Scenario, mode: Mode, ran: &Ran, files: Vec<PathBuf>, notes: &[String]) -> Self {
        let plants = &ran.report.plants;
        let headline = plants
            .iter()
            .map(|(plant, figs)| {
                let figures = figs
                    .iter()
                    .filter(|(def, _)| def.headline)
                    .map(|(def, v)| {
                        let value = Headline {
                            value: v,
                            unit: def.unit,
                        };
                        (def.name, value)
                    })
                    .collect();
                (plant.clone(), InOrder(figures))
            })
            .collect();
        Summary {
            scenario: sc.name.clone(),
            mode: mode.name(),
            samples: sc.samples(),
            plants: plants.iter().map(|(p, _)| p.clone()).collect(),
            wall_time_s: ran.wall_time,
            files,
            headline: InOrder(headline),
            notes: notes.to_vec(),
        }
    }
}

/// The summary table: the scenario, each engine's step and why, the figures, the notes and
/// the files.
fn table(
    sc: &Scenario,
    args: &RunArgs,
    ran: &Ran,
    written: &Written,
    notes: &[String],
) -> Result<String> {
    let (c, n) = (&sc.control, sc.samples());
    let mut s = String::new();
    writeln!(s, "scenario '{}' ({})", sc.name, sc.origin.display())?;
    writeln!(
        s,
        "{n} samples of {} s, {}",
        c.period,
        if args.job.replay {
            "the engines replaying the analytic joint rates"
        } else {
            "closed loop, one controller per plant"
        }
    )?;
    writeln!(
        s,
        "delays: computation {} sample(s), communication {:?} sample(s)",
        c.computation_delay, c.communication_delays
    )?;
    for (t, settings) in ran.job.trajectories.iter().zip(&ran.job.settings).skip(1) {
        let p = (t.plant.settings)(settings);
        let mut line = format!(
            "{}: {} substeps per sample, {} drive",
            t.name(),
            (t.plant.substeps)(settings),
            p["drive"].as_str().unwrap_or("")
        );
        if let Some(z) = ran.report.sizing.iter().find(|z| z.plant == t.name()) {
            let pilots: f64 = z.pilots.iter().map(|p| p.wall_time_s).sum();
            write!(line, " (auto, for {:e}: {}", z.target, z.why)?;
            if !z.pilots.is_empty() {
                write!(line, "; pilots {pilots:.2} s")?;
            }
            line.push(')');
        }
        s.push_str(&wrap(&line, width(), 6));
    }
    if !args.engines.engine.0.is_empty() {
        writeln!(s, "wall time {:.2} s (the pilots included)", ran.wall_time)?;
    }
    writeln!(s)?;
    s.push_str(&ran.report.table(width()));
    if !notes.is_empty() {
        writeln!(s)?;
    }
    for n in notes {
        s.push_str(&wrap(&format!("note: {n}"), width(), 6));
    }
    writeln!(s, "\nreport: {}", written.report.display())?;
    if let Some((path, mb, secs)) = &written.log {
        writeln!(
            s,
            "log:    {} ({mb:.1} MB, written in {secs:.2} s after a {:.2} s run)",
            path.display(),
            ran.wall_time
        )?;
    }
    for f in &written.plots {
        writeln!(s, "plot:   {}", f.display())?;
    }
    Ok(s)
}
