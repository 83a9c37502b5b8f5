//! Loops compiled for several vector instruction sets, the widest the
//! processor has chosen at run time.
//!
//! A hot loop is written once, as straight-line code over arrays (no branch
//! the compiler cannot turn into a select, no floating-point sum across
//! iterations), in a closure given to [`run`]; it is compiled for the
//! baseline of the target (SSE2 on x86-64: 2 lanes of f64) and again for
//! AVX2 (4 lanes) and AVX-512 (8 lanes). Vector lanes do each iteration's
//! operations in the scalar order, with no fused multiply-add (Rust never
//! contracts `a * b + c`), and vector square roots and divisions are
//! correctly rounded as the scalar ones: the bits are the same on every
//! instruction set (tests/instruction_sets.rs).

use serde::{Deserialize, Serialize};

/// The vector instructions hot loops are compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InstructionSet {
    /// The baseline of the target (SSE2 on x86-64: 2 lanes of f64).
    Baseline,
    /// AVX2: 4 lanes of f64.
    Avx2,
    /// AVX-512: 8 lanes of f64.
    Avx512,
}

impl std::str::FromStr for InstructionSet {
    type Err = crate::Error;
    /// By its name: "baseline", "avx2" or "avx512" (as in JSON).
    fn from_str(name: &str) -> crate::Result<Self> {
        serde_json::from_value(serde_json::Value::String(name.to_string()))
            .map_err(|_| crate::Error::invalid("instruction set", format!("{name:?}"), "baseline, avx2 or avx512"))
    }
}

impl InstructionSet {
    /// The widest this processor runs.
    pub fn detect() -> Self {
        [InstructionSet::Avx512, InstructionSet::Avx2]
            .into_iter()
            .find(|s| s.available())
            .unwrap_or(InstructionSet::Baseline)
    }

    /// Whether this processor runs it.
    pub fn available(self) -> bool {
        match self {
            InstructionSet::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            InstructionSet::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            InstructionSet::Avx512 => std::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

/// Runs `f` compiled for `isa`, which the processor must have
/// ([`InstructionSet::available`]; `Simulation::set_instruction_set` checks
/// it). Mark the closure `#[inline(always)]` so that its loop is compiled
/// inside each variant.
#[inline(always)]
pub fn run<R>(isa: InstructionSet, f: impl FnOnce() -> R) -> R {
    match isa {
        // SAFETY: the caller chose an instruction set the processor has.
        #[cfg(target_arch = "x86_64")]
        InstructionSet::Avx512 => unsafe { run_avx512(f) },
        #[cfg(target_arch = "x86_64")]
        InstructionSet::Avx2 => unsafe { run_avx2(f) },
        _ => f(),
    }
}

/// # Safety
/// The processor has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// # Safety
/// The processor has AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn run_avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}
