//! Reading the files a scenario names (terrain, source body, balls) into plain geometry, and
//! the checks that need them (a source body must lie over the terrain).

use crate::error::ScenarioError;
use crate::geometry::{self, MeshIndex};
use crate::locate::{KeyPath, Source};
use crate::validate::{Scenario, SourceSpec, TerrainSpec};
use std::path::Path;
use talus_io::{ReadError, TriMesh};

/// The terrain as read: 2D polylines or a 3D mesh.
#[derive(Debug, Clone)]
pub enum Terrain {
    Lines(Vec<Vec<[f64; 2]>>),
    Mesh(MeshIndex),
}

impl Terrain {
    /// Terrain elevation under a plan point (2D: x only).
    pub fn height(&self, x: f64, y: f64) -> Option<f64> {
        match self {
            Terrain::Lines(l) => geometry::profile_height(l, x),
            Terrain::Mesh(m) => m.height(x, y),
        }
    }
    /// Plan bounds (2D: y range 0..0).
    pub fn plan_bounds(&self) -> ([f64; 2], [f64; 2]) {
        match self {
            Terrain::Lines(l) => {
                let xs = l.iter().flatten().map(|p| p[0]);
                let lo = xs.clone().fold(f64::INFINITY, f64::min);
                let hi = xs.fold(f64::NEG_INFINITY, f64::max);
                ([lo, 0.0], [hi, 0.0])
            }
            Terrain::Mesh(m) => {
                let (lo, hi) = m.bounds();
                ([lo[0], lo[1]], [hi[0], hi[1]])
            }
        }
    }
}

/// A body to fill with balls.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)]
pub enum Body {
    Polygon(Vec<[f64; 2]>),
    Closed(MeshIndex),
    /// Between a top and a bottom surface; `skirt` closes the sides (walls down from the
    /// top mesh's boundary edges), `bottom_is_terrain` says whether the bottom is a wall already.
    Between {
        top: MeshIndex,
        bottom: MeshIndex,
        skirt: MeshIndex,
        bottom_is_terrain: bool,
    },
}

impl Body {
    /// Whether point p (2D: [x, y, 0]) is inside.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        match self {
            Body::Polygon(poly) => geometry::in_polygon(poly, [p[0], p[1]]),
            Body::Closed(m) => m.contains(p),
            Body::Between { top, bottom, .. } => {
                match (top.height(p[0], p[1]), bottom.height(p[0], p[1])) {
                    (Some(t), Some(b)) => p[2] > b && p[2] < t,
                    _ => false,
                }
            }
        }
    }
    /// Distance from p to the boundary, looking no farther than `range`.
    pub fn boundary_distance(&self, p: [f64; 3], range: f64) -> f64 {
        match self {
            Body::Polygon(poly) => geometry::polygon_boundary_distance(poly, [p[0], p[1]]),
            Body::Closed(m) => m.distance_within(p, range),
            Body::Between {
                top, bottom, skirt, ..
            } => top
                .distance_within(p, range)
                .min(bottom.distance_within(p, range))
                .min(skirt.distance_within(p, range)),
        }
    }
    /// Bounding box (2D: z = 0).
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        match self {
            Body::Polygon(poly) => {
                let mut lo = [f64::INFINITY, f64::INFINITY, 0.0];
                let mut hi = [f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0];
                for q in poly {
                    for k in 0..2 {
                        lo[k] = lo[k].min(q[k]);
                        hi[k] = hi[k].max(q[k]);
                    }
                }
                (lo, hi)
            }
            Body::Closed(m) => m.bounds(),
            Body::Between { top, bottom, .. } => {
                let (tl, th) = top.bounds();
                // Lowest bottom under the top's vertices and over its plan box corners.
                let zb = top
                    .mesh
                    .vertices
                    .iter()
                    .map(|v| [v[0], v[1]])
                    .chain([
                        [tl[0], tl[1]],
                        [th[0], tl[1]],
                        [tl[0], th[1]],
                        [th[0], th[1]],
                    ])
                    .filter_map(|q| bottom.height(q[0], q[1]))
                    .fold(f64::INFINITY, f64::min);
                let zb = if zb.is_finite() {
                    zb.min(tl[2])
                } else {
                    bottom.bounds().0[2]
                };
                ([tl[0], tl[1], zb], th)
            }
        }
    }

    /// A point inside (or at the middle of) the body, for placement checks.
    pub fn interior_point(&self) -> [f64; 3] {
        let (lo, hi) = self.bounds();
        let mid = [
            (lo[0] + hi[0]) / 2.0,
            (lo[1] + hi[1]) / 2.0,
            (lo[2] + hi[2]) / 2.0,
        ];
        match self {
            Body::Polygon(p) => {
                let c = geometry::polygon_centroid(p);
                [c[0], c[1], 0.0]
            }
            Body::Closed(_) => mid,
            Body::Between { top, bottom, .. } => {
                match (top.height(mid[0], mid[1]), bottom.height(mid[0], mid[1])) {
                    (Some(t), Some(b)) => [mid[0], mid[1], 0.5 * (t + b)],
                    _ => mid,
                }
            }
        }
    }
    /// Volume (2D: area per metre of thickness) [m³].
    pub fn volume(&self) -> f64 {
        match self {
            Body::Polygon(p) => geometry::polygon_area(p).abs(),
            Body::Closed(m) => m.enclosed_volume(),
            Body::Between { top, bottom, .. } => {
                // Midpoint rule on a 256 × 256 plan grid over the top mesh.
                let (lo, hi) = top.bounds();
                let n = 256;
                let (dx, dy) = ((hi[0] - lo[0]) / n as f64, (hi[1] - lo[1]) / n as f64);
                let mut v = 0.0;
                for j in 0..n {
                    for i in 0..n {
                        let (x, y) = (lo[0] + (i as f64 + 0.5) * dx, lo[1] + (j as f64 + 0.5) * dy);
                        if let (Some(t), Some(b)) = (top.height(x, y), bottom.height(x, y)) {
                            v += (t - b).max(0.0) * dx * dy;
                        }
                    }
                }
                v
            }
        }
    }
}

