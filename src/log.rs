//! MCAP logs of a run, one file per run, readable by Foxglove/Lichtblick (`shared/DESIGN.md`,
//! "MCAP log layout").
//!
//! Log time is simulation time in nanoseconds, never the wall clock. Per source (a plant:
//! `analytic`, `multibody`, `impulse`, ...):
//!
//! | topic              | schema                          | content                                     |
//! |--------------------|---------------------------------|---------------------------------------------|
//! | `/<source>/tf`     | `foxglove.FrameTransforms`      | `world` -> `<source>/<body>` for every body |
//! | `/<source>/scene`  | `foxglove.SceneUpdate`          | every body as a box, one colour per source  |
//! | `/<source>/state`  | `plantstate.PlantState`         | [`PlantState`]                              |
//! | `/compare/metrics` | `comparemetrics.CompareMetrics` | [`CompareMetrics`] (two or more sources)    |
//!
//! The first source is the reference (the analytic plant); its scene also carries a ghost
//! entity `desired` showing the object's box at the desired task pose (for the default task:
//! the desired attitude, the centre of mass at the desired position). A metadata record
//! `freefloat` holds the scenario name, the freefloat version, the git revision, the sources
//! and the settings (JSON); attachments hold `scenario.toml` and `report.json`.
//!
//! The file is written under a temporary name in the destination folder and renamed by
//! [`McapLog::finish`]; a log dropped without `finish` removes its temporary file, so a failed
//! run leaves neither a broken `.mcap` nor the temporary file.

use crate::compare::predicted_twist;
use crate::gjm::GjmWorkspace;
use crate::harness::Sample;
use crate::kinematics::{forward_kinematics, Kinematics};
use crate::model::{Shape, System};
use crate::momentum::system_com;
use crate::se3;
use foxglove::messages::{
    Color, CubePrimitive, FrameTransform, FrameTransforms, Pose, Quaternion, SceneEntity,
    SceneUpdate, Timestamp, Vector3 as FgVector3,
};
use foxglove::{
    Channel, Context, FoxgloveError, McapAttachment, McapCompression, McapWriteOptions,
    McapWriterHandle,
};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// Schema name of [`PlantState`] messages (`/<source>/state`).
pub const STATE_SCHEMA: &str = "plantstate.PlantState";
/// Schema name of [`CompareMetrics`] messages (`/compare/metrics`).
pub const METRICS_SCHEMA: &str = "comparemetrics.CompareMetrics";
/// Topic of the per-sample comparison.
pub const METRICS_TOPIC: &str = "/compare/metrics";
/// Name of the metadata record.
pub const METADATA_NAME: &str = "freefloat";
/// Name of the scenario attachment.
pub const SCENARIO_ATTACHMENT: &str = "scenario.toml";
/// Name of the report attachment.
pub const REPORT_ATTACHMENT: &str = "report.json";

/// Why a log could not be written or read. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// A file-system operation failed (create, write, sync, rename, read).
    #[error("{path}: cannot {action}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done.
        action: &'static str,
        /// The cause.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("{path}: MCAP writer: {action}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What was being done.
        action: &'static str,
        /// The cause.
        source: FoxgloveError,
    },
    /// The file is not a readable MCAP file.
    #[error("{path}: not a readable MCAP file: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: mcap::McapError,
    },
    /// A message could not be decoded.
    #[error("{path}: topic '{topic}': cannot decode message: {source}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The cause.
        source: StateDecodeError,
    },
    /// A topic is missing or is not of the kind asked for.
    #[error("{path}: topic '{topic}': {message}")]
    Topic {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// What is wrong.
        message: String,
    },
    /// The caller passed inconsistent arguments (no sources, duplicate names, sample count).
    #[error("{path}: {message}")]
    Usage {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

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
}

/// One plant's state at a sample, on `/<source>/state` (schema [`STATE_SCHEMA`]).
///
/// Protobuf field numbers follow declaration order (1 = `t`, ..., 12 = `sigma_min`); do not
/// reorder the fields.
#[derive(foxglove::Encode, Debug, Clone, Default, PartialEq)]
pub struct PlantState {
    /// Simulation time \[s\].
    pub t: f64,
    /// Position of the object's frame origin \[m\], world frame.
    pub object_position: [f64; 3],
    /// Attitude of the object, quaternion `(x, y, z, w)`.
    pub object_orientation: [f64; 4],
    /// Joint coordinates \[rad or m\].
    pub joint_angles: Vec<f64>,
    /// Joint rates the controller computed at this sample \[rad/s or m/s\].
    pub commanded_rates: Vec<f64>,
    /// Joint rates held over `[k, k+1)` \[rad/s or m/s\].
    pub applied_rates: Vec<f64>,
    /// Joint rates the plant actually had at the end of the interval (zeros at the last sample).
    pub joint_rates: Vec<f64>,
    /// Object twist `(v, w)` at the end of the interval: centre-of-mass velocity \[m/s\] and
    /// angular velocity \[rad/s\], world frame (zeros at the last sample).
    pub object_twist: [f64; 6],
    /// Total linear momentum P \[kg m/s\] at the end of the interval (zeros at the last sample).
    pub linear_momentum: [f64; 3],
    /// Total angular momentum L about the world origin \[kg m^2/s\] (zeros at the last sample).
    pub angular_momentum: [f64; 3],
    /// Task error `e(k)` in the task's rows (\[m\], \[rad\]); planar: `(x, y, theta)`.
    pub tracking_error: Vec<f64>,
    /// Smallest singular value of the J* the controller used.
    pub sigma_min: f64,
}

