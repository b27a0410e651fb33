//! Reads the real terrain and ball files shipped beside the repository in `shared/data`.

use talus_io::vtk::{self, Field};
use talus_io::{balls, grid, stl, TriMesh};

const MAUNGA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/maunga-whau-10m.asc"
);
const JACKSBORO: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/jacksboro-75m.asc"
);
const COL20K: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/peers/data/col20k.xyz"
);
const FLOW20K: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/peers/data/flow20k.xyz"
);

/// A per-test scratch directory, removed on drop unless `TALUS_IO_KEEP` is set
/// (keep the files to open them in ParaView or meshio by hand).
struct Scratch(std::path::PathBuf);

impl Scratch {
    fn new(test: &str) -> Self {
        let d = std::env::temp_dir().join(format!("talus-io-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Scratch(d)
    }
    fn join(&self, name: &str) -> std::path::PathBuf {
        self.0.join(name)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::env::var_os("TALUS_IO_KEEP").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

#[test]
fn maunga_whau_grid_and_mesh() {
    let dir = Scratch::new("maunga_whau_grid_and_mesh");
    let r = grid::read_esri_ascii(MAUNGA).unwrap();
    assert_eq!((r.ncols, r.nrows, r.cellsize), (87, 61, 10.0));
    assert_eq!((r.x0, r.y0), (5.0, 5.0));
    assert_eq!(r.value_range(), Some((94.0, 195.0)));
    // The file's first value (north-west corner) lands in the top row.
    assert_eq!(r.get(0, 60), Some(103.0));

    let m = r.to_trimesh();
    assert_eq!(m.vertices.len(), 87 * 61);
    assert_eq!(m.triangles.len(), 2 * 86 * 60);
    // Surface area: at least the plan area 860 m × 600 m, a little more on the slopes.
    let (plan, area) = (860.0 * 600.0, m.area());
    assert!(area > plan && area < 1.3 * plan, "{area}");
    assert!(m.triangles.iter().all(|t| m.normal(t)[2] > 0.0));
    // Already welded: welding again changes nothing in size.
    let w = m.welded();
    assert_eq!(
        (w.vertices.len(), w.triangles.len()),
        (m.vertices.len(), m.triangles.len())
    );

    // Through STL and back: coordinates are exact in f32, so the mesh survives unchanged.
    let p = dir.join("maunga.stl");
    stl::write_stl_binary(&p, &m).unwrap();
    assert_eq!(std::fs::metadata(&p).unwrap().len(), 84 + 50 * 10320);
    let back = stl::read_stl(&p).unwrap();
    assert_eq!(back.vertices.len(), m.vertices.len());
    assert_eq!(back.triangles.len(), m.triangles.len());
    assert_eq!(same_facets(&back), same_facets(&m));
    let pa = dir.join("maunga-ascii.stl");
    stl::write_stl_ascii(&pa, &m, "maunga whau").unwrap();
    assert_eq!(stl::read_stl(&pa).unwrap(), back);
    vtk::write_vtp_mesh(dir.join("maunga.vtp"), &m).unwrap();
}

fn same_facets(m: &TriMesh) -> Vec<[[u64; 3]; 3]> {
    let mut v: Vec<_> = m
        .triangles
        .iter()
        .map(|t| m.corners(t).map(|p| p.map(f64::to_bits)))
        .collect();
    v.sort();
    v
}

#[test]
fn jacksboro_grid() {
    let r = grid::read_esri_ascii(JACKSBORO).unwrap();
    assert_eq!((r.ncols, r.nrows, r.cellsize), (400, 422, 75.0));
    let (lo, hi) = r.value_range().unwrap();
    assert!(
        (243.0..245.5).contains(&lo) && (1073.0..1075.5).contains(&hi),
        "{lo} {hi}"
    );
    assert_eq!(r.to_trimesh().triangles.len(), 2 * 399 * 421);
}

#[test]
fn peer_ball_files() {
    let dir = Scratch::new("peer_ball_files");
    let c = balls::read_balls_3d(COL20K).unwrap();
    assert_eq!(c.len(), 20_628);
    assert!(c.vel.is_none());
    assert!(c.radius.iter().all(|&r| r == 0.005));
    let f = balls::read_balls_3d(FLOW20K).unwrap();
    assert_eq!(f.len(), 20_628);
    assert_eq!(f.pos[0], [0.161261035, -0.197918828, 0.004952894]);
    assert_eq!(
        f.vel.as_ref().unwrap()[0],
        [0.569117904, -0.735613511, -0.186190488]
    );
    assert_eq!(
        f.spin.as_ref().unwrap()[0],
        [50.2504682, 55.7472741, -16.585893]
    );

    let p = dir.join("flow.xyz");
    balls::write_balls_3d(&p, &f, "flow20k copy").unwrap();
    assert_eq!(balls::read_balls_3d(&p).unwrap(), f);

    let id: Vec<u32> = (0..f.len() as u32).collect();
    let fields = [
        Field::scalar("radius", &f.radius),
        Field::vector("velocity", f.vel.as_ref().unwrap()),
        Field::vector("spin", f.spin.as_ref().unwrap()),
        Field::u32("id", &id),
    ];
    vtk::write_vtu_points(dir.join("flow20k.vtu"), &f.pos, &fields).unwrap();
}
