//! Robots described in URDF: a URDF file (read with `urdf-rs`) becomes freefloat bodies and
//! joints, with the tree rooted at the *grasp link* (the link rigidly attached to the floating
//! object), while every joint coordinate keeps the URDF's sign and zero. The scenario's
//! `build` places the result on the object (`[[robot]] urdf = ...`).
//!
//! # Conventions
//!
//! * **URDF joints.** A joint's `<origin>` is the pose of the child link frame in the parent
//!   link frame at `q = 0`; `<axis>` is given in the joint frame, which is the child link frame:
//!   `X_child = X_parent * origin * M(axis, q)`. In freefloat's convention
//!   (`X_child = X_parent * parent_frame * M(q) * child_frame^-1`) a URDF joint between two
//!   unmerged links is `parent_frame = origin`, `child_frame = identity`. `rpy` is roll about
//!   x, then pitch about y, then yaw about z, all about fixed axes: `R = Rz(y) Ry(p) Rx(r)`.
//! * **URDF inertials.** `<inertial><origin xyz rpy>` gives the centre of mass (`xyz`) and the
//!   orientation `R` (`rpy`) of the frame the tensor is written in; in the link frame the
//!   tensor about the centre of mass is `R I R^T`. URDF's `ixy`, `ixz`, `iyz` are tensor
//!   entries (already the negated products of inertia). A link of mass 0 contributes no
//!   tensor: a non-zero one there (pybullet's fixed-base convention, a frame's placeholder) is
//!   dropped with a warning, since a body without mass has no rotational inertia either.
//! * **Merging.** Links joined by `fixed` joints, and by movable joints named in
//!   [`ImportOptions::lock`] (held at the given value), form one [`Body`]: masses summed, the
//!   centre of mass combined, tensors rotated into the body frame and moved to the common
//!   centre of mass with the parallel-axis theorem ([`combine`]), visuals carried over with
//!   their poses composed. The body frame is that of one of its links, which names the body
//!   (`<robot>/<link>`): the grasp link for body 0; for any other body the link nearest the
//!   URDF root, unless that link is massless and another link of the body has mass (so a
//!   massless `world` or `base_link` root fixed to a spacecraft disappears into it).
//!   [`ImportedRobot::links`] gives every link's body and pose in the body frame.
//! * **Re-rooting.** The moving joints on the path from the grasp link up to the URDF root are
//!   reversed exactly as `System::rerooted` does (`Joint::reversed`): parent and child
//!   swapped, `parent_frame` and `child_frame` swapped, axis negated. Since
//!   `M(-axis, q) = M(axis, q)^-1`, the reversed joint relates the same two bodies by the same
//!   coordinate value: **joint angles keep the URDF's signs and zeros**. Every other branch
//!   (fingers, a second tool) keeps its direction, and the URDF root becomes a free end.
//! * **Names.** Bodies are `<robot>/<link>`, joints `<robot>/<URDF joint name>`; the keys of
//!   [`ImportOptions::lock`] and [`ImportOptions::angles`] are plain URDF joint names.
//! * **Coordinate order.** First the moving joints of the path between the URDF root and the
//!   grasp link, in URDF order (from the root, i.e. the robot's own base, towards the grasp
//!   link); then the remaining moving joints (other branches) in URDF document order.
//!   `joints[i]` owns coordinate `i`.
//! * **Overrides and a bus.** [`ImportOptions::links`] replaces fields of a link's
//!   `<inertial>` in the parsed file before anything is checked or merged (the same as editing
//!   the file); [`ImportOptions::bus`] adds mass properties to the body holding the URDF root
//!   after merging, by the parallel-axis theorem ([`combine`]), given in the root link's frame.
//! * **Limits.** A revolute or prismatic joint's `<limit lower upper>` becomes its
//!   [`JointLimits::position`], a movable joint's `velocity` (when > 0) its
//!   [`JointLimits::velocity`], in SI; a continuous joint, or a `<limit>` missing or all zero,
//!   has no range. They play no part in the dynamics (the run reports or stops on them).
//! * **Units.** Option values are in user units, degrees for revolute and continuous joints,
//!   metres for prismatic ones; everything inside is SI.
//!
//! # Rules
//!
//! Every rejected input is a [`UrdfError`] naming the file, the element (`link 'x'`,
//! `joint 'y'`) and the rule: text that does not parse, duplicate names, a joint naming a
//! missing link, a link with two parents, a loop, several roots, an unknown grasp link, a
//! non-physical inertial (negative or non-finite mass, a tensor that is not finite, not
//! positive definite or breaks the triangle inequality), a floating, planar or spherical
//! joint, option keys naming no movable joint, a locked value outside the limits, a `links`
//! override naming no link or with an unphysical value, an unphysical bus. A massless link is
//! accepted (the scenario warns when a moving joint holds it), and so is a massless link with
//! a non-zero `<inertia>`: its tensor is dropped with a warning, or kept by
//! `placeholder_inertia = "keep"`. One floating joint is tolerated: the one joining a
//! massless, invisible URDF root such as `world` to the robot (a common way of saying "free
//! base"); root and joint are dropped with a warning, since freefloat's free-floating base is
//! implicit.

use super::read::MESH_MAX_BYTES;
use crate::model::{
    mesh_media_type, validate_part_inertia, Body, Joint, JointKind, JointLimits, Shape, Visual,
};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use urdf_rs::JointType;

/// Which rule a URDF broke (the message is in [`UrdfError`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UrdfErrorKind {
    /// The text is not XML, or not URDF as urdf-rs reads it.
    Parse,
    /// Two links or two joints share a name.
    DuplicateName,
    /// A joint names a link that is not defined.
    UnknownLink,
    /// A link is the child of two joints.
    TwoParents,
    /// The joints form a closed loop.
    Loop,
    /// More than one link (or none) has no parent.
    SeveralRoots,
    /// The grasp link is not a link of the file.
    UnknownGraspLink,
    /// A link's `<inertial>` is physically impossible or not finite.
    NonPhysicalInertia,
    /// A joint's description is unusable (non-finite origin, zero axis, inverted limits).
    InvalidJoint,
    /// A floating, planar or spherical joint.
    UnsupportedJoint,
    /// An `angles_deg` or `lock` key names no movable joint.
    UnknownJointKey,
    /// A locked value lies outside the joint's limits.
    LockOutOfLimits,
    /// A `links` override names no link of the file, or gives an unphysical value; or the
    /// `bus` is unphysical.
    InvalidOverride,
    /// An option value is unusable (not finite, a joint both locked and given an angle).
    InvalidOption,
    /// A `<visual>`'s geometry is unusable (a mesh scale of 0, a box edge that is not > 0).
    InvalidVisual,
}

/// Anything that makes a URDF unusable as a freefloat robot: the file, the element, the rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {element}: {rule}", file.display())]
pub struct UrdfError {
    /// The URDF file.
    pub file: PathBuf,
    /// The element at fault: `link 'x'`, `joint 'y'`, `links 'a', 'b'` or `document`.
    pub element: String,
    /// The rule broken, with the offending values.
    pub rule: String,
    /// Which rule.
    pub kind: UrdfErrorKind,
    /// The scenario option the error is about (`grasp_link`, `angles_deg`, `lock`,
    /// `links.<link>.mass`, `bus.inertia`), when it is the option rather than the file that is
    /// wrong.
    pub option: Option<String>,
}

