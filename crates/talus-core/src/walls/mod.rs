//! Walls: infinite planes, 2D segment polylines and 3D triangle meshes, rigidly moving.
//!
//! Geometry is stored in the wall's reference frame (its position at t = 0); a ball is
//! transformed into that frame for queries, so moving a mesh of 10^6 facets costs nothing.

pub mod facet_grid;
pub mod motion;

use crate::math::{Dim, Feature, Vector};
use facet_grid::FacetGrid;
pub use motion::{Velocity, WallMotion};

/// A triangle mesh (3D) or segment polyline set (2D) with shared, indexed vertices.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct FacetMesh<D: Dim> {
    pub vertices: Vec<D::Vector>,
    pub facets: Vec<D::Facet>,
    pub(crate) grid: Option<FacetGrid>,
}

impl<D: Dim> FacetMesh<D> {
    /// Build from vertices and facets; vertices that are bitwise equal are welded so that
    /// neighbouring facets share vertex indices (needed for one contact per edge or vertex).
    pub fn new(vertices: Vec<D::Vector>, facets: Vec<D::Facet>) -> Result<Self, String> {
        let nv = vertices.len() as u32;
        for (k, f) in facets.iter().enumerate() {
            for &i in f.as_ref() {
                if i >= nv {
                    return Err(format!(
                        "facet {k} refers to vertex {i}, but there are only {nv} vertices"
                    ));
                }
            }
        }
        for (k, v) in vertices.iter().enumerate() {
            if !v.is_finite_vec() {
                return Err(format!("vertex {k} is not finite: {v:?}"));
            }
        }
        let mut m = FacetMesh {
            vertices,
            facets,
            grid: None,
        };
        m.weld();
        Ok(m)
    }

    fn weld(&mut self) {
        use std::collections::HashMap;
        let mut map: HashMap<[u64; 3], u32> = HashMap::new();
        let mut remap = Vec::with_capacity(self.vertices.len());
        let mut out = Vec::new();
        for v in &self.vertices {
            let a = v.to3();
            let key = [a[0].to_bits(), a[1].to_bits(), a[2].to_bits()];
            let id = *map.entry(key).or_insert_with(|| {
                out.push(*v);
                (out.len() - 1) as u32
            });
            remap.push(id);
        }
        self.vertices = out;
        for f in &mut self.facets {
            let idx: Vec<u32> = f.as_ref().iter().map(|&i| remap[i as usize]).collect();
            *f = D::facet_from(&idx);
        }
    }

    #[inline]
    pub fn facet_vertices(&self, k: usize) -> [D::Vector; 3] {
        let f = self.facets[k].as_ref();
        let v0 = self.vertices[f[0] as usize];
        let v1 = self.vertices[f[1] as usize];
        let v2 = if f.len() > 2 {
            self.vertices[f[2] as usize]
        } else {
            v1
        };
        [v0, v1, v2]
    }

    /// Largest distance of a vertex from `c` [m].
    pub fn extent_from(&self, c: D::Vector) -> f64 {
        self.vertices
            .iter()
            .map(|v| (*v - c).norm())
            .fold(0.0, f64::max)
    }
}

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub enum WallShape<D: Dim> {
    /// Half-space boundary through `point` with unit `normal` pointing into the region where
    /// balls live (one-sided, like LAMMPS' `wall/gran` planes).
    Plane { point: D::Vector, normal: D::Vector },
    /// Facets, two-sided.
    Mesh(FacetMesh<D>),
}

/// A rigid wall.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct Wall<D: Dim> {
    pub name: String,
    pub shape: WallShape<D>,
    /// Material index (row of the contact table for ball–wall contacts).
    pub material: u16,
    pub motion: WallMotion<D>,
    /// Current translation from the reference position [m].
    pub displacement: D::Vector,
    /// Current rotation about the (moving) centre.
    pub rotation: D::Rotation,
    /// Velocity and spin during the current step.
    pub(crate) velocity_now: D::Vector,
    pub(crate) spin_now: D::Ang,
    /// Sum of the contact forces the balls exert on the wall in the last cycle [N].
    pub force: D::Vector,
    /// Moment of those forces about the current centre [N·m].
    pub moment: D::Ang,
    /// Translation and rotation at the last neighbour-list rebuild.
    pub(crate) ref_displacement: D::Vector,
    pub(crate) ref_rotation: D::Rotation,
    /// Largest distance of the geometry from the centre (for rebuild checks) [m].
    pub(crate) extent: f64,
}

