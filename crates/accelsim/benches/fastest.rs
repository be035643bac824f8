//! The engine's costs as the fastest of many calls: ns per 3-axis sample.
//!
//! Run: `cargo bench -p accelsim --bench fastest` (`ROUNDS=N` for other than 3000). Each
//! round calls every case once (`CHUNK` = 8192 samples, ≈ 0.1 ms), the cases in turn (each
//! round starting one case later), so all see the same machine; each case's figure is its
//! fastest call. On a shared machine
//! other work only ever slows a call down, so the fastest of thousands of short calls is
//! the nearest to the code's own cost, and steadier than a median of long runs
//! (`benches/engine.rs`, criterion). The ratios printed are the targets' measures: the full
//! chain against every random number it draws, the default chain against its three
//! normals. The draws' baseline scales the white normals into 3-axis samples, a pass the
//! engine does not make (it scales them in the sensor equation); a second ratio, against
//! the same draws bare, shows how much that pass flatters the first. With `ABLATION` set (to anything, e.g. `ABLATION=1`) the full chain is also timed without each of its terms in
//! turn (slow noise, filter, temperature, saturation, turn-on bias, the counts stage): the
//! difference from the full chain is what that term costs. `ONLY=text` runs just the cases
//! whose name holds `text` (for a profiler). See docs/BENCHMARKS.md.

use std::hint::black_box;
use std::time::Instant;

use accelsim::model::equations::ModelForm;
use accelsim::signal::chain::OutputStage;
use accelsim::signal::noise::SlowAxis;
use accelsim::signal::normals::ClassicNormals;
use accelsim::signal::sim::{Chain, Sample, Simulator};
use accelsim::stream::{key, Process};
use accelsim::world::scenario::Still;

mod common;
use common::*;

