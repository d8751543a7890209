//! The plane's mode logic: the flight mode turned into autopilot targets
//! (orbits, lines, courses, attitude), and the takeoff and landing
//! sequences.

use super::*;
use crate::control::AttitudeTarget;

impl FixedWingBody {
    fn cruise_airspeed(&self, core: &Core) -> Real {
        self.ctrl.limit_airspeed(
            core.nav
                .cruise_speed_mps
                .unwrap_or(self.ctrl.gains.airspeed_cruise_mps),
        )
    }

    fn orbit(&self, centre: Vector3, core: &Core) -> FwTarget {
        let g = &self.ctrl.gains;
        self.orbit_with(centre, g.loiter_radius_m, g.loiter_clockwise, core)
    }

    /// A loiter circle of `radius_m` round `centre`.
    fn orbit_with(
        &self,
        centre: Vector3,
        radius_m: Real,
        clockwise: bool,
        core: &Core,
    ) -> FwTarget {
        let g = &self.ctrl.gains;
        let pos = self.state.body.pos_ned_m;
        let v = self.state.body.vel_ned_mps();
        let c = OrbitFollower { gain: g.orbit_gain }.command(
            [centre.x, centre.y],
            radius_m,
            clockwise,
            [pos.x, pos.y],
            [v.x, v.y],
        );
        FwTarget {
            lateral: Lateral::Course {
                course_rad: c.course_rad,
                turn_rate_ff_radps: c.turn_rate_ff_radps,
            },
            longitudinal: Longitudinal::AltitudeDown(centre.z),
            speed: Speed::Airspeed(self.cruise_airspeed(core)),
        }
    }

    fn line(&self) -> LineFollower {
        LineFollower {
            approach_max_rad: self.ctrl.gains.line_approach_max_deg.to_radians(),
            gain_per_m: self.ctrl.gains.line_gain_per_m,
        }
    }

    /// Direct-to-point course (for velocity setpoints and guided targets).
    fn along(&self, origin: Vector3, dir_rad: Real, alt_down_m: Real, airspeed: Real) -> FwTarget {
        let pos = self.state.body.pos_ned_m;
        let c = self
            .line()
            .command([origin.x, origin.y], dir_rad, [pos.x, pos.y]);
        FwTarget {
            lateral: Lateral::Course {
                course_rad: c.course_rad,
                turn_rate_ff_radps: 0.0,
            },
            longitudinal: Longitudinal::AltitudeDown(alt_down_m),
            speed: Speed::Airspeed(airspeed),
        }
    }

    pub(super) fn target(&mut self, core: &mut Core) -> Option<FwTarget> {
        let nav = core.nav;
        let home = nav.home_ned_m;
        let cruise = self.cruise_airspeed(core);
        Some(match core.mode {
            // No position (GPS lost): PX4's GPS-failure loiter, a circle
            // at a fixed bank (FW_GPSF_R, 15°) holding the altitude
            // (navigator/gpsfailure.cpp), instead of a loiter round a
            // point the vehicle can no longer find.
            m if !core.position_valid
                && !Self::taking_off(core)
                && m != FlightMode::Land
                && !self.on_wheels =>
            {
                FwTarget {
                    lateral: Lateral::Roll(FW_GPSF_ROLL_RAD),
                    longitudinal: Longitudinal::AltitudeDown(nav.hold_pos_ned_m.z),
                    speed: Speed::Airspeed(cruise),
                }
            }
            _ if Self::taking_off(core) => return self.takeoff_target(core, cruise),
            FlightMode::Land => return self.landing_target(core),
            FlightMode::ReturnToLaunch => {
                // The RTL altitude is a floor: a plane above it keeps the
                // altitude it had when RTL began.
                let z = (home.z - core.config.rtl_alt_m).min(nav.hold_pos_ned_m.z);
                self.orbit(Vector3::new(home.x, home.y, z), core)
            }
            FlightMode::Guided => self.guided_target(core),
            FlightMode::AltHold => self.along(
                nav.hold_pos_ned_m,
                nav.hold_yaw_rad,
                nav.hold_pos_ned_m.z,
                cruise,
            ),
            // DO_ORBIT: a loiter circle of its radius (at least the
            // loiter radius, which the plane can turn).
            FlightMode::Orbit if nav.orbit.is_some() => {
                let o = nav.orbit.expect("checked");
                let r = o.radius_m.abs().max(self.ctrl.gains.loiter_radius_m * 0.5);
                self.orbit_with(o.centre_ned_m, r, o.radius_m >= 0.0, core)
            }
            FlightMode::Manual | FlightMode::Stabilized => self.manual_target(core),
            _ => self.orbit(nav.hold_pos_ned_m, core),
        })
    }

