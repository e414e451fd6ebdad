//! The plants the controller drives, behind one [`Plant`] trait so that the harness cannot
//! tell them apart: the analytic momentum-conserving stepper ([`analytic`]) and the
//! rapier3d-f64 engine in two formulations ([`rapier`]): reduced-coordinate multibody and rigid
//! bodies with impulse joints; and MuJoCo 3.17 ([`mujoco`], with the cargo feature `mujoco`).
//! Each plant defines its [`PlantKind`] (name, role, how it is built) beside its code; the
//! [`registry`] lists them; nothing above this layer names a concrete plant.

pub mod analytic;
pub mod kind;
pub mod mujoco;
pub mod rapier;
pub mod registry;

pub use kind::{PlantKind, PlantSettings, Role, Sizing};

use crate::algorithms::NumericError;
use crate::model::System;
use crate::state::{Momentum, State, Twist};
use nalgebra::{DVector, Matrix6xX};

/// Why a plant could not be built or could not advance.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The state became NaN or infinite.
    #[error("{plant}: state is not finite at t = {time:.3} s")]
    NotFinite {
        /// The plant.
        plant: &'static str,
        /// Simulation time \[s\].
        time: f64,
    },
    /// The state is finite but beyond the model's length limit: the plant's integration blew
    /// up (a free-floating system's centre of mass stays where it starts, so no run of a valid
    /// model gets there), and every figure derived from it would be round-off of huge numbers.
    #[error(
        "{plant}: diverged at t = {time:.3} s: {what} is {value:.3e} {unit}, beyond the \
         {limit:e} {unit} the model's lengths are bounded by (its integration blew up; more \
         substeps or slower joint rates, e.g. controller.damping > 0, may keep it \
         stable)"
    )]
    Diverged {
        /// The plant.
        plant: &'static str,
        /// Simulation time \[s\].
        time: f64,
        /// Which coordinate.
        what: String,
        /// Its magnitude.
        value: f64,
        /// Its unit.
        unit: &'static str,
        /// The bound.
        limit: f64,
    },
    /// A numerical failure inside the plant (e.g. a singular momentum matrix).
    #[error("{plant}: at t = {time:.3} s: {source}")]
    Numeric {
        /// The plant.
        plant: &'static str,
        /// Simulation time \[s\].
        time: f64,
        /// What failed.
        source: NumericError,
    },
    /// A joint-rate command with a NaN or infinite entry.
    #[error("{plant}: joint-rate command is not finite")]
    NotFiniteCommand {
        /// The plant.
        plant: &'static str,
    },
    /// A joint-rate vector of the wrong size.
    #[error("{plant}: joint-rate command has {got} entries, the system has {expected} joints")]
    Size {
        /// The plant.
        plant: &'static str,
        /// Entries given.
        got: usize,
        /// Joints.
        expected: usize,
    },
    /// The engine could not represent the system.
    #[error("{plant}: cannot build the model: {reason}")]
    Build {
        /// The plant.
        plant: &'static str,
        /// What the engine refused.
        reason: String,
    },
}

/// What a plant reports at the end of a sample interval: everything the comparison reads,
/// taken in one call so that each reading is computed once.
#[derive(Debug, Clone, PartialEq)]
pub struct Readings {
    /// Joint rates the plant actually has \[rad/s or m/s\].
    pub joint_rates: DVector<f64>,
    /// The object's twist (centre-of-mass velocity, angular velocity), world frame.
    pub object_twist: Twist,
    /// Total momentum (linear, and angular about the world origin).
    pub momentum: Momentum,
    /// The configuration.
    pub state: State,
    /// How far the plant's joints are from holding \[m\]: the largest distance between the two
    /// bodies' copies of a joint anchor. Zero for plants whose joints hold by construction.
    pub joint_slip: f64,
}

