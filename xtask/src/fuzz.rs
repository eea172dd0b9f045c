//! `cargo xtask fuzz`: the seeded mutation fuzzing of every parser and decoder that takes a
//! user's bytes (`crates/fuzz`), with the release binary: 1,000,000 inputs a target by default
//! (about a minute and a half on 2 cores); `ci` runs 50,000 a target. Failing inputs go to
//! `<workspace root>/target/fuzz/`.

use anyhow::Result;

use crate::dirs::Dirs;
use crate::util::{cargo, run};

/// Build the fuzzer and run every target on `iterations` inputs made from `seed`.
pub fn fuzz(dirs: &Dirs, iterations: u64, seed: u64) -> Result<()> {
    run(cargo().args(["build", "--release", "--package", "shadowless-fuzz"]))?;
    let exe = dirs.release_bin("shadowless-fuzz", "shadowless-fuzz");
    let out = dirs.results("fuzz");
    run(exe.command()?.args(["--iterations", &iterations.to_string(), "--seed", &seed.to_string(), "--out"]).arg(&out))
}
