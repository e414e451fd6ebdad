//! A sharded sweep's partial CSVs and their merge (`freefloat sweep --shard K/N`, `freefloat
//! sweep --merge PARTS...`): every part carries what a merge needs to check that it belongs,
//! and the merge joins the parts into exactly the file an unsharded sweep writes, byte for
//! byte, or refuses them, naming the file and the rule.
//!
//! A part (`<scenario>.sweep.part-K-of-N.csv`) is the sweep's CSV ([`super::sweep`]) with only
//! the rows of shard K (variant `i` when `i mod N = K - 1`, see [`crate::run::shard`]), each
//! row exactly as the unsharded CSV writes it, after two comment lines:
//!
//! ```text
//! # freefloat sweep part 2/3 of ro.sweep.csv: join the 3 parts with `freefloat sweep --merge`
//! # {"format":1,"version":"0.1.0","revision":"1a2b3c4d5e6f","shard":2,"shards":3,...}
//! variant,...,status,...
//! 1,...
//! ```
//!
//! The second line is a [`PartHeader`]: the program's version and git revision, K and N, the
//! sweep's command (scenario, `--set`, `--vary`, `--random-initial`, `--seed`, `--engine`,
//! `--replay`, from which the merge rebuilds the grid), a fingerprint of the scenario as loaded
//! ([`scenario_fingerprint`]) and of the whole grid ([`grid_fingerprint`]), the grid's size,
//! the number of rows the part holds and the CRC-32 of its CSV lines. The fingerprints are
//! CRC-32s: they catch parts of another sweep or a damaged file, not a forger.
//!
//! A merge is four checks, each naming the part and the rule, before anything is written:
//! [`read_part`] (each part alone: a bounded regular file, its header, its CRC, exactly shard
//! K's rows), [`check_parts`] (together: one version, one N, one scenario and grid, every
//! shard once), [`check_rebuilt`] (against the grid rebuilt from their command: the scenario
//! unchanged, the same grid and columns) and [`Merged::new`] (every row is the line the
//! unsharded sweep writes for its variant, rebuilt from the grid and the row's own cells).

use super::sweep::{csv_header, csv_row, headline_figures};
use crate::analysis::FigureId;
use crate::plant::PlantKind;
use crate::run::shard::Shard;
use crate::run::sweep::{Plan, MAX_VARIANTS};
use crate::run::Mode;
use crate::scenario::read::read_capped;
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Version of the part format; a part of another format is refused.
pub const PART_FORMAT: u32 = 1;

/// Largest part a merge reads \[bytes\]: a row is a few hundred bytes and a sweep at most
/// [`crate::run::sweep::MAX_VARIANTS`] rows, so a bigger file is not a part.
pub const MAX_PART_BYTES: u64 = 64 << 20;

/// What the first comment line of a part starts with.
const MAGIC: &str = "# freefloat sweep part ";

/// The sweep command a part was run by: what the merge needs to rebuild the grid.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SweepCommand {
    /// The scenario file or preset, as given.
    pub scenario: String,
    /// The `--set` overrides of every variant.
    pub set: Vec<String>,
    /// The `--vary` ranges, in order.
    pub vary: Vec<String>,
    /// `--random-initial COUNT`.
    pub random_initial: Option<usize>,
    /// `--seed`.
    pub seed: u64,
    /// `--engine`, as `none` or the comma-separated engine names.
    pub engines: String,
    /// `--replay`.
    pub replay: bool,
}

/// The header of a part (its second line, JSON). See the [module documentation](self).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PartHeader {
    /// [`PART_FORMAT`].
    pub format: u32,
    /// The version of the program that wrote it.
    pub version: String,
    /// The git revision it was built from.
    pub revision: String,
    /// K, from 1.
    pub shard: usize,
    /// N.
    pub shards: usize,
    /// The sweep's command.
    pub command: SweepCommand,
    /// [`scenario_fingerprint`] of the scenario as loaded with the base `--set`s.
    pub scenario_fingerprint: String,
    /// [`grid_fingerprint`] of the whole grid.
    pub grid_fingerprint: String,
    /// Variants of the whole grid.
    pub variants: usize,
    /// Rows this part holds (those of shard K, ascending).
    pub rows: usize,
    /// CRC-32 of the part's CSV lines (the column names and the rows, as bytes).
    pub rows_crc32: String,
}

