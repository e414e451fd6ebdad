//! Subcommands of the `freefloat` binary.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use freefloat::gjm::{gjm, GjmWorkspace, InterestPoint, ROW_NAMES};
use freefloat::harness::Trajectory;
use freefloat::job::{run_job, Engines};
use freefloat::log::{LogMeta, McapLog};
use freefloat::model::JointKind;
use freefloat::report::write_plots;
use freefloat::scenario::{self, Scenario};
use nalgebra::DVector;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

/// Which plants run beside the analytic one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum EngineChoice {
    /// The analytic stepper alone.
    None,
    /// The rapier reduced-coordinate multibody.
    Multibody,
    /// The rapier rigid bodies with impulse joints.
    Impulse,
    /// Both rapier formulations.
    All,
}

#[derive(clap::Args)]
struct RunArgs {
    /// Scenario file or preset name (`ro`, `ror`); default: the paper's R-O-R system, embedded.
    scenario: Option<String>,
    /// Plants to run beside the analytic stepper.
    #[arg(long, value_enum, default_value = "multibody")]
    engine: EngineChoice,
    /// Replay the analytic run's joint rates into the engines open loop instead of closing
    /// each engine's own loop.
    #[arg(long)]
    replay: bool,
    /// Engine substeps per sample (overrides `engine.substeps`).
    #[arg(long)]
    substeps: Option<usize>,
    /// Override a scenario field, e.g. `--set controller.computation_delay=0`.
    #[arg(long = "set", value_name = "FIELD=VALUE")]
    set: Vec<String>,
    /// Folder for the report and plots.
    #[arg(long, default_value = "logs")]
    out: PathBuf,
    /// Do not write the SVG plots.
    #[arg(long)]
    no_plots: bool,
    /// Where to write the MCAP log; default `<out>/<scenario>.mcap`.
    #[arg(long)]
    log: Option<PathBuf>,
    /// Do not write the MCAP log.
    #[arg(long, conflicts_with = "log")]
    no_log: bool,
}

#[derive(clap::Args)]
struct InspectArgs {
    /// The MCAP log.
    log: PathBuf,
    /// Dump a state channel (e.g. `/multibody/state`) as CSV to standard output instead.
    #[arg(long, value_name = "CHANNEL")]
    csv: Option<String>,
}

#[derive(clap::Args)]
struct CheckArgs {
    /// Scenario files or preset names; default: every file in validation/scenarios.
    scenarios: Vec<String>,
    /// Folder of the baselines (`<scenario name>.json`).
    #[arg(long, default_value = "validation/baselines")]
    baselines: PathBuf,
    /// The tolerances file.
    #[arg(long, default_value = "validation/tolerances.toml")]
    tolerances: PathBuf,
}

#[derive(clap::Args)]
struct ConvergeArgs {
    /// Scenario file or preset name; default: the paper's R-O-R system.
    scenario: Option<String>,
    /// The engine formulation to study (`multibody` or `impulse`).
    #[arg(long, value_enum, default_value = "multibody")]
    engine: EngineChoice,
    /// Substep counts to run, increasing.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8,16")]
    substeps: Vec<usize>,
    /// Override a scenario field.
    #[arg(long = "set", value_name = "FIELD=VALUE")]
    set: Vec<String>,
    /// Folder for the study's JSON.
    #[arg(long, default_value = "logs")]
    out: PathBuf,
}

