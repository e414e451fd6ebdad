//! The convergence study (`freefloat converge`): the engine's divergence from the reference at
//! increasing substep counts, split into what its drive and its integrator add, the observed
//! order of each, and the extrapolation to a zero substep. Agreement that improves at the
//! integrator's order says the mismatch is discretisation, not a wrong Jacobian.

use super::figure::{FigureId, Figures};
use super::metrics::Divergence;
use super::plant::{analyze, Budget};
use super::stats::{fitted_order, Stats};
use crate::run::studies::ConvergenceRuns;
use crate::run::Trajectory;
use crate::scenario::{Scenario, MAX_SUBSTEPS};
use nalgebra::Vector6;

/// One level of a convergence study.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Level {
    /// Engine substeps per sample.
    pub substeps: usize,
    /// Substep length \[s\].
    pub h: f64,
    /// Final object pose difference of the engine against the reference run, signed:
    /// centre-of-mass position \[m\] and rotation vector \[rad\].
    pub final_difference: [f64; 6],
    /// |final position difference| \[m\]: the total.
    pub final_position: f64,
    /// |final attitude difference| \[deg\]: the total.
    pub final_attitude_deg: f64,
    /// Largest position divergence over the run \[m\].
    pub max_position: f64,
    /// Largest attitude divergence over the run \[deg\].
    pub max_attitude_deg: f64,
    /// The drive's part of the final position difference \[m\]: the reference plant under the
    /// engine's own joint motion against it under the replayed rates.
    pub drive_final_position: f64,
    /// The drive's part of the final attitude difference \[deg\].
    pub drive_final_attitude_deg: f64,
    /// The integrator's part of the final position difference \[m\]: the engine against the
    /// reference plant under the engine's own joint motion.
    pub integrator_final_position: f64,
    /// The integrator's part of the final attitude difference \[deg\].
    pub integrator_final_attitude_deg: f64,
    /// Largest |joint coordinate - integral of the replayed rates| \[rad or m\].
    pub max_joint_angle_error: f64,
    /// Median relative GJM prediction error.
    pub gjm_median: f64,
    /// Largest |L| over the run relative to its scale.
    pub angular_momentum_drift: f64,
    /// Largest |P| over the run relative to its scale.
    pub linear_momentum_drift: f64,
    /// Wall-clock cost per sample of the engine run \[us\] (indicative; see the benches).
    pub cost_us_per_sample: f64,
}

impl Level {
    /// The wall time of the level's engine run of `samples` samples \[s\] (from its cost per
    /// sample; indicative).
    pub fn wall_time_s(&self, samples: usize) -> f64 {
        self.cost_us_per_sample * 1e-6 * samples as f64
    }
}

/// Observed orders in h (least squares over every level).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Orders {
    /// Of the total final position difference.
    pub final_position: f64,
    /// Of the total final attitude difference.
    pub final_attitude: f64,
    /// Of the largest position divergence.
    pub max_position: f64,
    /// Of the largest attitude divergence.
    pub max_attitude: f64,
    /// Of the drive's part of the final position difference.
    pub drive_position: f64,
    /// Of the drive's part of the final attitude difference.
    pub drive_attitude: f64,
    /// Of the integrator's part of the final position difference.
    pub integrator_position: f64,
    /// Of the integrator's part of the final attitude difference.
    pub integrator_attitude: f64,
}

/// A convergence study of one engine plant.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Convergence {
    /// The engine plant.
    pub engine: String,
    /// The drive of its joints.
    pub drive: String,
    /// The levels, in the order run.
    pub levels: Vec<Level>,
    /// Least-squares order of |final difference| (position and rotation vector) against h.
    pub order: f64,
    /// Order of each successive pair of levels.
    pub pairwise_orders: Vec<f64>,
    /// The orders of the total, its maximum and its parts.
    pub orders: Orders,
    /// Richardson extrapolation of the final difference to h = 0 (with the fitted order) from
    /// the two finest levels: what is left is model mismatch. Position \[m\].
    pub extrapolated_position: f64,
    /// See `extrapolated_position`; attitude \[deg\].
    pub extrapolated_attitude_deg: f64,
    /// The fewest substeps per sample that meet the agreement target, extrapolated from the
    /// two finest levels.
    pub substeps_for_target: SubstepsForTarget,
    /// The replay run again at `substeps_for_target.all` substeps (`freefloat converge` runs
    /// it): the figures met there and its cost, measured; `None` where there is no count.
    pub at_target: Option<Level>,
}

