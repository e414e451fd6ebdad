//! A URDF robot's links overridden from the scenario, and a spacecraft bus given to its
//! placeholder base (issue 21 item 3), on the shipped `validation/robots/placeholder_base_arm.urdf`
//! (a fixed-base style arm: a massless `world` fixed to a 5 g `base_link`).
//!
//! * **An override is an edit of the file.** `[robot.links.<link>]` (here through `--set`, the
//!   table absent from the file) gives the same bodies, to the bit, as the URDF edited by hand
//!   to the same values: it replaces the parsed inertial before anything is checked or merged.
//! * **A bus is a parallel-axis sum.** `[robot.bus]` on the placeholder base gives the same J*
//!   (1e-12 of its largest entry) as a URDF whose base_link carries the bus already, its
//!   inertial combined here by hand; and it moves J* (a 500 kg bus against 5 g: by more than
//!   10 % of its largest entry), so the comparison can fail.
//! * Errors name the scenario, the field (`robot[0].links.<link>.mass`, `robot[0].bus.mass`),
//!   the URDF file and the rule with the value; `robot[0].link[0].mass` on a URDF robot points
//!   at `robot[0].links.<urdf link>.mass`.
//! * The scenario echoed into a run's outputs carries the overrides and reads back to the same
//!   system.

use crate::support;
use freefloat::algorithms::gjm::{gjm, GjmWorkspace};
use freefloat::algorithms::kinematics::Kinematics;
use freefloat::model::System;
use freefloat::scenario::Scenario;
use freefloat::state::State;
use nalgebra::{Isometry3, Matrix3, Matrix6xX, Translation3, UnitQuaternion, Vector3};
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped arm.
fn arm_urdf() -> PathBuf {
    root().join("validation/robots/placeholder_base_arm.urdf")
}

/// A scenario holding the arm (`urdf` as given) by its `tool0` on a 200 kg object, 6-D task,
/// the joints bent away from singularity; `extra` goes into the `[[robot]]` table.
pub(crate) fn arm_scenario(dir: &Path, urdf: &Path, extra: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join("scenario.toml");
    let text = format!(
        r#"name = "placeholder_base_arm"
[object]
mass = 200.0
inertia = {{ ixx = 12.0, iyy = 20.0, izz = 25.0 }}
size = [1.0, 0.6, 0.4]
[[robot]]
name = "arm"
urdf = "{}"
grasp_link = "tool0"
position = [-0.5, 0.0, 0.0]
rpy_deg = [0.0, -90.0, 0.0]
angles_deg = {{ shoulder_pan = 20.0, shoulder_lift = 40.0, elbow = -70.0, wrist_roll = 15.0, wrist_pitch = 50.0, wrist_yaw = -10.0 }}
{extra}
[task]
rotation_deg = 10.0
axis = [0.3, 0.2, 0.9]
duration = 2.0
hold = 0.5
planar = false
[controller]
gain = [-0.3]
damping = 0.01
"#,
        urdf.display()
    );
    std::fs::write(&path, text).unwrap();
    path
}

fn load(path: &Path, set: &[&str]) -> Scenario {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    Scenario::from_file(path, &set).unwrap_or_else(|e| panic!("{e}"))
}

fn load_err(path: &Path, set: &[&str]) -> String {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    match Scenario::from_file(path, &set) {
        Ok(_) => panic!("{set:?} loaded"),
        Err(e) => e.to_string(),
    }
}

/// J* of the task at a 3-D pose of the object (turned about a general axis, off the origin).
fn jstar(sc: &Scenario) -> Matrix6xX<f64> {
    let sys: &System = &sc.system;
    let pose = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 0.1),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.2, -0.4, 0.3)),
    );
    let state = State::new(pose, sc.initial.q.clone());
    let kin = Kinematics::of(sys, &state);
    let mut ws = GjmWorkspace::new(sys);
    gjm(sys, &kin, &sc.control.task, &mut ws).unwrap()
}

/// The largest difference of the bodies' mass, centre of mass and inertia, each over its own
/// scale (the largest of the two).
fn body_difference(a: &System, b: &System) -> f64 {
    assert_eq!(a.bodies.len(), b.bodies.len());
    let mut worst = 0.0f64;
    for (x, y) in a.bodies.iter().zip(&b.bodies) {
        assert_eq!(x.name, y.name);
        let rel = |d: f64, s: f64| if s == 0.0 { d } else { d / s };
        worst = worst
            .max(rel((x.mass - y.mass).abs(), x.mass.abs().max(y.mass.abs())))
            .max(rel((x.com - y.com).norm(), x.com.norm().max(y.com.norm())))
            .max(rel(
                (x.inertia - y.inertia).norm(),
                x.inertia.norm().max(y.inertia.norm()),
            ));
    }
    worst
}

