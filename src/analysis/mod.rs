//! How closely the GJM matches a plant: one function per metric ([`metrics`]), the per-sample
//! series and the figures reduced from them ([`plant`]), the registry of figures ([`figure`]),
//! the convergence study ([`convergence`]), the sizing of engine steps ([`sizing`]) and the
//! verdict on an engine that misses the target ([`agreement`]). A figure is computed here
//! once; the report, the baselines and the MCAP log all carry that same number.

pub mod agreement;
pub mod convergence;
pub mod figure;
pub mod metrics;
pub mod plant;
pub mod sizing;
pub mod stats;

pub use figure::{FigureDef, FigureId, Figures, Sense, FIGURES};
pub use plant::{analyze, Budget, Excursion, LimitExcursions, PlantAnalysis, Series};
pub use stats::{fitted_order, Stats};

use crate::run::Job;
use crate::scenario::Scenario;

/// A job run with its engines sized as their settings ask ([`sizing::sized_job`]) and analysed
/// ([`analyze_job`]): what `run`, `check` and each variant of a sweep report.
#[derive(Debug)]
pub struct AnalysedJob {
    /// The job.
    pub job: Job,
    /// Every plant's analysis, in run order.
    pub analyses: Vec<PlantAnalysis>,
    /// What `substeps = "auto"` chose for each engine that asked.
    pub sizing: Vec<sizing::SubstepSizing>,
}

/// Sizes the engines, runs the job and analyses it ([`AnalysedJob`]); `interrupted` stops the
/// pilots, `observe` sees the job's samples (and may stop them).
pub fn analysed_job(
    sc: &Scenario,
    engines: &[&'static crate::plant::PlantKind],
    mode: crate::run::Mode,
    interrupted: impl Fn() -> bool + Sync,
    observe: impl Fn(usize, usize) -> Result<(), crate::run::Stop> + Sync,
) -> Result<AnalysedJob, sizing::SizingError> {
    let (job, sizing) = sizing::sized_job(sc, engines, mode, interrupted, observe)?;
    let analyses = analyze_job(sc, &job);
    Ok(AnalysedJob {
        job,
        analyses,
        sizing,
    })
}

/// The analysis of every plant of a job, in run order (the reference first, against itself).
pub fn analyze_job(sc: &Scenario, job: &Job) -> Vec<PlantAnalysis> {
    let reference = &job.trajectories[0];
    job.trajectories
        .iter()
        .zip(&job.matched)
        .map(|(t, m)| {
            analyze(
                &sc.system,
                &sc.control.task,
                sc.control.space,
                reference,
                t,
                m.as_ref(),
            )
        })
        .collect()
}
