//! Robots from URDF (`[[robot]] urdf = ...`, `src/scenario/urdf.rs`).
//!
//! * **The same robot twice.** The paper's robot 1 written as URDF (from its base towards the
//!   grasp, so every joint is reversed by the re-rooting) gives ro.toml's own J* (1e-14), the
//!   same engine model (mass properties in the world, 1e-12) and the same report.
//! * **Re-rooting changes bookkeeping, not the robot.** Every URDF link of the shipped arms sits
//!   where the raw URDF's forward kinematics (from its root, written here from the URDF
//!   specification, none of the importer's code) puts it, at random joint values given under
//!   their URDF names: so each coordinate keeps the URDF's sign and zero (1e-12 m / rad); the
//!   mass properties of the system equal the raw links' sum (1e-12).
//! * The momentum identity and root invariance hold on the shipped arms at random angles.
//! * Every error case names the scenario, its field, the URDF file, the element and the rule,
//!   in process and at the process boundary (exit 1, nothing written); a massless link is a
//!   warning, its joint's column of J* is zero in the analytic model and in the multibody, and
//!   the plants that cannot represent it refuse it by name.
//! * The log draws URDF visuals (capsules as a cylinder and two spheres, meshes embedded once).

use crate::support::{self, freefloat, Rng};
use freefloat::algorithms::gjm::{conventional_object_map, object_map, GjmWorkspace};
use freefloat::algorithms::kinematics::Kinematics;
use freefloat::algorithms::momentum::{momentum_scale, system_com};
use freefloat::analysis::analyze_job;
use freefloat::control::Controller;
use freefloat::model::{Shape, System};
use freefloat::output::report::Report;
use freefloat::plant::rapier::{ImpulsePlant, MultibodyPlant};
use freefloat::plant::{registry, Plant, PlantError};
use freefloat::run::{run_job, Mode};
use freefloat::scenario::urdf::{self, ImportOptions, ImportedRobot};
use freefloat::scenario::{Scenario, ScenarioError};
use freefloat::state::{State, Twist};
use nalgebra::{
    DVector, Isometry3, Matrix3, Matrix4, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    support::scratch("urdf", name)
}

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn shipped(name: &str) -> Scenario {
    Scenario::from_file(
        &root().join(format!("validation/scenarios/{name}.toml")),
        &[],
    )
    .unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The URDF-robot entries of a scenario file as written: file, options, grasp pose.
struct UrdfEntry {
    file: PathBuf,
    opts: ImportOptions,
    grasp: Isometry3<f64>,
}

fn urdf_entries(scenario: &Path) -> Vec<UrdfEntry> {
    let text = std::fs::read_to_string(scenario).unwrap();
    let t: toml::Table = toml::from_str(&text).unwrap();
    let v3 = |v: &toml::Value| -> [f64; 3] {
        let a = v.as_array().unwrap();
        std::array::from_fn(|i| a[i].as_float().unwrap())
    };
    let map = |v: Option<&toml::Value>| -> BTreeMap<String, f64> {
        v.and_then(|v| v.as_table())
            .map(|t| {
                t.iter()
                    .map(|(k, x)| (k.clone(), x.as_float().unwrap()))
                    .collect()
            })
            .unwrap_or_default()
    };
    t["robot"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|r| {
            let file = scenario.parent().unwrap().join(r.get("urdf")?.as_str()?);
            let p = v3(&r["position"]);
            let rpy = r.get("rpy_deg").map(v3).unwrap_or([0.0; 3]);
            Some(UrdfEntry {
                file,
                opts: ImportOptions {
                    robot_name: r["name"].as_str().unwrap().to_string(),
                    grasp_link: r["grasp_link"].as_str().unwrap().to_string(),
                    lock: map(r.get("lock")),
                    angles: map(r.get("angles_deg")),
                    ..Default::default()
                },
                grasp: Isometry3::from_parts(
                    Translation3::new(p[0], p[1], p[2]),
                    UnitQuaternion::from_euler_angles(
                        rpy[0].to_radians(),
                        rpy[1].to_radians(),
                        rpy[2].to_radians(),
                    ),
                ),
            })
        })
        .collect()
}

fn import_entry(e: &UrdfEntry) -> ImportedRobot {
    let text = std::fs::read_to_string(&e.file).unwrap();
    urdf::import(&text, &e.file, &e.opts).unwrap()
}

// ---------------------------------------------------------------------------------------------
// The raw URDF from the specification: 4 x 4 matrices, explicit rotations.
// ---------------------------------------------------------------------------------------------

fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// URDF `rpy`: roll about x, pitch about y, yaw about z, fixed axes: `Rz Ry Rx`.
fn rpy_matrix(rpy: [f64; 3]) -> Matrix3<f64> {
    rot_z(rpy[2]) * rot_y(rpy[1]) * rot_x(rpy[0])
}

/// Rodrigues: rotation by `q` about the unit vector `k`.
fn axis_angle(k: Vector3<f64>, q: f64) -> Matrix3<f64> {
    let kx = Matrix3::new(0.0, -k.z, k.y, k.z, 0.0, -k.x, -k.y, k.x, 0.0);
    Matrix3::identity() + kx * q.sin() + kx * kx * (1.0 - q.cos())
}

fn homogeneous(r: Matrix3<f64>, p: Vector3<f64>) -> Matrix4<f64> {
    let mut t = Matrix4::identity();
    t.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    t.fixed_view_mut::<3, 1>(0, 3).copy_from(&p);
    t
}

fn origin_matrix(o: &urdf_rs::Pose) -> Matrix4<f64> {
    homogeneous(rpy_matrix(o.rpy.0), Vector3::from(o.xyz.0))
}

/// Pose of every link of the raw URDF, its root at the identity, each movable joint at
/// `q[name]` (SI; 0 if absent): `X_child = X_parent * origin * M(axis, q)`.
fn raw_fk(robot: &urdf_rs::Robot, q: &BTreeMap<String, f64>) -> BTreeMap<String, Matrix4<f64>> {
    let children: Vec<&str> = robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    let root = robot
        .links
        .iter()
        .find(|l| !children.contains(&l.name.as_str()))
        .expect("a root link");
    let mut out = BTreeMap::new();
    out.insert(root.name.clone(), Matrix4::identity());
    let mut placed = vec![false; robot.joints.len()];
    while placed.iter().any(|p| !p) {
        for (j, joint) in robot.joints.iter().enumerate() {
            let Some(parent) = out.get(&joint.parent.link).copied() else {
                continue;
            };
            if placed[j] {
                continue;
            }
            let v = q.get(&joint.name).copied().unwrap_or(0.0);
            let a = Vector3::from(joint.axis.xyz.0).normalize();
            let m = match joint.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    homogeneous(axis_angle(a, v), Vector3::zeros())
                }
                urdf_rs::JointType::Prismatic => homogeneous(Matrix3::identity(), a * v),
                urdf_rs::JointType::Fixed => Matrix4::identity(),
                ref t => panic!("raw_fk does not handle {t:?}"),
            };
            out.insert(
                joint.child.link.clone(),
                parent * origin_matrix(&joint.origin) * m,
            );
            placed[j] = true;
        }
    }
    out
}

/// Position \[m\] and rotation \[rad\] error between two poses.
fn pose_error(a: &Matrix4<f64>, b: &Matrix4<f64>) -> (f64, f64) {
    let pa: Vector3<f64> = a.fixed_view::<3, 1>(0, 3).into();
    let pb: Vector3<f64> = b.fixed_view::<3, 1>(0, 3).into();
    let ra: Matrix3<f64> = a.fixed_view::<3, 3>(0, 0).into();
    let rb: Matrix3<f64> = b.fixed_view::<3, 3>(0, 0).into();
    let d = ra.transpose() * rb;
    let s = Vector3::new(
        d[(2, 1)] - d[(1, 2)],
        d[(0, 2)] - d[(2, 0)],
        d[(1, 0)] - d[(0, 1)],
    );
    let angle = (0.5 * s.norm()).atan2(0.5 * (d.trace() - 1.0));
    ((pa - pb).norm(), angle.abs())
}

fn matrix_isometry(m: &Matrix4<f64>) -> Isometry3<f64> {
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into();
    let p: Vector3<f64> = m.fixed_view::<3, 1>(0, 3).into();
    Isometry3::from_parts(
        Translation3::from(p),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
    )
}

/// Random joint values (SI) of the scenario's coordinates within each URDF joint's limits
/// (continuous: one turn either way), keyed by system joint index, with the URDF values they
/// mean keyed by URDF joint name per robot (locked joints at their locked values).
fn random_urdf_q(
    sys: &System,
    entries: &[(UrdfEntry, urdf_rs::Robot)],
    rng: &mut Rng,
) -> (DVector<f64>, Vec<BTreeMap<String, f64>>) {
    let mut q = DVector::zeros(sys.dof());
    let mut named = Vec::new();
    for (e, raw) in entries {
        let r = sys
            .robots
            .iter()
            .position(|r| r.name == e.opts.robot_name)
            .unwrap();
        let mut m = BTreeMap::new();
        for (k, v) in &e.opts.lock {
            let j = raw.joints.iter().find(|j| &j.name == k).unwrap();
            let si = if j.joint_type == urdf_rs::JointType::Prismatic {
                *v
            } else {
                v.to_radians()
            };
            m.insert(k.clone(), si);
        }
        for j in sys.robot_range(r) {
            let name = sys.joints[j].name.split_once('/').unwrap().1;
            let joint = raw.joints.iter().find(|x| x.name == name).unwrap();
            let v = match joint.joint_type {
                urdf_rs::JointType::Continuous => {
                    rng.range(-std::f64::consts::PI, std::f64::consts::PI)
                }
                _ => rng.range(joint.limit.lower, joint.limit.upper),
            };
            q[j] = v;
            m.insert(name.to_string(), v);
        }
        named.push(m);
    }
    (q, named)
}

/// A shipped scenario (`urdf_ro`) or, with a folder, a file under validation/
/// (`robots/point_mass_gripper`), with its URDF entries and their raw files.
fn raw_and_entries(scenario: &str) -> (Scenario, Vec<(UrdfEntry, urdf_rs::Robot)>) {
    let path = if scenario.contains('/') {
        root().join(format!("validation/{scenario}.toml"))
    } else {
        root().join(format!("validation/scenarios/{scenario}.toml"))
    };
    let sc = Scenario::from_file(&path, &[]).unwrap();
    let entries = urdf_entries(&path)
        .into_iter()
        .map(|e| {
            let raw = urdf_rs::read_file(&e.file).unwrap();
            (e, raw)
        })
        .collect();
    (sc, entries)
}

// ---------------------------------------------------------------------------------------------
// The same robot written twice
// ---------------------------------------------------------------------------------------------

