//! `model info` and `morph`.

use std::path::PathBuf;

use anyhow::{Context as _, Result, bail};
use clap::{Args, Subcommand};

use caricature3d::deformation::BasisSpec;
use caricature3d::deformation::Weights;
use caricature3d::deformation::cache::{CacheState, cache_state};
use caricature3d::export::{ExportMesh, Format, export_mesh};

use super::Context;

#[derive(Subcommand)]
pub enum ModelCommand {
    /// Vertices, triangles, basis models, landmarks and cache state
    Info,
}

#[derive(Args)]
pub struct MorphArgs {
    /// A basis model's weight, for rotation and scale/shear alike (NAME as `model info` lists it), e.g. jawOpen=2
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// JSON file {"rotation": {NAME: w, ...}, "scale": {NAME: w, ...}} (or arrays of all weights in basis order)
    #[arg(long, value_name = "FILE")]
    weights: Option<PathBuf>,
    /// Output mesh: .obj, .glb or .gltf
    #[arg(long, value_name = "MESH")]
    out: PathBuf,
}

pub fn run(ctx: &Context, command: ModelCommand) -> Result<()> {
    match command {
        ModelCommand::Info => info(ctx),
    }
}

fn info(ctx: &Context) -> Result<()> {
    let model = ctx.open_model()?;
    let spec = BasisSpec::default();
    println!("face model: {}", model.source.display_path().display());
    println!("vertices: {}", model.reference.vertex_count());
    println!("triangles: {}", model.reference.triangles.len());
    println!("face width: {:.3} cm", model.face_width());
    println!(
        "landmarks (iBUG 68): {}",
        model
            .landmark_sets
            .landmarks
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!(
        "example set: {} identity modes at {} standard deviations, {} expressions (farthest first)",
        spec.identity_modes, spec.identity_amplitude, spec.expression_count
    );
    let state = cache_state(&ctx.cache_dir, &model, &spec)?;
    match &state {
        CacheState::Fresh(p) => println!("cache: fresh ({})", p.display()),
        CacheState::Missing(p) => println!("cache: not built yet ({})", p.display()),
        CacheState::Unusable(p, why) => {
            println!("cache: unusable, will be rebuilt ({why}; {})", p.display())
        }
    }
    let space = ctx.space(&model)?;
    println!("basis models: {}", space.basis_len());
    for (l, name) in space.basis_names().iter().enumerate() {
        println!("  {l:3} {name}");
    }
    Ok(())
}

/// Weights from `--set` and `--weights`.
fn parse_weights(args: &MorphArgs, names: &[String]) -> Result<Weights> {
    let mut w = Weights::zeros(names.len());
    let index = |name: &str| -> Result<usize> {
        names.iter().position(|n| n == name).with_context(|| {
            format!("no basis model named {name:?} (see `caricature3d model info`)")
        })
    };
    if let Some(path) = &args.weights {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        let value: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
        for (key, target) in [("rotation", &mut w.rotation), ("scale", &mut w.scale)] {
            match value.get(key) {
                None => {}
                Some(serde_json::Value::Object(map)) => {
                    for (name, v) in map {
                        let x = v.as_f64().filter(|x| x.is_finite()).with_context(|| {
                            format!("{}: {key}.{name} is not a finite number", path.display())
                        })?;
                        target[index(name)?] = x;
                    }
                }
                Some(serde_json::Value::Array(list)) => {
                    if list.len() != names.len() {
                        bail!(
                            "{}: {key} has {} weights, the space has {}",
                            path.display(),
                            list.len(),
                            names.len()
                        );
                    }
                    for (k, v) in list.iter().enumerate() {
                        target[k] = v.as_f64().filter(|x| x.is_finite()).with_context(|| {
                            format!("{}: {key}[{k}] is not a finite number", path.display())
                        })?;
                    }
                }
                Some(_) => bail!("{}: {key} must be an object or an array", path.display()),
            }
        }
    }
    for s in &args.set {
        let (name, value) = s
            .split_once('=')
            .with_context(|| format!("--set {s:?}: expected NAME=VALUE"))?;
        let v: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite())
            .with_context(|| format!("--set {s:?}: {value:?} is not a finite number"))?;
        let l = index(name.trim())?;
        w.rotation[l] = v;
        w.scale[l] = v;
    }
    Ok(w)
}

pub fn morph(ctx: &Context, args: MorphArgs) -> Result<()> {
    Format::from_path(&args.out)?;
    let (_model, space) = ctx.model_and_space()?;
    let w = parse_weights(&args, space.basis_names())?;
    let positions = space.reconstruct(&w)?;
    export_mesh(
        &ExportMesh {
            positions: &positions,
            triangles: &space.reference().triangles,
            texture: None,
        },
        &args.out,
    )?;
    eprintln!("caricature3d: wrote {}", args.out.display());
    Ok(())
}