/// A part read back and checked on its own: its header, its column line and its rows.
#[derive(Debug, Clone)]
pub struct Part {
    /// Where it was read from.
    pub path: PathBuf,
    /// Its header.
    pub header: PartHeader,
    /// The CSV's first line, `\n` included.
    pub columns: String,
    /// `(variant index, the row with its \n)`, ascending.
    pub rows: Vec<(usize, String)>,
}

/// Why parts cannot be merged. Nothing is written when they cannot.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// One part breaks a rule on its own or against another.
    #[error("{}: {rule}", path.display())]
    Part {
        /// The part.
        path: PathBuf,
        /// The rule broken.
        rule: String,
    },
    /// The parts as a set (a shard missing).
    #[error("{0}")]
    Set(String),
}

fn crc(bytes: &[u8]) -> String {
    format!("{:08x}", crc32fast::hash(bytes))
}

/// The fingerprint of a scenario: the CRC-32 of everything a run uses (name, model, initial
/// state, controller, plants' settings, agreement target, limit policies, samples), each `{:?}`-printed, which
/// gives every bit of every number. Where it was read from is not part of it.
pub fn scenario_fingerprint(sc: &Scenario) -> String {
    let text = format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{}",
        sc.name,
        sc.system,
        sc.initial,
        sc.initial_written,
        sc.control,
        sc.plants,
        sc.agreement_target,
        sc.limits,
        sc.samples
    );
    crc(text.as_bytes())
}

/// The fingerprint of a whole grid: the CRC-32 of the CSV's column names, every variant's
/// overrides in grid order and the mode.
pub fn grid_fingerprint(plan: &Plan, plants: &[&PlantKind], mode: Mode) -> String {
    let mut text = csv_header(plan, plants);
    for v in &plan.variants {
        text.push_str(&v.assignments());
        text.push('\n');
    }
    text.push_str(mode.name());
    crc(text.as_bytes())
}

/// The file name of part `shard` of the sweep of `scenario`.
pub fn part_name(scenario: &str, shard: Shard) -> String {
    format!(
        "{scenario}.sweep.part-{}-of-{}.csv",
        shard.index, shard.count
    )
}

/// The text of a part: the two comment lines, then `csv` (the shard's CSV as
/// [`super::sweep::sweep_csv`] writes it for the shard's plan). `header.rows_crc32` is
/// computed here.
pub fn part_text(mut header: PartHeader, scenario: &str, csv: &str) -> Result<String, MergeError> {
    header.rows_crc32 = crc(csv.as_bytes());
    let json = serde_json::to_string(&header).map_err(|e| MergeError::Set(e.to_string()))?;
    Ok(format!(
        "{MAGIC}{}/{} of {}: join the {} parts with `freefloat sweep --merge`\n# {json}\n{csv}",
        header.shard,
        header.shards,
        super::sweep::csv_name(scenario),
        header.shards
    ))
}

