//! The `muplace` command-line tool: `devices`, `map`, `evaluate`, `optimise`.
//!
//! Everything a user sees is decided here: argument parsing (clap), tables on stdout, `--json` objects, progress
//! bars on stderr (indicatif), Ctrl-C, and error rendering with miette. The work itself is done by the library
//! crates; this file only converts.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // Messages carry paths and keys that must stay whole to be copied: no wrapping.
    let _ = miette::set_hook(Box::new(|_| Box::new(miette::MietteHandlerOpts::new().wrap_lines(false).build())));
    let args = cli::Args::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("{:?}", failure.report);
            ExitCode::from(failure.code)
        }
    }
}
