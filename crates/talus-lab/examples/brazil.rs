//! Diagnostic: a Brazilian test of a material with a given diameter (in R_min), 2D.
use talus_core::D2;
use talus_lab::{tests, Material};
fn main() {
    let path = std::env::args().nth(1).expect("material file");
    let dia: f64 = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(40.0);
    let mut m = Material::read(std::path::Path::new(&path)).unwrap();
    m.specimen.width = Some(dia * m.particles.radius_min);
    let (run, s) = tests::brazilian::<D2>(&m).unwrap();
    let c = &s.world.bonds().cracks;
    let ys: Vec<String> = c
        .iter()
        .take(6)
        .map(|k| format!("{:.3}", k.pos[1] / m.specimen.width.unwrap()))
        .collect();
    println!(
        "σt {:.4e} balls {} cracks {} first crack heights / D {:?}",
        run.peak,
        run.balls,
        c.len(),
        ys
    );
}
