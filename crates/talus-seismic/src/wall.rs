//! Prescribed wall motion from a processed record: velocity and displacement histories on model axes.

use crate::integrate::cumulative_trapezoid;
use crate::process::ProcessedMotion;

/// Ground velocity on model axes `(time [s], [vx, vy, vz] [m/s])`, one entry per
/// sample. Axes absent from the motion are 0; in 2D the horizontal is slot 0
/// (x, along the sliding azimuth) and the vertical is slot 2 (z, up). Between
/// samples the velocity is meant to be interpolated linearly. Time 0 is the
/// start of the processed motion: with the filter's zero pads kept, the record
/// itself starts at [`ProcessedMotion::record_start`].
pub fn velocity_history(pm: &ProcessedMotion) -> Vec<(f64, [f64; 3])> {
    let mut out: Vec<(f64, [f64; 3])> = pm.time.iter().map(|&t| (t, [0.0; 3])).collect();
    for ch in &pm.channels {
        let k = ch.axis.index();
        for (o, v) in out.iter_mut().zip(&ch.vel) {
            o.1[k] = *v;
        }
    }
    out
}

/// Ground displacement on model axes `(time [s], [dx, dy, dz] [m])` from 0:
/// the trapezoidal integral of [`velocity_history`], i.e. exactly what a wall
/// moving with that linearly interpolated velocity travels.
pub fn displacement_history(pm: &ProcessedMotion) -> Vec<(f64, [f64; 3])> {
    let vel = velocity_history(pm);
    let mut out: Vec<(f64, [f64; 3])> = vel.iter().map(|&(t, _)| (t, [0.0; 3])).collect();
    for k in 0..3 {
        let series: Vec<f64> = vel.iter().map(|v| v.1[k]).collect();
        for (o, d) in out.iter_mut().zip(cumulative_trapezoid(&series, pm.dt)) {
            o.1[k] = d;
        }
    }
    out
}
