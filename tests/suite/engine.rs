//! The rapier models against the model they were built from and against the GJM.
//!
//! * The engine's mass properties equal the model's (1e-12 relative).
//! * rapier's traps: the hidden damping on every multibody degree of freedom is zeroed (and
//!   would otherwise cost percents of the angular momentum); velocities set through the
//!   generalized velocity are what the engine reports; gravity is zero.
//! * Agreement at the shipped R-O-R settings (33 substeps of T/33, kinematic drive): the GJM
//!   prediction error,
//!   the engine's momentum drift and the probed Jacobian, each bound justified by the
//!   convergence study (rapier's integrator is first order in the substep: the figures halve
//!   with each doubling, see `convergence_is_first_order_and_extrapolates_to_agreement`).
//! * Closed-loop engine runs reach the task like the analytic ones.

use crate::support::{figures, own_figures};
use crate::support::{preset, spatial};
use freefloat::algorithms::gjm::{object_map, GjmWorkspace};
use freefloat::algorithms::kinematics::Kinematics;
use freefloat::analysis::convergence::{convergence, AGREEMENT_TARGET};
use freefloat::analysis::plant::{probe_errors, series};
use freefloat::analysis::{FigureId, Stats};
use freefloat::plant::analytic::{AnalyticPlant, AnalyticSettings};
use freefloat::plant::{
    rapier::{ImpulsePlant, MultibodyPlant},
    Plant,
};
use freefloat::run::harness::run_reference;
use freefloat::run::studies::convergence_runs;
use freefloat::run::{run, Drive, Trajectory};
use freefloat::scenario::Scenario;
use freefloat::state::Twist;
use nalgebra::DVector;
use std::sync::OnceLock;

/// The shipped R-O-R scenario run closed loop on the analytic plant and the multibody, with
/// probes at the start, middle and end; shared by the tests that read it (one 5 s run).
fn ror_multibody() -> &'static (Scenario, Vec<Trajectory>) {
    static RUN: OnceLock<(Scenario, Vec<Trajectory>)> = OnceLock::new();
    RUN.get_or_init(|| {
        let sc = preset("ror", &[]);
        let n = sc.samples();
        let mut a = AnalyticPlant::new(&sc.system, &sc.initial, &sc.plants.analytic);
        let mut m = MultibodyPlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap();
        let mut plants: Vec<&mut dyn Plant> = vec![&mut a, &mut m];
        let t = run(
            &sc,
            &mut plants,
            &Drive::ClosedLoop,
            &[0, n / 2, n],
            |_, _| Ok(()),
        )
        .unwrap();
        (sc, t)
    })
}

/// `sc` closed loop on the analytic and multibody plants.
fn multibody_job(sc: &Scenario) -> freefloat::run::Job {
    freefloat::run::run_job(
        sc,
        &[&freefloat::plant::rapier::MULTIBODY],
        freefloat::run::Mode::ClosedLoop,
        |_, _| Ok(()),
    )
    .unwrap()
}

/// R-O-R closed loop on the analytic and multibody plants, the multibody at `substeps`.
fn ror_closed_loop_at(substeps: usize) -> (Scenario, freefloat::run::Job) {
    let sc = preset("ror", &[&format!("engine.substeps={substeps}")]);
    let job = multibody_job(&sc);
    (sc, job)
}

#[test]
fn engine_mass_properties_equal_the_model() {
    for sc in [preset("ror", &[]), spatial()] {
        let mb = MultibodyPlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap();
        let imp = ImpulsePlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap();
        for (label, props) in [
            ("multibody", mb.engine_mass_properties()),
            ("impulse", imp.engine_mass_properties()),
        ] {
            let mut worst: f64 = 0.0;
            for (b, (m, com, inertia)) in sc.system.bodies.iter().zip(props) {
                worst = worst
                    .max((m - b.mass).abs() / b.mass)
                    .max((com - b.com).norm() / b.com.norm().max(1.0))
                    .max((inertia - b.inertia).abs().max() / b.inertia.abs().max());
            }
            println!(
                "{} {label}: largest relative mass-property difference {worst:.2e} (bound 1e-12)",
                sc.name
            );
            // A diagonal tensor passes through exactly; a full one through an eigen-decomposition
            // and back, which costs a few ulps.
            assert!(
                worst < 1e-12,
                "{} {label}: mass properties differ by {worst:.3e}",
                sc.name
            );
        }
    }
}