/// One non-reference source against the reference at a sample (nested in [`CompareMetrics`]).
///
/// Quantities that need the end-of-interval readings are NaN at the last sample.
#[derive(foxglove::Encode, Debug, Clone, Default, PartialEq)]
pub struct SourceMetrics {
    /// The source (plant) name.
    pub source: String,
    /// GJM prediction error `|twist - J* qdot|` [SI, m/s and rad/s combined].
    pub gjm_error: f64,
    /// GJM prediction error relative to `max(|twist|, 1e-9)`.
    pub gjm_relative_error: f64,
    /// Distance of the object's centre of mass from the reference's \[m\].
    pub position_divergence: f64,
    /// Attitude of the object against the reference's \[deg\].
    pub attitude_divergence_deg: f64,
    /// |P| \[kg m/s\].
    pub linear_momentum: f64,
    /// |L| about the system's centre of mass \[kg m^2/s\].
    pub angular_momentum: f64,
    /// Largest |actual - applied| joint rate \[rad/s or m/s\].
    pub motor_tracking: f64,
}

/// The per-sample comparison on `/compare/metrics` (schema [`METRICS_SCHEMA`]).
#[derive(foxglove::Encode, Debug, Clone, Default, PartialEq)]
pub struct CompareMetrics {
    /// Simulation time \[s\].
    pub t: f64,
    /// The reference source.
    pub reference: String,
    /// One entry per non-reference source, in source order.
    pub sources: Vec<SourceMetrics>,
}

/// Wire-compatible mirror of [`PlantState`] for decoding (tags in declaration order).
#[derive(Clone, PartialEq, prost::Message)]
struct PlantStateWire {
    #[prost(double, tag = "1")]
    t: f64,
    #[prost(double, repeated, tag = "2")]
    object_position: Vec<f64>,
    #[prost(double, repeated, tag = "3")]
    object_orientation: Vec<f64>,
    #[prost(double, repeated, tag = "4")]
    joint_angles: Vec<f64>,
    #[prost(double, repeated, tag = "5")]
    commanded_rates: Vec<f64>,
    #[prost(double, repeated, tag = "6")]
    applied_rates: Vec<f64>,
    #[prost(double, repeated, tag = "7")]
    joint_rates: Vec<f64>,
    #[prost(double, repeated, tag = "8")]
    object_twist: Vec<f64>,
    #[prost(double, repeated, tag = "9")]
    linear_momentum: Vec<f64>,
    #[prost(double, repeated, tag = "10")]
    angular_momentum: Vec<f64>,
    #[prost(double, repeated, tag = "11")]
    tracking_error: Vec<f64>,
    #[prost(double, tag = "12")]
    sigma_min: f64,
}

/// Why a `/<source>/state` payload could not be decoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateDecodeError {
    /// Not a valid protobuf message of this shape.
    #[error(transparent)]
    Wire(#[from] prost::DecodeError),
    /// A fixed-size field has the wrong number of values.
    #[error("field '{field}' has {found} values, expected {expected}")]
    Size {
        /// The field.
        field: &'static str,
        /// Values expected.
        expected: usize,
        /// Values found.
        found: usize,
    },
}

/// Decodes the payload of a `/<source>/state` message.
pub fn decode_state(data: &[u8]) -> Result<PlantState, StateDecodeError> {
    use prost::Message as _;
    let w = PlantStateWire::decode(data)?;
    fn arr<const N: usize>(field: &'static str, v: &[f64]) -> Result<[f64; N], StateDecodeError> {
        v.try_into().map_err(|_| StateDecodeError::Size {
            field,
            expected: N,
            found: v.len(),
        })
    }
    Ok(PlantState {
        t: w.t,
        object_position: arr("object_position", &w.object_position)?,
        object_orientation: arr("object_orientation", &w.object_orientation)?,
        joint_angles: w.joint_angles,
        commanded_rates: w.commanded_rates,
        applied_rates: w.applied_rates,
        joint_rates: w.joint_rates,
        object_twist: arr("object_twist", &w.object_twist)?,
        linear_momentum: arr("linear_momentum", &w.linear_momentum)?,
        angular_momentum: arr("angular_momentum", &w.angular_momentum)?,
        tracking_error: w.tracking_error,
        sigma_min: w.sigma_min,
    })
}

