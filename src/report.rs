//! What a run reports: headline figures with units (terminal table and JSON) and SVG plots
//! equivalent to the paper's Figs. 3-6.

use crate::harness::Trajectory;
use crate::kinematics::Kinematics;
use crate::model::System;
use crate::momentum::{momentum_scale, system_com};
use crate::scenario::Scenario;
use crate::se3;
use plotters::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A number with its unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Figure {
    /// The value.
    pub value: f64,
    /// Its unit (`m`, `deg`, `kg m/s`, `1` for ratios, ...).
    pub unit: &'static str,
}

/// A named list of figures, in the order they are reported.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Figures(pub Vec<(String, Figure, String)>);

impl Figures {
    /// Appends a figure with a one-line description.
    pub fn push(&mut self, name: &str, value: f64, unit: &'static str, what: &str) {
        self.0
            .push((name.to_string(), Figure { value, unit }, what.to_string()));
    }

    /// The figure called `name`.
    pub fn get(&self, name: &str) -> Option<Figure> {
        self.0
            .iter()
            .find(|(n, _, _)| n == name)
            .map(|(_, f, _)| *f)
    }

    /// As a JSON object `{name: {value, unit}}`.
    pub fn to_json(&self) -> serde_json::Value {
        let mut m = serde_json::Map::new();
        for (n, f, _) in &self.0 {
            m.insert(
                n.clone(),
                serde_json::json!({"value": f.value, "unit": f.unit}),
            );
        }
        serde_json::Value::Object(m)
    }
}

/// The headline figures of one plant's closed-loop run: tracking, momentum, conditioning.
pub fn plant_figures(sys: &System, traj: &Trajectory) -> Figures {
    let mut f = Figures::default();
    let s = &traj.samples;
    let last = &s[s.len() - 1];
    let pos_err = |e: &nalgebra::DVector<f64>| -> f64 {
        if e.len() == 3 {
            (e[0] * e[0] + e[1] * e[1]).sqrt()
        } else {
            e.rows(0, 3).norm()
        }
    };
    let att_err = |e: &nalgebra::DVector<f64>| -> f64 {
        if e.len() == 3 {
            e[2].abs()
        } else {
            e.rows(3, 3).norm()
        }
    };
    let start = s[0].actual;
    let turned = se3::log(&(last.actual.attitude * start.attitude.inverse()));
    f.push(
        "final_rotation",
        turned.norm().to_degrees(),
        "deg",
        "rotation of the task body from its start",
    );
    f.push(
        "final_attitude_error",
        att_err(&last.error).to_degrees(),
        "deg",
        "|e_theta| at the end",
    );
    f.push(
        "final_position_error",
        pos_err(&last.error),
        "m",
        "|e_p| at the end",
    );
    let max_att = s.iter().map(|x| att_err(&x.error)).fold(0.0, f64::max);
    let max_pos = s.iter().map(|x| pos_err(&x.error)).fold(0.0, f64::max);
    f.push(
        "max_attitude_error",
        max_att.to_degrees(),
        "deg",
        "largest |e_theta| over the run",
    );
    f.push(
        "max_position_error",
        max_pos,
        "m",
        "largest |e_p| over the run",
    );

    // Momentum: largest |P|, |L| over the run, against the momentum scale of the motion.
    let mut max_p: f64 = 0.0;
    let mut max_l: f64 = 0.0;
    let mut scale_p: f64 = 0.0;
    let mut scale_l: f64 = 0.0;
    let mut com_drift: f64 = 0.0;
    let kin0 = Kinematics::of(sys, &s[0].state);
    let rg0 = system_com(sys, &kin0);
    for x in s {
        let kin = Kinematics::of(sys, &x.state);
        com_drift = com_drift.max((system_com(sys, &kin) - rg0).norm());
        if let Some(r) = &x.readings {
            let kin_end = Kinematics::of(sys, &r.state);
            let rg = system_com(sys, &kin_end);
            max_p = max_p.max(r.momentum.linear.norm());
            // About the system's centre of mass: independent of where the scene sits.
            let l = r.momentum.angular - rg.cross(&r.momentum.linear);
            max_l = max_l.max(l.norm());
            let root = r.object_twist;
            let tw = crate::kinematics::body_twists(sys, &kin_end, &root, &r.joint_rates);
            let (sp, sl) = momentum_scale(sys, &kin_end, &tw);
            scale_p = scale_p.max(sp);
            scale_l = scale_l.max(sl);
        }
    }
    f.push(
        "max_linear_momentum",
        max_p,
        "kg m/s",
        "largest |P| over the run",
    );
    f.push(
        "max_angular_momentum",
        max_l,
        "kg m^2/s",
        "largest |L| about the system's centre of mass",
    );
    f.push(
        "linear_momentum_scale",
        scale_p,
        "kg m/s",
        "peak of sum m_i |v_i|",
    );
    f.push(
        "angular_momentum_scale",
        scale_l,
        "kg m^2/s",
        "peak of sum |I_i w_i| + |r_i - r_g| m_i |v_i|",
    );
    f.push(
        "relative_linear_momentum_drift",
        ratio(max_p, scale_p),
        "1",
        "max |P| / its scale",
    );
    f.push(
        "relative_angular_momentum_drift",
        ratio(max_l, scale_l),
        "1",
        "max |L| / its scale",
    );
    f.push(
        "com_drift",
        com_drift,
        "m",
        "largest displacement of the system's centre of mass",
    );
    let smin = s.iter().map(|x| x.sigma_min).fold(f64::INFINITY, f64::min);
    f.push(
        "min_singular_value",
        smin,
        "1",
        "smallest singular value of J* used (m/rad or rad/rad)",
    );
    let qmax = s.iter().map(|x| x.applied.amax()).fold(0.0, f64::max);
    f.push(
        "max_joint_rate",
        qmax,
        "rad/s",
        "largest applied joint rate",
    );
    f
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        0.0
    }
}

