//! The analysis of one plant's run against the reference run: every per-sample series of
//! [`super::metrics`], computed once, and the figures reduced from them. The report, the
//! baselines and the log all read this.

use super::figure::{FigureId as F, Figures};
use super::metrics::{
    gjm_error, gjm_floor, gjm_relative, model_jacobian_error, momentum_reading, motor_tracking,
    probe_error, relative, Divergence, MomentumReading,
};
use super::stats::Stats;
use crate::algorithms::gjm::{GjmWorkspace, InterestPoint};
use crate::algorithms::kinematics::{forward_kinematics, Kinematics};
use crate::algorithms::momentum::system_com;
use crate::control::TaskSpace;
use crate::model::System;
use crate::run::{MatchedRuns, Trajectory};
use crate::se3;

/// The GJM prediction error of a run, per sample interval.
#[derive(Debug, Clone, PartialEq)]
pub struct GjmSeries {
    /// `|twist - J* qdot|` \[SI: m/s and rad/s combined\].
    pub absolute: Vec<f64>,
    /// `|twist|`.
    pub twist: Vec<f64>,
    /// The floor of the relative error's denominator.
    pub floor: f64,
    /// `absolute / max(twist, floor)`.
    pub relative: Vec<f64>,
}

impl GjmSeries {
    fn new(absolute: Vec<f64>, twist: Vec<f64>) -> Self {
        let floor = gjm_floor(&twist);
        let relative = absolute
            .iter()
            .zip(&twist)
            .map(|(&a, &s)| gjm_relative(a, s, floor))
            .collect();
        Self {
            absolute,
            twist,
            floor,
            relative,
        }
    }
}

/// Every per-sample series of one plant's run. Interval series (`gjm`, `momentum`, ...) have
/// one entry per sample that has readings (all but the last); sample series (`divergence`,
/// `com_drift`) one per sample.
#[derive(Debug, Clone)]
pub struct Series {
    /// GJM prediction error with `J*` at the end-of-sample configuration (where the plant's
    /// twist and rates are read).
    pub gjm: GjmSeries,
    /// The same with `J*` at the start-of-sample configuration.
    pub gjm_start: GjmSeries,
    /// Momentum at the end of each sample.
    pub momentum: Vec<MomentumReading>,
    /// Largest |actual - applied joint rate| at the end of each sample.
    pub motor_tracking: Vec<f64>,
    /// Joint slip at the end of each sample \[m\].
    pub joint_slip: Vec<f64>,
    /// The object against the reference run's at each sample.
    pub divergence: Vec<Divergence>,
    /// Displacement of the system's centre of mass from its start at each sample \[m\].
    pub com_drift: Vec<f64>,
    /// The engine's own model against the GJM at each sample
    /// ([`model_jacobian_error`]); empty for a plant without a mass matrix of its own.
    pub model_jacobian: Vec<f64>,
}

/// The error budget of an engine run: its final divergence from the reference run split into
/// what the controller's feedback, the drive and the integrator add. Position parts add up to
/// the total exactly (up to round-off); attitude parts to first order in the angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// The reference plant under this plant's commands, against the reference run.
    pub feedback: Divergence,
    /// The reference plant under this plant's joint motion, against it under the commands.
    pub drive: Divergence,
    /// This plant against the reference plant under its joint motion.
    pub integrator: Divergence,
    /// Largest |joint coordinate - integral of the commanded rates| \[rad or m\].
    pub joint_angle_error: f64,
}

impl Budget {
    /// The budget of `traj` (final samples), from its matched runs.
    pub fn of(
        sys: &System,
        reference: &Trajectory,
        traj: &Trajectory,
        matched: &MatchedRuns,
    ) -> Self {
        fn last(t: &Trajectory) -> &crate::state::State {
            &t.samples[t.samples.len() - 1].state
        }
        let (r, c, a, e) = (
            last(reference),
            last(&matched.commanded),
            last(&matched.actual),
            last(traj),
        );
        let joint_angle_error = traj
            .samples
            .iter()
            .zip(&matched.commanded.samples)
            .map(|(x, y)| (&x.state.q - &y.state.q).amax())
            .fold(0.0, f64::max);
        Self {
            feedback: Divergence::of(sys, r, c),
            drive: Divergence::of(sys, c, a),
            integrator: Divergence::of(sys, a, e),
            joint_angle_error,
        }
    }