/// The paper's robot 1 (ro.toml) as a URDF written from its own body towards the grasp: every
/// joint runs the other way and has axis -z, each link frame sits on the joint nearer the base
/// (so a link's centre of mass is 1 m behind it), and the massless link `grasp` is the frame
/// ro.toml's joint 1 has on the object.
const PAPER_ROBOT1_URDF: &str = r#"<?xml version="1.0"?>
<robot name="paper_robot1">
  <link name="body">
    <inertial><origin xyz="1 0 0"/><mass value="1000"/>
      <inertia ixx="33.33" ixy="0" ixz="0" iyy="333.3" iyz="0" izz="333.3"/></inertial>
    <visual><origin xyz="1 0 0"/><geometry><box size="2 1 1"/></geometry></visual>
  </link>
  <joint name="joint3" type="continuous"><parent link="body"/><child link="link2"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 -1"/></joint>
  <link name="link2">
    <inertial><origin xyz="-1 0 0"/><mass value="100"/>
      <inertia ixx="3.333" ixy="0" ixz="0" iyy="33.33" iyz="0" izz="33.33"/></inertial>
    <visual><origin xyz="-1 0 0"/><geometry><box size="2 0.2 0.2"/></geometry></visual>
  </link>
  <joint name="joint2" type="continuous"><parent link="link2"/><child link="link1"/>
    <origin xyz="-2 0 0"/><axis xyz="0 0 -1"/></joint>
  <link name="link1">
    <inertial><origin xyz="-1 0 0"/><mass value="100"/>
      <inertia ixx="3.333" ixy="0" ixz="0" iyy="33.33" iyz="0" izz="33.33"/></inertial>
    <visual><origin xyz="-1 0 0"/><geometry><box size="2 0.2 0.2"/></geometry></visual>
  </link>
  <joint name="joint1" type="continuous"><parent link="link1"/><child link="grasp"/>
    <origin xyz="-2 0 0"/><axis xyz="0 0 -1"/></joint>
  <link name="grasp"/>
</robot>
"#;

/// ro.toml with its robot 1 replaced by the URDF one (same name, grasp pose, angles).
fn ro_from_urdf(dir: &Path) -> Scenario {
    std::fs::write(dir.join("paper_robot1.urdf"), PAPER_ROBOT1_URDF).unwrap();
    let ro = freefloat::scenario::RO_TOML;
    let start = ro.find("[[robot]]").unwrap();
    let end = ro.find("[task]").unwrap();
    let robot = r#"[[robot]]
name = "robot1"
urdf = "paper_robot1.urdf"
grasp_link = "grasp"
position = [-1.0, 0.0, 0.0]
rpy_deg = [0.0, 0.0, 180.0]
angles_deg = { joint1 = 45.0, joint2 = -90.0, joint3 = 45.0 }

"#;
    let text = format!("{}{robot}{}", &ro[..start], &ro[end..]);
    let path = dir.join("ro_urdf.toml");
    std::fs::write(&path, text).unwrap();
    Scenario::from_file(&path, &[]).unwrap()
}

/// Column of `b` holding joint `name`.
fn column(sys: &System, name: &str) -> usize {
    sys.joints.iter().position(|j| j.name == name).unwrap()
}

