//! The scenario file as people write it: TOML with degrees, names and comments, read with
//! serde. These raw structs are turned into the model and the settings once, by
//! `build`; nothing downstream reads them.

use crate::control::NullSpace;
use crate::model::JointKind;
use crate::plant::mujoco::{Integrator, MujocoSettings};
use crate::plant::rapier::{EngineSettings, JointDrive};
use nalgebra::Matrix3;
use serde::{Deserialize, Deserializer, Serialize};

/// Exactly three numbers: the TOML reader would otherwise drop extra elements of a fixed-size
/// array without a word (`position = [2, 0, 0, 1]`).
fn three<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    let n = v.len();
    v.try_into()
        .map_err(|_| serde::de::Error::invalid_length(n, &"exactly 3 numbers"))
}

/// [`three`] for an optional field.
fn maybe_three<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 3]>, D::Error> {
    three(d).map(Some)
}
use std::collections::BTreeMap;

/// Inertia about the centre of mass in body axes \[kg m^2\]; products default to zero.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawInertia {
    /// Moment about x.
    pub ixx: f64,
    /// Moment about y.
    pub iyy: f64,
    /// Moment about z.
    pub izz: f64,
    /// Product of inertia xy (tensor entry, not its negative).
    #[serde(default)]
    pub ixy: f64,
    /// Product of inertia xz.
    #[serde(default)]
    pub ixz: f64,
    /// Product of inertia yz.
    #[serde(default)]
    pub iyz: f64,
}

impl RawInertia {
    /// The tensor.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.ixx, self.ixy, self.ixz, self.ixy, self.iyy, self.iyz, self.ixz, self.iyz,
            self.izz,
        )
    }
}

/// The floating object as written in a scenario file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawObject {
    /// Name, default `object`.
    #[serde(default = "default_object_name")]
    pub name: String,
    /// Mass \[kg\].
    pub mass: f64,
    /// Inertia about the centre of mass \[kg m^2\].
    pub inertia: RawInertia,
    /// Centre of mass in the object frame \[m\].
    #[serde(default, deserialize_with = "three")]
    pub com: [f64; 3],
    /// Display box edge lengths \[m\].
    #[serde(deserialize_with = "three")]
    pub size: [f64; 3],
    /// Initial position of the object frame \[m\].
    #[serde(default, deserialize_with = "three")]
    pub position: [f64; 3],
    /// Initial attitude as roll, pitch, yaw \[deg\] (x, then y, then z, about fixed axes).
    #[serde(default, deserialize_with = "three")]
    pub rpy_deg: [f64; 3],
}

fn default_object_name() -> String {
    "object".into()
}

/// One link of a robot, with the joint that attaches it to its parent.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawLink {
    /// Name of the link (its body); unique in the file.
    pub name: String,
    /// Parent body name; default: the previous link of the robot, or the object for the first.
    #[serde(default)]
    pub parent: Option<String>,
    /// `revolute` (default) or `prismatic`.
    #[serde(default = "default_kind")]
    pub joint: JointKind,
    /// Joint frame origin in the parent's frame \[m\].
    #[serde(deserialize_with = "three")]
    pub position: [f64; 3],
    /// Joint frame orientation in the parent's frame, roll-pitch-yaw \[deg\].
    #[serde(default, deserialize_with = "three")]
    pub rpy_deg: [f64; 3],
    /// Joint axis in the joint frame; any non-zero length, normalised on reading.
    #[serde(default = "default_axis", deserialize_with = "three")]
    pub axis: [f64; 3],
    /// Joint frame origin in this link's own frame \[m\]; default: the link frame is the joint
    /// frame.
    #[serde(default, deserialize_with = "three")]
    pub child_position: [f64; 3],
    /// Joint frame orientation in this link's own frame, roll-pitch-yaw \[deg\].
    #[serde(default, deserialize_with = "three")]
    pub child_rpy_deg: [f64; 3],
    /// Initial joint angle \[deg\] (revolute joints).
    #[serde(default)]
    pub angle_deg: Option<f64>,
    /// Initial joint displacement \[m\] (prismatic joints).
    #[serde(default)]
    pub offset: Option<f64>,
    /// Mass \[kg\].
    pub mass: f64,
    /// Inertia about the centre of mass \[kg m^2\].
    pub inertia: RawInertia,
    /// Centre of mass in the link frame \[m\].
    #[serde(deserialize_with = "three")]
    pub com: [f64; 3],
    /// Display box edge lengths \[m\].
    #[serde(deserialize_with = "three")]
    pub size: [f64; 3],
    /// Centre of the display box in the link frame \[m\]; default: the centre of mass.
    #[serde(default, deserialize_with = "maybe_three")]
    pub box_center: Option<[f64; 3]>,
}

