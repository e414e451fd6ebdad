//! Prints time series of the engine's GJM prediction error and momentum for one setting.
use freefloat::compare::gjm_prediction;
use freefloat::harness::{run, Drive};
use freefloat::plant::{multibody::MultibodyPlant, Plant};
use freefloat::scenario;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sc = scenario::load("ror", &args).unwrap();
    let mut mb = MultibodyPlant::new(&sc.system, &sc.initial, &sc.engine).unwrap();
    let mut plants: Vec<&mut dyn Plant> = vec![&mut mb];
    let tr = run(&sc, &mut plants, &Drive::ClosedLoop, &[], |_, _| Ok(())).unwrap().remove(0);
    let g = gjm_prediction(&sc.system, &tr);
    println!("floor {:.3e}", g.floor);
    for (i, s) in tr.samples.iter().enumerate().step_by(50) {
        if let Some(r) = &s.readings {
            println!("t={:6.2} rel={:.3e} abs={:.3e} |tw|={:.3e} |P|={:.3e} |L|={:.3e} qd={:.3e}", s.t, g.relative[i], g.absolute[i], r.object_twist.to_vector().norm(), r.momentum.linear.norm(), r.momentum.angular.norm(), s.applied.amax());
        }
    }
    for i in 0..4 { println!("k={i} rel={:.3e} abs={:.3e}", g.relative[i], g.absolute[i]); }
}
