//! A channel of the log's own schemas as CSV: a header from the message declaration's columns
//! and one row per message, in log-time order.
//!
//! The rows come from a checked scan of the whole file ([`scan`]), and nothing is
//! written before the scan has ended: a damaged file gives an error and no rows, never numbers
//! from a corrupted chunk; a file cut short gives the rows of its complete chunks and says so.

use super::read::open_log;
use super::scan::{self, ScanStats, Source, Truncation};
use super::schema::{CompareMetrics, Message, PlantState, METRICS_SCHEMA, STATE_SCHEMA};
use super::LogError;
use crate::output::csv::line;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The schemas CSV export reads.
const CSV_SCHEMAS: [&str; 2] = [STATE_SCHEMA, METRICS_SCHEMA];

/// What [`dump_csv`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvDump {
    /// Rows written (the header not counted).
    pub rows: usize,
    /// Where the file ends early and what was lost, when it was cut short: the rows are then
    /// those of its complete chunks. The caller should show it as a warning.
    pub truncation: Option<Truncation>,
}

/// Writes the channel `topic` of the log at `path` as CSV to `out`: a header and one row per
/// message, in log-time order. A `/<source>/state` channel gives `t, x, y, z, qx, qy, qz, qw,
/// q0.., commanded0.., applied0.., rate0.., vx, vy, vz, wx, wy, wz, px, py, pz, lx, ly, lz,
/// e0.., sigma_min, attitude_error_deg`; `/compare/metrics` gives `t, reference` and each
/// engine's `sources[i].<field>`; text fields are quoted where CSV needs it. Fails, naming the topic, if it is absent or of another schema; fails,
/// writing nothing, if the file is damaged; fails if `out` cannot be written or flushed.
pub fn dump_csv(
    path: &Path,
    topic: &str,
    out: &mut dyn std::io::Write,
) -> Result<CsvDump, LogError> {
    dump_csv_source(path, &open_log(path)?, topic, out)
}

/// [`dump_csv`] of a log already in memory; `path` names it in errors.
pub fn dump_csv_bytes(
    path: &Path,
    buf: &[u8],
    topic: &str,
    out: &mut dyn std::io::Write,
) -> Result<CsvDump, LogError> {
    dump_csv_source(path, buf, topic, out)
}

fn dump_csv_source<S: Source + ?Sized>(
    path: &Path,
    src: &S,
    topic: &str,
    out: &mut dyn std::io::Write,
) -> Result<CsvDump, LogError> {
    let decode_err = |source| LogError::Decode {
        path: path.to_path_buf(),
        topic: topic.to_string(),
        source,
    };
    // Rows (log time, text) of the topic's messages, and the header, decoded as the scan goes.
    let mut rows: Vec<(u64, String)> = Vec::new();
    let mut header: Option<String> = None;
    let scan = scan::scan(
        path,
        src,
        &mut |channel, h, data| {
            if channel.topic != topic {
                return Ok(());
            }
            let schema = channel.schema.as_ref().map_or("", |s| s.name.as_str());
            let (head, row) = match schema {
                STATE_SCHEMA => row::<PlantState>(data, header.is_none()),
                METRICS_SCHEMA => row::<CompareMetrics>(data, header.is_none()),
                _ => return Ok(()), // refused below, with the schema named
            }
            .map_err(decode_err)?;
            if header.is_none() {
                header = head;
            }
            rows.push((h.log_time, row));
            Ok(())
        },
        &mut ScanStats::default(),
    )?;
    let topic_err = |message: String| LogError::Topic {
        path: path.to_path_buf(),
        topic: topic.to_string(),
        message,
    };
    let topics: BTreeMap<&str, &str> = scan
        .channels
        .values()
        .map(|c| {
            let ch = &c.channel;
            (
                ch.topic.as_str(),
                ch.schema.as_ref().map_or("", |s| s.name.as_str()),
            )
        })
        .collect();
    match topics.get(topic).copied() {
        None => {
            let readable: Vec<&str> = topics
                .iter()
                .filter(|(_, s)| CSV_SCHEMAS.contains(s))
                .map(|(t, _)| *t)
                .collect();
            return Err(topic_err(format!(
                "no such topic in the log{}; topics CSV export reads: {}",
                match &scan.truncation {
                    Some(t) => format!(" (in its complete records: {t})"),
                    None => String::new(),
                },
                if readable.is_empty() {
                    "(none)".to_string()
                } else {
                    readable.join(", ")
                }
            )));
        }
        Some(STATE_SCHEMA | METRICS_SCHEMA) => {}
        Some(schema) => {
            return Err(topic_err(format!(
                "is a '{schema}' channel; CSV export reads /<source>/state ({STATE_SCHEMA}) and \
                 {} ({METRICS_SCHEMA}) topics",
                super::schema::METRICS_TOPIC
            )))
        }
    }
    // The writer logs in time order; a stable sort keeps that order and honours the promise
    // for any file.
    rows.sort_by_key(|r| r.0);
    let io_err = |source| LogError::Io {
        path: PathBuf::from("<csv output>"),
        action: "write CSV",
        source,
    };
    if let Some(h) = &header {
        out.write_all(h.as_bytes()).map_err(io_err)?;
    }
    for (_, r) in &rows {
        out.write_all(r.as_bytes()).map_err(io_err)?;
    }
    out.flush().map_err(io_err)?;
    Ok(CsvDump {
        rows: rows.len(),
        truncation: scan.truncation,
    })
}

/// One message as a CSV line, with the header line when `with_header` (`output::csv`).
fn row<M: Message>(
    data: &[u8],
    with_header: bool,
) -> Result<(Option<String>, String), super::DecodeError> {
    let msg = M::decode(data)?;
    let head = with_header.then(|| line(&msg.csv_header()));
    Ok((head, line(&msg.csv_row())))
}
