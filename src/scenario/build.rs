//! Raw scenario → validated model and settings, once. Every error names the field in the
//! file's own terms (`robot[0].link[1] 'robot1/link2'.mass`) and the rule broken; the physical
//! and structural rules themselves live in the model, which reports the element at fault and
//! is translated back to the file's field here.

use super::format::{RawLink, RawRobot, RawScenario, RawSubsteps, RawTask};
use super::read::MESHES_MAX_BYTES;
use super::urdf::{self, combine, ImportOptions, ImportedRobot};
use super::Scenario;
use crate::algorithms::gjm::InterestPoint;
use crate::control::{ControlConfig, CourseSpec, TaskSpace};
use crate::model::limits::{check_magnitude, MAX_LENGTH};
use crate::model::Shape;
use crate::model::{validate_body, At, Body, Joint, ModelError, Robot, System, Visual};
use crate::plant::analytic::AnalyticSettings;
use crate::plant::mujoco::MujocoSettings;
use crate::plant::rapier::EngineSettings;
use crate::plant::PlantSettings;
use crate::state::State;
use nalgebra::{DVector, Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// A field of the file and the rule it breaks; for a URDF robot, also the URDF file and its
/// element at fault.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct FieldError {
    /// Dotted path in the file.
    pub field: String,
    /// The rule broken.
    pub rule: String,
    /// The URDF file and its element (`link 'x'`, `joint 'y'`), when the fault is in one.
    pub urdf: Option<(PathBuf, String)>,
}

impl FieldError {
    fn new(field: impl Into<String>, rule: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            rule: rule.into(),
            urdf: None,
        }
    }

    fn in_urdf(
        field: impl Into<String>,
        urdf: &Path,
        element: impl Into<String>,
        rule: impl Into<String>,
    ) -> Self {
        Self {
            field: field.into(),
            rule: rule.into(),
            urdf: Some((urdf.to_path_buf(), element.into())),
        }
    }
}

/// The file's name for a joint: a link written in the scenario (whose `position` is the
/// joint's `parent_frame`), or a joint of a URDF file (whose `origin` is).
enum JointField {
    Link(String),
    Urdf(String),
}

/// A URDF robot as imported, with the file it came from and its grasp pose on the object.
struct UrdfRobot {
    file: PathBuf,
    grasp: Isometry3<f64>,
    robot: ImportedRobot,
}

/// Reads and imports robot `r`'s URDF file, if it has one; checks that the URDF-only fields
/// appear only with `urdf` and the links only without. The importer's warnings are added to
/// `warnings`, each naming the field and the file.
fn import_robot(
    r: usize,
    robot: &RawRobot,
    origin: &Path,
    urdfs: &mut UrdfTexts,
    warnings: &mut Vec<String>,
) -> Result<Option<UrdfRobot>, FieldError> {
    let Some(spec) = &robot.urdf else {
        let urdf_only = [
            ("grasp_link", robot.grasp_link.is_some()),
            ("position", robot.position.is_some()),
            ("rpy_deg", robot.rpy_deg.is_some()),
            ("angles_deg", !robot.angles_deg.is_empty()),
            ("lock", !robot.lock.is_empty()),
            ("links", !robot.link_overrides.is_empty()),
            ("bus", robot.bus.is_some()),
        ];
        if let Some((key, _)) = urdf_only.iter().find(|(_, given)| *given) {
            return Err(FieldError::new(
                format!("robot[{r}].{key}"),
                "only a URDF robot (with urdf = \"file.urdf\") takes this; a robot written \
                 link by link gives each joint's position and angle in [[robot.link]]",
            ));
        }
        return Ok(None);
    };
    let field = format!("robot[{r}].urdf");
    if !robot.links.is_empty() {
        return Err(FieldError::new(
            format!("robot[{r}].link"),
            "a URDF robot takes its links from its file: remove [[robot.link]] or urdf",
        ));
    }
    let p = Path::new(spec);
    let file = if p.is_absolute() {
        p.to_path_buf()
    } else {
        origin.parent().unwrap_or(Path::new("")).join(p)
    };
    let grasp_link = robot.grasp_link.clone().ok_or_else(|| {
        FieldError::new(
            format!("robot[{r}].grasp_link"),
            "a URDF robot needs grasp_link: the URDF link rigidly attached to the object",
        )
    })?;
    let position = robot.position.ok_or_else(|| {
        FieldError::new(
            format!("robot[{r}].position"),
            "a URDF robot needs position: where grasp_link's frame sits in the object frame [m]",
        )
    })?;
    let rpy = robot.rpy_deg.unwrap_or([0.0; 3]);
    length(&position, &format!("robot[{r}].position"))?;
    finite(&rpy, &format!("robot[{r}].rpy_deg"))?;
    let text = match urdfs.get(&file) {
        Some(text) => text.clone(),
        None => {
            let text = super::read::read_text_capped(&file, super::read::URDF_MAX_BYTES, "URDF")
                .map_err(|e| {
                    FieldError::in_urdf(&field, &file, "file", format!("cannot be read: {e}"))
                })?;
            let text: std::sync::Arc<str> = text.into();
            urdfs.insert(file.clone(), text.clone());
            text
        }
    };
    let opts = ImportOptions {
        robot_name: robot.name.clone(),
        grasp_link,
        lock: robot.lock.clone(),
        angles: robot.angles_deg.clone(),
        placeholder_inertia: robot.placeholder_inertia.unwrap_or_default(),
        links: robot
            .link_overrides
            .iter()
            .map(|(name, o)| {
                (
                    name.clone(),
                    urdf::LinkOverride {
                        mass: o.mass,
                        com: o.com.map(Vector3::from),
                        inertia: o.inertia.map(|i| i.matrix()),
                    },
                )
            })
            .collect(),
        bus: robot.bus.as_ref().map(|b| urdf::Bus {
            mass: b.mass,
            com: Vector3::from(b.com),
            inertia: b.inertia.matrix(),
        }),
    };
    let imported = urdf::import(&text, &file, &opts).map_err(|e| {
        let field = match e.option {
            Some(option) => format!("robot[{r}].{option}"),
            None => field.clone(),
        };
        FieldError::in_urdf(field, &file, e.element, e.rule)
    })?;
    warnings.extend(
        imported
            .warnings
            .iter()
            .map(|w| format!("{field}: {}: {w}", file.display())),
    );
    Ok(Some(UrdfRobot {
        file,
        grasp: iso(position, rpy),
        robot: imported,
    }))
}

