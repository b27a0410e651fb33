//! The `talus` binary: parse the command line, dispatch once, report.

mod balls_file;
mod cmd_bench;
mod cmd_newmark;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(name = "talus", version, about = "Discrete-element landslide runout: discs (2D) and spheres (3D) with PFC's contact physics")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Benchmarks that print nanoseconds per ball-step.
    Bench {
        #[command(subcommand)]
        case: cmd_bench::BenchCase,
    },
    /// Newmark rigid-block displacement of a slope under an accelerogram.
    Newmark(cmd_newmark::NewmarkArgs),
}

fn main() {
    let cli = Cli::parse();
    let r = match &cli.command {
        Command::Bench { case } => cmd_bench::run(case),
        Command::Newmark(a) => cmd_newmark::run(a),
    };
    if let Err(e) = r {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
