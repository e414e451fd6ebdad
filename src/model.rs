//! The immutable description of a free-floating multi-robot system: rigid bodies connected
//! by one-degree-of-freedom joints into a tree rooted at the floating object (body 0).
//!
//! Conventions (see `shared/paper-model.md`):
//! * A joint `j` connects `parent` to `child`. Its *joint frame* is `parent_frame` in the
//!   parent's body frame and `child_frame` in the child's body frame; the joint's motion
//!   `M(q)` (rotation about, or translation along, `axis` given in the joint frame) acts
//!   between the two: `X_child = X_parent * parent_frame * M(q) * child_frame^-1`.
//!   This is the same parametrisation as rapier's `local_frame1` / `local_frame2`.
//! * A body's mass properties are given in its own frame: the centre of mass `com` and the
//!   inertia tensor about the centre of mass, in body axes.
//! * Joint coordinates are ordered robot by robot, each robot's joints from the object
//!   outwards; that order is the column order of every Jacobian.
//!
//! Nothing here assumes planarity: the paper's systems are a case with every axis along z.

use crate::error::ModelError;
use nalgebra::{Isometry3, Matrix3, SymmetricEigen, Unit, Vector3};

/// The kind of a one-degree-of-freedom joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// Rotation about the axis by the coordinate \[rad\].
    Revolute,
    /// Translation along the axis by the coordinate \[m\].
    Prismatic,
}

/// The shape shown for a body in viewers and used for the engine's (non-colliding) colliders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A box with the given full edge lengths \[m\], centred at `center` in the body frame.
    Box {
        /// Full edge lengths along the body axes \[m\].
        size: Vector3<f64>,
        /// Centre of the box in the body frame \[m\].
        center: Vector3<f64>,
    },
}

/// One rigid body.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Unique name.
    pub name: String,
    /// Mass \[kg\], strictly positive.
    pub mass: f64,
    /// Centre of mass in the body frame \[m\].
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in body axes \[kg m^2\]; symmetric positive
    /// definite and satisfying the triangle inequality on its principal moments.
    pub inertia: Matrix3<f64>,
    /// Display shape.
    pub shape: Shape,
}

/// One joint of the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Unique name, e.g. `robot1/joint1`.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Index of the parent body.
    pub parent: usize,
    /// Index of the child body.
    pub child: usize,
    /// The joint frame in the parent's body frame.
    pub parent_frame: Isometry3<f64>,
    /// The joint frame in the child's body frame.
    pub child_frame: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
}

/// A robot: a named set of joints hanging off the object, listed from the object outwards.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Unique name.
    pub name: String,
    /// Indices of the robot's joints (into [`System::joints`]), from the object outwards.
    /// Joint indices of robot `r` are contiguous: they are the robot's coordinate slice.
    pub joints: Vec<usize>,
    /// The robot's own body (the paper's link 3, its base spacecraft): the last link.
    pub base: usize,
}

/// The whole system: bodies, joints and robots, validated.
///
/// Invariants established by [`System::new`]: body 0 is the root (the floating object); every
/// other body is the child of exactly one joint; the tree is connected and acyclic; joint `j`
/// owns coordinate `j`; `order` lists bodies parents-first.
#[derive(Debug, Clone, PartialEq)]
pub struct System {
    /// Name of the system (the scenario name).
    pub name: String,
    /// All bodies; body 0 is the root.
    pub bodies: Vec<Body>,
    /// All joints; joint `j` owns generalized coordinate `j`.
    pub joints: Vec<Joint>,
    /// The robots, each owning a contiguous slice of joints.
    pub robots: Vec<Robot>,
    /// For each body, the joint whose child it is (`None` for the root).
    pub parent_joint: Vec<Option<usize>>,
    /// Bodies in parents-first order, starting with the root.
    pub order: Vec<usize>,
    /// For each body, whether each joint lies on its path to the root (`support[b][j]`).
    pub support: Vec<Vec<bool>>,
}