const UPPER_ARM_INERTIAL: &str = r#"<origin xyz="0 0 0.3" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.1860" iyy="0.1860" izz="0.0120" ixy="0" ixz="0" iyz="0"/>"#;

const BASE_INERTIAL: &str = r#"<origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.005"/>
      <inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/>"#;

/// `[robot.links]` through `--set` gives the bodies of the URDF edited by hand, exactly: the
/// override replaces the parsed numbers, so nothing but the same arithmetic follows (bound 0,
/// exact; 1e-15 printed for the record).
#[test]
fn a_link_override_is_the_urdf_edited_by_hand() {
    let dir = support::scratch("urdf_links", "override");
    let text = std::fs::read_to_string(arm_urdf()).unwrap();
    assert!(text.contains(UPPER_ARM_INERTIAL) && text.contains(BASE_INERTIAL));
    let edited = text
        .replace(
            UPPER_ARM_INERTIAL,
            r#"<origin xyz="0.01 -0.02 0.28" rpy="0 0 0"/>
      <mass value="7.5"/>
      <inertia ixx="0.21" iyy="0.2" izz="0.015" ixy="0.002" ixz="-0.003" iyz="0.001"/>"#,
        )
        .replace(
            BASE_INERTIAL,
            r#"<origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="500"/>
      <inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/>"#,
        );
    let edited_file = dir.join("edited.urdf");
    std::fs::write(&edited_file, edited).unwrap();
    let by_hand = load(&arm_scenario(&dir.join("hand"), &edited_file, ""), &[]);
    let path = arm_scenario(&dir.join("set"), &arm_urdf(), "");
    let overridden = load(
        &path,
        &[
            "robot[0].links.upper_arm.mass=7.5",
            "robot[0].links.upper_arm.com=[0.01, -0.02, 0.28]",
            "robot[0].links.upper_arm.inertia={ ixx = 0.21, iyy = 0.2, izz = 0.015, ixy = 0.002, ixz = -0.003, iyz = 0.001 }",
            "robot[0].links.base_link.mass=500",
        ],
    );
    let plain = load(&path, &[]);
    let d = body_difference(&by_hand.system, &overridden.system);
    println!("override vs URDF edited by hand: largest relative body difference {d:.1e} (bound 0)");
    assert_eq!(d, 0.0);
    assert_eq!(by_hand.system.bodies, overridden.system.bodies);
    // The override did something: the upper arm and the base differ from the file's.
    let moved = body_difference(&plain.system, &overridden.system);
    println!("override vs the file as shipped: {moved:.2e} (must exceed 1e-2)");
    assert!(moved > 1e-2);
    // The same in the file: a [robot.links.upper_arm] table.
    let in_file = load(
        &arm_scenario(
            &dir.join("file"),
            &arm_urdf(),
            "[robot.links.upper_arm]\nmass = 7.5\ncom = [0.01, -0.02, 0.28]\ninertia = { ixx = 0.21, iyy = 0.2, izz = 0.015, ixy = 0.002, ixz = -0.003, iyz = 0.001 }\n[robot.links.base_link]\nmass = 500.0",
        ),
        &[],
    );
    assert_eq!(in_file.system.bodies, overridden.system.bodies);
    // The run's scenario echo carries the overrides and reads back to the same system.
    let echo = dir.join("echo.toml");
    std::fs::write(&echo, &overridden.source).unwrap();
    assert!(
        overridden.source.contains("upper_arm"),
        "{}",
        overridden.source
    );
    let back = load(&echo, &[]);
    assert_eq!(back.system.bodies, overridden.system.bodies);
    std::fs::remove_dir_all(&dir).ok();
}