fn main() {
    // `cargo bench` passes `--bench` (and any filter): nothing here to filter.
    let rounds: usize = std::env::var("ROUNDS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(3000);
    let mut draws: Vec<Sample> = vec![[0.0; 3]; CHUNK];
    let (full, stage) = full_chain();
    let sigma = [2.0e-2, 2.0e-2, 2.5e-2];
    let mut white = WhiteDraws::new();
    // The slow terms' normals as the engine draws them (rand_distr's, bit for bit).
    let mut slow: [ClassicNormals; 3] =
        [0, 1, 2].map(|axis| ClassicNormals::from_key(key(0, 0, axis, Process::RandomWalk)));
    let mut slow_buf = vec![0.0f64; full_chain_slow_draws()];
    // The same draws bare: the white normals unscaled, each axis into its own buffer.
    let mut bare = WhiteDraws::new();
    let mut bare_slow = slow.clone();
    let mut bare_slow_buf = slow_buf.clone();
    let noise = full_chain_params().slow_noise[0];
    let axes = [0, 1, 2].map(|i| SlowAxis::new(&noise, 0, 0, i, 1.0 / RATE_HZ, 4e-4));
    let mut in_turn = axes.clone();
    let mut blocks256 = axes.clone();
    let mut lockstep = axes;
    let mut out = [0, 1, 2].map(|_| vec![0.0f64; CHUNK]);
    let mut out_turn = out.clone();
    let mut out256 = out.clone();

    type Case<'a> = (&'a str, Box<dyn FnMut() + 'a>);
    let mut cases: Vec<Case> = vec![
        ("adxl335_full_chain_1khz", fill_case(full(), Some(stage))),
        (
            "baseline_rng_full_chain_draws",
            Box::new(|| {
                white.three_normals(black_box(&mut draws[..]), sigma);
                black_box(&draws);
                slow_draws(&mut slow, &mut slow_buf);
            }),
        ),
        (
            "baseline_rng_full_chain_bare_draws",
            Box::new(|| {
                black_box(bare.bare(CHUNK));
                slow_draws(&mut bare_slow, &mut bare_slow_buf);
            }),
        ),
        (
            "adxl335_still_1khz",
            fill_case(simulator(ModelForm::General, true), None),
        ),
        (
            "slow_noise_3_axes",
            Box::new(|| {
                let [o0, o1, o2] = &mut out;
                SlowAxis::fill_three(&mut lockstep, [o0, o1, o2]);
                black_box(&out);
            }),
        ),
        (
            "slow_noise_3_axes_in_blocks_of_256",
            Box::new(|| {
                let [o0, o1, o2] = &mut out256;
                for ((p0, p1), p2) in o0
                    .chunks_mut(256)
                    .zip(o1.chunks_mut(256))
                    .zip(o2.chunks_mut(256))
                {
                    SlowAxis::fill_three(&mut blocks256, [p0, p1, p2]);
                }
                black_box(&out256);
            }),
        ),
        (
            "slow_noise_axis_by_axis",
            Box::new(|| {
                for (ax, v) in in_turn.iter_mut().zip(out_turn.iter_mut()) {
                    ax.fill(v);
                }
                black_box(&out_turn);
            }),
        ),
    ];
    // The three normals alone, into a buffer of their own.
    let mut white3 = WhiteDraws::new();
    let mut buf3: Vec<Sample> = vec![[0.0; 3]; CHUNK];
    cases.push((
        "baseline_rng_3normals",
        Box::new(move || {
            white3.three_normals(black_box(&mut buf3[..]), sigma);
            black_box(&buf3);
        }),
    ));
    // The full chain without one term at a time: what each term costs (`ABLATION=1`).
    if std::env::var_os("ABLATION").is_some() {
        let all = Chain::full();
        let without: [(&str, Chain); 5] = [
            (
                "  without slow noise",
                Chain {
                    slow_noise: false,
                    ..all
                },
            ),
            (
                "  without filter",
                Chain {
                    filter: false,
                    ..all
                },
            ),
            (
                "  without temperature",
                Chain {
                    temperature: false,
                    ..all
                },
            ),
            (
                "  without saturation",
                Chain {
                    saturation: false,
                    ..all
                },
            ),
            (
                "  without turn-on bias",
                Chain {
                    turn_on_bias: false,
                    ..all
                },
            ),
        ];
        for (name, ch) in without {
            let (make, stage) = full_chain_with(ch);
            cases.push((name, fill_case(make(), Some(stage))));
        }
        cases.push(("  without the counts stage", fill_case(full(), None)));
    }
    // `ONLY=text`: just the cases whose name holds `text` (to profile one case, e.g.
    // under `perf record`).
    if let Ok(only) = std::env::var("ONLY") {
        cases.retain(|(name, _)| name.contains(only.as_str()));
        if cases.is_empty() {
            eprintln!("ONLY={only}: no case's name holds it");
            std::process::exit(2);
        }
    }
    // Each round starts one case later, so that no case always follows the same one (a
    // case run right after another was measured up to 13 % faster than in the first slot).
    let n = cases.len();
    let mut best = vec![f64::INFINITY; n];
    for r in 0..rounds {
        for j in 0..n {
            let c = (j + r) % n;
            let t = Instant::now();
            (cases[c].1)();
            best[c] = best[c].min(t.elapsed().as_secs_f64());
        }
    }
    let ns = |name: &str| {
        let c = cases.iter().position(|(n, _)| *n == name)?;
        Some(best[c] * 1e9 / CHUNK as f64)
    };
    println!("fastest of {rounds} calls of {CHUNK} samples, ns per 3-axis sample:");
    for (name, _) in &cases {
        println!("  {name:34} {:7.2}", ns(name).expect("a case"));
    }
    let ratio = |a: &str, b: &str| Some(ns(a)? / ns(b)?);
    if let (Some(full), Some(default)) = (
        ratio("adxl335_full_chain_1khz", "baseline_rng_full_chain_draws"),
        ratio("adxl335_still_1khz", "baseline_rng_3normals"),
    ) {
        println!("full chain / its draws {full:.2}; default chain / its 3 normals {default:.2}");
    }
    if let Some(bare) = ratio(
        "adxl335_full_chain_1khz",
        "baseline_rng_full_chain_bare_draws",
    ) {
        println!("full chain / its draws bare (unscaled, not interleaved) {bare:.2}");
    }
}

/// The slow terms' normals of one chunk, as the engine draws them: `buf.len()` from each
/// axis's generator.
#[inline(always)]
fn slow_draws(rngs: &mut [ClassicNormals; 3], buf: &mut [f64]) {
    for rng in rngs.iter_mut() {
        for v in black_box(&mut *buf).iter_mut() {
            *v = rng.next_normal();
        }
    }
    black_box(&*buf);
}

/// A case: `CHUNK` samples of `sim`, converted by `stage` when there is one.
fn fill_case(mut sim: Simulator<Still>, stage: Option<OutputStage>) -> Box<dyn FnMut()> {
    let mut buf: Vec<Sample> = vec![[0.0; 3]; CHUNK];
    Box::new(move || {
        assert_eq!(sim.fill(black_box(&mut buf[..])), CHUNK);
        if let Some(stage) = &stage {
            stage.convert_block(&mut buf);
        }
        black_box(&buf);
    })
}
