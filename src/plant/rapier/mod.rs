//! The rapier3d-f64 models of a [`System`](crate::model::System), built from the `System`
//! alone: the reduced-coordinate [`MultibodyPlant`] (the object the free root of one multibody)
//! and the [`ImpulsePlant`] (rigid bodies joined by impulse joints). rapier's types stay in this
//! folder; what leaves it is nalgebra.

mod build;
mod impulse;
mod joint;
mod multibody;
mod settings;
mod world;

pub use impulse::{ImpulsePlant, IMPULSE};
pub use multibody::{MultibodyPlant, MULTIBODY};
pub use settings::{EngineSettings, JointDrive};
