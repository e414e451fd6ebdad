//! The registry of plants: every kind of plant the harness can run, in one list. Each kind is
//! defined beside its plant ([`PlantKind`]); adding a plant is its own folder plus one entry
//! in [`PLANTS`]. The MuJoCo plant is listed only when the `mujoco` feature is built; a build
//! without it knows the name (see [`NOT_BUILT`]) to say so instead of calling it unknown.

pub use super::kind::{PlantKind, PlantSettings, Role};

/// Every plant, the reference first.
#[cfg(not(feature = "mujoco"))]
pub static PLANTS: [&PlantKind; 3] = [
    &super::analytic::ANALYTIC,
    &super::rapier::MULTIBODY,
    &super::rapier::IMPULSE,
];

/// Every plant, the reference first.
#[cfg(feature = "mujoco")]
pub static PLANTS: [&PlantKind; 4] = [
    &super::analytic::ANALYTIC,
    &super::rapier::MULTIBODY,
    &super::rapier::IMPULSE,
    &super::mujoco::MUJOCO,
];

/// Engines this build leaves out, with why: their names are known (baselines carry their
/// rows), so `check` reports them as not built rather than failing or passing silently.
#[cfg(not(feature = "mujoco"))]
pub static NOT_BUILT: [(&str, &str); 1] = [(
    "mujoco",
    "this binary was built without the `mujoco` feature (bash scripts/mujoco.sh)",
)];

/// Engines this build leaves out, with why (none: every engine is built).
#[cfg(feature = "mujoco")]
pub static NOT_BUILT: [(&str, &str); 0] = [];

/// The reference plant.
pub fn reference() -> &'static PlantKind {
    &super::analytic::ANALYTIC
}

/// The engine plants, in registry order.
pub fn engines() -> impl Iterator<Item = &'static PlantKind> {
    PLANTS.iter().copied().filter(|k| k.role == Role::Engine)
}

/// Why the engine called `name` is not in this build, if it is one that is left out.
pub fn not_built(name: &str) -> Option<&'static str> {
    NOT_BUILT
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, why)| *why)
}