/// A ball's closest point on one facet (world coordinates).
#[derive(Clone, Copy, Debug)]
pub struct FacetHit<D: Dim> {
    pub point: D::Vector,
    pub distance: f64,
    pub feature: Feature,
}

impl<D: Dim> Wall<D> {
    fn with_shape(name: &str, shape: WallShape<D>, material: u16) -> Self {
        let extent = match &shape {
            WallShape::Plane { .. } => 0.0,
            WallShape::Mesh(m) => m.extent_from(D::Vector::ZERO),
        };
        Wall {
            name: name.to_string(),
            shape,
            material,
            motion: WallMotion::default(),
            displacement: D::Vector::ZERO,
            rotation: D::ROT_IDENTITY,
            velocity_now: D::Vector::ZERO,
            spin_now: D::Ang::ZERO,
            force: D::Vector::ZERO,
            moment: D::Ang::ZERO,
            ref_displacement: D::Vector::ZERO,
            ref_rotation: D::ROT_IDENTITY,
            extent,
        }
    }

    /// One-sided infinite plane through `point`; `normal` points towards the balls.
    pub fn plane(name: &str, point: D::Vector, normal: D::Vector, material: u16) -> Self {
        let n = normal / normal.norm();
        Self::with_shape(name, WallShape::Plane { point, normal: n }, material)
    }

    /// A mesh of facets (2D segments or 3D triangles).
    pub fn mesh(name: &str, mesh: FacetMesh<D>, material: u16) -> Self {
        Self::with_shape(name, WallShape::Mesh(mesh), material)
    }

    /// 2D polyline (or any chain of points) as a segment mesh.
    pub fn polyline(
        name: &str,
        points: &[D::Vector],
        closed: bool,
        material: u16,
    ) -> Result<Self, String> {
        if D::N != 2 {
            return Err("polyline walls are 2D; use a triangle mesh in 3D".into());
        }
        if points.len() < 2 {
            return Err("a polyline needs at least two points".into());
        }
        let mut facets = Vec::new();
        for k in 0..points.len() - 1 {
            facets.push(D::facet_from(&[k as u32, k as u32 + 1]));
        }
        if closed && points.len() > 2 {
            facets.push(D::facet_from(&[points.len() as u32 - 1, 0]));
        }
        Ok(Self::mesh(
            name,
            FacetMesh::new(points.to_vec(), facets)?,
            material,
        ))
    }

    pub fn set_motion(&mut self, motion: WallMotion<D>) {
        self.extent = match &self.shape {
            WallShape::Plane { .. } => 0.0,
            WallShape::Mesh(m) => m.extent_from(motion.center),
        };
        self.motion = motion;
    }

    /// Current centre of rotation [m].
    #[inline]
    pub fn center(&self) -> D::Vector {
        self.motion.center + self.displacement
    }

    /// World → reference frame.
    #[inline]
    pub fn to_local(&self, p: D::Vector) -> D::Vector {
        D::rot_apply_inv(self.rotation, p - self.center()) + self.motion.center
    }
    /// Reference frame → world.
    #[inline]
    pub fn to_world(&self, p: D::Vector) -> D::Vector {
        D::rot_apply(self.rotation, p - self.motion.center) + self.center()
    }
    /// Wall velocity at world point p during the current step [m/s].
    #[inline]
    pub fn velocity_at(&self, p: D::Vector) -> D::Vector {
        self.velocity_now + D::cross_av(self.spin_now, p - self.center())
    }

    /// Advance the wall from t to t + dt.
    pub(crate) fn advance(&mut self, t: f64, dt: f64) {
        let m = &self.motion;
        self.velocity_now = m.velocity.at(t + 0.5 * dt);
        self.spin_now = m.spin;
        self.displacement += m.velocity.displacement(t, t + dt);
        if m.spin != D::Ang::ZERO {
            self.rotation = D::rot_advance(self.rotation, m.spin, dt);
        }
    }