#[test]
fn hidden_damping_is_zeroed_and_would_break_momentum_conservation() {
    // rapier gives every multibody degree of freedom a damping of 0.1, the free root's angular
    // ones included. On the joints it is internal (the motors absorb it); on the root it is a
    // torque -0.1 w0 from outside, which changes the total angular momentum by -0.1 times the
    // object's rotation: for the paper's 30 deg, 0.0524 kg m^2/s, 1.2e-4 of the R-O-R angular
    // momentum scale and ten times the drift target, whatever the substep.
    let sc = preset("ror", &["engine.substeps=32"]);
    let mb = MultibodyPlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap();
    assert_eq!(
        mb.ndofs(),
        6 + sc.system.dof(),
        "the object must be a free 6-dof root"
    );
    assert!(
        mb.damping().iter().all(|&d| d == 0.0),
        "damping left: {:?}",
        mb.damping()
    );
    let reference = run_reference(&sc).unwrap();
    let drive = Drive::Replay(reference.applied_rates());
    let final_l = |damping: Option<f64>| {
        let mut p = MultibodyPlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap();
        if let Some(d) = damping {
            p.set_damping(d);
        }
        let mut plants: Vec<&mut dyn Plant> = vec![&mut p];
        let t = run(&sc, &mut plants, &drive, &[], |_, _| Ok(()))
            .unwrap()
            .remove(0);
        let s = &t.samples[t.samples.len() - 2];
        let scale = own_figures(&sc, &t).value(FigureId::AngularMomentumScale);
        (s.readings.as_ref().unwrap().momentum.angular, scale)
    };
    let (clean, scale) = final_l(None);
    let (damped, _) = final_l(Some(0.1));
    let turned = 30f64.to_radians();
    let predicted = -0.1 * turned;
    let change = (damped - clean).z;
    println!(
        "final L_z: {:.3e} zeroed, {:.3e} with rapier's default damping; change {change:.4e}, \
         predicted -0.1 x 30 deg = {predicted:.4e} kg m^2/s ({:.1e} of the scale {scale:.1})",
        clean.z,
        damped.z,
        predicted.abs() / scale
    );
    assert!(
        (change - predicted).abs() < 0.05 * predicted.abs(),
        "damping changed L by {change:.4e}, not {predicted:.4e}"
    );
    // The zeroed run's own residual is the first-order integrator drift (1/5 of the damping's
    // effect at 32 substeps, 1/20 at the shipped 128) and falls with the substep; the damping's
    // does not.
    assert!(
        clean.norm() < 0.5 * predicted.abs(),
        "with damping zeroed the drift {:.3e} must be below",
        clean.norm()
    );
}

#[test]
fn generalized_velocity_sets_the_velocities_the_engine_reports() {
    let sc = preset("ror", &[]);
    let sys = &sc.system;
    let mut mb = MultibodyPlant::new(sys, &sc.initial, &sc.plants.engine).unwrap();
    let qdot = DVector::from_fn(sys.dof(), |j, _| {
        0.05 * (j as f64 + 1.0) * if j % 2 == 0 { 1.0 } else { -1.0 }
    });
    let mut ws = GjmWorkspace::new(sys);
    let kin = Kinematics::of(sys, &sc.initial);
    let tw = object_map(sys, &kin, &mut ws).unwrap() * &qdot;
    // The object's centre of mass is its frame origin: the root's velocity is v0 itself.
    let root = Twist::from_slice(tw.as_slice());
    mb.set_velocity(&root, &qdot);
    let r = mb.readings();
    let e_twist = (r.object_twist.to_vector() - root.to_vector()).norm();
    let e_rates = (&r.joint_rates - &qdot).amax();
    let m = r.momentum;
    println!(
        "read back: twist {e_twist:.2e}, rates {e_rates:.2e}; |P| {:.2e}, |L| {:.2e}",
        m.linear.norm(),
        m.angular.norm()
    );
    assert!(
        e_twist < 1e-14 && e_rates < 1e-15,
        "velocities not read back: {e_twist:.2e}, {e_rates:.2e}"
    );
    // With the GJM's object twist the engine's own body velocities carry zero momentum.
    assert!(
        m.linear.norm() < 1e-11 && m.angular.norm() < 1e-10,
        "momentum {:?}",
        m
    );
}

