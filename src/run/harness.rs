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

impl Stop {
    /// An observer of a run's samples that stops it ([`Stop::Interrupted`]) once `interrupted`
    /// says so, and sees nothing else.
    pub fn when(
        interrupted: impl Fn() -> bool + Sync,
    ) -> impl Fn(usize, usize) -> Result<(), Stop> + Sync {
        move |_, _| {
            if interrupted() {
                Err(Stop::Interrupted)
            } else {
                Ok(())
            }
        }
    }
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
    /// A joint of a robot with `limits = "stop"` went past one of its limits.
    #[error(transparent)]
    Limit(Box<LimitStop>),
    /// The observer asked to stop.
    #[error("run stopped at sample {k}: {reason}")]
    Stopped {
        /// Sample index.
        k: usize,
        /// Why.
        reason: Stop,
    },
}

/// Where and how a joint went past a limit in a run with `limits = "stop"`.
#[derive(Debug, thiserror::Error)]
#[error(
    "{plant}: joint '{joint}' is past its {which} limit at t = {t:.6} s (sample {k}): {value} \
     {unit} against {limit} {unit} (robot '{robot}' has limits = \"stop\"; limits = \"report\" \
     runs on and reports the excursion)"
)]
pub struct LimitStop {
    /// The plant.
    pub plant: &'static str,
    /// The robot.
    pub robot: String,
    /// The joint.
    pub joint: String,
    /// Which limit: `lower`, `upper` or `rate`.
    pub which: &'static str,
    /// The limit, in user units (deg, m, deg/s, m/s).
    pub limit: f64,
    /// The joint's value, in the same units.
    pub value: f64,
    /// Their unit.
    pub unit: String,
    /// Sample index.
    pub k: usize,
    /// Time of the sample \[s\].
    pub t: f64,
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
        if let Some(e) = past_limit(sc, plant.name(), &out.samples[out.samples.len() - 1]) {
            return Err(e);
        }
        observe(k).map_err(|reason| RunError::Stopped { k, reason })?;
        match next {
            Some(s) => state = s,
            None => break,
        }
    }
    Ok(out)
}

/// The first limit a joint of a robot with `limits = "stop"` is past at `sample`: its position
/// at `t_k` against the position range, then its actual rate at the end of the sample against
/// the rate limit (the quantities of `joint_limit_excursion_max` and
/// `joint_rate_limit_excursion_max`); joints in coordinate order.
fn past_limit(sc: &Scenario, plant: &'static str, sample: &Sample) -> Option<RunError> {
    use crate::scenario::LimitsPolicy;
    let sys = &sc.system;
    for (r, robot) in sys.robots.iter().enumerate() {
        if sc.limits.get(r) != Some(&LimitsPolicy::Stop) {
            continue;
        }
        for &j in &robot.joints {
            let joint = &sys.joints[j];
            let user = |x: f64| x / joint.kind.from_user(1.0);
            let unit = joint.kind.user_unit();
            let err = |which, limit: f64, value: f64, unit: String| {
                RunError::Limit(Box::new(LimitStop {
                    plant,
                    robot: robot.name.clone(),
                    joint: joint.name.clone(),
                    which,
                    limit: user(limit),
                    value: user(value),
                    unit,
                    k: sample.k,
                    t: sample.t,
                }))
            };
            let q = sample.state.q[j];
            if let Some((lower, upper)) = joint.limits.position {
                if q < lower {
                    return Some(err("lower", lower, q, unit.to_string()));
                }
                if q > upper {
                    return Some(err("upper", upper, q, unit.to_string()));
                }
            }
            let rate = sample.readings.as_ref().map(|x| x.joint_rates[j]);
            if let (Some(v), Some(rate)) = (joint.limits.velocity, rate) {
                if joint.limits.rate_excursion(rate) > 0.0 {
                    return Some(err("rate", v, rate.abs(), format!("{unit}/s")));
                }
            }
        }
    }
    None
}

/// Runs the scenario closed loop on the reference (analytic) plant alone.
pub fn run_reference(sc: &Scenario) -> Result<Trajectory, RunError> {
    let kind = crate::plant::registry::reference();
    let mut plant = kind.build(&sc.system, &sc.initial, &sc.plants)?;
    run_one(sc, plant.as_mut(), &Drive::ClosedLoop, &[], |_| Ok(()))
}
