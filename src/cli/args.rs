//! Value parsers for the command line's numbers: clap's built-in ones
//! answer in Rust's words (`invalid digit found in string`, `invalid float
//! literal`); these say what the flag takes. Negative numbers are read as
//! values (`--duration -5`) so that the range check answers them.

/// A number (`--duration`, `--speed`, `--seconds`).
pub(crate) fn number(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| "expected a number".to_string())
}

/// A whole number ≥ 0 that fits a `usize` (`--runs`, `--jobs`).
pub(crate) fn whole(s: &str) -> Result<usize, String> {
    s.trim()
        .parse::<usize>()
        .map_err(|_| "expected a whole number ≥ 0".to_string())
}

/// A whole number ≥ 0 that fits a `u64` (`--seed`).
pub(crate) fn whole_u64(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .map_err(|_| format!("expected a whole number from 0 to {}", u64::MAX))
}

/// A whole number ≥ 0 that fits a `u32` (`plot --width`).
pub(crate) fn whole_u32(s: &str) -> Result<u32, String> {
    s.trim()
        .parse::<u32>()
        .map_err(|_| format!("expected a whole number from 0 to {}", u32::MAX))
}

/// A UDP or TCP port, 0 … 65535 (`--control-port`, `view --port`).
pub(crate) fn port(s: &str) -> Result<u16, String> {
    s.trim()
        .parse::<u16>()
        .map_err(|_| "expected a port number from 0 to 65535".to_string())
}

/// `run --port-base`: a port within
/// [`mavswarm::scenario::ports::PORT_BASE_RANGE`].
pub(crate) fn port_base(s: &str) -> Result<u16, String> {
    let (lo, hi) = mavswarm::scenario::ports::PORT_BASE_RANGE;
    s.trim()
        .parse::<u16>()
        .ok()
        .filter(|p| (lo..=hi).contains(p))
        .ok_or_else(|| format!("expected a port number from {lo} to {hi} (default 14540, PX4's)"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_say_what_the_flag_takes() {
        assert_eq!(number("-5"), Ok(-5.0));
        assert_eq!(number("x").unwrap_err(), "expected a number");
        assert_eq!(whole("-1").unwrap_err(), "expected a whole number ≥ 0");
        assert_eq!(whole("12"), Ok(12));
        assert!(port("70000").unwrap_err().contains("0 to 65535"));
        assert!(port_base("80").unwrap_err().contains("1024 to 61000"));
        assert_eq!(port_base("24540"), Ok(24_540));
    }
}