impl UrdfError {
    fn new(
        file: &Path,
        kind: UrdfErrorKind,
        element: impl Into<String>,
        rule: impl Into<String>,
    ) -> Self {
        Self {
            file: file.to_path_buf(),
            element: element.into(),
            rule: rule.into(),
            kind,
            option: None,
        }
    }

    fn about(mut self, option: impl Into<String>) -> Self {
        self.option = Some(option.into());
        self
    }
}

/// What the importer is asked to do.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImportOptions {
    /// Prefix of every body and joint name (`<robot>/<name>`); empty: the URDF's
    /// `<robot name>`.
    pub robot_name: String,
    /// The link rigidly attached to the floating object: its body becomes body 0, the root of
    /// the tree.
    pub grasp_link: String,
    /// Movable joints held fixed, by URDF joint name, at the given value in user units (deg
    /// for revolute and continuous joints, m for prismatic ones). A locked joint is merged
    /// like a fixed joint and owns no coordinate.
    pub lock: BTreeMap<String, f64>,
    /// Initial values of movable joints, by URDF joint name, in user units (deg or m);
    /// joints not named start at 0.
    pub angles: BTreeMap<String, f64>,
    /// What to do with the `<inertia>` of a link whose `<mass>` is 0 (a placeholder).
    pub placeholder_inertia: PlaceholderInertia,
    /// Replacements of links' inertials, by URDF link name: each given field replaces the
    /// file's value before anything is checked or merged, exactly as if the file had been
    /// edited ([`LinkOverride`]).
    pub links: BTreeMap<String, LinkOverride>,
    /// A spacecraft bus added to the body holding the URDF root link ([`Bus`]).
    pub bus: Option<Bus>,
}

/// A replacement for (part of) a URDF link's `<inertial>`: the scenario's
/// `[robot.links.<link>]`. Each field given replaces the file's: `mass` its `<mass>`, `com` its
/// `<inertial><origin xyz>`, `inertia` its `<inertia>`, then taken about the centre of mass in
/// the link's own axes (the `<origin rpy>` set to zero). Fields not given keep the file's.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkOverride {
    /// Mass \[kg\].
    pub mass: Option<f64>,
    /// Centre of mass in the link frame \[m\].
    pub com: Option<Vector3<f64>>,
    /// Inertia tensor about the centre of mass in the link frame's axes \[kg m^2\].
    pub inertia: Option<Matrix3<f64>>,
}

/// A spacecraft bus: mass properties *added* to the body that holds the URDF root link (a
/// fixed-base arm's few-gram `world` or `base_link` becomes the spacecraft it is mounted on),
/// the tensors combined by the parallel-axis theorem. Given in the URDF root link's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bus {
    /// Mass \[kg\], > 0.
    pub mass: f64,
    /// Centre of mass in the URDF root link's frame \[m\].
    pub com: Vector3<f64>,
    /// Inertia tensor about the bus's own centre of mass, in the root link frame's axes
    /// \[kg m^2\]; positive semi-definite with the triangle inequality.
    pub inertia: Matrix3<f64>,
}

/// How a link with `<mass value="0">` and a non-zero `<inertia>` (a fixed-base or placeholder
/// convention) is read: the scenario's `placeholder_inertia` of a URDF robot.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PlaceholderInertia {
    /// As a massless link, its tensor dropped with a warning (the default: a body without
    /// mass has no rotational inertia).
    #[default]
    Drop,
    /// Its tensor kept, a rotational inertia with no mass added to the body it merges into,
    /// as Pinocchio reads it (no parallel-axis term: with no mass there is none). It must be
    /// positive semi-definite; a body left with such a tensor and no mass is refused.
    Keep,
}

impl ImportOptions {
    /// Options naming the robot and the grasp link, nothing locked, every angle 0.
    pub fn new(robot_name: impl Into<String>, grasp_link: impl Into<String>) -> Self {
        Self {
            robot_name: robot_name.into(),
            grasp_link: grasp_link.into(),
            ..Self::default()
        }
    }
}

/// Where a URDF link ended up: the body it belongs to and its pose in that body's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkPlacement {
    /// Index into [`ImportedRobot::bodies`].
    pub body: usize,
    /// Pose of the link frame in the body frame (identity for the link that names the body).
    pub pose: Isometry3<f64>,
}

/// A URDF robot as freefloat bodies and joints, rooted at the grasp link's body.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportedRobot {
    /// The robot name used as prefix.
    pub name: String,
    /// The bodies, parents first: body 0 is the grasp link's body (in the grasp link's frame),
    /// then a depth-first walk of the re-rooted tree, children in coordinate order (so the
    /// path to the robot's base comes before other branches).
    pub bodies: Vec<Body>,
    /// The body holding the URDF root link (after a dropped `world`): the robot's own base
    /// spacecraft. It is 0 when the grasp link is rigidly attached to the root.
    pub base: usize,
    /// The joints in coordinate order: `joints[i]` owns coordinate `i`; parent and child index
    /// [`ImportedRobot::bodies`].
    pub joints: Vec<Joint>,
    /// The URDF joint names in coordinate order (`joints[i].name` is `<robot>/joint_order[i]`).
    pub joint_order: Vec<String>,
    /// Initial coordinates (SI: rad, m) in coordinate order.
    pub initial_q: Vec<f64>,
    /// Initial coordinates as written (deg, m) in coordinate order.
    pub initial_written: Vec<f64>,
    /// Every URDF link kept: its body and its pose in that body's frame.
    pub links: BTreeMap<String, LinkPlacement>,
    /// For each body, the URDF link that names it (and whose frame is the body frame).
    pub body_links: Vec<String>,
    /// Things accepted but worth a look (ignored mimic tags, missing limits, meshes that
    /// cannot be drawn, a dropped `world` root), each naming the element.
    pub warnings: Vec<String>,
}

/// Imports the URDF `urdf_text` (read from `file`, used in messages and to resolve relative
/// mesh paths) as a freefloat robot rooted at `opts.grasp_link`.
pub fn import(
    urdf_text: &str,
    file: &Path,
    opts: &ImportOptions,
) -> Result<ImportedRobot, UrdfError> {
    check_nesting(urdf_text)
        .map_err(|rule| UrdfError::new(file, UrdfErrorKind::Parse, "document", rule))?;
    let mut robot = urdf_rs::read_from_string(urdf_text).map_err(|e| {
        UrdfError::new(
            file,
            UrdfErrorKind::Parse,
            "document",
            format!("not a valid URDF document: {e}"),
        )
    })?;
    apply_link_overrides(&mut robot, file, &opts.links)?;
    if let Some(bus) = &opts.bus {
        check_bus(bus, file)?;
    }
    let robot = robot;
    let mut warnings = Vec::new();
    let tree = Tree::build(&robot, file, &mut warnings)?;
    let grasp = *tree
        .link_index
        .get(opts.grasp_link.as_str())
        .filter(|&&l| tree.active_link[l])
        .ok_or_else(|| {
            let known: Vec<&str> = tree
                .order
                .iter()
                .map(|&l| robot.links[l].name.as_str())
                .collect();
            UrdfError::new(
                file,
                UrdfErrorKind::UnknownGraspLink,
                format!("link '{}'", opts.grasp_link),
                format!(
                    "not a link of the file (links: {}): grasp_link must name the link rigidly \
                     attached to the floating object",
                    known.join(", ")
                ),
            )
            .about("grasp_link")
        })?;
    for &l in &tree.order {
        check_link(
            &robot.links[l],
            file,
            opts.placeholder_inertia,
            &mut warnings,
        )?;
    }
    for j in (0..robot.joints.len()).filter(|&j| tree.active_joint[j]) {
        check_joint(&robot.joints[j], file, &mut warnings)?;
    }
    let name = if opts.robot_name.is_empty() {
        robot.name.clone()
    } else {
        opts.robot_name.clone()
    };
    if name.is_empty() {
        return Err(UrdfError::new(
            file,
            UrdfErrorKind::InvalidOption,
            "<robot>",
            "no robot name given and the URDF's <robot> has none: bodies and joints are named \
             <robot>/<name>",
        ));
    }
    let motions = joint_motions(&robot, &tree, opts, file)?;
    Builder {
        robot: &robot,
        tree: &tree,
        motions: &motions,
        file,
        name,
        warnings,
        placeholder: opts.placeholder_inertia,
    }
    .build(grasp, opts)
}

