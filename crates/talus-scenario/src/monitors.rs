//! Monitored balls, tracked by permanent id: at the ball nearest a point, or laid out as the
//! papers do — rear/middle/front along the sliding direction × surface/middle/base.

use crate::observe::{across, along, quantile};
use crate::validate::Scenario;
use std::collections::HashMap;
use talus_core::{Dim, Vector, World};

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Monitor {
    pub name: String,
    /// Permanent ball id.
    pub id: u32,
}

/// Picks the monitors in the settled state.
pub fn pick<D: Dim>(sc: &Scenario, w: &World<D>, dir: [f64; 2]) -> Vec<Monitor> {
    let b = &w.balls;
    let mut out: Vec<Monitor> = Vec::new();
    if b.is_empty() {
        return out;
    }
    let three = D::N == 3;
    let up = D::N - 1;
    let pos: Vec<[f64; 3]> = b.pos.iter().map(|p| p.to3()).collect();
    if sc.monitor_auto {
        let s: Vec<f64> = pos.iter().map(|p| along(*p, dir, three)).collect();
        let t: Vec<f64> = pos.iter().map(|p| across(*p, dir, three)).collect();
        let rmax = b.radius.iter().cloned().fold(0.0, f64::max);
        let (s_lo, s_hi) = (
            quantile(&mut s.clone(), 0.01),
            quantile(&mut s.clone(), 0.99),
        );
        let t_mid = quantile(&mut t.clone(), 0.5);
        let t_half = if three {
            (0.1 * (quantile(&mut t.clone(), 0.99) - quantile(&mut t.clone(), 0.01)))
                .max(2.0 * rmax)
        } else {
            f64::INFINITY
        };
        let half = (0.05 * (s_hi - s_lo)).max(2.0 * rmax);
        for (label, q) in [("rear", 0.1), ("middle", 0.5), ("front", 0.9)] {
            let sc_ = s_lo + q * (s_hi - s_lo);
            let band: Vec<usize> = (0..b.len())
                .filter(|&i| (s[i] - sc_).abs() <= half && (t[i] - t_mid).abs() <= t_half)
                .collect();
            if band.is_empty() {
                continue;
            }
            let z = |i: usize| pos[i][up];
            let top = *band
                .iter()
                .max_by(|&&a, &&c| z(a).total_cmp(&z(c)).then(b.id[c].cmp(&b.id[a])))
                .unwrap();
            let bot = *band
                .iter()
                .min_by(|&&a, &&c| z(a).total_cmp(&z(c)).then(b.id[a].cmp(&b.id[c])))
                .unwrap();
            let zm = 0.5 * (z(top) + z(bot));
            let mid = *band
                .iter()
                .min_by(|&&a, &&c| {
                    (z(a) - zm)
                        .abs()
                        .total_cmp(&(z(c) - zm).abs())
                        .then(b.id[a].cmp(&b.id[c]))
                })
                .unwrap();
            for (layer, i) in [("surface", top), ("middle", mid), ("base", bot)] {
                if out.iter().all(|m| m.id != b.id[i]) {
                    out.push(Monitor {
                        name: format!("{label}-{layer}"),
                        id: b.id[i],
                    });
                }
            }
        }
    }
    for (name, at) in &sc.monitor_points {
        let d2 = |i: usize| (0..D::N).map(|k| (pos[i][k] - at[k]).powi(2)).sum::<f64>();
        let i = (0..b.len())
            .min_by(|&a, &c| d2(a).total_cmp(&d2(c)).then(b.id[a].cmp(&b.id[c])))
            .unwrap();
        out.push(Monitor {
            name: name.clone(),
            id: b.id[i],
        });
    }
    out
}

/// Column names of `monitors.csv`.
pub fn columns(ms: &[Monitor], dim: usize) -> Vec<String> {
    let axes = ["x", "y", "z"];
    let mut c = vec!["time_s".to_string()];
    for m in ms {
        for a in &axes[..dim] {
            c.push(format!("{}_{a}_m", m.name));
        }
        for a in &axes[..dim] {
            c.push(format!("{}_v{a}_m_s", m.name));
        }
        c.push(format!("{}_speed_m_s", m.name));
        c.push(format!("{}_displacement_m", m.name));
    }
    c
}

/// Values per monitor in a row: position (dim), velocity (dim), speed, displacement.
pub fn stride(dim: usize) -> usize {
    2 * dim + 2
}

/// Map from ball id to index.
pub fn id_map<D: Dim>(w: &World<D>) -> HashMap<u32, usize> {
    w.balls
        .id
        .iter()
        .enumerate()
        .map(|(i, &id)| (id, i))
        .collect()
}

/// One row of `monitors.csv`. A monitored ball that was deleted reports NaN.
pub fn row<D: Dim>(w: &World<D>, ms: &[Monitor]) -> Vec<f64> {
    let map = id_map(w);
    let mut r = vec![w.time];
    for m in ms {
        match map.get(&m.id) {
            Some(&i) => {
                let p = w.balls.pos[i].to3();
                let v = w.balls.vel[i].to3();
                r.extend_from_slice(&p[..D::N]);
                r.extend_from_slice(&v[..D::N]);
                r.push(w.balls.vel[i].norm());
                r.push(w.balls.disp(i).norm());
            }
            None => r.extend(std::iter::repeat(f64::NAN).take(stride(D::N))),
        }
    }
    r
}
