//! SVG plots equivalent to the paper's Figs. 3-6: the object's attitude, the interest point's
//! displacement and the tracking error of every plant, each figure followed by panels of the
//! differences of every engine to the analytic run, which is what a reader of a
//! cross-validation looks for (the curves themselves coincide to the width of a line).
//!
//! How they are drawn, so that every curve can be seen and read:
//! - colours from the one palette ([`crate::output::palette`]): each plant its registry colour,
//!   the desired course a neutral dark grey;
//! - the reference (the analytic run) is drawn first, wide and translucent, so the engine
//!   curves on top of it leave it visible as a band where they coincide; the desired course is
//!   a thin dashed line on top of everything;
//! - the legend is beside the plot area, never over it, and every legend sample is drawn with
//!   the width, dash and opacity of its curve;
//! - text is written with the generic family `sans-serif` at explicit pixel sizes. The
//!   plotting library's SVG backend writes `<text>` elements and can neither embed a font nor
//!   convert text to outlines, so the generic family is the most robust choice: every SVG
//!   viewer maps it to a font it has, with no font file or font name to go missing.

use crate::control::TaskSpace;
use crate::output::palette;
use crate::output::palette::Rgb;
use crate::run::{Sample, Trajectory};
use crate::se3;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Why a plot could not be written.
#[derive(Debug, thiserror::Error)]
#[error("plot {path}: {message}")]
pub struct PlotError {
    /// The file.
    pub path: PathBuf,
    /// What the plotting library said.
    pub message: String,
}

/// The file names of a scenario's plots: attitude, position, tracking error.
pub fn plot_names(name: &str) -> [String; 3] {
    [
        format!("{name}-attitude.svg"),
        format!("{name}-position.svg"),
        format!("{name}-error.svg"),
    ]
}

/// The one font family of the plots (see the [module documentation](self)).
pub const FONT_FAMILY: &str = "sans-serif";

/// Line width of the reference curve \[px\], drawn beneath the others.
pub const REFERENCE_WIDTH: u32 = 6;
/// Opacity of the reference curve.
pub const REFERENCE_OPACITY: f64 = 0.45;
/// Line width of the engine curves \[px\].
pub const ENGINE_WIDTH: u32 = 2;
/// Dash and gap of dashed curves \[px\].
pub const DASH: (u32, u32) = (7, 4);

const WIDTH: u32 = 1000;
const LEGEND_WIDTH: u32 = 210;
const PANEL_HEIGHT: u32 = 230;

/// How one curve is drawn (and its legend sample with it).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Style {
    color: Rgb,
    width: u32,
    opacity: f64,
    dashed: bool,
}

impl Style {
    fn reference(color: Rgb, dashed: bool) -> Style {
        Style {
            color,
            width: REFERENCE_WIDTH,
            opacity: REFERENCE_OPACITY,
            dashed,
        }
    }

    fn engine(color: Rgb, dashed: bool) -> Style {
        Style {
            color,
            width: ENGINE_WIDTH,
            opacity: 1.0,
            dashed,
        }
    }

    fn desired() -> Style {
        Style {
            color: palette::DESIRED,
            width: 1,
            opacity: 1.0,
            dashed: true,
        }
    }

    fn shape(&self) -> ShapeStyle {
        let [r, g, b] = self.color.to_bytes();
        RGBColor(r, g, b).mix(self.opacity).stroke_width(self.width)
    }
}

struct Curve {
    label: String,
    points: Vec<(f64, f64)>,
    style: Style,
}

struct Panel {
    ylabel: String,
    curves: Vec<Curve>,
}

/// The style of trajectory `i`'s curve: the reference (first) wide beneath, the engines on top.
fn plant_style(i: usize, t: &Trajectory, dashed: bool) -> Style {
    if i == 0 {
        Style::reference(palette::color(t.plant), dashed)
    } else {
        Style::engine(palette::color(t.plant), dashed)
    }
}

/// The series `f` of every trajectory.
fn series(trajs: &[Trajectory], f: &dyn Fn(&Sample) -> f64) -> Vec<Vec<(f64, f64)>> {
    trajs
        .iter()
        .map(|t| t.samples.iter().map(|s| (s.t, f(s))).collect())
        .collect()
}