/// The whole report of a run.
#[derive(Debug, Clone)]
pub struct Report {
    /// Scenario name.
    pub scenario: String,
    /// Settings that shaped the run (delays, substeps, ...).
    pub settings: serde_json::Value,
    /// Figures per plant, in run order.
    pub plants: Vec<(String, Figures)>,
    /// Comparison figures between plants (empty with one plant).
    pub comparison: Figures,
}

impl Report {
    /// The report as JSON.
    pub fn to_json(&self) -> serde_json::Value {
        let mut plants = serde_json::Map::new();
        for (n, f) in &self.plants {
            plants.insert(n.clone(), f.to_json());
        }
        serde_json::json!({
            "scenario": self.scenario,
            "freefloat_version": env!("CARGO_PKG_VERSION"),
            "settings": self.settings,
            "plants": plants,
            "comparison": self.comparison.to_json(),
        })
    }

    /// A plain-text table: one row per figure, one column per plant.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let names: Vec<&str> = self.plants.iter().map(|(n, _)| n.as_str()).collect();
        out.push_str(&format!("{:<34} {:>9}", "figure", "unit"));
        for n in &names {
            out.push_str(&format!(" {n:>14}"));
        }
        out.push('\n');
        if let Some((_, first)) = self.plants.first() {
            for (i, (name, fig, _)) in first.0.iter().enumerate() {
                out.push_str(&format!("{name:<34} {:>9}", fig.unit));
                for (_, f) in &self.plants {
                    out.push_str(&format!(" {:>14}", fmt_num(f.0[i].1.value)));
                }
                out.push('\n');
            }
        }
        if !self.comparison.0.is_empty() {
            out.push_str("\ncomparison\n");
            for (name, fig, what) in &self.comparison.0 {
                out.push_str(&format!(
                    "{name:<34} {:>9} {:>14}  {what}\n",
                    fig.unit,
                    fmt_num(fig.value)
                ));
            }
        }
        out
    }
}

/// A number formatted for tables: fixed for moderate magnitudes, scientific otherwise.
pub fn fmt_num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{x:.3e}")
    } else {
        format!("{x:.6}")
    }
}

/// The settings of a scenario that a reader of the report needs.
pub fn settings_json(sc: &Scenario) -> serde_json::Value {
    serde_json::json!({
        "period_s": sc.controller.period,
        "samples": sc.samples(),
        "computation_delay_samples": sc.controller.computation_delay,
        "communication_delay_samples": sc.communication_delays,
        "gain_per_s": sc.controller.gain,
        "damping": sc.controller.damping,
        "planar": sc.task.planar,
        "analytic_substeps": sc.analytic.substeps,
    })
}

