//! Scenario files: the TOML a person writes (degrees, names, comments), parsed with serde and
//! validated into a [`System`], an initial [`State`] and the task, controller and plant
//! settings. Every error names the file, the field and the rule broken.
//!
//! The paper's systems ship as `validation/scenarios/ro.toml` and `ror.toml` and are also
//! embedded in the binary ([`preset`]).

use crate::error::{ModelError, ScenarioError};
use crate::model::{validate_body, Body, Joint, JointKind, Robot, Shape, System};
use crate::plant::engine::EngineSpec;
use crate::state::State;
use nalgebra::{DVector, Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The paper's R-O system (object + robot 1), as shipped in `validation/scenarios/ro.toml`.
pub const RO_TOML: &str = include_str!("../validation/scenarios/ro.toml");
/// The paper's R-O-R system (object + two robots), as shipped in `validation/scenarios/ror.toml`.
pub const ROR_TOML: &str = include_str!("../validation/scenarios/ror.toml");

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
    fn matrix(&self) -> Matrix3<f64> {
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
    #[serde(default)]
    pub com: [f64; 3],
    /// Display box edge lengths \[m\].
    pub size: [f64; 3],
    /// Initial position of the object frame \[m\].
    #[serde(default)]
    pub position: [f64; 3],
    /// Initial attitude as roll, pitch, yaw \[deg\] (x, then y, then z, about fixed axes).
    #[serde(default)]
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
    pub position: [f64; 3],
    /// Joint frame orientation in the parent's frame, roll-pitch-yaw \[deg\].
    #[serde(default)]
    pub rpy_deg: [f64; 3],
    /// Joint axis in the joint frame; any non-zero length, normalised on reading.
    #[serde(default = "default_axis")]
    pub axis: [f64; 3],
    /// Joint frame origin in this link's own frame \[m\]; default: the link frame is the joint
    /// frame.
    #[serde(default)]
    pub child_position: [f64; 3],
    /// Joint frame orientation in this link's own frame, roll-pitch-yaw \[deg\].
    #[serde(default)]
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
    pub com: [f64; 3],
    /// Display box edge lengths \[m\].
    pub size: [f64; 3],
    /// Centre of the display box in the link frame \[m\]; default: the centre of mass.
    #[serde(default)]
    pub box_center: Option<[f64; 3]>,
}

fn default_kind() -> JointKind {
    JointKind::Revolute
}
fn default_axis() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

/// One robot: a chain (or tree) of links hanging off the object.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawRobot {
    /// Unique robot name; joints are named `<robot>/joint<i>`.
    pub name: String,
    /// The robot's own body (its base spacecraft); default: the last link.
    #[serde(default)]
    pub base: Option<String>,
    /// Communication delay \[samples\] of this robot's view of the other robots; default: the
    /// controller's `communication_delay`.
    #[serde(default)]
    pub communication_delay: Option<usize>,
    /// The links, from the object outwards.
    #[serde(rename = "link")]
    pub links: Vec<RawLink>,
}

/// The task (Section 5.2): a rest-to-rest rotation of the task body with its interest point
/// held (or moved by `translation`), along a quintic, then held.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// Attitude change \[deg\] about `axis`.
    #[serde(default = "default_rotation")]
    pub rotation_deg: f64,
    /// Axis of the attitude change (world frame), normalised on reading.
    #[serde(default = "default_axis")]
    pub axis: [f64; 3],
    /// Desired displacement of the interest point \[m\] over the same quintic.
    #[serde(default)]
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
    /// Interest point in that body's frame \[m\]; default its centre of mass.
    #[serde(default)]
    pub point: Option<[f64; 3]>,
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

impl Default for TaskSpec {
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

/// The secondary objective whose gradient fills the null-space term `k` of Eq. 8.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NullSpace {
    /// `k = 0`, as in the paper.
    None,
    /// Keep each robot's own body at its initial attitude: `k = -gain J_R,base^T e_base`.
    BaseAttitude,
}

/// The discrete RMRC law's settings (Eqs. 9-11).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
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

