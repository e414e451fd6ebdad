//! MCAP logs: what is written reads back exactly, a failed run leaves nothing behind, and the
//! same run gives the same bytes.
//!
//! Set `FREEFLOAT_KEEP_LOG=/some/file.mcap` to keep a copy of the round-trip log (for the
//! Python check `validation/read_mcap.py` and the viewer layout).

use crate::support::{self, preset};
use foxglove::messages::{FrameTransforms, SceneUpdate};
use freefloat::analysis::{analyze_job, FigureId, PlantAnalysis, Stats};
use freefloat::model::Shape;
use freefloat::output::mcap::{
    self as log, source_metrics, CompareMetrics, LogMeta, McapLog, Message, METRICS_SCHEMA,
    METRICS_TOPIC, REPORT_ATTACHMENT, SCENARIO_ATTACHMENT, STATE_SCHEMA,
};
use freefloat::output::report::{settings_json, Report};
use freefloat::plant::registry;
use freefloat::run::{run_job, Job, Mode, Trajectory};
use freefloat::scenario::Scenario;
use nalgebra::Vector3;
use prost::Message as _;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    support::scratch("logs", name)
}

/// A 50-sample run (0.5 s at T = 10 ms) with a cheap engine.
fn short() -> Scenario {
    preset(
        "ro",
        &["task.duration=0.5", "task.hold=0.0", "engine.substeps=4"],
    )
}

