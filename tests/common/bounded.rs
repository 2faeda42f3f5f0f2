//! A bounded run of the binary for the hostile suites: `ulimit -v 4000000` (KiB) and 30 s,
//! and no panic (exit 101) or abort (a signal other than SIGPIPE).

use std::io::Read;
use std::os::unix::process::ExitStatusExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const LIMIT: Duration = Duration::from_secs(30);

/// What a bounded run gave.
pub struct Out {
    pub code: Option<i32>,
    pub signal: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `sortie args` under `ulimit -v 4000000` (KiB) with a 30 s limit; asserts it ended
/// in time, did not panic and was not killed by anything but SIGPIPE.
pub fn bounded(args: &[&str]) -> Out {
    bounded_with(args, |_| {})
}

pub fn bounded_with(args: &[&str], stdout: impl FnOnce(&mut std::process::Child)) -> Out {
    let start = Instant::now();
    let mut child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 4000000; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_sortie"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("NO_COLOR", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn sortie");
    stdout(&mut child);
    let mut out_text = String::new();
    let mut err_text = String::new();
    let mut so = child.stdout.take();
    let mut se = child.stderr.take();
    let reader = std::thread::spawn(move || {
        let mut e = String::new();
        if let Some(se) = se.as_mut() {
            let _ = se.read_to_string(&mut e);
        }
        e
    });
    if let Some(so) = so.as_mut() {
        let _ = so.read_to_string(&mut out_text);
    }
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if start.elapsed() > LIMIT {
            let _ = child.kill();
            panic!("sortie {args:?} ran past {LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    err_text.push_str(&reader.join().unwrap_or_default());
    let out = Out { code: status.code(), signal: status.signal(), stdout: out_text, stderr: err_text };
    assert_ne!(out.code, Some(101), "sortie {args:?} panicked:\n{}", out.stderr);
    assert!(
        out.signal.is_none() || out.signal == Some(13),
        "sortie {args:?} was killed by {:?}:\n{}",
        out.signal,
        out.stderr
    );
    assert!(!out.stderr.contains("panicked"), "sortie {args:?}:\n{}", out.stderr);
    out
}