    /// Taking off: nothing on the takeoff roll, full throttle at the
    /// climb-out pitch below its altitude, then the runway heading up to
    /// the takeoff altitude.
    fn takeoff_target(&self, core: &Core, cruise: Real) -> Option<FwTarget> {
        let agl = core.nav.home_ned_m.z - self.state.body.pos_ned_m.z;
        Some(match self.phase {
            FwPhase::TakeoffRoll => return None,
            _ if agl < self.flight.climb_out_pitch_alt_m => FwTarget {
                lateral: Lateral::Roll(0.0),
                longitudinal: Longitudinal::Pitch(self.flight.climb_out_pitch_deg.to_radians()),
                speed: Speed::Throttle(1.0),
            },
            _ => self.along(
                self.runway_start_ned_m,
                self.runway_yaw_rad,
                core.nav.takeoff_target_ned_m.z,
                cruise,
            ),
        })
    }

    /// Guided: an attitude target's roll, pitch and thrust, else an orbit
    /// of the position setpoint, the course of a velocity setpoint, or an
    /// orbit of the hold point.
    fn guided_target(&self, core: &Core) -> FwTarget {
        let nav = &core.nav;
        let pos = self.state.body.pos_ned_m;
        if let Some(t) = &nav.attitude_target {
            return self.attitude_target(t);
        }
        let sp = nav.setpoint;
        let z = sp.pos_ned_m[2].unwrap_or(nav.hold_pos_ned_m.z);
        match (sp.pos_ned_m[0], sp.pos_ned_m[1]) {
            (Some(x), Some(y)) => self.orbit(Vector3::new(x, y, z), core),
            _ => match (sp.vel_ned_mps[0], sp.vel_ned_mps[1]) {
                (Some(vx), Some(vy)) if vx.hypot(vy) > 0.5 => {
                    let dir = vy.atan2(vx);
                    let mut t = self.along(pos, dir, z, vx.hypot(vy));
                    t.lateral = Lateral::Course {
                        course_rad: dir,
                        turn_rate_ff_radps: 0.0,
                    };
                    t
                }
                _ => self.orbit(nav.hold_pos_ned_m, core),
            },
        }
    }

    /// An attitude target's roll and pitch (its rates only: integrated
    /// into the attitude command) at its thrust.
    fn attitude_target(&self, t: &AttitudeTarget) -> FwTarget {
        let (roll, pitch) = match t.attitude {
            Some(q) => {
                let (r, p, _) = q.euler_angles();
                (r, p)
            }
            None => {
                // Rates only: integrate into the attitude command.
                let r = t.rates_frd_radps.unwrap_or_default();
                let dt = 1.0 / self.ctrl.gains.rate_hz;
                let (r0, p0) = self.ctrl.attitude_cmd_rad;
                (r0 + r.x * dt, p0 + r.y * dt)
            }
        };
        FwTarget {
            lateral: Lateral::Roll(roll),
            longitudinal: Longitudinal::Pitch(pitch),
            speed: Speed::Throttle(t.thrust.clamp(0.0, 1.0)),
        }
    }

    /// MANUAL and FBWA-like: bank and pitch from the sticks, the throttle
    /// direct.
    fn manual_target(&self, core: &Core) -> FwTarget {
        let st = core.sticks();
        let g = &self.ctrl.gains;
        FwTarget {
            lateral: Lateral::Roll(st.roll * g.bank_max_deg.to_radians()),
            longitudinal: Longitudinal::Pitch(-st.pitch * g.pitch_max_deg.to_radians()),
            speed: Speed::Throttle(st.throttle),
        }
    }

