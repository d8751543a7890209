//! What each slot of the parameter table reads from and writes to the
//! agent: its airframe parameters and the autopilot settings of its
//! config, in the flavor's units and codes. A value a parameter does not
//! take is refused and changes nothing.

use super::ParamServer;
use super::table::*;
use crate::link::flavor::Flavor;
use crate::link::ids::SystemId;
use crate::math::Real;
use crate::vehicle::{Agent, FailsafeAction, VehicleKind};

/// What a write to a slot needs to know of the vehicle besides the slot.
#[derive(Clone, Copy)]
struct SetCtx {
    flavor: Flavor,
    kind: VehicleKind,
    /// The fleet's first system ID and this vehicle's (FOLL_SYSID).
    first_sysid: SystemId,
    sysid: SystemId,
}

impl ParamServer {
    /// The value of entry `i`, in its wire units.
    pub(super) fn value(&self, agent: &Agent, i: usize) -> Real {
        let c = agent.config();
        let slot = self.slot(i);
        match slot {
            Slot::Airframe => self.airframe.get(i).copied().unwrap_or(f64::NAN),
            Slot::AirframeAlias(of, k) => self
                .airframe
                .get(usize::from(of))
                .map_or(f64::NAN, |v| v * k),
            Slot::TakeoffAlt(k) => c.takeoff_alt_m * k,
            Slot::RtlAlt(k) => c.rtl_alt_m * k,
            Slot::OffboardLoss => c.setpoint_timeout_s,
            Slot::DatalinkLossTimeout => c.datalink_loss_timeout_s,
            Slot::DatalinkLossAction => {
                Real::from(self.flavor.datalink_loss_code(c.datalink_loss_action))
            }
            Slot::DisarmPreflight => c.disarm_preflight_s,
            Slot::DisarmLand => c.disarm_land_s,
            Slot::Descent(f, k) => k * descent_value(&c.descent, f),
            Slot::StickLossTimeout => c.stick_loss_timeout_s,
            Slot::StickLossAction => Real::from(self.flavor.stick_loss_code(c.stick_loss_action)),
            Slot::FailureInjection => Real::from(u8::from(c.failure_injection)),
            Slot::MotorFailureAction => Real::from(motor_failure_code(c.motor_failure_action)),
            Slot::Follow(f) => follow_value(&c.follow, f, self.first_sysid),
            Slot::FenceAction(code) => {
                if self.flavor.fence_action(code) == Some(c.fence.action) {
                    code
                } else {
                    Real::from(self.flavor.fence_action_code(c.fence.action))
                }
            }
            Slot::FenceEnable => Real::from(u8::from(c.fence.enabled)),
            Slot::FenceAltMax => c.fence.max_alt_m.unwrap_or(0.0),
            Slot::BatteryThreshold(_)
            | Slot::Px4LowBatAct(_)
            | Slot::ApBatteryAct(..)
            | Slot::BatteryCapacity
            | Slot::BatteryCells => battery_value(agent, slot),
            Slot::PositionLossDelay => c.position_loss_timeout_s,
            // 3 (Land even in Stabilize) reads back as set.
            Slot::EkfAction(code)
                if code == 3.0 && c.position_loss_action == FailsafeAction::Land =>
            {
                code
            }
            Slot::EkfAction(_) => ekf_action_code(c.position_loss_action),
            Slot::Local(v) => v,
            Slot::SysId => Real::from(self.sysid.get()),
        }
    }

    /// Stores `v` in entry `i`; false (nothing changes) for a value the
    /// parameter does not take.
    pub(super) fn set(&mut self, agent: &mut Agent, i: usize, v: Real) -> bool {
        if !v.is_finite() {
            return false;
        }
        // A bound sent as REAL32 may arrive just outside it.
        const F32_EPS: Real = f32::EPSILON as Real;
        if let Some((lo, hi)) = self.table.entries[i].range
            && !(lo - lo.abs() * F32_EPS..=hi + hi.abs() * F32_EPS).contains(&v)
        {
            return false;
        }
        let airframe = match self.slot(i) {
            Slot::Airframe => Some((i, v)),
            Slot::AirframeAlias(of, k) => Some((usize::from(of), v / k)),
            _ => None,
        };
        if let Some((of, v)) = airframe {
            return self.set_airframe(agent, of, v);
        }
        let ctx = SetCtx {
            flavor: self.flavor,
            kind: agent.kind(),
            first_sysid: self.first_sysid,
            sysid: self.sysid,
        };
        let k = i - self.airframe.len();
        set_local(&mut self.local[k], agent, v, ctx)
    }

