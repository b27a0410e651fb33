//! The run loop's own state: everything besides the world that a resumed run needs to go on
//! exactly as an uninterrupted one (histories, counters, fired triggers, peaks, initial state).

use crate::build::BuildReport;
use crate::monitors::Monitor;

/// The settled state as the run began (for travel distances and the deposit figure).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Initial {
    /// Front and rear (99th and 1st percentiles of the along-slope coordinate) [m].
    pub front: f64,
    pub rear: f64,
    /// Mass centre [m].
    pub mass_centre: [f64; 3],
    /// Crest: the highest point of the mass (top of the highest ball) [m].
    pub crest: [f64; 3],
    /// Top-surface profile of the mass (axis, elevation) [m].
    pub surface: Vec<(f64, f64)>,
    pub balls: usize,
}

#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct RunState {
    pub build: BuildReport,
    /// Unit horizontal sliding direction.
    pub direction: [f64; 2],
    pub monitors: Vec<Monitor>,
    /// Rows of history.csv and monitors.csv.
    pub history: Vec<[f64; 7]>,
    pub monitor_rows: Vec<Vec<f64>>,
    /// Simulated time of the next history row and VTK frame [s].
    pub next_history: f64,
    pub next_vtk: f64,
    /// (time, ball file) of the VTK frames, relative to the output folder.
    pub vtk_frames: Vec<(f64, String)>,
    /// Snapshots already drawn.
    pub snapshots_done: Vec<bool>,
    /// Per event: fired, and the time it is due once its trigger event was seen.
    pub fired: Vec<bool>,
    pub due: Vec<Option<f64>>,
    /// Peak kinetic energy so far [J], when it was reached [s], whether it has since dropped
    /// below 90 %, and since when it has stayed below the stop fraction [s].
    pub ke_peak: f64,
    pub ke_peak_time: f64,
    pub ke_peak_passed: bool,
    pub ke_low_since: Option<f64>,
    pub initial: Initial,
    /// Balls deleted because they left the terrain (fell below its lowest point).
    pub lost: usize,
    /// Cycles of this run.
    pub run_steps: u64,
    /// Log of applied triggers.
    pub log: Vec<String>,
    /// The earthquake's peak time and (base-acceleration mode) its series.
    pub quake: Option<crate::quake::QuakeState>,
    /// Why the run ended (`end_time`, `kinetic_energy`), `None` while it goes on.
    pub finished: Option<String>,
}