    /// Upper bound on how far any point of the wall moved since the last rebuild [m].
    pub(crate) fn moved_since_rebuild(&self) -> f64 {
        let dtrans = (self.displacement - self.ref_displacement).norm();
        // Rotation: chord length ≤ angle × extent; the angle of (ref⁻¹ · now) ≤ |θ_now| + |θ_ref|.
        let dang = if self.motion.spin == D::Ang::ZERO {
            0.0
        } else {
            D::rot_angle(self.rotation) + D::rot_angle(self.ref_rotation)
        };
        dtrans + dang * self.extent
    }

    pub(crate) fn mark_rebuilt(&mut self) {
        self.ref_displacement = self.displacement;
        self.ref_rotation = self.rotation;
    }

    /// Closest point of facet `k` to the world point `p`.
    #[inline]
    pub fn closest(&self, k: usize, p: D::Vector) -> FacetHit<D> {
        match &self.shape {
            WallShape::Plane { .. } => {
                let (nw, pw) = self.plane_now().expect("a plane");
                Self::plane_hit(nw, pw, p)
            }
            WallShape::Mesh(m) => {
                let pl = self.to_local(p);
                let v = m.facet_vertices(k);
                let (c, feat) = D::closest_on_facet(pl, &v[..D::FACET_VERTS]);
                let cw = self.to_world(c);
                FacetHit {
                    point: cw,
                    distance: (p - cw).norm(),
                    feature: feat,
                }
            }
        }
    }

    /// A plane's unit normal and reference point in the world frame as the wall stands now
    /// (`None` for a mesh): what [`Wall::closest`] applies the wall's rotation and
    /// displacement to, the same for every ball.
    #[inline]
    pub(crate) fn plane_now(&self) -> Option<(D::Vector, D::Vector)> {
        match &self.shape {
            WallShape::Plane { point, normal } => {
                Some((D::rot_apply(self.rotation, *normal), self.to_world(*point)))
            }
            WallShape::Mesh(_) => None,
        }
    }

    /// The closest point to p of the plane through pw with unit normal nw (both in the world
    /// frame, from [`Wall::plane_now`]), and p's signed distance from it.
    #[inline]
    pub(crate) fn plane_hit(nw: D::Vector, pw: D::Vector, p: D::Vector) -> FacetHit<D> {
        let d = (p - pw).dot(nw);
        FacetHit {
            point: p - nw * d,
            distance: d,
            feature: Feature::Face,
        }
    }

    /// Global vertex ids of a feature of facet k (for deduplicating shared edges and
    /// vertices); `None` for a face.
    #[inline]
    pub(crate) fn feature_key(&self, k: usize, f: Feature) -> (u8, u32, u32) {
        match (&self.shape, f) {
            (WallShape::Mesh(m), Feature::Edge(a, b)) => {
                let fv = m.facets[k].as_ref();
                let (x, y) = (fv[a as usize], fv[b as usize]);
                (1, x.min(y), x.max(y))
            }
            (WallShape::Mesh(m), Feature::Vertex(a)) => (2, m.facets[k].as_ref()[a as usize], 0),
            _ => (0, k as u32, 0),
        }
    }

    /// Whether facet k contains vertex `v`.
    #[inline]
    pub(crate) fn facet_has_vertex(&self, k: usize, v: u32) -> bool {
        match &self.shape {
            WallShape::Mesh(m) => m.facets[k].as_ref().contains(&v),
            _ => false,
        }
    }

    /// Candidate facets within `range` of the world point `p`, appended to `out` (sorted,
    /// unique).
    pub(crate) fn candidates(&self, p: D::Vector, range: f64, out: &mut Vec<u32>) {
        match &self.shape {
            WallShape::Plane { .. } => {
                if self.closest(0, p).distance < range {
                    out.push(0);
                }
            }
            WallShape::Mesh(m) => {
                let pl = self.to_local(p);
                let start = out.len();
                if let Some(g) = &m.grid {
                    g.query(pl.to3(), range, D::N, out);
                } else {
                    out.extend(0..m.facets.len() as u32);
                }
                // Sorted and deduplicated first (a facet is listed in every grid cell its box
                // meets, so a query returns most several times), then the exact distance
                // filter, once per facet.
                out[start..].sort_unstable();
                let mut last = u32::MAX;
                let mut w = start;
                for r in start..out.len() {
                    let k = out[r];
                    if k == last {
                        continue;
                    }
                    last = k;
                    let v = m.facet_vertices(k as usize);
                    let (c, _) = D::closest_on_facet(pl, &v[..D::FACET_VERTS]);
                    // Written always, counted when within range: no branch on a test whose
                    // outcome is a coin toss near the mesh.
                    out[w] = k;
                    w += ((pl - c).norm() < range) as usize;
                }
                out.truncate(w);
            }
        }
    }

