//! `substeps = "auto"`: each engine plant sized to the agreement target by pilot runs.
//!
//! A plant that is sized by its step ([`Sizing::Pilots`]) runs at its cheapest pilot level and
//! at twice that, side by side, under the job's own drive and probes. If every agreement figure
//! (the median relative GJM prediction error, both relative momentum drifts: [`AGREEMENT_FIGURES`])
//! meets the target at the first level, that run *is* the plant's run; else if the second
//! meets it, that one is; if not, each figure still above the target is taken as `C h^p`
//! through the two pilots ([`substeps_for`], as `converge` fits it), and the plant runs at the
//! largest count the figures need, raised by [`MARGIN`]; a count past [`MAX_SUBSTEPS`] is
//! refused before anything else runs. A figure that does not fall with the step between the
//! pilots cannot be sized: the plant then runs at the count its settings give, and the report
//! and a note say so. Every choice is recorded ([`SubstepSizing`]) so the report can say what
//! was chosen and why, and the run's own figures say whether it held.

use super::convergence::{meets, substeps_for, AGREEMENT_FIGURES};
use super::plant::{figures, series, Budget};
use crate::plant::{Plant, PlantKind, Sizing};
use crate::run::{
    probe_samples, run, run_job_with, run_reference, Drive, EngineRun, Job, Mode, RunError, Stop,
    Trajectory,
};
use crate::scenario::{Scenario, MAX_SUBSTEPS};

/// How far below the fitted count's error the chosen count aims: the count is raised by this
/// fraction (5%: the pilots' fit predicts the run's figures to 0.1% on the shipped scenarios, whose
/// figures are first order from 2 substeps on; the run's own figures are checked after).
pub const MARGIN: f64 = 0.05;

/// Why a sized job could not run.
#[derive(Debug, thiserror::Error)]
pub enum SizingError {
    /// A pilot or the run failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The fit asks for more substeps than a sample may take.
    #[error(
        "{plant} cannot meet the {target:e} agreement target within the {MAX_SUBSTEPS} substeps \
         a sample may take: {why}; ask for less (engine.target) or give a count \
         (engine.substeps, mujoco.substeps)"
    )]
    Unreachable {
        /// The plant.
        plant: &'static str,
        /// The target asked for.
        target: f64,
        /// What the pilots said.
        why: String,
    },
}

/// One pilot run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Pilot {
    /// Substeps per sample.
    pub substeps: usize,
    /// The agreement figures of [`AGREEMENT_FIGURES`], in that order (relative).
    pub figures: [f64; 3],
    /// Its wall time \[s\] (the round's: the pilots of every engine run side by side); not in
    /// the report, which reruns write byte for byte.
    #[serde(skip)]
    pub wall_time_s: f64,
}

/// How a plant's count was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Choice {
    /// A pilot met the target: its run is the plant's run.
    PilotMet,
    /// Fitted through the two pilots, raised by the margin.
    Fitted,
    /// A figure does not fall with the step between the pilots: the run is at the count the
    /// settings give.
    DoesNotConverge,
    /// The plant is not sized by its step ([`Sizing::Fixed`]).
    NotSized,
}

/// What `substeps = "auto"` chose for one plant, and why.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SubstepSizing {
    /// The plant.
    pub plant: String,
    /// The target every figure of [`AGREEMENT_FIGURES`] is to meet.
    pub target: f64,
    /// The pilot runs, cheapest first (none for a plant not sized).
    pub pilots: Vec<Pilot>,
    /// The order of each figure of [`AGREEMENT_FIGURES`] between the two pilots (`None` without two
    /// pilots, or where a figure is zero at either).
    pub orders: [Option<f64>; 3],
    /// The fewest substeps each figure needs from the fit (`None` where it cannot be sized;
    /// more than [`MAX_SUBSTEPS`] is given as one past it).
    pub needed: [Option<usize>; 3],
    /// The count the plant runs at.
    pub substeps: usize,
    /// Each figure predicted at `substeps` by its fit (the pilot's own figure where a pilot is
    /// the run; `None` where there is no fit).
    pub predicted: [Option<f64>; 3],
    /// How the count was chosen.
    pub choice: Choice,
    /// Why, in words (the report and the notes print it).
    pub why: String,
}