/// Balls given explicitly (file or checkpoint), padded to 3 components.
#[derive(Debug, Clone, Default)]
pub struct BallSet {
    pub pos: Vec<[f64; 3]>,
    pub radius: Vec<f64>,
    pub vel: Vec<[f64; 3]>,
    /// 2D: spin in component 2.
    pub spin: Vec<[f64; 3]>,
}

/// Everything read from disk.
#[derive(Debug, Clone)]
pub struct Inputs {
    pub terrain: Terrain,
    pub body: Option<Body>,
    pub balls: Option<BallSet>,
}

fn read_err(e: ReadError, named_by: &str) -> ScenarioError {
    match e {
        ReadError::Io { path, source } => {
            ScenarioError::new(&path, format!("cannot read: {source}"))
                .hint(format!("named by `{named_by}`"))
        }
        ReadError::Syntax {
            path,
            location,
            expected,
            found,
        } => {
            let mut se = ScenarioError::new(&path, format!("expected {expected}, found {found}"));
            match location {
                talus_io::Location::Line(l) => {
                    se.line = l;
                    se.col = 1;
                }
                talus_io::Location::Byte(b) => se.message = format!("at byte {b}: {}", se.message),
                talus_io::Location::End => {
                    se.message = format!("at the end of the file: {}", se.message)
                }
                talus_io::Location::File => {}
            }
            se.hint(format!("named by `{named_by}`"))
        }
    }
}

fn read_mesh(p: &Path, named_by: &str) -> Result<TriMesh, ScenarioError> {
    let ext = p
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let m = match ext.as_str() {
        "stl" => talus_io::stl::read_stl(p),
        "obj" => talus_io::obj::read_obj(p),
        _ => {
            return Err(ScenarioError::new(p, "expected an `.stl` or `.obj` mesh")
                .hint(format!("named by `{named_by}`")))
        }
    }
    .map_err(|e| read_err(e, named_by))?;
    if m.triangles.is_empty() {
        return Err(
            ScenarioError::new(p, "the mesh has no (non-degenerate) triangles")
                .hint(format!("named by `{named_by}`")),
        );
    }
    Ok(m)
}

