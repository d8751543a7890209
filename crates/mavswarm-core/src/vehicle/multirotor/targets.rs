//! The mode logic of the multirotor: what each flight mode asks of the
//! autopilot (a position, velocity and yaw target, or an attitude from
//! the sticks).

use super::*;
use crate::vehicle::Orbit;
use crate::vehicle::agent::Nav;

impl MultirotorBody {
    /// The autopilot's target in the current flight mode.
    pub(super) fn target(&self, core: &mut Core) -> McTarget {
        // Where the autopilot believes it is.
        let pos = self.state.body.pos_ned_m + core.nav_error_ned_m;
        let nav = core.nav;
        match core.mode {
            FlightMode::Takeoff => McTarget {
                speed_up_max_mps: Some(self.ctrl.gains.takeoff_speed_mps),
                ..hold_at(&nav, nav.takeoff_target_ned_m)
            },
            FlightMode::Mission if nav.mission_takeoff => McTarget {
                speed_up_max_mps: Some(self.ctrl.gains.takeoff_speed_mps),
                ..hold_at(&nav, nav.takeoff_target_ned_m)
            },
            FlightMode::Land => land_at(nav.hold_pos_ned_m, nav.hold_yaw_rad, self.descent(core)),
            FlightMode::Guided => Self::guided_target(core, &pos),
            FlightMode::ReturnToLaunch if nav.base_index.is_some() && core.base.is_some() => {
                let base = core.base.expect("checked");
                self.base_target(core, &base)
            }
            FlightMode::ReturnToLaunch => self.rtl_target(core, &pos),
            FlightMode::PosHold | FlightMode::AltHold => self.stick_target(core),
            FlightMode::Orbit if nav.orbit.is_some() => {
                Self::orbit_target(core, &pos, &nav.orbit.expect("checked"))
            }
            FlightMode::Follow => self.follow_target(core),
            _ => hold_at(&nav, nav.hold_pos_ned_m),
        }
    }

    /// Guided: the setpoint as the client sent it; ArduPilot's go-to (with
    /// `AgentConfig::guided_like_auto`) at the cruise speed, facing its
    /// target. `pos` is where the autopilot believes it is.
    fn guided_target(core: &mut Core, pos: &Vector3) -> McTarget {
        let nav = core.nav;
        let sp = nav.setpoint;
        let mut t = McTarget {
            pos_ned_m: sp.pos_ned_m,
            vel_ned_mps: sp.vel_ned_mps,
            yaw_rad: sp.yaw_rad,
            yaw_rate_radps: sp.yaw_rate_radps,
            ..McTarget::default()
        };
        if core.config.guided_like_auto
            && let [Some(n), Some(e), _] = sp.pos_ned_m
        {
            // ArduCopter: a go-to flies at WPNAV_SPEED (DO_CHANGE_SPEED
            // sets it) and, without a heading, turns to face its
            // target (WP_YAW_BEHAVIOR 2) until within 2 m.
            t.speed_xy_max_mps = nav.cruise_speed_mps;
            if sp.yaw_rad.is_none() && sp.yaw_rate_radps.is_none() {
                let (dn, de) = (n - pos.x, e - pos.y);
                if dn.hypot(de) > GUIDED_YAW_MIN_DIST_M {
                    core.nav.hold_yaw_rad = de.atan2(dn);
                }
                t.yaw_rad = Some(core.nav.hold_yaw_rad);
            }
        }
        t
    }