#[test]
fn gravity_is_zero_and_a_system_at_rest_stays_at_rest() {
    let sc = preset("ror", &["engine.substeps=4"]);
    for mut p in [
        Box::new(MultibodyPlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap())
            as Box<dyn Plant>,
        Box::new(ImpulsePlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap()),
    ] {
        let zero = DVector::zeros(sc.system.dof());
        for _ in 0..100 {
            p.apply(&zero).unwrap();
            p.advance(0.01).unwrap();
        }
        let s = p.state();
        let dp = (s.root.translation.vector - sc.initial.root.translation.vector).norm();
        let dq = (&s.q - &sc.initial.q).amax();
        println!(
            "{}: after 1 s at rest, object moved {dp:.2e} m, joints {dq:.2e} rad",
            p.name()
        );
        assert!(
            dp < 1e-12 && dq < 1e-10,
            "{}: moved {dp:.2e} m / {dq:.2e} rad at rest",
            p.name()
        );
    }
}

#[test]
fn gjm_prediction_error_meets_its_target_on_ror() {
    let (sc, t) = ror_multibody();
    let g = Stats::of(&series(&sc.system, &t[0], &t[1]).gjm.relative);
    println!(
        "R-O-R multibody, 33 substeps: GJM prediction error median {:.2e}, p95 {:.2e}, max {:.2e}",
        g.median, g.p95, g.max
    );
    // Target of the issue: median <= 1e-5, met from 8 substeps on and halving with each
    // doubling (first order): 1.6e-6 at the shipped 33. The maximum (9.1e-5) is the hold phase,
    // where the residual is the momentum the engine accumulated while moving, divided by a twist
    // near the floor of 1% of its peak.
    assert!(
        g.median <= 1e-5,
        "median GJM prediction error {:.3e} > 1e-5",
        g.median
    );
    assert!(
        g.max <= 1e-4,
        "largest GJM prediction error {:.3e} > 1e-4",
        g.max
    );
}

/// The engine's momentum drift on R-O-R is its own step error: halving the substep halves it
/// (rapier's integrator is first order), so no drift comes from anything the step does not cause
/// (a model or constraint error would stay when the step shrinks). The
/// shipped count's meeting the 1e-5 target is `auto`'s to size (tests in `sizing`), not a bound
/// here: at a fixed count it would sit 1% under the target and test rapier's constant.
#[test]
fn engine_momentum_drift_is_its_own_first_order_step_error_on_ror() {
    let (sc, t) = ror_multibody();
    let drifts = |sc: &Scenario, t: &Trajectory| {
        let f = own_figures(sc, t);
        [
            f.value(FigureId::RelativeLinearMomentumDrift),
            f.value(FigureId::RelativeAngularMomentumDrift),
        ]
    };
    let m = sc.plants.engine.substeps;
    let (fine, t_fine) = ror_closed_loop_at(2 * m);
    let (coarse, halved) = (drifts(sc, &t[1]), drifts(&fine, &t_fine.trajectories[1]));
    for (i, name) in ["linear", "angular"].iter().enumerate() {
        let (d, d2) = (coarse[i], halved[i]);
        let ratio = d / d2;
        println!(
            "R-O-R multibody {name} momentum drift: {d:.4e} at {m} substeps, {d2:.4e} at {}: \
             ratio {ratio:.4}",
            2 * m
        );
        // First order: the ratio is 2 up to the second-order part of the error (measured
        // 2.0001 linear, 2.0000 angular); 0.01 allows for that part at these steps, and a drift
        // of another cause fails (a ratio near 1 for a model or constraint error that the step
        // does not shrink, 4 for a second-order one).
        assert!(
            (ratio - 2.0).abs() < 0.01,
            "{name} drift fell by {ratio:.4} when the step halved, not 2"
        );
    }
}

