//! Regenerates the 3D example's meshes from the Maunga Whau elevation grid:
//!
//! ```text
//! cargo run -p talus-scenario --example make_maunga_whau -- path/to/maunga-whau-10m.asc examples/3d/data
//! ```
//!
//! Writes `maunga-whau-10m.stl` (the whole grid triangulated through the cell centres) and
//! `maunga-whau-source-top.stl`: the terrain over an 8 × 6-cell patch on the inner slope of
//! the crater's western rim (cells 20–27 west→east, 31–36 south→north, about 25° dipping
//! east into the crater, so that the debris stays on the grid), raised by 12 m. The
//! example's source body is the volume between the two.

use talus_io::grid::{read_esri_ascii, Raster};
use talus_io::stl::write_stl_binary;

const PATCH_COL: usize = 20;
const PATCH_ROW: usize = 31;
const PATCH_NC: usize = 8;
const PATCH_NR: usize = 6;
const THICKNESS: f64 = 12.0;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        eprintln!("usage: make_maunga_whau GRID.asc OUTDIR");
        std::process::exit(2);
    }
    let r = read_esri_ascii(&args[1]).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    let out = std::path::Path::new(&args[2]);
    write_stl_binary(out.join("maunga-whau-10m.stl"), &r.to_trimesh()).expect("write terrain");
    let mut values = Vec::new();
    for row in PATCH_ROW..PATCH_ROW + PATCH_NR {
        for col in PATCH_COL..PATCH_COL + PATCH_NC {
            values.push(r.get(col, row).expect("patch has no missing cells") + THICKNESS);
        }
    }
    let [x0, y0] = r.cell_centre(PATCH_COL, PATCH_ROW);
    let patch = Raster {
        ncols: PATCH_NC,
        nrows: PATCH_NR,
        x0,
        y0,
        cellsize: r.cellsize,
        values,
        nodata: None,
    };
    write_stl_binary(out.join("maunga-whau-source-top.stl"), &patch.to_trimesh())
        .expect("write source top");
    println!(
        "wrote {} and the source top ({} triangles)",
        out.join("maunga-whau-10m.stl").display(),
        patch.to_trimesh().triangles.len()
    );
}
