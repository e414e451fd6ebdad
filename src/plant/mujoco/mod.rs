//! The MuJoCo 3.17 model of a [`System`](crate::model::System) (through `mujoco-rs`, cargo
//! feature `mujoco`): the object on a free joint, the robots hinge and slide joints, built from
//! the `System` alone as MJCF in memory (`mjcf`), stepped by MuJoCo's integrators or, for RK4
//! with the kinematic drive, by the plant's own RK4 over MuJoCo's dynamics (`plant`). MuJoCo's
//! types stay in this folder. The settings ([`MujocoSettings`]) are plain data and exist in
//! every build, so a scenario's `[mujoco]` table reads the same with or without the feature.

mod settings;

pub use settings::{Integrator, MujocoSettings};

#[cfg(feature = "mujoco")]
mod mjcf;
#[cfg(feature = "mujoco")]
mod plant;

#[cfg(feature = "mujoco")]
pub use plant::MujocoPlant;

#[cfg(feature = "mujoco")]
use crate::plant::{PlantKind, Role};

/// MuJoCo 3.17.
#[cfg(feature = "mujoco")]
pub static MUJOCO: PlantKind = PlantKind {
    name: "mujoco",
    description: "MuJoCo 3.17: the object on a free joint, hinge and slide joints",
    role: Role::Engine,
    build: |sys, initial, s| Ok(Box::new(MujocoPlant::new(sys, initial, &s.mujoco)?)),
    settings: |s| {
        let m = &s.mujoco;
        match m.drive {
            crate::plant::rapier::JointDrive::Kinematic => serde_json::json!({
                "substeps": m.substeps,
                "integrator": m.integrator.name(),
                "drive": m.drive.name(),
            }),
            crate::plant::rapier::JointDrive::Motor => serde_json::json!({
                "substeps": m.substeps,
                "integrator": m.integrator.name(),
                "drive": m.drive.name(),
                "kv": m.kv,
            }),
        }
    },
    substeps: |s| s.mujoco.substeps,
    set_substeps: |s, n| {
        s.mujoco.substeps = n;
        s.mujoco.auto_substeps = false;
    },
    // RK4 meets the agreement target at one step per sample on the shipped scenarios: the
    // first pilot is then the run.
    sizing: crate::plant::Sizing::Pilots {
        first_pilot: 1,
        auto: |s| s.mujoco.auto_substeps,
    },
};
