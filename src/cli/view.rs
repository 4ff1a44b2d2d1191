//! `lambert view`: a baked file as a self-contained HTML page (`io::viewer`).

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct ViewArgs {
    /// A baked glTF (`lambert bake`'s output).
    pub baked: PathBuf,
    /// The page to write (.html).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Run `lambert view`.
pub fn run(args: ViewArgs) -> Result<()> {
    if !args
        .output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("html") || e.eq_ignore_ascii_case("htm"))
    {
        bail!("{}: the output must end in .html", args.output.display());
    }
    let scene = lambert::io::baked::read(&args.baked)?.with_context(|| {
        format!(
            "{}: not a baked file (no _LUMINANCE): bake it first with `lambert bake`",
            args.baked.display()
        )
    })?;
    let title = args
        .baked
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let page = lambert::io::viewer::page(&scene, &title);
    let mut outputs =
        lambert::io::Outputs::plan(&lambert::io::gltf::files_of(&args.baked), &[&args.output])?;
    outputs.stage(&args.output, page.as_bytes())?;
    outputs.commit()?;
    println!(
        "wrote {} ({} triangles, {:.1} MB)",
        args.output.display(),
        scene.triangles.len(),
        page.len() as f64 / 1e6
    );
    Ok(())
}
