//! The Generalized Jacobian Matrix: `J_s` of Eq. 2 and `J* = -J_s H_s^-1 H_m` of Eqs. 5 and 7,
//! for any interest point; the mixed-time `J*(k, k-1)` of Eqs. 10-11; and the conventional
//! (Umetani-Yoshida) form with a robot's own body as the root, as an independent derivation.

use crate::error::{ModelError, NumericError};
use crate::kinematics::{forward_kinematics, point_jacobian, rotation_jacobian, Kinematics};
use crate::model::System;
use crate::momentum::{momentum_matrices, MomentumWorkspace};
use crate::se3::skew;
use crate::state::State;
use nalgebra::{DMatrix, Matrix3xX, Matrix6, Matrix6xX, Vector3};

/// The task frame whose velocity `nu` the GJM maps joint rates to (Eq. 1): the linear
/// velocity of `point` (in `body`'s frame) and the angular velocity of `body`. With `body` the
/// object (index 0) and `point` its centre of mass this is the paper's default choice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterestPoint {
    /// Body that carries the point and whose attitude is controlled.
    pub body: usize,
    /// The point in the body's frame \[m\].
    pub point: Vector3<f64>,
}

impl InterestPoint {
    /// The object's centre of mass, the paper's default interest point.
    pub fn object_com(sys: &System) -> Self {
        Self {
            body: 0,
            point: sys.bodies[0].com,
        }
    }

    /// World position of the point for the kinematics `kin`.
    pub fn world(&self, kin: &Kinematics) -> Vector3<f64> {
        kin.pose[self.body]
            .transform_point(&nalgebra::Point3::from(self.point))
            .coords
    }
}

/// Rows of the planar task `(x, y, theta_z)` in the 6-row GJM.
pub const PLANAR_ROWS: [usize; 3] = [0, 1, 5];

/// Names of the six GJM rows.
pub const ROW_NAMES: [&str; 6] = ["vx", "vy", "vz", "wx", "wy", "wz"];

/// Workspace for GJM evaluations: kinematics and momentum scratch.
#[derive(Debug, Clone)]
pub struct GjmWorkspace {
    /// Kinematics of the last evaluated state.
    pub kin: Kinematics,
    mom: MomentumWorkspace,
    jt: Matrix3xX<f64>,
    jr: Matrix3xX<f64>,
}

impl GjmWorkspace {
    /// Buffers sized for `sys`.
    pub fn new(sys: &System) -> Self {
        Self {
            kin: Kinematics::new(sys),
            mom: MomentumWorkspace::new(sys),
            jt: Matrix3xX::zeros(sys.dof()),
            jr: Matrix3xX::zeros(sys.dof()),
        }
    }
}

/// `J_s` of Eq. 2 (6 x 6): maps the object's twist `(v0, w0)` (velocity of its centre of mass
/// `r_0`, angular velocity) to `(p_int_dot, w0)`: `[[E, -(p_int - r_0)~], [0, E]]`.
pub fn js(p_int: &Vector3<f64>, r0: &Vector3<f64>) -> Matrix6<f64> {
    let mut m = Matrix6::identity();
    m.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(-skew(&(p_int - r0))));
    m
}

/// `-H_s^-1 H_m` (Eq. 4, 6 x n): the object's twist `(v0, w0)` per unit joint rate under zero
/// total momentum, for the kinematics already in `ws.kin`. The angular momentum is taken about
/// the object's centre of mass, which keeps `H_s` well scaled wherever the scene sits.
pub fn base_map_from_kin(
    sys: &System,
    ws: &mut GjmWorkspace,
) -> Result<Matrix6xX<f64>, NumericError> {
    let r0 = ws.kin.com[0];
    let mm = momentum_matrices(sys, &ws.kin, &r0, &mut ws.mom);
    let lu = mm.hs.lu();
    let mut x = lu.solve(&mm.hm).ok_or(NumericError::Singular {
        what: "H_s",
        condition: f64::INFINITY,
    })?;
    x.neg_mut();
    Ok(x)
}

