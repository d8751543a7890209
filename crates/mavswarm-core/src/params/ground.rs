//! What the ground vehicles (rover and boat) share in their params: the
//! `[control]` table of ground gains ([`GroundGains`]) and its rules.

use crate::control::ground::GroundGains;
use crate::params::check::{self, ParamError, Rule};

/// The `[control]` checks of the ground gains (rover and boat), keys at
/// the prefix [`check_gains`] is given, in the order their failures are
/// reported. Every key is also in the ground-control range table
/// ([`crate::params::ranges::ground_control`]), checked after these (with
/// its own message, so these stay).
pub const GAIN_RULES: &[Rule<GroundGains>] = &[
    Rule::positive("", "rate_hz", |g| g.rate_hz),
    Rule::positive("", "cruise_speed_mps", |g| g.cruise_speed_mps),
    Rule::positive("", "speed_max_mps", |g| g.speed_max_mps),
    Rule::positive("", "decel_plan_mps2", |g| g.decel_plan_mps2),
    Rule::positive("", "speed_p", |g| g.speed_p),
    Rule::positive("", "heading_p", |g| g.heading_p),
    Rule::positive("", "yaw_rate_max_degps", |g| g.yaw_rate_max_degps),
    Rule::positive("", "yaw_rate_p", |g| g.yaw_rate_p),
    Rule::positive("", "lookahead_m", |g| g.lookahead_m),
    Rule::positive("", "accept_radius_m", |g| g.accept_radius_m),
    Rule::positive("", "corner_error_m", |g| g.corner_error_m),
    Rule::positive("", "station_p", |g| g.station_p),
    Rule::non_negative("", "speed_i", |g| g.speed_i),
    Rule::non_negative("", "yaw_rate_i", |g| g.yaw_rate_i),
    Rule::non_negative("", "lookahead_time_s", |g| g.lookahead_time_s),
    Rule::non_negative("", "station_i", |g| g.station_i),
    Rule::fails_if(
        "",
        "cruise_speed_mps",
        "expected at most speed_max_mps",
        |g| g.cruise_speed_mps > g.speed_max_mps,
    ),
];

/// Checks a `[control]` table of ground gains ([`GAIN_RULES`]).
///
/// # Errors
/// [`ParamError`] naming the key.
pub fn check_gains(prefix: &str, g: &GroundGains) -> Result<(), ParamError> {
    check::run(prefix, g, GAIN_RULES)
}
