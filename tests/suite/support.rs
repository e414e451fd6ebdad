//! Shared helpers of the suite.

#![allow(dead_code)]

use freefloat::analysis::{analyze, Figures};
use freefloat::output::mcap::{DisplayOffsets, LogMeta};
use freefloat::output::report::settings_json;
use freefloat::run::Trajectory;
use freefloat::scenario::{self, Scenario};
use nalgebra::{DVector, Matrix3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The freefloat binary of this build, run from the package's root (where `validation/` is).
pub fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_freefloat"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// Runs the binary with `args` to completion, capturing its output.
pub fn freefloat(args: &[&str]) -> Output {
    bin().args(args).output().expect("freefloat runs")
}

/// Starts the binary with `args`, waits until `ready` says the command is where the test
/// wants it (polled every 20 ms, so a slow machine only waits longer; a command that ends
/// first, or is not ready within two minutes, fails the test), sends it `signal` (`-INT`,
/// `-TERM`, ...) and waits for it to exit, its output captured.
#[cfg(unix)]
pub fn signalled_when(args: &[&str], signal: &str, ready: impl Fn() -> bool) -> Output {
    let mut child = bin()
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("freefloat starts");
    let start = std::time::Instant::now();
    while !ready() {
        if child.try_wait().expect("poll the child").is_some() {
            let out = child.wait_with_output().expect("freefloat exits");
            panic!(
                "freefloat {args:?} ended before the signal: exit {:?}, {}",
                out.status.code(),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        if start.elapsed() > std::time::Duration::from_secs(120) {
            let _ = child.kill();
            panic!("freefloat {args:?} was not ready for the signal within 120 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .expect("kill runs")
        .success());
    child.wait_with_output().expect("freefloat exits")
}

/// Whether a command has staged its outputs in `dir`: its staging folder is there. Commands
/// install their signal handler before they stage anything, so from then on a signal is the
/// command's to handle (and it has outputs to clean up).
pub fn staging_in(dir: &Path) -> bool {
    entries(dir)
        .iter()
        .any(|e| e.starts_with(".freefloat-stage-") || e.starts_with(".freefloat-making-"))
}

/// Every entry of `dir` (hidden ones included), sorted; none when it does not exist.
pub fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// A path of the system's temporary folder for one test, unique to the test's module, name and
/// process, with nothing at it (for tests that check what a command creates).
pub fn fresh_path(module: &str, name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("freefloat-{module}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// An empty scratch folder for one test ([`fresh_path`], created).
pub fn scratch(module: &str, name: &str) -> PathBuf {
    let dir = fresh_path(module, name);
    std::fs::create_dir_all(&dir).expect("create scratch folder");
    dir
}

/// The figures of `traj` against `reference` (the reference plant's run under the same drive).
pub fn figures(sc: &Scenario, reference: &Trajectory, traj: &Trajectory) -> Figures {
    analyze(
        &sc.system,
        &sc.control.task,
        sc.control.space,
        reference,
        traj,
        None,
    )
    .figures
}

/// The figures of a run on its own (tracking, momentum, conditioning; divergence zero).
pub fn own_figures(sc: &Scenario, traj: &Trajectory) -> Figures {
    figures(sc, traj, traj)
}

/// The metadata the suite's logs of `sc` are written with: this version, the revision
/// `test-revision`, the scenario's settings, and the scenes placed by `display`.
pub fn log_meta(sc: &Scenario, display: DisplayOffsets) -> LogMeta {
    LogMeta {
        scenario: sc.name.clone(),
        scenario_toml: sc.source.clone(),
        version: env!("CARGO_PKG_VERSION").to_string(),
        git_revision: "test-revision".to_string(),
        settings: settings_json(sc),
        display,
    }
}

/// Loads a shipped scenario by preset name, with overrides.
pub fn preset(name: &str, set: &[&str]) -> Scenario {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    scenario::load(name, &set).expect("shipped scenario loads")
}

/// A small deterministic pseudo-random generator (SplitMix64), so tests need no seed plumbing.
pub struct Rng(u64);

impl Rng {
    /// Seeded generator.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// A vector with entries uniform in [-a, a).
    pub fn dvector(&mut self, n: usize, a: f64) -> DVector<f64> {
        DVector::from_fn(n, |_, _| self.range(-a, a))
    }
    /// A 3-vector with entries uniform in [-a, a).
    pub fn vector3(&mut self, a: f64) -> Vector3<f64> {
        Vector3::new(self.range(-a, a), self.range(-a, a), self.range(-a, a))
    }
}

/// A spatial test system: the R-O-R masses on 3-D placements with non-parallel axes, so no
/// check can pass by planarity alone.
pub const SPATIAL_TOML: &str = r#"
name = "spatial"
[object]
mass = 800.0
inertia = { ixx = 120.0, iyy = 200.0, izz = 250.0, ixy = 10.0, ixz = -5.0, iyz = 3.0 }
com = [0.1, -0.05, 0.02]
size = [2.0, 1.0, 1.0]
position = [0.3, -0.2, 0.5]
rpy_deg = [10.0, -20.0, 35.0]

[[robot]]
name = "a"
  [[robot.link]]
  name = "a1"
  position = [-1.0, 0.2, 0.1]
  rpy_deg = [0.0, 30.0, 170.0]
  axis = [0.0, 0.3, 1.0]
  angle_deg = 20.0
  mass = 60.0
  inertia = { ixx = 2.0, iyy = 15.0, izz = 16.0 }
  com = [0.8, 0.05, 0.0]
  size = [1.6, 0.2, 0.2]
  [[robot.link]]
  name = "a2"
  position = [1.6, 0.0, 0.0]
  axis = [0.0, 1.0, 0.0]
  angle_deg = -40.0
  mass = 50.0
  inertia = { ixx = 1.5, iyy = 12.0, izz = 12.5, ixy = 0.3 }
  com = [0.7, 0.0, 0.03]
  size = [1.4, 0.2, 0.2]
  [[robot.link]]
  name = "a3"
  joint = "prismatic"
  position = [1.4, 0.0, 0.0]
  axis = [1.0, 0.0, 0.2]
  offset = 0.1
  mass = 30.0
  inertia = { ixx = 1.0, iyy = 2.0, izz = 2.5 }
  com = [0.2, 0.0, 0.0]
  size = [0.4, 0.2, 0.2]
  [[robot.link]]
  name = "a_body"
  position = [0.4, 0.0, 0.0]
  rpy_deg = [15.0, 0.0, 0.0]
  axis = [1.0, 0.0, 0.0]
  angle_deg = 25.0
  mass = 900.0
  inertia = { ixx = 300.0, iyy = 250.0, izz = 280.0 }
  com = [1.0, 0.1, -0.1]
  size = [2.0, 1.0, 1.0]

[[robot]]
name = "b"
  [[robot.link]]
  name = "b1"
  position = [1.0, -0.1, 0.0]
  rpy_deg = [0.0, 0.0, 10.0]
  axis = [1.0, 1.0, 1.0]
  angle_deg = -30.0
  mass = 70.0
  inertia = { ixx = 2.0, iyy = 20.0, izz = 21.0 }
  com = [0.9, 0.0, 0.0]
  size = [1.8, 0.2, 0.2]
  [[robot.link]]
  name = "b_body"
  position = [1.8, 0.0, 0.0]
  axis = [0.0, 0.0, 1.0]
  angle_deg = 60.0
  mass = 700.0
  inertia = { ixx = 200.0, iyy = 220.0, izz = 240.0 }
  com = [1.0, 0.0, 0.0]
  size = [2.0, 1.0, 1.0]

[task]
planar = false
"#;

/// The spatial test system, parsed.
pub fn spatial() -> Scenario {
    Scenario::from_toml(SPATIAL_TOML, std::path::Path::new("<spatial>"), &[])
        .expect("spatial test scenario loads")
}

/// A body: a box of `size` [m] and `mass` [kg], its inertia that of the box turned by the
/// rotation vector `turn` [rad] (so the triangle inequality holds and the products of inertia
/// are not zero).
#[derive(Debug, Clone)]
pub struct RandomBody {
    pub mass: f64,
    pub size: [f64; 3],
    pub turn: [f64; 3],
}

impl RandomBody {
    pub fn inertia_toml(&self) -> String {
        let (m, [a, b, c]) = (self.mass, self.size);
        let d = Matrix3::from_diagonal(&Vector3::new(
            m / 12.0 * (b * b + c * c),
            m / 12.0 * (a * a + c * c),
            m / 12.0 * (a * a + b * b),
        ));
        let r = UnitQuaternion::from_scaled_axis(Vector3::from(self.turn))
            .to_rotation_matrix()
            .into_inner();
        let i = r * d * r.transpose();
        format!(
            "{{ ixx = {:e}, iyy = {:e}, izz = {:e}, ixy = {:e}, ixz = {:e}, iyz = {:e} }}",
            i[(0, 0)],
            i[(1, 1)],
            i[(2, 2)],
            i[(0, 1)],
            i[(0, 2)],
            i[(1, 2)]
        )
    }
}

/// One link of a chain and the joint that holds it.
#[derive(Debug, Clone)]
pub struct RandomLink {
    pub prismatic: bool,
    pub position: [f64; 3],
    pub rpy_deg: [f64; 3],
    /// The axis before normalising (the scenario normalises it; one shorter than 0.2 is z).
    pub axis: [f64; 3],
    /// The initial coordinate: deg for a revolute joint, m for a prismatic one.
    pub coordinate: f64,
    pub body: RandomBody,
    /// The centre of mass off the link's middle [m].
    pub com_offset: [f64; 3],
}

/// A system: the object and the chains of its robots.
#[derive(Debug, Clone)]
pub struct RandomSystem {
    pub object: RandomBody,
    pub object_com: [f64; 3],
    pub object_rpy_deg: [f64; 3],
    pub robots: Vec<Vec<RandomLink>>,
}

fn v3(a: f64) -> impl Strategy<Value = [f64; 3]> {
    [-a..a, -a..a, -a..a]
}

fn body(
    mass: std::ops::Range<f64>,
    size: [std::ops::Range<f64>; 3],
) -> impl Strategy<Value = RandomBody> {
    (mass, size, v3(3.0)).prop_map(|(mass, size, turn)| RandomBody { mass, size, turn })
}

/// A link; the last of a chain (`hand`) is the heavy end body the arm holds the object by.
fn link(hand: bool) -> impl Strategy<Value = RandomLink> {
    let b = if hand {
        body(100.0..1500.0, [0.5..2.0, 0.3..1.0, 0.3..1.0]).boxed()
    } else {
        body(5.0..150.0, [0.3..1.5, 0.05..0.3, 0.05..0.3]).boxed()
    };
    (
        prop::bool::weighted(0.2),
        v3(1.2),
        v3(180.0),
        v3(1.0),
        -1.0..1.0f64,
        b,
        v3(0.05),
    )
        .prop_map(
            |(prismatic, position, rpy_deg, axis, u, body, com_offset)| RandomLink {
                prismatic,
                position,
                rpy_deg,
                axis,
                coordinate: if prismatic { 0.2 * u } else { 90.0 * u },
                body,
                com_offset,
            },
        )
}

/// A chain of `n` links, the last its hand.
pub fn chain(n: usize) -> impl Strategy<Value = Vec<RandomLink>> {
    (prop::collection::vec(link(false), n - 1), link(true)).prop_map(|(mut links, hand)| {
        links.push(hand);
        links
    })
}

/// Systems of `robots` robots, each a chain of `links` links (the count drawn per robot; a
/// failure shrinks the counts too).
pub fn random_system(
    robots: std::ops::RangeInclusive<usize>,
    links: std::ops::RangeInclusive<usize>,
) -> impl Strategy<Value = RandomSystem> {
    prop::collection::vec(links, robots).prop_flat_map(|chains| random_system_of(&chains))
}

impl RandomSystem {
    /// The system as scenario TOML: what a failing case prints, so that it can be rerun with
    /// `freefloat jacobian` or `freefloat run`.
    pub fn toml(&self) -> String {
        let v = |x: [f64; 3]| format!("[{:e}, {:e}, {:e}]", x[0], x[1], x[2]);
        let o = &self.object;
        let mut s = format!(
            "name = \"random\"\n[object]\nmass = {:e}\ninertia = {}\ncom = {}\nsize = {}\nrpy_deg = {}\n",
            o.mass,
            o.inertia_toml(),
            v(self.object_com),
            v(o.size),
            v(self.object_rpy_deg)
        );
        for (r, links) in self.robots.iter().enumerate() {
            s += &format!("\n[[robot]]\nname = \"r{r}\"\n");
            for (l, k) in links.iter().enumerate() {
                let axis = if Vector3::from(k.axis).norm() < 0.2 {
                    [0.0, 0.0, 1.0]
                } else {
                    k.axis
                };
                let coordinate = if k.prismatic {
                    format!("offset = {:e}", k.coordinate)
                } else {
                    format!("angle_deg = {:e}", k.coordinate)
                };
                let com = [
                    k.body.size[0] / 2.0 + k.com_offset[0],
                    k.com_offset[1],
                    k.com_offset[2],
                ];
                s += &format!(
                    "  [[robot.link]]\n  name = \"r{r}l{l}\"\n  joint = \"{}\"\n  position = {}\n  rpy_deg = {}\n  axis = {}\n  {coordinate}\n  mass = {:e}\n  inertia = {}\n  com = {}\n  size = {}\n",
                    if k.prismatic { "prismatic" } else { "revolute" },
                    v(k.position),
                    v(k.rpy_deg),
                    v(axis),
                    k.body.mass,
                    k.body.inertia_toml(),
                    v(com),
                    v(k.body.size),
                );
            }
        }
        s + "\n[task]\nplanar = false\n"
    }

    /// The scenario, and its text.
    pub fn scenario(&self) -> (Scenario, String) {
        let text = self.toml();
        let sc = Scenario::from_toml(&text, std::path::Path::new("<random>"), &[])
            .unwrap_or_else(|e| panic!("generated scenario invalid: {e}\n{text}"));
        (sc, text)
    }
}

/// Systems whose robots are chains of exactly `chains[r]` links.
pub fn random_system_of(chains: &[usize]) -> impl Strategy<Value = RandomSystem> {
    (
        body(200.0..2000.0, [0.5..2.5, 0.5..2.0, 0.5..2.0]),
        v3(0.1),
        v3(180.0),
        chains.iter().map(|&n| chain(n)).collect::<Vec<_>>(),
    )
        .prop_map(
            |(object, object_com, object_rpy_deg, robots)| RandomSystem {
                object,
                object_com,
                object_rpy_deg,
                robots,
            },
        )
}

/// One value of `strategy`, the same for the same `seed` on every machine (a fixed system for a
/// test that is not a property run).
pub fn draw<S: Strategy>(strategy: S, seed: u64) -> S::Value {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::{RngAlgorithm, TestRng};
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let mut runner = proptest::test_runner::TestRunner::new_with_rng(
        proptest::test_runner::Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    );
    strategy
        .new_tree(&mut runner)
        .expect("a value of the strategy")
        .current()
}

/// The total momentum of `sys` at the kinematics `kin` when the joints move at `qdot` and the
/// object as the object map `map` says (`map * qdot`, Eq. 5), relative to the motion's scale:
/// the larger of `|P| / P_scale` and `|L| / (L_scale + |r_g| P_scale)`, zero but for round-off
/// when the map conserves momentum.
pub fn momentum_residual(
    sys: &freefloat::model::System,
    kin: &freefloat::algorithms::kinematics::Kinematics,
    map: &nalgebra::Matrix6xX<f64>,
    qdot: &DVector<f64>,
) -> f64 {
    use freefloat::algorithms::kinematics::body_twists;
    use freefloat::algorithms::momentum::{momentum_scale, system_com, total_momentum};
    let tw = map * qdot;
    let twists = body_twists(
        sys,
        kin,
        &freefloat::state::Twist::from_slice(tw.as_slice()),
        qdot,
    );
    let m = total_momentum(sys, kin, &twists);
    let (sl, sa) = momentum_scale(sys, kin, &twists);
    let rg = system_com(sys, kin).norm();
    (m.linear.norm() / sl).max(m.angular.norm() / (sa + rg * sl))
}

/// The largest change of the total momentum across the rate steps `steps` of `plant` (its
/// kinematic drive), each relative to the larger of the motion's scales before and after the
/// step, linear and angular apart (the configuration is the same on both sides, so the
/// momentum about the origin compares directly). The momentum and its scale are the model's
/// sums over the engine's body twists (`body_twists`). After each step the held rates must be
/// the command bit for bit, and the plant then advances `samples` samples of `period` s.
/// Prints each step's figures under `label`.
pub fn worst_momentum_jump<P: freefloat::plant::Plant>(
    sys: &freefloat::model::System,
    plant: &mut P,
    body_twists: impl Fn(&P) -> Vec<freefloat::state::Twist>,
    steps: &[DVector<f64>],
    samples: usize,
    period: f64,
    label: &str,
) -> f64 {
    use freefloat::algorithms::kinematics::Kinematics;
    use freefloat::algorithms::momentum::momentum_scale;
    let scale = |p: &P| {
        let kin = Kinematics::of(sys, &p.readings().state);
        momentum_scale(sys, &kin, &body_twists(p))
    };
    let mut worst: f64 = 0.0;
    for (i, qdot) in steps.iter().enumerate() {
        let (before, s0) = (plant.readings().momentum, scale(plant));
        plant.apply(qdot).unwrap();
        let (r, s1) = (plant.readings(), scale(plant));
        let dp = (r.momentum.linear - before.linear).norm() / s0.0.max(s1.0);
        let dl = (r.momentum.angular - before.angular).norm() / s0.1.max(s1.1);
        println!("{label} step {i}: |dP| {dp:.2e}, |dL| {dl:.2e} of the motion's scale");
        worst = worst.max(dp).max(dl);
        assert_eq!(
            r.joint_rates.as_slice(),
            qdot.as_slice(),
            "the held rates are the command, bit for bit"
        );
        for _ in 0..samples {
            plant.advance(period).unwrap();
        }
    }
    worst
}

/// The engine's mass-matrix J* figure (`model_jacobian_error`) sees a wrong model: the engine
/// built by `build` from `sc`'s System with one change (robot1/link2 1% heavier, or
/// robot1/body's inertia tensor turned 10 degrees about z), against the GJM of the true
/// System, at the initial pose and at a second pose 0.3 rad away on every joint, must be above
/// 1e-5: seven orders above the figure's round-off bound (1e-12). For `spatial`.
pub fn model_jacobian_sees_a_wrong_model(
    sc: &Scenario,
    build: impl Fn(
        &freefloat::model::System,
        &freefloat::state::State,
    ) -> Box<dyn freefloat::plant::Plant>,
) {
    use freefloat::algorithms::gjm::GjmWorkspace;
    use freefloat::algorithms::kinematics::Kinematics;
    use freefloat::analysis::metrics::model_jacobian_error;
    let sys = &sc.system;
    let mut moved = sc.initial.clone();
    for j in 0..sys.dof() {
        moved.q[j] += 0.3 * if j % 2 == 0 { 1.0 } else { -0.7 };
    }
    let link = sys
        .body_index("robot1/link2")
        .expect("spatial has robot1/link2");
    let mut heavier = sys.clone();
    heavier.bodies[link].mass *= 1.01;
    let big = sys
        .body_index("robot1/body")
        .expect("spatial has robot1/body");
    let r = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 10f64.to_radians());
    let mut turned = sys.clone();
    turned.bodies[big].inertia = r * sys.bodies[big].inertia * r.transpose();
    let mut ws = GjmWorkspace::new(sys);
    let mut jstar = nalgebra::Matrix6xX::zeros(sys.dof());
    for (what, engine_sys) in [
        ("robot1/link2 1% heavier", &heavier),
        ("robot1/body inertia turned 10 deg", &turned),
    ] {
        for state in [&sc.initial, &moved] {
            let plant = build(engine_sys, state);
            let map = plant
                .model_object_map()
                .expect("an engine with a mass matrix")
                .expect("its object map");
            let kin = Kinematics::of(sys, &plant.state());
            let e = model_jacobian_error(
                sys,
                &kin,
                &sc.control.task,
                sc.control.space.rows(),
                &map,
                &mut ws,
                &mut jstar,
            );
            println!("{}: {what}: {e:.3e}", plant.name());
            assert!(e > 1e-5, "{what}: the figure missed a wrong model: {e:.3e}");
        }
    }
}