    fn landing_target(&mut self, core: &mut Core) -> Option<FwTarget> {
        let pos = self.state.body.pos_ned_m;
        let home = core.nav.home_ned_m;
        let f = &self.flight;
        let g = &self.ctrl.gains;
        let dir = self.runway_yaw_rad;
        let (s, c) = dir.sin_cos();
        let gamma = f.glide_slope_deg.to_radians();
        let agl = home.z - pos.z;
        let approach = self.ctrl.limit_airspeed(f.approach_airspeed_mps);
        // Distance to the touchdown point (home) along the runway heading.
        let to_go = (home.x - pos.x) * c + (home.y - pos.y) * s;
        let entry_alt = f.approach_length_m * gamma.tan();
        let entry = Vector3::new(
            home.x - c * f.approach_length_m,
            home.y - s * f.approach_length_m,
            home.z - entry_alt,
        );
        if self.on_wheels {
            // Touched down (or asked to land while on the ground): roll out.
            self.phase = FwPhase::Rollout;
        }
        if self.phase == FwPhase::None {
            self.phase = FwPhase::Join;
        }
        match self.phase {
            FwPhase::Join => {
                // Orbit tangent to the final approach line at its entry.
                let r = g.loiter_radius_m;
                let lambda = if g.loiter_clockwise { 1.0 } else { -1.0 };
                let centre =
                    Vector3::new(entry.x - lambda * r * s, entry.y + lambda * r * c, entry.z);
                let chi = {
                    let v = self.state.body.vel_ned_mps();
                    v.y.atan2(v.x)
                };
                let line = self.line().command([home.x, home.y], dir, [pos.x, pos.y]);
                let aligned = wrap_pi(chi - dir).abs() < 15f64.to_radians();
                if aligned
                    && line.cross_track_m.abs() < 20.0
                    && to_go > 0.5 * f.approach_length_m
                    && (pos.z - entry.z).abs() < 10.0
                {
                    self.phase = FwPhase::Final;
                    core.text(Severity::Info, "Landing: on final");
                }
                let mut t = self.orbit(centre, core);
                t.speed = Speed::Airspeed(approach);
                Some(t)
            }
            FwPhase::Final => {
                if agl < f.flare_alt_m {
                    self.phase = FwPhase::Flare;
                    core.text(Severity::Info, "Landing: flare");
                }
                let alt = (to_go.max(0.0) * gamma.tan()).min(entry_alt);
                let mut t = self.along(home, dir, home.z - alt, approach);
                // Glide-slope tracking as a climb rate with the slope's
                // sink as feed-forward.
                let sink_ff = -approach * gamma.sin();
                t.longitudinal = Longitudinal::ClimbRate(sink_ff - g.alt_p * (agl - alt));
                Some(t)
            }
            FwPhase::Flare => {
                let mut t = self.along(home, dir, home.z, approach);
                let sink = (agl * 0.5).max(f.flare_sink_mps);
                t.longitudinal = Longitudinal::ClimbRate(-sink);
                t.speed = Speed::Throttle(0.0);
                if let Lateral::Course { course_rad, .. } = t.lateral {
                    // Hold the runway heading closely in the flare.
                    t.lateral = Lateral::Course {
                        course_rad: dir + wrap_pi(course_rad - dir).clamp(-0.1, 0.1),
                        turn_rate_ff_radps: 0.0,
                    };
                }
                Some(t)
            }
            _ => None,
        }
    }

    pub(super) fn taking_off(core: &Core) -> bool {
        core.mode == FlightMode::Takeoff
            || (core.mode == FlightMode::Mission && core.nav.mission_takeoff)
    }

    pub(super) fn sequence_takeoff(&mut self, core: &mut Core) {
        let min_z = core.nav.home_ned_m.z - self.flight.takeoff_alt_min_m;
        if core.nav.takeoff_target_ned_m.z > min_z {
            core.nav.takeoff_target_ned_m.z = min_z;
        }
        if self.phase == FwPhase::None {
            let (_, _, yaw) = self.state.body.attitude().euler_angles();
            if self.on_wheels {
                // The runway runs along the spawn heading.
                self.runway_yaw_rad = core.config.spawn_yaw_rad;
                self.runway_start_ned_m = self.state.body.pos_ned_m;
                if self.flight.launch == LaunchMethod::Catapult {
                    // The launcher gives the airframe its exit speed on the
                    // runway heading, nose slightly up.
                    let pitch = self.flight.climb_out_pitch_deg.to_radians();
                    self.state
                        .body
                        .set_attitude(UnitQuaternion::from_euler_angles(0.0, pitch, yaw));
                    let v = self.flight.launch_speed_mps;
                    self.state.body.vel_frd_mps = Vector3::new(v, 0.0, 0.0);
                    self.state.body.pos_ned_m.z -= 0.5;
                    self.on_wheels = false;
                    self.phase = FwPhase::ClimbOut;
                    core.text(Severity::Info, "Takeoff: launched");
                } else {
                    self.phase = FwPhase::TakeoffRoll;
                    core.text(Severity::Info, "Takeoff: rolling");
                }
            } else {
                self.runway_yaw_rad = yaw;
                self.runway_start_ned_m = self.state.body.pos_ned_m;
                self.phase = FwPhase::ClimbOut;
            }
        }
        if self.phase == FwPhase::TakeoffRoll && self.airspeed_mps() >= self.flight.rotate_speed_mps
        {
            self.phase = FwPhase::ClimbOut;
            core.text(Severity::Info, "Takeoff: rotate");
        }
    }

    pub(super) fn check_takeoff_done(&mut self, core: &mut Core) {
        if core.mode != FlightMode::Takeoff || self.phase != FwPhase::ClimbOut {
            return;
        }
        let target = core.nav.takeoff_target_ned_m;
        let pos = self.state.body.pos_ned_m;
        if (pos.z - target.z).abs() < 2.0 {
            core.nav.hold_pos_ned_m = Vector3::new(pos.x, pos.y, target.z);
            core.nav.hold_yaw_rad = self.runway_yaw_rad;
            core.set_mode(FlightMode::Hold);
            self.last_mode = FlightMode::Hold;
            self.phase = FwPhase::None;
            core.text(Severity::Info, "Takeoff complete");
        }
    }
}