    /// Nothing: the reference against itself.
    pub fn zero() -> Self {
        let z = Divergence {
            position: nalgebra::Vector3::zeros(),
            attitude: nalgebra::Vector3::zeros(),
        };
        Self {
            feedback: z,
            drive: z,
            integrator: z,
            joint_angle_error: 0.0,
        }
    }
}

/// One plant's run, analysed.
#[derive(Debug, Clone)]
pub struct PlantAnalysis {
    /// Every per-sample series.
    pub series: Series,
    /// The error budget of its final divergence.
    pub budget: Budget,
    /// Probed-Jacobian errors: `(sample, joint, relative error)`.
    pub probes: Vec<(usize, usize, f64)>,
    /// The figures.
    pub figures: Figures,
    /// Where the largest excursions past the joints' limits happened.
    pub limits: LimitExcursions,
}

/// The largest excursion past a joint limit: how far, which joint, at which sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Excursion {
    /// How far past the limit \[rad or m; rad/s or m/s\]; 0 when every joint stayed within.
    pub value: f64,
    /// The joint (index into `System::joints`) that went furthest; `None` when none went past.
    pub joint: Option<usize>,
    /// The sample it happened at.
    pub k: usize,
}

/// The largest excursions of a run past the joints' position and rate limits, each `None`
/// when no joint has such a limit ([`crate::model::JointLimits`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimitExcursions {
    /// Past a position limit: the coordinate at each sample `t_k`.
    pub position: Option<Excursion>,
    /// Past a rate limit: the actual joint rate at the end of each sample.
    pub rate: Option<Excursion>,
}

/// The largest excursions of `traj` past the limits of `sys`'s joints: positions at every
/// sample, actual rates (the plant's readings) at the end of every sample interval.
pub fn limit_excursions(sys: &System, traj: &Trajectory) -> LimitExcursions {
    let worst = |has: &dyn Fn(&crate::model::JointLimits) -> bool,
                 value: &dyn Fn(&crate::run::Sample, usize) -> Option<f64>|
     -> Option<Excursion> {
        if !sys.joints.iter().any(|j| has(&j.limits)) {
            return None;
        }
        let mut e = Excursion {
            value: 0.0,
            joint: None,
            k: 0,
        };
        for s in &traj.samples {
            for j in 0..sys.joints.len() {
                if let Some(v) = value(s, j) {
                    if v > e.value {
                        e = Excursion {
                            value: v,
                            joint: Some(j),
                            k: s.k,
                        };
                    }
                }
            }
        }
        Some(e)
    };
    LimitExcursions {
        position: worst(&|l| l.position.is_some(), &|s, j| {
            Some(sys.joints[j].limits.position_excursion(s.state.q[j]))
        }),
        rate: worst(&|l| l.velocity.is_some(), &|s, j| {
            s.readings
                .as_ref()
                .map(|r| sys.joints[j].limits.rate_excursion(r.joint_rates[j]))
        }),
    }
}

/// Analyses `traj` against `reference` (the reference plant's run under the same drive), with
/// its error budget from `matched` (none for the reference itself); `task` and `space` are the
/// controller's task frame and rows.
pub fn analyze(
    sys: &System,
    task: &InterestPoint,
    space: TaskSpace,
    reference: &Trajectory,
    traj: &Trajectory,
    matched: Option<&MatchedRuns>,
) -> PlantAnalysis {
    let mut series = series(sys, reference, traj);
    series.model_jacobian = model_jacobian_errors(sys, task, space, traj);
    let probes = probe_errors(sys, traj);
    let budget = matched
        .map(|m| Budget::of(sys, reference, traj, m))
        .unwrap_or_else(Budget::zero);
    let mut figures = figures(space, traj, &series, &probes, &budget);
    let limits = limit_excursions(sys, traj);
    if let Some(e) = limits.position {
        figures.set(F::JointLimitExcursionMax, e.value);
    }
    if let Some(e) = limits.rate {
        figures.set(F::JointRateLimitExcursionMax, e.value);
    }
    PlantAnalysis {
        series,
        budget,
        probes,
        figures,
        limits,
    }
}