#[test]
fn the_paper_robot_from_urdf_gives_ro_jacobian_engine_and_report() {
    let dir = scratch("paper");
    let a = freefloat::scenario::load("ro", &[]).unwrap();
    let b = ro_from_urdf(&dir);
    assert!(b.warnings.is_empty(), "{:?}", b.warnings);
    // Same bodies, same order; the joints in the URDF's order (base -> grasp) and names.
    let names = |s: &System| s.bodies.iter().map(|x| x.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(&a.system), names(&b.system));
    let cols: Vec<&str> = b.system.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(cols, ["robot1/joint3", "robot1/joint2", "robot1/joint1"]);
    assert_eq!(b.initial_written, [45.0, -90.0, 45.0]);
    // The massless grasp link merges into the object without touching a bit of it.
    assert_eq!(a.system.bodies[0], b.system.bodies[0]);
    let perm: Vec<usize> = b
        .system
        .joints
        .iter()
        .map(|j| column(&a.system, &j.name))
        .collect();

    // J* at the initial pose and at random configurations (the same values under the same
    // names): 1e-14, a few ulps of entries of order 1 (the link frames differ, so the sums
    // are not the same floating-point operations).
    let mut rng = Rng::new(21);
    let mut worst: f64 = 0.0;
    let mut ca = Controller::new(&a.system, &a.control, &a.initial);
    let mut cb = Controller::new(&b.system, &b.control, &b.initial);
    for k in 0..20 {
        let mut sa = a.initial.clone();
        if k > 0 {
            sa.q = rng.dvector(3, std::f64::consts::PI);
            sa.root = Isometry3::from_parts(
                Translation3::from(rng.vector3(3.0)),
                UnitQuaternion::from_scaled_axis(rng.vector3(2.0)),
            );
        }
        let mut sb = sa.clone();
        sb.q = DVector::from_fn(3, |c, _| sa.q[perm[c]]);
        let ja = ca.jacobian_at(&sa).unwrap();
        let jb = cb.jacobian_at(&sb).unwrap();
        for (c, &p) in perm.iter().enumerate() {
            worst = worst.max((ja.column(p) - jb.column(c)).amax());
        }
    }
    println!(
        "J*: ro.toml vs the same robot from URDF, worst entry difference {worst:.2e} (bound 1e-14)"
    );
    assert!(worst < 1e-14);

    // The engine models: every body's mass, and its centre of mass and inertia in the world
    // at the initial pose (the body frames differ), as rapier holds them: 1e-12 relative.
    let world = |s: &Scenario, m: &[(f64, Vector3<f64>, Matrix3<f64>)]| {
        let kin = Kinematics::of(&s.system, &s.initial);
        m.iter()
            .zip(&kin.pose)
            .map(|((mass, c, i), x)| {
                let r = x.rotation.to_rotation_matrix();
                (
                    *mass,
                    x * Point3::from(*c),
                    r.matrix() * i * r.matrix().transpose(),
                )
            })
            .collect::<Vec<_>>()
    };
    let mut worst_engine: f64 = 0.0;
    for plant in ["multibody", "impulse"] {
        let props = |s: &Scenario| match plant {
            "multibody" => MultibodyPlant::new(&s.system, &s.initial, &s.plants.engine)
                .unwrap()
                .engine_mass_properties(),
            _ => ImpulsePlant::new(&s.system, &s.initial, &s.plants.engine)
                .unwrap()
                .engine_mass_properties(),
        };
        for ((ma, ca, ia), (mb, cb, ib)) in world(&a, &props(&a)).iter().zip(world(&b, &props(&b)))
        {
            assert_eq!(*ma, mb, "{plant}: mass");
            worst_engine = worst_engine
                .max((ca - cb).norm() / 10.0)
                .max((ia - ib).norm() / ia.norm());
        }
    }
    println!("engine models: worst world centre-of-mass / inertia difference {worst_engine:.2e} (bound 1e-12)");
    assert!(worst_engine < 1e-12);

    // The reports of the whole run on every plant. Figures that are round-off (the analytic
    // plant's momentum, ~1e-12 of the scale) are compared against an absolute floor of 1e-9
    // of their unit; every other figure to 1e-9 relative (the controllers pseudo-invert
    // column-permuted matrices, which differ in the last bits).
    let engines: Vec<_> = registry::engines().collect();
    let report = |s: &Scenario| {
        let job = run_job(s, &engines, Mode::ClosedLoop, |_, _| Ok(())).unwrap();
        Report::of(s, &job, &analyze_job(s, &job))
    };
    let (ra, rb) = (report(&a), report(&b));
    let mut worst_rel: f64 = 0.0;
    let mut count = 0;
    for ((pa, fa), (pb, fb)) in ra.plants.iter().zip(&rb.plants) {
        assert_eq!(pa, pb);
        for ((da, va), (db, vb)) in fa.iter().zip(fb.iter()) {
            assert_eq!(da.name, db.name);
            let d = (va - vb).abs();
            let rel = d / va.abs().max(vb.abs());
            count += 1;
            if d > 1e-9 {
                worst_rel = worst_rel.max(rel);
                assert!(
                    rel < 1e-9,
                    "{pa} {}: ro {va:e}, from URDF {vb:e} (relative {rel:.1e}, bound 1e-9)",
                    da.name
                );
            }
        }
    }
    println!("reports: {count} figures, worst relative difference {worst_rel:.2e} (bound 1e-9, floor 1e-9)");
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------------
// The shipped arms: forward kinematics, mass, invariants
// ---------------------------------------------------------------------------------------------

/// Every link of every URDF robot of `scenario` at `trials` random configurations: raw URDF
/// forward kinematics (its root placed so that the grasp link sits at its grasp pose on the
/// object) against the system's. Returns the worst position and rotation error.
fn fk_check(scenario: &str, seed: u64, trials: usize) -> (f64, f64) {
    let (sc, entries) = raw_and_entries(scenario);
    let sys = &sc.system;
    let imports: Vec<ImportedRobot> = entries.iter().map(|(e, _)| import_entry(e)).collect();
    let mut rng = Rng::new(seed);
    let (mut wp, mut wr) = (0.0f64, 0.0f64);
    for _ in 0..trials {
        let (q, named) = random_urdf_q(sys, &entries, &mut rng);
        let root = Isometry3::from_parts(
            Translation3::from(rng.vector3(5.0)),
            UnitQuaternion::from_scaled_axis(rng.vector3(2.0)),
        );
        let kin = Kinematics::of(sys, &State::new(root, q));
        for (((e, raw), imp), qn) in entries.iter().zip(&imports).zip(&named) {
            let poses = raw_fk(raw, qn);
            let grasp_world = (root * e.grasp).to_homogeneous();
            let base = grasp_world * poses[&e.opts.grasp_link].try_inverse().unwrap();
            assert_eq!(imp.links.len(), raw.links.len(), "every link is placed");
            for (name, place) in &imp.links {
                let x = if place.body == 0 {
                    kin.pose[0] * e.grasp * place.pose
                } else {
                    let b = sys.body_index(&imp.bodies[place.body].name).unwrap();
                    kin.pose[b] * place.pose
                };
                let (ep, er) = pose_error(&(base * poses[name]), &x.to_homogeneous());
                assert!(
                    ep < 1e-12 && er < 1e-12,
                    "{scenario}: link {name} off by {ep:.2e} m, {er:.2e} rad (bound 1e-12)"
                );
                wp = wp.max(ep);
                wr = wr.max(er);
            }
        }
    }
    (wp, wr)
}

/// Tolerance 1e-12 m and rad: both sides compose at most ~20 rigid transforms of lengths up to
/// 16 m (rounding ~1e-15 each), so a convention error (a sign, an rpy order, a frame on the
/// wrong side) shows as millimetres or degrees, far above it.
#[test]
fn urdf_forward_kinematics_equals_the_rerooted_chain_on_the_shipped_arms() {
    for (scenario, seed) in [
        ("urdf_ro", 31),
        ("urdf_ror", 32),
        // The shipped robots of validation/robots: point masses and a rod on fixed joints,
        // tilted axes; a massless world and a 5 g base on a bus.
        ("robots/point_mass_gripper", 33),
        ("robots/placeholder_base_arm", 34),
    ] {
        let (p, r) = fk_check(scenario, seed, 40);
        println!(
            "{scenario}: every URDF link, 40 random configurations: worst {p:.2e} m, {r:.2e} rad \
             (bound 1e-12)"
        );
    }
}

/// Grasped elsewhere (a solar wing merged into the servicer, mid-chain at the forearm, the
/// base itself) and with locked joints: the raw URDF's link poses still hold.
#[test]
fn rerooting_anywhere_and_locking_keep_every_link_in_place() {
    let robots = root().join("validation/robots");
    // (file, grasp link, locked joints and their values)
    type Case<'a> = (&'a str, &'a str, &'a [(&'a str, f64)]);
    let cases: [Case; 5] = [
        ("arm7.urdf", "solar_array_py", &[]),
        ("arm6.urdf", "forearm", &[]),
        ("arm6.urdf", "chaser_bus", &[]),
        ("arm6.urdf", "base_link", &[]),
        (
            "arm6.urdf",
            "tool0",
            &[
                ("wrist_roll", 30.0),
                ("finger_left_joint", 0.02),
                ("elbow_pitch", -45.0),
            ],
        ),
    ];
    let mut rng = Rng::new(33);
    for (file, grasp, lock) in cases {
        let path = robots.join(file);
        let raw = urdf_rs::read_file(&path).unwrap();
        let mut opts = ImportOptions::new("r", grasp);
        opts.lock = lock.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        let imp = urdf::import(&std::fs::read_to_string(&path).unwrap(), &path, &opts).unwrap();
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            let mut qn: BTreeMap<String, f64> = BTreeMap::new();
            for (k, v) in lock {
                let prismatic = k.starts_with("finger");
                qn.insert(k.to_string(), if prismatic { *v } else { v.to_radians() });
            }
            let q: Vec<f64> = imp
                .joint_order
                .iter()
                .map(|n| {
                    let j = raw.joints.iter().find(|j| &j.name == n).unwrap();
                    let v = match j.joint_type {
                        urdf_rs::JointType::Continuous => rng.range(-3.0, 3.0),
                        _ => rng.range(j.limit.lower, j.limit.upper),
                    };
                    qn.insert(n.clone(), v);
                    v
                })
                .collect();
            let poses = raw_fk(&raw, &qn);
            // The import alone, body 0 where the raw URDF puts the grasp link.
            let body0 = matrix_isometry(&poses[grasp]) * imp.links[grasp].pose.inverse();
            let mut pose = vec![None; imp.bodies.len()];
            pose[0] = Some(body0);
            while pose.iter().any(|p| p.is_none()) {
                for (j, joint) in imp.joints.iter().enumerate() {
                    if let (Some(p), None) = (pose[joint.parent], pose[joint.child]) {
                        pose[joint.child] = Some(
                            p * joint.parent_frame
                                * joint.kind.motion(&joint.axis, q[j])
                                * joint.child_frame.inverse(),
                        );
                    }
                }
            }
            for (name, place) in &imp.links {
                let x = pose[place.body].unwrap() * place.pose;
                let (ep, er) = pose_error(&poses[name], &x.to_homogeneous());
                worst = worst.max(ep).max(er);
            }
        }
        println!("{file} grasped at {grasp}, locked {lock:?}: worst link error {worst:.2e} (bound 1e-12)");
        assert!(worst < 1e-12);
    }
}

/// Mass, first moment and inertia about the world origin of parts given as (mass, centre of
/// mass, inertia about it in world axes): `sum m`, `sum m c`, `sum (I + m (|c|^2 E - c c^T))`.
/// Written here, apart from the importer's `combine` (which shifts to the common centre of mass
/// instead), so that the merge is checked against an oracle of its own.
fn about_origin(parts: &[(f64, Vector3<f64>, Matrix3<f64>)]) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let mut total = (0.0, Vector3::zeros(), Matrix3::zeros());
    for (m, c, i) in parts {
        total.0 += m;
        total.1 += c * *m;
        total.2 += i + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * *m;
    }
    total
}

/// Merging and re-rooting conserve mass properties: the object plus every raw URDF link
/// (inertial frames placed by the raw forward kinematics) against the system's bodies, at
/// random configurations, both summed about the world origin by [`about_origin`]. Bounds: mass
/// 1e-12 relative, first moment 1e-10 of `M` \[m\], inertia 1e-10 of its norm (sums over ~20
/// parts of tensors up to 1e5 kg m^2, levers up to 20 m). A merge that left out the
/// parallel-axis term of a merged link, or turned its tensor the wrong way, is off by its
/// `m d^2` (1e-2 and more of the norm).
#[test]
fn merging_conserves_the_mass_properties_of_the_shipped_arms() {
    // With validation/robots/point_mass_gripper.urdf: Baxter-style 0.1 g point-mass gripper
    // links, a 50 g point-mass camera and a thin rod turned off every axis, all on fixed
    // joints, merged into the bodies they join (issue 21 item 2).
    for scenario in ["urdf_ro", "urdf_ror", "robots/point_mass_gripper"] {
        let (sc, entries) = raw_and_entries(scenario);
        let sys = &sc.system;
        // The object as written (its centre of mass at its origin in these scenarios).
        let (object_mass, object_inertia) = {
            let t: toml::Table = toml::from_str(&sc.source).unwrap();
            let o = &t["object"];
            assert_eq!(o["com"].as_array().unwrap().len(), 3);
            let i = |k: &str| o["inertia"][k].as_float().unwrap();
            (
                o["mass"].as_float().unwrap(),
                Matrix3::from_diagonal(&Vector3::new(i("ixx"), i("iyy"), i("izz"))),
            )
        };
        let mut rng = Rng::new(41);
        let mut worst = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..10 {
            let (q, named) = random_urdf_q(sys, &entries, &mut rng);
            let root = Isometry3::from_parts(
                Translation3::from(rng.vector3(3.0)),
                UnitQuaternion::from_scaled_axis(rng.vector3(2.0)),
            );
            let kin = Kinematics::of(sys, &State::new(root, q));
            // Raw parts: the object as written and every URDF link.
            let r0 = root.rotation.to_rotation_matrix();
            let mut parts: Vec<(f64, Vector3<f64>, Matrix3<f64>)> = vec![(
                object_mass,
                root.translation.vector,
                r0.matrix() * object_inertia * r0.matrix().transpose(),
            )];
            for ((e, raw), qn) in entries.iter().zip(&named) {
                let poses = raw_fk(raw, qn);
                let base = (root * e.grasp).to_homogeneous()
                    * poses[&e.opts.grasp_link].try_inverse().unwrap();
                for l in raw.links.iter().filter(|l| l.inertial.mass.value > 0.0) {
                    let x = base * poses[&l.name] * origin_matrix(&l.inertial.origin);
                    let r: Matrix3<f64> = x.fixed_view::<3, 3>(0, 0).into();
                    let i = urdf::inertia_matrix(&l.inertial.inertia);
                    parts.push((
                        l.inertial.mass.value,
                        x.fixed_view::<3, 1>(0, 3).into(),
                        r * i * r.transpose(),
                    ));
                }
            }
            let a = about_origin(&parts);
            let model: Vec<_> = sys
                .bodies
                .iter()
                .enumerate()
                .map(|(i, b)| (b.mass, kin.com[i], kin.inertia[i]))
                .collect();
            let b = about_origin(&model);
            let dm = (a.0 - b.0).abs() / a.0;
            let dc = (a.1 - b.1).norm() / a.0;
            let di = (a.2 - b.2).norm() / a.2.norm();
            worst = (worst.0.max(dm), worst.1.max(dc), worst.2.max(di));
            assert!(
                dm < 1e-12 && dc < 1e-10 && di < 1e-10,
                "{dm:e} {dc:e} {di:e}"
            );
        }
        println!(
            "{scenario}: total mass {:.2} kg; raw links vs model: mass {:.1e}, first moment \
             {:.1e} m, inertia about the origin {:.1e} (bounds 1e-12, 1e-10 m, 1e-10)",
            sys.total_mass(),
            worst.0,
            worst.1,
            worst.2
        );
    }
}

/// The momentum identity (bound 1e-12 of the momentum scale, as in `invariants`) and root
/// invariance against the conventional GJM rooted at each robot's own base (1e-10) on random
/// configurations of the shipped URDF arms.
#[test]
fn momentum_identity_and_root_invariance_hold_on_the_shipped_arms() {
    let mut rng = Rng::new(51);
    let (mut worst_m, mut worst_r) = (0.0f64, 0.0f64);
    for scenario in ["urdf_ro", "urdf_ror"] {
        let (sc, entries) = raw_and_entries(scenario);
        let sys = &sc.system;
        let mut ws = GjmWorkspace::new(sys);
        for _ in 0..15 {
            let (q, _) = random_urdf_q(sys, &entries, &mut rng);
            let root = Isometry3::from_parts(
                Translation3::from(rng.vector3(5.0)),
                UnitQuaternion::from_scaled_axis(rng.vector3(2.0)),
            );
            let state = State::new(root, q);
            let kin = Kinematics::of(sys, &state);
            let map = object_map(sys, &kin, &mut ws).unwrap();
            let qdot = rng.dvector(sys.dof(), 0.1);
            let rel = crate::support::momentum_residual(sys, &kin, &map, &qdot);
            worst_m = worst_m.max(rel);
            assert!(rel < 1e-12, "{scenario}: momentum residual {rel:.2e}");
            for robot in &sys.robots {
                let conv = conventional_object_map(sys, &state, robot.base).unwrap();
                let err = (&conv - &map).abs().max() / map.abs().max();
                worst_r = worst_r.max(err);
                assert!(
                    err < 1e-10,
                    "{scenario} rooted at {}: {err:.2e}",
                    robot.name
                );
            }
        }
    }
    println!(
        "shipped URDF arms: momentum residual {worst_m:.2e} (bound 1e-12), root invariance \
         {worst_r:.2e} (bound 1e-10)"
    );
}

#[test]
fn shipped_arms_import_as_documented() {
    let sc = shipped("urdf_ror");
    let sys = &sc.system;
    assert!(sc.warnings.is_empty(), "{:?}", sc.warnings);
    let cols: Vec<&str> = sys.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        cols,
        [
            "arm7/shoulder_roll",
            "arm7/shoulder_yaw",
            "arm7/shoulder_pitch",
            "arm7/elbow_pitch",
            "arm7/wrist_pitch",
            "arm7/wrist_yaw",
            "arm7/wrist_roll",
            "arm6/shoulder_yaw",
            "arm6/shoulder_pitch",
            "arm6/elbow_pitch",
            "arm6/wrist_pitch",
            "arm6/wrist_yaw",
            "arm6/wrist_roll",
        ]
    );
    let name = |b: usize| sys.bodies[b].name.as_str();
    assert_eq!(name(sys.robots[0].base), "arm7/servicer_bus");
    // arm6's massless URDF root base_link merged into the bus through its fixed joint.
    assert_eq!(name(sys.robots[1].base), "arm6/chaser_bus");
    assert!(sys.body_index("arm6/base_link").is_none());
    assert!(
        sys.body_index("arm6/finger_left").is_none(),
        "locked fingers merge"
    );
    // The object carries both grasp bodies: arm7's tip LEE and arm6's hand with its locked
    // fingers: 1000 + 243.66 + 17.3 + 2 x 0.6 kg.
    let m0 = sys.bodies[0].mass;
    println!(
        "object body {m0:.2} kg, total {:.2} kg, {} bodies",
        sys.total_mass(),
        sys.bodies.len()
    );
    assert!((m0 - 1262.16).abs() < 1e-9);
    assert!((sys.total_mass() - (1000.0 + 5645.32 + 2690.4)).abs() < 1e-9);
    // arm7's joints on the path are reversed: the first hangs off the object.
    assert_eq!(sys.joints[6].parent, 0, "wrist_roll, nearest the grasp");
    assert_eq!(sys.joints[12].parent, 0, "arm6 wrist_roll");
}