/// Each engine's series minus the reference's, sample by sample (the plants run in lock-step),
/// times `scale`.
fn differences(all: &[Vec<(f64, f64)>], scale: f64) -> Vec<Vec<(f64, f64)>> {
    all[1..]
        .iter()
        .map(|e| {
            e.iter()
                .zip(&all[0])
                .map(|(&(t, y), &(_, r))| (t, (y - r) * scale))
                .collect()
        })
        .collect()
}

/// Writes the paper-equivalent plots of `trajs` to `paths` (as [`plot_names`] orders them):
/// the object's attitude (Figs. 3/5), the interest point's displacement (Figs. 3/5) and the
/// tracking error (Figs. 4/6), each followed by panels of every engine's difference to the
/// first trajectory (the reference), one engine per panel so each has its own scale (and its
/// own unit, the one that fits the difference's size).
pub fn write_plots(
    paths: &[PathBuf; 3],
    name: &str,
    space: TaskSpace,
    trajs: &[Trajectory],
) -> Result<(), PlotError> {
    let t_end = trajs
        .iter()
        .filter_map(|t| t.samples.last().map(|s| s.t))
        .fold(0.0, f64::max)
        .max(1e-9);
    attitude_figure(&paths[0], name, trajs, t_end)?;
    position_figure(&paths[1], name, trajs, t_end)?;
    error_figure(&paths[2], name, space, trajs, t_end)
}

/// Units of a length difference, largest first: (name, metres per unit).
const LENGTH_UNITS: &[(&str, f64)] = &[("m", 1.0), ("mm", 1e-3), ("µm", 1e-6), ("nm", 1e-9)];
/// Units of an angle difference, largest first: (name, degrees per unit).
const ANGLE_UNITS: &[(&str, f64)] = &[("deg", 1.0), ("mdeg", 1e-3), ("µdeg", 1e-6)];

/// The difference curves `curves` (values in the base unit of `units`) rescaled to the
/// largest unit in which their largest magnitude is at least 1 (the smallest unit when they
/// are smaller still, the base unit when all are zero), and that unit's name.
fn in_fitting_unit(
    mut curves: Vec<Curve>,
    units: &[(&'static str, f64)],
) -> (Vec<Curve>, &'static str) {
    let peak = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.1.abs()))
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let (unit, per) = units
        .iter()
        .copied()
        .find(|&(_, per)| peak >= per)
        .unwrap_or(if peak > 0.0 {
            units[units.len() - 1]
        } else {
            units[0]
        });
    for c in &mut curves {
        for p in &mut c.points {
            p.1 /= per;
        }
    }
    (curves, unit)
}

/// The object's attitude about the axis of the whole commanded rotation (Figs. 3/5), and each
/// engine's difference to the reference.
fn attitude_figure(
    path: &Path,
    name: &str,
    trajs: &[Trajectory],
    t_end: f64,
) -> Result<(), PlotError> {
    let start = trajs[0].samples[0].actual.attitude;
    let axis = trajs[0]
        .samples
        .last()
        .map(|s| se3::log(&(s.desired.attitude * start.inverse())));
    let angle = |a: &nalgebra::UnitQuaternion<f64>| -> f64 {
        let v = se3::log(&(a * start.inverse()));
        match axis {
            Some(ax) if ax.norm() > 0.0 => v.dot(&ax.normalize()).to_degrees(),
            _ => v.norm().to_degrees(),
        }
    };
    let actual = series(trajs, &|s| angle(&s.actual.attitude));
    let desired: Vec<(f64, f64)> = trajs[0]
        .samples
        .iter()
        .map(|s| (s.t, angle(&s.desired.attitude)))
        .collect();
    let mut curves = plant_curves(trajs, &actual, "", false);
    curves.push(Curve {
        label: "desired".into(),
        points: desired,
        style: Style::desired(),
    });
    let mut panels = vec![Panel {
        ylabel: "attitude [deg]".into(),
        curves,
    }];
    for (j, c) in difference_curves(trajs, &differences(&actual, 1.0), "", false)
        .into_iter()
        .enumerate()
    {
        let (curves, unit) = in_fitting_unit(vec![c], ANGLE_UNITS);
        panels.push(Panel {
            ylabel: format!("{} - {} [{unit}]", trajs[j + 1].name(), trajs[0].name()),
            curves,
        });
    }
    line_plot(
        path,
        &format!("{name}: object attitude (Figs. 3/5)"),
        t_end,
        &panels,
    )
}