/// The default agreement target (`engine.target`): the median relative GJM prediction error
/// and both momentum drifts (relative to their scales) at most 1e-5.
pub use crate::scenario::AGREEMENT_TARGET;

/// The agreement figures the target bounds and the substeps are sized by, in this order: the
/// median GJM prediction error and the two relative momentum drifts.
pub const AGREEMENT_FIGURES: [FigureId; 3] = [
    FigureId::GjmPredictionErrorMedian,
    FigureId::RelativeAngularMomentumDrift,
    FigureId::RelativeLinearMomentumDrift,
];

/// Whether an agreement figure `v` meets `target`. A NaN meets nothing: a figure that could not
/// be computed is short.
pub fn meets(v: f64, target: f64) -> bool {
    v <= target
}

/// The [`AGREEMENT_FIGURES`] of an engine plant's `figures` that miss `target`, with their
/// values. Empty when the engine meets the target.
pub fn short_of_target(figures: &Figures, target: f64) -> Vec<(FigureId, f64)> {
    AGREEMENT_FIGURES
        .into_iter()
        .filter_map(|id| {
            let v = figures.value(id);
            (!meets(v, target)).then_some((id, v))
        })
        .collect()
}

/// The fewest substeps per sample at which each agreement figure meets [`target`], from its
/// values `e_c`, `e_f` at the two finest levels (substep lengths `h_c > h_f`): the figure is taken
/// as `C h^p` with `p = ln(e_c / e_f) / ln(h_c / h_f)` (1 for rapier's first-order integrator),
/// so `h* = h_f (target / e_f)^(1/p)` and the count is `ceil(T / h*)`. `None` where the figure
/// does not fall with the substep between those levels (`p < 0.5`) or is zero at both, unless
/// it meets the target from some level on (an engine at round-off): then that level's count,
/// measured (an upper bound on the fewest). A count
/// beyond [`MAX_SUBSTEPS`], more than a sample may take (a target of 1e-300), is given as
/// `MAX_SUBSTEPS + 1`: more than the limit.
///
/// [`target`]: SubstepsForTarget::target
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SubstepsForTarget {
    /// The bound every figure is to meet (relative).
    pub target: f64,
    /// For the median GJM prediction error.
    pub gjm_median: Option<usize>,
    /// For the angular momentum drift.
    pub angular_momentum_drift: Option<usize>,
    /// For the linear momentum drift.
    pub linear_momentum_drift: Option<usize>,
    /// For all three: the largest, or `None` if any is `None`.
    pub all: Option<usize>,
}

/// See [`SubstepsForTarget`]: the count for one figure from its values at two levels,
/// `(h, e)` coarse then fine, under `C h^p`.
pub fn substeps_for(
    period: f64,
    coarse: (f64, f64),
    fine: (f64, f64),
    target: f64,
) -> Option<usize> {
    let ((hc, ec), (hf, ef)) = (coarse, fine);
    if !(ec > 0.0 && ef > 0.0 && hc > hf && target > 0.0) {
        // A figure already at zero (or round-off) needs no more substeps than the finest.
        return (ec == 0.0 && ef == 0.0).then(|| (period / hf).round() as usize);
    }
    let p = (ec / ef).ln() / (hc / hf).ln();
    if !(p >= 0.5 && p.is_finite()) {
        return None;
    }
    let h = hf * (target / ef).powf(1.0 / p);
    let n = ((period / h) - 1e-9).ceil().max(1.0);
    // Beyond what a sample may take the count says only "more": capped at one past the limit
    // (a cast would saturate at 2^64-1, or wrap a NaN to 0).
    Some(if n.is_finite() && n <= MAX_SUBSTEPS as f64 {
        n as usize
    } else {
        MAX_SUBSTEPS + 1
    })
}

/// The final object difference of `b` against `a`, as `b` minus `a`.
fn final_difference(sc: &Scenario, a: &Trajectory, b: &Trajectory) -> Divergence {
    let (x, y) = (
        &a.samples[a.samples.len() - 1],
        &b.samples[b.samples.len() - 1],
    );
    let d = Divergence::of(&sc.system, &x.state, &y.state);
    Divergence {
        position: -d.position,
        attitude: -d.attitude,
    }
}

