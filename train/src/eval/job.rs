//! `train eval`: one policy flown on a list of maps (or one shard of their trials), a trajectory
//! PNG per map, `eval.json` and the table.

use std::path::{Path, PathBuf};
use std::time::Instant;

use depthnav_contract::ObservationSpec;
use depthnav_policy::QNetwork;

use super::shard::{self, Shard};
use super::{Conditions, EvalPolicy, draw_trajectories, fly_trials, trial_starts};
use crate::AnyError;

/// Flies `model` (an ONNX file) or the built-in policy `builtin` (`reactive`, `oracle`) `trials`
/// times on each of `maps`, headings from `seed`, under `conditions`; with `shard`, only that
/// share of the trials. Writes into `out`.
#[allow(clippy::too_many_arguments)]
pub fn run(
    model: Option<&Path>,
    builtin: Option<&str>,
    maps: &[PathBuf],
    trials: usize,
    seed: u64,
    max_steps: usize,
    out: &Path,
    conditions: Conditions,
    shard: Option<Shard>,
) -> Result<(), AnyError> {
    let Conditions { invalid, timing, guided, guided_accel } = conditions;
    let (mut policy, label) = match (builtin, model) {
        (Some("oracle"), _) => {
            (EvalPolicy::Oracle(crate::oracle::Oracle::default()), "oracle".to_string())
        }
        (Some(_), _) | (None, None) => (
            EvalPolicy::Reactive(crate::reactive::Reactive::new(ObservationSpec::DEFAULT)),
            "reactive".to_string(),
        ),
        (None, Some(path)) => (
            EvalPolicy::Onnx(QNetwork::load(path, &ObservationSpec::DEFAULT)?),
            path.display().to_string(),
        ),
    };
    std::fs::create_dir_all(out).map_err(|e| format!("creating {}: {e}", out.display()))?;
    if let Some(s) = shard {
        println!("shard {s}: trials k × {trials} + t ≡ {} (mod {})", s.index, s.count);
    }
    let started = Instant::now();
    let mut results = Vec::new();
    for (k, map) in maps.iter().enumerate() {
        let starts = trial_starts(seed, trials)
            .into_iter()
            .filter(|t| shard.is_none_or(|s| s.flies(k, t.index, trials)));
        let r = fly_trials(&mut policy, map, starts, max_steps, conditions)?;
        // Named after the map (`room-7` for `room:7`), a name safe in any file system.
        let png = out.join(format!("{}.png", r.name));
        draw_trajectories(map, &r, &png)?;
        println!(
            "{}: {}/{} complete, {:.0} average steps -> {}",
            r.name,
            r.complete,
            r.total,
            r.average_steps,
            png.display()
        );
        if let Some(yaw) = r.map_yaw_deg {
            println!(
                "  note: {} sets yaw_deg {yaw:.0}; as in the paper, each trial draws its own heading",
                map.display()
            );
        }
        results.push(r);
    }
    let report = shard::Report {
        model: label,
        trials,
        seed,
        max_steps,
        invalid_pixels: if invalid.any() {
            format!(
                "{},{},{},{}",
                invalid.pixel_max, invalid.blob_prob, invalid.band_prob, invalid.blank_prob
            )
        } else {
            "off".into()
        },
        timing: if timing.any() {
            format!("{},{}", timing.frame_age_max_s, timing.control_delay_max_s)
        } else {
            "off".into()
        },
        guided_velocity: match guided {
            None => "off".into(),
            Some(hz) if guided_accel => format!("{hz},accel"),
            Some(hz) => format!("{hz}"),
        },
        wall_s: started.elapsed().as_secs_f64(),
        wall_s_note: None,
        shard,
        maps: results,
        extra: Default::default(),
    };
    let table = shard::write(&report, out)?;
    println!("\n{table}");
    println!(
        "wrote {} in {:.1} s",
        out.join("eval.json").display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
