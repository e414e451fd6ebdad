//! Regression baselines: the headline figures of a scenario's report, stored as JSON in
//! `validation/baselines/<scenario>.json`, and the check of a new report against them with the
//! per-figure tolerances of `validation/tolerances.toml`.
//!
//! A figure holds when `|now - baseline| <= max(rel * |baseline|, abs)`. Outside that band an
//! error-like figure (`sense = "lower"`) has *regressed* when it grew and *improved* when it
//! shrank; a figure that is a fingerprint of the model (`sense = "both"`, e.g. the smallest
//! singular value of J*) has *changed*, which counts as a regression. Improvements are
//! reported too, so baselines stay honest: bless them.

use super::report::{fmt_num, Report};
use super::table::{Align, Table};
use crate::analysis::{FigureId, Sense};
use crate::plant::registry;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a baseline or a tolerances file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not valid TOML / JSON of the expected shape.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// A tolerance breaks a rule.
    #[error("{path}: {field}: {rule}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The offending key, e.g. `figures.gjm_prediction_error_median.rel`.
        field: String,
        /// The rule broken.
        rule: String,
    },
}

/// The stored figures of one scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// Scenario name.
    pub scenario: String,
    /// freefloat version that wrote it.
    pub freefloat_version: String,
    /// The settings of the run (engine, delays, substeps).
    pub settings: serde_json::Value,
    /// Figures per plant: `plants[plant][figure] = {value, unit}`.
    pub plants: BTreeMap<String, BTreeMap<String, StoredFigure>>,
}

/// A figure as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredFigure {
    /// The value.
    pub value: f64,
    /// Its unit.
    pub unit: String,
}

/// The tolerance of one figure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    /// Relative band.
    #[serde(default)]
    pub rel: f64,
    /// Absolute band (a floor for figures that sit at round-off).
    #[serde(default)]
    pub abs: f64,
    /// Which way the figure may move: the registry's; a file may restate it but not
    /// contradict it.
    #[serde(default)]
    pub sense: Option<Sense>,
}

/// The project's tolerances file, built into the binary ([`Tolerances::built_in`]).
pub const BUILT_IN_TOLERANCES: &str = include_str!("../../validation/tolerances.toml");

/// How the built-in tolerances are named in messages.
pub const BUILT_IN_TOLERANCES_NAME: &str = "<built-in validation/tolerances.toml>";

/// The tolerances file: a band per figure name, and per-scenario overrides.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerances {
    /// `figures.NAME`: the band of every plant's figure NAME. Only these figures are
    /// baselined.
    pub figures: BTreeMap<String, Tolerance>,
    /// `plants.PLANT.NAME`: the band for one plant's figure (e.g. the analytic plant's
    /// round-off figures).
    #[serde(default)]
    pub plants: BTreeMap<String, BTreeMap<String, Tolerance>>,
    /// `scenarios.SCENARIO.NAME`: an override for one scenario.
    #[serde(default)]
    pub scenarios: BTreeMap<String, BTreeMap<String, Tolerance>>,
}

