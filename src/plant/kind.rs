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
    /// The substeps per sample this plant runs with under `settings` (the count given, or the
    /// count `"auto"` starts from before it is sized).
    pub substeps: fn(&PlantSettings) -> usize,
    /// Sets the substeps per sample this plant runs with, exactly (no `"auto"` after it): the
    /// convergence study's ladder, a pilot's level, `--substeps`.
    pub set_substeps: fn(&mut PlantSettings, usize),
    /// How `substeps = "auto"` sizes this plant.
    pub sizing: Sizing,
}

/// How a plant's substeps are sized when its settings say `substeps = "auto"`.
#[derive(Debug, Clone, Copy)]
pub enum Sizing {
    /// By pilot runs: the first at `first_pilot` substeps, the second at twice that; `auto`
    /// says whether the plant's settings ask for it.
    Pilots {
        /// Substeps of the first (cheapest) pilot run.
        first_pilot: usize,
        /// Whether the settings say `substeps = "auto"`.
        auto: fn(&PlantSettings) -> bool,
    },
    /// Not sized by its step: the plant runs at the count its settings give, for the reason
    /// stated (the report prints it when `auto` says the settings asked for sizing).
    Fixed {
        /// Why the step does not size it.
        why: &'static str,
        /// Whether the settings say `substeps = "auto"`.
        auto: fn(&PlantSettings) -> bool,
    },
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

impl Sizing {
    /// Whether `settings` ask for this plant to be sized (`substeps = "auto"`).
    pub fn asked(&self, settings: &PlantSettings) -> bool {
        match self {
            Sizing::Pilots { auto, .. } | Sizing::Fixed { auto, .. } => auto(settings),
        }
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