/// Reads a part and checks it on its own: a regular file within [`MAX_PART_BYTES`], UTF-8,
/// the part's two comment lines, a header of this format, K within N within
/// [`crate::run::shard::MAX_SHARDS`], a grid within [`MAX_VARIANTS`], its CSV lines matching
/// their CRC-32, and exactly the rows of shard K, in ascending order, each ended by `\n`.
pub fn read_part(path: &Path) -> Result<Part, MergeError> {
    let err = |rule: String| MergeError::Part {
        path: path.to_path_buf(),
        rule,
    };
    let bytes = read_capped(path, MAX_PART_BYTES, "sweep part")
        .map_err(|e| err(format!("cannot be read: {e}")))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| err("is not UTF-8 text: not a sweep part (damaged?)".into()))?;
    let not_part = || {
        err(format!(
            "is not a sweep part: it must start with '{}' and a '# {{...}}' header line, as \
             `freefloat sweep --shard K/N` writes it",
            MAGIC.trim_end()
        ))
    };
    if !text.starts_with(MAGIC) {
        return Err(not_part());
    }
    let cut = || err("damaged: cut short before the end of its header line".into());
    let (_, rest) = text.split_once('\n').ok_or_else(cut)?;
    let (second, csv) = rest.split_once('\n').ok_or_else(cut)?;
    let json = second.strip_prefix("# ").ok_or_else(not_part)?;
    let header: PartHeader = serde_json::from_str(json).map_err(|e| {
        err(format!(
            "damaged: its header line is not a part's header: {e}"
        ))
    })?;
    if header.format != PART_FORMAT {
        return Err(err(format!(
            "is a part of format {}, this program reads format {PART_FORMAT}: merge with the \
             program that ran the shards",
            header.format
        )));
    }
    let shard = Shard::new(header.shard, header.shards).map_err(|rule| {
        err(format!(
            "damaged: its header says shard {}/{}: {rule}",
            header.shard, header.shards
        ))
    })?;
    if header.variants == 0 || header.variants > MAX_VARIANTS {
        return Err(err(format!(
            "damaged: its header says the grid has {} variants, a sweep has 1 to {MAX_VARIANTS}",
            header.variants
        )));
    }
    let found = crc(csv.as_bytes());
    if found != header.rows_crc32 {
        return Err(err(format!(
            "damaged: the CRC-32 of its CSV lines is {found}, its header says {} (cut short or \
             edited since it was written)",
            header.rows_crc32
        )));
    }
    let mut lines = csv.split_inclusive('\n');
    let columns = lines.next().unwrap_or_default().to_string();
    let expected: Vec<usize> = shard.indices(header.variants).collect();
    let rows: Vec<(usize, String)> = lines
        .map(|l| {
            let index = l.split(',').next().and_then(|c| c.parse::<usize>().ok());
            (index.unwrap_or(usize::MAX), l.to_string())
        })
        .collect();
    let indices: Vec<usize> = rows.iter().map(|(i, _)| *i).collect();
    let whole = columns.ends_with('\n') && rows.iter().all(|(_, r)| r.ends_with('\n'));
    if !whole || indices.len() != header.rows || indices != expected {
        return Err(err(format!(
            "damaged: shard {shard} of a grid of {} variants holds {} rows (those of the \
             variants i with i mod {} = {}, ascending, each a whole line), its header says {} \
             and it has {}{}",
            header.variants,
            expected.len(),
            shard.count,
            shard.index - 1,
            header.rows,
            rows.len(),
            if whole { "" } else { ", the last cut short" }
        )));
    }
    Ok(Part {
        path: path.to_path_buf(),
        header,
        columns,
        rows,
    })
}

