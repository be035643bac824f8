//! Decimal text of the CSV writer, written with integer arithmetic straight into a byte
//! buffer, byte for byte the text the writer printed through `ryu` and
//! [`super::output::push_fixed`] before.
//!
//! * [`Clock`]: the time column t_i = i / f_s. When 1/f_s = m / 10^k exactly (integers m,
//!   k ≤ 9; f_s = 5^j·2^e with j, e ≤ 9, e.g. 100 Hz, 1 kHz, 1600 Hz, 3200 Hz, 0.5 Hz), the
//!   exact time is the decimal N·10^−k with N = i·m. The double `i as f64 / f_s` is that
//!   real rounded once (IEEE 754 division is correctly rounded), so the decimal parses back
//!   to it; for N < 2^50 the double's spacing ulp(t) ≤ t·2^−52 < 10^−k/4, while any other
//!   decimal with no more significant digits than N·10^−k lies ≥ 10^−k from it, so that
//!   decimal is the unique shortest round-trip form, the digits Ryū prints (Adams 2018,
//!   "Ryū: fast float-to-string conversion", PLDI). Ryū's layout for 10^−5 ≤ t < 10^16 is
//!   `I.0` for an integer and `I.F` (F without trailing zeros, I = `0` below 1) otherwise;
//!   t = 0 is `0.0`. Other rates, t < 10^−5 and N ≥ 2^50 go through `ryu`.
//! * [`fixed`]: `digits` decimals of r = round(x·10^digits), half away from zero, through
//!   a function specialised for each digit count (constant divisors).

/// Longest text of one `f64` from `ryu` (`-1.2345678901234567e-308`): 24 bytes. The
/// fixed-decimal form of [`fixed`] is at most 18 (sign, 16 digits, point).
pub(crate) const NUMBER_MAX: usize = 24;

/// Below this N (= i·m) the time column is written with integer arithmetic: 2^50.
const EXACT_LIMIT: u64 = 1 << 50;

/// How the time column t_i = i / f_s is written: its exact decimal when f_s qualifies
/// (module documentation), else through `ryu`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct TimeStep {
    /// Fraction digits k of the exact decimal, 0 … 9.
    k: u32,
    /// 10^k.
    pow: u64,
    /// 1/f_s = m·10^−k.
    pub(crate) m: u64,
}

impl TimeStep {
    /// The exact decimal step of `rate_hz` (Hz), when 1/rate = m·10^−k for integers
    /// m < 2^50, 0 ≤ k ≤ 9; `None` for any other rate (e.g. 3 Hz, 1000.5 Hz, 48 kHz).
    pub(crate) fn new(rate_hz: f64) -> Option<TimeStep> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return None;
        }
        // rate = mant·2^exp with mant odd.
        let bits = rate_hz.to_bits();
        let raw_exp = ((bits >> 52) & 0x7ff) as i32;
        let frac = bits & ((1 << 52) - 1);
        let (mut mant, mut exp) = if raw_exp == 0 {
            (frac, -1074)
        } else {
            (frac | 1 << 52, raw_exp - 1075)
        };
        let tz = mant.trailing_zeros();
        mant >>= tz;
        exp += tz as i32;
        // m·mant·2^exp = 2^k·5^k needs mant = 5^j, k ≥ j, k ≥ exp: m = 2^(k−exp)·5^(k−j).
        let j = (0..=9u32).find(|&j| 5u64.pow(j) == mant)?;
        let k = j.max(exp.max(0) as u32);
        if k > 9 || k as i32 - exp > 50 {
            return None;
        }
        let m = (1u64 << (k as i32 - exp)).checked_mul(5u64.pow(k - j))?;
        (m < EXACT_LIMIT).then_some(TimeStep {
            k,
            pow: 10u64.pow(k),
            m,
        })
    }

    /// The clock for rows `first .. first + rows`, when every one of them has N < 2^50.
    pub(crate) fn clock(self, first: u64, rows: usize) -> Option<Clock> {
        let last = first.checked_add(rows.saturating_sub(1) as u64)?;
        if last.checked_mul(self.m)? >= EXACT_LIMIT {
            return None;
        }
        let n = first * self.m;
        Some(Clock {
            step: self,
            int: n / self.pow,
            frac: n % self.pow,
            step_int: self.m / self.pow,
            step_frac: self.m % self.pow,
            small: if self.k > 5 { 10u64.pow(self.k - 5) } else { 0 },
        })
    }
}