/// Applies the scenario's `links` overrides to the parsed file, after checking each: the link
/// exists (not a dropped `world` either: that is checked once the tree is known, see
/// [`Tree::build`]), the mass finite and >= 0, the centre of mass finite, the tensor finite,
/// positive semi-definite and obeying the triangle inequality. The result is then checked as
/// any link of the file is ([`check_link`]).
fn apply_link_overrides(
    robot: &mut urdf_rs::Robot,
    file: &Path,
    links: &BTreeMap<String, LinkOverride>,
) -> Result<(), UrdfError> {
    for (name, o) in links {
        let element = format!("link '{name}'");
        let err = |field: &str, rule: String| {
            UrdfError::new(file, UrdfErrorKind::InvalidOverride, element.clone(), rule)
                .about(format!("links.{name}{field}"))
        };
        let Some(link) = robot.links.iter_mut().find(|l| l.name == *name) else {
            let known: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
            return Err(err(
                "",
                format!(
                    "names no link of the file (links: {}): the keys of [robot.links] are URDF \
                     link names",
                    known.join(", ")
                ),
            ));
        };
        if let Some(m) = o.mass {
            if !m.is_finite() || m < 0.0 {
                return Err(err(".mass", format!("must be finite and >= 0 kg, got {m}")));
            }
            link.inertial.mass.value = m;
        }
        if let Some(c) = o.com {
            if !c.iter().all(|x| x.is_finite()) {
                return Err(err(
                    ".com",
                    format!("must be finite, got [{}, {}, {}]", c.x, c.y, c.z),
                ));
            }
            link.inertial.origin.xyz = urdf_rs::Vec3([c.x, c.y, c.z]);
        }
        if let Some(i) = o.inertia {
            if !i.iter().all(|x| x.is_finite()) {
                return Err(err(".inertia", "must be finite".into()));
            }
            validate_part_inertia(&i).map_err(|rule| err(".inertia", rule))?;
            link.inertial.origin.rpy = urdf_rs::Vec3([0.0; 3]);
            link.inertial.inertia = urdf_rs::Inertia {
                ixx: i[(0, 0)],
                ixy: i[(0, 1)],
                ixz: i[(0, 2)],
                iyy: i[(1, 1)],
                iyz: i[(1, 2)],
                izz: i[(2, 2)],
            };
        }
    }
    Ok(())
}

/// Checks a bus: mass finite and > 0, centre of mass finite, tensor finite, positive
/// semi-definite and obeying the triangle inequality (the body it joins is checked as every
/// body is, by the model).
fn check_bus(bus: &Bus, file: &Path) -> Result<(), UrdfError> {
    let err = |field: &str, rule: String| {
        UrdfError::new(file, UrdfErrorKind::InvalidOverride, "bus", rule)
            .about(format!("bus.{field}"))
    };
    if !bus.mass.is_finite() || bus.mass <= 0.0 {
        return Err(err(
            "mass",
            format!(
                "must be finite and > 0 kg, got {} (a bus adds mass to the URDF root's body)",
                bus.mass
            ),
        ));
    }
    if !bus.com.iter().all(|x| x.is_finite()) {
        return Err(err("com", "must be finite".into()));
    }
    if !bus.inertia.iter().all(|x| x.is_finite()) {
        return Err(err("inertia", "must be finite".into()));
    }
    validate_part_inertia(&bus.inertia).map_err(|rule| err("inertia", rule))
}

/// Deepest element nesting a URDF may have. A URDF nests 5 deep (`robot`, `link`, `visual`,
/// `geometry`, `mesh`), a `<gazebo>` extension a few more; the XML parser recurses once per
/// level, so a document nested thousands deep (16 000 levels are 113 kB) would overflow the
/// stack and abort the process instead of failing.
pub const MAX_XML_DEPTH: usize = 64;

/// Refuses XML whose elements nest more than [`MAX_XML_DEPTH`] deep, before the parser sees it:
/// one pass over the text counting open and close tags (comments, CDATA, processing
/// instructions and declarations skipped, `>` inside quoted attribute values ignored). It
/// judges nesting only; everything else (a tag never closed, bad syntax) is the parser's to
/// report.
fn check_nesting(text: &str) -> Result<(), String> {
    let b = text.as_bytes();
    let find = |from: usize, pat: &[u8]| {
        b.get(from..)
            .and_then(|rest| rest.windows(pat.len()).position(|w| w == pat))
            .map(|p| from + p + pat.len())
    };
    let mut depth = 0usize;
    let mut i = 0;
    while let Some(p) = b.get(i..).and_then(|r| r.iter().position(|&c| c == b'<')) {
        let at = i + p;
        let rest = &b[at..];
        let end = if rest.starts_with(b"<!--") {
            find(at + 4, b"-->")
        } else if rest.starts_with(b"<![CDATA[") {
            find(at + 9, b"]]>")
        } else if rest.starts_with(b"<?") {
            find(at + 2, b"?>")
        } else if rest.starts_with(b"<!") {
            // A declaration; a DOCTYPE's internal subset may hold '>' inside brackets.
            let mut brackets = 0usize;
            rest.iter()
                .position(|&c| {
                    match c {
                        b'[' => brackets += 1,
                        b']' => brackets = brackets.saturating_sub(1),
                        b'>' if brackets == 0 => return true,
                        _ => {}
                    }
                    false
                })
                .map(|q| at + q + 1)
        } else {
            // A start or end tag: up to the '>' outside quotes.
            let mut quote = None;
            let close = rest.iter().position(|&c| {
                match (quote, c) {
                    (None, b'"' | b'\'') => quote = Some(c),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => return true,
                    _ => {}
                }
                false
            });
            if let Some(q) = close {
                if rest.get(1) == Some(&b'/') {
                    depth = depth.saturating_sub(1);
                } else if rest[q - 1] != b'/' {
                    depth += 1;
                    if depth > MAX_XML_DEPTH {
                        let line = 1 + b[..at].iter().filter(|&&c| c == b'\n').count();
                        return Err(format!(
                            "elements nest more than {MAX_XML_DEPTH} deep (line {line}): a URDF \
                             nests 5 deep (robot, link, visual, geometry, mesh), and a deeper \
                             document is refused before it is parsed"
                        ));
                    }
                }
            }
            close.map(|q| at + q + 1)
        };
        match end {
            Some(e) => i = e,
            // Unterminated: the parser says what is wrong.
            None => break,
        }
    }
    Ok(())
}

/// The validated topology of the URDF: every link has at most one parent, one root, no loop.
struct Tree {
    link_index: HashMap<String, usize>,
    /// Parent and child link of each joint.
    joint_links: Vec<(usize, usize)>,
    /// For each link, the joint whose child it is.
    parent_joint: Vec<Option<usize>>,
    /// Links kept (all but a dropped `world` root).
    active_link: Vec<bool>,
    /// Joints kept (all but a dropped floating joint).
    active_joint: Vec<bool>,
    /// Kept links, parents first (depth-first from the root, children in document order).
    order: Vec<usize>,
}