/// Checks that `parts` are the N shards of one sweep, each once, written by this program
/// (`version`, `revision`).
pub fn check_parts(parts: &[Part], version: &str, revision: &str) -> Result<(), MergeError> {
    let Some(first) = parts.first() else {
        return Err(MergeError::Set("--merge: give the parts to merge".into()));
    };
    let part_err = |p: &Part, rule: String| MergeError::Part {
        path: p.path.clone(),
        rule,
    };
    for p in parts {
        let h = &p.header;
        if h.version != version || h.revision != revision {
            return Err(part_err(
                p,
                format!(
                    "was written by freefloat {} (revision {}), this is freefloat {version} \
                     (revision {revision}): merge the parts with the program that ran the \
                     shards (another version may compute other figures)",
                    h.version, h.revision
                ),
            ));
        }
    }
    let f = &first.header;
    for p in &parts[1..] {
        let h = &p.header;
        let against = first.path.display();
        if h.shards != f.shards {
            return Err(part_err(
                p,
                format!(
                    "is shard {}/{}, but {against} is shard {}/{}: the parts of one sweep all \
                     have the same N",
                    h.shard, h.shards, f.shard, f.shards
                ),
            ));
        }
        if h.scenario_fingerprint != f.scenario_fingerprint
            || h.command.scenario != f.command.scenario
            || h.command.set != f.command.set
        {
            return Err(part_err(
                p,
                format!(
                    "is a part of another scenario than {against} ('{}' with --set [{}], \
                     fingerprint {}; there '{}' with --set [{}], fingerprint {}): merge only \
                     the parts of one sweep",
                    h.command.scenario,
                    h.command.set.join(" "),
                    h.scenario_fingerprint,
                    f.command.scenario,
                    f.command.set.join(" "),
                    f.scenario_fingerprint
                ),
            ));
        }
        if h.grid_fingerprint != f.grid_fingerprint
            || h.command != f.command
            || h.variants != f.variants
        {
            return Err(part_err(
                p,
                format!(
                    "is a part of another grid than {against} ({} variants, fingerprint {}; \
                     there {} variants, fingerprint {}): merge only the parts of one sweep",
                    h.variants, h.grid_fingerprint, f.variants, f.grid_fingerprint
                ),
            ));
        }
    }
    let mut seen: Vec<Option<&Part>> = vec![None; f.shards];
    for p in parts {
        let k = p.header.shard;
        if let Some(other) = seen[k - 1] {
            return Err(part_err(
                p,
                format!(
                    "is shard {k}/{}, which {} also is: give each shard once",
                    f.shards,
                    other.path.display()
                ),
            ));
        }
        seen[k - 1] = Some(p);
    }
    let missing: Vec<String> = (1..=f.shards)
        .filter(|k| seen[k - 1].is_none())
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        let given: Vec<String> = parts.iter().map(|p| p.path.display().to_string()).collect();
        return Err(MergeError::Set(format!(
            "shard{} {} of {} missing: a merge needs every part, and {} given ({})",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", "),
            f.shards,
            if parts.len() == 1 {
                "only 1 was".to_string()
            } else {
                format!("only {} were", parts.len())
            },
            given.join(", ")
        )));
    }
    Ok(())
}

/// Checks checked `parts` against the grid the merge rebuilt from their command: the scenario
/// as it loads now (its [`scenario_fingerprint`] `scenario`), the grid (`grid`, of
/// [`grid_fingerprint`]), its size (`variants`) and the column names (`columns`) must be those
/// the shards ran.
pub fn check_rebuilt(
    parts: &[Part],
    scenario: &str,
    grid: &str,
    variants: usize,
    columns: &str,
) -> Result<(), MergeError> {
    for p in parts {
        let err = |rule: String| MergeError::Part {
            path: p.path.clone(),
            rule,
        };
        let h = &p.header;
        if h.scenario_fingerprint != scenario {
            return Err(err(format!(
                "its scenario '{}' has changed since the shard ran (fingerprint {} then, {} \
                 now): run the shards again, or merge with the scenario they ran",
                h.command.scenario, h.scenario_fingerprint, scenario
            )));
        }
        if h.grid_fingerprint != grid || h.variants != variants {
            return Err(err(format!(
                "its grid ({} variants, fingerprint {}) is not the one its command gives now \
                 ({variants} variants, fingerprint {grid}): run the shards again",
                h.variants, h.grid_fingerprint
            )));
        }
        if p.columns != columns {
            return Err(err(format!(
                "damaged: its column names are not those of its sweep (expected {:?}, found \
                 {:?})",
                columns.trim_end(),
                p.columns.trim_end()
            )));
        }
    }
    Ok(())
}

/// The cells of a CSV line as [`super::sweep`] writes them (RFC 4180 quoting, no line break
/// inside a cell); `None` when a quote is left open or a quoted cell runs on past its quote.
fn cells_of(line: &str) -> Option<Vec<String>> {
    let mut out = Vec::new();
    let mut chars = line.chars().peekable();
    loop {
        let mut cell = String::new();
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next()? {
                    '"' if chars.peek() == Some(&'"') => {
                        chars.next();
                        cell.push('"');
                    }
                    '"' => break,
                    c => cell.push(c),
                }
            }
            match chars.next() {
                None => {
                    out.push(cell);
                    return Some(out);
                }
                Some(',') => out.push(cell),
                Some(_) => return None,
            }
        } else {
            loop {
                match chars.next() {
                    None => {
                        out.push(cell);
                        return Some(out);
                    }
                    Some(',') => break,
                    Some(c) => cell.push(c),
                }
            }
            out.push(cell);
        }
    }
}

