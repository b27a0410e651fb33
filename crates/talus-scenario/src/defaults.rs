//! The embedded default scenario (`talus run` with no argument): the same file as
//! `examples/2d/taihongcun-idealised.toml`.

/// File name shown in messages for the embedded scenario.
pub const DEFAULT_NAME: &str = "taihongcun-idealised.toml";

/// The scenario text.
pub const DEFAULT_SCENARIO: &str = include_str!("../../../examples/2d/taihongcun-idealised.toml");