impl Tree {
    fn build(
        robot: &urdf_rs::Robot,
        file: &Path,
        warnings: &mut Vec<String>,
    ) -> Result<Self, UrdfError> {
        let nl = robot.links.len();
        let mut link_index = HashMap::new();
        for (i, link) in robot.links.iter().enumerate() {
            if link_index.insert(link.name.clone(), i).is_some() {
                return Err(UrdfError::new(
                    file,
                    UrdfErrorKind::DuplicateName,
                    format!("link '{}'", link.name),
                    "defined twice: link names must be unique",
                ));
            }
        }
        let mut seen = HashMap::new();
        let mut joint_links = Vec::with_capacity(robot.joints.len());
        let mut parent_joint: Vec<Option<usize>> = vec![None; nl];
        let mut children = vec![Vec::new(); nl];
        for (j, joint) in robot.joints.iter().enumerate() {
            let element = format!("joint '{}'", joint.name);
            if seen.insert(joint.name.as_str(), j).is_some() {
                return Err(UrdfError::new(
                    file,
                    UrdfErrorKind::DuplicateName,
                    element,
                    "defined twice: joint names must be unique",
                ));
            }
            let find = |link: &str, role: &str| {
                link_index.get(link).copied().ok_or_else(|| {
                    UrdfError::new(
                        file,
                        UrdfErrorKind::UnknownLink,
                        element.clone(),
                        format!(
                            "its {role} link '{link}' is not defined: every joint must connect \
                             two links of the file"
                        ),
                    )
                })
            };
            let p = find(&joint.parent.link, "parent")?;
            let c = find(&joint.child.link, "child")?;
            if let Some(first) = parent_joint[c] {
                return Err(UrdfError::new(
                    file,
                    UrdfErrorKind::TwoParents,
                    format!("link '{}'", robot.links[c].name),
                    format!(
                        "the child of both joint '{}' and joint '{}': a link hangs from one \
                         joint (URDF describes a tree)",
                        robot.joints[first].name, joint.name
                    ),
                ));
            }
            parent_joint[c] = Some(j);
            children[p].push(j);
            joint_links.push((p, c));
        }
        // Every link has at most one parent, so following parents from any link either
        // reaches a root or runs round a loop. Each link is walked once: a walk stops at a link
        // an earlier walk cleared (`done`), and a link met twice in the current walk (`on`,
        // with its place in `path`) closes a loop, so the check is linear in the links (a
        // walk per link with a search of its path was cubic in a long chain).
        let mut done = vec![false; nl];
        let mut on: Vec<Option<usize>> = vec![None; nl];
        let mut path = Vec::new();
        for start in 0..nl {
            path.clear();
            let mut l = start;
            loop {
                if done[l] {
                    break;
                }
                if let Some(pos) = on[l] {
                    let mut cycle: Vec<&str> = path[pos..]
                        .iter()
                        .map(|&x: &usize| robot.links[x].name.as_str())
                        .collect();
                    cycle.push(&robot.links[l].name);
                    return Err(UrdfError::new(
                        file,
                        UrdfErrorKind::Loop,
                        format!("link '{}'", robot.links[l].name),
                        format!(
                            "lies on a loop of joints ({}, child to parent): URDF describes a \
                             tree, closed chains are not supported",
                            cycle.join(" -> ")
                        ),
                    ));
                }
                on[l] = Some(path.len());
                path.push(l);
                match parent_joint[l] {
                    Some(j) => l = joint_links[j].0,
                    None => break,
                }
            }
            for &x in &path {
                done[x] = true;
                on[x] = None;
            }
        }
        // Without a loop, no root at all means no link at all.
        let roots: Vec<usize> = (0..nl).filter(|&l| parent_joint[l].is_none()).collect();
        if roots.len() != 1 {
            let (element, rule) = if roots.is_empty() {
                ("document".to_string(), "has no <link>".to_string())
            } else {
                let names: Vec<String> = roots
                    .iter()
                    .map(|&l| format!("'{}'", robot.links[l].name))
                    .collect();
                (
                    format!("links {}", names.join(", ")),
                    "none has a parent joint: a URDF has exactly one root link, the others \
                     must hang from it"
                        .to_string(),
                )
            };
            return Err(UrdfError::new(
                file,
                UrdfErrorKind::SeveralRoots,
                element,
                rule,
            ));
        }
        let mut root = roots[0];
        let mut active_link = vec![true; nl];
        let mut active_joint = vec![true; robot.joints.len()];
        // A massless, invisible root joined to the robot by its only joint, a floating one,
        // says "free base": drop both.
        if let [j] = children[root][..] {
            let r = &robot.links[root];
            if robot.joints[j].joint_type == JointType::Floating
                && r.inertial.mass.value == 0.0
                && r.visual.is_empty()
                && r.collision.is_empty()
            {
                active_link[root] = false;
                active_joint[j] = false;
                warnings.push(format!(
                    "link '{}' and floating joint '{}' dropped: a massless root joined by a \
                     floating joint only says that the base floats, which freefloat assumes",
                    r.name, robot.joints[j].name
                ));
                root = joint_links[j].1;
            }
        }
        let mut order = Vec::with_capacity(nl);
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            order.push(l);
            for &j in children[l].iter().rev() {
                stack.push(joint_links[j].1);
            }
        }
        Ok(Self {
            link_index,
            joint_links,
            parent_joint: (0..nl)
                .map(|l| parent_joint[l].filter(|&j| active_joint[j]))
                .collect(),
            active_link,
            active_joint,
            order,
        })
    }
}

/// Checks a link's `<inertial>`: finite, mass >= 0, and either massive with a positive
/// semi-definite tensor obeying the triangle inequality (the model's `validate_part_inertia`:
/// a point mass, such as Baxter's 0.1 g grippers with an all-zero tensor, or a thin rod, is
/// physical; the body a link ends up in, merged across fixed joints, must still be positive
/// definite, which the model checks) or massless. A massless link's tensor is not read ([`link_inertia`]): one that
/// is not zero (pybullet's fixed-base convention, a frame's placeholder) is a warning.
fn check_link(
    link: &urdf_rs::Link,
    file: &Path,
    placeholder: PlaceholderInertia,
    warnings: &mut Vec<String>,
) -> Result<(), UrdfError> {
    let err = |rule: String| {
        UrdfError::new(
            file,
            UrdfErrorKind::NonPhysicalInertia,
            format!("link '{}'", link.name),
            rule,
        )
    };
    let inertial = &link.inertial;
    let m = inertial.mass.value;
    if !m.is_finite() || m < 0.0 {
        return Err(err(format!(
            "<inertial><mass> must be finite and >= 0 kg, got {m}"
        )));
    }
    if !pose_is_finite(&inertial.origin) {
        return Err(err("<inertial><origin> must be finite".into()));
    }
    let i = inertia_matrix(&inertial.inertia);
    if !i.iter().all(|x| x.is_finite()) {
        return Err(err("<inertial><inertia> must be finite".into()));
    }
    if m == 0.0 {
        if i != Matrix3::zeros() && placeholder == PlaceholderInertia::Drop {
            warnings.push(format!(
                "link '{}': <mass> is 0 but <inertia> is not zero (a fixed-base or placeholder \
                 convention): read as a massless link, its inertia dropped (a body without mass \
                 has none; placeholder_inertia = \"keep\" keeps it, as Pinocchio does); give it \
                 a mass if it is a body",
                link.name
            ));
        } else if i != Matrix3::zeros() {
            validate_part_inertia(&i)
                .map_err(|rule| err(format!("<inertial><inertia> (kept): {rule}")))?;
        }
    } else {
        validate_part_inertia(&i).map_err(|rule| err(format!("<inertial><inertia>: {rule}")))?;
    }
    for (k, v) in link.visual.iter().enumerate() {
        if !pose_is_finite(&v.origin) {
            return Err(err(format!("<visual> {k}: <origin> must be finite")));
        }
        check_visual(&v.geometry).map_err(|rule| {
            UrdfError::new(
                file,
                UrdfErrorKind::InvalidVisual,
                format!("link '{}'", link.name),
                format!("<visual> {k}: {rule}"),
            )
        })?;
    }
    Ok(())
}

