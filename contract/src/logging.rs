//! The binaries' log set-up, one copy for the SITL and the companion.
//!
//! Library code emits `tracing` events; a binary calls [`init`] once at start. A line is the
//! message and its fields, with no time, level or target: each message keeps its `sitl: ` or
//! `companion: ` prefix as before, and scripts read these lines (scripts/fly.py, scripts/soak.py).

use tracing_subscriber::EnvFilter;
use tracing_subscriber::filter::LevelFilter;

/// Logs to stderr, filtered by `flag` (a `--log FILTER` such as `companion=debug,info`), else
/// `$RUST_LOG`, else `info`. A filter that does not parse is an error naming where it came from.
pub fn init(flag: Option<&str>) -> Result<(), String> {
    let (source, directives) = match (flag, std::env::var("RUST_LOG")) {
        (Some(flag), _) => ("--log", flag.to_owned()),
        (None, Ok(env)) => ("RUST_LOG", env),
        (None, Err(_)) => ("default", String::new()),
    };
    let filter = EnvFilter::builder()
        .with_default_directive(LevelFilter::INFO.into())
        .parse(directives.trim())
        .map_err(|e| format!("{source} {directives:?}: {e}"))?;
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .without_time()
        .with_level(false)
        .with_target(false)
        .init();
    Ok(())
}
