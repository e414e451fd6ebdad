//! The plants the controller drives, behind one [`Plant`] trait so that the harness cannot
//! tell them apart: the analytic momentum-conserving stepper ([`analytic`]) and, later, the
//! rapier3d-f64 engine.

pub mod analytic;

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
        /// Simulation time [s].
        time: f64,
    },
    /// A numerical failure inside the plant (e.g. a singular momentum matrix).
    #[error("{plant}: at t = {time:.3} s: {message}")]
    Numeric {
        /// The plant.
        plant: String,
        /// Simulation time [s].
        time: f64,
        /// What failed.
        message: String,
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
    /// Simulation time [s].
    fn time(&self) -> f64;
    /// The configuration now.
    fn state(&self) -> State;
    /// Sets the joint rates to hold over the next [`Plant::advance`] (zero-order hold).
    fn apply(&mut self, qdot: &DVector<f64>) -> Result<(), PlantError>;
    /// Advances by `dt` [s] with the applied joint rates held.
    fn advance(&mut self, dt: f64) -> Result<(), PlantError>;
    /// The joint rates the plant actually has now [rad/s or m/s].
    fn joint_rates(&self) -> DVector<f64>;
    /// The object's twist now: velocity of its centre of mass and angular velocity, world frame.
    fn object_twist(&self) -> Twist;
    /// Total momentum now (linear, and angular about the world origin).
    fn momentum(&self) -> Momentum;
}