    /// Return to launch (home, or the rally point RTL chose): climb or
    /// sink to the return altitude, fly over the point, land. `pos` is
    /// where the autopilot believes it is.
    fn rtl_target(&self, core: &mut Core, pos: &Vector3) -> McTarget {
        let nav = core.nav;
        let home = nav.rtl_point_ned_m.unwrap_or(nav.home_ned_m);
        let rtl_z = (home.z - core.config.rtl_alt_m).min(nav.hold_pos_ned_m.z);
        match nav.rtl_phase {
            0 => {
                if (pos.z - rtl_z).abs() < 0.5 {
                    core.nav.rtl_phase = 1;
                }
                hold_at(
                    &nav,
                    Vector3::new(nav.hold_pos_ned_m.x, nav.hold_pos_ned_m.y, rtl_z),
                )
            }
            1 => {
                let target = Vector3::new(home.x, home.y, rtl_z);
                if (pos - target).xy().norm() < 1.0 {
                    core.nav.rtl_phase = 2;
                }
                hold_at(&nav, target)
            }
            _ => land_at(home, nav.hold_yaw_rad, self.descent(core)),
        }
    }

    /// Orbit: the point on the circle ahead of the vehicle with the
    /// circle's velocity as feed-forward, and the yaw the orbit asks for.
    /// `pos` is where the autopilot believes it is.
    fn orbit_target(core: &Core, pos: &Vector3, o: &Orbit) -> McTarget {
        let nav = &core.nav;
        let c = o.centre_ned_m;
        let p = orbit_point(
            [c.x, c.y],
            o.radius_m,
            o.speed_mps,
            [pos.x, pos.y],
            ORBIT_LAG_S,
        );
        let (yaw_rad, yaw_rate_radps) = match o.yaw {
            OrbitYaw::TowardsCentre => (Some(p.bearing_to_centre_rad), None),
            OrbitYaw::Initial => (Some(nav.hold_yaw_rad), None),
            OrbitYaw::Tangent => (Some(p.course_rad), None),
            OrbitYaw::Uncontrolled => (None, Some(0.0)),
            OrbitYaw::Sticks => (
                None,
                Some(Sticks::shaped(core.sticks().yaw) * STICK_YAW_RATE_RADPS),
            ),
        };
        McTarget {
            pos_ned_m: [Some(p.pos_ne_m[0]), Some(p.pos_ne_m[1]), Some(c.z)],
            vel_ned_mps: [Some(p.vel_ne_mps[0]), Some(p.vel_ne_mps[1]), None],
            yaw_rad,
            yaw_rate_radps,
            speed_xy_max_mps: Some(o.speed_mps * 1.5 + 1.0),
            ..McTarget::default()
        }
    }

    /// The descent speed of LAND and RTL at the current height over the
    /// ground (`AgentConfig::descent`), m/s.
    fn descent(&self, core: &Core) -> Real {
        let height = self.ground_down_m - self.state.body.pos_ned_m.z;
        core.config.descent.speed_at(height)
    }

    /// Position control (PX4 POSCTL, ArduPilot LOITER and POSHOLD) and
    /// altitude control (ALTCTL, ALT_HOLD): the sticks give the horizontal
    /// velocity (body frame), the climb rate and the yaw rate; centred,
    /// the vehicle brakes and holds where it stopped (altitude control
    /// holds the altitude and stops, but keeps no horizontal position).
    fn stick_target(&self, core: &mut Core) -> McTarget {
        // Where the autopilot believes it is.
        let pos = self.state.body.pos_ned_m + core.nav_error_ned_m;
        let vel = self.state.body.vel_ned_mps();
        let st = core.sticks();
        let yaw = self.state.body.attitude().euler_angles().2;
        let (fwd, right) = (Sticks::shaped(st.pitch), Sticks::shaped(st.roll));
        let climb = st.climb();
        let yaw_in = Sticks::shaped(st.yaw);
        let nav = &mut core.nav;
        let mut t = McTarget::default();
        if fwd != 0.0 || right != 0.0 {
            let v = rot_z(Vector3::new(fwd, right, 0.0) * STICK_SPEED_XY_MPS, yaw);
            t.vel_ned_mps[0] = Some(v.x);
            t.vel_ned_mps[1] = Some(v.y);
            nav.hold_pos_ned_m.x = pos.x;
            nav.hold_pos_ned_m.y = pos.y;
        } else if core.mode == FlightMode::AltHold || vel.xy().norm() > STICK_BRAKE_DONE_MPS {
            t.vel_ned_mps[0] = Some(0.0);
            t.vel_ned_mps[1] = Some(0.0);
            nav.hold_pos_ned_m.x = pos.x;
            nav.hold_pos_ned_m.y = pos.y;
        } else {
            t.pos_ned_m[0] = Some(nav.hold_pos_ned_m.x);
            t.pos_ned_m[1] = Some(nav.hold_pos_ned_m.y);
        }
        if climb != 0.0 {
            t.vel_ned_mps[2] = Some(-climb * STICK_CLIMB_MPS);
            nav.hold_pos_ned_m.z = pos.z;
        } else {
            t.pos_ned_m[2] = Some(nav.hold_pos_ned_m.z);
        }
        if yaw_in != 0.0 {
            t.yaw_rate_radps = Some(yaw_in * STICK_YAW_RATE_RADPS);
            nav.hold_yaw_rad = yaw;
        } else {
            t.yaw_rad = Some(nav.hold_yaw_rad);
        }
        t
    }

