//! The MuJoCo plant (cargo feature `mujoco`, `scripts/mujoco.sh`) against the model it was
//! built from and against the GJM.
//!
//! * Its own model, no integration in it: J* from MuJoCo's mass matrix (`-M_rr^-1 M_rj`)
//!   equals the GJM's object map to round-off (1e-12 relative) on every shipped scenario.
//! * The kinematic drive keeps the momentum across a change of the commanded rates on a 3-D
//!   system (the joint-only impulse from MuJoCo's own `mj_fullM`).
//! * The open-loop replay at 1 ms against the analytic reference, and the orders of the
//!   divergence over a ladder of steps: Euler first order.

use crate::support::{preset, SPATIAL_TOML};
use freefloat::algorithms::gjm::{object_map, GjmWorkspace};
use freefloat::algorithms::kinematics::Kinematics;
use freefloat::analysis::convergence::{convergence, AGREEMENT_TARGET};
use freefloat::plant::mujoco::{MujocoPlant, MUJOCO};
use freefloat::plant::Plant;
use freefloat::run::studies::convergence_runs;
use freefloat::scenario::Scenario;
use nalgebra::DVector;

/// The shipped scenarios, by their file's stem under `validation/scenarios/`.
const SHIPPED: [&str; 8] = [
    "ror", "ro", "rorr", "ee", "singular", "spatial", "urdf_ro", "urdf_ror",
];

/// A shipped scenario by its stem.
fn shipped(name: &str) -> Scenario {
    preset(&format!("validation/scenarios/{name}.toml"), &[])
}

/// The largest entry of `a - b` over the largest entry of `b`.
fn rel_diff(a: &nalgebra::Matrix6xX<f64>, b: &nalgebra::Matrix6xX<f64>) -> f64 {
    (a - b).amax() / b.amax()
}

/// MuJoCo's own mass matrix gives the GJM's object map: no integration is in this figure, so
/// anything above round-off would mean MuJoCo was given another robot (a frame, a centre of
/// mass or an inertia tensor not the model's). 1e-12 relative: the GJM and MuJoCo's CRBA sum
/// the same composite inertias in different orders, a few hundred ulps on the heaviest
/// scenario. Checked at the initial pose and at a second pose 0.3 rad away on every joint,
/// so that no symmetry of the initial pose hides a wrong axis.
#[test]
fn mass_matrix_object_map_equals_the_gjm_on_every_shipped_scenario() {
    let mut worst: f64 = 0.0;
    for name in SHIPPED {
        let sc = shipped(name);
        let sys = &sc.system;
        let mut ws = GjmWorkspace::new(sys);
        let mut moved = sc.initial.clone();
        for j in 0..sys.dof() {
            moved.q[j] += 0.3 * if j % 2 == 0 { 1.0 } else { -0.7 };
        }
        for (pose, state) in [("initial", &sc.initial), ("moved", &moved)] {
            let plant = MujocoPlant::new(sys, state, &sc.plants.mujoco).unwrap();
            let engine = plant.engine_object_map().unwrap();
            let kin = Kinematics::of(sys, state);
            let gjm = object_map(sys, &kin, &mut ws).unwrap();
            let e = rel_diff(&engine, &gjm);
            println!("{name} ({pose}): MuJoCo's -M_rr^-1 M_rj against the GJM: {e:.2e}");
            worst = worst.max(e);
            assert!(e < 1e-12, "{name} ({pose}): {e:.3e} relative");
        }
    }
    println!("worst {worst:.2e}");
}

/// The figure `model_jacobian_error_max` for MuJoCo over the shipped 3-D `spatial` run: J*
/// from `mj_fullM` against the GJM at every sample, below 1e-12 (round-off: measured 5.6e-15);
/// and it sees a wrong model given to MuJoCo only (a link 1% heavier, an inertia tensor turned
/// 10 degrees): above 1e-5 ([`crate::support::model_jacobian_sees_a_wrong_model`]).
#[test]
fn the_mass_matrix_jstar_figure_is_round_off_and_sees_a_wrong_model() {
    use freefloat::analysis::FigureId;
    let sc = shipped("spatial");
    let job = freefloat::run::run_job(&sc, &[&MUJOCO], freefloat::run::Mode::ClosedLoop, |_, _| {
        Ok(())
    })
    .unwrap();
    let a = freefloat::analysis::analyze_job(&sc, &job);
    let e = a[1].figures.value(FigureId::ModelJacobianErrorMax);
    println!("spatial: MuJoCo's mass-matrix J* against the GJM over the run: {e:.3e}");
    assert!(e < 1e-12, "{e:.3e}");
    crate::support::model_jacobian_sees_a_wrong_model(&sc, |sys, state| {
        Box::new(MujocoPlant::new(sys, state, &sc.plants.mujoco).unwrap())
    });
}

