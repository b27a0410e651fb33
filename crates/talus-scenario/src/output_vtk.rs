//! VTK output for ParaView: balls as `.vtu` points (radius, velocity, speed, displacement,
//! material, group, monitor, id), walls as `.vtp`, and `run.pvd` tying them into a time
//! series (part 0 balls, part 1 walls). All files are written atomically.

use crate::error::Result;
use crate::monitors::Monitor;
use std::collections::HashMap;
use std::path::Path;
use talus_core::walls::WallShape;
use talus_core::{Dim, Vector, World};
use talus_io::vtk::write_vtp;
use talus_io::{Field, PolyData, PvdEntry, PvdWriter};

/// Writes the balls at the current state to `out/<rel>`.
pub fn write_balls<D: Dim>(
    out: &Path,
    rel: &str,
    w: &World<D>,
    monitors: &[Monitor],
) -> Result<()> {
    let b = &w.balls;
    let pts: Vec<[f64; 3]> = b.pos.iter().map(|p| p.to3()).collect();
    let vel: Vec<[f64; 3]> = b.vel.iter().map(|p| p.to3()).collect();
    let disp: Vec<[f64; 3]> = b.displacements().map(|p| p.to3()).collect();
    let speed: Vec<f64> = b.vel.iter().map(|v| v.norm()).collect();
    let mat: Vec<u32> = b.material.iter().map(|&m| m as u32).collect();
    let grp: Vec<u32> = b.group.iter().map(|&g| g as u32).collect();
    let mon_of: HashMap<u32, i32> = monitors
        .iter()
        .enumerate()
        .map(|(k, m)| (m.id, k as i32))
        .collect();
    let mon: Vec<i32> =
        b.id.iter()
            .map(|id| *mon_of.get(id).unwrap_or(&-1))
            .collect();
    let fields = [
        Field::scalar("radius", &b.radius),
        Field::vector("velocity", &vel),
        Field::scalar("speed", &speed),
        Field::vector("displacement", &disp),
        Field::u32("material", &mat),
        Field::u32("group", &grp),
        Field::i32("monitor", &mon),
        Field::u32("id", &b.id),
    ];
    talus_io::vtk::write_vtu_points(out.join(rel), &pts, &fields)?;
    Ok(())
}

/// Writes all walls (in their current position) to `out/<rel>`.
pub fn write_walls<D: Dim>(out: &Path, rel: &str, w: &World<D>) -> Result<()> {
    let mut pts: Vec<[f64; 3]> = Vec::new();
    let mut segs: Vec<[u32; 2]> = Vec::new();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut wall_seg: Vec<u32> = Vec::new();
    let mut wall_tri: Vec<u32> = Vec::new();
    for (k, wall) in w.walls.iter().enumerate() {
        if let WallShape::Mesh(m) = &wall.shape {
            let base = pts.len() as u32;
            pts.extend(m.vertices.iter().map(|v| wall.to_world(*v).to3()));
            for f in &m.facets {
                let ix = f.as_ref();
                if ix.len() == 2 {
                    segs.push([base + ix[0], base + ix[1]]);
                    wall_seg.push(k as u32);
                } else {
                    tris.push([base + ix[0], base + ix[1], base + ix[2]]);
                    wall_tri.push(k as u32);
                }
            }
        }
    }
    wall_seg.extend(wall_tri);
    let cells = [Field::u32("wall", &wall_seg)];
    write_vtp(
        out.join(rel),
        &PolyData {
            points: &pts,
            segments: &segs,
            triangles: &tris,
            point_data: &[],
            cell_data: &cells,
        },
    )?;
    Ok(())
}

/// Rewrites `out/run.pvd` from the frames: part 0 the balls, part 1 the walls file.
pub fn write_pvd(out: &Path, frames: &[(f64, String)], walls: &str) -> Result<()> {
    let mut entries = Vec::new();
    for (t, f) in frames {
        entries.push(PvdEntry {
            time: *t,
            part: 0,
            file: f.clone(),
        });
        entries.push(PvdEntry {
            time: *t,
            part: 1,
            file: walls.to_string(),
        });
    }
    PvdWriter::with_entries(out.join("run.pvd"), entries).write()?;
    Ok(())
}
