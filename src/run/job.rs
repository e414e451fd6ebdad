//! One job: a scenario run on the reference plant and the chosen engine plants, closed loop or
//! with the engines replaying the reference's joint rates. The CLI's `run`, the regression
//! check and the tests all go through here.

use super::harness::{run, Drive, RunError, Stop};
use super::matched::{matched_runs, MatchedRuns};
use super::trajectory::Trajectory;
use crate::plant::{registry, Plant, PlantKind, PlantSettings, Role};
use crate::scenario::Scenario;

/// How the engine plants are driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Each plant with its own copy of the controller.
    ClosedLoop,
    /// The engines replay the reference run's applied joint rates open loop.
    Replay,
}

impl Mode {
    /// The name the report records (`closed_loop`, `replay`).
    pub fn name(self) -> &'static str {
        match self {
            Mode::ClosedLoop => "closed_loop",
            Mode::Replay => "replay",
        }
    }
}

/// A finished job.
#[derive(Debug, Clone)]
pub struct Job {
    /// One trajectory per plant, the reference first.
    pub trajectories: Vec<Trajectory>,
    /// How the engines were driven.
    pub mode: Mode,
    /// For each trajectory, the reference plant under its joint motion (the error budget);
    /// `None` for the reference itself.
    pub matched: Vec<Option<MatchedRuns>>,
    /// The settings each trajectory's plant was built with (for the engines sized by
    /// `substeps = "auto"`, with the count chosen for it).
    pub settings: Vec<PlantSettings>,
    /// The samples at which every plant was probed.
    pub probe_samples: Vec<usize>,
    /// Wall-clock time of the simulation \[s\].
    pub wall_time: f64,
}

/// The samples at which a run of `n` samples probes its plants: first, middle, last.
pub fn probe_samples(n: usize) -> Vec<usize> {
    vec![0, n / 2, n]
}

/// Runs `sc` on the reference plant and on `engines`, each at the count its settings give
/// (`substeps = "auto"` is resolved a layer up, by `analysis::sizing::sized_job`, which the
/// commands use; here an "auto" engine runs at its section's default count), closed loop
/// (each plant with its own controller) or, in [`Mode::Replay`], the engines open loop on the reference run's joint
/// rates. Every plant is probed at the first, middle and last sample. `observe(plant, k)` sees
/// each sample of each plant (plants numbered as the job's trajectories) and may stop the run.
pub fn run_job(
    sc: &Scenario,
    engines: &[&'static PlantKind],
    mode: Mode,
    observe: impl Fn(usize, usize) -> Result<(), Stop> + Sync,
) -> Result<Job, RunError> {
    let engines: Vec<EngineRun> = engines
        .iter()
        .map(|&kind| EngineRun {
            kind,
            settings: sc.plants.clone(),
            finished: None,
        })
        .collect();
    run_job_with(sc, engines, mode, observe)
}

/// One engine plant of a job: its kind, the settings it is built with, and its run if that is
/// already done (a pilot run of `substeps = "auto"` that met the target is the run).
#[derive(Debug, Clone)]
pub struct EngineRun {
    /// The plant.
    pub kind: &'static PlantKind,
    /// Its settings.
    pub settings: PlantSettings,
    /// Its finished run under the job's drive and probes, if it has one.
    pub finished: Option<Trajectory>,
}

/// [`run_job`] with each engine's own settings; an engine with a finished run is not run
/// again (its samples are not observed again either).
pub fn run_job_with(
    sc: &Scenario,
    engines: Vec<EngineRun>,
    mode: Mode,
    observe: impl Fn(usize, usize) -> Result<(), Stop> + Sync,
) -> Result<Job, RunError> {
    use rayon::prelude::*;
    let probe_at = probe_samples(sc.samples());
    // Plant `i` of the job is trajectory `i`: the reference, then the engines. The plants run
    // are those without a finished run; `job_index[p]` is plant `p`'s place in the job.
    let mut plants = vec![registry::reference().build(&sc.system, &sc.initial, &sc.plants)?];
    let mut job_index = vec![0];
    let mut settings = vec![sc.plants.clone()];
    let mut finished: Vec<Option<Trajectory>> = vec![None];
    for (i, e) in (1..).zip(engines) {
        if e.finished.is_none() {
            plants.push(e.kind.build(&sc.system, &sc.initial, &e.settings)?);
            job_index.push(i);
        }
        settings.push(e.settings);
        finished.push(e.finished);
    }
    let started = std::time::Instant::now();
    let mut refs: Vec<&mut dyn Plant> = plants
        .iter_mut()
        .map(|p| &mut **p as &mut dyn Plant)
        .collect();
    let ran = match mode {
        Mode::Replay => {
            let (reference, engines) = refs.split_at_mut(1);
            let mut out = run(sc, reference, &Drive::ClosedLoop, &probe_at, &observe)?;
            if !engines.is_empty() {
                let drive = Drive::Replay(out[0].applied_rates());
                let shifted = |i: usize, k: usize| observe(job_index[i + 1], k);
                out.extend(run(sc, engines, &drive, &probe_at, shifted)?);
            }
            out
        }
        Mode::ClosedLoop => {
            let shifted = |i: usize, k: usize| observe(job_index[i], k);
            run(sc, &mut refs, &Drive::ClosedLoop, &probe_at, shifted)?
        }
    };
    let mut ran = ran.into_iter();
    let trajectories: Vec<Trajectory> = finished
        .into_iter()
        .map(|f| f.or_else(|| ran.next()))
        .collect::<Option<_>>()
        .expect("one trajectory per plant of the job");
    let wall_time = started.elapsed().as_secs_f64();
    let matched = trajectories
        .par_iter()
        .map(|t| match t.plant.role {
            Role::Reference => Ok(None),
            Role::Engine => matched_runs(sc, t).map(Some),
        })
        .collect::<Result<_, _>>()?;
    Ok(Job {
        trajectories,
        mode,
        matched,
        settings,
        probe_samples: probe_at,
        wall_time,
    })
}
