//! MCAP logs of a run, one file per run, readable by Foxglove/Lichtblick (`shared/DESIGN.md`,
//! "MCAP log layout"): the message schemas declared once ([`schema`]), the writer
//! ([`write`](mod@write)), `inspect` ([`read`]) and CSV export ([`csv`]), both standing on
//! [`scan`], the checked record-by-record reading of a whole file.
//!
//! Log time is simulation time in nanoseconds, never the wall clock. Per source (a plant:
//! `analytic`, `multibody`, `impulse`, ...):
//!
//! | topic              | schema                          | content                                     |
//! |--------------------|---------------------------------|---------------------------------------------|
//! | `/display/tf`      | `foxglove.FrameTransforms`      | `world` -> `display/<source>` (the display offsets) and `display/view` (constant) |
//! | `/<source>/tf`     | `foxglove.FrameTransforms`      | `world` -> `<source>/<body>` for every body |
//! | `/<source>/scene`  | `foxglove.SceneUpdate`          | every body's visuals, one colour per source, in `display/<source>` |
//! | `/<source>/state`  | `plantstate.PlantState`         | [`PlantState`]                              |
//! | `/<source>/state/plot` | `plantstate.PlantState`     | every [`PLOT_STRIDE`]-th state, for the viewer's plots |
//! | `/compare/metrics` | `comparemetrics.CompareMetrics` | [`CompareMetrics`] (two or more sources)    |
//! | `/compare/metrics/plot` | `comparemetrics.CompareMetrics` | every [`PLOT_STRIDE`]-th comparison, for the viewer's plots |
//!
//! The first source is the reference (the analytic plant); its scene also carries a ghost
//! entity `desired` showing the object at the desired task pose. The scene entities' poses are
//! the true world poses, in the frame `display/<source>`: `world` itself for the reference,
//! shifted along z for each engine so that the models, which agree to micrometres, can be told
//! apart ([`write::DisplayOffsets`]; the offsets are for display only). A metadata record
//! `freefloat` holds the scenario name, the freefloat version, the git revision, the sources
//! and the settings (JSON); attachments hold `scenario.toml` and `report.json`.

pub mod csv;
pub mod read;
pub mod scan;
pub mod schema;
pub mod write;

pub use csv::{dump_csv, dump_csv_bytes, CsvDump};
pub use read::{inspect, inspect_bytes, AttachmentInfo, ChannelInfo, Headline, Inspection};
pub use scan::{Damage, Truncation};
pub use schema::{
    CompareMetrics, DecodeError, Message, PlantState, SourceMetrics, METRICS_PLOT_TOPIC,
    METRICS_SCHEMA, METRICS_TOPIC, PLOT_STRIDE, STATE_SCHEMA,
};
pub use write::{
    display_frame, source_metrics, write_job_log, DisplayOffsets, LogMeta, McapLog,
    CAMERA_DISTANCE, CAMERA_FOVY_DEG, CAMERA_PHI_DEG, DISPLAY_TOPIC, METADATA_NAME,
    REPORT_ATTACHMENT, SCENARIO_ATTACHMENT, VIEW_FRAME,
};

use std::path::PathBuf;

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
        source: foxglove::FoxgloveError,
    },
    /// The file is damaged, or is not an MCAP file: what is wrong and where.
    #[error("{path}: damaged log: {damage}")]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        damage: Damage,
    },
    /// A message could not be decoded.
    #[error("{path}: topic '{topic}': cannot decode message: {source}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The cause.
        source: DecodeError,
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
    /// Writing stopped on an interrupt; no file was left.
    #[error("{path}: interrupted while writing the log: no log written")]
    Interrupted {
        /// The file.
        path: PathBuf,
    },
}

/// Decodes the payload of a `/<source>/state` message.
pub fn decode_state(data: &[u8]) -> Result<PlantState, DecodeError> {
    PlantState::decode(data)
}
