//! Random robots: deterministic property tests over random trees (1-4 robots, chains of 1-7
//! joints, revolute and prismatic, random 3-D placements and axes, random masses and full
//! inertia tensors that satisfy the physical rules). proptest generates the robot itself
//! (`support::RandomSystem`), so a failing case shrinks (fewer robots, shorter chains, values towards
//! the low ends of their ranges) before it is printed as the scenario TOML that reproduces it.
//! For each: the momentum identity, root invariance, and the engine agreeing with the GJM
//! within a bound that scales with the substep.

use crate::support::{momentum_residual, random_system, Rng};
use freefloat::algorithms::gjm::{
    conventional_object_map, object_map, predicted_object_twist, GjmWorkspace,
};
use freefloat::algorithms::kinematics::Kinematics;
use freefloat::plant::{rapier::MultibodyPlant, Plant};
use freefloat::scenario::Scenario;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

/// A deterministic runner (the same cases on every machine), nothing persisted.
fn runner(cases: u32) -> TestRunner {
    TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        },
        proptest::test_runner::TestRng::deterministic_rng(
            proptest::test_runner::RngAlgorithm::ChaCha,
        ),
    )
}

#[test]
fn random_trees_satisfy_the_momentum_identity_and_root_invariance() {
    let worst = std::cell::Cell::new((0.0f64, 0.0f64));
    runner(64)
        .run(
            &(random_system(1..=4, 1..=7), any::<u64>()),
            |(random, seed)| {
                let (sc, text) = random.scenario();
                let sys = &sc.system;
                let mut ws = GjmWorkspace::new(sys);
                let kin = Kinematics::of(sys, &sc.initial);
                let map = object_map(sys, &kin, &mut ws).unwrap();
                let qdot = Rng::new(seed ^ 1).dvector(sys.dof(), 1.0);
                let rel = momentum_residual(sys, &kin, &map, &qdot);
                // Same round-off argument as the invariants module, over up to 29 bodies.
                prop_assert!(rel < 1e-11, "momentum residual {rel:.3e}\n{text}");
                for robot in &sys.robots {
                    let conv = conventional_object_map(sys, &sc.initial, robot.base).unwrap();
                    let err = (&conv - &map).abs().max() / map.abs().max();
                    worst.set((worst.get().0, worst.get().1.max(err)));
                    // Re-rooting inverts a different (6 x 6) locked inertia: mass ratios up to 300
                    // cost a few digits more than the paper's systems.
                    prop_assert!(
                        err < 1e-9,
                        "root invariance {err:.3e} at '{}'\n{text}",
                        sys.bodies[robot.base].name
                    );
                }
                worst.set((worst.get().0.max(rel), worst.get().1));
                Ok(())
            },
        )
        .unwrap();
    let (w0, w1) = worst.get();
    println!("64 random trees: momentum residual <= {w0:.2e}, root invariance <= {w1:.2e}");
}

/// Relative GJM prediction error of the multibody after one sample of `rates` from rest.
fn engine_error(sc: &Scenario, substeps: usize, rates: &nalgebra::DVector<f64>) -> f64 {
    let mut spec = sc.plants.engine;
    spec.substeps = substeps;
    let mut p = MultibodyPlant::new(&sc.system, &sc.initial, &spec).unwrap();
    p.apply(rates).unwrap();
    p.advance(0.01).unwrap();
    let mut ws = GjmWorkspace::new(&sc.system);
    let r = p.readings();
    let kin = Kinematics::of(&sc.system, &r.state);
    let pred = predicted_object_twist(&sc.system, &kin, &r.joint_rates, &mut ws).unwrap();
    (r.object_twist.to_vector() - pred).norm() / pred.norm().max(1e-12)
}

#[test]
fn random_trees_engine_agrees_with_the_gjm_within_a_step_scaled_bound() {
    let worst = std::cell::Cell::new(0.0f64);
    runner(12)
        .run(
            &(random_system(1..=3, 1..=5), any::<u64>()),
            |(random, seed)| {
                let (sc, text) = random.scenario();
                let rates = Rng::new(seed ^ 2).dvector(sc.system.dof(), 0.1);
                let e16 = engine_error(&sc, 16, &rates);
                let e32 = engine_error(&sc, 32, &rates);
                worst.set(worst.get().max(e32));
                // First order in the substep h = T/m: halving h must cut the error (ratio 2 expected,
                // 1.4 allowed for the non-asymptotic part), and at h = T/32 it must be small. Both
                // checks are skipped only where the error is at round-off already.
                prop_assert!(
                    e32 < 1e-9 || e16 / e32 > 1.4,
                    "error {e16:.3e} at 16 substeps, {e32:.3e} at 32: not first order\n{text}"
                );
                prop_assert!(
                    e32 < 5e-3,
                    "engine misses J* by {e32:.3e} at 32 substeps\n{text}"
                );
                Ok(())
            },
        )
        .unwrap();
    println!(
        "12 random trees in rapier: GJM prediction error at 32 substeps <= {:.2e}",
        worst.get()
    );
}
