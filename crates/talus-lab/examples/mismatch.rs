//! Print the platen mismatch along a small 2D UCS curve (a diagnostic for the loading rate).
use talus_core::D2;
use talus_lab::{tests, Material};
fn main() {
    let path = std::env::args().nth(1).expect("material file");
    let mut m = Material::read(std::path::Path::new(&path)).unwrap();
    m.specimen.width = Some(30.0 * m.particles.radius_min);
    m.test.seat_stress = Some(0.1e6);
    let (run, _) = tests::ucs::<D2>(&m).unwrap();
    println!(
        "peak {:.4e} mismatch at peak {:.4} max(25-75%) {:.4}",
        run.peak, run.mismatch_at_peak, run.mismatch_max
    );
    for s in run
        .samples
        .iter()
        .step_by(10)
        .take_while(|s| s.strain <= run.peak_strain)
    {
        println!(
            "{:.4e} {:.4} {:.4} {}",
            s.strain,
            s.stress / run.peak,
            (s.stress_top - s.stress_bottom) / s.stress,
            s.cracks_tension + s.cracks_shear
        );
    }
}
