//! The plants the controller drives, behind one [`Plant`] trait so that the harness cannot
//! tell them apart: the analytic momentum-conserving stepper ([`analytic`]) and the
//! rapier3d-f64 engine in two formulations, reduced-coordinate multibody ([`multibody`]) and
//! rigid bodies with impulse joints ([`impulse`]).

pub mod analytic;
pub mod engine;
pub mod impulse;
pub mod multibody;

use crate::model::System;
use crate::state::{Momentum, State, Twist};
use nalgebra::DVector;

/// Why a plant could not advance.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The state became NaN or infinite.
    #[error("{plant}: state is not finite at t = {time:.3} s")]
    NotFinite {
        /// The plant.
        plant: String,
        /// Simulation time \[s\].
        time: f64,
    },
    /// A numerical failure inside the plant (e.g. a singular momentum matrix).
    #[error("{plant}: at t = {time:.3} s: {message}")]
    Numeric {
        /// The plant.
        plant: String,
        /// Simulation time \[s\].
        time: f64,
        /// What failed.
        message: String,
    },
    /// A joint-rate command with a NaN or infinite entry.
    #[error("{plant}: joint-rate command is not finite")]
    NotFiniteCommand {
        /// The plant.
        plant: String,
    },
    /// A joint-rate vector of the wrong size.
    #[error("{plant}: joint-rate command has {got} entries, the system has {expected} joints")]
    Size {
        /// The plant.
        plant: String,
        /// Entries given.
        got: usize,
        /// Joints.
        expected: usize,
    },
}

/// A model of the robots and the object that a controller can drive.
///
/// The readings (`object_twist`, `joint_rates`, `momentum`) describe the plant *at the current
/// sample*: after [`Plant::advance`], at the end of the sample just completed, with the rate
/// the plant actually has there.
pub trait Plant {
    /// Short name used in reports and logs (`analytic`, `engine`, ...).
    fn name(&self) -> &str;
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
    /// The joint rates the plant actually has now \[rad/s or m/s\].
    fn joint_rates(&self) -> DVector<f64>;
    /// The object's twist now: velocity of its centre of mass and angular velocity, world frame.
    fn object_twist(&self) -> Twist;
    /// Total momentum now (linear, and angular about the world origin).
    fn momentum(&self) -> Momentum;
    /// How far the joints are from holding \[m\]: the largest distance between the two bodies'
    /// copies of a joint anchor. Zero for plants whose joints hold by construction.
    fn joint_slip(&self) -> f64 {
        0.0
    }
    /// The response to a rate `rate` on joint `joint` alone, held for `dt` from rest at the
    /// current configuration, computed on a copy (the plant itself is untouched). `None` for a
    /// plant that cannot be copied.
    fn probe(&self, _joint: usize, _rate: f64, _dt: f64) -> Option<Result<Probe, PlantError>> {
        None
    }
}

/// Checks that a joint-rate command has one entry per joint and every entry finite.
pub(crate) fn check_rates(plant: &str, qdot: &DVector<f64>, dof: usize) -> Result<(), PlantError> {
    if qdot.len() != dof {
        return Err(PlantError::Size {
            plant: plant.into(),
            got: qdot.len(),
            expected: dof,
        });
    }
    if !qdot.iter().all(|x| x.is_finite()) {
        return Err(PlantError::NotFiniteCommand {
            plant: plant.into(),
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
pub fn run_probe(p: &mut dyn Plant, joint: usize, rate: f64, dt: f64) -> Result<Probe, PlantError> {
    let mut u = DVector::zeros(p.system().dof());
    u[joint] = rate;
    p.apply(&u)?;
    p.advance(dt)?;
    Ok(Probe {
        joint,
        state: p.state(),
        twist: p.object_twist(),
        joint_rates: p.joint_rates(),
    })
}