/// The merged sweep: every variant's status and figures, read back from the parts and checked
/// against the grid, row by row. A row is accepted only when the CSV line the unsharded sweep
/// writes for that variant, rebuilt from the grid (the index and the varied values) and the
/// row's status and figures, is the row, byte for byte: a row edited, moved to another
/// variant or holding a figure that is not a number as `{:?}` writes it is refused.
pub struct Merged {
    plants: Vec<&'static str>,
    figures: Vec<FigureId>,
    /// `(status, figures)` per variant, in grid order.
    rows: Vec<(String, Vec<Option<f64>>)>,
    csv: String,
}

impl Merged {
    /// Merges `parts` (checked by [`read_part`], [`check_parts`] and [`check_rebuilt`]) on the
    /// rebuilt `plan` with `plants`.
    pub fn new(
        parts: &[Part],
        plan: &Plan,
        plants: &[&'static PlantKind],
    ) -> Result<Merged, MergeError> {
        let figures: Vec<FigureId> = headline_figures().map(|f| f.id).collect();
        let lead = 1 + plan.columns().len();
        let n = plants.len() * figures.len();
        let mut rows: Vec<Option<(String, Vec<Option<f64>>)>> = vec![None; plan.len()];
        for p in parts {
            for (i, row) in &p.rows {
                let err = |rule: &str| MergeError::Part {
                    path: p.path.clone(),
                    rule: format!("damaged: the row of variant {i} {rule}"),
                };
                let v = plan
                    .variants
                    .get(*i)
                    .filter(|v| v.index == *i)
                    .ok_or_else(|| err("is beyond the grid"))?;
                let cells = cells_of(row.trim_end_matches('\n'))
                    .ok_or_else(|| err("has a quote left open"))?;
                if cells.len() != lead + 1 + n {
                    return Err(err(&format!(
                        "has {} cells, the sweep's rows have {}",
                        cells.len(),
                        lead + 1 + n
                    )));
                }
                let values = cells[lead + 1..]
                    .iter()
                    .map(|c| match c.as_str() {
                        "" => Ok(None),
                        c => c.parse::<f64>().map(Some),
                    })
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|_| err("has a figure that is not a number"))?;
                let status = cells[lead].clone();
                if csv_row(plan, v, &status, &values) != *row {
                    return Err(err(
                        "is not the line the sweep writes for it (its varied values are not the \
                         grid's, or a cell was edited)",
                    ));
                }
                rows[*i] = Some((status, values));
            }
        }
        let rows = rows
            .into_iter()
            .enumerate()
            .map(|(i, r)| r.ok_or_else(|| MergeError::Set(format!("no part holds variant {i}"))))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Merged {
            plants: plants.iter().map(|p| p.name).collect(),
            figures,
            rows,
            csv: merged_csv(parts),
        })
    }

    /// The merged CSV: exactly the file the unsharded sweep writes.
    pub fn csv(&self) -> &str {
        &self.csv
    }

    /// The value of `figure` for `plant` in variant `i` (`None`: the variant failed, or no
    /// value), as the unsharded sweep's plots take it.
    pub fn value(&self, i: usize, plant: &str, figure: FigureId) -> Option<f64> {
        let p = self.plants.iter().position(|q| *q == plant)?;
        let f = self.figures.iter().position(|g| *g == figure)?;
        let (status, values) = self.rows.get(i)?;
        if status != "ok" {
            return None;
        }
        *values.get(p * self.figures.len() + f)?
    }

    /// The variants that failed: `(grid index, the error)`, ascending.
    pub fn failed(&self) -> Vec<(usize, &str)> {
        self.rows
            .iter()
            .enumerate()
            .filter(|(_, (s, _))| s != "ok")
            .map(|(i, (s, _))| (i, s.as_str()))
            .collect()
    }
}

/// The merged CSV: the column names and every part's rows in grid order. `parts` checked by
/// [`check_parts`].
fn merged_csv(parts: &[Part]) -> String {
    let mut rows: Vec<&(usize, String)> = parts.iter().flat_map(|p| &p.rows).collect();
    rows.sort_by_key(|(i, _)| *i);
    let mut out = parts.first().map(|p| p.columns.clone()).unwrap_or_default();
    for (_, r) in rows {
        out.push_str(r);
    }
    out
}
