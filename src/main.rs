//! The `shatter` binary: the command line (`cli/`, one file per subcommand) over the
//! `shatter` library; parses the arguments, runs the command, maps errors to exit codes.
use std::process::ExitCode;

mod cli;

fn main() -> ExitCode {
    cli::main()
}