/// Colour of a source's boxes: analytic translucent blue, multibody opaque orange, impulse
/// green (slightly translucent so that it shows through the orange), others from a palette.
fn source_color(name: &str, index: usize) -> Color {
    let c = |r, g, b, a| Color { r, g, b, a };
    match name {
        "analytic" => c(0.2, 0.45, 1.0, 0.35),
        "multibody" => c(1.0, 0.55, 0.1, 1.0),
        "impulse" => c(0.2, 0.8, 0.3, 0.6),
        _ => [
            c(0.8, 0.2, 0.8, 0.6),
            c(0.2, 0.8, 0.8, 0.6),
            c(0.8, 0.8, 0.2, 0.6),
        ][index % 3],
    }
}

/// Colour of the ghost at the desired pose.
const DESIRED_COLOR: Color = Color {
    r: 0.85,
    g: 0.85,
    b: 0.85,
    a: 0.25,
};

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

fn box_of(shape: &Shape) -> (Vector3<f64>, Vector3<f64>) {
    match shape {
        Shape::Box { size, center } => (*size, *center),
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

/// The channels and reusable messages of one source.
struct SourceLog {
    tf: Channel<FrameTransforms>,
    scene: Channel<SceneUpdate>,
    state: Channel<PlantState>,
    tf_msg: FrameTransforms,
    scene_msg: SceneUpdate,
    state_msg: PlantState,
}

/// An MCAP log being written. See the [module documentation](self) for the layout.
pub struct McapLog {
    // The context must outlive the channels and the writer: they hold only weak references.
    _ctx: Arc<Context>,
    writer: Option<McapWriterHandle<BufWriter<File>>>,
    tmp_path: PathBuf,
    final_path: PathBuf,
    finished: bool,
    sys: System,
    sources: Vec<String>,
    logs: Vec<SourceLog>,
    metrics: Option<(Channel<CompareMetrics>, CompareMetrics)>,
    kin: Kinematics,
    ws: GjmWorkspace,
    last_t_ns: Option<u64>,
}

static TMP_COUNTER: AtomicUsize = AtomicUsize::new(0);

impl McapLog {
    /// Starts a log that [`finish`](Self::finish) will place at `path`, for the system `sys`
    /// and the sources `sources` (the first is the reference). Writes the metadata record
    /// and attaches the scenario text.
    ///
    /// The data go to a temporary file `.<name>.tmp-<pid>-<n>` in `path`'s folder.
    pub fn create(
        path: &Path,
        sys: &System,
        sources: &[&str],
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
            if s.is_empty() || s.contains('/') {
                return Err(usage(format!(
                    "source name '{s}' must be non-empty and contain no '/'"
                )));
            }
            if *s == "compare" {
                return Err(usage(
                    "source name 'compare' is reserved for /compare/metrics".into(),
                ));
            }
            if sources[..i].contains(s) {
                return Err(usage(format!("source '{s}' is listed twice")));
            }
        }
        let name = path
            .file_name()
            .ok_or_else(|| usage("the log path has no file name".into()))?
            .to_string_lossy()
            .into_owned();
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let tmp_path = dir.join(format!(
            ".{name}.tmp-{}-{}",
            std::process::id(),
            TMP_COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let file = File::create(&tmp_path).map_err(|source| LogError::Io {
            path: tmp_path.clone(),
            action: "create the temporary log file",
            source,
        })?;
        let opts = McapWriteOptions::new()
            .compression(Some(McapCompression::Zstd))
            .use_chunks(true)
            .chunk_size(Some(McapWriteOptions::DEFAULT_CHUNK_SIZE))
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
                let _ = std::fs::remove_file(&tmp_path);
                return Err(LogError::Write {
                    path: tmp_path,
                    action: "start",
                    source,
                });
            }
        };

        let logs = sources
            .iter()
            .enumerate()
            .map(|(i, s)| SourceLog::new(&ctx, sys, s, i))
            .collect();
        let metrics = (sources.len() >= 2).then(|| {
            let msg = CompareMetrics {
                t: 0.0,
                reference: sources[0].to_string(),
                sources: sources[1..]
                    .iter()
                    .map(|s| SourceMetrics {
                        source: s.to_string(),
                        ..Default::default()
                    })
                    .collect(),
            };
            (
                ctx.channel_builder(METRICS_TOPIC).build::<CompareMetrics>(),
                msg,
            )
        });

        let log = McapLog {
            _ctx: ctx,
            writer: Some(writer),
            tmp_path,
            final_path: path.to_path_buf(),
            finished: false,
            sys: sys.clone(),
            sources: sources.iter().map(|s| s.to_string()).collect(),
            logs,
            metrics,
            kin: Kinematics::new(sys),
            ws: GjmWorkspace::new(sys),
            last_t_ns: None,
        };
        // On error `log` drops here and removes the temporary file.
        let md: BTreeMap<String, String> = [
            ("scenario", meta.scenario.clone()),
            ("version", meta.version.clone()),
            ("git_revision", meta.git_revision.clone()),
            ("sources", sources.join(",")),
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

    /// The path the finished log will have.
    pub fn path(&self) -> &Path {
        &self.final_path
    }

    /// The temporary file being written.
    pub fn temp_path(&self) -> &Path {
        &self.tmp_path
    }

    fn with_writer(
        &self,
        action: &'static str,
        f: impl FnOnce(&McapWriterHandle<BufWriter<File>>) -> Result<(), FoxgloveError>,
    ) -> Result<(), LogError> {
        let w = self.writer.as_ref().ok_or_else(|| LogError::Usage {
            path: self.tmp_path.clone(),
            message: "the log is already closed".into(),
        })?;
        f(w).map_err(|source| LogError::Write {
            path: self.tmp_path.clone(),
            action,
            source,
        })
    }

    /// Logs sample `k` at simulation time `t` \[s\]: `samples[i]` belongs to the `i`-th source
    /// given to [`create`](Self::create). Writes `/<source>/tf`, `/<source>/scene` and
    /// `/<source>/state` for each source and, with two or more sources, `/compare/metrics`,
    /// all at log time `round(t * 1e9)` ns, which must increase from call to call.
    ///
    /// Write errors of the MCAP sink surface at [`finish`](Self::finish).
    pub fn log_step(&mut self, k: usize, t: f64, samples: &[&Sample]) -> Result<(), LogError> {
        if samples.len() != self.sources.len() {
            return Err(LogError::Usage {
                path: self.final_path.clone(),
                message: format!(
                    "log_step got {} samples for {} sources ({})",
                    samples.len(),
                    self.sources.len(),
                    self.sources.join(", ")
                ),
            });
        }
        if !(t.is_finite() && t >= 0.0) {
            return Err(LogError::Usage {
                path: self.final_path.clone(),
                message: format!("log time must be finite and non-negative, got {t}"),
            });
        }
        let t_ns = (t * 1e9).round() as u64;
        if let Some(last) = self.last_t_ns {
            if t_ns <= last {
                return Err(LogError::Usage {
                    path: self.final_path.clone(),
                    message: format!(
                        "sample {k}: log time {t_ns} ns does not follow the previous {last} ns"
                    ),
                });
            }
        }
        self.last_t_ns = Some(t_ns);
        let ts = sim_timestamp(t_ns);
        for (i, sample) in samples.iter().enumerate() {
            forward_kinematics(&self.sys, &sample.state, &mut self.kin);
            let log = &mut self.logs[i];
            log.write(&self.sys, &self.kin, sample, t, t_ns, ts, i == 0);
        }
        if let Some((channel, msg)) = &mut self.metrics {
            msg.t = t;
            let com = Point3::from(self.sys.bodies[0].com);
            let reference = samples[0];
            let ref_com = reference.state.root.transform_point(&com);
            for (m, sample) in msg.sources.iter_mut().zip(&samples[1..]) {
                let dp = (sample.state.root.transform_point(&com) - ref_com).norm();
                let dr = se3::log(
                    &(reference.state.root.rotation * sample.state.root.rotation.inverse()),
                )
                .norm();
                m.position_divergence = dp;
                m.attitude_divergence_deg = dr.to_degrees();
                match &sample.readings {
                    Some(r) => {
                        // predicted_twist leaves the kinematics of r.state in ws.kin.
                        let pred =
                            predicted_twist(&self.sys, &r.state, &r.joint_rates, &mut self.ws);
                        let actual = r.object_twist.to_vector();
                        let err = (actual - pred).norm();
                        m.gjm_error = err;
                        m.gjm_relative_error = err / actual.norm().max(1e-9);
                        let rg = system_com(&self.sys, &self.ws.kin);
                        m.linear_momentum = r.momentum.linear.norm();
                        m.angular_momentum =
                            (r.momentum.angular - rg.cross(&r.momentum.linear)).norm();
                        m.motor_tracking = r
                            .joint_rates
                            .iter()
                            .zip(sample.applied.iter())
                            .map(|(a, b)| (a - b).abs())
                            .fold(0.0, f64::max);
                    }
                    None => {
                        m.gjm_error = f64::NAN;
                        m.gjm_relative_error = f64::NAN;
                        m.linear_momentum = f64::NAN;
                        m.angular_momentum = f64::NAN;
                        m.motor_tracking = f64::NAN;
                    }
                }
            }
            channel.log_with_time(msg, t_ns);
        }
        Ok(())
    }

    /// Attaches `report_json` as `report.json`, closes the file (summary, indexes), syncs it
    /// to disk and renames it to its final path, which it returns. On error the temporary
    /// file is removed.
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
            path: self.tmp_path.clone(),
            message: "the log is already closed".into(),
        })?;
        let bufw = writer.close().map_err(|source| LogError::Write {
            path: self.tmp_path.clone(),
            action: "close",
            source,
        })?;
        let file = bufw.into_inner().map_err(|e| LogError::Io {
            path: self.tmp_path.clone(),
            action: "flush the log",
            source: e.into_error(),
        })?;
        file.sync_all().map_err(|source| LogError::Io {
            path: self.tmp_path.clone(),
            action: "sync the log to disk",
            source,
        })?;
        drop(file);
        std::fs::rename(&self.tmp_path, &self.final_path).map_err(|source| LogError::Io {
            path: self.final_path.clone(),
            action: "rename the temporary log into place",
            source,
        })?;
        self.finished = true;
        // Make the rename durable; not every file system supports syncing a directory.
        if let Some(dir) = self.final_path.parent() {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(self.final_path.clone())
    }
}

impl Drop for McapLog {
    /// A log dropped before [`McapLog::finish`] completed removes its temporary file.
    fn drop(&mut self) {
        if !self.finished {
            drop(self.writer.take());
            let _ = std::fs::remove_file(&self.tmp_path);
        }
    }
}

impl fmt::Debug for McapLog {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("McapLog")
            .field("path", &self.final_path)
            .field("tmp_path", &self.tmp_path)
            .field("sources", &self.sources)
            .finish_non_exhaustive()
    }
}

