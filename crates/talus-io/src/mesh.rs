//! Indexed triangle meshes with welded vertices, the common output of the 3D terrain readers.

use std::collections::HashMap;

/// A triangle mesh whose vertices are welded: two corners with bit-identical
/// coordinates share one vertex index (so facets sharing an edge or a vertex can be
/// found from the indices alone). Readers drop triangles that repeat a vertex
/// index (zero area). Coordinates are in the file's unit (metres for talus).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions `[x, y, z]`.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as indices into `vertices`, in the file's winding order.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Builds a welded mesh from a triangle soup (three corner positions per triangle).
    pub fn from_soup<I: IntoIterator<Item = [[f64; 3]; 3]>>(soup: I) -> Self {
        let mut b = MeshBuilder::new();
        for t in soup {
            b.triangle(t);
        }
        b.finish()
    }

    /// Returns a copy with duplicate vertices merged, degenerate triangles dropped and
    /// unused vertices removed. Panics if a triangle index is out of range.
    pub fn welded(&self) -> Self {
        TriMesh::from_soup(self.triangles.iter().map(|t| self.corners(t)))
    }

    /// The three corner positions of triangle `t`.
    pub fn corners(&self, t: &[u32; 3]) -> [[f64; 3]; 3] {
        t.map(|i| self.vertices[i as usize])
    }

    /// Axis-aligned bounds `(min, max)` of the vertices, `None` when there are none.
    pub fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        let first = *self.vertices.first()?;
        Some(self.vertices.iter().fold((first, first), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        }))
    }

    /// Unit normal of triangle `t` by the right-hand rule (zero for a degenerate triangle).
    pub fn normal(&self, t: &[u32; 3]) -> [f64; 3] {
        let [a, b, c] = self.corners(t);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len > 0.0 {
            n.map(|x| x / len)
        } else {
            [0.0; 3]
        }
    }

    /// Total area (units²).
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = self.corners(t);
                let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                let n = [
                    u[1] * v[2] - u[2] * v[1],
                    u[2] * v[0] - u[0] * v[2],
                    u[0] * v[1] - u[1] * v[0],
                ];
                0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
            })
            .sum()
    }
}

/// Accumulates triangles given by corner positions and welds identical corners.
///
/// `-0.0` and `0.0` count as the same coordinate.
#[derive(Debug, Default)]
pub struct MeshBuilder {
    index: HashMap<[u64; 3], u32>,
    mesh: TriMesh,
    degenerate: usize,
}

impl MeshBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        Self::default()
    }

    /// The index of the vertex at `p`, adding it if new.
    pub fn vertex(&mut self, p: [f64; 3]) -> u32 {
        // Adding 0.0 turns -0.0 into +0.0 so both weld together.
        let key = p.map(|x| (x + 0.0).to_bits());
        let next = self.mesh.vertices.len() as u32;
        *self.index.entry(key).or_insert_with(|| {
            self.mesh.vertices.push(p.map(|x| x + 0.0));
            next
        })
    }

    /// Adds a triangle by its corners; returns `false` (and adds nothing) when two
    /// corners weld to the same vertex.
    pub fn triangle(&mut self, corners: [[f64; 3]; 3]) -> bool {
        let t = corners.map(|p| self.vertex(p));
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            self.degenerate += 1;
            return false;
        }
        self.mesh.triangles.push(t);
        true
    }

    /// Number of vertices so far.
    pub fn vertex_count(&self) -> usize {
        self.mesh.vertices.len()
    }

    /// Number of triangles dropped because two corners coincided.
    pub fn degenerate_count(&self) -> usize {
        self.degenerate
    }

    /// The finished mesh.
    pub fn finish(self) -> TriMesh {
        self.mesh
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn welds_shared_corners() {
        let a = [0.0, 0.0, 0.0];
        let b = [1.0, 0.0, 0.0];
        let c = [1.0, 1.0, 0.0];
        let d = [-0.0, 1.0, 0.0];
        let m = TriMesh::from_soup([[a, b, c], [a, c, d]]);
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert!((m.area() - 1.0).abs() < 1e-15);
        assert_eq!(m.normal(&m.triangles[0]), [0.0, 0.0, 1.0]);
        assert_eq!(m.bounds(), Some(([0.0, 0.0, 0.0], [1.0, 1.0, 0.0])));
    }

    #[test]
    fn negative_zero_welds_with_zero() {
        let mut b = MeshBuilder::new();
        assert_eq!(b.vertex([0.0, -0.0, 1.0]), b.vertex([-0.0, 0.0, 1.0]));
        assert_eq!(b.vertex_count(), 1);
    }

    #[test]
    fn degenerate_triangles_are_dropped() {
        let p = [1.0, 2.0, 3.0];
        let mut b = MeshBuilder::new();
        assert!(!b.triangle([p, p, [0.0; 3]]));
        assert_eq!(b.degenerate_count(), 1);
        assert!(b.finish().triangles.is_empty());
    }

    #[test]
    fn welded_merges_duplicates() {
        let m = TriMesh {
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
            triangles: vec![[0, 1, 2], [3, 2, 0]],
        };
        let w = m.welded();
        assert_eq!(w.vertices.len(), 3);
        assert_eq!(w.triangles, vec![[0, 1, 2], [1, 2, 0]]);
    }
}