    /// Follow mode: a point at the follow offset from the target (PX4:
    /// distance and angle from the target's heading at a height above home;
    /// ArduPilot: a NED offset), with the target's velocity as feed-forward,
    /// facing the target. Without a target, hold.
    fn follow_target(&self, core: &mut Core) -> McTarget {
        // Where the autopilot believes it is.
        let pos = self.state.body.pos_ned_m + core.nav_error_ned_m;
        let nav = core.nav;
        let Some(tg) = core.follow_target() else {
            return McTarget {
                pos_ned_m: [
                    Some(nav.hold_pos_ned_m.x),
                    Some(nav.hold_pos_ned_m.y),
                    Some(nav.hold_pos_ned_m.z),
                ],
                yaw_rad: Some(nav.hold_yaw_rad),
                ..McTarget::default()
            };
        };
        let f = core.config.follow;
        let goal = match nav.follow_offset_ned_m {
            Some(o) => tg.pos_ned_m + o,
            None => {
                let v = tg.vel_ned_mps.xy();
                // The target's heading from its velocity; standing still,
                // keep the bearing the vehicle has from it.
                let bearing = if v.norm() > 0.3 {
                    v.y.atan2(v.x) + f.angle_rad
                } else {
                    let d = (pos - tg.pos_ned_m).xy();
                    if d.norm() > 0.1 {
                        d.y.atan2(d.x)
                    } else {
                        nav.hold_yaw_rad + f.angle_rad
                    }
                };
                let (s, c) = bearing.sin_cos();
                Vector3::new(
                    tg.pos_ned_m.x + f.distance_m * c,
                    tg.pos_ned_m.y + f.distance_m * s,
                    nav.home_ned_m.z - f.height_m,
                )
            }
        };
        // Responsiveness: 0 tracks the goal itself, 1 lags it by 2 s of
        // the target's motion.
        let lead = 1.0 - f.responsiveness.clamp(0.0, 1.0);
        let to_target = (tg.pos_ned_m - pos).xy();
        let yaw = if to_target.norm() > 1.0 {
            to_target.y.atan2(to_target.x)
        } else {
            nav.hold_yaw_rad
        };
        core.nav.hold_yaw_rad = yaw;
        core.nav.hold_pos_ned_m = goal;
        let vff = tg.vel_ned_mps * lead;
        McTarget {
            pos_ned_m: [Some(goal.x), Some(goal.y), Some(goal.z)],
            vel_ned_mps: [Some(vff.x), Some(vff.y), None],
            yaw_rad: Some(yaw),
            ..McTarget::default()
        }
    }