impl SourceLog {
    fn new(ctx: &Arc<Context>, sys: &System, source: &str, index: usize) -> Self {
        let color = source_color(source, index);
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
        let cubes = |color: Color| -> Vec<CubePrimitive> {
            sys.bodies
                .iter()
                .map(|b| CubePrimitive {
                    pose: None,
                    size: Some(fg_vec(&box_of(&b.shape).0)),
                    color: Some(color),
                })
                .collect()
        };
        let mut entities = vec![SceneEntity {
            frame_id: "world".into(),
            id: source.to_string(),
            cubes: cubes(color),
            ..Default::default()
        }];
        if index == 0 {
            entities.push(SceneEntity {
                frame_id: "world".into(),
                id: "desired".into(),
                cubes: vec![CubePrimitive {
                    pose: None,
                    size: Some(fg_vec(&box_of(&sys.bodies[0].shape).0)),
                    color: Some(DESIRED_COLOR),
                }],
                ..Default::default()
            });
        }
        Self {
            tf: ctx
                .channel_builder(format!("/{source}/tf"))
                .build::<FrameTransforms>(),
            scene: ctx
                .channel_builder(format!("/{source}/scene"))
                .build::<SceneUpdate>(),
            state: ctx
                .channel_builder(format!("/{source}/state"))
                .build::<PlantState>(),
            tf_msg,
            scene_msg: SceneUpdate {
                deletions: Vec::new(),
                entities,
            },
            state_msg: PlantState::default(),
        }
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

        let entity = &mut self.scene_msg.entities[0];
        entity.timestamp = Some(ts);
        for ((cube, pose), body) in entity.cubes.iter_mut().zip(&kin.pose).zip(&sys.bodies) {
            let (_, center) = box_of(&body.shape);
            let c = pose * nalgebra::Translation3::from(center);
            cube.pose = Some(fg_pose(&c));
        }
        if reference {
            // The object's box at the desired pose: the object placed so that it stands to the
            // desired task frame as it stands to the actual one. For the default task (the
            // object's centre of mass and attitude) that is the desired attitude with the
            // centre of mass at the desired position.
            let task =
                |p: &crate::control::TaskPose| Isometry3::from_parts(p.position.into(), p.attitude);
            let (_, center) = box_of(&sys.bodies[0].shape);
            let ghost_pose = task(&sample.desired)
                * task(&sample.actual).inverse()
                * kin.pose[0]
                * nalgebra::Translation3::from(center);
            let ghost = &mut self.scene_msg.entities[1];
            ghost.timestamp = Some(ts);
            ghost.cubes[0].pose = Some(fg_pose(&ghost_pose));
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
        self.state.log_with_time(&self.state_msg, t_ns);
    }
}

// ---------------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------------

/// One channel of a log.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    /// Topic.
    pub topic: String,
    /// Schema name (empty if the channel has no schema).
    pub schema_name: String,
    /// Schema encoding (`protobuf`).
    pub schema_encoding: String,
    /// Message encoding (`protobuf`).
    pub message_encoding: String,
    /// Number of messages.
    pub message_count: u64,
}