/// The interest point's displacement from its start [mm] (Figs. 3/5), and each engine's
/// difference to the reference.
fn position_figure(
    path: &Path,
    name: &str,
    trajs: &[Trajectory],
    t_end: f64,
) -> Result<(), PlotError> {
    let p0 = trajs[0].samples[0].actual.position;
    let mut panels = Vec::new();
    let mut diffs: Vec<Vec<Curve>> = (1..trajs.len()).map(|_| Vec::new()).collect();
    for (axis, label) in [(0usize, "x"), (1, "y")] {
        let pos = series(trajs, &|s| (s.actual.position[axis] - p0[axis]) * 1e3);
        let mut curves = plant_curves(trajs, &pos, label, false);
        curves.push(Curve {
            label: format!("desired {label}"),
            points: trajs[0]
                .samples
                .iter()
                .map(|s| (s.t, (s.desired.position[axis] - p0[axis]) * 1e3))
                .collect(),
            style: Style::desired(),
        });
        panels.push(Panel {
            ylabel: format!("{label} [mm]"),
            curves,
        });
        // Differences in metres, then in the unit that fits them.
        let d = difference_curves(trajs, &differences(&pos, 1e-3), label, axis == 1);
        for (engine, c) in diffs.iter_mut().zip(d) {
            engine.push(c);
        }
    }
    for (j, curves) in diffs.into_iter().enumerate() {
        let (curves, unit) = in_fitting_unit(curves, LENGTH_UNITS);
        panels.push(Panel {
            ylabel: format!("{} - {} [{unit}]", trajs[j + 1].name(), trajs[0].name()),
            curves,
        });
    }
    line_plot(
        path,
        &format!("{name}: interest point displacement (Figs. 3/5)"),
        t_end,
        &panels,
    )
}

/// The tracking error (Figs. 4/6): position components [mm] (e_x solid, e_y dashed), attitude
/// [deg], and each engine's differences to the reference.
fn error_figure(
    path: &Path,
    name: &str,
    space: TaskSpace,
    trajs: &[Trajectory],
    t_end: f64,
) -> Result<(), PlotError> {
    let (ix, iy, it) = space.xy_theta();
    let ex = series(trajs, &|s| s.error[ix] * 1e3);
    let ey = series(trajs, &|s| s.error[iy] * 1e3);
    let eth = series(trajs, &|s| s.error[it].to_degrees());
    let mut pos = plant_curves(trajs, &ex, "e_x", false);
    pos.extend(plant_curves(trajs, &ey, "e_y", true));
    let mut panels = vec![
        Panel {
            ylabel: "position error [mm]".into(),
            curves: pos,
        },
        Panel {
            ylabel: "attitude error [deg]".into(),
            curves: plant_curves(trajs, &eth, "e_theta", false),
        },
    ];
    let dx = difference_curves(trajs, &differences(&ex, 1e-3), "e_x", false);
    let dy = difference_curves(trajs, &differences(&ey, 1e-3), "e_y", true);
    let dth = difference_curves(trajs, &differences(&eth, 1.0), "e_theta", false);
    for (j, ((x, y), th)) in dx.into_iter().zip(dy).zip(dth).enumerate() {
        let (engine, reference) = (trajs[j + 1].name(), trajs[0].name());
        let (xy, unit) = in_fitting_unit(vec![x, y], LENGTH_UNITS);
        panels.push(Panel {
            ylabel: format!("{engine} - {reference} [{unit}]"),
            curves: xy,
        });
        let (th, unit) = in_fitting_unit(vec![th], ANGLE_UNITS);
        panels.push(Panel {
            ylabel: format!("{engine} - {reference} [{unit}]"),
            curves: th,
        });
    }
    line_plot(
        path,
        &format!("{name}: tracking error e(k) = x_d - x (Figs. 4/6)"),
        t_end,
        &panels,
    )
}

/// One curve per trajectory, labelled `<plant> <what>`.
fn plant_curves(
    trajs: &[Trajectory],
    all: &[Vec<(f64, f64)>],
    what: &str,
    dashed: bool,
) -> Vec<Curve> {
    trajs
        .iter()
        .zip(all)
        .enumerate()
        .map(|(i, (t, pts))| Curve {
            label: format!("{} {what}", t.name()).trim_end().to_string(),
            points: pts.clone(),
            style: plant_style(i, t, dashed),
        })
        .collect()
}

