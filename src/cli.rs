//! Subcommands of the `freefloat` binary.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use freefloat::gjm::{gjm, GjmWorkspace, InterestPoint, ROW_NAMES};
use freefloat::harness::run_closed_loop;
use freefloat::model::JointKind;
use freefloat::plant::analytic::AnalyticPlant;
use freefloat::plant::Plant;
use freefloat::report::{plant_figures, settings_json, write_plots, Report};
use freefloat::scenario::{self, Scenario};
use nalgebra::DVector;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Which plants run beside the analytic one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum EngineChoice {
    /// The analytic stepper alone.
    None,
}

#[derive(clap::Args)]
struct RunArgs {
    /// Scenario file or preset name (`ro`, `ror`); default: the paper's R-O-R system, embedded.
    scenario: Option<String>,
    /// Plants to run beside the analytic stepper.
    #[arg(long, value_enum, default_value = "none")]
    engine: EngineChoice,
    /// Override a scenario field, e.g. `--set controller.computation_delay=0`.
    #[arg(long = "set", value_name = "FIELD=VALUE")]
    set: Vec<String>,
    /// Folder for the report and plots.
    #[arg(long, default_value = "logs")]
    out: PathBuf,
    /// Do not write the SVG plots.
    #[arg(long)]
    no_plots: bool,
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
    /// Print the Generalized Jacobian Matrix J* (Eq. 5 / 7) at the initial pose or at given
    /// joint angles.
    Jacobian {
        /// Scenario file, or a preset name (`ro`, `ror`).
        scenario: String,
        /// Joint angles [deg] (prismatic joints: [m]), robot 1's joints from the object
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
        Command::Jacobian {
            scenario,
            angles,
            json,
            set,
        } => jacobian(&scenario, angles, json, &set),
    };
    match result {
        Ok(code) => code,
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
    let sc = load(spec, &args.set)?;
    let _ = args.engine;
    let mut analytic = AnalyticPlant::new(&sc.system, &sc.initial, sc.analytic.substeps);
    let n = sc.samples();
    let bar = indicatif::ProgressBar::new(n as u64 + 1);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} samples ({eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(format!("running {}", sc.name));
    let trajs = {
        let mut plants: Vec<&mut dyn Plant> = vec![&mut analytic];
        run_closed_loop(&sc, &mut plants, |_, _| {
            bar.inc(1);
            Ok(())
        })
    };
    bar.finish_and_clear();
    let trajs = trajs.with_context(|| format!("running scenario '{}'", sc.name))?;
    let report = Report {
        scenario: sc.name.clone(),
        settings: settings_json(&sc),
        plants: trajs
            .iter()
            .map(|t| (t.plant.clone(), plant_figures(&sc.system, t)))
            .collect(),
        comparison: Default::default(),
    };
    println!(
        "scenario '{}' ({}): {} samples of {} s, computation delay {} sample(s), communication delay {:?} sample(s)\n",
        sc.name,
        sc.origin.display(),
        n,
        sc.controller.period,
        sc.controller.computation_delay,
        sc.communication_delays
    );
    print!("{}", report.table());
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let json_path = args.out.join(format!("{}.report.json", sc.name));
    write_atomically(
        &json_path,
        serde_json::to_string_pretty(&report.to_json())?.as_bytes(),
    )?;
    println!("\nreport: {}", json_path.display());
    if !args.no_plots {
        let files = write_plots(&args.out, &sc.name, &trajs).map_err(anyhow::Error::msg)?;
        for f in files {
            println!("plot:   {}", f.display());
        }
    }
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
