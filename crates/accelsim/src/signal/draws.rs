//! The random inputs of a run, drawn in line or ahead on a thread of their own.
//!
//! Every random number a run uses comes from per-axis streams ([`crate::stream`]) that
//! depend on nothing but the seed, the part number and the axis: the white noise's standard
//! normal draws ε (one per sample, or a low-pass filter's `d` per sample) and the slow noise
//! (bias instability, Gauss–Markov bias, random walk: [`SlowAxis`]). They do not depend on
//! the signal, so they can be drawn ahead of it; so can the true specific force, the
//! temperature and the sensor equation, which depend only on them and the sample's time.
//! [`crate::signal::sim::Simulator::draw_ahead`] starts a thread that computes the first
//! (with [`crate::signal::sim::AheadWork::Noise`]) or both (`Model`) in chunks of 4096
//! samples passed through a queue of three, while the calling thread runs the filters,
//! saturation and output. With `Noise` the calling thread also draws the white noise of
//! some chunks itself (`Share`), to even the two threads' work, and the share follows
//! whichever thread waits for the other during the run: the white noise is drawn
//! in segments of [`WHITE_SEGMENT`] samples, each from a stream of its own
//! ([`segment_key`]), so a chunk's white noise does not depend on who drew the chunks
//! before it. Every other stream is consumed in the same order either way, so the samples
//! are the same bits at any thread count.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::mpsc::{
    channel, sync_channel, Receiver, RecvError, Sender, SyncSender, TryRecvError, TrySendError,
};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::signal::noise::{SlowAxis, FILL_PIECE};
use crate::signal::normals::NormalStream;
use crate::signal::sim::BLOCK;
use crate::stream::{segment_key, WHITE_SEGMENT};

/// The streams themselves, drawn from in sample order.
pub(crate) struct RandomSource {
    white: Box<WhiteStreams>,
    /// The slow noise per axis and its values drawn ahead (`None` when the run has no
    /// slow-noise stage, and in a source that draws only white noise).
    slow: Option<Box<SlowAhead>>,
    /// Normal draws per sample of a low-pass axis (0: the axis takes one draw per sample
    /// into `eps`).
    lp_draws: [usize; 3],
}

/// What the white noise costs to draw, per normal, in ns: the fastest bench's draws of the
/// full chain, 5.7 ns for three axes' normals and the slow terms' (fourth development
/// machine, 2026-12-24). A guide for dividing the work between threads, nothing more.
const WHITE_NS_PER_DRAW: f64 = 1.9;
/// What an axis's slow noise costs per sample, in ns: the fastest bench's
/// `slow_noise_3_axes`, 3.2–3.9 ns for three axes with bias instability and random walk
/// (fourth development machine, 2026-12-24). A guide, as [`WHITE_NS_PER_DRAW`].
const SLOW_NS_PER_SAMPLE: f64 = 1.2;

/// The three axes' white-noise normals: per axis, a [`NormalStream`] for each segment of
/// [`WHITE_SEGMENT`] samples, keyed by [`segment_key`] from the axis's own key. Any
/// segment can be drawn without drawing those before it ([`WhiteStreams::seek`]).
#[derive(Clone)]
struct WhiteStreams {
    keys: [u64; 3],
    rngs: [NormalStream; 3],
    /// The next sample to draw.
    at: u64,
    /// Whether `rngs` stand at sample `at` (false after a seek, until the next draw).
    placed: bool,
}

impl WhiteStreams {
    fn new(keys: [u64; 3]) -> WhiteStreams {
        WhiteStreams {
            keys,
            rngs: keys.map(NormalStream::from_key),
            at: 0,
            placed: true,
        }
    }

    /// Moves on to sample `at`, drawing nothing.
    fn seek(&mut self, at: u64) {
        if at != self.at {
            self.at = at;
            self.placed = false;
        }
    }

    /// Starts the segment of sample `at` on each axis, moved on past its samples before
    /// `at` (`per[i]` draws per sample): nothing to move past where `at` starts a segment,
    /// as every hand-over between threads does.
    fn place(&mut self, per: [usize; 3]) {
        let segment = self.at / WHITE_SEGMENT;
        let into = (self.at % WHITE_SEGMENT) as usize;
        let mut scratch = [0.0; 64];
        for ((rng, key), per) in self.rngs.iter_mut().zip(self.keys).zip(per) {
            *rng = NormalStream::from_key(segment_key(key, segment));
            let mut left = into * per;
            while left > 0 {
                let n = left.min(scratch.len());
                rng.fill(&mut scratch[..n]);
                left -= n;
            }
        }
        self.placed = true;
    }

