//! `freefloat inspect`: a log's summary, or one channel as CSV. Every record is checked first
//! (CRCs, lengths, what the summary indexes); a log cut short is read up to the cut, with a
//! warning that says what was lost.

use super::args::InspectArgs;
use super::common::escaped;
use super::Outcome;
use anyhow::{Context, Result};
use freefloat::output::mcap::{dump_csv, inspect as summarise};
use std::io::Write;

pub fn inspect(args: InspectArgs) -> Result<Outcome> {
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    match args.csv {
        Some(topic) => {
            let dump = dump_csv(&args.log, &topic, &mut out)?;
            out.flush().context("writing to standard output")?;
            if let Some(t) = dump.truncation {
                let _ = writeln!(
                    std::io::stderr(),
                    "warning: {}",
                    escaped(&format!(
                        "{}: {t}; wrote the {} rows of the complete chunks",
                        args.log.display(),
                        dump.rows
                    ))
                );
            }
        }
        None => {
            let summary = summarise(&args.log)?;
            // Topics, metadata and attachment names are the log's text: escaped.
            write!(out, "{}", escaped(&summary.to_string()))
                .and_then(|_| out.flush())
                .context("writing to standard output")?;
        }
    }
    Ok(Outcome::Success)
}
