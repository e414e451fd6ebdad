//! `freefloat sweep`: every variant of a grid of field values, in parallel. Everything that can
//! be refused is refused before anything runs (the ranges, the fields, the size of the grid,
//! every variant's scenario, the output paths); a variant that fails while it runs is a row
//! with its error, and the command then exits 1 after writing the outputs. Ctrl-C stops it
//! between samples and writes nothing. `--shard K/N` runs one part of the grid and writes a
//! part for `--merge` ([`super::shard`]).

use super::args::SweepArgs;
use super::common::{
    commit, default_threads, install_interrupt, interrupted, lines_of, load, output_set, print,
    said_once, Interrupted,
};
use super::Outcome;
use anyhow::{bail, Result};
use freefloat::analysis::analysed_job;
use freefloat::analysis::FigureId;
use freefloat::output::files::write_new;
use freefloat::output::report::Report;
use freefloat::output::shard::{part_name, part_text};
use freefloat::output::sweep::{
    csv_name, headline_figures, plot_name, run_plants, sweep_csv, write_sweep_plots,
};
use freefloat::run::shard::Shard;
use freefloat::run::sweep::{Plan, Pool, RandomInitial, Vary};
use freefloat::run::{Mode, Stop};
use std::fmt::Write as _;

/// `text` cut to `width` characters, with `...` when cut.
fn cut(text: &str, width: usize) -> String {
    if text.chars().count() <= width {
        text.to_string()
    } else {
        let head: String = text.chars().take(width.saturating_sub(3)).collect();
        head + "..."
    }
}

/// `text` in at most `lines` lines of at most `width` characters, broken at spaces
/// ([`lines_of`]); a longer word is cut, and the last line ends in `...` when there was more.
fn clipped_lines(text: &str, width: usize, lines: usize) -> Vec<String> {
    let words: Vec<&str> = text.split_whitespace().collect();
    if words.is_empty() {
        return Vec::new();
    }
    let mut out = lines_of(&words.join(" "), width, 0);
    let more = out.len() > lines;
    out.truncate(lines);
    let n = out.len();
    for (i, l) in out.iter_mut().enumerate() {
        *l = cut(l, width);
        if more && i + 1 == n && !l.ends_with("...") {
            *l = cut(&format!("{l} ..."), width);
        }
    }
    out
}

pub fn sweep(args: SweepArgs) -> Result<Outcome> {
    if !args.merge.is_empty() {
        return super::shard::merge(&args);
    }
    // clap requires the scenario unless `--merge` is given.
    let Some(spec) = args.scenario.as_deref() else {
        bail!("sweep: give a scenario file or preset name (or --merge PARTS...)");
    };
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let base = load(spec, &args.overrides.set)?;
    let varies = args
        .vary
        .iter()
        .map(|v| Vary::parse(v))
        .collect::<Result<Vec<_>, _>>()?;
    let random = args.random_initial.map(|count| RandomInitial {
        count,
        seed: args.seed,
    });
    let plan = Plan::new(&base, &args.overrides.set, &varies, random)?;
    // A part's header describes the whole grid; then only the shard's variants are run.
    let part = shard
        .map(|s| super::shard::part_header(&args, s, &base, &plan))
        .transpose()?;
    let grid_len = plan.len();
    let plan = match shard {
        Some(s) => s.of(&plan),
        None => plan,
    };
    // The pool's size is always said, so that RAYON_NUM_THREADS cannot pass the limit.
    let threads = match args.threads {
        Some(n) => usize::from(n),
        None => default_threads()?,
    };
    let pool = Pool::new(Some(threads))?;
    install_interrupt();
    let scenarios = plan.scenarios(&base, &pool)?;
    if interrupted() {
        return Err(Interrupted.into());
    }
    let engines = &args.engines.engine.0;
    let plants = run_plants(engines);
    let mode = if args.job.replay {
        Mode::Replay
    } else {
        Mode::ClosedLoop
    };

    // The outputs are staged before anything runs, so a folder that cannot take them is
    // refused now, not after the sweep.
    let mut files = output_set(&base);
    let (csv_path, flag) = match (&args.csv, shard) {
        (Some(path), _) => (path.clone(), "--csv"),
        (None, Some(s)) => (args.out_dir.out.join(part_name(&base.name, s)), "--out"),
        (None, None) => (args.out_dir.out.join(csv_name(&base.name)), "--out"),
    };
    let csv_staged = files.stage(&csv_path, flag)?;
    let mut plots: Vec<(FigureId, std::path::PathBuf, std::path::PathBuf)> = Vec::new();
    // A part has no plots: the merge draws them from every part.
    if !args.job.no_plots && shard.is_none() {
        for f in headline_figures() {
            let path = args.out_dir.out.join(plot_name(&base.name, f.id));
            plots.push((f.id, files.stage(&path, "--out")?, path));
        }
    }

    let bar = indicatif::ProgressBar::new(plan.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} variants ({elapsed}, {eta} left)",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(format!("sweep {}", base.name));
    let started = std::time::Instant::now();
    let outcomes = pool.run(
        &scenarios,
        |sc| {
            analysed_job(sc, engines, mode, interrupted, Stop::when(interrupted))
                .map(|a| Report::of_analysed(sc, &a))
                .map_err(|e| said_once(&e))
        },
        || bar.inc(1),
        interrupted,
    );
    let wall = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    if interrupted() {
        return Err(Interrupted.into());
    }
    let outcomes: Vec<_> = outcomes
        .into_iter()
        .map(|o| o.unwrap_or_else(|| Err("not run".into())))
        .collect();

    let csv = sweep_csv(&plan, &plants, &outcomes);
    let csv = match part {
        Some(h) => part_text(h, &base.name, &csv)?,
        None => csv,
    };
    write_new(&csv_staged, csv.as_bytes())?;
    let staged: Vec<(FigureId, std::path::PathBuf)> =
        plots.iter().map(|(f, s, _)| (*f, s.clone())).collect();
    write_sweep_plots(&staged, &base.name, &plan, &plants, &outcomes)?;
    if interrupted() {
        return Err(Interrupted.into());
    }
    commit(files)?;

    // The summary, last.
    let failed = outcomes.iter().filter(|o| o.is_err()).count();
    let ran = Ran {
        plan: &plan,
        grid_len,
        shard,
        plants: &plants,
        outcomes: &outcomes,
        wall,
        threads: pool.threads(),
        csv: &csv_path,
        plots: &plots,
    };
    print(&summary(&args, &base, &ran)?)?;
    failed_variants(failed, outcomes.len(), &csv_path)
}