    /// The next `m` samples' draws: per axis, `m` into `eps[i]`, or on a low-pass axis
    /// (`lp_draws[i]` = d > 0) `m·d` into `lp[i]` and zeros into `eps[i]`.
    fn draw(
        &mut self,
        eps: [&mut [f64]; 3],
        lp: &mut [Vec<f64>; 3],
        lp_draws: [usize; 3],
        m: usize,
    ) {
        let per = lp_draws.map(|d| d.max(1));
        for (i, d) in lp_draws.into_iter().enumerate() {
            if d > 0 {
                lp[i].resize(m * d, 0.0);
            }
        }
        let mut done = 0;
        while done < m {
            if !self.placed || (self.at.is_multiple_of(WHITE_SEGMENT) && self.at > 0) {
                self.place(per);
            }
            let n = (m - done).min((WHITE_SEGMENT - self.at % WHITE_SEGMENT) as usize);
            for (i, rng) in self.rngs.iter_mut().enumerate() {
                match lp_draws[i] {
                    0 => rng.fill(&mut eps[i][done..done + n]),
                    d => rng.fill(&mut lp[i][done * d..(done + n) * d]),
                }
            }
            self.at += n as u64;
            done += n;
        }
        for (i, d) in lp_draws.into_iter().enumerate() {
            if d > 0 {
                eps[i][..m].fill(0.0);
            }
        }
    }
}

impl RandomSource {
    /// The white noise of the streams keyed `white_keys` (per axis,
    /// [`crate::stream::key`] of [`crate::stream::Process::WhiteNoise`]), the slow noise
    /// `slow`, `lp_draws` as [`RandomSource::lp_draws`].
    pub(crate) fn new(
        white_keys: [u64; 3],
        slow: Option<[SlowAxis; 3]>,
        lp_draws: [usize; 3],
    ) -> RandomSource {
        RandomSource {
            white: Box::new(WhiteStreams::new(white_keys)),
            slow: slow.map(|axes| {
                Box::new(SlowAhead {
                    axes,
                    values: Default::default(),
                    used: 0,
                })
            }),
            lp_draws,
        }
    }

    /// A source of the same white noise and no slow noise, at the same sample: for a
    /// thread that draws some of the white noise's segments while another draws the rest.
    pub(crate) fn white_only(&self) -> RandomSource {
        RandomSource {
            white: self.white.clone(),
            slow: None,
            lp_draws: self.lp_draws,
        }
    }

    /// Moves the white noise on to sample `at` without drawing (any sample: segments are
    /// drawn independently).
    pub(crate) fn seek_white(&mut self, at: u64) {
        self.white.seek(at);
    }

    /// The next `m` samples' white noise into `eps` and `lp` as [`RandomSource::draw_white`]
    /// when `white`, else moved past without drawing (another source draws them).
    pub(crate) fn draw_white_or_pass(
        &mut self,
        eps: [&mut [f64]; 3],
        lp: &mut [Vec<f64>; 3],
        m: usize,
        white: bool,
    ) {
        if white {
            self.draw_white(eps, lp, m);
        } else {
            let at = self.white.at + m as u64;
            self.white.seek(at);
        }
    }

    /// Whether the source has a slow-noise stage whose every value is zero (no axis has a
    /// slow term): [`RandomSource::draw`] would write zeros into `sx`.
    pub(crate) fn slow_is_zero(&self) -> bool {
        self.slow
            .as_ref()
            .is_some_and(|s| s.used == s.values[0].len() && s.all_zero())
    }

    /// Moves each slow axis of a source whose slow noise is all zeros
    /// ([`RandomSource::slow_is_zero`]) on by `m` samples, without writing its zeros
    /// anywhere.
    pub(crate) fn skip_zero_slow(&mut self, m: usize) {
        debug_assert!(self.slow.is_none() || self.slow_is_zero());
        if let Some(slow) = self.slow.as_mut() {
            for a in slow.axes.iter_mut() {
                a.skip(m);
            }
        }
    }

    /// What drawing costs per sample, in ns: the white noise of the three axes and the
    /// slow noise ([`WHITE_NS_PER_DRAW`], [`SLOW_NS_PER_SAMPLE`]). A guide for dividing the
    /// work between threads, nothing more.
    pub(crate) fn costs_ns(&self) -> (f64, f64) {
        let white = self
            .lp_draws
            .iter()
            .map(|&d| WHITE_NS_PER_DRAW * d.max(1) as f64)
            .sum();
        let slow = self.slow.as_ref().map_or(0.0, |s| {
            SLOW_NS_PER_SAMPLE * s.axes.iter().filter(|a| a.is_active()).count() as f64
        });
        (white, slow)
    }

    /// [`RandomSource::draw`] of the white noise into `eps`, the slow noise handed out
    /// where it is kept rather than copied: the next `m` values of each axis as slices into
    /// the last fill, where they lie in one, or into a block of zeros when no axis has
    /// slow noise (the values `draw` would write); else written into `fallback` and
    /// its slices returned. The same values as `draw`.
    pub(crate) fn draw_views<'a>(
        &'a mut self,
        eps: [&mut [f64]; 3],
        fallback: [&'a mut [f64]; 3],
        lp: &mut [Vec<f64>; 3],
        m: usize,
    ) -> [&'a [f64]; 3] {
        let [f0, f1, f2] = fallback;
        let (f0, f1, f2) = (&mut f0[..m], &mut f1[..m], &mut f2[..m]);
        self.draw_white(eps, lp, m);
        let Some(slow) = self.slow.as_mut() else {
            // `draw` leaves `sx` as it is without a slow-noise stage.
            return [f0, f1, f2];
        };
        let none_buffered = slow.used == slow.values[0].len();
        if none_buffered && m <= ZEROS.len() && slow.all_zero() {
            // No axis has slow noise: the zeros a fill would write, each axis's position
            // moved on as the fill would move it.
            for a in slow.axes.iter_mut() {
                a.skip(m);
            }
            let z = &ZEROS[..m];
            return [z, z, z];
        }
        if none_buffered {
            slow.refill();
        }
        if m <= slow.values[0].len() - slow.used {
            let (a, b) = (slow.used, slow.used + m);
            slow.used = b;
            let v = &slow.values;
            return [&v[0][a..b], &v[1][a..b], &v[2][a..b]];
        }
        slow.take([&mut *f0, &mut *f1, &mut *f2], m);
        [f0, f1, f2]
    }

