//! Verification of the engine against closed-form results and published benchmarks
//! (VALIDATION.md). One test binary, one module per case.

mod verification {
    mod chung_ooi;
    pub mod common;
    mod determinism;
    mod energy;
    mod guard;
    mod inclined_plane;
    mod mesh_walls;
    mod restitution;
    mod symmetry;
}