/// Checks a visual's geometry, naming the attribute at fault: a mesh's `scale` finite and
/// non-zero; a box's `size`, a cylinder's or sphere's `radius` and `length` finite, > 0 and at
/// most the model's length bound (a capsule's `length` may be 0).
fn check_visual(g: &urdf_rs::Geometry) -> Result<(), String> {
    use crate::model::limits::MAX_LENGTH;
    let positive = |x: f64| x.is_finite() && x > 0.0 && x <= MAX_LENGTH;
    let bad = |what: &str, got: String| {
        Err(format!(
            "{what} must be finite, > 0 m and <= {MAX_LENGTH:e} m, got {got}"
        ))
    };
    match g {
        urdf_rs::Geometry::Mesh { scale: Some(s), .. }
            if !s.0.iter().all(|x| x.is_finite() && *x != 0.0) =>
        {
            Err(format!(
                "<mesh scale>: must be finite and non-zero, got {:?}",
                s.0
            ))
        }
        urdf_rs::Geometry::Box { size } if !size.0.iter().all(|&x| positive(x)) => {
            bad("<box size>", format!("{:?}", size.0))
        }
        urdf_rs::Geometry::Cylinder { radius, .. } | urdf_rs::Geometry::Sphere { radius }
            if !positive(*radius) =>
        {
            bad("radius", radius.to_string())
        }
        urdf_rs::Geometry::Capsule { radius, .. } if !positive(*radius) => {
            bad("radius", radius.to_string())
        }
        urdf_rs::Geometry::Cylinder { length, .. } if !positive(*length) => {
            bad("length", length.to_string())
        }
        urdf_rs::Geometry::Capsule { length, .. }
            if !(length.is_finite() && (0.0..=MAX_LENGTH).contains(length)) =>
        {
            Err(format!(
                "length must be finite, >= 0 m and <= {MAX_LENGTH:e} m, got {length}"
            ))
        }
        _ => Ok(()),
    }
}

/// Checks a joint: finite origin; for movable joints a finite non-zero axis and ordered limits;
/// the joint type supported.
fn check_joint(
    joint: &urdf_rs::Joint,
    file: &Path,
    warnings: &mut Vec<String>,
) -> Result<(), UrdfError> {
    let element = format!("joint '{}'", joint.name);
    let err =
        |rule: String| UrdfError::new(file, UrdfErrorKind::InvalidJoint, element.clone(), rule);
    match joint.joint_type {
        JointType::Floating | JointType::Planar | JointType::Spherical => {
            return Err(UrdfError::new(
                file,
                UrdfErrorKind::UnsupportedJoint,
                element.clone(),
                format!(
                    "type {} is not supported: only revolute, continuous, prismatic and fixed \
                     joints are (a free-floating base is implicit in freefloat)",
                    type_name(&joint.joint_type)
                ),
            ));
        }
        JointType::Fixed => {}
        JointType::Revolute | JointType::Continuous | JointType::Prismatic => {
            let a = Vector3::from(joint.axis.xyz.0);
            if !a.iter().all(|x| x.is_finite()) || a.norm() < 1e-12 {
                return Err(err("<axis xyz> must be a finite, non-zero vector".into()));
            }
            if joint.joint_type != JointType::Continuous {
                let l = &joint.limit;
                if l.lower.is_nan() || l.upper.is_nan() || l.lower > l.upper {
                    return Err(err(format!(
                        "<limit lower=\"{}\" upper=\"{}\">: lower must not exceed upper",
                        l.lower, l.upper
                    )));
                }
                if missing_limit(joint) {
                    warnings.push(format!(
                        "joint '{}' ({}) has no <limit> (or an all-zero one): urdfdom would \
                         reject it; taken as unlimited",
                        joint.name,
                        type_name(&joint.joint_type)
                    ));
                }
            }
        }
    }
    if !pose_is_finite(&joint.origin) {
        return Err(err("<origin> must be finite".into()));
    }
    Ok(())
}

/// urdf-rs fills a missing `<limit>` of a pre-1.2 URDF with zeros.
fn missing_limit(joint: &urdf_rs::Joint) -> bool {
    joint.limit == urdf_rs::JointLimit::default()
}

/// The position limits `(lower, upper)` of a movable joint in SI, `None` for continuous (or
/// limit-less) joints.
fn limits_of(joint: &urdf_rs::Joint) -> Option<(f64, f64)> {
    match joint.joint_type {
        JointType::Revolute | JointType::Prismatic if !missing_limit(joint) => {
            Some((joint.limit.lower, joint.limit.upper))
        }
        _ => None,
    }
}

/// The rate limit of a movable joint in SI (`<limit velocity>`, rad/s or m/s); `None` when it
/// is 0 or absent: URDF requires the attribute, and many files write 0 for "not given" (a
/// joint that may not move at all would be a fixed joint).
fn rate_limit_of(joint: &urdf_rs::Joint) -> Option<f64> {
    let v = joint.limit.velocity;
    (is_movable(&joint.joint_type) && v.is_finite() && v > 0.0).then_some(v)
}

/// The URDF spelling of a joint type.
fn type_name(t: &JointType) -> &'static str {
    match t {
        JointType::Revolute => "revolute",
        JointType::Continuous => "continuous",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
        JointType::Floating => "floating",
        JointType::Planar => "planar",
        JointType::Spherical => "spherical",
    }
}

fn is_movable(t: &JointType) -> bool {
    matches!(
        t,
        JointType::Revolute | JointType::Continuous | JointType::Prismatic
    )
}

/// The model's kind of a movable URDF joint: revolute and continuous rotate, prismatic slides.
fn kind_of(t: &JointType) -> JointKind {
    if *t == JointType::Prismatic {
        JointKind::Prismatic
    } else {
        JointKind::Revolute
    }
}

/// What each kept joint does after the options are applied.
#[derive(Debug, Clone, Copy)]
enum Motion {
    /// Dropped (the floating joint of a dropped `world` root).
    Dropped,
    /// Rigid: a fixed joint, or a locked one with its motion folded into the placement. The
    /// child link's pose in the parent link's frame.
    Rigid(Isometry3<f64>),
    /// A coordinate of its own.
    Moving {
        kind: JointKind,
        axis: Unit<Vector3<f64>>,
    },
}

