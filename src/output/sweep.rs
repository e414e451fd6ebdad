//! A sweep's outputs from the report of each variant (exactly `freefloat run`'s): the CSV with one
//! row per variant, and one SVG plot per headline figure against the first varied field.
//!
//! * CSV (`<scenario>.sweep.csv`): `variant`, the varied fields (their TOML paths; with random
//!   initial configurations also `initial` and every joint's coordinate field), `status` (`ok`
//!   or the variant's error), then `<plant>.<figure> [<unit>]` for each plant of the run and
//!   each headline figure of the registry. Rows in grid order; figures with full precision
//!   (`{:?}` reads back to the same bits), empty for a failed variant; fields quoted as
//!   RFC 4180 says when they hold a comma, a quote or a line break.
//! * Plots (`<scenario>.sweep-<figure>.svg`): the figure against the first varied field, one
//!   curve per plant in its registry colour. When other fields are varied, one curve per
//!   combination of their values (lighter and dashed in turn), up to
//!   [`MAX_CURVES_PER_PLANT`]; beyond that, and over random initial configurations, the median
//!   with a min-max band. The y axis is logarithmic when the positive values span more than
//!   two decades (zeros are then left out, and a curve that is all zero says so).

use super::csv::line;
use super::plots::{sweep_plot, PlotError, SweepSeries};
use super::report::Report;
use crate::analysis::{FigureDef, FigureId, FIGURES};
use crate::plant::{registry, PlantKind};
use crate::run::sweep::{Plan, Variant};
use std::path::PathBuf;

/// Most curves of one plant in a sweep plot; more combinations of the other varied fields are
/// drawn as a median and a band.
pub const MAX_CURVES_PER_PLANT: usize = 6;

/// A variant's outcome: its report, or why its run failed.
pub type Outcome = Result<Report, String>;

/// The headline figures, in registry order.
pub fn headline_figures() -> impl Iterator<Item = &'static FigureDef> {
    FIGURES.iter().filter(|f| f.headline)
}