/// The time of consecutive rows as integer part and k-digit fraction of N·10^−k.
#[derive(Debug, Clone)]
pub(crate) struct Clock {
    step: TimeStep,
    int: u64,
    frac: u64,
    step_int: u64,
    step_frac: u64,
    /// 10^(k−5): a fraction below it (integer part 0) is t < 10^−5, which Ryū writes in
    /// exponent form.
    small: u64,
}

impl Clock {
    /// Writes the time of row `i` (the row after the last one written, or the clock's
    /// first) at `buf[at..]` (room for [`NUMBER_MAX`] bytes), steps to the next row, and
    /// returns the end. `rate_hz` is the rate the step was made from, for the rows
    /// written through `ryu`.
    #[inline(always)]
    pub(crate) fn put(
        &mut self,
        buf: &mut [u8],
        at: usize,
        i: u64,
        rate_hz: f64,
        ryu: &mut ryu::Buffer,
    ) -> usize {
        let (int, frac) = (self.int, self.frac);
        self.int += self.step_int;
        self.frac += self.step_frac;
        if self.frac >= self.step.pow {
            self.frac -= self.step.pow;
            self.int += 1;
        }
        if int == 0 && frac != 0 && frac < self.small {
            return put_bytes(buf, at, ryu.format(i as f64 / rate_hz).as_bytes());
        }
        let mut at = put_uint(buf, at, int);
        buf[at] = b'.';
        at += 1;
        if frac == 0 {
            buf[at] = b'0';
            return at + 1;
        }
        let mut end = put_padded(buf, at, frac, self.step.k as usize);
        while buf[end - 1] == b'0' {
            end -= 1;
        }
        end
    }
}

/// Writes `x` in shortest round-trip form at `buf[at..]` (room for [`NUMBER_MAX`] bytes),
/// the text of `ryu`, and returns the end. Finite |x| < 10^15 through `zmij` (Schubfach
/// with the yy/xjb digit generation, also the shortest and closest digits, in Ryū's layout
/// wherever the decimal exponent is negative or small; the two agree byte for byte there,
/// checked by the tests below), anything else (±∞, NaN, |x| ≥ 10^15, whose exponent form
/// zmij writes `1e+15`) through `ryu`. (`_pow10` unused: the signature of [`fixed_d`].)
#[inline(always)]
pub(crate) fn shortest(
    buf: &mut [u8],
    at: usize,
    x: f64,
    _pow10: f64,
    ryu: &mut ryu::Buffer,
) -> usize {
    if x.abs() < 1e15 {
        put_bytes(buf, at, zmij::Buffer::new().format_finite(x).as_bytes())
    } else {
        put_bytes(buf, at, ryu.format(x).as_bytes())
    }
}

/// Copies `text` to `buf[at..]`; returns the end.
#[inline]
pub(crate) fn put_bytes(buf: &mut [u8], at: usize, text: &[u8]) -> usize {
    buf[at..at + text.len()].copy_from_slice(text);
    at + text.len()
}

/// Writes `v` (< 10^16) in decimal at `buf[at..]`; returns the end.
#[inline(always)]
fn put_uint(buf: &mut [u8], at: usize, v: u64) -> usize {
    if v < 10 {
        buf[at] = b'0' + v as u8;
        return at + 1;
    }
    let mut len = 2;
    let mut p = 100;
    while len < 16 && v >= p {
        len += 1;
        p *= 10;
    }
    put_padded(buf, at, v, len)
}

