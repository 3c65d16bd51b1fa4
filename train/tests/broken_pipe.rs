//! `train eval … | head`: a reader that goes away ends the process as SIGPIPE ends other Unix
//! tools, instead of a panic ("failed printing to stdout: Broken pipe").

#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_train_eval_without_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::{Command, Stdio};

    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("broken_pipe");
    let map = &format!(
        "{}/../maps/map_a.toml",
        std::env::var("CARGO_MANIFEST_DIR").expect("run by cargo")
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_train"))
        .args(["eval", "--policy", "reactive", "--maps", map, "--trials", "1", "--max-steps", "5"])
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("running train");
    // The reader is gone before the table is printed.
    drop(child.stdout.take());
    let ended = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&ended.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    const SIGPIPE: i32 = 13;
    assert_eq!(ended.status.signal(), Some(SIGPIPE), "{:?}: {stderr}", ended.status);
}
