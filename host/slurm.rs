//! `hart sweep submit --slurm`: a planned sweep (points or a render's frame ranges) as a Slurm
//! job array, one shard per array task, and its merge as a job that runs after the array
//! (`--dependency=afterany`, so that it also reports the tasks that failed). The job scripts are
//! `tools/slurm/*.sbatch`, written into the sweep folder; `sbatch` copies them when it submits.

use crate::sweep_files::{read_manifest, read_points, read_result, usage, SweepResult};
use std::path::PathBuf;
use std::process::{Command, ExitCode};

const ARRAY_SCRIPT: &str = include_str!("../tools/slurm/sweep_array.sbatch");
const MERGE_SCRIPT: &str = include_str!("../tools/slurm/sweep_merge.sbatch");

#[derive(clap::Args)]
pub struct SubmitArgs {
    /// The planned sweep's folder (`hart sweep plan --out`).
    dir: PathBuf,
    /// Submit to Slurm (`sbatch`); the only scheduler hart submits to.
    #[arg(long, required = true)]
    slurm: bool,
    /// Array tasks (shards); default: one per point.
    #[arg(long)]
    array_size: Option<usize>,
    /// Array tasks that may run at once (`--array=0-N%M`).
    #[arg(long)]
    max_running: Option<usize>,
    /// The Slurm partition for both jobs.
    #[arg(long)]
    partition: Option<String>,
    /// Points each task runs at once, on as many CPUs (`--cpus-per-task`).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Write the scripts and print the `sbatch` commands without running them.
    #[arg(long)]
    dry_run: bool,
    /// Submit again only the array tasks of the last submission (`slurm/jobs.json`) whose
    /// points are missing or failed (a task cancelled, killed or failed), and the merge after
    /// them; each task skips its points that are done.
    #[arg(long, conflicts_with = "array_size")]
    retry_failed: bool,
    /// More `sbatch` options for both jobs, after `--` (as `-- --time=1:00:00 --mem=4G`).
    #[arg(last = true)]
    sbatch: Vec<String>,
}

/// What `submit` ran, in `slurm/jobs.json`.
#[derive(serde::Serialize, serde::Deserialize)]
struct Jobs {
    array_job: String,
    /// The shards the points are split into (a task's index is its shard's).
    array_tasks: usize,
    /// The tasks submitted: all of them, or with `--retry-failed` those retried.
    #[serde(default)]
    submitted_tasks: Vec<usize>,
    merge_job: String,
    array_command: Vec<String>,
    merge_command: Vec<String>,
}

