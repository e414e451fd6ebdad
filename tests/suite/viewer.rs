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
    // The momentum plot is one quantity: the drift of |L| about the CoM relative to the run's
    // momentum scale (the report's figure), from the comparison's plot channel only.
    let (_, m) = plots
        .iter()
        .find(|(id, _)| id.contains("momentum"))
        .expect("a momentum plot");
    for p in m["paths"].as_array().unwrap() {
        let v = p["value"].as_str().unwrap();
        assert!(
            v.starts_with(&format!("{}.", log::METRICS_PLOT_TOPIC)),
            "{v}"
        );
        assert!(v.contains(".angular_momentum_drift."), "{v}");
    }
    // The scene: no lines from world to every frame, no frame labels.
    let three = &layout["configById"]["3D!freefloat"];
    assert_eq!(three["transforms"]["frame:world"]["visible"], false);
    // The camera the log frames itself for (`VIEW_FRAME`) is the layout's.
    let cam = &three["cameraState"];
    assert_eq!(cam["distance"].as_f64(), Some(log::CAMERA_DISTANCE));
    assert_eq!(cam["phi"].as_f64(), Some(log::CAMERA_PHI_DEG));
    assert_eq!(cam["fovy"].as_f64(), Some(log::CAMERA_FOVY_DEG));
    assert_eq!(cam["thetaOffset"].as_f64(), Some(0.0));
    assert_eq!(three["followMode"], "follow-pose");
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

/// The layout keys Foxglove 1.48 and Lichtblick 1.28 both read, by where they sit (`*` any
/// id), and the few each reads alone, with why the layout carries them. Found in the apps'
/// code (Lichtblick's `panels/Plot/utils/config.ts` and `ThreeDeeRender/settings.ts`; the
/// strings of Foxglove 1.48's bundle) and checked in screenshots of both.
const BOTH: &[(&str, &[&str])] = &[
    (
        "",
        &[
            "configById",
            "globalVariables",
            "userNodes",
            "playbackConfig",
            "layout",
        ],
    ),
    ("playbackConfig", &["speed"]),
    (
        "3D",
        &[
            "followTf",
            "followMode",
            "cameraState",
            "scene",
            "transforms",
            "topics",
            "layers",
            "publish",
            "imageMode",
        ],
    ),
    (
        "3D.cameraState",
        &[
            "perspective",
            "distance",
            "phi",
            "thetaOffset",
            "target",
            "targetOffset",
            "targetOrientation",
            "fovy",
            "near",
            "far",
        ],
    ),
    ("3D.scene", &["enableStats", "transforms"]),
    (
        "3D.scene.transforms",
        &[
            "showLabel",
            "axisScale",
            "lineWidth",
            "editable",
            "enablePreloading",
        ],
    ),
    ("3D.transforms.*", &["visible"]),
    ("3D.topics.*", &["visible"]),
    (
        "3D.layers.*",
        &[
            "visible",
            "frameLocked",
            "label",
            "instanceId",
            "layerId",
            "size",
            "divisions",
            "lineWidth",
            "color",
            "position",
            "rotation",
            "order",
        ],
    ),
    ("3D.publish", &["type"]),
    (
        "Plot",
        &[
            "paths",
            "minYValue",
            "maxYValue",
            "showXAxisLabels",
            "showYAxisLabels",
            "showLegend",
            "legendDisplay",
            "showPlotValuesInLegend",
            "isSynced",
            "xAxisVal",
            "sidebarDimension",
        ],
    ),
    (
        "Plot.paths.*",
        &["value", "enabled", "timestampMethod", "label", "color"],
    ),
];

/// Keys one app reads and the other ignores harmlessly: the panel title (each app has its own
/// key), Lichtblick's axis titles and line widths (Foxglove 1.48 draws neither).
const ONE_APP: &[(&str, &str, &str)] = &[
    ("Plot", "foxglovePanelTitle", "the title in Foxglove 1.48"),
    ("Plot", "lichtblickPanelTitle", "the title in Lichtblick"),
    ("Plot", "xAxisLabel", "Lichtblick's x-axis title"),
    ("Plot", "yAxisLabel", "Lichtblick's y-axis title"),
    (
        "Plot.paths.*",
        "lineSize",
        "Lichtblick's line width (the wide analytic band)",
    ),
];

/// Every key of `v` (an object) at `at` must be in [`BOTH`] or [`ONE_APP`]; recurses into the
/// places those tables describe.
fn check_keys(v: &Value, at: &str, bad: &mut Vec<String>) {
    let Some(obj) = v.as_object() else { return };
    let generic = |s: &str| {
        // "3D.topics./analytic/scene" -> "3D.topics.*", "Plot.paths.2" -> "Plot.paths.*"
        let mut parts: Vec<&str> = s.split('.').collect();
        if parts.len() >= 3 {
            parts.truncate(2);
            parts.push("*");
        }
        parts.join(".")
    };
    let place = generic(at);
    let allowed: BTreeSet<&str> = BOTH
        .iter()
        .filter(|(p, _)| *p == place)
        .flat_map(|(_, keys)| keys.iter().copied())
        .chain(
            ONE_APP
                .iter()
                .filter(|(p, _, _)| *p == place)
                .map(|(_, k, _)| *k),
        )
        .collect();
    for (key, value) in obj {
        if !allowed.contains(key.as_str()) {
            bad.push(format!("{at}.{key}"));
            continue;
        }
        let child = if at.is_empty() {
            key.clone()
        } else {
            format!("{at}.{key}")
        };
        if ["layout", "globalVariables", "userNodes"].contains(&child.as_str()) {
            continue; // the panel tree and empty tables, not settings
        }
        let described =
            |p: &str| BOTH.iter().any(|(q, _)| *q == p) || ONE_APP.iter().any(|(q, _, _)| *q == p);
        match value {
            Value::Object(_) if described(&generic(&child)) => check_keys(value, &child, bad),
            Value::Array(items) if described(&format!("{child}.*")) => {
                for (i, item) in items.iter().enumerate() {
                    check_keys(item, &format!("{child}.{i}"), bad);
                }
            }
            _ => {}
        }
    }
}

