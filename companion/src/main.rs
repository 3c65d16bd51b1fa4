//! `companion [--config companion.toml] [flags]`: flies the D3QN depth policy over MAVLink.
//!
//! Exit codes: 0 after a clean shutdown (SIGINT/SIGTERM), 2 bad settings, 3 model refused, 4 a depth
//! source, link or log file could not be opened.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::Parser;
use companion::config::Args;
use companion::run::{StartError, run};

static SHUTDOWN: AtomicBool = AtomicBool::new(false);

extern "C" fn request_shutdown(_signal: i32) {
    SHUTDOWN.store(true, Ordering::Relaxed);
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Err(message) = depthnav_contract::logging::init(args.log.as_deref()) {
        eprintln!("companion: {message}");
        return ExitCode::from(2);
    }
    let settings = match Args::load(args) {
        Ok(s) => s,
        Err(e) => {
            tracing::error!("companion: {e}");
            return ExitCode::from(2);
        }
    };
    install_signal_handlers();
    match run(&settings, &SHUTDOWN) {
        Ok(summary) => {
            tracing::info!(
                "companion: stopped after {} decisions, {} stops; {} frames, {} dropped ({} truncated); {} messages not sent",
                summary.steps,
                summary.stops,
                summary.frames.frames,
                summary.frames.invalid,
                summary.frames.truncated,
                summary.link.not_sent()
            );
            ExitCode::SUCCESS
        }
        Err(e @ StartError::Model(_)) => {
            tracing::error!("companion: refusing to start: {e}");
            ExitCode::from(3)
        }
        Err(e) => {
            tracing::error!("companion: cannot start: {e}");
            ExitCode::from(4)
        }
    }
}

/// SIGINT and SIGTERM (systemd's stop) end the loop cleanly: a last stop setpoint goes out.
fn install_signal_handlers() {
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, request_shutdown as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, request_shutdown as *const () as libc::sighandler_t);
    }
}
