//! Writes VTK files and reads them back with a minimal independent parser of the XML header and appended block.

use talus_io::pvd::PvdWriter;
use talus_io::vtk::{self, Field, PolyData};

/// One decoded `DataArray`.
#[derive(Debug)]
struct Array {
    parent: String,
    name: String,
    ty: String,
    ncomp: usize,
    values: Vec<f64>,
}

/// The root element's attributes, each `Piece`'s attributes and all arrays.
struct VtkFile {
    root: Vec<(String, String)>,
    piece: Vec<(String, String)>,
    arrays: Vec<Array>,
}

impl VtkFile {
    fn array(&self, parent: &str, name: &str) -> &Array {
        self.arrays
            .iter()
            .find(|a| a.parent == parent && a.name == name)
            .unwrap_or_else(|| panic!("no array {parent}/{name}"))
    }
    fn piece(&self, key: &str) -> usize {
        attr(&self.piece, key).parse().unwrap()
    }
}

fn attr<'a>(attrs: &'a [(String, String)], key: &str) -> &'a str {
    attrs
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.as_str())
        .unwrap_or("")
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

fn parse_attrs(tag: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = tag;
    while let Some(eq) = rest.find("=\"") {
        let key = rest[..eq].rsplit(' ').next().unwrap().trim().to_string();
        let after = &rest[eq + 2..];
        let end = after.find('"').unwrap();
        out.push((key, unescape(&after[..end])));
        rest = &after[end + 1..];
    }
    out
}

