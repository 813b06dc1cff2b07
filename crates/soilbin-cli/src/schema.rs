//! `soilbin schema`: the JSON Schemas of the files soilbin reads and writes, from the binary
//! itself (an installed soilbin has no schemas/ folder).

use anyhow::Result;
use std::process::ExitCode;

/// Flags of `soilbin schema`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Without NAME, lists the schemas. Examples:\n  soilbin schema\n  soilbin schema model > model.schema.json"
)]
pub struct Args {
    /// The schema to print (`model`, `discovery`, ...; `model.schema.json` works too).
    pub name: Option<String>,
}

pub fn run(args: Args) -> Result<ExitCode> {
    match args.name {
        Some(name) => print!("{}", soilbin_workflow::schema_text(&name)?),
        None => {
            for name in soilbin_workflow::schema_names() {
                println!("{name}");
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