    /// Normal draws per sample of each axis's low-pass filter (0: none).
    pub(crate) fn lp_draws(&self) -> [usize; 3] {
        self.lp_draws
    }

    /// The next `m` samples' random inputs: per axis, `m` standard normals into
    /// `eps[i]` (zeros on a low-pass axis, whose `m·d` draws go to `lp[i]`), and, when it
    /// has the slow noise, `m` slow-noise values into `sx[i]` (else `sx` is left as it
    /// is). Slices are at least `m` long.
    pub(crate) fn draw(
        &mut self,
        eps: [&mut [f64]; 3],
        sx: [&mut [f64]; 3],
        lp: &mut [Vec<f64>; 3],
        m: usize,
    ) {
        self.draw_white(eps, lp, m);
        self.draw_slow(sx, m);
    }

    /// The slow-noise part of [`RandomSource::draw`]: `m` values per axis into `sx`, when
    /// the source has the slow noise.
    pub(crate) fn draw_slow(&mut self, sx: [&mut [f64]; 3], m: usize) {
        if let Some(slow) = self.slow.as_mut() {
            slow.take(sx, m);
        }
    }

    /// The white-noise part of [`RandomSource::draw`].
    pub(crate) fn draw_white(&mut self, eps: [&mut [f64]; 3], lp: &mut [Vec<f64>; 3], m: usize) {
        self.white.draw(eps, lp, self.lp_draws, m);
    }
}

/// Zeros handed out as the slow noise of a run without any, by [`RandomSource::draw_views`]
/// and, for a drawing thread that leaves them out, [`zeros`]: one engine block's worth.
static ZEROS: [f64; BLOCK] = [0.0; BLOCK];

/// `m` ≤ [`BLOCK`] zeros: the slow noise of an engine block without any.
pub(crate) fn zeros(m: usize) -> &'static [f64] {
    &ZEROS[..m]
}

/// Slow-noise values made per call of [`SlowAxis::fill_three`]: the fill's own piece
/// ([`FILL_PIECE`], 4096), so that its per-piece work (each term's updates in the piece,
/// the piece's bookkeeping) is spread over a whole piece rather than one block's
/// [`BLOCK`].
const SLOW_AHEAD: usize = FILL_PIECE;

/// The slow noise of three axes, filled [`SLOW_AHEAD`] samples at a time and handed out
/// in order. Its values do not depend on how they are divided into fills (the noise
/// module's tests), so the samples are the same bits as filling each block alone.
struct SlowAhead {
    axes: [SlowAxis; 3],
    /// The last fill's values per axis, of which the first `used` are handed out.
    values: [Vec<f64>; 3],
    used: usize,
}

impl SlowAhead {
    /// Whether no axis has a slow term, so that every value is zero: the one test behind
    /// [`RandomSource::slow_is_zero`] and [`RandomSource::draw_views`]'s block of zeros.
    fn all_zero(&self) -> bool {
        self.axes.iter().all(|a| !a.is_active())
    }

    /// The next [`SLOW_AHEAD`] values of each axis into `values`, none handed out.
    fn refill(&mut self) {
        let [v0, v1, v2] = &mut self.values;
        for v in [&mut *v0, &mut *v1, &mut *v2] {
            v.resize(SLOW_AHEAD, 0.0);
        }
        SlowAxis::fill_three(&mut self.axes, [v0, v1, v2]);
        self.used = 0;
    }

    /// The next `m` values of each axis into `sx[i][..m]`.
    fn take(&mut self, mut sx: [&mut [f64]; 3], m: usize) {
        let mut done = 0;
        while done < m {
            let [s0, s1, s2] = &mut sx;
            if self.used == self.values[0].len() && m - done >= SLOW_AHEAD {
                // As many as a fill makes, or more: straight into place.
                let outs = [&mut s0[done..m], &mut s1[done..m], &mut s2[done..m]];
                SlowAxis::fill_three(&mut self.axes, outs);
                return;
            }
            if self.used == self.values[0].len() {
                self.refill();
            }
            let n = (m - done).min(self.values[0].len() - self.used);
            for (out, v) in [s0, s1, s2].into_iter().zip(&self.values) {
                out[done..done + n].copy_from_slice(&v[self.used..self.used + n]);
            }
            self.used += n;
            done += n;
        }
    }
}

/// One chunk of inputs computed ahead: `len` samples.
#[derive(Default)]
struct Chunk {
    eps: [Vec<f64>; 3],
    sx: [Vec<f64>; 3],
    lp: [Vec<f64>; 3],
    len: usize,
    /// Whether the thread drew the chunk's white noise (else it is the consumer's to draw,
    /// [`Share`]; a chunk that carries nothing else then has no buffers: a marker).
    white: bool,
}

