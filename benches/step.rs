//! Cost of each piece of a sample on the paper's R-O-R scenario (T = 0.01 s), and of whole
//! runs: `cargo bench --bench step`. The README's cost table comes from here.
//!
//! * `sample/analytic`: one analytic sample (apply + advance: 4 RKMK4 steps, 16 object-twist
//!   evaluations);
//! * `sample/controller`: one controller step of both robots with their delays (one kinematics
//!   pass of the state, two of the robots' mixed-time views, three J*, two SVDs);
//! * `engine/multibody_substep`, `engine/impulse_substep`: one rapier substep of each
//!   formulation (the shipped settings with one substep of T / 33);
//! * `engine/multibody_sample`: one sample at the shipped 33 substeps, the drive's impulse
//!   included;
//! * `harness/share_of_an_engine_sample`: what the harness does per engine sample besides
//!   rapier's step: the controller, the readings, the command;
//! * `run/main_job` and `run/main_job_logged`: the README's first command as a library call
//!   (analytic + multibody, closed loop, analysis and report), without and with the MCAP log.

use criterion::{criterion_group, criterion_main, Criterion};
use freefloat::analysis::analyze_job;
use freefloat::control::{ControlOutput, Controller};
use freefloat::output::mcap::{write_job_log, LogMeta};
use freefloat::output::report::{settings_json, Report};
use freefloat::plant::{
    analytic::AnalyticPlant,
    rapier::{ImpulsePlant, MultibodyPlant},
    Plant,
};
use freefloat::run::{run_job, Mode};
use freefloat::scenario::{self, Scenario};
use nalgebra::DVector;
use std::hint::black_box;

fn rates(n: usize) -> DVector<f64> {
    DVector::from_fn(n, |j, _| 0.05 * (j as f64 + 1.0).sin())
}

fn bench_pieces(c: &mut Criterion) {
    let sc = scenario::load("ror", &[]).expect("preset");
    let n = sc.system.dof();
    let t = sc.control.period;
    let mut g = c.benchmark_group("sample");
    let mut a = AnalyticPlant::new(&sc.system, &sc.initial, &sc.plants.analytic);
    let (u, v) = (rates(n), -rates(n));
    let mut flip = false;
    g.bench_function("analytic", |b| {
        b.iter(|| {
            flip = !flip;
            a.apply(if flip { &u } else { &v }).unwrap();
            a.advance(t).unwrap();
        })
    });
    // A controller in its steady state: the delay lines full, every robot's view mixed.
    let mut ctrl = Controller::new(&sc.system, &sc.control, &sc.initial);
    let mut out = ControlOutput::new(&sc.system, &sc.control);
    let mut states = [sc.initial.clone(), sc.initial.clone()];
    states[1].q += rates(n) * 0.01;
    let mut k = 0;
    g.bench_function("controller", |b| {
        b.iter(|| {
            ctrl.step(k, black_box(&states[k % 2]), &mut out).unwrap();
            k = (k + 1) % 1000;
            black_box(&out.applied);
        })
    });
    g.finish();

    let mut g = c.benchmark_group("engine");
    let one = |m: usize| {
        let mut s = sc.plants.engine;
        s.substeps = m;
        s
    };
    let h = t / sc.plants.engine.substeps as f64;
    let mut mb = MultibodyPlant::new(&sc.system, &sc.initial, &one(1)).unwrap();
    mb.apply(&u).unwrap();
    g.bench_function("multibody_substep", |b| b.iter(|| mb.advance(h).unwrap()));
    let mut imp = ImpulsePlant::new(&sc.system, &sc.initial, &one(1)).unwrap();
    imp.apply(&u).unwrap();
    g.bench_function("impulse_substep", |b| b.iter(|| imp.advance(h).unwrap()));
    let mut mb = MultibodyPlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap();
    let mut flip = false;
    g.bench_function("multibody_sample", |b| {
        b.iter(|| {
            flip = !flip;
            mb.apply(if flip { &u } else { &v }).unwrap();
            mb.advance(t).unwrap();
        })
    });
    g.finish();

    // The harness's own work per engine sample: controller step, readings, command (the drive's
    // impulse included); rapier's step is the rest.
    let mut g = c.benchmark_group("harness");
    let mut mb = MultibodyPlant::new(&sc.system, &sc.initial, &sc.plants.engine).unwrap();
    let mut ctrl = Controller::new(&sc.system, &sc.control, &sc.initial);
    let mut out = ControlOutput::new(&sc.system, &sc.control);
    let mut k = 0;
    mb.apply(&u).unwrap();
    mb.advance(t).unwrap();
    g.bench_function("share_of_an_engine_sample", |b| {
        b.iter(|| {
            let r = mb.readings();
            ctrl.step(k, &r.state, &mut out).unwrap();
            k += 1;
            mb.apply(if k % 2 == 0 { &u } else { &v }).unwrap();
            black_box(r);
        })
    });
    g.finish();
}

/// The main job (analytic + multibody closed loop, analysed and reported), optionally logged.
fn main_job(sc: &Scenario, log: Option<&std::path::Path>) {
    let job = run_job(
        sc,
        &[&freefloat::plant::rapier::MULTIBODY],
        Mode::ClosedLoop,
        |_, _| Ok(()),
    )
    .unwrap();
    let analyses = analyze_job(sc, &job);
    let report = Report::of(sc, &job, &analyses);
    if let Some(path) = log {
        let meta = LogMeta {
            scenario: sc.name.clone(),
            scenario_toml: sc.source.clone(),
            version: String::new(),
            git_revision: String::new(),
            settings: settings_json(sc),
            display: Default::default(),
        };
        let text = report.to_json().to_string();
        write_job_log(
            path,
            &sc.system,
            &job.trajectories,
            &analyses,
            &meta,
            &text,
            || false,
        )
        .unwrap();
    }
    black_box(report);
}

fn bench_runs(c: &mut Criterion) {
    let sc = scenario::load("ror", &[]).expect("preset");
    let mut g = c.benchmark_group("run");
    g.sample_size(10);
    g.bench_function("main_job", |b| b.iter(|| main_job(&sc, None)));
    let path = std::env::temp_dir().join(format!("freefloat-bench-{}.mcap", std::process::id()));
    g.bench_function("main_job_logged", |b| b.iter(|| main_job(&sc, Some(&path))));
    let _ = std::fs::remove_file(&path);
    g.finish();
}

criterion_group!(benches, bench_pieces, bench_runs);
criterion_main!(benches);
