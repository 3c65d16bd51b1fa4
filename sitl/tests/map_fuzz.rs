//! No input makes the map parser panic: every truncated prefix of a real map file, and thousands
//! of seeded random byte flips, insertions and deletions, give `Ok` or `Err`.

use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sitl::map::Map;

fn train_map() -> Vec<u8> {
    let path = Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
        .join("../maps/train.toml");
    std::fs::read(&path).expect("maps/train.toml")
}

#[test]
fn every_prefix_parses_or_fails_cleanly() {
    let bytes = train_map();
    let file = Path::new("prefix.toml");
    let mut ok = 0;
    for end in 0..=bytes.len() {
        if Map::from_bytes(&bytes[..end], file).is_ok() {
            ok += 1;
        }
    }
    // The whole file is valid; so are prefixes that end between complete obstacles.
    assert!(ok >= 1);
    assert!(Map::from_bytes(&bytes, file).is_ok());
}

#[test]
fn random_mutations_parse_or_fail_cleanly() {
    let original = train_map();
    let file = Path::new("mutated.toml");
    // Bytes that matter to TOML and to the number checks, plus arbitrary ones.
    let interesting = b"[]{}=,.\"'#\n-+0123456789einaf_ \t\\\xff\xc3";
    let mut rng = ChaCha8Rng::seed_from_u64(0x6d61_7073);
    let (mut ok, mut err) = (0usize, 0usize);
    for _ in 0..3000 {
        let mut bytes = original.clone();
        for _ in 0..rng.random_range(1..=4) {
            let at = rng.random_range(0..bytes.len());
            let byte = if rng.random_bool(0.7) {
                interesting[rng.random_range(0..interesting.len())]
            } else {
                rng.random()
            };
            match rng.random_range(0..3) {
                0 => bytes[at] = byte,
                1 => bytes.insert(at, byte),
                _ => {
                    bytes.remove(at);
                }
            }
        }
        match Map::from_bytes(&bytes, file) {
            Ok(_) => ok += 1,
            Err(e) => {
                // Errors always name the file.
                assert!(e.to_string().starts_with("mutated.toml"), "{e}");
                err += 1;
            }
        }
    }
    assert_eq!(ok + err, 3000);
    assert!(err > 0);
}

#[test]
fn odd_structures_are_errors_not_panics() {
    let base = "[arena]\nsize = [20.0, 20.0]\nceiling = 3.0\n[spawn]\nposition = [0.0, 0.0]\naltitude = 1.5\n";
    let cases = [
        ("obstacle = 5\n", "\"obstacle\" must be an array of tables"),
        ("obstacle = [1, 2]\n", "\"obstacle\" must be an array of tables"),
        ("[[obstacle]]\nkind = 3\n", "\"kind\" must be a string"),
        ("[[obstacle]]\nkind = \"\"\n", "\"kind\" must not be empty"),
        (
            "[[obstacle]]\nkind = \"cylinder\"\ncenter = [[1.0], [2.0]]\nradius = 0.3\n",
            "\"center\" must be a number",
        ),
        (
            "[[obstacle]]\nkind = \"cylinder\"\ncenter = [1.0, 2.0, 3.0]\nradius = 0.3\n",
            "\"center\" must be an array of two numbers",
        ),
        (
            "[[obstacle]]\nkind = \"cylinder\"\ncenter = [1.0, 2.0]\nradius = 99999999999999999999\n",
            "not a number this parser can read",
        ),
        ("[[obstacle]]\nkind = \"cylinder\"\ncenter = [1.0, 2.0]\nradius = 1e39\n", "too large"),
        (
            "[[obstacle]]\nkind = \"cylinder\"\ncenter = [1.0, 2.0]\nradius = -inf\n",
            "must be finite",
        ),
        ("[[obstacle]]\nkind = \"person\"\nposition = [3.0, 3.0]\nheight = 0x10\n", "16.00 m tall"),
        (
            "[[obstacle]]\nkind = \"cylinder\"\ncenter = [1.0, 2.0]\nradius = 1979-05-27\n",
            "must be a number",
        ),
        (
            "[[obstacle]]\nkind = \"cylinder\"\ncenter = { x = 1.0 }\nradius = 0.3\n",
            "\"center\" must be an array",
        ),
    ];
    for (extra, expected) in cases {
        // Top-level keys must come before the first table.
        let text = if extra.starts_with('[') {
            format!("{base}{extra}")
        } else {
            format!("{extra}{base}")
        };
        let err = Map::parse(&text, Path::new("odd.toml")).expect_err(extra);
        let message = err.to_string();
        assert!(message.starts_with("odd.toml:"), "{message}");
        assert!(message.contains(expected), "{extra:?}: {message}");
    }
    let wrong_tables =
        ["arena = 5\n[spawn]\nposition = [0.0, 0.0]\naltitude = 1.5\n", "spawn = []\n"];
    for text in wrong_tables {
        assert!(Map::parse(text, Path::new("odd.toml")).is_err());
    }
}
