//! The engine: streams output samples of a [`Part`] driven by a [`Scenario`].
//!
//! Constant memory: the caller owns the buffer and [`Simulator::fill`] writes the next
//! chunk into it. Each axis's white noise comes from its own stream
//! ([`crate::stream`]), one draw per sample, so the output does not depend on the chunk
//! size.
//!
//! White noise: a one-sided density ν (datasheet convention), ideally band-limited at the
//! Nyquist frequency and sampled at f_s, has
//!
//! ```text
//! σ = ν · √(f_s / 2)
//! ```
//!
//! (the variance of white noise of one-sided PSD ν² over the band 0 … f_s/2). Its Allan
//! deviation is ν/√(2τ). The output is specific force in m/s² on each present axis.

use nalgebra::Vector3;

use crate::model::equations::{eq3, evaluate, ModelForm, Prepared};
use crate::model::part::Part;
use crate::signal::chain::{clamp_fast, Filter, Temperature};
use crate::signal::draws::{
    Ahead, Producer, RandomSource, Randoms, Share, ShareSteps, SHARE_STEPS,
};
use crate::signal::lowpass::LowPass;
use crate::signal::noise::{turn_on_bias, SlowAxis, SlowNoise};
use crate::signal::onepole;
use crate::signal::wide::triplet;
use crate::stream::Process;
use crate::world::scenario::Scenario;

/// One output sample: specific force per axis, m/s² (absent axes are 0).
pub type Sample = [f64; 3];

/// Settings of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Output sample rate f_s, Hz.
    pub rate_hz: f64,
    /// Duration, s; the run has round(rate·duration) samples at t = i/f_s.
    pub duration_s: f64,
    /// Master seed of the random streams.
    pub seed: u64,
    /// Part number (the stream coordinate of this sensor; 0 for a single run).
    pub part_index: u64,
    /// Equation to evaluate.
    pub model: ModelForm,
    /// Include white noise.
    pub noise: bool,
    /// The rest of the signal chain (all off by default: the paper's ideal sensor).
    pub chain: Chain,
}

/// Switches of the signal chain beyond the sensor equation and white noise.
///
/// [`Chain::default`] is all off (the paper's model); [`Chain::full`] is everything the
/// part's spec provides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Chain {
    /// Bias instability, Gauss–Markov bias and random walk ([`crate::signal::noise`]).
    pub slow_noise: bool,
    /// Per-run turn-on bias.
    pub turn_on_bias: bool,
    /// The output low-pass filter, where the part has one ([`crate::signal::chain::Filter`]).
    pub filter: bool,
    /// Temperature effects (set the profile with [`Simulator::set_temperature`]).
    pub temperature: bool,
    /// Saturation at the measurement range.
    pub saturation: bool,
}

impl Chain {
    /// Every term on.
    pub fn full() -> Chain {
        Chain {
            slow_noise: true,
            turn_on_bias: true,
            filter: true,
            temperature: true,
            saturation: true,
        }
    }
    fn any(&self) -> bool {
        self.slow_noise || self.turn_on_bias || self.filter || self.temperature || self.saturation
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            rate_hz: 100.0,
            duration_s: 10.0,
            seed: 0,
            part_index: 0,
            model: ModelForm::General,
            noise: true,
            chain: Chain::default(),
        }
    }
}

/// A refused run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// Sample rate not a positive finite number.
    #[error("sample rate {0} Hz: must be a positive finite number of Hz")]
    Rate(f64),
    /// Duration negative or not finite.
    #[error("duration {0} s: must be a finite number of seconds ≥ 0")]
    Duration(f64),
    /// Too many samples for one run.
    #[error("rate × duration = {0} samples: more than 2^53, split the run")]
    TooLong(f64),
    /// Duration shorter than one sample period 1/f_s: the run would have no sample.
    #[error("duration {duration_s} s is shorter than one sample at {rate_hz} Hz: give at least 1/f_s = {} s", 1.0 / rate_hz)]
    NoSample {
        /// The duration asked for, s.
        duration_s: f64,
        /// The sample rate, Hz.
        rate_hz: f64,
    },
}

/// White-noise standard deviation per sample, σ = ν·√(f_s/2).
pub fn white_sigma(noise_density: f64, rate_hz: f64) -> f64 {
    noise_density * (0.5 * rate_hz).sqrt()
}

/// Streams samples of one part through one scenario.
pub struct Simulator<S: Scenario> {
    part: Part,
    scenario: S,
    config: SimConfig,
    total: u64,
    next: u64,
    randoms: Randoms,
    sigma: Vector3<f64>,
    mask: Vector3<f64>,
    full: Option<Box<FullChain>>,
}

/// State of the full chain (see [`Chain`]).
#[derive(Debug, Clone)]
struct FullChain {
    filters: [Option<Filter>; 3],
    /// Higher-order (or cascaded anti-alias) filters; an axis has a `filters` entry or a
    /// `lowpass` entry, never both.
    lowpass: [Option<LowPass>; 3],
    /// The lowpass axes' standard normal draws of the current block.
    lowpass_eps: [Vec<f64>; 3],
    started: bool,
    /// The one-pole filters' recursion where it stands (after the first sample).
    run: onepole::State,
    temperature: Temperature,
    turn_on: Vector3<f64>,
    bias_tempco: Vector3<f64>,
    scale_tempco: Vector3<f64>,
    range: Vector3<f64>,
    chain: Chain,
}

impl<S: Scenario> Simulator<S> {
    /// Prepares a run; checks the rate and duration.
    pub fn new(part: Part, scenario: S, config: SimConfig) -> Result<Self, SimError> {
        if !(config.rate_hz.is_finite() && config.rate_hz > 0.0) {
            return Err(SimError::Rate(config.rate_hz));
        }
        if !(config.duration_s.is_finite() && config.duration_s >= 0.0) {
            return Err(SimError::Duration(config.duration_s));
        }
        let n = (config.rate_hz * config.duration_s).round();
        if config.rate_hz * config.duration_s < 1.0 {
            return Err(SimError::NoSample {
                duration_s: config.duration_s,
                rate_hz: config.rate_hz,
            });
        }
        if n > 9.007_199_254_740_992e15 {
            return Err(SimError::TooLong(n));
        }
        let white_keys = [0, 1, 2].map(|axis| {
            crate::stream::key(config.seed, config.part_index, axis, Process::WhiteNoise)
        });
        let sigma = Vector3::from_fn(|i, _| {
            if config.noise {
                white_sigma(part.noise_density_mps2_per_rthz[i], config.rate_hz)
            } else {
                0.0
            }
        });
        let mask = Vector3::from_fn(|i, _| if part.axes.0[i] { 1.0 } else { 0.0 });
        let full = config
            .chain
            .any()
            .then(|| Box::new(FullChain::new(&part, &config)));
        let randoms = Randoms::Inline(match &full {
            Some(f) => RandomSource::new(
                white_keys,
                Some(slow_axes(&part, &config, &sigma)),
                [0, 1, 2].map(|i| f.lowpass[i].as_ref().map_or(0, LowPass::draws)),
            ),
            None => RandomSource::new(white_keys, None, [0; 3]),
        });
        Ok(Simulator {
            part,
            scenario,
            config,
            total: n as u64,
            next: 0,
            randoms,
            sigma,
            mask,
            full,
        })
    }