/// The agreement figures of a pilot's run, in [`AGREEMENT_FIGURES`] order.
fn pilot_figures(sc: &Scenario, traj: &Trajectory) -> [f64; 3] {
    // Against itself: the divergence series is not wanted, only the engine's own figures.
    let s = series(&sc.system, traj, traj);
    let f = figures(sc.control.space, traj, &s, &[], &Budget::zero());
    AGREEMENT_FIGURES.map(|id| f.value(id))
}

/// Sizes each of `engines` whose settings ask for it; returns each engine's run (with its
/// settings, and its finished run where a pilot is the run) and a record per engine asked to be
/// sized. The pilots of all engines, both levels, run side by side in one round; `interrupted`
/// stops them between samples.
pub fn size_engines(
    sc: &Scenario,
    engines: &[&'static PlantKind],
    mode: Mode,
    interrupted: impl Fn() -> bool + Sync,
) -> Result<(Vec<EngineRun>, Vec<SubstepSizing>), SizingError> {
    let given = |kind| EngineRun {
        kind,
        settings: sc.plants.clone(),
        finished: None,
    };
    let mut runs: Vec<EngineRun> = engines.iter().map(|&k| given(k)).collect();
    let mut records: Vec<Option<SubstepSizing>> = vec![None; engines.len()];
    // The engines to pilot, with their first level; the others are recorded as they run.
    let mut pilot = Vec::new();
    for (i, &kind) in engines.iter().enumerate() {
        if !kind.sizing.asked(&sc.plants) {
            continue;
        }
        match kind.sizing {
            Sizing::Fixed { why, .. } => {
                let n = (kind.substeps)(&sc.plants);
                records[i] = Some(SubstepSizing {
                    plant: kind.name.to_string(),
                    target: sc.agreement_target,
                    pilots: vec![],
                    orders: [None; 3],
                    needed: [None; 3],
                    substeps: n,
                    predicted: [None; 3],
                    choice: Choice::NotSized,
                    why: format!("{why}; it runs at {n} substeps"),
                });
            }
            Sizing::Pilots { first_pilot, .. } => {
                pilot.push((i, first_pilot.clamp(1, MAX_SUBSTEPS / 2)));
            }
        }
    }
    if !pilot.is_empty() {
        // The drive of the job: in a replay, the reference run's rates.
        let drive = match mode {
            Mode::Replay => Drive::Replay(run_reference(sc)?.applied_rates()),
            Mode::ClosedLoop => Drive::ClosedLoop,
        };
        // Both levels of every engine in one round, side by side: on a machine of several
        // cores the second level costs no wall time; where the first meets the target, the
        // second is dropped.
        let levels: Vec<(usize, usize)> = pilot
            .iter()
            .flat_map(|&(i, m)| [(i, m), (i, 2 * m)])
            .collect();
        let mut done = pilot_round(sc, engines, &levels, &drive, &interrupted)?.into_iter();
        for &(i, m) in &pilot {
            let (Some((p1, run1)), Some((p2, run2))) = (done.next(), done.next()) else {
                break;
            };
            let (run, record) = if pilot_meets(&p1, sc.agreement_target) {
                (
                    run1,
                    pilot_met(sc, engines[i], vec![p1], [None; 3], [Some(m); 3]),
                )
            } else {
                fitted(sc, engines[i], p1, p2, run2)?
            };
            runs[i] = run;
            records[i] = Some(record);
        }
    }
    Ok((runs, records.into_iter().flatten().collect()))
}

/// Whether every agreement figure of `p` meets `target`.
fn pilot_meets(p: &Pilot, target: f64) -> bool {
    p.figures.iter().all(|&v| meets(v, target))
}

/// One round of pilots: engine `i` of `engines` at `m` substeps for each `(i, m)` of `levels`,
/// side by side under the job's drive and probes. Each pilot's wall time is the round's.
fn pilot_round(
    sc: &Scenario,
    engines: &[&'static PlantKind],
    levels: &[(usize, usize)],
    drive: &Drive,
    interrupted: &(impl Fn() -> bool + Sync),
) -> Result<Vec<(Pilot, EngineRun)>, RunError> {
    if levels.is_empty() {
        return Ok(Vec::new());
    }
    let settings: Vec<_> = levels
        .iter()
        .map(|&(i, m)| {
            let mut s = sc.plants.clone();
            (engines[i].set_substeps)(&mut s, m);
            s
        })
        .collect();
    let mut plants: Vec<Box<dyn Plant>> = levels
        .iter()
        .zip(&settings)
        .map(|(&(i, _), s)| engines[i].build(&sc.system, &sc.initial, s))
        .collect::<Result<_, _>>()?;
    let mut refs: Vec<&mut dyn Plant> = plants
        .iter_mut()
        .map(|p| &mut **p as &mut dyn Plant)
        .collect();
    let started = std::time::Instant::now();
    let observe = Stop::when(&interrupted);
    let trajectories = run(sc, &mut refs, drive, &probe_samples(sc.samples()), observe)?;
    let wall_time_s = started.elapsed().as_secs_f64();
    Ok(levels
        .iter()
        .zip(settings)
        .zip(trajectories)
        .map(|((&(i, m), settings), traj)| {
            let pilot = Pilot {
                substeps: m,
                figures: pilot_figures(sc, &traj),
                wall_time_s,
            };
            let run = EngineRun {
                kind: engines[i],
                settings,
                finished: Some(traj),
            };
            (pilot, run)
        })
        .collect())
}

/// The record of a pilot that met the target and is the run.
fn pilot_met(
    sc: &Scenario,
    kind: &PlantKind,
    pilots: Vec<Pilot>,
    orders: [Option<f64>; 3],
    needed: [Option<usize>; 3],
) -> SubstepSizing {
    let last = &pilots[pilots.len() - 1];
    let which = if pilots.len() == 1 { "first" } else { "second" };
    SubstepSizing {
        plant: kind.name.to_string(),
        target: sc.agreement_target,
        orders,
        needed,
        substeps: last.substeps,
        predicted: last.figures.map(Some),
        choice: Choice::PilotMet,
        why: format!(
            "the {which} pilot, at {} substeps, meets the {:e} target: it is the run",
            last.substeps, sc.agreement_target
        ),
        pilots,
    }
}

/// The count from two pilots `p1` (coarse) and `p2` (twice its substeps) that did not both
/// meet the target: the second is the run if it meets it; otherwise each figure is fitted
/// (see the module), and `run2` (the second pilot's run) is dropped. A count past
/// [`MAX_SUBSTEPS`] is refused ([`SizingError::Unreachable`]).
fn fitted(
    sc: &Scenario,
    kind: &'static PlantKind,
    p1: Pilot,
    p2: Pilot,
    run2: EngineRun,
) -> Result<(EngineRun, SubstepSizing), SizingError> {
    let target = sc.agreement_target;
    let (first, second) = (p1.substeps, p2.substeps);
    let period = sc.control.period;
    let (h1, h2) = (period / first as f64, period / second as f64);
    let orders: [Option<f64>; 3] = std::array::from_fn(|i| {
        let (e1, e2) = (p1.figures[i], p2.figures[i]);
        (e1 > 0.0 && e2 > 0.0).then(|| (e1 / e2).ln() / (h1 / h2).ln())
    });
    // A figure already within the target at a pilot needs no more than that pilot's count.
    let needed: [Option<usize>; 3] = std::array::from_fn(|i| {
        let (e1, e2) = (p1.figures[i], p2.figures[i]);
        if meets(e1, target) {
            Some(first)
        } else if meets(e2, target) {
            Some(second)
        } else {
            substeps_for(period, (h1, e1), (h2, e2), target)
        }
    });
    if pilot_meets(&p2, target) {
        return Ok((run2, pilot_met(sc, kind, vec![p1, p2], orders, needed)));
    }
    let names = AGREEMENT_FIGURES.map(|id| id.name());
    let record = |substeps, predicted, choice, why| SubstepSizing {
        plant: kind.name.to_string(),
        target,
        pilots: vec![p1.clone(), p2.clone()],
        orders,
        needed,
        substeps,
        predicted,
        choice,
        why,
    };
    let given = EngineRun {
        kind,
        settings: sc.plants.clone(),
        finished: None,
    };
    if let Some(i) = needed.iter().position(Option::is_none) {
        let n = (kind.substeps)(&sc.plants);
        let why = format!(
            "{} does not fall with the step between the pilots at {first} and {second} \
             substeps ({:.2e} and {:.2e}{}): the step cannot size it; the run is at the {n} \
             substeps of the settings",
            names[i],
            p1.figures[i],
            p2.figures[i],
            orders[i]
                .map(|p| format!(", order {p:.2}"))
                .unwrap_or_default()
        );
        return Ok((given, record(n, [None; 3], Choice::DoesNotConverge, why)));
    }
    let fitted = needed.iter().flatten().copied().max().unwrap_or(second);
    let decisive = needed
        .iter()
        .position(|&x| x == Some(fitted))
        .map_or("", |i| names[i]);
    let raised = (fitted as f64 * (1.0 + MARGIN)).ceil() as usize;
    if raised > MAX_SUBSTEPS {
        let at = |i: usize| format!("{:.2e} and {:.2e}", p1.figures[i], p2.figures[i]);
        let i = names.iter().position(|n| *n == decisive).unwrap_or(0);
        return Err(SizingError::Unreachable {
            plant: kind.name,
            target,
            why: format!(
                "fitted through the pilots at {first} and {second} substeps ({} there, order \
                 {:.2}), {decisive} needs {}",
                at(i),
                orders[i].unwrap_or(f64::NAN),
                if fitted > MAX_SUBSTEPS {
                    format!("more than {MAX_SUBSTEPS}")
                } else {
                    format!("{raised} with the {:.0}% margin", MARGIN * 100.0)
                }
            ),
        });
    }
    let n = raised.max(second + 1);
    let predicted: [Option<f64>; 3] = std::array::from_fn(|i| {
        orders[i].map(|p| p2.figures[i] * (second as f64 / n as f64).powf(p))
    });
    let why = format!(
        "fitted through the pilots at {first} and {second} substeps (e = C h^p), {decisive} \
         needs {fitted}; {n} with the {:.0}% margin",
        MARGIN * 100.0
    );
    let mut settings = sc.plants.clone();
    (kind.set_substeps)(&mut settings, n);
    let run = EngineRun {
        kind,
        settings,
        finished: None,
    };
    Ok((run, record(n, predicted, Choice::Fitted, why)))
}

/// A job whose engines are sized first ([`size_engines`]; a pilot that met the target is not
/// run again): [`run_job_with`] on the sized engines, with the records of the sizing.
/// `interrupted` stops the pilots; `observe` sees the job's samples as [`run_job`] shows them.
///
/// [`run_job`]: crate::run::run_job
pub fn sized_job(
    sc: &Scenario,
    engines: &[&'static PlantKind],
    mode: Mode,
    interrupted: impl Fn() -> bool + Sync,
    observe: impl Fn(usize, usize) -> Result<(), Stop> + Sync,
) -> Result<(Job, Vec<SubstepSizing>), SizingError> {
    let (runs, sizing) = size_engines(sc, engines, mode, interrupted)?;
    Ok((run_job_with(sc, runs, mode, observe)?, sizing))
}
