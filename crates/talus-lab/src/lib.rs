//! talus-lab: virtual laboratory tests for bonded materials (MODELS.md §4–6, §9;
//! VALIDATION.md §2): build a specimen, bond it, load it quasi-statically, and report
//! strength and stiffness.
//!
//! | test | loading | reports |
//! |---|---|---|
//! | [`tests::ucs`] | frictionless platens, no confinement | UCS, Young's modulus, Poisson's ratio |
//! | [`tests::biaxial`] | platens + servo-controlled lateral walls at σ3 | peak σ1 per σ3, Mohr–Coulomb c, φ |
//! | [`tests::direct_shear`] | split box, servo normal stress, optional smooth joint | peak and residual τ per σ_n |
//! | [`tests::brazilian`] | disc between platens | σ_t = 2F/(πDt) |
//!
//! Specimens are built by [`specimen::build_box`]; [`output`] writes the CSV, PNG, JSON and
//! VTK files. Same material file and seed → same specimen and curve.

pub mod material;
pub mod output;
pub mod specimen;
pub mod tests;

pub use material::Material;

/// Everything that can go wrong in a lab test.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    #[error("{0}")]
    Material(String),
    #[error("the simulation stopped: {0}")]
    Step(#[from] talus_core::StepError),
    #[error("{0}")]
    Io(String),
    #[error(transparent)]
    Write(#[from] talus_io::WriteError),
    #[error(transparent)]
    Plot(#[from] talus_plot::PlotError),
}

/// Which test.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TestKind {
    Ucs,
    Biaxial,
    Shear,
    Brazilian,
}

impl TestKind {
    pub fn name(self) -> &'static str {
        match self {
            TestKind::Ucs => "ucs",
            TestKind::Biaxial => "biaxial",
            TestKind::Shear => "shear",
            TestKind::Brazilian => "brazilian",
        }
    }
}
