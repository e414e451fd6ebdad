//! `freefloat converge`: the convergence study of each chosen engine plant.

use super::args::ConvergeArgs;
use super::common::{
    install_interrupt, interrupted, load, output_set, width, write_and_commit, Interrupted,
};
use super::Outcome;
use anyhow::{bail, Context, Result};
use freefloat::analysis::convergence::{convergence, Convergence};
use freefloat::output::table::Table;
use freefloat::run::studies::convergence_runs_until;
use freefloat::scenario::MAX_SUBSTEPS;

pub fn converge(args: ConvergeArgs) -> Result<Outcome> {
    let spec = args.scenario.as_deref().unwrap_or("ror");
    let sc = load(spec, &args.overrides.set)?;
    if args.engines.engine.0.is_empty() {
        bail!(
            "--engine none: a convergence study needs an engine plant (multibody, impulse or all)"
        );
    }
    // The levels: at least two (an order needs two), strictly increasing, within the limit of a
    // scenario's substeps.
    let s = &args.substeps;
    if s.len() < 2 {
        bail!("--substeps {s:?}: a study needs at least two levels to fit an order");
    }
    if let Some(w) = s.windows(2).find(|w| w[1] <= w[0]) {
        bail!(
            "--substeps {s:?}: the levels must increase strictly ({} is followed by {})",
            w[0],
            w[1]
        );
    }
    if !(args.target > 0.0 && args.target.is_finite()) {
        bail!("--target {}: must be a positive number", args.target);
    }
    if let Some(&m) = s.iter().find(|&&m| m == 0 || m > MAX_SUBSTEPS) {
        bail!("--substeps {s:?}: {m} substeps per sample is outside 1..={MAX_SUBSTEPS}");
    }
    // The study's file is staged before anything runs, so a destination that cannot take it
    // is refused now; an interrupt (Ctrl-C, SIGTERM, SIGHUP) stops the runs and leaves nothing.
    install_interrupt();
    let mut files = output_set(&sc);
    let path = args.out_dir.out.join(format!("{}.converge.json", sc.name));
    let staged = files.stage(&path, "--out")?;
    let mut studies = Vec::new();
    for &plant in &args.engines.engine.0 {
        let runs = convergence_runs_until(&sc, plant, &args.substeps, interrupted)
            .with_context(|| format!("convergence study of '{}'", sc.name))?;
        let mut study = convergence(&sc, &runs, args.target);
        // The count the fit asks for, run: what it meets and what it costs, measured.
        if let Some(n) = study.substeps_for_target.all.filter(|&n| n <= MAX_SUBSTEPS) {
            let at = convergence_runs_until(&sc, plant, &[n], interrupted)
                .with_context(|| format!("'{}' at {n} substeps", sc.name))?;
            study.at_target = convergence(&sc, &at, args.target).levels.pop();
        }
        say!(
            "convergence of {} ({} drive) on '{}', T = {} s",
            plant.name,
            study.drive,
            sc.name,
            sc.control.period
        );
        say!("the analytic run's joint rates replayed into the engine\n");
        say!("attitude [deg]: the total, its largest over the run, and the parts the drive");
        say!("and the integrator add; the joints' largest error against the commanded integral");
        say!(
            "{:>8} {:>9} {:>10} {:>10} {:>10} {:>10} {:>10}",
            "substeps",
            "h [s]",
            "final",
            "max",
            "drive",
            "integr.",
            "q err [rad]"
        );
        for l in &study.levels {
            say!(
                "{:>8} {:>9.2e} {:>10.3e} {:>10.3e} {:>10.3e} {:>10.3e} {:>10.2e}",
                l.substeps,
                l.h,
                l.final_attitude_deg,
                l.max_attitude_deg,
                l.drive_final_attitude_deg,
                l.integrator_final_attitude_deg,
                l.max_joint_angle_error
            );
        }
        say!("\nposition [m], and the agreement with J* and the momentum drift of each level");
        say!(
            "{:>8} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9} {:>7}",
            "substeps",
            "final",
            "max",
            "drive",
            "integr.",
            "gjm med",
            "L drift",
            "us/smp"
        );
        for l in &study.levels {
            say!(
                "{:>8} {:>10.3e} {:>10.3e} {:>10.3e} {:>10.3e} {:>9.2e} {:>9.2e} {:>7.0}",
                l.substeps,
                l.final_position,
                l.max_position,
                l.drive_final_position,
                l.integrator_final_position,
                l.gjm_median,
                l.angular_momentum_drift,
                l.cost_us_per_sample
            );
        }
        let o = &study.orders;
        say!("\nfitted order in h       final      max    drive  integrator");
        for (what, a, b, c, d) in [
            (
                "attitude",
                o.final_attitude,
                o.max_attitude,
                o.drive_attitude,
                o.integrator_attitude,
            ),
            (
                "position",
                o.final_position,
                o.max_position,
                o.drive_position,
                o.integrator_position,
            ),
        ] {
            say!("  {what:<18} {a:>8.3} {b:>8.3} {c:>8.3} {d:>11.3}");
        }
        say!(
            "pairwise (final difference): {}",
            study
                .pairwise_orders
                .iter()
                .map(|o| format!("{o:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        if let Some(f) = study.levels.last() {
            say!(
                "extrapolated to h = 0: {:.3e} m, {:.3e} deg\n(finest level: {:.3e} m, {:.3e} deg)\n",
                study.extrapolated_position,
                study.extrapolated_attitude_deg,
                f.final_position,
                f.final_attitude_deg
            );
        }
        let t = &study.substeps_for_target;
        let show = |n: Option<usize>| match n {
            None => "does not converge".to_string(),
            Some(n) if n > MAX_SUBSTEPS => format!("more than {MAX_SUBSTEPS}"),
            Some(n) => n.to_string(),
        };
        say!(
            "substeps per sample for <= {:e} (from the two finest levels, e = C h^p):",
            t.target
        );
        say!(
            "  GJM median {}, angular drift {}, linear drift {}: all {}",
            show(t.gjm_median),
            show(t.angular_momentum_drift),
            show(t.linear_momentum_drift),
            show(t.all)
        );
        match &study.at_target {
            Some(l) => say!(
                "  run at {}: GJM median {:.2e}, angular drift {:.2e},\n  linear drift {:.2e}, \
                 {:.2} s (the replay's figures;\n  a closed-loop run sizes itself: substeps = \
                 \"auto\")\n",
                l.substeps,
                l.gjm_median,
                l.angular_momentum_drift,
                l.linear_momentum_drift,
                l.wall_time_s(sc.samples())
            ),
            None => say!("  (the replay's figures)\n"),
        }
        studies.push(study);
    }
    if interrupted() {
        return Err(Interrupted.into());
    }
    if studies.len() > 1 {
        say!("{}", comparison(&sc.name, sc.samples(), &studies));
    }
    let json = if studies.len() == 1 {
        serde_json::to_string_pretty(&studies[0])?
    } else {
        serde_json::to_string_pretty(&studies)?
    };
    write_and_commit(files, &staged, json.as_bytes())?;
    say!("study:  {}", path.display());
    Ok(Outcome::Success)
}

/// The engines of a study side by side (issue 19 item 4): per engine its drive, the final
/// attitude difference at the finest level and its parts, their fitted orders, the fewest
/// substeps that meet the target, and the replay at that count: its wall time and the largest
/// agreement figure it met.
fn comparison(scenario: &str, samples: usize, studies: &[Convergence]) -> String {
    let target = studies[0].substeps_for_target.target;
    let mut t = Table::new(
        [
            "engine",
            "drive",
            "total [deg]",
            "order",
            "drive [deg]",
            "order",
            "integr. [deg]",
            "order",
            "substeps",
            "run [s]",
            "met",
        ]
        .map(String::from),
    );
    for c in studies {
        let Some(f) = c.levels.last() else { continue };
        let o = &c.orders;
        let n = c.substeps_for_target.all;
        t.row([
            c.engine.clone(),
            c.drive.clone(),
            format!("{:.3e}", f.final_attitude_deg),
            format!("{:.2}", o.final_attitude),
            format!("{:.3e}", f.drive_final_attitude_deg),
            format!("{:.2}", o.drive_attitude),
            format!("{:.3e}", f.integrator_final_attitude_deg),
            format!("{:.2}", o.integrator_attitude),
            match n {
                None => "no fit".into(),
                Some(n) if n > MAX_SUBSTEPS => format!(">{MAX_SUBSTEPS}"),
                Some(n) => n.to_string(),
            },
            c.at_target
                .as_ref()
                .map_or_else(|| "-".into(), |l| format!("{:.2}", l.wall_time_s(samples))),
            c.at_target.as_ref().map_or_else(
                || "-".into(),
                |l| {
                    let worst = l
                        .gjm_median
                        .max(l.angular_momentum_drift)
                        .max(l.linear_momentum_drift);
                    format!("{worst:.1e}")
                },
            ),
        ]);
    }
    format!(
        "engines compared on '{scenario}' (the replay; at the finest level, and the fewest \
         substeps per sample that meet {target:e}, run: its wall time and the largest of its \
         median GJM error and momentum drifts):\n{}\n\
         (an order of a part at round-off, e.g. a kinematic drive's 1e-13, is noise)\n",
        t.render(width())
    )
}
