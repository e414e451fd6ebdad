//! Joints and the joint kinds. A joint kind carries every rule of its motion in this one
//! place: the displacement `M(q)` it makes, the columns it contributes to the Jacobians, how its
//! rate moves the child body, and the unit its coordinate is written in. The algorithms call
//! these rules and never match on the kind themselves; the engine's mapping of a kind lives in
//! `plant::rapier::joint`. Adding a kind means this file and that one.

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

/// The kind of a one-degree-of-freedom joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// Rotation about the axis by the coordinate \[rad\].
    Revolute,
    /// Translation along the axis by the coordinate \[m\].
    Prismatic,
}

impl JointKind {
    /// The name used in files and output (`revolute`, `prismatic`).
    pub fn name(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
        }
    }

    /// The unit a person writes this kind's coordinate in (`deg` or `m`); the code works in SI.
    pub fn user_unit(self) -> &'static str {
        match self {
            JointKind::Revolute => "deg",
            JointKind::Prismatic => "m",
        }
    }

    /// The scenario key of the initial coordinate (`angle_deg` or `offset`).
    pub fn coordinate_key(self) -> &'static str {
        match self {
            JointKind::Revolute => "angle_deg",
            JointKind::Prismatic => "offset",
        }
    }

    /// A coordinate as a person writes it (degrees, metres) in SI (radians, metres).
    pub fn from_user(self, x: f64) -> f64 {
        match self {
            JointKind::Revolute => x.to_radians(),
            JointKind::Prismatic => x,
        }
    }

    /// The joint's own motion `M(q)` in its joint frame: a rotation about `axis` by `q`, or a
    /// translation along it by `q`.
    pub fn motion(self, axis: &Unit<Vector3<f64>>, q: f64) -> Isometry3<f64> {
        match self {
            JointKind::Revolute => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(axis, q),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(axis.into_inner() * q),
                UnitQuaternion::identity(),
            ),
        }
    }

    /// The pose `frame * M(q)` of the joint's moving side, from the joint frame's world pose
    /// `frame`, the axis in the joint frame and the same axis in the world, `k = frame * axis`:
    /// [`JointKind::motion`] composed onto `frame` without multiplying by its zero part.
    pub fn moved(
        self,
        frame: &Isometry3<f64>,
        axis: &Unit<Vector3<f64>>,
        k: &Vector3<f64>,
        q: f64,
    ) -> Isometry3<f64> {
        match self {
            JointKind::Revolute => Isometry3::from_parts(
                frame.translation,
                frame.rotation * UnitQuaternion::from_axis_angle(axis, q),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(frame.translation.vector + k * q),
                frame.rotation,
            ),
        }
    }

    /// Velocity of a point at `r` from the joint (world frame) per unit joint rate, the joint's
    /// world axis being `k`: `k x r` for a revolute joint, `k` for a prismatic one. The column of
    /// the translational Jacobian `J_Ti` (Section 3).
    pub fn linear_column(self, k: &Vector3<f64>, r: &Vector3<f64>) -> Vector3<f64> {
        match self {
            JointKind::Revolute => k.cross(r),
            JointKind::Prismatic => *k,
        }
    }

    /// Angular velocity per unit joint rate: `k` for a revolute joint, none for a prismatic one.
    /// The column of the rotational Jacobian `J_Ri` (Section 3).
    pub fn angular_column(self, k: &Vector3<f64>) -> Option<Vector3<f64>> {
        match self {
            JointKind::Revolute => Some(*k),
            JointKind::Prismatic => None,
        }
    }

    /// The child's angular velocity and the velocity of its material point at `r` from the
    /// joint, from the parent's angular velocity `w_parent`, the velocity `v_joint` of the
    /// parent's material point at the joint, the world axis `k` and the rate `qdot`.
    ///
    /// For a prismatic joint the joint point is fixed to the parent and the child slides along
    /// `k`, so the child's point moves with the parent's rotation plus the slide.
    pub fn child_velocity(
        self,
        k: &Vector3<f64>,
        qdot: f64,
        w_parent: &Vector3<f64>,
        v_joint: &Vector3<f64>,
        r: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            JointKind::Revolute => {
                let w = w_parent + k * qdot;
                (w, v_joint + w.cross(r))
            }
            JointKind::Prismatic => (*w_parent, v_joint + k * qdot + w_parent.cross(r)),
        }
    }
}

impl std::fmt::Display for JointKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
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
    /// The position and rate limits the robot's description gives (a URDF `<limit>`); none
    /// for a joint written link by link. They play no part in the dynamics: a run reports how
    /// far past them the joint went, or stops there (the scenario's `limits`).
    pub limits: JointLimits,
}

/// A joint's limits in SI (rad, m, rad/s, m/s), as a robot description gives them. `None`:
/// not given (a continuous joint has no position limit; a URDF `velocity` of 0, which many
/// files write for "not given", is none either).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointLimits {
    /// The coordinate's range `(lower, upper)`, `lower <= upper` \[rad or m\].
    pub position: Option<(f64, f64)>,
    /// The largest |rate| \[rad/s or m/s\], > 0.
    pub velocity: Option<f64>,
}

impl JointLimits {
    /// Whether no limit is given.
    pub fn is_none(&self) -> bool {
        self.position.is_none() && self.velocity.is_none()
    }

    /// How far `q` lies past the position range \[rad or m\]: 0 within it or with no range.
    pub fn position_excursion(&self, q: f64) -> f64 {
        self.position
            .map_or(0.0, |(lower, upper)| (lower - q).max(q - upper).max(0.0))
    }

    /// How far `|rate|` lies past the rate limit \[rad/s or m/s\]: 0 within it or with none.
    pub fn rate_excursion(&self, rate: f64) -> f64 {
        self.velocity.map_or(0.0, |v| (rate.abs() - v).max(0.0))
    }
}

impl Joint {
    /// The same joint seen from the other side: parent and child swapped, their frames
    /// swapped and the axis negated. Since `X_c = X_p P M(a, q) C^-1` gives
    /// `X_p = X_c C M(-a, q) P^-1`, the coordinate keeps its value and its sign.
    pub fn reversed(&self) -> Joint {
        Joint {
            name: self.name.clone(),
            kind: self.kind,
            parent: self.child,
            child: self.parent,
            parent_frame: self.child_frame,
            child_frame: self.parent_frame,
            axis: -self.axis,
            // The coordinate keeps its value and sign, so its limits hold as they are.
            limits: self.limits,
        }
    }
}
