//! What a person sees: the viewer layout (keys current Foxglove and Lichtblick read, units in
//! every plot title, the registry's colours, only topics and fields a fresh log has), the log's
//! display frames (a static `world` root in the first message, the engines' copies shifted
//! for display only) and the SVG plots (one generic font family, legend samples drawn like
//! their curves, the palette's colours).

use crate::support::{self, preset};
use foxglove::messages::{FrameTransforms, SceneUpdate};
use freefloat::analysis::analyze_job;
use freefloat::output::mcap as log;
use freefloat::output::palette;
use freefloat::output::plots::{self, plot_names, write_plots};
use freefloat::plant::registry::{self, PLANTS};
use freefloat::run::{run_job, Job, Mode};
use freefloat::scenario::Scenario;
use prost::Message as _;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    support::scratch("viewer", name)
}

const LAYOUT: &str = include_str!("../../validation/foxglove-layout.json");

/// A short R-O-R run on every plant: the log `ror --engine all` writes, in 1.5 s of course.
fn short_ror() -> (Scenario, Job) {
    let sc = preset("ror", &["task.duration=1.0", "task.hold=0.5"]);
    let engines: Vec<_> = registry::engines().collect();
    let job = run_job(&sc, &engines, Mode::ClosedLoop, |_, _| Ok(())).unwrap();
    (sc, job)
}

fn write_log(
    sc: &Scenario,
    job: &Job,
    path: &std::path::Path,
    display: log::DisplayOffsets,
) -> Vec<u8> {
    let analyses = analyze_job(sc, job);
    let meta = support::log_meta(sc, display);
    log::write_job_log(
        path,
        &sc.system,
        &job.trajectories,
        &analyses,
        &meta,
        "{}",
        || false,
    )
    .unwrap();
    std::fs::read(path).unwrap()
}

fn layout() -> Value {
    serde_json::from_str(LAYOUT).expect("the layout is JSON")
}

fn plots_of(layout: &Value) -> Vec<(&String, &serde_json::Map<String, Value>)> {
    layout["configById"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(id, _)| id.starts_with("Plot!"))
        .map(|(id, c)| (id, c.as_object().unwrap()))
        .collect()
}

/// Plot panels carry their title (with the unit in brackets) in the keys current Foxglove
/// (`foxglovePanelTitle`, also Foxglove 1.48) and current Lichtblick (`lichtblickPanelTitle`,
/// since its v1.15) read; never the legacy `title`; their legends sit beside the chart
/// without the unrounded values; each plant's series has the registry's colour.
#[test]
fn layout_uses_current_keys_units_and_the_registry_palette() {
    let layout = layout();
    let plots = plots_of(&layout);
    assert!(plots.len() >= 5, "{} plot panels", plots.len());
    let colours: BTreeMap<&str, String> = PLANTS
        .iter()
        .map(|k| (k.name, palette::color(k).hex()))
        .collect();
    for (id, c) in &plots {
        assert!(!c.contains_key("title"), "{id}: legacy key 'title'");
        let t = c["foxglovePanelTitle"]
            .as_str()
            .expect("foxglovePanelTitle");
        assert_eq!(
            c["lichtblickPanelTitle"].as_str(),
            Some(t),
            "{id}: both titles"
        );
        let unit = t
            .rsplit_once('[')
            .and_then(|(_, u)| u.strip_suffix(']'))
            .unwrap_or_else(|| panic!("{id}: no [unit] at the end of '{t}'"));
        assert!(!unit.is_empty(), "{id}: empty unit");
        // Lichtblick (>= 1.28) and current Foxglove draw yAxisLabel as the axis title; 1.48
        // ignores it. It must say the title's unit.
        if let Some(y) = c.get("yAxisLabel") {
            assert_eq!(y.as_str(), Some(unit), "{id}: yAxisLabel");
        }
        assert_eq!(c["showPlotValuesInLegend"], false, "{id}: unrounded values");
        assert_ne!(
            c["legendDisplay"], "floating",
            "{id}: legend over the curves"
        );
        println!("{id}: '{t}'");
        for p in c["paths"].as_array().unwrap() {
            let label = p["label"].as_str().unwrap();
            let want = colours
                .get(label)
                .unwrap_or_else(|| panic!("{id}: series '{label}' is no plant"));
            assert_eq!(p["color"].as_str(), Some(want.as_str()), "{id}: {label}");
            assert_eq!(p["enabled"], true);
        }
    }
    // The momentum plot is one quantity: |L| about the CoM, from /compare/metrics only.
    let (_, m) = plots
        .iter()
        .find(|(id, _)| id.contains("momentum"))
        .expect("a momentum plot");
    for p in m["paths"].as_array().unwrap() {
        assert!(p["value"]
            .as_str()
            .unwrap()
            .starts_with("/compare/metrics."));
    }
    // The scene: no lines from world to every frame, no frame labels.
    let three = &layout["configById"]["3D!freefloat"];
    assert_eq!(three["transforms"]["frame:world"]["visible"], false);
    assert_eq!(three["scene"]["transforms"]["visible"], false);
    assert_eq!(three["scene"]["transforms"]["showLabel"], false);
    for k in PLANTS {
        assert_eq!(
            three["topics"][format!("/{}/scene", k.name)]["visible"],
            true
        );
    }
}

