//! Why an engine misses the agreement target, judged from its figures: the verdict the run's
//! notes put in words. An engine whose probed Jacobian is far off J* does not model the system
//! (no step fixes that); one that `substeps = "auto"` sized and that still misses says the
//! pilots' fit did not hold; one at a given count is short of steps.

use super::convergence::short_of_target;
use super::sizing::{Choice, SubstepSizing};
use super::{FigureId, Figures};

/// A probed-Jacobian error past which a plant does not model the system: 1% of a column.
/// Integration alone leaves the multibody's at 1e-6 on every shipped scenario (the columns are
/// probed over one sample), so a percent is the engine answering another system.
pub const DOES_NOT_MODEL: f64 = 0.01;

/// How an engine that misses the target misses it.
#[derive(Debug, Clone, PartialEq)]
pub enum Cause {
    /// Its probed Jacobian columns are more than [`DOES_NOT_MODEL`] off J*: a model error,
    /// not a step error.
    DoesNotModel {
        /// The largest probed-column error, relative.
        probed: f64,
        /// The largest attitude divergence of its object from the reference's course \[deg\].
        divergence_deg: f64,
        /// How far its final attitude error is from the reference's \[deg\].
        tracking_deg: f64,
    },
    /// `"auto"` sized it, and the run still misses: the pilots' fit did not hold.
    SizingDidNotHold {
        /// The count chosen.
        substeps: usize,
        /// Why that count, as the sizing said it.
        why: String,
    },
    /// It ran at a count given in the settings (or one `"auto"` could not size).
    GivenCount,
}

/// An engine's agreement figures that miss the target, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Shortfall {
    /// The agreement figures above the target, with their values.
    pub short: Vec<(FigureId, f64)>,
    /// The target.
    pub target: f64,
    /// Why.
    pub cause: Cause,
}

/// The shortfall of an engine with `figures` against the reference's `reference` at `target`,
/// sized as `sizing` says (`None`: not sized); `None` when every agreement figure meets it.
pub fn shortfall(
    figures: &Figures,
    reference: &Figures,
    target: f64,
    sizing: Option<&SubstepSizing>,
) -> Option<Shortfall> {
    let short = short_of_target(figures, target);
    if short.is_empty() {
        return None;
    }
    let probed = figures.value(FigureId::ProbedJacobianErrorMax);
    let cause = if probed > DOES_NOT_MODEL {
        Cause::DoesNotModel {
            probed,
            divergence_deg: figures.value(FigureId::MaxDivergenceAttitude),
            tracking_deg: (figures.value(FigureId::FinalAttitudeError)
                - reference.value(FigureId::FinalAttitudeError))
            .abs(),
        }
    } else {
        match sizing {
            Some(z) if z.choice != Choice::NotSized => Cause::SizingDidNotHold {
                substeps: z.substeps,
                why: z.why.clone(),
            },
            _ => Cause::GivenCount,
        }
    };
    Some(Shortfall {
        short,
        target,
        cause,
    })
}
