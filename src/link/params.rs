//! The MAVLink parameter protocol of one vehicle: the airframe parameters of
//! the agent plus the autopilot parameters clients themselves read, per
//! flavor. Integers travel bytewise in the float under PX4 and C-cast under
//! ArduPilot; the PARAM_VALUE echo carries the stored name, type and value.

use mavlink::MavHeader;

use crate::link::dialect::*;
use crate::link::endpoint::LinkSel;
use crate::link::flavor::Flavor;
use crate::math::Real;
use crate::vehicle::Agent;

/// Where a parameter's value lives.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Slot {
    /// An airframe parameter of the agent (by name).
    Airframe,
    /// `AgentConfig::takeoff_alt_m`, scaled (1 = m, 100 = cm).
    TakeoffAlt(Real),
    /// `AgentConfig::rtl_alt_m`, scaled.
    RtlAlt(Real),
    /// `AgentConfig::setpoint_timeout_s`.
    OffboardLoss,
    /// `AgentConfig::datalink_loss_timeout_s`.
    DatalinkLossTimeout,
    /// `AgentConfig::datalink_loss_action`, numbered per flavor.
    DatalinkLossAction,
    /// `AgentConfig::disarm_preflight_s`.
    DisarmPreflight,
    /// `AgentConfig::disarm_land_s`.
    DisarmLand,
    /// A value kept here (identity, arming checks…).
    Local(Real),
}

#[derive(Debug, Clone)]
struct Entry {
    name: String,
    kind: MavParamType,
    slot: Slot,
}

/// The parameter table and protocol of one vehicle.
#[derive(Debug, Clone)]
pub struct ParamServer {
    flavor: Flavor,
    entries: Vec<Entry>,
}

fn int_type(flavor: Flavor, ardupilot: MavParamType) -> MavParamType {
    match flavor {
        // PX4 has only INT32 and REAL32.
        Flavor::Px4 => MavParamType::MAV_PARAM_TYPE_INT32,
        Flavor::Ardupilot => ardupilot,
    }
}

impl ParamServer {
    /// The table of `agent` under `flavor`, with indices stable for the run.
    pub fn new(agent: &Agent, flavor: Flavor, sysid: u8) -> Self {
        let real = MavParamType::MAV_PARAM_TYPE_REAL32;
        let mut entries: Vec<Entry> = agent
            .airframe_params()
            .into_iter()
            .map(|(name, int, _)| Entry {
                name: name.to_string(),
                kind: if int {
                    int_type(flavor, MavParamType::MAV_PARAM_TYPE_INT32)
                } else {
                    real
                },
                slot: Slot::Airframe,
            })
            .collect();
        let e = |name: &str, kind: MavParamType, slot: Slot| Entry {
            name: name.to_string(),
            kind,
            slot,
        };
        match flavor {
            Flavor::Px4 => entries.extend([
                e(
                    "MAV_SYS_ID",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::Local(f64::from(sysid)),
                ),
                e("MIS_TAKEOFF_ALT", real, Slot::TakeoffAlt(1.0)),
                e("RTL_RETURN_ALT", real, Slot::RtlAlt(1.0)),
                e(
                    "SYS_FAILURE_EN",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::Local(0.0),
                ),
                e("COM_OF_LOSS_T", real, Slot::OffboardLoss),
                // INT32 in PX4 (whole seconds), unlike COM_OF_LOSS_T.
                e(
                    "COM_DL_LOSS_T",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::DatalinkLossTimeout,
                ),
                e(
                    "NAV_DLL_ACT",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::DatalinkLossAction,
                ),
                e("COM_DISARM_PRFLT", real, Slot::DisarmPreflight),
                e("COM_DISARM_LAND", real, Slot::DisarmLand),
            ]),
            Flavor::Ardupilot => entries.extend([
                e(
                    "SYSID_THISMAV",
                    MavParamType::MAV_PARAM_TYPE_INT16,
                    Slot::Local(f64::from(sysid)),
                ),
                e(
                    "ARMING_CHECK",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::Local(1.0),
                ),
                e(
                    "RTL_ALT",
                    MavParamType::MAV_PARAM_TYPE_INT32,
                    Slot::RtlAlt(100.0),
                ),
                e("PILOT_TKOFF_ALT", real, Slot::TakeoffAlt(100.0)),
                e("GUID_TIMEOUT", real, Slot::OffboardLoss),
                e(
                    "FS_GCS_ENABLE",
                    MavParamType::MAV_PARAM_TYPE_INT8,
                    Slot::DatalinkLossAction,
                ),
                e("FS_GCS_TIMEOUT", real, Slot::DatalinkLossTimeout),
                e(
                    "DISARM_DELAY",
                    MavParamType::MAV_PARAM_TYPE_INT8,
                    Slot::DisarmPreflight,
                ),
            ]),
        }
        Self { flavor, entries }
    }

    /// Number of parameters.
    pub fn count(&self) -> usize {
        self.entries.len()
    }

