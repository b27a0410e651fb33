//! Writing a lab test's results: stress–strain CSV, PNG curves, JSON summary, and VTK files of
//! balls (with fragment labels), bonds (intact and broken) and cracks.

use std::path::{Path, PathBuf};
use talus_core::contact::bond::BreakMode;
use talus_core::{Dim, Vector};
use talus_io::vtk::{write_vtp_segments, write_vtu_points, Field};
use talus_plot::{Figure, Panel};

use crate::specimen::Specimen;
use crate::tests::{Run, Sample};
use crate::LabError;

/// The files written for one test.
#[derive(Clone, Debug, Default)]
pub struct Written {
    pub files: Vec<PathBuf>,
}

fn label_of(kind: &str, target: f64) -> String {
    match kind {
        "biaxial" | "triaxial" => format!("σ3 = {:.4} MPa", target / 1e6),
        "shear" => format!("σn = {:.4} MPa", target / 1e6),
        _ => "curve".to_string(),
    }
}

/// Write `<stem>.csv` (all runs, with a `target` column), `<stem>.png` and `<stem>.json`.
pub fn write_results(
    dir: &Path,
    stem: &str,
    kind: &str,
    runs: &[&Run],
    summary_json: &str,
) -> Result<Written, LabError> {
    std::fs::create_dir_all(dir).map_err(|e| LabError::Io(format!("{}: {e}", dir.display())))?;
    let mut w = Written::default();
    let mut header = vec!["target"];
    header.extend_from_slice(&Sample::HEADER);
    let mut rows = Vec::new();
    for r in runs {
        for s in &r.samples {
            let mut row = vec![r.target];
            row.extend_from_slice(&s.row());
            rows.push(row);
        }
    }
    let csv = dir.join(format!("{stem}.csv"));
    talus_io::csv::write_csv(&csv, &header, &rows)?;
    w.files.push(csv);

    let shear = kind == "shear";
    let (xl, yl) = if shear {
        ("shear displacement [mm]", "shear stress [MPa]")
    } else if kind == "brazilian" {
        ("platen strain [%]", "2F/(πDt) [MPa]")
    } else {
        ("axial strain [%]", "axial stress [MPa]")
    };
    let xs = if shear { 1e3 } else { 100.0 };
    let mut p1 = Panel::new(format!("{stem}: stress"))
        .x_label(xl)
        .y_label(yl);
    let mut p2 = Panel::new("cracks").x_label(xl).y_label("cracks");
    for r in runs {
        let lab = label_of(kind, r.target);
        p1 = p1.line(
            lab.clone(),
            r.samples
                .iter()
                .map(|s| (s.strain * xs, s.stress / 1e6))
                .collect(),
        );
        p2 = p2.line(
            format!("{lab} tension"),
            r.samples
                .iter()
                .map(|s| (s.strain * xs, s.cracks_tension as f64))
                .collect(),
        );
        p2 = p2.line(
            format!("{lab} shear"),
            r.samples
                .iter()
                .map(|s| (s.strain * xs, s.cracks_shear as f64))
                .collect(),
        );
    }
    let mut fig = Figure::new(900, 900).title(stem.to_string());
    fig.push(p1);
    fig.push(p2);
    let png = dir.join(format!("{stem}.png"));
    fig.save_png(&png)?;
    w.files.push(png);

    let json = dir.join(format!("{stem}.json"));
    talus_io::write_atomic(&json, summary_json.as_bytes())?;
    w.files.push(json);
    Ok(w)
}

