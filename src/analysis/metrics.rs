//! The per-sample metrics of "how closely the GJM matches a plant" (`shared/DESIGN.md`), one
//! function each. The figures of the report, the baselines, the convergence study and the
//! per-sample values of the log all come from these functions and nothing else.

use crate::algorithms::gjm::{gjm_into, js, predicted_object_twist, GjmWorkspace, InterestPoint};
use crate::algorithms::kinematics::{body_twists, Kinematics};
use crate::algorithms::momentum::{momentum_scale, system_com};
use crate::model::System;
use crate::plant::Readings;
use crate::se3;
use crate::state::{Momentum, State};
use nalgebra::{DVector, Matrix6xX, Point3, Vector3, Vector6};

/// The GJM prediction error of one reading, before normalisation: `|twist - J* qdot|` with
/// `J*` (the object map of Eq. 4) at the configuration `kin` and the plant's own joint rates,
/// and `|twist|` (SI: m/s and rad/s combined). NaN where `J*` cannot be evaluated.
pub fn gjm_error(
    sys: &System,
    kin: &Kinematics,
    r: &Readings,
    ws: &mut GjmWorkspace,
) -> (f64, f64) {
    let pred = predicted_object_twist(sys, kin, &r.joint_rates, ws)
        .unwrap_or_else(|_| Vector6::from_element(f64::NAN));
    let actual = r.object_twist.to_vector();
    ((actual - pred).norm(), actual.norm())
}

/// The engine's own model against the GJM at one configuration `kin`, no integration in it:
/// `J*` from the engine's object map `engine` (`-M_rr^-1 M_rj` from its mass matrix, see
/// [`Plant::model_object_map`](crate::plant::Plant::model_object_map)) mapped to the task
/// frame of `task`, against the GJM's `J*` (Eqs. 5 and 7), in the task's `rows`: the largest
/// entry of the difference over the largest entry of the GJM's `J*`. Both share the
/// fixed-base part of `J*` (the joints between the object and the task body), so the
/// difference is `J_s (engine - (-H_s^-1 H_m))` (Eq. 2), computed so. `jstar` is scratch space
/// (6 x n). NaN where the GJM cannot be evaluated.
pub fn model_jacobian_error(
    sys: &System,
    kin: &Kinematics,
    task: &InterestPoint,
    rows: &[usize],
    engine: &Matrix6xX<f64>,
    ws: &mut GjmWorkspace,
    jstar: &mut Matrix6xX<f64>,
) -> f64 {
    if gjm_into(sys, kin, task, ws, jstar).is_err() || engine.ncols() != jstar.ncols() {
        return f64::NAN;
    }
    let diff = js(&task.world(kin), &kin.com[0]) * (engine - ws.map());
    let largest = |m: &Matrix6xX<f64>| rows.iter().map(|&r| m.row(r).amax()).fold(0.0, f64::max);
    if diff.iter().any(|x| x.is_nan()) {
        return f64::NAN;
    }
    relative(largest(&diff), largest(jstar))
}

/// The floor under the relative GJM prediction error's denominator: 1% of the run's peak
/// object twist `|twist|` (at rest the ratio would mean nothing).
pub fn gjm_floor(twist_norms: &[f64]) -> f64 {
    let peak = twist_norms.iter().copied().fold(0.0, f64::max);
    (0.01 * peak).max(f64::MIN_POSITIVE)
}

/// The relative GJM prediction error: `|twist - J* qdot| / max(|twist|, floor)`.
pub fn gjm_relative(absolute: f64, twist_norm: f64, floor: f64) -> f64 {
    absolute / twist_norm.max(floor)
}

/// The probed-Jacobian error of one probe: the plant's twist against `J*` at the probe's end
/// configuration `kin` times the rates it reached, relative to `|J* qdot|`.
pub fn probe_error(
    sys: &System,
    kin: &Kinematics,
    twist: &Vector6<f64>,
    rates: &DVector<f64>,
    ws: &mut GjmWorkspace,
) -> f64 {
    let pred = predicted_object_twist(sys, kin, rates, ws)
        .unwrap_or_else(|_| Vector6::from_element(f64::NAN));
    (twist - pred).norm() / pred.norm().max(f64::MIN_POSITIVE)
}

/// The object of one configuration against another's: the position of the object's centre of
/// mass and its attitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Divergence {
    /// `r_0(reference) - r_0(other)` \[m\].
    pub position: Vector3<f64>,
    /// Rotation vector of `R_0(reference) R_0(other)^T` \[rad\].
    pub attitude: Vector3<f64>,
}

impl Divergence {
    /// The object of `other` against `reference`.
    pub fn of(sys: &System, reference: &State, other: &State) -> Self {
        let com = Point3::from(sys.bodies[0].com);
        Self {
            position: reference.root.transform_point(&com) - other.root.transform_point(&com),
            attitude: se3::log(&(reference.root.rotation * other.root.rotation.inverse())),
        }
    }

    /// Distance \[m\].
    pub fn distance(&self) -> f64 {
        self.position.norm()
    }

    /// Angle \[rad\].
    pub fn angle(&self) -> f64 {
        self.attitude.norm()
    }

    /// As one signed 6-vector `(position, rotation vector)`, for extrapolation.
    pub fn to_vector(&self) -> Vector6<f64> {
        let (p, a) = (&self.position, &self.attitude);
        Vector6::new(p.x, p.y, p.z, a.x, a.y, a.z)
    }
}

/// The momentum of one reading, in the terms the drift figures use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentumReading {
    /// |P| \[kg m/s\].
    pub linear: f64,
    /// |L| about the system's centre of mass \[kg m^2/s\] (independent of where the scene
    /// sits).
    pub angular: f64,
    /// The motion's linear scale `sum m_i |v_i|` \[kg m/s\].
    pub linear_scale: f64,
    /// The motion's angular scale `sum |I_i w_i| + |r_i - r_g| m_i |v_i|` \[kg m^2/s\].
    pub angular_scale: f64,
}

/// Angular momentum about the system's centre of mass from the momentum about the origin.
pub fn about_com(sys: &System, kin: &Kinematics, m: &Momentum) -> Vector3<f64> {
    let rg = system_com(sys, kin);
    m.angular - rg.cross(&m.linear)
}

/// The momentum of a reading whose configuration has the kinematics `kin`; the scales come
/// from the body twists that the reading's object twist and joint rates give.
pub fn momentum_reading(sys: &System, kin: &Kinematics, r: &Readings) -> MomentumReading {
    let twists = body_twists(sys, kin, &r.object_twist, &r.joint_rates);
    let (linear_scale, angular_scale) = momentum_scale(sys, kin, &twists);
    MomentumReading {
        linear: r.momentum.linear.norm(),
        angular: about_com(sys, kin, &r.momentum).norm(),
        linear_scale,
        angular_scale,
    }
}

/// How well the plant's joints followed the rate they were given: the largest
/// `|actual - applied|` \[rad/s or m/s\].
pub fn motor_tracking(actual: &DVector<f64>, applied: &DVector<f64>) -> f64 {
    (actual - applied).amax()
}

/// A ratio that is zero when the scale is (nothing moved, nothing drifted).
pub fn relative(value: f64, scale: f64) -> f64 {
    if scale > 0.0 {
        value / scale
    } else {
        0.0
    }
}