impl RawLink {
    /// Every initial-coordinate key a link may be written with, and what this one gives for
    /// each: a joint kind takes its own (`JointKind::coordinate_key`) and no other.
    pub fn coordinates_given(&self) -> [(&'static str, Option<f64>); 2] {
        [("angle_deg", self.angle_deg), ("offset", self.offset)]
    }

    /// The initial coordinate as written under this link's joint kind's own key, if given
    /// (degrees or metres, the kind's user unit).
    pub fn written_coordinate(&self) -> Option<f64> {
        let own = self.joint.coordinate_key();
        self.coordinates_given()
            .into_iter()
            .find(|(key, _)| *key == own)
            .and_then(|(_, v)| v)
    }
}

fn default_kind() -> JointKind {
    JointKind::Revolute
}
fn default_axis() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

/// One robot: a chain (or tree) of links hanging off the object, written link by link
/// (`[[robot.link]]`) or read from a URDF file (`urdf`, with `grasp_link` and its pose).
///
/// A URDF robot (`scenario/urdf.rs` has the conventions): the link `grasp_link` is *rigidly
/// attached* to the object, its frame at `position` / `rpy_deg` in the object frame. Its body
/// (the grasp link and everything fixed to it) merges into the object: masses add, the centre
/// of mass and the inertia combine by the parallel-axis theorem (full tensors rotated into the
/// object frame), its visuals join the object's. The first moving joints on the way to the
/// URDF root hang off the object, their frames composed through the grasp pose; the tree is
/// re-rooted there, so the URDF root (the robot's own base spacecraft) becomes a free end, and
/// every joint keeps the URDF's sign and zero. Bodies are `<robot>/<urdf link>`, joints
/// `<robot>/<urdf joint>`; the robot's coordinates are its moving joints from the URDF root
/// towards the grasp link, then the other moving joints in document order.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawRobot {
    /// Unique robot name; joints are named `<robot>/joint<i>` (links written here) or
    /// `<robot>/<urdf joint name>` (a URDF robot).
    pub name: String,
    /// The robot's own body (its base spacecraft); default: the last link, or for a URDF robot
    /// the body holding the URDF's root link. A URDF robot may name a URDF link here.
    #[serde(default)]
    pub base: Option<String>,
    /// Communication delay \[samples\] of this robot's view of the other robots; default: the
    /// controller's `communication_delay`.
    #[serde(default)]
    pub communication_delay: Option<usize>,
    /// The links, from the object outwards (not with `urdf`).
    #[serde(rename = "link", default, skip_serializing_if = "Vec::is_empty")]
    pub links: Vec<RawLink>,
    /// The URDF file describing the robot, relative to the scenario file's folder or absolute.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<String>,
    /// The URDF link rigidly attached to the object (URDF robots).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp_link: Option<String>,
    /// Where `grasp_link`'s frame sits in the object frame \[m\] (URDF robots).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "maybe_three"
    )]
    pub position: Option<[f64; 3]>,
    /// Orientation of `grasp_link`'s frame in the object frame, roll-pitch-yaw \[deg\]
    /// (`Rz(yaw) Ry(pitch) Rx(roll)`, URDF's convention); default 0 (URDF robots).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "maybe_three"
    )]
    pub rpy_deg: Option<[f64; 3]>,
    /// Initial joint values by URDF joint name, \[deg\] for revolute and continuous joints,
    /// \[m\] for prismatic ones; joints not named start at 0, the URDF's zero (URDF robots).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub angles_deg: BTreeMap<String, f64>,
    /// Movable joints held fixed at a value (\[deg\] or \[m\]), by URDF joint name: they
    /// become fixed joints and own no coordinate (URDF robots).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub lock: BTreeMap<String, f64>,
    /// How a link with `<mass value="0">` and a non-zero `<inertia>` is read: `"drop"` (the
    /// default: massless, its tensor dropped with a warning) or `"keep"` (its tensor added to
    /// the body it merges into, as Pinocchio reads it) (URDF robots).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub placeholder_inertia: Option<super::urdf::PlaceholderInertia>,
    /// `[robot.links.<urdf link>]`: a link's `mass` \[kg\], `com` \[m, link frame\] and
    /// `inertia` (about the centre of mass, link axes) *replacing* the URDF's, before links are
    /// merged, as if the file had been edited (URDF robots; `--set
    /// 'robot[0].links.base_link.mass=500'` works without the table in the file).
    #[serde(rename = "links", default, skip_serializing_if = "BTreeMap::is_empty")]
    pub link_overrides: BTreeMap<String, RawLinkOverride>,
    /// `[robot.bus]`: a spacecraft bus *added* to the body holding the URDF root link (a
    /// fixed-base arm's few-gram `world`/`base_link` becomes the spacecraft), combined by the
    /// parallel-axis theorem; `com` and `inertia` in the root link's frame (URDF robots).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bus: Option<RawBus>,
    /// What the joints' limits (a URDF's `<limit lower upper velocity>`) do in a run:
    /// `"report"` (the default: the report gives the largest excursion past them and the
    /// joint), `"stop"` (the run ends with an error at the first sample past one) or
    /// `"ignore"` (neither).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<super::LimitsPolicy>,
}

