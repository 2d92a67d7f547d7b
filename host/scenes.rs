//! `hart scenes [--json]`: the built-in scenes with their sizes.

use hart::scene::{self, hash::scene_hash};
use serde::Serialize;
use std::process::ExitCode;

/// `hart scenes --json`.
#[derive(Serialize)]
struct ScenesJson {
    scenes: Vec<SceneRow>,
}

/// One scene: its size, motion and the time it took to generate or load.
#[derive(Serialize)]
struct SceneRow {
    name: String,
    triangles: usize,
    vertices: usize,
    key_frames: usize,
    duration_s: f32,
    meshes: usize,
    static_meshes: usize,
    skinned_meshes: usize,
    /// A glTF file's animations.
    animations: Vec<String>,
    /// The scene's content hash (16 hex digits).
    hash: String,
    generate_ms: f64,
}

#[derive(clap::Args)]
#[command(after_help = "Examples:
  hart scenes                                            the built-in scenes
  hart scenes --file 'tests/data/ply/cloth_funnel_*.ply' --json")]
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
        None => scene::spec::all_names().map(String::from).collect(),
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
        rows.push(SceneRow {
            animations,
            skinned_meshes: s.meshes.iter().filter(|m| m.skin.is_some()).count(),
            name: s.name.clone(),
            triangles: s.triangle_count(),
            vertices: s.vertex_count(),
            key_frames: s.key_frame_count(),
            duration_s: s.duration_s,
            meshes: s.meshes.len(),
            static_meshes: s.meshes.iter().filter(|m| m.is_static).count(),
            hash: format!("{:016x}", scene_hash(&s)),
            generate_ms: t0.elapsed().as_secs_f64() * 1e3,
        });
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&ScenesJson { scenes: rows })?);
    } else {
        println!(
            "{:<8} {:>10} {:>10} {:>6} {:>9} {:>7} {:>10}",
            "scene", "triangles", "vertices", "keys", "duration", "meshes", "generate"
        );
        for r in &rows {
            println!(
                "{:<8} {:>10} {:>10} {:>6} {:>8.1}s {:>7} {:>8.0}ms",
                r.name, r.triangles, r.vertices, r.key_frames, r.duration_s, r.meshes, r.generate_ms
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