/// The plants of a run on `engines`, in run order: the reference, then the engines.
pub fn run_plants(engines: &[&'static PlantKind]) -> Vec<&'static PlantKind> {
    std::iter::once(registry::reference())
        .chain(engines.iter().copied())
        .collect()
}

/// The CSV's file name.
pub fn csv_name(scenario: &str) -> String {
    format!("{scenario}.sweep.csv")
}

/// The file name of the plot of `figure`.
pub fn plot_name(scenario: &str, figure: FigureId) -> String {
    format!("{scenario}.sweep-{}.svg", figure.name())
}

/// The value of `figure` for `plant` in an outcome (`None`: the variant failed).
fn value(o: &Outcome, plant: &str, figure: FigureId) -> Option<f64> {
    o.as_ref().ok()?.plant(plant)?.get(figure)
}

/// The CSV's first line: the column names.
pub fn csv_header(plan: &Plan, plants: &[&PlantKind]) -> String {
    let mut header = vec!["variant".to_string()];
    header.extend(plan.columns());
    header.push("status".into());
    for p in plants {
        for f in headline_figures() {
            header.push(format!("{}.{} [{}]", p.name, f.name, f.unit));
        }
    }
    line(&header)
}

/// The CSV line of variant `v` of `plan`: its index, its cells, `status` (`ok` or the error,
/// on one line) and `figures` (each plant's headline figures in order; `None` is empty).
pub(crate) fn csv_row(plan: &Plan, v: &Variant, status: &str, figures: &[Option<f64>]) -> String {
    let mut row = vec![v.index.to_string()];
    row.extend(plan.cells(v));
    row.push(status.to_string());
    row.extend(
        figures
            .iter()
            .map(|x| x.map_or(String::new(), |x| format!("{x:?}"))),
    );
    line(&row)
}

/// The sweep's CSV; `outcomes` in grid order, one per variant of `plan`.
pub fn sweep_csv(plan: &Plan, plants: &[&PlantKind], outcomes: &[Outcome]) -> String {
    let mut out = csv_header(plan, plants);
    for (v, o) in plan.variants.iter().zip(outcomes) {
        let status = match o {
            Ok(_) => "ok".into(),
            Err(e) => e.replace(['\n', '\r'], " "),
        };
        let figures: Vec<Option<f64>> = plants
            .iter()
            .flat_map(|p| headline_figures().map(move |f| value(o, p.name, f.id)))
            .collect();
        out.push_str(&csv_row(plan, v, &status, &figures));
    }
    out
}

/// The middle value of `v` (the mean of the two middle ones for an even count); `v` non-empty.
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The curves of one figure's plot, the note under its title, and whether its y axis is
/// logarithmic.
fn figure_series(
    plan: &Plan,
    plants: &[&PlantKind],
    values: &FigureValues,
    figure: FigureId,
) -> (Vec<SweepSeries>, String, bool) {
    let with_axes = !plan.axes.is_empty();
    // x: the first varied field, or the initial configuration without one.
    let x_of = |i: usize| {
        let v = &plan.variants[i];
        if with_axes {
            plan.value(v, 0)
        } else {
            v.initial.unwrap_or(0) as f64
        }
    };
    let mut xs: Vec<f64> = (0..plan.len()).map(x_of).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    // Curves: one per combination of the other varied fields, unless there are too many.
    let others = &plan.axes[plan.axes.len().min(1)..];
    let combinations: usize = others.iter().map(|a| a.values.len()).product();
    let merged = combinations > MAX_CURVES_PER_PLANT;
    let groups = if merged { 1 } else { combinations };
    let group_of = |i: usize| -> usize {
        if merged {
            return 0;
        }
        let v = &plan.variants[i];
        let mut g = 0;
        for (a, &k) in others.iter().zip(v.point.get(1..).unwrap_or(&[])).rev() {
            g = g * a.values.len() + k;
        }
        g
    };
    // The variants at each (curve, x).
    let mut at: Vec<Vec<usize>> = vec![Vec::new(); groups * xs.len()];
    for i in 0..plan.len() {
        let k = xs.partition_point(|x| x.total_cmp(&x_of(i)).is_lt());
        at[group_of(i) * xs.len() + k].push(i);
    }
    let random = plan.initials.as_ref().filter(|_| with_axes);
    let banded = merged || random.is_some();
    let mut series = Vec::new();
    let mut positive = Vec::new();
    for p in plants {
        for g in 0..groups {
            let mut line = Vec::new();
            let mut band = Vec::new();
            for (k, &x) in xs.iter().enumerate() {
                let mut vals: Vec<f64> = at[g * xs.len() + k]
                    .iter()
                    .filter_map(|&i| values(i, p.name, figure))
                    .filter(|v| v.is_finite())
                    .collect();
                positive.extend(vals.iter().copied().filter(|v| *v > 0.0));
                if vals.is_empty() {
                    line.push((x, f64::NAN));
                    if banded {
                        band.push((x, f64::NAN, f64::NAN));
                    }
                    continue;
                }
                let m = median(&mut vals);
                line.push((x, m));
                if banded {
                    band.push((x, vals[0], vals[vals.len() - 1]));
                }
            }
            let mut label = p.name.to_string();
            if !merged && !others.is_empty() {
                // The values of the other fields that make this group.
                let mut rest = g;
                for a in others {
                    let k = rest % a.values.len();
                    rest /= a.values.len();
                    label.push_str(&format!(", {}={}", a.field, a.format(a.values[k])));
                }
            }
            series.push(SweepSeries {
                label,
                color: crate::output::palette::color(p),
                shade: g,
                shades: groups,
                line,
                band,
                joined: with_axes,
            });
        }
    }
    let mut note = String::new();
    if banded {
        let mut over = Vec::new();
        if merged {
            let fields: Vec<&str> = others.iter().map(|a| a.field.as_str()).collect();
            over.push(match fields.len() {
                1 => format!("{combinations} values of {}", fields[0]),
                _ => format!("{combinations} combinations of {}", fields.join(", ")),
            });
        }
        if let Some(r) = random {
            over.push(format!("{} initial configurations", r.configurations.len()));
        }
        note = format!("lines: median; bands: min to max over {}", over.join(" x "));
    }
    let lo = positive.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = positive.iter().copied().fold(0.0, f64::max);
    let log = lo.is_finite() && hi / lo > 100.0;
    if log {
        for s in &mut series {
            if !s.line.iter().any(|p| p.1 > 0.0) {
                let zero = s.line.iter().any(|p| p.1 == 0.0);
                s.label.push_str(if zero {
                    " (0: off the log scale)"
                } else {
                    " (no value)"
                });
            }
        }
    }
    (series, note, log)
}

/// The value of a headline figure of a plant in a variant (by its position in the plan):
/// `None` when the variant failed or the plant has no such figure.
pub type FigureValues<'a> = dyn Fn(usize, &str, FigureId) -> Option<f64> + 'a;

/// Writes the plot of each headline figure to its path in `paths` (`(figure, staged path)`).
pub fn write_sweep_plots(
    paths: &[(FigureId, PathBuf)],
    scenario: &str,
    plan: &Plan,
    plants: &[&PlantKind],
    outcomes: &[Outcome],
) -> Result<(), PlotError> {
    let values = |i: usize, plant: &str, figure: FigureId| value(&outcomes[i], plant, figure);
    write_sweep_plots_of(paths, scenario, plan, plants, &values)
}

/// [`write_sweep_plots`] from the figures alone (as a merge of shards reads them back from
/// the CSV, where `{:?}` gave every bit): the same plots for the same figures.
pub fn write_sweep_plots_of(
    paths: &[(FigureId, PathBuf)],
    scenario: &str,
    plan: &Plan,
    plants: &[&PlantKind],
    values: &FigureValues,
) -> Result<(), PlotError> {
    let x_desc = match plan.axes.first() {
        Some(a) => match a.unit {
            Some(u) => format!("{} [{u}]", a.field),
            None => a.field.clone(),
        },
        None => "initial configuration".into(),
    };
    for (figure, path) in paths {
        let (series, note, log) = figure_series(plan, plants, values, *figure);
        let def = figure.def();
        let title = format!(
            "{scenario}: {} against {x_desc}{}",
            def.name,
            if log { " (log scale)" } else { "" }
        );
        let y_desc = format!("{} [{}]", def.name, def.unit);
        sweep_plot(path, &title, &note, &x_desc, &y_desc, log, &series)?;
    }
    Ok(())
}