/// The resolved column of a Plot message path in a channel's CSV (`dump_csv_bytes`, the
/// project's own reader): `field` or `sources[:]{source=="X"}.field` (the `sources[i]` whose
/// `source` cell is X), and the modifier after it (`@log10`, `@rad2deg`), if any.
fn column_of(path: &str, header: &[&str], row: &[&str]) -> Result<(usize, Option<String>), String> {
    let (body, modifier) = match path.split_once(".@") {
        Some((b, m)) => (b, Some(m.to_string())),
        None => (path, None),
    };
    let name = match body.split_once("}.") {
        Some((filter, field)) => {
            let source = filter
                .split_once("{source==\"")
                .and_then(|(_, s)| s.strip_suffix('"'))
                .ok_or(format!(
                    "filter '{filter}' is not sources[:]{{source==\"X\"}}"
                ))?;
            let i = (0..)
                .take_while(|i| header.contains(&format!("sources[{i}].source").as_str()))
                .find(|i| {
                    let c = header
                        .iter()
                        .position(|h| *h == format!("sources[{i}].source"));
                    c.is_some_and(|c| row[c] == source)
                })
                .ok_or(format!("no entry of source {source}"))?;
            format!("sources[{i}].{field}")
        }
        None => body.to_string(),
    };
    let c = header
        .iter()
        .position(|h| *h == name)
        .ok_or(format!("no field {name}"))?;
    Ok((c, modifier))
}

/// Issue 23: every key of `validation/foxglove-layout.json` is one Foxglove 1.48 and Lichtblick
/// 1.28 both read (or one of the few listed that one app reads and the other ignores), no
/// message path has a negative index (Lichtblick draws nothing for `[-1]`), and every path
/// names a topic of a fresh `ror --engine all` log and a field of it that holds plottable
/// numbers there, read through the project's own CSV reader.
#[test]
fn layout_keys_and_message_paths_are_ones_both_viewers_read() {
    let layout = layout();
    let mut bad = Vec::new();
    // Panels by kind ("3D!freefloat" -> "3D").
    for (id, c) in layout["configById"].as_object().unwrap() {
        let kind = id.split('!').next().unwrap();
        check_keys(c, kind, &mut bad);
    }
    let mut top = layout.clone();
    top["configById"] = Value::Object(Default::default());
    check_keys(&top, "", &mut bad);
    assert!(bad.is_empty(), "keys not read by both viewers: {bad:?}");

    let (sc, job) = short_ror();
    let dir = scratch("paths");
    let path = dir.join("ror.mcap");
    let buf = write_log(&sc, &job, &path, Default::default());
    let mut checked = 0;
    for (id, c) in plots_of(&layout) {
        for p in c["paths"].as_array().unwrap() {
            let v = p["value"].as_str().unwrap();
            assert!(!v.contains("[-"), "{id}: negative index in {v}");
            let (topic, field) = v.split_once('.').unwrap();
            let mut csv = Vec::new();
            log::dump_csv_bytes(&path, &buf, topic, &mut csv)
                .unwrap_or_else(|e| panic!("{id}: {v}: {e}"));
            let csv = String::from_utf8(csv).unwrap();
            let mut lines = csv.lines();
            let header: Vec<&str> = lines.next().unwrap().split(',').collect();
            let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
            assert!(!rows.is_empty(), "{id}: {topic} has no messages");
            let (col, modifier) =
                column_of(field, &header, &rows[0]).unwrap_or_else(|e| panic!("{id}: {v}: {e}"));
            let values: Vec<f64> = rows.iter().map(|r| r[col].parse().unwrap()).collect();
            let plottable = match modifier.as_deref() {
                None | Some("rad2deg") => values.iter().filter(|x| x.is_finite()).count(),
                Some("log10") => values.iter().filter(|x| **x > 0.0).count(),
                Some(m) => panic!("{id}: modifier {m} (both apps read @log10 and @rad2deg)"),
            };
            // Every point a viewer could draw: the plot topics carry no sample at t = 0
            // (log10(0)) and none at the last (NaN) for the engines' phases.
            println!("{id}: {v}: {plottable} of {} plottable", values.len());
            assert_eq!(
                plottable,
                values.len(),
                "{id}: {v}: points a viewer cannot draw"
            );
            checked += 1;
        }
    }
    assert!(checked >= 11, "{checked} paths");
    std::fs::remove_dir_all(&dir).ok();
}
