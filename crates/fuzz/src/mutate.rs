//! The mutator: a seeded generator of inputs near a target's corpus. Structured formats (OBJ,
//! TOML, JSON, PNG) reject random bytes at their first byte, so inputs are made by editing
//! valid ones: bit flips, bytes set, inserted, deleted, duplicated and spliced from another
//! corpus entry, the target's own tokens inserted, numbers replaced by the numbers parsers get
//! wrong (`nan`, `1e308`, `-0`, `4294967296`, ...), and truncation. Deterministic for a seed,
//! so a failure is found again by the same run.

use rand::{Rng, RngCore};

/// Numbers that break parsers: overflow, non-finite, negative zero, off by one at integer
/// limits, huge counts.
pub const NUMBERS: &[&[u8]] = &[
    b"0",
    b"-0",
    b"1",
    b"-1",
    b"nan",
    b"NaN",
    b"inf",
    b"-inf",
    b"1e308",
    b"1e309",
    b"-1e308",
    b"1e-320",
    b"255",
    b"256",
    b"65535",
    b"65536",
    b"2147483647",
    b"2147483648",
    b"4294967295",
    b"4294967296",
    b"-2147483649",
    b"18446744073709551615",
    b"18446744073709551616",
    b"9999999999999999999999",
    b"0.5",
    b"1.5e3",
    b"0x10",
    b"",
];

/// Make one input of at most `max_len` bytes from `corpus` (non-empty) and `tokens`.
pub fn mutate(rng: &mut impl RngCore, corpus: &[Vec<u8>], tokens: &[&[u8]], max_len: usize) -> Vec<u8> {
    let mut v = corpus[rng.random_range(0..corpus.len())].clone();
    let ops = 1 + rng.random_range(0..6usize);
    for _ in 0..ops {
        let len = v.len();
        let at = |rng: &mut dyn RngCore| if len == 0 { 0 } else { rng.random_range(0..=len) };
        match rng.random_range(0..10u32) {
            0 if len > 0 => {
                let i = rng.random_range(0..len);
                v[i] ^= 1 << rng.random_range(0..8);
            }
            1 if len > 0 => {
                let i = rng.random_range(0..len);
                v[i] = rng.random();
            }
            2 => {
                let i = at(rng);
                let n = rng.random_range(1..=16);
                let bytes: Vec<u8> = (0..n).map(|_| rng.random()).collect();
                v.splice(i..i, bytes);
            }
            3 if len > 0 => {
                let i = rng.random_range(0..len);
                let n = rng.random_range(1..=(len - i).min(64));
                v.drain(i..i + n);
            }
            4 if len > 0 => {
                let i = rng.random_range(0..len);
                let n = rng.random_range(1..=(len - i).min(256));
                let chunk = v[i..i + n].to_vec();
                let j = at(rng);
                v.splice(j..j, chunk);
            }
            5 if !tokens.is_empty() => {
                let t = tokens[rng.random_range(0..tokens.len())];
                let i = at(rng);
                v.splice(i..i, t.iter().copied());
            }
            6 => replace_number(rng, &mut v),
            7 if len > 0 => v.truncate(rng.random_range(0..len)),
            8 => {
                let other = &corpus[rng.random_range(0..corpus.len())];
                if !other.is_empty() {
                    let a = rng.random_range(0..other.len());
                    let b = rng.random_range(a..=other.len());
                    let i = at(rng);
                    v.splice(i..i, other[a..b].iter().copied());
                }
            }
            _ => replace_number(rng, &mut v),
        }
        v.truncate(max_len);
    }
    v
}

/// Replace one run of digits (with its sign, point and exponent) by one of [`NUMBERS`].
fn replace_number(rng: &mut impl RngCore, v: &mut Vec<u8>) {
    let starts: Vec<usize> = (0..v.len())
        .filter(|&i| v[i].is_ascii_digit() && (i == 0 || !(v[i - 1].is_ascii_digit() || v[i - 1] == b'.')))
        .collect();
    let n = NUMBERS[rng.random_range(0..NUMBERS.len())];
    if starts.is_empty() {
        let i = rng.random_range(0..=v.len());
        v.splice(i..i, n.iter().copied());
        return;
    }
    let mut a = starts[rng.random_range(0..starts.len())];
    if a > 0 && v[a - 1] == b'-' {
        a -= 1;
    }
    let mut b = a + 1;
    while b < v.len() && (v[b].is_ascii_digit() || matches!(v[b], b'.' | b'e' | b'E' | b'+' | b'-')) {
        b += 1;
    }
    v.splice(a..b, n.iter().copied());
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_same_seed_makes_the_same_inputs_within_the_length() {
        let corpus = vec![b"v 1 2 3\nf 1 2 3\n".to_vec()];
        let make = |seed| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            (0..200).map(|_| mutate(&mut rng, &corpus, &[b"vt "], 40)).collect::<Vec<_>>()
        };
        assert_eq!(make(3), make(3));
        assert_ne!(make(3), make(4));
        assert!(make(3).iter().all(|v| v.len() <= 40));
        // Numbers are replaced, not only bytes flipped.
        assert!(make(3).iter().any(|v| v.windows(3).any(|w| w == b"nan" || w == b"inf" || w == b"1e3")));
    }
}