/// `[robot.links.<urdf link>]`: replacements for a URDF link's inertial; a field not given
/// keeps the file's value.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawLinkOverride {
    /// Mass \[kg\], >= 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Centre of mass in the link frame \[m\].
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "maybe_three"
    )]
    pub com: Option<[f64; 3]>,
    /// Inertia about the centre of mass in the link frame's axes \[kg m^2\] (the URDF's
    /// `<inertial><origin rpy>` no longer applies).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<RawInertia>,
}

/// `[robot.bus]`: a spacecraft bus added to the body holding the URDF root link.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawBus {
    /// Mass \[kg\], > 0.
    pub mass: f64,
    /// Centre of mass in the URDF root link's frame \[m\]; default its origin.
    #[serde(default, deserialize_with = "three")]
    pub com: [f64; 3],
    /// Inertia about the bus's own centre of mass, in the root link frame's axes \[kg m^2\].
    pub inertia: RawInertia,
}

/// The task (Section 5.2): a rest-to-rest rotation of the task body with its interest point
/// held (or moved by `translation`), along a quintic, then held.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawTask {
    /// Attitude change \[deg\] about `axis`.
    #[serde(default = "default_rotation")]
    pub rotation_deg: f64,
    /// Axis of the attitude change (world frame), normalised on reading.
    #[serde(default = "default_axis", deserialize_with = "three")]
    pub axis: [f64; 3],
    /// Desired displacement of the interest point \[m\] over the same quintic.
    #[serde(default, deserialize_with = "three")]
    pub translation: [f64; 3],
    /// Duration of the quintic \[s\].
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Hold after the quintic \[s\].
    #[serde(default = "default_hold")]
    pub hold: f64,
    /// `true`: task `(x, y, theta_z)` (3 rows); `false`: full 6-D twist.
    #[serde(default = "default_true")]
    pub planar: bool,
    /// Body carrying the interest point and whose attitude is controlled; default the object.
    #[serde(default)]
    pub body: Option<String>,
    /// Interest point in that body's frame: `[x, y, z]` \[m\], or `"merged_com"`, the body's
    /// centre of mass as the model has it (for the object, with the URDF grasp links merged
    /// into it). Default: for the object its own centre of mass as written (`object.com`),
    /// for another body its centre of mass.
    #[serde(default, deserialize_with = "maybe_point")]
    pub point: Option<RawPoint>,
}

/// `task.point`: a point in the task body's frame, or a point named.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum RawPoint {
    /// `[x, y, z]` \[m\].
    At([f64; 3]),
    /// `"merged_com"`: the task body's centre of mass as the model has it.
    MergedCom(MergedCom),
}

/// The name `"merged_com"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum MergedCom {
    /// The only value.
    #[serde(rename = "merged_com")]
    MergedCom,
}

