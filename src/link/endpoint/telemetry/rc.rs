//! RC input: RC_CHANNELS and RC_CHANNELS_RAW from the sticks or an
//! RC_CHANNELS_OVERRIDE in force, and how long an override holds.

use crate::link::dialect::*;
use crate::link::endpoint::Endpoint;
use crate::math::Real;
use crate::vehicle::Agent;

/// How long an RC_CHANNELS_OVERRIDE holds after the last one, s
/// (ArduPilot RC_OVERRIDE_TIME default 3 s).
pub const RC_OVERRIDE_TIME_S: Real = 3.0;

impl Endpoint {
    /// The RC input the vehicle reports, channels 1–18, µs (UINT16_MAX:
    /// none): an RC_CHANNELS_OVERRIDE in force, else the sticks (1–4
    /// roll, pitch with forward low as transmitters send channel 2,
    /// throttle, yaw) while fresh; and the channel count.
    fn rc_input(&self, agent: &Agent) -> ([u16; 18], u8) {
        let mut ch = [u16::MAX; 18];
        let mut count = 0u8;
        if let Some(s) = agent.sticks_fresh() {
            ch[0] = pwm(s.roll);
            ch[1] = pwm(-s.pitch);
            ch[2] = pwm(2.0 * s.throttle - 1.0);
            ch[3] = pwm(s.yaw);
            count = 4;
        }
        if self.rc_override_active(agent) {
            for (i, v) in self.rc_override.values.iter().enumerate() {
                if let Some(v) = v {
                    ch[i] = *v;
                    count = count.max(i as u8 + 1);
                }
            }
        }
        (ch, count)
    }

    /// RC_CHANNELS from [`Endpoint::rc_input`]: none (count 0, all
    /// UINT16_MAX) without sticks or overrides.
    pub(super) fn rc_channels(&self, agent: &Agent, t_ms: u32) -> MavMessage {
        let (c, count) = self.rc_input(agent);
        MavMessage::RC_CHANNELS(RC_CHANNELS_DATA {
            time_boot_ms: t_ms,
            chancount: count,
            chan1_raw: c[0],
            chan2_raw: c[1],
            chan3_raw: c[2],
            chan4_raw: c[3],
            chan5_raw: c[4],
            chan6_raw: c[5],
            chan7_raw: c[6],
            chan8_raw: c[7],
            chan9_raw: c[8],
            chan10_raw: c[9],
            chan11_raw: c[10],
            chan12_raw: c[11],
            chan13_raw: c[12],
            chan14_raw: c[13],
            chan15_raw: c[14],
            chan16_raw: c[15],
            chan17_raw: c[16],
            chan18_raw: c[17],
            rssi: u8::MAX,
        })
    }

    /// RC_CHANNELS_RAW, channels 1–8 of [`Endpoint::rc_input`], port 0 (as
    /// ArduPilot sends it for DroneKit and OSDs).
    pub(super) fn rc_channels_raw(&self, agent: &Agent, t_ms: u32) -> MavMessage {
        let (c, _) = self.rc_input(agent);
        MavMessage::RC_CHANNELS_RAW(RC_CHANNELS_RAW_DATA {
            time_boot_ms: t_ms,
            chan1_raw: c[0],
            chan2_raw: c[1],
            chan3_raw: c[2],
            chan4_raw: c[3],
            chan5_raw: c[4],
            chan6_raw: c[5],
            chan7_raw: c[6],
            chan8_raw: c[7],
            port: 0,
            rssi: u8::MAX,
        })
    }

    /// True while an RC_CHANNELS_OVERRIDE is in force.
    pub(in crate::link::endpoint) fn rc_override_active(&self, agent: &Agent) -> bool {
        let limit = RC_OVERRIDE_TIME_S * agent.input_time_scale();
        self.rc_override
            .time_s
            .is_some_and(|t| agent.time_s() - t <= limit)
            && self.rc_override.values.iter().any(Option::is_some)
    }

    /// Feeds the overridden sticks (channels 1–4) to the agent every tick
    /// while an override is in force, as the RC input it stands for.
    pub(super) fn rc_override_tick(&mut self, agent: &mut Agent) {
        if !self.rc_override_active(agent) {
            return;
        }
        let v = &self.rc_override.values;
        if v[..4].iter().all(Option::is_none) {
            return;
        }
        let axis = |i: usize, centre: f64| {
            v[i].map_or(centre, |p| {
                ((f64::from(p) - 1500.0) / 500.0).clamp(-1.0, 1.0)
            })
        };
        let throttle = v[2].map_or(0.5, |p| ((f64::from(p) - 1000.0) / 1000.0).clamp(0.0, 1.0));
        let _ = agent.command(crate::vehicle::Command::Sticks {
            roll: axis(0, 0.0),
            pitch: -axis(1, 0.0),
            throttle,
            yaw: axis(3, 0.0),
        });
    }
}

/// The PWM of a stick, µs: 1000..2000, 1500 centred.
fn pwm(v: f64) -> u16 {
    (1500.0 + 500.0 * v.clamp(-1.0, 1.0)).round() as u16
}
