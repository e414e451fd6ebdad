//! Sweeps the engine settings on a scenario and prints the agreement figures and the cost:
//! `cargo run --release --example engine_sweep -- ror`.
use freefloat::compare::{divergence, gjm_prediction, motor_tracking, probe_errors, Stats};
use freefloat::harness::{run, run_analytic, Drive};
use freefloat::plant::{impulse::ImpulsePlant, multibody::MultibodyPlant, Plant};
use freefloat::report::plant_figures;
use freefloat::scenario;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("ror");
    let kind = args.get(2).map(String::as_str).unwrap_or("multibody");
    let base = scenario::load(name, &[]).unwrap();
    let reference = run_analytic(&base).unwrap();
    let rates = reference.applied_rates();
    println!(
        "{:>4} {:>4} {:>8} | {:>9} {:>9} {:>9} | {:>9} {:>9} | {:>9} {:>9} | {:>9} | {:>8}",
        "sub",
        "pgs",
        "gain",
        "gjm_med",
        "gjm_p95",
        "gjm_max",
        "P_rel",
        "L_rel",
        "div_m",
        "div_deg",
        "motor",
        "us/samp"
    );
    let grid: Vec<(usize, usize, f64)> = std::env::var("GRID")
        .unwrap_or("4:16:1e5,16:16:1e5".into())
        .split(',')
        .map(|t| {
            let v: Vec<&str> = t.split(':').collect();
            (
                v[0].parse().unwrap(),
                v[1].parse().unwrap(),
                v[2].parse().unwrap(),
            )
        })
        .collect();
    for &(sub, pgs, gain) in &grid {
        let set = vec![
            format!("engine.substeps={sub}"),
            format!("engine.pgs_iterations={pgs}"),
            format!("engine.motor_gain={gain}"),
        ];
        let sc = scenario::load(name, &set).unwrap();
        let t0 = std::time::Instant::now();
        let mut mb: Box<dyn Plant> = if kind == "impulse" {
            Box::new(ImpulsePlant::new(&sc.system, &sc.initial, &sc.engine).unwrap())
        } else {
            Box::new(MultibodyPlant::new(&sc.system, &sc.initial, &sc.engine).unwrap())
        };
        let drive = if args.iter().any(|a| a == "--replay") {
            Drive::Replay(rates.clone())
        } else {
            Drive::ClosedLoop
        };
        let mut plants: Vec<&mut dyn Plant> = vec![mb.as_mut()];
        let tr = run(&sc, &mut plants, &drive, &[0, 750], |_, _| Ok(()))
            .unwrap()
            .remove(0);
        let us = t0.elapsed().as_secs_f64() * 1e6 / sc.samples() as f64;
        let g = Stats::of(&gjm_prediction(&sc.system, &tr).relative);
        let f = plant_figures(&sc.system, &tr);
        let d = divergence(&sc.system, &reference, &tr);
        let last = d.last().unwrap();
        let m = Stats::of(&motor_tracking(&tr));
        let pe = probe_errors(&sc.system, &tr)
            .iter()
            .map(|x| x.2)
            .fold(0.0, f64::max);
        println!("{sub:>4} {pgs:>4} {gain:>8.0e} | {:>9.2e} {:>9.2e} {:>9.2e} | {:>9.2e} {:>9.2e} | {:>9.2e} {:>9.2e} | {:>9.2e} | {us:>8.0}  probe {pe:.2e} final_err {:.2e}",
          g.median, g.p95, g.max, f.get("relative_linear_momentum_drift").unwrap().value, f.get("relative_angular_momentum_drift").unwrap().value, last.0, last.1.to_degrees(), m.median, f.get("final_attitude_error").unwrap().value);
    }
}