#[test]
fn probed_jacobian_matches_the_gjm() {
    let (sc, t) = ror_multibody();
    let errs = probe_errors(&sc.system, &t[1]);
    assert_eq!(
        errs.len(),
        3 * sc.system.dof(),
        "one probe per joint at three instants"
    );
    let worst = errs.iter().map(|e| e.2).fold(0.0, f64::max);
    println!(
        "probed Jacobian: largest column error {worst:.2e} over {} probes",
        errs.len()
    );
    // A unit rate from rest within one sample is the harshest motion the engine sees here: the
    // error is the same first-order substep effect, ~5e-4 at 16 substeps, 6e-5 at 128.
    assert!(
        worst < 2e-4,
        "probed Jacobian differs from J* by {worst:.3e}"
    );
}

#[test]
fn closed_loop_engine_reaches_the_task_like_the_analytic_plant() {
    let (sc, t) = ror_multibody();
    let f = figures(sc, &t[0], &t[1]);
    let fin = f.value(FigureId::FinalAttitudeError);
    let pos = f.value(FigureId::MaxPositionError);
    let div = f.value(FigureId::FinalDivergenceAttitude);
    println!("R-O-R multibody closed loop: final attitude error {fin:.2e} deg, max position error {pos:.2e} m, final divergence from analytic {div:.2e} deg");
    assert!(
        fin < 0.01 && pos < 1e-3,
        "engine run misses the task: {fin:.3e} deg, {pos:.3e} m"
    );
    assert!(
        div < 1e-3,
        "engine and analytic closed loops diverge by {div:.3e} deg"
    );
}

/// Issue 10: the velocity motors trailed the command and set a floor under the divergence
/// (order 0.80 from 100 substeps on). With the kinematic drive what is left is rapier's
/// integrator alone: the replay's divergence is exactly first order down to the finest level,
/// for its maximum and its final value alike, and extrapolates to agreement.
#[test]
fn kinematic_drive_converges_at_first_order_with_no_floor() {
    let sc = preset("ror", &["engine.drive=\"kinematic\""]);
    let runs = convergence_runs(
        &sc,
        &freefloat::plant::rapier::MULTIBODY,
        &[8, 16, 32, 64, 128],
    )
    .unwrap();
    let study = convergence(&sc, &runs, AGREEMENT_TARGET);
    let o = &study.orders;
    let finest = study.levels.last().unwrap();
    println!(
        "kinematic drive, 8..128 substeps: orders final {:.4} / {:.4}, max {:.4} / {:.4} \
         (attitude / position), pairwise {:?}; extrapolated {:.2e} deg vs finest {:.2e} deg",
        o.final_attitude,
        o.final_position,
        o.max_attitude,
        o.max_position,
        study.pairwise_orders,
        study.extrapolated_attitude_deg,
        finest.final_attitude_deg
    );
    // First order to two digits (the target, 1.00 +- 0.02), with no floor: every pair
    // of levels, the finest included.
    for (what, order) in [
        ("final attitude", o.final_attitude),
        ("final position", o.final_position),
        ("max attitude", o.max_attitude),
        ("max position", o.max_position),
        ("integrator attitude", o.integrator_attitude),
    ] {
        assert!(
            (order - 1.0).abs() <= 0.02,
            "{what}: fitted order {order:.4} is not 1.00 +- 0.02"
        );
    }
    for (i, p) in study.pairwise_orders.iter().enumerate() {
        assert!((p - 1.0).abs() <= 0.02, "pair {i}: order {p:.4}");
    }
    // The drive adds nothing: the joints follow the integral of the command to round-off
    // (the sums of h qdot over up to 192 000 substeps: 1e-11 rad), and the drive's part of the
    // divergence is round-off of the matched run itself (its per-sample mean rates
    // (q(k+1) - q(k)) / T lose ~1e-13 relative, which moves the object ~1e-12 rad over the run;
    // 1e-9 deg and 1e-11 m leave two orders).
    for l in &study.levels {
        assert!(
            l.max_joint_angle_error < 1e-11,
            "{} substeps: joints {:.2e} rad off the commanded integral",
            l.substeps,
            l.max_joint_angle_error
        );
        assert!(
            l.drive_final_attitude_deg < 1e-9 && l.drive_final_position < 1e-11,
            "{} substeps: drive part {:.2e} deg, {:.2e} m (integrator {:.2e} deg)",
            l.substeps,
            l.drive_final_attitude_deg,
            l.drive_final_position,
            l.integrator_final_attitude_deg
        );
    }
    // What is left at h = 0 is model mismatch: it must be tiny against the finest run.
    assert!(
        study.extrapolated_attitude_deg < 1e-3 * finest.final_attitude_deg,
        "extrapolated residual {:.3e} deg is not small against {:.3e}",
        study.extrapolated_attitude_deg,
        finest.final_attitude_deg
    );
}

