//! The settings of the MuJoCo plant (scenario section `[mujoco]`): plain data, no MuJoCo types,
//! so the scenario layer builds them whether or not the `mujoco` feature is on.

use crate::model::ModelError;
use crate::plant::rapier::JointDrive;

/// Which integrator advances MuJoCo's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// MuJoCo's semi-implicit Euler (`mjINT_EULER`): first order.
    Euler,
    /// MuJoCo's `mjINT_IMPLICITFAST`: first order, implicit in the velocity-dependent forces.
    Implicitfast,
    /// Classical fourth-order Runge-Kutta. With the kinematic drive it is the plant's own RK4
    /// over MuJoCo's mass matrix and bias forces, the joint rates held through the step (so the
    /// joint accelerations are zero at every stage, which MuJoCo's `mjINT_RK4` cannot keep: it
    /// holds `qfrc_applied` over the step and is second order then); with the motor drive it
    /// is MuJoCo's `mjINT_RK4`.
    Rk4,
}

impl Integrator {
    /// The name in files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::Implicitfast => "implicitfast",
            Integrator::Rk4 => "rk4",
        }
    }
}

/// The MuJoCo plant's settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MujocoSettings {
    /// The integrator.
    pub integrator: Integrator,
    /// MuJoCo steps per controller sample (the timestep is the period over this); with
    /// `auto_substeps`, the count chosen for the run.
    pub substeps: usize,
    /// `substeps = "auto"`: the fewest steps that meet the agreement target, from pilot runs
    /// (`analysis::sizing`).
    pub auto_substeps: bool,
    /// How the joints follow the command: `kinematic` (rates prescribed, the joint-only impulse
    /// and zero-joint-acceleration forces from MuJoCo's own mass matrix) or `motor` (a
    /// velocity actuator per joint).
    pub drive: JointDrive,
    /// Gain of the velocity actuators of the motor drive, `tau = kv (u - qdot)` \[N m s/rad or
    /// N s/m\].
    pub kv: f64,
}

impl Default for MujocoSettings {
    fn default() -> Self {
        // RK4 with the kinematic drive reaches the 1e-5 agreement target on every shipped
        // scenario at one step per sample (README, the engine table).
        Self {
            integrator: Integrator::Rk4,
            substeps: 1,
            auto_substeps: false,
            drive: JointDrive::Kinematic,
            kv: 1e6,
        }
    }
}

impl MujocoSettings {
    /// Checks the settings; returns the field and rule broken.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.substeps == 0 {
            return Err(ModelError::field("mujoco.substeps", "must be at least 1"));
        }
        if !(self.kv.is_finite() && self.kv > 0.0 && self.kv <= 1e12) {
            return Err(ModelError::field(
                "mujoco.kv",
                format!("must be finite, > 0 and <= 1e12, got {}", self.kv),
            ));
        }
        Ok(())
    }
}
