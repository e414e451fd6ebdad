//! What the commands share: loading a scenario, the Ctrl-C flag, progress bars, atomic file
//! writes, the build's revision.

use anyhow::{Context, Result};
use freefloat::output::files::{abandon_live_sets, OutputError, OutputSet};
use freefloat::scenario::{self, Scenario};
use std::sync::atomic::{AtomicBool, Ordering};

/// Loads a scenario by path or preset name, with `--set` overrides, and prints its warnings
/// (a massless link, an ignored URDF tag, a mesh that cannot be drawn) to standard error, so
/// that standard output stays the command's own.
pub fn load(spec: &str, set: &[String]) -> Result<Scenario> {
    let sc = scenario::load(spec, set)?;
    for w in &sc.warnings {
        eprintln!("warning: {}", escaped(w));
    }
    Ok(sc)
}

/// Set by Ctrl-C (SIGINT), SIGTERM or SIGHUP once [`install_interrupt`] installed the handler.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// How long a run has, after Ctrl-C, to stop on its own between samples (and clean up as it
/// always does) before the process is ended for it.
const INTERRUPT_GRACE: std::time::Duration = std::time::Duration::from_millis(500);

/// Installs the Ctrl-C handler (SIGINT, SIGTERM, SIGHUP), so a run stops between samples and
/// leaves no half-written output. A sample may cost far longer than a person waits (10 000
/// substeps of 1 000 PGS iterations: 100 s), so when the run has not ended
/// [`INTERRUPT_GRACE`] after the signal, the handler's thread removes what the live output
/// sets staged and the folders they made ([`abandon_live_sets`]) and ends the process with
/// exit 130 itself, whatever the sample is doing. A set whose files were already renamed
/// into place (the run was ending) is left to finish.
pub fn install_interrupt() {
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        // Without a handler Ctrl-C still ends the process; the run just cannot clean up.
        let _ = ctrlc::set_handler(|| {
            if INTERRUPTED.swap(true, Ordering::SeqCst) {
                return;
            }
            std::thread::spawn(|| {
                std::thread::sleep(INTERRUPT_GRACE);
                if !abandon_live_sets() {
                    eprintln!("error: {}", Interrupted);
                    std::process::exit(130);
                }
            });
        });
    });
}

/// Whether Ctrl-C was pressed.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// The width tables are laid out for: `COLUMNS` if set, the terminal's when standard output
/// is one, else 80.
pub fn width() -> usize {
    if let Some(c) = std::env::var("COLUMNS").ok().and_then(|c| c.parse().ok()) {
        return c;
    }
    console::Term::stdout()
        .size_checked()
        .map(|(_, cols)| cols as usize)
        .unwrap_or(80)
        .max(40)
}

/// `text`'s words (split at single spaces) in lines of at most `width` characters, each
/// line after the first starting with `indent` spaces; a word longer than a line stays whole.
pub fn lines_of(text: &str, width: usize, indent: usize) -> Vec<String> {
    let mut out = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            out.push(line.trim_end().to_string());
            line = " ".repeat(indent);
        } else if !line.is_empty() && !line.ends_with(' ') {
            line.push(' ');
        }
        line.push_str(word);
    }
    out.push(line.trim_end().to_string());
    out
}

/// `text` wrapped at spaces to lines of at most `width` characters, the continuation lines
/// indented by `indent` spaces (a word longer than a line stays whole), each line ended.
pub fn wrap(text: &str, width: usize, indent: usize) -> String {
    lines_of(text, width, indent)
        .into_iter()
        .map(|l| l + "\n")
        .collect()
}

/// An error and its causes, each said once: a cause whose text an earlier one already carries
/// (`... : No such file or directory (os error 2)`) is not repeated.
pub fn said_once(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut cause = Some(e);
    while let Some(c) = cause {
        let text = c.to_string();
        if !out.iter().any(|said| said.contains(&text)) {
            out.push(text);
        }
        cause = c.source();
    }
    out.join(": ")
}

/// A progress bar of `n` steps on standard error (hidden when `quiet`, or when standard error
/// is not a terminal).
pub fn progress_bar(n: usize, what: &str, quiet: bool) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    progress(n, what)
}

