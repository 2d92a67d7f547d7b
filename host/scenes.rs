//! `hart scenes [--json]`: the built-in scenes with their sizes.

use hart::scene::{self, hash::scene_hash};
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Print JSON: {"scenes":[{"name","triangles","vertices","key_frames","duration_s"}]}.
    #[arg(long)]
    json: bool,
    /// Describe this scene (a built-in name, a scene .toml, a .gltf/.glb, a .ply or a PLY
    /// pattern) instead of listing the built-ins.
    #[arg(long)]
    file: Option<String>,
    /// A glTF file's animation, by name or index (default: the first).
    #[arg(long)]
    animation: Option<String>,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let names: Vec<String> = match &args.file {
        Some(f) => vec![f.clone()],
        None => scene::spec::builtin_names().map(String::from).collect(),
    };
    let mut rows = Vec::new();
    for name in &names {
        let t0 = std::time::Instant::now();
        let s = match scene::spec::load_with(name, args.animation.as_deref()) {
            Ok(s) => s,
            Err(e) => return Ok(crate::usage_error(e)),
        };
        let animations = if scene::gltf::is_gltf_arg(name) {
            scene::gltf::animation_names(name).unwrap_or_default()
        } else {
            Vec::new()
        };
        rows.push(serde_json::json!({
            "animations": animations,
            "skinned_meshes": s.meshes.iter().filter(|m| m.skin.is_some()).count(),
            "name": s.name,
            "triangles": s.triangle_count(),
            "vertices": s.vertex_count(),
            "key_frames": s.key_frame_count(),
            "duration_s": s.duration_s,
            "meshes": s.meshes.len(),
            "static_meshes": s.meshes.iter().filter(|m| m.is_static).count(),
            "hash": format!("{:016x}", scene_hash(&s)),
            "generate_ms": t0.elapsed().as_secs_f64() * 1e3,
        }));
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "scenes": rows }))?);
    } else {
        println!(
            "{:<8} {:>10} {:>10} {:>6} {:>9} {:>7} {:>10}",
            "scene", "triangles", "vertices", "keys", "duration", "meshes", "generate"
        );
        for r in &rows {
            println!(
                "{:<8} {:>10} {:>10} {:>6} {:>8.1}s {:>7} {:>8.0}ms",
                r["name"].as_str().unwrap_or(""),
                r["triangles"].as_u64().unwrap_or(0),
                r["vertices"].as_u64().unwrap_or(0),
                r["key_frames"].as_u64().unwrap_or(0),
                r["duration_s"].as_f64().unwrap_or(0.0),
                r["meshes"].as_u64().unwrap_or(0),
                r["generate_ms"].as_f64().unwrap_or(0.0)
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
