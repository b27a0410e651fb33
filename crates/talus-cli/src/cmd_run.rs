//! `talus run [SCENARIO]`: build and run a scenario (the built-in 2D example without one),
//! with a progress bar, Ctrl-C to stop with a resumable checkpoint, and the summary printed.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use talus_scenario::{Observer, Outcome, Progress, RunOptions};

/// Arguments of `talus run`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario file (TOML). Without one, the built-in 2D example runs (also in examples/2d/).
    pub scenario: Option<PathBuf>,
    /// Output folder [default: talus-out/<scenario name>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Stop after N cycles of the run (the build completes), writing the outputs so far and
    /// a checkpoint that `talus resume` continues from, as Ctrl-C does.
    #[arg(long, value_name = "N")]
    pub max_steps: Option<u64>,
    /// A smoke run for CI: the build is cut after 200 cycles and the run after --max-steps
    /// (default 20); outputs are written, nothing is cached.
    #[arg(long)]
    pub smoke: bool,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// No progress bar or log lines (the summary is still printed).
    #[arg(long, short)]
    pub quiet: bool,
}

/// Progress on the terminal: log lines, a settling spinner and the run's progress bar.
pub struct Terminal {
    quiet: bool,
    settle: Option<ProgressBar>,
    bar: Option<ProgressBar>,
}

impl Terminal {
    pub fn new(quiet: bool) -> Self {
        Terminal {
            quiet,
            settle: None,
            bar: None,
        }
    }
}

impl Observer for Terminal {
    fn info(&mut self, msg: &str) {
        if self.quiet {
            return;
        }
        match self.bar.as_ref().or(self.settle.as_ref()) {
            Some(b) => b.println(msg),
            None => eprintln!("{msg}"),
        }
    }
    fn settle(&mut self, steps: u64, ratio: f64, target: f64) {
        if self.quiet {
            return;
        }
        let b = self.settle.get_or_insert_with(|| {
            let b = ProgressBar::new_spinner();
            b.set_style(
                ProgressStyle::with_template("{spinner} settling [{elapsed_precise}] {msg}")
                    .unwrap(),
            );
            b.enable_steady_tick(Duration::from_millis(200));
            b
        });
        b.set_message(format!(
            "cycle {steps}, mean unbalanced-force ratio {ratio:.2e} (target {target:.1e})"
        ));
    }
    fn progress(&mut self, p: &Progress) {
        if self.quiet {
            return;
        }
        if let Some(s) = self.settle.take() {
            s.finish_and_clear();
        }
        let b = self.bar.get_or_insert_with(|| {
            let b = ProgressBar::new(1000);
            b.set_style(
                ProgressStyle::with_template(
                    "[{elapsed_precise}] {bar:32.cyan/blue} {msg} ETA {eta}",
                )
                .unwrap()
                .progress_chars("=> "),
            );
            b
        });
        b.set_position(((p.time / p.end_time).clamp(0.0, 1.0) * 1000.0) as u64);
        b.set_message(format!(
            "t = {:.2}/{:.0} s, {:.0} steps/s, E_k = {:.3e} J",
            p.time, p.end_time, p.steps_per_second, p.kinetic_energy
        ));
    }
    fn done(&mut self) {
        if let Some(s) = self.settle.take() {
            s.finish_and_clear();
        }
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}

/// Sets the worker-thread count.
pub fn threads(n: Option<usize>) -> Result<()> {
    if let Some(n) = n {
        anyhow::ensure!(n > 0, "--threads must be at least 1");
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("setting up the worker threads")?;
    }
    Ok(())
}

/// A flag that Ctrl-C sets (a second Ctrl-C exits at once).
pub fn ctrl_c_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let _ = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond Ctrl-C: exiting without a checkpoint");
            std::process::exit(130);
        }
        eprintln!(
            "\nCtrl-C: stopping after this cycle; writing a checkpoint and the outputs so far"
        );
    });
    flag
}

/// Prints the outcome; returns the exit code.
pub fn report(o: &Outcome, stop: &AtomicBool) -> i32 {
    print!("{}", o.summary.text());
    println!("outputs             {}", o.out.display());
    println!("wall time           {:.1} s", o.wall_seconds);
    if o.interrupted {
        println!(
            "interrupted at t = {:.3} s: continue with `talus resume {}`",
            o.summary.simulated_time_s,
            o.out.display()
        );
        if stop.load(Ordering::SeqCst) {
            return 130;
        }
    }
    0
}

pub fn run(a: &Args) -> Result<i32> {
    threads(a.threads)?;
    let sc = match &a.scenario {
        Some(p) => talus_scenario::load(p)?,
        None => {
            let name = talus_scenario::defaults::DEFAULT_NAME;
            println!("talus run: no scenario given, running the built-in example `{name}` (an idealised profile after the Taihongcun landslide; see `talus scenario --example`)");
            talus_scenario::from_text(name, talus_scenario::defaults::DEFAULT_SCENARIO.to_string())?
        }
    };
    if let (Some(d), false) = (&sc.description, a.quiet) {
        eprintln!("{}: {d}", sc.name);
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("talus-out").join(&sc.name));
    let stop = ctrl_c_flag();
    let max_steps = a.max_steps.or(if a.smoke { Some(20) } else { None });
    let build_max_steps = if a.smoke { Some(200) } else { None };
    let opt = RunOptions {
        out,
        max_steps,
        build_max_steps,
        stop: Some(stop.clone()),
    };
    let mut term = Terminal::new(a.quiet);
    let o = talus_scenario::run_scenario(&sc, &opt, &mut term)?;
    Ok(report(&o, &stop))
}