fn read_vtk(path: &std::path::Path) -> VtkFile {
    let bytes = std::fs::read(path).unwrap();
    let marker = b"<AppendedData encoding=\"raw\">";
    let at = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .expect("appended block");
    let underscore = at
        + marker.len()
        + bytes[at + marker.len()..]
            .iter()
            .position(|&b| b == b'_')
            .unwrap();
    let base = underscore + 1;
    let header = std::str::from_utf8(&bytes[..at]).unwrap();
    let tail = b"\n</AppendedData>\n</VTKFile>\n";
    assert!(bytes.ends_with(tail));
    let data_end = bytes.len() - tail.len();

    let (mut root, mut piece, mut arrays) = (Vec::new(), Vec::new(), Vec::new());
    let mut stack: Vec<String> = Vec::new();
    let mut blocks: Vec<(usize, usize)> = Vec::new(); // (offset, size with header)
    for raw in header.split('<').skip(1) {
        let tag = raw.split('>').next().unwrap();
        if tag.starts_with('?') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(stack.pop().as_deref(), Some(name.trim()), "unbalanced XML");
            continue;
        }
        let name = tag
            .split_whitespace()
            .next()
            .unwrap()
            .trim_end_matches('/')
            .to_string();
        let attrs = parse_attrs(tag);
        match name.as_str() {
            "VTKFile" => root = attrs.clone(),
            "Piece" => piece = attrs.clone(),
            "DataArray" => {
                assert_eq!(attr(&attrs, "format"), "appended");
                let off: usize = attr(&attrs, "offset").parse().unwrap();
                let start = base + off;
                let n = u64::from_le_bytes(bytes[start..start + 8].try_into().unwrap()) as usize;
                let body = &bytes[start + 8..start + 8 + n];
                blocks.push((off, 8 + n));
                let ty = attr(&attrs, "type").to_string();
                let values: Vec<f64> = match ty.as_str() {
                    "Float64" => body
                        .chunks_exact(8)
                        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                        .collect(),
                    "Int64" => body
                        .chunks_exact(8)
                        .map(|c| i64::from_le_bytes(c.try_into().unwrap()) as f64)
                        .collect(),
                    "Int32" => body
                        .chunks_exact(4)
                        .map(|c| i32::from_le_bytes(c.try_into().unwrap()) as f64)
                        .collect(),
                    "UInt32" => body
                        .chunks_exact(4)
                        .map(|c| u32::from_le_bytes(c.try_into().unwrap()) as f64)
                        .collect(),
                    "UInt8" => body.iter().map(|&b| b as f64).collect(),
                    t => panic!("unexpected type {t}"),
                };
                arrays.push(Array {
                    parent: stack.last().cloned().unwrap_or_default(),
                    name: attr(&attrs, "Name").to_string(),
                    ty,
                    ncomp: attr(&attrs, "NumberOfComponents").parse().unwrap(),
                    values,
                });
            }
            _ => {}
        }
        if !tag.ends_with('/') {
            stack.push(name);
        }
    }
    assert_eq!(
        stack,
        vec!["VTKFile".to_string()],
        "only VTKFile stays open before the data"
    );
    // The arrays tile the appended block exactly: no gaps, no overlaps, nothing left over.
    blocks.sort();
    let mut end = 0;
    for (off, size) in blocks {
        assert_eq!(off, end, "arrays are not contiguous");
        end = off + size;
    }
    assert_eq!(base + end, data_end, "appended block size");
    VtkFile {
        root,
        piece,
        arrays,
    }
}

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
fn vtu_points_with_fields() {
    let dir = Scratch::new("vtu_points_with_fields");
    let pos = [[0.0, 1.0, 2.0], [3.0, 4.0, 5.0], [-1.5, 2.25, 1e-300]];
    let radius = [0.5, 0.25, 0.125];
    let vel = [[1.0, 0.0, -1.0], [2.0, 2.0, 2.0], [0.0, 0.0, 9.81]];
    let id = [7u32, 8, u32::MAX];
    let group = [-1i32, 0, 3];
    let p = dir.join("balls.vtu");
    vtk::write_vtu_points(
        &p,
        &pos,
        &[
            Field::scalar("radius", &radius),
            Field::vector("velocity", &vel),
            Field::u32("id", &id),
            Field::i32("group <a&b>", &group),
        ],
    )
    .unwrap();
    let f = read_vtk(&p);
    assert_eq!(attr(&f.root, "type"), "UnstructuredGrid");
    assert_eq!(attr(&f.root, "header_type"), "UInt64");
    assert_eq!(attr(&f.root, "byte_order"), "LittleEndian");
    assert_eq!(
        (f.piece("NumberOfPoints"), f.piece("NumberOfCells")),
        (3, 3)
    );
    assert_eq!(f.array("Points", "Points").values, pos.as_flattened());
    assert_eq!(f.array("PointData", "radius").values, radius);
    let v = f.array("PointData", "velocity");
    assert_eq!((v.ncomp, v.ty.as_str()), (3, "Float64"));
    assert_eq!(v.values, vel.as_flattened());
    assert_eq!(
        f.array("PointData", "id").values,
        [7.0, 8.0, u32::MAX as f64]
    );
    assert_eq!(f.array("PointData", "group <a&b>").values, [-1.0, 0.0, 3.0]);
    assert_eq!(f.array("Cells", "connectivity").values, [0.0, 1.0, 2.0]);
    assert_eq!(f.array("Cells", "offsets").values, [1.0, 2.0, 3.0]);
    assert_eq!(f.array("Cells", "types").values, [1.0, 1.0, 1.0]);
}

#[test]
fn vtu_2d_points_are_padded() {
    let dir = Scratch::new("vtu_2d_points_are_padded");
    let pos = [[1.0, 2.0], [3.0, 4.0]];
    let vel = [[0.5, -0.5], [1.0, 1.0]];
    let p = dir.join("balls2d.vtu");
    vtk::write_vtu_points(&p, &pos, &[Field::vector2("velocity", &vel)]).unwrap();
    let f = read_vtk(&p);
    assert_eq!(
        f.array("Points", "Points").values,
        [1.0, 2.0, 0.0, 3.0, 4.0, 0.0]
    );
    assert_eq!(
        f.array("PointData", "velocity").values,
        [0.5, -0.5, 0.0, 1.0, 1.0, 0.0]
    );
}

