//! talus scenarios: one TOML file per run, from terrain and source body to deposit.
//!
//! The layers, each in its own module:
//! - [`schema`]: raw serde types mirroring the file (unknown keys are errors), units in the docs;
//! - [`locate`] and [`validate`]: parsing with errors at file:line:column and nearest-key
//!   suggestions, then a validated [`Scenario`] with names resolved and defaults filled;
//! - [`inputs`]: the terrain and source files read into geometry; [`derived`]: estimates
//!   (critical timestep, ball count, memory) for `talus check`;
//! - [`fill`], [`build`], [`layers`]: the PFC build workflow (fill, expand, settle, cache,
//!   layers, delete containment, calm, reset);
//! - [`run`]: the loop with [`triggers`], [`observe`]rs, [`monitors`], then [`stages`],
//!   [`deposit`], [`summary`], [`output_vtk`], [`figures`]; [`checkpoint`] and [`state`] for
//!   bit-identical resume.
//!
//! The engine (talus-core) knows nothing of this crate; dimension is dispatched once in [`run`].

pub mod build;
pub mod checkpoint;
pub mod defaults;
pub mod deposit;
pub mod derived;
pub mod error;
pub mod figures;
pub mod fill;
pub mod geometry;
pub mod inputs;
pub mod layers;
pub mod locate;
pub mod monitors;
pub mod observe;
pub mod output_vtk;
pub mod progress;
pub mod quake;
pub mod run;
pub mod schema;
pub mod stages;
pub mod state;
pub mod summary;
pub mod triggers;
pub mod validate;

pub use error::{Error, ScenarioError};
pub use progress::{Observer, Progress, Quiet};
pub use run::{resume, run_scenario, Outcome, RunOptions};
pub use summary::Summary;
pub use validate::{from_text, load, Scenario};

/// The JSON schema of the scenario file (from the raw types and their documentation).
pub fn json_schema() -> String {
    let s = schemars::schema_for!(schema::RawScenario);
    serde_json::to_string_pretty(&s).expect("schema serialises")
}