/// The per-sample series of `traj` against `reference`.
pub fn series(sys: &System, reference: &Trajectory, traj: &Trajectory) -> Series {
    let mut ws = GjmWorkspace::new(sys);
    let mut kin = Kinematics::new(sys);
    let n = traj.samples.len();
    let (mut abs, mut size, mut abs0, mut size0) = (vec![], vec![], vec![], vec![]);
    let mut momentum = Vec::with_capacity(n);
    let mut motor = Vec::with_capacity(n);
    let mut slip = Vec::with_capacity(n);
    let mut com_drift = Vec::with_capacity(n);
    let mut rg0 = None;
    for s in &traj.samples {
        // The start-of-sample configuration: the system's centre of mass, and J* there.
        forward_kinematics(sys, &s.state, &mut kin);
        let rg = system_com(sys, &kin);
        let rg0 = *rg0.get_or_insert(rg);
        com_drift.push((rg - rg0).norm());
        let Some(r) = &s.readings else { continue };
        let (a, t) = gjm_error(sys, &kin, r, &mut ws);
        abs0.push(a);
        size0.push(t);
        // The end-of-sample configuration, where the readings were taken.
        forward_kinematics(sys, &r.state, &mut kin);
        let (a, t) = gjm_error(sys, &kin, r, &mut ws);
        abs.push(a);
        size.push(t);
        momentum.push(momentum_reading(sys, &kin, r));
        motor.push(motor_tracking(&r.joint_rates, &s.applied));
        slip.push(r.joint_slip);
    }
    let divergence = reference
        .samples
        .iter()
        .zip(&traj.samples)
        .map(|(a, b)| Divergence::of(sys, &a.state, &b.state))
        .collect();
    Series {
        gjm: GjmSeries::new(abs, size),
        gjm_start: GjmSeries::new(abs0, size0),
        momentum,
        motor_tracking: motor,
        joint_slip: slip,
        divergence,
        com_drift,
        model_jacobian: Vec::new(),
    }
}

/// [`model_jacobian_error`] at every sample of `traj` that carries the engine's object map.
pub fn model_jacobian_errors(
    sys: &System,
    task: &InterestPoint,
    space: TaskSpace,
    traj: &Trajectory,
) -> Vec<f64> {
    let mut ws = GjmWorkspace::new(sys);
    let mut kin = Kinematics::new(sys);
    let mut jstar = nalgebra::Matrix6xX::zeros(sys.dof());
    traj.samples
        .iter()
        .filter_map(|s| {
            let engine = s.model_map.as_ref()?;
            forward_kinematics(sys, &s.state, &mut kin);
            Some(model_jacobian_error(
                sys,
                &kin,
                task,
                space.rows(),
                engine,
                &mut ws,
                &mut jstar,
            ))
        })
        .collect()
}

/// Probed-Jacobian error of every probe in `traj`: `(sample, joint, relative error)`.
pub fn probe_errors(sys: &System, traj: &Trajectory) -> Vec<(usize, usize, f64)> {
    let mut ws = GjmWorkspace::new(sys);
    let mut kin = Kinematics::new(sys);
    let mut out = Vec::new();
    for (k, probes) in &traj.probes {
        for p in probes {
            forward_kinematics(sys, &p.state, &mut kin);
            let e = probe_error(sys, &kin, &p.twist.to_vector(), &p.joint_rates, &mut ws);
            out.push((*k, p.joint, e));
        }
    }
    out
}

fn max(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, f64::max)
}