impl Tolerances {
    /// Reads and checks a tolerances file: every key names a figure of the registry, every
    /// band is finite and >= 0, and a restated sense agrees with the registry's.
    pub fn from_file(path: &Path) -> Result<Self, BaselineError> {
        let text = crate::scenario::read::read_text_capped(
            path,
            crate::scenario::read::TOLERANCES_MAX_BYTES,
            "tolerances",
        )
        .map_err(|source| BaselineError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_text(&text, path)
    }

    /// The tolerances built into the binary: the project's `validation/tolerances.toml` as it
    /// was when the binary was built, so that `check` and `bless` work outside the repository.
    pub fn built_in() -> Result<Self, BaselineError> {
        Self::from_text(BUILT_IN_TOLERANCES, Path::new(BUILT_IN_TOLERANCES_NAME))
    }

    /// [`Tolerances::from_file`] of a text already read; `path` names it in errors.
    pub fn from_text(text: &str, path: &Path) -> Result<Self, BaselineError> {
        let t: Tolerances = toml::from_str(text).map_err(|e| BaselineError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let invalid = |field: String, rule: String| BaselineError::Invalid {
            path: path.to_path_buf(),
            field,
            rule,
        };
        let sections = std::iter::once(("figures".to_string(), &t.figures))
            .chain(t.plants.iter().map(|(p, m)| (format!("plants.{p}"), m)))
            .chain(
                t.scenarios
                    .iter()
                    .map(|(s, m)| (format!("scenarios.{s}"), m)),
            );
        for (section, map) in sections {
            for (name, tol) in map {
                let field = format!("{section}.{name}");
                let Some(id) = FigureId::from_name(name) else {
                    return Err(invalid(
                        field,
                        format!(
                            "no figure is called '{name}' (the figures are: {})",
                            crate::analysis::FIGURES
                                .iter()
                                .map(|f| f.name)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ));
                };
                if !(tol.rel.is_finite() && tol.rel >= 0.0 && tol.abs.is_finite() && tol.abs >= 0.0)
                {
                    return Err(invalid(field, "rel and abs must be finite and >= 0".into()));
                }
                if let Some(sense) = tol.sense {
                    if sense != id.def().sense {
                        return Err(invalid(
                            format!("{field}.sense"),
                            format!(
                                "'{name}' is a figure of sense {:?}, not {sense:?}",
                                id.def().sense
                            ),
                        ));
                    }
                }
            }
        }
        if t.figures.is_empty() {
            return Err(invalid(
                "figures".into(),
                "no figure is baselined: a check would check nothing".into(),
            ));
        }
        Ok(t)
    }

    /// The tolerance of `figure` of `plant` in `scenario`: scenario override, then plant, then
    /// the figure's default.
    pub fn get(&self, scenario: &str, plant: &str, figure: &str) -> Option<Tolerance> {
        self.scenarios
            .get(scenario)
            .and_then(|m| m.get(figure))
            .or_else(|| self.plants.get(plant).and_then(|m| m.get(figure)))
            .or_else(|| self.figures.get(figure))
            .copied()
    }
}

/// The baseline of a report: every figure named in the tolerances, for every plant.
pub fn baseline_of(report: &Report, tolerances: &Tolerances) -> Baseline {
    let mut plants = BTreeMap::new();
    for (plant, figs) in &report.plants {
        let mut m = BTreeMap::new();
        for (def, value) in figs.iter() {
            if tolerances.figures.contains_key(def.name) {
                m.insert(
                    def.name.to_string(),
                    StoredFigure {
                        value,
                        unit: def.unit.to_string(),
                    },
                );
            }
        }
        plants.insert(plant.clone(), m);
    }
    Baseline {
        scenario: report.scenario.clone(),
        freefloat_version: env!("CARGO_PKG_VERSION").to_string(),
        settings: report.settings.clone(),
        plants,
    }
}

/// The verdict on one figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Within its band.
    Holds,
    /// Worse than the baseline beyond its band.
    Regressed,
    /// A model fingerprint moved beyond its band.
    Changed,
    /// Better than the baseline beyond its band: bless to keep the baseline honest.
    Improved,
    /// In the baseline but not in the new report (or the other way round).
    Missing,
}

/// One row of the check's table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// The plant.
    pub plant: String,
    /// The figure.
    pub figure: String,
    /// Its unit.
    pub unit: String,
    /// The stored value.
    pub baseline: f64,
    /// The value now.
    pub now: f64,
    /// The band: `max(rel |baseline|, abs)`.
    pub allowed: f64,
    /// The verdict.
    pub verdict: Verdict,
}

/// The stored rows of a plant this binary was built without: not checked, and kept verbatim by
/// a blessing (a build without the `mujoco` feature must neither fail on nor drop them).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NotBuilt {
    /// The plant.
    pub plant: String,
    /// How many stored figures of it were not checked.
    pub rows: usize,
    /// Why the plant is not in this build (the registry's reason).
    pub why: &'static str,
}

/// Whether the stored rows of `plant` are left alone: the report does not carry the plant and
/// the registry names it as left out of this build. A plant that is neither built nor known is
/// not skipped: its rows are [`Verdict::Missing`].
fn skipped(plant: &str, report: &Report) -> Option<&'static str> {
    if report.plant(plant).is_some() {
        return None;
    }
    registry::not_built(plant)
}

/// The plants of `baseline` whose rows [`check`] skips because this binary was built without
/// them, with the number of stored rows of each.
pub fn not_built(baseline: &Baseline, report: &Report) -> Vec<NotBuilt> {
    baseline
        .plants
        .iter()
        .filter_map(|(plant, figs)| {
            skipped(plant, report).map(|why| NotBuilt {
                plant: plant.clone(),
                rows: figs.len(),
                why,
            })
        })
        .collect()
}

/// Copies into `fresh` (a blessing's new baseline) the rows of every plant of `old` that this
/// binary was built without, verbatim, with the plant's entry of `settings.plants`; returns
/// what was kept. The other plants' rows are `fresh`'s own.
pub fn keep_not_built(fresh: &mut Baseline, old: &Baseline, report: &Report) -> Vec<NotBuilt> {
    let kept = not_built(old, report);
    for k in &kept {
        fresh
            .plants
            .insert(k.plant.clone(), old.plants[&k.plant].clone());
        let stored = old.settings.get("plants").and_then(|p| p.get(&k.plant));
        if let (Some(stored), Some(plants)) = (
            stored,
            fresh
                .settings
                .get_mut("plants")
                .and_then(|p| p.as_object_mut()),
        ) {
            plants.insert(k.plant.clone(), stored.clone());
        }
    }
    kept
}

