//! How closely the GJM matches a plant: the metrics of `shared/DESIGN.md`.
//!
//! * **GJM prediction error**: at the end of every sample, the plant's object twist against
//!   `J*(plant state) * plant joint rates` (the map of Eq. 4 from joint rates to the object's
//!   twist `(v0, w0)`, 6-D, SI units), relative to the twist's size with a floor of 1% of the
//!   run's peak twist (at rest the ratio means nothing).
//! * **Probed Jacobian**: a unit rate on each joint alone for one sample from rest, on a copy
//!   of the plant, against `J*` at the probe's end state times the joint rates the plant
//!   actually reached.
//! * **Divergence**: object position \[m\] and attitude \[deg\] of a plant against a reference run.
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
        let mut s: Vec<f64> = v
            .iter()
            .map(|x| if x.is_nan() { f64::INFINITY } else { *x })
            .collect();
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
    /// The floor under the relative error's denominator \[m/s, rad/s\].
    pub floor: f64,
}

/// GJM prediction error at the end of every sample interval of `traj`: the plant's twist and
/// joint rates at the end of the interval, `J*` at the plant's configuration there.
pub fn gjm_prediction(sys: &System, traj: &Trajectory) -> GjmPrediction {
    gjm_prediction_at(sys, traj, false)
}

