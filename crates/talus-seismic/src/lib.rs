//! Earthquake records for talus: readers (PEER AT2, USGS SMC, text columns),
//! processing (resample, window, scale, orient, baseline, filter, integrate),
//! prescribed wall motion, and Newmark rigid-block analysis.
//!
//! All accelerations are held in m/s², velocities in m/s, displacements in m,
//! times in s and frequencies in Hz; record units are converted on reading
//! (1 g = 9.80665 m/s²).
//!
//! ```no_run
//! use talus_seismic::{read_at2, newmark, SlidingBlock};
//! let rec = read_at2("kobe.AT2").unwrap();
//! let a_c = SlidingBlock::frictional(30.0, 0.7).yield_acceleration().unwrap();
//! let res = newmark(&rec.acc, rec.dt, a_c).unwrap();
//! println!("{} m / {} m", res.positive.total, res.negative.total);
//! ```

pub mod baseline;
pub mod columns;
pub mod error;
pub mod filter;
pub mod integrate;
pub mod newmark;
pub mod process;
pub mod project;
pub mod read;
pub mod reader_at2;
pub mod reader_smc;
pub mod record;
pub mod resample;
pub mod scale;
pub mod units;
mod values;
pub mod wall;
pub mod write;

pub use baseline::{detrend, BaselineReport};
pub use columns::{parse_columns, read_columns, ColumnsOptions};
pub use error::{Result, SeismicError};
pub use filter::{
    apply_zero_phase, filtfilt, filtfilt_zero_padded, Band, Butterworth, FilterReport, Padding, Sos,
};
pub use integrate::{cumulative_trapezoid, integrate_motion};
pub use newmark::{
    newmark, sliding_history, yield_acceleration, NewmarkResult, NewmarkRun, SlidingBlock,
};
pub use process::{
    process, Channel, IntegrationReport, ProcessOptions, ProcessReport, ProcessedMotion,
};
pub use project::{
    model_to_enu, orient, project_horizontal, rotate_to_model, Axis, Orientation, OrientationReport,
};
pub use read::{read_component, read_record_file, Format, ReadOptions};
pub use reader_at2::{parse_at2, read_at2};
pub use reader_smc::{parse_smc, read_smc};
pub use record::{peak_abs, Component, Motion, Record};
pub use resample::{resample, window, ResampleReport, WindowReport};
pub use scale::{scale_to_pga, ScaleReport};
pub use units::{Unit, G0};
pub use wall::{displacement_history, velocity_history};
pub use write::{
    motion_csv, motion_figure, newmark_csv, newmark_figure, write_motion_csv, write_motion_png,
    write_newmark_csv, write_newmark_png,
};
