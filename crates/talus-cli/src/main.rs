//! The `talus` binary: parse, dispatch, report.
fn main() {}