impl System {
    /// Validates bodies, joints and robots and builds the tree. Errors name the field
    /// (`bodies[i]...`, `joints[j]...`) and the rule broken.
    pub fn new(
        name: impl Into<String>,
        bodies: Vec<Body>,
        joints: Vec<Joint>,
        robots: Vec<Robot>,
    ) -> Result<Self, ModelError> {
        if bodies.is_empty() {
            return Err(ModelError::new(
                "bodies",
                "at least the floating object is required",
            ));
        }
        for (i, b) in bodies.iter().enumerate() {
            validate_body(b, &format!("bodies[{i}] '{}'", b.name))?;
        }
        check_unique(bodies.iter().map(|b| b.name.as_str()), "bodies", "body")?;
        check_unique(joints.iter().map(|j| j.name.as_str()), "joints", "joint")?;
        check_unique(robots.iter().map(|r| r.name.as_str()), "robots", "robot")?;

        let nb = bodies.len();
        let mut parent_joint: Vec<Option<usize>> = vec![None; nb];
        for (j, joint) in joints.iter().enumerate() {
            let field = format!("joints[{j}] '{}'", joint.name);
            if joint.parent >= nb {
                return Err(ModelError::new(
                    format!("{field}.parent"),
                    format!("parent body {} does not exist", joint.parent),
                ));
            }
            if joint.child >= nb || joint.child == 0 {
                return Err(ModelError::new(
                    format!("{field}.child"),
                    format!(
                        "child body {} must exist and must not be the root (body 0)",
                        joint.child
                    ),
                ));
            }
            if joint.parent == joint.child {
                return Err(ModelError::new(
                    field,
                    "a joint cannot connect a body to itself",
                ));
            }
            if let Some(other) = parent_joint[joint.child] {
                return Err(ModelError::new(
                    format!("{field}.child"),
                    format!(
                        "body '{}' already has parent joint '{}': a body hangs from one joint",
                        bodies[joint.child].name, joints[other].name
                    ),
                ));
            }
            check_isometry(&joint.parent_frame, &format!("{field}.parent_frame"))?;
            check_isometry(&joint.child_frame, &format!("{field}.child_frame"))?;
            let a = joint.axis.into_inner();
            if !a.iter().all(|x| x.is_finite()) || (a.norm() - 1.0).abs() > 1e-9 {
                return Err(ModelError::new(
                    format!("{field}.axis"),
                    "axis must be a finite unit vector",
                ));
            }
            parent_joint[joint.child] = Some(j);
        }
        for (b, pj) in parent_joint.iter().enumerate().skip(1) {
            if pj.is_none() {
                return Err(ModelError::new(
                    format!("bodies[{b}] '{}'", bodies[b].name),
                    "body is not attached: no joint has it as child",
                ));
            }
        }
        // Parents-first order; a body whose chain of parents never reaches the root is on a
        // cycle.
        let mut depth: Vec<Option<usize>> = vec![None; nb];
        depth[0] = Some(0);
        for start in 1..nb {
            let mut path = Vec::new();
            let mut b = start;
            while depth[b].is_none() {
                if path.contains(&b) {
                    let names: Vec<&str> = path.iter().map(|&i| bodies[i].name.as_str()).collect();
                    return Err(ModelError::new(
                        format!("bodies[{b}] '{}'", bodies[b].name),
                        format!(
                            "the joints form a cycle ({} -> ...): the bodies must form a tree \
                             rooted at the object",
                            names.join(" -> ")
                        ),
                    ));
                }
                path.push(b);
                b = joints[parent_joint[b].unwrap_or(0)].parent;
            }
            let mut d = depth[b].unwrap_or(0);
            for &p in path.iter().rev() {
                d += 1;
                depth[p] = Some(d);
            }
        }
        let mut order: Vec<usize> = (0..nb).collect();
        order.sort_by_key(|&b| (depth[b].unwrap_or(0), b));

        let nj = joints.len();
        let mut support = vec![vec![false; nj]; nb];
        for &b in order.iter().skip(1) {
            let j = parent_joint[b].unwrap_or(0);
            let mut s = support[joints[j].parent].clone();
            s[j] = true;
            support[b] = s;
        }

        // Robots: contiguous joint slices covering every joint exactly once, in order.
        let mut next = 0;
        for (r, robot) in robots.iter().enumerate() {
            let field = format!("robots[{r}] '{}'", robot.name);
            if robot.joints.is_empty() {
                return Err(ModelError::new(field, "a robot needs at least one joint"));
            }
            for (i, &j) in robot.joints.iter().enumerate() {
                if j != next {
                    return Err(ModelError::new(
                        format!("{field}.joints[{i}]"),
                        "robots must own contiguous joint slices, in order",
                    ));
                }
                next += 1;
            }
            if robot.base >= nb {
                return Err(ModelError::new(
                    format!("{field}.base"),
                    format!("body {} does not exist", robot.base),
                ));
            }
        }
        if next != nj {
            return Err(ModelError::new(
                "robots",
                format!("robots own {next} joints but the system has {nj}"),
            ));
        }
        Ok(Self {
            name: name.into(),
            bodies,
            joints,
            robots,
            parent_joint,
            order,
            support,
        })
    }

    /// Number of generalized joint coordinates `n`.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Total mass `w` of the system \[kg\].
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    /// The coordinate range owned by robot `r`.
    pub fn robot_range(&self, r: usize) -> std::ops::Range<usize> {
        let j = &self.robots[r].joints;
        j[0]..j[j.len() - 1] + 1
    }