    /// Make sure the mesh has a facet grid suited to balls up to `max_range` query range.
    pub(crate) fn prepare(&mut self, max_range: f64) {
        if let WallShape::Mesh(m) = &mut self.shape {
            if m.facets.len() > 16 && m.grid.as_ref().is_none_or(|g| g.cell < 0.5 * max_range) {
                let boxes: Vec<([f64; 3], [f64; 3])> = (0..m.facets.len())
                    .map(|k| {
                        let v = m.facet_vertices(k);
                        let mut lo = [f64::INFINITY; 3];
                        let mut hi = [f64::NEG_INFINITY; 3];
                        for p in &v[..D::FACET_VERTS] {
                            let a = p.to3();
                            for i in 0..3 {
                                lo[i] = lo[i].min(a[i]);
                                hi[i] = hi[i].max(a[i]);
                            }
                        }
                        (lo, hi)
                    })
                    .collect();
                m.grid = Some(FacetGrid::build(&boxes, max_range, D::N));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::D3;
    use glam::DVec3;

    /// The facets within `range` of `p`, by testing every facet.
    fn brute(w: &Wall<D3>, p: DVec3, range: f64) -> Vec<u32> {
        let WallShape::Mesh(m) = &w.shape else {
            unreachable!()
        };
        (0..m.facets.len() as u32)
            .filter(|&k| {
                let v = m.facet_vertices(k as usize);
                let (c, _) = D3::closest_on_facet(w.to_local(p), &v);
                (w.to_local(p) - c).norm() < range
            })
            .collect()
    }

    /// A bumpy terrain of 30 × 30 quads, each cut into two triangles.
    fn terrain() -> Wall<D3> {
        let n = 30;
        let mut vertices = vec![];
        for y in 0..=n {
            for x in 0..=n {
                let (fx, fy) = (x as f64, y as f64);
                vertices.push(DVec3::new(
                    fx,
                    fy,
                    0.4 * (0.7 * fx).sin() * (0.5 * fy).cos(),
                ));
            }
        }
        let at = |x: u32, y: u32| y * (n + 1) + x;
        let mut facets = vec![];
        for y in 0..n {
            for x in 0..n {
                facets.push([at(x, y), at(x + 1, y), at(x + 1, y + 1)]);
                facets.push([at(x, y), at(x + 1, y + 1), at(x, y + 1)]);
            }
        }
        Wall::mesh("terrain", FacetMesh::new(vertices, facets).unwrap(), 0)
    }

    /// A ball's candidate facets on a mesh with a facet grid are exactly those within range
    /// (no facet twice, none missed, in ascending order), for grids whose cells are small
    /// beside the facets (each facet listed in many cells) and large, and query ranges
    /// that span one facet or several.
    #[test]
    fn mesh_candidates_are_the_facets_within_range_once_each() {
        let mut rng = crate::forces::testkit::Rng(12345);
        let mut uniform = || rng.next();
        for cell_range in [0.3, 1.0, 4.0] {
            let mut w = terrain();
            w.prepare(cell_range);
            let mut out = vec![7u32];
            let mut hits = 0;
            for _ in 0..400 {
                let p = DVec3::new(30.0 * uniform(), 30.0 * uniform(), 1.2 * uniform() - 0.6);
                let range = cell_range * (0.2 + 0.8 * uniform());
                out.truncate(1);
                w.candidates(p, range, &mut out);
                assert_eq!(out[0], 7, "the entries before the query stay");
                assert_eq!(out[1..], brute(&w, p, range)[..], "at {p}, range {range}");
                hits += out.len() - 1;
            }
            assert!(hits > 100, "the queries found facets ({hits})");
        }
    }
}