/// [`gjm_prediction`] with `J*` evaluated at the configuration at the *start* of each
/// interval instead (`at_start = true`): how much the choice of evaluation point matters.
pub fn gjm_prediction_at(sys: &System, traj: &Trajectory, at_start: bool) -> GjmPrediction {
    let mut ws = GjmWorkspace::new(sys);
    let mut abs = Vec::new();
    let mut size = Vec::new();
    for s in &traj.samples {
        if let Some(r) = &s.readings {
            let at = if at_start { &s.state } else { &r.state };
            let pred = predicted_twist(sys, at, &r.joint_rates, &mut ws);
            let actual = r.object_twist.to_vector();
            abs.push((actual - pred).norm());
            size.push(actual.norm());
        }
    }
    let peak = size.iter().copied().fold(0.0, f64::max);
    let floor = (0.01 * peak).max(f64::MIN_POSITIVE);
    let relative = abs
        .iter()
        .zip(&size)
        .map(|(a, s)| a / s.max(floor))
        .collect();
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

/// Position \[m\] of the object's centre of mass and attitude \[rad\] of the object, of `b`
/// against `a`, at every sample both have.
pub fn divergence(sys: &System, a: &Trajectory, b: &Trajectory) -> Vec<(f64, f64)> {
    let com = Point3::from(sys.bodies[0].com);
    a.samples
        .iter()
        .zip(&b.samples)
        .map(|(x, y)| {
            let dp =
                (x.state.root.transform_point(&com) - y.state.root.transform_point(&com)).norm();
            let dr = se3::log(&(x.state.root.rotation * y.state.root.rotation.inverse())).norm();
            (dp, dr)
        })
        .collect()
}

/// The final object pose difference of `b` against `a` as a signed 6-vector
/// (centre-of-mass position \[m\], rotation vector \[rad\]), for Richardson extrapolation.
pub fn final_difference(sys: &System, a: &Trajectory, b: &Trajectory) -> Vector6<f64> {
    let com = Point3::from(sys.bodies[0].com);
    let (x, y) = (
        &a.samples[a.samples.len() - 1],
        &b.samples[b.samples.len() - 1],
    );
    let dp = y.state.root.transform_point(&com) - x.state.root.transform_point(&com);
    let dr = se3::log(&(y.state.root.rotation * x.state.root.rotation.inverse()));
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// Largest difference between actual and applied joint rates, per sample \[rad/s\].
pub fn motor_tracking(traj: &Trajectory) -> Vec<f64> {
    traj.samples
        .iter()
        .filter_map(|s| {
            s.readings
                .as_ref()
                .map(|r| (&r.joint_rates - &s.applied).amax())
        })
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

/// One level of a convergence study.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Level {
    /// Engine substeps per sample.
    pub substeps: usize,
    /// Substep length \[s\].
    pub h: f64,
    /// Final object pose difference against the analytic run, signed: centre-of-mass
    /// position \[m\] and rotation vector \[rad\].
    pub final_difference: [f64; 6],
    /// |final position difference| \[m\].
    pub final_position: f64,
    /// |final attitude difference| \[deg\].
    pub final_attitude_deg: f64,
    /// Largest attitude divergence over the run \[deg\].
    pub max_attitude_deg: f64,
    /// Median relative GJM prediction error.
    pub gjm_median: f64,
    /// Largest |L| over the run relative to its scale.
    pub angular_momentum_drift: f64,
    /// Wall-clock cost per sample of the engine run \[us\] (indicative; see the benches).
    pub cost_us_per_sample: f64,
    /// |final attitude difference| \[deg\] against an analytic run driven by the *engine's own*
    /// joint motion (its per-sample mean rates, so the joint angles agree at every sample):
    /// motor tracking removed, what is left is the object's motion alone.
    pub matched_final_attitude_deg: f64,
    /// |final position difference| \[m\] of the same comparison.
    pub matched_final_position: f64,
}

/// A convergence study: the engine replaying the analytic run's joint rates open loop at
/// increasing substep counts.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Convergence {
    /// The engine formulation.
    pub engine: String,
    /// The levels, coarsest first.
    pub levels: Vec<Level>,
    /// Least-squares order of |final difference| against h.
    pub order: f64,
    /// Order of each successive pair of levels.
    pub pairwise_orders: Vec<f64>,
    /// Richardson extrapolation of the final difference to h = 0 (with the fitted order) from
    /// the two finest levels: what is left is model mismatch. Position \[m\], attitude \[deg\].
    pub extrapolated_position: f64,
    /// See `extrapolated_position`; attitude \[deg\].
    pub extrapolated_attitude_deg: f64,
    /// Least-squares order of the matched attitude difference (engine against the analytic
    /// plant driven by the engine's own joint motion) against h.
    pub matched_order: f64,
}

/// Runs the convergence study of `engine` ("multibody" or "impulse") on `sc` at each substep
/// count in `substeps` (increasing).
pub fn convergence(
    sc: &crate::scenario::Scenario,
    engine: &str,
    substeps: &[usize],
) -> Result<Convergence, crate::harness::RunError> {
    use crate::harness::{run, run_analytic, Drive};
    use crate::plant::{impulse::ImpulsePlant, multibody::MultibodyPlant, Plant};
    let reference = run_analytic(sc)?;
    let drive = Drive::Replay(reference.applied_rates());
    let mut levels = Vec::new();
    for &m in substeps {
        let mut spec = sc.engine;
        spec.substeps = m;
        let started = std::time::Instant::now();
        let mut plant: Box<dyn Plant> = match engine {
            "impulse" => Box::new(ImpulsePlant::new(&sc.system, &sc.initial, &spec)?),
            _ => Box::new(MultibodyPlant::new(&sc.system, &sc.initial, &spec)?),
        };
        let mut plants: Vec<&mut dyn Plant> = vec![plant.as_mut()];
        let traj = run(sc, &mut plants, &drive, &[], |_, _| Ok(()))?.remove(0);
        let cost = started.elapsed().as_secs_f64() * 1e6 / sc.samples().max(1) as f64;
        let d = final_difference(&sc.system, &reference, &traj);
        let div = divergence(&sc.system, &reference, &traj);
        let figs = crate::report::plant_figures(&sc.system, &traj);
        // The analytic plant driven by the engine's own joint motion.
        let engine_rates: Vec<nalgebra::DVector<f64>> = traj
            .samples
            .windows(2)
            .map(|w| (&w[1].state.q - &w[0].state.q) / sc.controller.period)
            .collect();
        let mut matched = crate::plant::analytic::AnalyticPlant::new(
            &sc.system,
            &sc.initial,
            sc.analytic.substeps,
        );
        let mut mp: Vec<&mut dyn Plant> = vec![&mut matched];
        let matched = run(
            sc,
            &mut mp,
            &Drive::Replay(engine_rates),
            &[],
            |_, _| Ok(()),
        )?
        .remove(0);
        let dm = final_difference(&sc.system, &matched, &traj);
        levels.push(Level {
            matched_final_attitude_deg: dm.fixed_rows::<3>(3).norm().to_degrees(),
            matched_final_position: dm.fixed_rows::<3>(0).norm(),
            substeps: m,
            h: sc.controller.period / m as f64,
            final_difference: [d[0], d[1], d[2], d[3], d[4], d[5]],
            final_position: d.fixed_rows::<3>(0).norm(),
            final_attitude_deg: d.fixed_rows::<3>(3).norm().to_degrees(),
            max_attitude_deg: div.iter().map(|x| x.1).fold(0.0, f64::max).to_degrees(),
            gjm_median: Stats::of(&gjm_prediction(&sc.system, &traj).relative).median,
            angular_momentum_drift: figs
                .get("relative_angular_momentum_drift")
                .map(|f| f.value)
                .unwrap_or(f64::NAN),
            cost_us_per_sample: cost,
        });
    }
    let h: Vec<f64> = levels.iter().map(|l| l.h).collect();
    let size: Vec<f64> = levels
        .iter()
        .map(|l| Vector6::from_row_slice(&l.final_difference).norm())
        .collect();
    let order = fitted_order(&h, &size);
    let pairwise_orders = levels
        .windows(2)
        .map(|w| fitted_order(&[w[0].h, w[1].h], &[size_of(&w[0]), size_of(&w[1])]))
        .collect();
    let (mut ep, mut ea) = (f64::NAN, f64::NAN);
    if levels.len() >= 2 {
        let c = &levels[levels.len() - 2];
        let f = &levels[levels.len() - 1];
        let ratio = c.h / f.h;
        let dc = Vector6::from_row_slice(&c.final_difference);
        let df = Vector6::from_row_slice(&f.final_difference);
        let d0 = df - (dc - df) / (ratio.powf(order) - 1.0);
        ep = d0.fixed_rows::<3>(0).norm();
        ea = d0.fixed_rows::<3>(3).norm().to_degrees();
    }
    let matched: Vec<f64> = levels
        .iter()
        .map(|l| l.matched_final_attitude_deg)
        .collect();
    let matched_order = fitted_order(&h, &matched);
    Ok(Convergence {
        matched_order,
        engine: engine.to_string(),
        levels,
        order,
        pairwise_orders,
        extrapolated_position: ep,
        extrapolated_attitude_deg: ea,
    })
}

fn size_of(l: &Level) -> f64 {
    Vector6::from_row_slice(&l.final_difference).norm()
}

/// The engine-agreement figures of a plant's run against the reference run `reference`
/// (the analytic plant's, same drive): GJM prediction error, probed Jacobian, divergence,
/// motor tracking.
pub fn agreement_figures(
    sys: &System,
    reference: &Trajectory,
    traj: &Trajectory,
) -> crate::report::Figures {
    let mut f = crate::report::Figures::default();
    let g = gjm_prediction(sys, traj);
    let gs = Stats::of(&g.relative);
    f.push(
        "gjm_prediction_error_median",
        gs.median,
        "1",
        "|twist - J* qdot| / max(|twist|, floor), median over samples",
    );
    f.push(
        "gjm_prediction_error_p95",
        gs.p95,
        "1",
        "95th percentile of the same",
    );
    f.push(
        "gjm_prediction_error_max",
        gs.max,
        "1",
        "largest of the same",
    );
    f.push(
        "gjm_prediction_floor",
        g.floor,
        "m/s, rad/s",
        "floor: 1% of the run's peak object twist",
    );
    let gstart = Stats::of(&gjm_prediction_at(sys, traj, true).relative);
    f.push(
        "gjm_prediction_error_median_start_of_sample",
        gstart.median,
        "1",
        "the same median with J* at the start-of-sample configuration",
    );
    let pe = probe_errors(sys, traj);
    let pmax = pe.iter().map(|x| x.2).fold(0.0, f64::max);
    f.push(
        "probed_jacobian_error_max",
        pmax,
        "1",
        "unit rate per joint from rest, one sample: |twist - J* qdot| / |J* qdot|",
    );
    let div = divergence(sys, reference, traj);
    let last = div.last().copied().unwrap_or((0.0, 0.0));
    f.push(
        "final_divergence_position",
        last.0,
        "m",
        "object centre of mass against the analytic run, at the end",
    );
    f.push(
        "final_divergence_attitude",
        last.1.to_degrees(),
        "deg",
        "object attitude against the analytic run, at the end",
    );
    f.push(
        "max_divergence_position",
        div.iter().map(|x| x.0).fold(0.0, f64::max),
        "m",
        "largest over the run",
    );
    f.push(
        "max_divergence_attitude",
        div.iter().map(|x| x.1).fold(0.0, f64::max).to_degrees(),
        "deg",
        "largest over the run",
    );
    let mt = Stats::of(&motor_tracking(traj));
    f.push(
        "motor_tracking_median",
        mt.median,
        "rad/s",
        "|actual - applied joint rate|, median over samples",
    );
    f.push("motor_tracking_max", mt.max, "rad/s", "largest of the same");
    let slip = traj
        .samples
        .iter()
        .filter_map(|s| s.readings.as_ref().map(|r| r.joint_slip))
        .fold(0.0, f64::max);
    f.push(
        "max_joint_slip",
        slip,
        "m",
        "largest distance between the two halves of a joint anchor",
    );
    f
}
