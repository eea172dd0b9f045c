//! Fixed-length arrays in configuration files, read strictly: serde's own arrays take the first
//! `N` values of a longer list and drop the rest without a word (`rotation_deg = [45, 0, 0, 9]`
//! was read as `[45, 0, 0]`). Use as `#[serde(deserialize_with = "geometry::exact::array")]`.

use serde::de::{Deserialize, Deserializer, Error};

/// Exactly `N` values, or an error naming the count found and the count wanted.
pub fn array<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    let values = Vec::<T>::deserialize(d)?;
    let len = values.len();
    values.try_into().map_err(|_| D::Error::invalid_length(len, &format!("exactly {N} values").as_str()))
}
