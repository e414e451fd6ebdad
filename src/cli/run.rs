//! `freefloat run`: one scenario on the chosen plants. The outputs (report, MCAP log, plots)
//! are written first, as one transaction, and the summary is printed last, so neither an
//! interrupt nor a closed standard output leaves a partial set.

use super::args::RunArgs;
use super::common::{
    commit, install_interrupt, interrupted, load, output_set, print, progress_bar, width, wrap,
    Interrupted,
};
use super::Outcome;
use anyhow::{Context, Result};
use freefloat::analysis::analyze_job;
use freefloat::analysis::convergence::{short_of_target, AGREEMENT_TARGET};
use freefloat::output::files::write_new;
use freefloat::output::mcap::{write_job_log, DisplayOffsets, LogMeta};
use freefloat::output::plots::{plot_names, write_plots};
use freefloat::output::report::Report;
use freefloat::plant::Role;
use freefloat::run::{run_job, Mode, Stop};
use std::fmt::Write as _;

pub fn run(args: RunArgs) -> Result<Outcome> {
    let spec = args.scenario.as_deref().unwrap_or("ror");
    let mut set = args.set.clone();
    if let Some(m) = args.substeps {
        set.push(format!("engine.substeps={m}"));
    }
    let sc = load(spec, &set)?;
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

    let job = run_job(&sc, engines, mode, |_, _| {
        bar.inc(1);
        if interrupted() {
            Err(Stop::Interrupted)
        } else {
            Ok(())
        }
    });
    bar.finish_and_clear();
    let job = job.with_context(|| format!("running scenario '{}'", sc.name))?;
    let analyses = analyze_job(&sc, &job);
    let report = Report::of(&sc, &job, &analyses);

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

    // Engines whose agreement figures exceed the target the shipped substeps were chosen by.
    let notes: Vec<String> = job
        .trajectories
        .iter()
        .zip(&analyses)
        .filter(|(t, _)| t.plant.role == Role::Engine)
        .filter_map(|(t, a)| {
            let short = short_of_target(&a.figures, AGREEMENT_TARGET);
            (!short.is_empty()).then(|| {
                let list: Vec<String> = short
                    .iter()
                    .map(|(id, v)| format!("{} {v:.2e}", id.name()))
                    .collect();
                format!(
                    "{}: {} above the {AGREEMENT_TARGET:e} agreement target at {} substeps; \
                     `freefloat converge {spec} --engine {} --substeps {},{}`{} says how many \
                     this system needs",
                    t.name(),
                    list.join(", "),
                    sc.plants.engine.substeps,
                    t.name(),
                    sc.plants.engine.substeps,
                    2 * sc.plants.engine.substeps,
                    if args.set.is_empty() {
                        ""
                    } else {
                        " (with the same --set)"
                    }
                )
            })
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
            "wall_time_s": job.wall_time,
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
    if !engines.is_empty() {
        let e = &sc.plants.engine;
        writeln!(
            s,
            "engine: {} substeps per sample, {} drive; wall time {:.2} s",
            e.substeps,
            e.drive.name(),
            job.wall_time
        )?;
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
            job.wall_time
        )?;
    }
    for (_, f) in plots {
        writeln!(s, "plot:   {}", f.display())?;
    }
    print(&s)?;
    Ok(Outcome::Success)
}
