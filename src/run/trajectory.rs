//! What a run produces: one [`Trajectory`] per plant, a [`Sample`] per controller sample.

use crate::control::TaskPose;
use crate::plant::{PlantKind, Probe, Readings};
use crate::state::State;
use nalgebra::{DVector, Matrix6xX};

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
    /// The object map of the plant's own mass matrix at `t` ([`Plant::model_object_map`]);
    /// `None` for a plant without one.
    ///
    /// [`Plant::model_object_map`]: crate::plant::Plant::model_object_map
    pub model_map: Option<Matrix6xX<f64>>,
    /// Readings at the end of `[k, k+1)` (absent for the final sample, which is not advanced).
    pub readings: Option<Readings>,
}

/// One plant's whole run.
#[derive(Debug, Clone)]
pub struct Trajectory {
    /// The plant.
    pub plant: &'static PlantKind,
    /// Samples `0..=N`.
    pub samples: Vec<Sample>,
    /// Unit-rate probes of every joint, at the samples asked for.
    pub probes: Vec<(usize, Vec<Probe>)>,
}

impl Trajectory {
    /// The rates each sample held, for replaying this run into another plant.
    pub fn applied_rates(&self) -> Vec<DVector<f64>> {
        self.samples.iter().map(|s| s.applied.clone()).collect()
    }

    /// The plant's name.
    pub fn name(&self) -> &'static str {
        self.plant.name
    }
}