/// [`RawPoint`]: exactly three numbers, or the string `"merged_com"`.
fn maybe_point<'de, D: Deserializer<'de>>(d: D) -> Result<Option<RawPoint>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Either {
        Name(String),
        Numbers(Vec<f64>),
    }
    let expected = "[x, y, z] (three numbers, m) or \"merged_com\"";
    match Either::deserialize(d)
        .map_err(|_| serde::de::Error::custom(format!("expected {expected}")))?
    {
        Either::Name(n) if n == "merged_com" => Ok(Some(RawPoint::MergedCom(MergedCom::MergedCom))),
        Either::Name(n) => Err(serde::de::Error::custom(format!(
            "unknown point name '{n}': expected {expected}"
        ))),
        Either::Numbers(v) => {
            let n = v.len();
            v.try_into()
                .map(|a| Some(RawPoint::At(a)))
                .map_err(|_| serde::de::Error::invalid_length(n, &"exactly 3 numbers"))
        }
    }
}

fn default_rotation() -> f64 {
    30.0
}
fn default_duration() -> f64 {
    10.0
}
fn default_hold() -> f64 {
    5.0
}
fn default_true() -> bool {
    true
}

impl Default for RawTask {
    fn default() -> Self {
        Self {
            rotation_deg: default_rotation(),
            axis: default_axis(),
            translation: [0.0; 3],
            duration: default_duration(),
            hold: default_hold(),
            planar: true,
            body: None,
            point: None,
        }
    }
}

/// The discrete RMRC law's settings (Eqs. 9-11).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawController {
    /// Sampling period T \[s\].
    #[serde(default = "default_period")]
    pub period: f64,
    /// Diagonal of Lambda \[1/s\], one entry per task row (3 planar, 6 spatial), or one value
    /// for all. The paper's -0.3 makes `-Lambda e` a positive feedback on the error.
    #[serde(default = "default_gain")]
    pub gain: Vec<f64>,
    /// Computation delay \[samples\]: the command from the state at k acts during
    /// [k + d, k + d + 1).
    #[serde(default = "default_one")]
    pub computation_delay: usize,
    /// Communication delay \[samples\] of each robot's view of the others (Eqs. 10-11).
    #[serde(default = "default_one")]
    pub communication_delay: usize,
    /// Secondary objective for the null-space term.
    #[serde(default = "default_null")]
    pub null_space: NullSpace,
    /// Gain of the null-space objective \[1/s\].
    #[serde(default)]
    pub null_gain: f64,
    /// Damped-least-squares factor mu (singular values s become s / (s^2 + mu^2)); 0 gives
    /// the plain pseudo-inverse.
    #[serde(default)]
    pub damping: f64,
    /// Without damping, a smallest singular value of J* below this stops the run with an error.
    #[serde(default = "default_min_sv")]
    pub min_singular_value: f64,
}

fn default_period() -> f64 {
    0.01
}
fn default_gain() -> Vec<f64> {
    vec![-0.3]
}
fn default_one() -> usize {
    1
}
fn default_null() -> NullSpace {
    NullSpace::None
}
fn default_min_sv() -> f64 {
    1e-6
}

impl Default for RawController {
    fn default() -> Self {
        Self {
            period: default_period(),
            gain: default_gain(),
            computation_delay: 1,
            communication_delay: 1,
            null_space: NullSpace::None,
            null_gain: 0.0,
            damping: 0.0,
            min_singular_value: default_min_sv(),
        }
    }
}

/// Settings of the analytic plant.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawAnalytic {
    /// RK4 (Munthe-Kaas on the attitude) steps per sample.
    #[serde(default = "default_analytic_substeps")]
    pub substeps: usize,
}

fn default_analytic_substeps() -> usize {
    4
}

impl Default for RawAnalytic {
    fn default() -> Self {
        Self {
            substeps: default_analytic_substeps(),
        }
    }
}

/// The whole file as written.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    /// Scenario name; names the log and report files.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The floating object (body 0, the root).
    pub object: RawObject,
    /// The robots.
    #[serde(rename = "robot", default)]
    pub robots: Vec<RawRobot>,
    /// The task.
    #[serde(default)]
    pub task: RawTask,
    /// The controller.
    #[serde(default)]
    pub controller: RawController,
    /// The analytic plant.
    #[serde(default)]
    pub analytic: RawAnalytic,
    /// The rapier engine plants.
    #[serde(default)]
    pub engine: RawEngine,
    /// The MuJoCo plant (read in every build; used when the `mujoco` feature is built).
    #[serde(default)]
    pub mujoco: RawMujoco,
}

/// Substeps per sample as a scenario writes them: a count, or `"auto"` (the fewest that meet
/// `engine.target`, from pilot runs: `analysis::sizing`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RawSubsteps {
    /// This many substeps per sample.
    Count(usize),
    /// Sized by pilot runs.
    Auto,
}