    fn value(&self, agent: &Agent, i: usize) -> Real {
        let e = &self.entries[i];
        let c = agent.config();
        match e.slot {
            Slot::Airframe => agent
                .airframe_params()
                .into_iter()
                .find(|(n, _, _)| *n == e.name)
                .map_or(f64::NAN, |(_, _, v)| v),
            Slot::TakeoffAlt(k) => c.takeoff_alt_m * k,
            Slot::RtlAlt(k) => c.rtl_alt_m * k,
            Slot::OffboardLoss => c.setpoint_timeout_s,
            Slot::DatalinkLossTimeout => c.datalink_loss_timeout_s,
            Slot::DatalinkLossAction => {
                Real::from(self.flavor.datalink_loss_code(c.datalink_loss_action))
            }
            Slot::DisarmPreflight => c.disarm_preflight_s,
            Slot::DisarmLand => c.disarm_land_s,
            Slot::Local(v) => v,
        }
    }

    /// Stores `v` in entry `i`; false (nothing changes) for a value the
    /// parameter does not take.
    fn set(&mut self, agent: &mut Agent, i: usize, v: Real) -> bool {
        let name = self.entries[i].name.clone();
        let kind = agent.kind();
        let flavor = self.flavor;
        let c = agent.config_mut();
        match &mut self.entries[i].slot {
            Slot::Airframe => return agent.set_airframe_param(&name, v),
            Slot::TakeoffAlt(k) if v > 0.0 => c.takeoff_alt_m = v / *k,
            Slot::RtlAlt(k) if v > 0.0 => c.rtl_alt_m = v / *k,
            Slot::OffboardLoss if v > 0.0 => c.setpoint_timeout_s = v,
            Slot::DatalinkLossTimeout if v > 0.0 => c.datalink_loss_timeout_s = v,
            Slot::DatalinkLossAction => match flavor.datalink_loss_action(v) {
                Some(a) if a.possible_for(kind) => c.datalink_loss_action = a,
                _ => return false,
            },
            Slot::DisarmPreflight => c.disarm_preflight_s = v,
            Slot::DisarmLand => c.disarm_land_s = v,
            Slot::Local(x) => *x = v,
            _ => return false,
        }
        true
    }

    /// The float that carries `v` of `kind` on the wire under this flavor.
    pub fn encode(&self, kind: MavParamType, v: Real) -> f32 {
        if kind == MavParamType::MAV_PARAM_TYPE_REAL32 {
            return v as f32;
        }
        match self.flavor {
            Flavor::Px4 => f32::from_bits(v.round() as i32 as u32),
            Flavor::Ardupilot => v.round() as f32,
        }
    }

    /// The value a wire float of `kind` carries under this flavor.
    pub fn decode(&self, kind: MavParamType, wire: f32) -> Real {
        if kind == MavParamType::MAV_PARAM_TYPE_REAL32 {
            return f64::from(wire);
        }
        match self.flavor {
            Flavor::Px4 => f64::from(wire.to_bits() as i32),
            Flavor::Ardupilot => f64::from(wire),
        }
    }

    fn param_value(&self, agent: &Agent, i: usize) -> MavMessage {
        let e = &self.entries[i];
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: self.encode(e.kind, self.value(agent, i)),
            param_count: self.entries.len() as u16,
            param_index: i as u16,
            param_id: e.name.as_str().into(),
            param_type: e.kind,
        })
    }

    fn find(&self, id: &mavlink::types::CharArray<16>) -> Option<usize> {
        let name = id.to_str().ok()?;
        self.entries.iter().position(|e| e.name == name)
    }

    fn error(id: &mavlink::types::CharArray<16>, index: i16, to: &MavHeader) -> MavMessage {
        MavMessage::PARAM_ERROR(PARAM_ERROR_DATA {
            param_index: index,
            target_system: to.system_id as u8,
            target_component: to.component_id,
            param_id: *id,
            error: MavParamError::MAV_PARAM_ERROR_DOES_NOT_EXIST,
        })
    }

    /// Handles a parameter message; returns false when `msg` is not one.
    pub fn handle(
        &mut self,
        agent: &mut Agent,
        header: &MavHeader,
        msg: &MavMessage,
        reply: LinkSel,
        out: &mut Vec<(LinkSel, MavMessage)>,
    ) -> bool {
        match msg {
            MavMessage::PARAM_REQUEST_LIST(_) => {
                for i in 0..self.entries.len() {
                    out.push((reply, self.param_value(agent, i)));
                }
            }
            MavMessage::PARAM_REQUEST_READ(r) => {
                let i = if r.param_index >= 0 {
                    Some(r.param_index as usize).filter(|&i| i < self.entries.len())
                } else {
                    self.find(&r.param_id)
                };
                match i {
                    Some(i) => out.push((reply, self.param_value(agent, i))),
                    None => out.push((reply, Self::error(&r.param_id, r.param_index, header))),
                }
            }
            MavMessage::PARAM_SET(s) => match self.find(&s.param_id) {
                Some(i) => {
                    // Decode with the stored type (a client may send the
                    // type it learned, or a generic one).
                    let kind = self.entries[i].kind;
                    let v = self.decode(
                        if s.param_type == kind {
                            kind
                        } else {
                            s.param_type
                        },
                        s.param_value,
                    );
                    if v.is_finite() {
                        self.set(agent, i, v);
                    }
                    // The echo carries what is now stored: the new value,
                    // or the old one when the value was refused.
                    out.push((LinkSel::Both, self.param_value(agent, i)));
                }
                None => out.push((reply, Self::error(&s.param_id, -1, header))),
            },
            _ => return false,
        }
        true
    }
}