/// The kinematic drive keeps the momentum across a change of the commanded rates on the 3-D
/// `spatial` system: the joint-only impulse from MuJoCo's own mass matrix. The change of the
/// total momentum (the model's sum over MuJoCo's body twists, from MuJoCo's own Jacobians)
/// across each step is round-off: 1e-13 of the motion's scale allows ~500 ulps for the
/// Cholesky solve and the sums over the bodies. Both integrator paths (MuJoCo's Euler step and
/// the plant's RK4) share the impulse; both are run.
#[test]
fn kinematic_drive_keeps_momentum_across_a_rate_step_in_3d() {
    for integrator in ["euler", "rk4"] {
        let sc = spatial_with(&[&format!("mujoco.integrator=\"{integrator}\"")]);
        let sys = &sc.system;
        let mut p = MujocoPlant::new(sys, &sc.initial, &sc.plants.mujoco).unwrap();
        let steps = [
            DVector::from_fn(sys.dof(), |j, _| 0.05 * (j as f64 + 1.0).sin()),
            DVector::from_fn(sys.dof(), |j, _| -0.08 * (j as f64 + 0.5).cos()),
            DVector::zeros(sys.dof()),
        ];
        let worst = crate::support::worst_momentum_jump(
            sys,
            &mut p,
            MujocoPlant::body_twists,
            &steps,
            20,
            sc.control.period,
            integrator,
        );
        assert!(
            worst < 1e-13,
            "{integrator}: momentum across a rate step {worst:.3e} of its scale"
        );
    }
}

/// The spatial test system with overrides.
fn spatial_with(set: &[&str]) -> Scenario {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    Scenario::from_toml(SPATIAL_TOML, std::path::Path::new("<spatial>"), &set)
        .expect("spatial test scenario loads")
}

/// The paper's R-O-R with no delays (the issue's measurement), replayed open loop into MuJoCo
/// with `integrator` at `substeps` per 10 ms sample.
fn ror_replay(integrator: &str) -> Scenario {
    preset(
        "ror",
        &[
            "controller.computation_delay=0",
            "controller.communication_delay=0",
            &format!("mujoco.integrator=\"{integrator}\""),
        ],
    )
}

/// The replay at 1 ms against the issue's table (MuJoCo 3.17 with the joint-only impulse and
/// zero-joint-acceleration forces): Euler 1.28e-4 deg / 3.40e-7 m, within 1 % (the table's
/// own three digits); the plant's RK4 at most 1e-9 m and 5e-7 deg (the issue's targets). The
/// figures are the final divergence from the analytic reference; its own error (< 1e-12 m
/// at its shipped substeps) is far below both.
#[test]
fn replay_at_one_millisecond_meets_the_issue_table() {
    for (integrator, deg, m) in [("euler", 1.28e-4, 3.40e-7), ("rk4", 5e-7, 1e-9)] {
        let sc = ror_replay(integrator);
        let runs = convergence_runs(&sc, &MUJOCO, &[10]).unwrap();
        let study = convergence(&sc, &runs, AGREEMENT_TARGET);
        let l = &study.levels[0];
        println!(
            "{integrator} at 1 ms: final {:.4e} deg / {:.4e} m, max {:.4e} deg / {:.4e} m",
            l.final_attitude_deg, l.final_position, l.max_attitude_deg, l.max_position
        );
        if integrator == "euler" {
            let (ea, ep) = (
                (l.final_attitude_deg / deg - 1.0).abs(),
                (l.final_position / m - 1.0).abs(),
            );
            assert!(
                ea <= 0.01 && ep <= 0.01,
                "euler at 1 ms: {:.4e} deg ({ea:.2e} off), {:.4e} m ({ep:.2e} off) against \
                 the table's {deg:e} deg, {m:e} m",
                l.final_attitude_deg,
                l.final_position
            );
        } else {
            assert!(
                l.final_attitude_deg <= deg && l.final_position <= m,
                "rk4 at 1 ms: {:.3e} deg, {:.3e} m",
                l.final_attitude_deg,
                l.final_position
            );
        }
    }
}

