//! The agent's kind-specific body as the world and the edge see it: each
//! kind's body by downcast, its base and follow views, its airframe
//! parameters, actuators and wind.

use super::*;

impl Agent {
    /// The multirotor body, when this is one.
    #[inline]
    pub fn multirotor(&self) -> Option<&MultirotorBody> {
        self.body.as_any().downcast_ref::<MultirotorBody>()
    }

    /// True while the vehicle is parked: disarmed at rest on the ground,
    /// held there, so its last tick ran neither its autopilot nor its
    /// physics (multirotors; other kinds never park).
    #[inline]
    pub fn parked(&self) -> bool {
        self.body.parked()
    }

    /// The fixed-wing body, when this is one.
    #[inline]
    pub fn fixed_wing(&self) -> Option<&FixedWingBody> {
        self.body.as_any().downcast_ref::<FixedWingBody>()
    }

    /// The body as the world's lanes step it.
    #[inline]
    pub(crate) fn lane_body(&mut self) -> crate::vehicle::body::LaneBody<'_> {
        self.body.lane_body()
    }

    /// The fixed-wing body, mutable, when this is one.
    #[inline]
    pub fn fixed_wing_mut(&mut self) -> Option<&mut FixedWingBody> {
        self.body.as_any_mut().downcast_mut::<FixedWingBody>()
    }

    /// The rover body, when this is one.
    #[inline]
    pub fn rover(&self) -> Option<&RoverBody> {
        self.body.as_any().downcast_ref::<RoverBody>()
    }

    /// The rover body, mutable, when this is one.
    #[inline]
    pub fn rover_mut(&mut self) -> Option<&mut RoverBody> {
        self.body.as_any_mut().downcast_mut::<RoverBody>()
    }

    /// The boat body, when this is one.
    #[inline]
    pub fn boat(&self) -> Option<&BoatBody> {
        self.body.as_any().downcast_ref::<BoatBody>()
    }

    /// The boat body, mutable, when this is one.
    #[inline]
    pub fn boat_mut(&mut self) -> Option<&mut BoatBody> {
        self.body.as_any_mut().downcast_mut::<BoatBody>()
    }

    /// What a multirotor based on this vehicle sees of it (None unless this
    /// is a rover or a boat).
    pub fn base_view(&self) -> Option<BaseView> {
        let (deck_h, radius) = self.body.deck()?;
        Some(BaseView {
            deck_ned_m: self.pos_ned_m() - Vector3::new(0.0, 0.0, deck_h),
            vel_ned_mps: self.vel_ned_mps(),
            yaw_rad: self.attitude().euler_angles().2,
            deck_radius_m: radius,
        })
    }

    /// The fleet vehicle (agent index) this agent follows in follow mode,
    /// if any.
    #[inline]
    pub fn follow_index(&self) -> Option<usize> {
        self.core.config.follow.index
    }

    /// Sets what the agent sees of the fleet vehicle it follows this tick
    /// (the world calls this before every step).
    #[inline]
    pub fn set_follow_view(&mut self, view: Option<crate::vehicle::FollowTarget>) {
        self.core.follow_view = view;
    }

    /// The latest pilot sticks while fresh (within the stick-loss
    /// timeout), else None.
    #[inline]
    pub fn sticks_fresh(&self) -> Option<crate::vehicle::Sticks> {
        self.core.sticks_fresh().then_some(self.core.nav.sticks)
    }

    /// The orbit being flown or last commanded.
    #[inline]
    pub fn orbit_commanded(&self) -> Option<crate::vehicle::Orbit> {
        self.core.nav.orbit
    }

    /// The base this agent returns to (agent index), if any.
    #[inline]
    pub fn base_index(&self) -> Option<usize> {
        self.core.nav.base_index
    }

    /// Sets what the agent sees of its base this tick (the world calls this
    /// before every step).
    #[inline]
    pub fn set_base_view(&mut self, view: Option<BaseView>) {
        self.core.base = view;
    }

    /// The multirotor body, mutable, when this is one.
    #[inline]
    pub fn multirotor_mut(&mut self) -> Option<&mut MultirotorBody> {
        self.body.as_any_mut().downcast_mut::<MultirotorBody>()
    }

    /// The airframe parameters of this agent: (name, is integer, value).
    /// Multirotors use the curated names of `docs/parameters.md`; the other
    /// kinds generated ones (`mavswarm params AIRFRAME` prints the table).
    #[inline]
    pub fn airframe_params(&self) -> Vec<(String, bool, Real)> {
        self.body.params()
    }

    /// Sets an airframe parameter by name with immediate effect. Returns
    /// false (and changes nothing) for an unknown name or a value the
    /// params validation rejects.
    #[inline]
    pub fn set_airframe_param(&mut self, name: &str, value: Real) -> bool {
        value.is_finite() && self.body.set_param(name, value, &self.core.config)
    }

    /// The actuator commands, normalised (see `VehicleBody::actuators`:
    /// rotor speeds, surfaces and throttle, steering…; `None` when unused).
    #[inline]
    pub fn actuators(&self) -> [Option<Real>; 8] {
        self.body.actuators()
    }

    /// The wind the agent feels now, NED m/s.
    pub fn wind_ned_mps(&self) -> Vector3 {
        self.body.wind_ned_mps()
    }
}