/// One attachment of a log.
#[derive(Debug, Clone, PartialEq)]
pub struct AttachmentInfo {
    /// Name, e.g. `report.json`.
    pub name: String,
    /// Media type.
    pub media_type: String,
    /// Size \[bytes\].
    pub size: usize,
}

/// A headline figure of the attached report.
#[derive(Debug, Clone, PartialEq)]
pub struct Headline {
    /// The plant, or `comparison`.
    pub plant: String,
    /// The figure's name.
    pub figure: String,
    /// Its value.
    pub value: f64,
    /// Its unit.
    pub unit: String,
}

/// What [`inspect`] finds in a log.
#[derive(Debug, Clone, PartialEq)]
pub struct Inspection {
    /// The file.
    pub path: PathBuf,
    /// File size \[bytes\].
    pub size: u64,
    /// Whether the file has a summary section (a complete file does).
    pub has_summary: bool,
    /// Channels, by topic.
    pub channels: Vec<ChannelInfo>,
    /// Total number of messages.
    pub message_count: u64,
    /// Log time of the first and the last message \[s\] (`None` without messages).
    pub time_span: Option<(f64, f64)>,
    /// Metadata records: name and key/values.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Attachments.
    pub attachments: Vec<AttachmentInfo>,
    /// Headline figures of the attached `report.json` (per plant: names containing `gjm`,
    /// `momentum_drift`, `divergence` or `final_attitude_error`; every comparison figure).
    pub headlines: Vec<Headline>,
}

