//! The property tests' configuration: the same cases on every run, failures kept.
//!
//! proptest seeds its generator from the operating system unless told otherwise, so two
//! runs (two CI jobs) draw different cases and a failure seen once may never come back.
//! Every property test of the workspace takes its configuration from [`config`] instead: a
//! fixed seed, and proptest's failure persistence (a failing case's seed is saved in a
//! `*.proptest-regressions` file beside the test and replayed first on every later run;
//! check it in). `PROPTEST_RNG_SEED=<u64>` draws another fixed sequence, and
//! `PROPTEST_RNG_SEED=random` (which proptest reports as not a number and then treats as
//! unset) a fresh one, for stress runs.

#![allow(dead_code)]

use proptest::test_runner::{Config, FileFailurePersistence, RngSeed};

/// The seed every property test draws its cases from by default.
pub const SEED: u64 = 0x00c0_ffee_cd9e_2019;

/// `cases` cases from [`SEED`] (or `PROPTEST_RNG_SEED`), failures persisted beside the
/// test's source (unless `PROPTEST_DISABLE_FAILURE_PERSISTENCE` is set).
pub fn config(cases: u32) -> Config {
    let d = Config::default();
    let rng_seed = if std::env::var_os("PROPTEST_RNG_SEED").is_some() {
        d.rng_seed
    } else {
        RngSeed::Fixed(SEED)
    };
    let failure_persistence = d.failure_persistence.is_some().then(|| {
        Box::new(FileFailurePersistence::WithSource("proptest-regressions"))
            as Box<dyn proptest::test_runner::FailurePersistence>
    });
    Config {
        cases,
        rng_seed,
        failure_persistence,
        ..d
    }
}
