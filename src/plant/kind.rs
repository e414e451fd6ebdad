//! What a kind of plant is to the harness: its name, its role, how it is built and the
//! settings it records. Each plant defines its own [`PlantKind`] static beside its code; the
//! [`registry`](super::registry) only lists them, so no plant imports the registry back.
//! How a plant is drawn (its colour) is presentation: `output::palette`.

use super::analytic::AnalyticSettings;
use super::mujoco::MujocoSettings;
use super::rapier::EngineSettings;
use super::{Plant, PlantError};
use crate::model::System;
use crate::state::State;

/// What a plant is to the comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The analytic model the others are measured against; it always runs, first.
    Reference,
    /// An engine model checked against the reference.
    Engine,
}

/// The settings of every plant, as a scenario gives them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlantSettings {
    /// The analytic plant.
    pub analytic: AnalyticSettings,
    /// The rapier plants.
    pub engine: EngineSettings,
    /// The MuJoCo plant (read whether or not the `mujoco` feature is built).
    pub mujoco: MujocoSettings,
}

/// How a plant is built: for a system, at a configuration, with the scenario's settings.
pub type Build = fn(&System, &State, &PlantSettings) -> Result<Box<dyn Plant>, PlantError>;

/// One kind of plant.
pub struct PlantKind {
    /// Name in reports, logs and on the command line (`analytic`, `multibody`, ...).
    pub name: &'static str,
    /// What it is, in a few words.
    pub description: &'static str,
    /// Reference or engine.
    pub role: Role,
    /// Builds the plant for `sys` at the configuration `initial`, at rest.
    pub build: Build,
    /// The settings this plant runs with, as the report and the log record them: the plant
    /// says which of its settings matter for the drive it runs (a JSON value, so the report
    /// needs no type of any plant).
    pub settings: fn(&PlantSettings) -> serde_json::Value,
    /// Sets the substeps per sample this plant runs with (the convergence study's ladder).
    pub set_substeps: fn(&mut PlantSettings, usize),
}

impl std::fmt::Debug for PlantKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

impl PartialEq for PlantKind {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

impl PlantKind {
    /// Builds this plant.
    pub fn build(
        &self,
        sys: &System,
        initial: &State,
        settings: &PlantSettings,
    ) -> Result<Box<dyn Plant>, PlantError> {
        (self.build)(sys, initial, settings)
    }
}
