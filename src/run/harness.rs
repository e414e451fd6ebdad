//! The loop that steps controllers and plants side by side, sample by sample.
//!
//! At each sample `k` every plant is shown to its own copy of the controller, the controller's
//! applied rate is held over `[k, k+1)`, and the plant advances by T. The readings of a sample
//! (actual joint rates, object twist, momentum) are the plant's at the end of that interval,
//! `t_{k+1}`, under the rate it held, taken once. The plants of a run share nothing, so each
//! runs on its own thread.

use super::trajectory::{Sample, Trajectory};
use crate::control::{ControlError, ControlOutput, Controller};
use crate::plant::{Plant, PlantError};
use crate::scenario::Scenario;
use nalgebra::DVector;

/// Why an observer stopped a run.
#[derive(Debug, thiserror::Error)]
pub enum Stop {
    /// The user asked (Ctrl-C, a signal).
    #[error("interrupted")]
    Interrupted,
    /// The observer failed (e.g. a log that could not be written).
    #[error(transparent)]
    Failed(Box<dyn std::error::Error + Send + Sync>),
}

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The controller stopped (singularity, numerical failure).
    #[error("controller of plant '{plant}': {source}")]
    Control {
        /// The plant.
        plant: &'static str,
        /// The cause.
        source: ControlError,
    },
    /// A plant failed to build or to advance.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The observer asked to stop.
    #[error("run stopped at sample {k}: {reason}")]
    Stopped {
        /// Sample index.
        k: usize,
        /// Why.
        reason: Stop,
    },
}

/// Where each plant's joint rates come from.
#[derive(Debug, Clone)]
pub enum Drive {
    /// Closed loop: each plant with its own copy of the controller.
    ClosedLoop,
    /// Open loop: the given rate sequence (one per sample, e.g. the analytic run's applied
    /// rates) is played into every plant; the controller only measures the task error.
    Replay(Vec<DVector<f64>>),
}

/// Runs every plant for the scenario's whole course, each with its own controller and on its
/// own thread (the plants of a run are independent: each sees only its own states), sample by
/// sample. The trajectories are those of a sequential run, bit for bit, in plant order.
///
/// At each sample in `probe_at` every plant is also probed (on a copy) with a unit rate on
/// each joint alone for one sample. `observe(plant, k)` is called after each sample of each
/// plant (from that plant's thread) and may stop the run. A plant that fails stops only
/// itself; the error returned is that of the first failing plant in plant order.
pub fn run(
    sc: &Scenario,
    plants: &mut [&mut dyn Plant],
    drive: &Drive,
    probe_at: &[usize],
    observe: impl Fn(usize, usize) -> Result<(), Stop> + Sync,
) -> Result<Vec<Trajectory>, RunError> {
    use rayon::prelude::*;
    plants
        .par_iter_mut()
        .enumerate()
        .map(|(i, plant)| run_one(sc, &mut **plant, drive, probe_at, |k| observe(i, k)))
        .collect::<Vec<_>>()
        .into_iter()
        .collect()
}

/// One plant's whole run.
fn run_one(
    sc: &Scenario,
    plant: &mut dyn Plant,
    drive: &Drive,
    probe_at: &[usize],
    observe: impl Fn(usize) -> Result<(), Stop>,
) -> Result<Trajectory, RunError> {
    let n = sc.samples();
    let period = sc.control.period;
    let mut controller = Controller::new(&sc.system, &sc.control, &plant.state());
    let mut c = ControlOutput::new(&sc.system, &sc.control);
    let mut out = Trajectory {
        plant: plant.kind(),
        samples: Vec::with_capacity(n + 1),
        probes: Vec::new(),
    };
    // The state at the start of each sample is the previous sample's end state.
    let mut state = plant.state();
    for k in 0..=n {
        controller
            .step(k, &state, &mut c)
            .map_err(|source| RunError::Control {
                plant: plant.name(),
                source,
            })?;
        // The engine's own model at the start of the sample (no integration in it).
        let model_map = plant.model_object_map().transpose()?;
        if probe_at.contains(&k) {
            let mut probes = Vec::new();
            for j in 0..plant.system().dof() {
                if let Some(p) = plant.probe(j, 1.0, period) {
                    probes.push(p?);
                }
            }
            out.probes.push((k, probes));
        }
        let applied = match drive {
            Drive::ClosedLoop => c.applied.clone(),
            Drive::Replay(rates) => rates
                .get(k)
                .cloned()
                .unwrap_or_else(|| DVector::zeros(plant.system().dof())),
        };
        let readings = if k < n {
            plant.apply(&applied)?;
            plant.advance(period)?;
            Some(plant.readings())
        } else {
            None
        };
        let next = readings.as_ref().map(|r| r.state.clone());
        out.samples.push(Sample {
            k,
            t: k as f64 * period,
            state,
            desired: c.desired,
            actual: c.actual,
            error: c.error.clone(),
            commanded: c.computed.clone(),
            applied,
            sigma_min: c.sigma_min,
            model_map,
            readings,
        });
        observe(k).map_err(|reason| RunError::Stopped { k, reason })?;
        match next {
            Some(s) => state = s,
            None => break,
        }
    }
    Ok(out)
}

/// Runs the scenario closed loop on the reference (analytic) plant alone.
pub fn run_reference(sc: &Scenario) -> Result<Trajectory, RunError> {
    let kind = crate::plant::registry::reference();
    let mut plant = kind.build(&sc.system, &sc.initial, &sc.plants)?;
    run_one(sc, plant.as_mut(), &Drive::ClosedLoop, &[], |_| Ok(()))
}
