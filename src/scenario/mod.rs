//! Scenario files: the TOML a person writes (degrees, names, comments), parsed with serde
//! ([`format`](mod@format)), turned once into a validated [`System`], an initial [`State`], the controller's
//! [`ControlConfig`] and the plants' settings (`build`), with `--set` overrides
//! (`overrides`) and the presets embedded in the binary (`presets`); `fields` tells what a
//! field path holds, for commands that set fields by program (sweeps). Robots may come from
//! URDF files ([`urdf`]). Every error names the file, the field and the rule broken.

mod build;
mod error;
mod fields;
pub mod format;
mod overrides;
mod presets;
pub mod read;
pub mod urdf;

pub use build::UrdfTexts;
pub use build::{
    rpy_deg, AGREEMENT_TARGET, MAX_BODIES, MAX_JOINTS, MAX_SAMPLES, MAX_SUBSTEPS, MAX_VISUALS,
};
pub use error::ScenarioError;
pub use fields::{canonical_path, CoordinateField, NumberField, NumberKind};
pub use overrides::{apply_override, Override};
pub use presets::{preset, PRESETS, ROR_TOML, RO_TOML};

use crate::control::ControlConfig;
use crate::model::System;
use crate::plant::PlantSettings;
use crate::state::State;
use format::RawScenario;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What a robot's joint limits do in a run (`[[robot]] limits = ...`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LimitsPolicy {
    /// The report gives the largest excursion past a position and a rate limit, and the joint
    /// (`joint_limit_excursion_max`, `joint_rate_limit_excursion_max`).
    #[default]
    Report,
    /// The run ends at the first sample past a limit, with an error naming the joint, the
    /// limit, the value and the time; nothing is written.
    Stop,
    /// The limits play no part (not reported).
    Ignore,
}

/// A validated scenario: the model, the initial configuration, the controller's and the
/// plants' settings, and where it came from.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Scenario name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The model.
    pub system: System,
    /// The initial configuration (all velocities zero: zero initial momentum).
    pub initial: State,
    /// The initial joint coordinates as written in the file (\[deg\] for revolute joints, \[m\]
    /// for prismatic ones), for output that echoes the user's numbers exactly.
    pub initial_written: Vec<f64>,
    /// The controller and its task.
    pub control: ControlConfig,
    /// The plants' settings.
    pub plants: PlantSettings,
    /// The agreement target (`engine.target`): the bound on each engine's median relative GJM
    /// prediction error and relative momentum drifts that `substeps = "auto"` sizes the engines
    /// to and the run's notes judge them by.
    pub agreement_target: f64,
    /// Samples of the whole run (quintic plus hold).
    pub samples: usize,
    /// The text it was read from, with overrides applied (serialised back to TOML).
    pub source: String,
    /// Where it came from (a path, or `<preset NAME>`).
    pub origin: PathBuf,
    /// The files read to build it: the scenario file (none for a preset or text), then each
    /// URDF file; [`Scenario::inputs`] adds the mesh files the visuals name.
    pub files: Vec<PathBuf>,
    /// What each robot's joint limits do, in robot order (`[[robot]] limits`); the limits
    /// themselves are on the joints ([`crate::model::Joint::limits`]), cleared for a robot that
    /// ignores them.
    pub limits: Vec<LimitsPolicy>,
    /// Things accepted but worth a look, each naming the file and the element: a massless
    /// body, a URDF `<mimic>` ignored, a mesh that cannot be drawn. The command line prints
    /// them to standard error.
    pub warnings: Vec<String>,
    /// How it was made, for [`Scenario::with_overrides`].
    pub(crate) recipe: Arc<Recipe>,
}

/// How a scenario was made: the text it was read from, the overrides applied to it, in order,
/// and the URDF files' texts as read. A variant ([`Scenario::with_overrides`]) is made the same
/// way with more overrides, from the same texts.
#[derive(Debug, Clone, Default)]
pub(crate) struct Recipe {
    text: String,
    overrides: Vec<Override>,
    urdfs: UrdfTexts,
}