impl Default for ControllerSpec {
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
pub struct AnalyticSpec {
    /// RK4 (Munthe-Kaas on the attitude) steps per sample.
    #[serde(default = "default_analytic_substeps")]
    pub substeps: usize,
}

fn default_analytic_substeps() -> usize {
    4
}

impl Default for AnalyticSpec {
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
    pub task: TaskSpec,
    /// The controller.
    #[serde(default)]
    pub controller: ControllerSpec,
    /// The analytic plant.
    #[serde(default)]
    pub analytic: AnalyticSpec,
    /// The rapier engine plants.
    #[serde(default)]
    pub engine: EngineSpec,
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Scenario name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The model.
    pub system: System,
    /// The initial configuration (all velocities zero: zero initial momentum).
    pub initial: State,
    /// The initial joint coordinates as written in the file (\[deg\] for revolute joints, \[m\]
    /// for prismatic ones), for output that echoes the user's numbers exactly.
    pub initial_written: Vec<f64>,
    /// The task.
    pub task: TaskSpec,
    /// The controller.
    pub controller: ControllerSpec,
    /// Per robot communication delay \[samples\].
    pub communication_delays: Vec<usize>,
    /// The analytic plant.
    pub analytic: AnalyticSpec,
    /// The rapier engine plants.
    pub engine: EngineSpec,
    /// The text it was read from, with overrides applied (serialised back to TOML).
    pub source: String,
    /// Where it came from (a path, or `<preset NAME>`).
    pub origin: PathBuf,
}

/// The embedded preset called `name` (`ro` or `ror`).
pub fn preset(name: &str) -> Option<&'static str> {
    match name {
        "ro" => Some(RO_TOML),
        "ror" => Some(ROR_TOML),
        _ => None,
    }
}

impl Scenario {
    /// Reads and validates a scenario file, applying `--set FIELD=VALUE` overrides.
    pub fn from_file(path: &Path, overrides: &[String]) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_toml(&text, path, overrides)
    }

    /// Parses and validates scenario text; `origin` names it in errors.
    pub fn from_toml(
        text: &str,
        origin: &Path,
        overrides: &[String],
    ) -> Result<Self, ScenarioError> {
        let parse_err = |message: String| ScenarioError::Parse {
            file: origin.to_path_buf(),
            message,
        };
        let mut table: toml::Table = toml::from_str(text).map_err(|e| parse_err(e.to_string()))?;
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        let source = if overrides.is_empty() {
            text.to_string()
        } else {
            toml::to_string(&table).map_err(|e| parse_err(e.to_string()))?
        };
        let raw: RawScenario = if overrides.is_empty() {
            toml::from_str(text).map_err(|e| parse_err(e.to_string()))?
        } else {
            RawScenario::deserialize(toml::Value::Table(table))
                .map_err(|e| parse_err(format!("after --set overrides: {e}")))?
        };
        build(raw, source, origin).map_err(|error| ScenarioError::Invalid {
            file: origin.to_path_buf(),
            error,
        })
    }

    /// Number of rows of the task (3 planar, 6 spatial).
    pub fn task_rows(&self) -> usize {
        if self.task.planar {
            3
        } else {
            6
        }
    }

    /// Number of samples of the whole run (quintic plus hold).
    pub fn samples(&self) -> usize {
        ((self.task.duration + self.task.hold) / self.controller.period).round() as usize
    }
}

/// Roll-pitch-yaw in degrees to a rotation: `Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rpy_deg(rpy: [f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(
        rpy[0].to_radians(),
        rpy[1].to_radians(),
        rpy[2].to_radians(),
    )
}

fn iso(p: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), rpy_deg(rpy))
}

fn finite(v: &[f64], field: &str) -> Result<(), ModelError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ModelError::new(field, format!("must be finite, got {v:?}")))
    }
}

fn unit_axis(a: [f64; 3], field: &str) -> Result<Unit<Vector3<f64>>, ModelError> {
    finite(&a, field)?;
    let v = Vector3::from(a);
    if v.norm() < 1e-12 {
        return Err(ModelError::new(field, "axis must not be zero"));
    }
    Ok(Unit::new_normalize(v))
}