    /// Manual and stabilized: roll and pitch from the sticks up to the
    /// tilt limit, the yaw rate from the yaw stick, the collective from
    /// the throttle (mid-stick is hover).
    pub(super) fn stick_attitude(&self, core: &mut Core, dt_s: Real) -> AttitudeTarget {
        let st = core.sticks();
        let tilt = self.ctrl.gains.tilt_max_deg.to_radians();
        core.nav.hold_yaw_rad = crate::math::wrap_pi(
            core.nav.hold_yaw_rad + Sticks::shaped(st.yaw) * STICK_YAW_RATE_RADPS * dt_s,
        );
        let weight = self.model.body.mass_kg * self.model.body.gravity_mps2;
        let hover = (weight / self.ctrl.thrust_of_fraction(1.0)).clamp(0.05, 0.95);
        let thrust = if st.throttle <= 0.5 {
            st.throttle / 0.5 * hover
        } else {
            hover + (st.throttle - 0.5) / 0.5 * (1.0 - hover)
        };
        AttitudeTarget {
            attitude: Some(UnitQuaternion::from_euler_angles(
                st.roll * tilt,
                -st.pitch * tilt,
                core.nav.hold_yaw_rad,
            )),
            rates_frd_radps: None,
            thrust,
        }
    }

    /// RTL to a mobile base: keep altitude (at least 3 m over the deck), fly
    /// to the base's current position with its velocity as feed-forward,
    /// then descend onto the deck while tracking it.
    fn base_target(&self, core: &mut Core, base: &BaseView) -> McTarget {
        let pos = self.state.body.pos_ned_m;
        let vel = self.state.body.vel_ned_mps();
        let nav = core.nav;
        let deck = base.deck_ned_m;
        let ret_z = nav.hold_pos_ned_m.z.min(deck.z - BASE_CLEARANCE_M);
        let err = (deck - pos).xy().norm();
        let track = |z: Option<Real>, vz: Option<Real>| McTarget {
            pos_ned_m: [Some(deck.x), Some(deck.y), z],
            vel_ned_mps: [Some(base.vel_ned_mps.x), Some(base.vel_ned_mps.y), vz],
            yaw_rad: Some(nav.hold_yaw_rad),
            speed_xy_max_mps: nav
                .cruise_speed_mps
                .map(|v| v + base.vel_ned_mps.xy().norm()),
            speed_down_max_mps: vz,
            ..McTarget::default()
        };
        match nav.rtl_phase {
            0 => {
                if (pos.z - ret_z).abs() < 0.5 {
                    core.nav.rtl_phase = 1;
                }
                McTarget {
                    pos_ned_m: [
                        Some(nav.hold_pos_ned_m.x),
                        Some(nav.hold_pos_ned_m.y),
                        Some(ret_z),
                    ],
                    yaw_rad: Some(nav.hold_yaw_rad),
                    ..McTarget::default()
                }
            }
            1 => {
                let rel_speed = (vel - base.vel_ned_mps).xy().norm();
                if err < 0.3 * base.deck_radius_m.max(0.5) && rel_speed < 0.5 {
                    core.nav.rtl_phase = 2;
                }
                track(Some(ret_z), None)
            }
            _ => {
                if err > 2.0 * base.deck_radius_m.max(0.5) && pos.z < deck.z - 0.5 {
                    core.nav.rtl_phase = 1;
                    core.nav.hold_pos_ned_m.z = pos.z;
                }
                track(None, Some(self.ctrl.gains.land_speed_mps))
            }
        }
    }
}

/// Hold position `p` (NED, m) facing the hold heading, flying there at
/// most at the cruise speed.
fn hold_at(nav: &Nav, p: Vector3) -> McTarget {
    McTarget {
        pos_ned_m: [Some(p.x), Some(p.y), Some(p.z)],
        yaw_rad: Some(nav.hold_yaw_rad),
        speed_xy_max_mps: nav.cruise_speed_mps,
        ..McTarget::default()
    }
}

/// Land at `p`'s horizontal position facing `yaw`, descending at `speed`.
fn land_at(p: Vector3, yaw: Real, speed: Real) -> McTarget {
    McTarget {
        pos_ned_m: [Some(p.x), Some(p.y), None],
        vel_ned_mps: [None, None, Some(speed)],
        yaw_rad: Some(yaw),
        speed_down_max_mps: Some(speed),
        ..McTarget::default()
    }
}