// ---------------------------------------------------------------------------------------------
// Worked examples of the conventions (from the prototype's notes)
// ---------------------------------------------------------------------------------------------

/// base --(revolute z, origin x = 1)--> link1 --(fixed, origin x = 1)--> tool0, grasped at
/// tool0. Body 0 is {link1, tool0} in tool0's frame, so link1 sits at x = -1 in it; the
/// reversed joint has parent body 0, child the base, `parent_frame` = T(-1, 0, 0) (link1 in
/// body 0), `child_frame` = T(1, 0, 0) (the URDF origin), axis -z. Then
/// `X_base = X_tool0 T(-1,0,0) Rz(-q) T(-1,0,0)`, the inverse of the URDF's
/// `X_tool0 = X_base T(1,0,0) Rz(q) T(1,0,0)`: same q, same sign.
#[test]
fn worked_example_reversed_joint_keeps_sign_and_zero() {
    let text = r#"<robot name="ex">
        <link name="base"><inertial><mass value="10"/>
            <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
        <link name="link1"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
            <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
        <link name="tool0"/>
        <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
            <origin xyz="1 0 0"/><axis xyz="0 0 1"/>
            <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
        <joint name="fix" type="fixed"><parent link="link1"/><child link="tool0"/>
            <origin xyz="1 0 0"/></joint>
    </robot>"#;
    let imp = urdf::import(text, "ex.urdf".as_ref(), &ImportOptions::new("ex", "tool0")).unwrap();
    assert_eq!(imp.bodies.len(), 2);
    assert_eq!(imp.bodies[0].name, "ex/tool0");
    assert_eq!(imp.bodies[1].name, "ex/base");
    assert!((imp.bodies[0].com - Vector3::new(-0.5, 0.0, 0.0)).norm() < 1e-15);
    let j = &imp.joints[0];
    assert_eq!((j.parent, j.child), (0, 1));
    let t = |x: f64| Isometry3::translation(x, 0.0, 0.0);
    assert!((j.parent_frame.to_homogeneous() - t(-1.0).to_homogeneous()).norm() < 1e-15);
    assert!((j.child_frame.to_homogeneous() - t(1.0).to_homogeneous()).norm() < 1e-15);
    assert_eq!(j.axis.into_inner(), Vector3::new(0.0, 0.0, -1.0));
    let q = 0.7;
    let rz = |a: f64| Isometry3::rotation(Vector3::z() * a);
    let x_base = j.parent_frame * j.kind.motion(&j.axis, q) * j.child_frame.inverse();
    let want = (t(1.0) * rz(q) * t(1.0)).inverse();
    let (ep, er) = pose_error(&x_base.to_homogeneous(), &want.to_homogeneous());
    println!("worked example: base pose error {ep:.2e} m, {er:.2e} rad (bound 1e-15)");
    assert!(ep < 1e-15 && er < 1e-15);
}

/// Two links of 2 kg, 1 m apart, joined by a fixed joint turned 90 deg about z; link b's
/// tensor diag(1, 2, 3) written in a frame turned by `<inertial rpy>`. Parallel axes: each sits
/// 0.5 m from the common centre of mass, adding 2 kg x 0.25 m^2 about y and z.
#[test]
fn fixed_joints_merge_by_the_parallel_axis_theorem_with_rotated_tensors() {
    let text = r#"<robot name="m">
        <link name="a"><inertial><mass value="2"/>
            <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
        <link name="b"><inertial><mass value="2"/>
            <inertia ixx="1" ixy="0" ixz="0" iyy="2" iyz="0" izz="3"/></inertial></link>
        <joint name="ab" type="fixed"><parent link="a"/><child link="b"/>
            <origin xyz="1 0 0" rpy="0 0 1.5707963267948966"/></joint>
    </robot>"#;
    let imp = urdf::import(text, "m.urdf".as_ref(), &ImportOptions::new("m", "a")).unwrap();
    let body = &imp.bodies[0];
    // b's diag(1, 2, 3) is diag(2, 1, 3) in a's axes; + parallel axes (0, 0.5, 0.5) x 2.
    let want = Matrix3::from_diagonal(&Vector3::new(3.0, 3.0, 5.0));
    let err = (body.inertia - want).norm();
    println!("parallel-axis merge: inertia error {err:.1e} (bound 1e-14)");
    assert_eq!(body.mass, 4.0);
    assert!((body.com - Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
    assert!(err < 1e-14);
    // <inertial rpy> turns the frame the tensor is written in: R I R^T, R = Rz Ry Rx.
    let i0 = Matrix3::new(1.0, 0.1, 0.0, 0.1, 2.0, 0.0, 0.0, 0.0, 2.5);
    for rpy in [[0.0, 0.0, std::f64::consts::FRAC_PI_2], [0.3, -0.7, 2.1]] {
        let text = format!(
            r#"<robot name="r"><link name="a"><inertial><origin xyz="0.1 0.2 0.3" rpy="{} {} {}"/>
               <mass value="1"/><inertia ixx="1" ixy="0.1" ixz="0" iyy="2" iyz="0" izz="2.5"/>
               </inertial></link></robot>"#,
            rpy[0], rpy[1], rpy[2]
        );
        let b = &urdf::import(&text, "r.urdf".as_ref(), &ImportOptions::new("r", "a"))
            .unwrap()
            .bodies[0];
        let r = rpy_matrix(rpy);
        let err = (b.inertia - r * i0 * r.transpose()).norm();
        println!("inertial rpy {rpy:?}: tensor error {err:.1e} (bound 1e-14)");
        assert!(err < 1e-14);
    }
}

// ---------------------------------------------------------------------------------------------
// Errors: in process and at the process boundary
// ---------------------------------------------------------------------------------------------

fn link(name: &str) -> String {
    format!(
        r#"<link name="{name}"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>
           <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>"#
    )
}

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
           <origin xyz="0 0 0.5"/><axis xyz="0 0 1"/>
           <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
    )
}

fn robot(parts: &[String]) -> String {
    format!(r#"<robot name="t">{}</robot>"#, parts.concat())
}

/// a --j1 (revolute)--> b --j2 (prismatic)--> c
fn chain() -> Vec<String> {
    vec![
        link("a"),
        link("b"),
        link("c"),
        joint("j1", "revolute", "a", "b"),
        joint("j2", "prismatic", "b", "c"),
    ]
}

/// A scenario in `dir` whose one robot is the URDF `urdf_text` (file `robot.urdf`), grasped
/// at `c`, with `extra` TOML lines in its `[[robot]]` table.
fn urdf_scenario(dir: &Path, urdf_text: &str, extra: &str) -> PathBuf {
    std::fs::write(dir.join("robot.urdf"), urdf_text).unwrap();
    let path = dir.join("scenario.toml");
    let text = format!(
        r#"name = "urdf_case"
[object]
mass = 1000.0
inertia = {{ ixx = 33.33, iyy = 333.3, izz = 333.3 }}
size = [2.0, 0.6, 0.3]
[[robot]]
name = "r"
urdf = "robot.urdf"
grasp_link = "c"
position = [-1.0, 0.0, 0.0]
rpy_deg = [0.0, 0.0, 180.0]
{extra}
[task]
planar = false
[controller]
gain = [-0.3]
"#
    );
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_valid_chain_loads_with_its_coordinates_in_urdf_order() {
    let dir = scratch("valid");
    let path = urdf_scenario(
        &dir,
        &robot(&chain()),
        "angles_deg = { j1 = 20.0, j2 = 0.1 }",
    );
    let sc = Scenario::from_file(&path, &[]).unwrap();
    let cols: Vec<&str> = sc.system.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(cols, ["r/j1", "r/j2"]);
    assert_eq!(sc.initial_written, [20.0, 0.1]);
    assert_eq!(sc.initial.q.as_slice(), [20f64.to_radians(), 0.1]);
    assert!(sc.warnings.is_empty(), "{:?}", sc.warnings);
    // --set acts on a URDF robot's TOML fields like on any other.
    let set = |s: &[&str]| {
        let s: Vec<String> = s.iter().map(|x| x.to_string()).collect();
        Scenario::from_file(&path, &s)
    };
    let sc = set(&["robot[0].angles_deg.j1=-35.0"]).unwrap();
    assert_eq!(sc.initial_written, [-35.0, 0.1]);
    let sc = set(&["robot[0].lock.j2=0.2", "robot[0].angles_deg.j2=0.0"]);
    let e = sc
        .expect_err("j2 both locked and given an angle")
        .to_string();
    assert!(
        e.contains("robot[0].angles_deg") && e.contains("also locked"),
        "{e}"
    );
    let toml = std::fs::read_to_string(&path)
        .unwrap()
        .replace("angles_deg = { j1 = 20.0, j2 = 0.1 }", "");
    std::fs::write(&path, toml).unwrap();
    let sc = set(&["robot[0].lock.j2=0.2"]).unwrap();
    assert_eq!(sc.system.dof(), 1, "a locked joint owns no coordinate");
    std::fs::remove_dir_all(&dir).ok();
}

/// A link with `<mass value="0">` and a non-zero `<inertia>` (pybullet's fixed-base
/// convention; frames such as Franka's `panda_link8` carry such placeholders) is read as a
/// massless link, with a warning naming the file and the link: the model, and so J*, is bit for
/// bit the one with the tensor written as zero, on a fixed joint (merged) and on a moving one.
#[test]
fn a_massless_link_with_a_placeholder_inertia_is_read_as_massless_with_a_warning() {
    let dir = scratch("placeholder");
    let placeholder = |name: &str, izz: &str| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0 0 0.1"/><mass value="0.0"/>
               <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="{izz}"/></inertial></link>"#
        )
    };
    let zero = |name: &str| {
        format!(
            r#"<link name="{name}"><inertial><origin xyz="0 0 0.1"/><mass value="0.0"/>
               <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>"#
        )
    };
    // a (massless, the free end) --j1 (revolute)--> b --j2 (prismatic)--> c --f (fixed)--> tip
    // (massless, merged into c, the grasp link's body).
    let build = |a: String, tip: String| {
        let mut parts = chain();
        parts[0] = a;
        parts.push(tip);
        parts.push(joint("f", "fixed", "c", "tip"));
        robot(&parts)
    };
    let with = urdf_scenario(
        &dir,
        &build(placeholder("a", "0.2"), placeholder("tip", "0.1")),
        "",
    );
    let sc = Scenario::from_file(&with, &[]).unwrap();
    let text = sc.warnings.join("\n");
    println!("{text}");
    for l in ["a", "tip"] {
        assert!(
            text.contains(&format!(
                "link '{l}': <mass> is 0 but <inertia> is not zero"
            )),
            "{text}"
        );
    }
    assert!(
        text.contains("robot.urdf"),
        "the warning names the file: {text}"
    );
    let dir0 = scratch("placeholder-zero");
    let without = urdf_scenario(&dir0, &build(zero("a"), zero("tip")), "");
    let sc0 = Scenario::from_file(&without, &[]).unwrap();
    assert_eq!(sc.system.bodies.len(), sc0.system.bodies.len());
    for (b, b0) in sc.system.bodies.iter().zip(&sc0.system.bodies) {
        assert_eq!(
            (b.mass, b.com, b.inertia),
            (b0.mass, b0.com, b0.inertia),
            "{}",
            b.name
        );
    }
    let j = |sc: &Scenario| {
        let mut c = freefloat::control::Controller::new(&sc.system, &sc.control, &sc.initial);
        c.jacobian_at(&sc.initial).unwrap()
    };
    assert_eq!(j(&sc), j(&sc0), "J* with and without the placeholders");
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_dir_all(&dir0).ok();
}