/// Samples per chunk drawn ahead: large enough that handing a chunk over costs little
/// beside drawing it, small enough that the chunks in flight stay in a core's cache
/// (4096 samples of draws and model values are 192 KB; with [`AHEAD_DEPTH`] queued, the
/// one in use and the one being filled, ≈ 1 MB). Against 32 768, this cut the CPU time of
/// a two-thread `simulate` by a fifth (docs/BENCHMARKS.md). A multiple of the consumer's
/// block ([`BLOCK`], 512), so its blocks never span two chunks.
pub(crate) const AHEAD_CHUNK: usize = 4096;
// Every chunk starts a white-noise segment, so a thread that takes over a chunk's white
// noise starts its segment's stream afresh, with no draws to move past.
const _: () = assert!((AHEAD_CHUNK as u64).is_multiple_of(WHITE_SEGMENT));
/// Chunks queued ahead of the consumer.
const AHEAD_DEPTH: usize = 3;
/// How long either end of a queue waits for the other by polling before it blocks
/// ([`recv_polling`]). A chunk takes each side 10–40 µs, so a wait in a balanced run ends
/// within this; a thread that blocks instead goes to sleep, and on a virtual machine its
/// wake-up (a system call by the other side, an interrupt between the virtual CPUs) took
/// ≈ 11 % of the two threads' CPU time (docs/BENCHMARKS.md).
const POLL_BEFORE_BLOCKING: Duration = Duration::from_micros(100);

/// `rx.recv()`, polled for up to 100 µs before it blocks: the same values in the same
/// order. Between polls the thread yields its core ([`std::thread::yield_now`]), so a
/// waiting thread leaves the core to any other that can run (a writer thread, the kernel's
/// copy into the page cache) rather than spinning on it. It still goes on at once when
/// the value comes, without the system call by the sender and the interrupt between cores
/// that waking a sleeping thread takes. For hand-overs of work that takes each side tens
/// of microseconds, such as a simulation's chunks between threads.
pub fn recv_polling<T>(rx: &Receiver<T>) -> Result<T, RecvError> {
    let start = Instant::now();
    loop {
        match rx.try_recv() {
            Ok(v) => return Ok(v),
            Err(TryRecvError::Disconnected) => return Err(RecvError),
            Err(TryRecvError::Empty) => std::thread::yield_now(),
        }
        if start.elapsed() > POLL_BEFORE_BLOCKING {
            return rx.recv();
        }
    }
}

/// The random inputs of a run: drawn in line, or ahead on a thread of their own.
pub(crate) enum Randoms {
    /// Drawn by the caller, as needed.
    Inline(RandomSource),
    /// Computed ahead by another thread.
    Ahead(Box<Ahead>),
    /// Moved out for a moment ([`crate::signal::sim::Simulator::draw_ahead`]).
    Taken,
}

/// What a drawing thread computes for each chunk: `(eps, sx, lp, m, white)` as
/// [`RandomSource::draw`] fills them (the full chain's thread goes on to put the model
/// output in `sx`). With `white` false the chunk's white noise is the consumer's to draw
/// ([`Share`]): the producer moves its white noise on by `m` samples and fills only `sx`
/// (nothing, and `eps` and `sx` are empty, when the chunks carry no `sx`).
pub(crate) type Producer =
    Box<dyn FnMut([&mut [f64]; 3], [&mut [f64]; 3], &mut [Vec<f64>; 3], usize, bool) + Send>;

/// The steps of the consumer's part of the white noise ([`Share`]): it draws the white
/// noise of k chunks in every 32, k = 0 … 32.
pub(crate) const SHARE_STEPS: u32 = 32;

/// The consumer's part of the white noise when a drawing thread runs: it draws the white
/// noise of k chunks in every [`SHARE_STEPS`] ([`Share::is_consumers`]) itself, from
/// `source`, a [`RandomSource::white_only`] of the run's. The thread reads k as it begins
/// each chunk and marks the chunk with its choice. With `adapt`, k follows the run: both
/// threads add up the time they wait for the other (the consumer for a chunk, the thread
/// for a free buffer or room in the queue), and after every [`SHARE_WINDOW`] chunks the
/// consumer moves k one step towards itself if it waited the longer (the thread is the
/// slower), one step away if the thread did. The white noise's segments are drawn
/// independently ([`crate::stream::segment_key`]), so who draws which — and so k, and when
/// it moves — changes no bit.
pub(crate) struct Share {
    /// k, shared with the thread.
    pub(crate) steps: ShareSteps,
    /// The consumer's source of white noise.
    pub(crate) source: RandomSource,
}

impl Share {
    /// Whether chunk `c`'s white noise is the consumer's when it draws that of `k` chunks
    /// in every [`SHARE_STEPS`], spread evenly (c mod 32 = r where ⌊(r+1)·k/32⌋ > ⌊r·k/32⌋).
    fn is_consumers(k: u32, c: u64) -> bool {
        let r = (c % u64::from(SHARE_STEPS)) as u32;
        (r + 1) * k / SHARE_STEPS > r * k / SHARE_STEPS
    }
}