fn read_file(path: &Path) -> Result<Vec<u8>, LogError> {
    std::fs::read(path).map_err(|source| LogError::Io {
        path: path.to_path_buf(),
        action: "read the log",
        source,
    })
}

fn headline_figures(report: &serde_json::Value) -> Vec<Headline> {
    const KEYS: [&str; 4] = [
        "gjm",
        "momentum_drift",
        "divergence",
        "final_attitude_error",
    ];
    let mut out = Vec::new();
    let mut push = |plant: &str, name: &str, fig: &serde_json::Value| {
        out.push(Headline {
            plant: plant.to_string(),
            figure: name.to_string(),
            value: fig
                .get("value")
                .and_then(|v| v.as_f64())
                .unwrap_or(f64::NAN),
            unit: fig
                .get("unit")
                .and_then(|v| v.as_str())
                .unwrap_or("")
                .to_string(),
        });
    };
    if let Some(plants) = report.get("plants").and_then(|p| p.as_object()) {
        for (plant, figs) in plants {
            if let Some(figs) = figs.as_object() {
                for (name, fig) in figs {
                    if KEYS.iter().any(|k| name.contains(k)) {
                        push(plant, name, fig);
                    }
                }
            }
        }
    }
    if let Some(figs) = report.get("comparison").and_then(|p| p.as_object()) {
        for (name, fig) in figs {
            push("comparison", name, fig);
        }
    }
    out
}