/// Issue 10's measurement: with velocity motors at a 1 ms step, 9.0e-6 m of the 9.6e-6 m final
/// position divergence came from joint-angle error, not from the integrator. The budget shows
/// it, and its parts add up to the total.
#[test]
fn error_budget_of_the_motor_drive_is_mostly_the_drive_and_adds_up() {
    let sc = preset(
        "ror",
        &[
            "controller.computation_delay=0",
            "controller.communication_delay=0",
            "engine.substeps=10",
            "engine.drive=\"motor\"",
        ],
    );
    let runs = convergence_runs(&sc, &freefloat::plant::rapier::MULTIBODY, &[10]).unwrap();
    let l = &convergence(&sc, &runs, AGREEMENT_TARGET).levels[0];
    println!(
        "motor drive, 1 ms: final {:.3e} m / {:.3e} deg = drive {:.3e} m / {:.3e} deg + \
         integrator {:.3e} m / {:.3e} deg; joints {:.2e} rad off",
        l.final_position,
        l.final_attitude_deg,
        l.drive_final_position,
        l.drive_final_attitude_deg,
        l.integrator_final_position,
        l.integrator_final_attitude_deg,
        l.max_joint_angle_error
    );
    assert!(
        l.drive_final_position > 0.8 * l.final_position,
        "the drive should dominate the position divergence"
    );
    assert!(
        l.max_joint_angle_error > 1e-6,
        "the motors trail the command"
    );
    // The parts add up: the position parts as vectors, exactly but for round-off; the
    // attitude parts as rotation vectors, to second order in the (1e-5 rad) angles.
    let sys = &sc.system;
    let a = freefloat::analysis::analyze(
        sys,
        &sc.control.task,
        sc.control.space,
        &runs.reference,
        &runs.levels[0].engine,
        Some(&runs.levels[0].matched),
    );
    let b = &a.budget;
    let total = a.series.divergence.last().unwrap();
    let sum_p = b.feedback.position + b.drive.position + b.integrator.position;
    let sum_a = b.feedback.attitude + b.drive.attitude + b.integrator.attitude;
    let (ep, ea) = (
        (sum_p - total.position).norm(),
        (sum_a - total.attitude).norm(),
    );
    println!("budget residual: {ep:.2e} m, {ea:.2e} rad (bounds 1e-14 m, 1e-12 rad)");
    assert!(ep < 1e-14, "position parts miss the total by {ep:.3e} m");
    assert!(ea < 1e-12, "attitude parts miss the total by {ea:.3e} rad");
    assert_eq!(b.feedback.distance(), 0.0, "a replay has no feedback part");
}

