//! Value-stability pins.
//!
//! VALUE-STABILITY CONTRACT (in the manner of rand_distr): for a given seed, accelsim
//! produces the same bits from release to release. The numbers below were generated
//! once by running this code and are pinned on purpose; they are not checked against
//! theory (the statistical tests do that). If one of these tests fails, the change is
//! value-breaking: every seeded result users have recorded changes. Make such a change
//! only deliberately, update the pins, and note it in CHANGELOG.md as value-breaking.
//! (The samples' pins last changed when the white noise moved to four lanes per stream;
//! the full chain's were added when the one-pole filter's recursion moved to groups of
//! eight samples, a value-breaking change of its own; the slow noise's changed, and its
//! design updated every 4 samples was added, when its samples between two instants came
//! to be computed from the instant's total: CHANGELOG.md. The white noise's segments, each
//! from a stream of its own, changed every sample from the 4097th on and added the pins of
//! the segments' boundaries.)

use accelsim::model::equations::ModelForm;
use accelsim::model::params::SlowNoise;
use accelsim::model::params::{derive, Convention};
use accelsim::model::part::{Instance, Part, Tolerance};
use accelsim::signal::noise::SlowAxis;
use accelsim::signal::normals::NormalStream;
use accelsim::signal::sim::{Sample, SimConfig, Simulator};
use accelsim::stream::{stream, Process};
use accelsim::world::scenario::{Orientation, Still};
use rand::Rng;

/// First 5 samples (m/s², x y z) of the seeded run described in
/// `first_samples_of_a_seeded_adxl335_run_are_pinned`; decimal values in comments.
const PINNED_SAMPLES: [[u64; 3]; 5] = [
    [0xc0061dc68585d5cc, 0xbfa6d4d8a94a7ef0, 0x401c94a7314aae26], // -2.7645388061016316, -0.04459263865032692, 7.1451690389472216
    [0xc005ed1655f1ba45, 0xbfaa71d702ca87eb, 0x401c834ddd72731f], // -2.740765258254472, -0.05164977940627565, 7.128226719007926
    [0xc005f3f67a8be56e, 0xbfaa500dfe2bc7ef, 0x401c6ddd2e73d585], // -2.7441224645560203, -0.051392018582092074, 7.107289052791548
    [0xc0060336ba24b80e, 0xbfafb52b44e074e5, 0x401c8b8c276e864d], // -2.7515692274528254, -0.06192908492833186, 7.136276832695853
    [0xc005f659257d5f73, 0xbfaa795c7b78da64, 0x401c595cda1d5259], // -2.7452872208486325, -0.051707162925983124, 7.087268264808324
];

/// First 5 draws of `NormalStream::new(1, 2, 0, Process::WhiteNoise)`, the white noise's
/// normals (one from each lane, then lane 0 again); decimal values in the comment:
/// -1.0858753988972816, 0.7832401288339633, -0.3868223453251236, -0.41730974905100876,
/// 0.2630195201987704.
const PINNED_NORMALS: [u64; 5] = [
    0xbff15fbee1dcb76a,
    0x3fe9104d9a4836e1,
    0xbfd8c1b282a223a0,
    0xbfdab533f31e7799,
    0x3fd0d54fd35da734,
];

/// First 3 outputs of `stream(1, 2, 0, Process::WhiteNoise)`.
const PINNED_STREAM: [u64; 3] = [0x1ccc2b673cd67c94, 0xb1e9ccb9899686ed, 0x9200c507d069cf15];

fn seeded_run(chunk: usize) -> Vec<Sample> {
    seeded_run_with(chunk, Default::default(), 100.0, 5)
}

fn seeded_run_with(
    chunk: usize,
    chain: accelsim::signal::sim::Chain,
    rate_hz: f64,
    n: usize,
) -> Vec<Sample> {
    let spec = accelsim::spec::catalog::get("ADXL335").unwrap().unwrap();
    let params = derive(&spec, Convention::Datasheet);
    let part = Part::new(
        &params,
        Instance::Seeded {
            seed: 2026,
            index: 0,
            tolerance: Tolerance::Normal3Sigma,
        },
    );
    let cfg = SimConfig {
        rate_hz,
        duration_s: 1.0,
        seed: 2026,
        part_index: 0,
        model: ModelForm::General,
        noise: true,
        chain,
    };
    let still = Still::new(Orientation::default(), 9.8106);
    let mut sim = Simulator::new(part, still, cfg).unwrap();
    let mut out = Vec::new();
    let mut buf = vec![[0.0; 3]; chunk];
    while out.len() < n {
        let got = sim.fill(&mut buf);
        assert!(got > 0);
        out.extend_from_slice(&buf[..got]);
    }
    out.truncate(n);
    out
}

