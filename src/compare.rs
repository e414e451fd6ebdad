//! How closely the GJM matches a plant: the metrics of `shared/DESIGN.md`.
//!
//! * **GJM prediction error**: at the end of every sample, the plant's object twist against
//!   `J*(plant state) * plant joint rates` (the map of Eq. 4 from joint rates to the object's
//!   twist `(v0, w0)`, 6-D, SI units), relative to the twist's size with a floor of 1% of the
//!   run's peak twist (at rest the ratio means nothing).
//! * **Probed Jacobian**: a unit rate on each joint alone for one sample from rest, on a copy
//!   of the plant, against `J*` at the probe's end state times the joint rates the plant
//!   actually reached.
//! * **Divergence**: object position [m] and attitude [deg] of a plant against a reference run.
//! * **Motor tracking**: actual against applied joint rates.

use crate::gjm::{base_map_from_kin, GjmWorkspace};
use crate::harness::Trajectory;
use crate::kinematics::forward_kinematics;
use crate::model::System;
use crate::se3;
use crate::state::State;
use nalgebra::{DVector, Point3, Vector6};

/// `J*` object map (Eq. 4) at `state` times `qdot`: the predicted object twist `(v0, w0)`.
pub fn predicted_twist(
    sys: &System,
    state: &State,
    qdot: &DVector<f64>,
    ws: &mut GjmWorkspace,
) -> Vector6<f64> {
    forward_kinematics(sys, state, &mut ws.kin);
    match base_map_from_kin(sys, ws) {
        Ok(map) => {
            let v = map * qdot;
            Vector6::from_column_slice(v.as_slice())
        }
        Err(_) => Vector6::from_element(f64::NAN),
    }
}

/// Summary statistics of a series.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest value.
    pub max: f64,
}

impl Stats {
    /// Statistics of `v` (NaN entries count as infinitely bad).
    pub fn of(v: &[f64]) -> Self {
        if v.is_empty() {
            return Self::default();
        }
        let mut s: Vec<f64> = v.iter().map(|x| if x.is_nan() { f64::INFINITY } else { *x }).collect();
        s.sort_by(|a, b| a.total_cmp(b));
        let at = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
        Self {
            median: at(0.5),
            p95: at(0.95),
            max: s[s.len() - 1],
        }
    }
}

/// The GJM prediction error of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct GjmPrediction {
    /// Relative error per sample interval.
    pub relative: Vec<f64>,
    /// Absolute error per sample interval [SI: m/s and rad/s combined].
    pub absolute: Vec<f64>,
    /// The floor under the relative error's denominator [m/s, rad/s].
    pub floor: f64,
}

/// GJM prediction error at the end of every sample interval of `traj`.
pub fn gjm_prediction(sys: &System, traj: &Trajectory) -> GjmPrediction {
    let mut ws = GjmWorkspace::new(sys);
    let mut abs = Vec::new();
    let mut size = Vec::new();
    for s in &traj.samples {
        if let Some(r) = &s.readings {
            let pred = predicted_twist(sys, &r.state, &r.joint_rates, &mut ws);
            let actual = r.object_twist.to_vector();
            abs.push((actual - pred).norm());
            size.push(actual.norm());
        }
    }
    let peak = size.iter().copied().fold(0.0, f64::max);
    let floor = (0.01 * peak).max(f64::MIN_POSITIVE);
    let relative = abs.iter().zip(&size).map(|(a, s)| a / s.max(floor)).collect();
    GjmPrediction {
        relative,
        absolute: abs,
        floor,
    }
}

/// Probed-Jacobian error of every probe in `traj`: `(sample, joint, relative error)`, the
/// error relative to `|J* qdot_actual|`.
pub fn probe_errors(sys: &System, traj: &Trajectory) -> Vec<(usize, usize, f64)> {
    let mut ws = GjmWorkspace::new(sys);
    let mut out = Vec::new();
    for (k, probes) in &traj.probes {
        for p in probes {
            let pred = predicted_twist(sys, &p.state, &p.joint_rates, &mut ws);
            let err = (p.twist.to_vector() - pred).norm() / pred.norm().max(f64::MIN_POSITIVE);
            out.push((*k, p.joint, err));
        }
    }
    out
}

/// Position [m] of the object's centre of mass and attitude [rad] of the object, of `b`
/// against `a`, at every sample both have.
pub fn divergence(sys: &System, a: &Trajectory, b: &Trajectory) -> Vec<(f64, f64)> {
    let com = Point3::from(sys.bodies[0].com);
    a.samples
        .iter()
        .zip(&b.samples)
        .map(|(x, y)| {
            let dp = (x.state.root.transform_point(&com) - y.state.root.transform_point(&com)).norm();
            let dr = se3::log(&(x.state.root.rotation * y.state.root.rotation.inverse())).norm();
            (dp, dr)
        })
        .collect()
}

/// The final object pose difference of `b` against `a` as a signed 6-vector
/// (centre-of-mass position [m], rotation vector [rad]), for Richardson extrapolation.
pub fn final_difference(sys: &System, a: &Trajectory, b: &Trajectory) -> Vector6<f64> {
    let com = Point3::from(sys.bodies[0].com);
    let (x, y) = (&a.samples[a.samples.len() - 1], &b.samples[b.samples.len() - 1]);
    let dp = y.state.root.transform_point(&com) - x.state.root.transform_point(&com);
    let dr = se3::log(&(y.state.root.rotation * x.state.root.rotation.inverse()));
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// Largest difference between actual and applied joint rates, per sample [rad/s].
pub fn motor_tracking(traj: &Trajectory) -> Vec<f64> {
    traj.samples
        .iter()
        .filter_map(|s| s.readings.as_ref().map(|r| (&r.joint_rates - &s.applied).amax()))
        .collect()
}

/// Least-squares slope of `log y` against `log x`: the observed order of `y ~ C x^p`.
pub fn fitted_order(x: &[f64], y: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| **a > 0.0 && **b > 0.0)
        .map(|(a, b)| (a.ln(), b.ln()))
        .collect();
    let n = pts.len() as f64;
    if n < 2.0 {
        return f64::NAN;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}
