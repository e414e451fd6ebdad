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
//! * Joint coordinates are ordered robot by robot; that order is the column order of every
//!   Jacobian.
//!
//! Nothing here assumes planarity: the paper's systems are a case with every axis along z.

mod body;
mod error;
mod joint;
pub mod limits;

pub use body::{
    mesh_media_type, validate_body, validate_inertia, validate_part_inertia, Body, Shape, Visual,
};
pub use error::{At, ModelError};
pub use joint::{Joint, JointKind, JointLimits};

/// A robot: a named set of joints hanging off the object.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Unique name.
    pub name: String,
    /// Indices of the robot's joints (into [`System::joints`]). Joint indices of robot `r` are
    /// contiguous: they are the robot's coordinate slice.
    pub joints: Vec<usize>,
    /// The robot's own body (the paper's link 3, its base spacecraft).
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
    /// Validates bodies, joints and robots and builds the tree. Errors name the element
    /// ([`At`]), its field and the rule broken.
    pub fn new(
        name: impl Into<String>,
        bodies: Vec<Body>,
        joints: Vec<Joint>,
        robots: Vec<Robot>,
    ) -> Result<Self, ModelError> {
        let body_at = |i: usize| At::Body {
            index: i,
            name: bodies[i].name.clone(),
        };
        let joint_at = |j: usize| At::Joint {
            index: j,
            name: joints[j].name.clone(),
        };
        if bodies.is_empty() {
            return Err(ModelError::field(
                "bodies",
                "at least the floating object is required",
            ));
        }
        for (i, b) in bodies.iter().enumerate() {
            validate_body(b).map_err(|(field, rule)| ModelError::new(body_at(i), field, rule))?;
        }
        // A massless body elsewhere is a frame carried by its joint; the root's mass is what
        // makes H_s (the locked system's inertia, Eq. 3) invertible whatever the others hold.
        if bodies[0].is_massless() {
            return Err(ModelError::new(
                body_at(0),
                "mass",
                "the floating object (the root) must have mass: H_s must be invertible",
            ));
        }
        unique(bodies.iter().map(|b| b.name.as_str()), "body")
            .map_err(|(i, rule)| ModelError::new(body_at(i), "name", rule))?;
        unique(robots.iter().map(|r| r.name.as_str()), "robot").map_err(|(r, rule)| {
            let at = At::Robot {
                index: r,
                name: robots[r].name.clone(),
            };
            ModelError::new(at, "name", rule)
        })?;

        unique(joints.iter().map(|j| j.name.as_str()), "joint")
            .map_err(|(j, rule)| ModelError::new(joint_at(j), "name", rule))?;
        let nb = bodies.len();
        let mut parent_joint: Vec<Option<usize>> = vec![None; nb];
        for (j, joint) in joints.iter().enumerate() {
            if joint.parent >= nb {
                return Err(ModelError::new(
                    joint_at(j),
                    "parent",
                    format!("parent body {} does not exist", joint.parent),
                ));
            }
            if joint.child >= nb || joint.child == 0 {
                return Err(ModelError::new(
                    joint_at(j),
                    "child",
                    format!(
                        "child body {} must exist and must not be the root (body 0)",
                        joint.child
                    ),
                ));
            }
            if joint.parent == joint.child {
                return Err(ModelError::new(
                    joint_at(j),
                    "parent",
                    "a joint cannot connect a body to itself",
                ));
            }
            if let Some(other) = parent_joint[joint.child] {
                return Err(ModelError::new(
                    joint_at(j),
                    "child",
                    format!(
                        "body '{}' already has parent joint '{}': a body hangs from one joint",
                        bodies[joint.child].name, joints[other].name
                    ),
                ));
            }
            for (frame, field) in [
                (&joint.parent_frame, "parent_frame"),
                (&joint.child_frame, "child_frame"),
            ] {
                if !frame.rotation.coords.iter().all(|x| x.is_finite()) {
                    return Err(ModelError::new(
                        joint_at(j),
                        field,
                        "placement must be finite",
                    ));
                }
                limits::check_magnitude(
                    frame.translation.vector.as_slice(),
                    limits::MAX_LENGTH,
                    "m",
                )
                .map_err(|rule| ModelError::new(joint_at(j), field, format!("placement {rule}")))?;
            }
            let a = joint.axis.into_inner();
            if !a.iter().all(|x| x.is_finite()) || (a.norm() - 1.0).abs() > 1e-9 {
                return Err(ModelError::new(
                    joint_at(j),
                    "axis",
                    "axis must be a finite unit vector",
                ));
            }
            parent_joint[joint.child] = Some(j);
        }
        for (b, pj) in parent_joint.iter().enumerate().skip(1) {
            if pj.is_none() {
                return Err(ModelError::new(
                    body_at(b),
                    "",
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
                let j = parent_joint[b].unwrap_or(0);
                if path.contains(&b) {
                    let names: Vec<&str> = path.iter().map(|&i| bodies[i].name.as_str()).collect();
                    return Err(ModelError::new(
                        joint_at(j),
                        "parent",
                        format!(
                            "the parents form a cycle ({} -> ...): the bodies must form a tree \
                             rooted at the object",
                            names.join(" -> ")
                        ),
                    ));
                }
                path.push(b);
                b = joints[j].parent;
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
            let at = At::Robot {
                index: r,
                name: robot.name.clone(),
            };
            if robot.joints.is_empty() {
                return Err(ModelError::new(at, "", "a robot needs at least one joint"));
            }
            for (i, &j) in robot.joints.iter().enumerate() {
                if j != next {
                    return Err(ModelError::new(
                        at,
                        format!("joints[{i}]"),
                        "robots must own contiguous joint slices, in order",
                    ));
                }
                next += 1;
            }
            if robot.base >= nb {
                return Err(ModelError::new(
                    at,
                    "base",
                    format!("body {} does not exist", robot.base),
                ));
            }
        }
        if next != nj {
            return Err(ModelError::field(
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

    /// Whether every body joint `j` moves (every body on whose path to the root it lies) is
    /// massless: the joint then moves no momentum and its column of J* is zero.
    pub fn moves_no_mass(&self, j: usize) -> bool {
        self.bodies
            .iter()
            .zip(&self.support)
            .all(|(b, s)| !s[j] || b.is_massless())
    }

    /// Index of the body called `name`.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// The same physical system with `new_root` as the root of the tree: the joints on the
    /// path between the old and the new root are reversed ([`Joint::reversed`]), so that every
    /// coordinate keeps its index, its value and its sign. Used for the conventional
    /// (Umetani-Yoshida) GJM with a robot's own body as the base. Body indices are permuted:
    /// the returned map gives the new index of each old body.
    pub fn rerooted(&self, new_root: usize) -> Result<(System, Vec<usize>), ModelError> {
        if new_root >= self.bodies.len() {
            return Err(ModelError::field(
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
                let mut out = if flip[j] {
                    joint.reversed()
                } else {
                    joint.clone()
                };
                out.parent = new_index[out.parent];
                out.child = new_index[out.child];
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

/// The first name that is empty or repeats an earlier one: its index and the rule broken.
fn unique<'a>(names: impl Iterator<Item = &'a str>, what: &str) -> Result<(), (usize, String)> {
    let mut seen = std::collections::HashSet::new();
    for (i, n) in names.enumerate() {
        if n.is_empty() {
            return Err((i, format!("a {what} name must not be empty")));
        }
        if !seen.insert(n) {
            return Err((
                i,
                format!("duplicate {what} name '{n}': names must be unique"),
            ));
        }
    }
    Ok(())
}
