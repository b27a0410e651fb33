//! `[trigger.earthquake]`: reads and processes the record (talus-seismic), then either moves
//! every terrain wall with the ground velocity (`mode = "walls"`) or applies the uniform
//! inertial force −m a_g(t) to every ball (`mode = "base_acceleration"`, through
//! `balls.applied_force`, refreshed before each cycle; walls stay put and gravity is
//! untouched). Writes `earthquake.csv` and `earthquake.png` to the output folder.
//!
//! Model axes: in 2D the processed horizontal (along `azimuth`) is the model x and the
//! processed vertical is the model y (up); in 3D x, y, z as processed (`x_azimuth`, z up).

use crate::error::{Error, Result};
use crate::schema::QuakeMode;
use std::path::{Path, PathBuf};
use talus_core::walls::{Velocity, WallMotion};
use talus_core::{Dim, Vector, World};
use talus_seismic::{
    Component, Motion, ProcessOptions, ProcessReport, ProcessedMotion, ReadOptions, Unit,
};

/// One record file and the component it holds.
#[derive(Debug, Clone)]
pub struct QuakeFile {
    pub component: Component,
    pub path: PathBuf,
}

/// A validated `[trigger.earthquake]`.
#[derive(Debug, Clone)]
pub struct Earthquake {
    pub files: Vec<QuakeFile>,
    /// Unit override (AT2/SMC) or the unit of text columns (default g).
    pub unit: Option<Unit>,
    /// Interval of single-column text files [s].
    pub dt: Option<f64>,
    pub process: ProcessOptions,
    /// Simulated time at which the processed motion's t = 0 sits [s].
    pub start_time: f64,
    pub mode: QuakeMode,
}

/// What the run loop needs of the earthquake (kept in the run state, so `resume` needs no
/// record file).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct QuakeState {
    /// Simulated time of the peak absolute ground acceleration (any model axis) [s].
    pub peak_time: f64,
    /// The peak absolute ground acceleration [m/s²].
    pub peak: f64,
    /// For `base_acceleration`: sample times (simulated time) [s] and the ground acceleration
    /// on model axes [m/s²] (2D: [horizontal, vertical, 0]); empty for `walls`.
    pub times: Vec<f64>,
    pub acc: Vec<[f64; 3]>,
}

impl QuakeState {
    /// Ground acceleration at simulated time t on model axes (0 outside the record).
    pub fn acceleration(&self, t: f64) -> [f64; 3] {
        let n = self.times.len();
        if n < 2 || t < self.times[0] || t > self.times[n - 1] {
            return [0.0; 3];
        }
        let k = (self.times.partition_point(|&x| x <= t).max(1) - 1).min(n - 2);
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let w = (t - t0) / (t1 - t0);
        let (a, b) = (self.acc[k], self.acc[k + 1]);
        [
            a[0] + w * (b[0] - a[0]),
            a[1] + w * (b[1] - a[1]),
            a[2] + w * (b[2] - a[2]),
        ]
    }
}

/// Reads and processes the record(s).
pub fn process(q: &Earthquake) -> Result<(ProcessedMotion, ProcessReport)> {
    let mut motion = Motion::default();
    for f in &q.files {
        let recs = talus_seismic::read_record_file(
            &f.path,
            ReadOptions {
                unit: q.unit,
                dt: q.dt,
            },
        )
        .map_err(|e| Error::Io(format!("{}: {e}", f.path.display())))?;
        if recs.len() != 1 {
            return Err(Error::Io(format!(
                "{}: holds {} components; give one file per component (`ew`, `ns`, `ud`)",
                f.path.display(),
                recs.len()
            )));
        }
        motion.components[f.component.index()] = Some(recs.into_iter().next().unwrap());
    }
    talus_seismic::process(&motion, &q.process)
        .map_err(|e| Error::Io(format!("earthquake record: {e}")))
}

/// A model-axes vector of the processed motion as a world vector (2D: z → y).
fn to_world<D: Dim>(v: [f64; 3]) -> D::Vector {
    if D::N == 2 {
        D::Vector::from3([v[0], v[2], 0.0])
    } else {
        D::Vector::from3(v)
    }
}

/// Applies the processed motion to the world (walls mode) and returns the run-state part.
pub fn install<D: Dim>(q: &Earthquake, pm: &ProcessedMotion, w: &mut World<D>) -> QuakeState {
    let t0 = q.start_time;
    let mut st = QuakeState::default();
    for ch in &pm.channels {
        for (i, a) in ch.acc.iter().enumerate() {
            if a.abs() > st.peak {
                st.peak = a.abs();
                st.peak_time = t0 + i as f64 * pm.dt;
            }
        }
    }
    match q.mode {
        QuakeMode::Walls => {
            let hist = talus_seismic::velocity_history(pm);
            let mut times: Vec<f64> = hist.iter().map(|h| t0 + h.0).collect();
            let mut values: Vec<D::Vector> = hist.iter().map(|h| to_world::<D>(h.1)).collect();
            // After the record the ground stops (one interval to come to rest).
            if let Some(&last) = times.last() {
                times.push(last + pm.dt);
                values.push(D::Vector::ZERO);
            }
            for wall in w.walls.iter_mut() {
                let m = WallMotion {
                    velocity: Velocity::History {
                        times: times.clone(),
                        values: values.clone(),
                    },
                    ..wall.motion.clone()
                };
                wall.set_motion(m);
            }
            w.invalidate();
        }
        QuakeMode::BaseAcceleration => {
            st.times = pm.time.iter().map(|t| t0 + t).collect();
            st.acc = vec![[0.0; 3]; pm.len()];
            for ch in &pm.channels {
                let k = ch.axis.index();
                for (o, a) in st.acc.iter_mut().zip(&ch.acc) {
                    o[k] = *a;
                }
            }
        }
    }
    st
}

/// Sets the inertial force −m a_g(t) on every ball (base-acceleration mode; a no-op for
/// walls mode, whose series is empty).
pub fn apply_base<D: Dim>(st: &QuakeState, w: &mut World<D>) {
    if st.times.is_empty() {
        return;
    }
    let a = to_world::<D>(st.acceleration(w.time));
    let b = &mut w.balls;
    for i in 0..b.mass.len() {
        let f = a * (-b.mass[i]);
        b.set_applied_force(i, f);
    }
}

/// Writes `earthquake.csv` (time, acceleration, velocity, displacement per model axis) and,
/// with figures on, `earthquake.png` to `out`.
pub fn write_outputs(pm: &ProcessedMotion, out: &Path, figures: bool) -> Result<()> {
    talus_seismic::write_motion_csv(pm, out.join("earthquake.csv"))
        .map_err(|e| Error::Io(e.to_string()))?;
    if figures {
        talus_seismic::write_motion_png(pm, out.join("earthquake.png"))
            .map_err(|e| Error::Io(e.to_string()))?;
    }
    Ok(())
}
