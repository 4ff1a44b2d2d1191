//! The `lambert` command: parse the arguments and hand them to their command's module in
//! `cli/`; print an error as one line and exit 2 (0 on success).

mod cli;

use clap::Parser;
use cli::{Cli, Command};

fn main() {
    let result = match Cli::parse().command {
        Command::Bake(args) => cli::bake::run(args),
        Command::Render(args) => cli::render::run(args),
        Command::Study(args) => cli::study::run(args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