fn build(raw: RawScenario, source: String, origin: &Path) -> Result<Scenario, ModelError> {
    if raw.name.trim().is_empty() {
        return Err(ModelError::new("name", "the scenario needs a name"));
    }
    let o = &raw.object;
    finite(&o.position, "object.position")?;
    finite(&o.rpy_deg, "object.rpy_deg")?;
    let object = Body {
        name: o.name.clone(),
        mass: o.mass,
        com: Vector3::from(o.com),
        inertia: o.inertia.matrix(),
        shape: Shape::Box {
            size: Vector3::from(o.size),
            center: Vector3::from(o.com),
        },
    };
    validate_body(&object, "object")?;
    let mut bodies = vec![object];
    let mut names = vec![o.name.clone()];
    // First pass: bodies and their field paths.
    let mut link_fields = Vec::new();
    for (r, robot) in raw.robots.iter().enumerate() {
        if robot.links.is_empty() {
            return Err(ModelError::new(
                format!("robot[{r}] '{}'.link", robot.name),
                "a robot needs at least one link",
            ));
        }
        for (l, link) in robot.links.iter().enumerate() {
            let field = format!("robot[{r}].link[{l}] '{}'", link.name);
            finite(&link.com, &format!("{field}.com"))?;
            let center = link.box_center.unwrap_or(link.com);
            finite(&center, &format!("{field}.box_center"))?;
            let body = Body {
                name: link.name.clone(),
                mass: link.mass,
                com: Vector3::from(link.com),
                inertia: link.inertia.matrix(),
                shape: Shape::Box {
                    size: Vector3::from(link.size),
                    center: Vector3::from(center),
                },
            };
            validate_body(&body, &field)?;
            if names.contains(&link.name) {
                return Err(ModelError::new(
                    format!("{field}.name"),
                    format!("duplicate body name '{}': names must be unique", link.name),
                ));
            }
            names.push(link.name.clone());
            bodies.push(body);
            link_fields.push(field);
        }
    }
    // Second pass: joints, parents resolved by name.
    let mut joints = Vec::new();
    let mut robots = Vec::new();
    let mut q0 = Vec::new();
    let mut written = Vec::new();
    let mut robot_names: Vec<&str> = Vec::new();
    let mut delays = Vec::new();
    let mut body = 1;
    for (r, robot) in raw.robots.iter().enumerate() {
        if robot_names.contains(&robot.name.as_str()) || robot.name.is_empty() {
            return Err(ModelError::new(
                format!("robot[{r}].name"),
                format!(
                    "robot names must be unique and non-empty, got '{}'",
                    robot.name
                ),
            ));
        }
        robot_names.push(&robot.name);
        let first_joint = joints.len();
        for (l, link) in robot.links.iter().enumerate() {
            let field = &link_fields[body - 1];
            let parent_name = match (&link.parent, l) {
                (Some(p), _) => p.clone(),
                (None, 0) => o.name.clone(),
                (None, _) => robot.links[l - 1].name.clone(),
            };
            let parent = names
                .iter()
                .position(|n| *n == parent_name)
                .ok_or_else(|| {
                    ModelError::new(
                        format!("{field}.parent"),
                        format!("unknown parent body '{parent_name}'"),
                    )
                })?;
            for (v, f) in [
                (&link.position, "position"),
                (&link.rpy_deg, "rpy_deg"),
                (&link.child_position, "child_position"),
                (&link.child_rpy_deg, "child_rpy_deg"),
            ] {
                finite(v, &format!("{field}.{f}"))?;
            }
            let axis = unit_axis(link.axis, &format!("{field}.axis"))?;
            let q = match (link.joint, link.angle_deg, link.offset) {
                (JointKind::Revolute, a, None) => a.unwrap_or(0.0).to_radians(),
                (JointKind::Prismatic, None, d) => d.unwrap_or(0.0),
                (JointKind::Revolute, _, Some(_)) => {
                    return Err(ModelError::new(
                        format!("{field}.offset"),
                        "a revolute joint takes angle_deg, not offset",
                    ))
                }
                (JointKind::Prismatic, Some(_), _) => {
                    return Err(ModelError::new(
                        format!("{field}.angle_deg"),
                        "a prismatic joint takes offset [m], not angle_deg",
                    ))
                }
            };
            if !q.is_finite() {
                return Err(ModelError::new(
                    format!("{field}.angle_deg"),
                    "initial joint coordinate must be finite",
                ));
            }
            q0.push(q);
            written.push(match link.joint {
                JointKind::Revolute => link.angle_deg.unwrap_or(0.0),
                JointKind::Prismatic => link.offset.unwrap_or(0.0),
            });
            joints.push(Joint {
                name: format!("{}/joint{}", robot.name, l + 1),
                kind: link.joint,
                parent,
                child: body,
                parent_frame: iso(link.position, link.rpy_deg),
                child_frame: iso(link.child_position, link.child_rpy_deg),
                axis,
            });
            body += 1;
        }
        let base = match &robot.base {
            None => body - 1,
            Some(b) => names.iter().position(|n| n == b).ok_or_else(|| {
                ModelError::new(format!("robot[{r}].base"), format!("unknown body '{b}'"))
            })?,
        };
        robots.push(Robot {
            name: robot.name.clone(),
            joints: (first_joint..joints.len()).collect(),
            base,
        });
        delays.push(
            robot
                .communication_delay
                .unwrap_or(raw.controller.communication_delay),
        );
    }
    // Cycle detection with the file's names (System::new checks again, by index).
    for (j, joint) in joints.iter().enumerate() {
        let mut seen = vec![joint.child];
        let mut p = joint.parent;
        while p != 0 {
            if seen.contains(&p) {
                return Err(ModelError::new(
                    format!("{}.parent", link_fields[j]),
                    format!(
                        "the parents form a cycle through '{}': links must form a tree rooted \
                         at the object",
                        names[p]
                    ),
                ));
            }
            seen.push(p);
            p = joints[p - 1].parent;
        }
    }
    let system = System::new(raw.name.clone(), bodies, joints, robots)?;
    let initial = State::new(iso(o.position, o.rpy_deg), DVector::from_vec(q0));
    validate_task(&raw.task, &system)?;
    validate_controller(&raw.controller, raw.task.planar)?;
    raw.engine.validate()?;
    if raw.analytic.substeps == 0 {
        return Err(ModelError::new("analytic.substeps", "must be at least 1"));
    }
    Ok(Scenario {
        name: raw.name,
        description: raw.description,
        system,
        initial,
        initial_written: written,
        task: raw.task,
        controller: raw.controller,
        communication_delays: delays,
        analytic: raw.analytic,
        engine: raw.engine,
        source,
        origin: origin.to_path_buf(),
    })
}