pub fn submit(a: &SubmitArgs) -> SweepResult<ExitCode> {
    let m = read_manifest(&a.dir)?;
    if m.points == 0 {
        return usage(format!("{}: the sweep has no points", a.dir.display()));
    }
    if a.jobs == 0 {
        return usage("--jobs must be at least 1");
    }
    let dir = a.dir.canonicalize().or_else(|e| usage(format!("{}: {e}", a.dir.display())))?;
    let slurm_dir = dir.join("slurm");
    let (tasks, indices) = match a.retry_failed {
        false => {
            let tasks = a.array_size.unwrap_or(m.points).clamp(1, m.points);
            (tasks, (0..tasks).collect::<Vec<_>>())
        }
        true => match unfinished_tasks(&dir)? {
            Some(t) => t,
            None => {
                println!("nothing to retry: every point of {} has a result", dir.display());
                return Ok(ExitCode::SUCCESS);
            }
        },
    };
    std::fs::create_dir_all(&slurm_dir).or_else(|e| usage(format!("{}: cannot create: {e}", slurm_dir.display())))?;
    let write = |name: &str, text: &str| -> SweepResult<PathBuf> {
        let p = slurm_dir.join(name);
        hart::render::output::write_atomic(&p, text.as_bytes()).map_err(crate::sweep_files::SweepError::Usage)?;
        Ok(p)
    };
    let array_script = write("sweep_array.sbatch", ARRAY_SCRIPT)?;
    let merge_script = write("sweep_merge.sbatch", MERGE_SCRIPT)?;
    let hart = std::env::current_exe().map_err(anyhow::Error::from)?;
    let job_name = format!("hart-{}", sanitize(&m.name));
    let mut common = vec![format!("--export=ALL,HART={}", hart.display())];
    if let Some(p) = &a.partition {
        common.push(format!("--partition={p}"));
    }
    common.extend(a.sbatch.iter().cloned());
    let limit = a.max_running.map_or(String::new(), |n| format!("%{n}"));
    let mut array_cmd = vec!["--parsable".to_string(), format!("--array={}{limit}", array_spec(&indices))];
    array_cmd.extend([
        format!("--job-name={job_name}"),
        format!("--cpus-per-task={}", a.jobs),
        format!("--output={}/%x-%A_%a.out", slurm_dir.display()),
    ]);
    array_cmd.extend(common.iter().cloned());
    array_cmd.extend([
        array_script.display().to_string(),
        dir.display().to_string(),
        tasks.to_string(),
        a.jobs.to_string(),
    ]);
    if a.dry_run {
        println!("sbatch {}", shell_words(&array_cmd));
        println!("sbatch --parsable --dependency=afterany:<array job> ... {}", merge_script.display());
        return Ok(ExitCode::SUCCESS);
    }
    let array_job = match sbatch(&array_cmd) {
        Ok(id) => id,
        Err(e) => return e,
    };
    let mut merge_cmd = vec![
        "--parsable".to_string(),
        format!("--dependency=afterany:{array_job}"),
        format!("--job-name={job_name}-merge"),
        format!("--output={}/%x-%j.out", slurm_dir.display()),
    ];
    merge_cmd.extend(common);
    merge_cmd.extend([merge_script.display().to_string(), dir.display().to_string()]);
    let merge_job = match sbatch(&merge_cmd) {
        Ok(id) => id,
        Err(e) => return e,
    };
    let jobs = Jobs {
        array_job: array_job.clone(),
        array_tasks: tasks,
        submitted_tasks: indices.clone(),
        merge_job: merge_job.clone(),
        array_command: array_cmd,
        merge_command: merge_cmd,
    };
    let _ = write("jobs.json", &serde_json::to_string_pretty(&jobs).expect("JSON values"))?;
    let which = match a.retry_failed {
        true => format!("tasks {} of {tasks} again", array_spec(&indices)),
        false => format!("{tasks} tasks"),
    };
    println!(
        "submitted array job {array_job} ({which} over {} points) and merge job {merge_job} after it; \
         logs in {}; `sacct -j {array_job},{merge_job}` shows their states",
        m.points,
        slurm_dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `--retry-failed`: the last submission's shard count and the tasks holding a point without a
/// finished result (missing, or failed), or None when every point has one.
fn unfinished_tasks(dir: &std::path::Path) -> SweepResult<Option<(usize, Vec<usize>)>> {
    let path = dir.join("slurm").join("jobs.json");
    let text = std::fs::read_to_string(&path).or_else(|e| {
        usage(format!(
            "--retry-failed: {}: {e} (submit the sweep first: `hart sweep submit DIR --slurm`)",
            path.display()
        ))
    })?;
    let last: Jobs = serde_json::from_str(&text).or_else(|e| usage(format!("{}: {e}", path.display())))?;
    let tasks = last.array_tasks.max(1);
    let mut indices: Vec<usize> = read_points(dir)?
        .iter()
        .filter(|p| read_result(dir, p).is_none_or(|r| !r.ok))
        .map(|p| p.index % tasks)
        .collect();
    indices.sort_unstable();
    indices.dedup();
    Ok((!indices.is_empty()).then_some((tasks, indices)))
}

/// Slurm's `--array` list of task indices: `0-7`, or `1,3,5-6`.
fn array_spec(indices: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let mut j = i;
        while j + 1 < indices.len() && indices[j + 1] == indices[j] + 1 {
            j += 1;
        }
        parts.push(if i == j { indices[i].to_string() } else { format!("{}-{}", indices[i], indices[j]) });
        i = j + 1;
    }
    parts.join(",")
}

/// Runs `sbatch --parsable ...` and returns the job id; the error is the exit code to end with
/// (2 when there is no `sbatch`, 1 when it refuses), its message already printed.
fn sbatch(args: &[String]) -> Result<String, SweepResult<ExitCode>> {
    let out = match Command::new("sbatch").args(args).output() {
        Ok(o) => o,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(Ok(crate::usage_error(
                "sbatch is not on PATH: install Slurm's client commands (Debian: slurm-client), or submit \
                 tools/slurm/sweep_array.sbatch and sweep_merge.sbatch by hand",
            )))
        }
        Err(e) => return Err(Err(anyhow::anyhow!("cannot run sbatch: {e}").into())),
    };
    if !out.status.success() {
        eprintln!(
            "hart: sbatch {} refused ({}): {}",
            shell_words(args),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
        return Err(Ok(ExitCode::FAILURE));
    }
    // `--parsable` prints `id` or `id;cluster`.
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        eprintln!("hart: sbatch printed no job id: {text:?}");
        return Err(Ok(ExitCode::FAILURE));
    }
    Ok(id)
}

/// A job name of letters, digits, `-` and `_`.
fn sanitize(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}

fn shell_words(args: &[String]) -> String {
    args.iter()
        .map(|a| {
            if a.chars().any(|c| c.is_whitespace() || c == '\'') {
                format!("'{}'", a.replace('\'', "'\\''"))
            } else {
                a.clone()
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}
