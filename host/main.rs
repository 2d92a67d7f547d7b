//! The `hart` command line (DESIGN §9).

mod bench;
mod bench_fps;
mod bench_sweep;
mod demo;
mod fig9;
mod info;
mod interrupt;
mod memory;
mod probe;
mod progress;
mod render;
mod scenes;
mod slurm;
mod sweep;
mod sweep_curves;
mod sweep_files;
mod sweep_merge;
mod sweep_point;
mod sweep_run;
mod table_text;
mod tables;
mod tables_area;
mod tables_print;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "hart", version, about = "Emulator of the HART hybrid ray-tracing architecture for animated scenes")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the GPU adapters, the one hart chooses, and the limits that matter.
    Info(info::Args),
    /// List the built-in scenes, or describe a scene file.
    Scenes(scenes::Args),
    /// Render an animated scene on the emulator: PNG frames, statistics, a summary table.
    Render(render::Args),
    /// The paper's tables on the built-in scenes: 1 (ray-primAABB scheme), 4, 6 and 7 (estimated
    /// hardware performance) and 8 (tree sizes).
    Tables(tables::Args),
    /// Benchmarks: run time against error over a sweep of configurations (bench.csv, bench.png),
    /// or with `--trace` traversal throughput per kernel, scene and ray type.
    Bench(bench::Args),
    /// Design-space sweeps and long animations split into points: plan, run shards (Slurm array
    /// tasks or local jobs), merge, submit to Slurm.
    Sweep(sweep::Args),
    /// The interactive window: the scene as the emulator traces it, with live statistics.
    Demo(demo::Args),
}

/// The command-line parser of a library enum: its names as the possible values (listed by
/// `--help`), then its `FromStr`.
pub fn named<T>() -> impl clap::builder::TypedValueParser<Value = T>
where
    T: hart::names::Named + std::str::FromStr<Err = String> + Clone + Send + Sync,
{
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(T::NAMES).try_map(|s| s.parse::<T>())
}

/// `on` or `off`, for switches such as `--pipeline`.
pub fn on_off() -> impl clap::builder::TypedValueParser<Value = bool> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(["on", "off"]).map(|s| s == "on")
}

/// Exit code 2: bad input or a request hart cannot serve; the message says which.
pub fn usage_error(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("hart: {msg}");
    ExitCode::from(2)
}

/// Mesa's Vulkan drivers probe the Wayland socket when the instance is made and print two
/// "XDG_RUNTIME_DIR is invalid or not set" lines where it is missing, as on a headless machine.
/// A headless command gets a private, empty runtime folder instead (before any thread starts).
fn quiet_headless() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir()) {
        return;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join("hart-runtime");
        let private = std::fs::create_dir_all(&dir)
            .and_then(|_| std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)));
        if private.is_ok() {
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
        }
    }
}

fn main() -> ExitCode {
    memory::keep_freed_memory();
    let cli = Cli::parse();
    if !matches!(cli.command, Command::Demo(_)) {
        quiet_headless();
    }
    let result = match cli.command {
        Command::Info(a) => info::run(a),
        Command::Scenes(a) => scenes::run(a),
        Command::Tables(a) => tables::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Render(a) => render::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Demo(a) => demo::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("hart: {e:#}");
            ExitCode::FAILURE
        }
    }
}