#[test]
fn empty_vtu_is_valid() {
    let dir = Scratch::new("empty_vtu_is_valid");
    let p = dir.join("empty.vtu");
    vtk::write_vtu_points::<[f64; 3]>(&p, &[], &[]).unwrap();
    let f = read_vtk(&p);
    assert_eq!(f.piece("NumberOfPoints"), 0);
    assert!(f.array("Points", "Points").values.is_empty());
}

#[test]
fn vtp_triangles_and_segments_with_cell_data() {
    let dir = Scratch::new("vtp_triangles_and_segments_with_cell_data");
    let pts = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.5],
        [0.0, 1.0, 0.5],
    ];
    let tris = [[0u32, 1, 2], [0, 2, 3]];
    let segs = [[0u32, 2]];
    let force = [10.0, 0.0, 0.0]; // one per cell: segment first, then the two triangles
    let kind = [1u32, 2, 2];
    let height = [0.0, 0.0, 0.5, 0.5];
    let p = dir.join("wall.vtp");
    vtk::write_vtp(
        &p,
        &PolyData {
            points: &pts,
            segments: &segs,
            triangles: &tris,
            point_data: &[Field::scalar("z", &height)],
            cell_data: &[Field::scalar("force", &force), Field::u32("kind", &kind)],
        },
    )
    .unwrap();
    let f = read_vtk(&p);
    assert_eq!(attr(&f.root, "type"), "PolyData");
    assert_eq!((f.piece("NumberOfLines"), f.piece("NumberOfPolys")), (1, 2));
    assert_eq!(f.array("Lines", "connectivity").values, [0.0, 2.0]);
    assert_eq!(f.array("Lines", "offsets").values, [2.0]);
    assert_eq!(
        f.array("Polys", "connectivity").values,
        [0.0, 1.0, 2.0, 0.0, 2.0, 3.0]
    );
    assert_eq!(f.array("Polys", "offsets").values, [3.0, 6.0]);
    assert_eq!(f.array("CellData", "force").values, force);
    assert_eq!(f.array("CellData", "kind").values, [1.0, 2.0, 2.0]);
    assert_eq!(f.array("PointData", "z").values, height);

    // Bonds only, in 2D.
    let p = dir.join("bonds.vtp");
    let bp = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
    vtk::write_vtp_segments(
        &p,
        &bp,
        &[[0, 1], [1, 2]],
        &[Field::scalar("strength", &[1.0, 2.0])],
    )
    .unwrap();
    let f = read_vtk(&p);
    assert_eq!((f.piece("NumberOfLines"), f.piece("NumberOfPolys")), (2, 0));
    assert_eq!(f.array("CellData", "strength").values, [1.0, 2.0]);
    assert!(f.arrays.iter().all(|a| a.parent != "Polys"));
}

#[test]
fn pvd_lists_written_files() {
    let dir = Scratch::new("pvd_lists_written_files");
    let pvd = dir.join("series.pvd");
    let mut w = PvdWriter::new(&pvd);
    for k in 0..3 {
        let name = format!("step_{k:04}.vtu");
        vtk::write_vtu_points(pvd.with_file_name(&name), &[[k as f64, 0.0, 0.0]], &[]).unwrap();
        w.add(0.1 * k as f64, name).unwrap();
    }
    let s = std::fs::read_to_string(&pvd).unwrap();
    let files: Vec<&str> = s
        .split("file=\"")
        .skip(1)
        .map(|t| t.split('"').next().unwrap())
        .collect();
    assert_eq!(files, ["step_0000.vtu", "step_0001.vtu", "step_0002.vtu"]);
    for f in files {
        let v = read_vtk(&pvd.with_file_name(f));
        assert_eq!(v.piece("NumberOfPoints"), 1);
    }
    assert!(s.contains("timestep=\"0.2\""));
}