/// The figures of a plant's run, reduced from its series.
pub fn figures(
    space: TaskSpace,
    traj: &Trajectory,
    series: &Series,
    probes: &[(usize, usize, f64)],
    budget: &Budget,
) -> Figures {
    let mut f = Figures::default();
    let s = &traj.samples;
    let last = &s[s.len() - 1];

    // Tracking (the paper's Figs. 4 and 6).
    let start = s[0].actual;
    let turned = se3::log(&(last.actual.attitude * start.attitude.inverse()));
    f.set(F::FinalRotation, turned.norm().to_degrees());
    f.set(
        F::FinalAttitudeError,
        space.attitude_norm(&last.error).to_degrees(),
    );
    f.set(F::FinalPositionError, space.position_norm(&last.error));
    f.set(
        F::MaxAttitudeError,
        max(s.iter().map(|x| space.attitude_norm(&x.error))).to_degrees(),
    );
    f.set(
        F::MaxPositionError,
        max(s.iter().map(|x| space.position_norm(&x.error))),
    );

    // Momentum: largest |P|, |L| over the run, against the momentum scale of the motion.
    let m = &series.momentum;
    let max_p = max(m.iter().map(|x| x.linear));
    let max_l = max(m.iter().map(|x| x.angular));
    let scale_p = max(m.iter().map(|x| x.linear_scale));
    let scale_l = max(m.iter().map(|x| x.angular_scale));
    f.set(F::MaxLinearMomentum, max_p);
    f.set(F::MaxAngularMomentum, max_l);
    f.set(F::LinearMomentumScale, scale_p);
    f.set(F::AngularMomentumScale, scale_l);
    f.set(F::RelativeLinearMomentumDrift, relative(max_p, scale_p));
    f.set(F::RelativeAngularMomentumDrift, relative(max_l, scale_l));
    f.set(F::ComDrift, max(series.com_drift.iter().copied()));
    f.set(
        F::MinSingularValue,
        s.iter().map(|x| x.sigma_min).fold(f64::INFINITY, f64::min),
    );
    f.set(F::MaxJointRate, max(s.iter().map(|x| x.applied.amax())));

    // The GJM against the plant.
    let g = Stats::of(&series.gjm.relative);
    f.set(F::GjmPredictionErrorMedian, g.median);
    f.set(F::GjmPredictionErrorP95, g.p95);
    f.set(F::GjmPredictionErrorMax, g.max);
    f.set(F::GjmPredictionFloor, series.gjm.floor);
    f.set(
        F::GjmPredictionErrorMedianStartOfSample,
        Stats::of(&series.gjm_start.relative).median,
    );
    f.set(F::ProbedJacobianErrorMax, max(probes.iter().map(|x| x.2)));
    // The engine's own model: only for a plant with a mass matrix of its own (n/a otherwise).
    if !series.model_jacobian.is_empty() {
        f.set(
            F::ModelJacobianErrorMax,
            Stats::of(&series.model_jacobian).max,
        );
    }

    // Divergence from the reference run.
    let d = &series.divergence;
    let (fp, fa) = d
        .last()
        .map(|x| (x.distance(), x.angle()))
        .unwrap_or((0.0, 0.0));
    f.set(F::FinalDivergencePosition, fp);
    f.set(F::FinalDivergenceAttitude, fa.to_degrees());
    f.set(
        F::MaxDivergencePosition,
        max(d.iter().map(|x| x.distance())),
    );
    f.set(
        F::MaxDivergenceAttitude,
        max(d.iter().map(|x| x.angle())).to_degrees(),
    );

    // The error budget of the final divergence.
    for (d, pos, att) in [
        (
            &budget.feedback,
            F::FinalDivergencePositionFeedback,
            F::FinalDivergenceAttitudeFeedback,
        ),
        (
            &budget.drive,
            F::FinalDivergencePositionDrive,
            F::FinalDivergenceAttitudeDrive,
        ),
        (
            &budget.integrator,
            F::FinalDivergencePositionIntegrator,
            F::FinalDivergenceAttitudeIntegrator,
        ),
    ] {
        f.set(pos, d.distance());
        f.set(att, d.angle().to_degrees());
    }
    f.set(F::MaxJointAngleError, budget.joint_angle_error);

    // The drive.
    let mt = Stats::of(&series.motor_tracking);
    f.set(F::MotorTrackingMedian, mt.median);
    f.set(F::MotorTrackingMax, mt.max);
    f.set(F::MaxJointSlip, max(series.joint_slip.iter().copied()));
    f
}
