//! The Generalized Jacobian Matrix: `J_s` of Eq. 2 and `J* = -J_s H_s^-1 H_m` of Eqs. 5 and 7,
//! for any interest point; and the conventional (Umetani-Yoshida) form with a robot's own body
//! as the root, as an independent derivation.
//!
//! Every function takes the kinematics of the configuration ([`Kinematics`], filled by
//! [`forward_kinematics`](super::kinematics::forward_kinematics)) and scratch space
//! ([`GjmWorkspace`]), so one kinematics pass serves the task pose, `J*` and the null-space
//! term of a controller step, and nothing is allocated per evaluation. `H_s` and `H_m` come from
//! subtree composites (each body's mass, first moment and inertia summed from the leaves up),
//! so `J*` costs time linear in the joint count; `momentum::momentum_matrices` is the
//! brute-force sum of Eqs. 3 and 6 over bodies that the tests check them against.

use super::kinematics::Kinematics;
use super::NumericError;
use crate::model::{ModelError, System};
use crate::se3::skew;
use crate::state::State;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Matrix6xX, Vector3, Vector6};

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

/// Names of the six GJM rows: the interest point's linear velocity and the task body's
/// angular velocity, world frame.
pub const ROW_NAMES: [&str; 6] = ["vx", "vy", "vz", "wx", "wy", "wz"];

/// Units of the six GJM rows per unit joint rate.
pub const ROW_UNITS: [&str; 6] = ["m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"];

/// Scratch space for GJM evaluations, sized for one system: the subtree composites of every
/// body and the object map. Built once; no evaluation allocates.
#[derive(Debug, Clone)]
pub struct GjmWorkspace {
    /// Mass of the subtree of each body \[kg\].
    mass: Vec<f64>,
    /// First moment of each subtree about the object's centre of mass, `sum m_i (r_i - r_0)`.
    first: Vec<Vector3<f64>>,
    /// Inertia of each subtree about the object's centre of mass,
    /// `sum I_i + m_i (|r_i - r_0|^2 E - (r_i - r_0)(r_i - r_0)^T)`.
    second: Vec<Matrix3<f64>>,
    /// The object map `-H_s^-1 H_m` (6 x n) of the last [`object_map_into`].
    map: Matrix6xX<f64>,
    /// `H_s` factored at the configuration of the last [`prepare_configuration`].
    locked: Option<LockedInertia>,
}

impl GjmWorkspace {
    /// Buffers sized for `sys`.
    pub fn new(sys: &System) -> Self {
        let nb = sys.bodies.len();
        Self {
            mass: vec![0.0; nb],
            first: vec![Vector3::zeros(); nb],
            second: vec![Matrix3::zeros(); nb],
            map: Matrix6xX::zeros(sys.dof()),
            locked: None,
        }
    }

