//! A private Xvfb display for tests that open real windows.
//!
//! Xvfb is started with `-displayfd 1`: it picks a display number that is
//! free and writes it to its stdout only once it accepts connections. (Waiting
//! for `/tmp/.X11-unix/XN` to appear was not enough: an Xvfb killed earlier
//! leaves its socket behind, so a client could connect to a dead socket before
//! the new server had bound it, and fail with "Failed to open connection to X
//! server".) The server is stopped with SIGTERM so that it removes its socket
//! and lock file.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// Whether a program is on the PATH.
pub fn have(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .stdout(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

/// A running Xvfb; dropped, it is terminated and reaped.
pub struct Xvfb {
    child: Child,
    /// The `DISPLAY` value, e.g. `:57`.
    pub display: String,
}

impl Xvfb {
    /// Starts a 1280x800x24 screen and waits (at most 30 s) until it accepts
    /// connections.
    pub fn start() -> Xvfb {
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1280x800x24",
                "-nolisten",
                "tcp",
            ])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb starts");
        let stdout = child.stdout.take().expect("Xvfb's stdout");
        let (sender, receiver) = mpsc::channel();
        std::thread::Builder::new()
            .name("xvfb-displayfd".into())
            .spawn(move || {
                let mut line = String::new();
                let _ = BufReader::new(stdout).read_line(&mut line);
                let _ = sender.send(line);
            })
            .expect("a thread to read Xvfb's display number");
        let line = match receiver.recv_timeout(Duration::from_secs(30)) {
            Ok(line) => line,
            Err(_) => {
                let _ = child.kill();
                let _ = child.wait();
                panic!("Xvfb did not report a display within 30 s");
            }
        };
        let number: u32 = match line.trim().parse() {
            Ok(number) => number,
            Err(_) => {
                let status = child.wait().ok();
                panic!("Xvfb did not start (it printed {line:?}, exit {status:?})");
            }
        };
        Xvfb {
            child,
            display: format!(":{number}"),
        }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let terminated = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        if terminated {
            for _ in 0..100 {
                if let Ok(Some(_)) = self.child.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