/// Writes `v` (< 10^`width`, `width` ≤ 16) in `width` decimal digits, zero-padded, at `buf[at..]`;
/// returns the end. Two digits at a time from the right, in 32-bit arithmetic for
/// `width` ≤ 9.
#[inline(always)]
fn put_padded(buf: &mut [u8], at: usize, v: u64, width: usize) -> usize {
    let dst = &mut buf[at..at + width];
    let mut i = width;
    if width <= 9 {
        let mut v = v as u32;
        while i >= 2 {
            let d = (v % 100) as usize;
            v /= 100;
            i -= 2;
            dst[i] = PAIRS[2 * d];
            dst[i + 1] = PAIRS[2 * d + 1];
        }
        if i == 1 {
            dst[0] = b'0' + (v % 10) as u8;
        }
    } else {
        let mut v = v;
        while i >= 2 {
            let d = (v % 100) as usize;
            v /= 100;
            i -= 2;
            dst[i] = PAIRS[2 * d];
            dst[i + 1] = PAIRS[2 * d + 1];
        }
        if i == 1 {
            dst[0] = b'0' + (v % 10) as u8;
        }
    }
    at + width
}

/// Writes `x` with `digits` (0 … 15) decimals at `buf[at..]` (room for [`NUMBER_MAX`]
/// bytes) and returns the end: the text of [`super::output::push_fixed`], `pow10` =
/// 10^digits.
#[inline]
pub(crate) fn fixed(
    buf: &mut [u8],
    at: usize,
    x: f64,
    digits: u32,
    pow10: f64,
    ryu: &mut ryu::Buffer,
) -> usize {
    let f = match digits {
        0 => fixed_d::<0>,
        1 => fixed_d::<1>,
        2 => fixed_d::<2>,
        3 => fixed_d::<3>,
        4 => fixed_d::<4>,
        5 => fixed_d::<5>,
        6 => fixed_d::<6>,
        7 => fixed_d::<7>,
        8 => fixed_d::<8>,
        9 => fixed_d::<9>,
        10 => fixed_d::<10>,
        11 => fixed_d::<11>,
        12 => fixed_d::<12>,
        13 => fixed_d::<13>,
        14 => fixed_d::<14>,
        15 => fixed_d::<15>,
        _ => panic!(
            "fixed decimals: {digits} is above {}",
            super::output::MAX_DIGITS
        ),
    };
    f(buf, at, x, pow10, ryu)
}

/// [`fixed`] for `D` decimals.
#[inline(always)]
pub(crate) fn fixed_d<const D: u32>(
    buf: &mut [u8],
    mut at: usize,
    x: f64,
    pow10: f64,
    ryu: &mut ryu::Buffer,
) -> usize {
    let a = (x * pow10).abs();
    // Also NaN (every comparison false) and ±∞.
    if a.is_nan() || a >= 9_007_199_254_740_992.0 {
        return put_bytes(buf, at, ryu.format(x).as_bytes());
    }
    // round(|p|), half away from zero: a < 2^53, so the truncation and a − ⌊a⌋ are exact.
    // (Through i64: one conversion instruction each way on x86-64.)
    let mut u = a as i64 as u64;
    if a - u as i64 as f64 >= 0.5 {
        u += 1;
    }
    if x < 0.0 {
        buf[at] = b'-';
        at += 1;
    }
    let scale = 10u64.pow(D);
    at = put_uint(buf, at, u / scale);
    if D == 0 {
        return at;
    }
    buf[at] = b'.';
    put_padded(buf, at + 1, u % scale, D as usize)
}