/// Chunks between two moves of an adapting [`Share`]'s k: enough that each side's waits
/// over them are a fair measure of which side is the slower (the queue holds
/// [`AHEAD_DEPTH`]), few enough that k finds the balance within the first few hundred
/// of a long run's chunks.
const SHARE_WINDOW: u64 = 8;

/// Which thread waits ([`ShareSteps::waited`]).
#[derive(Clone, Copy)]
enum Side {
    /// The drawing thread, for a free buffer or room in the queue.
    Thread = 0,
    /// The consumer, for a chunk.
    Consumer = 1,
}

/// A [`Share`]'s k, as both threads see it, whether it moves, and the threads' waits since
/// it last moved.
#[derive(Clone)]
pub(crate) struct ShareSteps {
    /// k now (0 … [`SHARE_STEPS`]).
    steps: Arc<AtomicU32>,
    /// Whether k follows the two threads' waits.
    adapt: bool,
    /// ns each [`Side`] waited for the other since k last moved.
    waited: Arc<[AtomicU64; 2]>,
}

impl ShareSteps {
    /// k = `k` (at most [`SHARE_STEPS`]) to begin with; moving with the waits when `adapt`.
    pub(crate) fn new(k: u32, adapt: bool) -> ShareSteps {
        ShareSteps {
            steps: Arc::new(AtomicU32::new(k.min(SHARE_STEPS))),
            adapt,
            waited: Arc::new([AtomicU64::new(0), AtomicU64::new(0)]),
        }
    }

    /// One step more for the consumer (`up`) or less, within 0 … [`SHARE_STEPS`], when k
    /// adapts.
    fn step(&self, up: bool) {
        if self.adapt {
            let _ = self
                .steps
                .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |k| {
                    if up {
                        (k < SHARE_STEPS).then_some(k + 1)
                    } else {
                        k.checked_sub(1)
                    }
                });
        }
    }

    /// Adds a wait of `side` for the other.
    fn note(&self, side: Side, waited: Duration) {
        if self.adapt {
            let ns = u64::try_from(waited.as_nanos()).unwrap_or(u64::MAX);
            self.waited[side as usize].fetch_add(ns, Ordering::Relaxed);
        }
    }

    /// Gives the side that waited the less since the last move (the slower side) one step
    /// less of the white noise (k down for the consumer, up for the thread), and starts
    /// the count afresh.
    fn rebalance(&self) {
        if self.adapt {
            let thread = self.waited[Side::Thread as usize].swap(0, Ordering::Relaxed);
            let consumer = self.waited[Side::Consumer as usize].swap(0, Ordering::Relaxed);
            if thread != consumer {
                self.step(consumer > thread);
            }
        }
    }

    /// Whether chunk `c`'s white noise is the consumer's, by k now.
    fn consumers(&self, c: u64) -> bool {
        Share::is_consumers(self.steps.load(Ordering::Relaxed), c)
    }
}

/// `tx.send(v)`, noting in `share` how long the thread waited when the queue was full.
fn send_noting<T>(tx: &SyncSender<T>, v: T, share: Option<&ShareSteps>) -> Result<(), ()> {
    match tx.try_send(v) {
        Ok(()) => Ok(()),
        Err(TrySendError::Full(v)) => {
            let t = Instant::now();
            let sent = tx.send(v).map_err(|_| ());
            if let Some(s) = share {
                s.note(Side::Thread, t.elapsed());
            }
            sent
        }
        Err(TrySendError::Disconnected(_)) => Err(()),
    }
}

/// `recv_polling(rx)`, noting in `share` how long `side` waited when nothing was there yet.
fn recv_noting<T>(
    rx: &Receiver<T>,
    share: Option<&ShareSteps>,
    side: Side,
) -> Result<T, RecvError> {
    match rx.try_recv() {
        Ok(v) => Ok(v),
        Err(TryRecvError::Disconnected) => Err(RecvError),
        Err(TryRecvError::Empty) => {
            let t = Instant::now();
            let got = recv_polling(rx);
            if let Some(s) = share {
                s.note(side, t.elapsed());
            }
            got
        }
    }
}

/// The consumer's end of a drawing thread.
pub(crate) struct Ahead {
    /// In a mutex only so that a simulator stays `Sync` (a Python object must be); it is
    /// reached through `&mut self` (`get_mut`), never locked.
    full: Mutex<Receiver<Chunk>>,
    empty: Sender<Chunk>,
    cur: Chunk,
    at: usize,
    lp_draws: [usize; 3],
    slow: bool,
    modelled: bool,
    /// The slow noise is zero throughout and the thread leaves it out
    /// ([`Ahead::with_zero_slow`]).
    zero_slow: bool,
    /// The index of the next chunk to take.
    next: u64,
    /// The consumer's part of the white noise (`None`: the thread draws it all).
    share: Option<Box<Share>>,
    /// The consumer's own buffer for the chunks whose white noise is its own and that
    /// carry nothing else (the thread sends a marker for those), while `cur` is not one of
    /// them.
    spare: Chunk,
}

