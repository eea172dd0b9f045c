//! Seeded mutation fuzzing, on stable Rust, of every parser and decoder that takes a user's
//! bytes: OBJ and STL meshes, rig and detector TOML, segment JSON, PNG and JPEG images, the IR
//! LED link's host decoder and the board firmware's C protocol core ([`targets::all`]).
//!
//! Each input is made by editing a valid one ([`mutate`]), run with the panic caught, and
//! judged: a panic, a property broken by what the parser accepted, or an allocation past the
//! target's stated memory bound is a failure; a typed error is a rejection, as it should be.
//! The memory bound is enforced by a capped global allocator ([`cap`]): past it the allocator
//! refuses, and the process stops with `memory allocation of N bytes failed`. Runs are
//! deterministic for a seed, so `--trace` finds that input again.
//!
//! `cargo xtask fuzz` runs 1,000,000 inputs a target; `cargo xtask ci` a short seeded run.
//!
//! ```
//! let target = fuzz::targets::all().into_iter().find(|t| t.name == "segments").unwrap();
//! let report = fuzz::run(&target, 200, 7, None, |_| {});
//! assert_eq!(report.inputs, 200);
//! assert!(report.failures.is_empty(), "{:?}", report.failures);
//! assert!(report.accepted > 0 && report.rejected > 0);
//! ```

pub mod mutate;
pub mod targets;

use std::alloc::System;
use std::panic::AssertUnwindSafe;
use std::path::Path;

use rand::SeedableRng;

pub use targets::{Accepted, Target};

#[global_allocator]
static ALLOCATOR: cap::Cap<System> = cap::Cap::new(System, usize::MAX);

/// One input that failed.
#[derive(Debug, Clone)]
pub struct Failure {
    /// The input.
    pub input: Vec<u8>,
    /// What went wrong: the panic's message, or the property broken.
    pub what: String,
}

/// What a run found.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// The target.
    pub name: String,
    /// Inputs run.
    pub inputs: u64,
    /// Inputs accepted (and their checks held).
    pub accepted: u64,
    /// Inputs refused with a typed error.
    pub rejected: u64,
    /// The first few failures (at most 20 kept; `failed` counts them all).
    pub failures: Vec<Failure>,
    /// Failures in all.
    pub failed: u64,
    /// A few of the rejections' messages (distinct, at most 5), to read what users would see.
    pub sample_rejections: Vec<String>,
}

thread_local! {
    static PANIC: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

/// One run at a time: the allocator's cap and the panic hook are the process's, so two runs on
/// two threads (two tests of one test binary) would set each other's cap, and an allocation of
/// the one would fail against the other's bound (an abort, not a panic).
static ONE_RUN: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Run `target` on `iterations` inputs made from seed `seed`. With `trace`, each input is
/// written there before it runs (to find the one that stopped the process). `progress` sees
/// the count so far every 1,000 inputs.
pub fn run(target: &Target, iterations: u64, seed: u64, trace: Option<&Path>, mut progress: impl FnMut(u64)) -> Report {
    let _one = ONE_RUN.lock().unwrap_or_else(|e| e.into_inner());
    let corpus = (target.corpus)();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut report = Report { name: target.name.into(), ..Report::default() };
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let at = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        PANIC.with(|p| *p.borrow_mut() = Some(format!("panicked{at}: {msg}")));
    }));
    for k in 0..iterations {
        // The corpus itself first, then mutants.
        let input = match corpus.get(k as usize) {
            Some(c) => c.clone(),
            None => mutate::mutate(&mut rng, &corpus, target.tokens, target.max_input),
        };
        if let Some(path) = trace {
            let _ = std::fs::write(path, &input);
        }
        let before = ALLOCATOR.allocated();
        ALLOCATOR.set_limit(before.saturating_add(target.memory_bound)).ok();
        let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| (target.run)(&input)));
        ALLOCATOR.set_limit(usize::MAX).ok();
        report.inputs += 1;
        let failure = match outcome {
            Ok(Ok(Accepted::Yes)) => {
                report.accepted += 1;
                None
            }
            Ok(Ok(Accepted::No(msg))) => {
                report.rejected += 1;
                if report.sample_rejections.len() < 5 && !report.sample_rejections.contains(&msg) {
                    report.sample_rejections.push(msg);
                }
                None
            }
            Ok(Err(broken)) => Some(broken),
            Err(_) => Some(PANIC.with(|p| p.borrow_mut().take()).unwrap_or_else(|| "panicked".into())),
        };
        if let Some(what) = failure {
            report.failed += 1;
            if report.failures.len() < 20 {
                report.failures.push(Failure { input, what });
            }
        }
        if (k + 1) % 1000 == 0 {
            progress(k + 1);
        }
    }
    std::panic::set_hook(previous);
    report
}
