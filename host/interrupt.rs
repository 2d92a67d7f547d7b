//! SIGINT and SIGTERM for the long commands (`render`, `demo`, `sweep run`): the first asks the
//! command to stop at the next safe point — after the frame or point in flight, whose files are
//! written atomically — write its statistics, say what it kept and exit with 128 + the signal
//! (130, 143). A second SIGINT (an impatient user at the terminal) ends the process at once with
//! 130; a second SIGTERM changes nothing (a scheduler's SIGKILL follows it anyway, and a sweep
//! passes SIGTERM on to its render processes, which may have had the first one already). No
//! file is ever torn: every PNG, statistics and result file is written to a temporary name and
//! renamed.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// The signals that stop a command, and whether one has arrived.
#[derive(Clone)]
pub struct Interrupt {
    /// Set by the first signal; a second SIGINT seeing it set exits at once.
    asked: Arc<AtomicBool>,
    /// The first signal's number (a later one does not replace it).
    signal: Arc<AtomicUsize>,
}

impl Interrupt {
    /// Installs the handlers. Until a signal arrives nothing changes; a command that never
    /// asks [`Interrupt::stopped`] still ends on a second SIGINT.
    pub fn install() -> std::io::Result<Interrupt> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let i = Interrupt { asked: Arc::new(AtomicBool::new(false)), signal: Arc::new(AtomicUsize::new(0)) };
        // Registered first, so that it sees the flag as the previous signal left it.
        signal_hook::flag::register_conditional_shutdown(SIGINT, 128 + SIGINT, Arc::clone(&i.asked))?;
        for sig in [SIGINT, SIGTERM] {
            let first = Arc::clone(&i.signal);
            // SAFETY: the action only does atomic operations, which are async-signal-safe.
            unsafe {
                signal_hook::low_level::register(sig, move || {
                    let _ = first.compare_exchange(0, sig as usize, Ordering::SeqCst, Ordering::SeqCst);
                })?;
            }
            signal_hook::flag::register(sig, Arc::clone(&i.asked))?;
        }
        Ok(i)
    }

    /// Asks to stop as signal `sig` would: a render process that a signal stopped (Slurm's
    /// `scancel` may reach it before, or without, its sweep) stops its sweep too.
    pub fn ask(&self, sig: Signal) {
        let _ = self.signal.compare_exchange(0, sig.0 as usize, Ordering::SeqCst, Ordering::SeqCst);
        self.asked.store(true, Ordering::SeqCst);
    }

    /// The signal that asked to stop, if one has.
    pub fn stopped(&self) -> Option<Signal> {
        if !self.asked.load(Ordering::SeqCst) {
            return None;
        }
        Some(Signal(self.signal.load(Ordering::SeqCst) as i32))
    }
}

/// A stopping signal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Signal(pub i32);

impl Signal {
    pub fn name(self) -> &'static str {
        match self.0 {
            signal_hook::consts::SIGINT => "SIGINT",
            signal_hook::consts::SIGTERM => "SIGTERM",
            _ => "a signal",
        }
    }

    /// 128 + the signal, as a shell reports a process the signal killed.
    pub fn status(self) -> i32 {
        128 + self.0
    }

    pub fn exit_code(self) -> std::process::ExitCode {
        std::process::ExitCode::from(self.status() as u8)
    }
}

/// Sends SIGTERM to process `pid`: a child that must stop as its parent does.
#[cfg(unix)]
pub fn terminate(pid: u32) {
    // SAFETY: kill(2) with a child's process id and a signal number; no memory is shared.
    unsafe {
        libc::kill(pid as libc::pid_t, libc::SIGTERM);
    }
}

/// Test-only fault switches (`HART_STALL_AT_FRAME`, `HART_STALL_AT_POINT`,
/// `HART_FAIL_WRITE_AT_FRAME`): the number an environment variable gives, if any.
pub fn fault_at(var: &str) -> Option<u32> {
    std::env::var(var).ok().and_then(|v| v.parse().ok())
}

/// Stands still until a signal asks to stop: a frame or point that runs as long as the test
/// needs to interrupt it (`HART_STALL_AT_*`).
pub fn stall(i: &Interrupt) {
    while i.stopped().is_none() {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}