impl Ahead {
    /// Starts a thread that runs `produce` over the next `total` samples, a chunk of
    /// [`AHEAD_CHUNK`] at a time, ahead of the consumer; `lp_draws` as
    /// [`RandomSource::lp_draws`], `sx` whether `produce` fills `sx`, `modelled` whether it
    /// puts the model output there (not the slow noise); `share`, when given, the white
    /// noise of the chunks the consumer draws itself (then `produce` is called for those
    /// with `white` false, and, when the chunks carry no `sx`, a marker without buffers is
    /// sent in their place).
    pub(crate) fn start(
        total: u64,
        lp_draws: [usize; 3],
        sx: bool,
        modelled: bool,
        share: Option<Share>,
        mut produce: Producer,
    ) -> Ahead {
        let steps = share.as_ref().map(|s| s.steps.clone());
        let (full_tx, full) = sync_channel::<Chunk>(AHEAD_DEPTH);
        let (empty, empty_rx) = channel::<Chunk>();
        for _ in 0..=AHEAD_DEPTH {
            empty.send(Chunk::default()).expect("receiver alive");
        }
        std::thread::Builder::new()
            .name("accelsim-draws".into())
            .spawn(move || {
                let mut left = total;
                let mut lp_none: [Vec<f64>; 3] = Default::default();
                // Ends at the run's end, or when the simulator is gone (its channels closed).
                for c in 0.. {
                    if left == 0 {
                        break;
                    }
                    let m = left.min(AHEAD_CHUNK as u64) as usize;
                    left -= m as u64;
                    let white = !steps.as_ref().is_some_and(|s| s.consumers(c));
                    if !white && !sx {
                        // Nothing of this chunk for the consumer: only move on, and say so.
                        produce(
                            [&mut [], &mut [], &mut []],
                            [&mut [], &mut [], &mut []],
                            &mut lp_none,
                            m,
                            false,
                        );
                        let marker = Chunk {
                            len: m,
                            ..Chunk::default()
                        };
                        if send_noting(&full_tx, marker, steps.as_ref()).is_err() {
                            break;
                        }
                        continue;
                    }
                    let Ok(mut chunk) = recv_noting(&empty_rx, steps.as_ref(), Side::Thread) else {
                        break;
                    };
                    for i in 0..3 {
                        chunk.eps[i].resize(if white { m } else { 0 }, 0.0);
                        chunk.sx[i].resize(if sx { m } else { 0 }, 0.0);
                    }
                    let Chunk { eps, sx, lp, .. } = &mut chunk;
                    let [e0, e1, e2] = eps;
                    let [s0, s1, s2] = sx;
                    produce([e0, e1, e2], [s0, s1, s2], lp, m, white);
                    (chunk.len, chunk.white) = (m, white);
                    if send_noting(&full_tx, chunk, steps.as_ref()).is_err() {
                        break;
                    }
                }
            })
            .expect("the operating system refused a thread for the random draws");
        Ahead {
            full: Mutex::new(full),
            empty,
            cur: Chunk::default(),
            at: 0,
            lp_draws,
            slow: sx,
            modelled,
            zero_slow: false,
            next: 0,
            share: share.map(Box::new),
            spare: Chunk::default(),
        }
    }

    /// Marks a thread started without `sx` for a run whose slow noise is zero throughout
    /// ([`RandomSource::slow_is_zero`]): the consumer takes [`zeros`] as its slow noise
    /// ([`Ahead::zero_slow`]) instead of a chunk of zeros written and read across threads.
    pub(crate) fn with_zero_slow(mut self) -> Ahead {
        debug_assert!(!self.slow && !self.modelled);
        self.zero_slow = true;
        self
    }

    /// Whether the slow noise is zero throughout and not in the chunks
    /// ([`Ahead::with_zero_slow`]).
    pub(crate) fn zero_slow(&self) -> bool {
        self.zero_slow
    }
}

impl Ahead {
    /// The consumer's k now ([`Share`]), when it has a share.
    #[cfg(test)]
    pub(crate) fn share_steps(&self) -> Option<Arc<AtomicU32>> {
        self.share.as_ref().map(|s| Arc::clone(&s.steps.steps))
    }

    /// Whether the thread computes the model output (else only the noise).
    pub(crate) fn modelled(&self) -> bool {
        self.modelled
    }

    /// The next `m` samples of what the thread computed, into the caller's slices.
    pub(crate) fn take(
        &mut self,
        eps: [&mut [f64]; 3],
        sx: [&mut [f64]; 3],
        lp: &mut [Vec<f64>; 3],
        m: usize,
    ) {
        self.size_lp(lp, m);
        let mut done = 0;
        while done < m {
            if self.at == self.cur.len {
                self.next_chunk();
            }
            let n = (m - done).min(self.cur.len - self.at);
            let (a, b) = (self.at, self.at + n);
            self.copy_lp(lp, done, n);
            for i in 0..3 {
                eps[i][done..done + n].copy_from_slice(&self.cur.eps[i][a..b]);
                if self.slow {
                    sx[i][done..done + n].copy_from_slice(&self.cur.sx[i][a..b]);
                }
            }
            self.at = b;
            done += n;
        }
    }

    /// Sizes `lp` for `m` samples' low-pass draws.
    fn size_lp(&self, lp: &mut [Vec<f64>; 3], m: usize) {
        for (v, d) in lp.iter_mut().zip(self.lp_draws) {
            v.resize(m * d, 0.0);
        }
    }