/// Writes the paper-equivalent plots for `trajs` into `dir`: `<name>-attitude.svg` (Figs. 3/5,
/// attitude), `<name>-position.svg` (Figs. 3/5, position of the interest point) and
/// `<name>-error.svg` (Figs. 4/6, tracking error). Returns the files written.
pub fn write_plots(dir: &Path, name: &str, trajs: &[Trajectory]) -> Result<Vec<PathBuf>, String> {
    let colors = [BLUE, RED, GREEN, MAGENTA, CYAN];
    let mut files = Vec::new();
    let series = |f: &dyn Fn(&crate::harness::Sample) -> f64| -> Vec<Vec<(f64, f64)>> {
        trajs
            .iter()
            .map(|t| t.samples.iter().map(|s| (s.t, f(s))).collect())
            .collect()
    };
    let t_end = trajs
        .iter()
        .filter_map(|t| t.samples.last().map(|s| s.t))
        .fold(0.0, f64::max)
        .max(1e-9);

    // Attitude.
    let start = trajs[0].samples[0].actual.attitude;
    let angle = |a: &nalgebra::UnitQuaternion<f64>| -> f64 {
        let v = se3::log(&(a * start.inverse()));
        let axis = trajs[0]
            .samples
            .last()
            .map(|s| se3::log(&(s.desired.attitude * start.inverse())));
        match axis {
            Some(ax) if ax.norm() > 0.0 => v.dot(&ax.normalize()).to_degrees(),
            _ => v.norm().to_degrees(),
        }
    };
    let actual = series(&|s| angle(&s.actual.attitude));
    let desired: Vec<(f64, f64)> = trajs[0]
        .samples
        .iter()
        .map(|s| (s.t, angle(&s.desired.attitude)))
        .collect();
    let path = dir.join(format!("{name}-attitude.svg"));
    let mut curves: Vec<Curve> = vec![("desired".into(), desired, BLACK, true)];
    for (i, t) in trajs.iter().enumerate() {
        curves.push((
            t.plant.clone(),
            actual[i].clone(),
            colors[i % colors.len()],
            false,
        ));
    }
    line_plot(
        &path,
        &format!("{name}: object attitude (Figs. 3/5)"),
        &["attitude [deg]"],
        t_end,
        &[curves],
    )?;
    files.push(path);

    // Position of the interest point relative to its start, [mm].
    let p0 = trajs[0].samples[0].actual.position;
    let mut panels = Vec::new();
    for (axis, label) in [(0usize, "x"), (1, "y")] {
        let mut curves = vec![(
            format!("desired {label}"),
            trajs[0]
                .samples
                .iter()
                .map(|s| (s.t, (s.desired.position[axis] - p0[axis]) * 1e3))
                .collect(),
            BLACK,
            true,
        )];
        for (i, t) in trajs.iter().enumerate() {
            curves.push((
                format!("{} {label}", t.plant),
                t.samples
                    .iter()
                    .map(|s| (s.t, (s.actual.position[axis] - p0[axis]) * 1e3))
                    .collect(),
                colors[i % colors.len()],
                false,
            ));
        }
        panels.push(curves);
    }
    let path = dir.join(format!("{name}-position.svg"));
    line_plot(
        &path,
        &format!("{name}: interest point displacement (Figs. 3/5)"),
        &["x [mm]", "y [mm]"],
        t_end,
        &panels,
    )?;
    files.push(path);

    // Tracking error: position components [mm] and attitude [deg].
    let mut pos = Vec::new();
    let mut att = Vec::new();
    for (i, t) in trajs.iter().enumerate() {
        let c = colors[i % colors.len()];
        let rows = t.samples[0].error.len();
        let (ix, iy, it) = if rows == 3 { (0, 1, 2) } else { (0, 1, 5) };
        pos.push((
            format!("{} e_x", t.plant),
            t.samples.iter().map(|s| (s.t, s.error[ix] * 1e3)).collect(),
            c,
            false,
        ));
        pos.push((
            format!("{} e_y", t.plant),
            t.samples.iter().map(|s| (s.t, s.error[iy] * 1e3)).collect(),
            c,
            true,
        ));
        att.push((
            format!("{} e_theta", t.plant),
            t.samples
                .iter()
                .map(|s| (s.t, s.error[it].to_degrees()))
                .collect(),
            c,
            false,
        ));
    }
    let path = dir.join(format!("{name}-error.svg"));
    line_plot(
        &path,
        &format!("{name}: tracking error e(k) = x_d - x (Figs. 4/6)"),
        &["position error [mm]", "attitude error [deg]"],
        t_end,
        &[pos, att],
    )?;
    files.push(path);
    Ok(files)
}

type Curve = (String, Vec<(f64, f64)>, RGBColor, bool);

/// Stacked line-plot panels sharing the time axis.
fn line_plot(
    path: &Path,
    title: &str,
    ylabels: &[&str],
    t_end: f64,
    panels: &[Vec<Curve>],
) -> Result<(), String> {
    let height = 260 * panels.len() as u32 + 60;
    let root = SVGBackend::new(path, (960, height)).into_drawing_area();
    let e = |x: &dyn std::fmt::Display| format!("plot {}: {x}", path.display());
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(|x| e(&x))?;
    let areas = root.split_evenly((panels.len(), 1));
    for ((area, curves), ylabel) in areas.iter().zip(panels).zip(ylabels) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (_, pts, _, _) in curves {
            for &(_, y) in pts {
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
            .x_label_area_size(35)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc(*ylabel)
            .draw()
            .map_err(|x| e(&x))?;
        for (label, pts, color, dashed) in curves {
            let style = if *dashed {
                color.stroke_width(1)
            } else {
                color.stroke_width(2)
            };
            let c = *color;
            if *dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts.iter().copied(), 6, 4, style))
                    .map_err(|x| e(&x))?
                    .label(label.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
            } else {
                chart
                    .draw_series(LineSeries::new(pts.iter().copied(), style))
                    .map_err(|x| e(&x))?
                    .label(label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}
