//! Plain words in messages: counts with their noun in the right number.

/// `n` and `noun`, plural unless `n` is 1: `1 vehicle`, `3 vehicles`
/// (the plural adds an `s`, which serves every noun the messages use).
///
/// ```
/// assert_eq!(mavswarm::text::count(1_u32, "vehicle"), "1 vehicle");
/// assert_eq!(mavswarm::text::count(0_u32, "run"), "0 runs");
/// ```
pub fn count(n: impl Into<u64>, noun: &str) -> String {
    let n = n.into();
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// [`count`] of a `usize`.
pub fn count_of(n: usize, noun: &str) -> String {
    count(n as u64, noun)
}
