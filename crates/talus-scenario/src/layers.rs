//! Material layers: after settling, balls whose centre lies in a region (polygon, elevation
//! band, or depth band below the top surface of the mass) get a material and/or a group.

use crate::geometry::in_polygon;
use crate::validate::{Region, Scenario};
use std::collections::HashMap;
use talus_core::{Dim, Vector, World};

/// Top of the mass above each plan bin (bin width = the largest diameter) [m].
pub struct TopSurface {
    width: f64,
    top: HashMap<(i64, i64), f64>,
    three_d: bool,
}

impl TopSurface {
    pub fn of<D: Dim>(w: &World<D>) -> Self {
        let b = &w.balls;
        let width = 2.0 * b.radius.iter().cloned().fold(0.0, f64::max).max(1e-9);
        let up = D::N - 1;
        let mut s = TopSurface {
            width,
            top: HashMap::new(),
            three_d: D::N == 3,
        };
        for i in 0..b.len() {
            let p = b.pos[i].to3();
            let k = s.key(p[0], p[1]);
            let z = p[up] + b.radius[i];
            let e = s.top.entry(k).or_insert(f64::NEG_INFINITY);
            *e = e.max(z);
        }
        s
    }
    fn key(&self, x: f64, y: f64) -> (i64, i64) {
        (
            (x / self.width).floor() as i64,
            if self.three_d {
                (y / self.width).floor() as i64
            } else {
                0
            },
        )
    }
    /// Elevation of the top surface over (x, y).
    pub fn at(&self, x: f64, y: f64) -> Option<f64> {
        self.top.get(&self.key(x, y)).copied()
    }
}

/// Applies the scenario's layers in order.
pub fn assign<D: Dim>(sc: &Scenario, w: &mut World<D>) {
    if sc.layers.is_empty() {
        return;
    }
    let top = TopSurface::of(w);
    let up = D::N - 1;
    for layer in &sc.layers {
        for i in 0..w.balls.len() {
            let p = w.balls.pos[i].to3();
            let inside = match &layer.region {
                Region::Polygon(poly) => in_polygon(poly, [p[0], p[1]]),
                Region::Elevation(lo, hi) => p[up] >= *lo && p[up] < *hi,
                Region::Depth(lo, hi) => top.at(p[0], p[1]).is_some_and(|t| {
                    let d = t - p[up];
                    d >= *lo && d < *hi
                }),
            };
            if inside {
                if let Some(m) = layer.material {
                    w.balls.material[i] = m;
                    let rho = sc.materials[m as usize]
                        .density
                        .expect("validated: layer material has a density");
                    w.balls.density[i] = rho;
                    let r = w.balls.radius[i];
                    w.balls.set_radius(i, r);
                }
                if let Some(g) = layer.group {
                    w.balls.group[i] = g;
                }
            }
        }
    }
    w.invalidate();
}