/// Side walls under the boundary edges of `top`, down to `z_bottom`.
fn skirt(top: &TriMesh, z_bottom: f64) -> TriMesh {
    let mut soup = Vec::new();
    for [a, b] in geometry::boundary_edges(top) {
        let (pa, pb) = (top.vertices[a as usize], top.vertices[b as usize]);
        let (qa, qb) = ([pa[0], pa[1], z_bottom], [pb[0], pb[1], z_bottom]);
        soup.push([pa, pb, qb]);
        soup.push([pa, qb, qa]);
    }
    TriMesh::from_soup(soup)
}

/// Reads the terrain and the source.
pub fn load_inputs(sc: &Scenario) -> Result<Inputs, ScenarioError> {
    let terrain = match &sc.terrain {
        TerrainSpec::Points(p) => Terrain::Lines(vec![p.clone()]),
        TerrainSpec::Csv(p) => Terrain::Lines(vec![
            talus_io::profile::read_profile_csv(p).map_err(|e| read_err(e, "terrain.csv"))?
        ]),
        TerrainSpec::Dxf(p, layer) => {
            let lines =
                talus_io::dxf::read_dxf_polylines(p).map_err(|e| read_err(e, "terrain.dxf"))?;
            let lines: Vec<Vec<[f64; 2]>> = lines
                .into_iter()
                .filter(|l| layer.as_ref().map_or(true, |n| &l.layer == n))
                .map(|l| {
                    let mut pts = l.points;
                    if l.closed && pts.len() > 2 {
                        pts.push(pts[0]);
                    }
                    pts
                })
                .filter(|p| p.len() >= 2)
                .collect();
            if lines.is_empty() {
                let what = layer
                    .as_ref()
                    .map_or(String::new(), |n| format!(" on layer `{n}`"));
                return Err(ScenarioError::new(
                    p,
                    format!("no polyline with two or more vertices{what} in the ENTITIES section"),
                )
                .hint("named by `terrain.dxf`"));
            }
            Terrain::Lines(lines)
        }
        TerrainSpec::Stl(p) => Terrain::Mesh(MeshIndex::new(read_mesh(p, "terrain.stl")?)),
        TerrainSpec::Obj(p) => Terrain::Mesh(MeshIndex::new(read_mesh(p, "terrain.obj")?)),
    };
    let mut body = None;
    let mut balls = None;
    match &sc.source {
        SourceSpec::Polygon(p) => body = Some(Body::Polygon(p.clone())),
        SourceSpec::PolygonCsv(p) => {
            let pts = talus_io::profile::read_profile_csv(p)
                .map_err(|e| read_err(e, "source.polygon_csv"))?;
            if pts.len() < 3 || geometry::polygon_area(&pts) == 0.0 {
                return Err(ScenarioError::new(
                    p,
                    "a source polygon needs at least 3 vertices enclosing a non-zero area",
                )
                .hint("named by `source.polygon_csv`"));
            }
            body = Some(Body::Polygon(pts));
        }
        SourceSpec::Mesh(p) => {
            let m = read_mesh(p, "source.mesh")?;
            if !geometry::boundary_edges(&m).is_empty() {
                return Err(ScenarioError::new(
                    p,
                    "the source mesh is not closed (some edges belong to one triangle only)",
                )
                .hint("use a watertight mesh, or `between = { top, bottom }`"));
            }
            body = Some(Body::Closed(MeshIndex::new(m)));
        }
        SourceSpec::Between(top, bottom) => {
            let t = read_mesh(top, "source.between.top")?;
            let (b, bottom_is_terrain) = match bottom {
                Some(p) => (
                    MeshIndex::new(read_mesh(p, "source.between.bottom")?),
                    false,
                ),
                None => match &terrain {
                    Terrain::Mesh(m) => (m.clone(), true),
                    Terrain::Lines(_) => unreachable!("validated: 3D terrain is a mesh"),
                },
            };
            let zb = b.bounds().0[2] - 1.0;
            let s = MeshIndex::new(skirt(&t, zb));
            body = Some(Body::Between {
                top: MeshIndex::new(t),
                bottom: b,
                skirt: s,
                bottom_is_terrain,
            });
        }
        SourceSpec::Balls(p) => {
            let mut set = BallSet::default();
            if sc.dimension == 2 {
                let r =
                    talus_io::balls::read_balls_2d(p).map_err(|e| read_err(e, "source.balls"))?;
                set.pos = r.pos.iter().map(|q| [q[0], q[1], 0.0]).collect();
                set.radius = r.radius.clone();
                set.vel = r.vel.as_ref().map_or(vec![[0.0; 3]; r.len()], |v| {
                    v.iter().map(|q| [q[0], q[1], 0.0]).collect()
                });
                set.spin = r.spin.as_ref().map_or(vec![[0.0; 3]; r.len()], |v| {
                    v.iter().map(|&w| [0.0, 0.0, w]).collect()
                });
            } else {
                let r =
                    talus_io::balls::read_balls_3d(p).map_err(|e| read_err(e, "source.balls"))?;
                set.pos = r.pos.clone();
                set.radius = r.radius.clone();
                set.vel = r.vel.clone().unwrap_or(vec![[0.0; 3]; r.len()]);
                set.spin = r.spin.clone().unwrap_or(vec![[0.0; 3]; r.len()]);
            }
            if set.pos.is_empty() {
                return Err(ScenarioError::new(p, "the ball file holds no balls")
                    .hint("named by `source.balls`"));
            }
            balls = Some(set);
        }
        SourceSpec::Checkpoint(p) => {
            let bytes = std::fs::read(p).map_err(|e| {
                ScenarioError::new(p, format!("cannot read: {e}"))
                    .hint("named by `source.checkpoint`")
            })?;
            let set = if sc.dimension == 2 {
                crate::checkpoint::balls_of::<talus_core::D2>(&bytes)
            } else {
                crate::checkpoint::balls_of::<talus_core::D3>(&bytes)
            };
            balls = Some(
                set.map_err(|e| ScenarioError::new(p, e).hint("named by `source.checkpoint`"))?,
            );
        }
    }
    let inputs = Inputs {
        terrain,
        body,
        balls,
    };
    check_over_terrain(sc, &inputs)?;
    Ok(inputs)
}

