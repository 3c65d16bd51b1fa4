//! A short, fixed fuzzing pass on stable, in `cargo test --workspace` (so CI runs it): each
//! target gets a fixed number of inputs made from its seeds by the mutations libFuzzer starts
//! with (bit flips, random bytes, insertions, deletions, repeated and spliced chunks), from a fixed
//! seed, so every run tries the same inputs. It is not coverage-guided (scripts/fuzz.sh is); it
//! catches a parser that falls over on the first malformed variant of a good input. A failing
//! input is written to the temporary folder and named in the failure: copy it into
//! `fuzz/seeds/<target>/` once fixed.

use std::path::{Path, PathBuf};

use depthnav_fuzz_harness::TARGETS;

/// Mutants per target: many for the quick parsers, few for those that fly the vehicle.
fn mutants(target: &str) -> usize {
    match target {
        "mavlink_dispatch" | "mavlink_dispatch_signed" => 60,
        "onnx_model" => 500,
        _ => 5000,
    }
}

/// splitmix64: a fixed, dependency-free stream of numbers.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One to four mutations of `input`; `other` is another seed to splice from.
fn mutate(rng: &mut Rng, input: &[u8], other: &[u8]) -> Vec<u8> {
    let mut out = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(out.len() + 1);
        match rng.below(6) {
            0 if !out.is_empty() => {
                let i = at.min(out.len() - 1);
                out[i] ^= 1 << rng.below(8);
            }
            1 if !out.is_empty() => {
                let i = at.min(out.len() - 1);
                out[i] = rng.next() as u8;
            }
            2 => out.insert(at, rng.next() as u8),
            3 if !out.is_empty() => {
                let end = (at + 1 + rng.below(16)).min(out.len());
                out.drain(at.min(end)..end);
            }
            4 if !out.is_empty() => {
                let start = rng.below(out.len());
                let end = (start + 1 + rng.below(32)).min(out.len());
                let chunk = out[start..end].to_vec();
                out.splice(at..at, chunk);
            }
            _ if !other.is_empty() => {
                let start = rng.below(other.len());
                let end = (start + 1 + rng.below(64)).min(other.len());
                out.splice(at..at, other[start..end].iter().copied());
            }
            _ => out.push(rng.next() as u8),
        }
    }
    out
}

fn seeds(target: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(&std::env::var_os("CARGO_MANIFEST_DIR").expect("run by cargo"))
        .join("../fuzz/seeds")
        .join(target);
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(&dir).expect("a seed folder").flatten().map(|e| e.path()).collect();
    files.sort();
    files.iter().map(|f| std::fs::read(f).expect("a seed")).collect()
}

#[test]
fn every_target_survives_its_seeds_mutated() {
    for (name, run) in TARGETS {
        let seeds = seeds(name);
        let mut rng = Rng(0x5eed ^ name.len() as u64);
        for i in 0..mutants(name) {
            let input = &seeds[rng.below(seeds.len())];
            let other = &seeds[rng.below(seeds.len())];
            let mutant = mutate(&mut rng, input, other);
            if std::panic::catch_unwind(|| run(&mutant)).is_err() {
                let path = std::env::temp_dir().join(format!("fuzz-mutant-{name}-{i}.bin"));
                std::fs::write(&path, &mutant).expect("write the failing input");
                panic!(
                    "{name}: mutant {i} fails the target (see above); input in {}",
                    path.display()
                );
            }
        }
    }
}