/// Cross-validation harness for free-floating space robots: the momentum-based Generalized
/// Jacobian Matrix and RMRC against a rapier3d-f64 multibody model.
#[derive(Parser)]
#[command(name = "freefloat", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario closed-loop on the chosen plants, print the summary, write the report
    /// and plots.
    Run(RunArgs),
    /// Convergence study: the engine replaying the analytic joint rates at 1, 2, 4, 8, 16
    /// substeps; fitted order and extrapolation to a zero substep.
    Converge(ConvergeArgs),
    /// Summarise an MCAP log: channels, schemas, counts, time span, metadata, the attached
    /// report's headline figures; or dump a state channel as CSV.
    Inspect(InspectArgs),
    /// Rerun scenarios and compare their headline figures against the baselines; exit 0 when
    /// all hold, 3 when a figure regressed or changed, 4 when one only improved (bless it).
    Check(CheckArgs),
    /// Rerun a scenario and rewrite its baseline after a deliberate change; prints the diff.
    Bless(CheckArgs),
    /// Print the Generalized Jacobian Matrix J* (Eq. 5 / 7) at the initial pose or at given
    /// joint angles.
    Jacobian {
        /// Scenario file, or a preset name (`ro`, `ror`).
        scenario: String,
        /// Joint angles \[deg\] (prismatic joints: \[m\]), robot 1's joints from the object
        /// outwards, then robot 2's, ...
        /// e.g. `--angles=45,-90,45,-30,80,-50`.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        angles: Option<Vec<f64>>,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
        /// Override a scenario field, e.g. `--set object.mass=500`.
        #[arg(long = "set", value_name = "FIELD=VALUE")]
        set: Vec<String>,
    },
}

