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
use freefloat::analysis::analyze_job;
use freefloat::analysis::convergence::short_of_target;
use freefloat::analysis::sizing::{sized_job, Choice, SubstepSizing};
use freefloat::analysis::{FigureId, Figures};
use freefloat::output::files::write_new;
use freefloat::output::mcap::{write_job_log, DisplayOffsets, LogMeta};
use freefloat::output::plots::{plot_names, write_plots};
use freefloat::output::report::Report;
use freefloat::plant::Role;
use freefloat::run::{Mode, Stop};
use freefloat::scenario::{Scenario, MAX_SUBSTEPS};
use std::fmt::Write as _;

pub fn run(args: RunArgs) -> Result<Outcome> {
    let spec = args.scenario.as_deref().unwrap_or("ror");
    let mut sc = load(spec, &args.set)?;
    if let Some(m) = args.substeps {
        if !(1..=MAX_SUBSTEPS).contains(&m) {
            bail!("--substeps {m}: must be 1..={MAX_SUBSTEPS} substeps per sample");
        }
        sc.plants.engine.substeps = m;
        sc.plants.engine.auto_substeps = false;
    }
    let n = sc.samples();
    let engines = &args.engine.0;
    let mode = if args.replay {
        Mode::Replay
    } else {
        Mode::ClosedLoop
    };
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
            if args.replay { "replay" } else { "closed loop" }
        ),
        args.quiet || args.json,
    );
    // Every output is staged before anything runs, so a destination that cannot take its file
    // (an input of the run, a device, a folder, a folder that cannot be made) is refused now.
    install_interrupt();
    let mut files = output_set(&sc);
    let json_path = args.out.join(format!("{}.report.json", sc.name));
    let json_staged = files.stage(&json_path, "--out")?;
    let log = match args.no_log {
        true => None,
        false => {
            let (path, flag) = match &args.log {
                Some(p) => (p.clone(), "--log"),
                None => (args.out.join(format!("{}.mcap", sc.name)), "--out"),
            };
            let staged = files.stage(&path, flag)?;
            Some((path, staged))
        }
    };
    let mut plots = Vec::new();
    if !args.no_plots {
        for f in plot_names(&sc.name) {
            let path = args.out.join(f);
            plots.push((files.stage(&path, "--out")?, path));
        }
    }

    // The wall time of the whole simulation, the pilots of `substeps = "auto"` included.
    let started = std::time::Instant::now();
    let job = sized_job(&sc, engines, mode, interrupted, |_, _| {
        bar.inc(1);
        if interrupted() {
            Err(Stop::Interrupted)
        } else {
            Ok(())
        }
    });
    bar.finish_and_clear();
    let (job, sizing) = job.with_context(|| format!("running scenario '{}'", sc.name))?;
    let wall_time = started.elapsed().as_secs_f64();
    let analyses = analyze_job(&sc, &job);
    let report = Report::of(&sc, &job, &analyses).with_sizing(sizing);

    // The outputs, written to their staged paths and committed together.
    let report_text = serde_json::to_string_pretty(&report.to_json())?;
    write_new(&json_staged, report_text.as_bytes())?;
    let mut log_note = None;
    if let Some((path, staged)) = log {
        let meta = LogMeta {
            scenario: sc.name.clone(),
            scenario_toml: sc.source.clone(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            git_revision: super::common::REVISION.to_string(),
            settings: report.settings.clone(),
            display: if args.overlay {
                DisplayOffsets::Overlay
            } else {
                DisplayOffsets::Stacked
            },
        };
        let started = std::time::Instant::now();
        write_job_log(
            &staged,
            &sc.system,
            &job.trajectories,
            &analyses,
            &meta,
            &report_text,
            interrupted,
        )?;
        let mb = std::fs::metadata(&staged)
            .map(|m| m.len() as f64 / 1e6)
            .unwrap_or(0.0);
        log_note = Some((path, mb, started.elapsed().as_secs_f64()));
    }
    if !plots.is_empty() {
        if interrupted() {
            return Err(Interrupted.into());
        }
        let staged = [plots[0].0.clone(), plots[1].0.clone(), plots[2].0.clone()];
        write_plots(&staged, &sc.name, sc.control.space, &job.trajectories)?;
    }
    if interrupted() {
        return Err(Interrupted.into());
    }
    let written = commit(files)?;

    // Engines whose agreement figures miss the target, each said in the words that fit it.
    let reference = &analyses[0].figures;
    let notes: Vec<String> = job
        .trajectories
        .iter()
        .zip(&analyses)
        .zip(&job.settings)
        .filter(|((t, _), _)| t.plant.role == Role::Engine)
        .filter_map(|((t, a), settings)| {
            let sizing = report.sizing.iter().find(|s| s.plant == t.name());
            let substeps = (t.plant.settings)(settings)["substeps"]
                .as_u64()
                .unwrap_or(0);
            agreement_note(
                &sc,
                spec,
                &args.set,
                t.name(),
                substeps,
                &a.figures,
                reference,
                sizing,
            )
        })
        .collect();

    // The summary, last.
    if args.json {
        let headline: serde_json::Map<String, serde_json::Value> = report
            .plants
            .iter()
            .map(|(plant, figs)| {
                let m: serde_json::Map<String, serde_json::Value> = figs
                    .iter()
                    .filter(|(def, _)| def.headline)
                    .map(|(def, v)| {
                        (
                            def.name.to_string(),
                            serde_json::json!({"value": v, "unit": def.unit}),
                        )
                    })
                    .collect();
                (plant.clone(), serde_json::Value::Object(m))
            })
            .collect();
        let summary = serde_json::json!({
            "scenario": sc.name,
            "mode": mode.name(),
            "samples": n,
            "plants": report.plants.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>(),
            "wall_time_s": wall_time,
            "files": written,
            "headline": headline,
            "notes": notes,
        });
        print(&(serde_json::to_string(&summary)? + "\n"))?;
        return Ok(Outcome::Success);
    }
    if args.quiet {
        return Ok(Outcome::Success);
    }
    let c = &sc.control;
    let mut s = String::new();
    writeln!(s, "scenario '{}' ({})", sc.name, sc.origin.display())?;
    writeln!(
        s,
        "{n} samples of {} s, {}",
        c.period,
        if args.replay {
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
    for (t, settings) in job.trajectories.iter().zip(&job.settings).skip(1) {
        let p = (t.plant.settings)(settings);
        let mut line = format!(
            "{}: {} substeps per sample, {} drive",
            t.name(),
            p["substeps"],
            p["drive"].as_str().unwrap_or("")
        );
        if let Some(z) = report.sizing.iter().find(|z| z.plant == t.name()) {
            let pilots: f64 = z.pilots.iter().map(|p| p.wall_time_s).sum();
            write!(line, " (auto, for {:e}: {}", z.target, z.why)?;
            if !z.pilots.is_empty() {
                write!(line, "; pilots {pilots:.2} s")?;
            }
            line.push(')');
        }
        s.push_str(&wrap(&line, width(), 6));
    }
    if !engines.is_empty() {
        writeln!(s, "wall time {wall_time:.2} s (the pilots included)")?;
    }
    writeln!(s)?;
    s.push_str(&report.table(width()));
    if !notes.is_empty() {
        writeln!(s)?;
    }
    for n in &notes {
        s.push_str(&wrap(&format!("note: {n}"), width(), 6));
    }
    writeln!(s, "\nreport: {}", json_path.display())?;
    if let Some((path, mb, secs)) = log_note {
        writeln!(
            s,
            "log:    {} ({mb:.1} MB, written in {secs:.2} s after a {:.2} s run)",
            path.display(),
            wall_time
        )?;
    }
    for (_, f) in plots {
        writeln!(s, "plot:   {}", f.display())?;
    }
    print(&s)?;
    Ok(Outcome::Success)
}

/// The note on an engine whose agreement figures miss the scenario's target, or `None`: in the
/// words that fit why. A plant whose probed Jacobian is far off J* does not model the system
/// (no step fixes that: its joints' solver does); a plant sized by `"auto"` whose run still
/// misses says that the sizing did not hold; a plant at a given count is pointed at `"auto"`
/// and `converge`.
#[allow(clippy::too_many_arguments)]
fn agreement_note(
    sc: &Scenario,
    spec: &str,
    set: &[String],
    plant: &str,
    substeps: u64,
    figures: &Figures,
    reference: &Figures,
    sizing: Option<&SubstepSizing>,
) -> Option<String> {
    let target = sc.agreement_target;
    let short = short_of_target(figures, target);
    if short.is_empty() {
        return None;
    }
    let list = short
        .iter()
        .map(|(id, v)| format!("{} {v:.2e}", id.name()))
        .collect::<Vec<_>>()
        .join(", ");
    let probed = figures.value(FigureId::ProbedJacobianErrorMax);
    let same_set = if set.is_empty() {
        ""
    } else {
        " (with the same --set)"
    };
    if probed > DOES_NOT_MODEL {
        let divergence = figures.value(FigureId::MaxDivergenceAttitude);
        let tracking = (figures.value(FigureId::FinalAttitudeError)
            - reference.value(FigureId::FinalAttitudeError))
        .abs();
        return Some(format!(
            "{plant} does not model this system: its probed Jacobian columns are up to \
             {:.0}% off J* (a model error, not a step error), its object runs up to \
             {divergence:.2e} deg off the reference's course and its final attitude error is \
             {tracking:.2e} deg from the reference's; {list} against the {target:e} target at \
             {substeps} substeps. Its joints are PGS-solved velocity motors: more PGS \
             iterations (--set engine.pgs_iterations={}, now {}) bring it closer; the \
             multibody models the same system exactly",
            probed * 100.0,
            (4 * sc.plants.engine.pgs_iterations).min(1000),
            sc.plants.engine.pgs_iterations
        ));
    }
    let converge = format!(
        "`freefloat converge {spec} --engine {plant} --substeps {substeps},{}`{same_set}",
        2 * substeps
    );
    Some(match sizing {
        Some(z) if z.choice != Choice::NotSized => format!(
            "{plant}: sized to {} substeps for the {target:e} target ({}), but the run has \
             {list}: the pilots' fit did not hold; {converge} shows the orders",
            z.substeps, z.why
        ),
        _ => format!(
            "{plant}: {list} above the {target:e} agreement target at {substeps} substeps; \
             substeps = \"auto\" sizes the step to the target, and {converge} says how many \
             this system needs"
        ),
    })
}

/// A probed-Jacobian error past which a plant does not model the system: 1% of a column.
/// Integration alone leaves the multibody's at 1e-6 on every shipped scenario (the columns
/// are probed over one sample), so a percent is the engine answering another system.
const DOES_NOT_MODEL: f64 = 0.01;