/// A bus on the placeholder base gives the J* of a URDF whose base_link carries it already,
/// combined here by the parallel-axis theorem (1e-12 of J*'s largest entry: the same sum in
/// another order, then a few products of order-one entries); and it moves J* by more than
/// 10 % of that entry (5 g against 500 kg), so the comparison has something to see.
#[test]
fn a_bus_on_the_placeholder_base_changes_jstar_as_the_parallel_axis_sum_says() {
    let dir = support::scratch("urdf_links", "bus");
    // The bus, in the root (`world`) frame, which is base_link's frame here.
    let (mb, cb) = (500.0, Vector3::new(0.05, -0.03, -0.6));
    let ib = Matrix3::new(80.0, 2.0, -1.5, 2.0, 95.0, 3.0, -1.5, 3.0, 110.0);
    let bus = format!(
        "bus = {{ mass = {mb:?}, com = [{:?}, {:?}, {:?}], inertia = {{ ixx = {:?}, iyy = {:?}, izz = {:?}, ixy = {:?}, ixz = {:?}, iyz = {:?} }} }}",
        cb.x, cb.y, cb.z, ib[(0, 0)], ib[(1, 1)], ib[(2, 2)], ib[(0, 1)], ib[(0, 2)], ib[(1, 2)]
    );
    let with_bus = load(&arm_scenario(&dir.join("bus"), &arm_urdf(), &bus), &[]);
    // Independently: base_link (5 g at z = 0.01, 1e-6 kg m^2) plus the bus, about their
    // common centre of mass.
    let (m0, c0, i0) = (
        0.005,
        Vector3::new(0.0, 0.0, 0.01),
        Matrix3::identity() * 1e-6,
    );
    let m = m0 + mb;
    let c = (c0 * m0 + cb * mb) / m;
    let shift =
        |mi: f64, d: Vector3<f64>| (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * mi;
    let i = i0 + shift(m0, c0 - c) + ib + shift(mb, cb - c);
    let text = std::fs::read_to_string(arm_urdf()).unwrap().replace(
        BASE_INERTIAL,
        &format!(
            r#"<origin xyz="{:?} {:?} {:?}" rpy="0 0 0"/>
      <mass value="{m:?}"/>
      <inertia ixx="{:?}" iyy="{:?}" izz="{:?}" ixy="{:?}" ixz="{:?}" iyz="{:?}"/>"#,
            c.x,
            c.y,
            c.z,
            i[(0, 0)],
            i[(1, 1)],
            i[(2, 2)],
            i[(0, 1)],
            i[(0, 2)],
            i[(1, 2)]
        ),
    );
    let file = dir.join("with_bus.urdf");
    std::fs::write(&file, text).unwrap();
    let in_urdf = load(&arm_scenario(&dir.join("urdf"), &file, ""), &[]);
    let bare = load(&arm_scenario(&dir.join("bare"), &arm_urdf(), ""), &[]);
    let b = with_bus.system.robots[0].base;
    assert_eq!(with_bus.system.bodies[b].name, "arm/base_link");
    println!(
        "bus body: {} kg, com {:?}",
        with_bus.system.bodies[b].mass, with_bus.system.bodies[b].com
    );
    let (j_bus, j_urdf, j_bare) = (jstar(&with_bus), jstar(&in_urdf), jstar(&bare));
    let scale = j_urdf.abs().max();
    let d = (&j_bus - &j_urdf).abs().max() / scale;
    let moved = (&j_bare - &j_urdf).abs().max() / scale;
    println!("J* with [robot.bus] vs the bus in the URDF: {d:.1e} of |J*| (bound 1e-12)");
    println!("J* without the bus vs with: {moved:.2e} of |J*| (must exceed 0.1)");
    assert!(d < 1e-12);
    assert!(moved > 0.1);
    std::fs::remove_dir_all(&dir).ok();
}

/// Mistakes in the overrides and the bus, by what they say: the scenario, the field, the URDF
/// file, the rule and the value.
#[test]
fn link_override_and_bus_errors_name_the_field_and_the_rule() {
    let dir = support::scratch("urdf_links", "errors");
    let path = arm_scenario(&dir, &arm_urdf(), "");
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["robot[0].links.upper_arn.mass=7"],
            &[
                "robot[0].links.upper_arn",
                "placeholder_base_arm.urdf",
                "names no link",
                "upper_arm",
            ],
        ),
        (
            &["robot[0].links.upper_arm.mass=-1"],
            &[
                "robot[0].links.upper_arm.mass",
                "placeholder_base_arm.urdf",
                ">= 0 kg",
                "-1",
            ],
        ),
        (
            &["robot[0].links.upper_arm.inertia={ ixx = 1.0, iyy = 0.1, izz = 0.1 }"],
            &["robot[0].links.upper_arm.inertia", "triangle"],
        ),
        (
            &["robot[0].links.upper_arm.density=7"],
            &["density", "unknown field"],
        ),
        (
            &["robot[0].bus={ mass = 0.0, inertia = { ixx = 1.0, iyy = 1.0, izz = 1.0 } }"],
            &["robot[0].bus.mass", "> 0 kg", "got 0"],
        ),
        (
            &["robot[0].link[0].mass=500"],
            &[
                "robot[0] is a URDF robot",
                "robot[0].links.<urdf link name>.mass",
                "robot[0].bus",
            ],
        ),
    ];
    for (set, want) in cases {
        let err = load_err(&path, set);
        println!("{set:?}:\n  {err}");
        for w in *want {
            assert!(err.contains(w), "{set:?}: '{w}' not in: {err}");
        }
    }
    // A robot written link by link takes no links table.
    let ro = root().join("validation/scenarios/ro.toml");
    let err = load_err(&ro, &["robot[0].links.l1.mass=3"]);
    assert!(
        err.contains("robot[0].links") && err.contains("only a URDF robot"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------------
// Joint limits (issue 21 item 5)
// ---------------------------------------------------------------------------------------------

/// The shipped arm with its elbow's range narrowed to +-0.5 deg about its initial -70 deg and
/// its wrist pitch's rate limit lowered to 0.002 rad/s: the 3-D task moves both past them.
fn narrowed_arm(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(arm_urdf()).unwrap();
    let elbow = r#"<limit lower="-2.6" upper="2.6" effort="80" velocity="2.0"/>"#;
    let wrist = r#"<limit lower="-2.0" upper="2.0" effort="30" velocity="3.0"/>"#;
    assert!(text.contains(elbow) && text.contains(wrist));
    let q0 = (-70.0f64).to_radians();
    let narrowed = text
        .replace(
            elbow,
            &format!(
                r#"<limit lower="{:?}" upper="{:?}" effort="80" velocity="2.0"/>"#,
                q0 - 0.5f64.to_radians(),
                q0 + 0.5f64.to_radians()
            ),
        )
        .replace(
            wrist,
            r#"<limit lower="-2.0" upper="2.0" effort="30" velocity="0.002"/>"#,
        );
    std::fs::create_dir_all(dir).unwrap();
    let file = dir.join("narrowed.urdf");
    std::fs::write(&file, narrowed).unwrap();
    file
}

/// The bus that makes the shipped arm a spacecraft, for the runs.
const BUS: &str = "bus = { mass = 500.0, com = [0.0, 0.0, -0.6], inertia = { ixx = 80.0, iyy = 95.0, izz = 110.0 } }";

/// The URDF's limits reach the model joints in SI (the elbow's range, the wrist's rate; the
/// continuous-free arm has a range on every joint); the report of a 3-D run past them gives
/// the largest excursion and the joint that had it, equal to the largest |q - limit| and
/// |qdot| - limit computed here from the run's own trajectory (bound 0: the same numbers
/// compared, taken from the same samples); within the shipped limits the position figure is 0;
/// `limits = "ignore"` leaves both figures out.
#[test]
fn joint_limits_are_read_and_the_report_gives_the_largest_excursion_and_its_joint() {
    use freefloat::analysis::{analyze_job, FigureId};
    use freefloat::output::report::Report;
    use freefloat::run::{run_job, Mode};
    let dir = support::scratch("urdf_links", "limits");
    let file = narrowed_arm(&dir);
    let sc = load(&arm_scenario(&dir.join("narrow"), &file, BUS), &[]);
    let sys = &sc.system;
    let elbow = sys
        .joints
        .iter()
        .position(|j| j.name == "arm/elbow")
        .unwrap();
    let wrist = sys
        .joints
        .iter()
        .position(|j| j.name == "arm/wrist_pitch")
        .unwrap();
    let q0 = (-70.0f64).to_radians();
    let (lo, hi) = sys.joints[elbow].limits.position.unwrap();
    assert!(
        (lo - (q0 - 0.5f64.to_radians())).abs() < 1e-15
            && (hi - (q0 + 0.5f64.to_radians())).abs() < 1e-15
    );
    assert_eq!(sys.joints[wrist].limits.velocity, Some(0.002));
    assert_eq!(sys.joints[wrist].limits.position, Some((-2.0, 2.0)));
    assert!(sys.joints.iter().all(|j| j.limits.position.is_some()));

    let job = run_job(&sc, &[], Mode::ClosedLoop, |_, _| Ok(())).unwrap();
    let analyses = analyze_job(&sc, &job);
    let report = Report::of(&sc, &job, &analyses);
    let f = report.plant("analytic").unwrap();
    let traj = &job.trajectories[0];
    // From the trajectory itself: the largest |q - limit| past the range, the largest
    // |qdot| - limit past the rate, over every joint.
    let (mut pos, mut pos_joint, mut rate, mut rate_joint) = (0.0f64, None, 0.0f64, None);
    for s in &traj.samples {
        for (j, joint) in sys.joints.iter().enumerate() {
            if let Some((l, u)) = joint.limits.position {
                let q = s.state.q[j];
                let past = if q < l {
                    l - q
                } else if q > u {
                    q - u
                } else {
                    0.0
                };
                if past > pos {
                    (pos, pos_joint) = (past, Some(j));
                }
            }
            if let (Some(v), Some(r)) = (joint.limits.velocity, &s.readings) {
                let past = r.joint_rates[j].abs() - v;
                if past > rate {
                    (rate, rate_joint) = (past, Some(j));
                }
            }
        }
    }
    let fig_pos = f.get(FigureId::JointLimitExcursionMax).unwrap();
    let fig_rate = f.get(FigureId::JointRateLimitExcursionMax).unwrap();
    println!(
        "position excursion: figure {fig_pos:.6e} rad, from the trajectory {pos:.6e} rad ({:?}); rate: figure {fig_rate:.6e} rad/s, from the trajectory {rate:.6e} rad/s ({:?})",
        pos_joint.map(|j| &sys.joints[j].name),
        rate_joint.map(|j| &sys.joints[j].name)
    );
    assert!(
        pos > 1e-3,
        "the task must drive the elbow past its narrowed range"
    );
    assert!(rate > 1e-4, "and the wrist past its lowered rate limit");
    assert_eq!(fig_pos, pos);
    assert_eq!(fig_rate, rate);
    assert_eq!(pos_joint, Some(elbow));
    assert_eq!(rate_joint, Some(wrist));
    let json = report.to_json();
    let entry = &json["plants"]["analytic"]["joint_limit_excursion_max"];
    assert_eq!(entry["joint"], "arm/elbow", "{entry}");
    assert_eq!(entry["unit"], "rad");
    assert_eq!(
        json["plants"]["analytic"]["joint_rate_limit_excursion_max"]["joint"],
        "arm/wrist_pitch"
    );
    assert!(report.table(120).contains("joint 'arm/elbow'"));

    // The shipped limits hold on the same run: 0, and no joint named.
    let shipped = load(&arm_scenario(&dir.join("shipped"), &arm_urdf(), BUS), &[]);
    let job = run_job(&shipped, &[], Mode::ClosedLoop, |_, _| Ok(())).unwrap();
    let report = Report::of(&shipped, &job, &analyze_job(&shipped, &job));
    let f = report.plant("analytic").unwrap();
    assert_eq!(f.get(FigureId::JointLimitExcursionMax), Some(0.0));
    assert_eq!(f.get(FigureId::JointRateLimitExcursionMax), Some(0.0));
    assert!(
        report.to_json()["plants"]["analytic"]["joint_limit_excursion_max"]
            .get("joint")
            .is_none()
    );

    // "ignore": no limits on the joints, no figures.
    let ignored = load(
        &arm_scenario(
            &dir.join("ignore"),
            &file,
            &format!("{BUS}\nlimits = \"ignore\""),
        ),
        &[],
    );
    assert!(ignored.system.joints.iter().all(|j| j.limits.is_none()));
    let job = run_job(&ignored, &[], Mode::ClosedLoop, |_, _| Ok(())).unwrap();
    let report = Report::of(&ignored, &job, &analyze_job(&ignored, &job));
    let f = report.plant("analytic").unwrap();
    assert_eq!(f.get(FigureId::JointLimitExcursionMax), None);
    assert_eq!(f.get(FigureId::JointRateLimitExcursionMax), None);
    // A robot written link by link has no limits: no figure (the shipped scenarios' reports
    // and baselines keep their figures).
    let ro = Scenario::from_file(&root().join("validation/scenarios/ro.toml"), &[]).unwrap();
    assert!(ro.system.joints.iter().all(|j| j.limits.is_none()));
    std::fs::remove_dir_all(&dir).ok();
}

/// `limits = "stop"` ends the run at the first sample past a limit: the error names the
/// plant, the joint, the limit, the value and the time; the sample is the first at which the
/// free run's trajectory is past the range (the same controller, so the same samples up to
/// there); at the process boundary the exit is 1 and nothing is written.
#[test]
fn limits_stop_ends_the_run_at_the_first_sample_past_a_limit() {
    use freefloat::run::{run_job, LimitStop, Mode, RunError};
    let dir = support::scratch("urdf_links", "stop");
    let file = narrowed_arm(&dir);
    // Only the position limit: the wrist's rate limit restored, so the elbow stops the run.
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace(r#"velocity="0.002""#, r#"velocity="3.0""#);
    std::fs::write(&file, text).unwrap();
    let free = load(&arm_scenario(&dir.join("free"), &file, BUS), &[]);
    let job = run_job(&free, &[], Mode::ClosedLoop, |_, _| Ok(())).unwrap();
    let elbow = free
        .system
        .joints
        .iter()
        .position(|j| j.name == "arm/elbow")
        .unwrap();
    let limits = free.system.joints[elbow].limits;
    let first = job.trajectories[0]
        .samples
        .iter()
        .find(|s| {
            free.system
                .joints
                .iter()
                .enumerate()
                .any(|(j, joint)| joint.limits.position_excursion(s.state.q[j]) > 0.0)
        })
        .expect("the free run goes past the range");
    let q = first.state.q[elbow];
    assert!(
        limits.position_excursion(q) > 0.0,
        "the elbow is the first past"
    );
    let path = arm_scenario(
        &dir.join("stop"),
        &file,
        &format!("{BUS}\nlimits = \"stop\""),
    );
    let stop = load(&path, &[]);
    let err = run_job(&stop, &[], Mode::ClosedLoop, |_, _| Ok(())).unwrap_err();
    let msg = err.to_string();
    println!(
        "first sample past: {} (t = {} s, q = {q} rad)\n{msg}",
        first.k, first.t
    );
    match &err {
        RunError::Limit(stop) => {
            let LimitStop {
                joint,
                k,
                which,
                value,
                ..
            } = &**stop;
            assert_eq!(joint, "arm/elbow");
            assert_eq!(*k, first.k);
            let (lo, hi) = limits.position.unwrap();
            assert_eq!(*which, if q < lo { "lower" } else { "upper" });
            assert!(q < lo || q > hi);
            // deg, as the scenario writes angles (round-off of the conversion: 1e-12 deg).
            assert!(
                (value - q.to_degrees()).abs() < 1e-12,
                "{value} vs {}",
                q.to_degrees()
            );
        }
        other => panic!("not a limit stop: {other}"),
    }
    for frag in [
        "arm/elbow",
        "limits = \"stop\"",
        &format!("sample {}", first.k),
        "deg",
    ] {
        assert!(msg.contains(frag), "'{frag}' not in: {msg}");
    }
    // At the process boundary.
    let out = dir.join("out");
    let o = support::freefloat(&[
        "run",
        path.to_str().unwrap(),
        "--engine",
        "none",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    println!("exit {:?}: {stderr}", o.status.code());
    assert_ne!(o.status.code(), Some(0));
    assert!(o.status.code().is_some(), "an exit, not a crash");
    assert!(
        stderr.contains("arm/elbow") && stderr.contains("limits = \"stop\""),
        "{stderr}"
    );
    assert!(
        !out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(),
        "nothing may be written"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The robots shipped under validation/robots each open with a comment saying what they are
/// for (before `<robot`), and the example scenarios beside them load with no warning: the
/// bus and limits example (placeholder_base_arm.toml) and the point-mass gripper.
#[test]
fn shipped_robots_say_what_they_are_for_and_their_examples_load() {
    let dir = root().join("validation/robots");
    let mut urdfs = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "urdf") {
            let text = std::fs::read_to_string(&p).unwrap();
            let comment = text.find("<!--");
            let robot = text.find("<robot").unwrap();
            assert!(
                comment.is_some_and(|c| c < robot),
                "{}: no comment before <robot>",
                p.display()
            );
            urdfs += 1;
        }
    }
    assert!(urdfs >= 7, "{urdfs} URDF files");
    for name in ["placeholder_base_arm", "point_mass_gripper"] {
        let sc = load(&dir.join(format!("{name}.toml")), &[]);
        assert!(sc.warnings.is_empty(), "{name}: {:?}", sc.warnings);
    }
    let arm = load(&dir.join("placeholder_base_arm.toml"), &[]);
    let base = &arm.system.bodies[arm.system.robots[0].base];
    assert_eq!(base.name, "arm/base_link");
    assert_eq!(base.mass, 500.005, "the 5 g base and the 500 kg bus");
}