/// The kinematic drive keeps the momentum across a change of the commanded rates: the
/// joint-only impulse from rapier's own mass matrix moves the object by exactly what the
/// engine's dynamics say. Across the step the change of the total momentum (model sum over
/// the engine's body twists) is round-off: 1e-13 of the motion's scale allows ~500 ulps for
/// the Cholesky solve and the sums over seven bodies.
#[test]
fn kinematic_drive_keeps_momentum_across_a_rate_step() {
    let sc = preset("ror", &["engine.drive=\"kinematic\""]);
    let sys = &sc.system;
    let mut mb = MultibodyPlant::new(sys, &sc.initial, &sc.plants.engine).unwrap();
    let steps = [
        DVector::from_fn(sys.dof(), |j, _| 0.05 * (j as f64 + 1.0).sin()),
        DVector::from_fn(sys.dof(), |j, _| -0.08 * (j as f64 + 0.5).cos()),
        DVector::zeros(sys.dof()),
    ];
    let worst = crate::support::worst_momentum_jump(
        sys,
        &mut mb,
        MultibodyPlant::body_twists,
        &steps,
        20,
        sc.control.period,
        "ror",
    );
    assert!(
        worst < 1e-13,
        "momentum across a rate step {worst:.3e} of its scale"
    );
}

/// rapier itself does not answer a change of kinematic rates: joint rates written into a
/// kinematic multibody at rest, with the root left still, leave the momentum of the joint
/// motion uncancelled (|L| 1.7e-2 of the motion's scale, where the drive's impulse leaves
/// 1e-16), and the engine keeps it so through the next sample. That is why the drive applies
/// the impulse.
#[test]
fn rapier_does_not_answer_a_change_of_kinematic_rates_by_itself() {
    use freefloat::algorithms::momentum::momentum_scale;
    let sc = preset("ror", &["engine.drive=\"kinematic\""]);
    let sys = &sc.system;
    let mut mb = MultibodyPlant::new(sys, &sc.initial, &sc.plants.engine).unwrap();
    let qdot = DVector::from_fn(sys.dof(), |j, _| 0.05 * (j as f64 + 1.0).sin());
    mb.set_velocity(&Twist::default(), &qdot);
    let l_rel = |mb: &MultibodyPlant| {
        let r = mb.readings();
        let kin = Kinematics::of(sys, &r.state);
        let about = freefloat::analysis::metrics::about_com(sys, &kin, &r.momentum);
        about.norm() / momentum_scale(sys, &kin, &mb.body_twists()).1
    };
    let before = l_rel(&mb);
    mb.advance(sc.control.period).unwrap();
    let after = l_rel(&mb);
    println!("rates set alone: |L| {before:.3e} of its scale, {after:.3e} one sample later");
    // Eleven orders above what the impulse leaves (the test above), and not corrected by the
    // engine within a sample (it moves by its O(h) integration error only).
    assert!(
        before > 1e-3,
        "the joint motion's momentum is left in: {before:.3e}"
    );
    assert!(
        (after - before).abs() < 0.01 * before,
        "rapier changed it: {before:.3e} -> {after:.3e}"
    );
}

