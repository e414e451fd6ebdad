//! `freefloat jacobian`: J* of the scenario's task frame (the one its controller steers with),
//! at the initial pose or at given joint coordinates, as a table or as JSON.

use super::args::JacobianArgs;
use super::common::{load, width, wrap};
use super::Outcome;
use anyhow::{bail, Context, Result};
use freefloat::algorithms::gjm::{ROW_NAMES, ROW_UNITS};
use freefloat::control::Controller;
use freefloat::output::table::Table;
use nalgebra::DVector;

pub fn jacobian(args: JacobianArgs) -> Result<Outcome> {
    let sc = load(&args.scenario, &args.overrides.set)?;
    let sys = &sc.system;
    let mut state = sc.initial.clone();
    let mut written = sc.initial_written.clone();
    if let Some(a) = args.angles {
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
        let limit = freefloat::model::limits::MAX_LENGTH;
        if let Some((x, j)) = a
            .iter()
            .zip(&sys.joints)
            .find(|(x, j)| j.kind.from_user(**x).abs() > limit)
        {
            bail!(
                "--angles: {x:e} {} for joint '{}' is beyond the {limit:e} rad (or m) a joint \
                 coordinate may have (the model's length bound)",
                j.kind.user_unit(),
                j.name
            );
        }
        state.q = DVector::from_iterator(
            a.len(),
            a.iter().zip(&sys.joints).map(|(x, j)| j.kind.from_user(*x)),
        );
        written = a;
    }
    // The controller's own J*: the matrix printed is the one the law steers with.
    let task = &sc.control.task;
    let j = Controller::new(sys, &sc.control, &sc.initial)
        .jacobian_at(&state)
        .context("evaluating J*")?;
    let columns: Vec<String> = sys.joints.iter().map(|j| j.name.clone()).collect();
    let body = &sys.bodies[task.body].name;
    let point = [task.point.x, task.point.y, task.point.z];
    if args.json {
        let matrix: Vec<Vec<f64>> = (0..6).map(|r| j.row(r).iter().copied().collect()).collect();
        let out = serde_json::json!({
            "scenario": sc.name,
            "angles_deg": written,
            "task": { "body": body, "point": point },
            "rows": ROW_NAMES,
            "columns": columns,
            "matrix": matrix,
        });
        say!("{}", serde_json::to_string(&out)?);
    } else {
        let w = width();
        say_raw!(
            "{}",
            wrap(
                &format!(
                    "J* of scenario '{}' (Eq. {}), task frame: point ({}, {}, {}) m of body '{body}'",
                    sc.name,
                    if sys.robots.len() > 1 { 7 } else { 5 },
                    point[0],
                    point[1],
                    point[2],
                ),
                w,
                2
            )
        );
        say_raw!(
            "{}",
            wrap(
                &format!(
                    "joint coordinates [deg or m]: {}",
                    written
                        .iter()
                        .map(|a| format!("{a:.3}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                w,
                2
            )
        );
        say_raw!(
            "{}\n",
            wrap(
                "rows: linear velocity [m/s] and angular velocity [rad/s] per rad/s of joint \
                 rate, world frame",
                w,
                2
            )
        );
        let mut t = Table::new(std::iter::once(String::new()).chain(columns.iter().cloned()));
        for r in 0..6 {
            let label = format!("{} [{}]", ROW_NAMES[r], ROW_UNITS[r]);
            t.row(
                std::iter::once(label)
                    .chain((0..j.ncols()).map(|c| format!("{:.9}", j[(r, c)] + 0.0))),
            );
        }
        say_raw!("{}", t.render(w));
    }
    Ok(Outcome::Success)
}
