//! The one home of seed derivation. Every random draw in shadowless is seeded from a user's
//! `--seed`; where one seed feeds several draws (a camera frame each, a background's frames, the
//! jitter of a gather), the seed of each draw is derived here, so that the streams are named and
//! documented in one place. Each scheme keeps the values it had when it was written, so that
//! results recorded with a seed stay reproducible.

/// splitmix64's finaliser of `seed + (index + 1) * golden` (with the usual offset): seeds 1 and
/// 2 give unrelated streams, and so do neighbouring indices. The scheme for new streams.
pub fn splitmix(seed: u64, index: u64) -> u64 {
    let mut z = seed.wrapping_add(index.wrapping_mul(0x9E37_79B9_7F4A_7C15)).wrapping_add(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The camera-noise seed of frame `index` of a study run with `seed` ([`splitmix`]).
pub fn frame(seed: u64, index: u64) -> u64 {
    splitmix(seed, index)
}

/// The seed of the `k`-th exposure averaged into a background frame: a stream of its own (the
/// top bits set apart), since a background that shared a frame's noise would flat-field that
/// noise away.
pub fn background(seed: u64, k: u64) -> u64 {
    (seed ^ 0xBAC6_0000_0000_0000).wrapping_add(k)
}

/// The seed of the `k`-th calibration touch of the touch study run with `seed` (a prime stride,
/// apart from [`study_touch`]'s small numbers).
pub fn calibration_touch(seed: u64, k: u64) -> u64 {
    seed.wrapping_mul(7919).wrapping_add(k)
}

/// The seed of camera `k`'s frame drawn from `seed`, in a study with several cameras: camera 0
/// keeps `seed` (a one-camera study draws as before), the others a stream apart (the top bits).
pub fn camera(seed: u64, k: u64) -> u64 {
    if k == 0 { seed } else { seed ^ (0xCA00_0000_0000_0000 | (k << 48)) }
}

/// The seed of the `n`-th (from 1) study frame of the touch study run with `seed`.
pub fn study_touch(seed: u64, n: u64) -> u64 {
    seed.wrapping_mul(1000).wrapping_add(n)
}

/// The seed of the frames with a hand in the `ir` experiment run with `seed` (the background's
/// frames draw from [`background`]).
pub fn experiment_frame(seed: u64) -> u64 {
    seed.wrapping_add(1)
}

/// The seed of noisy frame `k` of map point `point` through camera `camera`, in a touch map
/// made with `seed` ([`splitmix`] of each in turn, on a stream of its own).
pub fn map_frame(seed: u64, camera: u64, point: u64, k: u64) -> u64 {
    splitmix(splitmix(splitmix(seed ^ 0x3A90_0000_0000_0000, camera), point), k)
}

/// The seed of the background frames that camera `camera` is set up again from for noisy
/// frame `k` of every point of a touch map made with `seed` (a stream of its own, apart from
/// [`map_frame`]'s and from the map's own background, [`camera`]).
pub fn map_background(seed: u64, camera: u64, k: u64) -> u64 {
    splitmix(splitmix(seed ^ 0x3A91_0000_0000_0000, camera), k)
}

/// The seed of render `g` (from 1; render 0 keeps `seed`) of a touch map made with `seed`: the
/// plate samples' jitter, the background's and the frames' noise of that render (a stream of
/// its own, so that no small session seed shares it).
pub fn map_render(seed: u64, g: u64) -> u64 {
    splitmix(seed ^ 0x3A92_0000_0000_0000, g)
}

/// The state of a small multiplicative generator started from `seed` (odd, never zero): the
/// explicit micro-mirror tracer's ray jitter (`optics::traced_offsets`).
pub fn jitter_state(seed: u64) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_of_neighbouring_seeds_share_no_values() {
        let a: std::collections::HashSet<u64> = (0..1000).map(|i| frame(1, i)).collect();
        assert!((0..1000).all(|i| !a.contains(&frame(2, i))));
        assert!((0..64).all(|k| !a.contains(&background(1, k))));
        assert_ne!(jitter_state(0), 0);
    }
}
