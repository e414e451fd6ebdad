//! Reading logs back: `freefloat inspect` (channels, counts, time span, metadata,
//! attachments, the report's headline figures), from a checked scan of the whole file.

use super::scan::{self, FileSource, ScanStats, Source, Truncation};
use super::write::REPORT_ATTACHMENT;
use super::LogError;
use crate::analysis::{FigureId, FIGURES};
use crate::output::report::fmt_num;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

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
    pub size: u64,
}

/// A headline figure of the attached report.
#[derive(Debug, Clone, PartialEq)]
pub struct Headline {
    /// The plant.
    pub plant: String,
    /// The figure.
    pub figure: FigureId,
    /// Its value.
    pub value: f64,
}

/// What [`inspect`] finds in a log.
#[derive(Debug, Clone, PartialEq)]
pub struct Inspection {
    /// The file.
    pub path: PathBuf,
    /// File size \[bytes\].
    pub size: u64,
    /// Whether the file has a summary section, checked against the data (a complete file
    /// does).
    pub has_summary: bool,
    /// Where the file ends early and what was lost, when it was cut short (an interrupted
    /// write); everything else describes the complete records before the cut.
    pub truncation: Option<Truncation>,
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
    /// The headline figures (the registry's) of the attached `report.json`, per plant.
    pub headlines: Vec<Headline>,
}

/// A log opened for a scan: a regular file (never a device or a FIFO), of any size: the scan
/// streams it ([`scan`]'s bounds hold whatever its size), and reads nothing past the magic of
/// a file that does not start with it.
pub(super) fn open_log(path: &Path) -> Result<FileSource, LogError> {
    use crate::scenario::read::open_regular;
    let (file, size) = open_regular(path, "log").map_err(|source| LogError::Io {
        path: path.to_path_buf(),
        action: "read the log",
        source,
    })?;
    Ok(FileSource::new(file, size))
}

fn headline_figures(report: &serde_json::Value) -> Vec<Headline> {
    let mut out = Vec::new();
    if let Some(plants) = report.get("plants").and_then(|p| p.as_object()) {
        for (plant, figs) in plants {
            for def in FIGURES.iter().filter(|d| d.headline) {
                let Some(fig) = figs.get(def.name) else {
                    continue;
                };
                out.push(Headline {
                    plant: plant.clone(),
                    figure: def.id,
                    value: fig
                        .get("value")
                        .and_then(|v| v.as_f64())
                        .unwrap_or(f64::NAN),
                });
            }
        }
    }
    out
}

/// Reads a log's channels, message counts, time span, metadata, attachments and the headline
/// figures of its `report.json`, from a checked scan of the whole file ([`scan`]):
/// a damaged file is an error naming what is wrong and where; a file cut short (an interrupted
/// write) gives what its complete records hold and says, in
/// [`truncation`](Inspection::truncation), where it ends and what was lost.
pub fn inspect(path: &Path) -> Result<Inspection, LogError> {
    inspect_source(path, &open_log(path)?)
}

/// [`inspect`] of a log already in memory; `path` names it in errors.
pub fn inspect_bytes(path: &Path, buf: &[u8]) -> Result<Inspection, LogError> {
    inspect_source(path, buf)
}

fn inspect_source<S: Source + ?Sized>(path: &Path, src: &S) -> Result<Inspection, LogError> {
    let scan = scan::scan(path, src, &mut |_, _, _| Ok(()), &mut ScanStats::default())?;
    let mut channels: BTreeMap<String, ChannelInfo> = BTreeMap::new();
    for c in scan.channels.values() {
        let ch = &c.channel;
        channels
            .entry(ch.topic.clone())
            .or_insert_with(|| ChannelInfo {
                topic: ch.topic.clone(),
                schema_name: ch
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                schema_encoding: ch
                    .schema
                    .as_ref()
                    .map(|s| s.encoding.clone())
                    .unwrap_or_default(),
                message_encoding: ch.message_encoding.clone(),
                message_count: 0,
            })
            .message_count += c.message_count;
    }
    let mut report = None;
    let attachments = scan
        .attachments
        .iter()
        .map(|a| {
            if a.header.name == REPORT_ATTACHMENT {
                report = a.data.as_deref();
            }
            AttachmentInfo {
                name: a.header.name.clone(),
                media_type: a.header.media_type.clone(),
                size: a.size,
            }
        })
        .collect();
    let headlines = report
        .and_then(|r| serde_json::from_slice::<serde_json::Value>(r).ok())
        .map(|v| headline_figures(&v))
        .unwrap_or_default();
    Ok(Inspection {
        path: path.to_path_buf(),
        size: scan.file_size,
        has_summary: scan.has_summary,
        truncation: scan.truncation,
        channels: channels.into_values().collect(),
        message_count: scan.message_count,
        time_span: scan
            .log_time
            .map(|(a, b)| (a as f64 * 1e-9, b as f64 * 1e-9)),
        metadata: scan
            .metadata
            .into_iter()
            .map(|m| (m.name, m.metadata))
            .collect(),
        attachments,
        headlines,
    })
}

impl fmt::Display for Inspection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} ({} bytes)", self.path.display(), self.size)?;
        match &self.truncation {
            Some(t) => writeln!(f, "  warning: {t}")?,
            None if !self.has_summary => {
                writeln!(f, "  warning: no summary section; scanned record by record")?
            }
            None => {}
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
                .map(|h| h.figure.name().len())
                .max()
                .unwrap_or(0);
            for h in &self.headlines {
                writeln!(
                    f,
                    "  {:<wp$}  {:<wf$}  {:>14} {}",
                    h.plant,
                    h.figure.name(),
                    fmt_num(h.value),
                    h.figure.unit()
                )?;
            }
        }
        Ok(())
    }
}