/// Validates the `lock` and `angles_deg` keys and decides what every joint does.
fn joint_motions(
    robot: &urdf_rs::Robot,
    tree: &Tree,
    opts: &ImportOptions,
    file: &Path,
) -> Result<Vec<Motion>, UrdfError> {
    let by_name: HashMap<&str, usize> = robot
        .joints
        .iter()
        .enumerate()
        .filter(|&(j, _)| tree.active_joint[j])
        .map(|(j, joint)| (joint.name.as_str(), j))
        .collect();
    let movable = |option: &'static str, key: &str| -> Result<usize, UrdfError> {
        let unknown = |rule: String| {
            UrdfError::new(
                file,
                UrdfErrorKind::UnknownJointKey,
                format!("joint '{key}'"),
                rule,
            )
            .about(option)
        };
        match by_name.get(key) {
            None => Err(unknown(format!(
                "names no joint of the URDF: the keys of {option} are URDF joint names of \
                 revolute, continuous or prismatic joints"
            ))),
            Some(&j) if !is_movable(&robot.joints[j].joint_type) => Err(unknown(format!(
                "is a {} joint, not a movable one (revolute, continuous, prismatic): {option} \
                 cannot name it",
                type_name(&robot.joints[j].joint_type)
            ))),
            Some(&j) => Ok(j),
        }
    };
    let invalid = |option: &'static str, key: &str, rule: &str| {
        UrdfError::new(
            file,
            UrdfErrorKind::InvalidOption,
            format!("joint '{key}'"),
            rule.to_string(),
        )
        .about(option)
    };
    for (key, &value) in &opts.angles {
        let j = movable("angles_deg", key)?;
        if !value.is_finite() {
            return Err(invalid("angles_deg", key, "the value must be finite"));
        }
        let kind = kind_of(&robot.joints[j].joint_type);
        super::build::check_coordinate(kind.from_user(value), value, kind.user_unit())
            .map_err(|rule| invalid("angles_deg", key, &rule))?;
        if opts.lock.contains_key(key) {
            return Err(invalid(
                "angles_deg",
                key,
                "the joint is also locked: give its value in lock only",
            ));
        }
    }
    let mut locked = HashMap::new();
    for (key, &value) in &opts.lock {
        let j = movable("lock", key)?;
        if !value.is_finite() {
            return Err(invalid("lock", key, "the value must be finite"));
        }
        let joint = &robot.joints[j];
        let kind = kind_of(&joint.joint_type);
        let q = kind.from_user(value);
        if let Some((lower, upper)) = limits_of(joint) {
            let tol = 1e-9 * (1.0 + q.abs());
            if q < lower - tol || q > upper + tol {
                let unit = kind.user_unit();
                let user = |x: f64| x / kind.from_user(1.0);
                return Err(UrdfError::new(
                    file,
                    UrdfErrorKind::LockOutOfLimits,
                    format!("joint '{key}'"),
                    format!(
                        "lock value {value} {unit} is outside the joint's limits [{}, {}] \
                         {unit}: a locked joint must be held within its range",
                        user(lower),
                        user(upper)
                    ),
                )
                .about("lock"));
            }
        }
        locked.insert(j, q);
    }
    // A mimic joint is one coordinate with the joint it follows, which freefloat does not
    // couple: moved as an independent coordinate it would move the wrong way (coupled fingers
    // the same way instead of opposite). Refused by name unless locked (then it is rigid, and
    // its <mimic> says nothing).
    for (j, joint) in robot.joints.iter().enumerate() {
        let Some(m) = joint.mimic.as_ref() else {
            continue;
        };
        if !tree.active_joint[j] || !is_movable(&joint.joint_type) || locked.contains_key(&j) {
            continue;
        }
        return Err(UrdfError::new(
            file,
            UrdfErrorKind::UnsupportedJoint,
            format!("joint '{}'", joint.name),
            format!(
                "<mimic joint=\"{}\" multiplier=\"{}\" offset=\"{}\">: a mimic joint moves with \
                 the joint it follows, and freefloat does not couple coordinates; lock it (`lock \
                 = {{ {} = value }}`, as a gripper's fingers are held open) or remove the \
                 <mimic> tag to make it a coordinate of its own",
                m.joint,
                m.multiplier.unwrap_or(1.0),
                m.offset.unwrap_or(0.0),
                joint.name
            ),
        )
        .about("lock"));
    }
    Ok(robot
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            if !tree.active_joint[j] {
                return Motion::Dropped;
            }
            let origin = pose_isometry(&joint.origin);
            if joint.joint_type == JointType::Fixed {
                return Motion::Rigid(origin);
            }
            let kind = kind_of(&joint.joint_type);
            let axis = Unit::new_normalize(Vector3::from(joint.axis.xyz.0));
            match locked.get(&j) {
                Some(&q) => Motion::Rigid(origin * kind.motion(&axis, q)),
                None => Motion::Moving { kind, axis },
            }
        })
        .collect())
}

/// A set of links joined by rigid joints: one future body.
struct Group {
    /// The link nearest the URDF root (its parent joint is moving, or it is the root).
    top: usize,
    /// The link whose frame is the body frame and whose name names the body.
    rep: usize,
    /// Member links, parents first.
    links: Vec<usize>,
}

struct Builder<'a> {
    robot: &'a urdf_rs::Robot,
    tree: &'a Tree,
    motions: &'a [Motion],
    file: &'a Path,
    name: String,
    warnings: Vec<String>,
    placeholder: PlaceholderInertia,
}

