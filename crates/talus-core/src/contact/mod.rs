//! Contact models: parameters (`model`), the force–displacement law (`law`) and restitution
//! calibration of dashpots (`restitution`).

pub mod bond;
pub mod joint;
pub mod law;
pub mod model;
pub mod restitution;

pub use law::{evaluate, ContactExtra, ContactHistory, ContactOutput, PairState};
pub use model::{
    ContactModel, ContactTable, Dashpot, DashpotCoefficients, FrictionBasis, LinMode, NormalLaw,
    Stiffness,
};
