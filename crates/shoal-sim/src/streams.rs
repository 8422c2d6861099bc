//! Seeded random streams, one per purpose and per actor: a stream is named by the run's seed, a
//! label and one or two ids, never by an index, so adding a vehicle leaves every other stream's
//! draws unchanged.

use rand_pcg::Pcg64Mcg;

/// SplitMix64's finaliser: a strong 64-bit mix.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The stream of `label` for `ids` (e.g. a link: sender then receiver) under `seed`.
pub(crate) fn stream(seed: u64, label: &str, ids: &[&str]) -> Pcg64Mcg {
    let (mut a, mut b) = (mix(seed ^ 0x5348_4f41_4c00_0001), mix(seed.rotate_left(17) ^ 0x5348_4f41_4c00_0002));
    let mut feed = |bytes: &[u8]| {
        for &c in bytes {
            a = mix(a ^ u64::from(c));
            b = mix(b.wrapping_add(u64::from(c)).rotate_left(29));
        }
        // A separator, so ("ab", "c") and ("a", "bc") differ.
        a = mix(a ^ 0xff);
        b = mix(b ^ 0xfe);
    };
    feed(label.as_bytes());
    for id in ids {
        feed(id.as_bytes());
    }
    Pcg64Mcg::new((u128::from(a) << 64) | u128::from(b | 1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_are_named_not_numbered() {
        let draw = |seed, label, ids: &[&str]| -> Vec<u64> {
            let mut r = stream(seed, label, ids);
            (0..4).map(|_| r.random::<u64>()).collect()
        };
        assert_eq!(draw(7, "link", &["a", "b"]), draw(7, "link", &["a", "b"]));
        assert_ne!(draw(7, "link", &["a", "b"]), draw(7, "link", &["b", "a"]));
        assert_ne!(draw(7, "link", &["ab", "c"]), draw(7, "link", &["a", "bc"]));
        assert_ne!(draw(7, "link", &["a", "b"]), draw(8, "link", &["a", "b"]));
        assert_ne!(draw(7, "link", &["a", "b"]), draw(7, "nav", &["a", "b"]));
    }
}
