//! The CPU's SIMD level, detected once, and the dispatch of a loop to the variant compiled for
//! it: the one piece of run-time CPU-feature dispatch of the workspace.
//!
//! [`level`] reads the CPU's features the first time it is called and answers from memory
//! afterwards: no environment variable or configuration changes it. A loop that has faster
//! variants asks it once per call (per chunk of work, not per element) and runs the variant
//! compiled with `#[target_feature]` for that level; every variant executes the same IEEE
//! operations in the same order, so the level changes the speed, never a bit. The element
//! passes use it through `dispatch!` (AVX2 + FMA or the baseline) and the AVX2 corner gather
//! and force scatter; any other kernel (the fluid's stream step, say) may branch on it too.

use std::sync::atomic::{AtomicU8, Ordering};

/// A SIMD level of the CPU, ordered: each includes the ones below it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Level {
    /// What every CPU of the target has (SSE2 on x86-64).
    Baseline,
    /// AVX2 and FMA (x86-64 CPUs since 2013).
    Avx2Fma,
    /// AVX-512F on top of AVX2 and FMA.
    Avx512F,
}

/// 0 until detected, else 1 + the level.
static LEVEL: AtomicU8 = AtomicU8::new(0);

/// The SIMD level of this CPU, detected on the first call.
#[inline]
pub fn level() -> Level {
    match LEVEL.load(Ordering::Relaxed) {
        1 => Level::Baseline,
        2 => Level::Avx2Fma,
        3 => Level::Avx512F,
        _ => detect(),
    }
}

#[cold]
fn detect() -> Level {
    let level = detected();
    LEVEL.store(level as u8 + 1, Ordering::Relaxed);
    level
}

#[cfg(target_arch = "x86_64")]
fn detected() -> Level {
    use std::arch::is_x86_feature_detected as has;
    if has!("avx2") && has!("fma") {
        if has!("avx512f") {
            Level::Avx512F
        } else {
            Level::Avx2Fma
        }
    } else {
        Level::Baseline
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn detected() -> Level {
    Level::Baseline
}

/// Defines `$name`, which runs `$body` compiled for AVX2 and FMA when the CPU has both (every x86-64 CPU with AVX2
/// since 2013), else for the baseline (SSE2).
///
/// NOTE: both variants execute the same IEEE operations lane by lane: Rust never contracts
/// `a * b + c` into a fused multiply-add, and the explicit ones (`f64::mul_add`, which
/// [`super::lanes::V4::dot`] and `cross` use) round once in both, as an FMA instruction or
/// as libm's exact `fma`. So the bits do not depend on the CPU variant; the baseline variant
/// is only slower.
macro_rules! dispatch {
    ($name:ident / $body_name:ident <$(const $c:ident: usize),* $(; $t:ident: $bound:path)?>($($arg:ident: $ty:ty),*) $body:block) => {
        #[inline(always)]
        fn $body_name<$(const $c: usize,)* $($t: $bound)?>($($arg: $ty),*) $body

        #[inline]
        fn $name<$(const $c: usize,)* $($t: $bound)?>($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            #[allow(unsafe_code)]
            if $crate::engine::simd::level() >= $crate::engine::simd::Level::Avx2Fma {
                #[target_feature(enable = "avx2,fma")]
                fn avx2<$(const $c: usize,)* $($t: $bound)?>($($arg: $ty),*) {
                    $body_name::<$($c,)* $($t)?>($($arg),*)
                }
                // SAFETY: only reached when the detected level ([`level`]) includes AVX2 and
                // FMA, so the CPU executes the instructions of `avx2`, which is
                // itself safe code.
                unsafe { avx2::<$($c,)* $($t)?>($($arg),*) };
                return;
            }
            $body_name::<$($c,)* $($t)?>($($arg),*)
        }
    };
}

pub(crate) use dispatch;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_level_is_detected_once_and_stays() {
        let first = level();
        assert_eq!(level(), first);
        #[cfg(target_arch = "x86_64")]
        assert_eq!(
            first >= Level::Avx2Fma,
            std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
        );
    }
}
