//! Physical properties pinned without any baseline: each test computes its oracle another way
//! than the code under test (central differences, a pseudo-inverse of its own, a sum written
//! here), on a 3-D system where the property is not trivially true. A baseline only says that a
//! figure moved; these say why it is right.

use crate::support::{draw, random_system_of, Rng};
use freefloat::algorithms::gjm::{gjm, predicted_object_twist, GjmWorkspace};
use freefloat::algorithms::kinematics::{forward_kinematics, Kinematics};
use freefloat::algorithms::momentum::total_momentum;
use freefloat::analysis::metrics::{about_com, gjm_error};
use freefloat::analysis::plant::series;
use freefloat::control::{ControlConfig, ControlOutput, Controller, NullSpace};
use freefloat::model::System;
use freefloat::plant::rapier::MultibodyPlant;
use freefloat::run::harness::run_reference;
use freefloat::scenario::{self, Scenario};
use freefloat::state::{State, Twist};
use nalgebra::{DMatrix, DVector, Isometry3, Translation3, UnitQuaternion, Vector3};

/// The shipped 14-joint spatial two-arm system (a full 6-D task, joint axes cycling z, y, x,
/// one robot mounted tilted), with overrides.
fn spatial(set: &[&str]) -> Scenario {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    scenario::load("validation/scenarios/spatial.toml", &set).expect("spatial.toml loads")
}

/// `state` moved well off its initial pose: every joint by up to 0.4 rad, the object turned
/// by up to 0.5 rad about a general axis and shifted, so that no body's attitude is the
/// identity or a rotation about one world axis.
fn moved(state: &State, rng: &mut Rng) -> State {
    let root = Isometry3::from_parts(
        Translation3::from(rng.vector3(2.0)),
        UnitQuaternion::from_scaled_axis(rng.vector3(0.3)),
    ) * state.root;
    State::new(root, &state.q + rng.dvector(state.q.len(), 0.4))
}

/// The Moore-Penrose pseudo-inverse by nalgebra's SVD (the controller factors its own way).
fn pinv(j: &DMatrix<f64>) -> DMatrix<f64> {
    j.clone().pseudo_inverse(1e-12).expect("SVD pseudo-inverse")
}

/// J* of the task frame at `state`, as a dense matrix of the task's rows (all six here).
fn task_jacobian(sys: &System, cfg: &ControlConfig, state: &State) -> DMatrix<f64> {
    let kin = Kinematics::of(sys, state);
    let j = gjm(sys, &kin, &cfg.task, &mut GjmWorkspace::new(sys)).expect("J*");
    let rows = cfg.space.rows();
    DMatrix::from_fn(rows.len(), j.ncols(), |r, c| j[(rows[r], c)])
}

/// The null-space term of Eq. 8 under `null_space = "base_attitude"` is the projected gradient
/// descent `(I - J^+ J)(-g grad f)` on the stated objective
/// `f(q) = sum_r |log(R_base,r(0) R_base,r(q)^T)|^2 / 2`, with `grad f` from central differences
/// of `f` (each rotation's angle from nalgebra, not from the crate's `log`) at a pose far off
/// the initial one, the object held where it is (directions along which the object moves are
/// projected out, so holding it is the objective's own null-space restriction).
///
/// The term is read as the difference of the commands with and without it (the same
/// pseudo-inverse and right-hand side otherwise). Bound 1e-7 of its size: central differences
/// at h = 1e-6 rad carry ~h^2 |f'''| ~ 1e-12 truncation and ~eps |f| / h ~ 1e-10 round-off
/// per entry; a gradient in the body frame instead of the world frame (`log(R^T R0)`) rotates
/// it by the bases' attitudes and is off by O(1).
#[test]
fn null_space_term_is_the_projected_gradient_of_the_base_attitude_objective() {
    let sc = spatial(&[]);
    let sys = &sc.system;
    let gain = 0.7;
    let mut cfg = sc.control.clone();
    cfg.computation_delay = 0;
    cfg.communication_delays = vec![0; sys.robots.len()];
    cfg.damping = 0.0;
    let mut rng = Rng::new(2024);
    let mut worst: f64 = 0.0;
    for _ in 0..3 {
        let x = moved(&sc.initial, &mut rng);
        let command = |null_space| {
            let mut c = cfg.clone();
            c.null_space = null_space;
            c.null_gain = gain;
            let mut ctl = Controller::new(sys, &c, &sc.initial);
            let mut out = ControlOutput::new(sys, &c);
            ctl.step(0, &x, &mut out).expect("controller step");
            out.computed
        };
        let term = command(NullSpace::BaseAttitude) - command(NullSpace::None);

        // The objective, from the bases' attitudes with the object held at x's pose.
        let start = Kinematics::of(sys, &sc.initial);
        let f = |q: &DVector<f64>| -> f64 {
            let kin = Kinematics::of(sys, &State::new(x.root, q.clone()));
            sys.robots
                .iter()
                .map(|r| {
                    let e = start.pose[r.base].rotation * kin.pose[r.base].rotation.inverse();
                    e.angle().powi(2) / 2.0
                })
                .sum()
        };
        let h = 1e-6;
        let grad = DVector::from_fn(sys.dof(), |j, _| {
            let (mut up, mut down) = (x.q.clone(), x.q.clone());
            up[j] += h;
            down[j] -= h;
            (f(&up) - f(&down)) / (2.0 * h)
        });
        let j = task_jacobian(sys, &cfg, &x);
        let p = DMatrix::identity(sys.dof(), sys.dof()) - pinv(&j) * &j;
        let want = p * (-gain * grad);
        let err = (&term - &want).norm() / want.norm();
        println!(
            "null-space term {:.3e}, against the projected gradient: {err:.2e} of it",
            want.norm()
        );
        assert!(
            want.norm() > 1e-3,
            "the pose must be off the objective's minimum"
        );
        worst = worst.max(err);
    }
    assert!(
        worst < 1e-7,
        "null-space term off by {worst:.3e} of its size"
    );
}

