//! The command line: every subcommand and flag, in one place.

use clap::{Parser, Subcommand};
use freefloat::plant::{registry, PlantKind};
use std::path::PathBuf;

/// The engine plants chosen with `--engine`: `none`, `all`, or names from the plant registry,
/// comma-separated.
#[derive(Clone, Debug, PartialEq)]
pub struct Engines(pub Vec<&'static PlantKind>);

/// Parses `--engine`.
pub fn parse_engines(s: &str) -> Result<Engines, String> {
    let names: Vec<&str> = registry::engines().map(|k| k.name).collect();
    match s {
        "none" => return Ok(Engines(Vec::new())),
        "all" => return Ok(Engines(registry::engines().collect())),
        _ => {}
    }
    let mut out: Vec<&'static PlantKind> = Vec::new();
    for part in s.split(',').map(str::trim) {
        let kind = registry::engines()
            .find(|k| k.name == part)
            .ok_or_else(|| {
                format!(
                    "'{part}' is not an engine plant; choose none, all, or a comma-separated \
                     list of: {}",
                    names.join(", ")
                )
            })?;
        if !out.contains(&kind) {
            out.push(kind);
        }
    }
    Ok(Engines(out))
}

/// `--set`: scenario fields overridden, for every command that reads a scenario.
#[derive(clap::Args, Clone, Debug)]
pub struct SetFlag {
    /// Override a scenario field, e.g. `--set task.hold=0` or `--set object.mass=500`
    /// (repeatable; a sweep applies it to every variant).
    #[arg(long = "set", value_name = "FIELD=VALUE")]
    pub set: Vec<String>,
}

/// `--engine`: the engine plants a command runs beside the analytic stepper.
#[derive(clap::Args, Clone, Debug)]
pub struct EngineFlag {
    /// Plants to run beside the analytic stepper: none, all, or a comma-separated list of
    /// engine plants (multibody, impulse, and mujoco when built with it).
    #[arg(long, value_parser = parse_engines, default_value = "multibody")]
    pub engine: Engines,
}

/// `--out`: the folder of a command's outputs.
#[derive(clap::Args, Clone, Debug)]
pub struct OutFlag {
    /// Folder for the outputs (report, log, plots, CSV, study).
    #[arg(long, default_value = "logs")]
    pub out: PathBuf,
}

/// How a job runs its engines and whether it draws plots: `run` and `sweep`.
#[derive(clap::Args, Clone, Debug)]
pub struct JobFlags {
    /// Replay the analytic run's joint rates into the engines open loop instead of closing
    /// each engine's own loop.
    #[arg(long)]
    pub replay: bool,
    /// Do not write the SVG plots.
    #[arg(long)]
    pub no_plots: bool,
}

#[derive(clap::Args)]
pub struct RunArgs {
    /// Scenario file or preset name (`ro`, `ror`); default: the paper's R-O-R system, embedded.
    pub scenario: Option<String>,
    #[command(flatten)]
    pub engines: EngineFlag,
    #[command(flatten)]
    pub job: JobFlags,
    /// The rapier engines' substeps per sample, exactly (overrides `engine.substeps`, also
    /// `"auto"`).
    #[arg(long)]
    pub substeps: Option<usize>,
    #[command(flatten)]
    pub overrides: SetFlag,
    #[command(flatten)]
    pub out_dir: OutFlag,
    /// Where to write the MCAP log; default `<out>/<scenario>.mcap`.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Do not write the MCAP log.
    #[arg(long, conflicts_with = "log")]
    pub no_log: bool,
    /// Draw every plant's 3-D scene at its true pose, overlaid, instead of stacking the engines'
    /// copies above and below the reference along z (display only).
    #[arg(long, conflicts_with = "no_log")]
    pub overlay: bool,
    /// No progress bar and no table: only errors (and, with --json, the summary object).
    #[arg(long, short)]
    pub quiet: bool,
    /// Print one JSON object on standard output instead of the table: the scenario, the
    /// mode, the files written and every plant's headline figures with their units.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args)]
pub struct InspectArgs {
    /// The MCAP log.
    pub log: PathBuf,
    /// Dump a channel (`/<source>/state` or `/compare/metrics`) as CSV to standard output
    /// instead.
    #[arg(long, value_name = "CHANNEL")]
    pub csv: Option<String>,
}

#[derive(clap::Args)]
pub struct CheckArgs {
    /// Scenario files or preset names; default: every file in validation/scenarios.
    pub scenarios: Vec<String>,
    /// Folder of the baselines (`<scenario name>.json`).
    #[arg(long, default_value = "validation/baselines")]
    pub baselines: PathBuf,
    /// The tolerances file; default: validation/tolerances.toml when there is one in this
    /// folder, else the project's copy built into the binary (so check and bless work outside
    /// the repository).
    #[arg(long, value_name = "FILE")]
    pub tolerances: Option<PathBuf>,
    /// Worker threads for the scenarios and their plants, 1 to 1024 (default: one per core,
    /// or `RAYON_NUM_THREADS` within the same bounds). The figures do not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub threads: Option<u16>,
}

#[derive(clap::Args)]
pub struct ConvergeArgs {
    /// Scenario file or preset name; default: the paper's R-O-R system.
    pub scenario: Option<String>,
    #[command(flatten)]
    pub engines: EngineFlag,
    /// Substep counts to run, at least two, strictly increasing (e.g. `8,16,32,64`).
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8,16")]
    pub substeps: Vec<usize>,
    /// The agreement target (GJM median and both momentum drifts, relative) whose fewest
    /// substeps the study extrapolates from its two finest levels.
    #[arg(long, default_value_t = freefloat::analysis::convergence::AGREEMENT_TARGET)]
    pub target: f64,
    #[command(flatten)]
    pub overrides: SetFlag,
    #[command(flatten)]
    pub out_dir: OutFlag,
}

#[derive(clap::Args)]
pub struct JacobianArgs {
    /// Scenario file, or a preset name (`ro`, `ror`).
    pub scenario: String,
    /// Joint coordinates, in degrees for revolute joints and metres for prismatic ones, in
    /// the order of J*'s columns (robot by robot), e.g. `--angles=45,-90,45,-30,80,-50`.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub angles: Option<Vec<f64>>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub overrides: SetFlag,
}

#[derive(clap::Args)]
pub struct SweepArgs {
    /// Scenario file or preset name (`ro`, `ror`); none with `--merge`.
    #[arg(required_unless_present = "merge")]
    pub scenario: Option<String>,
    /// A varied field and its values: COUNT values from START to STOP, both included (COUNT = 1
    /// is START alone); FIELD is any field `--set` takes, e.g. `engine.substeps=8:38:16` or
    /// `robot[0].link[1].mass=90:110:5`. Several make the grid of every combination, the first
    /// varied fastest.
    #[arg(long = "vary", value_name = "FIELD=START:STOP:COUNT")]
    pub vary: Vec<String>,
    /// Random initial joint configurations per grid point: each joint's initial coordinate
    /// uniform within +-30 deg (prismatic: +-0.1 m) of the scenario's, the same COUNT
    /// configurations at every grid point.
    #[arg(long, value_name = "COUNT")]
    pub random_initial: Option<usize>,
    /// Seed of the random initial configurations.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 0,
        requires = "random_initial"
    )]
    pub seed: u64,
    #[command(flatten)]
    pub engines: EngineFlag,
    #[command(flatten)]
    pub overrides: SetFlag,
    #[command(flatten)]
    pub out_dir: OutFlag,
    #[command(flatten)]
    pub job: JobFlags,
    /// Variants run at once, 1 to 1024; default: one per core (or `RAYON_NUM_THREADS` within
    /// the same bounds).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub threads: Option<u16>,
    /// Where the CSV goes (the part's with `--shard`, the merged one with `--merge`); default
    /// `<out>/<scenario>.sweep.csv`, or `<out>/<scenario>.sweep.part-K-of-N.csv` for a part.
    /// The plots go to `--out`.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Run only the K-th of N interleaved parts of the grid: variant i (0-based, the CSV's
    /// `variant` column) belongs to shard (i mod N) + 1, so K counts from 1 to N, as Slurm's
    /// `sbatch --array=1-N` numbers its tasks (`--shard $SLURM_ARRAY_TASK_ID/N`). Writes a
    /// part (the rows of shard K after two `#` lines that identify the sweep; no plots) for
    /// `--merge`; a shard with no variant (N larger than the grid) writes an empty part.
    #[arg(long, value_name = "K/N", conflicts_with = "merge")]
    pub shard: Option<String>,
    /// Join the N parts of a sharded sweep into the CSV (and the plots) the unsharded sweep
    /// writes, byte for byte. The scenario is read again, as the shards named it (run the
    /// merge where they ran). Refused, with nothing written: a part of another sweep or of
    /// another program version, a shard missing or given twice, a damaged or cut part.
    #[arg(
        long,
        value_name = "PARTS",
        num_args = 1..,
        conflicts_with_all = ["scenario", "vary", "random_initial", "seed", "engine", "replay", "set", "threads"]
    )]
    pub merge: Vec<PathBuf>,
}