/// Refuses a source that does not lie over the terrain.
fn check_over_terrain(sc: &Scenario, inp: &Inputs) -> Result<(), ScenarioError> {
    let src = Source::new(&sc.file, sc.text.clone());
    let key = match &sc.source {
        SourceSpec::Polygon(_) => "polygon",
        SourceSpec::PolygonCsv(_) => "polygon_csv",
        SourceSpec::Mesh(_) => "mesh",
        SourceSpec::Between(..) => "between",
        SourceSpec::Balls(_) => "balls",
        SourceSpec::Checkpoint(_) => "checkpoint",
    };
    let path = KeyPath::root().key("source").key(key);
    let (lo, hi, centre) = if let Some(b) = &inp.body {
        let (lo, hi) = b.bounds();
        (lo, hi, b.interior_point())
    } else {
        let b = inp.balls.as_ref().unwrap();
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut c = [0.0; 3];
        for p in &b.pos {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
                c[k] += p[k] / b.pos.len() as f64;
            }
        }
        (lo, hi, c)
    };
    let (tlo, thi) = inp.terrain.plan_bounds();
    let plan_dims = if sc.dimension == 2 { 1 } else { 2 };
    for k in 0..plan_dims {
        if lo[k] < tlo[k] || hi[k] > thi[k] {
            let axis = ["x", "y"][k];
            return Err(src.error(&path, format!(
                "the source body lies outside the terrain: its {axis} range [{:.3}, {:.3}] m is not within the terrain's [{:.3}, {:.3}] m",
                lo[k], hi[k], tlo[k], thi[k]
            )));
        }
    }
    let up = sc.dimension as usize - 1;
    match inp.terrain.height(centre[0], centre[1]) {
        Some(h) if centre[up] > h => {}
        Some(h) => {
            return Err(src.error(&path, format!(
                "the source body lies below the terrain: its centre is at elevation {:.3} m where the terrain is at {:.3} m",
                centre[up], h
            )))
        }
        None => return Err(src.error(&path, "the source body lies outside the terrain: no terrain under its centre")),
    }
    if let Some(b) = &inp.body {
        if b.volume() <= 0.0 {
            return Err(src.error(&path, "the source body has no volume"));
        }
    }
    Ok(())
}
