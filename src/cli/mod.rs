//! The `freefloat` command line: [`args`] defines it, one file per command does it, and
//! [`main`] is the one place that turns an outcome into an exit code.

/// `println!` that returns an error when standard output is closed or full (EPIPE, ENOSPC)
/// instead of panicking: the command then ends with exit 1 and a message.
macro_rules! say {
    () => {
        $crate::cli::common::print("\n")?
    };
    ($($arg:tt)*) => {
        $crate::cli::common::print(&format!("{}\n", format_args!($($arg)*)))?
    };
}

/// `print!` with the same rule as [`say!`].
macro_rules! say_raw {
    ($($arg:tt)*) => {
        $crate::cli::common::print(&format!($($arg)*))?
    };
}

mod args;
mod check;
mod common;
mod converge;
mod inspect;
mod jacobian;
mod run;
mod shard;
mod sweep;

use args::{Cli, Command};
use clap::Parser;
use std::process::ExitCode;

/// What a command that ran to its end found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// It did what was asked.
    Success,
    /// A regression check ran and a figure regressed, changed or went missing.
    Regressed,
    /// A regression check ran, nothing regressed, but a figure improved beyond its band.
    Improved,
}

/// Exit codes: 0 success, 1 an error (bad input names the file, the field and the rule),
/// 2 bad usage (clap's), 3 a check that ran and found a regression, 4 a check that found only
/// improvements (bless them), 130 interrupted (Ctrl-C; no output is left behind).
fn exit_code(result: &anyhow::Result<Outcome>) -> u8 {
    match result {
        Ok(Outcome::Success) => 0,
        Ok(Outcome::Regressed) => 3,
        Ok(Outcome::Improved) => 4,
        Err(e) if common::is_interruption(e) => 130,
        Err(_) => 1,
    }
}

/// The command a mistyped one most likely meant: within two edits, adjacent transpositions
/// counted as one (`rnu` is `run`), which clap's own similarity does not catch.
fn meant(typed: &str) -> Option<String> {
    use clap::CommandFactory;
    Cli::command()
        .get_subcommands()
        .map(|c| c.get_name().to_string())
        .map(|name| (strsim::osa_distance(typed, &name), name))
        .filter(|(d, name)| *d <= 2 && *d < name.len())
        .min()
        .map(|(_, name)| name)
}

/// Parses the command line; a mistyped command gets a suggestion.
fn parse() -> Cli {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    let e = match Cli::try_parse() {
        Ok(cli) => return cli,
        Err(e) => e,
    };
    if e.kind() == ErrorKind::InvalidSubcommand {
        let typed = match e.get(ContextKind::InvalidSubcommand) {
            Some(ContextValue::String(s)) => Some(s.clone()),
            _ => None,
        };
        let has_tip = e.get(ContextKind::SuggestedSubcommand).is_some();
        if let (Some(typed), false) = (typed, has_tip) {
            if let Some(name) = meant(&typed) {
                use std::io::Write as _;
                let _ = write!(std::io::stderr(), "{e}");
                let _ = writeln!(std::io::stderr(), "\n  tip: did you mean '{name}'?");
                std::process::exit(2);
            }
        }
    }
    e.exit()
}

/// Checks `RAYON_NUM_THREADS` before any command runs: rayon sizes its global pool (the plants
/// of one run side by side) from it, so a value past [`common::MAX_THREADS`] is an error here,
/// not a pool of that many threads.
fn threads_bounded() -> anyhow::Result<()> {
    common::default_threads().map(|_| ())
}

/// Runs the CLI and returns the process exit code.
pub fn main() -> ExitCode {
    let cli = parse();
    let result = threads_bounded().and_then(|()| match cli.command {
        Command::Run(a) => run::run(a),
        Command::Converge(a) => converge::converge(a),
        Command::Inspect(a) => inspect::inspect(a),
        Command::Check(a) => check::check(a),
        Command::Bless(a) => check::bless(a),
        Command::Jacobian(a) => jacobian::jacobian(a),
        Command::Sweep(a) => sweep::sweep(a),
    });
    let code = exit_code(&result);
    if let Err(e) = &result {
        use std::io::Write as _;
        // Nothing to do if standard error is closed too; the exit code still says it.
        let mut err = std::io::stderr().lock();
        let _ = writeln!(
            err,
            "error: {}",
            common::escaped(&common::said_once(e.as_ref()))
        );
        if code == 130 {
            let _ = writeln!(err, "interrupted: no output was written");
        }
    }
    ExitCode::from(code)
}