/// One curve per engine, labelled `<engine> <what>`, drawn in the engine's style.
fn difference_curves(
    trajs: &[Trajectory],
    diffs: &[Vec<(f64, f64)>],
    what: &str,
    dashed: bool,
) -> Vec<Curve> {
    trajs[1..]
        .iter()
        .zip(diffs)
        .map(|(t, pts)| Curve {
            label: format!("{} {what}", t.name()).trim_end().to_string(),
            points: pts.clone(),
            style: Style::engine(palette::color(t.plant), dashed),
        })
        .collect()
}

fn font(size: f64) -> TextStyle<'static> {
    (FONT_FAMILY, size).into_font().color(&BLACK)
}

/// The one tick formatter of every plot, for an axis from `lo` to `hi` (`log`: a log
/// scale): one notation per axis, chosen from its range, so that no axis shows `0.001` beside
/// `5.0e-4`. Plain decimals (as many as the tick step needs, trailing zeros dropped) when every
/// tick lies within 1e-3..1e5 in magnitude, scientific with one decimal (`5.0e-4`) otherwise;
/// zero is `0` in both.
fn axis_ticks(lo: f64, hi: f64, log: bool) -> impl Fn(&f64) -> String {
    let largest = lo.abs().max(hi.abs());
    // The smallest non-zero tick: about a tenth of the span on a linear axis, the low end on
    // a log one.
    let smallest = if log {
        lo.abs()
    } else {
        (hi - lo).abs() / 10.0
    };
    let plain = largest < 1e5 && smallest >= 1e-3 * (1.0 - 1e-9);
    let decimals = if smallest > 0.0 {
        ((-smallest.log10()).ceil().max(0.0) as usize + 1).min(12)
    } else {
        0
    };
    move |v: &f64| {
        // A tick at zero arrives as a rounding residue (1e-18): no axis step is that small.
        if v.abs() < 1e-12 * largest.max(1e-300) || *v == 0.0 {
            "0".into()
        } else if plain {
            let s = format!("{v:.decimals$}");
            if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                s
            }
        } else {
            format!("{v:.1e}")
        }
    }
}

