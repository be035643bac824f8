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
//! saturation and output. Each stream is consumed in the same order either way, so the
//! samples are the same bits at any thread count.

use std::sync::mpsc::{channel, sync_channel, Receiver, RecvError, Sender, TryRecvError};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::signal::noise::{SlowAxis, FILL_PIECE};
use crate::signal::normals::NormalStream;
use crate::signal::sim::BLOCK;

/// The streams themselves, drawn from in sample order.
pub(crate) struct RandomSource {
    rngs: Box<[NormalStream; 3]>,
    /// The slow noise per axis and its values drawn ahead (`None` when the run has no
    /// slow-noise stage).
    slow: Option<Box<SlowAhead>>,
    /// Normal draws per sample of a low-pass axis (0: the axis takes one draw per sample
    /// into `eps`).
    lp_draws: [usize; 3],
    /// The axes whose white-noise stream this source draws (all, unless [`RandomSource::split`]).
    white: [bool; 3],
}

impl RandomSource {
    pub(crate) fn new(
        rngs: [NormalStream; 3],
        slow: Option<[SlowAxis; 3]>,
        lp_draws: [usize; 3],
    ) -> RandomSource {
        RandomSource {
            rngs: Box::new(rngs),
            slow: slow.map(|axes| {
                Box::new(SlowAhead {
                    axes,
                    values: Default::default(),
                    used: 0,
                })
            }),
            lp_draws,
            white: [true; 3],
        }
    }

    /// Splits the source in two that together draw what it draws, each stream from
    /// exactly one of them: the first draws the slow noise and the white noise of the axes
    /// in `first`, the second the white noise of the others. Each stream is consumed in the
    /// same order as before, so the draws are the same numbers.
    pub(crate) fn split(self, first: [bool; 3]) -> (RandomSource, RandomSource) {
        let second = RandomSource {
            rngs: self.rngs.clone(),
            slow: None,
            lp_draws: self.lp_draws,
            white: [0, 1, 2].map(|i| self.white[i] && !first[i]),
        };
        let first = RandomSource {
            white: [0, 1, 2].map(|i| self.white[i] && first[i]),
            ..self
        };
        (first, second)
    }

    /// The axes whose white-noise stream this source draws.
    pub(crate) fn white_axes(&self) -> [bool; 3] {
        self.white
    }

    /// Whether the source has a slow-noise stage whose every value is zero (no axis has a
    /// slow term): [`RandomSource::draw`] would write zeros into `sx`.
    pub(crate) fn slow_is_zero(&self) -> bool {
        self.slow
            .as_ref()
            .is_some_and(|s| s.used == s.values[0].len() && s.all_zero())
    }

    /// [`RandomSource::draw`] of a source whose slow noise is all zeros
    /// ([`RandomSource::slow_is_zero`]): the white noise, and each slow axis moved on by
    /// `m` samples, without writing its zeros anywhere.
    pub(crate) fn draw_white_only(
        &mut self,
        eps: [&mut [f64]; 3],
        lp: &mut [Vec<f64>; 3],
        m: usize,
    ) {
        debug_assert!(self.slow_is_zero());
        self.draw_white(eps, lp, m);
        if let Some(slow) = self.slow.as_mut() {
            for a in slow.axes.iter_mut() {
                a.skip(m);
            }
        }
    }

