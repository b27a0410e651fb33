//! The `talus` binary: parse the command line, dispatch once, report.

mod cmd_bench;
mod cmd_bench_bonded;
mod cmd_check;
mod cmd_lab;
mod cmd_newmark;
mod cmd_resume;
mod cmd_run;
mod cmd_scenario;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(
    name = "talus",
    version,
    about = "Discrete-element landslide runout: discs (2D) and spheres (3D) with PFC's contact physics"
)]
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
    /// Virtual laboratory tests of a bonded material (UCS, biaxial, direct shear, Brazilian).
    Lab(cmd_lab::LabArgs),
    /// Build and run a landslide scenario (the built-in 2D example without a file).
    Run(cmd_run::Args),
    /// Validate a scenario without running; report timestep, ball count and memory estimates.
    Check(cmd_check::Args),
    /// Continue an interrupted run (bit-identical to an uninterrupted one).
    Resume(cmd_resume::Args),
    /// The scenario file format: JSON schema or the built-in example.
    Scenario(cmd_scenario::Args),
}

/// glibc's allocator raises its mmap threshold as large blocks are freed, after which the
/// neighbour lists that each rebuild replaces come from the heap and their freed pages stay
/// resident: a 100k-ball run held 12 MiB more at its peak than with a fixed threshold, which
/// returns every large array to the system when it is freed. The threshold is 2 MiB: below
/// it, a rebuild's working arrays (a 20k-ball run's are 0.1 to 1.3 MiB) reuse the heap's
/// pages instead of faulting in fresh ones, which cost a few microseconds each (flow20k's
/// rebuilds took 0.84 of their time with 1 MiB against 128 KiB, at the same peak memory
/// within 1 MiB in every benchmark case).
fn fix_allocator_threshold() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: a plain setting of the C allocator, made before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 2 * 1024 * 1024);
    }
}

/// A closed standard output (`talus bench ... | head -n 3`) ends the program quietly, as it
/// does any Unix tool, instead of panicking at the next print: Rust's runtime ignores
/// SIGPIPE, which turns the broken pipe into an error that `println!` panics on. A run loses
/// no results to it: it prints to standard output only before it starts and once its
/// outputs are written (its progress goes to standard error).
fn quiet_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: restores the default disposition of one signal, before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() {
    fix_allocator_threshold();
    quiet_broken_pipe();
    let cli = Cli::parse();
    let r = match &cli.command {
        Command::Bench { case } => cmd_bench::run(case),
        Command::Newmark(a) => cmd_newmark::run(a),
        Command::Lab(a) => cmd_lab::run(a),
        Command::Run(a) => cmd_run::run(a).map(exit_with),
        Command::Check(a) => cmd_check::run(a).map(exit_with),
        Command::Resume(a) => cmd_resume::run(a).map(exit_with),
        Command::Scenario(a) => cmd_scenario::run(a).map(exit_with),
    };
    if let Err(e) = r {
        eprintln!("error: {}", message(&e));
        std::process::exit(1);
    }
}

/// The error and its causes joined by ": ", leaving out a cause that the message so far
/// already ends with (a reader's error that names the operating system's in its own text).
fn message(e: &anyhow::Error) -> String {
    let mut m = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if m.is_empty() {
            m = c;
        } else if !m.ends_with(&c) {
            m = format!("{m}: {c}");
        }
    }
    m
}

/// Exits with a non-zero code (e.g. 130 after Ctrl-C); returns for 0.
fn exit_with(code: i32) {
    if code != 0 {
        std::process::exit(code);
    }
}

#[cfg(test)]
mod tests {
    use super::message;

    #[test]
    fn an_error_names_each_cause_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = anyhow::Error::new(talus_io::ReadError::Io {
            path: "a.xyz".into(),
            source: io,
        })
        .context("benchmark input");
        assert_eq!(
            message(&e),
            "benchmark input: a.xyz: cannot read: no such file"
        );
    }
}