/// `J*` of Eq. 5 / 7 (6 x n) for `state`: rows are the interest point's linear velocity and
/// the task body's angular velocity in the world frame, per rad/s (or m/s) of joint rate.
///
/// For the object as task body this is exactly `-J_s H_s^-1 H_m`. For another body (e.g. an
/// end-effector) the joints between object and body add their own, fixed-base, Jacobian:
/// `J* = J_s (-H_s^-1 H_m) + [J_T(p_int); J_R(body)]`.
pub fn gjm(
    sys: &System,
    state: &State,
    task: &InterestPoint,
    ws: &mut GjmWorkspace,
) -> Result<Matrix6xX<f64>, NumericError> {
    if state.q.len() != sys.dof() {
        return Err(NumericError::SizeMismatch {
            what: "joint coordinates",
            got: state.q.len(),
            expected: sys.dof(),
        });
    }
    forward_kinematics(sys, state, &mut ws.kin);
    gjm_from_kin(sys, task, ws)
}

/// [`gjm`] for the kinematics already in `ws.kin`.
pub fn gjm_from_kin(
    sys: &System,
    task: &InterestPoint,
    ws: &mut GjmWorkspace,
) -> Result<Matrix6xX<f64>, NumericError> {
    let base = base_map_from_kin(sys, ws)?;
    let p = task.world(&ws.kin);
    let mut j = js(&p, &ws.kin.com[0]) * base;
    if task.body != 0 {
        point_jacobian(sys, &ws.kin, task.body, &p, &mut ws.jt);
        rotation_jacobian(sys, &ws.kin, task.body, &mut ws.jr);
        let mut top = j.fixed_rows_mut::<3>(0);
        top += &ws.jt;
        let mut bottom = j.fixed_rows_mut::<3>(3);
        bottom += &ws.jr;
    }
    Ok(j)
}

/// Selects `rows` of a 6 x n GJM, e.g. [`PLANAR_ROWS`] for the paper's `(x, y, theta)` task.
pub fn select_rows(j: &Matrix6xX<f64>, rows: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), j.ncols(), |r, c| j[(rows[r], c)])
}

/// The state at which the paper's mixed-time GJM `J*(k, k-1)` is evaluated (Eqs. 10-11):
/// the object's pose from `current`, and robot `r`'s joint angles from `views[r]`.
pub fn mixed_state(sys: &System, current: &State, views: &[&State]) -> State {
    let mut s = current.clone();
    for (r, view) in views.iter().enumerate().take(sys.robots.len()) {
        let range = sys.robot_range(r);
        s.q.rows_mut(range.start, range.len())
            .copy_from(&view.q.rows(range.start, range.len()));
    }
    s
}

/// The conventional GJM (Umetani and Yoshida) of the object's twist: the tree re-rooted at
/// `base` (a robot's own body), with the base's pose as the floating coordinates, and the
/// object treated as the end of the chain. Returns the 6 x n map from joint rates to
/// `(v0, w0)` of the object's centre of mass: an independent derivation of Eq. 4, which must
/// agree with [`base_map_from_kin`] on the object-rooted tree.
pub fn conventional_object_map(
    sys: &System,
    state: &State,
    base: usize,
) -> Result<Matrix6xX<f64>, ConventionalError> {
    let kin = Kinematics::of(sys, state);
    let (rerooted, index) = sys.rerooted(base)?;
    let st = State::new(kin.pose[base], state.q.clone());
    let task = InterestPoint {
        body: index[0],
        point: sys.bodies[0].com,
    };
    let mut ws = GjmWorkspace::new(&rerooted);
    Ok(gjm(&rerooted, &st, &task, &mut ws)?)
}

/// Errors of [`conventional_object_map`].
#[derive(Debug, thiserror::Error)]
pub enum ConventionalError {
    /// Re-rooting failed.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The momentum matrix was singular.
    #[error(transparent)]
    Numeric(#[from] NumericError),
}