    /// Sets airframe parameter `of` to `v` and refreshes the cached values
    /// (a set can change derived values of others).
    fn set_airframe(&mut self, agent: &mut Agent, of: usize, v: Real) -> bool {
        let ok = agent.set_airframe_param(&self.table.entries[of].name, v);
        if ok {
            // One pass: a set can change derived values of others.
            for (k, (_, _, x)) in agent.airframe_params().into_iter().enumerate() {
                if let Some(c) = self.airframe.get_mut(k) {
                    *c = x;
                }
            }
        }
        ok
    }
}

/// A descent profile field, m/s or m.
fn descent_value(d: &crate::vehicle::DescentProfile, f: DescentField) -> Real {
    match f {
        DescentField::Fast => d.fast_mps,
        DescentField::LandHigh => d.land_high_mps,
        DescentField::SlowFrom => d.slow_from_m,
        DescentField::SlowAt => d.slow_at_m,
        DescentField::Slow => d.slow_mps,
    }
}

/// A follow setting in its parameter's units (FOLL_SYSID: the followed
/// vehicle's system ID, 0 for none).
fn follow_value(fc: &crate::vehicle::FollowConfig, f: FollowField, first_sysid: SystemId) -> Real {
    match f {
        FollowField::Height => fc.height_m,
        FollowField::Distance => fc.distance_m,
        FollowField::AngleDeg => fc.angle_rad.to_degrees(),
        FollowField::Responsiveness => fc.responsiveness,
        FollowField::Enable => Real::from(u8::from(fc.enabled)),
        FollowField::Offset(k) => fc.offset_ned_m.map_or(0.0, |o| o[k]),
        FollowField::Sysid => fc
            .index
            .map_or(0.0, |i| (i + usize::from(first_sysid.get())) as Real),
    }
}

/// A battery slot's value: a failsafe threshold, the flavor's failsafe
/// action code (the code set reads back while it means the action in
/// force), or the pack.
fn battery_value(agent: &Agent, slot: Slot) -> Real {
    let c = agent.config();
    match slot {
        Slot::BatteryThreshold(f) => *battery_field(&mut c.battery_failsafe.clone(), f),
        Slot::Px4LowBatAct(code) => {
            let now = Flavor::px4_low_bat_code(&c.battery_failsafe);
            // 1 (PX4's old Return) reads back as set.
            if code == 1.0 && now == 3 {
                code
            } else {
                Real::from(now)
            }
        }
        Slot::ApBatteryAct(critical, code) => {
            let fs = &c.battery_failsafe;
            let action = if critical {
                fs.critical_action
            } else {
                fs.low_action
            };
            if Flavor::ardupilot_battery_action(agent.kind(), code) == Some(action) {
                code
            } else {
                ap_battery_code(agent, critical)
            }
        }
        Slot::BatteryCapacity => agent.battery().pack.capacity_mah,
        Slot::BatteryCells => Real::from(agent.battery().pack.cells),
        _ => unreachable!("only battery slots"),
    }
}

