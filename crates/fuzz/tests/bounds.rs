//! The fuzzer finds what it is for: a panic, a broken property, and the image decoder's memory
//! on a small file that claims a huge image.

use fuzz::{Accepted, Target};

fn panics_on_nan(b: &[u8]) -> fuzz::targets::Verdict {
    if b.windows(3).any(|w| w == b"nan") {
        panic!("a NaN reached the parser");
    }
    Ok(Accepted::No("refused".into()))
}

fn breaks_on_long(b: &[u8]) -> fuzz::targets::Verdict {
    if b.len() > 40 { Err(format!("accepted {} bytes", b.len())) } else { Ok(Accepted::Yes) }
}

#[test]
fn a_panic_and_a_broken_property_are_found_and_kept() {
    let t = Target {
        name: "nan",
        what: "panics on nan",
        corpus: || vec![b"v 1 2 3".to_vec()],
        tokens: &[],
        max_input: 64,
        memory_bound: 1 << 20,
        run: panics_on_nan,
    };
    let r = fuzz::run(&t, 5000, 3, None, |_| {});
    assert!(r.failed > 0, "no NaN made in 5000 inputs");
    assert!(r.failures[0].what.contains("a NaN reached the parser") && r.failures[0].what.contains("bounds.rs"));
    assert!(r.failures[0].input.windows(3).any(|w| w == b"nan"));
    assert_eq!(r.inputs, 5000);
    assert_eq!(r.failed + r.rejected, 5000);
    let t = Target { name: "long", run: breaks_on_long, ..t };
    let r = fuzz::run(&t, 5000, 3, None, |_| {});
    assert!(r.failed > 0 && r.accepted > 0, "{r:?}");
    assert!(r.failures.iter().all(|f| f.input.len() > 40));
}

#[test]
fn a_small_png_claiming_a_huge_image_is_refused_within_the_bound() {
    let png = fuzz::targets::huge_png();
    assert!(png.len() < 100);
    let image = fuzz::targets::all().into_iter().find(|t| t.name == "image").unwrap();
    let t = Target { corpus: || vec![fuzz::targets::huge_png()], ..image };
    // Run under the target's bound: past it the allocator would stop the test (it did, at
    // 1 GiB, before the header was checked).
    let r = fuzz::run(&t, 1, 1, None, |_| {});
    assert_eq!((r.rejected, r.failed), (1, 0), "{r:?}");
    assert!(r.sample_rejections[0].contains("16384 x 16384 is more than the 50 megapixels"), "{r:?}");
}