/// Reads a log's channels, message counts, time span, metadata, attachments and the headline
/// figures of its `report.json`. A file without a summary section (an interrupted write) is
/// scanned record by record instead.
pub fn inspect(path: &Path) -> Result<Inspection, LogError> {
    let buf = read_file(path)?;
    let read_err = |source| LogError::Read {
        path: path.to_path_buf(),
        source,
    };
    let summary = mcap::Summary::read(&buf).ok().flatten();
    let mut channels: BTreeMap<String, ChannelInfo> = BTreeMap::new();
    let info = |c: &mcap::Channel<'_>, n: u64| ChannelInfo {
        topic: c.topic.clone(),
        schema_name: c
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default(),
        schema_encoding: c
            .schema
            .as_ref()
            .map(|s| s.encoding.clone())
            .unwrap_or_default(),
        message_encoding: c.message_encoding.clone(),
        message_count: n,
    };
    let mut metadata = Vec::new();
    let mut attachments = Vec::new();
    let mut report: Option<Vec<u8>> = None;
    let (message_count, time_span, has_summary) = match summary
        .as_ref()
        .and_then(|s| s.stats.as_ref().map(|st| (s, st)))
    {
        Some((s, st)) => {
            for c in s.channels.values() {
                let n = st.channel_message_counts.get(&c.id).copied().unwrap_or(0);
                channels.insert(c.topic.clone(), info(c, n));
            }
            for mi in &s.metadata_indexes {
                let m = mcap::read::metadata(&buf, mi).map_err(read_err)?;
                metadata.push((m.name, m.metadata));
            }
            for ai in &s.attachment_indexes {
                let a = mcap::read::attachment(&buf, ai).map_err(read_err)?;
                if a.name == REPORT_ATTACHMENT {
                    report = Some(a.data.to_vec());
                }
                attachments.push(AttachmentInfo {
                    name: a.name,
                    media_type: a.media_type,
                    size: a.data.len(),
                });
            }
            let span = (st.message_count > 0).then_some((
                st.message_start_time as f64 * 1e-9,
                st.message_end_time as f64 * 1e-9,
            ));
            (st.message_count, span, true)
        }
        None => {
            let (mut n, mut t0, mut t1) = (0u64, u64::MAX, 0u64);
            for m in mcap::MessageStream::new(&buf).map_err(read_err)? {
                let m = m.map_err(read_err)?;
                n += 1;
                t0 = t0.min(m.log_time);
                t1 = t1.max(m.log_time);
                channels
                    .entry(m.channel.topic.clone())
                    .or_insert_with(|| info(&m.channel, 0))
                    .message_count += 1;
            }
            for r in mcap::read::LinearReader::new(&buf).map_err(read_err)? {
                match r.map_err(read_err)? {
                    mcap::records::Record::Metadata(m) => metadata.push((m.name, m.metadata)),
                    mcap::records::Record::Attachment { header, data, .. } => {
                        if header.name == REPORT_ATTACHMENT {
                            report = Some(data.to_vec());
                        }
                        attachments.push(AttachmentInfo {
                            name: header.name,
                            media_type: header.media_type,
                            size: data.len(),
                        });
                    }
                    _ => {}
                }
            }
            let span = (n > 0).then_some((t0 as f64 * 1e-9, t1 as f64 * 1e-9));
            (n, span, false)
        }
    };
    let headlines = report
        .and_then(|r| serde_json::from_slice::<serde_json::Value>(&r).ok())
        .map(|v| headline_figures(&v))
        .unwrap_or_default();
    Ok(Inspection {
        path: path.to_path_buf(),
        size: buf.len() as u64,
        has_summary,
        channels: channels.into_values().collect(),
        message_count,
        time_span,
        metadata,
        attachments,
        headlines,
    })
}

impl fmt::Display for Inspection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} ({} bytes)", self.path.display(), self.size)?;
        if !self.has_summary {
            writeln!(
                f,
                "  warning: no summary section (incomplete file); scanned linearly"
            )?;
        }
        match self.time_span {
            Some((a, b)) => writeln!(
                f,
                "  {} messages, log time {a:.6} s .. {b:.6} s ({:.6} s)",
                self.message_count,
                b - a
            )?,
            None => writeln!(f, "  no messages")?,
        }
        writeln!(f, "\nchannels")?;
        let w = self
            .channels
            .iter()
            .map(|c| c.topic.len())
            .max()
            .unwrap_or(5)
            .max(5);
        let ws = self
            .channels
            .iter()
            .map(|c| c.schema_name.len())
            .max()
            .unwrap_or(6)
            .max(6);
        writeln!(
            f,
            "  {:<w$}  {:<ws$}  {:<10} {:>8}",
            "topic", "schema", "encoding", "messages"
        )?;
        for c in &self.channels {
            let enc = if c.schema_encoding == c.message_encoding {
                c.message_encoding.clone()
            } else {
                format!("{}/{}", c.schema_encoding, c.message_encoding)
            };
            writeln!(
                f,
                "  {:<w$}  {:<ws$}  {:<10} {:>8}",
                c.topic, c.schema_name, enc, c.message_count
            )?;
        }
        for (name, kv) in &self.metadata {
            writeln!(f, "\nmetadata '{name}'")?;
            for (k, v) in kv {
                writeln!(f, "  {k} = {v}")?;
            }
        }
        writeln!(f, "\nattachments")?;
        if self.attachments.is_empty() {
            writeln!(f, "  (none)")?;
        }
        for a in &self.attachments {
            writeln!(f, "  {} ({}, {} bytes)", a.name, a.media_type, a.size)?;
        }
        if !self.headlines.is_empty() {
            writeln!(f, "\nreport headlines")?;
            let wp = self
                .headlines
                .iter()
                .map(|h| h.plant.len())
                .max()
                .unwrap_or(0);
            let wf = self
                .headlines
                .iter()
                .map(|h| h.figure.len())
                .max()
                .unwrap_or(0);
            for h in &self.headlines {
                writeln!(
                    f,
                    "  {:<wp$}  {:<wf$}  {:>14} {}",
                    h.plant,
                    h.figure,
                    crate::report::fmt_num(h.value),
                    h.unit
                )?;
            }
        }
        Ok(())
    }
}

