//! Running a loop compiled for the CPU's wider vector instructions where it has them.
//!
//! The crate is built for the baseline x86-64 (SSE2: two `f64` per instruction). Where the
//! processor has AVX2 (four), the [`twin`] macro runs the same code compiled for it. It enables
//! AVX2 only — not FMA — and Rust never fuses or reorders floating-point operations on its
//! own, so every operation is the same IEEE 754 operation on the same operands: **the bits
//! do not depend on the path** (the tests compare the two paths where the CPU has both).
//! [`avx512`] tells the loops that also have an AVX-512 build (the white normals' step,
//! the one-pole filter's groups, the ADC counts, and through [`triplet`] the sensor
//! equation and the temperature ramp) where to take it.

/// Whether to take the AVX2 path: the CPU has it (checked once; a load afterwards).
#[inline(always)]
pub(crate) fn avx2() -> bool {
    cpu_has_avx2() && !forced().0
}

/// Whether to take an AVX-512 path where there is one: the CPU has AVX-512F, VL and DQ
/// (checked once; a load afterwards).
#[inline(always)]
pub(crate) fn avx512() -> bool {
    let (baseline, avx2_only) = forced();
    cpu_has_avx512() && !baseline && !avx2_only
}

/// Whether this CPU has AVX2.
#[inline(always)]
fn cpu_has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether this CPU has AVX-512F, VL and DQ (an AVX-512 path's features).
#[inline(always)]
fn cpu_has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("avx512dq")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines `$copy`, the method `$body` compiled with the target features `$features`
/// (called only where the CPU has them: the caller's SAFETY).
macro_rules! compiled_copy {
    ($features:literal, $copy:ident, $body:ident, $self_:ident, ($($arg:ident: $ty:ty),*)) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        unsafe fn $copy(&$self_ $(, $arg: $ty)*) {
            $self_.$body($($arg),*)
        }
    };
}
pub(crate) use compiled_copy;

/// Defines `$avx2`, a copy of the method `$body` compiled with AVX2 enabled, and makes
/// `$name` call it where the CPU has AVX2, else `$body` as built. `$body` must be
/// `#[inline(always)]` so that its code is compiled into the copy.
macro_rules! twin {
    ($(#[$m:meta])* $vis:vis fn $name:ident / $avx2:ident / $body:ident
        (&$self_:ident $(, $arg:ident: $ty:ty)*)) => {
        $(#[$m])*
        $vis fn $name(&$self_ $(, $arg: $ty)*) {
            #[cfg(target_arch = "x86_64")]
            if $crate::signal::wide::avx2() {
                // SAFETY: the CPU has AVX2 (`wide::avx2`).
                return unsafe { $self_.$avx2($($arg),*) };
            }
            $self_.$body($($arg),*)
        }
        $crate::signal::wide::compiled_copy!("avx2", $avx2, $body, $self_, ($($arg: $ty),*));
    };
}
pub(crate) use twin;

/// [`twin`] with a third copy, `$avx512`, compiled with AVX-512F, VL and DQ enabled (eight
/// `f64` per instruction, and the conversions between 64-bit integers and `f64` in one
/// instruction), which `$name` calls where [`avx512`] says so; else the AVX2 copy where
/// the CPU has AVX2, else `$body` as built. The same operations on every path, so the same
/// bits.
macro_rules! triplet {
    ($(#[$m:meta])* $vis:vis fn $name:ident / $avx2:ident / $avx512:ident / $body:ident
        (&$self_:ident $(, $arg:ident: $ty:ty)*)) => {
        $(#[$m])*
        $vis fn $name(&$self_ $(, $arg: $ty)*) {
            #[cfg(target_arch = "x86_64")]
            if $crate::signal::wide::avx2() {
                if $crate::signal::wide::avx512() {
                    // SAFETY: the CPU has AVX-512F, VL and DQ (`wide::avx512`).
                    return unsafe { $self_.$avx512($($arg),*) };
                }
                // SAFETY: the CPU has AVX2 (`wide::avx2`).
                return unsafe { $self_.$avx2($($arg),*) };
            }
            $self_.$body($($arg),*)
        }
        $crate::signal::wide::compiled_copy!("avx2", $avx2, $body, $self_, ($($arg: $ty),*));
        $crate::signal::wide::compiled_copy!(
            "avx2,avx512f,avx512vl,avx512dq", $avx512, $body, $self_, ($($arg: $ty),*)
        );
    };
}
pub(crate) use triplet;

#[cfg(test)]
thread_local! {
    static BASELINE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    static AVX2_ONLY: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Tests only: run `f` with `flag` set on this thread.
#[cfg(test)]
fn with_set<R>(
    flag: &'static std::thread::LocalKey<std::cell::Cell<bool>>,
    f: impl FnOnce() -> R,
) -> R {
    flag.with(|b| b.set(true));
    let r = f();
    flag.with(|b| b.set(false));
    r
}

/// Tests only: run `f` with the baseline path on this thread, so the paths can be
/// compared.
#[cfg(test)]
pub(crate) fn baseline<R>(f: impl FnOnce() -> R) -> R {
    with_set(&BASELINE, f)
}

/// Tests only: run `f` with no AVX-512 path on this thread (the AVX2 ones where the CPU
/// has AVX2), so the AVX-512 copies can be compared with them.
#[cfg(test)]
pub(crate) fn without_avx512<R>(f: impl FnOnce() -> R) -> R {
    with_set(&AVX2_ONLY, f)
}

/// Whether a test forces the baseline path, and whether it forces the AVX2 path over the
/// AVX-512 one (never outside tests).
#[cfg(test)]
#[inline(always)]
fn forced() -> (bool, bool) {
    (BASELINE.with(|b| b.get()), AVX2_ONLY.with(|b| b.get()))
}

#[cfg(not(test))]
#[inline(always)]
fn forced() -> (bool, bool) {
    (false, false)
}

/// Whether this CPU has AVX-512F, VL and DQ (an AVX-512 path's features).
#[cfg(test)]
pub(crate) fn has_avx512() -> bool {
    cpu_has_avx512()
}

/// Whether this CPU takes the AVX2 path.
#[cfg(test)]
pub(crate) fn has_avx2() -> bool {
    cpu_has_avx2()
}