/// The phase of a plot channel of the two-source logs here (`None` for a full-rate channel).
fn plot_phase(topic: &str) -> Option<usize> {
    match topic {
        "/analytic/state/plot" => Some(0),
        "/multibody/state/plot" | log::METRICS_PLOT_TOPIC => Some(log::PLOT_STRIDE / 2),
        _ => None,
    }
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("read scratch folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn meta(sc: &Scenario) -> LogMeta {
    support::log_meta(sc, Default::default())
}

/// The analytic plant and the multibody, closed loop, analysed.
fn job(sc: &Scenario) -> (Job, Vec<PlantAnalysis>) {
    let job = run_job(
        sc,
        &[&freefloat::plant::rapier::MULTIBODY],
        Mode::ClosedLoop,
        |_, _| Ok(()),
    )
    .unwrap();
    let analyses = analyze_job(sc, &job);
    (job, analyses)
}

fn report_json(sc: &Scenario, job: &Job, analyses: &[PlantAnalysis]) -> String {
    Report::of(sc, job, analyses).to_json().to_string()
}

/// Runs analytic + multibody closed loop and logs samples `0..stop_at` (every sample when
/// `None`), returning the trajectories and the unfinished log.
fn logged_run(
    sc: &Scenario,
    path: &Path,
    stop_at: Option<usize>,
) -> (Job, Vec<PlantAnalysis>, McapLog) {
    let (job, analyses) = job(sc);
    let sources: Vec<_> = job.trajectories.iter().map(|t| t.plant).collect();
    let mut log = McapLog::create(path, &sc.system, &sources, &meta(sc)).expect("log created");
    let n = stop_at.unwrap_or(job.trajectories[0].samples.len());
    for k in 0..n {
        let samples: Vec<_> = job.trajectories.iter().map(|t| &t.samples[k]).collect();
        let metrics = vec![source_metrics(
            &freefloat::plant::rapier::MULTIBODY,
            &analyses[1],
            k,
        )];
        log.log_step(k, samples[0].t, &samples, &metrics)
            .expect("sample logged");
    }
    (job, analyses, log)
}

fn t_ns(k: usize, period: f64) -> u64 {
    (k as f64 * period * 1e9).round() as u64
}

#[test]
fn round_trip_reads_back_exactly() {
    let sc = short();
    let dir = scratch("roundtrip");
    let path = dir.join("run.mcap");
    let (job, analyses, log) = logged_run(&sc, &path, None);
    let trajs: &[Trajectory] = &job.trajectories;
    let report = report_json(&sc, &job, &analyses);
    let written = log.finish(&report).expect("log finishes");
    assert_eq!(written, path);
    assert_eq!(
        entries(&dir),
        vec!["run.mcap".to_string()],
        "only the log remains"
    );
    if let Ok(keep) = std::env::var("FREEFLOAT_KEEP_LOG") {
        std::fs::copy(&path, &keep).expect("keep a copy of the log");
    }

    let n = trajs[0].samples.len();
    let period = sc.control.period;
    println!("{n} samples, T = {period} s");
    assert_eq!(n, sc.samples() + 1);

    let buf = std::fs::read(&path).expect("read log");
    let summary = mcap::Summary::read(&buf)
        .expect("summary readable")
        .expect("complete file has a summary");
    let stats = summary.stats.as_ref().expect("statistics");
    let expected: BTreeMap<&str, &str> = [
        (log::DISPLAY_TOPIC, "foxglove.FrameTransforms"),
        ("/analytic/tf", "foxglove.FrameTransforms"),
        ("/analytic/scene", "foxglove.SceneUpdate"),
        ("/analytic/state", STATE_SCHEMA),
        ("/multibody/tf", "foxglove.FrameTransforms"),
        ("/multibody/scene", "foxglove.SceneUpdate"),
        ("/multibody/state", STATE_SCHEMA),
        (METRICS_TOPIC, METRICS_SCHEMA),
        ("/analytic/state/plot", STATE_SCHEMA),
        ("/multibody/state/plot", STATE_SCHEMA),
        (log::METRICS_PLOT_TOPIC, METRICS_SCHEMA),
    ]
    .into_iter()
    .collect();
    let mut found = std::collections::BTreeSet::new();
    for c in summary.channels.values() {
        let schema = c.schema.as_ref().expect("every channel has a schema");
        let want = expected
            .get(c.topic.as_str())
            .unwrap_or_else(|| panic!("unexpected topic {}", c.topic));
        assert_eq!(schema.name, *want, "schema of {}", c.topic);
        assert_eq!(
            schema.encoding, "protobuf",
            "schema encoding of {}",
            c.topic
        );
        assert_eq!(
            c.message_encoding, "protobuf",
            "message encoding of {}",
            c.topic
        );
        let count = stats.channel_message_counts[&c.id];
        println!("  {:<18} {:<32} {count} messages", c.topic, schema.name);
        // The plot channels: every PLOT_STRIDE-th sample, from their source's phase (the
        // analytic 0, the multibody, and the comparison with it, PLOT_STRIDE / 2).
        let phase = plot_phase(&c.topic);
        match phase {
            Some(p) => assert_eq!(
                count as usize,
                (p..n).step_by(log::PLOT_STRIDE).count(),
                "every {}th sample on {}",
                log::PLOT_STRIDE,
                c.topic
            ),
            None => assert_eq!(count as usize, n, "one message per sample on {}", c.topic),
        }
        found.insert(c.topic.clone());
    }
    assert_eq!(found.len(), expected.len(), "all channels present");

    // Every message: log time = k T in ns, strictly increasing per topic; poses exact.
    let mut per_topic: BTreeMap<String, usize> = BTreeMap::new();
    let mut worst_pose: f64 = 0.0;
    let mut worst_scene: f64 = 0.0;
    for m in mcap::MessageStream::new(&buf).expect("message stream") {
        let m = m.expect("message");
        let k = per_topic.entry(m.channel.topic.clone()).or_default();
        if let Some(p) = plot_phase(&m.channel.topic) {
            assert_eq!(
                m.log_time,
                t_ns(p + *k * log::PLOT_STRIDE, period),
                "log time of {} #{k}",
                m.channel.topic
            );
            *k += 1;
            continue;
        }
        assert_eq!(
            m.log_time,
            t_ns(*k, period),
            "log time of {} #{k}",
            m.channel.topic
        );
        assert_eq!(m.publish_time, m.log_time);
        let source = match m.channel.topic.as_str() {
            "/analytic/state" | "/analytic/tf" => Some(0),
            "/multibody/state" | "/multibody/tf" => Some(1),
            _ => None,
        };
        if m.channel.topic == "/analytic/scene" {
            let su = SceneUpdate::decode(&m.data[..]).expect("scene decodes");
            let s = &trajs[0].samples[*k];
            let obj = &sc.system.bodies[0];
            let Shape::Box { size } = obj.visuals[0].shape else {
                panic!("the object is a box")
            };
            let center = obj.visuals[0].pose.translation.vector;
            let ids: Vec<&str> = su.entities.iter().map(|e| e.id.as_str()).collect();
            assert_eq!(ids, ["analytic", "desired"]);
            // The reference is drawn at its true pose: its display frame is `world` unshifted.
            for e in &su.entities {
                assert_eq!(e.frame_id, "display/analytic");
            }
            let cube = &su.entities[0].cubes[0];
            let want = s.state.root * nalgebra::Point3::from(center);
            let ghost = &su.entities[1].cubes[0];
            let want_ghost = s.desired.position + s.desired.attitude * (center - obj.com);
            for (c, w) in [(cube, want.coords), (ghost, want_ghost)] {
                let p = c.pose.unwrap().position.unwrap();
                worst_scene = worst_scene.max((Vector3::new(p.x, p.y, p.z) - w).amax());
            }
            let sz = cube.size.unwrap();
            assert_eq!([sz.x, sz.y, sz.z], [size.x, size.y, size.z]);
            // The ghost is a shell a little larger than the object (so the two do not
            // z-fight), outlined along its twelve edges.
            let g = ghost.size.unwrap();
            let grow = [g.x - size.x, g.y - size.y, g.z - size.z];
            assert!(
                grow.iter().all(|d| *d > 0.0 && *d < 0.05 * size.max()),
                "{grow:?}"
            );
            let edges = &su.entities[1].lines[0];
            assert_eq!(edges.points.len(), 24, "twelve edges");
            assert_eq!(edges.pose, ghost.pose);
            let q = ghost.pose.unwrap().orientation.unwrap();
            let qd = &s.desired.attitude.coords;
            worst_scene = worst_scene.max(
                (q.x - qd[0])
                    .abs()
                    .max((q.y - qd[1]).abs())
                    .max((q.z - qd[2]).abs())
                    .max((q.w - qd[3]).abs()),
            );
        }
        if let Some(i) = source {
            let s = &trajs[i].samples[*k];
            let (p, q) = if m.channel.topic.ends_with("/state") {
                let st = log::decode_state(&m.data).expect("state decodes");
                assert_eq!(st.t, s.t);
                assert_eq!(st.joint_angles.as_slice(), s.state.q.as_slice());
                assert_eq!(st.tracking_error.as_slice(), s.error.as_slice());
                (st.object_position, st.object_orientation)
            } else {
                let ft = FrameTransforms::decode(&m.data[..]).expect("tf decodes");
                assert_eq!(ft.transforms.len(), sc.system.bodies.len());
                let tf = &ft.transforms[0];
                assert_eq!(tf.parent_frame_id, "world");
                assert_eq!(
                    tf.child_frame_id,
                    format!("{}/{}", trajs[i].name(), sc.system.bodies[0].name)
                );
                assert_eq!(tf.timestamp.expect("stamped").total_nanos(), m.log_time);
                let (t, r) = (tf.translation.unwrap(), tf.rotation.unwrap());
                ([t.x, t.y, t.z], [r.x, r.y, r.z, r.w])
            };
            let root = &s.state.root;
            let c = &root.rotation.coords;
            let want = [
                root.translation.x,
                root.translation.y,
                root.translation.z,
                c[0],
                c[1],
                c[2],
                c[3],
            ];
            for (a, b) in p.iter().chain(&q).zip(&want) {
                worst_pose = worst_pose.max((a - b).abs());
            }
        }
        *k += 1;
    }
    println!("largest decoded-vs-trajectory pose difference {worst_pose:e} (bound 1e-12)");
    assert!(worst_pose <= 1e-12);
    // The ghost is composed through the actual task frame and back: a few roundings.
    println!(
        "largest scene box (body, desired ghost) pose difference {worst_scene:e} (bound 1e-12)"
    );
    assert!(worst_scene <= 1e-12);
    assert!(per_topic
        .iter()
        .all(|(topic, &c)| plot_phase(topic).is_some() || c == n));

    // Metadata and attachments.
    assert_eq!(summary.metadata_indexes.len(), 1);
    let md = mcap::read::metadata(&buf, &summary.metadata_indexes[0]).expect("metadata");
    assert_eq!(md.name, "freefloat");
    assert_eq!(md.metadata["scenario"], sc.name);
    assert_eq!(md.metadata["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(md.metadata["git_revision"], "test-revision");
    assert_eq!(md.metadata["sources"], "analytic,multibody");
    let settings: serde_json::Value =
        serde_json::from_str(&md.metadata["settings"]).expect("settings are JSON");
    assert_eq!(settings, settings_json(&sc));
    let mut attachments = BTreeMap::new();
    for ai in &summary.attachment_indexes {
        let a = mcap::read::attachment(&buf, ai).expect("attachment");
        attachments.insert(a.name.clone(), (a.media_type.clone(), a.data.to_vec()));
    }
    assert_eq!(attachments.len(), 2);
    let (mt, toml) = &attachments[SCENARIO_ATTACHMENT];
    assert_eq!(
        (mt.as_str(), toml.as_slice()),
        ("application/toml", sc.source.as_bytes())
    );
    let (mt, json) = &attachments[REPORT_ATTACHMENT];
    assert_eq!(
        (mt.as_str(), json.as_slice()),
        ("application/json", report.as_bytes())
    );

    // inspect and dump_csv on the same file.
    let ins = log::inspect(&path).expect("inspect");
    println!("{ins}");
    assert!(ins.has_summary);
    assert_eq!(
        ins.channels.len(),
        11,
        "8 full-rate channels and 3 plot channels"
    );
    assert!(ins
        .channels
        .iter()
        .all(|c| plot_phase(&c.topic).is_some() || c.message_count as usize == n));
    let (t0, t1) = ins.time_span.expect("messages");
    assert_eq!((t0, t1), (0.0, t_ns(n - 1, period) as f64 * 1e-9));
    assert_eq!(
        ins.attachments
            .iter()
            .map(|a| a.name.as_str())
            .collect::<Vec<_>>(),
        vec![SCENARIO_ATTACHMENT, REPORT_ATTACHMENT]
    );
    assert!(ins
        .headlines
        .iter()
        .any(|h| h.plant == "multibody" && h.figure == FigureId::RelativeAngularMomentumDrift));
    let mut csv = Vec::new();
    let dump = log::dump_csv(&path, "/multibody/state", &mut csv).expect("csv");
    assert_eq!(dump.rows, n);
    assert_eq!(dump.truncation, None, "a complete file");
    assert_eq!(ins.truncation, None, "a complete file");
    let csv = String::from_utf8(csv).expect("utf-8");
    let mut lines = csv.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("t,x,y,z,qx,qy,qz,qw,q0,"), "{header}");
    assert!(
        header.ends_with(",sigma_min,attitude_error_deg"),
        "{header}"
    );
    let cols = header.split(',').count();
    assert!(lines.all(|l| l.split(',').count() == cols));
    assert_eq!(csv.lines().count(), n + 1);
    let err = log::dump_csv(&path, "/multibody/tf", &mut Vec::new())
        .expect_err("tf is not a state topic")
        .to_string();
    println!("non-state topic: {err}");
    assert!(err.contains("/multibody/tf") && err.contains("foxglove.FrameTransforms"));
    let err = log::dump_csv(&path, "/nope/state", &mut Vec::new())
        .expect_err("absent topic")
        .to_string();
    assert!(
        err.contains("/nope/state") && err.contains("/analytic/state"),
        "{err}"
    );

    std::fs::remove_dir_all(&dir).ok();
}

/// The writer stages nothing itself (the run's output set gives it a path in its staging folder
/// and renames the set): it writes the path it is given, removes it when dropped unfinished, and
/// never writes through or over what is already there.
#[test]
fn failed_log_leaves_nothing_behind() {
    let sc = short();

    // The writer stops mid-way (an interrupt, a failure elsewhere); the caller drops the log.
    let dir = scratch("failed");
    let path = dir.join("run.mcap");
    let (_, _, log) = logged_run(&sc, &path, Some(20));
    assert_eq!(log.path(), path);
    assert_eq!(
        entries(&dir),
        vec!["run.mcap".to_string()],
        "the log is written in place, with no temporary file of its own"
    );
    drop(log);
    assert_eq!(entries(&dir), Vec::<String>::new(), "no log left");

    // A complete log that is never finished (e.g. the report failed).
    let (_, _, log) = logged_run(&sc, &path, None);
    drop(log);
    assert_eq!(entries(&dir), Vec::<String>::new(), "no log left");

    // Something is already at the path (a folder, a file, a symlink to a file): the log is
    // refused at its start, naming the path, and what was there is untouched.
    std::fs::create_dir_all(path.join("occupied")).unwrap();
    let err = McapLog::create(&path, &sc.system, &[registry::reference()], &meta(&sc))
        .expect_err("a folder at the path")
        .to_string();
    println!("log onto a folder: {err}");
    assert!(err.contains(&path.display().to_string()), "{err}");
    assert!(path.join("occupied").is_dir(), "the folder is untouched");
    std::fs::remove_dir_all(&path).unwrap();
    let target = dir.join("target.txt");
    std::fs::write(&target, "keep").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(&target, &path).unwrap();
    #[cfg(not(unix))]
    std::fs::copy(&target, &path).unwrap();
    McapLog::create(&path, &sc.system, &[registry::reference()], &meta(&sc))
        .expect_err("something at the path");
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep");

    std::fs::remove_dir_all(&dir).ok();
}

/// The figures of the report are reductions of the series on `/compare/metrics`: recomputed
/// from a decoded log they are the report's, to the last bit (the log carries the same f64s,
/// and the reductions are the same operations; 1e-15 relative is allowed only as a stated
/// bound).
#[test]
fn compare_metrics_reproduce_the_report_figures() {
    let sc = preset("ror", &["engine.substeps=16"]);
    let dir = scratch("metrics");
    let path = dir.join("ror.mcap");
    let job = run_job(
        &sc,
        &registry::engines().collect::<Vec<_>>(),
        Mode::ClosedLoop,
        |_, _| Ok(()),
    )
    .unwrap();
    let analyses = analyze_job(&sc, &job);
    let report = Report::of(&sc, &job, &analyses);
    let text = report.to_json().to_string();
    log::write_job_log(
        &path,
        &sc.system,
        &job.trajectories,
        &analyses,
        &meta(&sc),
        &text,
        || false,
    )
    .unwrap();
    let buf = std::fs::read(&path).unwrap();
    let mut rows: BTreeMap<String, Vec<log::SourceMetrics>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == METRICS_TOPIC {
            let cm = CompareMetrics::decode(&m.data).unwrap();
            for s in cm.sources {
                rows.entry(s.source.clone()).or_default().push(s);
            }
        }
    }
    assert_eq!(rows.len(), 2, "one series per engine plant");
    let close = |a: f64, b: f64| a == b || (a - b).abs() <= 1e-15 * a.abs().max(b.abs());
    for (plant, series) in &rows {
        let figs = report.plant(plant).unwrap();
        let n = series.len() - 1; // the last sample has no readings
        let finite =
            |f: fn(&log::SourceMetrics) -> f64| -> Vec<f64> { series[..n].iter().map(f).collect() };
        let max = |v: Vec<f64>| v.into_iter().fold(0.0, f64::max);
        let g = Stats::of(&finite(|s| s.gjm_relative_error));
        let last = &series[n];
        let recomputed = [
            (FigureId::GjmPredictionErrorMedian, g.median),
            (FigureId::GjmPredictionErrorP95, g.p95),
            (FigureId::GjmPredictionErrorMax, g.max),
            (
                FigureId::MotorTrackingMedian,
                Stats::of(&finite(|s| s.motor_tracking)).median,
            ),
            (
                FigureId::MotorTrackingMax,
                max(finite(|s| s.motor_tracking)),
            ),
            (
                FigureId::MaxLinearMomentum,
                max(finite(|s| s.linear_momentum)),
            ),
            (
                FigureId::MaxAngularMomentum,
                max(finite(|s| s.angular_momentum)),
            ),
            (
                FigureId::RelativeLinearMomentumDrift,
                max(finite(|s| s.linear_momentum)) / max(finite(|s| s.linear_momentum_scale)),
            ),
            (
                FigureId::RelativeAngularMomentumDrift,
                max(finite(|s| s.angular_momentum)) / max(finite(|s| s.angular_momentum_scale)),
            ),
            (FigureId::FinalDivergencePosition, last.position_divergence),
            (
                FigureId::FinalDivergenceAttitude,
                last.attitude_divergence_deg,
            ),
            (
                FigureId::MaxDivergencePosition,
                series
                    .iter()
                    .map(|s| s.position_divergence)
                    .fold(0.0, f64::max),
            ),
            (
                FigureId::MaxDivergenceAttitude,
                series
                    .iter()
                    .map(|s| s.attitude_divergence_deg)
                    .fold(0.0, f64::max),
            ),
        ];
        for (id, value) in recomputed {
            let want = figs.value(id);
            println!(
                "{plant:<10} {:<34} log {value:.6e}  report {want:.6e}",
                id.name()
            );
            assert!(
                close(value, want),
                "{plant} {}: from the log {value:e}, in the report {want:e}",
                id.name()
            );
        }
        assert!(
            last.gjm_relative_error.is_nan(),
            "no readings at the last sample"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn same_run_same_payloads() {
    let sc = short();
    let dir = scratch("determinism");
    let mut payloads = Vec::new();
    for name in ["a.mcap", "b.mcap"] {
        let path = dir.join(name);
        let (job, analyses, log) = logged_run(&sc, &path, None);
        log.finish(&report_json(&sc, &job, &analyses))
            .expect("finish");
        let buf = std::fs::read(&path).unwrap();
        let msgs: Vec<(String, u64, Vec<u8>)> = mcap::MessageStream::new(&buf)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (m.channel.topic.clone(), m.log_time, m.data.to_vec())
            })
            .collect();
        payloads.push(msgs);
    }
    println!(
        "{} messages, {} payload bytes per run",
        payloads[0].len(),
        payloads[0].iter().map(|m| m.2.len()).sum::<usize>()
    );
    assert_eq!(payloads[0].len(), payloads[1].len());
    for (i, (a, b)) in payloads[0].iter().zip(&payloads[1]).enumerate() {
        assert!(a == b, "message {i} differs: {} @ {} ns", a.0, a.1);
    }
    std::fs::remove_dir_all(&dir).ok();
}
