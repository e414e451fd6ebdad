//! The `freefloat` command line. Thin: parses arguments, calls the library, turns outcomes
//! into exit codes (0 success, 1 error, 2 usage, 3 a regression check that ran and failed).

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