#[test]
fn impulse_formulation_conserves_momentum_but_tracks_worse() {
    // The same system as rigid bodies with impulse joints, same settings. It passes the
    // momentum and GJM-prediction checks (maximal coordinates keep momentum to round-off), and
    // at 128 substeps x 8 PGS iterations its anchors hold to ~1e-10 m; but the joints are
    // enforced by iterated impulses, so the motors track ~100x worse than the multibody's and
    // the probed Jacobian misses by ~1.5e-3 (the multibody's bound is 2e-4): shown beside the
    // multibody, not as the reference.
    let sc = preset("ror", &["engine.substeps=128"]);
    let reference = run_reference(&sc).unwrap();
    let mut p = ImpulsePlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap();
    let n = sc.samples();
    let t = {
        let mut plants: Vec<&mut dyn Plant> = vec![&mut p];
        run(
            &sc,
            &mut plants,
            &Drive::ClosedLoop,
            &[0, n / 2, n],
            |_, _| Ok(()),
        )
        .unwrap()
        .remove(0)
    };
    let f = figures(&sc, &reference, &t);
    let gap = f.value(FigureId::MaxJointSlip);
    let (g, l, pr, mt, fin) = (
        f.value(FigureId::GjmPredictionErrorMedian),
        f.value(FigureId::RelativeAngularMomentumDrift),
        f.value(FigureId::ProbedJacobianErrorMax),
        f.value(FigureId::MotorTrackingMedian),
        f.value(FigureId::FinalAttitudeError),
    );
    println!(
        "R-O-R impulse: GJM median {g:.2e}, angular drift {l:.2e}, probed Jacobian {pr:.2e}, \
         motor tracking median {mt:.2e} rad/s, largest anchor gap {gap:.2e} m, final attitude error {fin:.2e} deg"
    );
    assert!(
        g <= 1e-5 && l <= 1e-5,
        "impulse: GJM {g:.3e}, drift {l:.3e}"
    );
    assert!(fin < 0.01, "impulse misses the task: {fin:.3e} deg");
    // How far it falls short, pinned so a change shows: probe error and motor tracking.
    assert!(
        pr > 2e-4 && pr < 5e-3,
        "impulse probed-Jacobian error {pr:.3e} left its documented band"
    );
    assert!(mt < 1e-5, "impulse motor tracking {mt:.3e} rad/s");
    assert!(gap < 1e-8, "impulse anchors drifted {gap:.3e} m apart");
}

#[test]
fn plants_reject_malformed_commands_instead_of_panicking() {
    use freefloat::plant::PlantError;
    let sc = preset("ro", &["engine.substeps=2"]);
    let n = sc.system.dof();
    let mut plants: Vec<Box<dyn Plant>> = vec![
        Box::new(AnalyticPlant::new(
            &sc.system,
            &sc.initial,
            &AnalyticSettings { substeps: 1 },
        )),
        Box::new(MultibodyPlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap()),
        Box::new(ImpulsePlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap()),
    ];
    for p in plants.iter_mut() {
        let short = p.apply(&DVector::zeros(n - 1));
        assert!(
            matches!(short, Err(PlantError::Size { got, expected, .. }) if got == n - 1 && expected == n),
            "{}: {short:?}",
            p.name()
        );
        let mut nan = DVector::zeros(n);
        nan[1] = f64::NAN;
        let bad = p.apply(&nan);
        assert!(
            matches!(bad, Err(PlantError::NotFiniteCommand { .. })),
            "{}: {bad:?}",
            p.name()
        );
        assert!(bad.unwrap_err().to_string().contains("not finite"));
    }
}

/// The study's substep recommendation: extrapolated from the replay's two finest levels (64 and
/// 128 substeps) at first order, the fewest substeps for the 1e-5 targets on R-O-R is the
/// count the closed-loop search found (33: angular drift 9.87e-6, 32 give 1.018e-5), within
/// one substep, because the replay's rates differ from the closed loop's only by the delays.
/// A closed-loop run at the recommended count meets every target, and one at 80% of it
/// misses the angular one: the extrapolation is neither timid nor generous.
#[test]
fn the_study_recommends_the_substeps_the_closed_loop_search_found() {
    let sc = preset("ror", &[]);
    let runs = convergence_runs(&sc, &freefloat::plant::rapier::MULTIBODY, &[64, 128]).unwrap();
    let t = convergence(&sc, &runs, AGREEMENT_TARGET).substeps_for_target;
    println!("R-O-R, substeps for 1e-5 from 64/128: {t:?}");
    let n = t.all.expect("every figure converges");
    assert_eq!(
        Some(n),
        t.angular_momentum_drift,
        "the angular drift decides"
    );
    assert!(
        (32..=34).contains(&n),
        "recommended {n}, closed-loop search 33"
    );
    let closed = |substeps: usize| {
        let (sc, t) = ror_closed_loop_at(substeps);
        let f = figures(&sc, &t.trajectories[0], &t.trajectories[1]);
        (
            f.value(FigureId::GjmPredictionErrorMedian),
            f.value(FigureId::RelativeAngularMomentumDrift),
            f.value(FigureId::RelativeLinearMomentumDrift),
        )
    };
    let (g, l, p) = closed(n);
    println!("closed loop at {n}: GJM median {g:.3e}, drifts {l:.3e} / {p:.3e}");
    assert!(g <= 1e-5 && l <= 1e-5 && p <= 1e-5);
    let fewer = n * 4 / 5;
    let (_, l, _) = closed(fewer);
    println!("closed loop at {fewer}: angular drift {l:.3e}");
    assert!(
        l > 1e-5,
        "{fewer} substeps already meet the target: {l:.3e}"
    );
}

