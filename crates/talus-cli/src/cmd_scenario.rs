//! `talus scenario`: the scenario file format — its JSON schema, or the built-in example.

use anyhow::Result;

/// Arguments of `talus scenario`.
#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("what").required(true).args(["schema", "example"])))]
pub struct Args {
    /// Print the JSON schema of scenario files (every field with its unit).
    #[arg(long)]
    pub schema: bool,
    /// Print the built-in example scenario (what `talus run` runs with no argument).
    #[arg(long)]
    pub example: bool,
}

pub fn run(a: &Args) -> Result<i32> {
    if a.schema {
        println!("{}", talus_scenario::json_schema());
    } else {
        print!("{}", talus_scenario::defaults::DEFAULT_SCENARIO);
    }
    Ok(0)
}