/// Stores `v` in an autopilot (non-airframe) slot; false (nothing
/// changes) for a value it does not take.
fn set_local(slot: &mut Slot, agent: &mut Agent, v: Real, ctx: SetCtx) -> bool {
    let SetCtx { flavor, kind, .. } = ctx;
    let c = agent.config_mut();
    match slot {
        Slot::Airframe | Slot::AirframeAlias(..) => unreachable!("handled above"),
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
        Slot::Descent(f, k) => set_descent(&mut c.descent, *f, v / *k, flavor),
        Slot::StickLossTimeout if v > 0.0 => c.stick_loss_timeout_s = v,
        Slot::StickLossAction => match flavor.stick_loss_action(v) {
            Some(a) if a.possible_for(kind) => c.stick_loss_action = a,
            _ => return false,
        },
        Slot::FailureInjection if v.fract() == 0.0 => c.failure_injection = v >= 0.5,
        Slot::MotorFailureAction => match motor_failure_action(v) {
            Some(a) if a.possible_for(kind) => c.motor_failure_action = a,
            _ => return false,
        },
        Slot::Follow(f) => return set_follow(&mut c.follow, *f, v, ctx),
        Slot::FenceAction(code) => match flavor.fence_action(v) {
            Some(a) => {
                c.fence.action = a;
                *code = v;
            }
            None => return false,
        },
        Slot::FenceEnable if v.fract() == 0.0 => c.fence.enabled = v >= 0.5,
        Slot::FenceAltMax => c.fence.max_alt_m = (v > 0.0).then_some(v),
        Slot::BatteryThreshold(f) => *battery_field(&mut c.battery_failsafe, *f) = v,
        Slot::Px4LowBatAct(code) => {
            if v.fract() != 0.0 || !Flavor::px4_set_low_bat(&mut c.battery_failsafe, v) {
                return false;
            }
            *code = v;
        }
        Slot::ApBatteryAct(critical, code) => {
            match Flavor::ardupilot_battery_action(kind, v) {
                Some(a) if *critical => c.battery_failsafe.critical_action = a,
                Some(a) => c.battery_failsafe.low_action = a,
                None => return false,
            }
            *code = v;
        }
        // Read-only: the pack is set in the params file; the value in
        // force is accepted (a client writing back what it read).
        Slot::BatteryCapacity => return v == agent.battery().pack.capacity_mah.round(),
        Slot::BatteryCells => return v == Real::from(agent.battery().pack.cells),
        Slot::PositionLossDelay => c.position_loss_timeout_s = v,
        Slot::EkfAction(code) if v.fract() == 0.0 => {
            c.position_loss_action = if v == 2.0 {
                FailsafeAction::Hold
            } else {
                FailsafeAction::Land
            };
            *code = v;
        }
        Slot::Local(x) => *x = v,
        _ => return false,
    }
    true
}

/// Sets a descent profile field (m/s or m). ArduPilot's one altitude
/// (LAND_ALT_LOW) is both ends of the slowdown: a step from fast to slow.
fn set_descent(d: &mut crate::vehicle::DescentProfile, f: DescentField, v: Real, flavor: Flavor) {
    match f {
        DescentField::Fast => d.fast_mps = v,
        DescentField::LandHigh => d.land_high_mps = v,
        DescentField::SlowFrom if flavor == Flavor::Ardupilot => {
            d.slow_from_m = v;
            d.slow_at_m = v;
        }
        DescentField::SlowFrom => d.slow_from_m = v,
        DescentField::SlowAt => d.slow_at_m = v,
        DescentField::Slow => d.slow_mps = v,
    }
}

/// Sets a follow setting; false for a value it does not take (FOLL_SYSID:
/// not a whole number, below the fleet's first system ID, or this
/// vehicle's own).
fn set_follow(fc: &mut crate::vehicle::FollowConfig, f: FollowField, v: Real, ctx: SetCtx) -> bool {
    match f {
        FollowField::Height => fc.height_m = v,
        FollowField::Distance => fc.distance_m = v,
        FollowField::AngleDeg => fc.angle_rad = v.to_radians(),
        FollowField::Responsiveness => fc.responsiveness = v,
        FollowField::Enable if v.fract() == 0.0 => fc.enabled = v >= 0.5,
        FollowField::Offset(k) => {
            fc.offset_ned_m
                .get_or_insert_with(crate::math::Vector3::zeros)[k] = v;
        }
        FollowField::Sysid if v.fract() == 0.0 => {
            let first = Real::from(ctx.first_sysid.get());
            fc.index = if v < 0.5 {
                None
            } else if v >= first && v != Real::from(ctx.sysid.get()) {
                Some((v - first) as usize)
            } else {
                return false;
            };
        }
        _ => return false,
    }
    true
}