/// Each robot's command under communication delay (Eqs. 10-11) is its own rows of the
/// pseudo-inverse of J* at the mixed-time view: the object's pose and its own joint angles at k,
/// every other robot's at k - d_r. The view and the pseudo-inverse are built here (nalgebra's
/// SVD); the right-hand side `nu_d - Lambda e` is recovered from the no-delay controller as
/// `J*(k) qdot(k)` (exact for the minimum-norm solution of a full-row-rank J*, which is checked).
/// Bound 1e-9 of the command: two pseudo-inverses of a 6 x 14 matrix of condition ~1e2 agree
/// to ~1e-13; dropping the delay (the others' angles at k) changes the command by ~1e-2 of it.
#[test]
fn each_robot_commands_from_its_own_angles_now_and_the_others_delayed() {
    let sc = spatial(&[]);
    let sys = &sc.system;
    assert_eq!(sys.robots.len(), 2);
    let mut cfg = sc.control.clone();
    cfg.computation_delay = 0;
    cfg.null_space = NullSpace::None;
    cfg.damping = 0.0;
    let delays = [2usize, 3];
    let mut delayed = cfg.clone();
    delayed.communication_delays = delays.to_vec();
    let mut prompt = cfg.clone();
    prompt.communication_delays = vec![0, 0];

    // A fabricated motion: every joint and the object move at each sample.
    let mut rng = Rng::new(77);
    let dq = rng.dvector(sys.dof(), 0.03);
    let spin = rng.vector3(0.01);
    let shift = rng.vector3(0.02);
    let states: Vec<State> = (0..8)
        .map(|k| {
            let k = k as f64;
            let root = Isometry3::from_parts(
                Translation3::from(shift * k),
                UnitQuaternion::from_scaled_axis(spin * k),
            ) * sc.initial.root;
            State::new(root, &sc.initial.q + &dq * k)
        })
        .collect();
    let mut ctl_d = Controller::new(sys, &delayed, &states[0]);
    let mut ctl_p = Controller::new(sys, &prompt, &states[0]);
    let mut out_d = ControlOutput::new(sys, &delayed);
    let mut out_p = ControlOutput::new(sys, &prompt);
    let mut worst: f64 = 0.0;
    for (k, x) in states.iter().enumerate() {
        ctl_d.step(k, x, &mut out_d).expect("delayed controller");
        ctl_p.step(k, x, &mut out_p).expect("prompt controller");
        if k < 4 {
            continue;
        }
        let j_now = task_jacobian(sys, &cfg, x);
        let rhs = &j_now * &out_p.computed;
        let back = pinv(&j_now) * &rhs;
        assert!(
            (&back - &out_p.computed).norm() < 1e-10 * out_p.computed.norm(),
            "the no-delay command is the minimum-norm solution"
        );
        let mut differs: f64 = 0.0;
        for (r, &d) in delays.iter().enumerate() {
            let range = sys.robot_range(r);
            let mut view = x.clone();
            for s in (0..sys.robots.len()).filter(|&s| s != r) {
                let other = sys.robot_range(s);
                view.q
                    .rows_mut(other.start, other.len())
                    .copy_from(&states[k - d].q.rows(other.start, other.len()));
            }
            let want = pinv(&task_jacobian(sys, &cfg, &view)) * &rhs;
            let want = want.rows(range.start, range.len());
            let got = out_d.computed.rows(range.start, range.len());
            let err = (got - want).norm() / want.norm();
            let off = (out_p.computed.rows(range.start, range.len()) - want).norm() / want.norm();
            println!(
                "k = {k}, robot {r} (delay {d}): command off the mixed-time pseudo-inverse by \
                 {err:.2e}; the no-delay command is {off:.2e} away"
            );
            worst = worst.max(err);
            differs = differs.max(off);
        }
        assert!(differs > 1e-4, "the delay must matter here: {differs:.2e}");
    }
    assert!(
        worst < 1e-9,
        "delayed command off by {worst:.3e} of its size"
    );
}