    /// The low-pass draws of the current chunk's next `n` samples into `lp` from sample
    /// `done` on (`lp` already sized for the whole take).
    fn copy_lp(&self, lp: &mut [Vec<f64>; 3], done: usize, n: usize) {
        let (a, b) = (self.at, self.at + n);
        for (i, v) in lp.iter_mut().enumerate() {
            let d = self.lp_draws[i];
            v[done * d..(done + n) * d].copy_from_slice(&self.cur.lp[i][a * d..b * d]);
        }
    }

    /// The next `m` samples of what the thread computed, as views: of the chunk itself
    /// when the `m` samples lie in one chunk (no copy: the caller works on them in place,
    /// and they are not read again), else of `fallback`, into which they are copied. The
    /// low-pass draws are copied into `lp` either way. `m` ≤ the fallback slices' length.
    pub(crate) fn take_views<'a>(
        &'a mut self,
        fallback: ([&'a mut [f64]; 3], [&'a mut [f64]; 3]),
        lp: &mut [Vec<f64>; 3],
        m: usize,
    ) -> ([&'a mut [f64]; 3], [&'a mut [f64]; 3]) {
        if self.at == self.cur.len {
            self.next_chunk();
        }
        if m > self.cur.len - self.at {
            let ([e0, e1, e2], [s0, s1, s2]) = fallback;
            let (e0, e1, e2) = (&mut e0[..m], &mut e1[..m], &mut e2[..m]);
            let (s0, s1, s2) = (&mut s0[..m], &mut s1[..m], &mut s2[..m]);
            self.take(
                [&mut *e0, &mut *e1, &mut *e2],
                [&mut *s0, &mut *s1, &mut *s2],
                lp,
                m,
            );
            return ([e0, e1, e2], [s0, s1, s2]);
        }
        self.size_lp(lp, m);
        self.copy_lp(lp, 0, m);
        let (a, b) = (self.at, self.at + m);
        self.at = b;
        let Chunk { eps, sx, .. } = &mut self.cur;
        let [e0, e1, e2] = eps;
        let eps = [&mut e0[a..b], &mut e1[a..b], &mut e2[a..b]];
        let sx = if self.slow {
            let [s0, s1, s2] = sx;
            [&mut s0[a..b], &mut s1[a..b], &mut s2[a..b]]
        } else {
            let [s0, s1, s2] = fallback.1;
            [&mut s0[..m], &mut s1[..m], &mut s2[..m]]
        };
        (eps, sx)
    }

    /// Whether `chunk` is the consumer's own buffer (or the thread's marker for one): its
    /// white noise is the consumer's and it carries nothing else.
    fn own_buffer(&self, chunk: &Chunk) -> bool {
        !self.slow && !chunk.white
    }

    /// Hands the used chunk back to the thread (or keeps it, when it was the consumer's
    /// own) and takes the next one from the thread; for the thread's marker of a chunk
    /// whose white noise is the consumer's and that carries nothing else, the consumer's
    /// own buffer in its place. The consumer then draws the white noise of a chunk the
    /// thread left it.
    fn next_chunk(&mut self) {
        let c = self.next;
        self.next += 1;
        let full = self
            .full
            .get_mut()
            .expect("never locked, so never poisoned");
        let steps = self.share.as_ref().map(|s| &s.steps);
        let mut next = recv_noting(full, steps, Side::Consumer)
            .expect("the random-draw thread ended before the run did");
        if (c + 1).is_multiple_of(SHARE_WINDOW) {
            if let Some(s) = steps {
                s.rebalance();
            }
        }
        if self.own_buffer(&next) {
            let m = next.len;
            next = std::mem::take(&mut self.spare);
            (next.len, next.white) = (m, false);
        }
        if !next.white {
            let share = self.share.as_mut().expect("a share");
            let m = next.len;
            share.source.seek_white(c * AHEAD_CHUNK as u64);
            let Chunk { eps, lp, .. } = &mut next;
            for e in eps.iter_mut() {
                e.resize(m, 0.0);
            }
            let [e0, e1, e2] = eps;
            share.source.draw_white([e0, e1, e2], lp, m);
        }
        let used = std::mem::replace(&mut self.cur, next);
        if c > 0 && self.own_buffer(&used) {
            self.spare = used;
        } else {
            // The thread may have finished the run's draws and gone.
            let _ = self.empty.send(used);
        }
        self.at = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `m` samples of white noise from `src`, per axis (low-pass axes' draws in `lp`).
    fn white(src: &mut RandomSource, m: usize) -> ([Vec<f64>; 3], [Vec<f64>; 3]) {
        let mut eps: [Vec<f64>; 3] = Default::default();
        let mut lp: [Vec<f64>; 3] = Default::default();
        for e in eps.iter_mut() {
            e.resize(m, f64::NAN);
        }
        let [e0, e1, e2] = &mut eps;
        src.draw_white([e0, e1, e2], &mut lp, m);
        (eps, lp)
    }

    #[test]
    fn white_noise_is_drawn_segment_by_segment_from_the_segments_own_streams() {
        let keys = [11, 22, 33];
        let seg = WHITE_SEGMENT as usize;
        // Axis 1 low-pass with 3 draws per sample.
        let lp_draws = [0, 3, 0];
        let mut whole = RandomSource::new(keys, None, lp_draws);
        let (eps, lp) = white(&mut whole, 3 * seg + 400);
        // Segment k of axis i is the stream of segment_key(key_i, k) from its start.
        for k in 0..4 {
            let n = (3 * seg + 400 - k * seg).min(seg);
            let mut want = vec![0.0; n];
            NormalStream::from_key(segment_key(keys[0], k as u64)).fill(&mut want);
            assert_eq!(
                eps[0][k * seg..k * seg + n],
                want[..],
                "axis 0, segment {k}"
            );
            let mut want = vec![0.0; 3 * n];
            NormalStream::from_key(segment_key(keys[1], k as u64)).fill(&mut want);
            assert_eq!(
                lp[1][3 * k * seg..3 * (k * seg + n)],
                want[..],
                "axis 1, segment {k}"
            );
            assert!(eps[1][k * seg..k * seg + n].iter().all(|&e| e == 0.0));
        }
        // The first segment is the axis's stream as it was before segments.
        let mut first = vec![0.0; seg];
        NormalStream::from_key(keys[2]).fill(&mut first);
        assert_eq!(eps[2][..seg], first[..]);
        // Drawn in pieces, with seeks over parts drawn by another source (into a segment's
        // middle too), each sample is the same bits.
        let mut a = RandomSource::new(keys, None, lp_draws);
        let mut b = a.white_only();
        let mut got: Vec<f64> = Vec::new();
        let mut at = 0;
        for (k, m) in [5usize, 4000, 91, 300, 7000, 799].into_iter().enumerate() {
            let src = if k % 2 == 0 { &mut a } else { &mut b };
            src.seek_white(at as u64);
            let (e, l) = white(src, m);
            assert_eq!(e[0][..], eps[0][at..at + m], "piece {k}, axis 0");
            assert_eq!(l[1][..], lp[1][3 * at..3 * (at + m)], "piece {k}, axis 1");
            got.extend_from_slice(&e[2]);
            at += m;
        }
        assert_eq!(got[..], eps[2][..at]);
    }

    #[test]
    fn the_consumers_chunks_are_spread_evenly() {
        let n = u64::from(SHARE_STEPS);
        for k in 0..=SHARE_STEPS {
            let mine: Vec<u64> = (0..n).filter(|&c| Share::is_consumers(k, c)).collect();
            assert_eq!(mine.len(), k as usize, "{k} of {n}");
            // Spread: no two gaps between the consumer's chunks differ by more than one.
            if k >= 2 {
                let gaps: Vec<u64> = mine.windows(2).map(|w| w[1] - w[0]).collect();
                let (lo, hi) = (gaps.iter().min().unwrap(), gaps.iter().max().unwrap());
                assert!(hi - lo <= 1, "{k}: {mine:?}");
            }
            // And the same in every 32.
            assert!((0..8 * n).all(|c| Share::is_consumers(k, c) == Share::is_consumers(k, c % n)));
        }
    }

    #[test]
    fn a_share_steps_within_its_bounds_and_only_when_it_adapts() {
        let steps = ShareSteps::new;
        let at = |s: &ShareSteps| s.steps.load(Ordering::Relaxed);
        let s = steps(SHARE_STEPS - 1, true);
        s.step(true);
        assert_eq!(at(&s), SHARE_STEPS);
        s.step(true);
        assert_eq!(at(&s), SHARE_STEPS, "no more than all");
        let s = steps(1, true);
        s.step(false);
        s.step(false);
        assert_eq!(at(&s), 0, "no fewer than none");
        assert_eq!(at(&steps(SHARE_STEPS + 5, true)), SHARE_STEPS);
        // Towards the side that waited the less; no move when they waited alike.
        let ms = Duration::from_millis;
        let s = steps(10, true);
        s.note(Side::Consumer, ms(3));
        s.note(Side::Thread, ms(1));
        s.rebalance();
        assert_eq!(at(&s), 11, "the consumer waited the longer: it takes more");
        s.note(Side::Thread, ms(2));
        s.rebalance();
        assert_eq!(at(&s), 10, "the count starts afresh after each move");
        s.rebalance();
        assert_eq!(at(&s), 10, "no waits, no move");
        let s = steps(7, false);
        s.note(Side::Consumer, ms(3));
        s.rebalance();
        s.step(true);
        s.step(false);
        s.step(false);
        assert_eq!(at(&s), 7, "fixed");
    }

    #[test]
    fn recv_polling_gives_every_value_in_order_then_the_end() {
        // A sender that pauses now and then for longer than the polling lasts (so some
        // receives block) and mostly not at all (so most are found by polling).
        let (tx, rx) = sync_channel::<u32>(2);
        let sender = std::thread::spawn(move || {
            for k in 0..2000u32 {
                if k % 250 == 0 {
                    std::thread::sleep(POLL_BEFORE_BLOCKING * 3);
                }
                tx.send(k).expect("receiver alive");
            }
        });
        let got: Vec<u32> = std::iter::from_fn(|| recv_polling(&rx).ok()).collect();
        sender.join().expect("sender finished");
        assert_eq!(got, (0..2000).collect::<Vec<_>>());
        assert!(recv_polling(&rx).is_err(), "the sender is gone");
    }
}