/// Write `<stem>_balls.vtu` (radius, fragment, displacement), `<stem>_bonds.vtp` (segments
/// between the bonded centres: state 3 intact, 1 tension, 2 shear; kind) and
/// `<stem>_cracks.vtu` (crack points: mode 1 tension / 2 shear, time, radius).
pub fn write_vtk<D: Dim>(dir: &Path, stem: &str, s: &Specimen<D>) -> Result<Written, LabError> {
    let mut w = Written::default();
    let world = &s.world;
    let b = &world.balls;
    let pts: Vec<[f64; 3]> = b.pos.iter().map(|p| p.to3()).collect();
    let frag = world.fragments();
    let disp: Vec<[f64; 3]> = b.displacements().map(|d| d.to3()).collect();
    let ids: Vec<u32> = b.id.clone();
    let path = dir.join(format!("{stem}_balls.vtu"));
    write_vtu_points(
        &path,
        &pts,
        &[
            Field::scalar("radius", &b.radius),
            Field::u32("fragment", &frag.label),
            Field::u32("id", &ids),
            Field::vector("displacement", &disp),
        ],
    )?;
    w.files.push(path);

    let segs = world.bond_segments(false);
    let mut bp: Vec<[f64; 3]> = Vec::with_capacity(2 * segs.len());
    let mut conn = Vec::with_capacity(segs.len());
    let mut state = Vec::with_capacity(segs.len());
    let mut kind = Vec::with_capacity(segs.len());
    let mut radius = Vec::with_capacity(segs.len());
    for (a, c, k) in &segs {
        let bd = &world.bonds().bonds[*k as usize];
        conn.push([bp.len() as u32, bp.len() as u32 + 1]);
        bp.push(a.to3());
        bp.push(c.to3());
        state.push(bd.state as u32);
        kind.push(bd.kind as u32);
        radius.push(bd.geom.radius);
    }
    let path = dir.join(format!("{stem}_bonds.vtp"));
    write_vtp_segments(
        &path,
        &bp,
        &conn,
        &[
            Field::u32("state", &state),
            Field::u32("kind", &kind),
            Field::scalar("bond_radius", &radius),
        ],
    )?;
    w.files.push(path);

    let cr = &world.bonds().cracks;
    let cp: Vec<[f64; 3]> = cr.iter().map(|c| c.pos).collect();
    let mode: Vec<u32> = cr
        .iter()
        .map(|c| if c.mode == BreakMode::Tension { 1 } else { 2 })
        .collect();
    let time: Vec<f64> = cr.iter().map(|c| c.time).collect();
    let rad: Vec<f64> = cr.iter().map(|c| c.radius).collect();
    let path = dir.join(format!("{stem}_cracks.vtu"));
    write_vtu_points(
        &path,
        &cp,
        &[
            Field::u32("mode", &mode),
            Field::scalar("time", &time),
            Field::scalar("size", &rad),
        ],
    )?;
    w.files.push(path);
    Ok(w)
}

/// Crack log CSV: time, x, y, z, mode (1 tension, 2 shear), bond radius, materials, ball ids.
pub fn write_crack_log<D: Dim>(
    dir: &Path,
    stem: &str,
    s: &Specimen<D>,
) -> Result<PathBuf, LabError> {
    let rows: Vec<Vec<f64>> = s
        .world
        .bonds()
        .cracks
        .iter()
        .map(|c| {
            vec![
                c.time,
                c.pos[0],
                c.pos[1],
                c.pos[2],
                if c.mode == BreakMode::Tension {
                    1.0
                } else {
                    2.0
                },
                c.radius,
                c.mat1 as f64,
                c.mat2 as f64,
                c.id1 as f64,
                c.id2 as f64,
            ]
        })
        .collect();
    let path = dir.join(format!("{stem}_cracks.csv"));
    talus_io::csv::write_csv(
        &path,
        &[
            "time",
            "x",
            "y",
            "z",
            "mode",
            "bond_radius",
            "material1",
            "material2",
            "ball1",
            "ball2",
        ],
        &rows,
    )?;
    Ok(path)
}

/// Fragment size distribution CSV: per fragment of ≥ 2 balls, largest first.
pub fn write_fragments<D: Dim>(
    dir: &Path,
    stem: &str,
    s: &Specimen<D>,
) -> Result<PathBuf, LabError> {
    let f = s.world.fragments();
    let deq = f.equivalent_diameter::<D>();
    let rows: Vec<Vec<f64>> = f
        .sorted(2)
        .iter()
        .map(|&(k, n, v)| vec![k as f64, n as f64, v, deq[k]])
        .collect();
    let path = dir.join(format!("{stem}_fragments.csv"));
    talus_io::csv::write_csv(
        &path,
        &["fragment", "balls", "volume", "equivalent_diameter"],
        &rows,
    )?;
    Ok(path)
}
