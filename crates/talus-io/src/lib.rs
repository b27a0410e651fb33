//! File formats for talus: terrain and ball readers, VTK/PVD and CSV writers, all output written atomically.
//!
//! The crate knows nothing about the engine: it takes and returns plain data
//! (`[f64; 3]` points, `[u32; 3]` triangles, `[f64; 2]` polylines, slices of `f64`).
//! Lengths are in whatever unit the input file uses (talus works in metres).
//!
//! Every reader has a `read_*` form taking a path and a `parse_*` form taking the
//! file's content plus a name used in error messages. Every error names the file,
//! the line (or byte offset for binary formats) and what was expected.
//!
//! | module | reads | writes |
//! |---|---|---|
//! | [`stl`] | ASCII and binary STL → [`TriMesh`] | binary and ASCII STL |
//! | [`obj`] | Wavefront OBJ → [`TriMesh`] | |
//! | [`dxf`] | ASCII DXF polylines → [`Polyline2`] | |
//! | [`profile`] | `x,y` profile CSV → `Vec<[f64; 2]>` | |
//! | [`grid`] | ESRI ASCII grid → [`Raster`] | ESRI ASCII grid |
//! | [`balls`] | ball text files → [`BallRecords`] | ball text files |
//! | [`vtk`] | | `.vtu` points, `.vtp` polydata |
//! | [`pvd`] | | `.pvd` time-series collections |
//! | [`csv`] | | CSV tables and appending histories |
//! | [`atomic`] | | temp file + fsync + rename |

pub mod atomic;
pub mod balls;
pub mod csv;
pub mod dxf;
pub mod error;
pub mod grid;
pub mod mesh;
pub mod obj;
pub mod profile;
pub mod pvd;
pub mod stl;
mod text;
pub mod vtk;

pub use atomic::{write_atomic, AtomicFile};
pub use balls::{BallRecords, BallRecords2, BallRecords3};
pub use dxf::Polyline2;
pub use error::{Location, ReadError, WriteError};
pub use grid::Raster;
pub use mesh::{MeshBuilder, TriMesh};
pub use pvd::{PvdEntry, PvdWriter};
pub use vtk::{Field, FieldData, PolyData, VtkPoint};
