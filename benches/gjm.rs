//! Cost of one evaluation of J* (Eq. 5 / 7) from a configuration: forward kinematics, the
//! momentum matrices and the GJM, into caller-owned workspaces. `cargo bench --bench gjm`.
//!
//! Ids: `gjm/ror` (the paper's R-O-R at its initial pose, 6 joints), `gjm/spatial` (two 7-joint
//! arms, 14 joints), `gjm/chain_<n>` (one robot, a chain of n joints with axes cycling z, y, x
//! and offsets between them), for the growth of the cost with the joint count.
//!
//! After the run, the chains' medians are fitted (least squares, `t = a + b n`, and the slope
//! of `log t` against `log n`), printed, and drawn against the joint count into
//! `target/criterion/gjm/cost_vs_joints.svg` (the README's `docs/gjm-cost.svg` is a copy).

use criterion::{criterion_group, BenchmarkId, Criterion};
use freefloat::algorithms::gjm::{gjm_into, GjmWorkspace, InterestPoint};
use freefloat::algorithms::kinematics::{forward_kinematics, Kinematics};
use freefloat::model::{Body, Joint, JointKind, Robot, System, Visual};
use freefloat::scenario;
use freefloat::state::State;
use nalgebra::{DVector, Isometry3, Matrix3, Matrix6xX, Unit, Vector3};
use std::hint::black_box;

/// One evaluation: forward kinematics of `state`, then J* of the task frame.
fn eval(
    sys: &System,
    state: &State,
    task: &InterestPoint,
    kin: &mut Kinematics,
    ws: &mut GjmWorkspace,
    out: &mut Matrix6xX<f64>,
) {
    forward_kinematics(sys, state, kin);
    gjm_into(sys, kin, task, ws, out).expect("J*");
}

/// A chain of `n` revolute joints: 1 m links of 10 kg, axes cycling z, y, x, each joint frame
/// offset by 0.1 m sideways, on a 500 kg object; the last link a 300 kg base.
pub fn chain(n: usize) -> (System, State) {
    let body = |name: String, m: f64, len: f64| Body {
        name,
        mass: m,
        com: Vector3::new(len / 2.0, 0.0, 0.0),
        inertia: Matrix3::from_diagonal(&Vector3::new(
            m * 0.01,
            m * len * len / 12.0,
            m * len * len / 12.0,
        )),
        visuals: vec![Visual::cuboid(
            Vector3::new(len, 0.2, 0.2),
            Vector3::new(len / 2.0, 0.0, 0.0),
        )],
    };
    let mut bodies = vec![Body {
        name: "object".into(),
        mass: 500.0,
        com: Vector3::zeros(),
        inertia: Matrix3::from_diagonal(&Vector3::new(50.0, 60.0, 70.0)),
        visuals: vec![],
    }];
    let mut joints = Vec::new();
    let axes = [Vector3::z(), Vector3::y(), Vector3::x()];
    for j in 0..n {
        let last = j + 1 == n;
        bodies.push(body(format!("l{j}"), if last { 300.0 } else { 10.0 }, 1.0));
        joints.push(Joint {
            name: format!("r/j{j}"),
            kind: JointKind::Revolute,
            parent: j,
            child: j + 1,
            parent_frame: Isometry3::translation(1.0, 0.1, 0.0),
            child_frame: Isometry3::identity(),
            axis: Unit::new_normalize(axes[j % 3]),
            limits: Default::default(),
        });
    }
    let robots = vec![Robot {
        name: "r".into(),
        joints: (0..n).collect(),
        base: n,
    }];
    let sys = System::new("chain", bodies, joints, robots).expect("valid chain");
    let q = DVector::from_fn(n, |j, _| 0.3 * ((j as f64) * 1.7).sin());
    (sys, State::new(Isometry3::identity(), q))
}

fn bench_gjm(c: &mut Criterion) {
    let mut g = c.benchmark_group("gjm");
    let case =
        |g: &mut criterion::BenchmarkGroup<'_, _>, id: BenchmarkId, sys: &System, st: &State| {
            let task = InterestPoint::object_com(sys);
            let mut kin = Kinematics::new(sys);
            let mut ws = GjmWorkspace::new(sys);
            let mut out = Matrix6xX::zeros(sys.dof());
            g.bench_function(id, |b| {
                b.iter(|| {
                    eval(sys, black_box(st), &task, &mut kin, &mut ws, &mut out);
                    black_box(&out);
                })
            });
        };
    let ror = scenario::load("ror", &[]).expect("preset");
    case(
        &mut g,
        BenchmarkId::from_parameter("ror"),
        &ror.system,
        &ror.initial,
    );
    let spatial = scenario::load(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/validation/scenarios/spatial.toml"
        ),
        &[],
    )
    .expect("spatial scenario");
    case(
        &mut g,
        BenchmarkId::from_parameter("spatial"),
        &spatial.system,
        &spatial.initial,
    );
    for n in CHAINS {
        let (sys, st) = chain(n);
        case(
            &mut g,
            BenchmarkId::from_parameter(format!("chain_{n}")),
            &sys,
            &st,
        );
    }
    g.finish();
}

