//! The MCAP writer: one file per run, log time = simulation time, written straight to a path
//! that must not exist yet (a log dropped unfinished removes its file). It is not staged here:
//! the run's [`OutputSet`](crate::output::files::OutputSet) gives it a path in its staging
//! folder and renames the whole set into place, so the log is staged once. See the
//! [module documentation](super) for the layout.

use super::schema::{
    CompareMetrics, PlantState, SourceMetrics, METRICS_PLOT_TOPIC, METRICS_TOPIC, PLOT_STRIDE,
};
use super::LogError;
use crate::algorithms::kinematics::{forward_kinematics, Kinematics};
use crate::analysis::{FigureId, PlantAnalysis};
use crate::control::TaskPose;
use crate::model::{mesh_media_type, Shape, System};
use crate::output::palette::{self, Rgba};
use crate::plant::PlantKind;
use crate::plant::Role;
use crate::run::Sample;
use foxglove::messages::line_primitive::Type as LineType;
use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms, KeyValuePair,
    LinePrimitive, ModelPrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate,
    SpherePrimitive, TextPrimitive, Timestamp, Vector3 as FgVector3,
};
use foxglove::{
    Channel, Context, FoxgloveError, McapAttachment, McapCompression, McapWriteOptions,
    McapWriterHandle,
};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Name of the metadata record.
pub const METADATA_NAME: &str = "freefloat";
/// Name of the scenario attachment.
pub const SCENARIO_ATTACHMENT: &str = "scenario.toml";
/// Name of the report attachment.
pub const REPORT_ATTACHMENT: &str = "report.json";

/// What the metadata record and the scenario attachment of a log hold.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMeta {
    /// Scenario name.
    pub scenario: String,
    /// The scenario text as run (overrides applied), attached as `scenario.toml`.
    pub scenario_toml: String,
    /// freefloat version.
    pub version: String,
    /// Git revision of the build (or `unknown`).
    pub git_revision: String,
    /// Settings that shaped the run, stored as a JSON string.
    pub settings: serde_json::Value,
    /// How the sources' scenes are placed in the 3-D view (display only: never the states,
    /// the transforms or the figures).
    pub display: DisplayOffsets,
}

/// Topic of the display frames: `world` -> `display/<source>` for every source and `world` ->
/// [`VIEW_FRAME`], constant, logged with every sample and first of all at each, so the
/// transform tree has its `world` root from the log's first message on.
pub const DISPLAY_TOPIC: &str = "/display/tf";

/// The frame the layout's camera follows (on [`DISPLAY_TOPIC`], constant): on the camera's
/// line of sight through the centre of the box around every drawn copy (and label) at the
/// first sample, [`CAMERA_DISTANCE`] minus the distance that frames that box beyond it. The
/// layout's one camera, looking at this frame from [`CAMERA_DISTANCE`], then sees the copies
/// centred and filling the panel whatever the system's size (10 m R-O-R or a 50 m arm); a
/// viewer needs no per-log set-up. (A user who orbits the camera orbits about this point.)
pub const VIEW_FRAME: &str = "display/view";

/// The layout's camera (`cameraState` of `validation/foxglove-layout.json`; a test keeps them
/// equal): its distance from [`VIEW_FRAME`] \[m\], larger than any system is framed from.
pub const CAMERA_DISTANCE: f64 = 400.0;
/// The layout camera's angle from the vertical \[deg\] (`phi`; it looks along +y).
pub const CAMERA_PHI_DEG: f64 = 55.0;
/// The layout camera's vertical field of view \[deg\] (`fovy`).
pub const CAMERA_FOVY_DEG: f64 = 45.0;
/// The narrowest width / height of the 3-D panel the framing allows for (the shipped layout's
/// panel is 0.75 at 1600 x 1000 px).
const PANEL_ASPECT: f64 = 0.7;
/// Label height as a share of the framing distance (about 20 px in a 900 px high panel).
const LABEL_SCALE: f64 = 0.02;

/// The distance that frames the world-frame box `lo..hi` from the layout's camera, and the
/// [`VIEW_FRAME`] origin that puts the camera there: the box's vertical extent on screen is
/// its height times sin(phi) plus its depth times cos(phi), its width its x extent; 15% margin.
fn framing(lo: &Vector3<f64>, hi: &Vector3<f64>) -> (f64, Vector3<f64>) {
    let ext = hi - lo;
    let (s, c) = CAMERA_PHI_DEG.to_radians().sin_cos();
    let tan = (0.5 * CAMERA_FOVY_DEG.to_radians()).tan();
    let tall = ext.z * s + ext.y * c;
    let deep = ext.y * s + ext.z * c;
    let d =
        (1.15 * (tall / (2.0 * tan)).max(ext.x / (2.0 * tan * PANEL_ASPECT)) + 0.5 * deep).max(1.0);
    let centre = (lo + hi) * 0.5;
    // The camera sits at origin + CAMERA_DISTANCE * back; it must sit at centre + d * back.
    let back = Vector3::new(0.0, -s, c);
    (d, centre - (CAMERA_DISTANCE - d) * back)
}

/// The frame a source's scene entities are drawn in: `world` shifted by the source's display
/// offset (zero for the reference). The entities' poses in it are the true world poses.
pub fn display_frame(source: &str) -> String {
    format!("display/{source}")
}

/// How the sources' scenes are placed in the 3-D view.
///
/// The models agree to micrometres, so drawn at their true poses they coincide and only one
/// can be seen. [`DisplayOffsets::Stacked`] (the default) draws each engine's copy shifted
/// along z by a fixed multiple of a spacing derived from the system's size at the first
/// sample (the first engine above the reference, the second below, the third two spacings
/// above, ...). The shift is the static transform `world` -> `display/<source>` of
/// [`DISPLAY_TOPIC`]; it touches only `/<source>/scene` (whose entity poses stay the true ones,
/// in that frame), never `/<source>/tf` or `/<source>/state`, and each entity says so in its
/// metadata (`display_offset_m`) and in a label. A system with mesh visuals is always
/// overlaid: its meshes hang on the true body frames of `/<source>/tf` and cannot be shifted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum DisplayOffsets {
    /// Engines stacked along z beside the reference (the default).
    #[default]
    Stacked,
    /// Every source at its true pose, overlaid.
    Overlay,
}