/// The GJM prediction error of a plant is evaluated at that plant's own state, never at the
/// reference's: a fabricated engine trajectory sits 0.2 rad off the reference in every joint,
/// and its object twist is exactly J* at its own configuration times its rates. Its prediction
/// error is round-off (bound 1e-12: one J* product of 14 columns); the same twists judged at
/// the reference's configurations would be off by more than 1e-3 (checked here, so the
/// fabricated case can tell the two apart).
#[test]
fn the_gjm_prediction_error_is_taken_at_the_plants_own_state() {
    let sc = spatial(&["task.duration=0.5", "task.hold=0"]);
    let sys = &sc.system;
    let reference = run_reference(&sc).expect("analytic run");
    let offset = DVector::from_element(sys.dof(), 0.2);
    let mut other = reference.clone();
    let mut ws = GjmWorkspace::new(sys);
    let mut kin = Kinematics::new(sys);
    let mut at_reference: f64 = 0.0;
    for (s, r) in other.samples.iter_mut().zip(&reference.samples) {
        s.state.q += &offset;
        let Some(readings) = s.readings.as_mut() else {
            continue;
        };
        readings.state.q += &offset;
        forward_kinematics(sys, &readings.state, &mut kin);
        let twist = predicted_object_twist(sys, &kin, &readings.joint_rates, &mut ws).unwrap();
        readings.object_twist = Twist::from_slice(twist.as_slice());
        // The same readings judged at the reference's end-of-sample configuration.
        let rk = Kinematics::of(sys, &r.readings.as_ref().unwrap().state);
        let (a, t) = gjm_error(sys, &rk, readings, &mut ws);
        if t > 0.0 {
            at_reference = at_reference.max(a / t);
        }
    }
    let s = series(sys, &reference, &other);
    let own = s.gjm.relative.iter().copied().fold(0.0, f64::max);
    println!(
        "GJM prediction error at the plant's own state {own:.2e}; at the reference's it would \
         be {at_reference:.2e}"
    );
    assert!(at_reference > 1e-3);
    assert!(
        own < 1e-12,
        "prediction error {own:.3e} at the plant's own state"
    );
}

/// A system translating rigidly (every body at the same velocity, nothing turning) far off the
/// origin has angular momentum `M r_g x v` about the origin and none about its centre of mass.
/// 3-D: position, velocity and the arms' pose are general. Bound 1e-12 of `M |r_g| |v|`
/// (sums over 15 bodies); a sign error in the shift to the centre of mass gives 2.
#[test]
fn angular_momentum_about_the_centre_of_mass_is_zero_for_a_translation() {
    let sc = spatial(&[]);
    let sys = &sc.system;
    let mut rng = Rng::new(5);
    for _ in 0..3 {
        let mut x = moved(&sc.initial, &mut rng);
        x.root.translation.vector += Vector3::new(30.0, -20.0, 45.0) + rng.vector3(10.0);
        let kin = Kinematics::of(sys, &x);
        let v = rng.vector3(1.0);
        let twists = vec![
            Twist {
                linear: v,
                angular: Vector3::zeros()
            };
            sys.bodies.len()
        ];
        let m = total_momentum(sys, &kin, &twists);
        let rg = kin
            .com
            .iter()
            .zip(&sys.bodies)
            .map(|(c, b)| c * b.mass)
            .sum::<Vector3<f64>>()
            / sys.total_mass();
        let scale = sys.total_mass() * rg.norm() * v.norm();
        let about_origin = (m.angular - sys.total_mass() * rg.cross(&v)).norm() / scale;
        let about_centre = about_com(sys, &kin, &m).norm() / scale;
        println!(
            "|L - M r_g x v| about the origin {about_origin:.2e}, |L| about the centre of mass \
             {about_centre:.2e} (of M |r_g| |v| = {scale:.3e})"
        );
        assert!(m.angular.norm() > 0.5 * scale, "the case is not trivial");
        assert!(
            about_origin < 1e-12,
            "L about the origin off M r_g x v by {about_origin:.3e} of the scale"
        );
        assert!(
            about_centre < 1e-12,
            "L about the centre of mass is {about_centre:.3e} of the scale, not zero"
        );
    }
}