/// A progress bar of `n` steps.
pub fn progress(n: usize, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(n as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} samples ({eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(what.to_string());
    bar
}

/// The git revision of the source tree this binary was built from, recorded by the build
/// script when it was compiled (`unknown` outside a git checkout).
pub const REVISION: &str = env!("FREEFLOAT_GIT_REVISION");

/// `text` safe to show on a terminal: every character that is not printable (the C0 and C1
/// controls but newline and tab, so ESC and NUL; DEL; the bidirectional overrides and
/// isolates, which reorder what follows them) is written as its Rust escape (`\u{1b}`, `\0`),
/// so text from a file or the command line (a log's topic, a `--set` value quoted in an error)
/// can neither move the cursor, clear the screen nor hide what comes after it. This is the one
/// escaping function: everything the commands print passes through it.
pub fn escaped(text: &str) -> std::borrow::Cow<'_, str> {
    let unsafe_char = |c: char| {
        (c.is_control() && c != '\n' && c != '\t')
            || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
    };
    if !text.chars().any(unsafe_char) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 16);
    for c in text.chars() {
        match c {
            '\0' => out.push_str("\\0"),
            '\r' => out.push_str("\\r"),
            c if unsafe_char(c) => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => out.push(c),
        }
    }
    std::borrow::Cow::Owned(out)
}

/// Writes `text` to standard output, [`escaped`], and flushes it; a closed or full standard
/// output is an error naming it (exit 1), never a panic.
pub fn print(text: &str) -> Result<()> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    out.write_all(escaped(text).as_bytes())
        .and_then(|_| out.flush())
        .context("writing to standard output")
}

/// The error of a command stopped by Ctrl-C (or SIGTERM, SIGHUP) before its outputs were
/// committed.
#[derive(Debug, thiserror::Error)]
#[error("interrupted before the outputs were complete: none were written")]
pub struct Interrupted;

/// Whether `e` is the error of a stop the user asked for (Ctrl-C, SIGTERM, SIGHUP): one of
/// its causes is [`Interrupted`] or an interrupted run, log or commit. Any other error stays
/// what it is, even when it came after the signal.
pub fn is_interruption(e: &anyhow::Error) -> bool {
    use freefloat::analysis::sizing::SizingError;
    use freefloat::output::mcap::LogError;
    use freefloat::run::{RunError, Stop};
    let run = |r: &RunError| {
        matches!(
            r,
            RunError::Stopped {
                reason: Stop::Interrupted,
                ..
            }
        )
    };
    e.chain().any(|c| {
        c.is::<Interrupted>()
            || c.downcast_ref::<RunError>().is_some_and(run)
            || matches!(c.downcast_ref::<SizingError>(), Some(SizingError::Run(r)) if run(r))
            || matches!(
                c.downcast_ref::<LogError>(),
                Some(LogError::Interrupted { .. })
            )
            || matches!(
                c.downcast_ref::<OutputError>(),
                Some(OutputError::Interrupted { .. })
            )
    })
}

/// Writes `bytes` to the file `staged` of a set, then commits the set.
pub fn write_and_commit(set: OutputSet, staged: &std::path::Path, bytes: &[u8]) -> Result<()> {
    freefloat::output::files::write_new(staged, bytes)?;
    commit(set)?;
    Ok(())
}

/// An empty set of outputs that refuses to replace any file `sc` was read from (the scenario
/// file, its URDF and mesh files).
pub fn output_set(sc: &Scenario) -> OutputSet {
    let mut set = OutputSet::new();
    for (path, what) in sc.inputs() {
        set.guard(&path, what);
    }
    set
}

/// Commits `set`, waiting for its folders' locks only as long as no interrupt came.
pub fn commit(set: OutputSet) -> Result<Vec<std::path::PathBuf>> {
    match set.commit(interrupted) {
        Ok(written) => Ok(written),
        Err(OutputError::Interrupted { .. }) => Err(Interrupted.into()),
        Err(e) => Err(e.into()),
    }
}

/// The most worker threads a command starts (`--threads`, `RAYON_NUM_THREADS`).
pub const MAX_THREADS: usize = 1024;

/// The worker threads when no `--threads` says: `RAYON_NUM_THREADS` when set (0 there, as for
/// rayon, means one per core), else one per core; within 1..=[`MAX_THREADS`], an error
/// otherwise. The value is read exactly as rayon reads it (a plain decimal number), so the
/// pools rayon sizes from the variable itself (the global one) are bounded by this check too.
pub fn default_threads() -> Result<usize> {
    let cores = || {
        std::thread::available_parallelism()
            .map(usize::from)
            .unwrap_or(1)
            .min(MAX_THREADS)
    };
    let Some(v) = std::env::var_os("RAYON_NUM_THREADS") else {
        return Ok(cores());
    };
    let text = v.to_string_lossy();
    match text.parse::<usize>() {
        Ok(0) => Ok(cores()),
        Ok(n) if n <= MAX_THREADS => Ok(n),
        _ => anyhow::bail!(
            "RAYON_NUM_THREADS={}: must be a number of worker threads within 1..={MAX_THREADS} \
             (or 0: one per core)",
            text.escape_debug()
        ),
    }
}
