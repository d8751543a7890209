//! Scripted commands of a scenario (`[[script]]`): what a batch run's
//! vehicles do, at given simulated times, without any client.

use serde::Deserialize;

use crate::math::{Real, Vector3};
use crate::vehicle::{Command, FlightMode};
use crate::world::World;

/// What a script entry does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// Arm.
    Arm,
    /// Disarm (on the ground).
    Disarm,
    /// Take off to `alt_m` above home.
    Takeoff,
    /// Land here.
    Land,
    /// Return to launch.
    Rtl,
    /// Hold position.
    Hold,
    /// Go to `pos_ned_m` (relative to the vehicle's spawn point when
    /// `relative = true`) and hold there.
    Goto,
    /// Set the cruise speed to `speed_mps`.
    Speed,
    /// Start the mission.
    Mission,
    /// Set the battery's state of charge to `soc` (0..1).
    Battery,
}

/// One scripted command.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptItem {
    /// When, simulated seconds from the start.
    pub t_s: Real,
    /// Which vehicle (fleet index); all vehicles when absent.
    pub vehicle: Option<usize>,
    /// What to do.
    pub action: Action,
    /// Altitude for `takeoff`, m above home.
    pub alt_m: Option<Real>,
    /// Target for `goto`, NED m.
    pub pos_ned_m: Option<[Real; 3]>,
    /// For `goto`: the target is relative to the vehicle's spawn point.
    #[serde(default)]
    pub relative: bool,
    /// Speed for `speed`, m/s.
    pub speed_mps: Option<Real>,
    /// State of charge for `battery`, 0..1.
    pub soc: Option<Real>,
}

/// Applies the script to a world as simulated time passes.
#[derive(Debug, Clone, Default)]
pub struct ScriptRunner {
    items: Vec<ScriptItem>,
    next: usize,
}

impl ScriptRunner {
    /// A runner over `items` (sorted by time, stable for equal times).
    pub fn new(items: &[ScriptItem]) -> Self {
        let mut items = items.to_vec();
        items.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        Self { items, next: 0 }
    }

    /// True when every item has run.
    pub fn done(&self) -> bool {
        self.next >= self.items.len()
    }

    /// Runs every item due at the world's current time.
    pub fn apply_due(&mut self, world: &mut World) {
        let now = world.time_s();
        while let Some(item) = self.items.get(self.next) {
            if item.t_s > now + 1e-9 {
                break;
            }
            let targets: Vec<usize> = match item.vehicle {
                Some(i) if i < world.agents.len() => vec![i],
                Some(_) => vec![],
                None => (0..world.agents.len()).collect(),
            };
            for i in targets {
                let a = &mut world.agents[i];
                if item.action == Action::Battery {
                    // Checked at load (0..1); a refusal leaves it as it is.
                    let _ = a.set_battery_soc(item.soc.unwrap_or(1.0));
                    continue;
                }
                let cmd = match item.action {
                    Action::Arm => Command::Arm,
                    Action::Disarm => Command::Disarm { force: false },
                    Action::Takeoff => Command::Takeoff {
                        alt_rel_m: item.alt_m,
                    },
                    Action::Land => Command::Land,
                    Action::Rtl => Command::ReturnToLaunch,
                    Action::Hold => Command::SetMode(FlightMode::Hold),
                    Action::Mission => Command::SetMode(FlightMode::Mission),
                    Action::Battery => unreachable!("handled above"),
                    Action::Speed => Command::ChangeSpeed {
                        speed_mps: item.speed_mps,
                    },
                    Action::Goto => {
                        let p = Vector3::from(item.pos_ned_m.unwrap_or([0.0; 3]));
                        let base = if item.relative {
                            a.config().spawn_ned_m.xy().push(0.0)
                        } else {
                            Vector3::zeros()
                        };
                        Command::Reposition {
                            pos_ned_m: base + p,
                            yaw_rad: None,
                        }
                    }
                };
                a.command(cmd);
            }
            self.next += 1;
        }
    }
}
