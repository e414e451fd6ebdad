//! The runs behind the studies: the convergence study replays the reference run's joint rates
//! into an engine plant at increasing substep counts, with each level's matched runs (the
//! reference plant under the engine's joint motion), so that the analysis can tell what the
//! engine's integrator adds from what its drive adds.

use super::harness::{run, run_reference, Drive, RunError, Stop};
use super::matched::{matched_runs, MatchedRuns};
use super::trajectory::Trajectory;
use crate::plant::PlantKind;
use crate::scenario::Scenario;

/// One level of a convergence study.
#[derive(Debug, Clone)]
pub struct LevelRuns {
    /// Engine substeps per sample.
    pub substeps: usize,
    /// The engine replaying the reference's joint rates.
    pub engine: Trajectory,
    /// The reference plant under the engine's joint motion.
    pub matched: MatchedRuns,
    /// Wall-clock cost of the engine run per sample \[us\] (indicative; see the benches).
    pub cost_us_per_sample: f64,
}

/// The runs of a convergence study.
#[derive(Debug, Clone)]
pub struct ConvergenceRuns {
    /// The engine plant studied.
    pub plant: &'static PlantKind,
    /// The reference run whose joint rates are replayed.
    pub reference: Trajectory,
    /// The levels, in the order asked for.
    pub levels: Vec<LevelRuns>,
}

/// Runs the convergence study of `plant` on `sc` at each substep count in `substeps`.
pub fn convergence_runs(
    sc: &Scenario,
    plant: &'static PlantKind,
    substeps: &[usize],
) -> Result<ConvergenceRuns, RunError> {
    convergence_runs_until(sc, plant, substeps, || false)
}

/// [`convergence_runs`], stopped between samples of an engine run with
/// [`Stop::Interrupted`] once `interrupted` says so.
pub fn convergence_runs_until(
    sc: &Scenario,
    plant: &'static PlantKind,
    substeps: &[usize],
    interrupted: impl Fn() -> bool + Sync,
) -> Result<ConvergenceRuns, RunError> {
    let reference = run_reference(sc)?;
    let drive = Drive::Replay(reference.applied_rates());
    let mut levels = Vec::new();
    let observe = Stop::when(&interrupted);
    for &m in substeps {
        let mut settings = sc.plants.clone();
        (plant.set_substeps)(&mut settings, m);
        let started = std::time::Instant::now();
        let mut p = plant.build(&sc.system, &sc.initial, &settings)?;
        let engine = run(sc, &mut [p.as_mut()], &drive, &[], &observe)?.remove(0);
        let cost = started.elapsed().as_secs_f64() * 1e6 / sc.samples().max(1) as f64;
        levels.push(LevelRuns {
            substeps: m,
            matched: matched_runs(sc, &engine)?,
            engine,
            cost_us_per_sample: cost,
        });
    }
    Ok(ConvergenceRuns {
        plant,
        reference,
        levels,
    })
}