impl Scenario {
    /// Reads and validates a scenario file, applying `--set FIELD=VALUE` overrides.
    pub fn from_file(path: &Path, overrides: &[String]) -> Result<Self, ScenarioError> {
        let text = read::read_text_capped(path, read::SCENARIO_MAX_BYTES, "scenario").map_err(
            |source| ScenarioError::Io {
                file: path.to_path_buf(),
                source,
            },
        )?;
        let mut sc = Self::from_toml(&text, path, overrides)?;
        sc.files.insert(0, path.to_path_buf());
        Ok(sc)
    }

    /// Parses and validates scenario text; `origin` names it in errors.
    pub fn from_toml(
        text: &str,
        origin: &Path,
        overrides: &[String],
    ) -> Result<Self, ScenarioError> {
        let overrides = overrides
            .iter()
            .map(|o| Override::parse(o))
            .collect::<Result<Vec<_>, _>>()?;
        Self::made(text, origin, overrides, UrdfTexts::new())
    }

    /// This scenario with `more` overrides applied after its own: exactly the scenario that
    /// loading it again with all of them gives (`freefloat run SPEC --set ... --set ...`), made
    /// from the texts it was read from, which are not read again (a sweep's variants).
    pub fn with_overrides(&self, more: &[Override]) -> Result<Scenario, ScenarioError> {
        let r = &self.recipe;
        let overrides = r.overrides.iter().chain(more).cloned().collect();
        let mut sc = Self::made(&r.text, &self.origin, overrides, r.urdfs.clone())?;
        sc.files.clone_from(&self.files);
        Ok(sc)
    }

    /// [`Scenario::from_toml`] with parsed overrides, URDF files read into (or taken from)
    /// `urdfs`.
    fn made(
        text: &str,
        origin: &Path,
        overrides: Vec<Override>,
        mut urdfs: UrdfTexts,
    ) -> Result<Self, ScenarioError> {
        let parse_err = |message: String| ScenarioError::Parse {
            file: origin.to_path_buf(),
            message,
        };
        let raw: RawScenario = toml::from_str(text).map_err(|e| parse_err(e.to_string()))?;
        let (raw, source) = if overrides.is_empty() {
            (raw, text.to_string())
        } else {
            // The scenario with every default written out, so that any field can be set.
            let mut table =
                toml::Table::try_from(&raw).map_err(|e| parse_err(format!("re-reading: {e}")))?;
            for o in &overrides {
                o.apply(&mut table)?;
            }
            let source = toml::to_string(&table).map_err(|e| parse_err(e.to_string()))?;
            let raw = RawScenario::deserialize(toml::Value::Table(table))
                .map_err(|e| parse_err(format!("after --set overrides: {e}")))?;
            (raw, source)
        };
        let mut sc = build::build(raw, source, origin, &mut urdfs).map_err(|e| match e.urdf {
            Some((urdf, element)) => ScenarioError::Urdf {
                scenario: origin.to_path_buf(),
                field: e.field,
                urdf,
                element,
                rule: e.rule,
            },
            None => ScenarioError::Invalid {
                file: origin.to_path_buf(),
                field: e.field,
                rule: e.rule,
            },
        })?;
        sc.recipe = Arc::new(Recipe {
            text: text.to_string(),
            overrides,
            urdfs,
        });
        Ok(sc)
    }

    /// Number of samples of the whole run (quintic plus hold).
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Every file the run reads, each with what it is (`the scenario file`, `a URDF file`, `a
    /// mesh file`): what no output of the run may replace.
    pub fn inputs(&self) -> Vec<(PathBuf, &'static str)> {
        let mut out: Vec<(PathBuf, &'static str)> = self
            .files
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let first = i == 0 && self.origin == *f;
                (
                    f.clone(),
                    if first {
                        "the scenario file"
                    } else {
                        "a URDF file"
                    },
                )
            })
            .collect();
        for body in &self.system.bodies {
            for v in &body.visuals {
                if let crate::model::Shape::Mesh { path, .. } = &v.shape {
                    out.push((path.clone(), "a mesh file"));
                }
            }
        }
        out
    }
}

/// Loads a scenario by path, or by preset name (`ro`, `ror`) when no such file exists.
pub fn load(spec: &str, overrides: &[String]) -> Result<Scenario, ScenarioError> {
    let path = PathBuf::from(spec);
    if !path.exists() {
        if let Some(text) = preset(spec) {
            return Scenario::from_toml(
                text,
                &PathBuf::from(format!("<preset {spec}>")),
                overrides,
            );
        }
    }
    Scenario::from_file(&path, overrides)
}