impl Serialize for RawSubsteps {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            RawSubsteps::Count(n) => s.serialize_u64(*n as u64),
            RawSubsteps::Auto => s.serialize_str("auto"),
        }
    }
}

impl<'de> Deserialize<'de> for RawSubsteps {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = RawSubsteps;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number of substeps per sample or \"auto\"")
            }
            fn visit_u64<E: serde::de::Error>(self, n: u64) -> Result<RawSubsteps, E> {
                usize::try_from(n)
                    .map(RawSubsteps::Count)
                    .map_err(|_| E::custom(format!("{n} substeps is out of range")))
            }
            fn visit_i64<E: serde::de::Error>(self, n: i64) -> Result<RawSubsteps, E> {
                u64::try_from(n)
                    .map_err(|_| {
                        E::custom(format!(
                            "{n}: a number of substeps per sample is at least 1 (or \"auto\")"
                        ))
                    })
                    .and_then(|n| self.visit_u64(n))
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<RawSubsteps, E> {
                match s {
                    "auto" => Ok(RawSubsteps::Auto),
                    _ => Err(E::custom(format!(
                        "\"{s}\": expected a number of substeps per sample or \"auto\""
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// The `[mujoco]` section: settings of the MuJoCo plant.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawMujoco {
    /// `euler`, `implicitfast` or `rk4`.
    #[serde(default = "default_mujoco_integrator")]
    pub integrator: Integrator,
    /// MuJoCo steps per controller sample, or `"auto"` (the default: the fewest that meet
    /// `engine.target`).
    #[serde(default = "default_auto")]
    pub substeps: RawSubsteps,
    /// `kinematic` (rates prescribed) or `motor` (velocity actuators).
    #[serde(default = "default_mujoco_drive")]
    pub drive: JointDrive,
    /// Gain of the motor drive's velocity actuators \[N m s/rad or N s/m\].
    #[serde(default = "default_mujoco_kv")]
    pub kv: f64,
}

fn default_mujoco_integrator() -> Integrator {
    MujocoSettings::default().integrator
}
fn default_auto() -> RawSubsteps {
    RawSubsteps::Auto
}
fn default_mujoco_drive() -> JointDrive {
    MujocoSettings::default().drive
}
fn default_mujoco_kv() -> f64 {
    MujocoSettings::default().kv
}

impl Default for RawMujoco {
    fn default() -> Self {
        let d = MujocoSettings::default();
        Self {
            integrator: d.integrator,
            substeps: RawSubsteps::Auto,
            drive: d.drive,
            kv: d.kv,
        }
    }
}

/// The `[engine]` section: settings of the rapier plants.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawEngine {
    /// Substeps per controller sample, or `"auto"` (the default): the fewest with which the
    /// plants that are sized by their step (the multibody) meet `target`, from pilot runs.
    /// The impulse-joint plant runs at the count given, or at 33 with `"auto"`.
    #[serde(default = "default_auto")]
    pub substeps: RawSubsteps,
    /// The agreement target every engine is sized to and judged by: the median relative GJM
    /// prediction error and both relative momentum drifts at most this.
    #[serde(default = "default_target")]
    pub target: f64,
    /// PGS iterations inside each substep.
    #[serde(default = "default_pgs")]
    pub pgs_iterations: usize,
    /// Velocity-motor gain of every motor-driven joint \[1/s\].
    #[serde(default = "default_motor_gain")]
    pub motor_gain: f64,
    /// How the multibody's joints are driven: `kinematic` (rates prescribed exactly) or
    /// `motor` (velocity motors).
    #[serde(default = "default_drive")]
    pub drive: JointDrive,
}

fn default_drive() -> JointDrive {
    EngineSettings::default().drive
}

fn default_target() -> f64 {
    super::AGREEMENT_TARGET
}
fn default_pgs() -> usize {
    EngineSettings::default().pgs_iterations
}
fn default_motor_gain() -> f64 {
    EngineSettings::default().motor_gain
}

impl Default for RawEngine {
    fn default() -> Self {
        let d = EngineSettings::default();
        Self {
            substeps: RawSubsteps::Auto,
            target: default_target(),
            pgs_iterations: d.pgs_iterations,
            motor_gain: d.motor_gain,
            drive: d.drive,
        }
    }
}