/// What a sweep ran and wrote, for its summary.
struct Ran<'a> {
    plan: &'a Plan,
    /// Variants of the whole grid (more than the plan's for a shard).
    grid_len: usize,
    shard: Option<Shard>,
    plants: &'a [&'static freefloat::plant::PlantKind],
    outcomes: &'a [freefloat::output::sweep::Outcome],
    /// Wall time of the variants' runs \[s\].
    wall: f64,
    threads: usize,
    csv: &'a std::path::Path,
    plots: &'a [(FigureId, std::path::PathBuf, std::path::PathBuf)],
}

/// The summary of a sweep: what was varied and run, the files, the first failed variants.
fn summary(args: &SweepArgs, base: &freefloat::scenario::Scenario, ran: &Ran) -> Result<String> {
    let Ran {
        plan,
        grid_len,
        shard,
        plants,
        outcomes,
        wall,
        threads,
        csv: csv_path,
        plots,
    } = ran;
    let (grid_len, wall) = (*grid_len, *wall);
    let failed: Vec<(usize, &String)> = outcomes
        .iter()
        .enumerate()
        .filter_map(|(i, o)| o.as_ref().err().map(|e| (i, e)))
        .collect();
    let names: Vec<&str> = plants.iter().map(|p| p.name).collect();
    let mut s = String::new();
    writeln!(
        s,
        "sweep of '{}' ({}), {}",
        base.name,
        base.origin.display(),
        if args.job.replay {
            "engines replaying the analytic joint rates"
        } else {
            "closed loop"
        }
    )?;
    let row = |s: &mut String, key: &str, value: &str| writeln!(s, "  {key:<12}{value}");
    row(&mut s, "plants", &names.join(", "))?;
    if let Some(k) = shard {
        let which = format!(
            "{k}: the variants i with i mod {} = {} of the grid's {grid_len}",
            k.count,
            k.index - 1
        );
        row(&mut s, "shard", &which)?;
        if plan.is_empty() {
            row(
                &mut s,
                "",
                &format!("none of them (N = {} > {grid_len}): an empty part", k.count),
            )?;
        }
        row(
            &mut s,
            "",
            &format!("join the {} parts with `freefloat sweep --merge`", k.count),
        )?;
    }
    for a in &plan.axes {
        let first = a.format(a.values[0]);
        let last = a.format(a.values[a.values.len() - 1]);
        let range = if a.values.len() == 1 {
            format!("{}: {first}", a.field)
        } else {
            format!("{}: {first} .. {last}, {} values", a.field, a.values.len())
        };
        row(&mut s, "varied", &cut(&range, 66))?;
    }
    if let Some(init) = &plan.initials {
        row(
            &mut s,
            "initial",
            &format!(
                "{} random configurations of {} joints, seed {}",
                init.configurations.len(),
                init.fields.len(),
                init.seed
            ),
        )?;
    }
    row(
        &mut s,
        "variants",
        &format!(
            "{} run, {} failed",
            outcomes.len() - failed.len(),
            failed.len()
        ),
    )?;
    row(&mut s, "wall time", &format!("{wall:.2} s"))?;
    row(&mut s, "threads", &threads.to_string())?;
    row(&mut s, "csv", &csv_path.display().to_string())?;
    plot_rows(&mut s, plots)?;
    const SHOWN: usize = 5;
    for (i, e) in failed.iter().take(SHOWN) {
        let v = &plan.variants[*i];
        let text = format!("variant {} ({}): {e}", v.index, v.assignments());
        for (k, line) in clipped_lines(&text, 66, 4).iter().enumerate() {
            row(&mut s, if k == 0 { "failed" } else { "" }, line)?;
        }
    }
    if failed.len() > SHOWN {
        row(
            &mut s,
            "",
            &format!(
                "and {} more (the status column says why)",
                failed.len() - SHOWN
            ),
        )?;
    }
    Ok(s)
}

/// The rows of a sweep's summary that name its plots.
pub(super) fn plot_rows(
    s: &mut String,
    plots: &[(FigureId, std::path::PathBuf, std::path::PathBuf)],
) -> std::fmt::Result {
    for (i, (_, _, path)) in plots.iter().enumerate() {
        let key = if i == 0 { "plots" } else { "" };
        writeln!(s, "  {key:<12}{}", path.display())?;
    }
    Ok(())
}

/// How a sweep (or a merge) of `total` variants ends once its summary is printed: an error
/// when `failed` of them failed (their errors are in the CSV at `csv`), else success.
pub(super) fn failed_variants(
    failed: usize,
    total: usize,
    csv: &std::path::Path,
) -> Result<Outcome> {
    if failed > 0 {
        bail!(
            "{failed} of {total} variants failed; their errors are in the status column of {}",
            csv.display()
        );
    }
    Ok(Outcome::Success)
}