/// Writes the `/<source>/state` channel `topic` of the log at `path` as CSV to `out`: a header
/// (`t, x, y, z, qx, qy, qz, qw, q0.., commanded0.., applied0.., rate0.., vx, vy, vz, wx, wy,
/// wz, px, py, pz, lx, ly, lz, e0.., sigma_min`) and one row per message, in log-time order.
/// Returns the number of rows. Fails, naming the topic, if it is absent or not a state topic.
pub fn dump_csv(path: &Path, topic: &str, out: &mut dyn std::io::Write) -> Result<usize, LogError> {
    let buf = read_file(path)?;
    let read_err = |source| LogError::Read {
        path: path.to_path_buf(),
        source,
    };
    let topic_err = |message: String| LogError::Topic {
        path: path.to_path_buf(),
        topic: topic.to_string(),
        message,
    };
    let io_err = |source| LogError::Io {
        path: PathBuf::from("<csv output>"),
        action: "write CSV",
        source,
    };
    // Find the channel (from the summary, or by scanning).
    let mut topics: BTreeMap<String, String> = BTreeMap::new();
    match mcap::Summary::read(&buf).ok().flatten() {
        Some(s) => {
            for c in s.channels.values() {
                let schema = c
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default();
                topics.insert(c.topic.clone(), schema);
            }
        }
        None => {
            for m in mcap::MessageStream::new(&buf).map_err(read_err)? {
                let m = m.map_err(read_err)?;
                let schema = m
                    .channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default();
                topics.entry(m.channel.topic.clone()).or_insert(schema);
            }
        }
    }
    match topics.get(topic) {
        None => {
            let state: Vec<&str> = topics
                .iter()
                .filter(|(_, s)| s.as_str() == STATE_SCHEMA)
                .map(|(t, _)| t.as_str())
                .collect();
            return Err(topic_err(format!(
                "no such topic in the log; state topics are: {}",
                if state.is_empty() {
                    "(none)".to_string()
                } else {
                    state.join(", ")
                }
            )));
        }
        Some(schema) if schema != STATE_SCHEMA => {
            return Err(topic_err(format!(
                "is a '{schema}' channel, not a plant state ({STATE_SCHEMA}); \
                 CSV export reads /<source>/state topics"
            )));
        }
        Some(_) => {}
    }
    let mut rows = 0usize;
    let mut line = String::new();
    for m in mcap::MessageStream::new(&buf).map_err(read_err)? {
        let m = m.map_err(read_err)?;
        if m.channel.topic != topic {
            continue;
        }
        let s = decode_state(&m.data).map_err(|source| LogError::Decode {
            path: path.to_path_buf(),
            topic: topic.to_string(),
            source,
        })?;
        if rows == 0 {
            let mut h: Vec<String> = ["t", "x", "y", "z", "qx", "qy", "qz", "qw"]
                .iter()
                .map(|s| s.to_string())
                .collect();
            let n = s.joint_angles.len();
            h.extend((0..n).map(|i| format!("q{i}")));
            h.extend((0..s.commanded_rates.len()).map(|i| format!("commanded{i}")));
            h.extend((0..s.applied_rates.len()).map(|i| format!("applied{i}")));
            h.extend((0..s.joint_rates.len()).map(|i| format!("rate{i}")));
            h.extend(
                [
                    "vx", "vy", "vz", "wx", "wy", "wz", "px", "py", "pz", "lx", "ly", "lz",
                ]
                .iter()
                .map(|s| s.to_string()),
            );
            h.extend((0..s.tracking_error.len()).map(|i| format!("e{i}")));
            h.push("sigma_min".into());
            writeln!(out, "{}", h.join(",")).map_err(io_err)?;
        }
        line.clear();
        let mut push = |x: f64| {
            use std::fmt::Write as _;
            if !line.is_empty() {
                line.push(',');
            }
            let _ = write!(line, "{x:?}");
        };
        push(s.t);
        s.object_position.iter().for_each(|&x| push(x));
        s.object_orientation.iter().for_each(|&x| push(x));
        s.joint_angles.iter().for_each(|&x| push(x));
        s.commanded_rates.iter().for_each(|&x| push(x));
        s.applied_rates.iter().for_each(|&x| push(x));
        s.joint_rates.iter().for_each(|&x| push(x));
        s.object_twist.iter().for_each(|&x| push(x));
        s.linear_momentum.iter().for_each(|&x| push(x));
        s.angular_momentum.iter().for_each(|&x| push(x));
        s.tracking_error.iter().for_each(|&x| push(x));
        push(s.sigma_min);
        writeln!(out, "{line}").map_err(io_err)?;
        rows += 1;
    }
    Ok(rows)
}