/// Cross-validation harness for free-floating space robots: the momentum-based Generalized
/// Jacobian Matrix and RMRC against a rapier3d-f64 multibody model.
#[derive(Parser)]
#[command(name = "freefloat", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run a scenario closed-loop on the chosen plants, print the summary, write the report,
    /// the MCAP log and the plots.
    Run(RunArgs),
    /// Convergence study: the engine replaying the analytic joint rates at 1, 2, 4, 8, 16
    /// substeps; fitted order and extrapolation to a zero substep.
    Converge(ConvergeArgs),
    /// Summarise an MCAP log: channels, schemas, counts, time span, metadata, the attached
    /// report's headline figures; or dump a channel as CSV.
    Inspect(InspectArgs),
    /// Rerun scenarios and compare their headline figures against the baselines; exit 0 when
    /// all hold, 3 when a figure regressed or changed, 4 when one only improved (bless it).
    Check(CheckArgs),
    /// Rerun a scenario and rewrite its baseline after a deliberate change; prints the diff.
    Bless(CheckArgs),
    /// Run every variant of a grid of field values in parallel; write one CSV row per variant
    /// (the varied values and every headline figure) and a plot of each headline figure
    /// against the first varied field. `--shard K/N` runs one of N interleaved parts of the
    /// grid (for a batch system's job array), `--merge PARTS...` joins the parts.
    Sweep(SweepArgs),
    /// Print the Generalized Jacobian Matrix J* (Eq. 5 / 7) of the scenario's task frame at
    /// the initial pose or at given joint coordinates.
    Jacobian(JacobianArgs),
}
