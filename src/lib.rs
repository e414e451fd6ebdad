//! # freefloat
//!
//! A cross-validation harness for free-floating space robots. It implements the
//! momentum-based Generalized Jacobian Matrix (GJM) of a system of robots holding one
//! floating object, with the object as the root of a single kinematic tree (the paper in
//! `shared/seed`, Eqs. 1-7), the discrete Resolved Motion Rate Control law with its
//! computation and communication delays (Eqs. 8-11), and plants that advance the robots
//! under that law.
//!
//! The crate separates *what the system is* from *what an algorithm computes*:
//!
//! * [`model`]: the immutable description of the tree ([`model::System`]).
//! * [`state`]: the configuration and velocities of one instant.
//! * [`kinematics`], [`momentum`], [`gjm`]: free functions over `(&System, &State)` that fill
//!   caller-owned workspaces.
//! * [`scenario`]: the TOML format people write, with validation errors naming file, field
//!   and rule.
//! * [`control`], [`plant`], [`harness`], [`report`]: the RMRC controller, the plants it drives
//!   behind one [`plant::Plant`] trait, the loop that steps them, and what is reported.

pub mod baseline;
pub mod compare;
pub mod control;
pub mod error;
pub mod gjm;
pub mod harness;
pub mod job;
pub mod kinematics;
pub mod log;
pub mod model;
pub mod momentum;
pub mod plant;
pub mod report;
pub mod scenario;
pub mod se3;
pub mod state;