    /// Moves part of the run to a thread of its own when `threads` ≥ 2
    /// ([`crate::signal::draws`]): the white and slow noise, and with [`AheadWork::Model`]
    /// also the true specific force, the temperature and the sensor equation, computed
    /// ahead while the calling thread runs the rest of the chain and whatever it does with
    /// the samples. The same samples, bit for bit, at any thread count and either split.
    /// Takes effect only before the first sample is drawn (later, or with `threads` ≤ 1,
    /// the run stays on the calling thread); returns whether the thread was started. Set
    /// the temperature profile first.
    pub fn draw_ahead(&mut self, threads: usize, work: AheadWork) -> bool
    where
        S: Clone + Send + 'static,
    {
        if threads < 2 || self.next > 0 {
            return false;
        }
        let Randoms::Inline(src) = std::mem::replace(&mut self.randoms, Randoms::Taken) else {
            unreachable!("a run that has not started draws in line")
        };
        let lp_draws = src.lp_draws();
        let ahead = match (self.full.as_deref(), work) {
            (Some(st), AheadWork::Model) => {
                let k = self.block_constants();
                let produce = modelled_inputs(st.clone(), k, self.scenario.clone(), src);
                Ahead::start(self.total, lp_draws, true, true, None, produce)
            }
            (full, _) => {
                let share = consumer_share(&src, full.is_some());
                noise_ahead(src, (share, true), self.total, full.is_some())
            }
        };
        self.randoms = Randoms::Ahead(Box::new(ahead));
        true
    }

    /// Sets the temperature profile (used when [`Chain::temperature`] is on).
    ///
    /// # Panics
    /// After [`Simulator::draw_ahead`] has started its thread (which evaluates the profile).
    pub fn set_temperature(&mut self, t: Temperature) {
        assert!(
            !matches!(self.randoms, Randoms::Ahead(_)),
            "set the temperature profile before draw_ahead"
        );
        if let Some(f) = self.full.as_mut() {
            f.temperature = t;
        }
    }

    /// Total number of samples of the run.
    pub fn len(&self) -> u64 {
        self.total
    }

    /// Whether the run has no samples.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// Samples still to come.
    pub fn remaining(&self) -> u64 {
        self.total - self.next
    }

    /// Index of the next sample.
    pub fn position(&self) -> u64 {
        self.next
    }

    /// Time of sample `i`, s.
    pub fn time_s(&self, i: u64) -> f64 {
        i as f64 / self.config.rate_hz
    }

    /// The scenario.
    pub fn scenario(&self) -> &S {
        &self.scenario
    }

    /// The part being simulated.
    pub fn part(&self) -> &Part {
        &self.part
    }

    /// The run's settings.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// White-noise σ per axis, m/s².
    pub fn sigma_mps2(&self) -> [f64; 3] {
        [self.sigma[0], self.sigma[1], self.sigma[2]]
    }

    /// The rest of the run as one record in memory (`remaining()` samples; the same bits
    /// as filling chunk by chunk). For runs that fit in memory: a calibration tumble, a
    /// still record for an Allan curve.
    pub fn record(&mut self) -> Vec<Sample> {
        let mut rec = vec![[0.0; 3]; self.remaining() as usize];
        let mut at = 0;
        while at < rec.len() {
            let got = self.fill(&mut rec[at..]);
            if got == 0 {
                break;
            }
            at += got;
        }
        rec.truncate(at);
        rec
    }

    /// Writes the next samples into `out`; returns how many (0 at the end of the run).
    pub fn fill(&mut self, out: &mut [Sample]) -> usize {
        if self.full.is_some() {
            return self.fill_full(out);
        }
        let n = (self.remaining().min(out.len() as u64)) as usize;
        let form = self.config.model;
        let c = self.part.coefficients;
        let prepared = Prepared::new(&c);
        // Noise is drawn a block at a time, axis by axis, so each generator's state stays
        // in registers; each axis's stream is consumed in the same order as one draw per
        // sample would, so the bits do not depend on the block or chunk size.
        let mut noise = [[0.0f64; BLOCK]; 3];
        let mut no_lp: [Vec<f64>; 3] = Default::default();
        let mut start = self.next;
        for block in out[..n].chunks_mut(BLOCK) {
            let m = block.len();
            let [e0, e1, e2] = &mut noise;
            let eps = [e0, e1, e2].map(|e| &mut e[..m]);
            match &mut self.randoms {
                Randoms::Inline(src) => src.draw(eps, [&mut [], &mut [], &mut []], &mut no_lp, m),
                Randoms::Ahead(a) => a.take(eps, [&mut [], &mut [], &mut []], &mut no_lp, m),
                Randoms::Taken => unreachable!("draw_ahead restores the randoms"),
            }
            for (sigma, buf) in self.sigma.iter().zip(noise.iter_mut()) {
                for v in &mut buf[..m] {
                    *v *= sigma;
                }
            }
            let (rate, scenario, mask) = (self.config.rate_hz, &self.scenario, self.mask);
            match form {
                ModelForm::General => {
                    eval_block(block, &noise, start, rate, scenario, mask, |f, w| {
                        prepared.general(f, w)
                    })
                }
                ModelForm::Eq3 => eval_block(block, &noise, start, rate, scenario, mask, |f, w| {
                    eq3(f, w, &c)
                }),
                _ => eval_block(block, &noise, start, rate, scenario, mask, |f, w| {
                    evaluate(form, f, w, &c)
                }),
            }
            start += m as u64;
        }
        self.next += n as u64;
        n
    }

    /// The full chain's per-call constants ([`BlockConstants`]).
    fn block_constants(&self) -> BlockConstants {
        BlockConstants::new(
            self.full.as_deref().expect("full chain"),
            &self.part,
            &self.config,
            &self.sigma,
            &self.mask,
            self.scenario.constant_specific_force_mps2(),
        )
    }

    /// The full chain, a block of [`BLOCK`] samples at a time, structure-of-arrays: the
    /// random draws and slow noise of the block first ([`RandomSource::draw_views`]), its
    /// temperature and true specific force ([`FullChain::block_conditions`]), then the model
    /// output per axis in a tight scalar loop over the block ([`FullChain::block_model`]),
    /// then the filter recursion, saturation and mask ([`FullChain::block_output`]: eight
    /// samples at a time, [`onepole`], groups counted from the run's start). With a drawing thread,
    /// the block's first steps are the thread's, and the rest works on them where the
    /// thread wrote them ([`BlockIo`]: in its chunk, not copied out; slow noise that is
    /// zero throughout is not in the chunk, and the model writes into the block's own
    /// buffer, reading a static block of zeros). Every per-sample
    /// value depends only on the sample's index and the streams' positions, so the output
    /// does not depend on the block or chunk size.
    fn fill_full(&mut self, out: &mut [Sample]) -> usize {
        let n = (self.remaining().min(out.len() as u64)) as usize;
        let k = self.block_constants();
        let st = self.full.as_mut().expect("full chain");
        let mut bufs = BlockBuffers::default();
        let mut start = self.next;
        for block in out[..n].chunks_mut(BLOCK) {
            let m = block.len();
            let BlockBuffers {
                eps,
                sx,
                slow,
                cond,
            } = &mut bufs;
            let mut io = match &mut self.randoms {
                Randoms::Inline(src) => {
                    let mut io = BlockIo::of(eps, sx, m);
                    let (e, _) = io.parts();
                    let [f0, f1, f2] = slow;
                    let fallback = [&mut f0[..], &mut f1[..], &mut f2[..]];
                    io.slow = Some(src.draw_views(e, fallback, &mut st.lowpass_eps, m));
                    st.block_conditions(&self.scenario, &k, cond, start, m);
                    st.block_model(&k, cond, &mut io, m);
                    io
                }
                // The drawing thread has drawn the noise and, with `Model`, run the same
                // two steps; the block is worked on where the thread left it (copied only
                // when it spans two of the thread's chunks), but for slow noise that is
                // zero throughout, which the thread leaves out: its values come from a
                // static block of zeros and the model output goes to `bufs.sx`.
                Randoms::Ahead(a) => {
                    let modelled = a.modelled();
                    let slow = a.zero_slow().then(|| {
                        let z = crate::signal::draws::zeros(m);
                        [z, z, z]
                    });
                    let fallback = BlockIo::of(eps, sx, m);
                    let (e, x) = a.take_views((fallback.eps, fallback.sx), &mut st.lowpass_eps, m);
                    let mut io = BlockIo {
                        eps: e,
                        sx: x,
                        slow,
                    };
                    if !modelled {
                        st.block_conditions(&self.scenario, &k, cond, start, m);
                        st.block_model(&k, cond, &mut io, m);
                    }
                    io
                }
                Randoms::Taken => unreachable!("draw_ahead restores the randoms"),
            };
            st.apply_lowpass(&mut io.sx, m);
            st.block_output(&k, &io, block);
            start += m as u64;
        }
        self.next += n as u64;
        n
    }
}