    /// The object map of the last [`object_map_into`].
    pub fn map(&self) -> &Matrix6xX<f64> {
        &self.map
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

/// Fills the subtree composites of `ws` by one pass from the leaves to the root: each body's
/// mass, first moment and inertia about `r_0` added to its parent's. With them every column of
/// `H_m` and the whole of `H_s` take a constant number of operations (a composite-rigid-body
/// form of Eqs. 3 and 6): the cost of `J*` grows linearly with the joint count.
fn composites(sys: &System, kin: &Kinematics, ws: &mut GjmWorkspace) {
    let r0 = kin.com[0];
    for (i, body) in sys.bodies.iter().enumerate() {
        let r = kin.com[i] - r0;
        let m = body.mass;
        ws.mass[i] = m;
        ws.first[i] = r * m;
        // I_i + m (|r|^2 E - r r^T), symmetric: six entries.
        let (x, y, z) = (r.x, r.y, r.z);
        let c = &kin.inertia[i];
        let xx = c[(0, 0)] + m * (y * y + z * z);
        let yy = c[(1, 1)] + m * (x * x + z * z);
        let zz = c[(2, 2)] + m * (x * x + y * y);
        let xy = c[(0, 1)] - m * x * y;
        let xz = c[(0, 2)] - m * x * z;
        let yz = c[(1, 2)] - m * y * z;
        ws.second[i] = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
    }
    for &b in sys.order.iter().skip(1).rev() {
        let p = sys.joints[sys.parent_joint[b].unwrap_or(0)].parent;
        ws.mass[p] += ws.mass[b];
        let (f, s) = (ws.first[b], ws.second[b]);
        ws.first[p] += f;
        ws.second[p] += s;
    }
}

/// `H_s` of Eq. 3 / 6 about the object's centre of mass, factored for solving: with `S` the
/// first moment and `J` the inertia of the whole system about `r_0`,
/// `(P, L) = (w v0 + w0 x S, S x v0 + J w0)`; eliminating `v0` leaves the system's inertia about
/// its own centre of mass, `I_g = J - (|S|^2 E - S S^T) / w`, symmetric positive definite.
#[derive(Debug, Clone)]
struct LockedInertia {
    w: f64,
    s: Vector3<f64>,
    /// `I_g^-1`, by cofactors (a 3 x 3 symmetric positive definite matrix).
    ig_inv: Matrix3<f64>,
}

impl LockedInertia {
    fn of(ws: &GjmWorkspace) -> Result<Self, NumericError> {
        let (w, s, j) = (ws.mass[0], ws.first[0], ws.second[0]);
        let ig = j - (Matrix3::identity() * s.norm_squared() - s * s.transpose()) / w;
        let singular = NumericError::Singular {
            what: "H_s",
            condition: f64::INFINITY,
        };
        // Positive definite: the locked inertia of bodies of positive mass. Its leading minors
        // are checked on the way (Sylvester), so a degenerate one is an error, not a NaN.
        let (a, b, c) = (ig[(0, 0)], ig[(0, 1)], ig[(0, 2)]);
        let (d, e, f) = (ig[(1, 1)], ig[(1, 2)], ig[(2, 2)]);
        let (c00, c01, c02) = (d * f - e * e, c * e - b * f, b * e - c * d);
        let det = a * c00 + b * c01 + c * c02;
        if !(a > 0.0 && a * d - b * b > 0.0 && det > 0.0 && det.is_finite()) {
            return Err(singular);
        }
        let (c11, c12, c22) = (a * f - c * c, b * c - a * e, a * d - b * b);
        let ig_inv = Matrix3::new(c00, c01, c02, c01, c11, c12, c02, c12, c22) / det;
        Ok(Self { w, s, ig_inv })
    }

    /// `H_s^-1 (P, L)`: the object twist `(v0, w0)` that carries momentum `(P, L)`.
    fn solve(&self, p: &Vector3<f64>, l: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let w0 = self.ig_inv * (l - self.s.cross(p) / self.w);
        let v0 = (p - w0.cross(&self.s)) / self.w;
        (v0, w0)
    }
}

/// Column `j` of `H_m` (Eq. 3 / 6): the momentum `(P, L)` (angular about `r_0`) of the motion
/// a unit rate of joint `j` gives its subtree with the object held still.
fn joint_momentum(
    sys: &System,
    kin: &Kinematics,
    ws: &GjmWorkspace,
    j: usize,
) -> (Vector3<f64>, Vector3<f64>) {
    let joint = &sys.joints[j];
    let c = joint.child;
    let (m, s, second) = (ws.mass[c], &ws.first[c], &ws.second[c]);
    let k = &kin.joint_axis[j];
    let p = kin.joint_pos[j] - kin.com[0];
    match joint.kind.angular_column(k) {
        // Rotation about k through p: v_i = k x (r_i - p).
        Some(w) => (k.cross(&(s - p * m)), second * w - s.cross(&k.cross(&p))),
        // Translation along k.
        None => {
            let v = joint.kind.linear_column(k, &Vector3::zeros());
            (v * m, s.cross(&v))
        }
    }
}

/// The object map `-H_s^-1 H_m` (Eq. 4, 6 x n) into `ws` (read it with
/// [`GjmWorkspace::map`]): the object's twist `(v0, w0)` per unit joint rate under zero total
/// momentum, for the configuration whose kinematics are `kin`. Allocates nothing.
pub fn object_map_into(
    sys: &System,
    kin: &Kinematics,
    ws: &mut GjmWorkspace,
) -> Result<(), NumericError> {
    composites(sys, kin, ws);
    let h = LockedInertia::of(ws)?;
    for j in 0..sys.dof() {
        let (p, l) = joint_momentum(sys, kin, ws, j);
        let (v, w) = h.solve(&p, &l);
        let mut col = ws.map.column_mut(j);
        for r in 0..3 {
            col[r] = -v[r];
            col[3 + r] = -w[r];
        }
    }
    Ok(())
}

/// [`object_map_into`], returned as a new matrix.
pub fn object_map(
    sys: &System,
    kin: &Kinematics,
    ws: &mut GjmWorkspace,
) -> Result<Matrix6xX<f64>, NumericError> {
    object_map_into(sys, kin, ws)?;
    Ok(ws.map.clone())
}

/// The object twist `(v0, w0)` that the joint rates `qdot` give under zero total momentum:
/// `-H_s^-1 H_m qdot` (Eq. 4), by one solve of the summed joint momentum. The GJM's prediction
/// that the comparison with an engine rests on, and the analytic plant's law of motion: one
/// function for both. Allocates nothing.
pub fn object_twist(
    sys: &System,
    kin: &Kinematics,
    qdot: &DVector<f64>,
    ws: &mut GjmWorkspace,
) -> Result<Vector6<f64>, NumericError> {
    prepare_configuration(sys, kin, ws)?;
    Ok(object_twist_prepared(sys, kin, qdot, ws))
}

/// The part of [`object_twist`] that depends on the configuration alone: the subtree
/// composites and the factored `H_s`, kept in `ws` for [`object_twist_prepared`].
pub(crate) fn prepare_configuration(
    sys: &System,
    kin: &Kinematics,
    ws: &mut GjmWorkspace,
) -> Result<(), NumericError> {
    composites(sys, kin, ws);
    ws.locked = Some(LockedInertia::of(ws)?);
    Ok(())
}

/// [`object_twist`] for new joint rates at the configuration last given to
/// [`prepare_configuration`] (`kin` must be the kinematics it was given): the same arithmetic,
/// without recomputing the composites.
///
/// # Panics
/// If `ws` was never prepared, a programming error.
pub(crate) fn object_twist_prepared(
    sys: &System,
    kin: &Kinematics,
    qdot: &DVector<f64>,
    ws: &GjmWorkspace,
) -> Vector6<f64> {
    let h = ws
        .locked
        .as_ref()
        .expect("object_twist_prepared after prepare_configuration");
    let (mut p, mut l) = (Vector3::zeros(), Vector3::zeros());
    for j in 0..sys.dof() {
        let (pj, lj) = joint_momentum(sys, kin, ws, j);
        p += pj * qdot[j];
        l += lj * qdot[j];
    }
    let (v, w) = h.solve(&p, &l);
    Vector6::new(-v.x, -v.y, -v.z, -w.x, -w.y, -w.z)
}

/// The object twist `(v0, w0)` predicted for the joint rates `qdot` ([`object_twist`]).
pub fn predicted_object_twist(
    sys: &System,
    kin: &Kinematics,
    qdot: &DVector<f64>,
    ws: &mut GjmWorkspace,
) -> Result<Vector6<f64>, NumericError> {
    object_twist(sys, kin, qdot, ws)
}

/// `H_s` (6 x 6) and `H_m` (6 x n) of Eq. 3 / 6 from the subtree composites, with the angular
/// momentum about the object's centre of mass: the matrices [`object_map_into`] solves, for
/// checking them against the brute-force sum of `momentum::momentum_matrices`.
pub fn composite_momentum_matrices(
    sys: &System,
    kin: &Kinematics,
    ws: &mut GjmWorkspace,
) -> (Matrix6<f64>, Matrix6xX<f64>) {
    composites(sys, kin, ws);
    let (w, s, j) = (ws.mass[0], ws.first[0], ws.second[0]);
    let mut hs = Matrix6::zeros();
    hs.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * w));
    hs.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(&s)));
    hs.fixed_view_mut::<3, 3>(3, 0).copy_from(&skew(&s));
    hs.fixed_view_mut::<3, 3>(3, 3).copy_from(&j);
    let mut hm = Matrix6xX::zeros(sys.dof());
    for jt in 0..sys.dof() {
        let (p, l) = joint_momentum(sys, kin, ws, jt);
        for r in 0..3 {
            hm[(r, jt)] = p[r];
            hm[(3 + r, jt)] = l[r];
        }
    }
    (hs, hm)
}

