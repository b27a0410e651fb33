//! talus-core: the DEM engine — balls, walls, contact detection, PFC contact physics and the
//! cycle. No file formats, no TOML, no CLI.

pub mod balls;
pub mod bonds;
pub mod contact;
pub mod detect;
pub mod forces;
#[cfg(target_arch = "x86_64")]
mod lanes;
pub mod math;
mod memory;
mod shared;
mod travel;
pub mod walls;
pub mod world;

pub use balls::Balls;
pub use contact::{
    ContactModel, ContactTable, Dashpot, DashpotCoefficients, FrictionBasis, LinMode, NormalLaw,
    Stiffness,
};
pub use glam::{DQuat, DVec2, DVec3};
pub use math::{Dim, Vector, D2, D3};
pub use walls::{FacetMesh, Velocity, Wall, WallMotion};
pub use world::{EnergyReport, Ratios, StepError, Timestep, World};
