//! `freefloat check` and `freefloat bless`: every scenario against its baseline, or a baseline
//! rewritten after a deliberate change.

use super::args::CheckArgs;
use super::common::{
    commit, default_threads, install_interrupt, interrupted, load, progress, width, Interrupted,
};
use super::Outcome;
use anyhow::{bail, Context, Result};
use freefloat::analysis::analysed_job;
use freefloat::output::baseline::{self, Baseline, Tolerances};
use freefloat::output::files::{write_new, OutputSet};
use freefloat::output::report::Report;
use freefloat::plant::registry;
use freefloat::run::{Mode, Stop};
use freefloat::scenario::Scenario;
use std::path::{Path, PathBuf};

fn shipped_scenarios() -> Result<Vec<String>> {
    let dir = Path::new("validation/scenarios");
    let mut out: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| p.display().to_string())
        .collect();
    out.sort();
    if out.is_empty() {
        bail!(
            "{}: no scenario file (*.toml): a check of nothing would pass",
            dir.display()
        );
    }
    Ok(out)
}

/// `s` as one shell word: as it is when it needs no quoting, else in single quotes.
fn shell_word(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-./:=,+@%".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// The `bless` command that writes the missing baseline of `spec` with this check's own
/// baselines folder and tolerances, so that it works when copied as it is.
fn bless_hint(spec: &str, args: &CheckArgs) -> String {
    let mut hint = format!("freefloat bless {}", shell_word(spec));
    if args.baselines != Path::new(DEFAULT_BASELINES) {
        hint += &format!(
            " --baselines {}",
            shell_word(&args.baselines.to_string_lossy())
        );
    }
    if let Some(t) = &args.tolerances {
        hint += &format!(" --tolerances {}", shell_word(&t.to_string_lossy()));
    }
    hint
}

/// The default of `--baselines`.
const DEFAULT_BASELINES: &str = "validation/baselines";

/// Reads a scenario's stored baseline (`None` when there is none yet).
fn stored_baseline(path: &Path) -> Result<Option<Baseline>> {
    use freefloat::scenario::read::{read_text_capped, BASELINE_MAX_BYTES};
    match read_text_capped(path, BASELINE_MAX_BYTES, "baseline") {
        Ok(text) => {
            Ok(Some(serde_json::from_str(&text).with_context(|| {
                format!("{}: not a baseline", path.display())
            })?))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
    }
}

/// The tolerances: the file named, else the repository's when run in it, else the copy built
/// into the binary; with the file they came from.
fn tolerances(args: &CheckArgs) -> Result<(Tolerances, Option<PathBuf>)> {
    const REPO_TOLERANCES: &str = "validation/tolerances.toml";
    let file = args.tolerances.clone().or_else(|| {
        let p = PathBuf::from(REPO_TOLERANCES);
        p.exists().then_some(p)
    });
    let tolerances = match &file {
        Some(path) => Tolerances::from_file(path)?,
        None => Tolerances::built_in()?,
    };
    Ok((tolerances, file))
}

/// One scenario of a check or a blessing: as named, as read, its baseline's path and the
/// baseline stored there (if any).
struct Work {
    spec: String,
    sc: Scenario,
    path: PathBuf,
    stored: Option<Baseline>,
}

/// Every scenario named (default: the shipped ones) and its stored baseline, all read before
/// anything runs, so that bad input fails at once.
fn read_work(args: &CheckArgs) -> Result<Vec<Work>> {
    let specs = if args.scenarios.is_empty() {
        shipped_scenarios()?
    } else {
        args.scenarios.clone()
    };
    specs
        .into_iter()
        .map(|spec| {
            let sc = load(&spec, &[])?;
            let path = args.baselines.join(format!("{}.json", sc.name));
            let stored = stored_baseline(&path)?;
            Ok(Work {
                spec,
                sc,
                path,
                stored,
            })
        })
        .collect()
}

/// The reports of every scenario on every engine of this build, each sized as `run` sizes it:
/// the scenarios side by side (and each one's plants too) on `threads` workers, with one
/// progress bar over every plant's samples, in the order of `work`.
fn reports(work: &[Work], threads: Option<u16>) -> Result<Vec<Result<Report>>> {
    use rayon::prelude::*;
    let engines: Vec<_> = registry::engines().collect();
    let total: usize = work
        .iter()
        .map(|w| (1 + engines.len()) * (w.sc.samples() + 1))
        .sum();
    let bar = progress(total, "check");
    install_interrupt();
    let threads = match threads {
        Some(n) => usize::from(n),
        None => default_threads()?,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("starting the worker threads")?;
    let reports = pool.install(|| {
        work.par_iter()
            .map(|Work { sc, .. }| {
                let stop = Stop::when(interrupted);
                let a = analysed_job(sc, &engines, Mode::ClosedLoop, interrupted, |k, p| {
                    bar.inc(1);
                    stop(k, p)
                })
                .with_context(|| format!("running scenario '{}'", sc.name))?;
                Ok(Report::of_analysed(sc, &a))
            })
            .collect()
    });
    bar.finish_and_clear();
    Ok(reports)
}

/// `freefloat check`: every scenario's headline figures against its stored baseline.
pub fn check(args: CheckArgs) -> Result<Outcome> {
    let (tolerances, _) = tolerances(&args)?;
    let work = read_work(&args)?;
    if let Some(w) = work.iter().find(|w| w.stored.is_none()) {
        bail!(
            "{}: no baseline for scenario '{}' (run `{}`)",
            w.path.display(),
            w.sc.name,
            bless_hint(&w.spec, &args)
        );
    }
    let mut worst = baseline::Outcome::Holds;
    // Per plant this binary was built without: stored rows skipped over every baseline.
    let mut not_checked: Vec<(String, usize, &str)> = Vec::new();
    for (w, report) in work.iter().zip(reports(&work, args.threads)?) {
        let report = report?;
        let Some(stored) = &w.stored else {
            continue;
        };
        let rows = baseline::check(stored, &report, &tolerances);
        for k in baseline::not_built(stored, &report) {
            match not_checked.iter_mut().find(|(p, _, _)| *p == k.plant) {
                Some(entry) => entry.1 += k.rows,
                None => not_checked.push((k.plant, k.rows, k.why)),
            }
        }
        let outcome = baseline::outcome(&rows);
        say!(
            "{} ({}) against {}: {}",
            w.sc.name,
            w.spec,
            w.path.display(),
            match outcome {
                baseline::Outcome::Holds => "every figure holds",
                baseline::Outcome::Regressed => "REGRESSED",
                baseline::Outcome::Improved => "improved beyond tolerance: bless the baseline",
            }
        );
        say_raw!("{}", baseline::table(&rows, width()));
        say!();
        worst = worst.max(outcome);
    }
    for (plant, rows, why) in &not_checked {
        // Two lines, so that the reason fits 80 columns.
        say!("{plant}: {rows} stored rows not checked:\n  {why}");
    }
    Ok(match worst {
        baseline::Outcome::Holds => Outcome::Success,
        baseline::Outcome::Regressed => Outcome::Regressed,
        baseline::Outcome::Improved => Outcome::Improved,
    })
}

/// `freefloat bless`: the named scenarios' baselines rewritten from a fresh run, with what
/// moved printed; the rows of engines this build leaves out kept as they were.
pub fn bless(args: CheckArgs) -> Result<Outcome> {
    if args.scenarios.is_empty() {
        bail!("bless one scenario at a time: name it");
    }
    let (tolerances, tolerances_file) = tolerances(&args)?;
    let work = read_work(&args)?;
    for (i, w) in work.iter().enumerate() {
        if let Some(first) = work[..i].iter().find(|o| o.sc.name == w.sc.name) {
            bail!(
                "{} and {} both name their scenario '{}': blessing both would write one \
                 baseline, {}, twice and keep only the second; give each scenario its own name \
                 (nothing was run)",
                first.spec,
                w.spec,
                w.sc.name,
                w.path.display()
            );
        }
    }
    // The baselines are staged before anything runs, as one set: none may replace a file the
    // blessing reads (a scenario, its URDF and meshes, the tolerances).
    let mut files = OutputSet::new();
    for w in &work {
        for (path, what) in w.sc.inputs() {
            files.guard(&path, what);
        }
    }
    if let Some(path) = &tolerances_file {
        files.guard(path, "the tolerances file");
    }
    let staged = work
        .iter()
        .map(|w| files.stage(&w.path, "--baselines"))
        .collect::<Result<Vec<_>, _>>()?;
    for ((w, report), staged) in work.iter().zip(reports(&work, args.threads)?).zip(&staged) {
        let report = report?;
        let mut fresh = baseline::baseline_of(&report, &tolerances);
        match &w.stored {
            Some(old) => {
                for k in baseline::keep_not_built(&mut fresh, old, &report) {
                    say!(
                        "{}: {}: {} stored rows kept as they were, not run:\n  {}",
                        w.sc.name,
                        k.plant,
                        k.rows,
                        k.why
                    );
                }
                let moved: Vec<_> = baseline::check(old, &report, &tolerances)
                    .into_iter()
                    .filter(|r| r.baseline.to_bits() != r.now.to_bits())
                    .collect();
                say!(
                    "{}: {} figure(s) differ from the old baseline",
                    w.sc.name,
                    moved.len()
                );
                if !moved.is_empty() {
                    say_raw!("{}", baseline::table(&moved, width()));
                }
            }
            None => say!("{}: new baseline, {} plants", w.sc.name, fresh.plants.len()),
        }
        write_new(
            staged,
            (serde_json::to_string_pretty(&fresh)? + "\n").as_bytes(),
        )?;
    }
    if interrupted() {
        return Err(Interrupted.into());
    }
    commit(files)?;
    for w in &work {
        say!("wrote {}", w.path.display());
    }
    Ok(Outcome::Success)
}
