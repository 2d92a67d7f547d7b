//! The process's heap. Every frame and every wave allocates and frees buffers of tens to
//! hundreds of MiB (rays, hit records, queues, images). glibc serves a block above its mmap
//! threshold (which it moves up to 32 MiB at most) with a fresh mapping and unmaps it when it is
//! freed, so each frame pays a page fault for every 4 KiB again, and on a virtual machine a fault
//! costs microseconds: on a 2-core VM it was half of the CPU renderer's shading time
//! (docs/performance.md, "The CPU backend's shading and buffers"). Served from the heap and kept
//! there when freed, the next frame's buffers reuse the pages the last one touched; the peak
//! resident memory hardly changes, since a frame needs all of its buffers at once anyway.

/// Makes glibc serve large blocks from the heap and keep freed memory (no-op elsewhere). Call
/// before any other thread starts.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets two of the allocator's thresholds, before other threads exist.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, i32::MAX);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
    }
}

/// A size line of `/proc/self/status` (`VmRSS:`, `VmHWM:`) in bytes; None off Linux.
pub fn status_bytes(key: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(key))?;
    Some(line.split_whitespace().nth(1)?.parse::<u64>().ok()? * 1024)
}

/// The process's resident memory now, in bytes.
pub fn resident_bytes() -> Option<u64> {
    status_bytes("VmRSS:")
}

/// `--memory-log`: a CSV line per frame, `frame,resident_bytes,device_bytes`.
pub struct MemoryLog {
    file: std::io::BufWriter<std::fs::File>,
    path: std::path::PathBuf,
}

impl MemoryLog {
    pub fn open(p: &std::path::Path, append: bool) -> anyhow::Result<MemoryLog> {
        use anyhow::Context;
        let file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(append)
            .truncate(!append)
            .open(p)
            .with_context(|| format!("cannot open --memory-log {}", p.display()))?;
        let mut log = MemoryLog { file: std::io::BufWriter::new(file), path: p.to_path_buf() };
        if !append {
            log.line(format_args!("frame,resident_bytes,device_bytes"))?;
        }
        Ok(log)
    }

    pub fn frame(&mut self, f: u32, backend: &dyn hart::render::Backend) -> anyhow::Result<()> {
        let rss = resident_bytes().unwrap_or(0);
        let device = backend.device_bytes().map_or(0, |(scene, rays)| scene + rays);
        self.line(format_args!("{f},{rss},{device}"))
    }

    fn line(&mut self, l: std::fmt::Arguments) -> anyhow::Result<()> {
        use std::io::Write;
        writeln!(self.file, "{l}")
            .and_then(|_| self.file.flush())
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", self.path.display()))
    }
}