/// "00", "01", … "99".
const PAIRS: [u8; 200] = {
    let mut t = [0u8; 200];
    let mut k = 0;
    while k < 100 {
        t[2 * k] = b'0' + (k / 10) as u8;
        t[2 * k + 1] = b'0' + (k % 10) as u8;
        k += 1;
    }
    t
};

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The writer's time text before: `ryu` of i / f_s.
    fn ryu_time(i: u64, rate: f64) -> String {
        ryu::Buffer::new().format(i as f64 / rate).to_string()
    }

    /// The clock's text for rows `first .. first + n`, or `None` when it does not apply.
    fn clock_times(rate: f64, first: u64, n: usize) -> Option<Vec<String>> {
        let mut c = TimeStep::new(rate)?.clock(first, n)?;
        let mut ryu = ryu::Buffer::new();
        let mut buf = [0u8; NUMBER_MAX];
        Some(
            (first..first + n as u64)
                .map(|i| {
                    let end = c.put(&mut buf, 0, i, rate, &mut ryu);
                    String::from_utf8(buf[..end].to_vec()).unwrap()
                })
                .collect(),
        )
    }

    /// Rates with an exact decimal step: 5^j·2^e.
    const EXACT: [f64; 16] = [
        1.0, 2.0, 4.0, 5.0, 8.0, 10.0, 16.0, 20.0, 100.0, 400.0, 1000.0, 1600.0, 3200.0, 1e6, 0.5,
        2.5,
    ];
    /// Rates without one.
    const INEXACT: [f64; 8] = [3.0, 1000.5, 48_000.0, 44_100.0, 1.0 / 3.0, 0.1, 7e9, 2.0e-3];

    #[test]
    fn qualifying_rates_are_exactly_those_with_a_terminating_decimal_step() {
        for &r in &EXACT {
            let s = TimeStep::new(r).unwrap_or_else(|| panic!("{r}"));
            // 1/r = m·10^−k exactly: m / r = 10^k in exact arithmetic, checked in f64 where
            // both sides are exact integers below 2^53.
            assert_eq!(s.m as f64 * r, s.pow as f64, "{r}");
            assert!(s.k <= 9);
        }
        for &r in &INEXACT {
            assert_eq!(TimeStep::new(r), None, "{r}");
        }
        for r in [0.0, -1000.0, f64::NAN, f64::INFINITY, 5e-324] {
            assert_eq!(TimeStep::new(r), None, "{r}");
        }
        assert_eq!(
            TimeStep::new(1600.0),
            Some(TimeStep {
                k: 6,
                pow: 1_000_000,
                m: 625
            })
        );
    }

    #[test]
    fn time_text_equals_ryu_for_the_first_rows_of_many_rates() {
        let mut checked = 0;
        for rate in (1..=4000).map(f64::from).chain(EXACT).chain(INEXACT) {
            let n = if rate <= 4000.0 && rate.fract() == 0.0 && (rate as u64).is_multiple_of(100) {
                20_000
            } else {
                300
            };
            if let Some(got) = clock_times(rate, 0, n) {
                checked += 1;
                for (i, g) in got.iter().enumerate() {
                    assert_eq!(*g, ryu_time(i as u64, rate), "rate {rate} row {i}");
                }
            }
        }
        // The rates 5^j·2^e up to 4000 Hz (e.g. 1, 2, 4, 5, 8, 10, … 3200, 4000) and the
        // 16 listed exact ones (some of them repeated).
        assert!(checked > 40, "{checked}");
    }

    #[test]
    fn time_text_equals_ryu_up_to_the_limit_and_the_clock_stops_there() {
        for &rate in &EXACT {
            let s = TimeStep::new(rate).unwrap();
            let last = (EXACT_LIMIT - 1) / s.m; // the last row with N < 2^50
            for first in [last - 5000, last / 2, last / 3 + 17, last / 1000] {
                let n = (last - first + 1).min(5000) as usize;
                let got = clock_times(rate, first, n).unwrap();
                for (j, g) in got.iter().enumerate() {
                    let i = first + j as u64;
                    assert_eq!(*g, ryu_time(i, rate), "rate {rate} row {i}");
                }
            }
            assert!(s.clock(last, 1).is_some());
            assert!(s.clock(last + 1, 1).is_none());
            assert!(s.clock(last - 10, 12).is_none());
            assert!(s.clock(u64::MAX - 1, 3).is_none());
        }
    }

    proptest! {
        #[test]
        fn time_text_equals_ryu_at_any_row(
            r in 0..EXACT.len(),
            first in 0u64..(1 << 50),
            n in 1usize..64,
        ) {
            let rate = EXACT[r];
            match clock_times(rate, first, n) {
                Some(got) => for (j, g) in got.iter().enumerate() {
                    prop_assert_eq!(g, &ryu_time(first + j as u64, rate));
                },
                None => prop_assert!((first + n as u64 - 1) * TimeStep::new(rate).unwrap().m >= EXACT_LIMIT),
            }
        }

        #[test]
        fn time_text_equals_ryu_for_any_rate_5j_2e(j in 0u32..=9, e in -45i32..=12, first in 0u64..(1 << 40)) {
            let rate = 5f64.powi(j as i32) * 2f64.powi(e);
            if let Some(got) = clock_times(rate, first, 16) {
                for (k, g) in got.iter().enumerate() {
                    prop_assert_eq!(g, &ryu_time(first + k as u64, rate));
                }
            }
        }
    }

    fn shortest_now(x: f64) -> String {
        let mut buf = [0u8; NUMBER_MAX + 8];
        let end = shortest(&mut buf, 5, x, 1.0, &mut ryu::Buffer::new());
        String::from_utf8(buf[5..end].to_vec()).unwrap()
    }

    fn assert_shortest_is_ryu(x: f64) {
        assert_eq!(
            shortest_now(x),
            ryu::Buffer::new().format(x),
            "{x:e} ({:#x})",
            x.to_bits()
        );
    }

    #[test]
    fn shortest_text_equals_ryu_at_special_values_and_around_powers_of_ten() {
        for x in [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
        ] {
            assert_shortest_is_ryu(x);
        }
        for x in [
            f64::MIN_POSITIVE,
            5e-324,
            1e-5,
            1e15,
            1e16,
            0.1,
            0.3,
            1.0 / 3.0,
            2.0 / 3.0,
        ] {
            assert_shortest_is_ryu(x);
            assert_shortest_is_ryu(-x);
        }
        // 300 consecutive doubles on each side of ±10^e and ±2^e, where the layout
        // (fixed or exponent form) and the digit count change.
        let mut centres: Vec<f64> = (-324..=17)
            .map(|e| format!("1e{e}").parse().unwrap())
            .collect();
        centres.extend((-1074..=60).map(|e| 2f64.powi(e)));
        for c in centres {
            let b = c.to_bits();
            for d in 0..300u64 {
                for bits in [b.wrapping_add(d), b.wrapping_sub(d)] {
                    let x = f64::from_bits(bits);
                    assert_shortest_is_ryu(x);
                    assert_shortest_is_ryu(-x);
                }
            }
        }
    }

    #[test]
    fn shortest_text_equals_ryu_on_a_million_accelerations() {
        // The values of a CSV file: g-scaled accelerations and volts, 1e-7 … 20 in size.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..1_000_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            let x = (u - 0.5) * 40.0 * 10f64.powi(-((state % 8) as i32));
            assert_shortest_is_ryu(x);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn shortest_text_equals_ryu_on_any_bits(bits in any::<u64>()) {
            let x = f64::from_bits(bits);
            prop_assert_eq!(shortest_now(x), ryu::Buffer::new().format(x).to_string());
        }

        #[test]
        fn shortest_text_equals_ryu_at_any_magnitude(m in 1.0f64..10.0, e in -330i32..20) {
            let x = m * 10f64.powi(e);
            prop_assert_eq!(shortest_now(x), ryu::Buffer::new().format(x).to_string());
        }
    }

    /// [`fixed`] before, as it was in `output::push_fixed`.
    pub(crate) fn fixed_before(x: f64, digits: u32) -> String {
        const POW10: [u64; 16] = {
            let mut t = [1u64; 16];
            let mut k = 1;
            while k < 16 {
                t[k] = t[k - 1] * 10;
                k += 1;
            }
            t
        };
        let mut line = Vec::new();
        let pow10 = 10f64.powi(digits as i32);
        let p = x * pow10;
        if p.is_nan() || p.abs() >= 9_007_199_254_740_992.0 {
            return ryu::Buffer::new().format(x).to_string();
        }
        if x < 0.0 {
            line.push(b'-');
        }
        let u = p.round().abs() as u64;
        let scale = POW10[digits as usize];
        let (mut int, mut frac) = (u / scale, u % scale);
        let mut buf = [0u8; 40];
        let mut at = buf.len();
        let mut left = digits as usize;
        while left >= 2 {
            let d = (frac % 100) as usize;
            frac /= 100;
            at -= 2;
            buf[at..at + 2].copy_from_slice(&PAIRS[2 * d..2 * d + 2]);
            left -= 2;
        }
        if left == 1 {
            at -= 1;
            buf[at] = b'0' + frac as u8;
        }
        if digits > 0 {
            at -= 1;
            buf[at] = b'.';
        }
        while int >= 100 {
            let d = (int % 100) as usize;
            int /= 100;
            at -= 2;
            buf[at..at + 2].copy_from_slice(&PAIRS[2 * d..2 * d + 2]);
        }
        if int >= 10 {
            at -= 2;
            buf[at..at + 2].copy_from_slice(&PAIRS[2 * int as usize..2 * int as usize + 2]);
        } else {
            at -= 1;
            buf[at] = b'0' + int as u8;
        }
        line.extend_from_slice(&buf[at..]);
        String::from_utf8(line).unwrap()
    }

    fn fixed_now(x: f64, digits: u32) -> String {
        let mut buf = [0u8; NUMBER_MAX + 8];
        let end = fixed(
            &mut buf,
            3,
            x,
            digits,
            10f64.powi(digits as i32),
            &mut ryu::Buffer::new(),
        );
        String::from_utf8(buf[3..end].to_vec()).unwrap()
    }

    #[test]
    fn fixed_text_equals_the_previous_one_on_special_values_and_ties() {
        let mut xs = vec![
            0.0,
            -0.0,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            -5e-324,
            5e-324,
            1e300,
            -1e-300,
            8.999_999_999_999_999,
            9.0,
            9.007_199_254_740_991,
            9.007_199_254_740_992e15,
            9.007_199_254_740_991e15,
            -9.007_199_254_740_991e15,
            123_456_789.0,
        ];
        // Ties and their neighbours: (n + ½)·10^−d for many n, and ±1 ulp.
        for d in 0..=15 {
            for n in [
                0u64,
                1,
                2,
                9,
                10,
                99,
                12_344,
                999_999,
                4_503_599_627_370_495,
            ] {
                let x = (n as f64 + 0.5) / 10f64.powi(d);
                xs.extend([
                    x,
                    -x,
                    f64::from_bits(x.to_bits() + 1),
                    f64::from_bits(x.to_bits() - 1),
                ]);
            }
        }
        for &x in &xs {
            for d in 0..=15 {
                assert_eq!(fixed_now(x, d), fixed_before(x, d), "{x:e} digits {d}");
            }
        }
    }

    proptest! {
        #[test]
        fn fixed_text_equals_the_previous_one_on_any_bits(bits in any::<u64>(), d in 0u32..=15) {
            let x = f64::from_bits(bits);
            prop_assert_eq!(fixed_now(x, d), fixed_before(x, d));
        }

        #[test]
        fn fixed_text_equals_the_previous_one_on_accelerations(x in -20.0f64..20.0, d in 0u32..=15) {
            prop_assert_eq!(fixed_now(x, d), fixed_before(x, d));
        }

        #[test]
        fn fixed_text_equals_the_previous_one_near_2_53(m in 1u64..(1 << 20), d in 0u32..=15) {
            let x = ((1u64 << 53) - m) as f64 / 10f64.powi(d as i32);
            prop_assert_eq!(fixed_now(x, d), fixed_before(x, d));
            prop_assert_eq!(fixed_now(-x, d), fixed_before(-x, d));
        }
    }
}
