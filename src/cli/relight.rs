//! `lambert relight`: a baked file's light groups recombined with new factors.

use anyhow::{bail, Result};
use clap::Args;
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Args)]
pub struct RelightArgs {
    /// A baked glTF (`lambert bake`'s output) with light groups.
    pub baked: PathBuf,
    /// The relit file (.glb, or .gltf with a .bin beside it).
    #[arg(short, long, required_unless_present = "list")]
    pub output: Option<PathBuf>,
    /// A group's factor on its light as baked, NAME=FACTOR (0: off); repeat for more groups.
    #[arg(long = "group", value_name = "NAME=FACTOR")]
    pub groups: Vec<String>,
    /// List the file's light groups and their factors, and write nothing.
    #[arg(long)]
    pub list: bool,
}

/// Run `lambert relight`.
pub fn run(args: RelightArgs) -> Result<()> {
    let mut factors = BTreeMap::new();
    for g in &args.groups {
        let Some((name, value)) = g.rsplit_once('=') else {
            bail!("--group {g}: expected NAME=FACTOR");
        };
        let Ok(f) = value.trim().parse::<f64>() else {
            bail!("--group {g}: the factor '{value}' is not a number");
        };
        if factors.insert(name.to_string(), f).is_some() {
            bail!("--group {name} is given twice");
        }
    }
    let Some(output) = args.output.filter(|_| !args.list) else {
        for (name, factor) in lambert::io::relight::groups(&args.baked)? {
            println!("{name}: factor {factor}");
        }
        return Ok(());
    };
    let t0 = std::time::Instant::now();
    let relit = lambert::job::relight::run(&args.baked, &output, &factors)?;
    for (name, f) in &relit.factors {
        println!("  {name}: x{f}");
    }
    println!(
        "relit {} vertices in {:.3} s: mean illuminance {:.2} lx -> {}",
        relit.vertices,
        t0.elapsed().as_secs_f64(),
        relit.mean_illuminance_lux,
        output.display()
    );
    Ok(())
}
