//! The configuration and velocities of a system at one instant. Cheap to clone; owned by
//! the plants and handed to the algorithms by reference.

use nalgebra::{DVector, Isometry3, Vector3};

/// Configuration: the pose of the root body (the floating object) and every joint coordinate.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// World pose of the root body's frame.
    pub root: Isometry3<f64>,
    /// Joint coordinates \[rad or m\], in [`crate::model::System`] joint order.
    pub q: DVector<f64>,
}

impl State {
    /// A state with the given root pose and joint coordinates.
    pub fn new(root: Isometry3<f64>, q: DVector<f64>) -> Self {
        Self { root, q }
    }
}

/// Spatial velocity of a body: the linear velocity of a named reference point and the
/// angular velocity, both in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Linear velocity of the reference point \[m/s\], world frame.
    pub linear: Vector3<f64>,
    /// Angular velocity \[rad/s\], world frame.
    pub angular: Vector3<f64>,
}

impl Twist {
    /// The twist as a 6-vector `(v, w)`.
    pub fn to_vector(&self) -> nalgebra::Vector6<f64> {
        nalgebra::Vector6::new(
            self.linear.x,
            self.linear.y,
            self.linear.z,
            self.angular.x,
            self.angular.y,
            self.angular.z,
        )
    }

    /// The twist from a 6-vector `(v, w)`.
    pub fn from_slice(v: &[f64]) -> Self {
        Self {
            linear: Vector3::new(v[0], v[1], v[2]),
            angular: Vector3::new(v[3], v[4], v[5]),
        }
    }
}

/// Total momentum of the system.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Momentum {
    /// Linear momentum P \[kg m/s\].
    pub linear: Vector3<f64>,
    /// Angular momentum L \[kg m^2/s\] about the world origin.
    pub angular: Vector3<f64>,
}