/// Every topic, field, frame and source the layout names is in a fresh log of
/// `ror --engine all` (the reference's `/analytic/meshes`, the one copy of a log's meshes, only
/// exists for robots with mesh visuals).
#[test]
fn layout_references_only_what_a_fresh_log_has() {
    let (sc, job) = short_ror();
    let dir = scratch("layout");
    let buf = write_log(&sc, &job, &dir.join("ror.mcap"), Default::default());
    let summary = mcap::Summary::read(&buf).unwrap().unwrap();
    let mut schemas: BTreeMap<String, String> = BTreeMap::new();
    for c in summary.channels.values() {
        let s = c.schema.as_ref().unwrap();
        schemas.insert(
            c.topic.clone(),
            String::from_utf8_lossy(&s.data).into_owned(),
        );
    }
    let layout = layout();
    let sources: BTreeSet<&str> = PLANTS.iter().map(|k| k.name).collect();
    for (id, c) in plots_of(&layout) {
        for p in c["paths"].as_array().unwrap() {
            let v = p["value"].as_str().unwrap();
            let (topic, path) = v.split_once('.').unwrap();
            let schema = schemas
                .get(topic)
                .unwrap_or_else(|| panic!("{id}: topic {topic} not in the log"));
            // Every field named along the path is in the channel's schema (the descriptor
            // set holds the field names); filters name a source of the run.
            for part in path.split('.') {
                let field = part.split(['[', '{']).next().unwrap();
                if !field.is_empty() && !field.starts_with('@') {
                    assert!(schema.contains(field), "{id}: no field {field} in {topic}");
                }
                if let Some((_, f)) = part.split_once("{source==\"") {
                    let name = f.split('"').next().unwrap();
                    assert!(sources.contains(name), "{id}: unknown source {name}");
                }
            }
            if let Some(m) = path.rsplit_once(".@").map(|(_, m)| m) {
                assert!(["rad2deg", "log10"].contains(&m), "{id}: modifier {m}");
            }
        }
    }
    let three = &layout["configById"]["3D!freefloat"];
    for topic in three["topics"].as_object().unwrap().keys() {
        if let Some(source) = topic
            .strip_prefix('/')
            .and_then(|t| t.strip_suffix("/meshes"))
        {
            assert_eq!(
                source,
                freefloat::plant::analytic::ANALYTIC.name,
                "{topic}: meshes are logged once, on the reference's scene"
            );
        } else {
            assert!(
                schemas.contains_key(topic),
                "3D: topic {topic} not in the log"
            );
        }
    }
    // The frames the layout names (followed, hidden) are those of /display/tf.
    let first = mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.topic == log::DISPLAY_TOPIC)
        .unwrap();
    let ft = FrameTransforms::decode(&first.data[..]).unwrap();
    let mut frames: BTreeSet<String> = ft
        .transforms
        .iter()
        .map(|t| t.child_frame_id.clone())
        .collect();
    frames.insert("world".into());
    assert_eq!(three["followTf"].as_str(), Some(log::VIEW_FRAME));
    for key in three["transforms"].as_object().unwrap().keys() {
        let f = key.strip_prefix("frame:").unwrap();
        assert!(frames.contains(f), "3D: frame {f} not in the log");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The display frames are the log's first message and constant: `world` -> `display/<source>`
/// (the reference unshifted, each engine at its own height) and `display/view`. They move only
/// the scene: the entity poses in them, `/<source>/tf` and `/<source>/state` are the true ones.
#[test]
fn display_frames_come_first_and_shift_only_the_scene() {
    let (sc, job) = short_ror();
    let dir = scratch("display");
    let buf = write_log(&sc, &job, &dir.join("ror.mcap"), Default::default());
    let mut first = None;
    let mut offsets: Option<BTreeMap<String, [f64; 3]>> = None;
    let mut checked = 0;
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        first.get_or_insert((m.channel.topic.clone(), m.log_time));
        match m.channel.topic.as_str() {
            log::DISPLAY_TOPIC => {
                let ft = FrameTransforms::decode(&m.data[..]).unwrap();
                let now: BTreeMap<String, [f64; 3]> = ft
                    .transforms
                    .iter()
                    .map(|t| {
                        assert_eq!(t.parent_frame_id, "world");
                        let v = t.translation.unwrap();
                        (t.child_frame_id.clone(), [v.x, v.y, v.z])
                    })
                    .collect();
                if let Some(o) = &offsets {
                    assert_eq!(o, &now, "the display frames are static");
                }
                offsets = Some(now);
            }
            "/multibody/scene" if checked == 0 => {
                // The body entity's poses are the true ones, in display/multibody, and the
                // entity says how far that frame is shifted.
                let su = SceneUpdate::decode(&m.data[..]).unwrap();
                let e = &su.entities[0];
                assert_eq!(e.frame_id, log::display_frame("multibody"));
                let md: BTreeMap<&str, &str> = e
                    .metadata
                    .iter()
                    .map(|kv| (kv.key.as_str(), kv.value.as_str()))
                    .collect();
                let o = &offsets.as_ref().unwrap()["display/multibody"];
                assert_eq!(
                    md["display_offset_m"],
                    format!("{} {} {}", o[0], o[1], o[2])
                );
                assert!(md["note"].contains("/multibody/tf"), "{}", md["note"]);
                assert!(e.texts[0].text.contains("above"), "{}", e.texts[0].text);
                let s0 = &job.trajectories[1].samples[0];
                let obj = &sc.system.bodies[0];
                let want =
                    s0.state.root * nalgebra::Point3::from(obj.visuals[0].pose.translation.vector);
                let p = e.cubes[0].pose.unwrap().position.unwrap();
                let d = (nalgebra::Vector3::new(p.x, p.y, p.z) - want.coords).amax();
                println!("multibody object box vs its true pose: {d:e} m (bound 1e-12)");
                assert!(d <= 1e-12);
                checked += 1;
            }
            "/multibody/tf" if checked == 1 => {
                let ft = FrameTransforms::decode(&m.data[..]).unwrap();
                let t = ft.transforms[0].translation.unwrap();
                let root = &job.trajectories[1].samples[0].state.root.translation;
                assert_eq!([t.x, t.y, t.z], [root.x, root.y, root.z], "tf is unshifted");
                checked += 1;
            }
            _ => {}
        }
    }
    assert_eq!(checked, 2);
    assert_eq!(
        first,
        Some((log::DISPLAY_TOPIC.to_string(), 0)),
        "first message"
    );
    let o = offsets.unwrap();
    println!("display offsets {o:?}");
    assert_eq!(
        o["display/analytic"], [0.0; 3],
        "the reference at its true pose"
    );
    let (mb, im) = (o["display/multibody"], o["display/impulse"]);
    assert!(
        mb[2] > 1.0 && im[2] < -1.0,
        "engines above and below: {mb:?} {im:?}"
    );
    assert!(o.contains_key(log::VIEW_FRAME));
    std::fs::remove_dir_all(&dir).ok();
}

