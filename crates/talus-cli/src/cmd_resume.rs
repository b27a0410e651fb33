//! `talus resume OUTDIR`: continue an interrupted run from its checkpoint; the result is
//! bit-identical to an uninterrupted run.

use crate::cmd_run::{ctrl_c_flag, report, threads, Terminal};
use anyhow::Result;
use std::path::PathBuf;
use talus_scenario::RunOptions;

/// Arguments of `talus resume`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder of the interrupted run (holds run.ckpt and scenario.toml).
    pub outdir: PathBuf,
    /// Stop again after N more cycles (checkpoint as for Ctrl-C).
    #[arg(long, value_name = "N")]
    pub max_steps: Option<u64>,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// No progress bar or log lines.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(a: &Args) -> Result<i32> {
    threads(a.threads)?;
    let stop = ctrl_c_flag();
    let opt = RunOptions {
        out: a.outdir.clone(),
        max_steps: a.max_steps,
        build_max_steps: None,
        stop: Some(stop.clone()),
    };
    let mut term = Terminal::new(a.quiet);
    let o = talus_scenario::resume(&a.outdir, &opt, &mut term)?;
    Ok(report(&o, &stop))
}