/// `J*` of Eq. 5 / 7 (6 x n) into `out` for the configuration whose kinematics are `kin`: rows
/// are the interest point's linear velocity and the task body's angular velocity in the world
/// frame, per rad/s (or m/s) of joint rate. Allocates nothing.
///
/// For the object as task body this is exactly `J_s (-H_s^-1 H_m)`: per column,
/// `(v0 + w0 x (p_int - r_0), w0)`. For another body (e.g. an end-effector) the joints between
/// object and body add their own, fixed-base, Jacobian:
/// `J* = J_s (-H_s^-1 H_m) + [J_T(p_int); J_R(body)]`.
pub fn gjm_into(
    sys: &System,
    kin: &Kinematics,
    task: &InterestPoint,
    ws: &mut GjmWorkspace,
    out: &mut Matrix6xX<f64>,
) -> Result<(), NumericError> {
    if out.ncols() != sys.dof() {
        return Err(NumericError::SizeMismatch {
            what: "J* columns",
            got: out.ncols(),
            expected: sys.dof(),
        });
    }
    object_map_into(sys, kin, ws)?;
    let p = task.world(kin);
    let arm = p - kin.com[0];
    for j in 0..sys.dof() {
        let m = ws.map.column(j);
        let v0 = Vector3::new(m[0], m[1], m[2]);
        let w0 = Vector3::new(m[3], m[4], m[5]);
        let mut lin = v0 + w0.cross(&arm);
        let mut ang = w0;
        if task.body != 0 && sys.support[task.body][j] {
            let joint = &sys.joints[j];
            let k = &kin.joint_axis[j];
            lin += joint.kind.linear_column(k, &(p - kin.joint_pos[j]));
            if let Some(a) = joint.kind.angular_column(k) {
                ang += a;
            }
        }
        let mut col = out.column_mut(j);
        for r in 0..3 {
            col[r] = lin[r];
            col[3 + r] = ang[r];
        }
    }
    Ok(())
}

/// [`gjm_into`], returned as a new matrix.
pub fn gjm(
    sys: &System,
    kin: &Kinematics,
    task: &InterestPoint,
    ws: &mut GjmWorkspace,
) -> Result<Matrix6xX<f64>, NumericError> {
    let mut out = Matrix6xX::zeros(sys.dof());
    gjm_into(sys, kin, task, ws, &mut out)?;
    Ok(out)
}

/// Selects `rows` of a 6 x n GJM, e.g. the planar task's `(x, y, theta)` rows.
pub fn select_rows(j: &Matrix6xX<f64>, rows: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), j.ncols(), |r, c| j[(rows[r], c)])
}

/// The conventional GJM (Umetani and Yoshida) of the object's twist: the tree re-rooted at
/// `base` (a robot's own body), with the base's pose as the floating coordinates, and the
/// object treated as the end of the chain. Returns the 6 x n map from joint rates to
/// `(v0, w0)` of the object's centre of mass: an independent derivation of Eq. 4, which must
/// agree with [`object_map`] on the object-rooted tree.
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
    let rkin = Kinematics::of(&rerooted, &st);
    Ok(gjm(&rerooted, &rkin, &task, &mut ws)?)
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