/// The chain lengths of `gjm/chain_<n>`.
const CHAINS: [usize; 5] = [6, 12, 25, 50, 100];

criterion_group!(benches, bench_gjm);

fn main() {
    let started = std::time::SystemTime::now();
    benches();
    Criterion::default().configure_from_args().final_summary();
    match chain_medians(started) {
        Some(points) if points.len() >= 3 => growth(&points),
        _ => println!("cost against joint count: not every gjm/chain_<n> ran, no fit drawn"),
    }
}

/// The median [ns] of each `gjm/chain_<n>` that criterion measured in this run (an estimate on
/// disk from an earlier, filtered run is not mixed in).
fn chain_medians(started: std::time::SystemTime) -> Option<Vec<(f64, f64)>> {
    let dir = criterion_dir()?;
    let points: Vec<(f64, f64)> = CHAINS
        .iter()
        .filter_map(|&n| {
            let path = dir.join(format!("chain_{n}/new/estimates.json"));
            let fresh = std::fs::metadata(&path).and_then(|m| m.modified()).ok()? >= started;
            if !fresh {
                return None;
            }
            let text = std::fs::read_to_string(path).ok()?;
            let v: serde_json::Value = serde_json::from_str(&text).ok()?;
            Some((n as f64, v["median"]["point_estimate"].as_f64()?))
        })
        .collect();
    Some(points)
}

/// `target/criterion/gjm`, wherever the target folder is.
fn criterion_dir() -> Option<std::path::PathBuf> {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target"));
    let dir = target.join("criterion/gjm");
    dir.is_dir().then_some(dir)
}

/// Fits and draws the cost against the joint count.
fn growth(points: &[(f64, f64)]) {
    let n = points.len() as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let sxx: f64 = points.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let b = sxy / sxx;
    let a = my - b * mx;
    let worst = points
        .iter()
        .map(|(x, y)| ((a + b * x) - y).abs() / y)
        .fold(0.0, f64::max);
    let (x0, y0) = points[points.len() - 3];
    let (x1, y1) = points[points.len() - 1];
    let slope = (y1 / y0).ln() / (x1 / x0).ln();
    println!(
        "cost against joint count: t = {:.3} us + {:.1} ns x n (worst point {:.1}% off the line); \
         log-log slope from {x0} to {x1} joints: {slope:.3}",
        a / 1e3,
        b,
        100.0 * worst
    );
    if let Some(dir) = criterion_dir() {
        let path = dir.join("cost_vs_joints.svg");
        match draw(&path, points, a, b, slope) {
            Ok(()) => println!("drawn: {}", path.display()),
            Err(e) => println!(
                "cost against joint count: cannot draw {}: {e}",
                path.display()
            ),
        }
    }
}

fn draw(
    path: &std::path::Path,
    points: &[(f64, f64)],
    a: f64,
    b: f64,
    slope: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    let root = SVGBackend::new(path, (640, 400)).into_drawing_area();
    root.fill(&WHITE)?;
    let xmax = points.iter().map(|p| p.0).fold(0.0, f64::max) * 1.05;
    let ymax = points.iter().map(|p| p.1 / 1e3).fold(0.0, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "J* (Eq. 5) of a chain: median cost, fit {:.2} us + {:.0} ns/joint",
                a / 1e3,
                b
            ),
            ("sans-serif", 16),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..xmax, 0.0..ymax)?;
    chart
        .configure_mesh()
        .x_desc("joints n")
        .y_desc("time per J* [us]")
        .draw()?;
    let blue = RGBColor(31, 119, 180);
    chart
        .draw_series(LineSeries::new(
            [(0.0, a / 1e3), (xmax, (a + b * xmax) / 1e3)],
            ShapeStyle::from(&RGBColor(120, 120, 120)).stroke_width(1),
        ))?
        .label(format!("least-squares line (log-log slope {slope:.2})"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], RGBColor(120, 120, 120)));
    chart
        .draw_series(
            points
                .iter()
                .map(|&(x, y)| Circle::new((x, y / 1e3), 4, blue.filled())),
        )?
        .label("criterion median, gjm/chain_<n>")
        .legend(move |(x, y)| Circle::new((x + 9, y), 4, blue.filled()));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()?;
    root.present()?;
    Ok(())
}
