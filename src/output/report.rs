//! What a run reports: the figures of every plant with their units, as JSON
//! (`plants.<plant>.<figure>.value` and `.unit`) and as a terminal table.

use super::table::{Align, Table};
use crate::analysis::sizing::SubstepSizing;
use crate::analysis::{AnalysedJob, FigureId, Figures, PlantAnalysis, FIGURES};
use crate::run::Job;
use crate::scenario::Scenario;
use std::collections::BTreeMap;

/// The whole report of a run.
#[derive(Debug, Clone)]
pub struct Report {
    /// Scenario name.
    pub scenario: String,
    /// Settings that shaped the run (delays, substeps, ...).
    pub settings: serde_json::Value,
    /// Figures per plant, in run order.
    pub plants: Vec<(String, Figures)>,
    /// What `substeps = "auto"` chose for each engine that asked, and why.
    pub sizing: Vec<SubstepSizing>,
    /// For each plant (by name), the joint that had each limit-excursion figure
    /// (`joint_limit_excursion_max`, `joint_rate_limit_excursion_max`), when one went past.
    pub joints: BTreeMap<String, BTreeMap<&'static str, String>>,
}

impl Report {
    /// The report of `job` on `sc`, from the analyses of its plants.
    pub fn of(sc: &Scenario, job: &Job, analyses: &[PlantAnalysis]) -> Self {
        let mut settings = settings_json(sc);
        settings["mode"] = serde_json::json!(job.mode.name());
        let mut engine = serde_json::to_value(sc.plants.engine).unwrap_or_default();
        if let Some(e) = engine.as_object_mut() {
            // As the scenario wrote it: a count, or "auto" (the counts chosen are each plant's).
            if e.remove("auto_substeps") == Some(serde_json::Value::Bool(true)) {
                e.insert("substeps".into(), "auto".into());
            }
        }
        settings["engine"] = engine;
        settings["agreement_target"] = serde_json::json!(sc.agreement_target);
        settings["probe_samples"] = serde_json::json!(job.probe_samples);
        // What each plant ran with, the drive of its joints among it.
        let plants: serde_json::Map<String, serde_json::Value> = job
            .trajectories
            .iter()
            .zip(&job.settings)
            .map(|(t, s)| (t.name().to_string(), (t.plant.settings)(s)))
            .collect();
        settings["plants"] = serde_json::Value::Object(plants);
        let joints = job
            .trajectories
            .iter()
            .zip(analyses)
            .map(|(t, a)| {
                let named = [
                    (FigureId::JointLimitExcursionMax, a.limits.position),
                    (FigureId::JointRateLimitExcursionMax, a.limits.rate),
                ]
                .into_iter()
                .filter_map(|(id, e)| {
                    let j = e?.joint?;
                    Some((id.name(), sc.system.joints[j].name.clone()))
                })
                .collect();
                (t.name().to_string(), named)
            })
            .collect();
        Self {
            scenario: sc.name.clone(),
            settings,
            joints,
            plants: job
                .trajectories
                .iter()
                .zip(analyses)
                .map(|(t, a)| (t.name().to_string(), a.figures.clone()))
                .collect(),
            sizing: Vec::new(),
        }
    }

    /// The report with what `substeps = "auto"` chose for its engines.
    pub fn with_sizing(mut self, sizing: Vec<SubstepSizing>) -> Self {
        self.sizing = sizing;
        self
    }

    /// The report of an analysed job, its sizing included: what `run` writes.
    pub fn of_analysed(sc: &Scenario, a: &AnalysedJob) -> Self {
        Report::of(sc, &a.job, &a.analyses).with_sizing(a.sizing.clone())
    }

    /// The figures of the plant called `plant`.
    pub fn plant(&self, plant: &str) -> Option<&Figures> {
        self.plants.iter().find(|(n, _)| n == plant).map(|(_, f)| f)
    }

    /// The report as JSON.
    pub fn to_json(&self) -> serde_json::Value {
        let mut plants = serde_json::Map::new();
        for (n, f) in &self.plants {
            let mut m = serde_json::Map::new();
            for (def, value) in f.iter() {
                let mut entry = serde_json::json!({"value": value, "unit": def.unit});
                if let Some(joint) = self.joints.get(n).and_then(|j| j.get(def.name)) {
                    entry["joint"] = serde_json::json!(joint);
                }
                m.insert(def.name.to_string(), entry);
            }
            plants.insert(n.clone(), serde_json::Value::Object(m));
        }
        serde_json::json!({
            "scenario": self.scenario,
            "freefloat_version": env!("CARGO_PKG_VERSION"),
            "settings": self.settings,
            "plants": plants,
            "sizing": self.sizing,
        })
    }

    /// A plain-text table in at most `width` columns: one row per figure some plant has, in
    /// registry order, one column per plant; `n/a` where a plant has no such figure (e.g. the
    /// engine's mass-matrix J* of a plant without a mass matrix).
    pub fn table(&self, width: usize) -> String {
        let mut t = Table::new(
            ["figure", "unit"]
                .into_iter()
                .map(String::from)
                .chain(self.plants.iter().map(|(n, _)| n.clone())),
        )
        .align(1, Align::Left);
        for def in FIGURES {
            if self.plants.iter().all(|(_, f)| f.get(def.id).is_none()) {
                continue;
            }
            let values = self
                .plants
                .iter()
                .map(|(_, f)| f.get(def.id).map_or_else(|| "n/a".to_string(), fmt_num));
            t.row(
                [def.name.to_string(), def.unit.to_string()]
                    .into_iter()
                    .chain(values),
            );
        }
        let mut out = t.render(width);
        // The joints that went past a limit, under the table.
        for (plant, named) in &self.joints {
            for (figure, joint) in named {
                out += &format!("{figure} ({plant}): joint '{joint}'\n");
            }
        }
        out
    }
}

/// A number formatted for tables: six significant digits in fixed notation for moderate
/// magnitudes, four in scientific otherwise (at most 10 characters).
pub fn fmt_num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if !x.is_finite() {
        format!("{x}")
    } else if !(1e-2..1e4).contains(&a) {
        format!("{x:.3e}")
    } else {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    }
}

/// The settings of a scenario that a reader of the report needs.
pub fn settings_json(sc: &Scenario) -> serde_json::Value {
    let c = &sc.control;
    serde_json::json!({
        "period_s": c.period,
        "samples": sc.samples(),
        "computation_delay_samples": c.computation_delay,
        "communication_delay_samples": c.communication_delays,
        "gain_per_s": c.gain,
        "damping": c.damping,
        "planar": c.space.is_planar(),
        "analytic_substeps": sc.plants.analytic.substeps,
    })
}
