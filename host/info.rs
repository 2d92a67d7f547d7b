//! `hart info`: adapters, the chosen one, its limits and its loop cap.

use hart::gpu::{self, canary, AdapterSummary, GpuContext};
use std::process::ExitCode;

/// `hart info --json`.
#[derive(serde::Serialize)]
struct InfoJson {
    /// Every adapter, in hart's order of preference.
    adapters: Vec<AdapterSummary>,
    /// The index of the adapter hart uses, if any.
    chosen: Option<usize>,
    /// The iterations after which the chosen adapter ends a loop (llvmpipe: 65,535), if any.
    loop_cap: Option<u32>,
    wgpu_adapter_name: Option<String>,
}

#[derive(clap::Args)]
#[command(after_help = "Examples:
  hart info                                              the adapters and the one hart chooses
  WGPU_ADAPTER_NAME=llvmpipe hart info --json            choose an adapter by name")]
pub struct Args {
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Skip the loop-cap probe (a short dispatch on the chosen adapter).
    #[arg(long)]
    no_probe: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let adapters = gpu::enumerate_adapters();
    let summaries: Vec<AdapterSummary> = adapters.iter().map(AdapterSummary::of).collect();
    let chosen = gpu::choose_adapter(&adapters);
    let mut cap = None;
    if let (Ok(i), false) = (&chosen, args.no_probe) {
        let ctx = GpuContext::open(adapters[*i].clone())?;
        cap = canary::probe(&ctx)?;
    }
    if args.json {
        let v = InfoJson {
            adapters: summaries,
            chosen: chosen.as_ref().ok().copied(),
            loop_cap: cap,
            wgpu_adapter_name: std::env::var("WGPU_ADAPTER_NAME").ok(),
        };
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!("adapters (in hart's order of preference: hardware first, then software):");
    for (i, s) in summaries.iter().enumerate() {
        let mark = if chosen.as_ref().ok() == Some(&i) { "*" } else { " " };
        println!("{mark} [{i}] {}", s.name);
        println!("      backend {}, type {}, driver {} {}", s.backend, s.device_type, s.driver, s.driver_info);
    }
    match chosen {
        Ok(i) => {
            let s = &summaries[i];
            println!("\nchosen: [{i}] {s}");
            if let Ok(n) = std::env::var("WGPU_ADAPTER_NAME") {
                println!("  (WGPU_ADAPTER_NAME={n:?})");
            }
            println!("  max storage buffer binding size   {} MiB", s.max_storage_buffer_binding_size >> 20);
            println!("  max compute workgroup storage     {} KiB", s.max_compute_workgroup_storage_size >> 10);
            println!("  max invocations per workgroup     {}", s.max_compute_invocations_per_workgroup);
            println!("  timestamp queries                 {}", if s.timestamps { "yes" } else { "no" });
            if !args.no_probe {
                match cap {
                    Some(c) => println!("  loop cap                          loops end after {c} iterations (kernels re-dispatch within a budget)"),
                    None => println!("  loop cap                          none seen at 70,000 iterations"),
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            println!("\n{e}");
            Ok(ExitCode::FAILURE)
        }
    }
}