/// The kinematic drive's joint-only impulse keeps the total momentum across a rate step on a
/// 3-D tree whose inertias are rotated boxes (products of inertia non-zero), with general joint
/// axes: random systems of two and three chains. The momentum is the model's sum over the
/// engine's body twists, so an inertia handed to the engine rotated the wrong way (which a
/// planar system with diagonal tensors cannot see) leaves a change of O(1) of the scale. Bound
/// 1e-12 of the motion's scale: the impulse's Cholesky solve and the sums over up to 11 bodies
/// whose masses span 5 to 2000 kg.
#[test]
fn the_kinematic_drive_keeps_momentum_across_a_rate_step_in_3d() {
    let mut worst: f64 = 0.0;
    for (seed, chains) in [(11u64, vec![3, 4]), (12, vec![2, 3, 4]), (13, vec![5, 2])] {
        let mut rng = Rng::new(seed);
        let (sc, _) = draw(random_system_of(&chains), seed).scenario();
        let sys = &sc.system;
        let mut mb = MultibodyPlant::new(sys, &sc.initial, &sc.plants.engine).unwrap();
        let steps = [
            rng.dvector(sys.dof(), 0.1),
            rng.dvector(sys.dof(), 0.1),
            DVector::zeros(sys.dof()),
        ];
        worst = worst.max(crate::support::worst_momentum_jump(
            sys,
            &mut mb,
            MultibodyPlant::body_twists,
            &steps,
            10,
            sc.control.period,
            &format!("seed {seed}"),
        ));
    }
    assert!(
        worst < 1e-12,
        "momentum across a rate step {worst:.3e} of its scale"
    );
}

/// The shipped null-space scenario turns the object as `spatial` does while the secondary
/// objective holds the robots' bodies: their largest attitude change from the start is smaller
/// than with `null_space = "none"` by a clear factor (at least 2; measured 2.6), and the task
/// is served as well: the term lies in the null space of the J* each robot uses, so the largest
/// and the final task errors may differ from the no-null run's only through the delays and the
/// sampling (within 5% of them; measured 0.5%).
#[test]
fn the_null_space_scenario_holds_the_bases_and_still_meets_the_task() {
    let worst_base_turn = |sc: &Scenario| {
        let traj = run_reference(sc).expect("analytic run");
        let sys = &sc.system;
        let k0 = Kinematics::of(sys, &sc.initial);
        let mut worst: f64 = 0.0;
        for s in &traj.samples {
            let kin = Kinematics::of(sys, &s.state);
            for r in &sys.robots {
                let turn = k0.pose[r.base].rotation * kin.pose[r.base].rotation.inverse();
                worst = worst.max(turn.angle());
            }
        }
        (worst.to_degrees(), traj)
    };
    let file = "validation/scenarios/spatial_null.toml";
    let on = scenario::load(file, &[]).expect("loads");
    let off = scenario::load(file, &["controller.null_space=\"none\"".to_string()]).expect("loads");
    let (turn_on, t_on) = worst_base_turn(&on);
    let (turn_off, t_off) = worst_base_turn(&off);
    let last = |t: &freefloat::run::Trajectory| t.samples.last().unwrap().error.norm();
    let peak = |t: &freefloat::run::Trajectory| {
        t.samples.iter().map(|s| s.error.norm()).fold(0.0, f64::max)
    };
    println!(
        "largest base turn: {turn_on:.3} deg with the null-space term, {turn_off:.3} deg \
         without; task error final {:.3e} / {:.3e}, largest {:.3e} / {:.3e}",
        last(&t_on),
        last(&t_off),
        peak(&t_on),
        peak(&t_off)
    );
    assert!(turn_on < turn_off / 2.0);
    assert!(last(&t_on) < 1.05 * last(&t_off));
    assert!(peak(&t_on) < 1.05 * peak(&t_off));
}
