//! `companion-bench --model M --inputs OBS.f32 [--iters N]`: times the companion's per-decision work
//! in-process and prints one JSON object. Driven by `companion/bench/bench.py`, which times
//! onnxruntime on the same file and inputs in the same run and computes the ratio.
//!
//! Reported, in microseconds (median / p90 / p99 over `iters`):
//! - `tract_us`: one `QNetwork::q_values` call (tract, batch 1), as the companion makes it;
//! - `pipeline_us`: a 64×48 depth datagram decoded, min-pooled into the stack, the network run and
//!   the argmax taken: the companion's work from frame bytes to chosen action.
//!
//! `--q-out FILE` also writes the Q-values of every input (tests/test_companion_model.py compares
//! them with the trainer's golden values).

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use depthnav_contract::{
    DepthFrame, DepthImage, FrameStack, NUM_ACTIONS, ObservationSpec, action::argmax,
};
use depthnav_policy::QNetwork;

/// Times tract inference and the frame-to-action pipeline.
#[derive(Parser)]
struct Args {
    /// ONNX model (the companion's interface).
    #[arg(long)]
    model: PathBuf,
    /// Observations, little-endian f32, back to back [K, 4, 24, 32]; cycled through.
    #[arg(long)]
    inputs: PathBuf,
    /// Timed runs per measurement.
    #[arg(long, default_value_t = 2000)]
    iters: usize,
    /// Untimed runs first.
    #[arg(long, default_value_t = 100)]
    warmup: usize,
    /// Also write the Q-values of every input (little-endian f32, [K, 10]) to this file, for
    /// comparing with another runtime or the trainer's golden values.
    #[arg(long)]
    q_out: Option<PathBuf>,
}

fn stats(mut us: Vec<f64>) -> String {
    us.sort_by(f64::total_cmp);
    let at = |p: f64| us[((us.len() - 1) as f64 * p).round() as usize];
    let mean = us.iter().sum::<f64>() / us.len() as f64;
    format!(
        "{{\"median\": {:.2}, \"p90\": {:.2}, \"p99\": {:.2}, \"mean\": {mean:.2}}}",
        at(0.5),
        at(0.9),
        at(0.99)
    )
}

fn main() -> Result<(), String> {
    let args = Args::parse();
    let spec = ObservationSpec::DEFAULT;
    let mut net = QNetwork::load(&args.model, &spec).map_err(|e| e.to_string())?;
    let bytes =
        std::fs::read(&args.inputs).map_err(|e| format!("{}: {e}", args.inputs.display()))?;
    let inputs: Vec<f32> =
        bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    let n = spec.observation_len();
    if inputs.is_empty() || !inputs.len().is_multiple_of(n) {
        return Err(format!(
            "{}: not a whole number of observations of {n} floats",
            args.inputs.display()
        ));
    }
    let observations: Vec<&[f32]> = inputs.chunks_exact(n).collect();
    let mut tract = Vec::with_capacity(args.iters);
    for i in 0..args.warmup + args.iters {
        let t = Instant::now();
        net.q_values(observations[i % observations.len()]).map_err(|e| e.to_string())?;
        if i >= args.warmup {
            tract.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    let first_q = net.q_values(observations[0]).map_err(|e| e.to_string())?;
    if let Some(path) = &args.q_out {
        let mut bytes = Vec::with_capacity(observations.len() * NUM_ACTIONS * 4);
        for obs in &observations {
            let q = net.q_values(obs).map_err(|e| e.to_string())?;
            bytes.extend(q.iter().flat_map(|v| v.to_le_bytes()));
        }
        std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    }

    // Camera-sized frames built from the observations (so the pooled values differ per frame).
    let datagrams: Vec<Vec<u8>> = observations
        .iter()
        .enumerate()
        .map(|(k, obs)| {
            let (w, h) = (spec.width * 2, spec.height * 2);
            let data = (0..w * h)
                .map(|i| obs[(i / w / 2) * spec.width + (i % w) / 2] * spec.max_depth_m)
                .collect();
            let image = DepthImage { width: w, height: h, data };
            let frame = DepthFrame::new(k as u32, k as u64, Default::default(), image);
            let mut buf = Vec::new();
            frame.encode_into(&mut buf);
            buf
        })
        .collect();
    let mut stack = FrameStack::new(spec);
    let mut observation = vec![0.0f32; n];
    let mut pipeline = Vec::with_capacity(args.iters);
    let mut actions = [0u64; NUM_ACTIONS];
    for i in 0..args.warmup + args.iters {
        let t = Instant::now();
        let (frame, _) =
            DepthFrame::decode(&datagrams[i % datagrams.len()]).map_err(|e| e.to_string())?;
        stack.push_image(&frame.image).map_err(|e| e.to_string())?;
        stack.write_observation(&mut observation);
        let q = net.q_values(&observation).map_err(|e| e.to_string())?;
        let action = argmax(&q).ok_or("no action")?;
        if i >= args.warmup {
            pipeline.push(t.elapsed().as_secs_f64() * 1e6);
            actions[action] += 1;
        }
    }
    let q_text: Vec<String> = first_q.iter().map(|v| format!("{v}")).collect();
    println!(
        "{{\"iters\": {}, \"tract_us\": {}, \"pipeline_us\": {}, \"first_q\": [{}], \"nodes\": {}}}",
        args.iters,
        stats(tract),
        stats(pipeline),
        q_text.join(", "),
        net.node_count()
    );
    Ok(())
}
