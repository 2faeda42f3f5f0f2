//! An interrupted run leaves nothing half-made: SIGINT, SIGTERM and SIGHUP remove the
//! temporary files and folders registered here and kill the child processes (yosys), then
//! end with the shell's status for the signal (128 + its number). SIGKILL cannot be
//! caught; outputs survive it because they are built under temporary names and renamed
//! into place whole (`files`).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, Once};

#[derive(Default)]
struct Pending {
    paths: Vec<PathBuf>,
    children: Vec<u32>,
}

static PENDING: Mutex<Pending> = Mutex::new(Pending { paths: Vec::new(), children: Vec::new() });
static INSTALL: Once = Once::new();
/// Set by `stop_on_signal`: a signal asks the run to stop (`STOP`) rather than ending it.
static GRACEFUL: AtomicBool = AtomicBool::new(false);
static STOP: AtomicBool = AtomicBool::new(false);

/// Starts the thread that waits for the signals (once per process).
fn install() {
    INSTALL.call_once(|| {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else { return };
        std::thread::spawn(move || {
            let mut signals = signals.forever();
            // A graceful run finishes its slice on the first signal; a second one ends it.
            if GRACEFUL.load(Ordering::SeqCst) && signals.next().is_some() {
                STOP.store(true, Ordering::SeqCst);
            }
            if let Some(sig) = signals.next() {
                let pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
                for &pid in &pending.children {
                    // Safety: kill(2) with a pid we spawned; failure (already gone) is fine.
                    unsafe {
                        libc::kill(pid as libc::pid_t, libc::SIGTERM);
                    }
                }
                for p in &pending.paths {
                    if p.is_dir() {
                        let _ = std::fs::remove_dir_all(p);
                    } else {
                        let _ = std::fs::remove_file(p);
                    }
                }
                eprintln!("interrupted by signal {sig}; partial outputs removed");
                std::process::exit(128 + sig);
            }
        });
    });
}

/// From now on the first SIGINT/SIGTERM/SIGHUP only sets the returned flag, for a loop
/// that finishes what it is doing (`onboard`'s slice and log) and stops; a second ends
/// the run as before.
pub fn stop_on_signal() -> &'static AtomicBool {
    GRACEFUL.store(true, Ordering::SeqCst);
    install();
    &STOP
}

/// Removes `path` (a file or a folder) if the run is interrupted before `forget(path)`.
pub fn remove_on_signal(path: &Path) {
    install();
    PENDING.lock().unwrap_or_else(|e| e.into_inner()).paths.push(path.to_path_buf());
}

/// `path` is complete (or gone): an interruption leaves it alone.
pub fn forget(path: &Path) {
    PENDING.lock().unwrap_or_else(|e| e.into_inner()).paths.retain(|p| p != path);
}

/// Kills child `pid` if the run is interrupted before `release(pid)`.
pub fn kill_on_signal(pid: u32) {
    install();
    PENDING.lock().unwrap_or_else(|e| e.into_inner()).children.push(pid);
}

/// Child `pid` has ended.
pub fn release(pid: u32) {
    PENDING.lock().unwrap_or_else(|e| e.into_inner()).children.retain(|&p| p != pid);
}
