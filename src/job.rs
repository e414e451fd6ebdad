//! One job: a scenario run on the chosen plants (closed loop, or the engines replaying the
//! analytic joint rates), and the report assembled from the trajectories. The CLI's `run` and
//! the regression check both go through here, so they cannot disagree on what a figure means.

use crate::compare::agreement_figures;
use crate::harness::{run, Drive, RunError, Sample, Trajectory};
use crate::plant::{
    analytic::AnalyticPlant, impulse::ImpulsePlant, multibody::MultibodyPlant, Plant,
};
use crate::report::{plant_figures, settings_json, Report};
use crate::scenario::Scenario;

/// Which rapier formulations run beside the analytic plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Engines {
    /// The reduced-coordinate multibody.
    pub multibody: bool,
    /// Rigid bodies with impulse joints.
    pub impulse: bool,
}

impl Engines {
    /// Both formulations.
    pub const ALL: Engines = Engines {
        multibody: true,
        impulse: true,
    };
}

/// A finished job.
#[derive(Debug, Clone)]
pub struct Job {
    /// One trajectory per plant, the analytic first.
    pub trajectories: Vec<Trajectory>,
    /// The report.
    pub report: Report,
    /// Wall-clock time of the simulation \[s\].
    pub wall_time: f64,
}

/// Runs `sc` on the analytic plant and the chosen engines, closed loop (each plant with its own
/// controller) or, with `replay`, the engines open loop on the analytic run's joint rates.
/// Every plant is probed at the first, middle and last sample. `observe` sees each step and
/// may stop the run.
pub fn run_job(
    sc: &Scenario,
    engines: Engines,
    replay: bool,
    mut observe: impl FnMut(usize, &[&Sample]) -> Result<(), String>,
) -> Result<Job, RunError> {
    let n = sc.samples();
    let probe_at = [0, n / 2, n];
    let mut analytic = AnalyticPlant::new(&sc.system, &sc.initial, sc.analytic.substeps);
    let mut plants: Vec<Box<dyn Plant>> = Vec::new();
    if engines.multibody {
        plants.push(Box::new(MultibodyPlant::new(
            &sc.system,
            &sc.initial,
            &sc.engine,
        )?));
    }
    if engines.impulse {
        plants.push(Box::new(ImpulsePlant::new(
            &sc.system,
            &sc.initial,
            &sc.engine,
        )?));
    }
    let started = std::time::Instant::now();
    let trajectories = if replay {
        let mut reference = run(
            sc,
            &mut [&mut analytic],
            &Drive::ClosedLoop,
            &probe_at,
            &mut observe,
        )?;
        if !plants.is_empty() {
            let drive = Drive::Replay(reference[0].applied_rates());
            let mut refs: Vec<&mut dyn Plant> = plants
                .iter_mut()
                .map(|p| p.as_mut() as &mut dyn Plant)
                .collect();
            reference.extend(run(sc, &mut refs, &drive, &probe_at, &mut observe)?);
        }
        reference
    } else {
        let mut refs: Vec<&mut dyn Plant> = vec![&mut analytic];
        refs.extend(plants.iter_mut().map(|p| p.as_mut() as &mut dyn Plant));
        run(sc, &mut refs, &Drive::ClosedLoop, &probe_at, &mut observe)?
    };
    let wall_time = started.elapsed().as_secs_f64();
    let report = report_of(sc, &trajectories, replay);
    Ok(Job {
        trajectories,
        report,
        wall_time,
    })
}

/// The report of a set of trajectories (the analytic one first, the reference of the
/// divergence figures).
pub fn report_of(sc: &Scenario, trajectories: &[Trajectory], replay: bool) -> Report {
    let plants = trajectories
        .iter()
        .map(|t| {
            let mut f = plant_figures(&sc.system, t);
            f.0.extend(agreement_figures(&sc.system, &trajectories[0], t).0);
            (t.plant.clone(), f)
        })
        .collect();
    let mut settings = settings_json(sc);
    settings["mode"] = serde_json::json!(if replay { "replay" } else { "closed_loop" });
    settings["engine"] = serde_json::to_value(sc.engine).unwrap_or(serde_json::Value::Null);
    let n = sc.samples();
    settings["probe_samples"] = serde_json::json!([0, n / 2, n]);
    Report {
        scenario: sc.name.clone(),
        settings,
        plants,
        comparison: Default::default(),
    }
}
