//! `freefloat sweep --shard K/N` (the header of its part) and `freefloat sweep --merge
//! PARTS...`: the parts are read and checked, alone and together, the grid is rebuilt from
//! their command and checked against them, and only then are the CSV and the plots staged and
//! written, as one set: a refusal writes nothing.

use super::args::{parse_engines, SweepArgs};
use super::common::{
    commit, install_interrupt, interrupted, load, output_set, print, Interrupted, REVISION,
};
use super::Outcome;
use anyhow::{anyhow, Context, Result};
use freefloat::analysis::FigureId;
use freefloat::output::files::write_new;
use freefloat::output::shard::{
    check_parts, check_rebuilt, grid_fingerprint, read_part, scenario_fingerprint, Merged,
    PartHeader, SweepCommand, PART_FORMAT,
};
use freefloat::output::sweep::{
    csv_header, csv_name, headline_figures, plot_name, run_plants, write_sweep_plots_of,
};
use freefloat::run::shard::Shard;
use freefloat::run::sweep::{Plan, RandomInitial, Vary};
use freefloat::run::Mode;
use freefloat::scenario::Scenario;
use std::fmt::Write as _;
use std::path::PathBuf;

/// The program's version, as parts record it.
const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The mode of `--replay`.
pub fn mode(replay: bool) -> Mode {
    if replay {
        Mode::Replay
    } else {
        Mode::ClosedLoop
    }
}

/// The header of the part of `shard` of the sweep `args` (on `base`, whole grid `plan`); its
/// row count and CRC are the shard's.
pub fn part_header(
    args: &SweepArgs,
    shard: Shard,
    base: &Scenario,
    plan: &Plan,
) -> Result<PartHeader> {
    let engines = &args.engines.engine.0;
    let plants = run_plants(engines);
    let names: Vec<&str> = engines.iter().map(|k| k.name).collect();
    let rows = shard.indices(plan.len()).count();
    Ok(PartHeader {
        format: PART_FORMAT,
        version: VERSION.into(),
        revision: REVISION.into(),
        shard: shard.index,
        shards: shard.count,
        command: SweepCommand {
            scenario: args.scenario.clone().unwrap_or_default(),
            set: args.overrides.set.clone(),
            vary: args.vary.clone(),
            random_initial: args.random_initial,
            seed: args.seed,
            engines: if names.is_empty() {
                "none".into()
            } else {
                names.join(",")
            },
            replay: args.job.replay,
        },
        scenario_fingerprint: scenario_fingerprint(base),
        grid_fingerprint: grid_fingerprint(plan, &plants, mode(args.job.replay)),
        variants: plan.len(),
        rows,
        rows_crc32: String::new(),
    })
}

/// `freefloat sweep --merge PARTS... [--csv FILE] [--out DIR] [--no-plots]`.
pub fn merge(args: &SweepArgs) -> Result<Outcome> {
    install_interrupt();
    let parts = args
        .merge
        .iter()
        .map(|p| read_part(p))
        .collect::<Result<Vec<_>, _>>()?;
    check_parts(&parts, VERSION, REVISION)?;
    let first = &parts[0];
    let cmd = &first.header.command;
    let from = || format!("rebuilding the grid of {}", first.path.display());
    let base = load(&cmd.scenario, &cmd.set).with_context(from)?;
    let varies = cmd
        .vary
        .iter()
        .map(|v| Vary::parse(v))
        .collect::<Result<Vec<_>, _>>()
        .with_context(from)?;
    let random = cmd.random_initial.map(|count| RandomInitial {
        count,
        seed: cmd.seed,
    });
    let plan = Plan::new(&base, &cmd.set, &varies, random).with_context(from)?;
    let engines = parse_engines(&cmd.engines)
        .map_err(|e| anyhow!("{}: --engine {}: {e}", first.path.display(), cmd.engines))?;
    let plants = run_plants(&engines.0);
    check_rebuilt(
        &parts,
        &scenario_fingerprint(&base),
        &grid_fingerprint(&plan, &plants, mode(cmd.replay)),
        plan.len(),
        &csv_header(&plan, &plants),
    )?;
    let merged = Merged::new(&parts, &plan, &plants)?;
    if interrupted() {
        return Err(Interrupted.into());
    }

    // No output may replace an input: the scenario's files, and the parts themselves.
    let mut files = output_set(&base);
    for p in &parts {
        files.guard(&p.path, "a sweep part");
    }
    let (csv_path, flag) = match &args.csv {
        Some(path) => (path.clone(), "--csv"),
        None => (args.out_dir.out.join(csv_name(&base.name)), "--out"),
    };
    let csv_staged = files.stage(&csv_path, flag)?;
    let mut plots: Vec<(FigureId, PathBuf, PathBuf)> = Vec::new();
    if !args.job.no_plots {
        for f in headline_figures() {
            let path = args.out_dir.out.join(plot_name(&base.name, f.id));
            plots.push((f.id, files.stage(&path, "--out")?, path));
        }
    }
    write_new(&csv_staged, merged.csv().as_bytes())?;
    let staged: Vec<(FigureId, PathBuf)> = plots.iter().map(|(f, s, _)| (*f, s.clone())).collect();
    let values = |i: usize, plant: &str, f: FigureId| merged.value(i, plant, f);
    write_sweep_plots_of(&staged, &base.name, &plan, &plants, &values)?;
    if interrupted() {
        return Err(Interrupted.into());
    }
    commit(files)?;

    let failed = merged.failed();
    let mut s = String::new();
    let row = |s: &mut String, key: &str, value: &str| writeln!(s, "  {key:<12}{value}");
    writeln!(
        s,
        "merged {} parts of the sweep of '{}' ({})",
        parts.len(),
        base.name,
        base.origin.display()
    )?;
    row(
        &mut s,
        "variants",
        &format!("{} run, {} failed", plan.len() - failed.len(), failed.len()),
    )?;
    row(&mut s, "csv", &csv_path.display().to_string())?;
    super::sweep::plot_rows(&mut s, &plots)?;
    print(&s)?;
    super::sweep::failed_variants(failed.len(), plan.len(), &csv_path)
}