/// What [`Simulator::fill_full`] computes once per call: the model with the turn-on bias
/// folded in, the temperature, filter, saturation and mask constants per axis.
struct BlockConstants {
    c: crate::model::equations::Coefficients,
    form: ModelForm,
    prepared: Prepared,
    /// Reference temperature T₀, °C.
    t0: f64,
    /// ΔT of the whole run when it never changes (0 with temperature effects off).
    fixed_dt: Option<f64>,
    /// Sample interval, s.
    dt: f64,
    /// Per-axis filter coefficients a, 1 − a, q, the saturation bounds (±∞ with saturation
    /// off) and the axis mask; unfiltered axes have a = 0, 1 − a = 1, q = 0, for which the
    /// recursion gives z = x (branch-free inner loop).
    filter: onepole::Constants,
    /// Stationary filter noise σ_z (0 unfiltered), for the first sample.
    sigma_z: [f64; 3],
    /// White noise enters the model (no filter) or the filter (exact OU): σ on unfiltered
    /// axes and 0 on filtered ones.
    white: [f64; 3],
    /// With the general form and a force that never changes
    /// ([`Scenario::constant_specific_force_mps2`]), the force's part of each axis's sum
    /// ([`general_force_part`]), computed once; `None` otherwise.
    force_part: Option<[f64; 3]>,
}

impl BlockConstants {
    fn new(
        st: &FullChain,
        part: &Part,
        config: &SimConfig,
        sigma: &Vector3<f64>,
        mask: &Vector3<f64>,
        constant_force: Option<Vector3<f64>>,
    ) -> BlockConstants {
        let c = part.coefficients;
        let mut prepared = Prepared::new(&c);
        prepared.b += st.turn_on;
        let force_part = constant_force
            .filter(|_| config.model == ModelForm::General)
            .map(|f| [0, 1, 2].map(|i| general_force_part(i, &prepared, [f[0], f[1], f[2]])));
        let t0 = part.reference_temperature_c;
        let fixed_dt = if st.chain.temperature {
            st.temperature.constant_value().map(|t| t - t0)
        } else {
            Some(0.0)
        };
        let pick = |g: &dyn Fn(&Filter) -> f64, none: f64| {
            [0, 1, 2].map(|i| st.filters[i].as_ref().map_or(none, g))
        };
        let white = [0, 1, 2].map(|i| {
            if st.filters[i].is_some() || st.lowpass[i].is_some() {
                0.0
            } else {
                sigma[i]
            }
        });
        let (lo, hi) = if st.chain.saturation {
            ((-st.range).into(), st.range.into())
        } else {
            ([f64::NEG_INFINITY; 3], [f64::INFINITY; 3])
        };
        BlockConstants {
            c,
            form: config.model,
            prepared,
            t0,
            fixed_dt,
            dt: 1.0 / config.rate_hz,
            filter: onepole::Constants::new(
                pick(&|f| f.a, 0.0),
                pick(&|f| 1.0 - f.a, 1.0),
                pick(&|f| f.q, 0.0),
                lo,
                hi,
                (*mask).into(),
            ),
            sigma_z: pick(&|f| f.sigma(), 0.0),
            white,
            force_part,
        }
    }
}

/// Per-block work arrays of [`Simulator::fill_full`], one row per axis.
struct BlockBuffers {
    /// Standard normal draws.
    eps: [[f64; BLOCK]; 3],
    /// The slow noise where [`RandomSource::draw_views`] cannot hand it out in place.
    slow: [[f64; BLOCK]; 3],
    /// The model output x; on input the slow noise where it comes in this buffer (taken
    /// from a drawing thread's chunk that the block spans the end of), nothing where a
    /// drawing thread leaves out slow noise that is zero throughout.
    sx: [[f64; BLOCK]; 3],
    /// The block's true specific force and temperature.
    cond: Conditions,
}

impl Default for BlockBuffers {
    fn default() -> Self {
        BlockBuffers {
            eps: [[0.0; BLOCK]; 3],
            slow: [[0.0; BLOCK]; 3],
            sx: [[0.0; BLOCK]; 3],
            cond: Conditions::default(),
        }
    }
}

/// The conditions of one block's samples.
struct Conditions {
    /// True specific force, m/s².
    force: [[f64; BLOCK]; 3],
    /// ΔT = T − T₀, K.
    temp: [f64; BLOCK],
}

impl Default for Conditions {
    fn default() -> Self {
        Conditions {
            force: [[0.0; BLOCK]; 3],
            temp: [0.0; BLOCK],
        }
    }
}