impl Builder<'_> {
    fn build(mut self, grasp: usize, opts: &ImportOptions) -> Result<ImportedRobot, UrdfError> {
        let robot = self.robot;
        let tree = self.tree;
        let nl = robot.links.len();

        // Groups of rigidly joined links, and each link's pose in its group's top link frame.
        let mut group_of = vec![usize::MAX; nl];
        let mut in_top = vec![Isometry3::identity(); nl];
        let mut groups: Vec<Group> = Vec::new();
        for &l in &tree.order {
            let rigid = tree.parent_joint[l].and_then(|j| match self.motions[j] {
                Motion::Rigid(x) => Some((j, x)),
                _ => None,
            });
            match rigid {
                Some((j, x)) => {
                    let p = tree.joint_links[j].0;
                    group_of[l] = group_of[p];
                    in_top[l] = in_top[p] * x;
                    groups[group_of[p]].links.push(l);
                }
                None => {
                    group_of[l] = groups.len();
                    groups.push(Group {
                        top: l,
                        rep: l,
                        links: vec![l],
                    });
                }
            }
        }
        let mass = |l: usize| robot.links[l].inertial.mass.value;
        for (g, group) in groups.iter_mut().enumerate() {
            group.rep = if g == group_of[grasp] {
                grasp
            } else if mass(group.top) > 0.0 {
                group.top
            } else {
                group
                    .links
                    .iter()
                    .copied()
                    .find(|&l| mass(l) > 0.0)
                    .unwrap_or(group.top)
            };
        }
        // Each link's pose in its body frame (the group's representative link frame).
        let in_body: Vec<Isometry3<f64>> = (0..nl)
            .map(|l| {
                if group_of[l] == usize::MAX {
                    Isometry3::identity()
                } else {
                    in_top[groups[group_of[l]].rep].inverse() * in_top[l]
                }
            })
            .collect();

        // The moving joints from the grasp group up to the root group, grasp side first.
        let mut path = Vec::new();
        let mut g = group_of[grasp];
        while let Some(j) = tree.parent_joint[groups[g].top] {
            path.push(j);
            g = group_of[tree.joint_links[j].0];
        }
        let mut on_path = vec![false; robot.joints.len()];
        for &j in &path {
            on_path[j] = true;
        }
        let mut coords: Vec<usize> = path.iter().rev().copied().collect();
        coords.extend(
            (0..robot.joints.len())
                .filter(|&j| !on_path[j] && matches!(self.motions[j], Motion::Moving { .. })),
        );

        // Joints in the new direction, between groups (re-indexed to bodies below); those on
        // the path from the grasp to the URDF root are reversed (`Joint::reversed`).
        let mut joints: Vec<Joint> = Vec::with_capacity(coords.len());
        for &j in &coords {
            let Motion::Moving { kind, axis } = self.motions[j] else {
                unreachable!("coordinates are moving joints")
            };
            let (pl, cl) = tree.joint_links[j];
            let urdf_direction = Joint {
                name: format!("{}/{}", self.name, robot.joints[j].name),
                kind,
                parent: group_of[pl],
                child: group_of[cl],
                parent_frame: in_body[pl] * pose_isometry(&robot.joints[j].origin),
                child_frame: in_body[cl],
                axis,
                limits: JointLimits {
                    position: limits_of(&robot.joints[j]),
                    velocity: rate_limit_of(&robot.joints[j]),
                },
            };
            joints.push(if on_path[j] {
                urdf_direction.reversed()
            } else {
                urdf_direction
            });
        }
        // Body order: depth first from the grasp group, children in coordinate order.
        let mut kids = vec![Vec::new(); groups.len()];
        for joint in &joints {
            kids[joint.parent].push(joint.child);
        }
        let mut body_of_group = vec![usize::MAX; groups.len()];
        let mut group_order = Vec::with_capacity(groups.len());
        let mut stack = vec![group_of[grasp]];
        while let Some(g) = stack.pop() {
            body_of_group[g] = group_order.len();
            group_order.push(g);
            for &c in kids[g].iter().rev() {
                stack.push(c);
            }
        }
        debug_assert_eq!(group_order.len(), groups.len(), "the groups form a tree");
        for joint in &mut joints {
            joint.parent = body_of_group[joint.parent];
            joint.child = body_of_group[joint.child];
        }

        let mut bodies: Vec<Body> = group_order
            .iter()
            .map(|&g| self.body(&groups[g], &in_body))
            .collect();
        if let Some(bus) = &opts.bus {
            let root = tree.order[0];
            add_bus(
                &mut bodies[body_of_group[group_of[root]]],
                bus,
                &in_body[root],
            );
        }

        let mut initial_q = Vec::with_capacity(coords.len());
        let mut initial_written = Vec::with_capacity(coords.len());
        for &j in &coords {
            let joint = &robot.joints[j];
            let kind = kind_of(&joint.joint_type);
            let written = opts.angles.get(&joint.name).copied().unwrap_or(0.0);
            let q = kind.from_user(written);
            if let Some((lower, upper)) = limits_of(joint) {
                if q < lower || q > upper {
                    let unit = kind.user_unit();
                    let user = |x: f64| x / kind.from_user(1.0);
                    self.warnings.push(format!(
                        "joint '{}': initial value {written} {unit} is outside its limits \
                         [{}, {}] {unit}",
                        joint.name,
                        user(lower),
                        user(upper)
                    ));
                }
            }
            initial_q.push(q);
            initial_written.push(written);
        }
        let links = tree
            .order
            .iter()
            .map(|&l| {
                (
                    robot.links[l].name.clone(),
                    LinkPlacement {
                        body: body_of_group[group_of[l]],
                        pose: in_body[l],
                    },
                )
            })
            .collect();
        Ok(ImportedRobot {
            name: self.name,
            base: body_of_group[group_of[tree.order[0]]],
            body_links: group_order
                .iter()
                .map(|&g| robot.links[groups[g].rep].name.clone())
                .collect(),
            bodies,
            joints,
            joint_order: coords
                .iter()
                .map(|&j| robot.joints[j].name.clone())
                .collect(),
            initial_q,
            initial_written,
            links,
            warnings: self.warnings,
        })
    }

    /// Merges the links of `group` into one body in the representative link's frame.
    fn body(&mut self, group: &Group, in_body: &[Isometry3<f64>]) -> Body {
        let robot = self.robot;
        let mut parts = Vec::with_capacity(group.links.len());
        let mut visuals = Vec::new();
        // Placeholder tensors kept: rotational inertia with no mass, the same about any point.
        let mut kept = Matrix3::zeros();
        for &l in &group.links {
            let link = &robot.links[l];
            let x = in_body[l];
            let inertial = &link.inertial;
            let frame = x * pose_isometry(&inertial.origin);
            let r = frame.rotation.to_rotation_matrix();
            if inertial.mass.value == 0.0 && self.placeholder == PlaceholderInertia::Keep {
                kept += r.matrix() * inertia_matrix(&inertial.inertia) * r.matrix().transpose();
            }
            parts.push((
                inertial.mass.value,
                frame.translation.vector,
                r.matrix() * link_inertia(link) * r.matrix().transpose(),
            ));
            for v in &link.visual {
                if let Some(shape) = self.shape(&v.geometry, &link.name) {
                    visuals.push(Visual {
                        pose: x * pose_isometry(&v.origin),
                        shape,
                    });
                }
            }
        }
        let (mass, com, mut inertia) = combine(&parts);
        if kept != Matrix3::zeros() {
            inertia += kept;
            inertia = 0.5 * (inertia + inertia.transpose());
        }
        Body {
            name: format!("{}/{}", self.name, robot.links[group.rep].name),
            mass,
            com,
            inertia,
            visuals,
        }
    }

    /// The display shape of a `<visual><geometry>`; `None` (with a warning) for a mesh that
    /// cannot be drawn.
    fn shape(&mut self, g: &urdf_rs::Geometry, link: &str) -> Option<Shape> {
        Some(match g {
            urdf_rs::Geometry::Box { size } => Shape::Box {
                size: Vector3::from(size.0),
            },
            urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
            urdf_rs::Geometry::Mesh { filename, scale } => Shape::Mesh {
                path: self.mesh_path(filename, link)?,
                scale: scale.map_or(Vector3::repeat(1.0), |s| Vector3::from(s.0)),
            },
        })
    }

    /// Resolves a mesh file name: relative names against the URDF file's folder, `file://`
    /// stripped, `package://<pkg>/<rest>` against a folder called `<pkg>` among the URDF
    /// file's ancestors or under a root of `ROS_PACKAGE_PATH`. The result is the file's
    /// canonical path (every link resolved), and the mesh is kept only if that path lies in
    /// one of the robot's folders ([`mesh_roots`]), names a regular file of a format the log's
    /// 3-D scene embeds, and is at most [`MESH_MAX_BYTES`]: a log is shared, so a mesh name
    /// (a link, an absolute path, `..`) can never carry another file into it. `None`, with a
    /// warning saying which rule, otherwise.
    fn mesh_path(&mut self, filename: &str, link: &str) -> Option<PathBuf> {
        let mut package = None;
        let mut warn = |why: String| {
            self.warnings.push(format!(
                "link '{link}': mesh '{filename}' is not drawn: {why}"
            ));
        };
        let path = if let Some(rest) = filename.strip_prefix("file://") {
            PathBuf::from(rest)
        } else if let Some(rest) = filename.strip_prefix("package://") {
            match resolve_package(rest, self.file) {
                Some((dir, p)) => {
                    package = Some(dir);
                    p
                }
                None => {
                    warn(
                        "its package cannot be found (neither among the URDF file's folders \
                         nor under ROS_PACKAGE_PATH)"
                            .into(),
                    );
                    return None;
                }
            }
        } else if filename.contains("://") {
            warn("only relative, absolute, file:// and package:// names are resolved".into());
            return None;
        } else {
            let p = Path::new(filename);
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                self.file.parent().unwrap_or(Path::new("")).join(p)
            }
        };
        if mesh_media_type(&path).is_none() {
            warn("the log's 3-D scene embeds STL, glTF, COLLADA and OBJ files only".into());
            return None;
        }
        let Ok(real) = std::fs::canonicalize(&path) else {
            warn(format!("{} is not a readable file", path.display()));
            return None;
        };
        let roots = mesh_roots(self.file, package);
        if !roots.iter().any(|r| real.starts_with(r)) {
            let roots: Vec<String> = roots.iter().map(|r| r.display().to_string()).collect();
            warn(format!(
                "{} is outside the robot's folders ({}): only meshes inside them are embedded \
                 in a log",
                real.display(),
                roots.join(", ")
            ));
            return None;
        }
        match std::fs::metadata(&real) {
            Ok(m) if !m.is_file() => {
                warn(format!("{} is not a regular file", real.display()));
                None
            }
            Ok(m) if m.len() > MESH_MAX_BYTES => {
                warn(format!(
                    "{} is {} bytes, more than the {MESH_MAX_BYTES} bytes a mesh embedded in a \
                     log may have",
                    real.display(),
                    m.len()
                ));
                None
            }
            Ok(_) => Some(real),
            Err(e) => {
                warn(format!("{} cannot be read: {e}", real.display()));
                None
            }
        }
    }
}

