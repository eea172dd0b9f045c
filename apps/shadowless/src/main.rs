//! `shadowless`: the command-line tool of the shadowless workspace. Thin: it parses arguments,
//! calls the library crates and prints summaries.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod mask;
mod proxy;

/// Design, predict and build shadowless projection-mapping rigs with a micro-mirror array plate.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Mirror a target into its printable proxy and check the placement.
    Proxy(proxy::Args),
    /// Compute the stray-light mask of a rig and write its print files.
    Mask(mask::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Proxy(args) => proxy::run(&args),
        Command::Mask(args) => mask::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