/// A state beyond the model's length limit is a divergence, not a run to go on with: the
/// analytic and multibody plants both stop at the sample with `Diverged`, naming the object's
/// distance (a real arm driven at hundreds of rad/s through a singularity made rapier's
/// integration jump the object to 2.8e19 m, where J* is round-off and the run went on).
#[test]
fn a_plant_beyond_the_model_limits_stops_as_diverged() {
    let sc = preset("ror", &[]);
    let mut far = sc.initial.clone();
    far.root.translation.vector.x = 2e9;
    let rates = DVector::from_element(sc.system.dof(), 0.01);
    let mut a = AnalyticPlant::new(&sc.system, &far, &sc.plants.analytic);
    let mut m = MultibodyPlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap();
    m.set_configuration(&far).unwrap();
    let plants: [&mut dyn Plant; 2] = [&mut a, &mut m];
    for p in plants {
        p.apply(&rates).unwrap();
        let err = p.advance(sc.control.period).unwrap_err();
        let text = err.to_string();
        println!("{text}");
        assert!(
            matches!(err, freefloat::plant::PlantError::Diverged { value, .. } if value > 1e9),
            "{}: {err:?}",
            p.name()
        );
        assert!(
            text.contains("the object's distance from the origin"),
            "{text}"
        );
        assert!(text.contains("t = 0.010 s"), "{text}");
    }
    // Just inside the limit is a state like any other.
    far.root.translation.vector.x = 0.99e9;
    let mut a = AnalyticPlant::new(&sc.system, &far, &sc.plants.analytic);
    a.apply(&rates).unwrap();
    a.advance(sc.control.period).unwrap();
}

/// The engine's own model, no integration in it (issue 19, item 3): J* from rapier's mass
/// matrix (`-M_ff^-1 M_fj` from its body Jacobians and its mass properties) mapped to the task
/// frame against the GJM's, at every sample of the shipped 3-D `spatial` run: the figure
/// `model_jacobian_error_max`. Given the same robot it sits at round-off: below 1e-12 (the
/// issue's target; measured 4.6e-15, the two sum the same composite inertias in different
/// orders). Given another robot (one link's mass 1% off, or the robot body's inertia tensor
/// turned by 10 degrees, in the engine's System only) it must be large: above 1e-5, seven
/// orders above the round-off bound (measured 2.5e-4 and 4.6e-3), at the initial pose and at a
/// second pose 0.3 rad away on every joint.
#[test]
fn the_mass_matrix_jstar_is_the_gjm_and_sees_a_wrong_model() {
    let sc = crate::support::preset("validation/scenarios/spatial.toml", &[]);
    let job = multibody_job(&sc);
    let a = freefloat::analysis::analyze_job(&sc, &job);
    let e = a[1].figures.value(FigureId::ModelJacobianErrorMax);
    println!("spatial: multibody's mass-matrix J* against the GJM over the run: {e:.3e}");
    assert!(e < 1e-12, "{e:.3e}");
    assert_eq!(
        a[0].figures.get(FigureId::ModelJacobianErrorMax),
        None,
        "the analytic plant is the GJM: n/a"
    );

    crate::support::model_jacobian_sees_a_wrong_model(&sc, |sys, state| {
        Box::new(MultibodyPlant::new(sys, state, &sc.plants.engine).unwrap())
    });
}
