//! What a run reports while it goes: the front end (the CLI's progress bar, or nothing in
//! tests) implements [`Observer`].

/// The state of a run, for a progress display.
#[derive(Debug, Clone, Copy, Default)]
pub struct Progress {
    /// Simulated time [s] and the end time [s].
    pub time: f64,
    pub end_time: f64,
    /// Cycles in this run so far.
    pub steps: u64,
    /// Cycles per wall-clock second, over the last update interval.
    pub steps_per_second: f64,
    /// Kinetic energy now and its peak so far [J].
    pub kinetic_energy: f64,
    pub peak_kinetic_energy: f64,
    /// Current timestep [s].
    pub dt: f64,
}

/// Receives messages and progress; every method defaults to doing nothing.
pub trait Observer {
    /// A line for the log.
    fn info(&mut self, _msg: &str) {}
    /// Settling: cycles so far, mean unbalanced-force ratio, target ratio.
    fn settle(&mut self, _steps: u64, _ratio: f64, _target: f64) {}
    /// The run (called a few times per second of wall time).
    fn progress(&mut self, _p: &Progress) {}
    /// The run loop ended.
    fn done(&mut self) {}
}

/// An observer that prints nothing.
pub struct Quiet;
impl Observer for Quiet {}
