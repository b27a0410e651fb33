//! Read-only measures of the state: along-slope coordinates, quantiles, the history row.

use talus_core::{Dim, Vector, World};

/// Columns of `history.csv`.
pub const HISTORY_COLUMNS: [&str; 7] = [
    "time_s",
    "kinetic_energy_J",
    "mean_speed_m_s",
    "max_speed_m_s",
    "mean_displacement_m",
    "front_position_m",
    "unbalanced_ratio",
];

/// Index of each column in a history row.
pub mod col {
    pub const T: usize = 0;
    pub const KE: usize = 1;
    pub const MEAN_V: usize = 2;
    pub const MAX_V: usize = 3;
    pub const MEAN_D: usize = 4;
    pub const FRONT: usize = 5;
    pub const RATIO: usize = 6;
}

/// Horizontal coordinate along the sliding direction [m].
#[inline]
pub fn along(p: [f64; 3], dir: [f64; 2], three_d: bool) -> f64 {
    if three_d {
        p[0] * dir[0] + p[1] * dir[1]
    } else {
        p[0] * dir[0]
    }
}

/// Horizontal coordinate across the sliding direction (3D; 0 in 2D) [m].
#[inline]
pub fn across(p: [f64; 3], dir: [f64; 2], three_d: bool) -> f64 {
    if three_d {
        -p[0] * dir[1] + p[1] * dir[0]
    } else {
        0.0
    }
}

/// The q-quantile (0..1) of `v` by the nearest-rank rule; NaN for an empty slice.
pub fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let k = ((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1);
    *v.select_nth_unstable_by(k, f64::total_cmp).1
}

/// Front position: the 99th percentile of the along-slope coordinate, so that a few stray
/// balls do not define the front [m].
pub fn front<D: Dim>(w: &World<D>, dir: [f64; 2]) -> f64 {
    let mut s: Vec<f64> = w
        .balls
        .pos
        .iter()
        .map(|p| along(p.to3(), dir, D::N == 3))
        .collect();
    quantile(&mut s, 0.99)
}

/// One history row (see [`HISTORY_COLUMNS`]).
pub fn history_row<D: Dim>(w: &World<D>, dir: [f64; 2]) -> [f64; 7] {
    let b = &w.balls;
    let n = b.len().max(1) as f64;
    let (mut sv, mut mv, mut sd) = (0.0, 0.0f64, 0.0);
    for i in 0..b.len() {
        let v = b.vel[i].norm();
        sv += v;
        mv = mv.max(v);
        sd += b.disp(i).norm();
    }
    let ke = b.kinetic_energy_translational() + b.kinetic_energy_rotational();
    [
        w.time,
        ke,
        sv / n,
        mv,
        sd / n,
        front(w, dir),
        w.ratios().mean,
    ]
}

/// Mass centre [m] (padded to 3).
pub fn mass_centre<D: Dim>(w: &World<D>) -> [f64; 3] {
    let b = &w.balls;
    let mut c = [0.0; 3];
    let mut m = 0.0;
    for i in 0..b.len() {
        let p = b.pos[i].to3();
        for k in 0..3 {
            c[k] += b.mass[i] * p[k];
        }
        m += b.mass[i];
    }
    c.map(|x| x / m.max(1e-300))
}