    /// Index of the body called `name`.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// The same physical system with `new_root` as the root of the tree: the joints on the
    /// path between the old and the new root are reversed (parent and child swapped, their
    /// frames swapped, axis negated), so that every coordinate keeps its index, its value and
    /// its sign. Used for the conventional (Umetani-Yoshida) GJM with a robot's own body as the
    /// base. Body indices are permuted: the returned map gives the new index of each old body.
    pub fn rerooted(&self, new_root: usize) -> Result<(System, Vec<usize>), ModelError> {
        if new_root >= self.bodies.len() {
            return Err(ModelError::new(
                "root",
                format!("body {new_root} does not exist"),
            ));
        }
        // Joints on the path from the new root up to the old root.
        let mut flip = vec![false; self.joints.len()];
        let mut b = new_root;
        while let Some(j) = self.parent_joint[b] {
            flip[j] = true;
            b = self.joints[j].parent;
        }
        // New body order: the new root first, the others keep their relative order.
        let mut new_index = vec![0; self.bodies.len()];
        let mut bodies = Vec::with_capacity(self.bodies.len());
        bodies.push(self.bodies[new_root].clone());
        new_index[new_root] = 0;
        for (i, body) in self.bodies.iter().enumerate() {
            if i != new_root {
                new_index[i] = bodies.len();
                bodies.push(body.clone());
            }
        }
        let joints = self
            .joints
            .iter()
            .enumerate()
            .map(|(j, joint)| {
                let mut out = joint.clone();
                if flip[j] {
                    out.parent = new_index[joint.child];
                    out.child = new_index[joint.parent];
                    out.parent_frame = joint.child_frame;
                    out.child_frame = joint.parent_frame;
                    out.axis = -joint.axis;
                } else {
                    out.parent = new_index[joint.parent];
                    out.child = new_index[joint.child];
                }
                out
            })
            .collect();
        let robots = self
            .robots
            .iter()
            .map(|r| Robot {
                name: r.name.clone(),
                joints: r.joints.clone(),
                base: new_index[r.base],
            })
            .collect();
        let sys = System::new(self.name.clone(), bodies, joints, robots)?;
        Ok((sys, new_index))
    }
}

fn check_unique<'a>(
    names: impl Iterator<Item = &'a str>,
    field: &str,
    what: &str,
) -> Result<(), ModelError> {
    let mut seen = std::collections::HashSet::new();
    for n in names {
        if n.is_empty() {
            return Err(ModelError::new(
                field,
                format!("a {what} name must not be empty"),
            ));
        }
        if !seen.insert(n) {
            return Err(ModelError::new(
                field,
                format!("duplicate {what} name '{n}': names must be unique"),
            ));
        }
    }
    Ok(())
}

fn check_isometry(iso: &Isometry3<f64>, field: &str) -> Result<(), ModelError> {
    let ok = iso.translation.vector.iter().all(|x| x.is_finite())
        && iso.rotation.coords.iter().all(|x| x.is_finite());
    if ok {
        Ok(())
    } else {
        Err(ModelError::new(field, "placement must be finite"))
    }
}

/// Checks the physical rules for one body: positive finite mass, finite centre of mass,
/// inertia symmetric positive definite with principal moments obeying the triangle
/// inequality (`I1 <= I2 + I3` and permutations, which every real mass distribution obeys).
pub fn validate_body(body: &Body, field: &str) -> Result<(), ModelError> {
    if !body.mass.is_finite() || body.mass <= 0.0 {
        return Err(ModelError::new(
            format!("{field}.mass"),
            format!("mass must be finite and > 0 kg, got {}", body.mass),
        ));
    }
    if !body.com.iter().all(|x| x.is_finite()) {
        return Err(ModelError::new(
            format!("{field}.com"),
            "centre of mass must be finite",
        ));
    }
    validate_inertia(&body.inertia)
        .map_err(|rule| ModelError::new(format!("{field}.inertia"), rule))?;
    let Shape::Box { size, center } = body.shape;
    if !size.iter().all(|x| x.is_finite() && *x > 0.0) || !center.iter().all(|x| x.is_finite()) {
        return Err(ModelError::new(
            format!("{field}.size"),
            "display box edges must be finite and > 0 m",
        ));
    }
    Ok(())
}

/// Checks that an inertia tensor is physically possible; returns the broken rule in words.
pub fn validate_inertia(i: &Matrix3<f64>) -> Result<(), String> {
    if !i.iter().all(|x| x.is_finite()) {
        return Err("inertia must be finite".into());
    }
    let scale = i.abs().max().max(f64::MIN_POSITIVE);
    if (i - i.transpose()).abs().max() > 1e-9 * scale {
        return Err("inertia must be symmetric".into());
    }
    let eig = SymmetricEigen::new(0.5 * (i + i.transpose())).eigenvalues;
    if eig.iter().any(|&l| l <= 0.0) {
        return Err(format!(
            "inertia must be positive definite, principal moments are ({:.6}, {:.6}, {:.6}) kg m^2",
            eig[0], eig[1], eig[2]
        ));
    }
    for k in 0..3 {
        let (a, b, c) = (eig[k], eig[(k + 1) % 3], eig[(k + 2) % 3]);
        if a > (b + c) * (1.0 + 1e-9) {
            return Err(format!(
                "principal moments ({:.6}, {:.6}, {:.6}) kg m^2 violate the triangle inequality \
                 ({a:.6} > {b:.6} + {c:.6}): no mass distribution has this inertia",
                eig[0], eig[1], eig[2]
            ));
        }
    }
    Ok(())
}