/// A model of the robots and the object that a controller can drive.
///
/// The readings describe the plant *at the current sample*: after [`Plant::advance`], at the
/// end of the sample just completed, with the rate the plant actually has there.
pub trait Plant: Send {
    /// What kind of plant this is (name, role, settings).
    fn kind(&self) -> &'static PlantKind;
    /// The system it models.
    fn system(&self) -> &System;
    /// Simulation time \[s\].
    fn time(&self) -> f64;
    /// The configuration now.
    fn state(&self) -> State;
    /// Sets the joint rates to hold over the next [`Plant::advance`] (zero-order hold).
    fn apply(&mut self, qdot: &DVector<f64>) -> Result<(), PlantError>;
    /// Advances by `dt` \[s\] with the applied joint rates held.
    fn advance(&mut self, dt: f64) -> Result<(), PlantError>;
    /// Joint rates, object twist, momentum, configuration and joint slip now.
    fn readings(&self) -> Readings;
    /// The response to a rate `rate` on joint `joint` alone, held for `dt` from rest at the
    /// current configuration, computed on a copy (the plant itself is untouched). `None` for a
    /// plant that cannot be copied.
    fn probe(&self, _joint: usize, _rate: f64, _dt: f64) -> Option<Result<Probe, PlantError>> {
        None
    }
    /// The object map of the plant's own model at the current configuration, with no
    /// integration in it: `-M_rr^-1 M_rj` from the engine's generalized mass matrix (`r` the
    /// object's free root, `j` the joints), each column the object's twist (centre-of-mass
    /// velocity, angular velocity, world frame) per unit rate of one joint under zero momentum,
    /// as [`object_map`](crate::algorithms::gjm::object_map) gives it from the model. `None`
    /// (the default) for a plant without a generalized mass matrix of its own: the analytic
    /// plant *is* the GJM, the impulse plant's bodies are free rigid bodies.
    fn model_object_map(&self) -> Option<Result<Matrix6xX<f64>, PlantError>> {
        None
    }
    /// The plant's name (its kind's).
    fn name(&self) -> &'static str {
        self.kind().name
    }
}

/// Checks that a joint-rate command has one entry per joint and every entry finite.
pub(crate) fn check_rates(
    plant: &'static str,
    qdot: &DVector<f64>,
    dof: usize,
) -> Result<(), PlantError> {
    if qdot.len() != dof {
        return Err(PlantError::Size {
            plant,
            got: qdot.len(),
            expected: dof,
        });
    }
    if !qdot.iter().all(|x| x.is_finite()) {
        return Err(PlantError::NotFiniteCommand { plant });
    }
    Ok(())
}

/// Checks a configuration after a step: finite ([`PlantError::NotFinite`]) and within the
/// model's length limit ([`PlantError::Diverged`]: the object's origin within
/// [`MAX_LENGTH`](crate::model::limits::MAX_LENGTH) of the world's, every joint coordinate
/// within that many metres or radians).
pub(crate) fn check_state(plant: &'static str, state: &State, time: f64) -> Result<(), PlantError> {
    let ok = state.q.iter().all(|x| x.is_finite())
        && state.root.translation.vector.iter().all(|x| x.is_finite())
        && state.root.rotation.coords.iter().all(|x| x.is_finite());
    if !ok {
        return Err(PlantError::NotFinite { plant, time });
    }
    let limit = crate::model::limits::MAX_LENGTH;
    let distance = state.root.translation.vector.norm();
    if distance > limit {
        return Err(PlantError::Diverged {
            plant,
            time,
            what: "the object's distance from the origin".into(),
            value: distance,
            unit: "m",
            limit,
        });
    }
    if let Some((j, q)) = state.q.iter().enumerate().find(|(_, q)| q.abs() > limit) {
        return Err(PlantError::Diverged {
            plant,
            time,
            what: format!("joint coordinate {j}"),
            value: q.abs(),
            unit: "m or rad",
            limit,
        });
    }
    Ok(())
}

/// A plant's response to a unit-rate probe of one joint (see [`Plant::probe`]).
#[derive(Debug, Clone)]
pub struct Probe {
    /// The joint probed.
    pub joint: usize,
    /// The configuration at the end of the probe.
    pub state: State,
    /// The object's twist at the end.
    pub twist: Twist,
    /// All joint rates at the end (the probed one near `rate`, the others near 0).
    pub joint_rates: DVector<f64>,
}

/// Runs a probe on a plant already brought to rest: applies `rate` to `joint` alone and
/// advances by `dt`.
pub(crate) fn run_probe(
    p: &mut dyn Plant,
    joint: usize,
    rate: f64,
    dt: f64,
) -> Result<Probe, PlantError> {
    let mut u = DVector::zeros(p.system().dof());
    u[joint] = rate;
    p.apply(&u)?;
    p.advance(dt)?;
    let r = p.readings();
    Ok(Probe {
        joint,
        state: r.state,
        twist: r.object_twist,
        joint_rates: r.joint_rates,
    })
}
