//! A hasher for maps keyed by small dense indices (reflector numbers).
//!
//! One multiplication by 2⁶⁴/φ (Fibonacci hashing: Knuth, "The Art of Computer Programming", vol. 3,
//! Sec. 6.4) spreads consecutive indices over the table. The keys come from the world, not from an
//! adversary, so SipHash's protection against chosen keys buys nothing here, and it costs most of a
//! lookup.

use std::hash::{BuildHasherDefault, Hasher};

/// 2⁶⁴ divided by the golden ratio, odd.
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// See the module documentation.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct IndexHasher(u64);

/// Builds [`IndexHasher`]s, for `HashMap<_, _, BuildIndexHasher>`.
pub(crate) type BuildIndexHasher = BuildHasherDefault<IndexHasher>;

impl Hasher for IndexHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ u64::from(b)).wrapping_mul(GOLDEN);
        }
    }

    fn write_u32(&mut self, i: u32) {
        self.0 = (self.0 ^ u64::from(i)).wrapping_mul(GOLDEN);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    #[test]
    fn a_map_with_it_holds_what_was_put() {
        let mut map: HashMap<u32, u32, BuildIndexHasher> = HashMap::default();
        for i in 0..10_000 {
            map.insert(i * 3, i);
        }
        assert_eq!(map.len(), 10_000);
        assert!((0..10_000).all(|i| map.get(&(i * 3)) == Some(&i)));
        assert_eq!(map.get(&1), None);
    }
}