/// How close the bases of two robots read from the same URDF may be before they are taken for
/// one robot grasping the object twice: 1 cm and 1 deg. Two robots cannot stand closer than
/// their bases' size (tens of centimetres for a torso or a spacecraft bus), while grasp poses
/// written by hand from one robot's forward kinematics, to four or five digits, put its base
/// within micrometres of itself.
const SAME_BASE: (f64, f64) = (0.01, 1.0);

/// Refuses two `[[robot]]` entries that are one robot of one URDF holding the object with two
/// of its links (Baxter's two grippers): read as two robots, they built two torsos and two
/// buses where there is one. One robot grasping twice closes a chain through the object,
/// which is no tree rooted at the object: the GJM of Eqs. 3-6 and every plant here need one.
/// Taken for one robot: the same file (after links) with the bases at the same pose at the
/// initial configuration (within [`SAME_BASE`]).
fn one_grasp_per_robot(
    sys: &System,
    initial: &State,
    files: &[Option<PathBuf>],
    raw: &[RawRobot],
) -> Result<(), FieldError> {
    use crate::algorithms::kinematics::Kinematics;
    if files.iter().flatten().count() < 2 {
        return Ok(());
    }
    let kin = Kinematics::of(sys, initial);
    for s in 0..files.len() {
        for r in 0..s {
            let (Some(a), Some(b)) = (&files[r], &files[s]) else {
                continue;
            };
            if a != b {
                continue;
            }
            let (pa, pb) = (&kin.pose[sys.robots[r].base], &kin.pose[sys.robots[s].base]);
            let apart = (pa.translation.vector - pb.translation.vector).norm();
            let turned = pa.rotation.angle_to(&pb.rotation).to_degrees();
            if apart <= SAME_BASE.0 && turned <= SAME_BASE.1 {
                return Err(FieldError::new(
                    format!("robot[{s}]"),
                    format!(
                        "robot[{r}] ('{}') and robot[{s}] ('{}') are the same URDF {} with their \
                         bases ('{}', '{}') {apart:.2e} m and {turned:.2e} deg apart: one robot \
                         holding the object with two of its links (grasp_link '{}' and '{}'). \
                         Read as two robots it would build the robot twice; as one it closes a \
                         chain through the object, which is not a tree rooted at the object \
                         (the GJM needs one). Lock one arm and grasp with the other (lock = {{ \
                         ... }} on its joints), or model the two arms as two robots, each a URDF \
                         of its own arm",
                        raw[r].name,
                        raw[s].name,
                        a.display(),
                        sys.bodies[sys.robots[r].base].name,
                        sys.bodies[sys.robots[s].base].name,
                        raw[r].grasp_link.as_deref().unwrap_or(""),
                        raw[s].grasp_link.as_deref().unwrap_or(""),
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// A warning for every massless body (mass and inertia exactly zero) the model accepted: it
/// moves with the joint that holds it and carries no momentum. When nothing with mass lies
/// beyond that joint its column of J* is zero (the joint moves nothing).
fn massless_warnings(sys: &System, body_fields: &[String], warnings: &mut Vec<String>) {
    for (b, body) in sys.bodies.iter().enumerate().skip(1) {
        if !body.is_massless() {
            continue;
        }
        let Some(j) = sys.parent_joint[b] else {
            continue;
        };
        let joint = &sys.joints[j];
        let consequence = if sys.moves_no_mass(j) {
            format!(
                "nothing with mass moves with joint '{}', so its column of J* is zero (it \
                 moves no momentum; physically right)",
                joint.name
            )
        } else {
            format!(
                "held by joint '{}', it carries no momentum; the bodies beyond it do",
                joint.name
            )
        };
        warnings.push(format!(
            "{}: massless body '{}' (mass 0, inertia 0) accepted: {consequence}",
            body_fields[b], body.name
        ));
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

fn finite(v: &[f64], field: &str) -> Result<(), FieldError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(FieldError::new(field, format!("must be finite, got {v:?}")))
    }
}

/// A length (or lengths) of the model: finite and within [`MAX_LENGTH`].
fn length(v: &[f64], field: &str) -> Result<(), FieldError> {
    check_magnitude(v, MAX_LENGTH, "m").map_err(|rule| FieldError::new(field, rule))
}

/// Most samples a run may have: a sample of three plants with their error-budget runs keeps
/// about 6 KB, so a run of this length holds about 3 GB.
pub const MAX_SAMPLES: usize = 500_000;

/// Most substeps per sample (engine or analytic). A sample may still take long (10 000
/// substeps of 1 000 PGS iterations on `rorr`'s impulse plant: 100 s); Ctrl-C does not wait
/// for it (the command ends itself half a second after the signal, removing what it staged).
pub const MAX_SUBSTEPS: usize = 10_000;

/// The default agreement target (`engine.target`): the median relative GJM prediction error
/// and both momentum drifts (relative to their scales) at most 1e-5.
pub const AGREEMENT_TARGET: f64 = 1e-5;

/// Most joints (coordinates) a model may have: space robots have 6 to 50, two humanoids with
/// their hands about 120; a 5 000-joint chain is a mistake or an attack, refused before
/// anything is built. (rapier's multibody rebuilds its mass matrix every substep, so a sample
/// grows with the cube of the joints: 128 joints take about a second a sample at 33 substeps.)
pub const MAX_JOINTS: usize = 128;

/// Most bodies a model may have: the object and one body per joint (a tree rooted at the
/// object).
pub const MAX_BODIES: usize = MAX_JOINTS + 1;

/// Most visuals (boxes, cylinders, meshes) a model may have: each is drawn in every sample's
/// scene of the log, so they bound the log's size per sample.
pub const MAX_VISUALS: usize = 4096;

/// Refuses a model beyond [`MAX_JOINTS`], [`MAX_BODIES`] or [`MAX_VISUALS`], naming the robot
/// or body that crosses the limit.
fn check_cost(
    robots: &[Robot],
    bodies: &[Body],
    body_fields: &[String],
    raw_robots: &[RawRobot],
) -> Result<(), FieldError> {
    let mut joints = 0usize;
    for (r, robot) in robots.iter().enumerate() {
        joints += robot.joints.len();
        if joints > MAX_JOINTS {
            return Err(FieldError::new(
                format!("robot[{r}] '{}'", raw_robots[r].name),
                format!(
                    "with its {} joints the model has {joints}, more than the {MAX_JOINTS} a \
                     model may have (space robots have 6 to 50; a sample's cost grows with the \
                     fourth power of the joints)",
                    robot.joints.len()
                ),
            ));
        }
    }
    if bodies.len() > MAX_BODIES {
        return Err(FieldError::new(
            body_fields[MAX_BODIES].clone(),
            format!(
                "the model has {} bodies, more than the {MAX_BODIES} a model may have (the \
                 object and one per joint)",
                bodies.len()
            ),
        ));
    }
    let mut visuals = 0usize;
    for (b, body) in bodies.iter().enumerate() {
        visuals += body.visuals.len();
        if visuals > MAX_VISUALS {
            return Err(FieldError::new(
                body_fields[b].clone(),
                format!(
                    "with its {} visuals the model has {visuals}, more than the {MAX_VISUALS} a \
                     model may have (every sample's scene in the log draws each one)",
                    body.visuals.len()
                ),
            ));
        }
    }
    Ok(())
}

/// Leaves out the mesh visuals past [`MESHES_MAX_BYTES`] of embedded mesh bytes, in body
/// order. Every visual counts its file's size, since each one's `ModelPrimitive` carries the
/// bytes in the log (the file itself is read once); a file that did not fit is left out for
/// every later visual too, with one warning naming its size, the total it would have made and
/// the cap.
fn cap_meshes(bodies: &mut [Body], warnings: &mut Vec<String>) {
    let mut left_out: HashSet<PathBuf> = HashSet::new();
    let mut total = 0u64;
    for body in bodies {
        body.visuals.retain(|v| {
            let Shape::Mesh { path, .. } = &v.shape else {
                return true;
            };
            if left_out.contains(path) {
                return false;
            }
            let size = std::fs::metadata(path).map_or(0, |m| m.len());
            if total.saturating_add(size) > MESHES_MAX_BYTES {
                warnings.push(format!(
                    "body '{}': mesh {} ({size} bytes) is not drawn: with it the meshes would \
                     total {} bytes, more than the {MESHES_MAX_BYTES} bytes a log embeds",
                    body.name,
                    path.display(),
                    total.saturating_add(size)
                ));
                left_out.insert(path.clone());
                return false;
            }
            total += size;
            true
        });
    }
}

/// Longest scenario name: it names files.
const MAX_NAME: usize = 64;

/// Checks that a scenario name can name files: one path component of letters, digits, `_`,
/// `-` and `.`, not starting with `.` or `-`, not a device name Windows reserves (`CON`,
/// `NUL`, `COM1`, ...), at most [`MAX_NAME`] characters.
fn check_name(name: &str) -> Result<(), FieldError> {
    let portable = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
    let rule = if name.trim().is_empty() {
        "the scenario needs a name".to_string()
    } else if name.len() > MAX_NAME {
        format!(
            "the name names the run's files: at most {MAX_NAME} characters, got {}",
            name.len()
        )
    } else if name.starts_with(['.', '-']) || !name.chars().all(portable) {
        format!(
            "the name names the run's files: letters, digits, '_', '-' and '.' only, not \
             starting with '.' (a hidden file) or '-' (read as an option by other tools) \
             (got {name:?})"
        )
    } else if is_reserved_device(name) {
        format!(
            "the name names the run's files, and {name:?} names a device on Windows (CON, \
             PRN, AUX, NUL, COM1-9 and LPT1-9 are reserved, with any extension, in any case): \
             choose another"
        )
    } else {
        return Ok(());
    };
    Err(FieldError::new("name", rule))
}

/// Whether `name` (before its first `.`, in any case) is a device name Windows reserves, so
/// that `<name>.mcap` could not be created there.
fn is_reserved_device(name: &str) -> bool {
    let stem = name.split('.').next().unwrap_or("").to_ascii_uppercase();
    matches!(stem.as_str(), "CON" | "PRN" | "AUX" | "NUL")
        || (stem.len() == 4
            && (stem.starts_with("COM") || stem.starts_with("LPT"))
            && stem.as_bytes()[3].is_ascii_digit()
            && stem.as_bytes()[3] != b'0')
}

fn unit_axis(a: [f64; 3], field: &str) -> Result<Unit<Vector3<f64>>, FieldError> {
    finite(&a, field)?;
    let v = Vector3::from(a);
    if v.norm() < 1e-12 {
        return Err(FieldError::new(field, "axis must not be zero"));
    }
    Ok(Unit::new_normalize(v))
}

/// The body of a link as written.
fn link_body(link: &RawLink) -> Body {
    let center = link.box_center.unwrap_or(link.com);
    Body {
        name: link.name.clone(),
        mass: link.mass,
        com: Vector3::from(link.com),
        inertia: link.inertia.matrix(),
        visuals: vec![Visual::cuboid(
            Vector3::from(link.size),
            Vector3::from(center),
        )],
    }
}

/// The initial coordinate of a link's joint in SI, and as written: each kind takes its own key
/// (`angle_deg` or `offset`, `JointKind::coordinate_key`), and only that one.
fn initial_coordinate(link: &RawLink, field: &str) -> Result<(f64, f64), FieldError> {
    let own = link.joint.coordinate_key();
    for (key, value) in link.coordinates_given() {
        if key != own && value.is_some() {
            return Err(FieldError::new(
                format!("{field}.{key}"),
                format!(
                    "a {} joint takes {own} [{}], not {key}",
                    link.joint,
                    link.joint.user_unit()
                ),
            ));
        }
    }
    let written = link.written_coordinate().unwrap_or(0.0);
    let q = link.joint.from_user(written);
    if !q.is_finite() {
        return Err(FieldError::new(
            format!("{field}.{own}"),
            "initial joint coordinate must be finite",
        ));
    }
    check_coordinate(q, written, link.joint.user_unit())
        .map_err(|rule| FieldError::new(format!("{field}.{own}"), rule))?;
    Ok((q, written))
}

/// Refuses an initial joint coordinate `q` (SI; `written` in `unit`) beyond the model's length
/// bound, [`MAX_LENGTH`] metres or radians: the plants stop a run whose coordinates leave it as
/// diverged, so such a start would be reported as an integration that blew up (and an angle of
/// 1e300 deg has no digits left below a turn).
pub(crate) fn check_coordinate(q: f64, written: f64, unit: &str) -> Result<(), String> {
    if q.abs() > MAX_LENGTH {
        return Err(format!(
            "initial joint coordinate {written:e} {unit} is beyond the {MAX_LENGTH:e} rad (or m) \
             a joint coordinate may have: the model's length bound, which the plants hold every \
             coordinate to"
        ));
    }
    Ok(())
}

/// Builds the validated scenario from the raw file.
/// The texts of the URDF files a scenario read, by the path it named them by: read once, so
/// that a sweep's variants of one scenario build from the same text without reading it again.
pub type UrdfTexts = std::collections::BTreeMap<PathBuf, std::sync::Arc<str>>;

pub(crate) fn build(
    raw: RawScenario,
    source: String,
    origin: &Path,
    urdfs: &mut UrdfTexts,
) -> Result<Scenario, FieldError> {
    check_name(&raw.name)?;
    if raw.robots.is_empty() {
        return Err(FieldError::new(
            "robot",
            "a scenario needs at least one robot ([[robot]]): nothing would move",
        ));
    }
    let o = &raw.object;
    length(&o.position, "object.position")?;
    finite(&o.rpy_deg, "object.rpy_deg")?;
    let object = Body {
        name: o.name.clone(),
        mass: o.mass,
        com: Vector3::from(o.com),
        inertia: o.inertia.matrix(),
        visuals: vec![Visual::cuboid(Vector3::from(o.size), Vector3::from(o.com))],
    };
    // The object as written, before any grasp link merges into it.
    validate_body(&object).map_err(|(f, rule)| FieldError::new(format!("object.{f}"), rule))?;
    let mut warnings = Vec::new();
    // URDF robots, read and imported once; `None` for robots written link by link.
    let mut imports = Vec::with_capacity(raw.robots.len());
    for (r, robot) in raw.robots.iter().enumerate() {
        imports.push(import_robot(r, robot, origin, urdfs, &mut warnings)?);
    }
    // Each URDF robot's file, as the file system names it (links resolved), for the check
    // that no robot grasps the object twice.
    let urdf_files: Vec<Option<PathBuf>> = imports
        .iter()
        .map(|i| {
            i.as_ref()
                .map(|u| std::fs::canonicalize(&u.file).unwrap_or_else(|_| u.file.clone()))
        })
        .collect();
    // The grasp links' bodies merge into the object (body 0), placed by their grasp poses.
    let mut object = object;
    let mut parts = vec![(object.mass, object.com, object.inertia)];
    for imp in imports.iter().flatten() {
        let g = &imp.grasp;
        let body = &imp.robot.bodies[0];
        let r = g.rotation.to_rotation_matrix();
        parts.push((
            body.mass,
            g.transform_point(&body.com.into()).coords,
            r.matrix() * body.inertia * r.matrix().transpose(),
        ));
        object.visuals.extend(body.visuals.iter().map(|v| Visual {
            pose: g * v.pose,
            shape: v.shape.clone(),
        }));
    }
    (object.mass, object.com, object.inertia) = combine(&parts);

    let mut bodies = vec![object];
    // The file's name for each body (index 0 the object) and for each joint; the index of
    // each robot's first body.
    let mut body_fields = vec!["object".to_string()];
    let mut first_body = Vec::with_capacity(raw.robots.len());
    for (r, robot) in raw.robots.iter().enumerate() {
        first_body.push(bodies.len());
        match &imports[r] {
            None => {
                if robot.links.is_empty() {
                    return Err(FieldError::new(
                        format!("robot[{r}] '{}'.link", robot.name),
                        "a robot needs at least one link (or a urdf file)",
                    ));
                }
                for (l, link) in robot.links.iter().enumerate() {
                    let field = format!("robot[{r}].link[{l}] '{}'", link.name);
                    length(&link.com, &format!("{field}.com"))?;
                    length(
                        &link.box_center.unwrap_or(link.com),
                        &format!("{field}.box_center"),
                    )?;
                    bodies.push(link_body(link));
                    body_fields.push(field);
                }
            }
            Some(imp) => {
                let urdf = imp.file.display();
                for (b, body) in imp.robot.bodies.iter().enumerate().skip(1) {
                    bodies.push(body.clone());
                    body_fields.push(format!(
                        "robot[{r}].urdf: {urdf}: link '{}'",
                        imp.robot.body_links[b]
                    ));
                }
            }
        }
    }
    // Joints, parents resolved by name (duplicates and cycles are the model's to find).
    let mut js = Joints::default();
    let mut robots = Vec::new();
    let mut delays = Vec::new();
    for (r, robot) in raw.robots.iter().enumerate() {
        let first_joint = js.joints.len();
        let base = match &imports[r] {
            None => link_joints(
                r,
                robot,
                &o.name,
                first_body[r],
                &bodies,
                &body_fields,
                &mut js,
            )?,
            Some(imp) => urdf_joints(r, robot, imp, first_body[r], &bodies, &mut js)?,
        };
        robots.push(Robot {
            name: robot.name.clone(),
            joints: (first_joint..js.joints.len()).collect(),
            base,
        });
        delays.push(
            robot
                .communication_delay
                .unwrap_or(raw.controller.communication_delay),
        );
    }
    let Joints {
        fields: joint_fields,
        joints,
        q0,
        written,
    } = js;
    let field_of = |e: ModelError| -> FieldError {
        let (element, urdf) = match &e.at {
            At::Body { index, .. } => (body_fields[*index].clone(), false),
            At::Joint { index, .. } => match &joint_fields[*index] {
                JointField::Link(f) => (f.clone(), false),
                JointField::Urdf(f) => (f.clone(), true),
            },
            At::Robot { index, .. } => (format!("robot[{index}]"), false),
            At::Field(path) => (path.clone(), false),
        };
        let field = match (e.field.as_str(), urdf) {
            ("", _) => element,
            ("parent_frame" | "child_frame", true) => format!("{element}.origin"),
            ("parent_frame", false) => format!("{element}.position"),
            ("child_frame", false) => format!("{element}.child_position"),
            (f, _) => format!("{element}.{f}"),
        };
        FieldError::new(field, e.rule)
    };
    check_cost(&robots, &bodies, &body_fields, &raw.robots)?;
    cap_meshes(&mut bodies, &mut warnings);
    let system = System::new(raw.name.clone(), bodies, joints, robots).map_err(field_of)?;
    massless_warnings(&system, &body_fields, &mut warnings);
    let warnings: Vec<String> = warnings
        .into_iter()
        .map(|w| format!("{}: {w}", origin.display()))
        .collect();
    let initial = State::new(iso(o.position, o.rpy_deg), DVector::from_vec(q0));
    one_grasp_per_robot(&system, &initial, &urdf_files, &raw.robots)?;
    let space = validate_task(&raw.task, &system)?;
    let control = control_config(&raw, &system, space, delays)?;
    let (plants, agreement_target) = plant_settings(&raw, &field_of)?;
    let samples = run_samples(&raw.task, control.period)?;
    delays_act(&control, samples)?;
    Ok(Scenario {
        name: raw.name,
        description: raw.description,
        system,
        initial,
        initial_written: written,
        control,
        plants,
        agreement_target,
        samples,
        source,
        origin: origin.to_path_buf(),
        files: imports.into_iter().flatten().map(|i| i.file).collect(),
        limits: raw
            .robots
            .iter()
            .map(|r| r.limits.unwrap_or_default())
            .collect(),
        warnings,
        recipe: Default::default(),
    })
}

/// The joints of the robots as built, with the file's name for each joint and each robot's
/// initial coordinates (as the model takes them, and as written).
#[derive(Default)]
struct Joints {
    fields: Vec<JointField>,
    joints: Vec<Joint>,
    q0: Vec<f64>,
    written: Vec<f64>,
}

/// The joints of robot `r`, written link by link, whose first body is `first_body` (the
/// object is `object`): each link's joint to its parent, found by name among `bodies`; the
/// robot's base body.
fn link_joints(
    r: usize,
    robot: &RawRobot,
    object: &str,
    first_body: usize,
    bodies: &[Body],
    body_fields: &[String],
    js: &mut Joints,
) -> Result<usize, FieldError> {
    let mut body = first_body;
    for (l, link) in robot.links.iter().enumerate() {
        let field = body_fields[body].clone();
        let parent_name = match (&link.parent, l) {
            (Some(p), _) => p.clone(),
            (None, 0) => object.to_string(),
            (None, _) => robot.links[l - 1].name.clone(),
        };
        let parent = bodies
            .iter()
            .position(|b| b.name == parent_name)
            .ok_or_else(|| {
                FieldError::new(
                    format!("{field}.parent"),
                    format!("unknown parent body '{parent_name}'"),
                )
            })?;
        length(&link.position, &format!("{field}.position"))?;
        length(&link.child_position, &format!("{field}.child_position"))?;
        finite(&link.rpy_deg, &format!("{field}.rpy_deg"))?;
        finite(&link.child_rpy_deg, &format!("{field}.child_rpy_deg"))?;
        let axis = unit_axis(link.axis, &format!("{field}.axis"))?;
        let (q, w) = initial_coordinate(link, &field)?;
        js.q0.push(q);
        js.written.push(w);
        js.joints.push(Joint {
            name: format!("{}/joint{}", robot.name, l + 1),
            kind: link.joint,
            parent,
            child: body,
            parent_frame: iso(link.position, link.rpy_deg),
            child_frame: iso(link.child_position, link.child_rpy_deg),
            axis,
            limits: Default::default(),
        });
        js.fields.push(JointField::Link(field));
        body += 1;
    }
    let base = match &robot.base {
        None => body - 1,
        Some(b) => bodies.iter().position(|x| x.name == *b).ok_or_else(|| {
            FieldError::new(format!("robot[{r}].base"), format!("unknown body '{b}'"))
        })?,
    };
    Ok(base)
}

/// The joints of URDF robot `r` as imported, its bodies from `first_body` on (import body 0 is
/// the object, its grasp links merged), the joints on the object placed by the grasp pose; the
/// robot's base body.
fn urdf_joints(
    r: usize,
    robot: &RawRobot,
    imp: &UrdfRobot,
    first_body: usize,
    bodies: &[Body],
    js: &mut Joints,
) -> Result<usize, FieldError> {
    // Import body b > 0 is system body offset + b; import body 0 is the object.
    let offset = first_body - 1;
    let index = |b: usize| if b == 0 { 0 } else { offset + b };
    let urdf = imp.file.display();
    for (j, joint) in imp.robot.joints.iter().enumerate() {
        let mut joint = joint.clone();
        if joint.parent == 0 {
            joint.parent_frame = imp.grasp * joint.parent_frame;
        }
        joint.parent = index(joint.parent);
        joint.child = index(joint.child);
        if robot.limits == Some(super::LimitsPolicy::Ignore) {
            joint.limits = Default::default();
        }
        js.joints.push(joint);
        js.fields.push(JointField::Urdf(format!(
            "robot[{r}].urdf: {urdf}: joint '{}'",
            imp.robot.joint_order[j]
        )));
    }
    js.q0.extend_from_slice(&imp.robot.initial_q);
    js.written.extend_from_slice(&imp.robot.initial_written);
    let base = match &robot.base {
        None => index(imp.robot.base),
        Some(b) => match imp.robot.links.get(b) {
            Some(place) => index(place.body),
            None => bodies.iter().position(|x| x.name == *b).ok_or_else(|| {
                FieldError::new(
                    format!("robot[{r}].base"),
                    format!("unknown body '{b}' (nor a link of {urdf})"),
                )
            })?,
        },
    };
    Ok(base)
}

/// The plants' settings and the agreement target, each checked: counts or `"auto"` within
/// 1..=[`MAX_SUBSTEPS`], the engines' own rules (`field_of` names their fields), the target
/// within 1e-13..=1.
fn plant_settings(
    raw: &RawScenario,
    field_of: &impl Fn(ModelError) -> FieldError,
) -> Result<(PlantSettings, f64), FieldError> {
    // `"auto"` keeps the default count: the one a plant not sized by its step runs at.
    let count = |s: RawSubsteps, default: usize| match s {
        RawSubsteps::Count(n) => (n, false),
        RawSubsteps::Auto => (default, true),
    };
    let (substeps, auto_substeps) = count(raw.engine.substeps, EngineSettings::default().substeps);
    let engine = EngineSettings {
        substeps,
        auto_substeps,
        pgs_iterations: raw.engine.pgs_iterations,
        motor_gain: raw.engine.motor_gain,
        drive: raw.engine.drive,
    };
    engine.validate().map_err(field_of)?;
    let t = raw.engine.target;
    // Below 1e-13 no engine can show agreement (the figures' own round-off); above 1 a relative
    // figure means nothing.
    if !(t.is_finite() && (1e-13..=1.0).contains(&t)) {
        return Err(FieldError::new(
            "engine.target",
            format!("must be a relative agreement between 1e-13 and 1, got {t}"),
        ));
    }
    let (substeps, auto_substeps) = count(raw.mujoco.substeps, MujocoSettings::default().substeps);
    let mujoco = MujocoSettings {
        integrator: raw.mujoco.integrator,
        substeps,
        auto_substeps,
        drive: raw.mujoco.drive,
        kv: raw.mujoco.kv,
    };
    mujoco.validate().map_err(field_of)?;
    if raw.analytic.substeps == 0 {
        return Err(FieldError::new("analytic.substeps", "must be at least 1"));
    }
    for (n, field) in [
        (engine.substeps, "engine.substeps"),
        (mujoco.substeps, "mujoco.substeps"),
        (raw.analytic.substeps, "analytic.substeps"),
    ] {
        if n > MAX_SUBSTEPS {
            return Err(FieldError::new(
                field,
                format!(
                    "{n} substeps per sample is more than the {MAX_SUBSTEPS} a sample may take"
                ),
            ));
        }
    }
    Ok((
        PlantSettings {
            analytic: AnalyticSettings {
                substeps: raw.analytic.substeps,
            },
            engine,
            mujoco,
        },
        t,
    ))
}

/// Refuses a delay that is not shorter than the run of `samples` samples: no command of the
/// controller would ever act.
fn delays_act(control: &ControlConfig, samples: usize) -> Result<(), FieldError> {
    let longest = control
        .communication_delays
        .iter()
        .copied()
        .chain([control.computation_delay])
        .max()
        .unwrap_or(0);
    if longest >= samples {
        let field = if control.computation_delay == longest {
            "controller.computation_delay"
        } else {
            "controller.communication_delay"
        };
        return Err(FieldError::new(
            field,
            format!(
                "a delay of {longest} samples is not shorter than the run ({samples} samples): \
                 no command would ever act"
            ),
        ));
    }
    Ok(())
}

/// The number of samples of the run (quintic plus hold), within [`MAX_SAMPLES`].
fn run_samples(t: &RawTask, period: f64) -> Result<usize, FieldError> {
    let n = ((t.duration + t.hold) / period).round();
    if !(n.is_finite() && n <= MAX_SAMPLES as f64) {
        return Err(FieldError::new(
            "task.duration",
            format!(
                "the run (duration {} s + hold {} s at controller.period {period:e} s) would have \
                 {n:e} samples, more than the {MAX_SAMPLES} a run may have",
                t.duration, t.hold
            ),
        ));
    }
    if n < 1.0 {
        return Err(FieldError::new(
            "task.duration",
            format!(
                "the run (duration {} s + hold {} s at controller.period {period:e} s) has no \
                 sample",
                t.duration, t.hold
            ),
        ));
    }
    Ok(n as usize)
}

/// Checks the task and returns its task space.
fn validate_task(t: &RawTask, sys: &System) -> Result<TaskSpace, FieldError> {
    finite(&[t.rotation_deg], "task.rotation_deg")?;
    length(&t.translation, "task.translation")?;
    unit_axis(t.axis, "task.axis")?;
    if !(t.duration.is_finite() && t.duration > 0.0) {
        return Err(FieldError::new("task.duration", "must be finite and > 0 s"));
    }
    if !(t.hold.is_finite() && t.hold >= 0.0) {
        return Err(FieldError::new("task.hold", "must be finite and >= 0 s"));
    }
    if let Some(b) = &t.body {
        if sys.body_index(b).is_none() {
            return Err(FieldError::new("task.body", format!("unknown body '{b}'")));
        }
    }
    if let Some(super::format::RawPoint::At(p)) = &t.point {
        length(p, "task.point")?;
    }
    if t.planar {
        let a = Vector3::from(t.axis).normalize();
        if (a - Vector3::z()).norm() > 1e-12 || t.translation[2] != 0.0 {
            return Err(FieldError::new(
                "task.planar",
                "a planar task rotates about +z and moves in x-y only; set planar = false",
            ));
        }
        Ok(TaskSpace::Planar)
    } else {
        Ok(TaskSpace::Spatial)
    }
}

/// The controller's settings: the task frame, the course and the law.
fn control_config(
    raw: &RawScenario,
    sys: &System,
    space: TaskSpace,
    communication_delays: Vec<usize>,
) -> Result<ControlConfig, FieldError> {
    let c = &raw.controller;
    if !(c.period.is_finite() && c.period > 0.0) {
        return Err(FieldError::new(
            "controller.period",
            "must be finite and > 0 s",
        ));
    }
    let rows = space.rows_count();
    if c.gain.len() != 1 && c.gain.len() != rows {
        return Err(FieldError::new(
            "controller.gain",
            format!(
                "needs 1 or {rows} entries (one per task row), got {}",
                c.gain.len()
            ),
        ));
    }
    finite(&c.gain, "controller.gain")?;
    if c.gain.iter().any(|&g| g > 0.0) {
        return Err(FieldError::new(
            "controller.gain",
            "Lambda must be <= 0 (the law adds -Lambda e); a positive entry makes the error grow",
        ));
    }
    if !(c.damping.is_finite() && c.damping >= 0.0) {
        return Err(FieldError::new(
            "controller.damping",
            "must be finite and >= 0",
        ));
    }
    // The error dynamics of the discrete law without delay are e(k+1) = (1 + T lambda) e(k):
    // a gain below -2/T makes the loop diverge at the sampling rate.
    let fastest = -2.0 / c.period;
    if let Some(g) = c.gain.iter().find(|&&g| g < fastest) {
        return Err(FieldError::new(
            "controller.gain",
            format!(
                "Lambda = {g:e} 1/s is below -2/T = {fastest:e} 1/s: the discrete loop \
                 e(k+1) = (1 + T Lambda) e(k) diverges"
            ),
        ));
    }
    if !(c.null_gain.is_finite() && c.null_gain.abs() <= 2.0 / c.period) {
        return Err(FieldError::new(
            "controller.null_gain",
            format!(
                "must be finite and at most 2/T = {:e} 1/s in magnitude (a gradient step beyond \
                 it overshoots every sample), got {}",
                2.0 / c.period,
                c.null_gain
            ),
        ));
    }
    if !(c.min_singular_value.is_finite() && c.min_singular_value >= 0.0) {
        return Err(FieldError::new(
            "controller.min_singular_value",
            "must be finite and >= 0",
        ));
    }
    let t = &raw.task;
    let body = t.body.as_ref().and_then(|b| sys.body_index(b)).unwrap_or(0);
    // The interest point: as written; by default the object's own centre of mass as written
    // (not the one the grasp links merged into it shift), another body's centre of mass;
    // `"merged_com"` the body's centre of mass as the model has it.
    let point = match t.point {
        Some(super::format::RawPoint::At(p)) => Vector3::from(p),
        Some(super::format::RawPoint::MergedCom(_)) => sys.bodies[body].com,
        None if body == 0 => Vector3::from(raw.object.com),
        None => sys.bodies[body].com,
    };
    let axis = Vector3::from(t.axis).normalize();
    let gain = (0..rows)
        .map(|i| {
            if c.gain.len() == 1 {
                c.gain[0]
            } else {
                c.gain[i]
            }
        })
        .collect();
    Ok(ControlConfig {
        task: InterestPoint { body, point },
        space,
        course: CourseSpec {
            translation: Vector3::from(t.translation),
            rotation: axis * t.rotation_deg.to_radians(),
            duration: t.duration,
        },
        period: c.period,
        gain,
        computation_delay: c.computation_delay,
        communication_delays,
        null_space: c.null_space,
        null_gain: c.null_gain,
        damping: c.damping,
        min_singular_value: c.min_singular_value,
    })
}
