//! Plain geometry on `[f64; 2]`/`[f64; 3]`: polygons, profile heights, and a plan-view bin
//! index over triangle meshes (heights under a point, inside tests, distances).

use talus_io::TriMesh;

/// Signed area of a polygon (positive counter-clockwise) [m²].
pub fn polygon_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        * 0.5
}

/// Centroid of a simple polygon.
pub fn polygon_centroid(p: &[[f64; 2]]) -> [f64; 2] {
    let a = polygon_area(p);
    let n = p.len();
    let (mut cx, mut cy) = (0.0, 0.0);
    for i in 0..n {
        let (u, w) = (p[i], p[(i + 1) % n]);
        let c = u[0] * w[1] - w[0] * u[1];
        cx += (u[0] + w[0]) * c;
        cy += (u[1] + w[1]) * c;
    }
    [cx / (6.0 * a), cy / (6.0 * a)]
}

/// Even–odd point-in-polygon test.
pub fn in_polygon(p: &[[f64; 2]], q: [f64; 2]) -> bool {
    let n = p.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (p[i], p[j]);
        if (a[1] > q[1]) != (b[1] > q[1]) {
            let x = a[0] + (q[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if q[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Distance from `q` to segment ab.
pub fn seg_distance(a: [f64; 2], b: [f64; 2], q: [f64; 2]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let t = if l2 > 0.0 {
        (((q[0] - a[0]) * d[0] + (q[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let c = [a[0] + t * d[0] - q[0], a[1] + t * d[1] - q[1]];
    (c[0] * c[0] + c[1] * c[1]).sqrt()
}

/// Distance from `q` to the boundary of a closed polygon.
pub fn polygon_boundary_distance(p: &[[f64; 2]], q: [f64; 2]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| seg_distance(p[i], p[(i + 1) % n], q))
        .fold(f64::INFINITY, f64::min)
}

/// Highest y of a set of polylines at abscissa x (a vertical ray from above), if any spans x.
pub fn profile_height(lines: &[Vec<[f64; 2]>], x: f64) -> Option<f64> {
    let mut best: Option<f64> = None;
    for l in lines {
        for s in l.windows(2) {
            let (a, b) = (s[0], s[1]);
            let (lo, hi) = if a[0] <= b[0] { (a, b) } else { (b, a) };
            if x < lo[0] || x > hi[0] {
                continue;
            }
            let y = if hi[0] > lo[0] {
                lo[1] + (x - lo[0]) / (hi[0] - lo[0]) * (hi[1] - lo[1])
            } else {
                lo[1].max(hi[1])
            };
            best = Some(best.map_or(y, |b: f64| b.max(y)));
        }
    }
    best
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Closest point on triangle abc to p (Ericson, region tests).
pub fn closest_on_triangle(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return [a[0] + v * ab[0], a[1] + v * ab[1], a[2] + v * ab[2]];
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return [a[0] + w * ac[0], a[1] + w * ac[1], a[2] + w * ac[2]];
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        let bc = sub(c, b);
        return [b[0] + w * bc[0], b[1] + w * bc[1], b[2] + w * bc[2]];
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    [
        a[0] + ab[0] * v + ac[0] * w,
        a[1] + ab[1] * v + ac[1] * w,
        a[2] + ab[2] * v + ac[2] * w,
    ]
}

/// A triangle mesh with a plan-view (x–y) bin index.
#[derive(Debug, Clone)]
pub struct MeshIndex {
    pub mesh: TriMesh,
    lo: [f64; 3],
    hi: [f64; 3],
    cell: f64,
    nx: usize,
    ny: usize,
    bins: Vec<Vec<u32>>,
}

impl MeshIndex {
    pub fn new(mesh: TriMesh) -> Self {
        let (lo, hi) = mesh.bounds().unwrap_or(([0.0; 3], [0.0; 3]));
        let nt = mesh.triangles.len().max(1) as f64;
        let area = ((hi[0] - lo[0]) * (hi[1] - lo[1])).max(1e-12);
        // About two triangles per bin.
        let cell = (2.0 * area / nt).sqrt().max(1e-9);
        let nx = (((hi[0] - lo[0]) / cell).ceil() as usize).clamp(1, 4096);
        let ny = (((hi[1] - lo[1]) / cell).ceil() as usize).clamp(1, 4096);
        let cell = ((hi[0] - lo[0]) / nx as f64)
            .max((hi[1] - lo[1]) / ny as f64)
            .max(1e-9);
        let mut bins = vec![Vec::new(); nx * ny];
        let mut m = MeshIndex {
            mesh,
            lo,
            hi,
            cell,
            nx,
            ny,
            bins: vec![],
        };
        for (k, t) in m.mesh.triangles.iter().enumerate() {
            let c = m.mesh.corners(t);
            let xmin = c.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
            let xmax = c.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
            let ymin = c.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
            let ymax = c.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
            let (i0, j0) = m.bin_of(xmin, ymin);
            let (i1, j1) = m.bin_of(xmax, ymax);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    bins[j * nx + i].push(k as u32);
                }
            }
        }
        m.bins = bins;
        m
    }

    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        (self.lo, self.hi)
    }

    fn bin_of(&self, x: f64, y: f64) -> (usize, usize) {
        let i = ((x - self.lo[0]) / self.cell)
            .floor()
            .clamp(0.0, (self.nx - 1) as f64) as usize;
        let j = ((y - self.lo[1]) / self.cell)
            .floor()
            .clamp(0.0, (self.ny - 1) as f64) as usize;
        (i, j)
    }

    /// Elevations where the vertical line through (x, y) crosses the mesh.
    pub fn crossings(&self, x: f64, y: f64) -> Vec<f64> {
        let mut out = Vec::new();
        if x < self.lo[0] || x > self.hi[0] || y < self.lo[1] || y > self.hi[1] {
            return out;
        }
        let (i, j) = self.bin_of(x, y);
        for &k in &self.bins[j * self.nx + i] {
            let [a, b, c] = self.mesh.corners(&self.mesh.triangles[k as usize]);
            let det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
            if det.abs() < 1e-300 {
                continue;
            }
            let u = ((x - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (y - a[1])) / det;
            let v = ((b[0] - a[0]) * (y - a[1]) - (x - a[0]) * (b[1] - a[1])) / det;
            // Half-open on shared edges so that a line through an edge counts once.
            if u >= 0.0 && v >= 0.0 && u + v <= 1.0 {
                out.push(a[2] + u * (b[2] - a[2]) + v * (c[2] - a[2]));
            }
        }
        out.sort_by(f64::total_cmp);
        out.dedup_by(|p, q| (*p - *q).abs() < 1e-9);
        out
    }

    /// Highest elevation of the mesh at (x, y).
    pub fn height(&self, x: f64, y: f64) -> Option<f64> {
        self.crossings(x, y).last().copied()
    }

    /// Whether p is inside the closed mesh (odd number of crossings above it).
    pub fn contains(&self, p: [f64; 3]) -> bool {
        self.crossings(p[0], p[1])
            .iter()
            .filter(|&&z| z > p[2])
            .count()
            % 2
            == 1
    }

    /// Distance from p to the mesh, looking no farther than `range` (∞ when nothing is that close).
    pub fn distance_within(&self, p: [f64; 3], range: f64) -> f64 {
        let (i0, j0) = self.bin_of(p[0] - range, p[1] - range);
        let (i1, j1) = self.bin_of(p[0] + range, p[1] + range);
        let mut best = f64::INFINITY;
        for j in j0..=j1 {
            for i in i0..=i1 {
                for &k in &self.bins[j * self.nx + i] {
                    let [a, b, c] = self.mesh.corners(&self.mesh.triangles[k as usize]);
                    let q = closest_on_triangle(p, a, b, c);
                    best = best.min(dot(sub(p, q), sub(p, q)).sqrt());
                }
            }
        }
        best
    }

    /// Enclosed volume by the divergence theorem (absolute value; exact for a closed mesh) [m³].
    pub fn enclosed_volume(&self) -> f64 {
        self.mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = self.mesh.corners(t);
                dot(a, cross(b, c)) / 6.0
            })
            .sum::<f64>()
            .abs()
    }

    /// Area-weighted horizontal component of the upward facet normals inside the plan box:
    /// the downslope direction, unnormalised.
    pub fn downslope(&self, lo: [f64; 2], hi: [f64; 2]) -> [f64; 2] {
        let mut d = [0.0, 0.0];
        for t in &self.mesh.triangles {
            let [a, b, c] = self.mesh.corners(t);
            let cx = (a[0] + b[0] + c[0]) / 3.0;
            let cy = (a[1] + b[1] + c[1]) / 3.0;
            if cx < lo[0] || cx > hi[0] || cy < lo[1] || cy > hi[1] {
                continue;
            }
            let mut n = cross(sub(b, a), sub(c, a));
            if n[2] < 0.0 {
                n = [-n[0], -n[1], -n[2]];
            }
            d[0] += n[0];
            d[1] += n[1];
        }
        d
    }
}

/// Boundary edges (used by one triangle) of a mesh, as vertex-index pairs.
pub fn boundary_edges(m: &TriMesh) -> Vec<[u32; 2]> {
    use std::collections::HashMap;
    let mut count: HashMap<(u32, u32), (u32, [u32; 2])> = HashMap::new();
    for t in &m.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let e = count.entry((a.min(b), a.max(b))).or_insert((0, [a, b]));
            e.0 += 1;
        }
    }
    let mut out: Vec<[u32; 2]> = count
        .into_values()
        .filter(|(c, _)| *c == 1)
        .map(|(_, e)| e)
        .collect();
    out.sort_unstable();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_basics() {
        let sq = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert_eq!(polygon_area(&sq), 4.0);
        assert_eq!(polygon_centroid(&sq), [1.0, 1.0]);
        assert!(in_polygon(&sq, [1.0, 1.0]) && !in_polygon(&sq, [3.0, 1.0]));
        assert!((polygon_boundary_distance(&sq, [1.0, 0.5]) - 0.5).abs() < 1e-15);
        let prof = vec![vec![[0.0, 10.0], [10.0, 0.0]]];
        assert_eq!(profile_height(&prof, 5.0), Some(5.0));
        assert_eq!(profile_height(&prof, 11.0), None);
    }

    fn cube() -> TriMesh {
        // Unit cube from 12 triangles (outward winding not needed for the tests below).
        let v = |x: f64, y: f64, z: f64| [x, y, z];
        let c = [
            v(0., 0., 0.),
            v(1., 0., 0.),
            v(1., 1., 0.),
            v(0., 1., 0.),
            v(0., 0., 1.),
            v(1., 0., 1.),
            v(1., 1., 1.),
            v(0., 1., 1.),
        ];
        let q = [
            [0, 1, 2, 3],
            [4, 5, 6, 7],
            [0, 1, 5, 4],
            [1, 2, 6, 5],
            [2, 3, 7, 6],
            [3, 0, 4, 7],
        ];
        TriMesh::from_soup(
            q.iter()
                .flat_map(|f| [[c[f[0]], c[f[1]], c[f[2]]], [c[f[0]], c[f[2]], c[f[3]]]]),
        )
    }

    #[test]
    fn mesh_inside_volume_distance() {
        let m = MeshIndex::new(cube());
        assert!(m.contains([0.3, 0.6, 0.5]));
        assert!(!m.contains([0.3, 0.6, 1.5]));
        assert!(!m.contains([1.3, 0.6, 0.5]));
        assert!((m.enclosed_volume() - 1.0).abs() < 1e-12);
        assert!((m.distance_within([0.5, 0.5, 0.8], 1.0) - 0.2).abs() < 1e-12);
        assert_eq!(m.height(0.5, 0.5), Some(1.0));
        assert!(
            boundary_edges(&m.mesh).is_empty(),
            "a closed mesh has no boundary edges"
        );
    }
}