/// Compares `report` against `baseline` figure by figure. The stored rows of a plant this
/// binary was built without are skipped ([`not_built`] lists them).
pub fn check(baseline: &Baseline, report: &Report, tolerances: &Tolerances) -> Vec<Row> {
    let mut rows = Vec::new();
    let now: BTreeMap<&str, BTreeMap<&str, (f64, &str)>> = report
        .plants
        .iter()
        .map(|(p, f)| {
            (
                p.as_str(),
                f.iter().map(|(d, v)| (d.name, (v, d.unit))).collect(),
            )
        })
        .collect();
    for (plant, figs) in &baseline.plants {
        if skipped(plant, report).is_some() {
            continue;
        }
        for (name, stored) in figs {
            let tol = tolerances
                .get(&baseline.scenario, plant, name)
                .unwrap_or(Tolerance {
                    rel: 0.0,
                    abs: 0.0,
                    sense: None,
                });
            let sense = FigureId::from_name(name)
                .map(|id| id.def().sense)
                .unwrap_or(Sense::Both);
            let allowed = (tol.rel * stored.value.abs()).max(tol.abs);
            let value = now
                .get(plant.as_str())
                .and_then(|m| m.get(name.as_str()))
                .map(|f| f.0);
            let (now_value, verdict) = match value {
                None => (f64::NAN, Verdict::Missing),
                Some(v) => {
                    let d = v - stored.value;
                    let verdict = if v.is_nan() || d.abs() > allowed {
                        match sense {
                            _ if v.is_nan() => Verdict::Regressed,
                            Sense::Both => Verdict::Changed,
                            Sense::Lower if d > 0.0 => Verdict::Regressed,
                            Sense::Lower => Verdict::Improved,
                        }
                    } else {
                        Verdict::Holds
                    };
                    (v, verdict)
                }
            };
            rows.push(Row {
                plant: plant.clone(),
                figure: name.clone(),
                unit: stored.unit.clone(),
                baseline: stored.value,
                now: now_value,
                allowed,
                verdict,
            });
        }
    }
    for (plant, figs) in &now {
        for name in figs.keys() {
            let known = baseline
                .plants
                .get(*plant)
                .is_some_and(|m| m.contains_key(*name));
            if !known && tolerances.figures.contains_key(*name) {
                rows.push(Row {
                    plant: plant.to_string(),
                    figure: name.to_string(),
                    unit: figs[name].1.to_string(),
                    baseline: f64::NAN,
                    now: figs[name].0,
                    allowed: f64::NAN,
                    verdict: Verdict::Missing,
                });
            }
        }
    }
    rows
}

/// The table of a check in at most `width` columns: one row per figure, grouped by plant.
pub fn table(rows: &[Row], width: usize) -> String {
    let mut t = Table::new(["figure", "unit", "baseline", "now", "allowed", "verdict"])
        .align(1, Align::Left);
    let mut plant = "";
    for r in rows {
        if r.plant != plant {
            plant = &r.plant;
            t.row([format!("{plant}:")]);
        }
        let v = match r.verdict {
            Verdict::Holds => "holds",
            Verdict::Regressed => "REGRESSED",
            Verdict::Changed => "CHANGED",
            Verdict::Improved => "IMPROVED",
            Verdict::Missing => "MISSING",
        };
        t.row([
            format!("  {}", r.figure),
            r.unit.clone(),
            fmt_num(r.baseline),
            fmt_num(r.now),
            fmt_num(r.allowed),
            v.to_string(),
        ]);
    }
    t.render(width)
}

/// Overall outcome of a check, from best to worst.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Outcome {
    /// Every figure holds.
    Holds,
    /// Nothing regressed but some figure improved beyond its band.
    Improved,
    /// Some figure regressed, changed or is missing.
    Regressed,
}

/// The outcome of a set of rows.
pub fn outcome(rows: &[Row]) -> Outcome {
    if rows.iter().any(|r| {
        matches!(
            r.verdict,
            Verdict::Regressed | Verdict::Changed | Verdict::Missing
        )
    }) {
        Outcome::Regressed
    } else if rows.iter().any(|r| r.verdict == Verdict::Improved) {
        Outcome::Improved
    } else {
        Outcome::Holds
    }
}