fn fg_color(c: Rgba) -> Color {
    Color {
        r: c.rgb.r as f64,
        g: c.rgb.g as f64,
        b: c.rgb.b as f64,
        a: c.a,
    }
}

fn kv(key: &str, value: String) -> KeyValuePair {
    KeyValuePair {
        key: key.to_string(),
        value,
    }
}

fn fg_vec(v: &Vector3<f64>) -> FgVector3 {
    FgVector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn fg_quat(q: &UnitQuaternion<f64>) -> Quaternion {
    let c = &q.coords;
    Quaternion {
        x: c[0],
        y: c[1],
        z: c[2],
        w: c[3],
    }
}

fn fg_pose(x: &Isometry3<f64>) -> Pose {
    Pose {
        position: Some(fg_vec(&x.translation.vector)),
        orientation: Some(fg_quat(&x.rotation)),
    }
}

/// Sets `v` to `src` without reallocating when the length is unchanged.
fn set_vec(v: &mut Vec<f64>, src: &[f64]) {
    v.clear();
    v.extend_from_slice(src);
}

fn sim_timestamp(t_ns: u64) -> Timestamp {
    Timestamp::new((t_ns / 1_000_000_000) as u32, (t_ns % 1_000_000_000) as u32)
}

/// The primitives of one body's visuals, in the order [`place_primitives`] fills them.
#[derive(Default)]
struct Primitives {
    cubes: Vec<CubePrimitive>,
    cylinders: Vec<CylinderPrimitive>,
    spheres: Vec<SpherePrimitive>,
}

fn cylinder(radius: f64, length: f64, color: Color) -> CylinderPrimitive {
    CylinderPrimitive {
        pose: None,
        size: Some(FgVector3 {
            x: 2.0 * radius,
            y: 2.0 * radius,
            z: length,
        }),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: Some(color),
    }
}

fn sphere(radius: f64, color: Color) -> SpherePrimitive {
    SpherePrimitive {
        pose: None,
        size: Some(FgVector3 {
            x: 2.0 * radius,
            y: 2.0 * radius,
            z: 2.0 * radius,
        }),
        color: Some(color),
    }
}

/// The primitives of the bodies' visuals, each grown by `pad` \[m\] on every side (0 for the
/// bodies themselves, a little for the desired-pose ghost so that it does not z-fight with the
/// object it encloses). A capsule is a cylinder and two spheres; meshes are not here but in
/// [`mesh_entities`] (sent once, attached to the body frames).
fn primitives_of(sys: &System, bodies: &[usize], color: Color, pad: f64) -> Primitives {
    let mut p = Primitives::default();
    for &b in bodies {
        for v in &sys.bodies[b].visuals {
            match &v.shape {
                Shape::Box { size } => p.cubes.push(CubePrimitive {
                    pose: None,
                    size: Some(fg_vec(&size.add_scalar(2.0 * pad))),
                    color: Some(color),
                }),
                Shape::Cylinder { radius, length } => {
                    p.cylinders
                        .push(cylinder(radius + pad, length + 2.0 * pad, color))
                }
                Shape::Sphere { radius } => p.spheres.push(sphere(radius + pad, color)),
                Shape::Capsule { radius, length } => {
                    p.cylinders.push(cylinder(radius + pad, *length, color));
                    p.spheres.push(sphere(radius + pad, color));
                    p.spheres.push(sphere(radius + pad, color));
                }
                Shape::Mesh { .. } => {}
            }
        }
    }
    p
}

/// The twelve edges of every box visual of `bodies`, grown by `pad`, `thickness` px wide
/// (scale-invariant), as line lists in the
/// boxes' own frames (their poses are the boxes', set by [`place_primitives`]' caller).
fn box_edges(
    sys: &System,
    bodies: &[usize],
    color: Color,
    pad: f64,
    thickness: f64,
) -> Vec<LinePrimitive> {
    let mut out = Vec::new();
    for &b in bodies {
        for v in &sys.bodies[b].visuals {
            let Shape::Box { size } = &v.shape else {
                continue;
            };
            let h = (size.add_scalar(2.0 * pad)) * 0.5;
            let corner = |i: usize| Point3 {
                x: if i & 1 == 0 { -h.x } else { h.x },
                y: if i & 2 == 0 { -h.y } else { h.y },
                z: if i & 4 == 0 { -h.z } else { h.z },
            };
            let mut points = Vec::with_capacity(24);
            for i in 0..8usize {
                for bit in [1usize, 2, 4] {
                    if i & bit == 0 {
                        points.push(corner(i));
                        points.push(corner(i | bit));
                    }
                }
            }
            out.push(LinePrimitive {
                r#type: LineType::LineList as i32,
                pose: None,
                thickness,
                scale_invariant: true,
                points,
                color: Some(color),
                colors: Vec::new(),
                indices: Vec::new(),
            });
        }
    }
    out
}

/// The world-frame box around every primitive visual at the poses `kin` holds, and whether
/// any visual is a mesh.
fn visual_bounds(sys: &System, kin: &Kinematics) -> (Vector3<f64>, Vector3<f64>, bool) {
    let (lo, hi, mesh, _) = visual_extent(sys, kin);
    (lo, hi, mesh)
}

/// [`visual_bounds`], and the highest point of any visual on the layout camera's screen: the
/// largest `y cos(phi) + z sin(phi)` (the camera's up direction is `(0, cos phi, sin phi)`).
fn visual_extent(sys: &System, kin: &Kinematics) -> (Vector3<f64>, Vector3<f64>, bool, f64) {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    let mut mesh = false;
    let (sin, cos) = CAMERA_PHI_DEG.to_radians().sin_cos();
    let mut top = f64::NEG_INFINITY;
    for (body, pose) in sys.bodies.iter().zip(&kin.pose) {
        for v in &body.visuals {
            let x = pose * v.pose;
            let r = x.rotation.to_rotation_matrix().into_inner();
            // Half extents along the world axes: a box's |R| h; a cylinder's (axis z) half
            // length along its axis plus its radius across it; a sphere's radius.
            let axial = |half: f64, radius: f64| {
                Vector3::from_fn(|i, _| {
                    let a = r[(i, 2)].abs();
                    half * a + radius * (1.0 - a * a).max(0.0).sqrt()
                })
            };
            let half = match &v.shape {
                Shape::Box { size } => r.abs() * (size * 0.5),
                Shape::Cylinder { radius, length } => axial(length / 2.0, *radius),
                Shape::Sphere { radius } => Vector3::repeat(*radius),
                Shape::Capsule { radius, length } => {
                    axial(length / 2.0, *radius).add_scalar(*radius)
                }
                Shape::Mesh { .. } => {
                    mesh = true;
                    continue;
                }
            };
            let c = x.translation.vector;
            lo = lo.inf(&(c - half));
            hi = hi.sup(&(c + half));
            top = top.max((c.y + half.y) * cos + (c.z + half.z) * sin);
        }
    }
    if !lo.x.is_finite() {
        lo = Vector3::zeros();
        hi = Vector3::zeros();
        top = 0.0;
    }
    (lo, hi, mesh, top)
}

/// The display offset of every source (the reference's is zero), from the box around the
/// system at the first sample: engines stacked along z by a spacing of the box's height plus
/// 0.75 of its depth along y, or 0.4 of its length along x if that is more, rounded up to
/// 0.5 m, so that seen from the layout's camera (looking along +y, 55 deg from the vertical)
/// the copies and their labels neither overlap nor drift far apart.
fn display_offsets(
    sources: &[&PlantKind],
    lo: &Vector3<f64>,
    hi: &Vector3<f64>,
    mode: DisplayOffsets,
) -> Vec<Vector3<f64>> {
    let ext = hi - lo;
    let spacing = ((ext.z + 0.75 * ext.y).max(0.4 * ext.x) / 0.5)
        .ceil()
        .max(1.0)
        * 0.5;
    let mut engine = 0usize;
    sources
        .iter()
        .enumerate()
        .map(|(i, s)| {
            if mode == DisplayOffsets::Overlay || i == 0 || s.role == Role::Reference {
                return Vector3::zeros();
            }
            engine += 1;
            // 1 -> +1, 2 -> -1, 3 -> +2, 4 -> -2, ...
            let k = engine.div_ceil(2) as f64;
            let sign = if engine % 2 == 1 { 1.0 } else { -1.0 };
            Vector3::new(0.0, 0.0, sign * k * spacing)
        })
        .collect()
}

/// Sets the poses of an entity's primitives: body `bodies[i]` at world pose `poses[i]`.
fn place_primitives(
    sys: &System,
    bodies: &[usize],
    poses: &[Isometry3<f64>],
    entity: &mut SceneEntity,
) {
    let (mut c, mut y, mut s) = (0, 0, 0);
    for (&b, pose) in bodies.iter().zip(poses) {
        for v in &sys.bodies[b].visuals {
            let x = pose * v.pose;
            let p = Some(fg_pose(&x));
            match v.shape {
                Shape::Box { .. } => {
                    entity.cubes[c].pose = p;
                    c += 1;
                }
                Shape::Cylinder { .. } => {
                    entity.cylinders[y].pose = p;
                    y += 1;
                }
                Shape::Sphere { .. } => {
                    entity.spheres[s].pose = p;
                    s += 1;
                }
                Shape::Capsule { length, .. } => {
                    entity.cylinders[y].pose = p;
                    y += 1;
                    for end in [-0.5, 0.5] {
                        let cap = x * Isometry3::translation(0.0, 0.0, end * length);
                        entity.spheres[s].pose = Some(fg_pose(&cap));
                        s += 1;
                    }
                }
                Shape::Mesh { .. } => {}
            }
        }
    }
}

/// The largest message a log holds \[bytes\]: a mesh of at most
/// [`MESH_MAX_BYTES`](crate::scenario::read::MESH_MAX_BYTES) in a message of its own, with
/// 1 MiB for its entity. A message cannot be split between chunks, so a chunk holds at most
/// the writer's [`CHUNK_SIZE`] plus its last message: this keeps every chunk within the
/// [`MAX_CHUNK_UNCOMPRESSED`](super::scan::MAX_CHUNK_UNCOMPRESSED) that `inspect` accepts
/// (checked at compile time), so every log freefloat writes reads back.
pub const MAX_MESSAGE_BYTES: u64 = crate::scenario::read::MESH_MAX_BYTES + (1 << 20);

/// The uncompressed size at which the writer closes a chunk \[bytes\] (the `mcap` crate's
/// default, 1 MiB).
pub const CHUNK_SIZE: u64 = 1 << 20;

const _: () = assert!(
    CHUNK_SIZE == McapWriteOptions::DEFAULT_CHUNK_SIZE
        && CHUNK_SIZE + MAX_MESSAGE_BYTES + (1 << 20) <= super::scan::MAX_CHUNK_UNCOMPRESSED,
    "a chunk the writer closes must be one the reader accepts"
);

/// The mesh visuals of `sys`, one entity per visual (so one message per mesh: see
/// [`MAX_MESSAGE_BYTES`]), attached to the body's frame `<source>/<body>` of the
/// `/<source>/tf` channel (`frame_locked`), each mesh embedded (`ModelPrimitive` with the
/// file's bytes and its media type) and drawn in the source's colour. Logged once, at the
/// first sample, on the reference's `/<source>/meshes` only: the transforms move them, so the
/// bytes are not repeated in every scene update, and a system with meshes is drawn overlaid
/// ([`DisplayOffsets`]), where every plant's copy would fall on the reference's, so they are
/// not repeated per plant either. Each file is read once however many visuals use it, as a
/// regular file of at most [`MESH_MAX_BYTES`](crate::scenario::read::MESH_MAX_BYTES) (the
/// scenario checked that when it was loaded, with the file's confinement to the robot's
/// folders); a file that cannot be read so now is left out.
fn mesh_entities(sys: &System, source: &str, color: Color) -> Vec<SceneEntity> {
    use crate::scenario::read::{read_capped, MESH_MAX_BYTES};
    let mut read: std::collections::HashMap<&Path, Option<prost::bytes::Bytes>> =
        std::collections::HashMap::new();
    let mut out = Vec::new();
    for body in &sys.bodies {
        for (k, v) in body.visuals.iter().enumerate() {
            let Shape::Mesh { path, scale } = &v.shape else {
                continue;
            };
            let Some(media_type) = mesh_media_type(path) else {
                continue;
            };
            let Some(data) = read
                .entry(path.as_path())
                .or_insert_with(|| {
                    read_capped(path, MESH_MAX_BYTES, "mesh")
                        .ok()
                        .map(prost::bytes::Bytes::from)
                })
                .clone()
            else {
                continue;
            };
            out.push(SceneEntity {
                frame_id: format!("{source}/{}", body.name),
                id: format!("{source}/meshes/{}/{k}", body.name),
                frame_locked: true,
                models: vec![ModelPrimitive {
                    pose: Some(fg_pose(&v.pose)),
                    scale: Some(fg_vec(scale)),
                    color: Some(color),
                    override_color: true,
                    url: String::new(),
                    media_type: media_type.to_string(),
                    data,
                }],
                ..Default::default()
            });
        }
    }
    out
}

/// The largest dimension of the object's (body 0's) visuals \[m\], 1 m without any.
fn object_size(sys: &System) -> f64 {
    let size = sys.bodies[0]
        .visuals
        .iter()
        .map(|v| match &v.shape {
            Shape::Box { size } => size.max(),
            Shape::Cylinder { radius, length } => (2.0 * radius).max(*length),
            Shape::Sphere { radius } => 2.0 * radius,
            Shape::Capsule { radius, length } => (2.0 * radius).max(length + 2.0 * radius),
            Shape::Mesh { scale, .. } => scale.max(),
        })
        .fold(0.0, f64::max);
    if size > 0.0 {
        size
    } else {
        1.0
    }
}

/// The channels and reusable messages of one source.
struct SourceLog {
    tf: Channel<FrameTransforms>,
    scene: Channel<SceneUpdate>,
    state: Channel<PlantState>,
    /// `/<source>/state/plot`: every [`PLOT_STRIDE`]-th state, at this source's phase.
    state_plot: Channel<PlantState>,
    /// The phase of this source's plot points within [`PLOT_STRIDE`].
    plot_phase: usize,
    /// `/<source>/meshes` (the reference's, only with meshes) and its messages, one per mesh
    /// visual, until they are logged.
    meshes: Option<(Channel<SceneUpdate>, Vec<SceneUpdate>)>,
    /// The label's height \[m\] and its lift above the copy's top \[m\] (set with the display
    /// offsets at the first sample; the label follows its copy from sample to sample).
    label: (f64, f64),
    tf_msg: FrameTransforms,
    scene_msg: SceneUpdate,
    state_msg: PlantState,
}

/// An MCAP log being written. See the [module documentation](super) for the layout.
pub struct McapLog {
    // The context must outlive the channels and the writer: they hold only weak references.
    _ctx: Arc<Context>,
    writer: Option<McapWriterHandle<BufWriter<File>>>,
    path: PathBuf,
    finished: bool,
    sys: System,
    sources: Vec<&'static PlantKind>,
    logs: Vec<SourceLog>,
    /// `/compare/metrics`, its plot channel [`METRICS_PLOT_TOPIC`] and their message.
    metrics: Option<(
        Channel<CompareMetrics>,
        Channel<CompareMetrics>,
        CompareMetrics,
    )>,
    /// `/display/tf` and its message (offsets filled at the first sample).
    display: (Channel<FrameTransforms>, FrameTransforms),
    display_mode: DisplayOffsets,
    /// The display offset of each source, decided at the first sample.
    offsets: Option<Vec<Vector3<f64>>>,
    kin: Kinematics,
    last_t_ns: Option<u64>,
}

impl McapLog {
    /// Starts a log that [`finish`](Self::finish) will place at `path`, for the system `sys`
    /// and the sources `sources` (the first is the reference). Writes the metadata record
    /// and attaches the scenario text.
    ///
    /// The data go to `path` itself, which must not exist (not even as a symlink, which is
    /// never written through): give it a path in an
    /// [`OutputSet`](crate::output::files::OutputSet)'s staging folder for a log that appears
    /// whole or not at all.
    pub fn create(
        path: &Path,
        sys: &System,
        sources: &[&'static PlantKind],
        meta: &LogMeta,
    ) -> Result<McapLog, LogError> {
        let usage = |message: String| LogError::Usage {
            path: path.to_path_buf(),
            message,
        };
        if sources.is_empty() {
            return Err(usage("a log needs at least one source".into()));
        }
        for (i, s) in sources.iter().enumerate() {
            if sources[..i].contains(s) {
                return Err(usage(format!("source '{}' is listed twice", s.name)));
            }
        }
        if path.file_name().is_none() {
            return Err(usage("the log path has no file name".into()));
        }
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(|source| LogError::Io {
                path: path.to_path_buf(),
                action: "create the log file",
                source,
            })?;
        let opts = McapWriteOptions::new()
            .compression(Some(McapCompression::Zstd))
            .use_chunks(true)
            .chunk_size(Some(CHUNK_SIZE))
            .emit_statistics(true)
            .emit_summary_records(true)
            .emit_summary_offsets(true)
            .emit_message_indexes(true)
            .compression_threads(0)
            .profile("");
        let ctx = Context::new();
        let writer = match ctx
            .mcap_writer_with_options(opts)
            .create(BufWriter::new(file))
        {
            Ok(w) => w,
            Err(source) => {
                let _ = std::fs::remove_file(path);
                return Err(LogError::Write {
                    path: path.to_path_buf(),
                    action: "start",
                    source,
                });
            }
        };

        let logs = sources
            .iter()
            .enumerate()
            .map(|(i, s)| SourceLog::new(&ctx, sys, s, i, i * PLOT_STRIDE / sources.len()))
            .collect();
        let metrics = (sources.len() >= 2).then(|| {
            let msg = CompareMetrics {
                t: 0.0,
                reference: sources[0].name.to_string(),
                sources: sources[1..]
                    .iter()
                    .map(|s| SourceMetrics {
                        source: s.name.to_string(),
                        ..Default::default()
                    })
                    .collect(),
            };
            let nan = "NaN at the last sample (it has no end-of-interval readings): gjm_error, \
                       gjm_relative_error, motor_tracking, linear_momentum, angular_momentum, \
                       their scales and drifts";
            (
                ctx.channel_builder(METRICS_TOPIC)
                    .add_metadata("nan", nan)
                    .build::<CompareMetrics>(),
                ctx.channel_builder(METRICS_PLOT_TOPIC)
                    .add_metadata("nan", nan)
                    .add_metadata(
                        "what",
                        &format!(
                            "{METRICS_TOPIC} at every {PLOT_STRIDE}th sample, for plots \
                             (Foxglove 1.48 draws each message as a dark dot)"
                        ),
                    )
                    .build::<CompareMetrics>(),
                msg,
            )
        });

        let display = (
            ctx.channel_builder(DISPLAY_TOPIC)
                .build::<FrameTransforms>(),
            FrameTransforms {
                transforms: sources
                    .iter()
                    .map(|s| FrameTransform {
                        timestamp: None,
                        parent_frame_id: "world".into(),
                        child_frame_id: display_frame(s.name),
                        translation: None,
                        rotation: Some(fg_quat(&UnitQuaternion::identity())),
                    })
                    .chain(std::iter::once(FrameTransform {
                        timestamp: None,
                        parent_frame_id: "world".into(),
                        child_frame_id: VIEW_FRAME.into(),
                        translation: None,
                        rotation: Some(fg_quat(&UnitQuaternion::identity())),
                    }))
                    .collect(),
            },
        );

        let log = McapLog {
            display,
            display_mode: meta.display,
            offsets: None,
            _ctx: ctx,
            writer: Some(writer),
            path: path.to_path_buf(),
            finished: false,
            sys: sys.clone(),
            sources: sources.to_vec(),
            logs,
            metrics,
            kin: Kinematics::new(sys),
            last_t_ns: None,
        };
        // On error `log` drops here and removes the temporary file.
        let names: Vec<&str> = sources.iter().map(|s| s.name).collect();
        let md: BTreeMap<String, String> = [
            ("scenario", meta.scenario.clone()),
            ("version", meta.version.clone()),
            ("git_revision", meta.git_revision.clone()),
            ("sources", names.join(",")),
            ("settings", meta.settings.to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        log.with_writer("write the metadata record", |w| {
            w.write_metadata(METADATA_NAME, md)
        })?;
        log.with_writer("attach scenario.toml", |w| {
            w.attach(&McapAttachment {
                log_time: 0,
                create_time: 0,
                name: SCENARIO_ATTACHMENT.to_string(),
                media_type: "application/toml".to_string(),
                data: Cow::Borrowed(meta.scenario_toml.as_bytes()),
            })
        })?;
        Ok(log)
    }

    /// Chooses how the sources' scenes are placed ([`DisplayOffsets`]; the default stacks the
    /// engines beside the reference). Takes effect only before the first sample.
    pub fn set_display_offsets(&mut self, mode: DisplayOffsets) {
        self.display_mode = mode;
    }

    /// The display offset of each source \[m\], in source order, once the first sample is
    /// logged.
    pub fn display_offsets(&self) -> Option<&[Vector3<f64>]> {
        self.offsets.as_deref()
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn with_writer(
        &self,
        action: &'static str,
        f: impl FnOnce(&McapWriterHandle<BufWriter<File>>) -> Result<(), FoxgloveError>,
    ) -> Result<(), LogError> {
        let w = self.writer.as_ref().ok_or_else(|| LogError::Usage {
            path: self.path.clone(),
            message: "the log is already closed".into(),
        })?;
        f(w).map_err(|source| LogError::Write {
            path: self.path.clone(),
            action,
            source,
        })
    }

    /// Logs sample `k` at simulation time `t` \[s\]: `samples[i]` belongs to the `i`-th source
    /// given to [`create`](Self::create), `metrics[i]` to the `(i + 1)`-th (the engines).
    /// Writes [`DISPLAY_TOPIC`] (first), then `/<source>/tf`, `/<source>/scene` and
    /// `/<source>/state` for each source and, with two or more sources, `/compare/metrics`,
    /// all at log time `round(t * 1e9)` ns, which must increase from call to call. The first
    /// call also decides the display offsets ([`DisplayOffsets`]) from `samples[0]`.
    ///
    /// Write errors of the MCAP sink surface at [`finish`](Self::finish).
    pub fn log_step(
        &mut self,
        k: usize,
        t: f64,
        samples: &[&Sample],
        metrics: &[SourceMetrics],
    ) -> Result<(), LogError> {
        let usage = |message: String| LogError::Usage {
            path: self.path.clone(),
            message,
        };
        if samples.len() != self.sources.len() || metrics.len() + 1 != self.sources.len() {
            return Err(usage(format!(
                "log_step got {} samples and {} metrics for {} sources",
                samples.len(),
                metrics.len(),
                self.sources.len(),
            )));
        }
        if !(t.is_finite() && t >= 0.0) {
            return Err(usage(format!(
                "log time must be finite and non-negative, got {t}"
            )));
        }
        let t_ns = (t * 1e9).round() as u64;
        if let Some(last) = self.last_t_ns {
            if t_ns <= last {
                return Err(usage(format!(
                    "sample {k}: log time {t_ns} ns does not follow the previous {last} ns"
                )));
            }
        }
        self.last_t_ns = Some(t_ns);
        let ts = sim_timestamp(t_ns);
        if self.offsets.is_none() {
            forward_kinematics(&self.sys, &samples[0].state, &mut self.kin);
            let (lo, hi, mesh) = visual_bounds(&self.sys, &self.kin);
            let mode = if mesh {
                DisplayOffsets::Overlay
            } else {
                self.display_mode
            };
            let offsets = display_offsets(&self.sources, &lo, &hi, mode);
            if mode == DisplayOffsets::Overlay {
                for (i, log) in self.logs.iter_mut().enumerate().skip(1) {
                    log.overlay_shell(&self.sys, self.sources[i], i);
                }
            }
            let (zlo, zhi) = offsets
                .iter()
                .fold((0.0f64, 0.0f64), |(a, b), o| (a.min(o.z), b.max(o.z)));
            let lifts = match mode {
                DisplayOffsets::Overlay => self.sources.len() as f64,
                DisplayOffsets::Stacked => 1.0,
            };
            // The framed box: every copy and its label(s) above it (a first guess of the
            // label height, from the copies alone, is close enough for a 15% margin).
            let (d0, _) = framing(&lo, &hi);
            let label = LABEL_SCALE * d0;
            let all_lo = lo + Vector3::new(0.0, 0.0, zlo);
            let all_hi = hi + Vector3::new(0.0, 0.0, zhi + 1.4 * label * lifts);
            let (d, view) = framing(&all_lo, &all_hi);
            let font = LABEL_SCALE * d;
            // Each label centred over its own copy, just above the copy's far top edge (which
            // the camera, looking down at 55 deg, sees as the copy's upper edge on screen);
            // overlaid copies share one place, so their labels are stacked there.
            for (i, (log, offset)) in self.logs.iter_mut().zip(&offsets).enumerate() {
                let lift = 0.75 * font
                    + match mode {
                        DisplayOffsets::Overlay => i as f64 * 1.3 * font,
                        DisplayOffsets::Stacked => 0.0,
                    };
                log.label = (font, lift);
                log.describe_offset(self.sources[i], i == 0, offset, font);
            }
            for (tf, offset) in self.display.1.transforms.iter_mut().zip(&offsets) {
                tf.translation = Some(fg_vec(offset));
            }
            if let Some(v) = self.display.1.transforms.last_mut() {
                v.translation = Some(fg_vec(&view));
            }
            self.offsets = Some(offsets);
        }
        let (channel, msg) = &mut self.display;
        for tf in &mut msg.transforms {
            tf.timestamp = Some(ts);
        }
        channel.log_with_time(msg, t_ns);
        for (i, sample) in samples.iter().enumerate() {
            forward_kinematics(&self.sys, &sample.state, &mut self.kin);
            let log = &mut self.logs[i];
            log.write(&self.sys, &self.kin, sample, t, t_ns, ts, i == 0);
            if k % PLOT_STRIDE == log.plot_phase {
                log.state_plot.log_with_time(&log.state_msg, t_ns);
            }
        }
        if let Some((channel, plot, msg)) = &mut self.metrics {
            msg.t = t;
            for (m, given) in msg.sources.iter_mut().zip(metrics) {
                let source = std::mem::take(&mut m.source);
                *m = given.clone();
                m.source = source;
            }
            channel.log_with_time(msg, t_ns);
            if self.logs.get(1).map(|l| l.plot_phase) == Some(k % PLOT_STRIDE) {
                plot.log_with_time(msg, t_ns);
            }
        }
        Ok(())
    }

    /// Attaches `report_json` as `report.json`, closes the file (summary, indexes) and syncs
    /// it to disk; returns its path. On error the file is removed.
    pub fn finish(mut self, report_json: &str) -> Result<PathBuf, LogError> {
        self.with_writer("attach report.json", |w| {
            w.attach(&McapAttachment {
                log_time: 0,
                create_time: 0,
                name: REPORT_ATTACHMENT.to_string(),
                media_type: "application/json".to_string(),
                data: Cow::Borrowed(report_json.as_bytes()),
            })
        })?;
        let writer = self.writer.take().ok_or_else(|| LogError::Usage {
            path: self.path.clone(),
            message: "the log is already closed".into(),
        })?;
        let bufw = writer.close().map_err(|source| LogError::Write {
            path: self.path.clone(),
            action: "close",
            source,
        })?;
        let file = bufw.into_inner().map_err(|e| LogError::Io {
            path: self.path.clone(),
            action: "flush the log",
            source: e.into_error(),
        })?;
        file.sync_all().map_err(|source| LogError::Io {
            path: self.path.clone(),
            action: "sync the log to disk",
            source,
        })?;
        drop(file);
        self.finished = true;
        Ok(self.path.clone())
    }
}

impl Drop for McapLog {
    /// A log dropped before [`McapLog::finish`] completed removes its file.
    fn drop(&mut self) {
        if !self.finished {
            drop(self.writer.take());
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

impl fmt::Debug for McapLog {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("McapLog")
            .field("path", &self.path)
            .field("sources", &self.sources)
            .finish_non_exhaustive()
    }
}

/// The `/compare/metrics` entry of an engine plant at sample `k`: the values of its analysis
/// series there (NaN for the interval series at the last sample, which has no readings).
pub fn source_metrics(kind: &PlantKind, a: &PlantAnalysis, k: usize) -> SourceMetrics {
    let s = &a.series;
    let at = |v: &[f64]| v.get(k).copied().unwrap_or(f64::NAN);
    let m = s.momentum.get(k);
    let d = s.divergence.get(k);
    // The run's peak momentum scales, as the analysis reduced them (the denominators of the
    // report's relative drifts), read once rather than reduced again at every sample.
    let peak_p = a.figures.value(FigureId::LinearMomentumScale);
    let peak_l = a.figures.value(FigureId::AngularMomentumScale);
    let drift = |v: f64, scale: f64| if scale > 0.0 { v / scale } else { f64::NAN };
    SourceMetrics {
        source: kind.name.to_string(),
        gjm_error: at(&s.gjm.absolute),
        gjm_relative_error: at(&s.gjm.relative),
        position_divergence: d.map(|d| d.distance()).unwrap_or(f64::NAN),
        attitude_divergence_deg: d.map(|d| d.angle().to_degrees()).unwrap_or(f64::NAN),
        linear_momentum: m.map(|m| m.linear).unwrap_or(f64::NAN),
        angular_momentum: m.map(|m| m.angular).unwrap_or(f64::NAN),
        motor_tracking: at(&s.motor_tracking),
        linear_momentum_scale: m.map(|m| m.linear_scale).unwrap_or(f64::NAN),
        angular_momentum_scale: m.map(|m| m.angular_scale).unwrap_or(f64::NAN),
        linear_momentum_drift: m.map(|m| drift(m.linear, peak_p)).unwrap_or(f64::NAN),
        angular_momentum_drift: m.map(|m| drift(m.angular, peak_l)).unwrap_or(f64::NAN),
    }
}

/// The ghost's margin around the object, relative to the object's largest dimension.
const GHOST_MARGIN: f64 = 0.015;
/// How much each overlaid engine copy is grown, per source index, relative to the object's
/// largest dimension (`--overlay`: see `SourceLog::overlay_shell`).
const OVERLAY_STEP: f64 = 0.03;

impl SourceLog {
    fn new(
        ctx: &Arc<Context>,
        sys: &System,
        kind: &PlantKind,
        index: usize,
        plot_phase: usize,
    ) -> Self {
        let source = kind.name;
        let color = fg_color(palette::scene_fill(kind));
        let tf_msg = FrameTransforms {
            transforms: sys
                .bodies
                .iter()
                .map(|b| FrameTransform {
                    timestamp: None,
                    parent_frame_id: "world".into(),
                    child_frame_id: format!("{source}/{}", b.name),
                    translation: None,
                    rotation: None,
                })
                .collect(),
        };
        let all: Vec<usize> = (0..sys.bodies.len()).collect();
        let p = primitives_of(sys, &all, color, 0.0);
        let mut entities = vec![SceneEntity {
            frame_id: display_frame(source),
            id: source.to_string(),
            cubes: p.cubes,
            cylinders: p.cylinders,
            spheres: p.spheres,
            ..Default::default()
        }];
        if index == 0 {
            let size = object_size(sys);
            let pad = GHOST_MARGIN * size;
            let g = primitives_of(sys, &[0], fg_color(palette::GHOST_FILL), pad);
            entities.push(SceneEntity {
                frame_id: display_frame(source),
                id: "desired".into(),
                cubes: g.cubes,
                cylinders: g.cylinders,
                spheres: g.spheres,
                lines: box_edges(sys, &[0], fg_color(palette::GHOST_EDGE), pad, 3.0),
                metadata: vec![
                    kv(
                        "what",
                        "the object at the desired task pose (the course the controller tracks)"
                            .into(),
                    ),
                    kv("drawn_larger_by_m", format!("{pad:.3}")),
                ],
                ..Default::default()
            });
        }
        let mesh = if index == 0 {
            mesh_entities(sys, source, color)
        } else {
            Vec::new()
        };
        let meshes = (!mesh.is_empty()).then(|| {
            (
                ctx.channel_builder(format!("/{source}/meshes"))
                    .build::<SceneUpdate>(),
                mesh.into_iter()
                    .map(|e| SceneUpdate {
                        deletions: Vec::new(),
                        entities: vec![e],
                    })
                    .collect(),
            )
        });
        Self {
            meshes,
            tf: ctx
                .channel_builder(format!("/{source}/tf"))
                .build::<FrameTransforms>(),
            scene: ctx
                .channel_builder(format!("/{source}/scene"))
                .build::<SceneUpdate>(),
            state: ctx
                .channel_builder(format!("/{source}/state"))
                .build::<PlantState>(),
            state_plot: ctx
                .channel_builder(format!("/{source}/state/plot"))
                .add_metadata(
                    "what",
                    &format!(
                        "/{source}/state at every {PLOT_STRIDE}th sample from sample \
                         {plot_phase}, for plots (Foxglove 1.48 draws each message as a dark dot)"
                    ),
                )
                .build::<PlantState>(),
            plot_phase,
            label: (0.0, 0.0),
            tf_msg,
            scene_msg: SceneUpdate {
                deletions: Vec::new(),
                entities,
            },
            state_msg: PlantState::default(),
        }
    }

    /// Draws an engine's copy, overlaid on the reference, as a translucent shell grown by
    /// `j` x [`OVERLAY_STEP`] of the object's size (the `j`-th source), its box edges outlined in
    /// its colour: each copy shows as its own coloured halo around the opaque reference
    /// instead of blending with it.
    fn overlay_shell(&mut self, sys: &System, kind: &PlantKind, j: usize) {
        let pad = OVERLAY_STEP * j as f64 * object_size(sys);
        let mut fill = palette::scene_fill(kind);
        fill.a = palette::OVERLAY_ALPHA;
        let edge = Rgba {
            rgb: fill.rgb,
            a: 1.0,
        };
        let all: Vec<usize> = (0..sys.bodies.len()).collect();
        let p = primitives_of(sys, &all, fg_color(fill), pad);
        let entity = &mut self.scene_msg.entities[0];
        entity.cubes = p.cubes;
        entity.cylinders = p.cylinders;
        entity.spheres = p.spheres;
        entity.lines = box_edges(sys, &all, fg_color(edge), pad, 1.5);
    }

    /// Describes the source's display offset on its body entity: metadata and a label
    /// `font` \[m\] high (placed over the copy at every sample by [`Self::write`]).
    fn describe_offset(
        &mut self,
        kind: &PlantKind,
        reference: bool,
        offset: &Vector3<f64>,
        font: f64,
    ) {
        let source = kind.name;
        let shift = if offset.norm() == 0.0 {
            "true pose".to_string()
        } else {
            let side = if offset.z > 0.0 { "above" } else { "below" };
            format!("drawn {:.1} m {side}", offset.z.abs())
        };
        let role = if reference { "reference" } else { "engine" };
        let entity = &mut self.scene_msg.entities[0];
        entity.metadata = vec![
            kv("plant", source.to_string()),
            kv("role", role.to_string()),
            kv(
                "display_offset_m",
                format!("{} {} {}", offset.x, offset.y, offset.z),
            ),
            kv(
                "note",
                format!(
                    "{role}, {shift}: the frame {} is world shifted by display_offset_m \
                     ({DISPLAY_TOPIC}), for display only; the poses here, /{source}/tf and \
                     /{source}/state are the true ones",
                    display_frame(source)
                ),
            ),
        ];
        let mut text = fg_color(palette::scene_fill(kind));
        text.a = 1.0;
        // Sized in metres, not pixels: the camera frames every log at the same scale on
        // screen (see VIEW_FRAME), and a label drawn at its true size is rendered sharp.
        entity.texts = vec![TextPrimitive {
            pose: None,
            billboard: true,
            font_size: font,
            scale_invariant: false,
            color: Some(text),
            text: format!("{source}: {shift}"),
        }];
    }

    /// Fills and logs the three messages of one source; `kin` holds `sample.state`'s kinematics.
    #[allow(clippy::too_many_arguments)]
    fn write(
        &mut self,
        sys: &System,
        kin: &Kinematics,
        sample: &Sample,
        t: f64,
        t_ns: u64,
        ts: Timestamp,
        reference: bool,
    ) {
        for (tf, pose) in self.tf_msg.transforms.iter_mut().zip(&kin.pose) {
            tf.timestamp = Some(ts);
            tf.translation = Some(fg_vec(&pose.translation.vector));
            tf.rotation = Some(fg_quat(&pose.rotation));
        }
        self.tf.log_with_time(&self.tf_msg, t_ns);
        if let Some((channel, pending)) = &mut self.meshes {
            for mut msg in pending.drain(..) {
                for e in &mut msg.entities {
                    e.timestamp = Some(ts);
                }
                channel.log_with_time(&msg, t_ns);
            }
        }

        let all: Vec<usize> = (0..sys.bodies.len()).collect();
        let entity = &mut self.scene_msg.entities[0];
        entity.timestamp = Some(ts);
        place_primitives(sys, &all, &kin.pose, entity);
        for (line, cube) in entity.lines.iter_mut().zip(&entity.cubes) {
            line.pose = cube.pose;
        }
        // The label centred over the copy as it is now, just above its highest point on the
        // layout camera's screen, in the display frame: so it stays with its own copy as the
        // system turns. (At the box's centre in x and y; its height is the one whose screen
        // height, y cos(phi) + z sin(phi), is that top plus the lift.)
        if let Some(text) = entity.texts.first_mut() {
            let (lo, hi, _, top) = visual_extent(sys, kin);
            let (sin, cos) = CAMERA_PHI_DEG.to_radians().sin_cos();
            let y = 0.5 * (lo.y + hi.y);
            let z = (top + self.label.1 - y * cos) / sin;
            let at = Isometry3::translation(0.5 * (lo.x + hi.x), y, z);
            text.pose = Some(fg_pose(&at));
        }
        if reference {
            // The object at the desired pose: placed so that it stands to the desired task
            // frame as it stands to the actual one. For the default task (the object's centre
            // of mass and attitude) that is the desired attitude with the centre of mass at the
            // desired position.
            let task = |p: &TaskPose| Isometry3::from_parts(p.position.into(), p.attitude);
            let ghost_pose = task(&sample.desired) * task(&sample.actual).inverse() * kin.pose[0];
            let ghost = &mut self.scene_msg.entities[1];
            ghost.timestamp = Some(ts);
            place_primitives(sys, &[0], &[ghost_pose], ghost);
            for (line, cube) in ghost.lines.iter_mut().zip(&ghost.cubes) {
                line.pose = cube.pose;
            }
        }
        self.scene.log_with_time(&self.scene_msg, t_ns);

        let s = &mut self.state_msg;
        let root = &sample.state.root;
        s.t = t;
        s.object_position = root.translation.vector.into();
        let c = &root.rotation.coords;
        s.object_orientation = [c[0], c[1], c[2], c[3]];
        set_vec(&mut s.joint_angles, sample.state.q.as_slice());
        set_vec(&mut s.commanded_rates, sample.commanded.as_slice());
        set_vec(&mut s.applied_rates, sample.applied.as_slice());
        match &sample.readings {
            Some(r) => {
                set_vec(&mut s.joint_rates, r.joint_rates.as_slice());
                s.object_twist = r.object_twist.to_vector().into();
                s.linear_momentum = r.momentum.linear.into();
                s.angular_momentum = r.momentum.angular.into();
            }
            None => {
                s.joint_rates.clear();
                s.joint_rates.resize(sample.state.q.len(), 0.0);
                s.object_twist = [0.0; 6];
                s.linear_momentum = [0.0; 3];
                s.angular_momentum = [0.0; 3];
            }
        }
        set_vec(&mut s.tracking_error, sample.error.as_slice());
        s.sigma_min = sample.sigma_min;
        s.attitude_error_deg = s.tracking_error.last().map_or(f64::NAN, |e| e.to_degrees());
        self.state.log_with_time(&self.state_msg, t_ns);
    }
}

/// Writes the MCAP log of a finished job: one source per plant (the reference first), every
/// sample, the engines' `/compare/metrics` from their analyses. `stop` is asked before each
/// sample (Ctrl-C): when it says so, the log is abandoned and no file is left.
pub fn write_job_log(
    path: &Path,
    sys: &System,
    trajectories: &[crate::run::Trajectory],
    analyses: &[PlantAnalysis],
    meta: &LogMeta,
    report_json: &str,
    stop: impl Fn() -> bool,
) -> Result<PathBuf, LogError> {
    let sources: Vec<&'static PlantKind> = trajectories.iter().map(|t| t.plant).collect();
    let mut log = McapLog::create(path, sys, &sources, meta)?;
    let n = trajectories
        .iter()
        .map(|t| t.samples.len())
        .min()
        .unwrap_or(0);
    for k in 0..n {
        if stop() {
            return Err(LogError::Interrupted {
                path: path.to_path_buf(),
            });
        }
        let samples: Vec<&Sample> = trajectories.iter().map(|t| &t.samples[k]).collect();
        let metrics: Vec<SourceMetrics> = trajectories[1..]
            .iter()
            .zip(&analyses[1..])
            .map(|(t, a)| source_metrics(t.plant, a, k))
            .collect();
        log.log_step(k, samples[0].t, &samples, &metrics)?;
    }
    log.finish(report_json)
}