/// One block's `m` samples of noise and model values per axis, wherever they are kept (the
/// calling thread's [`BlockBuffers`] or a chunk a drawing thread filled): `eps` the
/// standard normal draws, `sx` the slow noise on input and the model output x on output.
struct BlockIo<'a> {
    eps: [&'a mut [f64]; 3],
    sx: [&'a mut [f64]; 3],
    /// The slow noise where it is not in `sx` on input (handed out where it is kept:
    /// [`RandomSource::draw_views`]); `sx` then only receives the model output.
    slow: Option<[&'a [f64]; 3]>,
}

impl<'a> BlockIo<'a> {
    /// The first `m` samples of `eps` and `sx`.
    fn of(eps: &'a mut [[f64; BLOCK]; 3], sx: &'a mut [[f64; BLOCK]; 3], m: usize) -> Self {
        let [e0, e1, e2] = eps;
        let [s0, s1, s2] = sx;
        BlockIo {
            eps: [&mut e0[..m], &mut e1[..m], &mut e2[..m]],
            sx: [&mut s0[..m], &mut s1[..m], &mut s2[..m]],
            slow: None,
        }
    }

    /// Reborrows of `eps` and `sx`, as [`RandomSource::draw`] takes them.
    fn parts(&mut self) -> ([&mut [f64]; 3], [&mut [f64]; 3]) {
        let [e0, e1, e2] = &mut self.eps;
        let [s0, s1, s2] = &mut self.sx;
        (
            [&mut **e0, &mut **e1, &mut **e2],
            [&mut **s0, &mut **s1, &mut **s2],
        )
    }
}

/// The general form for axis `i` over one block, in place: `x` holds the slow noise on
/// input and the model output on output,
///
/// ```text
/// x_k = (f_i + Σ_j C_ij f_j + n_i f_i² + B_i + (slow_k + b_T,i ΔT_k + σ_i ε_k))
///       · (1 + s_i + s_T,i ΔT_k)
/// ```
///
/// in the same order of operations as [`Prepared::general_scaled`] (so the same bits),
/// `coef` = [σ_i (0 on filtered axes), b_T,i, s_T,i]. With `no_temperature` (ΔT ≡ 0) the
/// temperature terms, which would add exact zeros, are skipped. With `force_part` (a force
/// that never changes) the sum's first four terms are that value ([`general_force_part`]:
/// the same operations, done once), and `force` is not read.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
#[inline(always)]
fn general_axis(
    i: usize,
    p: &Prepared,
    force: &[[f64; BLOCK]; 3],
    force_part: Option<f64>,
    eps: &[f64],
    temp: &[f64],
    no_temperature: bool,
    coef: [f64; 3],
    (slow, x): (Option<&[f64]>, &mut [f64]),
) {
    let [white, btc, stc] = coef;
    let s = p.scale[i];
    let m = x.len();
    let (eps, temp) = (&eps[..m], &temp[..m]);
    let (f0, f1, f2) = (&force[0][..m], &force[1][..m], &force[2][..m]);
    // The loop, `$slow[k]` the sample's slow noise (`slow`'s, or `x`'s own on input) and
    // `$fp` the force's part of its sum.
    macro_rules! loops {
        ($slow:ident, |$k:ident| $fp:expr) => {{
            if no_temperature {
                for $k in 0..m {
                    let w = $slow[$k] + white * eps[$k];
                    x[$k] = ($fp + w) * s;
                }
            } else {
                for $k in 0..m {
                    let d_t = temp[$k];
                    let w = $slow[$k] + btc * d_t + white * eps[$k];
                    x[$k] = ($fp + w) * (s + stc * d_t);
                }
            }
        }};
    }
    let at = |k: usize| general_force_part(i, p, [f0[k], f1[k], f2[k]]);
    match (slow, force_part) {
        (Some(sl), Some(f)) => {
            let sl = &sl[..m];
            loops!(sl, |k| f)
        }
        (Some(sl), None) => {
            let sl = &sl[..m];
            loops!(sl, |k| at(k))
        }
        (None, Some(f)) => loops!(x, |k| f),
        (None, None) => loops!(x, |k| at(k)),
    }
}

/// The part of axis `i`'s general-form sum that depends on the force alone,
/// (((f_i + Σ_j C_ij f_j) + n_i f_i²) + B_i): the sum's first terms in
/// [`Prepared::general_scaled`]'s order of operations (per sample in [`general_axis`], or
/// once for a force that never changes).
#[inline(always)]
fn general_force_part(i: usize, p: &Prepared, f: [f64; 3]) -> f64 {
    let (c0, c1, c2) = (p.coupling[(i, 0)], p.coupling[(i, 1)], p.coupling[(i, 2)]);
    let cf = c0 * f[0] + c1 * f[1] + c2 * f[2];
    f[i] + cf + p.quadratic[i] * (f[i] * f[i]) + p.b[i]
}

/// Evaluates one block: sample k of `block` is sample number `start + k` of the run.
#[inline(always)]
fn eval_block<S: Scenario>(
    block: &mut [Sample],
    noise: &[[f64; BLOCK]; 3],
    start: u64,
    rate_hz: f64,
    scenario: &S,
    mask: Vector3<f64>,
    eval: impl Fn(&Vector3<f64>, &Vector3<f64>) -> Vector3<f64>,
) {
    for (k, slot) in block.iter_mut().enumerate() {
        let t = (start + k as u64) as f64 / rate_hz;
        let f = scenario.specific_force_mps2(t);
        let w = Vector3::new(noise[0][k], noise[1][k], noise[2][k]);
        let y = eval(&f, &w).component_mul(&mask);
        *slot = [y[0], y[1], y[2]];
    }
}

impl FullChain {
    /// Step 1 of a block, beside the draws ([`RandomSource::draw`]: the standard normals
    /// and the slow noise): ΔT and the true specific force of samples
    /// `start … start + m − 1`.
    fn block_conditions<S: Scenario>(
        &mut self,
        scenario: &S,
        k: &BlockConstants,
        b: &mut Conditions,
        start: u64,
        m: usize,
    ) {
        match k.fixed_dt {
            Some(d) => b.temp[..m].fill(d),
            None => self
                .temperature
                .fill_delta(start, k.dt, k.t0, &mut b.temp[..m]),
        }
        if k.force_part.is_some() {
            // The model reads the force's part from `k`, not the block's force.
            return;
        }
        let [f0, f1, f2] = &mut b.force;
        for (j, ((x, y), z)) in f0[..m]
            .iter_mut()
            .zip(&mut f1[..m])
            .zip(&mut f2[..m])
            .enumerate()
        {
            let t = (start + j as u64) as f64 * k.dt;
            let f = scenario.specific_force_mps2(t);
            (*x, *y, *z) = (f[0], f[1], f[2]);
        }
    }

    triplet! {
        /// Step 2 of a block: the sensor equation per axis, `sx` (slow noise) → model
        /// output; four samples per instruction where the CPU has AVX2, eight where it has
        /// AVX-512 (the same bits: [`crate::signal::wide`]).
        fn block_model / block_model_avx2 / block_model_avx512 / block_model_as_built
            (&self, k: &BlockConstants, b: &Conditions, io: &mut BlockIo<'_>, m: usize)
    }

    #[inline(always)]
    fn block_model_as_built(
        &self,
        k: &BlockConstants,
        b: &Conditions,
        io: &mut BlockIo<'_>,
        m: usize,
    ) {
        if k.form == ModelForm::General {
            for i in 0..3 {
                general_axis(
                    i,
                    &k.prepared,
                    &b.force,
                    k.force_part.map(|f| f[i]),
                    &io.eps[i][..m],
                    &b.temp[..m],
                    k.fixed_dt == Some(0.0),
                    [k.white[i], self.bias_tempco[i], self.scale_tempco[i]],
                    (io.slow.map(|s| s[i]), &mut io.sx[i][..m]),
                );
            }
            return;
        }
        for j in 0..m {
            let d_t = b.temp[j];
            let f = Vector3::new(b.force[0][j], b.force[1][j], b.force[2][j]);
            let offset = Vector3::from_fn(|i, _| {
                let slow = io.slow.map_or(io.sx[i][j], |s| s[i][j]);
                slow + self.bias_tempco[i] * d_t + k.white[i] * io.eps[i][j]
            });
            let mut cc = k.c;
            cc.b += self.turn_on;
            cc.dk_over_k += self.scale_tempco * d_t;
            let x = evaluate(k.form, &f, &offset, &cc);
            for i in 0..3 {
                io.sx[i][j] = x[i];
            }
        }
    }

    /// Step 3 of a block: the one-pole filter recursion z ← a·z + (1 − a)·x + q·ε (z = x on
    /// unfiltered axes; eight samples at a time, [`onepole`]), saturation by [`clamp_fast`]
    /// and the axis mask, into `block`.
    fn block_output(&mut self, k: &BlockConstants, b: &BlockIo<'_>, block: &mut [Sample]) {
        let c = &k.filter;
        let m = block.len();
        let x = [0, 1, 2].map(|i| &b.sx[i][..m]);
        let e = [0, 1, 2].map(|i| &b.eps[i][..m]);
        let mut k0 = 0;
        if !self.started && !block.is_empty() {
            // First sample: the filter starts stationary, z₀ = x₀ + σ_z·ε₀.
            let z = [0, 1, 2].map(|i| x[i][0] + k.sigma_z[i] * e[i][0]);
            block[0] = [0, 1, 2].map(|i| clamp_fast(z[i], c.lo[i], c.hi[i]) * c.mask[i]);
            self.run = onepole::State::started(z);
            self.started = true;
            k0 = 1;
        }
        let (x, e) = (x.map(|v| &v[k0..]), e.map(|v| &v[k0..]));
        onepole::run(c, &mut self.run, x, e, &mut block[k0..]);
    }

    /// The lowpass axes' filters stepped over the block's first `m` model outputs, in place.
    fn apply_lowpass(&mut self, sx: &mut [&mut [f64]; 3], m: usize) {
        for (i, lp) in self.lowpass.iter_mut().enumerate() {
            if let Some(lp) = lp {
                let d = lp.draws();
                for (k, x) in sx[i][..m].iter_mut().enumerate() {
                    *x = lp.step(*x, &self.lowpass_eps[i][k * d..(k + 1) * d]);
                }
            }
        }
    }

    fn new(part: &Part, config: &SimConfig) -> FullChain {
        let ch = config.chain;
        let dt = 1.0 / config.rate_hz;
        let scale = part.coefficients.dk_over_k.add_scalar(1.0);
        let filters = [0, 1, 2].map(|i| {
            let nu = if config.noise {
                part.noise_density_mps2_per_rthz[i] * scale[i]
            } else {
                0.0
            };
            part.filter_tau_s[i]
                .filter(|_| ch.filter && part.filter_order == 1 && part.anti_alias.is_none())
                .map(|tau| Filter::new(tau, dt, nu))
        });
        let lowpass = [0, 1, 2].map(|i| {
            let nu = if config.noise {
                part.noise_density_mps2_per_rthz[i] * scale[i]
            } else {
                0.0
            };
            let mut stages = Vec::new();
            if let Some(tau) = part.filter_tau_s[i] {
                stages.push((part.filter_order, 1.0 / (2.0 * std::f64::consts::PI * tau)));
            }
            stages.extend(part.anti_alias);
            let one_pole_only = part.filter_order == 1 && part.anti_alias.is_none();
            (ch.filter && part.axes.0[i] && !stages.is_empty() && !one_pole_only)
                .then(|| LowPass::cascade(&stages, dt, nu))
        });
        let turn_on = Vector3::from_fn(|i, _| {
            if ch.turn_on_bias {
                turn_on_bias(part.turn_on_bias_mps2[i], config.seed, config.part_index, i)
            } else {
                0.0
            }
        });
        FullChain {
            filters,
            lowpass,
            lowpass_eps: Default::default(),
            started: false,
            run: onepole::State::default(),
            temperature: Temperature::Constant(part.reference_temperature_c),
            turn_on,
            bias_tempco: Vector3::from(part.bias_tempco_mps2_per_k),
            scale_tempco: Vector3::from(part.scale_tempco_per_k),
            range: Vector3::from(part.range_mps2),
            chain: ch,
        }
    }
}

/// The drawing thread's work for the full chain ([`Simulator::draw_ahead`]): steps 1 and 2
/// of [`Simulator::fill_full`] ([`RandomSource::draw`], [`FullChain::block_conditions`],
/// [`FullChain::block_model`]) on its own copy of the chain, a block at a time, the draws
/// in `eps`, the model output in `sx` (both written where they are handed over: the
/// chunk's own memory) and the low-pass draws in `lp`: the same operations in the same
/// order as in line.
fn modelled_inputs<S: Scenario + Send + 'static>(
    mut st: FullChain,
    k: BlockConstants,
    scenario: S,
    mut src: RandomSource,
) -> Producer {
    let mut cond = Box::<Conditions>::default();
    let mut start = 0u64;
    Box::new(move |[e0, e1, e2], [s0, s1, s2], lp, m, white| {
        debug_assert!(white, "the model's thread draws all the white noise");
        let d = src.lp_draws();
        for (i, v) in lp.iter_mut().enumerate() {
            v.resize(m * d[i], 0.0);
        }
        // Block by block, in the chunk's own memory (no copy).
        let mut done = 0;
        while done < m {
            let b = (m - done).min(BLOCK);
            let r = done..done + b;
            let mut io = BlockIo {
                eps: [&mut e0[r.clone()], &mut e1[r.clone()], &mut e2[r.clone()]],
                sx: [&mut s0[r.clone()], &mut s1[r.clone()], &mut s2[r]],
                slow: None,
            };
            let (e, x) = io.parts();
            src.draw(e, x, &mut st.lowpass_eps, b);
            st.block_conditions(&scenario, &k, &mut cond, start, b);
            st.block_model(&k, &cond, &mut io, b);
            for i in 0..3 {
                lp[i][done * d[i]..(done + b) * d[i]].copy_from_slice(&st.lowpass_eps[i]);
            }
            start += b as u64;
            done += b;
        }
    })
}

/// The drawing thread of [`AheadWork::Noise`] for a run of `total` samples: the slow noise
/// and the white noise of the chunks that are not the consumer's (`k` in each
/// [`SHARE_STEPS`] to begin with, moving during the run when `adapt`: [`Share`]; drawn by
/// the consumer in line). `slow` whether the run has the slow-noise stage (the full
/// chain); slow noise that is zero throughout ([`RandomSource::slow_is_zero`]) the thread
/// only moves on, and the consumer takes zeros for it ([`Ahead::with_zero_slow`]).
fn noise_ahead(mut src: RandomSource, (k, adapt): (u32, bool), total: u64, slow: bool) -> Ahead {
    let lp_draws = src.lp_draws();
    // Slow noise that is zero throughout is left out of the chunks: the consumer takes a
    // block of zeros instead (the same values, none written or read across threads).
    let zero_slow = slow && src.slow_is_zero();
    let share = Some(Share {
        steps: ShareSteps::new(k, adapt),
        source: src.white_only(),
    });
    if zero_slow {
        let produce: Producer = Box::new(move |e, _, l, m, white| {
            src.draw_white_or_pass(e, l, m, white);
            src.skip_zero_slow(m);
        });
        return Ahead::start(total, lp_draws, false, false, share, produce).with_zero_slow();
    }
    let produce: Producer = Box::new(move |e, s, l, m, white| {
        src.draw_white_or_pass(e, l, m, white);
        src.draw_slow(s, m);
    });
    Ahead::start(total, lp_draws, slow, false, share, produce)
}

/// The per-machine guide to the work beside the draws on the consumer's side, per sample,
/// in ns: the full chain's (its fastest-bench cost less its draws' on the fourth
/// development machine, 8.4 − 5.7 ns, 2026-12-24) or the ideal sensor's (≈ 0.7 ns), and
/// ≈ 1 ns for putting the sample in its output (the NPY rows, 14 % of the simulating
/// thread's profile samples at 2 threads).
const REST_NS: (f64, f64) = (2.7 + 1.0, 0.7 + 1.0);

/// What the drawing thread's work costs against the same work on one thread: its normals
/// took 1.6× the profile samples with two threads at some hours (as writing lines the
/// other core has just read would make them) and 1.0× at others; of the consumer's shares
/// 0 … 4 of eight, 2 was the fastest for the default ADXL335 run to /dev/null at a slow
/// hour, which this factor picks (docs/BENCHMARKS.md, 2026-12-25). Only the share's start:
/// it moves during the run to whatever evens the threads' waits ([`Share`]).
const AHEAD_COST_FACTOR: f64 = 1.3;

/// With [`AheadWork::Noise`]: how many chunks in each [`SHARE_STEPS`] the consumer draws
/// the white noise of itself at the start of the run ([`Share`]; 0: none, the drawing
/// thread takes all of it beside all the slow noise), chosen so that the two threads'
/// shares of the work, by [`RandomSource::costs_ns`], [`REST_NS`] and
/// [`AHEAD_COST_FACTOR`], are as even as they can be. Only the division of the work
/// depends on it, never the samples.
fn consumer_share(src: &RandomSource, full: bool) -> u32 {
    let (white, slow) = src.costs_ns();
    let rest = if full { REST_NS.0 } else { REST_NS.1 };
    let mut best = (f64::INFINITY, 0);
    for k in 0..=SHARE_STEPS {
        let f = f64::from(k) / f64::from(SHARE_STEPS);
        let ahead = AHEAD_COST_FACTOR * (slow + (1.0 - f) * white);
        let here = rest + f * white;
        let worse = ahead.max(here);
        if worse < best.0 {
            best = (worse, k);
        }
    }
    best.1
}

/// Each axis's slow noise ([`SlowAxis`]; zero on absent axes and with the stage off).
fn slow_axes(part: &Part, config: &SimConfig, sigma: &Vector3<f64>) -> [SlowAxis; 3] {
    let (ch, dt) = (config.chain, 1.0 / config.rate_hz);
    [0, 1, 2].map(|i| {
        let noise = if ch.slow_noise && part.axes.0[i] {
            part.slow_noise[i]
        } else {
            SlowNoise::default()
        };
        SlowAxis::new(
            &noise,
            config.seed,
            config.part_index,
            i,
            dt,
            sigma[i] * sigma[i],
        )
    })
}

/// What [`Simulator::draw_ahead`] moves to its thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum AheadWork {
    /// The random numbers only. Best when the caller's own work per sample is light (the
    /// samples kept in memory, or written where writing costs little).
    Noise,
    /// Also the true specific force, the temperature and the sensor equation (with the
    /// full chain; otherwise as `Noise`). Best when the caller spends much of its time on
    /// each sample, e.g. writing it to a file.
    Model,
}

/// Samples per block in [`Simulator::fill`]: each stage runs over a block before the next
/// does. 512 against 256 made the full chain ≈ 2 % faster, its per-block work (each
/// kernel's constants, the calls between stages) spread over twice the samples, while its
/// buffers (≈ 52 KB) stay in the core's L1 and L2 caches (docs/BENCHMARKS.md).
pub(crate) const BLOCK: usize = 512;
// A drawing thread's chunks hold whole blocks, so a block is copied only when the caller's
// buffers are not whole blocks.
const _: () = assert!(crate::signal::draws::AHEAD_CHUNK.is_multiple_of(BLOCK));

/// Running mean and standard deviation (Welford), per axis.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Stats {
    n: u64,
    mean: [f64; 3],
    m2: [f64; 3],
}

