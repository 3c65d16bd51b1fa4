//! The `sitl` binary: `render-map` writes a PNG; a bad map gives `sitl: FILE:LINE:...` on stderr
//! and exit code 1; no subcommand prints help and exits 2 until the simulator run mode exists.

use std::path::Path;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_sitl");

fn manifest(rel: &str) -> std::path::PathBuf {
    Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo")).join(rel)
}

#[test]
fn bad_map_names_file_and_line_and_exits_1() {
    let map = manifest("tests/fixtures/bad_maps/outside_arena.toml");
    let out_png = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli_bad.png");
    let out =
        Command::new(BIN).arg("render-map").arg(&map).arg("-o").arg(&out_png).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.starts_with(&format!(
            "sitl: {}:22:1: obstacle \"pillar-3\" extends outside",
            map.display()
        )),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn missing_trajectory_file_exits_1() {
    let out_png = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli_missing.png");
    let out = Command::new(BIN)
        .arg("render-map")
        .arg(manifest("../maps/map_a.toml"))
        .args(["-o"])
        .arg(&out_png)
        .args(["--trajectory", "/nonexistent/flights.csv"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(stderr.starts_with("sitl: /nonexistent/flights.csv: cannot read"), "{stderr}");
}

#[test]
fn render_map_writes_a_png() {
    let out_png = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli_train.png");
    let _ = std::fs::remove_file(&out_png);
    let out = Command::new(BIN)
        .arg("render-map")
        .arg(manifest("../maps/train.toml"))
        .arg("-o")
        .arg(&out_png)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&out_png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn no_subcommand_prints_help_and_exits_2() {
    let out = Command::new(BIN).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stdout).contains("render-map"));
}

#[test]
fn unwritable_output_exits_1() {
    let out = Command::new(BIN)
        .arg("render-map")
        .arg(manifest("../maps/map_a.toml"))
        .args(["-o", "/nonexistent/dir/map_a.png"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(stderr.starts_with("sitl: /nonexistent/dir/map_a.png: cannot draw"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn gen_suite_writes_checked_rooms_that_render_map_draws_again() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli_suite");
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(BIN)
        .args(["gen-suite", "--per-family", "2", "--seed", "77", "--family", "two-room", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8(out.stdout).unwrap();
    assert!(table.contains("two-room-1.toml") && table.contains("two-room-2.toml"), "{table}");
    let first = dir.join("two-room-1.toml");
    let text = std::fs::read_to_string(&first).unwrap();
    assert!(text.starts_with("# Validation suite"), "{text}");
    let map = sitl::map::Map::load(&first).unwrap();
    assert_eq!(map.name, "two-room-1");
    // The same room, from its family and seed (room 1 of two-room, the seventh family).
    let seed = 77 + 100 * 6;
    let room = sitl::map::families::family_room(
        &mut <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed),
        sitl::map::families::Family::TwoRoom,
        "1",
    );
    assert_eq!(map.obstacles.len(), room.obstacles.len());
    assert!(text.contains(&format!("family_room seed {seed}")), "{text}");
    let png = dir.join("room.png");
    let out = Command::new(BIN)
        .args(["render-map", "--family", "two-room", "--room", &seed.to_string(), "-o"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(&std::fs::read(&png).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn an_unknown_family_is_refused_with_the_names() {
    let out = Command::new(BIN)
        .args(["render-map", "--family", "hallway", "--room", "1", "-o", "/tmp/never.png"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.contains("aisles, offices, crowd, colonnade, hall, l-shaped, two-room"),
        "{stderr}"
    );
}
