//! `accelsim` — the command-line front end of the accelsim library.
//!
//! A thin layer: argument parsing (clap), terminal output, progress and plots. All
//! modelling lives in the library.

#[macro_use]
mod outputs;
mod args;
mod cmd_allan;
mod cmd_calibrate;
mod cmd_decode;
mod cmd_derive;
mod cmd_gravity;
mod cmd_merge;
mod cmd_montecarlo;
mod cmd_navigation;
mod cmd_parts;
mod cmd_report;
mod cmd_reproduce;
mod cmd_simulate;
mod limits;
mod plot;
mod report_html;

use clap::{Parser, Subcommand};

/// From an accelerometer's datasheet to a faithful simulation of its output signal.
///
/// Start with `accelsim reproduce` (the source paper's ADXL335 experiment end to end),
/// `accelsim parts` (the built-in datasheets) and `accelsim simulate ADXL335 --help`.
#[derive(Parser)]
#[command(name = "accelsim", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    Parts(cmd_parts::Args),
    Derive(cmd_derive::Args),
    Gravity(cmd_gravity::Args),
    Simulate(Box<cmd_simulate::Args>),
    Decode(cmd_decode::Args),
    Reproduce(cmd_reproduce::Args),
    Allan(cmd_allan::Args),
    Calibrate(Box<cmd_calibrate::Args>),
    Montecarlo(Box<cmd_montecarlo::Args>),
    Compare(Box<cmd_montecarlo::CompareArgs>),
    Report(Box<cmd_report::Args>),
    Merge(cmd_merge::Args),
}

fn main() {
    outputs::install_signal_handlers();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Parts(a) => cmd_parts::run(a),
        Command::Derive(a) => cmd_derive::run(a),
        Command::Gravity(a) => cmd_gravity::run(a),
        Command::Simulate(a) => cmd_simulate::run(*a),
        Command::Decode(a) => cmd_decode::run(a),
        Command::Reproduce(a) => cmd_reproduce::run(a),
        Command::Allan(a) => cmd_allan::run(a),
        Command::Calibrate(a) => cmd_calibrate::run(*a),
        Command::Montecarlo(a) => cmd_montecarlo::run(*a),
        Command::Compare(a) => cmd_montecarlo::compare(*a),
        Command::Report(a) => cmd_report::run(*a),
        Command::Merge(a) => cmd_merge::run(a),
    };
    // Exit status: 0 done (also when a reader of standard output closed it early, as
    // `| head` does), 1 an output could not be written, 2 the command was refused for its
    // arguments or inputs, 128 + N on signal N (outputs::install_signal_handlers).
    match result {
        Ok(()) => outputs::stdout_flush(),
        Err(e) => {
            let write_failed = e.chain().any(|c| c.is::<outputs::WriteFailed>());
            let stdout_closed = e.chain().any(|c| {
                c.downcast_ref::<std::io::Error>()
                    .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            });
            if stdout_closed && !write_failed {
                std::process::exit(0);
            }
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            std::process::exit(if write_failed {
                outputs::EXIT_WRITE_FAILED
            } else {
                outputs::EXIT_USAGE
            });
        }
    }
}