#[test]
fn first_samples_of_a_seeded_adxl335_run_are_pinned() {
    // ADXL335, datasheet convention, part Seeded { seed 2026, index 0, ±3σ normal },
    // still and level under 9.8106 m/s², 100 Hz, general model, noise seed 2026.
    // Read in chunks of 5 and of 1: the contract holds whatever the chunk size.
    for chunk in [5, 1] {
        let got = seeded_run(chunk);
        for (i, (s, pin)) in got.iter().zip(PINNED_SAMPLES).enumerate() {
            let bits = s.map(f64::to_bits);
            assert_eq!(
                bits,
                pin,
                "sample {i} (chunk {chunk}): got {s:?}, pinned {:?}",
                pin.map(f64::from_bits)
            );
        }
    }
}

#[test]
fn first_normals_of_a_white_noise_stream_are_pinned() {
    let mut normals = NormalStream::new(1, 2, 0, Process::WhiteNoise);
    let got: Vec<u64> = (0..5).map(|_| normals.next_normal().to_bits()).collect();
    assert_eq!(got, PINNED_NORMALS);
}

#[test]
fn first_outputs_of_a_stream_are_pinned() {
    let mut rng = stream(1, 2, 0, Process::WhiteNoise);
    let got: Vec<u64> = (0..3).map(|_| rng.next_u64()).collect();
    assert_eq!(got, PINNED_STREAM);
}

/// Samples 0, 1, 3, 4, 4095, 4096 and 9999 of the slow noise pinned in
/// `slow_noise_of_a_seeded_axis_is_pinned` (m/s²), decimal values in the comments.
const PINNED_SLOW: [u64; 7] = [
    0xbf5a0b59e9e34aab, // -0.001589620405458329
    0xbf5a5c552f26e955, // -0.001608927905734155
    0xbf5b54a53066ead9, // -0.0016681302237048694
    0xbf5add873a82e735, // -0.001639730509892035
    0xbf431b9c6d75857c, // -0.000583125477458576
    0xbf4166268c797e4a, // -0.0005309761263098758
    0xbf51b887f59c43b5, // -0.0010815932968777202
];

/// Samples 0, 1, 2, 3, 5, 4095, 4096 and 9999 of the slow noise pinned in
/// `slow_noise_of_a_seeded_axis_is_pinned` without its averaged Gauss–Markov term: the
/// fastest term updated every 4 samples, the samples between from the instant's total.
const PINNED_SLOW_STEP4: [u64; 8] = [
    0xbf5a44527dfdab65, // -0.0016032033526822362
    0xbf5ac5b97c21f5ac, // -0.0016340552688512795
    0xbf5b47207a463ff3, // -0.0016649071850203228
    0xbf5bc887786a8a39, // -0.001695759101189366
    0xbf5ca1854996f347, // -0.0017474938998553612
    0xbf3a5d7232c16b18, // -0.0004022983364443829
    0xbf39d00b514e9196, // -0.00039387012776106436
    0xbf56b97a91230c1d, // -0.0013869950239928715
];

/// The slow noise of axis 0 of part 0 under seed 2026 at 1 kHz: a 40 µg bias-instability
/// floor over 1 … 1000 s (eleven Gauss–Markov terms, the fastest updated every 4 samples),
/// a Gauss–Markov term of 20 µg and 0.02 s (averaged over each sample interval, so updated
/// every sample) and a random walk of 3 µg·√Hz, read in pieces of 4096 and of 7 samples;
/// then the same without the Gauss–Markov term, whose total moves every 4 samples.
#[test]
fn slow_noise_of_a_seeded_axis_is_pinned() {
    let g = 9.80665;
    let noise = SlowNoise {
        instability_floor_mps2: 40e-6 * g,
        instability_band_s: (1.0, 1000.0),
        gauss_markov: (20e-6 * g, 0.02),
        random_walk_mps2_rthz: 3e-6 * g,
    };
    let step4 = SlowNoise {
        gauss_markov: (0.0, 0.0),
        ..noise
    };
    let cases: [(&SlowNoise, &[usize], &[u64]); 2] = [
        (&noise, &[0, 1, 3, 4, 4095, 4096, 9999], &PINNED_SLOW),
        (
            &step4,
            &[0, 1, 2, 3, 5, 4095, 4096, 9999],
            &PINNED_SLOW_STEP4,
        ),
    ];
    for (noise, picks, pinned) in cases {
        for piece in [4096, 7] {
            let mut axis = SlowAxis::new(noise, 2026, 0, 0, 1e-3, 4e-4);
            let mut out = vec![0.0; 10_000];
            for p in out.chunks_mut(piece) {
                axis.fill(p);
            }
            let got: Vec<u64> = picks.iter().map(|&i| out[i].to_bits()).collect();
            assert_eq!(
                got,
                pinned,
                "pieces of {piece}: got {:?} = {:?}",
                got.iter().map(|b| format!("{b:#018x}")).collect::<Vec<_>>(),
                picks.iter().map(|&i| out[i]).collect::<Vec<_>>()
            );
        }
    }
}