/// The order of the replay's divergence over a ladder of steps (10 ms samples of 10 to 80
/// MuJoCo Euler steps): first order to two digits, the issue's 1.00 +- 0.02 (the pairwise
/// orders measured are 1.00002, 1.00001, 1.000005: the curvature term of a first-order step
/// with no second-order part left to bend the fit).
#[test]
fn euler_is_first_order_on_the_replay() {
    let ladder = [10, 20, 40, 80];
    let sc = ror_replay("euler");
    let runs = convergence_runs(&sc, &MUJOCO, &ladder).unwrap();
    let study = convergence(&sc, &runs, AGREEMENT_TARGET);
    let o = &study.orders;
    println!(
        "euler {ladder:?}: orders final {:.4} / {:.4} (attitude / position), integrator \
         {:.4}; pairwise {:?}",
        o.final_attitude, o.final_position, o.integrator_attitude, study.pairwise_orders,
    );
    for (what, got) in [
        ("final attitude", o.final_attitude),
        ("final position", o.final_position),
    ] {
        assert!(
            (got - 1.0).abs() <= 0.02,
            "euler {what}: fitted order {got:.4} is not 1 +- 0.02"
        );
    }
}

/// The plant's RK4 (kinematic drive: MuJoCo's `M` and bias forces at each stage, the joint
/// rates held exactly through the step) is fourth order on a 3-D motion. The shipped replays
/// cannot show it: their joints turn so slowly (0.12 rad/s, 10 ms samples) that one RK4 step
/// per sample already ends at round-off (3e-12 deg on R-O-R). So here the `spatial` system
/// turns every joint at about 1 rad/s for 0.4 s from its initial pose, in 4, 8, 16 and 32
/// steps, against the same motion in 2048 steps (its own error (32 / 2048)^4 = 6e-8 of the
/// finest level's). The fitted slope of log error over log step is 4 +- 0.05 (the issue's band
/// for RK4's stated order); the levels' errors (1e-6 .. 2e-10 rad) sit far above round-off, so
/// noise does not bend the fit. Coarser steps are not yet asymptotic (1 to 2 steps: 4.17).
#[test]
fn rk4_kinematic_drive_is_fourth_order_in_3d() {
    let sc = spatial_with(&["mujoco.integrator=\"rk4\""]);
    let sys = &sc.system;
    let u = DVector::from_fn(sys.dof(), |j, _| if j % 2 == 0 { 1.0 } else { -0.8 });
    let end = |n: usize| {
        let mut s = sc.plants.mujoco;
        s.substeps = n;
        let mut p = MujocoPlant::new(sys, &sc.initial, &s).unwrap();
        p.apply(&u).unwrap();
        p.advance(0.4).unwrap();
        p.state()
    };
    let exact = end(2048);
    let mut points = Vec::new();
    for n in [4usize, 8, 16, 32] {
        let s = end(n);
        let attitude = s.root.rotation.angle_to(&exact.root.rotation);
        let position = (s.root.translation.vector - exact.root.translation.vector).norm();
        println!(
            "rk4 {n} steps of {:.3} s: {attitude:.3e} rad, {position:.3e} m",
            0.4 / n as f64
        );
        points.push(((0.4 / n as f64).ln(), attitude.ln(), position.ln()));
    }
    let slope = |y: fn(&(f64, f64, f64)) -> f64| {
        let k = points.len() as f64;
        let (mx, my) = (
            points.iter().map(|p| p.0).sum::<f64>() / k,
            points.iter().map(y).sum::<f64>() / k,
        );
        let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (y(p) - my)).sum();
        let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
        sxy / sxx
    };
    let (oa, op) = (slope(|p| p.1), slope(|p| p.2));
    println!("rk4 fitted orders: attitude {oa:.4}, position {op:.4}");
    for (what, o) in [("attitude", oa), ("position", op)] {
        assert!(
            (o - 4.0).abs() <= 0.05,
            "rk4 {what}: fitted order {o:.4}, not 4 +- 0.05"
        );
    }
}
