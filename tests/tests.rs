//! The freefloat validation suite: one test binary whose modules read like a table of
//! contents. Every assertion states its tolerance and why, and prints the measured figure
//! beside the bound.

#[path = "suite/support.rs"]
mod support;

/// The analytic side allocates nothing after start-up (counted by this binary's allocator).
#[path = "suite/allocation.rs"]
mod allocation;

#[global_allocator]
static ALLOCATOR: allocation::Counting = allocation::Counting;

/// Momentum identity, root invariance, reference-point invariance, covariance.
#[path = "suite/invariants.rs"]
mod invariants;

/// Finite differences of the kinematics on the configuration manifold; the integrator's order.
#[path = "suite/analytic.rs"]
mod analytic;

/// The paper's Section 5 on the analytic plant: tracking, conservation, delays, singularities.
#[path = "suite/tracking.rs"]
mod tracking;

/// The rapier models against the GJM: mass properties, the engine's traps, agreement bounds.
#[path = "suite/engine.rs"]
mod engine;

/// Random robots: seeded property tests of the identities and of engine agreement.
#[path = "suite/random.rs"]
mod random;

/// Every shipped scenario against its baseline.
#[path = "suite/regression.rs"]
mod regression;

/// MCAP logs: round trip, safe writing, determinism.
#[path = "suite/logs.rs"]
mod logs;

/// What a person sees: the viewer layout's keys and palette, the display frames, the SVG plots.
#[path = "suite/viewer.rs"]
mod viewer;

/// Damaged and hostile logs: CRCs, forged summaries and offsets, cuts, zstd bombs; a seeded fuzz.
#[path = "suite/hostile_logs.rs"]
mod hostile_logs;

/// Scenario validation: every rule has an error naming file, field and rule.
#[path = "suite/scenario.rs"]
mod scenario;

/// Hostile input, damaged files, signals, full disks and concurrent runs.
#[path = "suite/hostile.rs"]
mod hostile;

/// Issue 18's output files: inputs and special files never replaced, whole sets, clean-up of
/// what is provably a dead run's, no lock cycle, signals while waiting, bounded threads.
#[path = "suite/hostile_outputs.rs"]
mod hostile_outputs;

/// The layers of `src/` and the one direction of their imports.
#[path = "suite/architecture.rs"]
mod architecture;

/// Robots from URDF: the same robot twice, re-rooting, merging, errors, massless links, visuals.
/// A URDF robot's links overridden in the scenario, a spacecraft bus on its base; its limits.
#[path = "suite/urdf_links.rs"]
mod urdf_links;

#[path = "suite/urdf.rs"]
mod urdf;

/// The process boundary: exit codes, messages, output formats.
#[path = "suite/cli.rs"]
mod cli;

/// Parameter sweeps: the grid, refusals before running, the CSV against `run`, threads.
#[path = "suite/sweep.rs"]
mod sweep;

/// `substeps = "auto"`: engines sized to the agreement target by pilot runs.
#[path = "suite/sizing.rs"]
mod sizing;

/// Sweeps in shards: N processes merged into the unsharded file, byte for byte; refusals.
#[path = "suite/shard.rs"]
mod shard;

/// Physical properties pinned without any baseline: oracles computed another way, in 3-D.
#[path = "suite/physics.rs"]
mod physics;

/// Hostile inputs, second round: meshes, devices and oversize files, grids, escapes, nesting,
/// misleading messages, what a model may cost, interrupts.
#[path = "suite/hostile_inputs.rs"]
mod hostile_inputs;

/// The MuJoCo plant (cargo feature `mujoco`): its mass-matrix J*, momentum across a rate step,
/// the replay at 1 ms and the integrators' orders.
#[cfg(feature = "mujoco")]
#[path = "suite/mujoco.rs"]
mod mujoco;