/// Samples 0, 1, 7, 8, 15, 16 and 39 (m/s², x y z) of the seeded run of
/// `first_samples_of_a_seeded_adxl335_run_are_pinned` at 1 kHz with every stage of the
/// chain on (`Chain::full`): the one-pole filter's first sample, the ends of its first
/// group (samples 1 … 7) and second (8 … 15, `signal::onepole`), the samples beside them and
/// the last of the fifth group; decimal values in comments.
const PINNED_FULL_CHAIN: [(usize, [u64; 3]); 7] = [
    (
        0,
        [0xc006222490c97cc1, 0xbfa68f53d541c4fd, 0x401c9fc0092a26a7],
    ), // -2.76667130579844, -0.04406225183709898, 7.156005995938961
    (
        1,
        [0xc00604c0c857fd28, 0xbfa8e188d9e83132, 0x401ca5bfdd249341],
    ), // -2.752320828614433, -0.04859569225308959, 7.161864714963316
    (
        7,
        [0xc0061f55b9d4b656, 0xbfaa58f419495d3d, 0x401c7afc818b7a1a],
    ), // -2.7653002279319407, -0.051459911429157824, 7.120103859079359
    (
        8,
        [0xc006245daf6403ee, 0xbfa85874ad81bcf1, 0x401c752ac3bb2473],
    ), // -2.767756815185286, -0.047549863986995684, 7.114420946404709
    (
        15,
        [0xc006088310a1be0a, 0xbfa946715782c236, 0x401c89aaa7115047],
    ), // -2.7541562365875096, -0.04936556046721245, 7.134440050536859
    (
        16,
        [0xc00612aab693b8e6, 0xbf9f9497c8f977fd, 0x401ca9a039077bdc],
    ), // -2.7591146720725304, -0.03084027446890757, 7.165650263864304
    (
        39,
        [0xc00604768b29727c, 0xbf9e88e2079f0362, 0x401c93aeea9598d8],
    ), // -2.7521792289756473, -0.029819041934163855, 7.144221940403632
];

/// Asserts that `got[i]` has the bits of each pin `(i, bits)`; `chunk` names the read.
fn assert_pinned(got: &[Sample], pins: &[(usize, [u64; 3])], chunk: usize) {
    for &(i, pin) in pins {
        let s = got[i];
        assert_eq!(
            s.map(f64::to_bits),
            pin,
            "sample {i} (chunk {chunk}): got {s:?}, pinned {:?}",
            pin.map(f64::from_bits)
        );
    }
}

#[test]
fn samples_of_a_seeded_full_chain_run_are_pinned() {
    // As above at 1 kHz, with every stage on; read in chunks of 40 (whole groups of eight
    // after the first), 3 and 1 (every sample through the one-at-a-time code).
    for chunk in [40, 3, 1] {
        let got = seeded_run_with(chunk, accelsim::signal::sim::Chain::full(), 1000.0, 40);
        assert_pinned(&got, &PINNED_FULL_CHAIN, chunk);
    }
}

/// Samples 4095, 4096, 8191 and 8192 (m/s², x y z) of the seeded run of
/// `first_samples_of_a_seeded_adxl335_run_are_pinned` at 10 kHz: the last sample of the
/// white noise's first segment and the first of the second and third
/// (`stream::WHITE_SEGMENT`, each segment drawn from its own stream); decimal values in
/// comments.
const PINNED_SEGMENTS: [(usize, [u64; 3]); 4] = [
    (
        4095,
        [0xc0060a475a1eb348, 0x3fb49eaa6f2ff760, 0x401bd8151ba49c9c],
    ), // -2.7550189056986802, 0.08054604734931337, 6.961018020555596
    (
        4096,
        [0xc0067346cc5f1826, 0xbfc8f3186e73ebf5, 0x401c2ce4cea6b62f],
    ), // -2.806287380840348, -0.19491868394092618, 7.043841580319664
    (
        8191,
        [0xc005ff8d6c09fa73, 0xbf80d6853e926dd2, 0x401c1e0031e278dc],
    ), // -2.7497814598603383, -0.008221665355725803, 7.02929761833931
    (
        8192,
        [0xc006287c7e633daf, 0xbfc8a9849a78d848, 0x401c25d70f5da92c],
    ), // -2.769768702891916, -0.19267327826099945, 7.036953201381305
];

#[test]
fn samples_at_the_white_noises_segment_boundaries_are_pinned() {
    assert_eq!(accelsim::stream::WHITE_SEGMENT, 4096);
    // Read in chunks of 1000 (across the boundaries) and 4096 (on them).
    for chunk in [1000, 4096] {
        let got = seeded_run_with(chunk, Default::default(), 10_000.0, 8193);
        assert_pinned(&got, &PINNED_SEGMENTS, chunk);
    }
}