/// Stacked line-plot panels sharing the time axis, each with its legend to its right.
fn line_plot(path: &Path, title: &str, t_end: f64, panels: &[Panel]) -> Result<(), PlotError> {
    let height = PANEL_HEIGHT * panels.len() as u32 + 50;
    let root = SVGBackend::new(path, (WIDTH, height)).into_drawing_area();
    let e = |x: &dyn std::fmt::Display| PlotError {
        path: path.to_path_buf(),
        message: x.to_string(),
    };
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let root = root.titled(title, font(19.0)).map_err(|x| e(&x))?;
    let rows = root.split_evenly((panels.len(), 1));
    for (row, panel) in rows.iter().zip(panels) {
        let (area, legend) = row.split_horizontally(WIDTH - LEGEND_WIDTH);
        draw_panel(&area, panel, t_end).map_err(|x| e(&x))?;
        draw_legend(&legend, panel).map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type DrawResult = Result<(), DrawingAreaErrorKind<std::io::Error>>;

fn draw_panel(area: &Area, panel: &Panel, t_end: f64) -> DrawResult {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for c in &panel.curves {
        for &(_, y) in &c.points {
            if y.is_finite() {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
    }
    if !lo.is_finite() {
        lo = -1.0;
        hi = 1.0;
    }
    let pad = ((hi - lo) * 0.08).max(1e-9 * hi.abs().max(1.0)).max(1e-12);
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(38)
        .y_label_area_size(78)
        .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc(panel.ylabel.as_str())
        .label_style(font(12.0))
        .axis_desc_style(font(13.0))
        .y_label_formatter(&axis_ticks(lo - pad, hi + pad, false))
        .x_label_formatter(&axis_ticks(0.0, t_end, false))
        .draw()?;
    for c in &panel.curves {
        let s = c.style.shape();
        if c.style.dashed {
            chart.draw_series(DashedLineSeries::new(
                c.points.iter().copied(),
                DASH.0,
                DASH.1,
                s,
            ))?;
        } else {
            chart.draw_series(LineSeries::new(c.points.iter().copied(), s))?;
        }
    }
    Ok(())
}

/// The legend beside a panel: one row per curve, its sample drawn in the curve's own style.
fn draw_legend(area: &Area, panel: &Panel) -> DrawResult {
    let row = 20;
    let top = 18;
    for (i, c) in panel.curves.iter().enumerate() {
        let y = top + row * i as i32;
        let (x0, x1) = (6, 40);
        let s = c.style.shape();
        if c.style.dashed {
            area.draw(&plotters::element::DashedPathElement::new(
                vec![(x0, y), (x1, y)],
                DASH.0,
                DASH.1,
                s,
            ))?;
        } else {
            area.draw(&PathElement::new(vec![(x0, y), (x1, y)], s))?;
        }
        let style = font(13.0).pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Left,
            plotters::style::text_anchor::VPos::Center,
        ));
        area.draw(&Text::new(c.label.clone(), (x1 + 8, y), style))?;
    }
    Ok(())
}

/// One curve of a sweep plot: a line (the figure, or the median of several) against the swept
/// field, with an optional min-max band, in a plant's registry colour.
#[derive(Debug, Clone)]
pub struct SweepSeries {
    /// The legend.
    pub label: String,
    /// The plant's colour.
    pub color: Rgb,
    /// Which of several curves of one plant (0 for the first): later ones are lighter, odd
    /// ones dashed.
    pub shade: usize,
    /// Of how many curves of one plant.
    pub shades: usize,
    /// `(x, y)`, in increasing x; a non-finite y is a gap (a failed variant).
    pub line: Vec<(f64, f64)>,
    /// `(x, min, max)` of the band, in increasing x; empty for none.
    pub band: Vec<(f64, f64, f64)>,
    /// Whether the points are joined by a line (not when x has no order, e.g. the index of a
    /// random configuration).
    pub joined: bool,
}

/// The contiguous runs of drawable points: finite, and positive on a log scale.
fn runs<P: Copy>(pts: &[P], y: impl Fn(&P) -> f64, log: bool) -> Vec<Vec<P>> {
    let mut out: Vec<Vec<P>> = vec![Vec::new()];
    for p in pts {
        let v = y(p);
        if v.is_finite() && (!log || v > 0.0) {
            out.last_mut().unwrap_or(&mut Vec::new()).push(*p);
        } else if !out.last().is_some_and(|r| r.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

/// A sweep plot: `series` against the swept field, the y axis logarithmic when `log_y`;
/// `note` (if not empty) is printed under the title.
pub fn sweep_plot(
    path: &Path,
    title: &str,
    note: &str,
    x_desc: &str,
    y_desc: &str,
    log_y: bool,
    series: &[SweepSeries],
) -> Result<(), PlotError> {
    let e = |x: &dyn std::fmt::Display| PlotError {
        path: path.to_path_buf(),
        message: x.to_string(),
    };
    let keep = |v: f64| v.is_finite() && (!log_y || v > 0.0);
    let (mut x_lo, mut x_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &(x, y) in &s.line {
            x_lo = x_lo.min(x);
            x_hi = x_hi.max(x);
            if keep(y) {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
        for &(_, a, b) in &s.band {
            for v in [a, b] {
                if keep(v) {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
        }
    }
    if !x_lo.is_finite() {
        (x_lo, x_hi) = (0.0, 1.0);
    }
    if x_hi - x_lo <= 0.0 {
        let pad = (x_lo.abs() * 0.1).max(0.5);
        (x_lo, x_hi) = (x_lo - pad, x_hi + pad);
    } else {
        let pad = (x_hi - x_lo) * 0.03;
        (x_lo, x_hi) = (x_lo - pad, x_hi + pad);
    }
    if !lo.is_finite() {
        (lo, hi) = if log_y { (1e-3, 1.0) } else { (-1.0, 1.0) };
    }
    // The legend where the curves are not: above them if they end low, below if high.
    let height = |y: f64| match log_y {
        true if y > 0.0 && hi > lo => (y / lo).ln() / (hi / lo).ln(),
        false if hi > lo => (y - lo) / (hi - lo),
        _ => 0.5,
    };
    let ends: Vec<f64> = series
        .iter()
        .filter_map(|s| s.line.iter().rev().find(|p| keep(p.1)).map(|p| height(p.1)))
        .collect();
    let legend_at = if ends.iter().sum::<f64>() <= 0.5 * ends.len() as f64 {
        SeriesLabelPosition::UpperRight
    } else {
        SeriesLabelPosition::LowerRight
    };
    let root = SVGBackend::new(path, (960, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let root = root.titled(title, font(20.0)).map_err(|x| e(&x))?;
    if !note.is_empty() {
        root.draw(&Text::new(
            note.to_string(),
            (110, 2),
            (FONT_FAMILY, 14).into_font().color(&BLACK.mix(0.7)),
        ))
        .map_err(|x| e(&x))?;
    }
    // Whole-numbered x values a few apart (configuration indices, small counts): a tick at
    // each whole number, none at fractions between them.
    let whole = series
        .iter()
        .all(|s| s.line.iter().all(|p| p.0.fract() == 0.0));
    let span = x_hi - x_lo;
    let x_labels = if whole && span <= 12.0 {
        span.floor() as usize + 1
    } else {
        10
    };
    let mut chart = ChartBuilder::on(&root);
    chart
        .margin(15)
        .margin_top(if note.is_empty() { 15 } else { 25 })
        .x_label_area_size(45)
        .y_label_area_size(90);
    let mut labels = AxisLabels {
        x_count: x_labels,
        x_desc,
        y_desc,
        x_range: (x_lo, x_hi),
        y_range: (lo, hi),
    };
    if log_y {
        // A twentieth of the span in decades beyond the extremes.
        let pad = (hi / lo).max(10.0).powf(0.05);
        labels.y_range = (lo / pad, hi * pad);
        let mut chart = chart
            .build_cartesian_2d(x_lo..x_hi, ((lo / pad)..(hi * pad)).log_scale())
            .map_err(|x| e(&x))?;
        draw_sweep_chart(&mut chart, &labels, series, log_y, legend_at).map_err(|x| e(&x))?;
    } else {
        let pad = ((hi - lo) * 0.08)
            .max(1e-9 * hi.abs().max(lo.abs()))
            .max(1e-300);
        labels.y_range = (lo - pad, hi + pad);
        let mut chart = chart
            .build_cartesian_2d(x_lo..x_hi, (lo - pad)..(hi + pad))
            .map_err(|x| e(&x))?;
        draw_sweep_chart(&mut chart, &labels, series, log_y, legend_at).map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

/// The axis labels of a sweep plot: how many x ticks, the axes' descriptions and ranges (for
/// [`axis_ticks`]).
struct AxisLabels<'a> {
    x_count: usize,
    x_desc: &'a str,
    y_desc: &'a str,
    x_range: (f64, f64),
    y_range: (f64, f64),
}

/// A sweep plot's chart on either y scale: the mesh with its labels, the series, the legend.
fn draw_sweep_chart<'a, Y>(
    chart: &mut ChartContext<
        'a,
        SVGBackend<'a>,
        Cartesian2d<plotters::coord::types::RangedCoordf64, Y>,
    >,
    labels: &AxisLabels,
    series: &[SweepSeries],
    log: bool,
    legend_at: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>>
where
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>
        + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_labels(labels.x_count)
        .x_desc(labels.x_desc)
        .y_desc(labels.y_desc)
        .x_label_formatter(&axis_ticks(labels.x_range.0, labels.x_range.1, false))
        .y_label_formatter(&axis_ticks(labels.y_range.0, labels.y_range.1, log))
        .draw()?;
    draw_sweep_series(chart, series, log)?;
    chart
        .configure_series_labels()
        .position(legend_at)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
}

fn draw_sweep_series<'a, Y>(
    chart: &mut ChartContext<
        'a,
        SVGBackend<'a>,
        Cartesian2d<plotters::coord::types::RangedCoordf64, Y>,
    >,
    series: &[SweepSeries],
    log: bool,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>>
where
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    let shade = |s: &SweepSeries| {
        let c = {
            let [r, g, b] = s.color.to_bytes();
            RGBColor(r, g, b)
        };
        let t = if s.shades > 1 {
            0.6 * s.shade as f64 / (s.shades - 1) as f64
        } else {
            0.0
        };
        let l = |v: u8| (v as f64 + (255.0 - v as f64) * t).round() as u8;
        RGBColor(l(c.0), l(c.1), l(c.2))
    };
    // Bands first, under every line.
    for s in series {
        let c = shade(s);
        for run in runs(&s.band, |p| p.1.min(p.2), log) {
            let mut poly: Vec<(f64, f64)> = run.iter().map(|p| (p.0, p.2)).collect();
            poly.extend(run.iter().rev().map(|p| (p.0, p.1)));
            chart.draw_series(std::iter::once(Polygon::new(poly, c.mix(0.18).filled())))?;
        }
    }
    for s in series {
        let c = shade(s);
        let style = c.stroke_width(2);
        let dashed = s.shade % 2 == 1;
        let mut labelled = false;
        for run in runs(&s.line, |p| p.1, log) {
            if !s.joined {
                let anno = chart.draw_series(run.iter().map(|&p| Circle::new(p, 4, c.filled())))?;
                if !labelled {
                    anno.label(s.label.as_str())
                        .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
                    labelled = true;
                }
                continue;
            }
            let anno = if dashed {
                chart.draw_series(DashedLineSeries::new(
                    run.iter().copied(),
                    DASH.0,
                    DASH.1,
                    style,
                ))?
            } else {
                chart.draw_series(LineSeries::new(run.iter().copied(), style))?
            };
            if !labelled {
                anno.label(s.label.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                labelled = true;
            }
            chart.draw_series(run.iter().map(|&p| Circle::new(p, 3, c.filled())))?;
        }
        if !labelled {
            // Nothing to draw (every value failed, or none fits a log scale): the legend still
            // names the curve, whose label says why.
            chart
                .draw_series(LineSeries::new(std::iter::empty::<(f64, f64)>(), style))?
                .label(s.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 23.8: one notation per axis. The ticks of each axis are all plain or all
    /// scientific, never `0.001` beside `5.0e-4`; zero is `0`.
    #[test]
    fn one_tick_notation_per_axis() {
        let notation = |s: &str| s.contains('e');
        for (lo, hi, log, ticks) in [
            // a span of 1.5e-3: a tenth of it is below 1e-3, so scientific throughout
            (0.0, 1.5e-3, false, vec![0.0, 5e-4, 1e-3, 1.5e-3]),
            (0.0, 15.0, false, vec![0.0, 2.0, 14.0]),
            (-0.05, 0.35, false, vec![-0.05, 0.0, 0.35]),
            (1e-6, 1e-2, true, vec![1e-6, 1e-4, 1e-2]),
            (1e-2, 10.0, true, vec![0.01, 0.1, 1.0, 10.0]),
            (0.0, 2e5, false, vec![0.0, 1e5, 2e5]),
        ] {
            let f = axis_ticks(lo, hi, log);
            let labels: Vec<String> = ticks.iter().map(&f).collect();
            let non_zero: Vec<&String> = labels.iter().filter(|l| l.as_str() != "0").collect();
            assert!(
                non_zero
                    .iter()
                    .all(|l| notation(l) == notation(non_zero[0])),
                "{lo}..{hi}: {labels:?}"
            );
            assert_eq!(f(&0.0), "0");
            println!("{lo}..{hi} (log {log}): {labels:?}");
        }
        assert_eq!(axis_ticks(0.0, 15.0, false)(&2.0), "2");
        assert_eq!(axis_ticks(-0.05, 0.35, false)(&0.05), "0.05");
        assert_eq!(axis_ticks(0.0, 1.5e-3, false)(&5e-4), "5.0e-4");
    }

    /// Issue 23.8: a difference is shown in the unit that fits its size (-1.2e5 µm is 120 mm).
    #[test]
    fn differences_take_the_unit_that_fits() {
        let curve = |ys: &[f64]| Curve {
            label: "d".into(),
            points: ys.iter().enumerate().map(|(i, &y)| (i as f64, y)).collect(),
            style: Style::desired(),
        };
        let (c, unit) = in_fitting_unit(vec![curve(&[0.0, -0.12])], LENGTH_UNITS);
        assert_eq!(unit, "mm");
        // 0.12 m is 120 mm: exact to a rounding of the division.
        assert!((c[0].points[1].1 + 120.0).abs() < 1e-9);
        assert_eq!(in_fitting_unit(vec![curve(&[6e-5])], LENGTH_UNITS).1, "µm");
        assert_eq!(in_fitting_unit(vec![curve(&[5e-11])], LENGTH_UNITS).1, "nm");
        assert_eq!(in_fitting_unit(vec![curve(&[0.0])], LENGTH_UNITS).1, "m");
        assert_eq!(in_fitting_unit(vec![curve(&[3e-6])], ANGLE_UNITS).1, "µdeg");
    }
}