impl Stats {
    /// Adds samples.
    pub fn push(&mut self, samples: &[Sample]) {
        for s in samples {
            self.n += 1;
            for ((x, mean), m2) in s.iter().zip(&mut self.mean).zip(&mut self.m2) {
                let d = x - *mean;
                *mean += d / self.n as f64;
                *m2 += d * (x - *mean);
            }
        }
    }
    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.n
    }
    /// Mean per axis.
    pub fn mean(&self) -> [f64; 3] {
        self.mean
    }
    /// Sample standard deviation (n − 1) per axis.
    pub fn std(&self) -> [f64; 3] {
        self.m2.map(|m| {
            if self.n > 1 {
                (m / (self.n - 1) as f64).sqrt()
            } else {
                0.0
            }
        })
    }
    /// Sample variance (n − 1) per axis.
    pub fn variance(&self) -> [f64; 3] {
        self.m2.map(|m| {
            if self.n > 1 {
                m / (self.n - 1) as f64
            } else {
                0.0
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{derive, Convention};
    use crate::model::part::Instance;
    use crate::world::scenario::{Orientation, Still};

    fn sim(cfg: SimConfig) -> Simulator<Still> {
        let p = derive(
            &crate::spec::catalog::get("adxl335").unwrap().unwrap(),
            Convention::Datasheet,
        );
        Simulator::new(
            Part::new(&p, Instance::Typical),
            Still::new(Orientation::default(), 9.81),
            cfg,
        )
        .unwrap()
    }

    fn collect<S: Scenario>(mut s: Simulator<S>, chunk: usize) -> Vec<Sample> {
        let mut out = Vec::new();
        let mut buf = vec![[0.0; 3]; chunk];
        loop {
            let n = s.fill(&mut buf);
            if n == 0 {
                return out;
            }
            out.extend_from_slice(&buf[..n]);
        }
    }

    #[test]
    fn the_filter_answers_motion_as_the_held_force_would() {
        // docs/MODEL.md, "Filter": the one-pole filter is driven by the force held over
        // each sample interval, ending at the sample (z_j = a·z_{j−1} + (1 − a)·x_j). A
        // 40 Hz sine along z through the ADXL335's RC (τ = 3.2 ms), typical part, no noise:
        // its steady amplitude is A·|b/(1 − a·e^(−iωh))| (`chain::held_response_error`,
        // what `simulate`'s note quotes),
        // +18 % off the analog output's A/|1 + iωτ| at 100 Hz, +0.26 % at 1 kHz.
        use crate::world::motion::{Motion, Segment};
        let p = derive(
            &crate::spec::catalog::get("adxl335").unwrap().unwrap(),
            Convention::Datasheet,
        );
        let part = Part::new(&p, Instance::Typical);
        let tau = part.filter_tau_s[2].expect("an RC filter on z");
        let (amp, f) = (0.5 * 9.80665, 40.0);
        let sine = Segment::Sine {
            axis: nalgebra::Unit::new_normalize(nalgebra::Vector3::z()),
            amplitude_mps2: amp,
            frequency_hz: f,
            phase_rad: 0.0,
            duration_s: 4.0,
        };
        for (rate, off_range) in [(100.0, 0.15..0.2), (1000.0, 0.001..0.005)] {
            let motion = Motion::new(vec![sine.clone()], 9.81).unwrap();
            let cfg = SimConfig {
                rate_hz: rate,
                duration_s: 4.0,
                noise: false,
                chain: Chain {
                    filter: true,
                    ..Chain::default()
                },
                ..SimConfig::default()
            };
            let out = collect(Simulator::new(part.clone(), motion, cfg).unwrap(), 333);
            // The 40 Hz amplitude of z over the last 2 s (whole periods at both rates),
            // by projection on cos and sin.
            let n = out.len();
            let (mut c, mut s) = (0.0, 0.0);
            let k0 = n / 2;
            for (k, v) in out.iter().enumerate().skip(k0) {
                let w = std::f64::consts::TAU * f * k as f64 / rate;
                c += v[2] * w.cos();
                s += v[2] * w.sin();
            }
            let got = 2.0 * c.hypot(s) / (n - k0) as f64;
            let analog = amp / (std::f64::consts::TAU * f * tau).hypot(1.0);
            let (off, phase) = crate::signal::chain::held_response_error(tau, rate, f);
            eprintln!(
                "{rate} Hz: measured / analog amplitude {:.5}, held response {:.5} ({phase:+.1}° in phase)",
                got / analog,
                1.0 + off
            );
            // The sensor's scale (typical: 1) and the start-up transient (τ ≪ 2 s) aside,
            // the held response to 1e-6.
            assert!(
                (got / analog - (1.0 + off)).abs() < 1e-6,
                "{rate} Hz: {got} against {}",
                analog * (1.0 + off)
            );
            assert!(off_range.contains(&off), "{rate} Hz: {off} off the analog");
        }
    }

    #[test]
    fn chunk_size_never_changes_the_bits() {
        let cfg = SimConfig {
            duration_s: 3.0,
            seed: 42,
            ..SimConfig::default()
        };
        let a = collect(sim(cfg), 1);
        let b = collect(sim(cfg), 7);
        let c = collect(sim(cfg), 4096);
        assert_eq!(a.len(), 300);
        assert_eq!(a, b);
        assert_eq!(a, c);
    }

    /// 20 s of the full chain, the ramp ending inside the run, so both branches of the
    /// profile are hit.
    fn full_sim() -> Simulator<Still> {
        full_run(20.0, 3, 12.0, false, None)
    }

    #[test]
    fn full_chain_chunk_size_never_changes_the_bits() {
        let a = collect(full_sim(), 1);
        assert_eq!(a.len(), 20_000);
        for chunk in [7, 300, 8192] {
            assert_eq!(a, collect(full_sim(), chunk), "chunk {chunk}");
        }
    }

    /// A run of `seconds` at 1 kHz of the full ADXL335 chain with slow noise and a
    /// temperature ramp over half the run, optionally behind a 4-pole anti-alias filter (a
    /// low-pass axis, four draws per sample), optionally with its random numbers drawn ahead.
    fn long_full(seconds: f64, anti_alias: bool, ahead: Option<AheadWork>) -> Simulator<Still> {
        full_run(seconds, 11, seconds / 2.0, anti_alias, ahead)
    }

    /// The worst-case ADXL335 with 40 µg instability over 0.1–1000 s and 3 µg·√Hz random
    /// walk, every stage on, `seconds` at 1 kHz under `seed`, a 25 → 85 °C ramp over
    /// `ramp_s`; see [`long_full`] for the rest.
    fn full_run(
        seconds: f64,
        seed: u64,
        ramp_s: f64,
        anti_alias: bool,
        ahead: Option<AheadWork>,
    ) -> Simulator<Still> {
        let still = Still::new(Orientation::default(), 9.81);
        full_run_in(
            still,
            Chain::full(),
            seconds,
            seed,
            ramp_s,
            anti_alias,
            ahead,
        )
    }

    /// [`full_run`] in `scenario`, with the stages of `chain`.
    fn full_run_in<S: Scenario + Clone + Send + 'static>(
        scenario: S,
        chain: Chain,
        seconds: f64,
        seed: u64,
        ramp_s: f64,
        anti_alias: bool,
        ahead: Option<AheadWork>,
    ) -> Simulator<S> {
        let mut p = derive(
            &crate::spec::catalog::get("adxl335").unwrap().unwrap(),
            Convention::Datasheet,
        );
        for n in p.slow_noise.iter_mut() {
            n.instability_floor_mps2 = 40e-6 * 9.80665;
            n.instability_band_s = (0.1, 1000.0);
            n.random_walk_mps2_rthz = 3e-6 * 9.80665;
        }
        if anti_alias {
            p.anti_alias = Some((4, 200.0));
        }
        let cfg = SimConfig {
            rate_hz: 1000.0,
            duration_s: seconds,
            seed,
            chain,
            ..SimConfig::default()
        };
        let mut s = Simulator::new(Part::new(&p, Instance::Worst), scenario, cfg).unwrap();
        s.set_temperature(Temperature::Ramp {
            start_c: 25.0,
            end_c: 85.0,
            duration_s: ramp_s,
        });
        if let Some(work) = ahead {
            assert!(s.draw_ahead(2, work));
        }
        s
    }

    fn bits(v: &[Sample]) -> Vec<[u64; 3]> {
        v.iter().map(|s| s.map(f64::to_bits)).collect()
    }

    /// A still scenario that does not say its force is constant: the engine evaluates the
    /// force's part of the sensor equation per sample.
    #[derive(Clone)]
    struct Unannounced(Still);

    impl Scenario for Unannounced {
        fn specific_force_mps2(&self, t_s: f64) -> Vector3<f64> {
            self.0.specific_force_mps2(t_s)
        }
    }

    #[test]
    fn a_constant_force_evaluated_once_gives_the_per_sample_bits() {
        // Tilted, so every coupling and quadratic term is non-zero; with the temperature
        // ramp, a fixed temperature and no temperature; in line and drawn ahead.
        let still = Still::new(
            Orientation {
                roll_deg: 31.0,
                pitch_deg: -47.0,
                yaw_deg: 12.0,
            },
            9.81,
        );
        assert!(still.specific_force_mps2.iter().all(|&f| f.abs() > 1.0));
        let no_temperature = Chain {
            temperature: false,
            ..Chain::full()
        };
        for (chain, ramp_s) in [
            (Chain::full(), 4.0),
            (no_temperature, 4.0),
            (Chain::full(), 0.0),
        ] {
            for ahead in [None, Some(AheadWork::Model)] {
                let want = bits(&collect(
                    full_run_in(Unannounced(still), chain, 8.0, 9, ramp_s, false, ahead),
                    1000,
                ));
                let got = bits(&collect(
                    full_run_in(still, chain, 8.0, 9, ramp_s, false, ahead),
                    1000,
                ));
                assert_eq!(want.len(), 8000);
                assert!(got == want, "{chain:?}, ramp {ramp_s} s, {ahead:?}");
            }
        }
    }

    #[test]
    fn drawing_ahead_with_slow_noise_zero_throughout_gives_the_same_bits() {
        // The catalog's ADXL335 has no slow term: with the slow-noise stage on, the drawing
        // thread leaves its zeros out of the chunks and the consumer takes a static block.
        // With its one-pole filter, and behind a 4-pole anti-alias filter (low-pass axes).
        for anti_alias in [false, true] {
            slow_noise_zero_throughout(anti_alias);
        }
    }

    fn slow_noise_zero_throughout(anti_alias: bool) {
        let mut p = derive(
            &crate::spec::catalog::get("adxl335").unwrap().unwrap(),
            Convention::Datasheet,
        );
        if anti_alias {
            p.anti_alias = Some((4, 200.0));
        }
        let make = |ahead: Option<AheadWork>| {
            let cfg = SimConfig {
                rate_hz: 1000.0,
                duration_s: 30.0,
                seed: 4,
                chain: Chain::full(),
                ..SimConfig::default()
            };
            let still = Still::new(Orientation::default(), 9.81);
            let mut s = Simulator::new(Part::new(&p, Instance::Typical), still, cfg).unwrap();
            if let Some(work) = ahead {
                assert!(s.draw_ahead(2, work));
            }
            s
        };
        let inline = make(None);
        match &inline.randoms {
            Randoms::Inline(src) => assert!(src.slow_is_zero(), "the case this test is for"),
            _ => unreachable!("not drawn ahead"),
        }
        let want = bits(&collect(inline, 4096));
        for chunk in [1, 257, 5000, 30_000] {
            let ahead = make(Some(AheadWork::Noise));
            match &ahead.randoms {
                Randoms::Ahead(a) => assert!(a.zero_slow(), "the zeros left out of the chunks"),
                _ => unreachable!("drawn ahead"),
            }
            let got = bits(&collect(ahead, chunk));
            assert!(got == want, "anti-alias {anti_alias}, chunk {chunk}");
        }
        // Divisions of the white noise between the threads other than the balance's:
        // the consumer's own chunks then carry nothing from the thread.
        for k in [0, 5, 12, 32] {
            let mut s = make(None);
            let Randoms::Inline(src) = std::mem::replace(&mut s.randoms, Randoms::Taken) else {
                unreachable!("not drawn ahead")
            };
            s.randoms = Randoms::Ahead(Box::new(noise_ahead(src, (k, false), s.total, true)));
            let got = bits(&collect(s, 777));
            assert!(
                got == want,
                "anti-alias {anti_alias}, consumer's share {k}/32"
            );
        }
    }

    #[test]
    fn drawing_ahead_on_a_thread_never_changes_the_bits() {
        // 100 s at 1 kHz: several of the drawing thread's chunks, the last one partial.
        let n = 100_000;
        assert!(n > 3 * crate::signal::draws::AHEAD_CHUNK);
        for anti_alias in [false, true] {
            let want = bits(&collect(long_full(100.0, anti_alias, None), 4096));
            assert_eq!(want.len(), n);
            for work in [AheadWork::Noise, AheadWork::Model] {
                for chunk in [1, 257, 40_000, n] {
                    let got = bits(&collect(long_full(100.0, anti_alias, Some(work)), chunk));
                    assert!(
                        got == want,
                        "anti-alias {anti_alias}, {work:?}, chunk {chunk}"
                    );
                }
            }
        }
        // The white-noise-only path (the paper's ideal sensor).
        let cfg = SimConfig {
            rate_hz: 1000.0,
            duration_s: 100.0,
            seed: 5,
            ..SimConfig::default()
        };
        let want = bits(&collect(sim(cfg), 999));
        for work in [AheadWork::Noise, AheadWork::Model] {
            let mut ahead = sim(cfg);
            assert!(ahead.draw_ahead(3, work));
            assert!(bits(&collect(ahead, 33_000)) == want, "{work:?}");
        }
    }

    #[test]
    fn the_vector_paths_give_the_baseline_bits() {
        // The full chain under a temperature ramp (ΔT varies sample by sample), in line,
        // computed with the AVX-512 and AVX2 copies of the vector loops (where this CPU has
        // them), with the AVX2 ones alone, and with the baseline build.
        use crate::signal::wide;
        if !wide::has_avx2() {
            eprintln!("this CPU has no AVX2: every run takes the baseline path");
        } else if !wide::has_avx512() {
            eprintln!("this CPU has no AVX-512: two runs take the AVX2 path");
        }
        let run = || bits(&collect(full_run(20.0, 3, 10.0, false, None), 1000));
        let widest = run();
        let avx2 = wide::without_avx512(run);
        let base = wide::baseline(run);
        assert_eq!(widest.len(), 20_000);
        assert!(wide::baseline(|| !wide::avx2()));
        assert!(wide::without_avx512(|| !wide::avx512()));
        assert_eq!(wide::avx2(), wide::has_avx2());
        assert_eq!(wide::avx512(), wide::has_avx512());
        assert!(avx2 == base, "AVX2 against the baseline");
        assert!(widest == base, "AVX-512 against the baseline");
    }

    #[test]
    fn the_balance_gives_the_shares_the_docs_quote() {
        // docs/BENCHMARKS.md quotes these starting shares: 9 of 32 for the catalog's
        // ADXL335 (no slow term), 21 with instability and random walk on every axis.
        let share = |s: &Simulator<Still>| match &s.randoms {
            Randoms::Inline(src) => consumer_share(src, s.full.is_some()),
            _ => unreachable!("not drawn ahead"),
        };
        assert_eq!(share(&catalog_adxl335(1.0)), 9);
        assert_eq!(share(&long_full(1.0, false, None)), 21);
    }

    #[test]
    fn every_division_of_the_white_noise_between_threads_gives_the_same_bits() {
        // The drawing thread takes the slow noise and the white noise of all but the
        // consumer's chunks (the consumer draws those in line, from their own segments'
        // streams): fixed shares from none to all of 32, and the share adapting to the
        // threads' waits from either end, with and without the 4-pole anti-alias filter
        // (several draws per sample on its axes), the caller's chunks straddling the
        // thread's (40 000 and 777 samples), and a run that ends inside a chunk.
        for anti_alias in [false, true] {
            let want = bits(&collect(long_full(70.0, anti_alias, None), 4096));
            assert!(!want.len().is_multiple_of(crate::signal::draws::AHEAD_CHUNK));
            let fixed = [0, 1, 3, 4, 8, 13, 16, 24, 31, 32].map(|k| (k, false));
            for share in fixed.into_iter().chain([(0, true), (SHARE_STEPS, true)]) {
                for chunk in [40_000, 777] {
                    let mut s = long_full(70.0, anti_alias, None);
                    let Randoms::Inline(src) = std::mem::replace(&mut s.randoms, Randoms::Taken)
                    else {
                        unreachable!()
                    };
                    s.randoms = Randoms::Ahead(Box::new(noise_ahead(src, share, s.total, true)));
                    let got = bits(&collect(s, chunk));
                    assert!(
                        got == want,
                        "anti-alias {anti_alias}, consumer's share {share:?} of 32, chunk {chunk}"
                    );
                }
            }
        }
    }

    /// The catalog's ADXL335 (no slow term: its slow noise is zero throughout), every stage
    /// on, `seconds` at 1 kHz.
    fn catalog_adxl335(seconds: f64) -> Simulator<Still> {
        let p = derive(
            &crate::spec::catalog::get("adxl335").unwrap().unwrap(),
            Convention::Datasheet,
        );
        let cfg = SimConfig {
            rate_hz: 1000.0,
            duration_s: seconds,
            seed: 6,
            chain: Chain::full(),
            ..SimConfig::default()
        };
        let still = Still::new(Orientation::default(), 9.81);
        Simulator::new(Part::new(&p, Instance::Typical), still, cfg).unwrap()
    }

    #[test]
    fn a_share_moved_at_any_moment_gives_the_same_bits() {
        // A third thread sets the consumer's share to arbitrary values while the run goes
        // on (the drawing thread reads it as it begins each chunk): the samples are those
        // of the run in line, whatever the timing, with and without slow noise in the
        // chunks and with the zero slow noise left out of them.
        use rand::{RngExt, SeedableRng};
        use std::sync::atomic::Ordering;
        for (slow, anti_alias) in [(true, false), (true, true), (false, false)] {
            let make = || {
                if slow {
                    long_full(70.0, anti_alias, None)
                } else {
                    catalog_adxl335(70.0)
                }
            };
            let want = bits(&collect(make(), 4096));
            for round in 0..3u64 {
                let mut s = make();
                let Randoms::Inline(src) = std::mem::replace(&mut s.randoms, Randoms::Taken) else {
                    unreachable!()
                };
                let ahead = noise_ahead(src, (8, false), s.total, true);
                let steps = ahead.share_steps().expect("a share");
                s.randoms = Randoms::Ahead(Box::new(ahead));
                let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
                let mover = {
                    let (steps, stop) =
                        (std::sync::Arc::clone(&steps), std::sync::Arc::clone(&stop));
                    std::thread::spawn(move || {
                        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(round);
                        while !stop.load(Ordering::Relaxed) {
                            steps.store(rng.random_range(0..=SHARE_STEPS), Ordering::Relaxed);
                            std::thread::yield_now();
                        }
                    })
                };
                let got = bits(&collect(s, 777));
                stop.store(true, Ordering::Relaxed);
                mover.join().unwrap();
                assert!(
                    got == want,
                    "slow {slow}, anti-alias {anti_alias}, round {round}"
                );
            }
        }
    }

    #[test]
    fn a_simulator_drawing_ahead_may_move_and_be_shared_between_threads() {
        // Compile-time: Send and Sync (a Python object must be both), whatever the scenario.
        fn check<T: Send + Sync>(_: &T) {}
        let s = long_full(1.0, false, Some(AheadWork::Model));
        check(&s);
        check(&Simulator::new(
            s.part().clone(),
            crate::world::motion::tumble(2, 1.0, 1.0, 1, 9.81).unwrap(),
            *s.config(),
        ));
    }

    #[test]
    fn drawing_ahead_starts_only_before_the_first_sample() {
        let mut s = long_full(1.0, false, None);
        let mut buf = [[0.0; 3]; 10];
        s.fill(&mut buf);
        assert!(
            !s.draw_ahead(2, AheadWork::Noise),
            "a run under way stays on its thread"
        );
        let mut rest = bits(&buf);
        rest.extend(bits(&collect(s, 100)));
        assert!(rest == bits(&collect(long_full(1.0, false, None), 100)));
        assert!(!long_full(1.0, false, None).draw_ahead(1, AheadWork::Model));
        // A run dropped before its end stops its drawing thread (the test ends: no hang).
        let mut s = long_full(100.0, false, Some(AheadWork::Model));
        s.fill(&mut buf);
        drop(s);
    }

    #[test]
    fn noiseless_typical_still_is_exact_gravity() {
        let s = collect(
            sim(SimConfig {
                noise: false,
                ..SimConfig::default()
            }),
            64,
        );
        assert!(s.iter().all(|x| *x == [0.0, 0.0, 9.81]));
    }

    #[test]
    fn bad_rates_and_durations_are_refused() {
        let p = derive(
            &crate::spec::catalog::get("adxl335").unwrap().unwrap(),
            Convention::Datasheet,
        );
        let mk = |rate_hz, duration_s| {
            Simulator::new(
                Part::new(&p, Instance::Typical),
                Still::new(Orientation::default(), 9.81),
                SimConfig {
                    rate_hz,
                    duration_s,
                    ..SimConfig::default()
                },
            )
            .err()
        };
        assert_eq!(mk(0.0, 1.0), Some(SimError::Rate(0.0)));
        assert!(matches!(mk(f64::NAN, 1.0), Some(SimError::Rate(_))));
        assert_eq!(mk(100.0, -1.0), Some(SimError::Duration(-1.0)));
        // Shorter than one sample period: no sample, so no result to report.
        assert!(matches!(mk(100.0, 0.0), Some(SimError::NoSample { .. })));
        assert!(matches!(mk(100.0, 0.001), Some(SimError::NoSample { .. })));
        assert!(mk(100.0, 0.01).is_none());
    }
}
