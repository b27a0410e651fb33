//! The deposit measured from the state: plan bins one largest ball diameter wide, the top of
//! the mass in each bin, the terrain under the bin centre, and from these length, width,
//! thickness, plan area and bulk volume.

use crate::geometry::MeshIndex;
use crate::inputs::Terrain;
use crate::observe::{across, along, quantile};
use std::collections::BTreeMap;
use talus_core::walls::WallShape;
use talus_core::{Dim, Vector, World};

/// Deposit dimensions. In 2D, areas are per metre of width and `width_m` is absent.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Deposit {
    /// Extent along the sliding direction, 0.5 %–99.5 % of ball centres plus one mean diameter [m].
    pub length_m: f64,
    /// Extent across it, by the same rule (3D only) [m].
    pub width_m: Option<f64>,
    /// Largest height of the top of the mass above the terrain, over plan bins [m].
    pub max_thickness_m: f64,
    /// Occupied plan area (2D: length × 1 m) [m²].
    pub plan_area_m2: f64,
    /// Bulk volume Σ thickness × bin area (2D: m³ per metre of width) [m³].
    pub volume_m3: f64,
}

/// The terrain as the world's static walls hold it (so that a resumed run needs no input files).
pub fn terrain_of_world<D: Dim>(w: &World<D>) -> Terrain {
    if D::N == 2 {
        let mut lines = Vec::new();
        for wall in &w.walls {
            if let WallShape::Mesh(m) = &wall.shape {
                for f in &m.facets {
                    let ix = f.as_ref();
                    let a = wall.to_world(m.vertices[ix[0] as usize]).to3();
                    let b = wall.to_world(m.vertices[ix[1] as usize]).to3();
                    lines.push(vec![[a[0], a[1]], [b[0], b[1]]]);
                }
            }
        }
        Terrain::Lines(lines)
    } else {
        let mut soup = Vec::new();
        for wall in &w.walls {
            if let WallShape::Mesh(m) = &wall.shape {
                for f in &m.facets {
                    let ix = f.as_ref();
                    soup.push([0, 1, 2].map(|k| wall.to_world(m.vertices[ix[k] as usize]).to3()));
                }
            }
        }
        Terrain::Mesh(MeshIndex::new(talus_io::TriMesh::from_soup(soup)))
    }
}

/// Plan bins: (bin key) → highest top of a ball [m]; bin width [m].
fn top_bins<D: Dim>(w: &World<D>, dir: [f64; 2]) -> (BTreeMap<(i64, i64), f64>, f64) {
    let b = &w.balls;
    let width = 2.0 * b.radius.iter().cloned().fold(0.0, f64::max).max(1e-9);
    let three = D::N == 3;
    let up = D::N - 1;
    let mut bins = BTreeMap::new();
    for i in 0..b.len() {
        let p = b.pos[i].to3();
        let k = (
            (along(p, dir, three) / width).floor() as i64,
            if three {
                (across(p, dir, three) / width).floor() as i64
            } else {
                0
            },
        );
        let e = bins.entry(k).or_insert(f64::NEG_INFINITY);
        *e = f64::max(*e, p[up] + b.radius[i]);
    }
    (bins, width)
}

/// Plan point of a bin centre.
fn bin_centre(k: (i64, i64), width: f64, dir: [f64; 2], three: bool) -> (f64, f64) {
    let s = (k.0 as f64 + 0.5) * width;
    if three {
        let t = (k.1 as f64 + 0.5) * width;
        (s * dir[0] - t * dir[1], s * dir[1] + t * dir[0])
    } else {
        (s * dir[0], 0.0)
    }
}

/// Measures the deposit.
pub fn measure<D: Dim>(w: &World<D>, terrain: &Terrain, dir: [f64; 2]) -> Deposit {
    let b = &w.balls;
    if b.is_empty() {
        return Deposit::default();
    }
    let three = D::N == 3;
    let mean_d = 2.0 * b.radius.iter().sum::<f64>() / b.len() as f64;
    let mut s: Vec<f64> = b.pos.iter().map(|p| along(p.to3(), dir, three)).collect();
    let length = quantile(&mut s, 0.995) - quantile(&mut s, 0.005) + mean_d;
    let width = three.then(|| {
        let mut t: Vec<f64> = b.pos.iter().map(|p| across(p.to3(), dir, three)).collect();
        quantile(&mut t, 0.995) - quantile(&mut t, 0.005) + mean_d
    });
    let (bins, bw) = top_bins(w, dir);
    let area = if three { bw * bw } else { bw };
    let (mut max_t, mut vol) = (0.0f64, 0.0);
    for (&k, &top) in &bins {
        let (x, y) = bin_centre(k, bw, dir, three);
        if let Some(h) = terrain.height(x, y) {
            let th = (top - h).max(0.0);
            max_t = max_t.max(th);
            vol += th * area;
        }
    }
    Deposit {
        length_m: length,
        width_m: width,
        max_thickness_m: max_t,
        plan_area_m2: if three {
            bins.len() as f64 * area
        } else {
            length
        },
        volume_m3: vol,
    }
}

/// Top-surface profile along the sliding direction: (x in 2D, or distance along the
/// direction in 3D, top elevation), over the balls within `half_width` of the section line
/// through `through` (3D).
pub fn surface_profile<D: Dim>(
    w: &World<D>,
    dir: [f64; 2],
    through: [f64; 3],
    half_width: f64,
) -> Vec<(f64, f64)> {
    let b = &w.balls;
    let three = D::N == 3;
    let up = D::N - 1;
    let width = 2.0 * b.radius.iter().cloned().fold(0.0, f64::max).max(1e-9);
    let t0 = across(through, dir, three);
    let mut bins: BTreeMap<i64, f64> = BTreeMap::new();
    for i in 0..b.len() {
        let p = b.pos[i].to3();
        if three && (across(p, dir, three) - t0).abs() > half_width {
            continue;
        }
        let x = if three { along(p, dir, three) } else { p[0] };
        let e = bins
            .entry((x / width).floor() as i64)
            .or_insert(f64::NEG_INFINITY);
        *e = e.max(p[up] + b.radius[i]);
    }
    // Gaps between occupied bins break the line (NaN points).
    let mut out = Vec::new();
    let mut last: Option<i64> = None;
    for (k, z) in bins {
        if last.is_some_and(|l| k > l + 1) {
            out.push((f64::NAN, f64::NAN));
        }
        out.push(((k as f64 + 0.5) * width, z));
        last = Some(k);
    }
    out
}

/// Terrain profile on the same axis as [`surface_profile`], sampled at `n` points over [lo, hi].
pub fn terrain_profile(
    terrain: &Terrain,
    dir: [f64; 2],
    through: [f64; 3],
    lo: f64,
    hi: f64,
    n: usize,
    three: bool,
) -> Vec<(f64, f64)> {
    let t0 = across(through, dir, three);
    (0..n)
        .filter_map(|k| {
            let s = lo + (hi - lo) * k as f64 / (n - 1).max(1) as f64;
            let (x, y) = if three {
                (s * dir[0] - t0 * dir[1], s * dir[1] + t0 * dir[0])
            } else {
                (s, 0.0)
            };
            terrain.height(x, y).map(|h| (s, h))
        })
        .collect()
}
