//! The settings of the rapier plants (scenario section `[engine]`): plain data, no engine
//! types, so the scenario layer can build them without reaching into the engine.

use crate::model::ModelError;

/// How the multibody's joints follow the commanded rates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointDrive {
    /// The joint rate is prescribed: held exactly at the command through the sample, the
    /// object and the robots answering through the engine's own dynamics, with the joint-only
    /// impulse from the engine's mass matrix at each change of the command.
    Kinematic,
    /// An acceleration-based velocity motor per joint tracks the command (and trails it).
    Motor,
}

impl JointDrive {
    /// The name in files and reports.
    pub fn name(self) -> &'static str {
        match self {
            JointDrive::Kinematic => "kinematic",
            JointDrive::Motor => "motor",
        }
    }
}

/// Engine settings shared by both rapier formulations.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EngineSettings {
    /// Substeps per controller sample (rapier's `num_solver_iterations`): the count a plant
    /// runs with (with `auto_substeps`, the count chosen for it, or the count a plant that is
    /// not sized by its step runs at).
    pub substeps: usize,
    /// `substeps = "auto"`: each plant that is sized by its step gets the fewest substeps that
    /// meet the agreement target, from pilot runs (`analysis::sizing`).
    pub auto_substeps: bool,
    /// PGS iterations inside each substep (rapier's `num_internal_pgs_iterations`).
    pub pgs_iterations: usize,
    /// Velocity-motor gain of every motor-driven joint (`MotorModel::AccelerationBased`)
    /// \[1/s\].
    pub motor_gain: f64,
    /// How the multibody's joints are driven (the impulse-joint formulation always uses
    /// motors).
    pub drive: JointDrive,
}

impl Default for EngineSettings {
    fn default() -> Self {
        // The fewest substeps that meet the targets on the paper's R-O-R with the kinematic
        // drive (median GJM prediction error and momentum drift <= 1e-5; README, results).
        Self {
            substeps: 33,
            auto_substeps: false,
            pgs_iterations: 8,
            motor_gain: 1e5,
            drive: JointDrive::Kinematic,
        }
    }
}

impl EngineSettings {
    /// Checks the settings; returns the field and rule broken.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.substeps == 0 {
            return Err(ModelError::field("engine.substeps", "must be at least 1"));
        }
        if !(1..=1000).contains(&self.pgs_iterations) {
            return Err(ModelError::field(
                "engine.pgs_iterations",
                format!(
                    "must be at least 1 and at most 1000 (each substep runs them all), got {}",
                    self.pgs_iterations
                ),
            ));
        }
        if !(self.motor_gain.is_finite() && self.motor_gain > 0.0 && self.motor_gain <= 1e9) {
            return Err(ModelError::field(
                "engine.motor_gain",
                format!(
                    "must be finite, > 0 and <= 1e9 1/s (above 1e4 the motors track as well as \
                     they can; larger gains only scale the solver's products), got {}",
                    self.motor_gain
                ),
            ));
        }
        Ok(())
    }
}
