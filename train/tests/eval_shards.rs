//! `train eval --shard I/N` and `train eval-merge` through the real binary: four shards of a small
//! evaluation merge into exactly the whole evaluation's results, and an incomplete set is refused.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const TRAIN: &str = env!("CARGO_BIN_EXE_train");

fn maps() -> String {
    let dir = &format!("{}/../maps", std::env::var("CARGO_MANIFEST_DIR").expect("run by cargo"));
    format!("{dir}/map_a.toml,{dir}/map_b.toml")
}

fn train(args: &[&str]) -> Output {
    Command::new(TRAIN).args(args).output().expect("running train")
}

fn eval(out: &Path, shard: Option<&str>) {
    let out = out.to_str().unwrap();
    let maps = maps();
    let mut args =
        vec!["eval", "--policy", "reactive", "--maps", &maps, "--trials", "6", "--max-steps", "40"];
    args.extend(["--seed", "11", "--out", out]);
    if let Some(s) = shard {
        args.extend(["--shard", s]);
    }
    let o = train(&args);
    assert!(o.status.success(), "train {args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

fn json(path: PathBuf) -> Value {
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

#[test]
fn four_shards_merge_into_the_whole_evaluation() {
    let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("eval_shards");
    let _ = std::fs::remove_dir_all(&root);
    let whole = root.join("whole");
    eval(&whole, None);
    let shards: Vec<PathBuf> = (0..4).map(|i| root.join(format!("shard-{i}"))).collect();
    for (i, dir) in shards.iter().enumerate() {
        eval(dir, Some(&format!("{i}/4")));
    }

    let shard1 = json(shards[1].join("eval.json"));
    assert_eq!(shard1["shard"], serde_json::json!({"index": 1, "count": 4}));
    // 12 trials, map-major: shard 1 flies numbers 1, 5, 9 → map a's 1 and 5, map b's 3.
    let indices = |m: &Value| -> Vec<u64> {
        m["trials"].as_array().unwrap().iter().map(|t| t["index"].as_u64().unwrap()).collect()
    };
    assert_eq!(indices(&shard1["maps"][0]), [1, 5]);
    assert_eq!(indices(&shard1["maps"][1]), [3]);

    let merged = root.join("merged");
    let mut args = vec!["eval-merge".to_string(), "--out".into(), merged.display().to_string()];
    args.extend(shards.iter().rev().map(|d| d.display().to_string()));
    let o = Command::new(TRAIN).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let (single, merged_json) = (json(whole.join("eval.json")), json(merged.join("eval.json")));
    assert_eq!(merged_json["maps"], single["maps"]);
    for field in ["model", "trials", "seed", "max_steps", "invalid_pixels"] {
        assert_eq!(merged_json[field], single[field], "{field}");
    }
    assert!(merged_json.get("shard").is_none());
    assert!(merged_json["wall_s_note"].is_string());
    assert_eq!(
        std::fs::read_to_string(merged.join("table.md")).unwrap(),
        std::fs::read_to_string(whole.join("table.md")).unwrap()
    );

    // Without shard 2: refused, naming it. Shard 0 twice: refused, naming it.
    let dirs = |ids: &[usize]| -> Vec<String> {
        ids.iter().map(|&i| shards[i].display().to_string()).collect()
    };
    let bad = root.join("bad").display().to_string();
    for (ids, expected) in
        [(&[0, 1, 3][..], "2/4 missing"), (&[0, 1, 2, 3, 0][..], "0/4 given twice")]
    {
        let o = Command::new(TRAIN).arg("eval-merge").arg(&bad).args(dirs(ids)).output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && stderr.contains(expected), "{ids:?}: {stderr}");
    }
    assert!(!root.join("bad/eval.json").exists());

    // The whole evaluation's own eval.json is not a shard.
    let o = Command::new(TRAIN).arg("eval-merge").arg(&bad).arg(&whole).output().unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("no \"shard\" field"));

    // Bad specs are clear errors.
    for spec in ["4/4", "0/0", "x/3"] {
        let o = train(&["eval", "--policy", "reactive", "--shard", spec, "--out", &bad]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && stderr.contains("--shard"), "{spec}: {stderr}");
    }
    std::fs::remove_dir_all(&root).unwrap();
}