fn validate_task(t: &TaskSpec, sys: &System) -> Result<(), ModelError> {
    finite(&[t.rotation_deg], "task.rotation_deg")?;
    finite(&t.translation, "task.translation")?;
    unit_axis(t.axis, "task.axis")?;
    if !(t.duration.is_finite() && t.duration > 0.0) {
        return Err(ModelError::new("task.duration", "must be finite and > 0 s"));
    }
    if !(t.hold.is_finite() && t.hold >= 0.0) {
        return Err(ModelError::new("task.hold", "must be finite and >= 0 s"));
    }
    if let Some(b) = &t.body {
        if sys.body_index(b).is_none() {
            return Err(ModelError::new("task.body", format!("unknown body '{b}'")));
        }
    }
    if let Some(p) = &t.point {
        finite(p, "task.point")?;
    }
    if t.planar {
        let a = Vector3::from(t.axis).normalize();
        if (a - Vector3::z()).norm() > 1e-12 || t.translation[2] != 0.0 {
            return Err(ModelError::new(
                "task.planar",
                "a planar task rotates about +z and moves in x-y only; set planar = false",
            ));
        }
    }
    Ok(())
}

fn validate_controller(c: &ControllerSpec, planar: bool) -> Result<(), ModelError> {
    if !(c.period.is_finite() && c.period > 0.0) {
        return Err(ModelError::new(
            "controller.period",
            "must be finite and > 0 s",
        ));
    }
    let rows = if planar { 3 } else { 6 };
    if c.gain.len() != 1 && c.gain.len() != rows {
        return Err(ModelError::new(
            "controller.gain",
            format!(
                "needs 1 or {rows} entries (one per task row), got {}",
                c.gain.len()
            ),
        ));
    }
    finite(&c.gain, "controller.gain")?;
    if c.gain.iter().any(|&g| g > 0.0) {
        return Err(ModelError::new(
            "controller.gain",
            "Lambda must be <= 0 (the law adds -Lambda e); a positive entry makes the error grow",
        ));
    }
    if !(c.damping.is_finite() && c.damping >= 0.0) {
        return Err(ModelError::new(
            "controller.damping",
            "must be finite and >= 0",
        ));
    }
    if !(c.null_gain.is_finite()) {
        return Err(ModelError::new("controller.null_gain", "must be finite"));
    }
    if !(c.min_singular_value.is_finite() && c.min_singular_value >= 0.0) {
        return Err(ModelError::new(
            "controller.min_singular_value",
            "must be finite and >= 0",
        ));
    }
    Ok(())
}