/// One bad input: its name, URDF text, extra TOML for its `[[robot]]`, and what the error must
/// say: the scenario field, the URDF element and fragments of the rule.
struct ErrorCase {
    case: &'static str,
    text: String,
    extra: &'static str,
    field: &'static str,
    element: &'static str,
    rule: Vec<&'static str>,
}

fn error_cases() -> Vec<ErrorCase> {
    let mut floating = chain();
    floating.push(link("d"));
    floating.push(joint("free", "floating", "c", "d"));
    let mut planar = chain();
    planar.push(link("d"));
    planar.push(joint("slide", "planar", "c", "d"));
    let mut looped = chain();
    looped.push(joint("j3", "revolute", "c", "a"));
    let mut bad_inertia = chain();
    bad_inertia[1] = r#"<link name="b"><inertial><mass value="1"/>
        <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.3"/></inertial></link>"#
        .to_string();
    vec![
        ErrorCase {
            case: "parse",
            text: "<robot name=\"t\"><link name=\"a\">".to_string(),
            extra: "",
            field: "robot[0].urdf",
            element: "document",
            rule: vec!["not a valid URDF document"],
        },
        ErrorCase {
            case: "grasp",
            text: robot(&chain()),
            extra: "",
            field: "robot[0].grasp_link",
            element: "link 'tool9'",
            rule: vec!["not a link of the file", "links: a, b, c"],
        },
        ErrorCase {
            case: "loop",
            text: robot(&looped),
            extra: "",
            field: "robot[0].urdf",
            element: "link 'a'",
            rule: vec!["loop of joints", "->", "closed chains are not supported"],
        },
        ErrorCase {
            case: "inertia",
            text: robot(&bad_inertia),
            extra: "",
            field: "robot[0].urdf",
            element: "link 'b'",
            rule: vec!["triangle inequality"],
        },
        ErrorCase {
            case: "floating",
            text: robot(&floating),
            extra: "",
            field: "robot[0].urdf",
            element: "joint 'free'",
            rule: vec!["type floating is not supported"],
        },
        ErrorCase {
            case: "planar",
            text: robot(&planar),
            extra: "",
            field: "robot[0].urdf",
            element: "joint 'slide'",
            rule: vec!["type planar is not supported"],
        },
        ErrorCase {
            case: "angles",
            text: robot(&chain()),
            extra: "angles_deg = { elbow = 10.0 }",
            field: "robot[0].angles_deg",
            element: "joint 'elbow'",
            rule: vec!["names no joint of the URDF"],
        },
        ErrorCase {
            case: "lock",
            text: robot(&chain()),
            extra: "lock = { wrist = 10.0 }",
            field: "robot[0].lock",
            element: "joint 'wrist'",
            rule: vec!["names no joint of the URDF"],
        },
    ]
}