/// `run --overlay`: every copy at its true pose (all display frames at the origin), and the
/// log otherwise the stacked one: the same channels and the same bytes on every channel but
/// the scenes and the display frames.
#[test]
fn overlay_draws_every_copy_at_its_true_pose_and_changes_nothing_else() {
    let (sc, job) = short_ror();
    let dir = scratch("overlay");
    let stacked = write_log(&sc, &job, &dir.join("s.mcap"), log::DisplayOffsets::Stacked);
    let overlay = write_log(&sc, &job, &dir.join("o.mcap"), log::DisplayOffsets::Overlay);
    let by_topic = |buf: &[u8]| {
        let mut m: BTreeMap<String, Vec<Vec<u8>>> = BTreeMap::new();
        for msg in mcap::MessageStream::new(buf).unwrap() {
            let msg = msg.unwrap();
            m.entry(msg.channel.topic.clone())
                .or_default()
                .push(msg.data.to_vec());
        }
        m
    };
    let (s, o) = (by_topic(&stacked), by_topic(&overlay));
    assert_eq!(
        s.keys().collect::<Vec<_>>(),
        o.keys().collect::<Vec<_>>(),
        "the same channels"
    );
    for (topic, msgs) in &o {
        if topic == log::DISPLAY_TOPIC {
            for m in msgs {
                for t in FrameTransforms::decode(&m[..]).unwrap().transforms {
                    if t.child_frame_id == log::VIEW_FRAME {
                        continue;
                    }
                    let v = t.translation.unwrap_or_default();
                    assert_eq!([v.x, v.y, v.z], [0.0; 3], "{}", t.child_frame_id);
                }
            }
        } else if topic.ends_with("/scene") {
            let su = SceneUpdate::decode(&msgs[0][..]).unwrap();
            let md: BTreeMap<&str, &str> = su.entities[0]
                .metadata
                .iter()
                .map(|kv| (kv.key.as_str(), kv.value.as_str()))
                .collect();
            assert_eq!(md["display_offset_m"], "0 0 0", "{topic}");
        } else {
            assert!(
                &s[topic] == msgs,
                "{topic} differs between the display modes"
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// One `<polyline>` of an SVG: stroke, width, opacity, points.
struct Poly {
    style: (String, String, String),
    points: Vec<(f64, f64)>,
}

fn polylines(svg: &str) -> Vec<Poly> {
    let attr = |el: &str, name: &str| -> String {
        let key = format!(" {name}=\"");
        el.split_once(&key)
            .map(|(_, r)| r.split('"').next().unwrap().to_string())
            .unwrap_or_default()
    };
    svg.split("<polyline")
        .skip(1)
        .map(|el| {
            let el = el.split("/>").next().unwrap();
            let points = attr(el, "points")
                .split_whitespace()
                .map(|p| {
                    let (x, y) = p.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect();
            Poly {
                style: (
                    attr(el, "stroke"),
                    attr(el, "stroke-width"),
                    attr(el, "opacity"),
                ),
                points,
            }
        })
        .collect()
}

/// The SVG plots name one generic font family (plotters writes `<text>` and can neither embed
/// nor outline a font), use only the palette's colours, and draw each legend sample with the
/// stroke, width, opacity and dash of a curve of the plot.
#[test]
fn svg_plots_use_generic_text_the_palette_and_legends_like_their_curves() {
    let (sc, job) = short_ror();
    let dir = scratch("svg");
    let paths = plot_names(&sc.name).map(|f| dir.join(f));
    write_plots(&paths, &sc.name, sc.control.space, &job.trajectories).unwrap();
    let mut allowed: BTreeSet<String> = PLANTS
        .iter()
        .map(|k| palette::color(k).hex().to_uppercase())
        .collect();
    allowed.insert(palette::DESIRED.hex().to_uppercase());
    for path in &paths {
        let svg = std::fs::read_to_string(path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy();
        let families: BTreeSet<&str> = svg
            .split("font-family=\"")
            .skip(1)
            .map(|r| r.split('"').next().unwrap())
            .collect();
        assert_eq!(families, BTreeSet::from([plots::FONT_FAMILY]), "{name}");
        let polys = polylines(&svg);
        // The legend is right of the charts: every polyline there is a legend sample.
        let width: f64 = svg
            .split_once("width=\"")
            .and_then(|(_, r)| r.split('"').next())
            .unwrap()
            .parse()
            .unwrap();
        let legend_x = width - 210.0;
        let (legend, curves): (Vec<&Poly>, Vec<&Poly>) = polys
            .iter()
            .filter(|p| !p.points.is_empty() && p.style.0 != "#000000")
            .partition(|p| p.points.iter().all(|&(x, _)| x >= legend_x));
        // Legend rows: polylines grouped by their height; a dashed sample is several dashes.
        let mut rows: BTreeMap<i64, Vec<&Poly>> = BTreeMap::new();
        for p in &legend {
            rows.entry((p.points[0].1 * 10.0).round() as i64)
                .or_default()
                .push(p);
        }
        assert!(rows.len() >= 3, "{name}: {} legend rows", rows.len());
        for (y, row) in &rows {
            let style = &row[0].style;
            assert!(row.iter().all(|p| &p.style == style), "{name}: row {y}");
            assert!(allowed.contains(&style.0), "{name}: colour {}", style.0);
            let dashed = row.len() > 1;
            // A solid curve is one long polyline; a dashed one, many short dashes.
            let same: Vec<&&Poly> = curves.iter().filter(|c| &c.style == style).collect();
            let solid_curve = same.iter().any(|c| c.points.len() > 20);
            let dashes = same.iter().filter(|c| c.points.len() <= 3).count();
            if dashed {
                assert!(
                    dashes > 10,
                    "{name}: dashed sample {style:?}, {dashes} dashes"
                );
            } else {
                assert!(
                    solid_curve,
                    "{name}: solid sample {style:?} has no solid curve"
                );
            }
        }
        println!("{name}: {} legend rows match their curves", rows.len());
    }
    std::fs::remove_dir_all(&dir).ok();
}
