//! Fixed-size arrays read exactly: `position-m = [1, 2, 3, 4]` is an error ("invalid length 4,
//! expected 3 elements"), not the first three. (toml's deserializer hands a fixed-size array
//! only the elements it asks for and drops the rest.)

use serde::de::{Deserialize, Deserializer, Error};

/// An array of exactly `N`.
struct Exact<T, const N: usize>([T; N]);

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Exact<T, N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<T>::deserialize(d)?;
        let len = v.len();
        let expected = format!("{N} elements");
        v.try_into().map(Exact).map_err(|_| D::Error::invalid_length(len, &expected.as_str()))
    }
}

/// `[T; N]`, exactly.
pub(crate) fn array<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(d: D) -> Result<[T; N], D::Error> {
    Exact::deserialize(d).map(|e| e.0)
}

/// `Option<[T; N]>`, exactly (with `#[serde(default)]` for a missing key).
pub(crate) fn option<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(
    d: D,
) -> Result<Option<[T; N]>, D::Error> {
    Option::<Exact<T, N>>::deserialize(d).map(|o| o.map(|e| e.0))
}

/// `Vec<[T; N]>`, each exactly.
pub(crate) fn vec<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(
    d: D,
) -> Result<Vec<[T; N]>, D::Error> {
    Vec::<Exact<T, N>>::deserialize(d).map(|v| v.into_iter().map(|e| e.0).collect())
}

#[cfg(test)]
mod tests {
    #[derive(Debug, serde::Deserialize)]
    struct T {
        #[serde(deserialize_with = "super::array")]
        a: [f64; 3],
        #[serde(default, deserialize_with = "super::option")]
        b: Option<[f64; 2]>,
        #[serde(deserialize_with = "super::vec")]
        c: Vec<[String; 2]>,
    }

    #[test]
    fn only_the_exact_length_is_read() {
        let ok: T = toml::from_str("a = [1, 2, 3]\nc = [[\"x\", \"y\"]]").expect("exact");
        assert_eq!((ok.a, ok.b, ok.c.len()), ([1.0, 2.0, 3.0], None, 1));
        for bad in ["a = [1, 2, 3, 4]\nc = []", "a = [1, 2]\nc = []", "a = [1, 2, 3]\nb = [1, 2, 3]\nc = []"] {
            let e = toml::from_str::<T>(bad).expect_err(bad).to_string();
            assert!(e.contains("invalid length"), "{bad}: {e}");
        }
        let e = toml::from_str::<T>("a = [1, 2, 3]\nc = [[\"x\", \"y\", \"z\"]]").expect_err("3 ends").to_string();
        assert!(e.contains("invalid length 3, expected 2 elements"), "{e}");
    }
}
