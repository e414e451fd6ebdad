//! Diagnostics: time series of the engine's divergence from the analytic plant under replay.
//! `cargo run --release --example engine_series -- engine.substeps=128`
use freefloat::compare::{divergence, gjm_prediction};
use freefloat::harness::{run, run_analytic, Drive};
use freefloat::plant::{multibody::MultibodyPlant, Plant};
use freefloat::scenario;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sc = scenario::load("ror", &args).unwrap();
    let reference = run_analytic(&sc).unwrap();
    let mut mb = MultibodyPlant::new(&sc.system, &sc.initial, &sc.engine).unwrap();
    let mut plants: Vec<&mut dyn Plant> = vec![&mut mb];
    let tr = run(
        &sc,
        &mut plants,
        &Drive::Replay(reference.applied_rates()),
        &[],
        |_, _| Ok(()),
    )
    .unwrap()
    .remove(0);
    let g = gjm_prediction(&sc.system, &tr);
    let d = divergence(&sc.system, &reference, &tr);
    for (i, s) in tr.samples.iter().enumerate().step_by(100) {
        let dq = (&s.state.q - &reference.samples[i].state.q).amax();
        let rate_err = s
            .readings
            .as_ref()
            .map(|r| (&r.joint_rates - &s.applied).amax())
            .unwrap_or(0.0);
        println!(
            "t={:6.2} dpos={:.3e} datt={:.3e}deg dq={:.3e} rate_err={:.3e} gjm_abs={:.3e}",
            s.t,
            d[i].0,
            d[i].1.to_degrees(),
            dq,
            rate_err,
            g.absolute.get(i).copied().unwrap_or(0.0)
        );
    }
}