/// The folders a robot's meshes may come from, canonical: the URDF file's folder, the ROS
/// package it sits in (the nearest folder above it holding a `package.xml`, so that the usual
/// `../meshes/x.stl` of a package's `urdf/` folder is found), and for a `package://` name the
/// package folder it resolved to.
fn mesh_roots(urdf: &Path, package: Option<PathBuf>) -> Vec<PathBuf> {
    let dir = std::fs::canonicalize(urdf)
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf));
    let ros_package = dir
        .iter()
        .flat_map(|d| d.ancestors())
        .find(|a| a.join("package.xml").is_file())
        .map(Path::to_path_buf);
    dir.into_iter()
        .chain(ros_package)
        .chain(package.and_then(|p| std::fs::canonicalize(p).ok()))
        .collect()
}

/// `<pkg>/<rest>` of a `package://` name as a file: under a folder called `<pkg>` among the
/// URDF file's ancestors (its own folder, the one above, or a higher one holding a
/// `package.xml`: a package's `urdf/` folder usually sits inside the package), else
/// under `<root>/<pkg>` for each root of `ROS_PACKAGE_PATH`; with the package folder.
fn resolve_package(name: &str, urdf: &Path) -> Option<(PathBuf, PathBuf)> {
    let (pkg, rest) = name.split_once('/')?;
    let dir = std::fs::canonicalize(urdf)
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf));
    // An ancestor is the package when it is the URDF's folder or the one above it (the usual
    // `<pkg>/urdf/`), or holds a `package.xml`: a folder merely named like the package higher
    // up (`package://home/...`) would make half the disk "the robot's folder".
    let ancestors = dir
        .iter()
        .flat_map(|d| d.ancestors().map(Path::to_path_buf).collect::<Vec<_>>())
        .enumerate()
        .filter(|(depth, a)| *depth <= 1 || a.join("package.xml").is_file())
        .map(|(_, a)| a)
        .filter(|a| a.file_name().is_some_and(|n| n == pkg));
    let ros = std::env::var_os("ROS_PACKAGE_PATH")
        .map(|v| std::env::split_paths(&v).collect::<Vec<_>>())
        .unwrap_or_default()
        .into_iter()
        .flat_map(|root| [root.join(pkg), root]);
    ancestors
        .chain(ros)
        .filter(|d| d.file_name().is_some_and(|n| n == pkg))
        .map(|d| {
            let file = d.join(rest);
            (d, file)
        })
        .find(|(_, p)| p.is_file())
}

/// Total mass, centre of mass and inertia about it of parts given as (mass, centre of mass,
/// inertia about that centre), all in one frame. Parallel-axis theorem:
/// `I_c = sum_i I_i + m_i (|d_i|^2 E - d_i d_i^T)`, `d_i = c_i - c`.
///
/// Massless parts contribute nothing and a single massive part is returned exactly as given
/// (so that merging a massless grasp frame into a body leaves its numbers untouched, to the
/// bit); an all-massless set gives zero mass, the origin and a zero tensor.
pub fn combine(parts: &[(f64, Vector3<f64>, Matrix3<f64>)]) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let massive: Vec<&(f64, Vector3<f64>, Matrix3<f64>)> =
        parts.iter().filter(|p| p.0 != 0.0).collect();
    match massive[..] {
        [] => return (0.0, Vector3::zeros(), Matrix3::zeros()),
        [one] => return *one,
        _ => {}
    }
    let mass: f64 = massive.iter().map(|p| p.0).sum();
    let com = massive.iter().map(|p| p.1 * p.0).sum::<Vector3<f64>>() / mass;
    let mut inertia = Matrix3::zeros();
    for (m, c, i) in massive {
        let d = c - com;
        inertia += i + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * *m;
    }
    // Exactly symmetric, whatever the rounding.
    (mass, com, 0.5 * (inertia + inertia.transpose()))
}

/// Adds `bus` (given in the frame `root`, the URDF root link's pose in the body frame) to
/// `body`: masses summed, centres of mass combined, tensors rotated into the body axes and
/// moved to the common centre of mass ([`combine`]). A placeholder tensor kept on a massless
/// body (no mass, so no parallel-axis term) is carried over as it is.
fn add_bus(body: &mut Body, bus: &Bus, root: &Isometry3<f64>) {
    let r = root.rotation.to_rotation_matrix();
    let com = root.transform_point(&bus.com.into()).coords;
    let inertia = r.matrix() * bus.inertia * r.matrix().transpose();
    let (mass, com, inertia) = if body.mass == 0.0 {
        (bus.mass, com, inertia + body.inertia)
    } else {
        combine(&[
            (body.mass, body.com, body.inertia),
            (bus.mass, com, inertia),
        ])
    };
    body.mass = mass;
    body.com = com;
    body.inertia = 0.5 * (inertia + inertia.transpose());
}

/// A URDF `<origin xyz rpy>` as an isometry: translation `xyz`, rotation
/// `Rz(yaw) Ry(pitch) Rx(roll)` (nalgebra's `from_euler_angles(roll, pitch, yaw)`).
pub fn pose_isometry(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

fn pose_is_finite(p: &urdf_rs::Pose) -> bool {
    p.xyz.iter().chain(p.rpy.iter()).all(|x| x.is_finite())
}

/// The inertia tensor a link contributes, about its centre of mass in its `<inertial>` frame:
/// the URDF's `<inertia>`, or zero for a massless link whatever its `<inertia>` says
/// ([`check_link`] warns when that is not zero).
fn link_inertia(link: &urdf_rs::Link) -> Matrix3<f64> {
    if link.inertial.mass.value == 0.0 {
        Matrix3::zeros()
    } else {
        inertia_matrix(&link.inertial.inertia)
    }
}

/// The symmetric tensor of a URDF `<inertia>` (its `ixy`, `ixz`, `iyz` are tensor entries).
pub fn inertia_matrix(i: &urdf_rs::Inertia) -> Matrix3<f64> {
    Matrix3::new(
        i.ixx, i.ixy, i.ixz, //
        i.ixy, i.iyy, i.iyz, //
        i.ixz, i.iyz, i.izz,
    )
}