/// Applies `FIELD=VALUE` to a parsed TOML table. `FIELD` is a dotted path whose segments may
/// index arrays (`robot[0].link[1].mass` or `robot.0.link.1.mass`); `VALUE` is read as a TOML
/// value, or as a string when it is not one.
pub fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), ScenarioError> {
    let err = |message: String| ScenarioError::Override {
        assignment: assignment.to_string(),
        message,
    };
    let (path, value) = assignment
        .split_once('=')
        .ok_or_else(|| err("expected FIELD=VALUE".into()))?;
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or(toml::Value::String(value.to_string())),
        Err(_) => toml::Value::String(value.trim().to_string()),
    };
    let mut segments = Vec::new();
    for part in path.trim().split('.') {
        match part.split_once('[') {
            Some((key, rest)) => {
                segments.push(key.to_string());
                for idx in rest.split('[') {
                    segments.push(idx.trim_end_matches(']').to_string());
                }
            }
            None => segments.push(part.to_string()),
        }
    }
    if segments.iter().any(|s| s.is_empty()) {
        return Err(err(format!("malformed field path '{path}'")));
    }
    let mut cur = table
        .entry(segments[0].clone())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let last = segments.len() - 1;
    if last == 0 {
        *cur = value;
        return Ok(());
    }
    for (i, seg) in segments.iter().enumerate().skip(1) {
        let next: &mut toml::Value = match cur {
            toml::Value::Table(t) => {
                if i == last {
                    t.insert(seg.clone(), value);
                    return Ok(());
                }
                t.entry(seg.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            toml::Value::Array(a) => {
                let idx: usize = seg
                    .parse()
                    .map_err(|_| err(format!("'{seg}' indexes an array: it must be a number")))?;
                let len = a.len();
                let slot = a
                    .get_mut(idx)
                    .ok_or_else(|| err(format!("index {idx} out of range (array has {len})")))?;
                if i == last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => {
                return Err(err(format!(
                    "'{seg}' is inside a value that is not a table"
                )))
            }
        };
        cur = next;
    }
    Ok(())
}

/// Loads a scenario by path, or by preset name (`ro`, `ror`) when no such file exists.
pub fn load(spec: &str, overrides: &[String]) -> Result<Scenario, ScenarioError> {
    let path = PathBuf::from(spec);
    if !path.exists() {
        if let Some(text) = preset(spec) {
            return Scenario::from_toml(
                text,
                &PathBuf::from(format!("<preset {spec}>")),
                overrides,
            );
        }
    }
    Scenario::from_file(&path, overrides)
}