#[test]
fn every_urdf_error_names_the_scenario_field_file_element_and_rule() {
    for ErrorCase {
        case,
        text,
        extra,
        field,
        element,
        rule,
    } in error_cases()
    {
        let dir = scratch(&format!("err-{case}"));
        let path = urdf_scenario(&dir, &text, extra);
        if case == "grasp" {
            let t = std::fs::read_to_string(&path)
                .unwrap()
                .replace("grasp_link = \"c\"", "grasp_link = \"tool9\"");
            std::fs::write(&path, t).unwrap();
        }
        let e = Scenario::from_file(&path, &[]).expect_err(case);
        let msg = e.to_string();
        println!("{case}: {msg}");
        let ScenarioError::Urdf {
            scenario,
            field: f,
            urdf,
            element: el,
            rule: r,
        } = &e
        else {
            panic!("{case}: not a URDF error: {e:?}")
        };
        assert_eq!(scenario, &path);
        assert_eq!(f, field, "{case}");
        assert_eq!(urdf, &dir.join("robot.urdf"), "{case}");
        assert_eq!(el, element, "{case}");
        for frag in &rule {
            assert!(r.contains(frag), "{case}: rule {r:?} must contain {frag:?}");
        }
        // At the process boundary: exit 1, the same message, nothing written.
        let out = dir.join("out");
        let p = path.to_str().unwrap();
        for args in [
            vec!["jacobian", p],
            vec!["run", p, "--engine", "none", "--out", out.to_str().unwrap()],
        ] {
            let o = freefloat(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{case} {}: {err}", args[0]);
            assert!(err.contains(&msg), "{case} {}: {err}", args[0]);
            assert!(
                o.stdout.is_empty(),
                "{case} {}: stdout must stay empty",
                args[0]
            );
        }
        assert!(
            !out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(),
            "{case}: nothing may be written"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn scenario_level_urdf_mistakes() {
    let dir = scratch("fields");
    let path = urdf_scenario(&dir, &robot(&chain()), "");
    let text = std::fs::read_to_string(&path).unwrap();
    let cases = [
        (
            text.replace("urdf = \"robot.urdf\"", "urdf = \"missing.urdf\""),
            "robot[0].urdf",
            "cannot be read",
        ),
        (
            text.replace("grasp_link = \"c\"\n", ""),
            "robot[0].grasp_link",
            "needs grasp_link",
        ),
        (
            text.replace("position = [-1.0, 0.0, 0.0]\n", ""),
            "robot[0].position",
            "needs position",
        ),
        (
            text.replace("urdf = \"robot.urdf\"\n", ""),
            "robot[0].grasp_link",
            "only a URDF robot",
        ),
        (
            format!(
                "{text}\n[[robot.link]]\nname = \"x\"\nposition = [0.0, 0.0, 0.0]\nmass = 1.0\n\
                 inertia = {{ ixx = 1.0, iyy = 1.0, izz = 1.0 }}\ncom = [0.0, 0.0, 0.0]\n\
                 size = [1.0, 1.0, 1.0]\n"
            )
            .replace("[task]\nplanar = false\n[controller]\ngain = [-0.3]\n", "")
                + "[task]\nplanar = false\n[controller]\ngain = [-0.3]\n",
            "robot[0].link",
            "takes its links from its file",
        ),
    ];
    for (t, field, rule) in cases {
        std::fs::write(&path, &t).unwrap();
        let e = Scenario::from_file(&path, &[])
            .expect_err(field)
            .to_string();
        println!("{e}");
        assert!(
            e.contains("scenario.toml") && e.contains(field) && e.contains(rule),
            "{e}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------------
// A massless link on a moving joint
// ---------------------------------------------------------------------------------------------

/// A robot whose URDF root `world` is massless and joined to its bus by a revolute joint: after
/// re-rooting at `tool0` it is a free end that nothing with mass moves with.
const MASSLESS_URDF: &str = r#"<robot name="m">
  <link name="world"/>
  <joint name="world_joint" type="revolute"><parent link="world"/><child link="bus"/>
    <origin xyz="0 0 -0.5"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="bus"><inertial><mass value="500"/>
    <inertia ixx="80" ixy="0" ixz="0" iyy="80" iyz="0" izz="100"/></inertial>
    <visual><geometry><box size="1 1 1"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="bus"/><child link="l1"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="l1"><inertial><origin xyz="0.5 0 0"/><mass value="50"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="4" iyz="0" izz="4"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="50"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="4" iyz="0" izz="4"/></inertial></link>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="tool0"/>
    <origin xyz="1 0 0"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="tool0"/>
</robot>
"#;

fn massless_scenario(dir: &Path, set: &[&str]) -> (PathBuf, Scenario) {
    let text = MASSLESS_URDF.replace("tool0", "c");
    let path = urdf_scenario(
        dir,
        &text,
        "angles_deg = { world_joint = 10.0, j1 = 40.0, j2 = -60.0, j3 = 30.0 }",
    );
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let sc = Scenario::from_file(&path, &set).unwrap();
    (path, sc)
}

/// The massless root on a moving joint: accepted with a warning naming the file and the link;
/// its column of J* is exactly zero (nothing with mass moves with it); the multibody with the
/// kinematic drive takes it (its probed column is zero and the momentum of a run with every
/// joint moving stays at the engine's drift level), and the two rapier forms that cannot
/// represent it refuse it by name.
#[test]
fn a_massless_link_on_a_moving_joint_is_a_warning_and_a_zero_column() {
    let dir = scratch("massless");
    let (path, sc) = massless_scenario(&dir, &[]);
    println!("{:?}", sc.warnings);
    assert_eq!(sc.warnings.len(), 1);
    let w = &sc.warnings[0];
    assert!(
        w.contains("scenario.toml")
            && w.contains("robot.urdf")
            && w.contains("link 'world'")
            && w.contains("column of J* is zero"),
        "{w}"
    );
    let sys = &sc.system;
    let j0 = column(sys, "r/world_joint");
    let jstar = Controller::new(sys, &sc.control, &sc.initial)
        .jacobian_at(&sc.initial)
        .unwrap();
    let col = jstar.column(j0).amax();
    println!("analytic J* column of the massless joint: {col:e} (exactly 0)");
    assert_eq!(col, 0.0);

    // The multibody, kinematic drive: a unit-rate probe of that joint moves the object by
    // nothing beyond round-off (1e-12 of the other columns' response), and a second of every
    // joint moving at 0.1 rad/s keeps momentum and twist where the GJM puts them.
    let mut mb = MultibodyPlant::new(sys, &sc.initial, &sc.plants.engine).unwrap();
    let probe = mb.probe(j0, 1.0, 0.01).unwrap().unwrap();
    let other = mb.probe(column(sys, "r/j1"), 1.0, 0.01).unwrap().unwrap();
    let ratio = probe.twist.to_vector().amax() / other.twist.to_vector().amax();
    println!(
        "multibody probe of the massless joint: object twist {:.2e} (j1's {:.2e}, ratio {ratio:.1e}, bound 1e-12)",
        probe.twist.to_vector().amax(),
        other.twist.to_vector().amax()
    );
    assert!(ratio < 1e-12);
    let qdot = DVector::from_element(sys.dof(), 0.1);
    mb.apply(&qdot).unwrap();
    for _ in 0..100 {
        mb.advance(0.01).unwrap();
    }
    let r = mb.readings();
    let kin = Kinematics::of(sys, &r.state);
    let twists: Vec<Twist> = mb.body_twists();
    let (sl, sa) = momentum_scale(sys, &kin, &twists);
    let rg = system_com(sys, &kin).norm();
    let rel = (r.momentum.linear.norm() / sl).max(r.momentum.angular.norm() / (sa + rg * sl));
    let map = object_map(sys, &kin, &mut GjmWorkspace::new(sys)).unwrap();
    let pred = &map * &r.joint_rates;
    let gjm = (pred - r.object_twist.to_vector()).amax() / r.object_twist.to_vector().amax();
    println!(
        "multibody, 1 s of every joint at 0.1 rad/s: momentum {rel:.1e} of its scale (bound \
         1e-4, the first-order drift at 33 substeps), GJM prediction {gjm:.1e} (bound 1e-4)"
    );
    assert!(rel < 1e-4 && gjm < 1e-4);

    // The impulse joints and the motor-driven multibody refuse it, naming the body.
    let e = ImpulsePlant::new(sys, &sc.initial, &sc.plants.engine)
        .err()
        .expect("impulse refuses");
    println!("{e}");
    assert!(matches!(e, PlantError::Build { .. }) && e.to_string().contains("'r/world'"));
    let (_, motor) = massless_scenario(&dir, &["engine.drive=motor"]);
    let e = MultibodyPlant::new(&motor.system, &motor.initial, &motor.plants.engine)
        .err()
        .expect("motor drive refuses");
    println!("{e}");
    assert!(e.to_string().contains("'r/world_joint'") && e.to_string().contains("'r/world'"));

    // At the process boundary: the warning on stderr, stdout the JSON alone.
    let o = freefloat(&["jacobian", path.to_str().unwrap(), "--json"]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning:") && err.contains("link 'world'"),
        "{err}"
    );
    let v: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("stdout is one JSON object");
    assert_eq!(v["columns"][0], "r/world_joint");
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue (found with the URDF robots): rapier integrates the free root's position as if its
/// linear velocity were that of the root's frame origin, while its dynamics take it as the
/// centre of mass's. A root whose centre of mass is off its origin drifted by
/// `(R(t) - R(0)) c`: 0.17 m of system centre of mass on urdf_ro's 30 deg turn. Now the
/// engine's root frame sits at the centre of mass: the drift is the integrator's again.
#[test]
fn issue_multibody_root_with_off_centre_com_does_not_drift() {
    let sc = freefloat::scenario::load(
        "ro",
        &[
            "object.com=[0.3, 0.1, 0.0]".to_string(),
            "task.hold=0.0".to_string(),
        ],
    )
    .unwrap();
    let engines = [&freefloat::plant::rapier::MULTIBODY];
    let job = run_job(&sc, &engines, Mode::ClosedLoop, |_, _| Ok(())).unwrap();
    let a = analyze_job(&sc, &job);
    let drift = a[1]
        .figures
        .get(freefloat::analysis::FigureId::ComDrift)
        .unwrap();
    // Before: 2 sin(15 deg) |c| = 0.164 m. The engine's own drift at 33 substeps is ~1e-5 m.
    println!("multibody com drift, object centre of mass 0.32 m off its origin: {drift:.2e} m (bound 1e-4; before the fix 0.16)");
    assert!(drift < 1e-4);
}

// ---------------------------------------------------------------------------------------------
// What the user sees: the command line and the log
// ---------------------------------------------------------------------------------------------

#[test]
fn jacobian_columns_and_angles_follow_the_urdf_order() {
    let out = freefloat(&["jacobian", "validation/scenarios/urdf_ro.toml", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cols: Vec<&str> = v["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(
        cols,
        [
            "arm7/shoulder_roll",
            "arm7/shoulder_yaw",
            "arm7/shoulder_pitch",
            "arm7/elbow_pitch",
            "arm7/wrist_pitch",
            "arm7/wrist_yaw",
            "arm7/wrist_roll"
        ],
        "base -> grasp link"
    );
    assert_eq!(
        v["angles_deg"],
        serde_json::json!([0.0, 0.0, 45.0, -50.0, 70.0, -30.0, 0.0])
    );
    // --angles in that order is the same as naming each joint in angles_deg.
    let angles = [10.0, -20.0, 30.0, -40.0, 50.0, -60.0, 70.0];
    let list = angles.map(|a| a.to_string()).join(",");
    let by_order = freefloat(&[
        "jacobian",
        "validation/scenarios/urdf_ro.toml",
        &format!("--angles={list}"),
        "--json",
    ]);
    let mut set = vec!["jacobian", "validation/scenarios/urdf_ro.toml", "--json"];
    let sets: Vec<String> = cols
        .iter()
        .zip(angles)
        .map(|(c, a)| format!("robot[0].angles_deg.{}={a}", c.split_once('/').unwrap().1))
        .collect();
    for s in &sets {
        set.push("--set");
        set.push(s);
    }
    let by_name = freefloat(&set);
    let a: serde_json::Value = serde_json::from_slice(&by_order.stdout).unwrap();
    let b: serde_json::Value = serde_json::from_slice(&by_name.stdout).unwrap();
    assert_eq!(a["angles_deg"], serde_json::json!(angles));
    assert_eq!(
        a["matrix"], b["matrix"],
        "--angles order = URDF names, to the bit"
    );
    assert_ne!(a["matrix"], v["matrix"]);
}

/// Logs of any size read back (issue 21 item 1): the shipped mesh_arm.urdf with 52 MB of meshes
/// (four incompressible 13 MB STL files written here, one per link), run with the
/// analytic plant and both rapier plants, gives a log that the program's own `inspect` and CSV
/// export read back whole. Each mesh is a message of its own (one 13 MB message per chunk at
/// most: the log was one 156 MB chunk, refused as damaged) and is stored once per log, on the
/// reference's scene (it was stored once per plant): the file is the meshes' size plus under
/// 1 MB, and the meshes' bytes come back exact.
#[test]
fn a_log_with_50_mb_of_meshes_stores_them_once_and_reads_back() {
    use foxglove::messages::SceneUpdate;
    use freefloat::output::mcap::{self as log, write_job_log};
    use prost::Message as _;
    let dir = scratch("big_meshes");
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    // Four binary STL files of 260 000 random triangles each (random, so zstd cannot shrink
    // them: the log's size is what it stores).
    let mut rng = Rng::new(21);
    let triangles = 260_000u32;
    let mut meshes = Vec::new();
    for k in 0..4 {
        let mut stl = vec![k as u8; 80];
        stl.extend(triangles.to_le_bytes());
        stl.extend((0..50 * triangles as usize).map(|_| (rng.uniform() * 256.0) as u8));
        std::fs::write(dir.join(format!("meshes/m{k}.stl")), &stl).unwrap();
        meshes.push(stl);
    }
    let mesh_bytes: usize = meshes.iter().map(Vec::len).sum();
    assert!(mesh_bytes > 50_000_000);
    // The shipped mesh-only arm (validation/robots/mesh_arm.urdf), its meshes written above
    // beside a copy of it: one per link, the last on the grasp link `hand`.
    let urdf = std::fs::read_to_string(root().join("validation/robots/mesh_arm.urdf")).unwrap();
    let path = urdf_scenario(&dir, &urdf, "");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("grasp_link = \"c\"", "grasp_link = \"hand\"");
    std::fs::write(&path, text).unwrap();
    // Damped: the three-joint arm cannot track all six task directions.
    let set: Vec<String> = [
        "task.duration=0.05",
        "task.hold=0.0",
        "controller.damping=0.01",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let sc = Scenario::from_file(&path, &set).unwrap();
    assert!(sc.warnings.is_empty(), "{:?}", sc.warnings);
    let engines = [
        &freefloat::plant::rapier::MULTIBODY,
        &freefloat::plant::rapier::IMPULSE,
    ];
    let job = run_job(&sc, &engines, Mode::ClosedLoop, |_, _| Ok(())).unwrap();
    let analyses = analyze_job(&sc, &job);
    let meta = support::log_meta(&sc, Default::default());
    let out = dir.join("big.mcap");
    let report = Report::of(&sc, &job, &analyses).to_json().to_string();
    write_job_log(
        &out,
        &sc.system,
        &job.trajectories,
        &analyses,
        &meta,
        &report,
        || false,
    )
    .unwrap();

    // The program's own reader takes it whole.
    let ins = log::inspect(&out).expect("inspect reads the log it wrote");
    assert!(ins.truncation.is_none() && ins.has_summary);
    let size = ins.size as usize;
    println!("log: {size} bytes for {mesh_bytes} bytes of meshes");
    assert!(
        size > mesh_bytes && size < mesh_bytes + 1_000_000,
        "the meshes are stored once: {size} bytes for {mesh_bytes} of meshes"
    );
    let topics: Vec<&str> = ins.channels.iter().map(|c| c.topic.as_str()).collect();
    assert!(topics.contains(&"/analytic/meshes"), "{topics:?}");
    assert!(!topics.contains(&"/multibody/meshes") && !topics.contains(&"/impulse/meshes"));
    let mut csv = Vec::new();
    let dump = log::dump_csv(&out, "/impulse/state", &mut csv).expect("the CSV export reads it");
    let state = ins.channels.iter().find(|c| c.topic == "/impulse/state");
    assert_eq!(dump.rows as u64, state.unwrap().message_count);
    assert!(dump.rows > 1);
    assert!(dump.truncation.is_none());

    // Each mesh in a message of its own, its bytes exact.
    let buf = std::fs::read(&out).unwrap();
    let mut got = Vec::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/analytic/meshes" {
            let u = SceneUpdate::decode(&m.data[..]).unwrap();
            assert_eq!(u.entities.len(), 1);
            assert_eq!(u.entities[0].models.len(), 1);
            got.push(u.entities[0].models[0].data.to_vec());
        }
    }
    assert_eq!(got.len(), 4, "one message per mesh visual");
    for m in &meshes {
        assert!(got.contains(m), "every mesh comes back byte for byte");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A URDF with a capsule, a mesh beside the file and a `package://` mesh that cannot be
/// resolved: the scenario loads with a warning for the last; the log's scene draws the capsule
/// as one cylinder and two spheres, and `/<source>/meshes` carries the mesh once, embedded
/// (its bytes, `model/stl`), attached to the body's frame.
#[test]
fn urdf_visuals_reach_the_log_capsules_drawn_meshes_embedded_once() {
    use foxglove::messages::SceneUpdate;
    use freefloat::output::mcap::write_job_log;
    use prost::Message as _;
    let dir = scratch("visuals");
    // A one-triangle binary STL.
    let mut stl = vec![0u8; 80];
    stl.extend(1u32.to_le_bytes());
    for v in [
        0.0f32, 0.0, 1.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.3, 0.0,
    ] {
        stl.extend(v.to_le_bytes());
    }
    stl.extend(0u16.to_le_bytes());
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    std::fs::write(dir.join("meshes/plate.stl"), &stl).unwrap();
    let mut parts = chain();
    parts[0] = r#"<link name="a"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>
        <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
        <visual><origin xyz="0 0 0.2"/><geometry><mesh filename="meshes/plate.stl" scale="2 2 2"/></geometry></visual>
        <visual><geometry><mesh filename="package://nowhere_pkg/meshes/x.dae"/></geometry></visual>
        <visual><origin xyz="0 0 0.5"/><geometry><capsule radius="0.05" length="0.4"/></geometry></visual>
        </link>"#
        .to_string();
    let path = urdf_scenario(&dir, &robot(&parts), "");
    let set: Vec<String> = [
        "task.duration=0.05",
        "task.hold=0.0",
        "controller.damping=0.01",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let sc = Scenario::from_file(&path, &set).unwrap();
    println!("{:?}", sc.warnings);
    assert_eq!(sc.warnings.len(), 1);
    assert!(
        sc.warnings[0].contains("package://nowhere_pkg") && sc.warnings[0].contains("link 'a'")
    );
    let a = sc.system.body_index("r/a").unwrap();
    let shapes: Vec<&Shape> = sc.system.bodies[a]
        .visuals
        .iter()
        .map(|v| &v.shape)
        .collect();
    assert!(matches!(shapes[0], Shape::Mesh { .. }));
    assert!(matches!(shapes[1], Shape::Capsule { .. }));
    assert_eq!(shapes.len(), 2, "the unresolved mesh is not drawn");

    let job = run_job(&sc, &[], Mode::ClosedLoop, |_, _| Ok(())).unwrap();
    let analyses = analyze_job(&sc, &job);
    let meta = support::log_meta(&sc, Default::default());
    let log = dir.join("v.mcap");
    write_job_log(
        &log,
        &sc.system,
        &job.trajectories,
        &analyses,
        &meta,
        "{}",
        || false,
    )
    .unwrap();
    let buf = std::fs::read(&log).unwrap();
    let mut meshes = Vec::new();
    let mut scene = None;
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "/analytic/meshes" => meshes.push(SceneUpdate::decode(&m.data[..]).unwrap()),
            "/analytic/scene" if scene.is_none() => {
                scene = Some(SceneUpdate::decode(&m.data[..]).unwrap())
            }
            _ => {}
        }
    }
    assert_eq!(meshes.len(), 1, "the mesh is logged once");
    let e = &meshes[0].entities[0];
    assert_eq!(e.frame_id, "analytic/r/a");
    assert!(e.frame_locked);
    let model = &e.models[0];
    assert_eq!(model.media_type, "model/stl");
    assert_eq!(&model.data[..], &stl[..]);
    let s = model.scale.unwrap();
    assert_eq!([s.x, s.y, s.z], [2.0, 2.0, 2.0]);
    let p = model.pose.unwrap().position.unwrap();
    println!(
        "mesh at {:?} in the body frame, {} bytes",
        [p.x, p.y, p.z],
        model.data.len()
    );
    // Link a is the free end (the URDF root), its frame the body frame: the visual's origin.
    assert!((p.z - 0.2).abs() < 1e-15 && p.x.abs() < 1e-15);
    let scene = scene.unwrap();
    let robot_entity = &scene.entities[0];
    // Object box + link boxes? The chain's links have no visuals but a: one cylinder, two
    // spheres from the capsule, and the object's box.
    assert_eq!(robot_entity.cylinders.len(), 1);
    assert_eq!(robot_entity.spheres.len(), 2);
    assert_eq!(robot_entity.cubes.len(), 1);
    let c = robot_entity.cylinders[0].pose.unwrap().position.unwrap();
    let s0 = robot_entity.spheres[0].pose.unwrap().position.unwrap();
    let gap = ((c.x - s0.x).powi(2) + (c.y - s0.y).powi(2) + (c.z - s0.z).powi(2)).sqrt();
    println!("capsule: cap centre {gap:.6} m from the cylinder's (half its length, 0.2 m)");
    assert!((gap - 0.2).abs() < 1e-12);
    std::fs::remove_dir_all(&dir).ok();
}

/// A `<link>` with the given inertial: origin, mass and the full tensor.
fn inertial_link(name: &str, c: &Vector3<f64>, m: f64, i: &Matrix3<f64>) -> String {
    format!(
        r#"<link name="{name}"><inertial><origin xyz="{} {} {}"/><mass value="{m:e}"/>
           <inertia ixx="{:e}" ixy="{:e}" ixz="{:e}" iyy="{:e}" iyz="{:e}" izz="{:e}"/></inertial></link>"#,
        c.x,
        c.y,
        c.z,
        i[(0, 0)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 1)],
        i[(1, 2)],
        i[(2, 2)]
    )
}

/// Point masses and rods are physical (issue 21 item 2): Baxter's 0.1 g grippers with an
/// all-zero `<inertia>` were refused as "not positive definite". Now a link's tensor need only
/// be positive semi-definite. Checked on a 3-D case: a 0.1 g point mass on a fixed joint under
/// `b` (joint turned by rpy (0.3, 0.2, 0.1)) and a 2 kg thin rod, `diag(0, 0.5, 0.5)`, on a
/// fixed joint under `a` turned by rpy (0.4, -0.3, 0.7) (so its zero axis is no axis of `a`)
/// load, and give exactly the bodies of the same robot with both merged by hand into their
/// parents (the test's own parallel-axis sum, the rod's tensor turned into `a`'s axes): mass,
/// centre of mass and inertia within 1e-12 (round-off of sums of a few terms of order 1). A
/// point mass as a body of its own (on a movable joint) stays refused, since a body must be
/// positive definite, and a tensor with a negative principal moment is refused as before.
#[test]
fn point_masses_and_rods_merge_as_parts_of_a_body() {
    let dir = scratch("psd");
    let e = Matrix3::identity();
    let shift = |m: f64, d: Vector3<f64>| (e * d.norm_squared() - d * d.transpose()) * m;
    // Link b: 1 kg at (0, 0, 0.1), 0.1 E; the point mass at p in b's frame.
    let (mb, cb, ib) = (1.0, Vector3::new(0.0, 0.0, 0.1), e * 0.1);
    let (mg, p) = (1e-4, Vector3::new(0.1, 0.2, 0.3));
    // Link a: the same as b; the rod at t, its frame turned by r, its centre 0.1 along its z.
    let (ma, ca, ia) = (mb, cb, ib);
    let r = Rotation3::from_euler_angles(0.4, -0.3, 0.7);
    let t = Vector3::new(0.2, -0.1, 0.05);
    let (mr, ir) = (2.0, Matrix3::from_diagonal(&Vector3::new(0.0, 0.5, 0.5)));
    let cr = t + r * Vector3::new(0.0, 0.0, 0.1);
    let ir_a = r.matrix() * ir * r.matrix().transpose();
    let merged = |parts: &[(f64, Vector3<f64>, Matrix3<f64>)]| {
        let m: f64 = parts.iter().map(|x| x.0).sum();
        let c = parts.iter().map(|x| x.1 * x.0).sum::<Vector3<f64>>() / m;
        let i = parts
            .iter()
            .map(|(mk, ck, ik)| ik + shift(*mk, ck - c))
            .sum::<Matrix3<f64>>();
        (m, c, i)
    };
    let fixed = |name: &str, parent: &str, child: &str, xyz: Vector3<f64>, rpy: [f64; 3]| {
        format!(
            r#"<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/>
               <origin xyz="{} {} {}" rpy="{} {} {}"/></joint>"#,
            xyz.x, xyz.y, xyz.z, rpy[0], rpy[1], rpy[2]
        )
    };
    let mut with_parts = chain();
    with_parts[0] = inertial_link("a", &ca, ma, &ia);
    with_parts[1] = inertial_link("b", &cb, mb, &ib);
    with_parts.push(inertial_link(
        "grip",
        &Vector3::zeros(),
        mg,
        &Matrix3::zeros(),
    ));
    with_parts.push(fixed("jg", "b", "grip", p, [0.3, 0.2, 0.1]));
    with_parts.push(inertial_link("rod", &Vector3::new(0.0, 0.0, 0.1), mr, &ir));
    with_parts.push(fixed("jr", "a", "rod", t, [0.4, -0.3, 0.7]));
    let (m1, c1, i1) = merged(&[(mb, cb, ib), (mg, p, Matrix3::zeros())]);
    let (m2, c2, i2) = merged(&[(ma, ca, ia), (mr, cr, ir_a)]);
    let mut by_hand = chain();
    by_hand[0] = inertial_link("a", &c2, m2, &i2);
    by_hand[1] = inertial_link("b", &c1, m1, &i1);
    let load = |name: &str, parts: &[String]| {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        let path = urdf_scenario(&d, &robot(parts), "");
        Scenario::from_file(&path, &[])
    };
    let a = load("parts", &with_parts).expect("point masses and rods load");
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    let b = load("by_hand", &by_hand).unwrap();
    assert_eq!(a.system.bodies.len(), b.system.bodies.len());
    let mut worst = 0.0f64;
    for (x, y) in a.system.bodies.iter().zip(&b.system.bodies) {
        assert_eq!(x.name, y.name);
        let d = [
            (x.mass - y.mass).abs() / y.mass,
            (x.com - y.com).norm(),
            (x.inertia - y.inertia).norm() / y.inertia.norm(),
        ];
        worst = d.iter().fold(worst, |w, v| w.max(*v));
        assert!(d.iter().all(|v| *v < 1e-12), "body {}: {d:?}", x.name);
    }
    println!(
        "point mass and rod merged: worst difference from the hand merge {worst:.1e} (bound 1e-12)"
    );

    // A point mass as a body of its own: on a movable joint it is refused, by the model's rule.
    let mut alone = chain();
    alone[1] = inertial_link("b", &cb, mg, &Matrix3::zeros());
    let err = load("alone", &alone).unwrap_err().to_string();
    assert!(err.contains("positive definite"), "{err}");
    // A negative principal moment is not physical, part or body.
    let mut negative = chain();
    negative.push(inertial_link(
        "bad",
        &Vector3::zeros(),
        1.0,
        &Matrix3::from_diagonal(&Vector3::new(-0.01, 0.5, 0.5)),
    ));
    negative.push(fixed("jb", "b", "bad", p, [0.0, 0.0, 0.0]));
    let err = load("negative", &negative).unwrap_err().to_string();
    assert!(
        err.contains("positive semi-definite") && err.contains("link 'bad'"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Mimic joints (issue 21 item 6): a `<mimic>` was ignored with a warning, so coupled fingers
/// moved the same way instead of opposite. An unlocked mimic joint is now refused naming the
/// joint, the joint it follows and the way out (lock it); a locked one loads with no warning
/// (it is rigid), whatever its multiplier.
#[test]
fn mimic_joints_are_refused_unless_locked() {
    let dir = scratch("mimic");
    // The shipped gripper: right_finger_joint follows left_finger_joint with multiplier -1.
    let urdf =
        std::fs::read_to_string(root().join("validation/robots/mimic_fingers.urdf")).unwrap();
    let grasp = |path: &Path| {
        let text = std::fs::read_to_string(path)
            .unwrap()
            .replace("grasp_link = \"c\"", "grasp_link = \"mount\"");
        std::fs::write(path, text).unwrap();
    };
    let path = urdf_scenario(&dir, &urdf, "");
    grasp(&path);
    let err = Scenario::from_file(&path, &[]).unwrap_err().to_string();
    println!("{err}");
    assert!(
        err.contains("joint 'right_finger_joint'")
            && err.contains("<mimic joint=\"left_finger_joint\" multiplier=\"-1\"")
            && err.contains("lock"),
        "{err}"
    );
    let path = urdf_scenario(&dir, &urdf, "lock = { right_finger_joint = -0.01 }");
    grasp(&path);
    let sc = Scenario::from_file(&path, &["controller.damping=0.01".to_string()]).unwrap();
    assert!(sc.warnings.is_empty(), "{:?}", sc.warnings);
    let cols: Vec<&str> = sc.system.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        cols,
        ["r/w1", "r/w2", "r/w3", "r/left_finger_joint"],
        "the locked mimic owns no coordinate"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `placeholder_inertia` (issue 21 item 4): a link with `<mass>` 0 and a non-zero `<inertia>`
/// (here `diag(0.1, 0.2, 0.2)` on a fixed joint under `b`, turned by rpy (0.5, 0.3, -0.2)) is
/// by default read as massless, its tensor dropped with a warning; with `"keep"` its tensor,
/// turned into `b`'s axes, is added to `b`'s, with no parallel-axis term (no mass) and no
/// warning, as Pinocchio reads it: checked to 1e-15 (one rotation and one sum of order-1
/// entries). A kept placeholder that is a body of its own (on a moving joint) is refused:
/// a body with rotational inertia needs mass.
#[test]
fn placeholder_inertia_is_dropped_or_kept_as_asked() {
    let dir = scratch("placeholder");
    let tensor = Matrix3::from_diagonal(&Vector3::new(0.1, 0.2, 0.2));
    let rpy = [0.5, 0.3, -0.2];
    let mut parts = chain();
    parts.push(inertial_link(
        "ph",
        &Vector3::new(0.3, 0.0, 0.0),
        0.0,
        &tensor,
    ));
    parts.push(format!(
        r#"<joint name="jp" type="fixed"><parent link="b"/><child link="ph"/>
           <origin xyz="0.1 0.2 0.3" rpy="{} {} {}"/></joint>"#,
        rpy[0], rpy[1], rpy[2]
    ));
    let b_inertia = |extra: &str| {
        let path = urdf_scenario(&dir, &robot(&parts), extra);
        let sc = Scenario::from_file(&path, &[]).unwrap();
        let b = sc.system.body_index("r/b").unwrap();
        (sc.system.bodies[b].inertia, sc.warnings)
    };
    let (dropped, w) = b_inertia("");
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("link 'ph'") && w[0].contains("placeholder_inertia"));
    assert_eq!(
        dropped,
        Matrix3::identity() * 0.1,
        "b's own tensor, untouched"
    );
    let (kept, w) = b_inertia(r#"placeholder_inertia = "keep""#);
    assert!(w.is_empty(), "{w:?}");
    let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
    let want = Matrix3::identity() * 0.1 + r.matrix() * tensor * r.matrix().transpose();
    let d = (kept - want).norm();
    println!("kept placeholder: |I_b - (I_b0 + R I_p R^T)| = {d:.1e} (bound 1e-15)");
    assert!(d < 1e-15, "{kept} vs {want}");
    // A kept placeholder as a body of its own: on the moving joint j2.
    let mut alone = chain();
    alone[2] = inertial_link("c", &Vector3::zeros(), 0.0, &tensor);
    alone.push(link("d"));
    alone.push(joint("j3", "revolute", "c", "d"));
    let path = urdf_scenario(&dir, &robot(&alone), r#"placeholder_inertia = "keep""#);
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("grasp_link = \"c\"", "grasp_link = \"d\"");
    std::fs::write(&path, text).unwrap();
    let err = Scenario::from_file(&path, &[]).unwrap_err().to_string();
    assert!(
        err.contains("needs mass") && err.contains("link 'c'"),
        "{err}"
    );
    let bad = urdf_scenario(&dir, &robot(&parts), r#"placeholder_inertia = "maybe""#);
    let err = Scenario::from_file(&bad, &[]).unwrap_err().to_string();
    assert!(
        err.contains("placeholder_inertia") && err.contains("maybe"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The default interest point is the object's own centre of mass as written (issue 21 item 8):
/// it was the centre of mass of the object *with* the grasp links merged into it, so a user
/// who wrote `object.com` got another point (J* off by 2e-4 to 2.6e-2 against an independent
/// model of the object's own). `"merged_com"` names the merged one. Checked on a 3-D pose
/// (the object turned about a general axis, the joints away from zero, the written centre of
/// mass off every axis): the default point is `object.com` exactly; the merged one is the
/// model's body-0 centre of mass; and the two tasks' J* relate as rigid-body velocities do,
/// `J_w` equal and `J_v(p) = J_v(c) - [x_p - x_c]x J_w` (1e-12 of |J*|: a few products of order-1
/// entries).
#[test]
fn the_default_interest_point_is_the_object_com_as_written() {
    use freefloat::algorithms::gjm::gjm;
    let dir = scratch("interest_point");
    let path = urdf_scenario(
        &dir,
        &robot(&chain()),
        "angles_deg = { j1 = 25.0, j2 = 0.2 }",
    );
    let com = Vector3::new(0.1, -0.2, 0.05);
    let set = |extra: &[&str]| -> Vec<String> {
        let mut v = vec![
            "object.com=[0.1, -0.2, 0.05]".to_string(),
            "controller.damping=0.01".to_string(),
        ];
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let own = Scenario::from_file(&path, &set(&[])).unwrap();
    let merged = Scenario::from_file(&path, &set(&[r#"task.point="merged_com""#])).unwrap();
    assert_eq!(own.control.task.body, 0);
    assert_eq!(
        own.control.task.point, com,
        "the object's centre of mass as written"
    );
    let c = merged.system.bodies[0].com;
    assert_eq!(merged.control.task.point, c);
    assert!(
        (c - com).norm() > 1e-3,
        "the grasp link moves the merged centre of mass"
    );
    let sys = &own.system;
    let root = Isometry3::from_parts(
        Translation3::new(0.3, -0.4, 0.2),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.5, 0.4)),
    );
    let state = State::new(root, own.initial.q.clone());
    let kin = Kinematics::of(sys, &state);
    let mut ws = GjmWorkspace::new(sys);
    let jp = gjm(sys, &kin, &own.control.task, &mut ws).unwrap();
    let jc = gjm(sys, &kin, &merged.control.task, &mut ws).unwrap();
    let d = own.control.task.world(&kin) - merged.control.task.world(&kin);
    let scale = jc.abs().max();
    let mut worst = 0.0f64;
    for k in 0..sys.dof() {
        let w: Vector3<f64> = jc.fixed_view::<3, 1>(3, k).into();
        let vc: Vector3<f64> = jc.fixed_view::<3, 1>(0, k).into();
        let vp: Vector3<f64> = jp.fixed_view::<3, 1>(0, k).into();
        let wp: Vector3<f64> = jp.fixed_view::<3, 1>(3, k).into();
        worst = worst.max((vp - (vc + w.cross(&d))).norm().max((wp - w).norm()) / scale);
    }
    println!(
        "interest points {:.3e} m apart: J* relation off by {worst:.1e} of |J*| (bound 1e-12)",
        d.norm()
    );
    assert!(worst < 1e-12);
    let bad = Scenario::from_file(&path, &set(&[r#"task.point="centre""#]))
        .unwrap_err()
        .to_string();
    assert!(
        bad.contains("task.point") && bad.contains("unknown point name 'centre'"),
        "{bad}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// One robot grasping the object twice (issue 21 item 7): Baxter holding the object with both
/// grippers, written as two `[[robot]]` entries of one URDF, silently built two Baxters (two
/// torsos, two buses). A two-armed torso grasped at both hands, with grasp poses that put
/// both readings' bases at one pose, is now refused naming both entries, the closed chain and
/// the ways out; the same two entries with the second base 2 m away (two robots of one
/// design, as `ror` has) load.
#[test]
fn one_robot_grasping_twice_is_refused_as_a_closed_chain() {
    let dir = scratch("two_grasps");
    // The shipped two-armed torso: at q = 0 its hands sit at (0, +-1.05, 0.4) m in the torso
    // frame, so left_hand at (-1, 1.05, 0) and right_hand at (-1, -1.05, 0) on the object put
    // both readings' torsos at (-1, 0, -0.4).
    let urdf =
        std::fs::read_to_string(root().join("validation/robots/two_arm_torso.urdf")).unwrap();
    std::fs::write(dir.join("two_arms.urdf"), urdf).unwrap();
    let scenario = |right_z: f64| {
        let path = dir.join(format!("s{right_z}.toml"));
        std::fs::write(
            &path,
            format!(
                r#"name = "two_grasps"
[object]
mass = 1000.0
inertia = {{ ixx = 33.33, iyy = 333.3, izz = 333.3 }}
size = [2.0, 0.6, 0.3]
[[robot]]
name = "left"
urdf = "two_arms.urdf"
grasp_link = "left_hand"
position = [-1.0, 1.05, 0.0]
[[robot]]
name = "right"
urdf = "two_arms.urdf"
grasp_link = "right_hand"
position = [-1.0, -1.05, {right_z}]
[task]
planar = false
[controller]
gain = [-0.3]
damping = 0.01
"#
            ),
        )
        .unwrap();
        Scenario::from_file(&path, &[])
    };
    let err = scenario(0.0).unwrap_err().to_string();
    println!("{err}");
    assert!(
        err.contains("robot[1]")
            && err.contains("robot[0] ('left') and robot[1] ('right') are the same URDF")
            && err.contains("closes a chain through the object")
            && err.contains("Lock one arm"),
        "{err}"
    );
    let two = scenario(2.0).expect("two robots of one design, 2 m apart, load");
    assert_eq!(two.system.robots.len(), 2);
    std::fs::remove_dir_all(&dir).ok();
}
