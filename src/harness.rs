//! The loop that steps controllers and plants side by side, sample by sample.
//!
//! At each sample `k` every plant is shown to its own copy of the controller, the controller's
//! applied rate is held over `[k, k+1)`, and the plant advances by T. The readings of a sample
//! (actual joint rates, object twist, momentum) are the plant's at the end of that interval,
//! `t_{k+1}`, under the rate it held.

use crate::control::{ControlError, ControlOutput, Controller, TaskPose};
use crate::plant::{Plant, PlantError};
use crate::scenario::Scenario;
use crate::state::{Momentum, State, Twist};
use nalgebra::DVector;

/// One sample of one plant's run.
#[derive(Debug, Clone)]
pub struct Sample {
    /// Sample index.
    pub k: usize,
    /// Time of the sample \[s\].
    pub t: f64,
    /// Configuration at `t`.
    pub state: State,
    /// The desired task pose at `t`.
    pub desired: TaskPose,
    /// The measured task pose at `t`.
    pub actual: TaskPose,
    /// The task error `e(k)` in the task's rows (\[m\], \[rad\]).
    pub error: DVector<f64>,
    /// The command computed at `k`.
    pub commanded: DVector<f64>,
    /// The rate held over `[k, k+1)`.
    pub applied: DVector<f64>,
    /// Smallest singular value of the J* the controller used.
    pub sigma_min: f64,
    /// Readings at the end of `[k, k+1)` (absent for the final sample, which is not advanced).
    pub readings: Option<Readings>,
}

/// What a plant reports at the end of a sample interval.
#[derive(Debug, Clone)]
pub struct Readings {
    /// Joint rates the plant actually has \[rad/s\].
    pub joint_rates: DVector<f64>,
    /// The object's twist (centre-of-mass velocity, angular velocity), world frame.
    pub object_twist: Twist,
    /// Total momentum.
    pub momentum: Momentum,
    /// The configuration at the end of the interval.
    pub state: State,
    /// How far the plant's joints are from holding \[m\] (see [`Plant::joint_slip`]).
    pub joint_slip: f64,
}

/// One plant's whole run.
#[derive(Debug, Clone)]
pub struct Trajectory {
    /// The plant's name.
    pub plant: String,
    /// Samples `0..=N`.
    pub samples: Vec<Sample>,
    /// Unit-rate probes of every joint, at the samples asked for.
    pub probes: Vec<(usize, Vec<crate::plant::Probe>)>,
}

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The controller stopped (singularity, numerical failure).
    #[error("controller of plant '{plant}': {source}")]
    Control {
        /// The plant.
        plant: String,
        /// The cause.
        source: ControlError,
    },
    /// A plant failed to advance.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The observer asked to stop (e.g. Ctrl-C, or a log that could not be written).
    #[error("run stopped at sample {k}: {reason}")]
    Stopped {
        /// Sample index.
        k: usize,
        /// Why.
        reason: String,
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

/// Runs every plant for the scenario's whole course, in lock-step, sample by sample.
///
/// At each sample in `probe_at` every plant is also probed (on a copy) with a unit rate on
/// each joint alone for one sample. `observe` sees each sample of all plants as soon as it
/// exists and may stop the run by returning an error message.
pub fn run(
    sc: &Scenario,
    plants: &mut [&mut dyn Plant],
    drive: &Drive,
    probe_at: &[usize],
    mut observe: impl FnMut(usize, &[&Sample]) -> Result<(), String>,
) -> Result<Vec<Trajectory>, RunError> {
    let n = sc.samples();
    let period = sc.controller.period;
    let mut controllers: Vec<Controller> = plants
        .iter()
        .map(|p| Controller::new(sc, &p.state()))
        .collect();
    let mut out: Vec<Trajectory> = plants
        .iter()
        .map(|p| Trajectory {
            plant: p.name().to_string(),
            samples: Vec::with_capacity(n + 1),
            probes: Vec::new(),
        })
        .collect();
    for k in 0..=n {
        for (i, plant) in plants.iter_mut().enumerate() {
            let state = plant.state();
            let c: ControlOutput =
                controllers[i]
                    .step(k, &state)
                    .map_err(|source| RunError::Control {
                        plant: plant.name().to_string(),
                        source,
                    })?;
            if probe_at.contains(&k) {
                let mut probes = Vec::new();
                for j in 0..plant.system().dof() {
                    if let Some(p) = plant.probe(j, 1.0, period) {
                        probes.push(p?);
                    }
                }
                out[i].probes.push((k, probes));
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
                Some(Readings {
                    joint_rates: plant.joint_rates(),
                    object_twist: plant.object_twist(),
                    momentum: plant.momentum(),
                    state: plant.state(),
                    joint_slip: plant.joint_slip(),
                })
            } else {
                None
            };
            out[i].samples.push(Sample {
                k,
                t: k as f64 * period,
                state,
                desired: c.desired,
                actual: c.actual,
                error: c.error,
                commanded: c.computed,
                applied,
                sigma_min: c.sigma_min,
                readings,
            });
        }
        let latest: Vec<&Sample> = out.iter().filter_map(|t| t.samples.last()).collect();
        observe(k, &latest).map_err(|reason| RunError::Stopped { k, reason })?;
    }
    Ok(out)
}

/// Runs every plant closed-loop with its own copy of the controller (see [`run`]).
pub fn run_closed_loop(
    sc: &Scenario,
    plants: &mut [&mut dyn Plant],
    observe: impl FnMut(usize, &[&Sample]) -> Result<(), String>,
) -> Result<Vec<Trajectory>, RunError> {
    run(sc, plants, &Drive::ClosedLoop, &[], observe)
}

/// Runs the scenario closed-loop on the analytic plant alone.
pub fn run_analytic(sc: &Scenario) -> Result<Trajectory, RunError> {
    let mut plant =
        crate::plant::analytic::AnalyticPlant::new(&sc.system, &sc.initial, sc.analytic.substeps);
    let mut plants: Vec<&mut dyn Plant> = vec![&mut plant];
    let mut out = run_closed_loop(sc, &mut plants, |_, _| Ok(()))?;
    Ok(out.remove(0))
}

impl Trajectory {
    /// The rates each sample held, for replaying this run into another plant.
    pub fn applied_rates(&self) -> Vec<DVector<f64>> {
        self.samples.iter().map(|s| s.applied.clone()).collect()
    }
}