/// The study of `runs`, with the substeps that meet `target` ([`SubstepsForTarget`]).
pub fn convergence(sc: &Scenario, runs: &ConvergenceRuns, target: f64) -> Convergence {
    let sys = &sc.system;
    let period = sc.control.period;
    let levels: Vec<Level> = runs
        .levels
        .iter()
        .map(|l| {
            let a = analyze(
                sys,
                &sc.control.task,
                sc.control.space,
                &runs.reference,
                &l.engine,
                Some(&l.matched),
            );
            let b: &Budget = &a.budget;
            let d = final_difference(sc, &runs.reference, &l.engine);
            let v = d.to_vector();
            let max =
                |f: fn(&Divergence) -> f64| a.series.divergence.iter().map(f).fold(0.0, f64::max);
            Level {
                substeps: l.substeps,
                h: period / l.substeps as f64,
                final_difference: [v[0], v[1], v[2], v[3], v[4], v[5]],
                final_position: d.distance(),
                final_attitude_deg: d.angle().to_degrees(),
                max_position: max(Divergence::distance),
                max_attitude_deg: max(Divergence::angle).to_degrees(),
                drive_final_position: b.drive.distance(),
                drive_final_attitude_deg: b.drive.angle().to_degrees(),
                integrator_final_position: b.integrator.distance(),
                integrator_final_attitude_deg: b.integrator.angle().to_degrees(),
                max_joint_angle_error: b.joint_angle_error,
                gjm_median: Stats::of(&a.series.gjm.relative).median,
                angular_momentum_drift: a.figures.value(FigureId::RelativeAngularMomentumDrift),
                linear_momentum_drift: a.figures.value(FigureId::RelativeLinearMomentumDrift),
                cost_us_per_sample: l.cost_us_per_sample,
            }
        })
        .collect();
    let h: Vec<f64> = levels.iter().map(|l| l.h).collect();
    let order_of =
        |f: fn(&Level) -> f64| fitted_order(&h, &levels.iter().map(f).collect::<Vec<_>>());
    let size = |l: &Level| Vector6::from_row_slice(&l.final_difference).norm();
    let order = order_of(size);
    let pairwise_orders = levels
        .windows(2)
        .map(|w| fitted_order(&[w[0].h, w[1].h], &[size(&w[0]), size(&w[1])]))
        .collect();
    let orders = Orders {
        final_position: order_of(|l| l.final_position),
        final_attitude: order_of(|l| l.final_attitude_deg),
        max_position: order_of(|l| l.max_position),
        max_attitude: order_of(|l| l.max_attitude_deg),
        drive_position: order_of(|l| l.drive_final_position),
        drive_attitude: order_of(|l| l.drive_final_attitude_deg),
        integrator_position: order_of(|l| l.integrator_final_position),
        integrator_attitude: order_of(|l| l.integrator_final_attitude_deg),
    };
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
    // The fit through the two finest levels; where a figure does not fall with the step there
    // (an engine at round-off) but meets the target from some level on, that level's count,
    // measured.
    let for_target = |f: fn(&Level) -> f64| {
        let n = levels.len();
        let fit = (n >= 2)
            .then(|| {
                let (c, fi) = (&levels[n - 2], &levels[n - 1]);
                substeps_for(period, (c.h, f(c)), (fi.h, f(fi)), target)
            })
            .flatten();
        let from = levels
            .iter()
            .rposition(|l| !meets(f(l), target))
            .map_or(0, |i| i + 1);
        fit.or_else(|| (from < n).then(|| levels[from].substeps))
    };
    let gjm_median = for_target(|l| l.gjm_median);
    let angular_momentum_drift = for_target(|l| l.angular_momentum_drift);
    let linear_momentum_drift = for_target(|l| l.linear_momentum_drift);
    let all = [gjm_median, angular_momentum_drift, linear_momentum_drift]
        .into_iter()
        .try_fold(0, |m, n| n.map(|n| m.max(n)));
    let substeps_for_target = SubstepsForTarget {
        target,
        gjm_median,
        angular_momentum_drift,
        linear_momentum_drift,
        all,
    };
    Convergence {
        engine: runs.plant.name.to_string(),
        drive: (runs.plant.settings)(&sc.plants)["drive"]
            .as_str()
            .unwrap_or("")
            .to_string(),
        levels,
        order,
        pairwise_orders,
        orders,
        extrapolated_position: ep,
        extrapolated_attitude_deg: ea,
        substeps_for_target,
        at_target: None,
    }
}