    /// What drawing costs per sample on each axis's white-noise stream and on the slow
    /// noise, in instructions (callgrind on x86-64 with AVX2: ≈ 14 per normal drawn and
    /// stored by the four-lane generator, 2026-12-23, against 42 before; ≈ 15 per sample
    /// for an axis's slow-noise interpolation and ≈ 60 per slow-term update, 2026-12-21).
    /// A guide for dividing the work between threads, nothing more.
    pub(crate) fn costs(&self) -> ([f64; 3], f64) {
        let white = [0, 1, 2].map(|i| 14.0 * self.lp_draws[i].max(1) as f64);
        let slow = self.slow.as_ref().map_or(0.0, |s| {
            s.axes
                .iter()
                .filter(|a| a.is_active())
                .map(|a| 15.0 + 60.0 * a.draws_per_sample())
                .sum()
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

    /// The next `m` samples' random inputs: per axis it draws, `m` standard normals into
    /// `eps[i]` (zeros on a low-pass axis, whose `m·d` draws go to `lp[i]`), and, when it
    /// has the slow noise, `m` slow-noise values into `sx[i]`; the other axes' slices are
    /// left as they are. Slices are at least `m` long.
    pub(crate) fn draw(
        &mut self,
        eps: [&mut [f64]; 3],
        sx: [&mut [f64]; 3],
        lp: &mut [Vec<f64>; 3],
        m: usize,
    ) {
        self.draw_white(eps, lp, m);
        if let Some(slow) = self.slow.as_mut() {
            slow.take(sx, m);
        }
    }

    /// The white-noise part of [`RandomSource::draw`].
    fn draw_white(&mut self, eps: [&mut [f64]; 3], lp: &mut [Vec<f64>; 3], m: usize) {
        for (i, (rng, buf)) in self.rngs.iter_mut().zip(eps).enumerate() {
            if !self.white[i] {
                continue;
            }
            match self.lp_draws[i] {
                0 => rng.fill(&mut buf[..m]),
                d => {
                    lp[i].resize(m * d, 0.0);
                    rng.fill(&mut lp[i]);
                    buf[..m].fill(0.0);
                }
            }
        }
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
}

/// Samples per chunk drawn ahead: large enough that handing a chunk over costs little
/// beside drawing it, small enough that the chunks in flight stay in a core's cache
/// (4096 samples of draws and model values are 192 KB; with [`AHEAD_DEPTH`] queued, the
/// one in use and the one being filled, ≈ 1 MB). Against 32 768, this cut the CPU time of
/// a two-thread `simulate` by a fifth (docs/BENCHMARKS.md). A multiple of the consumer's
/// block ([`BLOCK`], 512), so its blocks never span two chunks.
pub(crate) const AHEAD_CHUNK: usize = 4096;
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

/// What a drawing thread computes for each chunk: `(eps, sx, lp, m)` as
/// [`RandomSource::draw`] fills them (the full chain's thread goes on to put the model
/// output in `sx`).
pub(crate) type Producer =
    Box<dyn FnMut([&mut [f64]; 3], [&mut [f64]; 3], &mut [Vec<f64>; 3], usize) + Send>;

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
    /// The axes whose white noise the thread draws.
    white: [bool; 3],
    /// The rest of the white noise, drawn by the consumer in line.
    local: Option<Box<RandomSource>>,
}

impl Ahead {
    /// Starts a thread that runs `produce` over the next `total` samples, a chunk of
    /// [`AHEAD_CHUNK`] at a time, ahead of the consumer; `lp_draws` as
    /// [`RandomSource::lp_draws`], `sx` whether `produce` fills `sx`, `modelled` whether it
    /// puts the model output there (not the slow noise); `local`, when given, draws in line
    /// the white noise of the axes `produce` leaves out.
    pub(crate) fn start(
        total: u64,
        lp_draws: [usize; 3],
        sx: bool,
        modelled: bool,
        local: Option<RandomSource>,
        mut produce: Producer,
    ) -> Ahead {
        let (full_tx, full) = sync_channel::<Chunk>(AHEAD_DEPTH);
        let (empty, empty_rx) = channel::<Chunk>();
        for _ in 0..=AHEAD_DEPTH {
            empty.send(Chunk::default()).expect("receiver alive");
        }
        std::thread::Builder::new()
            .name("accelsim-draws".into())
            .spawn(move || {
                let mut left = total;
                // Ends at the run's end, or when the simulator is gone (its channels closed).
                while left > 0 {
                    let Ok(mut c) = recv_polling(&empty_rx) else {
                        break;
                    };
                    let m = left.min(AHEAD_CHUNK as u64) as usize;
                    for i in 0..3 {
                        c.eps[i].resize(m, 0.0);
                        c.sx[i].resize(if sx { m } else { 0 }, 0.0);
                    }
                    let Chunk { eps, sx, lp, .. } = &mut c;
                    let [e0, e1, e2] = eps;
                    let [s0, s1, s2] = sx;
                    produce([e0, e1, e2], [s0, s1, s2], lp, m);
                    c.len = m;
                    left -= m as u64;
                    if full_tx.send(c).is_err() {
                        break;
                    }
                }
            })
            .expect("the operating system refused a thread for the random draws");
        let white = match &local {
            Some(l) => l.white_axes().map(|x| !x),
            None => [true; 3],
        };
        Ahead {
            full: Mutex::new(full),
            empty,
            cur: Chunk::default(),
            at: 0,
            lp_draws,
            slow: sx,
            modelled,
            zero_slow: false,
            white,
            local: local.map(Box::new),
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
                if self.white[i] {
                    eps[i][done..done + n].copy_from_slice(&self.cur.eps[i][a..b]);
                }
                if self.slow {
                    sx[i][done..done + n].copy_from_slice(&self.cur.sx[i][a..b]);
                }
            }
            self.at = b;
            done += n;
        }
        draw_local(&mut self.local, eps, lp, m);
    }

    /// Sizes `lp` for `m` samples' low-pass draws.
    fn size_lp(&self, lp: &mut [Vec<f64>; 3], m: usize) {
        for (v, d) in lp.iter_mut().zip(self.lp_draws) {
            v.resize(m * d, 0.0);
        }
    }

    /// The low-pass draws of the current chunk's next `n` samples into `lp` from sample
    /// `done` on, on the axes the thread draws (`lp` already sized for the whole take).
    fn copy_lp(&self, lp: &mut [Vec<f64>; 3], done: usize, n: usize) {
        let (a, b) = (self.at, self.at + n);
        for (i, v) in lp.iter_mut().enumerate() {
            let d = self.lp_draws[i];
            if self.white[i] {
                v[done * d..(done + n) * d].copy_from_slice(&self.cur.lp[i][a * d..b * d]);
            }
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
        let [e0, e1, e2] = eps;
        draw_local(&mut self.local, [&mut *e0, &mut *e1, &mut *e2], lp, m);
        ([e0, e1, e2], sx)
    }

    /// Hands the used chunk back to the thread and takes the next one.
    fn next_chunk(&mut self) {
        let next = recv_polling(
            self.full
                .get_mut()
                .expect("never locked, so never poisoned"),
        )
        .expect("the random-draw thread ended before the run did");
        let used = std::mem::replace(&mut self.cur, next);
        // The thread may have finished the run's draws and gone.
        let _ = self.empty.send(used);
        self.at = 0;
    }
}

/// The white noise of the axes a drawing thread leaves out ([`Ahead`]'s `local`), drawn in
/// line into `eps` and `lp` (nothing when the thread draws every axis). A function of the
/// field, not a method, so that `eps` may be the chunk's own memory.
fn draw_local(
    local: &mut Option<Box<RandomSource>>,
    eps: [&mut [f64]; 3],
    lp: &mut [Vec<f64>; 3],
    m: usize,
) {
    if let Some(local) = local.as_mut() {
        local.draw(eps, [&mut [], &mut [], &mut []], lp, m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