/// Runs the CLI and returns the process exit code.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run(args),
        Command::Converge(args) => converge(args),
        Command::Inspect(args) => inspect(args),
        Command::Check(args) => check(args, false),
        Command::Bless(args) => check(args, true),
        Command::Jacobian {
            scenario,
            angles,
            json,
            set,
        } => jacobian(&scenario, angles, json, &set),
    };
    match result {
        Ok(code) => code,
        Err(e) if INTERRUPTED.load(Ordering::SeqCst) => {
            eprintln!("error: {e:#}\ninterrupted: no log was written");
            ExitCode::from(130)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn load(spec: &str, set: &[String]) -> Result<Scenario> {
    Ok(scenario::load(spec, set)?)
}

fn jacobian(spec: &str, angles: Option<Vec<f64>>, json: bool, set: &[String]) -> Result<ExitCode> {
    let sc = load(spec, set)?;
    let sys = &sc.system;
    let mut state = sc.initial.clone();
    let mut angles_deg = sc.initial_written.clone();
    if let Some(a) = angles {
        if a.len() != sys.dof() {
            bail!(
                "--angles: scenario '{}' has {} joints, got {} angles",
                sc.name,
                sys.dof(),
                a.len()
            );
        }
        if let Some(bad) = a.iter().find(|x| !x.is_finite()) {
            bail!("--angles: {bad} is not a finite angle");
        }
        // Revolute coordinates are written in degrees, prismatic ones in metres.
        state.q = DVector::from_iterator(
            a.len(),
            a.iter().zip(&sys.joints).map(|(x, j)| match j.kind {
                JointKind::Revolute => x.to_radians(),
                JointKind::Prismatic => *x,
            }),
        );
        angles_deg = a;
    }
    let task = InterestPoint::object_com(sys);
    let mut ws = GjmWorkspace::new(sys);
    let j = gjm(sys, &state, &task, &mut ws).context("evaluating J*")?;
    let columns: Vec<String> = sys.joints.iter().map(|j| j.name.clone()).collect();
    if json {
        let matrix: Vec<Vec<f64>> = (0..6).map(|r| j.row(r).iter().copied().collect()).collect();
        let out = serde_json::json!({
            "scenario": sc.name,
            "angles_deg": angles_deg,
            "rows": ROW_NAMES,
            "columns": columns,
            "matrix": matrix,
        });
        println!("{}", serde_json::to_string(&out)?);
    } else {
        println!(
            "J* of scenario '{}' (Eq. {}), interest point: centre of mass of '{}'",
            sc.name,
            if sys.robots.len() > 1 { 7 } else { 5 },
            sys.bodies[0].name
        );
        println!(
            "joint angles [deg]: {}",
            angles_deg
                .iter()
                .map(|a| format!("{a:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!("rows: linear velocity [m/s] and angular velocity [rad/s] per rad/s of joint rate, world frame\n");
        print!("{:>8}", "");
        for c in &columns {
            print!(" {c:>15}");
        }
        println!();
        let units = ["m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"];
        for r in 0..6 {
            print!("{:>2} {:>5}", ROW_NAMES[r], format!("[{}]", units[r]));
            for c in 0..j.ncols() {
                print!(" {:>15.9}", j[(r, c)]);
            }
            println!();
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn run(args: RunArgs) -> Result<ExitCode> {
    let spec = args.scenario.as_deref().unwrap_or("ror");
    let mut set = args.set.clone();
    if let Some(m) = args.substeps {
        set.push(format!("engine.substeps={m}"));
    }
    let sc = load(spec, &set)?;
    let n = sc.samples();
    let bar = progress(
        if args.replay && args.engine != EngineChoice::None {
            2 * n + 1
        } else {
            n
        },
        &format!(
            "{} ({})",
            sc.name,
            if args.replay { "replay" } else { "closed loop" }
        ),
    );
    let engines = Engines {
        multibody: matches!(args.engine, EngineChoice::Multibody | EngineChoice::All),
        impulse: matches!(args.engine, EngineChoice::Impulse | EngineChoice::All),
    };
    let interrupted = interrupt_flag();
    let job = run_job(&sc, engines, args.replay, |_, _| {
        bar.inc(1);
        if interrupted.load(Ordering::SeqCst) {
            Err("interrupted (Ctrl-C)".into())
        } else {
            Ok(())
        }
    });
    bar.finish_and_clear();
    let job = job.with_context(|| format!("running scenario '{}'", sc.name))?;
    let (trajs, report, wall) = (&job.trajectories, &job.report, job.wall_time);
    println!(
        "scenario '{}' ({}): {} samples of {} s, {}, computation delay {} sample(s), communication delay {:?} sample(s)",
        sc.name,
        sc.origin.display(),
        n,
        sc.controller.period,
        if args.replay { "engines replay the analytic joint rates open loop" } else { "closed loop, one controller per plant" },
        sc.controller.computation_delay,
        sc.communication_delays
    );
    if engines.multibody || engines.impulse {
        println!(
            "engine: {} substeps per sample, {} PGS iterations, motor gain {:e}; wall time {:.2} s",
            sc.engine.substeps, sc.engine.pgs_iterations, sc.engine.motor_gain, wall
        );
    }
    println!();
    print!("{}", report.table());
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let json_path = args.out.join(format!("{}.report.json", sc.name));
    let report_text = serde_json::to_string_pretty(&report.to_json())?;
    write_atomically(&json_path, report_text.as_bytes())?;
    println!("\nreport: {}", json_path.display());
    if !args.no_log {
        let path = args
            .log
            .clone()
            .unwrap_or_else(|| args.out.join(format!("{}.mcap", sc.name)));
        let started = std::time::Instant::now();
        let written = write_log(
            &path,
            &sc,
            trajs,
            &report.settings,
            &report_text,
            interrupted,
        )?;
        let cost = started.elapsed().as_secs_f64();
        println!(
            "log:    {} ({:.1} MB, written in {:.2} s after a {:.2} s run)",
            written.display(),
            std::fs::metadata(&written)
                .map(|m| m.len() as f64 / 1e6)
                .unwrap_or(0.0),
            cost,
            wall
        );
    }
    if !args.no_plots {
        let files = write_plots(&args.out, &sc.name, trajs).map_err(anyhow::Error::msg)?;
        for f in files {
            println!("plot:   {}", f.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn progress(n: usize, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(n as u64 + 1);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} samples ({eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(what.to_string());
    bar
}

/// A flag set by Ctrl-C, so a run stops between samples and leaves no half-written log.
fn interrupt_flag() -> &'static AtomicBool {
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        // Without a handler Ctrl-C still ends the process; the run just cannot clean up.
        let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
    });
    &INTERRUPTED
}

/// Set by Ctrl-C (SIGINT) once [`interrupt_flag`] installed the handler.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// The git revision of the source tree this binary was built from, if git can tell.
fn git_revision() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// Writes the MCAP log of `trajs` (one source per plant, the analytic first) to `path`.
fn write_log(
    path: &Path,
    sc: &Scenario,
    trajs: &[Trajectory],
    settings: &serde_json::Value,
    report_json: &str,
    interrupted: &AtomicBool,
) -> Result<PathBuf> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let meta = LogMeta {
        scenario: sc.name.clone(),
        scenario_toml: sc.source.clone(),
        version: env!("CARGO_PKG_VERSION").to_string(),
        git_revision: git_revision(),
        settings: settings.clone(),
    };
    let sources: Vec<&str> = trajs.iter().map(|t| t.plant.as_str()).collect();
    let mut log = McapLog::create(path, &sc.system, &sources, &meta)?;
    let n = trajs.iter().map(|t| t.samples.len()).min().unwrap_or(0);
    for k in 0..n {
        if interrupted.load(Ordering::SeqCst) {
            bail!(
                "interrupted (Ctrl-C) while writing {}: no log written",
                path.display()
            );
        }
        let samples: Vec<&freefloat::harness::Sample> =
            trajs.iter().map(|t| &t.samples[k]).collect();
        log.log_step(k, samples[0].t, &samples)?;
    }
    Ok(log.finish(report_json)?)
}

fn inspect(args: InspectArgs) -> Result<ExitCode> {
    match args.csv {
        Some(topic) => {
            let stdout = std::io::stdout();
            let mut out = std::io::BufWriter::new(stdout.lock());
            freefloat::log::dump_csv(&args.log, &topic, &mut out)?;
        }
        None => print!("{}", freefloat::log::inspect(&args.log)?),
    }
    Ok(ExitCode::SUCCESS)
}

fn converge(args: ConvergeArgs) -> Result<ExitCode> {
    let spec = args.scenario.as_deref().unwrap_or("ror");
    let sc = load(spec, &args.set)?;
    let engine = match args.engine {
        EngineChoice::Impulse => "impulse",
        _ => "multibody",
    };
    let study = freefloat::compare::convergence(&sc, engine, &args.substeps)
        .with_context(|| format!("convergence study of '{}'", sc.name))?;
    println!(
        "convergence of the {engine} engine on '{}': the analytic run's joint rates replayed open loop, T = {} s\n",
        sc.name, sc.controller.period
    );
    println!(
        "{:>8} {:>10} {:>14} {:>14} {:>14} {:>12} {:>12} {:>16} {:>10}",
        "substeps",
        "h [s]",
        "final dp [m]",
        "final dth [deg]",
        "max dth [deg]",
        "gjm median",
        "L drift",
        "matched dth [deg]",
        "us/sample"
    );
    for l in &study.levels {
        println!(
            "{:>8} {:>10.2e} {:>14.3e} {:>14.3e} {:>14.3e} {:>12.3e} {:>12.3e} {:>16.3e} {:>10.0}",
            l.substeps,
            l.h,
            l.final_position,
            l.final_attitude_deg,
            l.max_attitude_deg,
            l.gjm_median,
            l.angular_momentum_drift,
            l.matched_final_attitude_deg,
            l.cost_us_per_sample
        );
    }
    println!(
        "\nfitted order of the final divergence in h: {:.3} (pairwise: {})",
        study.order,
        study
            .pairwise_orders
            .iter()
            .map(|o| format!("{o:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "matched dth: the engine against the analytic plant driven by the engine's own joint motion \
         (motor tracking removed); its fitted order: {:.3}",
        study.matched_order
    );
    if let Some(f) = study.levels.last() {
        println!(
            "extrapolated to h = 0: {:.3e} m, {:.3e} deg (finest level: {:.3e} m, {:.3e} deg): what is left is model mismatch",
            study.extrapolated_position, study.extrapolated_attitude_deg, f.final_position, f.final_attitude_deg
        );
    }
    std::fs::create_dir_all(&args.out)?;
    let path = args.out.join(format!("{}.converge.json", sc.name));
    write_atomically(&path, serde_json::to_string_pretty(&study)?.as_bytes())?;
    println!("study:  {}", path.display());
    Ok(ExitCode::SUCCESS)
}

/// Writes `bytes` to a temporary file beside `path` and renames it into place, so that a
/// failure never leaves a truncated file under the final name.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))?;
    Ok(())
}

/// Exit code of a check in which a figure regressed, changed or went missing.
const EXIT_REGRESSED: u8 = 3;
/// Exit code of a check in which nothing regressed but a figure improved beyond its band.
const EXIT_IMPROVED: u8 = 4;

fn shipped_scenarios() -> Result<Vec<String>> {
    let dir = Path::new("validation/scenarios");
    let mut out: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("listing {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| p.display().to_string())
        .collect();
    out.sort();
    Ok(out)
}

fn check(args: CheckArgs, bless: bool) -> Result<ExitCode> {
    use freefloat::baseline::{self, Baseline, Outcome, Tolerances};
    let tolerances = Tolerances::from_file(&args.tolerances).map_err(anyhow::Error::msg)?;
    let specs = if args.scenarios.is_empty() {
        shipped_scenarios()?
    } else {
        args.scenarios.clone()
    };
    if bless && args.scenarios.is_empty() {
        bail!("bless one scenario at a time: name it");
    }
    let mut worst = Outcome::Holds;
    for spec in &specs {
        let sc = load(spec, &[])?;
        let job = run_job(&sc, Engines::ALL, false, |_, _| Ok(()))
            .with_context(|| format!("running scenario '{}'", sc.name))?;
        let path = args.baselines.join(format!("{}.json", sc.name));
        let stored: Option<Baseline> = match std::fs::read_to_string(&path) {
            Ok(text) => Some(
                serde_json::from_str(&text)
                    .with_context(|| format!("{}: not a baseline", path.display()))?,
            ),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
        };
        if bless {
            let fresh = baseline::baseline_of(&job.report, &tolerances);
            match &stored {
                Some(old) => {
                    let rows = baseline::check(old, &job.report, &tolerances);
                    let moved: Vec<_> = rows
                        .into_iter()
                        .filter(|r| r.baseline.to_bits() != r.now.to_bits())
                        .collect();
                    println!(
                        "{}: {} figure(s) differ from the old baseline",
                        sc.name,
                        moved.len()
                    );
                    if !moved.is_empty() {
                        print!("{}", baseline::table(&moved));
                    }
                }
                None => println!("{}: new baseline, {} plants", sc.name, fresh.plants.len()),
            }
            std::fs::create_dir_all(&args.baselines)?;
            write_atomically(
                &path,
                (serde_json::to_string_pretty(&fresh)? + "\n").as_bytes(),
            )?;
            println!("wrote {}", path.display());
            continue;
        }
        let Some(stored) = stored else {
            bail!(
                "{}: no baseline for scenario '{}' (run `freefloat bless {spec}`)",
                path.display(),
                sc.name
            );
        };
        let rows = baseline::check(&stored, &job.report, &tolerances);
        let outcome = baseline::outcome(&rows);
        println!(
            "{} ({}) against {}: {}",
            sc.name,
            spec,
            path.display(),
            match outcome {
                Outcome::Holds => "every figure holds",
                Outcome::Regressed => "REGRESSED",
                Outcome::Improved => "improved beyond tolerance: bless the baseline",
            }
        );
        print!("{}", baseline::table(&rows));
        println!();
        worst = match (worst, outcome) {
            (Outcome::Regressed, _) | (_, Outcome::Regressed) => Outcome::Regressed,
            (Outcome::Improved, _) | (_, Outcome::Improved) => Outcome::Improved,
            _ => Outcome::Holds,
        };
    }
    Ok(match worst {
        Outcome::Holds => ExitCode::SUCCESS,
        Outcome::Regressed => ExitCode::from(EXIT_REGRESSED),
        Outcome::Improved => ExitCode::from(EXIT_IMPROVED),
    })
}
