//! Which instruction set the engines' hot loops run with.
//!
//! Every build targets the x86-64 baseline (SSE2), so a binary runs on any
//! x86-64 processor. The innermost loops (the DEM's force pass and drift,
//! the reduced model's step) are compiled a second time for x86-64-v3
//! (AVX2, FMA, BMI1/2, LZCNT, MOVBE, F16C: processors from about 2013 on)
//! and that copy is taken when [`x86_64_v3`] says the processor has it.
//!
//! Why: on the machine this was measured on (2-core AMD EPYC, Zen 3) the
//! v3 copy of the reduced model's step is 1.2x faster (its divisions run
//! four to an instruction), the DEM's force pass about 1.04x (three-operand
//! instructions: fewer register copies in a loop limited by its
//! instruction count). Results are bit for bit the same: both copies do
//! the same operations in the same order, and Rust never fuses a multiply
//! and an add into an FMA on its own. Tests compare the two
//! (`WASHBOARD_PORTABLE`, below).
//!
//! Calling the v3 copy is the one `unsafe` in the workspace (allowed at
//! each call site, with the reason): a function compiled for instructions
//! the processor lacks would fault, and [`x86_64_v3`] is the check.
//!
//! `WASHBOARD_PORTABLE=1` in the environment makes [`x86_64_v3`] false:
//! the baseline code runs whatever the processor (for comparison and for
//! debugging). It is read once per process.

use std::sync::OnceLock;

/// The features the v3 copies are compiled with (`#[target_feature]`
/// takes a literal, so each copy spells them out; tests in `washboard-dem`
/// and `washboard-reduced` check that they match).
pub const V3_FEATURES: &str = "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c";

/// Whether the x86-64-v3 copies of the hot loops may run: the processor
/// has every feature of [`V3_FEATURES`] and `WASHBOARD_PORTABLE` is not set
/// (to anything but `0`). Checked once, then a load.
pub fn x86_64_v3() -> bool {
    static V3: OnceLock<bool> = OnceLock::new();
    *V3.get_or_init(|| !portable_requested() && detect())
}

/// The code path in words, for benchmark reports.
pub fn code_path() -> &'static str {
    if x86_64_v3() {
        "x86-64-v3 copies of the hot loops (WASHBOARD_PORTABLE=1 for the baseline)"
    } else {
        "x86-64 baseline (portable) code"
    }
}

fn portable_requested() -> bool {
    std::env::var_os("WASHBOARD_PORTABLE").is_some_and(|v| v != "0" && !v.is_empty())
}

#[cfg(target_arch = "x86_64")]
fn detect() -> bool {
    std::is_x86_feature_detected!("avx")
        && std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
        && std::is_x86_feature_detected!("bmi1")
        && std::is_x86_feature_detected!("bmi2")
        && std::is_x86_feature_detected!("lzcnt")
        && std::is_x86_feature_detected!("movbe")
        && std::is_x86_feature_detected!("f16c")
}

#[cfg(not(target_arch = "x86_64"))]
fn detect() -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_answer_is_stable_and_matches_the_environment() {
        let first = x86_64_v3();
        assert_eq!(first, x86_64_v3());
        if portable_requested() {
            assert!(
                !first,
                "WASHBOARD_PORTABLE is set, yet the v3 code would run"
            );
        } else {
            assert_eq!(first, detect());
        }
    }
}
